//! Rapier model of a master–slave pair of Geomagic Touch arms: [`SimRig`] implements
//! [`control::Rig`], so the paper's controller drives it exactly as it drives the
//! hardware.
//!
//! - [`DeviceParams`]: the device's effects (torque limits, rotor inertia, delay,
//!   friction, encoder), read from `assets/touch.toml`;
//! - [`kinematics`]: the Touch's joint convention and forward kinematics;
//! - [`SimRig`]: both arms in one Rapier world, stepped at 1 kHz, deterministic for a seed.
//!
//! Precision: rapier3d-urdf builds on the `f32` rapier3d, so the physics is `f32`; the
//! controller and everything above the [`control::Rig`] boundary is `f64`. At the
//! Touch's scale `f32` resolves 10⁻⁷ rad, far below one encoder count (4.2·10⁻⁴ rad).

mod arm;
mod device;
pub mod environment;
mod eraser;
mod error;
pub mod kinematics;
mod operator;
mod rig;
mod scenario;
mod slicer;
pub mod tasks;

pub use arm::TouchArm;
pub use device::{
    DeviceParams, EncoderParams, FrictionParams, LayoutParams, MotorParams, PhysicsParams,
};
pub use environment::{Environment, PenaltyContact, StribeckFriction, ToolState};
pub use eraser::{
    ArmReach, EraseMetrics, EraseParams, Eraser, LineParams, WearParams, WorkingAreaParams,
};
pub use error::SimError;
pub use operator::{Operator, OperatorParams, PerceivedProgress};
pub use rig::{SimRig, Wall};
pub use scenario::{CollectPlan, Scenario, MAX_FREQ_HZ, PAPER_HEIGHT_RANGE_M};
pub use slicer::{SliceMetrics, SliceParams, SliceSuccessParams, Slicer};

/// Directory of the shipped assets (`assets/` at the workspace root).
pub fn assets_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("assets")
}

#[cfg(test)]
mod env_tests;
#[cfg(test)]
mod tests;
