use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::SimError;

/// The simulated device's effects, as written in `assets/touch.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceParams {
    /// The arm's URDF, relative to the TOML file.
    pub urdf: PathBuf,
    /// Motors and drive.
    pub motor: MotorParams,
    /// Joint friction.
    pub friction: FrictionParams,
    /// Encoders.
    pub encoder: EncoderParams,
    /// Placement of the arms.
    pub layout: LayoutParams,
    /// Rapier's solver settings.
    pub physics: PhysicsParams,
    /// Directory the file was read from (to resolve `urdf`).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// Motors and drive of each joint.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorParams {
    /// Peak motor torque per joint [N·m].
    pub torque_limit_nm: [f64; 3],
    /// Rotor inertia reflected to each joint [kg·m²].
    pub rotor_inertia_kg_m2: [f64; 3],
    /// Delay from torque command to torque at the joint [1 ms ticks].
    pub actuation_delay_ticks: usize,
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

/// Incremental encoders.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderParams {
    /// Counts per joint revolution [-]; 0 disables quantisation.
    pub counts_per_rev: u32,
}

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

impl DeviceParams {
    /// Reads and validates a device file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_owned(),
            source,
        })?;
        let mut params: Self = toml::from_str(&text).map_err(|e| SimError::DeviceToml {
            path: path.to_owned(),
            message: crate::error::toml_error_line(&text, &e),
        })?;
        params.base_dir = path.parent().map(Path::to_owned).unwrap_or_default();
        params.validate()?;
        Ok(params)
    }

    /// The shipped `assets/touch.toml`.
    pub fn shipped() -> Result<Self, SimError> {
        Self::load(&crate::assets_dir().join("touch.toml"))
    }

    /// Path of the URDF this file names.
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
                    value: x.to_string(),
                    expected,
                }),
                None => Ok(()),
            }
        }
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
        assert!(d.urdf_path().exists());
    }

    #[test]
    fn a_missing_field_and_an_out_of_range_value_are_named() {
        let dir = std::env::temp_dir().join(format!("simbench-device-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let shipped =
            std::fs::read_to_string(crate::assets_dir().join("touch.toml")).expect("read");
        let path = dir.join("touch.toml");
        std::fs::write(&path, shipped.replace("counts_per_rev = 15000", "")).expect("write");
        let err = DeviceParams::load(&path)
            .expect_err("missing field")
            .to_string();
        assert!(err.contains("counts_per_rev"), "{err}");
        std::fs::write(
            &path,
            shipped.replace("[0.18, 0.35, 0.20]", "[0.18, -0.35, 0.20]"),
        )
        .expect("write");
        let err = DeviceParams::load(&path)
            .expect_err("negative limit")
            .to_string();
        assert!(
            err.contains("motor.torque_limit_nm") && err.contains("-0.35"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
