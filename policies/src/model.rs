//! A trained model on disk, and the policy that runs it.
//!
//! A model directory holds `model.safetensors` (every parameter and batch-norm buffer,
//! PyTorch names) and `config.json` ([`ModelConfig`]: architecture, the max–min
//! statistics of inputs and targets, the dataset's fingerprint and how it was trained).
//! Loading checks every field and every tensor's name, shape, dtype and finiteness, so a
//! corrupt, truncated or mismatched model is an error that says what is wrong.
//!
//! A model may also be an *ensemble*: several networks of the same architecture trained
//! on the same data (in practice snapshots of one training run), whose predictions the
//! policy averages. Its `config.json` lists the members in `ensemble` and its weights
//! file holds member `i`'s tensors as `member{i}.<name>`. [`save_ensemble`] builds one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use control::JointState;
use serde::{Deserialize, Serialize};

use crate::cnn_lstm::{CnnLstm, CnnLstmConfig, Stepper};
use crate::training_data::{FreqInput, MinMax, TargetForm, INPUTS, TARGETS};
use crate::{ConfigError, Observation, Policy, PolicyError};

/// `format` of a model's config.json.
pub const MODEL_FORMAT: &str = "simbench-cnn-lstm";
/// Version of that format.
pub const MODEL_FORMAT_VERSION: u32 = 1;
/// The weights file in a model directory.
pub const WEIGHTS_FILE: &str = "model.safetensors";
/// The configuration file in a model directory.
pub const CONFIG_FILE: &str = "config.json";

/// Where a model's training data came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetInfo {
    /// The dataset directory as given to `train`.
    pub path: String,
    /// SHA-256 of the manifest and every episode file, in manifest order.
    pub fingerprint: String,
    /// Demonstrations.
    pub episodes: usize,
    /// 50 Hz sequences after augmentation.
    pub sequences: usize,
    /// How the demonstrations were made: the dataset manifest's `scenario` (the
    /// collection plan, the environment, the device), so that the baselines can replay
    /// a demonstration of the same person without the dataset at hand. Absent in
    /// models trained before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<serde_json::Value>,
    /// The range of the person's frequency labels \[Hz\], written when the dataset also
    /// holds replays (`simbench augment`), whose labels lie beyond it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub demonstrated_freq_hz: Option<[f64; 2]>,
}

/// How a model was trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingInfo {
    /// Epochs completed.
    pub epochs: usize,
    /// Mini-batches per epoch.
    pub batches_per_epoch: usize,
    /// Windows per mini-batch.
    pub batch: usize,
    /// Steps per window (50 Hz).
    pub window: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Seed of initialisation and batch draws.
    pub seed: u64,
    /// Trailing fraction of every sequence held out for validation.
    pub val_fraction: f64,
    /// Noise on the training inputs (normalised standard deviation; 0 in the paper).
    #[serde(default)]
    pub input_noise: f64,
    /// The time-scale augmentation's factors, if any (`train --time-scale`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_scale: Option<crate::training_data::TimeScale>,
    /// Training loss of the last epoch (normalised MSE).
    pub final_train_loss: f64,
    /// Validation loss at the end, if any was held out.
    pub final_val_loss: Option<f64>,
    /// Wall time of training \[s\] (all sessions, when resumed).
    pub wall_s: f64,
}

/// `config.json` of a model directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// [`MODEL_FORMAT_VERSION`].
    pub format_version: u32,
    /// simbench version that wrote it.
    pub software_version: String,
    /// Network shape.
    pub architecture: CnnLstmConfig,
    /// Max–min statistics of the 10 inputs (slave θ, θ̇, τ and the frequency command).
    pub input_norm: MinMax,
    /// Max–min statistics of the 9 targets (master θ, θ̇, τ, or their residuals).
    pub target_norm: MinMax,
    /// What the outputs are: the master's response (absent: every model written before
    /// the option) or its residual on the slave's ([`TargetForm`]).
    #[serde(default, skip_serializing_if = "TargetForm::is_master")]
    pub target: TargetForm,
    /// How the frequency command enters the network (absent: hertz, every model written
    /// before the option; [`FreqInput`]).
    #[serde(default, skip_serializing_if = "FreqInput::is_hz")]
    pub freq_input: FreqInput,
    /// The training data.
    pub dataset: DatasetInfo,
    /// The training run (of the first member, for an ensemble).
    pub training: TrainingInfo,
    /// The networks whose predictions this model averages, in the order of its weights;
    /// empty for a single network.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ensemble: Vec<EnsembleMember>,
    /// SHA-256 (hex) of `model.safetensors`, which loading verifies: a changed byte in
    /// the weights is an error, not a different policy. Written by every save; a model
    /// written before it existed has none and loads unchecked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights_sha256: Option<String>,
}

/// One network of an ensemble, and where it came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleMember {
    /// The model directory it was copied from, as given.
    pub model: String,
    /// Its epochs of training.
    pub epochs: usize,
    /// Its training loss at that epoch (normalised MSE).
    pub final_train_loss: f64,
    /// Its validation loss at that epoch, if any was held out.
    pub final_val_loss: Option<f64>,
}

/// Prefix of member `i`'s tensors in an ensemble's weights file.
fn member_prefix(i: usize) -> String {
    format!("member{i}.")
}

impl ModelConfig {
    /// The demonstrations' range of frequency commands \[Hz\]: the person's labels where
    /// the dataset also held replays, else [`Self::trained_freq_range_hz`]
    /// with a time-scale augmentation's factors taken out (they stretch the labels the
    /// network saw beyond what the person demonstrated).
    pub fn demonstrated_freq_range_hz(&self) -> (f64, f64) {
        if let Some([lo, hi]) = self.dataset.demonstrated_freq_hz {
            return (lo, hi);
        }
        let (a, b) = self.trained_freq_range_hz();
        match self.training.time_scale {
            Some(t) => {
                let (lo, hi) = t.factors(20);
                (a / lo, b / hi)
            }
            None => (a, b),
        }
    }

    /// The range of frequency commands seen in training \[Hz\] (the demonstrations' labels,
    /// rescaled too under `train --time-scale`).
    pub fn trained_freq_range_hz(&self) -> (f64, f64) {
        let i = INPUTS - 1;
        let (a, b) = (
            self.freq_input.decode(f64::from(self.input_norm.min[i])),
            self.freq_input.decode(f64::from(self.input_norm.max[i])),
        );
        (a.min(b), a.max(b))
    }
}

/// Why a model could not be saved or loaded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// config.json is malformed or inconsistent.
    #[error("{path}: {source}")]
    Config {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: ModelConfigError,
    },
    /// The weights are unreadable or do not fit the architecture.
    #[error("{path}: {source}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong (boxed: Candle's errors are large).
        source: Box<WeightsError>,
    },
}

/// What is wrong with a model's configuration, or with models put together as an
/// ensemble.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelConfigError {
    /// config.json is not JSON of a model configuration.
    #[error("{0} (expected a simbench model config.json)")]
    Json(#[source] serde_json::Error),
    /// The configuration could not be serialised.
    #[error(transparent)]
    Serialize(serde_json::Error),
    /// `format` is not [`MODEL_FORMAT`].
    #[error("format is `{found}`, expected `{expected}`", expected = MODEL_FORMAT)]
    Format {
        /// The format written.
        found: String,
    },
    /// `format_version` is not [`MODEL_FORMAT_VERSION`].
    #[error("format version {found}, this simbench reads version {version}", version = MODEL_FORMAT_VERSION)]
    FormatVersion {
        /// The version written.
        found: u32,
    },
    /// The architecture is out of range.
    #[error("architecture: {0}")]
    Architecture(#[source] ConfigError),
    /// A normalisation has the wrong number of channels.
    #[error("{what} has {min}/{max} min/max values, expected {expected}")]
    NormLength {
        /// `input_norm` or `target_norm`.
        what: &'static str,
        /// Minimum values given.
        min: usize,
        /// Maximum values given.
        max: usize,
        /// Channels expected.
        expected: usize,
    },
    /// A normalisation channel's bounds are not finite or are inverted.
    #[error("{what}[{index}] is [{min}, {max}]: expected finite bounds with min ≤ max")]
    NormBounds {
        /// `input_norm` or `target_norm`.
        what: &'static str,
        /// The channel.
        index: usize,
        /// Its minimum.
        min: f32,
        /// Its maximum.
        max: f32,
    },
    /// Every channel's bounds are equal: the data never varied.
    #[error("{what}: every channel has min = max: expected data that varies (the network would see, or predict, a constant)")]
    NormDegenerate {
        /// `input_norm` or `target_norm`.
        what: &'static str,
    },
    /// An ensemble where a single network was expected.
    #[error("an ensemble of {members} networks, expected a single network (a training run's model or snapshot)")]
    Ensemble {
        /// Its members.
        members: usize,
    },
    /// Fewer than two models given for an ensemble.
    #[error("{given} member(s) given: an ensemble needs at least two models")]
    TooFewMembers {
        /// Models given.
        given: usize,
    },
    /// A member differs from the first in something all members must share.
    #[error("its {field} differs from that of {first}: an ensemble's members must share architecture, normalisation and training data")]
    MemberMismatch {
        /// What differs.
        field: &'static str,
        /// The first member's directory.
        first: PathBuf,
    },
}

/// Why weights could not be written or read, or networks cannot form a policy.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WeightsError {
    /// Writing the safetensors file failed.
    #[error(transparent)]
    Save(candle_core::Error),
    /// The file is not safetensors.
    #[error("not a readable safetensors file ({0})")]
    Unreadable(#[source] candle_core::Error),
    /// The file's bytes are not the ones `config.json` recorded.
    #[error("checksum mismatch: SHA-256 {found}, expected {expected} (config.json weights_sha256): the weights were changed or damaged after they were saved")]
    Checksum {
        /// What config.json records.
        expected: String,
        /// What the file hashes to.
        found: String,
    },
    /// The tensors do not fit the architecture.
    #[error("{source} (architecture {architecture:?})")]
    Mismatch {
        /// What does not fit (boxed: Candle's errors are large).
        source: Box<candle_core::Error>,
        /// The configured architecture.
        architecture: CnnLstmConfig,
    },
    /// An ensemble member's tensors do not fit the architecture.
    #[error("member {member}: {source} (architecture {architecture:?})")]
    MemberMismatch {
        /// The member.
        member: usize,
        /// What does not fit.
        source: Box<candle_core::Error>,
        /// The configured architecture.
        architecture: CnnLstmConfig,
    },
    /// A tensor that belongs to no member of the ensemble.
    #[error("unexpected tensor `{name}` for an ensemble of {members} members")]
    UnexpectedTensor {
        /// Its name.
        name: String,
        /// The ensemble's members.
        members: usize,
    },
    /// A policy built of no networks.
    #[error("a policy needs at least one network")]
    NoNetworks,
    /// A network's recurrent state could not be set up.
    #[error(transparent)]
    Stepper(candle_core::Error),
}

fn check_norm(norm: &MinMax, n: usize, what: &'static str) -> Result<(), ModelConfigError> {
    if norm.min.len() != n || norm.max.len() != n {
        return Err(ModelConfigError::NormLength {
            what,
            min: norm.min.len(),
            max: norm.max.len(),
            expected: n,
        });
    }
    for index in 0..n {
        let (min, max) = (norm.min[index], norm.max[index]);
        if !min.is_finite() || !max.is_finite() || max < min {
            return Err(ModelConfigError::NormBounds {
                what,
                index,
                min,
                max,
            });
        }
    }
    // one channel may be constant in the data (one frequency label, a joint that never
    // moved); all of them cannot, or the network saw or learned nothing
    if (0..n).all(|i| norm.max[i] == norm.min[i]) {
        return Err(ModelConfigError::NormDegenerate { what });
    }
    Ok(())
}

/// Writes `path` through `write`, which is given the `.partial` sibling to write.
fn write_atomic(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), ModelError>,
) -> Result<(), ModelError> {
    let partial = path.with_extension("partial");
    write(&partial)?;
    std::fs::rename(&partial, path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `net` and `config` into `dir` (created if needed); each file is written to a
/// `.partial` sibling and renamed, so a reader never sees half a model.
pub fn save(dir: &Path, net: &CnnLstm, config: &ModelConfig) -> Result<(), ModelError> {
    std::fs::create_dir_all(dir).map_err(|source| ModelError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let tensors: std::collections::HashMap<String, Tensor> = net.tensors().into_iter().collect();
    let mut config = config.clone();
    config.weights_sha256 = Some(write_weights(&dir.join(WEIGHTS_FILE), &tensors)?);
    write_config(dir, &config)
}

/// SHA-256 (hex) of the file at `path`.
fn sha256_file(path: &Path) -> Result<String, ModelError> {
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(format!("{:x}", Sha256::digest(&bytes)))
}

/// Writes the weights and returns their SHA-256 (hex).
fn write_weights(
    path: &Path,
    tensors: &std::collections::HashMap<String, Tensor>,
) -> Result<String, ModelError> {
    let mut sha = String::new();
    write_atomic(path, |p| {
        candle_core::safetensors::save(tensors, p).map_err(|e| ModelError::Weights {
            path: p.to_path_buf(),
            source: Box::new(WeightsError::Save(e)),
        })?;
        sha = sha256_file(p)?;
        Ok(())
    })?;
    Ok(sha)
}

fn write_config(dir: &Path, config: &ModelConfig) -> Result<(), ModelError> {
    let json = serde_json::to_string_pretty(config).map_err(|e| ModelError::Config {
        path: dir.join(CONFIG_FILE),
        source: ModelConfigError::Serialize(e),
    })?;
    write_atomic(&dir.join(CONFIG_FILE), |p| {
        std::fs::write(p, json + "\n").map_err(|source| ModelError::Io {
            path: p.to_path_buf(),
            source,
        })
    })
}

/// Reads and validates `config.json` of the model in `dir`.
pub fn load_config(dir: &Path) -> Result<ModelConfig, ModelError> {
    let path = dir.join(CONFIG_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| ModelError::Io {
        path: path.clone(),
        source,
    })?;
    let bad = |source: ModelConfigError| ModelError::Config {
        path: path.clone(),
        source,
    };
    let cfg: ModelConfig =
        serde_json::from_str(&text).map_err(|e| bad(ModelConfigError::Json(e)))?;
    if cfg.format != MODEL_FORMAT {
        return Err(bad(ModelConfigError::Format { found: cfg.format }));
    }
    if cfg.format_version != MODEL_FORMAT_VERSION {
        return Err(bad(ModelConfigError::FormatVersion {
            found: cfg.format_version,
        }));
    }
    cfg.architecture
        .validate()
        .map_err(|e| bad(ModelConfigError::Architecture(e)))?;
    check_norm(&cfg.input_norm, INPUTS, "input_norm").map_err(&bad)?;
    check_norm(&cfg.target_norm, TARGETS, "target_norm").map_err(&bad)?;
    Ok(cfg)
}

/// Loads the single-network model in `dir`: its configuration and its network. An
/// ensemble is an error here; [`load_members`] reads both kinds.
pub fn load(dir: &Path) -> Result<(CnnLstm, ModelConfig), ModelError> {
    let members = load_config(dir)?.ensemble.len();
    if members > 0 {
        return Err(ModelError::Config {
            path: dir.join(CONFIG_FILE),
            source: ModelConfigError::Ensemble { members },
        });
    }
    let (mut nets, cfg) = load_members(dir)?;
    Ok((nets.remove(0), cfg))
}

/// Loads the model in `dir`, a single network or an ensemble: its configuration and
/// its networks (one, or every member in order).
pub fn load_members(dir: &Path) -> Result<(Vec<CnnLstm>, ModelConfig), ModelError> {
    let cfg = load_config(dir)?;
    let path = dir.join(WEIGHTS_FILE);
    if !path.is_file() {
        return Err(ModelError::Io {
            path,
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no weights file"),
        });
    }
    let weights = |e: WeightsError| ModelError::Weights {
        path: path.clone(),
        source: Box::new(e),
    };
    if let Some(expected) = &cfg.weights_sha256 {
        let found = sha256_file(&path)?;
        if &found != expected {
            return Err(weights(WeightsError::Checksum {
                expected: expected.clone(),
                found,
            }));
        }
    }
    let tensors = candle_core::safetensors::load(&path, &Device::Cpu)
        .map_err(|e| weights(WeightsError::Unreadable(e)))?;
    let mut tensors: BTreeMap<String, Tensor> = tensors.into_iter().collect();
    let architecture = cfg.architecture;
    let build = |member: Option<usize>, t: BTreeMap<String, Tensor>| {
        CnnLstm::from_tensors(architecture, t).map_err(|e| {
            let source = Box::new(e);
            weights(match member {
                None => WeightsError::Mismatch {
                    source,
                    architecture,
                },
                Some(member) => WeightsError::MemberMismatch {
                    member,
                    source,
                    architecture,
                },
            })
        })
    };
    if cfg.ensemble.is_empty() {
        let net = build(None, tensors)?;
        return Ok((vec![net], cfg));
    }
    let mut nets = Vec::with_capacity(cfg.ensemble.len());
    for i in 0..cfg.ensemble.len() {
        let prefix = member_prefix(i);
        let names: Vec<String> = tensors
            .keys()
            .filter(|k| k.starts_with(&prefix))
            .cloned()
            .collect();
        let mine = names
            .into_iter()
            .filter_map(|k| {
                let t = tensors.remove(&k)?;
                Some((k[prefix.len()..].to_string(), t))
            })
            .collect();
        nets.push(build(Some(i), mine)?);
    }
    if let Some(extra) = tensors.keys().next() {
        return Err(weights(WeightsError::UnexpectedTensor {
            name: extra.clone(),
            members: cfg.ensemble.len(),
        }));
    }
    Ok((nets, cfg))
}

/// Why models cannot form an ensemble: the first field in which `other` differs from
/// `first`, or `None` when they agree on architecture, normalisation and data.
fn ensemble_mismatch(first: &ModelConfig, other: &ModelConfig) -> Option<&'static str> {
    if first.architecture != other.architecture {
        Some("architecture")
    } else if first.input_norm != other.input_norm
        || first.target_norm != other.target_norm
        || first.target != other.target
        || first.freq_input != other.freq_input
    {
        Some("input or target normalisation")
    } else if first.dataset.fingerprint != other.dataset.fingerprint {
        Some("training data (dataset fingerprint)")
    } else {
        None
    }
}

/// Writes into `dir` the ensemble of the single-network models in `members` (at least
/// two, trained on the same data with the same architecture): their weights side by
/// side and the first one's configuration with the members listed. Returns that
/// configuration.
pub fn save_ensemble(dir: &Path, members: &[PathBuf]) -> Result<ModelConfig, ModelError> {
    if members.len() < 2 {
        return Err(ModelError::Config {
            path: dir.to_path_buf(),
            source: ModelConfigError::TooFewMembers {
                given: members.len(),
            },
        });
    }
    let mut tensors = std::collections::HashMap::new();
    let mut config: Option<ModelConfig> = None;
    let mut listed = Vec::with_capacity(members.len());
    for (i, m) in members.iter().enumerate() {
        let (net, cfg) = load(m)?;
        if let Some(first) = &config {
            if let Some(field) = ensemble_mismatch(first, &cfg) {
                return Err(ModelError::Config {
                    path: m.join(CONFIG_FILE),
                    source: ModelConfigError::MemberMismatch {
                        field,
                        first: members[0].clone(),
                    },
                });
            }
        }
        listed.push(EnsembleMember {
            model: m.display().to_string(),
            epochs: cfg.training.epochs,
            final_train_loss: cfg.training.final_train_loss,
            final_val_loss: cfg.training.final_val_loss,
        });
        for (name, t) in net.tensors() {
            tensors.insert(format!("{}{name}", member_prefix(i)), t);
        }
        config.get_or_insert(cfg);
    }
    let mut config = config.expect("at least two members");
    config.software_version = env!("CARGO_PKG_VERSION").to_string();
    config.ensemble = listed;
    std::fs::create_dir_all(dir).map_err(|source| ModelError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    config.weights_sha256 = Some(write_weights(&dir.join(WEIGHTS_FILE), &tensors)?);
    write_config(dir, &config)?;
    Ok(config)
}

/// The learned policy: a [`CnnLstm`] (or an ensemble of them, whose predictions it
/// averages) with its normalisation, stepped every 20 ms.
#[derive(Debug)]
pub struct CnnLstmPolicy {
    members: Vec<(CnnLstm, Stepper)>,
    config: ModelConfig,
}

impl CnnLstmPolicy {
    /// The policy of the model in `dir` (a single network or an ensemble).
    pub fn load(dir: &Path) -> Result<Self, ModelError> {
        let (nets, config) = load_members(dir)?;
        Self::from_members(nets, config).map_err(|e| ModelError::Weights {
            path: dir.join(WEIGHTS_FILE),
            source: Box::new(e),
        })
    }

    /// The policy of an in-memory network.
    pub fn new(net: CnnLstm, config: ModelConfig) -> Result<Self, WeightsError> {
        Self::from_members(vec![net], config)
    }

    /// The policy that averages the predictions of `nets` (at least one), which share
    /// `config`'s normalisation.
    pub fn from_members(nets: Vec<CnnLstm>, config: ModelConfig) -> Result<Self, WeightsError> {
        if nets.is_empty() {
            return Err(WeightsError::NoNetworks);
        }
        let members = nets
            .into_iter()
            .map(|net| {
                let state = net.stepper().map_err(WeightsError::Stepper)?;
                Ok((net, state))
            })
            .collect::<Result<Vec<_>, WeightsError>>()?;
        Ok(Self { members, config })
    }

    /// The model's configuration.
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// Networks whose predictions are averaged (1 for a single network).
    pub fn members(&self) -> usize {
        self.members.len()
    }
}

impl Policy for CnnLstmPolicy {
    fn step(&mut self, obs: &Observation) -> Result<JointState, PolicyError> {
        let s = &obs.slave;
        let mut x = [0.0f32; INPUTS];
        for j in 0..3 {
            x[j] = s.theta_rad[j] as f32;
            x[3 + j] = s.omega_rad_s[j] as f32;
            x[6 + j] = s.torque_nm[j] as f32;
        }
        x[INPUTS - 1] = self.config.freq_input.encode(obs.freq_cmd_hz);
        let x_raw = x;
        let x = self.config.input_norm.normalize(&x);
        // the mean of the normalised predictions: denormalising is affine, so this is
        // the mean prediction in physical units
        let mut mean = [0.0f32; TARGETS];
        let n = self.members.len() as f32;
        for (net, state) in &mut self.members {
            let y = net.step(state, &x)?;
            for (m, v) in mean.iter_mut().zip(y) {
                *m += v / n;
            }
        }
        let y = self
            .config
            .target
            .decode(&x_raw, &self.config.target_norm.denormalize(&mean));
        Ok(JointState {
            theta_rad: std::array::from_fn(|j| y[j] as f64),
            omega_rad_s: std::array::from_fn(|j| y[3 + j] as f64),
            torque_nm: std::array::from_fn(|j| y[6 + j] as f64),
        })
    }

    fn reset(&mut self) {
        for (_, state) in &mut self.members {
            state.reset();
        }
    }
}
