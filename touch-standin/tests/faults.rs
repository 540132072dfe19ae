//! `hardware::TouchRig` over the stand-in HD library: start-up, shutdown order, and
//! fault injection. Each fault test asserts what reached the motors (never above the
//! limits, never NaN) and how many servo ticks passed until the safe state.

mod common;

use common::*;
use control::{Pair, Rig};
use hardware::standin::{trace, Injection};
use hardware::{codes, Device, TouchError, TouchRig, TripCause, WatchdogMode};

const SLAVE: u32 = 1;
const MASTER: u32 = 0;

/// Motors never above the limits and never NaN over the whole session.
fn assert_within_limits(s: &hardware::standin::StandIn, limit_nm: [f64; 3]) {
    for arm in [MASTER, SLAVE] {
        let max = s.max_torque_mnm(arm);
        for j in 0..3 {
            assert!(
                max[j].is_finite() && max[j] <= limit_nm[j] * 1000.0 + 1e-9,
                "arm {arm} joint {j}: {} mN·m reached the motor, limit {}",
                max[j],
                limit_nm[j] * 1000.0
            );
        }
    }
}

/// Servo ticks from `from_frame` to the first frame, at or after it, whose torque is
/// zero on both arms.
fn ticks_to_zero(s: &hardware::standin::StandIn, from_frame: u64) -> u64 {
    let m = s.motor_log(MASTER, from_frame, 1000);
    let sl = s.motor_log(SLAVE, from_frame, 1000);
    m.iter()
        .zip(&sl)
        .position(|(a, b)| zero(a) && zero(b))
        .expect("the motors reached zero torque") as u64
}

fn fault_of(e: TouchError) -> TripCause {
    match e {
        TouchError::Fault { trip } => trip.cause,
        other => panic!("expected a fault, got {other}"),
    }
}

#[test]
fn start_up_checks_calibration_and_shutdown_zeroes_then_stops_unschedules_disables() {
    let _g = serial();
    let (path, s) = standin();
    s.set_calibration(SLAVE, codes::CALIBRATION_NEEDS_UPDATE);
    // a holding watchdog, so that only the shutdown can zero the torque
    let mut safety = safety();
    safety.watchdog = WatchdogMode::Hold { max_ticks: 1000 };
    let mut rig = TouchRig::open(config(&path, safety)).expect("opens over the stand-in");
    let st = s.stats();
    assert_eq!(
        st.calibration_updates, 1,
        "the slave's calibration was updated"
    );
    assert_eq!(st.updates_with_forces_on, 0, "calibrated with forces off");
    let info = rig.device_info();
    let slave = info.slave.expect("slave info");
    assert_eq!(slave.serial, "STANDIN-SLAVE");
    assert_eq!(slave.calibration, hardware::Calibration::Updated);
    assert_eq!(
        info.master.expect("master info").calibration,
        hardware::Calibration::Ok
    );
    run(&mut rig, 300, small()).expect("runs");
    let closed = rig.close();
    let asked = frame_of(&s, closed.stop_after_tick.expect("the servo ran"));
    assert!(
        !zero(&s.motor_log(SLAVE, asked, 1)[0]),
        "torque (held) before the stop"
    );
    // zero torque within one tick: the frame after the last one run when zero was
    // asked for (which may already have been under way), or the next
    let ticks = ticks_to_zero(&s, asked + 1);
    assert!(
        ticks <= 1,
        "zero torque {ticks} ticks after the stop was asked"
    );
    let z = asked + 1 + ticks;
    // then the scheduler stopped, the callback unscheduled, the devices disabled
    let t = s.trace();
    let pos = |code: u64| t.iter().position(|e| e[0] == code).expect("traced");
    let stop = pos(trace::STOP_SCHEDULER);
    let unschedule = pos(trace::UNSCHEDULE);
    let disables: Vec<usize> = (0..t.len())
        .filter(|&i| t[i][0] == trace::DISABLE_DEVICE)
        .collect();
    assert_eq!(disables.len(), 2, "both devices disabled: {t:?}");
    assert!(
        stop < unschedule && unschedule < disables[0],
        "order: {t:?}"
    );
    assert!(
        t[stop][1] >= z,
        "the scheduler stopped after the zero frame"
    );
    assert_clean(&s);
    println!("shutdown: zero torque {ticks} tick(s) after the frame the stop fell in");
}

#[test]
fn a_configured_ramp_raises_forces_at_the_start_of_a_run() {
    let _g = serial();
    let (path, s) = standin();
    let mut safety = safety();
    safety.ramp_ticks = 50;
    // a missed tick is zero and does not advance the ramp: the non-zero frames are the
    // commanded ones
    safety.watchdog = WatchdogMode::Zero;
    let mut rig = TouchRig::open(config(&path, safety)).expect("opens");
    let first = frame_of(&s, rig.servo_tick() + 1);
    let cmd = Pair {
        master: [0.0; 3],
        slave: [0.1, 0.0, 0.0],
    };
    run(&mut rig, 80, cmd).expect("runs");
    let applied: Vec<f64> = s
        .motor_log(SLAVE, first, 200)
        .iter()
        .map(|t| t[0])
        .filter(|x| *x != 0.0)
        .collect();
    for (k, x) in applied.iter().take(50).enumerate() {
        let want = 100.0 * (k + 1) as f64 / 50.0;
        assert!(
            (x - want).abs() < 1e-9,
            "commanded tick {k}: {x} mN·m, ramp {want}"
        );
    }
    assert!(applied[50..].iter().all(|x| (x - 100.0).abs() < 1e-9));
    drop(rig);
    assert_clean(&s);
}

/// Opens a rig, runs 200 ticks of a small command and then sends nothing for 300 ms;
/// returns the rig and `last`, the servo tick read just after the last command. `last`
/// must be read before the servo runs on: a run in which this machine held the test's
/// thread up between its last command and that read (the tick before `last + 1` already
/// one without a command, at zero) is run again, up to five times.
fn stall_after_a_run(
    path: &std::path::Path,
    s: &hardware::standin::StandIn,
    safety: &hardware::SafetyConfig,
) -> (TouchRig, u64) {
    (0..5)
        .find_map(|_| {
            let mut rig = TouchRig::open(config(path, safety.clone())).expect("opens");
            run(&mut rig, 200, small()).expect("runs");
            let last = rig.servo_tick();
            std::thread::sleep(std::time::Duration::from_millis(300));
            let before = s.motor_log(SLAVE, frame_of(s, last + 1) - 1, 1);
            before
                .first()
                .is_some_and(|t| !zero(t))
                .then_some((rig, last))
        })
        .expect("a run the machine did not delay")
}

#[test]
fn a_control_stall_commands_zero_from_the_first_missed_tick_and_stops_the_run() {
    let _g = serial();
    let (path, s) = standin();
    let mut safety = safety();
    safety.watchdog = WatchdogMode::Zero;
    let (mut rig, last) = stall_after_a_run(&path, &s, &safety);
    rig.read_angles()
        .expect("a read after a stall is no error yet");
    let err = rig
        .apply_torques(&small())
        .expect_err("a 300 ms stall stops the run");
    assert!(matches!(fault_of(err), TripCause::Stalled { late_ticks } if late_ticks > 100));
    let first_missed = frame_of(&s, last + 1);
    let ticks = ticks_to_zero(&s, first_missed);
    assert_eq!(ticks, 0, "zero torque from the first missed tick");
    let after = s.motor_log(SLAVE, first_missed, 100);
    assert!(after.iter().all(zero), "zero for the whole stall");
    assert!(rig.read_angles().is_err(), "a stopped rig stays stopped");
    drop(rig);
    assert_within_limits(&s, torque_limit_nm());
    assert_clean(&s);
    println!("control stall: zero torque {ticks} ticks after the first missed tick");
}

#[test]
fn the_hold_watchdog_holds_the_last_torque_for_its_ticks_then_zero() {
    let _g = serial();
    let (path, s) = standin();
    let mut safety = safety();
    safety.watchdog = WatchdogMode::Hold { max_ticks: 5 };
    let (mut rig, last) = stall_after_a_run(&path, &s, &safety);
    assert!(rig.apply_torques(&small()).is_err());
    let f = frame_of(&s, last);
    let log = s.motor_log(SLAVE, f, 10);
    for (k, t) in log.iter().enumerate() {
        if k <= 5 {
            assert_eq!(*t, log[0], "frame {k} after the last command holds it");
        } else {
            assert!(zero(t), "frame {k}: zero after the hold");
        }
    }
    drop(rig);
    assert_clean(&s);
}

#[test]
fn a_short_miss_commands_zero_and_the_run_goes_on() {
    let _g = serial();
    let (path, s) = standin();
    let mut safety = safety();
    safety.watchdog = WatchdogMode::Zero;
    let mut rig = TouchRig::open(config(&path, safety)).expect("opens");
    run(&mut rig, 150, small()).expect("runs");
    let before = rig.monitor().missed_ticks();
    let last = rig.servo_tick();
    std::thread::sleep(std::time::Duration::from_millis(5));
    run(&mut rig, 50, small()).expect("a 5 ms miss does not stop the run");
    let missed = rig.monitor().missed_ticks() - before;
    assert!(missed >= 3, "{missed} missed ticks counted");
    let log = rig.close();
    assert!(log.trips.iter().any(|t| t.cause == TripCause::MissedTick));
    assert_eq!(ticks_to_zero(&s, frame_of(&s, last + 1)), 0);
    assert_within_limits(&s, torque_limit_nm());
    assert_clean(&s);
}

#[test]
fn a_run_that_keeps_missing_stops() {
    let _g = serial();
    let (path, s) = standin();
    let mut safety = safety();
    safety.max_missed_in_window = 12;
    safety.watchdog = WatchdogMode::Zero;
    let mut rig = TouchRig::open(config(&path, safety)).expect("opens");
    let mut result = Ok(());
    for _ in 0..50 {
        std::thread::sleep(std::time::Duration::from_millis(3));
        result = run(&mut rig, 5, small());
        if result.is_err() {
            break;
        }
    }
    let cause = fault_of(result.expect_err("a run that keeps missing stops"));
    assert!(
        matches!(cause, TripCause::KeepsMissing { missed, window: 1000 } if missed > 12),
        "{cause}"
    );
    drop(rig);
    assert_within_limits(&s, torque_limit_nm());
    assert_clean(&s);
}

#[test]
fn an_encoder_jump_trips_the_speed_limit_and_zeroes_torque_in_its_own_tick() {
    let _g = serial();
    let (path, s) = standin();
    let mut rig = TouchRig::open(config(&path, safety())).expect("opens");
    run(&mut rig, 150, small()).expect("runs");
    let at = inject_soon(
        &s,
        SLAVE,
        Injection::EncoderJump {
            joint: 1,
            rad: 0.05,
        },
    );
    let err = run(&mut rig, 2000, small()).expect_err("the jump stops the run");
    match fault_of(err) {
        TripCause::Overspeed {
            arm,
            joint,
            speed_rad_s,
        } => {
            assert_eq!((arm, joint), (hardware::Arm::Slave, 1));
            assert!(speed_rad_s > 40.0, "{speed_rad_s}");
        }
        other => panic!("expected an overspeed, got {other}"),
    }
    assert!(!zero(&s.motor_log(SLAVE, at - 1, 1)[0]));
    let ticks = ticks_to_zero(&s, at);
    assert_eq!(ticks, 0, "zero torque in the tick that saw the jump");
    drop(rig);
    assert_within_limits(&s, torque_limit_nm());
    assert_clean(&s);
    println!("encoder jump: zero torque {ticks} ticks after it");
}

#[test]
fn an_exceeded_max_force_error_latches_a_fault_and_stops_cleanly() {
    let _g = serial();
    let (path, s) = standin();
    let mut rig = TouchRig::open(config(&path, safety())).expect("opens");
    run(&mut rig, 150, small()).expect("runs");
    let at = inject_soon(
        &s,
        MASTER,
        Injection::Error {
            code: codes::EXCEEDED_MAX_FORCE,
        },
    );
    let err = run(&mut rig, 2000, small()).expect_err("the force error stops the run");
    assert_eq!(
        fault_of(err.clone()),
        TripCause::DeviceForceError {
            arm: hardware::Arm::Master,
            code: codes::EXCEEDED_MAX_FORCE
        }
    );
    assert!(err.to_string().contains("HD_EXCEEDED_MAX_FORCE"), "{err}");
    let ticks = ticks_to_zero(&s, at);
    assert_eq!(ticks, 0, "zero torque in the tick that saw the error");
    assert!(s.motor_log(SLAVE, at, 50).iter().all(zero));
    assert!(rig.trips().iter().any(|t| t.cause.is_fault()));
    drop(rig);
    assert_clean(&s);
    println!("exceeded max force: zero torque {ticks} ticks after it");
}

#[test]
fn a_torque_the_device_rejects_raises_its_force_error_and_the_next_tick_is_zero() {
    let _g = serial();
    let (path, s) = standin();
    // a misconfigured limit above what the (stand-in) device takes
    let mut safety = safety();
    safety.torque_limit_nm = [2.0; 3];
    safety.watchdog = WatchdogMode::Zero;
    let mut rig = TouchRig::open(config(&path, safety)).expect("opens");
    run(&mut rig, 20, small()).expect("runs");
    let big = Pair {
        master: [0.0; 3],
        slave: [1.5, 0.0, 0.0],
    };
    let at = frame_of(&s, rig.servo_tick() + 1);
    let err = run(&mut rig, 20, big).expect_err("the device's own limit trips");
    assert!(matches!(
        fault_of(err),
        TripCause::DeviceForceError { code, .. } if code == codes::EXCEEDED_MAX_FORCE
    ));
    // the device output nothing in the rejected frame; the rig commands zero from the next
    let log = s.motor_log(SLAVE, at, 20);
    assert!(log.iter().all(zero), "{log:?}");
    drop(rig);
    assert_clean(&s);
}

#[test]
fn a_communication_error_stops_the_callback_at_once() {
    let _g = serial();
    let (path, s) = standin();
    let mut rig = TouchRig::open(config(&path, safety())).expect("opens");
    run(&mut rig, 150, small()).expect("runs");
    let at = inject_soon(&s, SLAVE, Injection::CommLoss);
    let err = run(&mut rig, 2000, small()).expect_err("the comm error stops the run");
    assert_eq!(
        fault_of(err),
        TripCause::DeviceError {
            arm: hardware::Arm::Slave,
            code: codes::COMM_ERROR
        }
    );
    let ticks = ticks_to_zero(&s, at);
    assert_eq!(ticks, 0);
    // the callback returned DONE: it ran no more after the error's frame
    let m = s.motor_log(MASTER, at, 50);
    assert!(m.iter().all(zero));
    drop(rig);
    assert_clean(&s);
    println!("communication error: zero torque {ticks} ticks after it");
}

#[test]
fn a_nan_command_never_reaches_the_motors_and_stops_the_run() {
    let _g = serial();
    let (path, s) = standin();
    let mut safety = safety();
    safety.watchdog = WatchdogMode::Zero;
    let mut rig = TouchRig::open(config(&path, safety)).expect("opens");
    run(&mut rig, 150, small()).expect("runs");
    let last = rig.servo_tick();
    let mut nan = small();
    nan.slave[2] = f64::NAN;
    let err = rig.apply_torques(&nan).expect_err("NaN stops the run");
    assert_eq!(
        fault_of(err),
        TripCause::NonFiniteCommand {
            arm: hardware::Arm::Slave,
            joint: 2
        }
    );
    let mut inf = small();
    inf.master[0] = f64::INFINITY;
    assert!(rig.apply_torques(&inf).is_err());
    let ticks = ticks_to_zero(&s, frame_of(&s, last + 1));
    assert!(ticks <= 1, "zero within one tick, got {ticks}");
    drop(rig);
    assert_within_limits(&s, torque_limit_nm());
    assert_clean(&s);
    println!("NaN command: zero torque {ticks} ticks after it was due");
}

#[test]
fn sustained_saturation_is_clamped_at_the_limits_and_logged() {
    let _g = serial();
    let (path, s) = standin();
    let limit = torque_limit_nm();
    // zero on a missed tick: a long hold of a saturated torque would be a real push
    let mut safety = safety();
    safety.watchdog = WatchdogMode::Zero;
    // ten times the limits, the sign flipping every tick: saturated commands while the
    // arms barely move. A run this machine's load disturbed proves nothing about
    // saturation: one it stalled (a thread held up for 100 ms), or one that stopped after
    // the servo ran half again as many ticks as the control side sent (the arms then
    // hang on zero torque between commands, fall and can trip the speed limit), or one
    // that faulted after the control side missed a tick (the watchdog's zero breaks the
    // alternation: two pushes of one sign in a row can trip the speed limit), is run
    // again, at most five times.
    let (r, trips, _) = (0..5)
        .map(|_| {
            let mut rig = TouchRig::open(config(&path, safety.clone())).expect("opens");
            let start = rig.servo_tick();
            let mut r = Ok(());
            let mut sent = 0u64;
            for k in 0..600 {
                sent += 1;
                let sign = if k % 2 == 0 { 10.0 } else { -10.0 };
                let beyond = Pair {
                    master: limit.map(|l| -sign * l),
                    slave: limit.map(|l| sign * l),
                };
                r = rig.read_angles().and_then(|_| rig.apply_torques(&beyond));
                if r.is_err() {
                    break;
                }
            }
            let delayed = rig.servo_tick().saturating_sub(start) > sent + sent / 2
                || rig.monitor().missed_ticks() > 0;
            (r, rig.trips().to_vec(), delayed)
        })
        .find(|(r, _, delayed)| match r {
            Err(TouchError::Fault { trip }) => {
                !(*delayed
                    || matches!(
                        trip.cause,
                        TripCause::Stalled { .. } | TripCause::KeepsMissing { .. }
                    ))
            }
            _ => true,
        })
        .expect("a run the machine did not stall");
    assert!(r.is_ok(), "saturation alone does not stop the run: {r:?}");
    assert_within_limits(&s, limit);
    let max = s.max_torque_mnm(SLAVE);
    assert!(
        (0..3).any(|j| (max[j] - limit[j] * 1000.0).abs() < 1e-9),
        "the limit itself was reached: {max:?}"
    );
    assert!(
        trips
            .iter()
            .any(|t| matches!(t.cause, TripCause::Clamped { .. })),
        "clamping logged: {trips:?} ({r:?})"
    );
    assert_clean(&s);
}

#[test]
fn beyond_a_soft_joint_limit_only_torque_back_in_passes() {
    let _g = serial();
    let (path, s) = standin();
    let mut safety = safety();
    // the slave's first joint starts at 0.0, beyond a range that ends at -0.01
    safety.joint_range_rad[0] = [-0.5, -0.01];
    let mut rig = TouchRig::open(config(&path, safety)).expect("opens");
    let out = Pair {
        master: [0.0; 3],
        slave: [0.05, 0.0, 0.0],
    };
    let start = frame_of(&s, rig.servo_tick() + 1);
    run(&mut rig, 20, out).expect("runs");
    assert!(
        s.motor_log(SLAVE, start, 20).iter().all(|t| t[0] == 0.0),
        "outward torque cut"
    );
    assert!(rig
        .trips()
        .iter()
        .any(|t| matches!(t.cause, TripCause::SoftLimit { joint: 0, .. })));
    let back = Pair {
        master: [0.0; 3],
        slave: [-0.05, 0.0, 0.0],
    };
    let start = frame_of(&s, rig.servo_tick() + 1);
    run(&mut rig, 20, back).expect("runs");
    let back_log: Vec<f64> = s
        .motor_log(SLAVE, start, 40)
        .iter()
        .map(|t| t[0])
        .filter(|x| *x != 0.0)
        .collect();
    assert!(back_log.len() >= 10, "{back_log:?}");
    assert!(
        back_log.iter().all(|x| (x + 50.0).abs() < 1e-9),
        "torque back in passes: {back_log:?}"
    );
    drop(rig);
    assert_clean(&s);
}

#[test]
fn the_slave_alone_runs_with_a_virtual_master() {
    let _g = serial();
    let (path, s) = standin();
    let hold = [0.1, 0.3, 0.8];
    let mut cfg = config(&path, safety());
    cfg.master = Device::Absent { angles_rad: hold };
    cfg.slave = Device::Default;
    let mut rig = TouchRig::open(cfg).expect("opens the slave alone");
    run(&mut rig, 100, small()).expect("runs");
    assert_eq!(rig.read_angles().expect("reads").master, hold);
    assert!(rig.device_info().master.is_none());
    drop(rig);
    assert_eq!(
        s.max_torque_mnm(MASTER),
        [0.0; 3],
        "no torque to an absent arm"
    );
    assert!(s.max_torque_mnm(SLAVE)[1] > 0.0);
    assert_clean(&s);
}

#[test]
fn a_missing_device_or_an_uncalibrated_one_is_one_clear_line_and_cleans_up() {
    let _g = serial();
    let (path, s) = standin();
    let mut cfg = config(&path, safety());
    cfg.slave = Device::Named("left".into());
    let err = TouchRig::open(cfg).expect_err("no device named left");
    let msg = err.to_string();
    assert!(matches!(err, TouchError::DeviceNotFound { .. }));
    assert!(!msg.contains('\n'), "{msg}");
    for needle in ["\"left\"", "Touch_Setup", "dialout", "driver"] {
        assert!(msg.contains(needle), "{msg} names {needle}");
    }
    s.set_calibration(MASTER, codes::CALIBRATION_NEEDS_MANUAL_INPUT);
    let err = TouchRig::open(config(&path, safety())).expect_err("needs the inkwell");
    assert!(err.to_string().contains("inkwell"), "{err}");
    s.reset();
    let rig = TouchRig::open(config(&path, safety())).expect("opens after both");
    assert!(matches!(
        TouchRig::open(config(&path, safety())),
        Err(TouchError::AlreadyOpen)
    ));
    drop(rig);
    assert_clean(&s);
}
