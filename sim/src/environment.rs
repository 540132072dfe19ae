//! Contact environments of the slave's tool: forces computed from the tool's state each
//! tick (penalty contacts), applied at the tool point before the physics steps.

/// The slave's tool point, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ToolState {
    /// Position of the tool point (eraser face, cucumber end) \[m\].
    pub position_m: [f64; 3],
    /// Its velocity [m/s].
    pub velocity_m_s: [f64; 3],
    /// Yaw of the arm \[rad\] (orients the tool's footprint).
    pub yaw_rad: f64,
}

/// A contact environment: turns the tool's state into the force the environment exerts
/// on it, and advances its own state (wear, cuts) by one period.
pub trait Environment {
    /// The force \[N\] on the tool point (world frame) over the next `dt_s`.
    fn tool_force_n(&mut self, tool: &ToolState, dt_s: f64) -> [f64; 3];
}

/// Free space: no contact.
impl Environment for () {
    fn tool_force_n(&mut self, _tool: &ToolState, _dt_s: f64) -> [f64; 3] {
        [0.0; 3]
    }
}

/// Penalty contact of a compliant tool with a horizontal surface: spring–damper on the
/// penetration, never pulling.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PenaltyContact {
    /// Contact stiffness [N/m] (compression of the tool's material).
    pub stiffness_n_m: f64,
    /// Contact damping [N·s/m].
    pub damping_n_s_m: f64,
}

impl PenaltyContact {
    /// Normal force \[N\] (≥ 0) for a penetration `depth_m` (> 0 inside) growing at `depth_rate_m_s`.
    pub fn normal_force_n(&self, depth_m: f64, depth_rate_m_s: f64) -> f64 {
        if depth_m <= 0.0 {
            return 0.0;
        }
        (self.stiffness_n_m * depth_m + self.damping_n_s_m * depth_rate_m_s).max(0.0)
    }
}

/// Sliding friction with a Stribeck curve and a viscous (rubber hysteresis) term:
///
/// `μ(v) = μ_C + (μ_S − μ_C)·exp(−(v/v_S)²) + μ_V·v`,
///
/// and the friction force `−μ(|v|)·F_n·tanh(|v|/v_ε)·v̂`, whose `tanh` regularises the
/// discontinuity at rest (stiction is approximated by a steep viscous slope below
/// `v_ε`, which must stay explicit-stable at 1 ms).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct StribeckFriction {
    /// Static (breakaway) coefficient `μ_S` [-].
    pub static_coefficient: f64,
    /// Coulomb (kinetic) coefficient `μ_C` [-].
    pub coulomb_coefficient: f64,
    /// Stribeck velocity `v_S` [m/s].
    pub stribeck_velocity_m_s: f64,
    /// Viscous coefficient `μ_V` [s/m].
    pub viscous_coefficient_s_m: f64,
    /// Regularisation velocity `v_ε` [m/s].
    pub regularisation_velocity_m_s: f64,
}

impl StribeckFriction {
    /// The friction coefficient at sliding speed `speed_m_s` (≥ 0).
    pub fn coefficient(&self, speed_m_s: f64) -> f64 {
        let v = speed_m_s.abs();
        self.coulomb_coefficient
            + (self.static_coefficient - self.coulomb_coefficient)
                * (-(v / self.stribeck_velocity_m_s).powi(2)).exp()
            + self.viscous_coefficient_s_m * v
    }

    /// Tangential friction force \[N\] for sliding velocity `v_m_s` (in the plane) under `normal_n`.
    pub fn force_n(&self, v_m_s: [f64; 2], normal_n: f64) -> [f64; 2] {
        let speed = v_m_s[0].hypot(v_m_s[1]);
        if speed < 1e-12 || normal_n <= 0.0 {
            return [0.0; 2];
        }
        let mag =
            self.coefficient(speed) * normal_n * (speed / self.regularisation_velocity_m_s).tanh();
        [-mag * v_m_s[0] / speed, -mag * v_m_s[1] / speed]
    }
}
