//! Benchmarks of the learned policy: one mini-batch of training (forward, backward,
//! Adam) with the fused LSTM and with Candle's stock LSTM, and one 20 ms inference step.
//! Synthetic inputs of the real shapes; the numbers do not depend on their values.

use std::time::Instant;

use candle_core::{Device, Tensor};
use rand::Rng;
use serde::Serialize;

use crate::cnn_lstm::{CnnLstm, CnnLstmConfig, LstmImpl};
use crate::train::Adam;
use crate::training_data::{rng, INPUTS, TARGETS};
use crate::{model, Observation, Policy, PolicyError};

/// Milliseconds per phase of one training mini-batch (medians over the repetitions).
#[derive(Debug, Clone, Serialize)]
pub struct BatchTiming {
    /// `fused` or `candle-nn`.
    pub lstm: &'static str,
    /// Windows per batch.
    pub batch: usize,
    /// Steps per window.
    pub window: usize,
    /// Timed repetitions (after one warm-up).
    pub reps: usize,
    /// Forward pass \[ms\].
    pub forward_ms: f64,
    /// Backward pass \[ms\].
    pub backward_ms: f64,
    /// Adam update \[ms\].
    pub update_ms: f64,
    /// Whole mini-batch \[ms\].
    pub total_ms: f64,
    /// Fastest whole mini-batch \[ms\]: on a shared machine the least disturbed figure,
    /// the one to compare builds by.
    pub best_ms: f64,
    /// Training samples (window steps) per second.
    pub samples_per_s: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn random(
    shape: (usize, usize, usize),
    r: &mut rand_chacha::ChaCha8Rng,
) -> candle_core::Result<Tensor> {
    let n = shape.0 * shape.1 * shape.2;
    let v: Vec<f32> = (0..n).map(|_| r.gen_range(0.0..1.0)).collect();
    Tensor::from_vec(v, shape, &Device::Cpu)
}

/// Times `reps` training mini-batches of `batch` × `window` steps.
pub fn training_batch(
    cfg: CnnLstmConfig,
    lstm: LstmImpl,
    batch: usize,
    window: usize,
    reps: usize,
) -> candle_core::Result<BatchTiming> {
    let mut r = rng(1);
    let net = CnnLstm::init(cfg, &mut r)?;
    let mut adam = Adam::new(net.trainable(), 1e-3)?;
    let x = random((batch, window, INPUTS), &mut r)?;
    let y = random((batch, window, TARGETS), &mut r)?;
    let (mut f, mut b, mut u, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for rep in 0..=reps {
        let t0 = Instant::now();
        let loss = match lstm {
            LstmImpl::Fused => net.training_loss(&x, &y)?,
            LstmImpl::CandleNn => CnnLstm::mse(&net.forward_with(&x, true, lstm)?, &y)?,
        };
        let _ = loss.to_scalar::<f32>()?;
        let t1 = Instant::now();
        let grads = loss.backward()?;
        let t2 = Instant::now();
        adam.update(&grads)?;
        let t3 = Instant::now();
        if rep > 0 {
            f.push((t1 - t0).as_secs_f64() * 1e3);
            b.push((t2 - t1).as_secs_f64() * 1e3);
            u.push((t3 - t2).as_secs_f64() * 1e3);
            t.push((t3 - t0).as_secs_f64() * 1e3);
        }
    }
    let total_ms = median(&mut t);
    let best_ms = t.first().copied().unwrap_or(f64::NAN);
    Ok(BatchTiming {
        lstm: match lstm {
            LstmImpl::Fused => "fused",
            LstmImpl::CandleNn => "candle-nn",
        },
        batch,
        window,
        reps,
        forward_ms: median(&mut f),
        backward_ms: median(&mut b),
        update_ms: median(&mut u),
        total_ms,
        best_ms,
        samples_per_s: (batch * window) as f64 / (total_ms * 1e-3),
    })
}

/// Why an inference benchmark could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// The network could not be initialised.
    #[error(transparent)]
    Init(candle_core::Error),
    /// The network could not be made a policy.
    #[error(transparent)]
    Policy(#[from] model::WeightsError),
    /// Zero steps asked for.
    #[error("no steps to time")]
    NoSteps,
    /// A policy step failed.
    #[error(transparent)]
    Step(#[from] PolicyError),
}

/// Latency of one 20 ms policy step \[µs\].
#[derive(Debug, Clone, Serialize)]
pub struct StepTiming {
    /// Steps timed.
    pub steps: usize,
    /// Median \[µs\].
    pub p50_us: f64,
    /// 99th percentile \[µs\].
    pub p99_us: f64,
    /// Worst \[µs\].
    pub max_us: f64,
    /// `read` system calls the process made per timed step (Linux's `/proc/self/io`
    /// `syscr`, all threads); `None` where the kernel does not report it. A policy step
    /// has nothing to read, so anything above zero is overhead on the hot path.
    pub read_syscalls_per_step: Option<f64>,
}

/// The process's `read` system calls so far (`syscr` of `/proc/self/io`).
fn read_syscalls() -> Option<u64> {
    let io = std::fs::read_to_string("/proc/self/io").ok()?;
    io.lines()
        .find_map(|l| l.strip_prefix("syscr:"))
        .and_then(|v| v.trim().parse().ok())
}

/// Times `steps` policy steps of an initialised network (the shipped model's shape).
pub fn inference_step(cfg: CnnLstmConfig, steps: usize) -> Result<StepTiming, BenchError> {
    let mut r = rng(2);
    let net = CnnLstm::init(cfg, &mut r).map_err(BenchError::Init)?;
    let norm = crate::training_data::MinMax {
        min: vec![-1.0; INPUTS],
        max: vec![1.0; INPUTS],
    };
    let tnorm = crate::training_data::MinMax {
        min: vec![-1.0; TARGETS],
        max: vec![1.0; TARGETS],
    };
    let config = model::ModelConfig {
        format: model::MODEL_FORMAT.into(),
        format_version: model::MODEL_FORMAT_VERSION,
        software_version: env!("CARGO_PKG_VERSION").into(),
        architecture: cfg,
        input_norm: norm,
        target_norm: tnorm,
        target: crate::training_data::TargetForm::Master,
        freq_input: crate::training_data::FreqInput::Hz,
        dataset: model::DatasetInfo {
            path: String::new(),
            fingerprint: String::new(),
            episodes: 0,
            sequences: 0,
            scenario: None,
            demonstrated_freq_hz: None,
        },
        training: model::TrainingInfo {
            epochs: 0,
            batches_per_epoch: 0,
            batch: 0,
            window: 0,
            learning_rate: 0.0,
            seed: 0,
            val_fraction: 0.0,
            input_noise: 0.0,
            time_scale: None,
            final_train_loss: f64::NAN,
            final_val_loss: None,
            wall_s: 0.0,
        },
        ensemble: Vec::new(),
        weights_sha256: None,
    };
    let mut policy = model::CnnLstmPolicy::new(net, config)?;
    policy_step(&mut policy, steps)
}

/// Times `steps` 20 ms steps of `policy` (after 50 untimed ones), fed a made-up slave
/// response.
pub fn policy_step(policy: &mut dyn Policy, steps: usize) -> Result<StepTiming, BenchError> {
    if steps == 0 {
        return Err(BenchError::NoSteps);
    }
    let mut lat = Vec::with_capacity(steps);
    let mut obs = Observation {
        slave: control::JointState::default(),
        freq_cmd_hz: 1.2,
    };
    let mut reads_before = None;
    for k in 0..steps + 50 {
        if k == 50 {
            reads_before = read_syscalls();
        }
        obs.slave.theta_rad[0] = (k as f64 * 0.05).sin();
        let t0 = Instant::now();
        let y = policy.step(&obs)?;
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        std::hint::black_box(y);
        if k >= 50 {
            lat.push(dt);
        }
    }
    // the reading itself costs one `read` or two
    let read_syscalls_per_step = reads_before
        .zip(read_syscalls())
        .map(|(a, b)| b.saturating_sub(a).saturating_sub(2) as f64 / steps as f64);
    lat.sort_by(|a, b| a.total_cmp(b));
    let pick = |q: f64| lat[((lat.len() - 1) as f64 * q).round() as usize];
    Ok(StepTiming {
        steps,
        p50_us: pick(0.5),
        p99_us: pick(0.99),
        max_us: lat[lat.len() - 1],
        read_syscalls_per_step,
    })
}
