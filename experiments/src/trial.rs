//! One trial of a task on any [`Rig`]: a policy replaces the master every 20 ms, the
//! 1 kHz controller drives the slave.

use control::{JointState, Rig, POLICY_PERIOD_S};
use policies::{slave_command, Observation, Policy};
use serde::Serialize;

use crate::observe::TickObserver;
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
    /// Force of the environment on the tool \[N\] per tick, where the rig knows it (a
    /// simulation does; on hardware it is not measured, and the log says so by `None`).
    pub env_force_n: Option<Vec<[f64; 3]>>,
}

impl TrialLog {
    /// An empty log with room for `ticks` ticks (a trial's log is never reallocated).
    pub fn with_capacity(ticks: usize) -> Self {
        Self {
            time_s: Vec::with_capacity(ticks),
            slave: Vec::with_capacity(ticks),
            command: Vec::with_capacity(ticks),
            env_force_n: None,
        }
    }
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
    /// and command (θ, θ̇, τ of each joint) and, where the log has it, the environment's
    /// force on the tool.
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
        if self.env_force_n.is_some() {
            text.push_str(",env_force_x_n,env_force_y_n,env_force_z_n");
        }
        text.push('\n');
        for k in (0..self.time_s.len()).step_by(every.max(1)) {
            let _ = write!(text, "{:.3}", self.time_s[k]);
            for s in [&self.slave[k], &self.command[k]] {
                for v in s.to_array() {
                    let _ = write!(text, ",{v:.6e}");
                }
            }
            if let Some(force) = &self.env_force_n {
                for v in force[k] {
                    let _ = write!(text, ",{v:.6e}");
                }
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

/// Runs `policy` on the slave loop `lp` for `duration_s` with frequency command
/// `freq_cmd_hz`; `observer` sees every tick. Returns the log (without the
/// environment's force, which only the caller's rig may know).
pub fn run<R: Rig>(
    lp: &mut SlaveLoop<R>,
    policy: &mut dyn Policy,
    freq_cmd_hz: f64,
    duration_s: f64,
    observer: &mut impl TickObserver<R>,
) -> anyhow::Result<TrialLog> {
    let ticks = (duration_s / control::CONTROL_PERIOD_S).round() as usize;
    let per_policy = (POLICY_PERIOD_S / control::CONTROL_PERIOD_S).round() as usize;
    policy.reset();
    let mut log = TrialLog::with_capacity(ticks);
    let mut command = JointState::default();
    let mut pending: Option<(usize, JointState)> = None;
    let latency = (POLICY_LATENCY_S / control::CONTROL_PERIOD_S).round() as usize;
    let mut response = JointState::default();
    observer.on_start(&lp.rig)?;
    for k in 0..ticks {
        if k % per_policy == 0 {
            if k == 0 {
                let angles = lp.rig.read_angles()?;
                response.theta_rad = angles.slave;
            }
            let prediction = policy.step(&Observation {
                slave: response,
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
        let tick = lp.tick(&command)?;
        response = tick.response.slave;
        log.time_s.push(tick.time_s);
        log.slave.push(response);
        log.command.push(command);
        observer.on_tick(&lp.rig, &tick, Some(&command))?;
    }
    Ok(log)
}

/// How the policy thread of [`run_on_policy_thread`] kept up.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct PolicyTiming {
    /// Policy steps taken.
    pub steps: u64,
    /// Steps whose prediction was not ready when due (`POLICY_LATENCY_S` after the
    /// observation): the previous command held until it came.
    pub late: u64,
    /// The longest step, observation sent to prediction back \[s\].
    pub max_step_s: f64,
}

/// [`run`] with the policy on its own thread, for a rig whose ticks do not wait (a
/// device's servo loop): the control loop sends each 20 ms observation to the policy
/// thread and takes the prediction `POLICY_LATENCY_S` later, as [`run`] applies it, but
/// never waits for it: a prediction that is late leaves the previous command in force
/// until it arrives, and is counted. When every step is on time the commands are
/// those of [`run`] tick for tick. The first step, before the first tick, is taken on
/// the control thread as in [`run`].
pub fn run_on_policy_thread<R: Rig>(
    lp: &mut SlaveLoop<R>,
    policy: &mut (dyn Policy + Send),
    freq_cmd_hz: f64,
    duration_s: f64,
    observer: &mut impl TickObserver<R>,
) -> anyhow::Result<(TrialLog, PolicyTiming)> {
    use std::sync::mpsc;
    use std::time::Instant;
    let ticks = (duration_s / control::CONTROL_PERIOD_S).round() as usize;
    let per_policy = (POLICY_PERIOD_S / control::CONTROL_PERIOD_S).round() as usize;
    let latency = (POLICY_LATENCY_S / control::CONTROL_PERIOD_S).round() as usize;
    policy.reset();
    let mut log = TrialLog::with_capacity(ticks);
    let mut timing = PolicyTiming::default();
    let angles = lp.rig.read_angles()?;
    let first = policy.step(&Observation {
        slave: JointState {
            theta_rad: angles.slave,
            ..Default::default()
        },
        freq_cmd_hz,
    })?;
    timing.steps = 1;
    let mut command = slave_command(&first);
    observer.on_start(&lp.rig)?;
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let (to_policy, observations) = mpsc::channel::<Observation>();
        let (to_control, predictions) = mpsc::channel::<(anyhow::Result<JointState>, f64)>();
        let worker = scope.spawn(move || {
            for obs in observations {
                let t0 = Instant::now();
                let p = policy.step(&obs).map_err(anyhow::Error::from);
                if to_control.send((p, t0.elapsed().as_secs_f64())).is_err() {
                    break;
                }
            }
        });
        let result = (|| -> anyhow::Result<()> {
            // steps sent and not yet back: the tick each is due
            let mut in_flight = std::collections::VecDeque::<usize>::new();
            let mut late_marked = false;
            let mut response = JointState::default();
            for k in 0..ticks {
                if k > 0 && k % per_policy == 0 {
                    to_policy
                        .send(Observation {
                            slave: response,
                            freq_cmd_hz,
                        })
                        .map_err(|_| anyhow::anyhow!("the policy thread stopped"))?;
                    in_flight.push_back(k + latency);
                }
                if let Some(&due) = in_flight.front() {
                    if k >= due {
                        match predictions.try_recv() {
                            Ok((p, cost_s)) => {
                                command = slave_command(&p?);
                                timing.steps += 1;
                                timing.max_step_s = timing.max_step_s.max(cost_s);
                                in_flight.pop_front();
                                late_marked = false;
                            }
                            Err(mpsc::TryRecvError::Empty) => {
                                if !late_marked {
                                    timing.late += 1;
                                    late_marked = true;
                                }
                            }
                            Err(mpsc::TryRecvError::Disconnected) => {
                                anyhow::bail!("the policy thread stopped")
                            }
                        }
                    }
                }
                crate::interrupt::check()?;
                let tick = lp.tick(&command)?;
                response = tick.response.slave;
                log.time_s.push(tick.time_s);
                log.slave.push(response);
                log.command.push(command);
                observer.on_tick(&lp.rig, &tick, Some(&command))?;
            }
            // steps still out when the trial ended were late too
            timing.late += in_flight.len() as u64 - u64::from(late_marked);
            Ok(())
        })();
        // the worker ends after the step it is in: no more observations, nobody to
        // answer to
        drop(to_policy);
        drop(predictions);
        worker
            .join()
            .map_err(|_| anyhow::anyhow!("the policy thread panicked"))?;
        result
    })?;
    Ok((log, timing))
}
