//! Training the CNN-LSTM on a demonstration dataset (paper §III-B).
//!
//! Mini-batches of [`TrainConfig::batch`] random windows of [`TrainConfig::window`]
//! steps at 50 Hz, MSE between the normalised master target and the output, Adam. An
//! epoch is as many mini-batches as it takes to draw every training sample once in
//! expectation (⌈samples / (batch · window)⌉: 10 for the default dataset).
//!
//! Reproducible: weights are initialised and windows drawn from ChaCha8 generators
//! seeded from [`TrainConfig::seed`] (one per epoch, so a resumed run draws the same
//! batches), and every kernel runs in a fixed order, so the same seed and data give the
//! same model, bit for bit, on the same machine.
//!
//! The output directory holds `loss.csv` (one row per epoch), `checkpoint/` (model,
//! Adam moments and progress, every [`TrainConfig::checkpoint_every`] epochs and when
//! interrupted), `snapshots/epoch-NNNNN/` (the model of every scheduled checkpoint, see
//! [`snapshot_dir`]) and, at the end, the model (`model.safetensors`, `config.json`).

use std::collections::HashMap;
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{Device, Tensor, Var};
use serde::{Deserialize, Serialize};

use crate::cnn_lstm::{CnnLstm, CnnLstmConfig};
use crate::dataset::{self, DatasetError, Manifest};
use crate::error::ConfigError;
use crate::model::{self, DatasetInfo, ModelConfig, ModelError, TrainingInfo};
use crate::training_data::{
    self, FreqInput, MinMax, Sequence, TargetForm, TimeScale, TrainingDataError, INPUTS, TARGETS,
};

/// Hyper-parameters of a training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Network shape.
    pub architecture: CnnLstmConfig,
    /// Epochs to reach (the paper chose its 1500-epoch model).
    pub epochs: usize,
    /// Windows per mini-batch (paper: 100).
    pub batch: usize,
    /// Steps per window at 50 Hz (paper: 300 = 6 s).
    pub window: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Seed of initialisation and batch draws.
    pub seed: u64,
    /// Trailing fraction of every sequence held out for validation (0 = none).
    pub val_fraction: f64,
    /// Epochs between checkpoints.
    pub checkpoint_every: usize,
    /// Standard deviation of Gaussian noise added to the normalised slave inputs of
    /// every training window (0, the paper's setting, adds none). Noise lets the network
    /// see states a little off the demonstrations, the covariate shift of closed-loop
    /// runs.
    #[serde(default)]
    pub input_noise: f64,
    /// What the network outputs ([`TargetForm`]); a checkpoint written before this
    /// option existed trained on the master's response.
    #[serde(default)]
    pub target: TargetForm,
    /// How the frequency command enters the network ([`FreqInput`]); a checkpoint
    /// written before this option existed used hertz.
    #[serde(default)]
    pub freq_input: FreqInput,
    /// The demonstrations' time axis rescaled by these factors as an augmentation
    /// ([`TimeScale`]; `None`, the paper's setting, rescales nothing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_scale: Option<TimeScale>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            architecture: CnnLstmConfig::default(),
            epochs: 1500,
            batch: 100,
            window: 300,
            learning_rate: 1e-3,
            seed: 0,
            val_fraction: 0.1,
            checkpoint_every: 50,
            input_noise: 0.0,
            target: TargetForm::PostureResidual,
            freq_input: FreqInput::Hz,
            time_scale: None,
        }
    }
}

impl TrainConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.architecture.validate()?;
        if self.epochs == 0 {
            return Err(ConfigError::NoEpochs);
        }
        if self.batch == 0 {
            return Err(ConfigError::EmptyBatch);
        }
        if self.window < 2 {
            return Err(ConfigError::WindowTooShort {
                window: self.window,
            });
        }
        // a few kB of activations per window step: a million steps are gigabytes
        const MAX_BATCH_STEPS: usize = 1_000_000;
        if self.batch.saturating_mul(self.window) > MAX_BATCH_STEPS {
            return Err(ConfigError::BatchTooLarge {
                batch: self.batch,
                window: self.window,
                max_steps: MAX_BATCH_STEPS,
            });
        }
        if !(self.learning_rate > 0.0 && self.learning_rate < 1.0) {
            return Err(ConfigError::LearningRate {
                learning_rate: self.learning_rate,
            });
        }
        if !(0.0..=0.5).contains(&self.val_fraction) {
            return Err(ConfigError::ValFraction {
                val_fraction: self.val_fraction,
            });
        }
        if !(0.0..=0.5).contains(&self.input_noise) {
            return Err(ConfigError::InputNoise {
                input_noise: self.input_noise,
            });
        }
        if self.checkpoint_every == 0 {
            return Err(ConfigError::NoCheckpointInterval);
        }
        if let Some(t) = self.time_scale.filter(|t| !t.is_valid()) {
            return Err(ConfigError::TimeScale {
                min: t.0[0],
                max: t.0[1],
            });
        }
        Ok(())
    }
}

/// One finished epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochStats {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean training loss over the epoch's mini-batches (normalised MSE).
    pub train_loss: f64,
    /// Validation loss (normalised MSE on the held-out tail), when held out.
    pub val_loss: Option<f64>,
    /// Wall time since training started \[s\], earlier sessions included.
    pub elapsed_s: f64,
}

/// What the trainer reports as it goes.
#[derive(Debug, Clone, Copy)]
pub enum TrainEvent {
    /// Data are ready; training starts at `first_epoch` (> 1 when resumed).
    Start {
        /// First epoch to run.
        first_epoch: usize,
        /// Last epoch.
        epochs: usize,
        /// Mini-batches per epoch.
        batches_per_epoch: usize,
        /// Training samples (50 Hz steps).
        samples: usize,
    },
    /// A mini-batch finished.
    Batch {
        /// Its loss.
        loss: f64,
    },
    /// An epoch finished.
    Epoch(EpochStats),
}

/// Why training failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// Bad hyper-parameters.
    #[error("training configuration: {0}")]
    Config(#[from] ConfigError),
    /// A checkpoint's progress could not be serialised to JSON (reported, as it always
    /// was, under the training configuration).
    #[error("training configuration: {0}")]
    CheckpointState(#[source] serde_json::Error),
    /// The dataset is unusable.
    #[error(transparent)]
    Data(#[from] TrainingDataError),
    /// Reading the dataset failed.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// Saving or loading a model or checkpoint failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// File trouble in the output directory.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The output directory holds something and neither resume nor force was asked.
    #[error("{0} already exists and is not empty: pass --resume to continue its training or --force to overwrite it")]
    Exists(PathBuf),
    /// A resumed run does not match its checkpoint.
    #[error("cannot resume from {path}: {source}")]
    Resume {
        /// The checkpoint.
        path: PathBuf,
        /// The mismatch.
        source: ResumeError,
    },
    /// A numerical failure inside Candle.
    #[error("tensor computation failed: {0}")]
    Candle(#[from] candle_core::Error),
    /// The loss became NaN or infinite.
    #[error("epoch {epoch}: the loss is {loss} (diverged); try a smaller --lr")]
    Diverged {
        /// The epoch.
        epoch: usize,
        /// The loss.
        loss: f64,
    },
    /// Stopped by the caller after checkpointing `epoch`.
    #[error(
        "interrupted after epoch {epoch}; the checkpoint in {checkpoint} resumes it (--resume)"
    )]
    Interrupted {
        /// Last completed epoch.
        epoch: usize,
        /// The checkpoint directory.
        checkpoint: PathBuf,
    },
}

/// The settings in which two training configurations differ, each as `name = value`
/// (nested settings as `architecture.hidden`): what the checkpoint was trained with,
/// and what the run asks for.
fn differing(trained: &TrainConfig, asked: &TrainConfig) -> (String, String) {
    fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    let name = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&name, v, out);
                }
            }
            serde_json::Value::String(s) => out.push((prefix.to_string(), s.clone())),
            other => out.push((prefix.to_string(), other.to_string())),
        }
    }
    let fields = |c: &TrainConfig| {
        let mut out = Vec::new();
        if let Ok(v) = serde_json::to_value(c) {
            flatten("", &v, &mut out);
        }
        out
    };
    // by name: a setting one of them leaves out (a `None` it does not write) is `none`
    let (a, b) = (fields(trained), fields(asked));
    let value = |f: &[(String, String)], name: &str| {
        f.iter()
            .find(|(n, _)| n == name)
            .map_or_else(|| "none".to_string(), |(_, v)| v.clone())
    };
    let mut names: Vec<&String> = a.iter().chain(&b).map(|(n, _)| n).collect();
    let mut seen = std::collections::HashSet::new();
    names.retain(|n| seen.insert(*n));
    let (mut was, mut now) = (Vec::new(), Vec::new());
    for name in names {
        let (x, y) = (value(&a, name), value(&b, name));
        if x != y {
            was.push(format!("{name} = {x}"));
            now.push(format!("{name} = {y}"));
        }
    }
    (was.join(", "), now.join(", "))
}

/// Why a run cannot resume from its checkpoint.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ResumeError {
    /// The checkpoint's progress file is malformed.
    #[error("{file}: {0}", file = STATE_FILE)]
    State(#[source] serde_json::Error),
    /// The run asks for other hyper-parameters than the checkpoint was trained with.
    #[error("it was trained with {}, this run asks for {} (only --epochs and the checkpoint interval may change)", differing(trained, asked).0, differing(trained, asked).1)]
    ConfigChanged {
        /// The checkpoint's configuration.
        trained: Box<TrainConfig>,
        /// This run's configuration (with the checkpoint's epochs and interval, which
        /// may change).
        asked: Box<TrainConfig>,
    },
    /// The dataset's fingerprint differs from the checkpoint's.
    #[error("the dataset in {data} is not the one it was trained on")]
    OtherDataset {
        /// The dataset directory as given.
        data: PathBuf,
    },
    /// The checkpoint is already at or past the epochs asked for.
    #[error("it has already reached epoch {epoch} of the {epochs} asked for: raise --epochs")]
    AlreadyReached {
        /// The checkpoint's epoch.
        epoch: usize,
        /// Epochs asked for.
        epochs: usize,
    },
    /// The optimizer's moments are unreadable.
    #[error("{file}: {0}", file = OPTIMIZER_FILE)]
    Optimizer(#[source] candle_core::Error),
    /// The optimizer's state lacks a moment of a parameter.
    #[error("optimizer state lacks `{key}`")]
    MissingMoment {
        /// The tensor's name (`m.<parameter>` or `v.<parameter>`).
        key: String,
    },
    /// A moment's shape differs from its parameter's.
    #[error("optimizer state `{key}` has shape {found:?}, expected {expected:?}")]
    MomentShape {
        /// The tensor's name.
        key: String,
        /// Its shape.
        found: Vec<usize>,
        /// The parameter's shape.
        expected: Vec<usize>,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TrainError + '_ {
    move |source| TrainError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Adam (Kingma & Ba), written out so its moments can be checkpointed.
#[derive(Debug)]
pub(crate) struct Adam {
    vars: Vec<(String, Var)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    step: u64,
    lr: f64,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const ADAM_EPS: f64 = 1e-8;

impl Adam {
    pub(crate) fn new(vars: Vec<(String, Var)>, lr: f64) -> candle_core::Result<Self> {
        let m = vars
            .iter()
            .map(|(_, v)| v.as_tensor().zeros_like())
            .collect::<candle_core::Result<Vec<_>>>()?;
        Ok(Self {
            v: m.clone(),
            m,
            vars,
            step: 0,
            lr,
        })
    }

    pub(crate) fn update(
        &mut self,
        grads: &candle_core::backprop::GradStore,
    ) -> candle_core::Result<()> {
        self.step += 1;
        let t = self.step as i32;
        let (c1, c2) = (1.0 - BETA1.powi(t), 1.0 - BETA2.powi(t));
        for (k, (_, var)) in self.vars.iter().enumerate() {
            let Some(g) = grads.get(var) else { continue };
            self.m[k] = ((&self.m[k] * BETA1)? + (g * (1.0 - BETA1))?)?;
            self.v[k] = ((&self.v[k] * BETA2)? + (g.sqr()? * (1.0 - BETA2))?)?;
            let m_hat = (&self.m[k] / c1)?;
            let v_hat = (&self.v[k] / c2)?;
            let delta = (m_hat / (v_hat.sqrt()? + ADAM_EPS)?)?;
            var.set(&(var.as_tensor() - (delta * self.lr)?)?)?;
        }
        Ok(())
    }

    fn tensors(&self) -> HashMap<String, Tensor> {
        let mut out = HashMap::new();
        for (k, (name, _)) in self.vars.iter().enumerate() {
            out.insert(format!("m.{name}"), self.m[k].clone());
            out.insert(format!("v.{name}"), self.v[k].clone());
        }
        out
    }

    fn restore(&mut self, mut t: HashMap<String, Tensor>, step: u64) -> Result<(), ResumeError> {
        for (k, (name, var)) in self.vars.iter().enumerate() {
            for (prefix, slot) in [("m", &mut self.m[k]), ("v", &mut self.v[k])] {
                let key = format!("{prefix}.{name}");
                let Some(x) = t.remove(&key) else {
                    return Err(ResumeError::MissingMoment { key });
                };
                if x.dims() != var.dims() {
                    return Err(ResumeError::MomentShape {
                        key,
                        found: x.dims().to_vec(),
                        expected: var.dims().to_vec(),
                    });
                }
                *slot = x;
            }
        }
        self.step = step;
        Ok(())
    }
}

/// Progress of a run, saved with each checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CheckpointState {
    epoch: usize,
    adam_step: u64,
    elapsed_s: f64,
    config: TrainConfig,
    dataset_fingerprint: String,
    last: (f64, Option<f64>),
}

const CHECKPOINT_DIR: &str = "checkpoint";
/// A checkpoint being written.
const CHECKPOINT_PARTIAL: &str = "checkpoint.partial";
/// The previous checkpoint while the new one takes its place.
const CHECKPOINT_OLD: &str = "checkpoint.old";

/// Puts the whole checkpoint in `out/checkpoint.partial` in the place of
/// `out/checkpoint`: the old one is moved aside, the new one moved in, the old one
/// removed. Killed between the two moves, the run leaves `checkpoint.old` alone, which
/// [`recover_checkpoint`] restores.
fn replace_checkpoint(out: &Path) -> Result<(), TrainError> {
    let (ckpt, partial, old) = (
        out.join(CHECKPOINT_DIR),
        out.join(CHECKPOINT_PARTIAL),
        out.join(CHECKPOINT_OLD),
    );
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(io(&old))?;
    }
    if ckpt.exists() {
        std::fs::rename(&ckpt, &old).map_err(io(&ckpt))?;
    }
    std::fs::rename(&partial, &ckpt).map_err(io(&ckpt))?;
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(io(&old))?;
    }
    Ok(())
}

/// Before resuming: a run killed while it replaced its checkpoint left the previous
/// one as `checkpoint.old` and no `checkpoint`; that one is whole and is restored (the
/// run repeats the epoch after it, deterministically). A `checkpoint.partial` is never
/// trusted.
fn recover_checkpoint(out: &Path) -> Result<(), TrainError> {
    let (ckpt, old) = (out.join(CHECKPOINT_DIR), out.join(CHECKPOINT_OLD));
    if !ckpt.exists() && old.exists() {
        std::fs::rename(&old, &ckpt).map_err(io(&old))?;
    }
    Ok(())
}

/// Where a run keeps the model of its scheduled checkpoint at `epoch`: every one is
/// kept (a 50 × 1 model is 59 KB), so models can be chosen afterwards by how they
/// behave in closed loop (`simbench select`) rather than by their loss.
pub fn snapshot_dir(out: &Path, epoch: usize) -> PathBuf {
    out.join("snapshots").join(format!("epoch-{epoch:05}"))
}
const STATE_FILE: &str = "state.json";
const OPTIMIZER_FILE: &str = "optimizer.safetensors";
/// The per-epoch loss log.
pub const LOSS_FILE: &str = "loss.csv";

/// Normalised training data in flat arrays.
struct Prepared {
    /// Per sequence: inputs `[len, 10]` and targets `[len, 9]`, normalised.
    x: Vec<Vec<f32>>,
    y: Vec<Vec<f32>>,
    /// Steps before the held-out tail.
    split: Vec<usize>,
    /// Sequences whose full length is evaluated for validation (offset 0).
    val: Vec<usize>,
}

fn prepare(
    seqs: &[Sequence],
    inorm: &MinMax,
    tnorm: &MinMax,
    cfg: &TrainConfig,
) -> Result<Prepared, TrainError> {
    let mut p = Prepared {
        x: Vec::new(),
        y: Vec::new(),
        split: Vec::new(),
        val: Vec::new(),
    };
    for (i, s) in seqs.iter().enumerate() {
        p.x.push(s.inputs.iter().flat_map(|r| inorm.normalize(r)).collect());
        p.y.push(s.targets.iter().flat_map(|r| tnorm.normalize(r)).collect());
        let len = s.inputs.len();
        let split = ((1.0 - cfg.val_fraction) * len as f64).floor() as usize;
        if split < cfg.window {
            return Err(TrainingDataError::WindowTooLong {
                window: cfg.window,
                shortest: split,
            }
            .into());
        }
        p.split.push(split);
        if s.offset == 0 && split < len {
            p.val.push(i);
        }
    }
    Ok(p)
}

/// `x` with seeded Gaussian noise of standard deviation `sd` on the slave's values
/// (the frequency command stays exact).
fn add_noise(
    x: &Tensor,
    sd: f64,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> candle_core::Result<Tensor> {
    use rand::Rng;
    let mut v = x.flatten_all()?.to_vec1::<f32>()?;
    for row in v.chunks_mut(INPUTS) {
        for x in &mut row[..INPUTS - 1] {
            // Box–Muller
            let (u1, u2): (f64, f64) = (rng.gen_range(f64::MIN_POSITIVE..1.0), rng.gen());
            *x += (sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32;
        }
    }
    Tensor::from_vec(v, x.dims(), &Device::Cpu)
}

fn batch_tensors(
    p: &Prepared,
    windows: &[(usize, usize)],
    w: usize,
) -> candle_core::Result<(Tensor, Tensor)> {
    let mut xs = Vec::with_capacity(windows.len() * w * INPUTS);
    let mut ys = Vec::with_capacity(windows.len() * w * TARGETS);
    for &(s, start) in windows {
        xs.extend_from_slice(&p.x[s][start * INPUTS..(start + w) * INPUTS]);
        ys.extend_from_slice(&p.y[s][start * TARGETS..(start + w) * TARGETS]);
    }
    let b = windows.len();
    Ok((
        Tensor::from_vec(xs, (b, w, INPUTS), &Device::Cpu)?,
        Tensor::from_vec(ys, (b, w, TARGETS), &Device::Cpu)?,
    ))
}

/// Validation loss: each offset-0 sequence run whole (so the LSTM has its context), the
/// MSE taken over the held-out tail only. Sequences of equal length run as one batch.
fn validation_loss(net: &CnnLstm, p: &Prepared) -> candle_core::Result<Option<f64>> {
    if p.val.is_empty() {
        return Ok(None);
    }
    let mut by_len: std::collections::BTreeMap<(usize, usize), Vec<usize>> = Default::default();
    for &s in &p.val {
        by_len
            .entry((p.x[s].len() / INPUTS, p.split[s]))
            .or_default()
            .push(s);
    }
    let (mut sum, mut count) = (0.0f64, 0usize);
    for ((len, split), group) in by_len {
        let xs: Vec<f32> = group.iter().flat_map(|&s| p.x[s].iter().copied()).collect();
        let ys: Vec<f32> = group.iter().flat_map(|&s| p.y[s].iter().copied()).collect();
        let b = group.len();
        let x = Tensor::from_vec(xs, (b, len, INPUTS), &Device::Cpu)?;
        let y = Tensor::from_vec(ys, (b, len, TARGETS), &Device::Cpu)?;
        let tail = len - split;
        let pred = net.forward(&x, false)?.narrow(1, split, tail)?;
        let err = (pred - y.narrow(1, split, tail)?)?.sqr()?.sum_all()?;
        sum += err.to_scalar::<f32>()? as f64;
        count += b * tail * TARGETS;
    }
    Ok(Some(sum / count as f64))
}

fn draw_windows(
    p: &Prepared,
    cfg: &TrainConfig,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Vec<(usize, usize)> {
    use rand::Rng;
    (0..cfg.batch)
        .map(|_| {
            let s = rng.gen_range(0..p.x.len());
            (s, rng.gen_range(0..=p.split[s] - cfg.window))
        })
        .collect()
}

fn is_empty_dir(dir: &Path) -> bool {
    std::fs::read_dir(dir)
        .map(|mut d| d.next().is_none())
        .unwrap_or(true)
}

/// The outcome of a finished run.
#[derive(Debug, Clone)]
pub struct TrainOutcome {
    /// The saved model's configuration.
    pub model: ModelConfig,
    /// Every epoch of this session.
    pub history: Vec<EpochStats>,
}

/// Trains on the dataset in `data` and writes the model into `out`.
///
/// `resume` continues from `out/checkpoint` (same data and configuration, `epochs` may
/// grow); `force` overwrites a non-empty `out`. `on_event` sees progress and may return
/// `Break` to stop: the run checkpoints its last finished epoch and returns
/// [`TrainError::Interrupted`].
pub fn train(
    data: &Path,
    out: &Path,
    cfg: &TrainConfig,
    resume: bool,
    force: bool,
    mut on_event: impl FnMut(TrainEvent) -> ControlFlow<()>,
) -> Result<TrainOutcome, TrainError> {
    cfg.validate()?;
    if out.exists() && !is_empty_dir(out) && !resume && !force {
        return Err(TrainError::Exists(out.to_path_buf()));
    }
    let manifest = Manifest::load(data)?;
    let mut seqs = training_data::time_scaled_sequences(data, cfg.time_scale)?;
    for s in &mut seqs {
        for (x, y) in s.inputs.iter_mut().zip(s.targets.iter_mut()) {
            *y = cfg.target.encode(x, y);
            x[INPUTS - 1] = cfg.freq_input.encode(f64::from(x[INPUTS - 1]));
        }
    }
    let fingerprint = dataset::fingerprint(data)?;
    let inorm = MinMax::fit(seqs.iter().flat_map(|s| s.inputs.iter().copied()));
    let tnorm = MinMax::fit(seqs.iter().flat_map(|s| s.targets.iter().copied()));
    let prep = prepare(&seqs, &inorm, &tnorm, cfg)?;
    let samples: usize = prep.split.iter().sum();
    let batches_per_epoch = samples.div_ceil(cfg.batch * cfg.window);

    let ckpt = out.join(CHECKPOINT_DIR);
    if resume {
        recover_checkpoint(out)?;
    }
    let net = CnnLstm::init(cfg.architecture, &mut training_data::rng(cfg.seed))?;
    let mut adam = Adam::new(net.trainable(), cfg.learning_rate)?;
    let (mut first_epoch, mut elapsed0, mut last) = (1, 0.0, (f64::NAN, None));
    let net = if resume {
        let state_path = ckpt.join(STATE_FILE);
        let text = std::fs::read_to_string(&state_path).map_err(io(&state_path))?;
        let bad = |source: ResumeError| TrainError::Resume {
            path: ckpt.clone(),
            source,
        };
        let state: CheckpointState =
            serde_json::from_str(&text).map_err(|e| bad(ResumeError::State(e)))?;
        let same = TrainConfig {
            epochs: state.config.epochs,
            checkpoint_every: state.config.checkpoint_every,
            ..cfg.clone()
        };
        if same != state.config {
            return Err(bad(ResumeError::ConfigChanged {
                trained: Box::new(state.config),
                asked: Box::new(same),
            }));
        }
        if state.dataset_fingerprint != fingerprint {
            return Err(bad(ResumeError::OtherDataset {
                data: data.to_path_buf(),
            }));
        }
        if state.epoch >= cfg.epochs {
            return Err(bad(ResumeError::AlreadyReached {
                epoch: state.epoch,
                epochs: cfg.epochs,
            }));
        }
        let (loaded, _) = model::load(&ckpt)?;
        let opt = candle_core::safetensors::load(ckpt.join(OPTIMIZER_FILE), &Device::Cpu)
            .map_err(|e| bad(ResumeError::Optimizer(e)))?;
        adam = Adam::new(loaded.trainable(), cfg.learning_rate)?;
        adam.restore(opt, state.adam_step).map_err(bad)?;
        first_epoch = state.epoch + 1;
        elapsed0 = state.elapsed_s;
        last = state.last;
        loaded
    } else {
        net
    };

    std::fs::create_dir_all(out).map_err(io(out))?;
    let loss_path = out.join(LOSS_FILE);
    let mut loss_rows = String::from("epoch,train_loss,val_loss,elapsed_s\n");
    if resume {
        // keep the rows up to the checkpoint
        if let Ok(text) = std::fs::read_to_string(&loss_path) {
            for line in text.lines().skip(1) {
                let epoch: usize = line
                    .split(',')
                    .next()
                    .and_then(|e| e.parse().ok())
                    .unwrap_or(usize::MAX);
                if epoch < first_epoch {
                    loss_rows.push_str(line);
                    loss_rows.push('\n');
                }
            }
        }
    }
    std::fs::write(&loss_path, &loss_rows).map_err(io(&loss_path))?;
    let mut loss_file = std::fs::OpenOptions::new()
        .append(true)
        .open(&loss_path)
        .map_err(io(&loss_path))?;

    let dataset_info = DatasetInfo {
        path: data.display().to_string(),
        fingerprint: fingerprint.clone(),
        episodes: manifest.episodes.len(),
        sequences: seqs.len(),
        scenario: Some(manifest.scenario.clone()),
        demonstrated_freq_hz: manifest
            .episodes
            .iter()
            .any(|e| e.is_replay())
            .then(|| manifest.demonstrated_label_range_hz())
            .flatten(),
    };
    let model_config = |epochs: usize, last: (f64, Option<f64>), wall_s: f64| ModelConfig {
        format: model::MODEL_FORMAT.into(),
        format_version: model::MODEL_FORMAT_VERSION,
        software_version: env!("CARGO_PKG_VERSION").into(),
        architecture: cfg.architecture,
        input_norm: inorm.clone(),
        target_norm: tnorm.clone(),
        target: cfg.target,
        freq_input: cfg.freq_input,
        dataset: dataset_info.clone(),
        training: TrainingInfo {
            epochs,
            batches_per_epoch,
            batch: cfg.batch,
            window: cfg.window,
            learning_rate: cfg.learning_rate,
            seed: cfg.seed,
            val_fraction: cfg.val_fraction,
            input_noise: cfg.input_noise,
            time_scale: cfg.time_scale,
            final_train_loss: last.0,
            final_val_loss: last.1,
            wall_s,
        },
        ensemble: Vec::new(),
        weights_sha256: None,
    };
    let checkpoint = |net: &CnnLstm,
                      adam: &Adam,
                      epoch: usize,
                      last,
                      elapsed_s: f64|
     -> Result<(), TrainError> {
        // the checkpoint's files are written into a fresh directory that then replaces
        // the last checkpoint (`replace_checkpoint`): a run killed at any instant leaves
        // one whole checkpoint, never a model of one epoch beside the optimizer of another
        let ckpt = out.join(CHECKPOINT_PARTIAL);
        if ckpt.exists() {
            std::fs::remove_dir_all(&ckpt).map_err(io(&ckpt))?;
        }
        model::save(&ckpt, net, &model_config(epoch, last, elapsed_s))?;
        let opt_path = ckpt.join(OPTIMIZER_FILE);
        let partial = opt_path.with_extension("partial");
        candle_core::safetensors::save(&adam.tensors(), &partial)?;
        std::fs::rename(&partial, &opt_path).map_err(io(&opt_path))?;
        let state = CheckpointState {
            epoch,
            adam_step: adam.step,
            elapsed_s,
            config: cfg.clone(),
            dataset_fingerprint: fingerprint.clone(),
            last,
        };
        let path = ckpt.join(STATE_FILE);
        let json = serde_json::to_string_pretty(&state).map_err(TrainError::CheckpointState)?;
        std::fs::write(&path, json).map_err(io(&path))?;
        replace_checkpoint(out)
    };

    if !resume {
        // a fresh run (into an empty or --force'd directory): no snapshots of another run
        let old = out.join("snapshots");
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        }
    }
    let _ = on_event(TrainEvent::Start {
        first_epoch,
        epochs: cfg.epochs,
        batches_per_epoch,
        samples,
    });
    let t0 = Instant::now();
    let mut history = Vec::new();
    for epoch in first_epoch..=cfg.epochs {
        let mut rng = training_data::rng(cfg.seed.wrapping_add(epoch as u64));
        let mut sum = 0.0;
        let mut stop = false;
        for _ in 0..batches_per_epoch {
            let windows = draw_windows(&prep, cfg, &mut rng);
            let (x, y) = batch_tensors(&prep, &windows, cfg.window)?;
            let x = if cfg.input_noise > 0.0 {
                add_noise(&x, cfg.input_noise, &mut rng)?
            } else {
                x
            };
            let loss = net.training_loss(&x, &y)?;
            let grads = loss.backward()?;
            adam.update(&grads)?;
            let l = loss.to_scalar::<f32>()? as f64;
            sum += l;
            if on_event(TrainEvent::Batch { loss: l }).is_break() {
                stop = true;
            }
        }
        let train_loss = sum / batches_per_epoch as f64;
        if !train_loss.is_finite() {
            return Err(TrainError::Diverged {
                epoch,
                loss: train_loss,
            });
        }
        let val_loss = validation_loss(&net, &prep)?;
        let stats = EpochStats {
            epoch,
            train_loss,
            val_loss,
            elapsed_s: elapsed0 + t0.elapsed().as_secs_f64(),
        };
        last = (train_loss, val_loss.or(last.1));
        writeln!(
            loss_file,
            "{epoch},{train_loss:.6e},{},{:.2}",
            val_loss.map(|v| format!("{v:.6e}")).unwrap_or_default(),
            stats.elapsed_s
        )
        .map_err(io(&loss_path))?;
        history.push(stats);
        if on_event(TrainEvent::Epoch(stats)).is_break() {
            stop = true;
        }
        let scheduled = epoch % cfg.checkpoint_every == 0 || epoch == cfg.epochs;
        if stop || scheduled {
            checkpoint(&net, &adam, epoch, last, stats.elapsed_s)?;
        }
        if scheduled {
            model::save(
                &snapshot_dir(out, epoch),
                &net,
                &model_config(epoch, last, stats.elapsed_s),
            )?;
        }
        if stop && epoch < cfg.epochs {
            return Err(TrainError::Interrupted {
                epoch,
                checkpoint: ckpt,
            });
        }
    }
    let wall_s = elapsed0 + t0.elapsed().as_secs_f64();
    let config = model_config(cfg.epochs, last, wall_s);
    model::save(out, &net, &config)?;
    Ok(TrainOutcome {
        model: config,
        history,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testdata;

    fn swings(name: &str) -> PathBuf {
        let (dir, mut w) = testdata::writer(name);
        for (i, f) in [0.8, 1.3, 1.9].into_iter().enumerate() {
            testdata::add_swing(&mut w, i, f, 3000);
        }
        dir
    }

    fn tiny(epochs: usize) -> TrainConfig {
        TrainConfig {
            architecture: CnnLstmConfig {
                conv_channels: 4,
                kernel: 3,
                hidden: 12,
                layers: 1,
            },
            epochs,
            batch: 16,
            window: 40,
            learning_rate: 1e-2,
            seed: 3,
            val_fraction: 0.2,
            checkpoint_every: 5,
            input_noise: 0.0,
            target: TargetForm::Master,
            freq_input: FreqInput::Hz,
            time_scale: None,
        }
    }

    #[test]
    fn a_changed_setting_is_named_also_when_one_side_leaves_it_out() {
        let trained = TrainConfig::default();
        let asked = TrainConfig {
            time_scale: Some(TimeScale([0.9, 1.2])),
            architecture: CnnLstmConfig {
                hidden: 64,
                ..trained.architecture
            },
            ..trained.clone()
        };
        assert_eq!(
            differing(&trained, &asked),
            (
                "architecture.hidden = 50, time_scale = none".to_string(),
                "architecture.hidden = 64, time_scale = [0.9,1.2]".to_string()
            )
        );
        assert_eq!(
            differing(&trained, &trained.clone()),
            (String::new(), String::new())
        );
    }

    fn out_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("simbench-train-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn go(
        data: &Path,
        out: &Path,
        cfg: &TrainConfig,
        resume: bool,
    ) -> Result<TrainOutcome, TrainError> {
        train(data, out, cfg, resume, false, |_| ControlFlow::Continue(()))
    }

    #[test]
    fn training_on_a_small_synthetic_task_drives_the_loss_down_tenfold() {
        let data = swings("drop");
        let out = out_dir("drop");
        let r = go(&data, &out, &tiny(60), false).expect("train");
        let first = r.history[0].train_loss;
        let last = r.history.last().expect("epochs").train_loss;
        assert!(last < first / 10.0, "loss {first} → {last}");
        let val = r
            .model
            .training
            .final_val_loss
            .expect("validation held out");
        assert!(
            val < first / 10.0,
            "validation loss {val} vs first training loss {first}"
        );
        let csv = std::fs::read_to_string(out.join(LOSS_FILE)).expect("loss.csv");
        assert_eq!(csv.lines().count(), 61, "header + one row per epoch");
    }

    #[test]
    fn the_same_seed_gives_the_same_model_and_resuming_matches_an_uninterrupted_run() {
        let data = swings("repro");
        let weights = |d: &Path| std::fs::read(d.join(model::WEIGHTS_FILE)).expect("weights");
        let (a, b, c) = (out_dir("repro-a"), out_dir("repro-b"), out_dir("repro-c"));
        go(&data, &a, &tiny(10), false).expect("a");
        go(&data, &b, &tiny(10), false).expect("b");
        assert_eq!(weights(&a), weights(&b), "same seed, same data, same bytes");
        // 5 epochs, then resumed to 10
        go(&data, &c, &tiny(5), false).expect("c to 5");
        let r = go(&data, &c, &tiny(10), true).expect("c resumed");
        assert_eq!(r.history.first().map(|h| h.epoch), Some(6));
        assert_eq!(
            weights(&a),
            weights(&c),
            "a resumed run is the uninterrupted run"
        );
        let csv = std::fs::read_to_string(c.join(LOSS_FILE)).expect("loss.csv");
        assert_eq!(csv.lines().count(), 11);
        // every scheduled checkpoint left a snapshot; the last one is the final model
        let snaps: Vec<_> = std::fs::read_dir(a.join("snapshots"))
            .expect("snapshots")
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        assert_eq!(snaps, ["epoch-00005", "epoch-00010"]);
        assert_eq!(weights(&snapshot_dir(&a, 10)), weights(&a));
        let (_, cfg5) = model::load(&snapshot_dir(&c, 5)).expect("snapshot loads");
        assert_eq!(cfg5.training.epochs, 5);
        // another seed is another model
        let d = out_dir("repro-d");
        go(
            &data,
            &d,
            &TrainConfig {
                seed: 4,
                ..tiny(10)
            },
            false,
        )
        .expect("d");
        assert_ne!(weights(&a), weights(&d));
    }

    #[test]
    fn an_interrupted_run_checkpoints_and_says_how_to_resume() {
        let data = swings("interrupt");
        let out = out_dir("interrupt");
        let mut epochs = 0;
        let e = train(&data, &out, &tiny(50), false, false, |ev| {
            if let TrainEvent::Epoch(_) = ev {
                epochs += 1;
            }
            if epochs == 3 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .expect_err("interrupted");
        assert!(matches!(e, TrainError::Interrupted { epoch: 3, .. }), "{e}");
        assert!(e.to_string().contains("--resume"), "{e}");
        let r = go(&data, &out, &tiny(4), true).expect("resume");
        assert_eq!(r.history.len(), 1);
        // a non-empty output directory is not overwritten by a fresh run
        let e = go(&data, &out, &tiny(4), false).expect_err("exists");
        assert!(matches!(e, TrainError::Exists(_)), "{e}");
        // nor resumed with other settings
        let e = go(
            &data,
            &out,
            &TrainConfig {
                batch: 8,
                ..tiny(8)
            },
            true,
        )
        .expect_err("mismatch");
        assert!(e.to_string().contains("only --epochs"), "{e}");
    }

    #[test]
    fn a_saved_model_loads_bit_for_bit_and_a_damaged_one_is_refused() {
        let data = swings("saveload");
        let out = out_dir("saveload");
        go(&data, &out, &tiny(2), false).expect("train");
        let (a, cfg) = model::load(&out).expect("load");
        let (b, _) = model::load(&out).expect("load again");
        let x = Tensor::from_vec(
            (0..2 * 30 * INPUTS)
                .map(|i| ((i as f32) * 0.01).sin())
                .collect::<Vec<f32>>(),
            (2, 30, INPUTS),
            &Device::Cpu,
        )
        .expect("x");
        let ya = a
            .forward(&x, false)
            .and_then(|y| y.flatten_all()?.to_vec1::<f32>())
            .expect("a");
        let yb = b
            .forward(&x, false)
            .and_then(|y| y.flatten_all()?.to_vec1::<f32>())
            .expect("b");
        assert!(ya.iter().zip(&yb).all(|(p, q)| p.to_bits() == q.to_bits()));
        // the in-memory network that was saved gives the same bits too
        let copy = out_dir("saveload-copy");
        model::save(&copy, &a, &cfg).expect("save");
        assert_eq!(
            std::fs::read(copy.join(model::WEIGHTS_FILE)).expect("w"),
            std::fs::read(out.join(model::WEIGHTS_FILE)).expect("w")
        );

        let weights = copy.join(model::WEIGHTS_FILE);
        let bytes = std::fs::read(&weights).expect("w");
        std::fs::write(&weights, &bytes[..bytes.len() / 2]).expect("truncate");
        let e = model::load(&copy).expect_err("truncated");
        assert!(matches!(e, ModelError::Weights { .. }), "{e}");
        // one flipped bit in a parameter reads as valid safetensors: the checksum catches it
        let mut flipped = bytes.clone();
        let k = flipped.len() - 5;
        flipped[k] ^= 0x01;
        std::fs::write(&weights, &flipped).expect("flip");
        let e = model::load(&copy).expect_err("flipped");
        assert!(e.to_string().contains("checksum mismatch"), "{e}");

        let config = copy.join(model::CONFIG_FILE);
        let text = std::fs::read_to_string(out.join(model::CONFIG_FILE)).expect("c");
        std::fs::write(&weights, &bytes).expect("restore");
        std::fs::write(&config, text.replace("\"hidden\": 12", "\"hidden\": 13")).expect("edit");
        let e = model::load(&copy).expect_err("other architecture");
        assert!(
            e.to_string().contains("expected [52, 13]") || e.to_string().contains("shape"),
            "{e}"
        );
        std::fs::write(&config, "{ not json").expect("garble");
        let e = model::load(&copy).expect_err("garbled");
        assert!(matches!(e, ModelError::Config { .. }), "{e}");
        std::fs::write(&config, text.replace(model::MODEL_FORMAT, "something-else")).expect("edit");
        assert!(model::load(&copy)
            .expect_err("format")
            .to_string()
            .contains("format"));
    }

    #[test]
    fn unusable_data_is_a_clear_error() {
        let out = out_dir("baddata");
        let (empty, _w) = testdata::writer("empty");
        let e = go(&empty, &out, &tiny(1), false).expect_err("empty");
        assert!(e.to_string().contains("no episodes"), "{e}");
        let e = go(Path::new("/nonexistent/simbench"), &out, &tiny(1), false).expect_err("missing");
        assert!(e.to_string().contains("manifest.json"), "{e}");
        let data = swings("window");
        let e = go(
            &data,
            &out,
            &TrainConfig {
                window: 500,
                ..tiny(1)
            },
            false,
        )
        .expect_err("window");
        assert!(e.to_string().contains("window of 500 steps"), "{e}");
        let e = go(
            &data,
            &out,
            &TrainConfig {
                learning_rate: -1.0,
                ..tiny(1)
            },
            false,
        )
        .expect_err("lr");
        assert!(e.to_string().contains("learning rate"), "{e}");
    }

    #[test]
    fn input_noise_has_its_standard_deviation_spares_the_frequency_and_is_seeded() {
        let x = Tensor::zeros((4, 500, INPUTS), candle_core::DType::F32, &Device::Cpu).expect("x");
        let noisy = |seed| {
            add_noise(&x, 0.02, &mut training_data::rng(seed))
                .and_then(|t| t.flatten_all()?.to_vec1::<f32>())
                .expect("noise")
        };
        let v = noisy(1);
        assert_eq!(v, noisy(1));
        assert_ne!(v, noisy(2));
        let slave: Vec<f64> = v
            .chunks(INPUTS)
            .flat_map(|r| r[..INPUTS - 1].iter().map(|&x| x as f64))
            .collect();
        let sd = (slave.iter().map(|x| x * x).sum::<f64>() / slave.len() as f64).sqrt();
        assert!((sd - 0.02).abs() < 0.001, "standard deviation {sd}");
        assert!(
            v.chunks(INPUTS).all(|r| r[INPUTS - 1] == 0.0),
            "the frequency is untouched"
        );
    }

    #[test]
    fn a_residual_model_predicts_the_master_by_adding_the_slave_back() {
        use crate::{Observation, Policy};
        let data = swings("residual");
        let out = out_dir("residual");
        let cfg = TrainConfig {
            target: TargetForm::Residual,
            ..tiny(60)
        };
        let r = go(&data, &out, &cfg, false).expect("train");
        assert_eq!(r.model.target, TargetForm::Residual);
        let text = std::fs::read_to_string(out.join(model::CONFIG_FILE)).expect("config");
        assert!(text.contains("\"target\": \"residual\""), "{text}");
        let first = r.history[0].train_loss;
        let last = r.history.last().expect("epochs").train_loss;
        assert!(last < first / 10.0, "loss {first} → {last}");

        // closed over the training data's first sequence, the policy's output is the
        // master's response (which spans 0.6 in every channel), not the residual
        let seq = &training_data::augmented_sequences(&data).expect("data")[0];
        let mut policy = model::CnnLstmPolicy::load(&out).expect("load");
        let mut err = [0.0f64; TARGETS];
        for (x, m) in seq.inputs.iter().zip(&seq.targets) {
            let y = policy
                .step(&Observation {
                    slave: control::JointState {
                        theta_rad: std::array::from_fn(|j| x[j] as f64),
                        omega_rad_s: std::array::from_fn(|j| x[3 + j] as f64),
                        torque_nm: std::array::from_fn(|j| x[6 + j] as f64),
                    },
                    freq_cmd_hz: x[INPUTS - 1] as f64,
                })
                .expect("step");
            let y: Vec<f64> = y
                .theta_rad
                .iter()
                .chain(&y.omega_rad_s)
                .chain(&y.torque_nm)
                .copied()
                .collect();
            for i in 0..TARGETS {
                err[i] += (y[i] - m[i] as f64).abs() / seq.inputs.len() as f64;
            }
        }
        for (i, e) in err.iter().enumerate() {
            assert!(
                *e < 0.06,
                "channel {i}: mean error {e} against a span of 0.6"
            );
        }

        // a residual model and a master model do not average
        let m = out_dir("residual-master");
        go(&data, &m, &tiny(2), false).expect("train master");
        let e = model::save_ensemble(&out_dir("residual-mixed"), &[out.clone(), m])
            .expect_err("mixed forms");
        assert!(e.to_string().contains("normalisation"), "{e}");
    }

    #[test]
    fn a_time_scaled_model_records_its_factors_and_the_demonstrations_range() {
        let data = swings("timescale-train");
        let out = out_dir("timescale");
        let cfg = TrainConfig {
            time_scale: Some(TimeScale([0.8, 1.2])),
            ..tiny(2)
        };
        let r = go(&data, &out, &cfg, false).expect("train");
        let text = std::fs::read_to_string(out.join(model::CONFIG_FILE)).expect("config");
        assert!(
            text.contains("\"time_scale\": [\n      0.8,\n      1.2\n    ]"),
            "{text}"
        );
        // the network saw labels from 0.8 × 0.8 to 1.9 × 1.2 Hz; the person made 0.8–1.9
        let (lo, hi) = r.model.trained_freq_range_hz();
        assert!(
            (lo - 0.64).abs() < 1e-5 && (hi - 2.28).abs() < 1e-5,
            "{lo} {hi}"
        );
        let (lo, hi) = r.model.demonstrated_freq_range_hz();
        assert!(
            (lo - 0.8).abs() < 1e-5 && (hi - 1.9).abs() < 1e-5,
            "{lo} {hi}"
        );
        // without the option nothing is written and the two ranges agree
        let plain = go(&data, &out_dir("timescale-plain"), &tiny(2), false).expect("train");
        assert_eq!(
            plain.model.trained_freq_range_hz(),
            plain.model.demonstrated_freq_range_hz()
        );
        assert!(!serde_json::to_string(&plain.model)
            .expect("json")
            .contains("time_scale"));
    }

    #[test]
    fn a_model_of_demonstrations_and_replays_records_the_persons_range() {
        let (data, mut w) = testdata::writer("replays-train");
        for (i, f) in [0.8, 1.3, 1.9].into_iter().enumerate() {
            testdata::add_swing(&mut w, i, f, 3000);
        }
        // a fourth episode that `simbench augment` would have added: a replay, faster
        testdata::add_swing(&mut w, 3, 2.4, 3000);
        let mut m = crate::dataset::Manifest::load(&data).expect("manifest");
        m.episodes[3].extra.insert(
            crate::dataset::SOURCE_KEY.into(),
            serde_json::json!(crate::dataset::REPLAY_SOURCE),
        );
        std::fs::write(
            data.join("manifest.json"),
            serde_json::to_string_pretty(&m).expect("json"),
        )
        .expect("write");
        assert_eq!(m.demonstrated_label_range_hz(), Some([0.8, 1.9]));
        let r = go(&data, &out_dir("replays"), &tiny(2), false).expect("train");
        assert_eq!(r.model.dataset.demonstrated_freq_hz, Some([0.8, 1.9]));
        let (lo, hi) = r.model.trained_freq_range_hz();
        assert!(
            (lo - 0.8).abs() < 1e-5 && (hi - 2.4).abs() < 1e-5,
            "{lo} {hi}"
        );
        assert_eq!(r.model.demonstrated_freq_range_hz(), (0.8, 1.9));
        // a dataset of demonstrations only writes no such field
        let plain = go(
            &swings("replays-plain"),
            &out_dir("replays-plain"),
            &tiny(2),
            false,
        )
        .expect("train");
        assert_eq!(plain.model.dataset.demonstrated_freq_hz, None);
        assert!(!serde_json::to_string(&plain.model)
            .expect("json")
            .contains("demonstrated_freq_hz"));
    }

    #[test]
    fn a_period_model_learns_and_steps_on_the_commands_period() {
        use crate::{Observation, Policy};
        let data = swings("period");
        let out = out_dir("period");
        let cfg = TrainConfig {
            freq_input: FreqInput::Period,
            ..tiny(5)
        };
        let r = go(&data, &out, &cfg, false).expect("train");
        let text = std::fs::read_to_string(out.join(model::CONFIG_FILE)).expect("config");
        assert!(text.contains("\"freq_input\": \"period\""), "{text}");
        // the statistics are of the period, the range reported in hertz
        let i = INPUTS - 1;
        let norm = &r.model.input_norm;
        assert!((norm.min[i] - 1.0 / 1.9).abs() < 1e-5 && (norm.max[i] - 1.0 / 0.8).abs() < 1e-5);
        let (lo, hi) = r.model.trained_freq_range_hz();
        assert!(
            (lo - 0.8).abs() < 1e-5 && (hi - 1.9).abs() < 1e-5,
            "{lo} {hi}"
        );
        // the policy feeds the network the period: the same weights read as a model in
        // hertz, stepped with the period as the "command", give the same outputs
        let hz = out_dir("period-as-hz");
        std::fs::create_dir_all(&hz).expect("dir");
        std::fs::copy(out.join(model::WEIGHTS_FILE), hz.join(model::WEIGHTS_FILE)).expect("copy");
        std::fs::write(
            hz.join(model::CONFIG_FILE),
            text.replace("\"freq_input\": \"period\",", ""),
        )
        .expect("write");
        let mut as_period = model::CnnLstmPolicy::load(&out).expect("load");
        let mut as_hz = model::CnnLstmPolicy::load(&hz).expect("load hz");
        for k in 0..20 {
            let slave = control::JointState {
                theta_rad: [0.1 * (f64::from(k) * 0.3).sin(), 0.2, 0.8],
                ..Default::default()
            };
            let f = 1.5;
            let a = as_period
                .step(&Observation {
                    slave,
                    freq_cmd_hz: f,
                })
                .expect("step");
            let b = as_hz
                .step(&Observation {
                    slave,
                    freq_cmd_hz: f64::from((1.0 / f) as f32),
                })
                .expect("step");
            assert_eq!(a, b, "step {k}");
        }
    }

    #[test]
    fn target_forms_round_trip_and_the_reaction_enters_with_its_sign() {
        let x: [f32; INPUTS] = std::array::from_fn(|i| 0.1 * i as f32 - 0.3);
        let m: [f32; TARGETS] = std::array::from_fn(|i| 0.07 * i as f32 + 0.2);
        for form in [
            TargetForm::Master,
            TargetForm::Residual,
            TargetForm::PostureResidual,
        ] {
            let back = form.decode(&x, &form.encode(&x, &m));
            for i in 0..TARGETS {
                assert!((back[i] - m[i]).abs() < 1e-6, "{form} channel {i}");
            }
            assert_eq!(form.to_string().parse::<TargetForm>(), Ok(form));
        }
        let r = TargetForm::Residual.encode(&x, &m);
        assert_eq!(r[1], m[1] - x[1], "θ: master minus slave");
        assert_eq!(r[7], m[7] + x[7], "τ: master plus the slave's reaction");
        assert_eq!(TargetForm::Master.encode(&x, &m), m);
        // the posture form: joints 2 and 3 relative to the slave, joint 1 the master's own
        let p = TargetForm::PostureResidual.encode(&x, &m);
        for i in 0..TARGETS {
            let expected = if i.is_multiple_of(3) { m[i] } else { r[i] };
            assert_eq!(p[i], expected, "channel {i}");
        }
        let e = "slave".parse::<TargetForm>().expect_err("unknown form");
        assert!(e.contains("`slave`") && e.contains("residual"), "{e}");
    }

    /// The policy's predictions over a few steps of a made-up slave response.
    fn predictions(policy: &mut model::CnnLstmPolicy) -> Vec<[f64; 9]> {
        use crate::{Observation, Policy};
        policy.reset();
        (0..25)
            .map(|k| {
                let t = k as f64 * 0.02;
                let slave = control::JointState {
                    theta_rad: [0.2 * (7.0 * t).sin(), 0.2, 0.76],
                    omega_rad_s: [1.4 * (7.0 * t).cos(), 0.0, 0.0],
                    torque_nm: [0.05 * (7.0 * t).cos(), -0.02, 0.01],
                };
                let y = policy
                    .step(&Observation {
                        slave,
                        freq_cmd_hz: 1.1,
                    })
                    .expect("step");
                let mut v = [0.0; 9];
                v[..3].copy_from_slice(&y.theta_rad);
                v[3..6].copy_from_slice(&y.omega_rad_s);
                v[6..].copy_from_slice(&y.torque_nm);
                v
            })
            .collect()
    }

    #[test]
    fn an_ensemble_averages_its_members_and_refuses_models_that_do_not_belong_together() {
        let data = swings("ensemble");
        let (a, b) = (out_dir("ensemble-a"), out_dir("ensemble-b"));
        go(&data, &a, &tiny(2), false).expect("train a");
        go(&data, &b, &TrainConfig { seed: 4, ..tiny(2) }, false).expect("train b");
        let ens = out_dir("ensemble-ab");
        let cfg = model::save_ensemble(&ens, &[a.clone(), b.clone()]).expect("ensemble");
        assert_eq!(cfg.ensemble.len(), 2);
        assert_eq!(cfg.ensemble[1].model, b.display().to_string());

        // its members come back bit for bit, in order
        let (nets, _) = model::load_members(&ens).expect("load");
        let (na, _) = model::load(&a).expect("a");
        let (nb, _) = model::load(&b).expect("b");
        for (n, m) in nets.iter().zip([&na, &nb]) {
            assert_eq!(n.tensors().len(), m.tensors().len());
            for ((k1, t1), (k2, t2)) in n.tensors().iter().zip(m.tensors().iter()) {
                assert_eq!(k1, k2);
                let (v1, v2) = (
                    t1.flatten_all()
                        .and_then(|t| t.to_vec1::<f32>())
                        .expect("v"),
                    t2.flatten_all()
                        .and_then(|t| t.to_vec1::<f32>())
                        .expect("v"),
                );
                assert!(
                    v1.iter().zip(&v2).all(|(p, q)| p.to_bits() == q.to_bits()),
                    "{k1}"
                );
            }
        }
        // and its prediction is the members' mean, step after step
        let pa = predictions(&mut model::CnnLstmPolicy::load(&a).expect("a"));
        let pb = predictions(&mut model::CnnLstmPolicy::load(&b).expect("b"));
        let mut pe = model::CnnLstmPolicy::load(&ens).expect("ensemble");
        assert_eq!(pe.members(), 2);
        let pe = predictions(&mut pe);
        let mut differ = false;
        for ((ya, yb), ye) in pa.iter().zip(&pb).zip(&pe) {
            for i in 0..9 {
                let mean = 0.5 * (ya[i] + yb[i]);
                assert!(
                    (ye[i] - mean).abs() <= 1e-5 * (1.0 + mean.abs()),
                    "{i}: {} vs {mean}",
                    ye[i]
                );
                differ |= (ya[i] - yb[i]).abs() > 1e-4;
            }
        }
        assert!(differ, "the two members should not predict alike");

        // an ensemble is not a single network, nor a member of another ensemble
        let e = model::load(&ens).expect_err("not single");
        assert!(e.to_string().contains("ensemble of 2"), "{e}");
        let e = model::save_ensemble(&out_dir("ensemble-nested"), &[a.clone(), ens.clone()])
            .expect_err("nested");
        assert!(e.to_string().contains("ensemble of 2"), "{e}");
        // one model is not an ensemble
        let e = model::save_ensemble(&out_dir("ensemble-one"), std::slice::from_ref(&a))
            .expect_err("one");
        assert!(e.to_string().contains("at least two"), "{e}");
        // a model of other data does not belong
        let other_data = {
            let (dir, mut w) = testdata::writer("ensemble-other");
            for (i, f) in [0.7, 1.5].into_iter().enumerate() {
                testdata::add_swing(&mut w, i, f, 3000);
            }
            dir
        };
        let c = out_dir("ensemble-c");
        go(&other_data, &c, &tiny(2), false).expect("train c");
        let e = model::save_ensemble(&out_dir("ensemble-ac"), &[a.clone(), c.clone()])
            .expect_err("other data");
        assert!(e.to_string().contains("differs"), "{e}");
        // a missing member's weights are named
        let weights = ens.join(model::WEIGHTS_FILE);
        let mut t = candle_core::safetensors::load(&weights, &Device::Cpu).expect("read");
        t.retain(|k, _| !k.starts_with("member1."));
        candle_core::safetensors::save(&t, &weights).expect("write");
        let e = model::load_members(&ens).expect_err("changed weights");
        assert!(e.to_string().contains("checksum mismatch"), "{e}");
        // without a checksum (a model saved before they existed) the member is named
        let config = ens.join(model::CONFIG_FILE);
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&config).expect("config")).expect("json");
        v.as_object_mut().expect("object").remove("weights_sha256");
        std::fs::write(&config, v.to_string()).expect("write config");
        let e = model::load_members(&ens).expect_err("member 1 gone");
        assert!(e.to_string().contains("member 1"), "{e}");
    }
}
