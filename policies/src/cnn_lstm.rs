//! The CNN-LSTM of the paper (Fig. 6) on Candle.
//!
//! Per 20 ms step the slave's response is reshaped to 3 unit channels (θ, θ̇, τ) × 3
//! joints, as the paper reshapes it so that batch normalisation acts per physical unit.
//! A 1-D convolution across the joints ([`CnnLstmConfig::conv_channels`] filters of
//! [`CnnLstmConfig::kernel`] joints) with batch normalisation and ReLU extracts
//! time-independent features (the paper expected Jacobian-like maps); the normalised
//! frequency command is appended; [`CnnLstmConfig::layers`] LSTM layers carry time; a
//! linear head gives the 9 normalised master values 20 ms ahead.
//!
//! The paper does not give kernel, hidden size or depth: the defaults (kernel 3 — every
//! filter sees all three joints —, 50 hidden units, one layer) are the smallest network
//! that fits the demonstrations here, and every one is configurable.
//!
//! Parameters follow PyTorch's names and layouts (`lstm.0.weight_ih` is `[4H, in]`, gate
//! order i, f, g, o), so a model can be checked against, or ported from, PyTorch.

use std::collections::BTreeMap;

use candle_core::{DType, Device, Tensor, Var};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::features::{FusedFeatures, FusedHeadMse};
use crate::gemv::Gemv;
use crate::lstm::{lstm_layer, LstmState};
use crate::training_data::{INPUTS, TARGETS};

/// Slave values per step (θ, θ̇, τ of three joints).
pub const SLAVE_VALUES: usize = 9;
/// Unit channels of the reshaped slave response.
pub const UNITS: usize = 3;
/// Joints (the convolution's spatial axis).
pub const JOINTS: usize = 3;
/// Batch-norm ε.
const BN_EPS: f64 = 1e-5;
/// Running-statistics momentum of batch norm (PyTorch's default).
const BN_MOMENTUM: f64 = 0.1;

/// Shape of the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CnnLstmConfig {
    /// Convolution filters (the paper compared 9 and 16 and chose 16).
    pub conv_channels: usize,
    /// Convolution width across the joints, 1–3.
    pub kernel: usize,
    /// LSTM hidden units per layer.
    pub hidden: usize,
    /// Stacked LSTM layers.
    pub layers: usize,
}

impl Default for CnnLstmConfig {
    fn default() -> Self {
        Self {
            conv_channels: 16,
            kernel: 3,
            hidden: 50,
            layers: 1,
        }
    }
}

impl CnnLstmConfig {
    /// Checks every field; the message names the field, its value and the range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let check = |name: &'static str, value: usize, min: usize, max: usize| {
            if (min..=max).contains(&value) {
                Ok(())
            } else {
                Err(ConfigError::Architecture {
                    name,
                    value,
                    min,
                    max,
                })
            }
        };
        check("conv_channels", self.conv_channels, 1, 256)?;
        check("kernel", self.kernel, 1, JOINTS)?;
        check("hidden", self.hidden, 1, 1024)?;
        check("layers", self.layers, 1, 4)
    }

    /// Positions of the convolution output along the joints.
    pub fn conv_len(&self) -> usize {
        JOINTS + 1 - self.kernel
    }

    /// Inputs of the first LSTM layer: the flattened features and the frequency.
    pub fn lstm_inputs(&self) -> usize {
        self.conv_channels * self.conv_len() + (INPUTS - SLAVE_VALUES)
    }

    /// Every parameter and buffer: name, shape, whether training updates it by gradient.
    pub fn tensor_specs(&self) -> Vec<(String, Vec<usize>, bool)> {
        let (c, k, h) = (self.conv_channels, self.kernel, self.hidden);
        let mut v = vec![
            ("conv.weight".into(), vec![c, UNITS, k], true),
            ("conv.bias".into(), vec![c], true),
            ("bn.weight".into(), vec![c], true),
            ("bn.bias".into(), vec![c], true),
            ("bn.running_mean".into(), vec![c], false),
            ("bn.running_var".into(), vec![c], false),
        ];
        for l in 0..self.layers {
            let input = if l == 0 { self.lstm_inputs() } else { h };
            v.push((format!("lstm.{l}.weight_ih"), vec![4 * h, input], true));
            v.push((format!("lstm.{l}.weight_hh"), vec![4 * h, h], true));
            v.push((format!("lstm.{l}.bias_ih"), vec![4 * h], true));
            v.push((format!("lstm.{l}.bias_hh"), vec![4 * h], true));
        }
        v.push(("head.weight".into(), vec![TARGETS, h], true));
        v.push(("head.bias".into(), vec![TARGETS], true));
        v
    }
}

/// The network: configuration and named parameters.
#[derive(Debug)]
pub struct CnnLstm {
    cfg: CnnLstmConfig,
    vars: BTreeMap<String, Var>,
}

impl CnnLstm {
    /// A freshly initialised network, from our seeded generator (candle's CPU RNG cannot
    /// be seeded). PyTorch's default initialisation: weights and biases uniform in
    /// ±1/√fan_in; batch norm at identity.
    pub fn init(cfg: CnnLstmConfig, rng: &mut ChaCha8Rng) -> candle_core::Result<Self> {
        if let Err(e) = cfg.validate() {
            candle_core::bail!("network configuration: {e}");
        }
        let mut tensors = BTreeMap::new();
        for (name, shape, _) in cfg.tensor_specs() {
            let n: usize = shape.iter().product();
            let data: Vec<f32> = match name.as_str() {
                "bn.weight" | "bn.running_var" => vec![1.0; n],
                "bn.bias" | "bn.running_mean" => vec![0.0; n],
                _ => {
                    let fan_in = if name.starts_with("conv.") {
                        (UNITS * cfg.kernel) as f32
                    } else {
                        cfg.hidden as f32
                    };
                    let bound = 1.0 / fan_in.sqrt();
                    (0..n).map(|_| rng.gen_range(-bound..bound)).collect()
                }
            };
            tensors.insert(name, Tensor::from_vec(data, shape, &Device::Cpu)?);
        }
        Self::from_tensors(cfg, tensors)
    }

    /// A network from named tensors, which must match [`CnnLstmConfig::tensor_specs`]
    /// exactly (names, shapes, f32).
    pub fn from_tensors(
        cfg: CnnLstmConfig,
        mut tensors: BTreeMap<String, Tensor>,
    ) -> candle_core::Result<Self> {
        let mut vars = BTreeMap::new();
        for (name, shape, _) in cfg.tensor_specs() {
            let Some(t) = tensors.remove(&name) else {
                candle_core::bail!("missing tensor `{name}` (expected shape {shape:?})");
            };
            if t.dims() != shape.as_slice() {
                candle_core::bail!(
                    "tensor `{name}` has shape {:?}, expected {shape:?}",
                    t.dims()
                );
            }
            if t.dtype() != DType::F32 {
                candle_core::bail!("tensor `{name}` is {:?}, expected f32", t.dtype());
            }
            let finite = t
                .flatten_all()?
                .to_vec1::<f32>()?
                .iter()
                .all(|x| x.is_finite());
            if !finite {
                candle_core::bail!("tensor `{name}` holds NaN or infinite values");
            }
            vars.insert(name, Var::from_tensor(&t)?);
        }
        if let Some(extra) = tensors.keys().next() {
            candle_core::bail!("unexpected tensor `{extra}` for this architecture");
        }
        Ok(Self { cfg, vars })
    }

    /// The configuration.
    pub fn config(&self) -> &CnnLstmConfig {
        &self.cfg
    }

    /// Every tensor by name (parameters and batch-norm buffers).
    pub fn tensors(&self) -> BTreeMap<String, Tensor> {
        self.vars
            .iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
            .collect()
    }

    /// The parameters that gradients update, in name order.
    pub fn trainable(&self) -> Vec<(String, Var)> {
        let train: Vec<String> = self
            .cfg
            .tensor_specs()
            .into_iter()
            .filter(|s| s.2)
            .map(|s| s.0)
            .collect();
        self.vars
            .iter()
            .filter(|(k, _)| train.contains(k))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    }

    fn p(&self, name: &str) -> candle_core::Result<&Tensor> {
        match self.vars.get(name) {
            Some(v) => Ok(v.as_tensor()),
            None => candle_core::bail!("no parameter `{name}`"),
        }
    }

    /// Convolution, batch norm, ReLU and the frequency: `[N, 10] → [N, lstm_inputs]`.
    /// In training mode batch norm uses the batch's statistics and updates its running
    /// ones; otherwise it uses the running ones.
    /// Training-mode features of `x` `[…, 10]` as one fused op ([`crate::features`]),
    /// `[…, lstm_inputs]`, updating the running statistics from the batch's.
    fn features_fused(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let (c, k) = (self.cfg.conv_channels, self.cfg.kernel);
        let w_aug = Tensor::cat(
            &[
                &self.p("conv.weight")?.reshape((c, UNITS * k))?,
                &self.p("conv.bias")?.unsqueeze(1)?,
            ],
            1,
        )?;
        let bn = Tensor::stack(&[self.p("bn.weight")?, self.p("bn.bias")?], 1)?;
        let op = FusedFeatures {
            eps: BN_EPS,
            stats: Default::default(),
        };
        let stats = op.stats.clone();
        let out = x
            .contiguous()?
            .apply_op3(&w_aug.contiguous()?, &bn.contiguous()?, op)?;
        let s = match stats.lock() {
            Ok(s) => s.clone(),
            Err(_) => candle_core::bail!("fused features: statistics lost"),
        };
        let count = s.count as f64;
        let unbiased: Vec<f64> = s
            .var
            .iter()
            .map(|v| v * count / (count - 1.0).max(1.0))
            .collect();
        for (name, stat) in [("bn.running_mean", &s.mean), ("bn.running_var", &unbiased)] {
            let run = &self.vars[name];
            let old = run.as_tensor().to_vec1::<f32>()?;
            let next: Vec<f32> = old
                .iter()
                .zip(stat)
                .map(|(&o, &v)| ((1.0 - BN_MOMENTUM) * o as f64 + BN_MOMENTUM * v) as f32)
                .collect();
            run.set(&Tensor::from_vec(next, c, &Device::Cpu)?)?;
        }
        Ok(out)
    }

    /// The feature block as plain Candle ops (inference, and the reference the fused
    /// op is tested against).
    fn features_ops(&self, x: &Tensor, train: bool) -> candle_core::Result<Tensor> {
        let n = x.dim(0)?;
        let (c, k) = (self.cfg.conv_channels, self.cfg.kernel);
        let slave = x.narrow(1, 0, SLAVE_VALUES)?.reshape((n, UNITS, JOINTS))?;
        let freq = x.narrow(1, SLAVE_VALUES, INPUTS - SLAVE_VALUES)?;
        let w = self.p("conv.weight")?.reshape((c, UNITS * k))?;
        let bias = self.p("conv.bias")?;
        let mut cols = Vec::with_capacity(self.cfg.conv_len());
        for p in 0..self.cfg.conv_len() {
            let patch = slave.narrow(2, p, k)?.reshape((n, UNITS * k))?;
            cols.push(patch.matmul(&w.t()?)?.broadcast_add(bias)?);
        }
        let y = Tensor::stack(&cols, 2)?; // [N, C, L]
        let (mean, var) = if train {
            let mean = y.mean_keepdim(2)?.mean_keepdim(0)?; // [1, C, 1]
            let centred = y.broadcast_sub(&mean)?;
            let var = centred.sqr()?.mean_keepdim(2)?.mean_keepdim(0)?;
            let count = (n * self.cfg.conv_len()) as f64;
            let unbiased = (var.detach() * (count / (count - 1.0).max(1.0)))?;
            for (name, stat) in [
                ("bn.running_mean", mean.detach()),
                ("bn.running_var", unbiased),
            ] {
                let run = &self.vars[name];
                let next = ((run.as_tensor() * (1.0 - BN_MOMENTUM))?
                    + (stat.flatten_all()? * BN_MOMENTUM)?)?;
                run.set(&next)?;
            }
            (mean, var)
        } else {
            (
                self.p("bn.running_mean")?.reshape((1, c, 1))?,
                self.p("bn.running_var")?.reshape((1, c, 1))?,
            )
        };
        let y = y
            .broadcast_sub(&mean)?
            .broadcast_div(&(var + BN_EPS)?.sqrt()?)?
            .broadcast_mul(&self.p("bn.weight")?.reshape((1, c, 1))?)?
            .broadcast_add(&self.p("bn.bias")?.reshape((1, c, 1))?)?
            .relu()?
            .reshape((n, c * self.cfg.conv_len()))?;
        Tensor::cat(&[&y, &freq], 1)
    }

    fn input_projection(&self, l: usize, x: &Tensor) -> candle_core::Result<Tensor> {
        let bias =
            (self.p(&format!("lstm.{l}.bias_ih"))? + self.p(&format!("lstm.{l}.bias_hh"))?)?;
        x.matmul(&self.p(&format!("lstm.{l}.weight_ih"))?.t()?)?
            .broadcast_add(&bias)
    }

    fn head(&self, h: &Tensor) -> candle_core::Result<Tensor> {
        h.matmul(&self.p("head.weight")?.t()?)?
            .broadcast_add(self.p("head.bias")?)
    }

    /// Normalised predictions `[B, T, 9]` for normalised inputs `[B, T, 10]`, every
    /// sequence starting from the zero state.
    pub fn forward(&self, x: &Tensor, train: bool) -> candle_core::Result<Tensor> {
        self.forward_with(x, train, LstmImpl::Fused)
    }

    /// [`CnnLstm::forward`] with a choice of LSTM implementation (for benchmarks and
    /// cross-checks; both compute the same function).
    pub fn forward_with(
        &self,
        x: &Tensor,
        train: bool,
        lstm: LstmImpl,
    ) -> candle_core::Result<Tensor> {
        let (b, t, d) = x.dims3()?;
        if d != INPUTS {
            candle_core::bail!("network input has {d} values per step, expected {INPUTS}");
        }
        let h = self.lstm_stack(x, (b, t), train, lstm)?;
        self.head(&h.reshape((b * t, self.cfg.hidden))?)?
            .reshape((b, t, TARGETS))
    }

    /// The training loss of one mini-batch, `mse(forward(x, true), y)`, with the head
    /// and the loss fused into one op (`features::FusedHeadMse`).
    pub fn training_loss(&self, x: &Tensor, y: &Tensor) -> candle_core::Result<Tensor> {
        let (b, t, d) = x.dims3()?;
        if d != INPUTS || y.dims() != [b, t, TARGETS] {
            candle_core::bail!(
                "training batch: inputs {:?} and targets {:?}, expected [B, T, {INPUTS}] and [B, T, {TARGETS}]",
                x.dims(),
                y.dims()
            );
        }
        let h = self.lstm_stack(x, (b, t), true, LstmImpl::Fused)?;
        let w_aug = Tensor::cat(
            &[self.p("head.weight")?, &self.p("head.bias")?.unsqueeze(1)?],
            1,
        )?;
        h.contiguous()?.apply_op3(
            &w_aug.contiguous()?,
            &y.contiguous()?,
            FusedHeadMse::default(),
        )
    }

    /// Features and LSTM layers: `[B·T, 10] → [B·T, H]`.
    fn lstm_stack(
        &self,
        x: &Tensor,
        (b, t): (usize, usize),
        train: bool,
        lstm: LstmImpl,
    ) -> candle_core::Result<Tensor> {
        // The fused training path keeps `[B, T, ·]` shapes end to end: a reshape is a
        // node whose gradient Candle allocates and adds, a pass over the whole batch.
        // The stock path is stock throughout: Candle ops for the features too.
        let mut h = match (lstm, train) {
            (LstmImpl::Fused, true) => self.features_fused(x)?,
            _ => self
                .features_ops(&x.reshape((b * t, INPUTS))?, train)?
                .reshape((b, t, ()))?,
        };
        for l in 0..self.cfg.layers {
            h = match lstm {
                LstmImpl::Fused => {
                    let p = |n: &str| self.p(&format!("lstm.{l}.{n}"));
                    lstm_layer(
                        &h,
                        p("weight_ih")?,
                        p("weight_hh")?,
                        p("bias_ih")?,
                        p("bias_hh")?,
                    )?
                }
                LstmImpl::CandleNn => self.candle_nn_layer(l, &h)?,
            };
        }
        Ok(h)
    }

    /// Layer `l` as `candle_nn::lstm` + `RNN::seq` over the same parameters.
    fn candle_nn_layer(&self, l: usize, x: &Tensor) -> candle_core::Result<Tensor> {
        use candle_nn::RNN;
        let vm = candle_nn::VarMap::new();
        if let Ok(mut data) = vm.data().lock() {
            for p in ["weight_ih", "weight_hh", "bias_ih", "bias_hh"] {
                data.insert(
                    format!("{p}_l{l}"),
                    self.vars[&format!("lstm.{l}.{p}")].clone(),
                );
            }
        }
        let vb = candle_nn::VarBuilder::from_varmap(&vm, DType::F32, &Device::Cpu);
        let input = x.dim(2)?;
        let cfg = candle_nn::LSTMConfig {
            layer_idx: l,
            ..Default::default()
        };
        let lstm = candle_nn::lstm(input, self.cfg.hidden, cfg, vb)?;
        let states = lstm.seq(x)?;
        lstm.states_to_tensor(&states)
    }

    /// The recurrent state for step-by-step inference, with the network's weights
    /// copied out once into plain arrays ([`Stepper`]).
    pub fn stepper(&self) -> candle_core::Result<Stepper> {
        let vec = |name: &str| -> candle_core::Result<Vec<f32>> {
            self.p(name)?.flatten_all()?.to_vec1::<f32>()
        };
        let hd = self.cfg.hidden;
        let c = self.cfg.conv_channels;
        let features = c * self.cfg.conv_len() + INPUTS - SLAVE_VALUES;
        let mut layers = Vec::new();
        for l in 0..self.cfg.layers {
            let b_ih = vec(&format!("lstm.{l}.bias_ih"))?;
            let b_hh = vec(&format!("lstm.{l}.bias_hh"))?;
            let n_in = if l == 0 { self.cfg.lstm_inputs() } else { hd };
            layers.push(StepLayer {
                w_ih: Gemv::new(&vec(&format!("lstm.{l}.weight_ih"))?, 4 * hd, n_in),
                bias: b_ih.iter().zip(&b_hh).map(|(a, b)| a + b).collect(),
                w_hh: Gemv::new(&vec(&format!("lstm.{l}.weight_hh"))?, 4 * hd, hd),
                state: LstmState::new(hd),
            });
        }
        Ok(Stepper {
            cfg: self.cfg,
            conv_w: vec("conv.weight")?,
            conv_b: vec("conv.bias")?,
            bn_mean: vec("bn.running_mean")?,
            bn_var: vec("bn.running_var")?,
            bn_weight: vec("bn.weight")?,
            bn_bias: vec("bn.bias")?,
            layers,
            head_w: Gemv::new(&vec("head.weight")?, TARGETS, hd),
            head_b: vec("head.bias")?,
            features: vec![0.0; features],
            xproj: vec![0.0; 4 * self.cfg.hidden],
        })
    }

    /// One step: normalised input (10) → normalised prediction (9), advancing `state`.
    /// Batch norm uses its running statistics. Plain loops over the weights the
    /// [`Stepper`] holds: no tensor is built, nothing is allocated.
    pub fn step(
        &self,
        state: &mut Stepper,
        x: &[f32; INPUTS],
    ) -> candle_core::Result<[f32; TARGETS]> {
        Ok(state.step(x))
    }

    /// [`CnnLstm::step`] through Candle's ops, as the training graph computes it (the
    /// reference the plain step is tested against; it advances `state` the same way).
    pub fn step_with_candle(
        &self,
        state: &mut Stepper,
        x: &[f32; INPUTS],
    ) -> candle_core::Result<[f32; TARGETS]> {
        let xt = Tensor::from_slice(x, (1, INPUTS), &Device::Cpu)?;
        let mut h = self.features_ops(&xt, false)?;
        for (l, layer) in state.layers.iter_mut().enumerate() {
            let xproj = self
                .input_projection(l, &h)?
                .flatten_all()?
                .to_vec1::<f32>()?;
            let hl = layer.state.step_gemv(&xproj, &mut layer.w_hh);
            h = Tensor::from_slice(hl, (1, self.cfg.hidden), &Device::Cpu)?;
        }
        let y = self.head(&h)?.flatten_all()?.to_vec1::<f32>()?;
        let mut out = [0.0f32; TARGETS];
        out.copy_from_slice(&y);
        Ok(out)
    }

    /// Mean squared error between predictions and targets (both normalised).
    pub fn mse(pred: &Tensor, target: &Tensor) -> candle_core::Result<Tensor> {
        if pred.dims() != target.dims() {
            candle_core::bail!(
                "prediction {:?} and target {:?} differ in shape",
                pred.dims(),
                target.dims()
            );
        }
        (pred - target)?.sqr()?.mean_all()
    }
}

/// Which LSTM implementation a forward pass uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LstmImpl {
    /// The fused sequence op of [`crate::lstm`] (the default), and the fused feature
    /// block in training.
    Fused,
    /// Candle's stock `candle_nn::lstm` unrolled by `RNN::seq`, and the feature block as
    /// plain Candle ops (the reference).
    CandleNn,
}

/// One LSTM layer of a [`Stepper`]: its weights and its recurrent state.
#[derive(Debug, Clone)]
struct StepLayer {
    /// `W_ih`, `[4H, in]`.
    w_ih: Gemv,
    /// `b_ih + b_hh`.
    bias: Vec<f32>,
    /// `W_hh`, `[4H, H]`.
    w_hh: Gemv,
    state: LstmState,
}

/// The recurrent state of a [`CnnLstm`] between 20 ms steps, with the network's
/// weights copied out of their tensors once, so a step is plain arithmetic on
/// slices: the convolution over the joints, batch norm with its running statistics,
/// ReLU, the LSTM layers (the fused op's own kernels) and the head, in the order and
/// precision (`f32`) of the Candle graph. Differences from [`CnnLstm::step_with_candle`]
/// are those of summation order, within 10⁻⁵ of the normalised outputs (tested).
#[derive(Debug, Clone)]
pub struct Stepper {
    cfg: CnnLstmConfig,
    conv_w: Vec<f32>,
    conv_b: Vec<f32>,
    bn_mean: Vec<f32>,
    bn_var: Vec<f32>,
    bn_weight: Vec<f32>,
    bn_bias: Vec<f32>,
    layers: Vec<StepLayer>,
    head_w: Gemv,
    head_b: Vec<f32>,
    /// Scratch: the feature block's output and the frequency command.
    features: Vec<f32>,
    /// Scratch: a layer's input projection.
    xproj: Vec<f32>,
}

impl Stepper {
    /// Back to the zero state (a new trial).
    pub fn reset(&mut self) {
        for l in &mut self.layers {
            l.state.reset();
        }
    }

    fn step(&mut self, x: &[f32; INPUTS]) -> [f32; TARGETS] {
        let (c, k, len) = (self.cfg.conv_channels, self.cfg.kernel, self.cfg.conv_len());
        let eps = BN_EPS as f32;
        // the slave's values as [UNITS, JOINTS]; each output position p sees joints
        // p..p+k of every unit
        for ch in 0..c {
            let w = &self.conv_w[ch * UNITS * k..(ch + 1) * UNITS * k];
            let scale = (self.bn_var[ch] + eps).sqrt();
            for p in 0..len {
                let mut acc = 0.0f32;
                for u in 0..UNITS {
                    for j in 0..k {
                        acc += x[u * JOINTS + p + j] * w[u * k + j];
                    }
                }
                let y = ((acc + self.conv_b[ch] - self.bn_mean[ch]) / scale) * self.bn_weight[ch]
                    + self.bn_bias[ch];
                self.features[ch * len + p] = y.max(0.0);
            }
        }
        let nf = c * len;
        self.features[nf..].copy_from_slice(&x[SLAVE_VALUES..]);
        let mut input: &[f32] = &self.features;
        for layer in &mut self.layers {
            self.xproj.copy_from_slice(&layer.bias);
            layer.w_ih.acc(input, &mut self.xproj);
            input = layer.state.step_gemv(&self.xproj, &mut layer.w_hh);
        }
        let mut out = [0.0f32; TARGETS];
        out.copy_from_slice(&self.head_b);
        self.head_w.acc(input, &mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    const TINY: CnnLstmConfig = CnnLstmConfig {
        conv_channels: 2,
        kernel: 2,
        hidden: 3,
        layers: 1,
    };

    /// Parameters by formula, so an independent implementation can rebuild them.
    fn tiny() -> CnnLstm {
        let mut tensors = BTreeMap::new();
        for (off, (name, shape, _)) in TINY.tensor_specs().into_iter().enumerate() {
            let n: usize = shape.iter().product();
            let v: Vec<f32> = (0..n)
                .map(|i| {
                    let i = i as f64;
                    (match name.as_str() {
                        "bn.running_var" => 0.8 + 0.1 * i,
                        "bn.running_mean" => 0.05 * i - 0.02,
                        "bn.weight" => 1.0 + 0.1 * i,
                        "bn.bias" => 0.03 * i,
                        _ => 0.5 * (0.37 * (i + 1.0) + off as f64).sin(),
                    }) as f32
                })
                .collect();
            tensors.insert(
                name,
                Tensor::from_vec(v, shape, &Device::Cpu).expect("tensor"),
            );
        }
        CnnLstm::from_tensors(TINY, tensors).expect("tiny network")
    }

    fn tiny_input(t_len: usize) -> Vec<[f32; INPUTS]> {
        (0..t_len)
            .map(|t| {
                std::array::from_fn(|d| {
                    (0.5 + 0.4 * (0.9 * t as f64 + 0.31 * d as f64).sin()) as f32
                })
            })
            .collect()
    }

    /// Computed with NumPy in float64 from the paper's equations and PyTorch's LSTM
    /// definition (conv over joints → eval-mode batch norm → ReLU → [features, freq] →
    /// LSTM → linear), independently of Candle and of this crate.
    const NUMPY_REFERENCE: [[f64; 9]; 4] = [
        [
            -0.636848948,
            -0.469844000,
            -0.139661208,
            0.130729119,
            0.213853977,
            0.195925461,
            0.256922843,
            0.449029486,
            0.622441791,
        ],
        [
            -0.687391095,
            -0.501361768,
            -0.117148539,
            0.182267923,
            0.237175953,
            0.165127428,
            0.206211466,
            0.434728725,
            0.660435171,
        ],
        [
            -0.709286175,
            -0.519006555,
            -0.110945374,
            0.205429327,
            0.251570758,
            0.154767656,
            0.182603477,
            0.424093368,
            0.674584892,
        ],
        [
            -0.692737706,
            -0.512264519,
            -0.121497995,
            0.189302602,
            0.247781511,
            0.167524516,
            0.197737694,
            0.424795715,
            0.660075289,
        ],
    ];

    #[test]
    fn a_tiny_network_matches_an_independent_numpy_forward_pass() {
        let net = tiny();
        let x: Vec<f32> = tiny_input(4).concat();
        let y = net
            .forward(
                &Tensor::from_vec(x, (1, 4, INPUTS), &Device::Cpu).expect("x"),
                false,
            )
            .and_then(|y| y.flatten_all()?.to_vec1::<f32>())
            .expect("forward");
        for t in 0..4 {
            for j in 0..9 {
                let (got, want) = (y[t * 9 + j] as f64, NUMPY_REFERENCE[t][j]);
                assert!(
                    (got - want).abs() < 2e-6,
                    "step {t} output {j}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn stepping_gives_the_whole_sequence_and_candle_nn_agrees() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for cfg in [
            CnnLstmConfig::default(),
            CnnLstmConfig {
                layers: 2,
                hidden: 8,
                conv_channels: 9,
                kernel: 1,
            },
        ] {
            let net = CnnLstm::init(cfg, &mut rng).expect("init");
            // batch norm's statistics and affine away from their initial 0, 1, 1, 0,
            // so the step's use of each is checked
            for (name, v) in [
                ("bn.running_mean", 0.3f32),
                ("bn.running_var", 2.5),
                ("bn.weight", 0.7),
                ("bn.bias", -0.2),
            ] {
                let var = &net.vars[name];
                let n = var.as_tensor().elem_count();
                let vals: Vec<f32> = (0..n).map(|i| v * (1.0 + 0.1 * i as f32)).collect();
                var.set(&Tensor::from_vec(vals, var.as_tensor().dims(), &Device::Cpu).expect("t"))
                    .expect("set");
            }
            let inputs = tiny_input(60);
            let x = Tensor::from_vec(inputs.concat(), (1, 60, INPUTS), &Device::Cpu).expect("x");
            let whole = net
                .forward(&x, false)
                .and_then(|y| y.flatten_all()?.to_vec1::<f32>())
                .expect("fwd");
            let stock = net
                .forward_with(&x, false, LstmImpl::CandleNn)
                .and_then(|y| y.flatten_all()?.to_vec1::<f32>())
                .expect("candle-nn");
            let mut st = net.stepper().expect("stepper");
            let mut through_candle = net.stepper().expect("stepper");
            for (t, xt) in inputs.iter().enumerate() {
                let y = net.step(&mut st, xt).expect("step");
                let yc = net
                    .step_with_candle(&mut through_candle, xt)
                    .expect("step through candle");
                for j in 0..TARGETS {
                    let w = whole[t * TARGETS + j];
                    assert!(
                        (y[j] - w).abs() < 1e-5,
                        "{cfg:?} step {t} output {j}: {} vs {w}",
                        y[j]
                    );
                    assert!(
                        (yc[j] - y[j]).abs() < 1e-5,
                        "{cfg:?} step {t} output {j}: plain {} vs candle ops {}",
                        y[j],
                        yc[j]
                    );
                    assert!(
                        (stock[t * TARGETS + j] - w).abs() < 1e-5,
                        "candle-nn differs at {t}/{j}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_fused_feature_block_matches_candle_ops_in_values_gradients_and_running_statistics() {
        // 37 rows: one chunk of the op; 5000: three, summed in order
        for (kernel, n) in [(1, 37), (2, 37), (3, 37), (3, 5000)] {
            let cfg = CnnLstmConfig {
                conv_channels: 5,
                kernel,
                hidden: 4,
                layers: 1,
            };
            let seeded = || {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
                let net = CnnLstm::init(cfg, &mut rng).expect("init");
                // batch norm away from identity, so γ and β matter
                for (name, v) in [
                    ("bn.weight", [0.7f32, 1.3, -0.4, 1.0, 2.0]),
                    ("bn.bias", [0.1, -0.2, 0.3, 0.0, -0.5]),
                ] {
                    net.vars[name]
                        .set(&Tensor::new(&v, &Device::Cpu).expect("t"))
                        .expect("set");
                }
                net
            };
            let (fused, ops) = (seeded(), seeded());
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(kernel as u64);
            let xv: Vec<f32> = (0..n * INPUTS).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let x = Tensor::from_vec(xv, (n, INPUTS), &Device::Cpu).expect("x");
            let width = cfg.lstm_inputs();
            let wv: Vec<f32> = (0..n * width).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let weights = Tensor::from_vec(wv, (n, width), &Device::Cpu).expect("w");
            let a = fused.features_fused(&x).expect("fused");
            let b = ops.features_ops(&x, true).expect("ops");
            let max_diff = |a: &Tensor, b: &Tensor| {
                (a - b)
                    .and_then(|d| d.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>())
                    .expect("diff")
            };
            assert!(max_diff(&a, &b) < 1e-5, "kernel {kernel}: outputs differ");
            let ga = (&a * &weights)
                .and_then(|l| l.sum_all()?.backward())
                .expect("grad");
            let gb = (&b * &weights)
                .and_then(|l| l.sum_all()?.backward())
                .expect("grad");
            for name in ["conv.weight", "conv.bias", "bn.weight", "bn.bias"] {
                let da = ga.get(fused.vars[name].as_tensor()).expect("fused grad");
                let db = gb.get(ops.vars[name].as_tensor()).expect("ops grad");
                // Candle sums the rows in f32, the op in f64: compare relative to the size
                let scale = db
                    .abs()
                    .and_then(|t| t.flatten_all()?.max(0)?.to_scalar::<f32>())
                    .expect("scale");
                let err = max_diff(da, db);
                assert!(
                    err < 1e-5 * scale.max(1.0) * (n as f32).sqrt(),
                    "kernel {kernel}, {n} rows: ∂L/∂{name} differs by {err} (scale {scale})"
                );
            }
            for name in ["bn.running_mean", "bn.running_var"] {
                assert!(
                    max_diff(fused.vars[name].as_tensor(), ops.vars[name].as_tensor()) < 1e-6,
                    "kernel {kernel}: {name} differs"
                );
            }
        }
    }

    #[test]
    fn the_fused_training_loss_is_the_mse_of_the_forward_pass_with_the_same_gradients() {
        let cfg = CnnLstmConfig {
            conv_channels: 4,
            kernel: 3,
            hidden: 6,
            layers: 2,
        };
        let seeded = || {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
            CnnLstm::init(cfg, &mut rng).expect("init")
        };
        let (a, b) = (seeded(), seeded());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (bs, t) = (5, 7);
        let rand = |n: usize, rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f32> {
            (0..n).map(|_| rng.gen_range(0.0..1.0)).collect()
        };
        let x = Tensor::from_vec(
            rand(bs * t * INPUTS, &mut rng),
            (bs, t, INPUTS),
            &Device::Cpu,
        )
        .expect("x");
        let y = Tensor::from_vec(
            rand(bs * t * TARGETS, &mut rng),
            (bs, t, TARGETS),
            &Device::Cpu,
        )
        .expect("y");
        let la = a.training_loss(&x, &y).expect("fused loss");
        let lb = CnnLstm::mse(&b.forward(&x, true).expect("forward"), &y).expect("mse");
        let (va, vb) = (
            la.to_scalar::<f32>().expect("a"),
            lb.to_scalar::<f32>().expect("b"),
        );
        assert!((va - vb).abs() < 1e-6 * vb.abs().max(1.0), "{va} vs {vb}");
        let (ga, gb) = (la.backward().expect("ga"), lb.backward().expect("gb"));
        for (name, _, trainable) in cfg.tensor_specs() {
            if !trainable {
                continue;
            }
            let da = ga.get(a.vars[&name].as_tensor()).expect("grad a");
            let db = gb.get(b.vars[&name].as_tensor()).expect("grad b");
            let err = (da - db)
                .and_then(|d| d.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>())
                .expect("diff");
            assert!(err < 1e-5, "∂L/∂{name} differs by {err}");
        }
        assert!(
            a.training_loss(&x, &x).is_err(),
            "targets of the wrong shape"
        );
    }

    #[test]
    fn shapes_that_do_not_fit_the_architecture_are_refused() {
        let mut t = tiny().tensors();
        t.insert(
            "head.bias".into(),
            Tensor::zeros(8, DType::F32, &Device::Cpu).expect("t"),
        );
        let e = CnnLstm::from_tensors(TINY, t).expect_err("wrong shape");
        assert!(e.to_string().contains("head.bias"), "{e}");
        let mut t = tiny().tensors();
        t.remove("lstm.0.weight_hh");
        assert!(CnnLstm::from_tensors(TINY, t).is_err());
        assert!(CnnLstmConfig { kernel: 4, ..TINY }.validate().is_err());
    }
}
