use crate::NUM_JOINTS;

/// The paper's single-DOF-per-axis model of the Touch (Table I), used by the
/// observers for acceleration control and force sensing.
///
/// # Gravity model
/// Joint angles follow the Touch's own convention: `θ1` base yaw about the vertical,
/// `θ2` elevation of the upper arm above the horizontal, `θ3` the forearm's *absolute*
/// angle from the downward vertical (the Touch drives its forearm through a
/// parallelogram from the turret, so its encoder reads that absolute angle). With these
/// coordinates the potential energy separates into a function of `θ2` and one of `θ3`,
/// so gravity loads each pitch joint through its own angle only:
///
/// - `τ_g1 = 0` (vertical axis),
/// - `τ_g2 = G1·cos θ2 + G2·sin θ2`: the upper-arm assembly's weight (the forearm's pivot
///   mass at the elbow included) about the shoulder; `G1` comes from the mass along the
///   link, `G2` from the centre of mass hanging below the link line (capstan drum and
///   parallelogram coupler sit under it),
/// - `τ_g3 = G3·sin θ3`: the forearm and gimbal about the elbow.
///
/// This is the three-coefficient model that a per-axis (single-DOF) identification as in
/// the paper can find, and it is exact for the simulated Touch (`assets/touch.urdf`),
/// whose masses were chosen to reproduce it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantModel {
    /// `J1..J3`, joint inertias [kg·m²] (Table I prints "mNm"; the unit is kg·m²×10⁻³).
    pub inertia_kg_m2: [f64; NUM_JOINTS],
    /// `D`, viscous friction compensation coefficient [N·m·s/rad], on every joint.
    pub friction_nm_s_rad: f64,
    /// `G1, G2, G3`, gravity compensation coefficients [N·m] (see the type's docs).
    pub gravity_nm: [f64; 3],
}

impl PlantModel {
    /// Table I of Sakaino et al.
    pub const PAPER: Self = Self {
        inertia_kg_m2: [3.49e-3, 3.36e-3, 1.06e-3],
        friction_nm_s_rad: 12.1e-3,
        gravity_nm: [124e-3, 51.6e-3, 81.6e-3],
    };

    /// Gravity torque `τ_g(θ)` [N·m] the motors must supply to hold the arm at `theta_rad`.
    pub fn gravity_torque_nm(&self, theta_rad: &[f64; NUM_JOINTS]) -> [f64; NUM_JOINTS] {
        let [g1, g2, g3] = self.gravity_nm;
        [
            0.0,
            g1 * theta_rad[1].cos() + g2 * theta_rad[1].sin(),
            g3 * theta_rad[2].sin(),
        ]
    }

    /// Friction torque `D·θ̇` [N·m] the model attributes to the joints.
    pub fn friction_torque_nm(&self, omega_rad_s: &[f64; NUM_JOINTS]) -> [f64; NUM_JOINTS] {
        omega_rad_s.map(|w| self.friction_nm_s_rad * w)
    }
}

/// Controller gains and observer cut-offs (Table II), the same on every joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// `Kp`, position gain [1/s²].
    pub kp: f64,
    /// `Kd`, velocity gain [1/s]. `Kd² = 4·Kp`: critically damped.
    pub kd: f64,
    /// `Kf`, force gain [-].
    pub kf: f64,
    /// `g`, cut-off of the pseudo-derivative [rad/s].
    pub pseudo_derivative_rad_s: f64,
    /// `g_DOB`, cut-off of the disturbance observer [rad/s].
    pub dob_rad_s: f64,
    /// `g_RFOB`, cut-off of the reaction-force observer [rad/s].
    pub rfob_rad_s: f64,
}

impl Gains {
    /// Table II of Sakaino et al.
    pub const PAPER: Self = Self {
        kp: 121.0,
        kd: 22.0,
        kf: 1.0,
        pseudo_derivative_rad_s: 40.0,
        dob_rad_s: 40.0,
        rfob_rad_s: 40.0,
    };
}

/// Everything one arm's controller needs: model, gains, period and the device's limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerParams {
    /// The observers' model of the arm.
    pub model: PlantModel,
    /// Gains and cut-offs.
    pub gains: Gains,
    /// Control period `T` \[s\].
    pub period_s: f64,
    /// Motor torque limit per joint [N·m]: references are saturated at `±limit`.
    pub torque_limit_nm: [f64; NUM_JOINTS],
}

impl ControllerParams {
    /// The paper's controller at 1 kHz for a device with the given torque limits.
    pub fn paper(torque_limit_nm: [f64; NUM_JOINTS]) -> Self {
        Self {
            model: PlantModel::PAPER,
            gains: Gains::PAPER,
            period_s: crate::CONTROL_PERIOD_S,
            torque_limit_nm,
        }
    }
}
