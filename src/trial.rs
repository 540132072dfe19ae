//! One trial of a task: a policy replaces the master every 20 ms, the 1 kHz controller
//! drives the slave in its environment.

use control::{JointState, Pair, Rig, POLICY_PERIOD_S};
use policies::{slave_command, Observation, Policy};
use serde::Serialize;
use sim::{Environment, SimRig};

use crate::rigloop::SlaveLoop;

/// The time series of a trial (1 kHz).
#[derive(Debug, Clone, Default)]
pub struct TrialLog {
    /// Simulated time \[s\].
    pub time_s: Vec<f64>,
    /// Slave response per tick.
    pub slave: Vec<JointState>,
    /// Slave command per tick.
    pub command: Vec<JointState>,
    /// Force of the environment on the tool \[N\] per tick.
    pub env_force_n: Vec<[f64; 3]>,
}

/// Summary of the slave's motion over a trial.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MotionSummary {
    /// FFT peak frequency of θ_s1 \[Hz\], after the first second.
    pub peak_freq_hz: Option<f64>,
    /// Peak |τ_res| per joint [N·m].
    pub peak_torque_nm: [f64; 3],
    /// Half the peak-to-peak swing of θ_s1 after the first second \[rad\].
    pub theta1_amplitude_rad: f64,
}

impl TrialLog {
    /// Peak frequency, torque peaks and stroke amplitude.
    pub fn summary(&self) -> MotionSummary {
        let skip = (1.0 / control::CONTROL_PERIOD_S) as usize;
        let theta1: Vec<f64> = self
            .slave
            .iter()
            .skip(skip)
            .map(|s| s.theta_rad[0])
            .collect();
        let peak_torque_nm = self.slave.iter().fold([0.0f64; 3], |acc, s| {
            std::array::from_fn(|j| acc[j].max(s.torque_nm[j].abs()))
        });
        let (lo, hi) = theta1
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        MotionSummary {
            peak_freq_hz: control::peak_frequency_hz(&theta1, 1.0 / control::CONTROL_PERIOD_S),
            peak_torque_nm,
            theta1_amplitude_rad: if theta1.is_empty() {
                0.0
            } else {
                0.5 * (hi - lo)
            },
        }
    }

    /// Writes the log as CSV, one row per `every`-th tick: time, the slave's response
    /// and command (θ, θ̇, τ of each joint) and the environment's force on the tool.
    /// Written under a temporary name and renamed, so a failed write leaves no partial
    /// file.
    pub fn write_csv(&self, path: &std::path::Path, every: usize) -> anyhow::Result<()> {
        use anyhow::Context;
        use std::fmt::Write as _;
        let mut text = String::from("time_s");
        for who in ["slave", "cmd"] {
            for (q, unit) in [("theta", "rad"), ("omega", "rad_s"), ("torque", "nm")] {
                for j in 1..=3 {
                    let _ = write!(text, ",{who}_{q}{j}_{unit}");
                }
            }
        }
        text.push_str(",env_force_x_n,env_force_y_n,env_force_z_n\n");
        for k in (0..self.time_s.len()).step_by(every.max(1)) {
            let _ = write!(text, "{:.3}", self.time_s[k]);
            for s in [&self.slave[k], &self.command[k]] {
                for v in s.to_array() {
                    let _ = write!(text, ",{v:.6e}");
                }
            }
            for v in self.env_force_n[k] {
                let _ = write!(text, ",{v:.6e}");
            }
            text.push('\n');
        }
        let tmp = path.with_extension("csv.part");
        std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
    }
}

/// Time from a policy's observation to its answer reaching the controller \[s\].
///
/// The paper's network predicts the master 20 ms ahead "considering the network
/// calculation time"; its answer is then held for the 20 ms policy period, which delays
/// it by 10 ms on average. With 10 ms of computation the held command is centred on the
/// instant it predicts, as the master's response was in the demonstrations. (Measured
/// with the 300-epoch model at 5.6 cm, 0.73–1.71 Hz: with no latency the trials ran
/// 5–26 % faster than commanded, with 20 ms 5–10 % slower: a lead or lag in the loop
/// compounds into the rhythm.)
pub const POLICY_LATENCY_S: f64 = 0.010;

/// Runs `policy` on `rig` for `duration_s` with frequency command `freq_cmd_hz`.
/// Returns the rig (its environment holds the task's metrics) and the log.
pub fn run<E: Environment>(
    rig: SimRig<E>,
    policy: &mut dyn Policy,
    freq_cmd_hz: f64,
    duration_s: f64,
    mut on_tick: impl FnMut(&SimRig<E>, &Pair<JointState>, &JointState) -> anyhow::Result<()>,
) -> anyhow::Result<(SimRig<E>, TrialLog)> {
    let mut lp = SlaveLoop::new(rig)?;
    let ticks = (duration_s / control::CONTROL_PERIOD_S).round() as usize;
    let per_policy = (POLICY_PERIOD_S / control::CONTROL_PERIOD_S).round() as usize;
    policy.reset();
    let mut log = TrialLog::default();
    let mut command = JointState::default();
    let mut pending: Option<(usize, JointState)> = None;
    let latency = (POLICY_LATENCY_S / control::CONTROL_PERIOD_S).round() as usize;
    let mut response: Pair<JointState> = Pair::default();
    for k in 0..ticks {
        if k % per_policy == 0 {
            if k == 0 {
                let angles = lp.rig.read_angles()?;
                response.slave.theta_rad = angles.slave;
            }
            let prediction = policy.step(&Observation {
                slave: response.slave,
                freq_cmd_hz,
            })?;
            if k == 0 {
                command = slave_command(&prediction);
            } else {
                pending = Some((k + latency, prediction));
            }
        }
        if let Some((at, prediction)) = pending {
            if at == k {
                command = slave_command(&prediction);
                pending = None;
            }
        }
        crate::interrupt::check()?;
        response = lp.tick(&command)?;
        let t = lp.rig.time_s();
        log.time_s.push(t);
        log.slave.push(response.slave);
        log.command.push(command);
        log.env_force_n.push(lp.rig.env_force_n());
        on_tick(&lp.rig, &response, &command)?;
    }
    Ok((lp.rig, log))
}
