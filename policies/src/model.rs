//! A trained model on disk, and the policy that runs it.
//!
//! A model directory holds `model.safetensors` (every parameter and batch-norm buffer,
//! PyTorch names) and `config.json` ([`ModelConfig`]: architecture, the max–min
//! statistics of inputs and targets, the dataset's fingerprint and how it was trained).
//! Loading checks every field and every tensor's name, shape, dtype and finiteness, so a
//! corrupt, truncated or mismatched model is an error that says what is wrong.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use control::JointState;
use serde::{Deserialize, Serialize};

use crate::cnn_lstm::{CnnLstm, CnnLstmConfig, Stepper};
use crate::training_data::{MinMax, INPUTS, TARGETS};
use crate::{Observation, Policy, PolicyError};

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
    /// Training loss of the last epoch (normalised MSE).
    pub final_train_loss: f64,
    /// Validation loss at the end, if any was held out.
    pub final_val_loss: Option<f64>,
    /// Wall time of training [s] (all sessions, when resumed).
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
    /// Max–min statistics of the 9 targets (master θ, θ̇, τ).
    pub target_norm: MinMax,
    /// The training data.
    pub dataset: DatasetInfo,
    /// The training run.
    pub training: TrainingInfo,
}

impl ModelConfig {
    /// The range of frequency commands seen in training [Hz] (the demonstrations' labels).
    pub fn trained_freq_range_hz(&self) -> (f64, f64) {
        let i = INPUTS - 1;
        (self.input_norm.min[i] as f64, self.input_norm.max[i] as f64)
    }
}

/// Why a model could not be saved or loaded.
#[derive(Debug, thiserror::Error)]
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
    #[error("{path}: {msg}")]
    Config {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// The weights are unreadable or do not fit the architecture.
    #[error("{path}: {msg}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
}

fn check_norm(norm: &MinMax, n: usize, what: &str) -> Result<(), String> {
    if norm.min.len() != n || norm.max.len() != n {
        return Err(format!(
            "{what} has {}/{} min/max values, expected {n}",
            norm.min.len(),
            norm.max.len()
        ));
    }
    for i in 0..n {
        let (lo, hi) = (norm.min[i], norm.max[i]);
        if !lo.is_finite() || !hi.is_finite() || hi < lo {
            return Err(format!(
                "{what}[{i}] is [{lo}, {hi}]: expected finite bounds with min ≤ max"
            ));
        }
    }
    Ok(())
}

fn write_atomic(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<(), ModelError> {
    let partial = path.with_extension("partial");
    write(&partial).map_err(|msg| ModelError::Weights {
        path: partial.clone(),
        msg,
    })?;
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
    write_atomic(&dir.join(WEIGHTS_FILE), |p| {
        candle_core::safetensors::save(&tensors, p).map_err(|e| e.to_string())
    })?;
    let json = serde_json::to_string_pretty(config).map_err(|e| ModelError::Config {
        path: dir.join(CONFIG_FILE),
        msg: e.to_string(),
    })?;
    write_atomic(&dir.join(CONFIG_FILE), |p| {
        std::fs::write(p, json + "\n").map_err(|e| e.to_string())
    })
}

/// Reads and validates `config.json` of the model in `dir`.
pub fn load_config(dir: &Path) -> Result<ModelConfig, ModelError> {
    let path = dir.join(CONFIG_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| ModelError::Io {
        path: path.clone(),
        source,
    })?;
    let bad = |msg: String| ModelError::Config {
        path: path.clone(),
        msg,
    };
    let cfg: ModelConfig = serde_json::from_str(&text)
        .map_err(|e| bad(format!("{e} (expected a simbench model config.json)")))?;
    if cfg.format != MODEL_FORMAT {
        return Err(bad(format!(
            "format is `{}`, expected `{MODEL_FORMAT}`",
            cfg.format
        )));
    }
    if cfg.format_version != MODEL_FORMAT_VERSION {
        return Err(bad(format!(
            "format version {}, this simbench reads version {MODEL_FORMAT_VERSION}",
            cfg.format_version
        )));
    }
    cfg.architecture
        .validate()
        .map_err(|e| bad(format!("architecture: {e}")))?;
    check_norm(&cfg.input_norm, INPUTS, "input_norm").map_err(&bad)?;
    check_norm(&cfg.target_norm, TARGETS, "target_norm").map_err(&bad)?;
    Ok(cfg)
}

/// Loads the model in `dir`: its configuration and its network.
pub fn load(dir: &Path) -> Result<(CnnLstm, ModelConfig), ModelError> {
    let cfg = load_config(dir)?;
    let path = dir.join(WEIGHTS_FILE);
    if !path.is_file() {
        return Err(ModelError::Io {
            path,
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no weights file"),
        });
    }
    let weights = |msg: String| ModelError::Weights {
        path: path.clone(),
        msg,
    };
    let tensors = candle_core::safetensors::load(&path, &Device::Cpu)
        .map_err(|e| weights(format!("not a readable safetensors file ({e})")))?;
    let tensors: BTreeMap<String, Tensor> = tensors.into_iter().collect();
    let net = CnnLstm::from_tensors(cfg.architecture, tensors)
        .map_err(|e| weights(format!("{e} (architecture {:?})", cfg.architecture)))?;
    Ok((net, cfg))
}

/// The learned policy: a [`CnnLstm`] with its normalisation, stepped every 20 ms.
#[derive(Debug)]
pub struct CnnLstmPolicy {
    net: CnnLstm,
    config: ModelConfig,
    state: Stepper,
}

impl CnnLstmPolicy {
    /// The policy of the model in `dir`.
    pub fn load(dir: &Path) -> Result<Self, ModelError> {
        let (net, config) = load(dir)?;
        Self::new(net, config).map_err(|msg| ModelError::Weights {
            path: dir.join(WEIGHTS_FILE),
            msg,
        })
    }

    /// The policy of an in-memory network.
    pub fn new(net: CnnLstm, config: ModelConfig) -> Result<Self, String> {
        let state = net.stepper().map_err(|e| e.to_string())?;
        Ok(Self { net, config, state })
    }

    /// The model's configuration.
    pub fn config(&self) -> &ModelConfig {
        &self.config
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
        x[INPUTS - 1] = obs.freq_cmd_hz as f32;
        let y = self
            .net
            .step(&mut self.state, &self.config.input_norm.normalize(&x))
            .map_err(|e| PolicyError(e.to_string()))?;
        let y = self.config.target_norm.denormalize(&y);
        Ok(JointState {
            theta_rad: std::array::from_fn(|j| y[j] as f64),
            omega_rad_s: std::array::from_fn(|j| y[3 + j] as f64),
            torque_nm: std::array::from_fn(|j| y[6 + j] as f64),
        })
    }

    fn reset(&mut self) {
        self.state.reset();
    }
}
