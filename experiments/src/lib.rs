//! The paper's experiments, above the [`control::Rig`] boundary: the 1 kHz loops
//! ([`rigloop`]), autonomous trials ([`trial`], [`task`]), demonstrations
//! ([`collect`]), the Bode measurement ([`bode`]), teleoperation ([`teleop`]), the
//! preliminary replay experiment ([`replay`]), sweeps ([`sweep`], [`summary`]) and
//! snapshot selection ([`select`]).
//!
//! What runs on any rig is generic over `R: Rig` (a trial's log, Bode, a bilateral
//! session); what needs ground truth only a simulation has (the environment's metrics
//! and force, true angles, the scripted hand, a rig built at a pose) says so with
//! [`sim::Simulated`] or takes a [`sim::SimRig`]. The library knows no command line,
//! plot, progress bar or recording format: it reports through [`observe`]'s traits.

pub mod augment;
pub mod bench;
pub mod bode;
pub mod collect;
pub mod conformance;
pub mod interrupt;
pub mod observe;
pub mod replay;
pub mod rigloop;
pub mod select;
pub mod summary;
pub mod sweep;
pub mod task;
pub mod teleop;
pub mod trial;

/// Pose of the slave at the centre of the erasing stroke on paper 5.6 cm above the
/// desk \[rad\] (eraser tip 0.153 m from the elbow, 0.236 m from the yaw axis): the pose
/// around which the Bode response is measured.
pub const TASK_POSE_RAD: [f64; 3] = [0.0, 0.2, 0.76];

/// Amplitude of joint 1 in the erasing strokes \[rad\] (an arc of ±5.9 cm at the
/// eraser's 0.236 m reach): the amplitude at which the bandwidth is quoted.
pub const STROKE_AMPLITUDE_RAD: f64 = 0.25;
