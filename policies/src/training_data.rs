//! From a demonstration dataset to training samples (paper §III-B): each 1 kHz episode
//! is down-sampled to the policy's 50 Hz at 20 offsets (20× augmentation, after
//! Rahmatizadeh et al. 2018); the input at step `k` is the slave's response and the
//! frequency label, the target is the master's response one step (20 ms) later.
//! Inputs and targets are max–min normalised to [0, 1] with statistics kept beside the
//! model.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dataset::{DatasetError, Manifest};

/// Inputs per step: slave θ1..3, θ̇1..3, τ1..3 and the frequency command.
pub const INPUTS: usize = 10;
/// Targets per step: master θ1..3, θ̇1..3, τ1..3.
pub const TARGETS: usize = 9;

pub(crate) const SLAVE: [&str; 9] = [
    "slave_theta1_rad",
    "slave_theta2_rad",
    "slave_theta3_rad",
    "slave_omega1_rad_s",
    "slave_omega2_rad_s",
    "slave_omega3_rad_s",
    "slave_tau1_nm",
    "slave_tau2_nm",
    "slave_tau3_nm",
];
pub(crate) const MASTER: [&str; 9] = [
    "master_theta1_rad",
    "master_theta2_rad",
    "master_theta3_rad",
    "master_omega1_rad_s",
    "master_omega2_rad_s",
    "master_omega3_rad_s",
    "master_tau1_nm",
    "master_tau2_nm",
    "master_tau3_nm",
];

/// What the network's nine outputs are, given the slave's response `s` (θ, θ̇, τ) at
/// the step it observes and the master's response `m` 20 ms later.
///
/// The paper's network outputs the master's response itself. The master leads the
/// slave by little: over the default demonstrations the master's θ2 20 ms ahead differs
/// from the slave's θ2 now by 0.0033 rad (standard deviation) while θ2 itself spans
/// 0.44 rad, so a network that outputs the master's angles spends nearly all of its
/// normalised range on copying its input and resolves the part that steers the arm — the
/// press and the posture's correction — no finer than its error on the whole. `Residual`
/// outputs what the master does *beyond* the slave: `θm − θs`, `θ̇m − θ̇s` and
/// `τm + τs` (the reaction, by action and reaction, is the master's torque with its sign
/// reversed), each max–min normalised over its own range; the policy adds the slave's
/// response back, so it still predicts the master's response 20 ms ahead (a skip
/// connection from the input to the output, as in residual networks).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetForm {
    /// The master's response (the paper's). `Default` for serde: a model or checkpoint
    /// written before the forms existed carries none and learned this one. Training's
    /// default is [`TargetForm::PostureResidual`] (`TrainConfig::default`).
    #[default]
    Master,
    /// The master's response relative to the slave's (see the type's documentation).
    Residual,
    /// The posture joints (2 and 3: θ, θ̇, τ) relative to the slave's as in `Residual`,
    /// joint 1 (the stroke) the master's response itself. The shoulder and elbow meet
    /// the paper's height: in the master's form the network must produce their angles
    /// itself, and so reaches a paper above the demonstrations' only as far as it
    /// extrapolates; the skip connection passes the slave's posture through and leaves
    /// the network the master's small lead. The stroke's rhythm stays the network's own,
    /// where a skip connection would lengthen an over-long stroke (docs/learning.md).
    PostureResidual,
}

impl TargetForm {
    /// `true` for [`TargetForm::Master`] (serde's `skip_serializing_if`).
    pub fn is_master(&self) -> bool {
        matches!(self, Self::Master)
    }

    /// What channel `i` (θ1..3, θ̇1..3, τ1..3) carries of the slave's value: θ and θ̇
    /// subtract it, τ adds it (action and reaction), and channels in the master's own
    /// form carry none.
    fn slave_sign(self, i: usize) -> f32 {
        let sign = if i < 6 { 1.0 } else { -1.0 };
        match self {
            Self::Master => 0.0,
            Self::Residual => sign,
            Self::PostureResidual if !i.is_multiple_of(3) => sign,
            Self::PostureResidual => 0.0,
        }
    }

    /// The network's target for the slave's input `x` and the master's response `m`.
    pub fn encode(self, x: &[f32; INPUTS], m: &[f32; TARGETS]) -> [f32; TARGETS] {
        match self {
            Self::Master => *m,
            _ => std::array::from_fn(|i| m[i] - self.slave_sign(i) * x[i]),
        }
    }

    /// The master's response from the network's output `y` (denormalised) and the
    /// slave's input `x`: the inverse of [`TargetForm::encode`].
    pub fn decode(self, x: &[f32; INPUTS], y: &[f32; TARGETS]) -> [f32; TARGETS] {
        match self {
            Self::Master => *y,
            _ => std::array::from_fn(|i| y[i] + self.slave_sign(i) * x[i]),
        }
    }
}

impl std::str::FromStr for TargetForm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "master" => Ok(Self::Master),
            "residual" => Ok(Self::Residual),
            "posture-residual" => Ok(Self::PostureResidual),
            other => Err(format!(
                "target form `{other}`: expected `master`, `residual` or `posture-residual`"
            )),
        }
    }
}

impl std::fmt::Display for TargetForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Master => "master",
            Self::Residual => "residual",
            Self::PostureResidual => "posture-residual",
        })
    }
}

/// How the frequency command enters the network, before its max–min normalisation.
/// Commands above the demonstrations' fall outside the normalised range the network
/// learned on; the period maps them closer to its edge (the demonstrations' 0.60–1.83 Hz
/// are 0.55–1.66 s, so 2.69 Hz, 0.37 s, lies 16 % of the span beyond it, against 70 %
/// in hertz).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FreqInput {
    /// The command in hertz (the paper's; every model written before the option).
    #[default]
    Hz,
    /// Its period, `1/f` \[s\].
    Period,
}

impl FreqInput {
    /// `true` for [`FreqInput::Hz`] (serde's `skip_serializing_if`).
    pub fn is_hz(&self) -> bool {
        matches!(self, Self::Hz)
    }

    /// The network's input for a command of `freq_hz` (positive).
    pub fn encode(self, freq_hz: f64) -> f32 {
        match self {
            Self::Hz => freq_hz as f32,
            Self::Period => (1.0 / freq_hz) as f32,
        }
    }

    /// The command an input value stands for: the inverse of [`FreqInput::encode`].
    pub fn decode(self, value: f64) -> f64 {
        match self {
            Self::Hz => value,
            Self::Period => 1.0 / value,
        }
    }
}

impl std::str::FromStr for FreqInput {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "hz" => Ok(Self::Hz),
            "period" => Ok(Self::Period),
            other => Err(format!(
                "frequency input `{other}`: expected `hz` or `period`"
            )),
        }
    }
}

impl std::fmt::Display for FreqInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Hz => "hz",
            Self::Period => "period",
        })
    }
}

/// A training augmentation beyond the paper's: the demonstrations' time axis rescaled
/// by factors from `[min, max]` (`train --time-scale MIN:MAX`), so that the network also
/// sees each demonstration a little slower or faster than the person made it, labelled
/// with the frequency it then has. A sequence down-sampled every `s` samples of 1 kHz
/// instead of the policy's 20 runs `s/20` times as fast: its velocities and its label
/// are multiplied by `s/20` and its target is the master's response `s` samples later
/// (20 ms of the rescaled time). Angles and torques keep their recorded values (the
/// paper's motion copying rescales a recording the same way), so the inertial part of a
/// rescaled torque is not what a faster stroke would need; the factors are whole
/// samples per step (`min·20 … max·20`, 0.05 apart), one per down-sampling offset in
/// turn, so the number of sequences is that of the plain 20× augmentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TimeScale(pub [f64; 2]);

impl TimeScale {
    /// Smallest and largest factor accepted.
    pub const LIMITS: (f64, f64) = (0.5, 2.0);

    /// Whether the range is one `train` accepts: `LIMITS.0 ≤ min ≤ max ≤ LIMITS.1`.
    pub fn is_valid(&self) -> bool {
        let [lo, hi] = self.0;
        let (a, b) = Self::LIMITS;
        lo.is_finite() && hi.is_finite() && a <= lo && lo <= hi && hi <= b
    }

    /// The smallest and the largest factor used at a plain stride of `stride` samples
    /// (whole samples per step: `0.87` is `17/20` at 1 kHz).
    pub fn factors(&self, stride: usize) -> (f64, f64) {
        let s = self.strides(stride);
        let f = |k: usize| k as f64 / stride as f64;
        (f(s[0]), f(s[s.len() - 1]))
    }

    /// The down-sampling strides \[1 kHz samples\] for a plain stride of `stride`.
    fn strides(&self, stride: usize) -> Vec<usize> {
        let [lo, hi] = self.0;
        let from = ((lo * stride as f64).round() as usize).max(1);
        let to = ((hi * stride as f64).round() as usize).max(from);
        (from..=to).collect()
    }
}

impl std::str::FromStr for TimeScale {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let malformed = || format!("time scale `{s}`: expected MIN:MAX, e.g. 0.9:1.2");
        let parse = |v: &str| v.trim().parse::<f64>().map_err(|_| malformed());
        let (lo, hi) = s.split_once(':').ok_or_else(malformed)?;
        let t = Self([parse(lo)?, parse(hi)?]);
        if !t.is_valid() {
            let (a, b) = Self::LIMITS;
            return Err(format!(
                "time scale `{s}`: expected MIN:MAX with {a} <= MIN <= MAX <= {b}"
            ));
        }
        Ok(t)
    }
}

impl std::fmt::Display for TimeScale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.0[0], self.0[1])
    }
}

/// One down-sampled sequence at the policy rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// Inputs per step.
    pub inputs: Vec<[f32; INPUTS]>,
    /// Targets per step (the master one step later).
    pub targets: Vec<[f32; TARGETS]>,
    /// Index of the episode in the manifest.
    pub episode: usize,
    /// Down-sampling offset [1 kHz samples] (0 is the unshifted sequence).
    pub offset: usize,
}

/// Why training data could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainingDataError {
    /// The dataset could not be read.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// The dataset has no episode.
    #[error("{0}: the dataset has no episodes")]
    Empty(PathBuf),
    /// An episode lacks a column the policy needs.
    #[error("{file}: no column `{column}` (expected a simbench demonstration dataset)")]
    MissingColumn {
        /// The episode file.
        file: String,
        /// The column.
        column: &'static str,
    },
    /// A value is NaN or infinite.
    #[error("{file}: column `{column}` row {row} is {value} (expected a finite number)")]
    NonFinite {
        /// The episode file.
        file: String,
        /// The column.
        column: &'static str,
        /// The 1 kHz row.
        row: usize,
        /// The value.
        value: f64,
    },
    /// The sample rate does not divide into the policy period.
    #[error("sample rate {0} Hz: expected a multiple of the 50 Hz policy rate")]
    Rate(f64),
    /// A training window is longer than the shortest sequence.
    #[error("a window of {window} steps is longer than the shortest sequence ({shortest} steps at 50 Hz)")]
    WindowTooLong {
        /// Requested window \[steps\].
        window: usize,
        /// Shortest sequence \[steps\].
        shortest: usize,
    },
}

/// Reads every episode of the dataset in `dir` and returns its 20× augmented 50 Hz
/// sequences (`augmentations` offsets; the paper uses 20 = 20 ms / 1 ms).
pub fn augmented_sequences(dir: &Path) -> Result<Vec<Sequence>, TrainingDataError> {
    time_scaled_sequences(dir, None)
}

/// [`augmented_sequences`], each offset's sequence rescaled in time by the next factor
/// of `time_scale` ([`TimeScale`]); `None` is the plain augmentation.
pub fn time_scaled_sequences(
    dir: &Path,
    time_scale: Option<TimeScale>,
) -> Result<Vec<Sequence>, TrainingDataError> {
    let manifest = Manifest::load(dir)?;
    if manifest.episodes.is_empty() {
        return Err(TrainingDataError::Empty(dir.to_path_buf()));
    }
    let stride_f = manifest.sample_rate_hz * control::POLICY_PERIOD_S;
    let stride = stride_f.round() as usize;
    if stride == 0 || (stride_f - stride as f64).abs() > 1e-9 {
        return Err(TrainingDataError::Rate(manifest.sample_rate_hz));
    }
    let strides = time_scale.map(|t| t.strides(stride));
    let mut out = Vec::new();
    for (index, entry) in manifest.episodes.iter().enumerate() {
        let ep = Manifest::read_episode(dir, entry)?;
        let col = |name: &'static str| {
            let c = ep
                .column(name)
                .ok_or_else(|| TrainingDataError::MissingColumn {
                    file: entry.file.clone(),
                    column: name,
                })?;
            match c.iter().position(|v| !v.is_finite()) {
                Some(row) => Err(TrainingDataError::NonFinite {
                    file: entry.file.clone(),
                    column: name,
                    row,
                    value: c[row],
                }),
                None => Ok(c),
            }
        };
        if !entry.label_freq_hz.is_finite() || entry.label_freq_hz <= 0.0 {
            return Err(TrainingDataError::NonFinite {
                file: entry.file.clone(),
                column: "label_freq_hz",
                row: 0,
                value: entry.label_freq_hz,
            });
        }
        let slave: Vec<&[f64]> = SLAVE.iter().map(|c| col(c)).collect::<Result<_, _>>()?;
        let master: Vec<&[f64]> = MASTER.iter().map(|c| col(c)).collect::<Result<_, _>>()?;
        let rows = ep.rows();
        for offset in 0..stride {
            let (step, speed) = match &strides {
                None => (stride, None),
                Some(s) => {
                    let step = s[offset % s.len()];
                    (step, Some(step as f64 / stride as f64))
                }
            };
            // velocities (columns 3..6) and the label run `speed` times as fast
            let scaled = |i: usize, v: f64| match speed {
                Some(f) if (3..6).contains(&i) => v * f,
                _ => v,
            };
            let label = speed.map_or(entry.label_freq_hz, |f| entry.label_freq_hz * f);
            let steps: Vec<usize> = (offset..rows.saturating_sub(step)).step_by(step).collect();
            let inputs = steps
                .iter()
                .map(|&k| {
                    let mut x = [0.0f32; INPUTS];
                    for (i, c) in slave.iter().enumerate() {
                        x[i] = scaled(i, c[k]) as f32;
                    }
                    x[INPUTS - 1] = label as f32;
                    x
                })
                .collect();
            let targets = steps
                .iter()
                .map(|&k| std::array::from_fn(|i| scaled(i, master[i][k + step]) as f32))
                .collect();
            out.push(Sequence {
                inputs,
                targets,
                episode: index,
                offset,
            });
        }
    }
    Ok(out)
}

/// Max–min normalisation to [0, 1], per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MinMax {
    /// Minimum per channel.
    pub min: Vec<f32>,
    /// Maximum per channel.
    pub max: Vec<f32>,
}

impl MinMax {
    /// Statistics of `rows`.
    pub fn fit<const N: usize>(rows: impl IntoIterator<Item = [f32; N]>) -> Self {
        let (mut min, mut max) = (vec![f32::MAX; N], vec![f32::MIN; N]);
        for r in rows {
            for i in 0..N {
                min[i] = min[i].min(r[i]);
                max[i] = max[i].max(r[i]);
            }
        }
        Self { min, max }
    }

    fn span(&self, i: usize) -> f32 {
        let s = self.max[i] - self.min[i];
        if s > f32::EPSILON {
            s
        } else {
            1.0
        }
    }

    /// To [0, 1].
    pub fn normalize<const N: usize>(&self, x: &[f32; N]) -> [f32; N] {
        std::array::from_fn(|i| (x[i] - self.min[i]) / self.span(i))
    }

    /// Back from [0, 1].
    pub fn denormalize<const N: usize>(&self, y: &[f32; N]) -> [f32; N] {
        std::array::from_fn(|i| y[i] * self.span(i) + self.min[i])
    }
}

/// Draws `batch` random windows of `window` steps: `(sequence, start)` pairs, from a
/// seeded generator (candle's CPU RNG cannot be seeded; ours is, so training repeats).
pub fn sample_windows(
    sequences: &[Sequence],
    batch: usize,
    window: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<(usize, usize)>, TrainingDataError> {
    let shortest = sequences.iter().map(|s| s.inputs.len()).min().unwrap_or(0);
    if window == 0 || window > shortest {
        return Err(TrainingDataError::WindowTooLong { window, shortest });
    }
    Ok((0..batch)
        .map(|_| {
            let s = rng.gen_range(0..sequences.len());
            let start = rng.gen_range(0..=sequences[s].inputs.len() - window);
            (s, start)
        })
        .collect())
}

/// A seeded generator for [`sample_windows`].
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dataset(name: &str, rows: usize) -> std::path::PathBuf {
        crate::testdata::dataset(name, rows)
    }

    #[test]
    fn twenty_offsets_at_50_hz_with_the_master_one_step_later() {
        let dir = dataset("aug", 15_000);
        let seqs = augmented_sequences(&dir).expect("sequences");
        assert_eq!(seqs.len(), 20, "20 offsets per episode");
        for (offset, s) in seqs.iter().enumerate() {
            assert_eq!(s.inputs.len(), 749, "15 s at 50 Hz minus the last step");
            for (i, (x, y)) in s.inputs.iter().zip(&s.targets).enumerate() {
                let k = offset + 20 * i;
                let t_in = k as f64 * 1e-3;
                approx::assert_relative_eq!(f64::from(x[0]), (t_in).sin(), epsilon = 1e-6);
                approx::assert_relative_eq!(x[9], 1.21);
                // master θ1 is the time: the target is 20 ms after the input
                approx::assert_relative_eq!(f64::from(y[0]), t_in + 0.020, epsilon = 1e-5);
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_time_scaled_sequence_runs_faster_or_slower_with_its_velocities_and_label() {
        let dir = dataset("timescale", 15_000);
        let scale: TimeScale = "0.8:1.2".parse().expect("range");
        let seqs = time_scaled_sequences(&dir, Some(scale)).expect("sequences");
        assert_eq!(
            seqs.len(),
            20,
            "one sequence per offset, as without the scale"
        );
        let mut steps_seen = std::collections::BTreeSet::new();
        for (offset, s) in seqs.iter().enumerate() {
            // 16..=24 samples a step (factors 0.80, 0.85, … 1.20), one per offset in turn
            let step = 16 + offset % 9;
            let speed = step as f64 / 20.0;
            steps_seen.insert(step);
            assert_eq!(s.offset, offset);
            assert_eq!(
                s.inputs.len(),
                (offset..15_000 - step).step_by(step).count()
            );
            for (i, (x, y)) in s.inputs.iter().zip(&s.targets).enumerate() {
                let t_in = (offset + step * i) as f64 * 1e-3;
                // angles as recorded, velocities and the label `speed` times as fast
                approx::assert_relative_eq!(f64::from(x[0]), t_in.sin(), epsilon = 1e-6);
                approx::assert_relative_eq!(
                    f64::from(x[3]),
                    (4.0 * t_in).sin() * speed,
                    epsilon = 1e-6
                );
                approx::assert_relative_eq!(f64::from(x[6]), (7.0 * t_in).sin(), epsilon = 1e-6);
                approx::assert_relative_eq!(f64::from(x[9]), 1.21 * speed, epsilon = 1e-6);
                // the target is one step of the rescaled time later
                approx::assert_relative_eq!(
                    f64::from(y[0]),
                    t_in + step as f64 * 1e-3,
                    epsilon = 1e-5
                );
                approx::assert_relative_eq!(f64::from(y[3]), -3.0 * speed, epsilon = 1e-6);
                approx::assert_relative_eq!(y[6], -6.0);
            }
        }
        assert_eq!(steps_seen.len(), 9, "{steps_seen:?}");
        // no scale: the plain augmentation, value for value
        assert_eq!(
            time_scaled_sequences(&dir, None).expect("plain"),
            augmented_sequences(&dir).expect("plain")
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_time_scale_out_of_range_or_malformed_is_refused_naming_it() {
        for (arg, names) in [
            ("1.2:0.8", "1.2:0.8"),
            ("0.3:1.0", "0.3:1.0"),
            ("0.9:2.5", "0.9:2.5"),
            ("1.1", "`1.1`"),
            ("a:b", "`a:b`"),
            ("NaN:1", "NaN:1"),
        ] {
            let e = arg.parse::<TimeScale>().expect_err(arg);
            assert!(e.contains(names) && e.contains("MIN:MAX"), "{arg}: {e}");
        }
        let t: TimeScale = "0.9:1.25".parse().expect("valid");
        assert_eq!(t.to_string().parse::<TimeScale>(), Ok(t));
    }

    #[test]
    fn normalisation_round_trips_and_spans_the_unit_interval() {
        let rows = [[1.0f32, -2.0, 5.0], [3.0, 0.0, 5.0], [2.0, -1.0, 5.0]];
        let n = MinMax::fit(rows);
        for r in rows {
            let y = n.normalize(&r);
            assert!(y.iter().all(|v| (0.0..=1.0).contains(v)), "{y:?}");
            let back = n.denormalize(&y);
            for i in 0..3 {
                approx::assert_relative_eq!(back[i], r[i], epsilon = 1e-6);
            }
        }
        assert_eq!(n.normalize(&[3.0, 0.0, 5.0])[..2], [1.0, 1.0]);
    }

    #[test]
    fn windows_are_seeded_and_a_window_longer_than_the_data_is_refused() {
        let dir = dataset("win", 8_000);
        let seqs = augmented_sequences(&dir).expect("sequences");
        let a = sample_windows(&seqs, 100, 300, &mut rng(7)).expect("windows");
        let b = sample_windows(&seqs, 100, 300, &mut rng(7)).expect("windows");
        assert_eq!(a, b);
        assert!(a
            .iter()
            .all(|&(s, start)| start + 300 <= seqs[s].inputs.len()));
        let err = sample_windows(&seqs, 1, 1000, &mut rng(7))
            .expect_err("too long")
            .to_string();
        assert!(err.contains("1000") && err.contains("399"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_nan_or_a_missing_column_names_the_file_and_the_column() {
        use crate::dataset::{Episode, EpisodeEntry};
        let make = |name: &str, columns: &[&str], nan_row: Option<usize>| {
            let (dir, mut w) = crate::testdata::writer_with(name, columns);
            let names: Vec<String> = columns.iter().map(|c| (*c).to_owned()).collect();
            let mut ep = Episode::with_columns(&names);
            for k in 0..100 {
                let v = if Some(k) == nan_row { f64::NAN } else { 0.1 };
                ep.push_row(&vec![v; names.len()]);
            }
            let entry = EpisodeEntry {
                file: "episode_000.parquet".into(),
                rows: 100,
                freq_cmd_hz: 1.0,
                height_m: 0.056,
                seed: 0,
                label_freq_hz: 1.0,
                extra: Default::default(),
            };
            w.add(&ep, entry).expect("add");
            dir
        };
        let all: Vec<&str> = SLAVE.iter().chain(MASTER.iter()).copied().collect();
        let dir = make("nan", &all, Some(42));
        let e = augmented_sequences(&dir).expect_err("NaN").to_string();
        assert!(
            e.contains("episode_000.parquet") && e.contains("row 42") && e.contains("non-finite"),
            "{e}"
        );
        let dir = make("missing", &all[1..], None);
        let e = augmented_sequences(&dir).expect_err("missing").to_string();
        assert!(e.contains("slave_theta1_rad"), "{e}");
    }
}
