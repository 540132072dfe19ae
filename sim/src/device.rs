use std::path::{Path, PathBuf};

use serde::Deserialize;
use touch::{DeviceSpec, SpecError};

use crate::SimError;

/// The simulated device: the device's facts (`assets/touch.toml`, a
/// [`touch::DeviceSpec`]) and the effects with which the simulation models it in
/// Rapier (the simulation file the device file names, `assets/touch-sim.toml`).
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceParams {
    /// The device file as read: link lengths, joint ranges, torque limits, encoders.
    pub spec: DeviceSpec,
    /// The arm's URDF, relative to the simulation file.
    pub urdf: PathBuf,
    /// Motors and drive (the torque limit is the device file's).
    pub motor: MotorParams,
    /// Joint friction.
    pub friction: FrictionParams,
    /// Encoders (the device file's).
    pub encoder: EncoderParams,
    /// Placement of the arms.
    pub layout: LayoutParams,
    /// Rapier's solver settings.
    pub physics: PhysicsParams,
    /// Directory the simulation file was read from (to resolve `urdf`).
    pub base_dir: PathBuf,
}

/// Motors and drive of each joint.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorParams {
    /// Peak motor torque per joint [N·m] (the device file's `motor.torque_limit_nm`).
    pub torque_limit_nm: [f64; 3],
    /// Rotor inertia reflected to each joint [kg·m²].
    pub rotor_inertia_kg_m2: [f64; 3],
    /// Delay from torque command to torque at the joint [1 ms ticks].
    pub actuation_delay_ticks: usize,
    /// The drive's thermal protection, when modelled: `None` holds the torque limit at
    /// all times.
    pub thermal: Option<ThermalLimit>,
}

/// An I²t fold-back, as servo drives protect their motors' windings: the drive tracks
/// the squared torque through a first-order lag `h ← h + Δt/T·(τ² − h)` (the winding's
/// heating) and allows the peak torque (`torque_limit_nm`) while `h` is below the
/// continuous rating's square, the continuous rating above it. A brief effort may reach
/// the peak; a sustained one is held to the continuous torque's RMS.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThermalLimit {
    /// Torque the drive allows indefinitely, per joint [N·m] (≤ the peak).
    pub continuous_torque_nm: [f64; 3],
    /// Time constant `T` of the heating lag [s].
    pub time_constant_s: f64,
}

/// Joint friction `τ_f = −(F_c·tanh(θ̇/v_s) + b·θ̇)` per joint.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionParams {
    /// Coulomb friction `F_c` [N·m].
    pub coulomb_nm: [f64; 3],
    /// Viscous friction `b` [N·m·s/rad].
    pub viscous_nm_s_rad: [f64; 3],
    /// Regularisation velocity `v_s` of the Coulomb term [rad/s].
    pub stribeck_velocity_rad_s: f64,
}

/// Incremental encoders: the device file's.
pub type EncoderParams = touch::EncoderSpec;

/// Settings of the Rapier solver (the simulation, not the device).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsParams {
    /// Solver iterations (Rapier substeps) per 1 ms tick [-].
    pub solver_iterations: usize,
}

/// Where the arms stand.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayoutParams {
    /// Slave base position in the world \[m\].
    pub slave_base_m: [f64; 3],
    /// Master base position in the world \[m\].
    pub master_base_m: [f64; 3],
}

/// The simulation file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SimulationFile {
    urdf: PathBuf,
    motor: DriveParams,
    friction: FrictionParams,
    layout: LayoutParams,
    physics: PhysicsParams,
}

/// The simulation file's `[motor]`: how the drive is modelled.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DriveParams {
    rotor_inertia_kg_m2: [f64; 3],
    actuation_delay_ticks: usize,
    #[serde(default)]
    thermal: Option<ThermalLimit>,
}

/// A device file's error as the simulation reports it (the same messages).
fn from_spec(e: SpecError) -> SimError {
    match e {
        SpecError::Io { path, source } => SimError::Io { path, source },
        SpecError::Toml { path, message } => SimError::DeviceToml { path, message },
        SpecError::OutOfRange {
            name,
            value,
            expected,
        } => SimError::OutOfRange {
            name,
            value,
            expected,
        },
    }
}

impl DeviceParams {
    /// Reads and validates a device file and the simulation file it names (relative to
    /// it).
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let spec = DeviceSpec::load(path).map_err(from_spec)?;
        let sim_path = spec.simulation_path().ok_or_else(|| SimError::DeviceToml {
            path: path.to_owned(),
            message: "missing field `simulation` (the simulation file beside it, \
                      e.g. `simulation = \"touch-sim.toml\"`)"
                .to_owned(),
        })?;
        let text = std::fs::read_to_string(&sim_path).map_err(|source| SimError::Io {
            path: sim_path.clone(),
            source,
        })?;
        let file: SimulationFile = toml::from_str(&text).map_err(|e| SimError::DeviceToml {
            path: sim_path.clone(),
            message: crate::error::toml_error_line(&text, &e),
        })?;
        let params = Self {
            urdf: file.urdf,
            motor: MotorParams {
                torque_limit_nm: spec.motor.torque_limit_nm,
                rotor_inertia_kg_m2: file.motor.rotor_inertia_kg_m2,
                actuation_delay_ticks: file.motor.actuation_delay_ticks,
                thermal: file.motor.thermal,
            },
            friction: file.friction,
            encoder: spec.encoder,
            layout: file.layout,
            physics: file.physics,
            base_dir: sim_path.parent().map(Path::to_owned).unwrap_or_default(),
            spec,
        };
        params.validate()?;
        Ok(params)
    }

    /// The shipped `assets/touch.toml` (and `assets/touch-sim.toml`).
    pub fn shipped() -> Result<Self, SimError> {
        Self::load(&crate::assets_dir().join("touch.toml"))
    }

    /// Path of the URDF the simulation file names.
    pub fn urdf_path(&self) -> PathBuf {
        self.base_dir.join(&self.urdf)
    }

    /// Checks every value against its physically meaningful range.
    pub fn validate(&self) -> Result<(), SimError> {
        fn each(
            name: &'static str,
            v: &[f64],
            ok: impl Fn(f64) -> bool,
            expected: &'static str,
        ) -> Result<(), SimError> {
            match v.iter().find(|x| !ok(**x)) {
                Some(x) => Err(SimError::OutOfRange {
                    name,
                    value: crate::limits::Shown(*x).to_string(),
                    expected,
                }),
                None => Ok(()),
            }
        }
        self.spec.validate().map_err(from_spec)?;
        let m = &self.motor;
        each(
            "motor.torque_limit_nm",
            &m.torque_limit_nm,
            |x| x > 0.0 && x <= 5.0,
            "0 < τ ≤ 5 N·m",
        )?;
        each(
            "motor.rotor_inertia_kg_m2",
            &m.rotor_inertia_kg_m2,
            |x| (0.0..0.1).contains(&x),
            "0 ≤ J < 0.1 kg·m²",
        )?;
        if let Some(t) = &m.thermal {
            for (j, c) in t.continuous_torque_nm.iter().enumerate() {
                if !(*c > 0.0 && *c <= m.torque_limit_nm[j]) {
                    return Err(SimError::OutOfRange {
                        name: "motor.thermal.continuous_torque_nm",
                        value: crate::limits::Shown(*c).to_string(),
                        expected: "0 < τ_c ≤ the joint's torque_limit_nm (the peak)",
                    });
                }
            }
            each(
                "motor.thermal.time_constant_s",
                &[t.time_constant_s],
                |x| x > 0.0 && x <= 3600.0,
                "0 < T ≤ 3600 s",
            )?;
        }
        if m.actuation_delay_ticks > 100 {
            return Err(SimError::OutOfRange {
                name: "motor.actuation_delay_ticks",
                value: m.actuation_delay_ticks.to_string(),
                expected: "0..=100 ticks",
            });
        }
        let f = &self.friction;
        each(
            "friction.coulomb_nm",
            &f.coulomb_nm,
            |x| (0.0..1.0).contains(&x),
            "0 ≤ F_c < 1 N·m",
        )?;
        each(
            "friction.viscous_nm_s_rad",
            &f.viscous_nm_s_rad,
            |x| (0.0..1.0).contains(&x),
            "0 ≤ b < 1 N·m·s/rad",
        )?;
        each(
            "friction.stribeck_velocity_rad_s",
            &[f.stribeck_velocity_rad_s],
            |x| x > 0.0 && x < 10.0,
            "0 < v_s < 10 rad/s",
        )?;
        if self.encoder.counts_per_rev > 10_000_000 {
            return Err(SimError::OutOfRange {
                name: "encoder.counts_per_rev",
                value: self.encoder.counts_per_rev.to_string(),
                expected: "0 (off) ..= 10 000 000",
            });
        }
        if !(1..=50).contains(&self.physics.solver_iterations) {
            return Err(SimError::OutOfRange {
                name: "physics.solver_iterations",
                value: self.physics.solver_iterations.to_string(),
                expected: "1..=50",
            });
        }
        let l = &self.layout;
        each(
            "layout",
            &[l.slave_base_m, l.master_base_m].concat(),
            |x| x.is_finite() && x.abs() < 10.0,
            "|x| < 10 m",
        )?;
        let gap = (0..3)
            .map(|i| (l.slave_base_m[i] - l.master_base_m[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        if gap < 0.6 {
            return Err(SimError::OutOfRange {
                name: "layout (distance between the bases)",
                value: format!("{gap:.3} m"),
                expected: "≥ 0.6 m, so the arms cannot touch",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_device_file_loads() {
        let d = DeviceParams::shipped().expect("shipped touch.toml is valid");
        assert_eq!(d.encoder.counts_per_rev, 15000);
        assert_eq!(d.motor.torque_limit_nm, d.spec.motor.torque_limit_nm);
        assert_eq!(d.encoder, d.spec.encoder);
        assert!(d.urdf_path().exists());
    }

    /// A copy of the shipped pair in a temporary directory; returns the device file.
    fn copy_of_shipped(dir: &Path) -> PathBuf {
        std::fs::create_dir_all(dir).expect("temp dir");
        for name in ["touch.toml", "touch-sim.toml"] {
            std::fs::copy(crate::assets_dir().join(name), dir.join(name)).expect("copy");
        }
        dir.join("touch.toml")
    }

    fn rewrite(path: &Path, from: &str, to: &str) {
        let text = std::fs::read_to_string(path).expect("read");
        assert!(text.contains(from), "`{from}` not in {path:?}");
        std::fs::write(path, text.replace(from, to)).expect("write");
    }

    fn load_error(device: &Path) -> String {
        let err = DeviceParams::load(device).expect_err("invalid").to_string();
        assert_eq!(err.lines().count(), 1, "{err}");
        err
    }

    #[test]
    fn a_missing_field_and_an_out_of_range_value_are_named() {
        let dir = std::env::temp_dir().join(format!("simbench-device-{}", std::process::id()));
        let device = copy_of_shipped(&dir);
        let sim = dir.join("touch-sim.toml");
        rewrite(&device, "counts_per_rev = 15000", "");
        let err = load_error(&device);
        assert!(err.contains("counts_per_rev"), "{err}");

        let device = copy_of_shipped(&dir);
        rewrite(&device, "[0.18, 0.35, 0.20]", "[0.18, -0.35, 0.20]");
        let err = load_error(&device);
        assert!(
            err.contains("motor.torque_limit_nm") && err.contains("-0.35"),
            "{err}"
        );

        // the simulation file's errors name it
        let device = copy_of_shipped(&dir);
        rewrite(&sim, "stribeck_velocity_rad_s = 0.02", "");
        let err = load_error(&device);
        assert!(
            err.contains("touch-sim.toml") && err.contains("stribeck_velocity_rad_s"),
            "{err}"
        );
        let device = copy_of_shipped(&dir);
        rewrite(&sim, "solver_iterations = 1", "solver_iterations = 0");
        let err = load_error(&device);
        assert!(err.contains("physics.solver_iterations"), "{err}");

        // a device fact in the simulation file is an unknown field there
        let device = copy_of_shipped(&dir);
        rewrite(
            &sim,
            "actuation_delay_ticks = 2",
            "actuation_delay_ticks = 2\ntorque_limit_nm = [0.18, 0.35, 0.20]",
        );
        let err = load_error(&device);
        assert!(
            err.contains("touch-sim.toml") && err.contains("torque_limit_nm"),
            "{err}"
        );

        // the optional thermal limit: read when present, its rating at most the peak
        let thermal = "actuation_delay_ticks = 2\n\n[motor.thermal]\n\
                       continuous_torque_nm = [0.18, 0.35, 0.20]\ntime_constant_s = 3.0";
        let device = copy_of_shipped(&dir);
        rewrite(&sim, "actuation_delay_ticks = 2", thermal);
        let t = DeviceParams::load(&device).expect("thermal").motor.thermal;
        assert_eq!(t.map(|t| t.time_constant_s), Some(3.0));
        let device = copy_of_shipped(&dir);
        rewrite(
            &sim,
            "actuation_delay_ticks = 2",
            &thermal.replace("[0.18, 0.35", "[0.25, 0.35"),
        );
        let err = load_error(&device);
        assert!(
            err.contains("motor.thermal.continuous_torque_nm") && err.contains("0.25"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_simulation_file_is_resolved_beside_the_device_file_and_must_exist() {
        let dir = std::env::temp_dir().join(format!("simbench-device-sim-{}", std::process::id()));
        let device = copy_of_shipped(&dir);
        rewrite(
            &device,
            "simulation = \"touch-sim.toml\"",
            "simulation = \"other-sim.toml\"",
        );
        let err = load_error(&device);
        assert!(
            err.contains(&dir.join("other-sim.toml").display().to_string()),
            "{err}"
        );
        rewrite(&device, "simulation = \"other-sim.toml\"", "");
        let err = load_error(&device);
        assert!(
            err.contains("touch.toml") && err.contains("`simulation`"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
