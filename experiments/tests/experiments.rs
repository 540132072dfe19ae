//! The experiments through the library API (the CLI's end-to-end tests spawn the binary).

use control::Pair;
use experiments::observe::{Silent, Unobserved};
use experiments::{bode, rigloop, sweep, task, teleop, TASK_POSE_RAD};
use sim::{DeviceParams, Scenario, SimRig};

fn device() -> DeviceParams {
    DeviceParams::shipped().expect("shipped device")
}

fn scenario(task: &str) -> Scenario {
    Scenario::load(&task::scenarios_dir().join(format!("{task}.toml"))).expect("scenario")
}

#[test]
fn a_scripted_erasing_trial_logs_every_tick_with_the_environments_force() {
    let mut s = scenario("erase");
    s.set_duration_s(3.0);
    let script = task::ScriptParams {
        amplitude_rad: experiments::STROKE_AMPLITUDE_RAD,
        press_force_n: 0.5,
    };
    let (report, log) = task::run(
        &s,
        &device(),
        &task::PolicyChoice::Scripted,
        script,
        0,
        &task::DriverCache::default(),
        &mut Unobserved,
    )
    .expect("trial");
    assert_eq!(log.time_s.len(), 3000);
    assert!((log.time_s[0] - 1e-3).abs() < 1e-15 && (log.time_s[2999] - 3.0).abs() < 1e-12);
    let force = log
        .env_force_n
        .as_ref()
        .expect("a simulation knows the force");
    assert_eq!(force.len(), 3000);
    assert!(
        force.iter().any(|f| f[2] > 0.1),
        "the eraser pressed on the paper"
    );
    let task::TaskReport::Erase(r) = report else {
        panic!("an erasing scenario gives an erasing report")
    };
    assert!(r.metrics.erased_fraction > 0.0, "{:?}", r.metrics);
    let amplitude = r.motion.theta1_amplitude_rad;
    assert!(
        (0.15..0.35).contains(&amplitude),
        "θs1 amplitude {amplitude} rad for a 0.25 rad script"
    );
}

#[test]
fn bode_on_a_borrowed_rig_measures_what_the_parallel_simulation_does() {
    let cfg = bode::BodeConfig {
        joint: 0,
        amplitude_rad: experiments::STROKE_AMPLITUDE_RAD,
        freqs_hz: vec![1.5],
        pose_rad: TASK_POSE_RAD,
        settle_s: 1.0,
        periods: 2,
        seed: 0,
    };
    let d = device();
    let parallel = bode::run_sim(&cfg, &d, 1).expect("bode");
    // a rig built at the pose, lent to the generic experiment: no start move is needed
    let mut rig = SimRig::new(
        d,
        Pair {
            master: TASK_POSE_RAD,
            slave: TASK_POSE_RAD,
        },
        0,
    )
    .expect("rig");
    let generic = bode::run_on(&mut rig, &cfg, &mut Unobserved).expect("bode");
    assert_eq!(parallel.points, generic.points);
    assert!(parallel.points[0].gain_db > -3.0, "{:?}", parallel.points);
}

/// With no hand on the master nothing anchors the pair (eq. (3) controls only the
/// difference of the positions and the sum of the forces), so gravity may move both
/// arms together; what bilateral control promises is that they move as one.
#[test]
fn a_bilateral_session_without_a_hand_keeps_the_arms_together() {
    let rig = SimRig::shipped(
        Pair {
            master: TASK_POSE_RAD,
            slave: TASK_POSE_RAD,
        },
        0,
    )
    .expect("rig");
    let mut lp = rigloop::BilateralLoop::new(rig);
    let mut worst = 0.0f64;
    teleop::session(
        &mut lp,
        1000,
        |_, _| Ok(()),
        &mut Unobserved,
        |_, tick| {
            let (m, s) = (tick.response.master, tick.response.slave);
            for j in 0..3 {
                worst = worst.max((m.theta_rad[j] - s.theta_rad[j]).abs());
            }
            Ok(())
        },
    )
    .expect("session");
    assert!(worst < 0.02, "master and slave parted by {worst} rad");
}

#[test]
fn a_small_sweep_writes_the_rows_it_returns_and_shards_partition_it() {
    let grid = sweep::SweepGrid {
        task: "erase".into(),
        methods: vec!["scripted".into()],
        freqs_hz: vec![0.8, 1.4],
        heights_cm: vec![5.6],
        trials: 1,
        seed: 3,
        duration_s: 3.0,
        extrapolation: None,
        perturb: Default::default(),
    };
    grid.validate().expect("valid grid");
    let dir = std::env::temp_dir().join(format!("simbench-lib-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let rows = sweep::run(&grid, &device(), None, 2, &dir, &Silent).expect("sweep");
    assert_eq!(rows.len(), 2);
    // the file holds the returned rows, at the CSV's precision
    let again = dir.join("again.csv");
    sweep::write_results(&again, &rows).expect("write");
    let written = std::fs::read_to_string(dir.join(sweep::RESULTS_FILE)).expect("results");
    assert_eq!(written, std::fs::read_to_string(&again).expect("again"));
    assert_eq!(
        sweep::read_results(&dir.join(sweep::RESULTS_FILE)).expect("results"),
        rows,
        "the rows returned are the rows the file holds"
    );
    let mut sharded = Vec::new();
    for k in 1..=2 {
        let shard = sweep::Shard { k, n: 2 };
        let d = dir.join(format!("shard{k}"));
        sharded.extend(sweep::run(&grid, &device(), Some(shard), 1, &d, &Silent).expect("shard"));
    }
    sharded.sort_by_key(|r| r.index);
    assert_eq!(sharded, rows, "the shards hold the same trials");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_slicing_grid_runs_each_row_at_its_own_height() {
    let grid = sweep::SweepGrid {
        task: "slice".into(),
        methods: vec!["scripted".into()],
        freqs_hz: vec![1.0],
        heights_cm: vec![3.5, 7.6],
        trials: 1,
        seed: 0,
        duration_s: 2.5,
        extrapolation: None,
        perturb: Default::default(),
    };
    grid.validate().expect("valid grid");
    let base = sweep::base_scenario(&grid).expect("slice scenario");
    let cache = task::DriverCache::default();
    let start_pose = |log: &experiments::trial::TrialLog| log.slave[0].theta_rad;
    let mut poses = Vec::new();
    for spec in grid.trials() {
        let (_, log) = sweep::run_trial(&grid, &base, &device(), &cache, &spec).expect("trial");
        // the same trial run directly on a scenario at that height
        let mut direct = base.clone();
        direct.set_duration_s(grid.duration_s);
        direct.set_freq_hz(spec.freq_cmd_hz);
        direct.set_surface_height_m(spec.height_cm.expect("a height per row") / 100.0);
        let script = task::ScriptParams {
            amplitude_rad: experiments::STROKE_AMPLITUDE_RAD,
            press_force_n: 0.5,
        };
        let (_, want) = task::run(
            &direct,
            &device(),
            &task::PolicyChoice::Scripted,
            script,
            spec.seed,
            &cache,
            &mut Unobserved,
        )
        .expect("direct trial");
        assert_eq!(start_pose(&log), start_pose(&want));
        poses.push(start_pose(&log));
    }
    assert_ne!(
        poses[0], poses[1],
        "3.5 cm and 7.6 cm start from different poses"
    );
}

/// A simulated rig whose ticks take wall-clock time, as a device's do.
struct Paced(SimRig, std::time::Duration);

impl control::Rig for Paced {
    type Error = <SimRig as control::Rig>::Error;
    fn read_angles(&mut self) -> Result<Pair<[f64; 3]>, Self::Error> {
        self.0.read_angles()
    }
    fn apply_torques(&mut self, t: &Pair<[f64; 3]>) -> Result<(), Self::Error> {
        std::thread::sleep(self.1);
        self.0.apply_torques(t)
    }
    fn torque_limit_nm(&self) -> [f64; 3] {
        self.0.torque_limit_nm()
    }
}

fn paced_loop(tick: std::time::Duration) -> rigloop::SlaveLoop<Paced> {
    let rig = SimRig::shipped(
        Pair {
            master: TASK_POSE_RAD,
            slave: TASK_POSE_RAD,
        },
        0,
    )
    .expect("rig");
    rigloop::SlaveLoop::new(Paced(rig, tick)).expect("loop")
}

/// A policy that answers with a sine stroke around the task pose, after `cost`.
fn stroke(cost: std::time::Duration) -> impl FnMut(&policies::Observation) -> control::JointState {
    let mut k = 0u32;
    move |_| {
        std::thread::sleep(cost);
        k += 1;
        let mut s = control::JointState {
            theta_rad: TASK_POSE_RAD,
            ..Default::default()
        };
        s.theta_rad[0] += 0.2 * (f64::from(k) * 0.25).sin();
        s
    }
}

#[test]
fn the_policy_thread_gives_the_commands_of_the_plain_trial_and_never_holds_a_tick() {
    use experiments::trial;
    let tick = std::time::Duration::from_micros(300);
    // a fast policy: on time, the same commands tick for tick as the plain loop's
    let mut plain = paced_loop(tick);
    let expected = trial::run(
        &mut plain,
        &mut stroke(Default::default()),
        1.0,
        0.6,
        &mut Unobserved,
    )
    .expect("plain trial");
    let mut threaded = paced_loop(tick);
    let (log, timing) = trial::run_on_policy_thread(
        &mut threaded,
        &mut stroke(Default::default()),
        1.0,
        0.6,
        &mut Unobserved,
    )
    .expect("threaded trial");
    assert_eq!(log.time_s.len(), 600);
    assert_eq!(timing.steps, 30);
    // a loaded machine may make a step late (it then holds the previous command)
    if timing.late == 0 {
        assert_eq!(
            log.command.iter().map(|c| c.theta_rad).collect::<Vec<_>>(),
            expected
                .command
                .iter()
                .map(|c| c.theta_rad)
                .collect::<Vec<_>>()
        );
    }
    // a policy slower than its period: steps are late, the loop does not wait for them
    // (a loop that waited would apply all 30 steps, none late, in 30 × 40 ms = 1.2 s;
    // this one runs its 600 ticks, 0.18 s, on the steps that came back in time)
    let mut slow = paced_loop(tick);
    let (log, timing) = trial::run_on_policy_thread(
        &mut slow,
        &mut stroke(std::time::Duration::from_millis(40)),
        1.0,
        0.6,
        &mut Unobserved,
    )
    .expect("slow policy");
    assert_eq!(log.time_s.len(), 600);
    assert!(timing.late >= 10, "{timing:?}");
    assert!(timing.max_step_s >= 0.04, "{timing:?}");
    assert!(
        timing.steps < 30,
        "{timing:?}: every step was applied, the loop waited for the policy"
    );
}
