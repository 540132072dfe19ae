//! Perturbations of the simulated world for robustness studies: the eraser's friction
//! and stiffness, the device's rotor inertia and joint friction, each scaled by a
//! factor, as the paper's setting changes between collection and autonomous runs
//! (its §IV-D: "the contact force changed according to the change of the shape of the
//! eraser between the data collection and autonomous operation").
//!
//! Written `name=factor` joined by commas (`eraser-friction=1.2,rotor-inertia=1.5`);
//! every factor defaults to 1 (the shipped world).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::{DeviceParams, Scenario};

/// The accepted range of a factor [-].
pub const FACTOR_RANGE: (f64, f64) = (0.25, 4.0);

/// Factors on the world's physical parameters [-] (1: as shipped).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Perturbation {
    /// The eraser's friction on the paper: static, Coulomb and viscous coefficients.
    #[serde(default = "one")]
    pub eraser_friction: f64,
    /// The eraser's contact stiffness (a harder or softer rubber).
    #[serde(default = "one")]
    pub eraser_stiffness: f64,
    /// The motors' rotor inertia reflected to joints 1 and 2.
    #[serde(default = "one")]
    pub rotor_inertia: f64,
    /// The joints' friction, Coulomb and viscous.
    #[serde(default = "one")]
    pub joint_friction: f64,
}

fn one() -> f64 {
    1.0
}

impl Default for Perturbation {
    fn default() -> Self {
        Self {
            eraser_friction: 1.0,
            eraser_stiffness: 1.0,
            rotor_inertia: 1.0,
            joint_friction: 1.0,
        }
    }
}

/// The names, as written, with their fields.
const NAMES: [&str; 4] = [
    "eraser-friction",
    "eraser-stiffness",
    "rotor-inertia",
    "joint-friction",
];

impl Perturbation {
    /// Whether every factor is 1.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }

    fn factors(&self) -> [f64; 4] {
        [
            self.eraser_friction,
            self.eraser_stiffness,
            self.rotor_inertia,
            self.joint_friction,
        ]
    }

    fn factor_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "eraser-friction" => &mut self.eraser_friction,
            "eraser-stiffness" => &mut self.eraser_stiffness,
            "rotor-inertia" => &mut self.rotor_inertia,
            "joint-friction" => &mut self.joint_friction,
            _ => return None,
        })
    }

    /// Checks every factor's range.
    pub fn validate(&self) -> Result<(), String> {
        let (lo, hi) = FACTOR_RANGE;
        for (name, f) in NAMES.iter().zip(self.factors()) {
            if !(lo..=hi).contains(&f) {
                return Err(format!("{name}={f}: expected a factor in {lo}–{hi}"));
            }
        }
        Ok(())
    }

    /// Scales the device's rotor inertia and joint friction.
    pub fn apply_to_device(&self, device: &mut DeviceParams) {
        for r in &mut device.motor.rotor_inertia_kg_m2 {
            *r *= self.rotor_inertia;
        }
        let f = &mut device.friction;
        for x in f.coulomb_nm.iter_mut().chain(&mut f.viscous_nm_s_rad) {
            *x *= self.joint_friction;
        }
    }

    /// Scales the eraser's friction and stiffness (a slicing scenario has no eraser).
    pub fn apply_to_scenario(&self, scenario: &mut Scenario) {
        if let Scenario::Erase { erase, .. } = scenario {
            let fr = &mut erase.friction;
            fr.static_coefficient *= self.eraser_friction;
            fr.coulomb_coefficient *= self.eraser_friction;
            fr.viscous_coefficient_s_m *= self.eraser_friction;
            erase.contact.stiffness_n_m *= self.eraser_stiffness;
        }
    }
}

impl FromStr for Perturbation {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let mut p = Self::default();
        for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (name, value) = item.split_once('=').ok_or_else(|| {
                format!("{item:?}: expected NAME=FACTOR, e.g. eraser-friction=1.2")
            })?;
            let name = name.trim();
            let factor: f64 = value
                .trim()
                .parse()
                .map_err(|_| format!("{item:?}: the factor {value:?} is not a number"))?;
            *p.factor_mut(name)
                .ok_or_else(|| format!("{name:?}: expected one of {}", NAMES.join(", ")))? = factor;
        }
        p.validate()?;
        Ok(p)
    }
}

impl fmt::Display for Perturbation {
    /// The factors that are not 1, as parsed (`none` when all are).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let set: Vec<String> = NAMES
            .iter()
            .zip(self.factors())
            .filter(|(_, x)| *x != 1.0)
            .map(|(n, x)| format!("{n}={x}"))
            .collect();
        if set.is_empty() {
            write!(f, "none")
        } else {
            write!(f, "{}", set.join(","))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_scales_and_refuses_what_it_should() {
        let p: Perturbation = "eraser-friction=1.2, rotor-inertia=1.5"
            .parse()
            .expect("parse");
        assert_eq!(p.eraser_friction, 1.2);
        assert_eq!(p.rotor_inertia, 1.5);
        assert_eq!((p.eraser_stiffness, p.joint_friction), (1.0, 1.0));
        assert_eq!(p.to_string(), "eraser-friction=1.2,rotor-inertia=1.5");
        assert_eq!(p.to_string().parse::<Perturbation>(), Ok(p));
        assert!("".parse::<Perturbation>().expect("empty").is_none());
        for (bad, says) in [
            ("eraser=1.2", "expected one of eraser-friction"),
            ("rotor-inertia", "expected NAME=FACTOR"),
            ("joint-friction=x", "not a number"),
            ("eraser-stiffness=0", "expected a factor in 0.25–4"),
            ("eraser-stiffness=NaN", "expected a factor in 0.25–4"),
        ] {
            let err = bad.parse::<Perturbation>().expect_err(bad);
            assert!(err.contains(says), "{bad}: {err}");
        }

        let mut device = DeviceParams::shipped().expect("device");
        let before = device.clone();
        p.apply_to_device(&mut device);
        assert_eq!(
            device.motor.rotor_inertia_kg_m2[0],
            1.5 * before.motor.rotor_inertia_kg_m2[0]
        );
        assert_eq!(device.friction, before.friction);
        let path = crate::data_root().join("scenarios/erase.toml");
        let mut scenario = Scenario::load(&path).expect("scenario");
        let Scenario::Erase { erase: e0, .. } = scenario.clone() else {
            panic!("an erase scenario")
        };
        p.apply_to_scenario(&mut scenario);
        let Scenario::Erase { erase, .. } = &scenario else {
            panic!("an erase scenario")
        };
        assert_eq!(
            erase.friction.coulomb_coefficient,
            1.2 * e0.friction.coulomb_coefficient
        );
        assert_eq!(
            erase.friction.static_coefficient,
            1.2 * e0.friction.static_coefficient
        );
        assert_eq!(erase.contact.stiffness_n_m, e0.contact.stiffness_n_m);
        assert!(scenario.validate().is_ok());
    }
}
