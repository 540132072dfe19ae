//! The stand-in's devices: two simulated Touch arms (`sim::SimRig`) behind the HD
//! API's rules — handles, the current device, frames that snapshot the encoders and
//! zero the forces, capabilities, the error stack, calibration — plus the fault
//! injections and the logs a test reads. Plain safe Rust; `api` holds the exports.

use std::thread::ThreadId;

use control::{Pair, Rig};
use sim::{SimRig, Simulated};

/// HD constants the stand-in answers to (values of the SDK's `hdDefines.h`).
pub(crate) mod hd {
    pub const SUCCESS: u32 = 0;
    pub const INVALID_ENUM: u32 = 0x100;
    pub const INVALID_VALUE: u32 = 0x101;
    pub const INVALID_OPERATION: u32 = 0x102;
    pub const BAD_HANDLE: u32 = 0x104;
    pub const EXCEEDED_MAX_FORCE: u32 = 0x201;
    pub const DEVICE_FAULT: u32 = 0x300;
    pub const DEVICE_ALREADY_INITIATED: u32 = 0x301;
    pub const COMM_ERROR: u32 = 0x302;
    pub const ILLEGAL_BEGIN: u32 = 0x400;
    pub const ILLEGAL_END: u32 = 0x401;
    pub const FRAME_ERROR: u32 = 0x402;
    pub const SCHEDULER_FULL: u32 = 0x501;

    pub const CURRENT_JOINT_ANGLES: u32 = 0x2100;
    pub const CURRENT_GIMBAL_ANGLES: u32 = 0x2150;
    pub const CURRENT_JOINT_TORQUE: u32 = 0x2703;
    pub const NOMINAL_MAX_FORCE: u32 = 0x2603;
    pub const NOMINAL_MAX_CONTINUOUS_FORCE: u32 = 0x2604;
    pub const UPDATE_RATE: u32 = 0x2600;
    pub const INSTANTANEOUS_UPDATE_RATE: u32 = 0x2601;
    pub const CALIBRATION_STYLE: u32 = 0x2555;
    pub const DEVICE_MODEL_TYPE: u32 = 0x2501;
    pub const DEVICE_VENDOR: u32 = 0x2503;
    pub const DEVICE_SERIAL_NUMBER: u32 = 0x2504;

    pub const FORCE_OUTPUT: u32 = 0x4000;
    pub const MAX_FORCE_CLAMPING: u32 = 0x4001;
    pub const FORCE_RAMPING: u32 = 0x4002;

    pub const CALIBRATION_OK: u32 = 0x5000;
    pub const CALIBRATION_NEEDS_UPDATE: u32 = 0x5001;
    pub const CALIBRATION_INKWELL: i32 = 4;

    pub const INVALID_HANDLE: u32 = 0xFFFF_FFFF;
}

/// `HDErrorInfo`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ErrorInfo {
    pub error_code: u32,
    pub internal_error_code: i32,
    pub hhd: u32,
}

/// The device names the stand-in knows (Touch Setup names); `HD_DEFAULT_DEVICE` is the
/// slave. Handles are the indices.
pub(crate) const NAMES: [&str; 2] = ["master", "slave"];
const DEFAULT_DEVICE: usize = 1;

/// A joint torque above this \[mN·m\] makes the stand-in raise
/// `HD_EXCEEDED_MAX_FORCE` and output nothing that frame (the stand-in's own figure,
/// well above the Touch's motor limits, not a fact of the device).
pub(crate) const MAX_JOINT_TORQUE_MNM: f64 = 1000.0;

/// Frames of the motor log kept (a ring).
pub(crate) const LOG_FRAMES: usize = 1 << 15;

/// Entries of the call trace kept.
const TRACE_LEN: usize = 256;

/// Codes of the call trace, `[code, frame, arg]`: those its readers decode.
pub(crate) use hardware::standin::trace;

/// What a test sets before opening (kept across opens until `standin_reset`).
#[derive(Debug, Clone)]
pub(crate) struct Config {
    /// Where each arm starts \[rad\], master then slave.
    pub start_pose: [[f64; 3]; 2],
    /// The arms rest clamped at their start pose until the first frame that commands a
    /// torque (an arm in a fixture); off: they fall under gravity from the start.
    pub hold: bool,
    /// What `hdCheckCalibration` says per arm until `hdUpdateCalibration`.
    pub calibration: [u32; 2],
    /// `HD_CALIBRATION_STYLE`.
    pub calibration_style: i32,
    /// A hand holding the master's stylus (see [`Hand`]); none by default.
    pub hand: Option<Hand>,
}

/// The environment variable that puts a hand on the stand-in's master for a process
/// that loads it (`hold`: the hand keeps the stylus where the arm started), for the
/// commands a person drives (`collect`, `teleop`).
pub(crate) const HAND_ENV: &str = "SIMBENCH_STANDIN_HAND";

/// A person's hand holding the master's stylus still: a spring and damper at the
/// master's tool point about where it was when the arms were released (the stiffness
/// and damping of `simbench teleop`'s scripted hand), applied as a force on the arm,
/// not through its motors. It anchors the bilateral pair, which eq. (3) controls only
/// in the difference of the positions, so nothing lets the two arms fall together.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hand {
    /// Stiffness \[N/m\].
    pub stiffness_n_per_m: f64,
    /// Damping \[N·s/m\].
    pub damping_n_s_per_m: f64,
}

impl Hand {
    /// 200 N/m and 3 N·s/m.
    pub(crate) const HOLD: Self = Self {
        stiffness_n_per_m: 200.0,
        damping_n_s_per_m: 3.0,
    };

    /// The hand named by [`HAND_ENV`]'s value: `None` for unset or empty, an error
    /// naming the value otherwise.
    pub(crate) fn from_env(value: Option<&str>) -> Result<Option<Self>, String> {
        match value.map(str::trim) {
            None | Some("") => Ok(None),
            Some("hold") => Ok(Some(Self::HOLD)),
            Some(other) => Err(format!("{HAND_ENV}={other}: expected `hold` or nothing")),
        }
    }

    /// The force of the hand on the tool point \[N\], with the tool at `p` \[m\]
    /// moving at `v` \[m/s\].
    fn force_n(&self, anchor: &[f64; 3], p: &[f64; 3], v: &[f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| {
            self.stiffness_n_per_m * (anchor[k] - p[k]) - self.damping_n_s_per_m * v[k]
        })
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            start_pose: [[0.0, 0.2, 0.76]; 2],
            hold: true,
            calibration: [hd::CALIBRATION_OK; 2],
            calibration_style: hd::CALIBRATION_INKWELL,
            hand: None,
        }
    }
}

/// A fault to inject at a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Fault {
    /// The encoder of `joint` jumps by `rad` (and stays offset).
    EncoderJump { joint: usize, rad: f64 },
    /// The device raises this HD error at the frame's start.
    Error { code: u32 },
    /// `HD_COMM_ERROR` at the frame's start, and the device answers no more: angles
    /// frozen, torques ignored.
    CommLoss,
}

pub(crate) const INJECT_ENCODER_JUMP: u32 = 1;
pub(crate) const INJECT_ERROR: u32 = 2;
pub(crate) const INJECT_COMM_LOSS: u32 = 3;

#[derive(Debug, Clone, Default)]
struct Dev {
    initialized: bool,
    force_output: bool,
    ramping: bool,
    clamping: bool,
    in_frame: bool,
    dead: bool,
    snapshot: [f64; 3],
    offset: [f64; 3],
    set: [f64; 3],
    committed: Option<[f64; 3]>,
    calibration: u32,
}

/// Counters a test reads (`standin_stats`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Stats {
    /// Device calls from a thread other than the servo thread while it runs.
    pub violations: u64,
    /// Frame misuse: begin twice, end without begin, a set outside a frame, a frame
    /// left open at the tick's end.
    pub frame_errors: u64,
    /// Calibration updates, and those done with force output on.
    pub calibration_updates: u64,
    pub updates_with_forces_on: u64,
    /// Non-finite torques that reached `hdSetDoublev`.
    pub nonfinite_torques: u64,
}

/// Both devices and their simulated arms.
pub(crate) struct World {
    pub config: Config,
    sim: Option<SimRig>,
    encoders: [[f64; 3]; 2],
    devices: [Dev; 2],
    current: Option<usize>,
    errors: Vec<ErrorInfo>,
    pub frame: u64,
    injections: Vec<(u64, usize, Fault)>,
    log: [Vec<[f64; 3]>; 2],
    max_abs_mnm: [[f64; 3]; 2],
    pub stats: Stats,
    trace: Vec<[u64; 3]>,
    held: bool,
    /// The session's hand: the configuration's, or the one [`HAND_ENV`] names.
    hand: Option<Hand>,
    /// The hand's anchor and the tool point a tick ago \[m\], from the release on.
    hand_at: Option<([f64; 3], [f64; 3])>,
    pub running: bool,
    pub servo_thread: Option<ThreadId>,
    async_ran: bool,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("frame", &self.frame)
            .finish_non_exhaustive()
    }
}

impl World {
    pub(crate) fn new() -> Self {
        Self {
            config: Config::default(),
            sim: None,
            encoders: [[0.0; 3]; 2],
            devices: Default::default(),
            current: None,
            errors: Vec::new(),
            frame: 0,
            injections: Vec::new(),
            log: [vec![[0.0; 3]; LOG_FRAMES], vec![[0.0; 3]; LOG_FRAMES]],
            max_abs_mnm: [[0.0; 3]; 2],
            stats: Stats::default(),
            trace: Vec::new(),
            held: true,
            hand: None,
            hand_at: None,
            running: false,
            servo_thread: None,
            async_ran: false,
        }
    }

    /// Counts a device call from a thread other than the servo thread while it runs.
    fn check_thread(&mut self) {
        if self.running && self.servo_thread != Some(std::thread::current().id()) {
            self.stats.violations += 1;
        }
    }

    pub(crate) fn push_error(&mut self, code: u32, hhd: Option<usize>) {
        let hhd = hhd
            .or(self.current)
            .map_or(hd::INVALID_HANDLE, |h| h as u32);
        self.errors.push(ErrorInfo {
            error_code: code,
            internal_error_code: 0,
            hhd,
        });
    }

    pub(crate) fn trace(&mut self, code: u64, arg: u64) {
        if self.trace.len() < TRACE_LEN {
            self.trace.push([code, self.frame, arg]);
        }
    }

    pub(crate) fn trace_entries(&self) -> &[[u64; 3]] {
        &self.trace
    }

    pub(crate) fn async_ran(&mut self) {
        if !self.async_ran {
            self.async_ran = true;
            self.trace(trace::ASYNC_FIRST_RUN, 0);
        }
    }

    fn handle(&mut self, h: u32) -> Option<usize> {
        let i = h as usize;
        if i < 2 && self.devices[i].initialized {
            Some(i)
        } else {
            self.push_error(hd::BAD_HANDLE, None);
            None
        }
    }

    fn current(&mut self) -> Option<usize> {
        let c = self.current.filter(|&i| self.devices[i].initialized);
        if c.is_none() {
            self.push_error(hd::BAD_HANDLE, None);
        }
        c
    }

    /// `hdInitDevice`: `None` is `HD_DEFAULT_DEVICE`.
    pub(crate) fn init_device(&mut self, name: Option<&str>) -> u32 {
        self.check_thread();
        let index = match name {
            None | Some("Default Device") | Some("") => Some(DEFAULT_DEVICE),
            Some(n) => NAMES.iter().position(|x| *x == n),
        };
        let Some(i) = index else {
            self.push_error(hd::DEVICE_FAULT, None);
            return hd::INVALID_HANDLE;
        };
        if self.devices[i].initialized {
            self.push_error(hd::DEVICE_ALREADY_INITIATED, Some(i));
            return hd::INVALID_HANDLE;
        }
        if self.devices.iter().all(|d| !d.initialized) {
            // the first device of a session: fresh arms, fresh logs
            match Hand::from_env(std::env::var(HAND_ENV).ok().as_deref()) {
                Ok(hand) => self.hand = self.config.hand.or(hand),
                Err(e) => {
                    eprintln!("touch-standin: {e}");
                    self.push_error(hd::DEVICE_FAULT, None);
                    return hd::INVALID_HANDLE;
                }
            }
            let pose = self.config.start_pose;
            match SimRig::shipped(
                Pair {
                    master: pose[0],
                    slave: pose[1],
                },
                0,
            ) {
                Ok(mut rig) => {
                    let a = rig.read_angles().unwrap_or_else(|e| match e {});
                    self.encoders = [a.master, a.slave];
                    self.sim = Some(rig);
                }
                Err(e) => {
                    eprintln!("touch-standin: cannot build the simulated arms: {e}");
                    self.push_error(hd::DEVICE_FAULT, None);
                    return hd::INVALID_HANDLE;
                }
            }
            self.frame = 0;
            self.errors.clear();
            self.injections.clear();
            self.trace.clear();
            self.stats = Stats::default();
            self.max_abs_mnm = [[0.0; 3]; 2];
            for l in &mut self.log {
                l.iter_mut().for_each(|x| *x = [0.0; 3]);
            }
            self.held = self.config.hold;
            self.hand_at = None;
            self.async_ran = false;
        }
        self.devices[i] = Dev {
            initialized: true,
            calibration: self.config.calibration[i],
            snapshot: self.encoders[i],
            ..Dev::default()
        };
        self.current = Some(i);
        self.trace(trace::INIT_DEVICE, i as u64);
        i as u32
    }

    pub(crate) fn make_current(&mut self, h: u32) {
        self.check_thread();
        if let Some(i) = self.handle(h) {
            self.current = Some(i);
        }
    }

    pub(crate) fn current_device(&self) -> u32 {
        self.current.map_or(hd::INVALID_HANDLE, |i| i as u32)
    }

    pub(crate) fn disable_device(&mut self, h: u32) {
        self.check_thread();
        let Some(i) = self.handle(h) else { return };
        self.trace(trace::DISABLE_DEVICE, i as u64);
        self.devices[i] = Dev::default();
        if self.current == Some(i) {
            self.current = None;
        }
        if self.devices.iter().all(|d| !d.initialized) {
            self.sim = None;
        }
    }

    pub(crate) fn begin_frame(&mut self, h: u32) {
        self.check_thread();
        let Some(i) = self.handle(h) else { return };
        self.current = Some(i);
        // faults due at this frame
        let frame = self.frame;
        let due: Vec<Fault> = self
            .injections
            .iter()
            .filter(|(at, arm, _)| *at == frame && *arm == i)
            .map(|(_, _, f)| *f)
            .collect();
        for fault in due {
            match fault {
                Fault::EncoderJump { joint, rad } => {
                    if let Some(o) = self.devices[i].offset.get_mut(joint) {
                        *o += rad;
                    }
                }
                Fault::Error { code } => self.push_error(code, Some(i)),
                Fault::CommLoss => {
                    self.devices[i].dead = true;
                    self.push_error(hd::COMM_ERROR, Some(i));
                }
            }
        }
        let d = &mut self.devices[i];
        if d.in_frame {
            self.stats.frame_errors += 1;
            self.push_error(hd::ILLEGAL_BEGIN, Some(i));
            return;
        }
        d.in_frame = true;
        d.set = [0.0; 3];
        if !d.dead {
            let e = self.encoders[i];
            d.snapshot = std::array::from_fn(|j| e[j] + d.offset[j]);
        }
    }

    pub(crate) fn end_frame(&mut self, h: u32) {
        self.check_thread();
        let Some(i) = self.handle(h) else { return };
        let d = &mut self.devices[i];
        if !d.in_frame {
            self.stats.frame_errors += 1;
            self.push_error(hd::ILLEGAL_END, Some(i));
            return;
        }
        d.in_frame = false;
        if d.dead || !d.force_output {
            d.committed = Some([0.0; 3]);
            return;
        }
        let set = d.set;
        if set.iter().any(|t| t.abs() > MAX_JOINT_TORQUE_MNM) {
            d.committed = Some([0.0; 3]);
            self.push_error(hd::EXCEEDED_MAX_FORCE, Some(i));
        } else {
            d.committed = Some(set);
        }
    }

    pub(crate) fn get_error(&mut self) -> ErrorInfo {
        self.errors.pop().unwrap_or_default()
    }

    pub(crate) fn enable(&mut self, cap: u32, on: bool) {
        self.check_thread();
        let Some(i) = self.current() else { return };
        let d = &mut self.devices[i];
        match cap {
            hd::FORCE_OUTPUT => d.force_output = on,
            hd::FORCE_RAMPING => d.ramping = on,
            hd::MAX_FORCE_CLAMPING => d.clamping = on,
            _ => self.push_error(hd::INVALID_ENUM, Some(i)),
        }
    }

    pub(crate) fn is_enabled(&mut self, cap: u32) -> bool {
        self.check_thread();
        let Some(i) = self.current() else {
            return false;
        };
        let d = &self.devices[i];
        match cap {
            hd::FORCE_OUTPUT => d.force_output,
            hd::FORCE_RAMPING => d.ramping,
            hd::MAX_FORCE_CLAMPING => d.clamping,
            _ => {
                self.push_error(hd::INVALID_ENUM, Some(i));
                false
            }
        }
    }

    /// `hdGetDoublev`: the values, or `None` (an error pushed).
    pub(crate) fn get_doubles(&mut self, param: u32) -> Option<Vec<f64>> {
        self.check_thread();
        let i = self.current()?;
        let d = &self.devices[i];
        Some(match param {
            hd::CURRENT_JOINT_ANGLES => d.snapshot.to_vec(),
            hd::CURRENT_GIMBAL_ANGLES => vec![0.0; 3],
            hd::CURRENT_JOINT_TORQUE => d.set.to_vec(),
            hd::NOMINAL_MAX_FORCE => vec![3.3],
            hd::NOMINAL_MAX_CONTINUOUS_FORCE => vec![0.88],
            hd::UPDATE_RATE | hd::INSTANTANEOUS_UPDATE_RATE => vec![1000.0],
            _ => {
                self.push_error(hd::INVALID_ENUM, Some(i));
                return None;
            }
        })
    }

    /// `hdSetDoublev` of the joint torque \[mN·m\], inside a frame of the current
    /// device.
    pub(crate) fn set_doubles(&mut self, param: u32, values: [f64; 3]) {
        self.check_thread();
        let Some(i) = self.current() else { return };
        if param != hd::CURRENT_JOINT_TORQUE {
            self.push_error(hd::INVALID_ENUM, Some(i));
            return;
        }
        if !self.devices[i].in_frame {
            self.stats.frame_errors += 1;
            self.push_error(hd::FRAME_ERROR, Some(i));
            return;
        }
        if values.iter().any(|x| !x.is_finite()) {
            self.stats.nonfinite_torques += 1;
        }
        self.devices[i].set = values;
    }

    /// Whether `param` is one `hdSetDoublev` takes three values of.
    pub(crate) fn set_len(param: u32) -> Option<usize> {
        (param == hd::CURRENT_JOINT_TORQUE).then_some(3)
    }

    pub(crate) fn get_integer(&mut self, param: u32) -> Option<i32> {
        self.check_thread();
        let i = self.current()?;
        match param {
            hd::CALIBRATION_STYLE => Some(self.config.calibration_style),
            _ => {
                self.push_error(hd::INVALID_ENUM, Some(i));
                None
            }
        }
    }

    pub(crate) fn get_string(&mut self, param: u32) -> Option<&'static std::ffi::CStr> {
        self.check_thread();
        let i = self.current()?;
        match (param, i) {
            (hd::DEVICE_MODEL_TYPE, _) => Some(c"Touch (simbench stand-in, not a device)"),
            (hd::DEVICE_VENDOR, _) => Some(c"simbench"),
            (hd::DEVICE_SERIAL_NUMBER, 0) => Some(c"STANDIN-MASTER"),
            (hd::DEVICE_SERIAL_NUMBER, _) => Some(c"STANDIN-SLAVE"),
            _ => {
                self.push_error(hd::INVALID_ENUM, Some(i));
                None
            }
        }
    }

    pub(crate) fn check_calibration(&mut self) -> u32 {
        self.check_thread();
        match self.current() {
            Some(i) => self.devices[i].calibration,
            None => hd::CALIBRATION_OK,
        }
    }

    pub(crate) fn update_calibration(&mut self, style: u32) {
        self.check_thread();
        let Some(i) = self.current() else { return };
        if style as i32 & self.config.calibration_style == 0 {
            self.push_error(hd::INVALID_VALUE, Some(i));
            return;
        }
        self.stats.calibration_updates += 1;
        if self.devices[i].force_output {
            self.stats.updates_with_forces_on += 1;
        }
        if self.devices[i].calibration == hd::CALIBRATION_NEEDS_UPDATE {
            self.devices[i].calibration = hd::CALIBRATION_OK;
        }
        self.trace(trace::UPDATE_CALIBRATION, i as u64);
    }

    pub(crate) fn inject(&mut self, arm: usize, at_frame: u64, fault: Fault) {
        self.injections.push((at_frame, arm, fault));
    }

    /// The end of a servo tick: each device's committed torque reaches its motors (zero
    /// without a frame: the forces are zeroed per frame), is logged, and the arms step
    /// 1 ms.
    pub(crate) fn end_tick(&mut self) {
        let f = self.frame;
        let slot = (f as usize) % LOG_FRAMES;
        let mut torque_mnm = [[0.0; 3]; 2];
        for (i, d) in self.devices.iter_mut().enumerate() {
            if d.in_frame {
                d.in_frame = false;
                self.stats.frame_errors += 1;
            }
            torque_mnm[i] = d.committed.take().unwrap_or([0.0; 3]);
            self.log[i][slot] = torque_mnm[i];
            for (m, t) in self.max_abs_mnm[i].iter_mut().zip(torque_mnm[i]) {
                if t.is_nan() {
                    *m = f64::NAN;
                } else if !m.is_nan() {
                    *m = m.max(t.abs());
                }
            }
        }
        if let Some(sim) = &mut self.sim {
            if self.held && torque_mnm.iter().flatten().any(|t| *t != 0.0) {
                self.held = false;
                self.trace.push([trace::RELEASED, f, 0]);
            }
            if !self.held {
                let nm =
                    torque_mnm.map(|t| t.map(|x| if x.is_finite() { x / 1000.0 } else { 0.0 }));
                if let Some(hand) = &self.hand {
                    let p = sim.arm_poses().master.tool_m;
                    let (anchor, prev) = self.hand_at.get_or_insert((p, p));
                    let v: [f64; 3] =
                        std::array::from_fn(|k| (p[k] - prev[k]) / control::CONTROL_PERIOD_S);
                    *prev = p;
                    sim.set_hand_force_n(hand.force_n(anchor, &p, &v));
                }
                let _ = sim.apply_torques(&Pair {
                    master: nm[0],
                    slave: nm[1],
                });
                let a = sim.read_angles().unwrap_or_else(|e| match e {});
                self.encoders = [a.master, a.slave];
            }
        }
        self.frame += 1;
    }

    /// Torques that reached `arm`'s motors \[mN·m\] from frame `from` on (at most
    /// `max` frames, only those still in the ring and already run).
    pub(crate) fn motor_log(&self, arm: usize, from: u64, max: usize) -> Vec<[f64; 3]> {
        let oldest = self.frame.saturating_sub(LOG_FRAMES as u64);
        let from = from.max(oldest);
        (from..self.frame)
            .take(max)
            .map(|f| self.log[arm][(f as usize) % LOG_FRAMES])
            .collect()
    }

    pub(crate) fn max_abs_mnm(&self, arm: usize) -> [f64; 3] {
        self.max_abs_mnm[arm]
    }

    /// True joint angles of the simulated arm \[rad\].
    pub(crate) fn true_angles(&self, arm: usize) -> [f64; 3] {
        self.sim.as_ref().map_or([f64::NAN; 3], |s| {
            let a = s.true_angles_rad();
            if arm == 0 {
                a.master
            } else {
                a.slave
            }
        })
    }
}
