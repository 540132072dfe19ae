//! The [`Rig`] conformance suite on `hardware::TouchRig` over the workspace's stand-in
//! HD library (`touch-standin`: the simulated arms behind the HD API — a stand-in, not
//! the device).

use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

use control::{Pair, Rig};
use experiments::{conformance, TASK_POSE_RAD};
use hardware::standin::{Injection, StandIn};
use hardware::{Device, Monitor, SafetyConfig, TouchConfig, TouchRig, WatchdogMode};

/// The HD API is process-wide: one rig at a time.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

fn standin() -> (PathBuf, StandIn) {
    let path = hardware::standin::locate().expect("the stand-in library beside the test");
    let s = StandIn::open(&path).expect("stand-in hooks");
    s.reset();
    (path, s)
}

/// The simulated device's torque limits, generous joint ranges; a holding watchdog and
/// no limit on misses, so that a loaded machine that delays this thread changes no
/// verdict (the watchdog has its own tests in touch-standin/tests/faults.rs).
fn safety() -> SafetyConfig {
    let limit = sim::DeviceParams::shipped()
        .expect("shipped device")
        .motor
        .torque_limit_nm;
    let mut s = SafetyConfig::new(limit, [[-1.0, 1.0], [-0.6, 1.6], [-0.4, 2.0]], [10.0; 3]);
    s.watchdog = WatchdogMode::Hold { max_ticks: 20 };
    s.max_stall_ticks = 200;
    s.idle_after_ticks = 2000;
    s.max_missed_in_window = 1000;
    s
}

fn rig_at(s: &StandIn, path: &std::path::Path, pose: [f64; 3]) -> anyhow::Result<TouchRig> {
    s.set_start_pose(0, pose);
    s.set_start_pose(1, pose);
    Ok(TouchRig::open(TouchConfig {
        library: Some(path.to_path_buf()),
        master: Device::Named("master".into()),
        slave: Device::Named("slave".into()),
        safety: safety(),
        log_trips: false,
    })?)
}

/// Attempts of [`again_on_missed_ticks`].
const ATTEMPTS: usize = 10;

/// Runs `attempt` again (up to ten times in all) when it failed after this machine
/// delayed the test's thread past a deadline (a missed tick, which the watchdog covers
/// and which makes two runs differ); any other failure fails the test.
fn again_on_missed_ticks<T>(
    what: &str,
    mut attempt: impl FnMut(&RefCell<Vec<Monitor>>) -> anyhow::Result<T>,
) -> T {
    for n in 1..=ATTEMPTS {
        let monitors = RefCell::new(Vec::new());
        let result = attempt(&monitors);
        let missed: u64 = monitors.borrow().iter().map(Monitor::missed_ticks).sum();
        match result {
            Ok(v) => return v,
            Err(e) if missed > 0 && n < ATTEMPTS => {
                eprintln!("{what}: {missed} missed ticks, again ({e})");
            }
            Err(e) => panic!("{what}: {e} ({missed} missed ticks)"),
        }
    }
    unreachable!("the last attempt returns or panics")
}

/// [`rig_at`], its monitor kept.
fn watched(
    s: &StandIn,
    path: &std::path::Path,
    pose: [f64; 3],
    monitors: &RefCell<Vec<Monitor>>,
) -> anyhow::Result<TouchRig> {
    let rig = rig_at(s, path, pose)?;
    monitors.borrow_mut().push(rig.monitor());
    Ok(rig)
}

#[test]
fn reads_do_not_move_the_arms() {
    let _g = serial();
    let (path, s) = standin();
    let mut rig = rig_at(&s, &path, TASK_POSE_RAD).expect("opens");
    conformance::reads_before_writes(&mut rig).expect("conforms");
}

#[test]
fn torques_saturate_at_the_limit() {
    let _g = serial();
    let (path, s) = standin();
    // Both runs of a joint must be the same tick for tick, so every deadline must be
    // met: slow the stand-in's clock (the arms still step 1 ms a tick) and run again
    // when this machine delayed the test's thread past one anyway.
    s.set_period_us(5000);
    for joint in 0..3 {
        again_on_missed_ticks(&format!("joint {}", joint + 1), |monitors| {
            conformance::saturates_at_the_limit(
                || watched(&s, &path, TASK_POSE_RAD, monitors),
                joint,
                50,
            )
        });
    }
}

#[test]
fn each_tick_is_one_period() {
    let _g = serial();
    let (path, s) = standin();
    let rig = rig_at(&s, &path, TASK_POSE_RAD).expect("opens");
    conformance::one_period_per_tick(rig, 100).expect("conforms");
}

#[test]
fn a_start_move_from_elsewhere_settles_and_one_at_the_pose_takes_no_tick() {
    let _g = serial();
    let (path, s) = standin();
    let away = [0.15, 0.05, 0.9];
    let target = Pair {
        master: TASK_POSE_RAD,
        slave: TASK_POSE_RAD,
    };
    // the move takes about as long as the suite allows (on the simulation too): give
    // the control side 2 ms a tick so that this machine's load does not decide it
    s.set_period_us(2000);
    let ticks = again_on_missed_ticks("start move", |monitors| {
        conformance::start_move_settles(watched(&s, &path, away, monitors)?, target)
    });
    assert!(ticks > 100, "a 0.15 rad move took only {ticks} ticks");
    let rig = rig_at(&s, &path, TASK_POSE_RAD).expect("opens");
    assert_eq!(
        conformance::start_move_settles(rig, target).expect("settles"),
        0,
        "a rig opened at the pose (the stand-in holds its arms there) needs no move"
    );
}

#[test]
fn a_rig_error_stops_the_loop_on_its_tick() {
    let _g = serial();
    let (path, s) = standin();
    let rig = rig_at(&s, &path, TASK_POSE_RAD).expect("opens");
    let at = s.frame() + 200;
    s.inject(1, at, Injection::CommLoss);
    let k = conformance::errors_surface(rig, 5000).expect("surfaces");
    // the loop stopped, and the rig shut down, right after the frame that lost the device
    assert!(k > 0, "stopped at loop tick {k}");
    assert!(
        s.frame() < at + 100,
        "frame {} for a loss at {at}",
        s.frame()
    );
}

#[test]
fn a_torque_rig_reports_its_limits() {
    let _g = serial();
    let (path, s) = standin();
    let rig = rig_at(&s, &path, TASK_POSE_RAD).expect("opens");
    assert_eq!(rig.torque_limit_nm(), safety().torque_limit_nm);
}

/// Amplitude and phase of `x` at `freq_hz` over whole periods \[rad, rad\].
fn harmonic(x: &[f64], freq_hz: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * freq_hz * control::CONTROL_PERIOD_S;
    let (mut c, mut s) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        c += v * (w * k as f64).cos();
        s += v * (w * k as f64).sin();
    }
    let n = x.len() as f64;
    ((2.0 / n) * c.hypot(s), s.atan2(c))
}

/// The slave loop's response on joint 1 to a sine command: amplitude ratio and phase
/// difference (command − response, as `harmonic` measures it) \[rad\] at `freq_hz`,
/// from the second and third of three periods.
fn sine_response<R: Rig>(rig: R, freq_hz: f64) -> (f64, f64)
where
    R::Error: std::fmt::Debug,
{
    let mut lp = experiments::rigloop::SlaveLoop::new(rig).expect("loop");
    let period = (1.0 / freq_hz / control::CONTROL_PERIOD_S).round() as usize;
    let amp = 0.05;
    let w = 2.0 * std::f64::consts::PI * freq_hz;
    let (mut cmd, mut resp) = (Vec::new(), Vec::new());
    for k in 0..3 * period {
        let t = k as f64 * control::CONTROL_PERIOD_S;
        let mut c = control::JointState {
            theta_rad: TASK_POSE_RAD,
            ..Default::default()
        };
        c.theta_rad[0] += amp * (w * t).sin();
        c.omega_rad_s[0] = amp * w * (w * t).cos();
        let tick = lp.tick(&c).expect("tick");
        if k >= period {
            cmd.push(c.theta_rad[0] - TASK_POSE_RAD[0]);
            resp.push(tick.response.slave.theta_rad[0] - TASK_POSE_RAD[0]);
        }
    }
    let (a_cmd, p_cmd) = harmonic(&cmd, freq_hz);
    let (a_resp, p_resp) = harmonic(&resp, freq_hz);
    (a_resp / a_cmd, p_cmd - p_resp)
}

#[test]
fn the_slave_loop_follows_a_sine_over_the_touch_rig_as_on_the_simulation() {
    let _g = serial();
    let (path, s) = standin();
    s.set_period_us(2000);
    for freq_hz in [1.0, 4.0] {
        let pose = Pair {
            master: TASK_POSE_RAD,
            slave: TASK_POSE_RAD,
        };
        let (g_sim, lag_sim) = sine_response(sim::SimRig::shipped(pose, 0).expect("sim"), freq_hz);
        let tick_rad = 2.0 * std::f64::consts::PI * freq_hz * control::CONTROL_PERIOD_S;
        let (g_touch, lag_touch) = again_on_missed_ticks("sine", |monitors| {
            let rig = watched(&s, &path, TASK_POSE_RAD, monitors)?;
            let (g, lag) = sine_response(rig, freq_hz);
            // the gain as on the simulation, and the Touch rig's one extra tick of
            // delay in the phase, not much more
            anyhow::ensure!(
                (g / g_sim - 1.0).abs() < 0.1,
                "{freq_hz} Hz: gain {g} over the Touch rig against {g_sim} on the simulation"
            );
            anyhow::ensure!(
                (lag - lag_sim).abs() < 3.0 * tick_rad,
                "{freq_hz} Hz: phase {lag} over the Touch rig against {lag_sim}"
            );
            Ok((g, lag))
        });
        println!(
            "{freq_hz} Hz: gain {g_sim:.3} (sim) {g_touch:.3} (touch), phase {lag_sim:.3} {lag_touch:.3} rad; \
             one tick of delay is {tick_rad:.3} rad"
        );
    }
}
