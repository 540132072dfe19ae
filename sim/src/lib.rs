//! Rapier model of a master–slave pair of Geomagic Touch arms: [`SimRig`] implements
//! [`control::Rig`], so the paper's controller drives it exactly as it drives the
//! hardware.
//!
//! - [`DeviceParams`]: the simulated device: the device's facts (`assets/touch.toml`, a
//!   [`DeviceSpec`] of the `touch` crate: torque limits, encoders, link lengths, joint
//!   ranges) and the effects that model it in Rapier (`assets/touch-sim.toml`, which
//!   the device file names: URDF, rotor inertia, delay, friction, layout, solver);
//! - [`kinematics`]: the Touch's joint convention and kinematics (re-exported from the
//!   `touch` crate, which `hardware` shares);
//! - [`SimRig`]: both arms in one Rapier world, stepped at 1 kHz, deterministic for a seed.
//!
//! Precision: rapier3d-urdf builds on the `f32` rapier3d, so the physics is `f32`; the
//! controller and everything above the [`control::Rig`] boundary is `f64`. At the
//! Touch's scale `f32` resolves 10⁻⁷ rad, far below one encoder count (4.2·10⁻⁴ rad).

mod access;
mod arm;
mod device;
pub mod environment;
mod eraser;
mod error;
pub mod limits;
mod operator;
pub mod perturb;
mod rig;
mod scenario;
mod slicer;
pub mod tasks;

pub use access::{ArmPose, Simulated};
pub use arm::TouchArm;
pub use device::{
    DeviceParams, EncoderParams, FrictionParams, LayoutParams, MotorParams, PhysicsParams,
    ThermalLimit,
};
pub use environment::{Environment, PenaltyContact, StribeckFriction, ToolState};
pub use eraser::{
    ArmReach, EraseMetrics, EraseParams, Eraser, LineParams, WearParams, WorkingAreaParams,
};
pub use error::{EnvironmentError, SimError, UrdfError};
pub use operator::{Operator, OperatorParams, PerceivedProgress, SlaveOffset, SlaveOffsetParams};
pub use perturb::Perturbation;
pub use rig::{SimRig, Wall};
pub use scenario::{CollectPlan, Scenario, MAX_FREQ_HZ, PAPER_HEIGHT_RANGE_M};
pub use slicer::{SliceMetrics, SliceParams, SliceSuccessParams, Slicer};
pub use touch::{build_root, data_root, kinematics, set_data_root, DeviceSpec};

/// Directory of the shipped assets (`assets/` under [`touch::data_root`]).
pub fn assets_dir() -> std::path::PathBuf {
    touch::data_root().join("assets")
}

#[cfg(test)]
mod env_tests;
#[cfg(test)]
mod tests;
