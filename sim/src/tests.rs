//! Checks of the simulated Touch against Table I and against its own kinematics.

use control::{Pair, PlantModel, Rig};

use crate::{kinematics, SimRig};

/// Velocity change over one 1 ms step from rest at `pose` under joint torques `tau`.
fn one_step_velocity(pose: [f64; 3], tau: [f64; 3]) -> [f64; 3] {
    let mut rig = SimRig::shipped(
        Pair {
            master: [0.0, 0.3, 0.3],
            slave: pose,
        },
        1,
    )
    .expect("rig");
    // Torques act immediately and friction is zero at rest: undo the transport delay by
    // pre-filling it.
    for _ in 0..rig.device().motor.actuation_delay_ticks {
        rig.delay_line_prefill(tau);
    }
    rig.apply_torques(&Pair {
        master: [0.0; 3],
        slave: tau,
    })
    .expect("step");
    rig.true_velocities_rad_s().slave
}

/// Joint-space inertia `M(θ)` [kg·m²] the simulation integrates, identified from the
/// velocity response to unit torque pulses on each joint (gravity cancels in the
/// difference): `M = (Δθ̇/Δτ·dt)⁻¹`.
fn identified_inertia(pose: [f64; 3]) -> nalgebra::Matrix3<f64> {
    let dt = control::CONTROL_PERIOD_S;
    let base = one_step_velocity(pose, [0.0; 3]);
    let pulse = 0.01;
    let mut minv = nalgebra::Matrix3::zeros();
    for j in 0..3 {
        let mut tau = [0.0; 3];
        tau[j] = pulse;
        let v = one_step_velocity(pose, tau);
        for i in 0..3 {
            minv[(i, j)] = (v[i] - base[i]) / (pulse * dt);
        }
    }
    minv.try_inverse().expect("invertible")
}

#[test]
fn joint_space_inertia_at_the_reset_pose_matches_table_i() {
    let m = identified_inertia([0.0, 0.0, 0.0]);
    eprintln!("M(θ = 0) [kg·m²] = {m:.4e}");
    eprintln!(
        "M(task pose) = {:.4e}",
        identified_inertia([0.0, 0.2, 0.76])
    );
    for (j, table) in PlantModel::PAPER.inertia_kg_m2.iter().enumerate() {
        let rel = m[(j, j)] / table - 1.0;
        assert!(
            rel.abs() < 0.10,
            "J{} = {:.3e} vs Table I {:.3e} ({:+.1} %)",
            j + 1,
            m[(j, j)],
            table,
            100.0 * rel
        );
    }
}

#[test]
fn gravity_torques_follow_the_model_of_table_i() {
    // Hold the slave still with a stiff PD law; at rest the motor torque equals the
    // gravity load (friction vanishes at zero velocity). Compare with the model's
    // G1 cos θ2 + G2 sin θ2 and G3 sin θ3 at several poses.
    let model = PlantModel::PAPER;
    for pose in [
        [0.0, 0.0, 0.0],
        [0.2, 0.3, 0.6],
        [-0.3, 0.6, 1.0],
        [0.0, -0.2, 0.3],
    ] {
        let mut rig = SimRig::shipped(
            Pair {
                master: [0.0, 0.3, 0.3],
                slave: pose,
            },
            2,
        )
        .expect("rig");
        let mut tau = [0.0; 3];
        for _ in 0..3000 {
            let th = rig.true_angles_rad().slave;
            let w = rig.true_velocities_rad_s().slave;
            tau = std::array::from_fn(|j| {
                20.0 * (pose[j] - th[j]) - 0.3 * w[j] + model.gravity_torque_nm(&th)[j]
            });
            rig.apply_torques(&Pair {
                master: [0.0; 3],
                slave: tau,
            })
            .expect("step");
        }
        let th = rig.true_angles_rad().slave;
        let pd: [f64; 3] = std::array::from_fn(|j| 20.0 * (pose[j] - th[j]));
        let g = model.gravity_torque_nm(&th);
        for j in 1..3 {
            // the PD part is what the model misses
            let full = model.gravity_torque_nm(&th)[j].abs().max(0.02);
            assert!(
                pd[j].abs() < 0.10 * full,
                "pose {pose:?} joint {}: sim needs {:.4} N·m, model {:.4}",
                j + 1,
                tau[j],
                g[j]
            );
        }
    }
}

#[test]
fn tool_point_follows_the_analytic_kinematics() {
    for pose in [[0.0, 0.0, 0.0], [0.4, 0.3, 0.9], [-0.5, 1.0, 0.2]] {
        let rig = SimRig::shipped(
            Pair {
                master: [0.0; 3],
                slave: pose,
            },
            3,
        )
        .expect("rig");
        let arm = &rig.arms().slave;
        let p = arm.tool_position_world_m(rig.world());
        let q = kinematics::tool_position_m(&arm.geometry, &pose);
        for k in 0..3 {
            assert!(
                (p[k] - arm.base_m[k] - q[k]).abs() < 1e-5,
                "pose {pose:?}: {p:?} vs {q:?}"
            );
        }
        let th = rig.true_angles_rad().slave;
        for j in 0..3 {
            assert!((th[j] - pose[j]).abs() < 1e-6);
        }
    }
}

#[test]
fn same_seed_same_run_and_encoders_quantise() {
    let run = |seed| {
        let mut rig = SimRig::shipped(
            Pair {
                master: [0.0, 0.2, 0.4],
                slave: [0.1, 0.3, 0.5],
            },
            seed,
        )
        .expect("rig");
        let mut out = Vec::new();
        for k in 0..500 {
            let t = 0.05 * (k as f64 * 0.01).sin();
            let angles = rig.read_angles().expect("read");
            out.push(angles.slave);
            rig.apply_torques(&Pair {
                master: [t, 0.1, 0.05],
                slave: [-t, 0.12, 0.04],
            })
            .expect("step");
        }
        out
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8), "the seed sets the encoders' phase");
    let count = std::f64::consts::TAU / 15000.0;
    let mut rig = SimRig::shipped(
        Pair {
            master: [0.0; 3],
            slave: [0.1234567, 0.3, 0.5],
        },
        9,
    )
    .expect("rig");
    let read = rig.read_angles().expect("read").slave;
    assert!((read[0] - 0.1234567).abs() <= 0.5 * count + 1e-12);
    // readings differ from one another only by whole counts
    let read2 = {
        rig.set_pose_for_test([0.1234567 + 3.3 * count, 0.3, 0.5]);
        rig.read_angles().expect("read").slave
    };
    let counts = (read2[0] - read[0]) / count;
    assert!(
        (counts - counts.round()).abs() < 1e-6 && (counts.round() - 3.0).abs() <= 1.0,
        "{counts}"
    );
}

#[test]
fn tool_state_matches_the_rapier_bodies() {
    let mut rig = SimRig::shipped(
        Pair {
            master: [0.0; 3],
            slave: [0.1, 0.3, 0.6],
        },
        4,
    )
    .expect("rig");
    let before = rig.arms().slave.tool_position_world_m(rig.world());
    for _ in 0..50 {
        rig.apply_torques(&Pair {
            master: [0.0; 3],
            slave: [0.05, 0.2, 0.05],
        })
        .expect("step");
    }
    let tool = rig.slave_tool();
    let body = rig.arms().slave.tool_position_world_m(rig.world());
    for i in 0..3 {
        assert!(
            (tool.position_m[i] + rig.arms().slave.base_m[i] - body[i]).abs() < 1e-5,
            "axis {i}"
        );
    }
    // the tool moved, and its velocity integrates to (about) the displacement
    let moved: f64 = (0..3)
        .map(|i| (body[i] - before[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(moved > 1e-3, "moved {moved} m");
    let speed: f64 = tool.velocity_m_s.iter().map(|v| v * v).sum::<f64>().sqrt();
    // constant torque from rest: mean speed is about half the final speed
    let mean = moved / 0.05;
    assert!(
        speed > 1.2 * mean && speed < 3.0 * mean,
        "final speed {speed} vs mean {mean}"
    );
}

#[test]
fn without_the_master_the_slave_moves_bit_for_bit_the_same_and_the_master_stands_still() {
    let pose = [0.05, 0.25, 0.8];
    let build = || {
        SimRig::shipped(
            Pair {
                master: [0.1, 0.3, 0.7],
                slave: pose,
            },
            7,
        )
        .expect("rig")
    };
    let (mut both, mut alone) = (build(), build().without_master());
    assert!(both.has_master() && !alone.has_master());
    let master_at_start = both.read_angles().expect("read").master;
    assert_eq!(alone.read_angles().expect("read").master, master_at_start);
    for k in 0..400 {
        // a torque pattern on both arms that swings the slave and would move the master
        let s = (k as f64 * 0.03).sin();
        let torque = Pair {
            master: [0.1 * s, 0.2, -0.1],
            slave: [0.12 * s, 0.1 * s, 0.05],
        };
        both.set_hand_force_n([0.5, 0.0, 0.0]);
        alone.set_hand_force_n([0.5, 0.0, 0.0]);
        both.apply_torques(&torque).expect("step");
        alone.apply_torques(&torque).expect("step");
        let (b, a) = (
            both.read_angles().expect("read"),
            alone.read_angles().expect("read"),
        );
        assert_eq!(a.slave, b.slave, "tick {k}: the slave moved differently");
        assert_eq!(
            alone.true_velocities_rad_s().slave,
            both.true_velocities_rad_s().slave
        );
        assert_eq!(
            a.master, master_at_start,
            "tick {k}: the absent master moved"
        );
    }
    assert_ne!(
        both.read_angles().expect("read").master,
        master_at_start,
        "the torques do move a present master"
    );
    assert_eq!(alone.applied_torque_nm().master, [0.0; 3]);
    assert_eq!(alone.true_velocities_rad_s().master, [0.0; 3]);
    use crate::Simulated;
    let pose_left = alone.arm_poses().master;
    assert_eq!(alone.arm_poses().master, pose_left);
    assert!(
        pose_left.links.iter().all(|(p, _)| p != &[0.0; 3]),
        "the master is drawn where it stood"
    );
}

/// The drive's I²t fold-back, when the simulation file models it: a brief effort gets
/// the peak torque, a sustained one falls back to the continuous rating once the
/// winding's heating reaches its square, and the rating then holds the RMS; without it
/// the peak holds at all times.
#[test]
fn a_sustained_torque_folds_back_to_the_continuous_rating_and_a_brief_one_gets_the_peak() {
    let mut device = crate::DeviceParams::shipped().expect("device");
    device.motor.torque_limit_nm = [0.78, 0.35, 0.20];
    device.motor.thermal = Some(crate::ThermalLimit {
        continuous_torque_nm: [0.18, 0.35, 0.20],
        time_constant_s: 3.0,
    });
    device.validate().expect("valid");
    let pose = Pair {
        master: [0.0, 0.2, 0.8],
        slave: [0.0, 0.2, 0.8],
    };
    let mut rig = SimRig::new(device.clone(), pose, 1).expect("rig");
    let push = Pair {
        master: [0.0; 3],
        slave: [1.0, 0.0, 0.0],
    };
    let mut applied = Vec::new();
    for _ in 0..3000 {
        rig.apply_torques(&push).expect("step");
        applied.push(rig.applied_torque_nm().slave[0]);
    }
    // after the transport delay, the peak, until h = τ_c²: 0.78² (1 − e^(−t/3 s)) = 0.18²
    // at t = 3 s · ln(1 / (1 − (0.18/0.78)²)) = 0.164 s
    let delay = device.motor.actuation_delay_ticks;
    assert_eq!(applied[delay + 10], 0.78);
    let first_fold = applied
        .iter()
        .position(|t| *t < 0.78 && *t > 0.0)
        .expect("folds back");
    assert!(
        (160..175).contains(&first_fold),
        "folded back at tick {first_fold}"
    );
    // from then on the RMS is the continuous rating's (the limit chatters about it)
    let tail = &applied[1000..];
    let rms = (tail.iter().map(|t| t * t).sum::<f64>() / tail.len() as f64).sqrt();
    assert!((rms - 0.18).abs() < 0.01, "RMS {rms} N·m");
    // without the model the limit is the peak throughout
    device.motor.thermal = None;
    let mut rig = SimRig::new(device, pose, 1).expect("rig");
    for _ in 0..1000 {
        rig.apply_torques(&push).expect("step");
    }
    assert_eq!(rig.applied_torque_nm().slave[0], 0.78);
}
