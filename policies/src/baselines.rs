//! The baselines of the paper's evaluation: replaying a recorded demonstration.
//!
//! **Motion copying** (Yokokura et al. 2008, as the paper uses it) replays the master's
//! recorded responses as the slave's commands; **slave replay** (conventional imitation)
//! replays the slave's own recorded responses. Both play a demonstration recorded at
//! `demo_freq_hz` at a target frequency by rescaling its time axis by
//! `target / demo` (linear interpolation between the 1 kHz samples), and the trial loop
//! holds each 20 ms command (a zero-order hold). What happens to the recorded velocities
//! is a [`Velocities`] choice: the paper rescales "the time axis of the data", which moves
//! every recorded value in time and leaves it as it was ([`Velocities::Recorded`], the
//! default), so the velocity command is the demonstration's speed whatever the target;
//! [`Velocities::Rescaled`] multiplies them by the time factor, so the velocity command
//! is the derivative of the angle command. Torques are never scaled. When the rescaled
//! clock runs past the recording, playback loops over a whole number of cycles of its
//! steady part, so the seam joins like phases.

use control::JointState;

use crate::{Observation, Policy, PolicyError};

/// What a [`Replay`] plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplaySource {
    /// The master's responses: `θ_cmd = θ_m`, `τ_cmd = −τ_m` (motion copying).
    Master,
    /// The slave's responses: `θ_cmd = θ_s`, `τ_cmd = τ_s` (conventional imitation).
    Slave,
}

/// What a replay at another frequency does with the recorded velocities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Velocities {
    /// The recorded values, moved in time only (the paper's time-axis rescaling).
    #[default]
    Recorded,
    /// Multiplied by `target / demo`, consistent with the rescaled angles.
    Rescaled,
}

/// Why a recording cannot be replayed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// Fewer than two samples, or a sample rate that is not positive.
    #[error("a replay needs at least two samples at a positive rate")]
    Recording {
        /// Samples recorded.
        samples: usize,
        /// Their rate \[Hz\].
        rate_hz: f64,
    },
    /// The demonstration's or the target frequency is not positive.
    #[error("replay frequencies must be positive (demonstration {demo_freq_hz} Hz, target {target_freq_hz} Hz)")]
    Frequencies {
        /// Frequency the demonstration was recorded at \[Hz\].
        demo_freq_hz: f64,
        /// Frequency to play it at \[Hz\].
        target_freq_hz: f64,
    },
    /// The recording after `steady_from_s` is shorter than one cycle.
    #[error("the recording's steady part ({steady_s:.2} s from {from_s:.2} s) holds no whole cycle at {demo_freq_hz} Hz")]
    NoWholeCycle {
        /// Length of the steady part \[s\].
        steady_s: f64,
        /// Where it starts \[s\].
        from_s: f64,
        /// The demonstration's frequency \[Hz\].
        demo_freq_hz: f64,
    },
}

/// A recorded demonstration played back at another frequency.
#[derive(Debug, Clone)]
pub struct Replay {
    /// Recorded states at `rate_hz`, already in the policy's output convention (a master
    /// response whose negated torque is the slave's force command).
    states: Vec<JointState>,
    rate_hz: f64,
    /// Time scale: recording seconds per trial second.
    scale: f64,
    /// Factor on the recorded velocities: `scale` or 1.
    velocity_factor: f64,
    /// Start and length of the looped part of the recording \[s\].
    loop_start_s: f64,
    loop_len_s: f64,
    time_s: f64,
}

impl Replay {
    /// Plays `recorded` (sampled at `rate_hz`, recorded at `demo_freq_hz`) at
    /// `target_freq_hz`, its velocities as `velocities` says; loops from `steady_from_s`
    /// over whole cycles.
    pub fn new(
        recorded: &[JointState],
        source: ReplaySource,
        velocities: Velocities,
        rate_hz: f64,
        demo_freq_hz: f64,
        target_freq_hz: f64,
        steady_from_s: f64,
    ) -> Result<Self, ReplayError> {
        if recorded.len() < 2 || !(rate_hz > 0.0) {
            return Err(ReplayError::Recording {
                samples: recorded.len(),
                rate_hz,
            });
        }
        if !(demo_freq_hz > 0.0 && target_freq_hz > 0.0) {
            return Err(ReplayError::Frequencies {
                demo_freq_hz,
                target_freq_hz,
            });
        }
        let length_s = (recorded.len() - 1) as f64 / rate_hz;
        let start = steady_from_s.clamp(0.0, length_s);
        let cycles = ((length_s - start) * demo_freq_hz).floor();
        if cycles < 1.0 {
            return Err(ReplayError::NoWholeCycle {
                steady_s: length_s - start,
                from_s: start,
                demo_freq_hz,
            });
        }
        let states = recorded
            .iter()
            .map(|s| match source {
                ReplaySource::Master => *s,
                ReplaySource::Slave => JointState {
                    torque_nm: s.torque_nm.map(|t| -t),
                    ..*s
                },
            })
            .collect();
        Ok(Self {
            states,
            rate_hz,
            scale: target_freq_hz / demo_freq_hz,
            velocity_factor: match velocities {
                Velocities::Recorded => 1.0,
                Velocities::Rescaled => target_freq_hz / demo_freq_hz,
            },
            loop_start_s: start,
            loop_len_s: cycles / demo_freq_hz,
            time_s: 0.0,
        })
    }

    /// What the replay commands for trial time `t_s` (the recording at `t_s` times the
    /// time scale): the master response a trial's policy step returns for the step whose
    /// output is due at `t_s`.
    pub fn state_at_trial_time(&self, t_s: f64) -> JointState {
        self.at(t_s * self.scale)
    }

    /// The recorded state at recording time `s`, linearly interpolated, velocities
    /// times `velocity_factor`.
    fn at(&self, mut s: f64) -> JointState {
        let end = self.loop_start_s + self.loop_len_s;
        if s > end {
            s = self.loop_start_s + (s - self.loop_start_s) % self.loop_len_s;
        }
        let x = s * self.rate_hz;
        let k = (x.floor() as usize).min(self.states.len() - 2);
        let a = (x - k as f64).clamp(0.0, 1.0);
        let (p, q) = (&self.states[k], &self.states[k + 1]);
        let lerp = |u: &[f64; 3], v: &[f64; 3]| -> [f64; 3] {
            std::array::from_fn(|j| u[j] + a * (v[j] - u[j]))
        };
        let omega = lerp(&p.omega_rad_s, &q.omega_rad_s);
        JointState {
            theta_rad: lerp(&p.theta_rad, &q.theta_rad),
            omega_rad_s: omega.map(|w| w * self.velocity_factor),
            torque_nm: lerp(&p.torque_nm, &q.torque_nm),
        }
    }
}

impl Policy for Replay {
    fn step(&mut self, _obs: &Observation) -> Result<JointState, PolicyError> {
        // like the network, the output is the state 20 ms ahead
        self.time_s += control::POLICY_PERIOD_S;
        Ok(self.at(self.time_s * self.scale))
    }

    fn reset(&mut self) {
        self.time_s = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(freq_hz: f64, rate_hz: f64, secs: f64) -> Vec<JointState> {
        (0..=(secs * rate_hz) as usize)
            .map(|k| {
                let t = k as f64 / rate_hz;
                let w = std::f64::consts::TAU * freq_hz;
                JointState {
                    theta_rad: [(w * t).sin(), 0.0, 0.0],
                    omega_rad_s: [w * (w * t).cos(), 0.0, 0.0],
                    torque_nm: [0.1, 0.2, 0.3],
                }
            })
            .collect()
    }

    /// A 1 Hz recording played at 2 Hz: the angles follow the rescaled clock; the
    /// velocities are the recording's at the rescaled instant (the paper's rescaling of
    /// the data's time axis) or the rescaled angle's derivative, twice as large.
    #[test]
    fn rescaling_time_plays_the_recording_at_the_target_frequency() {
        let rec = sine(1.0, 1000.0, 10.0);
        let obs = Observation {
            slave: JointState::default(),
            freq_cmd_hz: 2.0,
        };
        assert_eq!(Velocities::default(), Velocities::Recorded);
        for (velocities, factor) in [(Velocities::Recorded, 1.0), (Velocities::Rescaled, 2.0)] {
            let mut fast = Replay::new(
                &rec,
                ReplaySource::Master,
                velocities,
                1000.0,
                1.0,
                2.0,
                2.0,
            )
            .expect("replay");
            // 30 s of commands: past the recording's end, so the loop is exercised too
            for k in 1..=1500 {
                let s = fast.step(&obs).expect("step");
                let t = k as f64 * 0.02;
                let w = std::f64::consts::TAU * 2.0;
                let w_demo = std::f64::consts::TAU;
                assert!((s.theta_rad[0] - (w * t).sin()).abs() < 1e-3, "θ at {t} s");
                assert!(
                    (s.omega_rad_s[0] - factor * w_demo * (w * t).cos()).abs() < 2e-2,
                    "{velocities:?}: θ̇ at {t} s"
                );
                assert_eq!(s.torque_nm, [0.1, 0.2, 0.3]);
            }
        }
    }

    #[test]
    fn slave_replay_commands_the_slaves_own_force() {
        let rec = sine(1.0, 1000.0, 3.0);
        let mut r = Replay::new(
            &rec,
            ReplaySource::Slave,
            Velocities::Recorded,
            1000.0,
            1.0,
            1.0,
            0.0,
        )
        .expect("replay");
        let obs = Observation {
            slave: JointState::default(),
            freq_cmd_hz: 1.0,
        };
        let cmd = crate::slave_command(&r.step(&obs).expect("step"));
        assert_eq!(cmd.torque_nm, [0.1, 0.2, 0.3]);
    }

    #[test]
    fn a_recording_without_a_whole_cycle_is_refused() {
        let rec = sine(1.0, 1000.0, 1.5);
        let e = Replay::new(
            &rec,
            ReplaySource::Master,
            Velocities::Recorded,
            1000.0,
            1.0,
            1.0,
            1.0,
        )
        .expect_err("too short");
        assert!(matches!(e, ReplayError::NoWholeCycle { .. }), "{e}");
        assert_eq!(
            e.to_string(),
            "the recording's steady part (0.50 s from 1.00 s) holds no whole cycle at 1 Hz"
        );
    }

    #[test]
    fn a_bad_recording_or_frequency_is_refused_with_its_values() {
        let rec = sine(1.0, 1000.0, 3.0);
        let e = Replay::new(
            &rec[..1],
            ReplaySource::Master,
            Velocities::Recorded,
            1000.0,
            1.0,
            1.0,
            0.0,
        )
        .expect_err("one sample");
        assert_eq!(
            e.to_string(),
            "a replay needs at least two samples at a positive rate"
        );
        let e = Replay::new(
            &rec,
            ReplaySource::Master,
            Velocities::Recorded,
            1000.0,
            1.5,
            -2.0,
            0.0,
        )
        .expect_err("negative target");
        assert_eq!(
            e.to_string(),
            "replay frequencies must be positive (demonstration 1.5 Hz, target -2 Hz)"
        );
    }
}
