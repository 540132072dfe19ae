/// Number of actuated joints of a Geomagic Touch (base yaw, shoulder, elbow).
pub const NUM_JOINTS: usize = 3;

/// The response (or command) of one arm: angle, angular velocity and torque of its
/// three joints — the paper's `θ`, `θ̇`, `τ`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// Joint angles `θ` \[rad\].
    pub theta_rad: [f64; NUM_JOINTS],
    /// Joint angular velocities `θ̇` [rad/s] (pseudo-derivative of `θ` for responses).
    pub omega_rad_s: [f64; NUM_JOINTS],
    /// Joint torques `τ` [N·m] (reaction-force-observer estimate for responses).
    pub torque_nm: [f64; NUM_JOINTS],
}

impl JointState {
    /// The nine values in the order θ1..3, θ̇1..3, τ1..3 (the policy's layout).
    pub fn to_array(&self) -> [f64; 3 * NUM_JOINTS] {
        let mut out = [0.0; 3 * NUM_JOINTS];
        out[..3].copy_from_slice(&self.theta_rad);
        out[3..6].copy_from_slice(&self.omega_rad_s);
        out[6..].copy_from_slice(&self.torque_nm);
        out
    }

    /// Inverse of [`JointState::to_array`].
    pub fn from_array(v: &[f64; 3 * NUM_JOINTS]) -> Self {
        let mut s = Self::default();
        s.theta_rad.copy_from_slice(&v[..3]);
        s.omega_rad_s.copy_from_slice(&v[3..6]);
        s.torque_nm.copy_from_slice(&v[6..]);
        s
    }
}

/// One value per arm of a master–slave pair.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pair<T> {
    /// The arm a person (or the simulated operator) holds.
    pub master: T,
    /// The arm that touches the environment.
    pub slave: T,
}

impl<T> Pair<T> {
    /// Applies `f` to both arms.
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> Pair<U> {
        Pair {
            master: f(self.master),
            slave: f(self.slave),
        }
    }
}
