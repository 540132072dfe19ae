//! Policies that replace the master in autonomous runs: the learned CNN-LSTM of the
//! paper and the baselines (motion copying, slave replay) live here.
//!
//! A [`Policy`] is called every 20 ms ([`control::POLICY_PERIOD_S`]) with the slave's
//! response and the frequency command, and returns the predicted master response for
//! the next step; the controller commands the slave with it exactly as it did with the
//! real master (`θ_cmd = θ̂_m`, `θ̇_cmd = θ̂̇_m`, `τ_cmd = −τ̂_m`). This crate depends on
//! neither backend.

use control::JointState;

/// What a policy sees at one 20 ms step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The slave's response `{θ, θ̇, τ_res}`.
    pub slave: JointState,
    /// The frequency command [Hz] (the paper's FFT-peak label).
    pub freq_cmd_hz: f64,
}

/// Predicts the master's next response from the slave's response and a frequency command.
pub trait Policy {
    /// The predicted master response `{θ̂_m, θ̂̇_m, τ̂_m}` 20 ms ahead.
    fn step(&mut self, obs: &Observation) -> JointState;

    /// Clears recurrent state at the start of a trial.
    fn reset(&mut self) {}
}

/// Any closure is a (stateless or self-contained) policy.
impl<F: FnMut(&Observation) -> JointState> Policy for F {
    fn step(&mut self, obs: &Observation) -> JointState {
        self(obs)
    }
}

/// The slave's command for a policy's prediction: eq. (4) of the paper.
pub fn slave_command(prediction: &JointState) -> JointState {
    JointState {
        theta_rad: prediction.theta_rad,
        omega_rad_s: prediction.omega_rad_s,
        torque_nm: prediction.torque_nm.map(|t| -t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closure_is_a_policy_and_its_force_is_negated_for_the_slave() {
        let mut hold = |obs: &Observation| JointState {
            torque_nm: [obs.freq_cmd_hz; 3],
            ..obs.slave
        };
        let obs = Observation {
            slave: JointState {
                theta_rad: [0.1, 0.2, 0.3],
                ..Default::default()
            },
            freq_cmd_hz: 1.5,
        };
        let pred = hold.step(&obs);
        assert_eq!(pred.theta_rad, [0.1, 0.2, 0.3]);
        assert_eq!(slave_command(&pred).torque_nm, [-1.5; 3]);
    }
}
