//! Policies that replace the master in autonomous runs: the learned CNN-LSTM of the
//! paper and the baselines (motion copying, slave replay) live here.
//!
//! A [`Policy`] is called every 20 ms ([`control::POLICY_PERIOD_S`]) with the slave's
//! response and the frequency command, and returns the predicted master response for
//! the next step; the controller commands the slave with it exactly as it did with the
//! real master (`θ_cmd = θ̂_m`, `θ̇_cmd = θ̂̇_m`, `τ_cmd = −τ̂_m`). This crate depends on
//! neither backend.

pub mod baselines;
pub mod bench;
mod cell;
pub mod cnn_lstm;
pub mod dataset;
mod error;
mod features;
mod gemv;
mod kernel;
pub mod lstm;
pub mod model;
pub mod train;
pub mod training_data;

#[cfg(test)]
mod testdata;

use control::JointState;

pub use error::ConfigError;

/// Fixes Candle's CPU thread count for the process, once, and returns it. Call it at
/// the start of `main`, before any other thread exists (it sets an environment variable).
///
/// Candle (0.11.1) decides how many threads a matrix product may use on every product:
/// `cpu_backend::MatMul` calls `utils::get_num_threads()`, which, unless
/// `RAYON_NUM_THREADS` is set, recomputes the physical core count from `/sys` and
/// `/proc/cpuinfo` (`num_cpus::get_physical`) each time. Measured on a 2-core VM with
/// `strace -f -c` over one `simbench erase` trial with the shipped ensemble: 11,250
/// opens of `/proc/cpuinfo`, 15 per policy step, and 0.14–0.20 s of the trial's
/// 0.39–0.44 s in the kernel. The count cannot change within a run, so the fix upstream
/// is to cache it in a `OnceLock` beside the thread pool it sizes. Until then this
/// resolves it once, the same way Candle does, and sets `RAYON_NUM_THREADS` to it, which
/// `get_num_threads` reads before anything else: the same thread count, so the same
/// numbers, without the system calls (the same trial then opens `/proc/cpuinfo` once,
/// and makes 38 `read` calls in all instead of 22,534). A value the user set is kept.
pub fn fix_thread_count() -> usize {
    let resolved = candle_core::utils::get_num_threads();
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", resolved.to_string());
    }
    resolved
}

/// What a policy sees at one 20 ms step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The slave's response `{θ, θ̇, τ_res}`.
    pub slave: JointState,
    /// The frequency command \[Hz\] (the paper's FFT-peak label).
    pub freq_cmd_hz: f64,
}

/// Why a policy could not produce its next prediction.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// The network's inference failed inside Candle.
    #[error("policy step failed: {0}")]
    Inference(#[from] candle_core::Error),
}

/// Predicts the master's next response from the slave's response and a frequency command.
pub trait Policy {
    /// The predicted master response `{θ̂_m, θ̂̇_m, τ̂_m}` 20 ms ahead.
    fn step(&mut self, obs: &Observation) -> Result<JointState, PolicyError>;

    /// Clears recurrent state at the start of a trial.
    fn reset(&mut self) {}
}

/// Any closure is a (stateless or self-contained) policy.
impl<F: FnMut(&Observation) -> JointState> Policy for F {
    fn step(&mut self, obs: &Observation) -> Result<JointState, PolicyError> {
        Ok(self(obs))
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
        let pred = hold.step(&obs).expect("a closure cannot fail");
        assert_eq!(pred.theta_rad, [0.1, 0.2, 0.3]);
        assert_eq!(slave_command(&pred).torque_nm, [-1.5; 3]);
    }
}

/// A scripted stroke, the test harness of the environments (not a learned skill): joint
/// 1 swings sinusoidally about a fixed pose while a constant torque command presses
/// the tool down. It knows nothing of the environment, so the same script meets
/// different heights with different forces.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptedStroke {
    /// Pose the stroke swings about \[rad\].
    pub center_rad: [f64; 3],
    /// Amplitude of joint 1 \[rad\].
    pub amplitude_rad: f64,
    /// Stroke frequency \[Hz\].
    pub freq_hz: f64,
    /// Torque the slave should exert on the environment [N·m] (its force command).
    pub press_torque_nm: [f64; 3],
    /// Time over which the script moves from where the slave starts to `center_rad`,
    /// and the amplitude and the press ramp up from zero \[s\].
    pub ramp_s: f64,
    time_s: f64,
    start_rad: Option<[f64; 3]>,
}

impl ScriptedStroke {
    /// A stroke starting at time zero.
    pub fn new(
        center_rad: [f64; 3],
        amplitude_rad: f64,
        freq_hz: f64,
        press_torque_nm: [f64; 3],
        ramp_s: f64,
    ) -> Self {
        Self {
            center_rad,
            amplitude_rad,
            freq_hz,
            press_torque_nm,
            ramp_s,
            time_s: 0.0,
            start_rad: None,
        }
    }
}

impl Policy for ScriptedStroke {
    fn step(&mut self, obs: &Observation) -> Result<JointState, PolicyError> {
        let start = *self.start_rad.get_or_insert(obs.slave.theta_rad);
        // the prediction is for the next step, 20 ms ahead
        self.time_s += control::POLICY_PERIOD_S;
        let t = self.time_s;
        let w = std::f64::consts::TAU * self.freq_hz;
        let ramp = if self.ramp_s > 0.0 {
            (t / self.ramp_s).min(1.0)
        } else {
            1.0
        };
        // smoothstep from the start pose to the centre
        let blend = ramp * ramp * (3.0 - 2.0 * ramp);
        let mut theta: [f64; 3] =
            std::array::from_fn(|j| start[j] + blend * (self.center_rad[j] - start[j]));
        let mut omega = [0.0; 3];
        theta[0] += ramp * self.amplitude_rad * (w * t).sin();
        omega[0] = ramp * self.amplitude_rad * w * (w * t).cos();
        // the master's reaction is the negative of what the slave should exert
        Ok(JointState {
            theta_rad: theta,
            omega_rad_s: omega,
            torque_nm: self.press_torque_nm.map(|x| -ramp * x),
        })
    }

    fn reset(&mut self) {
        self.time_s = 0.0;
        self.start_rad = None;
    }
}
