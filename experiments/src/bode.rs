//! The frequency response `θ_s^res/θ_s^cmd` of one slave joint in free motion with
//! zero torque command (the paper's section IV-A, Fig. 8), measured with stepped sines
//! on any [`Rig`] ([`measure`], [`run_on`]) or on fresh simulated rigs in parallel
//! ([`run_sim`]).

use std::f64::consts::TAU;

use anyhow::Context;
use control::{JointState, Pair, Rig};
use serde::Serialize;
use sim::{DeviceParams, SimRig};

use crate::observe::TickObserver;
use crate::rigloop::{move_to_start, SlaveLoop, StartMove};

/// One point of a measured frequency response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BodePoint {
    /// Excitation frequency \[Hz\].
    pub freq_hz: f64,
    /// Magnitude of the response \[dB\].
    pub gain_db: f64,
    /// Phase of the response \[deg\].
    pub phase_deg: f64,
}

/// A validated Bode experiment.
#[derive(Debug, Clone, Serialize)]
pub struct BodeConfig {
    /// Joint index 0..3 (printed 1-based).
    pub joint: usize,
    /// Amplitude of the commanded sine \[rad\].
    pub amplitude_rad: f64,
    /// Frequencies to measure \[Hz\], ascending.
    pub freqs_hz: Vec<f64>,
    /// Slave pose around which the joint oscillates \[rad\].
    pub pose_rad: [f64; 3],
    /// Seconds to settle before measuring (at least 2 periods are added).
    pub settle_s: f64,
    /// Whole periods to measure over (at least 2 s worth are used).
    pub periods: usize,
    /// Seed of the simulation.
    pub seed: u64,
}

/// The measured response.
#[derive(Debug, Clone, Serialize)]
pub struct BodeResult {
    /// The −3 dB frequency \[Hz\] (first downward crossing, log-interpolated), if inside the range.
    pub bandwidth_hz: Option<f64>,
    /// Joint, 1-based.
    pub joint: usize,
    /// Amplitude of the commanded sine \[rad\].
    pub amplitude_rad: f64,
    /// Slave pose \[rad\].
    pub pose_rad: [f64; 3],
    /// Points of the response.
    pub points: Vec<BodePoint>,
}

/// Log-spaced frequencies from `min` to `max` \[Hz\].
pub fn log_space(min_hz: f64, max_hz: f64, n: usize) -> Vec<f64> {
    if n <= 1 {
        return vec![min_hz];
    }
    (0..n)
        .map(|i| min_hz * (max_hz / min_hz).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// Measures one frequency on a fresh simulated rig (built at the pose).
fn measure_sim(cfg: &BodeConfig, device: &DeviceParams, freq_hz: f64) -> anyhow::Result<BodePoint> {
    let rig = SimRig::new(
        device.clone(),
        Pair {
            master: cfg.pose_rad,
            slave: cfg.pose_rad,
        },
        cfg.seed,
    )?
    .without_master();
    let mut lp = SlaveLoop::new(rig)?;
    measure(&mut lp, cfg, freq_hz, &mut crate::observe::Unobserved)
}

/// Measures one frequency on a slave loop whose slave stands at `cfg.pose_rad`.
pub fn measure<R: Rig>(
    lp: &mut SlaveLoop<R>,
    cfg: &BodeConfig,
    freq_hz: f64,
    observer: &mut impl TickObserver<R>,
) -> anyhow::Result<BodePoint> {
    let dt = control::CONTROL_PERIOD_S;
    let period_s = 1.0 / freq_hz;
    let settle = cfg.settle_s.max(2.0 * period_s);
    let periods = cfg.periods.max((2.0 / period_s).ceil() as usize);
    let settle_ticks = (settle / dt).round() as usize;
    let measure_ticks = (periods as f64 * period_s / dt).round() as usize;
    let (mut s, mut c) = (0.0, 0.0);
    let w = TAU * freq_hz;
    for k in 0..settle_ticks + measure_ticks {
        let t = k as f64 * dt;
        let mut cmd = JointState {
            theta_rad: cfg.pose_rad,
            ..Default::default()
        };
        cmd.theta_rad[cfg.joint] += cfg.amplitude_rad * (w * t).sin();
        cmd.omega_rad_s[cfg.joint] = cfg.amplitude_rad * w * (w * t).cos();
        crate::interrupt::check()?;
        let tick = lp.tick(&cmd)?;
        observer.on_tick(&lp.rig, &tick, Some(&cmd))?;
        if k >= settle_ticks {
            let y = tick.response.slave.theta_rad[cfg.joint] - cfg.pose_rad[cfg.joint];
            s += y * (w * t).sin();
            c += y * (w * t).cos();
        }
    }
    // Response = a·sin + b·cos = |H|·A·sin(ωt + φ): a = 2s/N, b = 2c/N.
    let n = measure_ticks as f64;
    let (re, im) = (
        2.0 * s / n / cfg.amplitude_rad,
        2.0 * c / n / cfg.amplitude_rad,
    );
    Ok(BodePoint {
        freq_hz,
        gain_db: 20.0 * re.hypot(im).log10(),
        phase_deg: im.atan2(re).to_degrees(),
    })
}

/// First frequency where the gain falls through −3 dB, interpolated in log-frequency.
pub fn bandwidth_hz(points: &[BodePoint]) -> Option<f64> {
    points.windows(2).find_map(|w| {
        let (a, b) = (w[0], w[1]);
        (a.gain_db >= -3.0 && b.gain_db < -3.0).then(|| {
            let x = (-3.0 - a.gain_db) / (b.gain_db - a.gain_db);
            (a.freq_hz.ln() + x * (b.freq_hz.ln() - a.freq_hz.ln())).exp()
        })
    })
}

/// Runs the experiment on one rig, frequency after frequency: before each, the arms move
/// to the pose (the slave to `cfg.pose_rad`, the master where it stands) and settle.
/// For a device that starts wherever it was left; the simulation's [`run_sim`] builds a
/// fresh rig at the pose for each frequency instead.
pub fn run_on<R: Rig>(
    rig: &mut R,
    cfg: &BodeConfig,
    observer: &mut impl TickObserver<R>,
) -> anyhow::Result<BodeResult>
where
    R::Error: std::error::Error + Send + Sync + 'static,
{
    run_on_with(rig, cfg, &StartMove::default(), observer)
}

/// [`run_on`] with its own move to the pose (a device whose joint friction holds the
/// arm a few encoder counts off the pose needs a looser tolerance: a constant offset
/// does not change the measured response, which correlates over whole periods).
pub fn run_on_with<R: Rig>(
    rig: &mut R,
    cfg: &BodeConfig,
    how: &StartMove,
    observer: &mut impl TickObserver<R>,
) -> anyhow::Result<BodeResult>
where
    R::Error: std::error::Error + Send + Sync + 'static,
{
    struct Inner<'a, O>(&'a mut O);
    impl<'r, R: Rig, O: TickObserver<R>> TickObserver<&'r mut R> for Inner<'_, O> {
        fn on_tick(
            &mut self,
            rig: &&'r mut R,
            tick: &crate::rigloop::Tick,
            command: Option<&JointState>,
        ) -> anyhow::Result<()> {
            self.0.on_tick(rig, tick, command)
        }
    }
    let mut points = Vec::with_capacity(cfg.freqs_hz.len());
    for &f in &cfg.freqs_hz {
        let mut lp = SlaveLoop::new(&mut *rig)?;
        let here = lp.rig.read_angles()?;
        move_to_start(
            &mut lp,
            Pair {
                master: here.master,
                slave: cfg.pose_rad,
            },
            how,
        )
        .with_context(|| format!("moving to the pose before {f} Hz"))?;
        let mut lp = SlaveLoop::new(lp.into_rig())?;
        points.push(
            measure(&mut lp, cfg, f, &mut Inner(&mut *observer))
                .with_context(|| format!("at {f} Hz"))?,
        );
    }
    Ok(BodeResult {
        bandwidth_hz: bandwidth_hz(&points),
        joint: cfg.joint + 1,
        amplitude_rad: cfg.amplitude_rad,
        pose_rad: cfg.pose_rad,
        points,
    })
}

/// Runs the experiment in simulation, frequencies in parallel on `jobs` threads.
pub fn run_sim(cfg: &BodeConfig, device: &DeviceParams, jobs: usize) -> anyhow::Result<BodeResult> {
    let jobs = jobs.max(1);
    let mut points: Vec<Option<anyhow::Result<BodePoint>>> =
        (0..cfg.freqs_hz.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        for (chunk_id, chunk) in points
            .chunks_mut(cfg.freqs_hz.len().div_ceil(jobs).max(1))
            .enumerate()
        {
            let start = chunk_id * cfg.freqs_hz.len().div_ceil(jobs).max(1);
            scope.spawn(move || {
                for (i, slot) in chunk.iter_mut().enumerate() {
                    *slot = Some(measure_sim(cfg, device, cfg.freqs_hz[start + i]));
                }
            });
        }
    });
    let points = points
        .into_iter()
        .zip(&cfg.freqs_hz)
        .map(|(p, f)| {
            p.unwrap_or_else(|| Err(anyhow::anyhow!("no result")))
                .with_context(|| format!("at {f} Hz"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(BodeResult {
        bandwidth_hz: bandwidth_hz(&points),
        joint: cfg.joint + 1,
        amplitude_rad: cfg.amplitude_rad,
        pose_rad: cfg.pose_rad,
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bandwidth_interpolates_the_first_downward_crossing() {
        let p = |f, g| BodePoint {
            freq_hz: f,
            gain_db: g,
            phase_deg: 0.0,
        };
        let pts = [
            p(1.0, 0.5),
            p(2.0, -1.0),
            p(4.0, -5.0),
            p(8.0, -2.0),
            p(16.0, -9.0),
        ];
        let bw = bandwidth_hz(&pts).expect("crossing");
        // −3 dB halfway between −1 and −5 dB: geometric midpoint of 2 and 4 Hz.
        approx::assert_relative_eq!(bw, 8f64.sqrt(), max_relative = 1e-12);
        assert_eq!(bandwidth_hz(&[p(1.0, 0.0), p(2.0, -1.0)]), None);
    }

    #[test]
    fn log_space_spans_the_range() {
        let f = log_space(0.5, 8.0, 5);
        assert_eq!(f.len(), 5);
        approx::assert_relative_eq!(f[0], 0.5);
        approx::assert_relative_eq!(f[2], 2.0, max_relative = 1e-12);
        approx::assert_relative_eq!(f[4], 8.0, max_relative = 1e-12);
    }
}
