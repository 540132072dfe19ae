//! A fused LSTM layer for Candle: the recurrence over a whole sequence is one custom op
//! with a hand-written forward and backward (backprop through time), instead of the
//! hundreds of small autograd nodes that `candle_nn::lstm` + `seq` unroll into.
//!
//! The op takes the layer's input sequence and its weights and returns every hidden
//! state; inside, each chunk of the batch does its input projection `x·W_ihᵀ + b` for
//! all steps in one product, then the recurrence. Conventions are PyTorch's: gate order
//! i, f, g, o,
//!
//! ```text
//! z_t = xproj_t + W_hh·h_{t-1}      i, f, o = σ(z_i, z_f, z_o)   g = tanh(z_g)
//! c_t = f ⊙ c_{t-1} + i ⊙ g          h_t = o ⊙ tanh(c_t)          h_0 = c_0 = 0
//! ```
//!
//! Rows of the batch are independent, so the op splits the batch into fixed chunks of
//! [`CHUNK_ROWS`] rows and runs them on scoped threads; each chunk's `∂L/∂W_hh` is summed
//! in chunk order, so results do not depend on the number of threads. The per-step
//! products use `kernel`, with the recurrent weights packed once per call; the
//! large products over all steps go through `matrixmultiply`'s strided `sgemm`.

use std::sync::{Arc, Mutex};

use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};

use crate::cell;
use crate::kernel::{gemm_acc, Packed};

/// Batch rows per work unit of the fused op.
pub const CHUNK_ROWS: usize = 16;

/// `c = beta·c + op(a)·op(b)` on row-major slices: `op(a)` is m×k (`a` stored k×m when
/// `a_t`), `op(b)` is k×n (`b` stored n×k when `b_t`), `c` is m×n.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_t: bool,
    b: &[f32],
    b_t: bool,
    beta: f32,
    c: &mut [f32],
) {
    assert!(
        a.len() >= m * k && b.len() >= k * n && c.len() >= m * n,
        "gemm: operands shorter than {m}×{k} · {k}×{n} → {m}×{n}"
    );
    if m == 0 || n == 0 {
        return;
    }
    let (ars, acs) = if a_t { (1, m) } else { (k, 1) };
    let (brs, bcs) = if b_t { (1, k) } else { (n, 1) };
    // SAFETY: the assertion above keeps every index the strides reach —
    // at most (m-1)·rs + (k-1)·cs = m·k − 1 for `a`, likewise for `b` and `c` — inside
    // its slice; `c` is borrowed mutably, so it aliases neither `a` nor `b`.
    #[allow(unsafe_code)]
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            ars as isize,
            acs as isize,
            b.as_ptr(),
            brs as isize,
            bcs as isize,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// What the forward pass keeps for the backward pass of one batch.
#[derive(Debug, Default)]
struct Cache {
    /// Activated gates `[B, T, 4H]`.
    gates: Vec<f32>,
    /// Cell states `[B, T, H]`.
    cells: Vec<f32>,
}

/// The fused layer op: `(x [B, T, In], [W_ih | b] [4H, In+1], W_hh [4H, H]) → h [B, T, H]`,
/// where `b = b_ih + b_hh`. The input projection is done per chunk inside the op, so
/// the `[B, T, 4H]` pre-activations never become a Candle tensor.
#[derive(Debug, Default)]
pub struct FusedLstm {
    cache: Arc<Mutex<Option<Cache>>>,
}

fn dims3(l: &Layout, what: &str) -> candle_core::Result<(usize, usize, usize)> {
    match l.shape().dims() {
        &[b, t, g] => Ok((b, t, g)),
        d => candle_core::bail!("fused LSTM: {what} must be [batch, time, features], got {d:?}"),
    }
}

/// The f32 values of a contiguous CPU operand `what` of the custom op `op`.
pub(crate) fn cpu_slice<'a>(
    op: &str,
    s: &'a CpuStorage,
    l: &Layout,
    what: &str,
) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(v) = s else {
        candle_core::bail!("{op}: {what} must be f32");
    };
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&v[a..b]),
        None => candle_core::bail!("{op}: {what} must be contiguous"),
    }
}

/// Runs `f` on the f32 values of contiguous CPU tensors, without copying them (`op`
/// and the names in `ts` make the error messages).
pub(crate) fn with_cpu_slices<const N: usize, R>(
    op: &str,
    ts: [(&Tensor, &str); N],
    f: impl FnOnce([&[f32]; N]) -> candle_core::Result<R>,
) -> candle_core::Result<R> {
    let guards = ts.map(|(t, _)| t.storage_and_layout());
    let mut slices = Vec::with_capacity(N);
    for ((s, l), (_, what)) in guards.iter().zip(ts) {
        match &**s {
            candle_core::Storage::Cpu(cs) => slices.push(cpu_slice(op, cs, l, what)?),
            _ => candle_core::bail!("{op}: {what} must be on the CPU"),
        }
    }
    match <[&[f32]; N]>::try_from(slices) {
        Ok(a) => f(a),
        Err(_) => candle_core::bail!("{op}: operand count"),
    }
}

fn contiguous<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> candle_core::Result<&'a [f32]> {
    cpu_slice("fused LSTM", s, l, what)
}

/// The layer's weights split out of the op's arguments.
struct Weights {
    /// `W_ih` `[4H, In]`.
    w_ih: Vec<f32>,
    /// `b_ih + b_hh` `[4H]`.
    bias: Vec<f32>,
    /// `W_hhᵀ` `[H, 4H]`, packed for the forward recurrence.
    w_hh_t: Packed,
    /// `W_hh` `[4H, H]`, packed for the backward recurrence.
    w_hh: Packed,
    inputs: usize,
    hidden: usize,
}

impl Weights {
    fn new(w_aug: &[f32], w_hh: &[f32], inputs: usize, hidden: usize) -> Self {
        let g4 = 4 * hidden;
        let mut w_ih = Vec::with_capacity(g4 * inputs);
        let mut bias = Vec::with_capacity(g4);
        for r in w_aug.chunks(inputs + 1).take(g4) {
            w_ih.extend_from_slice(&r[..inputs]);
            bias.push(r[inputs]);
        }
        Self {
            w_ih,
            bias,
            w_hh_t: Packed::from_transposed(w_hh, g4, hidden),
            w_hh: Packed::from_rows(w_hh, g4, hidden),
            inputs,
            hidden,
        }
    }

    /// `x·W_ihᵀ + b` for `n` rows of `x` into `xp` (`n × 4H`).
    fn project(&self, x: &[f32], n: usize, xp: &mut [f32]) {
        let g4 = 4 * self.hidden;
        for row in xp.chunks_mut(g4) {
            row.copy_from_slice(&self.bias);
        }
        gemm(n, g4, self.inputs, x, false, &self.w_ih, true, 1.0, xp);
    }
}

/// Forward over one chunk of rows: writes `h`, `gates`, `cells` for those rows. The
/// input projection goes straight into `gates`, which each step then overwrites with
/// its activated gates.
fn forward_chunk(
    x: &[f32],
    w: &Weights,
    t_len: usize,
    h_out: &mut [f32],
    gates: &mut [f32],
    cells: &mut [f32],
) {
    let hd = w.hidden;
    let rows = h_out.len() / (t_len * hd);
    let g4 = 4 * hd;
    w.project(x, rows * t_len, gates);
    let mut h = vec![0.0f32; rows * hd];
    let mut c = vec![0.0f32; rows * hd];
    let mut z = vec![0.0f32; rows * g4];
    for t in 0..t_len {
        for r in 0..rows {
            let src = (r * t_len + t) * g4;
            z[r * g4..(r + 1) * g4].copy_from_slice(&gates[src..src + g4]);
        }
        if t > 0 {
            // z (rows×4H) += h (rows×H) · W_hhᵀ
            gemm_acc(rows, &h, hd, &w.w_hh_t, &mut z, g4);
        }
        for r in 0..rows {
            let (zr, cr, hr) = (
                &mut z[r * g4..(r + 1) * g4],
                &mut c[r * hd..(r + 1) * hd],
                &mut h[r * hd..(r + 1) * hd],
            );
            cell::forward(zr, cr, hr);
            let o = (r * t_len + t) * hd;
            h_out[o..o + hd].copy_from_slice(hr);
            cells[o..o + hd].copy_from_slice(cr);
            gates[o * 4..o * 4 + g4].copy_from_slice(zr);
        }
    }
}

/// Gradients of one chunk: `∂L/∂x` into `dx`, and the chunk's `∂L/∂[W_ih | b]` and
/// `∂L/∂W_hh`.
struct ChunkGrads {
    w_aug: Vec<f32>,
    w_hh: Vec<f32>,
}

/// Backward over one chunk of rows. `gates` holds the chunk's activated gates and is
/// overwritten, step by step, with `∂L/∂z`, which the products over all steps then use.
fn backward_chunk(
    x: &[f32],
    w: &Weights,
    t_len: usize,
    h_seq: &[f32],
    grad_h: &[f32],
    (gates, cells): (&mut [f32], &[f32]),
    dx: &mut [f32],
) -> ChunkGrads {
    let hd = w.hidden;
    let rows = h_seq.len() / (t_len * hd);
    let g4 = 4 * hd;
    let n = rows * t_len;
    let mut dh_next = vec![0.0f32; rows * hd];
    let mut dc_next = vec![0.0f32; rows * hd];
    let mut dz_t = vec![0.0f32; rows * g4];
    let zeros = vec![0.0f32; hd];
    for t in (0..t_len).rev() {
        for r in 0..rows {
            let o = (r * t_len + t) * hd;
            let a = &mut gates[o * 4..o * 4 + g4];
            let c_prev = if t > 0 { &cells[o - hd..o] } else { &zeros[..] };
            let rh = r * hd..(r + 1) * hd;
            cell::backward(
                a,
                (&cells[o..o + hd], c_prev),
                (&grad_h[o..o + hd], &dh_next[rh.clone()]),
                &mut dc_next[rh],
            );
            dz_t[r * g4..(r + 1) * g4].copy_from_slice(a);
        }
        // dh_{t-1} (rows×H) = dz_t (rows×4H) · W_hh (4H×H)
        dh_next.fill(0.0);
        gemm_acc(rows, &dz_t, g4, &w.w_hh, &mut dh_next, hd);
    }
    let dz: &[f32] = gates;
    // ∂L/∂W_hh (4H×H) = Σ_{r,t≥1} dz[r,t]ᵀ · h[r,t-1]: one product per row over its steps.
    let mut dw_hh = vec![0.0f32; g4 * hd];
    for r in (0..rows).filter(|_| t_len > 1) {
        let (zs, hs) = (r * t_len * g4, r * t_len * hd);
        gemm(
            g4,
            hd,
            t_len - 1,
            &dz[zs + g4..zs + t_len * g4],
            true,
            &h_seq[hs..hs + (t_len - 1) * hd],
            false,
            1.0,
            &mut dw_hh,
        );
    }
    // ∂L/∂x = dz · W_ih; ∂L/∂W_ih = dzᵀ · x; ∂L/∂b = Σ dz
    gemm(n, w.inputs, g4, dz, false, &w.w_ih, false, 0.0, dx);
    let mut dw_ih = vec![0.0f32; g4 * w.inputs];
    gemm(g4, w.inputs, n, dz, true, x, false, 0.0, &mut dw_ih);
    let mut w_aug = vec![0.0f32; g4 * (w.inputs + 1)];
    for (g, row) in w_aug.chunks_mut(w.inputs + 1).enumerate() {
        row[..w.inputs].copy_from_slice(&dw_ih[g * w.inputs..(g + 1) * w.inputs]);
    }
    for zr in dz.chunks(g4) {
        for g in 0..g4 {
            w_aug[g * (w.inputs + 1) + w.inputs] += zr[g];
        }
    }
    ChunkGrads { w_aug, w_hh: dw_hh }
}

/// The machine's parallelism, asked once: `available_parallelism` reads the cgroup
/// files (`/proc/self/cgroup`, `cpu.max`) on every call, a dozen system calls that
/// the training step paid twice per mini-batch.
fn threads_available() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Runs `f(k)` for every chunk index `k` on scoped threads (work stealing by counter),
/// the calling thread among them; on the calling thread alone when one suffices.
pub(crate) fn par_chunks<F>(n_chunks: usize, f: F)
where
    F: Fn(usize) + Sync,
{
    let threads = threads_available().min(n_chunks).max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let work = || loop {
        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if k >= n_chunks {
            break;
        }
        f(k);
    };
    if threads == 1 {
        return work();
    }
    std::thread::scope(|s| {
        for _ in 1..threads {
            s.spawn(work);
        }
        work();
    });
}

impl FusedLstm {
    fn forward_cpu(&self, x: &[f32], w: &Weights, (b, t_len): (usize, usize)) -> (Vec<f32>, Cache) {
        let (hd, g4) = (w.hidden, 4 * w.hidden);
        let mut h = vec![0.0f32; b * t_len * hd];
        let mut gates = vec![0.0f32; b * t_len * g4];
        let mut cells = vec![0.0f32; b * t_len * hd];
        {
            let per_h = CHUNK_ROWS * t_len * hd;
            let chunks: Vec<_> = h
                .chunks_mut(per_h)
                .zip(gates.chunks_mut(per_h * 4))
                .zip(cells.chunks_mut(per_h))
                .map(|((h, g), c)| Mutex::new((h, g, c)))
                .collect();
            par_chunks(chunks.len(), |k| {
                if let Ok(mut guard) = chunks[k].lock() {
                    let (h, g, c) = &mut *guard;
                    let rows = h.len() / (t_len * hd);
                    let x0 = k * CHUNK_ROWS * t_len * w.inputs;
                    let xk = &x[x0..x0 + rows * t_len * w.inputs];
                    forward_chunk(xk, w, t_len, h, g, c);
                }
            });
        }
        (h, Cache { gates, cells })
    }
}

impl CustomOp3 for FusedLstm {
    fn name(&self) -> &'static str {
        "fused-lstm"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (b, t_len, inputs) = dims3(l1, "x")?;
        let hd = match l3.shape().dims() {
            &[g4, hd] if g4 == 4 * hd => hd,
            d => candle_core::bail!("fused LSTM: W_hh must be [4H, H], got {d:?}"),
        };
        if l2.shape().dims() != [4 * hd, inputs + 1] {
            candle_core::bail!(
                "fused LSTM: [W_ih | b] must be [{}, {}] for x {:?}, got {:?}",
                4 * hd,
                inputs + 1,
                l1.shape().dims(),
                l2.shape().dims()
            );
        }
        let x = contiguous(s1, l1, "x")?;
        let w = Weights::new(
            contiguous(s2, l2, "[W_ih | b]")?,
            contiguous(s3, l3, "W_hh")?,
            inputs,
            hd,
        );
        let (h, cache) = self.forward_cpu(x, &w, (b, t_len));
        if let Ok(mut slot) = self.cache.lock() {
            *slot = Some(cache);
        }
        Ok((CpuStorage::F32(h), Shape::from((b, t_len, hd))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w_aug: &Tensor,
        w_hh: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (b, t_len, hd) = res.dims3()?;
        let inputs = x.dim(2)?;
        let g4 = 4 * hd;
        let grad_res = grad_res.contiguous()?;
        let operands = [
            (x, "x"),
            (w_aug, "[W_ih | b]"),
            (w_hh, "W_hh"),
            (res, "h"),
            (&grad_res, "∂L/∂h"),
        ];
        let (dx, dw_aug, dw_hh) = with_cpu_slices("fused LSTM", operands, |ops| {
            self.backward_cpu(ops, (b, t_len, inputs, hd))
        })?;
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(dx, (b, t_len, inputs), dev)?),
            Some(Tensor::from_vec(dw_aug, (g4, inputs + 1), dev)?),
            Some(Tensor::from_vec(dw_hh, (g4, hd), dev)?),
        ))
    }
}

impl FusedLstm {
    /// The backward pass on the operands' values: `∂L/∂x`, `∂L/∂[W_ih | b]`, `∂L/∂W_hh`.
    #[allow(clippy::type_complexity)]
    fn backward_cpu(
        &self,
        [xs, w_aug_s, w_hh_s, h_seq, grad_h]: [&[f32]; 5],
        (b, t_len, inputs, hd): (usize, usize, usize, usize),
    ) -> candle_core::Result<(Vec<f32>, Vec<f32>, Vec<f32>)> {
        let g4 = 4 * hd;
        let w = Weights::new(w_aug_s, w_hh_s, inputs, hd);
        let cached = self.cache.lock().ok().and_then(|mut c| c.take());
        let mut cache = match cached {
            Some(c) => c,
            None => self.forward_cpu(xs, &w, (b, t_len)).1,
        };
        let mut dx = vec![0.0f32; b * t_len * inputs];
        let per_h = CHUNK_ROWS * t_len * hd;
        let per_x = CHUNK_ROWS * t_len * inputs;
        let n_chunks = b.div_ceil(CHUNK_ROWS);
        let parts: Vec<Mutex<Option<ChunkGrads>>> =
            (0..n_chunks).map(|_| Mutex::new(None)).collect();
        {
            let work: Vec<_> = dx
                .chunks_mut(per_x)
                .zip(cache.gates.chunks_mut(per_h * 4))
                .map(Mutex::new)
                .collect();
            par_chunks(n_chunks, |k| {
                let lo = k * per_h;
                let hi = (lo + per_h).min(h_seq.len());
                let xlo = k * per_x;
                let xhi = (xlo + per_x).min(xs.len());
                if let (Ok(mut wk), Ok(mut part)) = (work[k].lock(), parts[k].lock()) {
                    let (dxk, gk) = &mut *wk;
                    *part = Some(backward_chunk(
                        &xs[xlo..xhi],
                        &w,
                        t_len,
                        &h_seq[lo..hi],
                        &grad_h[lo..hi],
                        (gk, &cache.cells[lo..hi]),
                        dxk,
                    ));
                }
            });
        }
        // chunk order, whatever the threads: the sums do not depend on scheduling
        let mut dw_aug = vec![0.0f32; g4 * (inputs + 1)];
        let mut dw_hh = vec![0.0f32; g4 * hd];
        for m in parts {
            if let Some(p) = m.into_inner().ok().flatten() {
                dw_aug.iter_mut().zip(p.w_aug).for_each(|(a, v)| *a += v);
                dw_hh.iter_mut().zip(p.w_hh).for_each(|(a, v)| *a += v);
            }
        }
        Ok((dx, dw_aug, dw_hh))
    }
}

/// Every hidden state of one LSTM layer over a batch of sequences `x` `[B, T, In]`,
/// from the zero state, with PyTorch's parameters `W_ih [4H, In]`, `W_hh [4H, H]`,
/// `b_ih`, `b_hh` `[4H]`.
pub fn lstm_layer(
    x: &Tensor,
    w_ih: &Tensor,
    w_hh: &Tensor,
    b_ih: &Tensor,
    b_hh: &Tensor,
) -> candle_core::Result<Tensor> {
    let bias = (b_ih + b_hh)?.unsqueeze(1)?;
    let w_aug = Tensor::cat(&[w_ih, &bias], 1)?;
    x.contiguous()?.apply_op3(
        &w_aug.contiguous()?,
        &w_hh.contiguous()?,
        FusedLstm::default(),
    )
}

/// The recurrent state of one layer for step-by-step inference.
#[derive(Debug, Clone, PartialEq)]
pub struct LstmState {
    h: Vec<f32>,
    c: Vec<f32>,
    z: Vec<f32>,
}

impl LstmState {
    /// Zero state of a layer with `hidden` units.
    pub fn new(hidden: usize) -> Self {
        Self {
            h: vec![0.0; hidden],
            c: vec![0.0; hidden],
            z: vec![0.0; 4 * hidden],
        }
    }

    /// Back to the zero state.
    pub fn reset(&mut self) {
        self.h.fill(0.0);
        self.c.fill(0.0);
    }

    /// One step from the input projection `xproj` (4H); returns the new hidden state.
    /// `w_hh` is `[4H, H]` row-major.
    pub fn step(&mut self, xproj: &[f32], w_hh: &[f32]) -> &[f32] {
        let hd = self.h.len();
        self.z.copy_from_slice(xproj);
        gemm(1, 4 * hd, hd, &self.h, false, w_hh, true, 1.0, &mut self.z);
        cell::forward(&mut self.z, &mut self.c, &mut self.h);
        &self.h
    }

    /// [`LstmState::step`] with `W_hh` kept by a [`crate::gemv::Gemv`] (the same sums).
    pub(crate) fn step_gemv(&mut self, xproj: &[f32], w_hh: &mut crate::gemv::Gemv) -> &[f32] {
        self.z.copy_from_slice(xproj);
        w_hh.acc(&self.h, &mut self.z);
        cell::forward(&mut self.z, &mut self.c, &mut self.h);
        &self.h
    }

    /// The hidden state.
    pub fn hidden(&self) -> &[f32] {
        &self.h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use rand::{Rng, SeedableRng};

    fn random(shape: &[usize], scale: f32, rng: &mut rand_chacha::ChaCha8Rng) -> Tensor {
        let n: usize = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| rng.gen_range(-scale..scale)).collect();
        Tensor::from_vec(v, shape, &Device::Cpu).expect("tensor")
    }

    /// The LSTM written as ordinary Candle ops, step by step (what `candle_nn::lstm`
    /// unrolls to), differentiated by Candle's autograd.
    fn unrolled(xproj: &Tensor, w_hh: &Tensor) -> candle_core::Result<Tensor> {
        let (b, t, g4) = xproj.dims3()?;
        let hd = g4 / 4;
        let mut h = Tensor::zeros((b, hd), DType::F32, &Device::Cpu)?;
        let mut c = h.clone();
        let mut out = Vec::new();
        for k in 0..t {
            let z = (xproj.narrow(1, k, 1)?.squeeze(1)? + h.matmul(&w_hh.t()?)?)?;
            let ch = z.chunk(4, 1)?;
            let sig = |x: &Tensor| candle_nn::ops::sigmoid(x);
            let (i, f, g, o) = (sig(&ch[0])?, sig(&ch[1])?, ch[2].tanh()?, sig(&ch[3])?);
            c = ((f * &c)? + (i * g)?)?;
            h = (o * c.tanh()?)?;
            out.push(h.clone());
        }
        Tensor::stack(&out, 1)
    }
    use candle_core::DType;

    #[test]
    fn fused_forward_and_backward_match_candle_autograd_of_the_unrolled_cell() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // 37 rows: two full chunks and a partial one.
        let (b, t, inp, hd) = (37, 23, 5, 6);
        let var = |shape: &[usize], scale, rng: &mut _| {
            Var::from_tensor(&random(shape, scale, rng)).expect("var")
        };
        let x = var(&[b, t, inp], 1.5, &mut rng);
        let w_ih = var(&[4 * hd, inp], 0.8, &mut rng);
        let w_hh = var(&[4 * hd, hd], 0.8, &mut rng);
        let b_ih = var(&[4 * hd], 0.5, &mut rng);
        let b_hh = var(&[4 * hd], 0.5, &mut rng);
        let weights = random(&[b, t, hd], 1.0, &mut rng);

        let fused = lstm_layer(&x, &w_ih, &w_hh, &b_ih, &b_hh).expect("fused");
        let xproj = x
            .broadcast_matmul(&w_ih.t().expect("t"))
            .and_then(|p| p.broadcast_add(&(b_ih.as_tensor() + b_hh.as_tensor())?))
            .expect("projection");
        let reference = unrolled(&xproj, w_hh.as_tensor()).expect("unrolled");
        let diff = (&fused - &reference)
            .and_then(|d| d.abs()?.max_all()?.to_scalar::<f32>())
            .expect("diff");
        assert!(diff < 1e-5, "forward differs by {diff}");

        let loss = |h: &Tensor| (h * &weights).and_then(|p| p.sum_all()).expect("loss");
        let g_fused = loss(&fused).backward().expect("backward");
        let g_ref = loss(&reference).backward().expect("backward");
        for (name, v) in [
            ("x", &x),
            ("W_ih", &w_ih),
            ("W_hh", &w_hh),
            ("b_ih", &b_ih),
            ("b_hh", &b_hh),
        ] {
            let a = g_fused.get(v).expect("grad");
            let r = g_ref.get(v).expect("grad");
            let scale = r
                .abs()
                .and_then(|x| x.max_all()?.to_scalar::<f32>())
                .expect("max");
            let err = (a - r)
                .and_then(|d| d.abs()?.max_all()?.to_scalar::<f32>())
                .expect("diff");
            assert!(
                err < 1e-4 * scale.max(1.0),
                "∂L/∂{name} differs by {err} (scale {scale})"
            );
        }
    }

    #[test]
    fn one_step_at_a_time_gives_the_sequence() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (t, hd) = (40, 5);
        let xproj = random(&[1, t, 4 * hd], 2.0, &mut rng);
        let w_hh = random(&[4 * hd, hd], 0.7, &mut rng);
        // identity input weights and zero bias: the layer's projection is xproj itself
        let eye = Tensor::eye(4 * hd, DType::F32, &Device::Cpu).expect("eye");
        let zero = Tensor::zeros(4 * hd, DType::F32, &Device::Cpu).expect("zero");
        let seq = lstm_layer(&xproj, &eye, &w_hh, &zero, &zero)
            .and_then(|s| s.flatten_all()?.to_vec1::<f32>())
            .expect("sequence");
        let x = xproj
            .flatten_all()
            .and_then(|x| x.to_vec1::<f32>())
            .expect("x");
        let w = w_hh
            .flatten_all()
            .and_then(|x| x.to_vec1::<f32>())
            .expect("w");
        let mut state = LstmState::new(hd);
        for k in 0..t {
            let h = state.step(&x[k * 4 * hd..(k + 1) * 4 * hd], &w).to_vec();
            for j in 0..hd {
                assert!((h[j] - seq[k * hd + j]).abs() < 1e-6, "step {k} unit {j}");
            }
        }
        state.reset();
        assert!(state.hidden().iter().all(|&v| v == 0.0));
    }

    #[test]
    fn the_strided_product_matches_a_plain_triple_loop() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for (m, n, k) in [(9, 7, 11), (3, 24, 6), (5, 6, 24), (24, 6, 115), (1, 20, 5)] {
            let a: Vec<f32> = (0..m * k).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..k * n).map(|_| rng.gen_range(-1.0..1.0)).collect();
            for (a_t, b_t) in [(false, false), (true, false), (false, true), (true, true)] {
                let mut c = vec![0.5f32; m * n];
                gemm(m, n, k, &a, a_t, &b, b_t, 1.0, &mut c);
                for i in 0..m {
                    for j in 0..n {
                        let mut s = 0.5f32;
                        for l in 0..k {
                            let av = if a_t { a[l * m + i] } else { a[i * k + l] };
                            let bv = if b_t { b[j * k + l] } else { b[l * n + j] };
                            s += av * bv;
                        }
                        assert!(
                            (c[i * n + j] - s).abs() < 1e-4,
                            "{m}x{n}x{k} {a_t} {b_t} ({i},{j})"
                        );
                    }
                }
            }
        }
    }
}
