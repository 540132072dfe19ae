//! The Geomagic Touch (3D Systems) as a device, below both backends: `sim` and
//! `hardware` depend on this crate and never on each other.
//!
//! - [`kinematics`]: the Touch's joint convention, forward and inverse kinematics of the
//!   tool point, its Jacobian;
//! - [`DeviceSpec`]: the device's facts (link lengths, joint ranges, torque limits,
//!   encoder resolution), read from `assets/touch.toml`. That file also names the
//!   simulation's model of the device (`simulation = "touch-sim.toml"`), which only
//!   `sim` reads.

mod error;
pub mod kinematics;
mod spec;

pub use error::{toml_error_line, SpecError};
pub use spec::{DeviceSpec, EncoderSpec, JointRanges, LinkLengths, MotorSpec};

static DATA_ROOT: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();

/// Where the shipped data lives (`assets/`, `scenarios/`): the workspace root this was
/// built from, unless a program set another with [`set_data_root`] first (the binary
/// does when it runs away from its checkout, from the copies it carries).
pub fn data_root() -> &'static std::path::Path {
    DATA_ROOT.get_or_init(build_root)
}

/// The workspace root this crate was built in.
pub fn build_root() -> std::path::PathBuf {
    let crate_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    // the workspace root without a `..` in it (it shows in messages)
    crate_dir
        .parent()
        .map_or_else(|| crate_dir.join(".."), std::path::Path::to_path_buf)
}

/// Sets [`data_root`] for the process; `false` if it was already fixed (by a call or
/// a first use), which leaves it as it was.
pub fn set_data_root(root: std::path::PathBuf) -> bool {
    DATA_ROOT.set(root).is_ok()
}

/// The shipped device file, `assets/touch.toml` under [`data_root`].
pub fn shipped_spec_path() -> std::path::PathBuf {
    data_root().join("assets").join("touch.toml")
}
