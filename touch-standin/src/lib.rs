//! **A stand-in for the OpenHaptics HD library, not the device.** A shared library
//! (`libtouch_standin.so`) that exports the HD entry points `hardware::TouchRig` binds,
//! with the SDK's calling convention, so that the Touch backend runs end to end — and
//! is tested in CI — on a machine with no SDK and no device:
//!
//! - devices `"master"` and `"slave"` (`HD_DEFAULT_DEVICE` is the slave), backed by
//!   the simulated arms of `sim::SimRig` (the shipped device file: its torque limits,
//!   transport delay, friction and encoder quantisation);
//! - frame rules: `hdBeginFrame` snapshots the encoders and zeroes the force output,
//!   `hdEndFrame` sends the torque set in the frame, a device without a frame in a tick
//!   gets zero; misuse (begin twice, end without begin, a set outside a frame) raises
//!   the SDK's errors and is counted;
//! - the error stack (`hdGetError`, most recent first);
//! - the scheduler: a thread at 1 kHz (absolute deadlines, `std::thread::sleep`, no
//!   real-time priority) that runs the asynchronous callbacks by priority, then a
//!   pending synchronous one, then steps the arms 1 ms; `hdStopScheduler` joins it;
//! - a check of the HD threading rule: every device call from another thread while the
//!   scheduler runs is counted as a violation (`hdGetError` and the scheduling calls
//!   are allowed);
//! - test hooks (`standin_*`, C ABI): start pose, a hold that keeps the arms at their
//!   start pose until the first frame that commands a torque (default on, for
//!   determinism), calibration states, fault injection (encoder jump, any HD error
//!   such as `HD_EXCEEDED_MAX_FORCE`, a communication loss) at a given frame, and logs
//!   of what reached the motors. A policy or control stall needs no hook: the test
//!   stalls its own thread;
//! - a hand on the master's stylus for the commands a person drives, named by the
//!   environment variable `SIMBENCH_STANDIN_HAND=hold` of the process that loads the
//!   library: a spring–damper at the tool point that anchors the bilateral pair.
//!
//! What it does not model: USB timing, amplifier behaviour after a force error (the
//! real driver toggles and ramps back), thermal limits, the gimbal, buttons, real-time
//! scheduling. Passing tests over it say the backend keeps the HD contract as the
//! stand-in implements it, not that a device will behave.
//!
//! `hardware::standin` holds the safe wrapper tests use; this crate's Rust API is
//! empty on purpose.

mod api;
mod world;
