//! [`Simulated`]: what only a simulation can give beyond a [`Rig`]'s encoders — the
//! environment and its task metrics, the environment's force on the tool, true angles
//! and velocities, the links' poses for a 3-D scene, and a hand pushing the master.
//! Experiments that need any of it say so with an `R: Simulated` bound; the others run
//! on every [`Rig`], hardware included. Resetting to a pose is by construction
//! ([`SimRig::new`] builds the arms at rest at a pose).

use control::{Pair, Rig};

use crate::{kinematics::Geometry, Environment, SimRig};

/// Where one arm's parts are, world frame (for a 3-D scene).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmPose {
    /// The base \[m\].
    pub base_m: [f64; 3],
    /// Turret, upper arm and forearm: the body's origin \[m\] and orientation (unit
    /// quaternion `x, y, z, w`).
    pub links: [([f32; 3], [f32; 4]); 3],
    /// The tool point \[m\].
    pub tool_m: [f64; 3],
}

/// Ground truth and actuation that exist only in simulation (see the module docs).
pub trait Simulated: Rig {
    /// The slave's contact environment.
    type Env: Environment;

    /// The environment (its task metrics).
    fn env(&self) -> &Self::Env;

    /// Force \[N\] the environment exerted on the slave's tool during the last tick
    /// (slave base frame).
    fn env_force_n(&self) -> [f64; 3];

    /// True joint angles \[rad\] (not quantised).
    fn true_angles_rad(&self) -> Pair<[f64; 3]>;

    /// True joint velocities \[rad/s\].
    fn true_velocities_rad_s(&self) -> Pair<[f64; 3]>;

    /// Sets the force \[N\] a hand applies at the master's tool point (world frame), held
    /// until changed.
    fn set_hand_force_n(&mut self, force_n: [f64; 3]);

    /// Each arm's geometry (link lengths, tool) as simulated.
    fn geometry(&self) -> Pair<Geometry>;

    /// Both arms' parts, world frame.
    fn arm_poses(&self) -> Pair<ArmPose>;
}

impl<E: Environment> Simulated for SimRig<E> {
    type Env = E;

    fn env(&self) -> &E {
        SimRig::env(self)
    }

    fn env_force_n(&self) -> [f64; 3] {
        SimRig::env_force_n(self)
    }

    fn true_angles_rad(&self) -> Pair<[f64; 3]> {
        SimRig::true_angles_rad(self)
    }

    fn true_velocities_rad_s(&self) -> Pair<[f64; 3]> {
        SimRig::true_velocities_rad_s(self)
    }

    fn set_hand_force_n(&mut self, force_n: [f64; 3]) {
        SimRig::set_hand_force_n(self, force_n);
    }

    fn geometry(&self) -> Pair<Geometry> {
        Pair {
            master: self.arms().master.geometry,
            slave: self.arms().slave.geometry,
        }
    }

    fn arm_poses(&self) -> Pair<ArmPose> {
        let world = self.world();
        let pose = |arm: &crate::TouchArm| {
            let link = |body| {
                world
                    .bodies
                    .get(body)
                    .map_or(([0.0; 3], [0.0, 0.0, 0.0, 1.0]), |rb| {
                        let p = rb.translation();
                        let q = rb.rotation();
                        ([p.x, p.y, p.z], [q.x, q.y, q.z, q.w])
                    })
            };
            ArmPose {
                base_m: arm.base_m,
                links: [link(arm.turret), link(arm.upper_arm), link(arm.forearm)],
                tool_m: arm.tool_position_world_m(world),
            }
        };
        Pair {
            master: self
                .absent_master_pose()
                .unwrap_or_else(|| pose(&self.arms().master)),
            slave: pose(&self.arms().slave),
        }
    }
}
