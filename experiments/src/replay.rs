//! The preliminary experiment of §IV-B (`simbench replay`). A demonstration at 2.17 Hz
//! is recorded under bilateral control, then the slave alone is driven with (a) the
//! recorded master responses as commands (the paper's approach: `θ_cmd = θ_m`,
//! `τ_cmd = −τ_m`) and (b) the recorded slave responses (`θ_cmd = θ_s`, `τ_cmd = τ_s`).

use anyhow::Context;
use control::JointState;
use serde::Serialize;
use sim::{tasks, CollectPlan, DeviceParams};

use sim::{Eraser, SimRig};

use crate::collect::{self, DemoObserver, SimulatedOperator};
use crate::observe::TickObserver;
use crate::rigloop::SlaveLoop;

/// How a replay compares with the original slave response (fundamental of θ_s1).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ReplayComparison {
    /// |θ_s1 replay| / |θ_s1 original| at the stroke frequency [-].
    pub amplitude_ratio: f64,
    /// Phase lag of the replay behind the original \[deg\] (positive: lags).
    pub phase_lag_deg: f64,
    /// Erased fraction of the working area in the replay [-].
    pub erased_fraction: f64,
}

/// The experiment's result.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    /// Metronome frequency of the demonstration \[Hz\].
    pub freq_cmd_hz: f64,
    /// Its FFT label \[Hz\].
    pub label_freq_hz: f64,
    /// Paper height \[cm\].
    pub height_cm: f64,
    /// (a) master responses as commands.
    pub master_replay: ReplayComparison,
    /// (b) slave responses as commands.
    pub slave_replay: ReplayComparison,
    /// Amplitude and phase of the master's θ_m1 against the slave's θ_s1 in the
    /// demonstration (the person's lead).
    pub master_vs_slave: ReplayComparison,
}

/// Complex amplitude of `x` at `freq_hz` over the samples from `skip`.
fn phasor(x: &[f64], freq_hz: f64, skip: usize) -> (f64, f64) {
    let w = std::f64::consts::TAU * freq_hz * control::CONTROL_PERIOD_S;
    let n = x.len().saturating_sub(skip).max(1) as f64;
    let mean = x.iter().skip(skip).sum::<f64>() / n;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate().skip(skip) {
        re += (v - mean) * (w * k as f64).cos();
        im -= (v - mean) * (w * k as f64).sin();
    }
    (re / n, im / n)
}

fn compare(
    replay: &[f64],
    original: &[f64],
    freq_hz: f64,
    skip: usize,
    erased: f64,
) -> ReplayComparison {
    let (a, b) = (
        phasor(replay, freq_hz, skip),
        phasor(original, freq_hz, skip),
    );
    let ratio = a.0.hypot(a.1) / b.0.hypot(b.1);
    let lag = (b.1.atan2(b.0) - a.1.atan2(a.0)).to_degrees();
    let lag = (lag + 540.0).rem_euclid(360.0) - 180.0;
    ReplayComparison {
        amplitude_ratio: ratio,
        phase_lag_deg: lag,
        erased_fraction: erased,
    }
}

/// The traces of the paper's Figs. 9–10: θ_s1 and τ_s1 of the original slave response
/// and of both replays, at 1 kHz.
#[derive(Debug, Clone)]
pub struct ReplayTraces {
    /// Time \[s\].
    pub time_s: Vec<f64>,
    /// θ_s1 \[rad\]: original, (a) master responses as commands, (b) slave responses.
    pub theta_s1_rad: [Vec<f64>; 3],
    /// τ_s1 \[N·m\], in the same order.
    pub tau_s1_nm: [Vec<f64>; 3],
    /// Samples before the compared window (the first 3 s).
    pub skip: usize,
}

/// Records the demonstration and runs both replays. `observer(part)` watches each part
/// (`demo/`, `replay_master/`, `replay_slave/`).
pub fn run<O>(
    plan: &CollectPlan,
    device: &DeviceParams,
    freq_hz: f64,
    height_m: f64,
    seed: u64,
    observer: impl Fn(&str) -> O,
) -> anyhow::Result<(ReplayReport, ReplayTraces)>
where
    O: TickObserver<SimRig<Eraser>> + DemoObserver<SimRig<Eraser>, SimulatedOperator>,
{
    let erase = plan
        .erase
        .clone()
        .context("the plan's erase scenario was not loaded")?;
    let spec = collect::EpisodeSpec {
        index: 0,
        freq_hz,
        height_m,
        seed,
        duration_s: plan.duration_s,
    };
    let (demo, entry) = collect::demonstrate(
        device,
        &erase,
        &plan.operator,
        plan.slave_offset.as_ref(),
        spec,
        &mut observer("demo/"),
    )?;
    let mut params = erase.clone();
    params.paper_height_m = height_m;
    // the replays run on a fresh rig with another seed (another power-on: the encoders'
    // phase differs), so agreement is not bit-for-bit determinism
    let replay = |prefix: &str,
                  commands: &dyn Fn(usize) -> JointState,
                  ticks: usize|
     -> anyhow::Result<(Vec<JointState>, f64)> {
        let rig =
            tasks::eraser_rig(device.clone(), &params, seed.wrapping_add(1))?.without_master();
        let mut obs = observer(prefix);
        TickObserver::on_start(&mut obs, &rig)?;
        let mut lp = SlaveLoop::new(rig)?;
        let out = drive(&mut lp, commands, ticks, &mut obs)?;
        Ok((out, lp.rig.env().erased_fraction()))
    };
    analyse(&demo, entry.label_freq_hz, freq_hz, height_m, replay)
}

/// Drives the slave of `lp` with `commands(k)` for `ticks` ticks; its responses.
pub fn drive<R: control::Rig>(
    lp: &mut SlaveLoop<R>,
    commands: &dyn Fn(usize) -> JointState,
    ticks: usize,
    obs: &mut impl TickObserver<R>,
) -> anyhow::Result<Vec<JointState>> {
    let mut out = Vec::with_capacity(ticks);
    for k in 0..ticks {
        crate::interrupt::check()?;
        let command = commands(k);
        let tick = lp.tick(&command)?;
        TickObserver::on_tick(obs, &lp.rig, &tick, Some(&command))?;
        out.push(tick.response.slave);
    }
    Ok(out)
}

/// Both replays of the demonstration `demo` (a dataset episode at 1 kHz, labelled
/// `label_freq_hz`) and how each compares with its slave response. `replay(part,
/// commands, ticks)` drives a slave, on whatever rig, with `commands(k)` for `ticks`
/// ticks, and returns its responses and the erased fraction (NaN where nothing
/// measures it, as on the devices).
pub fn analyse(
    demo: &policies::dataset::Episode,
    label_freq_hz: f64,
    freq_hz: f64,
    height_m: f64,
    mut replay: impl FnMut(
        &str,
        &dyn Fn(usize) -> JointState,
        usize,
    ) -> anyhow::Result<(Vec<JointState>, f64)>,
) -> anyhow::Result<(ReplayReport, ReplayTraces)> {
    let col = |name: &str| {
        demo.column(name)
            .map(<[f64]>::to_vec)
            .with_context(|| format!("no column {name}"))
    };
    let (master, slave) = (
        collect::arm_states(demo, "master")?,
        collect::arm_states(demo, "slave")?,
    );
    let ticks = master.len();
    // (a) θ_cmd = θ_m, τ_cmd = −τ_m; (b) θ_cmd = θ_s, τ_cmd = τ_s
    let (from_master, erased_a) = replay(
        "replay_master/",
        &|k| JointState {
            torque_nm: master[k].torque_nm.map(|t| -t),
            ..master[k]
        },
        ticks,
    )?;
    let (from_slave, erased_b) = replay("replay_slave/", &|k| slave[k], ticks)?;
    let th = |v: &[JointState]| v.iter().map(|s| s.theta_rad[0]).collect::<Vec<_>>();
    let tau = |v: &[JointState]| v.iter().map(|s| s.torque_nm[0]).collect::<Vec<_>>();
    let skip = (3.0 / control::CONTROL_PERIOD_S) as usize;
    let f = label_freq_hz;
    let original = th(&slave);
    let report = ReplayReport {
        freq_cmd_hz: freq_hz,
        label_freq_hz: f,
        height_cm: 100.0 * height_m,
        master_replay: compare(&th(&from_master), &original, f, skip, erased_a),
        slave_replay: compare(&th(&from_slave), &original, f, skip, erased_b),
        master_vs_slave: compare(&th(&master), &original, f, skip, f64::NAN),
    };
    let traces = ReplayTraces {
        time_s: col("time_s")?,
        theta_s1_rad: [original, th(&from_master), th(&from_slave)],
        tau_s1_nm: [tau(&slave), tau(&from_master), tau(&from_slave)],
        skip,
    };
    Ok((report, traces))
}
