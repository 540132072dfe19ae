//! The network's feature block in training mode as one Candle op: the convolution
//! across the joints, batch normalisation with the batch's statistics, ReLU, and the
//! frequency appended — forward and backward hand-written.
//!
//! As separate Candle ops this block is some thirty passes over a `[N, C, L]` tensor
//! (N = 30 000 rows per mini-batch) and their fresh buffers; fused it is two passes
//! forward and two backward. Inference (one row per step) keeps the plain Candle ops
//! with the running statistics; both compute the same function (tested in
//! `cnn_lstm.rs`).
//!
//! With `y[n,c,p] = b_c + Σ_{u,k} W[c,u,k]·s[n,u,p+k]` (`s` the slave's response as
//! 3 units × 3 joints), batch mean `μ_c` and biased variance `σ²_c` over the `M = N·L`
//! values of channel `c`, `ŷ = (y − μ)/√(σ² + ε)` and `z = γ ŷ + β`, the output is
//! `[relu(z) flattened over (c, p), frequency]` and the backward pass is the standard
//!
//! ```text
//! dz = dout ⊙ [z > 0]   ∂γ = Σ dz ŷ   ∂β = Σ dz
//! dy = γ/√(σ² + ε) · (dz − mean(dz) − ŷ · mean(dz ŷ))   ∂W, ∂b from dy and s
//! ```

use std::sync::{Arc, Mutex};

use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};

/// Values per input row: 9 slave values, then the frequency.
const ROW: usize = 10;
/// Joints along which the convolution slides.
const JOINTS: usize = 3;
/// Unit channels of the reshaped slave response.
const UNITS: usize = 3;

/// The batch statistics of the last forward pass, per channel.
#[derive(Debug, Clone, Default)]
pub struct BatchStats {
    /// Mean of the convolution's output.
    pub mean: Vec<f64>,
    /// Biased variance of the convolution's output.
    pub var: Vec<f64>,
    /// Values per channel (`N · L`).
    pub count: usize,
}

/// The fused op: `(x [N, 10], [W | b] [C, 3k + 1], [γ | β] [C, 2]) → [N, C·L + 1]`.
#[derive(Debug, Clone)]
pub struct FusedFeatures {
    /// Batch-norm ε.
    pub eps: f64,
    /// Written by the forward pass, for the caller's running statistics and for the
    /// backward pass.
    pub stats: Arc<Mutex<BatchStats>>,
}

struct Dims {
    /// Leading dimensions of `x` (`\[N\]` or `[B, T]`), kept in the output's shape.
    lead: Vec<usize>,
    n: usize,
    c: usize,
    k: usize,
    l: usize,
}

fn slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> candle_core::Result<&'a [f32]> {
    crate::lstm::cpu_slice("fused features", s, l, what)
}

/// Rows per work unit of the feature op: fixed, so that the sums, taken per chunk and
/// then in chunk order, do not depend on the number of threads.
const CHUNK_ROWS: usize = 2048;

/// Runs `f(k, rows)` for every fixed chunk `k` of `n` rows on scoped threads; the
/// results in chunk order.
fn per_chunk<T: Send>(n: usize, f: impl Fn(usize, std::ops::Range<usize>) -> T + Sync) -> Vec<T> {
    let chunks = n.div_ceil(CHUNK_ROWS);
    let slots: Vec<Mutex<Option<T>>> = (0..chunks).map(|_| Mutex::new(None)).collect();
    crate::lstm::par_chunks(chunks, |k| {
        let r = f(k, k * CHUNK_ROWS..((k + 1) * CHUNK_ROWS).min(n));
        if let Ok(mut slot) = slots[k].lock() {
            *slot = Some(r);
        }
    });
    slots
        .into_iter()
        .filter_map(|m| m.into_inner().ok().flatten())
        .collect()
}

/// Sums per-chunk vectors in chunk order.
fn sum_in_order(parts: &[Vec<f64>], len: usize) -> Vec<f64> {
    let mut total = vec![0.0; len];
    for p in parts {
        total.iter_mut().zip(p).for_each(|(t, v)| *t += v);
    }
    total
}

/// The convolution's output for one row: `y[c·L + p]`.
#[inline]
fn conv_row(x: &[f32], w: &[f32], d: &Dims, y: &mut [f32]) {
    let stride = UNITS * d.k + 1;
    for c in 0..d.c {
        let wc = &w[c * stride..(c + 1) * stride];
        for p in 0..d.l {
            let mut acc = wc[UNITS * d.k];
            for u in 0..UNITS {
                for kk in 0..d.k {
                    acc += wc[u * d.k + kk] * x[u * JOINTS + p + kk];
                }
            }
            y[c * d.l + p] = acc;
        }
    }
}

impl FusedFeatures {
    fn dims(x: &Layout, w: &Layout, bn: &Layout) -> candle_core::Result<Dims> {
        let (lead, c, k) = match (x.shape().dims(), w.shape().dims()) {
            ([lead @ .., ROW], &[c, wk]) if wk > UNITS && (wk - 1) % UNITS == 0 => {
                (lead.to_vec(), c, (wk - 1) / UNITS)
            }
            (xd, wd) => candle_core::bail!(
                "fused features: x must be […, {ROW}] and [W | b] [C, 3k + 1], got {xd:?} and {wd:?}"
            ),
        };
        let n = lead.iter().product();
        if k == 0 || k > JOINTS || bn.shape().dims() != [c, 2] {
            candle_core::bail!(
                "fused features: kernel {k} and [γ | β] {:?} do not fit {c} channels",
                bn.shape().dims()
            );
        }
        Ok(Dims {
            lead,
            n,
            c,
            k,
            l: JOINTS + 1 - k,
        })
    }
}

impl CustomOp3 for FusedFeatures {
    fn name(&self) -> &'static str {
        "fused-features"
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
        let d = Self::dims(l1, l2, l3)?;
        let (x, w, bn) = (
            slice(s1, l1, "x")?,
            slice(s2, l2, "[W | b]")?,
            slice(s3, l3, "[γ | β]")?,
        );
        let (cl, width) = (d.c * d.l, d.c * d.l + 1);
        let mut out = vec![0.0f32; d.n * width];
        // pass 1: the convolution into the output rows, and per-channel sums
        let outs: Vec<Mutex<&mut [f32]>> =
            out.chunks_mut(CHUNK_ROWS * width).map(Mutex::new).collect();
        let parts = per_chunk(d.n, |k, rows| {
            let mut acc = vec![0.0f64; 2 * d.c];
            let Ok(mut chunk) = outs[k].lock() else {
                return acc;
            };
            let xk = &x[rows.start * ROW..rows.end * ROW];
            for (row, xr) in chunk.chunks_mut(width).zip(xk.chunks(ROW)) {
                conv_row(xr, w, &d, &mut row[..cl]);
                for c in 0..d.c {
                    for &v in &row[c * d.l..(c + 1) * d.l] {
                        acc[c] += v as f64;
                        acc[d.c + c] += (v as f64) * (v as f64);
                    }
                }
                row[cl] = xr[ROW - 1];
            }
            acc
        });
        let total = sum_in_order(&parts, 2 * d.c);
        let m = (d.n * d.l).max(1) as f64;
        let mean: Vec<f64> = total[..d.c].iter().map(|s| s / m).collect();
        let var: Vec<f64> = total[d.c..]
            .iter()
            .zip(&mean)
            .map(|(q, mu)| (q / m - mu * mu).max(0.0))
            .collect();
        // pass 2: normalise, scale, shift, ReLU in place
        let (scale, shift): (Vec<f32>, Vec<f32>) = (0..d.c)
            .map(|c| {
                let g = bn[2 * c] as f64 / (var[c] + self.eps).sqrt();
                (g as f32, (bn[2 * c + 1] as f64 - g * mean[c]) as f32)
            })
            .unzip();
        per_chunk(d.n, |k, _| {
            if let Ok(mut chunk) = outs[k].lock() {
                for row in chunk.chunks_mut(width) {
                    for c in 0..d.c {
                        for v in &mut row[c * d.l..(c + 1) * d.l] {
                            *v = (*v * scale[c] + shift[c]).max(0.0);
                        }
                    }
                }
            }
        });
        drop(outs);
        if let Ok(mut s) = self.stats.lock() {
            *s = BatchStats {
                mean,
                var,
                count: d.n * d.l,
            };
        }
        let mut shape = d.lead.clone();
        shape.push(width);
        Ok((CpuStorage::F32(out), Shape::from(shape)))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        bn: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let grad_res = grad_res.contiguous()?;
        let d = Self::dims(x.layout(), w.layout(), bn.layout())?;
        let operands = [
            (x, "x"),
            (w, "[W | b]"),
            (bn, "[γ | β]"),
            (&grad_res, "∂L/∂out"),
        ];
        let (dw, dbn) =
            crate::lstm::with_cpu_slices("fused features", operands, |[xs, ws, bns, g]| {
                let stats = self.stats.lock().map(|s| s.clone()).unwrap_or_default();
                if stats.mean.len() != d.c {
                    candle_core::bail!("fused features: backward without a forward pass");
                }
                let (cl, width) = (d.c * d.l, d.c * d.l + 1);
                let inv_std: Vec<f64> = stats
                    .var
                    .iter()
                    .map(|v| 1.0 / (v + self.eps).sqrt())
                    .collect();
                // pass 1: recompute ŷ and z, mask the gradient, reduce Σ dz and Σ dz·ŷ
                let mut dz = vec![0.0f32; d.n * cl];
                let dzs: Vec<Mutex<&mut [f32]>> =
                    dz.chunks_mut(CHUNK_ROWS * cl).map(Mutex::new).collect();
                let parts = per_chunk(d.n, |k, rows| {
                    let mut acc = vec![0.0f64; 2 * d.c];
                    let Ok(mut dzk) = dzs[k].lock() else {
                        return acc;
                    };
                    let mut y = vec![0.0f32; cl];
                    let (xk, gk) = (
                        &xs[rows.start * ROW..rows.end * ROW],
                        &g[rows.start * width..rows.end * width],
                    );
                    for ((xr, gr), dzr) in
                        xk.chunks(ROW).zip(gk.chunks(width)).zip(dzk.chunks_mut(cl))
                    {
                        conv_row(xr, ws, &d, &mut y);
                        for c in 0..d.c {
                            let (mu, is) = (stats.mean[c], inv_std[c]);
                            let (gam, bet) = (bns[2 * c] as f64, bns[2 * c + 1] as f64);
                            for p in 0..d.l {
                                let i = c * d.l + p;
                                let yh = (y[i] as f64 - mu) * is;
                                let dzi = if gam * yh + bet > 0.0 {
                                    gr[i] as f64
                                } else {
                                    0.0
                                };
                                dzr[i] = dzi as f32;
                                acc[c] += dzi;
                                acc[d.c + c] += dzi * yh;
                            }
                        }
                    }
                    acc
                });
                drop(dzs);
                let total = sum_in_order(&parts, 2 * d.c);
                let (sum_dz, sum_dz_yh) = total.split_at(d.c);
                let m = stats.count.max(1) as f64;
                // pass 2: dy, then ∂W and ∂b
                let stride = UNITS * d.k + 1;
                let parts = per_chunk(d.n, |_, rows| {
                    let mut dw = vec![0.0f64; d.c * stride];
                    let mut y = vec![0.0f32; cl];
                    let (xk, dzk) = (
                        &xs[rows.start * ROW..rows.end * ROW],
                        &dz[rows.start * cl..rows.end * cl],
                    );
                    for (xr, dzr) in xk.chunks(ROW).zip(dzk.chunks(cl)) {
                        conv_row(xr, ws, &d, &mut y);
                        for c in 0..d.c {
                            let (mu, is, gam) = (stats.mean[c], inv_std[c], bns[2 * c] as f64);
                            let (a, b) = (sum_dz[c] / m, sum_dz_yh[c] / m);
                            let dwc = &mut dw[c * stride..(c + 1) * stride];
                            for p in 0..d.l {
                                let i = c * d.l + p;
                                let yh = (y[i] as f64 - mu) * is;
                                let dy = gam * is * (dzr[i] as f64 - a - yh * b);
                                for u in 0..UNITS {
                                    for kk in 0..d.k {
                                        dwc[u * d.k + kk] += dy * xr[u * JOINTS + p + kk] as f64;
                                    }
                                }
                                dwc[UNITS * d.k] += dy;
                            }
                        }
                    }
                    dw
                });
                let dw = sum_in_order(&parts, d.c * stride);
                let dbn: Vec<f32> = (0..d.c)
                    .flat_map(|c| [sum_dz_yh[c] as f32, sum_dz[c] as f32])
                    .collect();
                Ok((dw, dbn))
            })?;
        let dev = x.device();
        Ok((
            None,
            Some(Tensor::from_vec(
                dw.into_iter().map(|v| v as f32).collect::<Vec<_>>(),
                (d.c, UNITS * d.k + 1),
                dev,
            )?),
            Some(Tensor::from_vec(dbn, (d.c, 2), dev)?),
        ))
    }
}

/// `(rows, H, O)` of the head's operands `h […, H]`, `[W | b] [O, H + 1]`, `y […, O]`.
fn head_dims(h: &Layout, w: &Layout, y: &Layout) -> candle_core::Result<(usize, usize, usize)> {
    match (h.shape().dims(), w.shape().dims(), y.shape().dims()) {
        ([hl @ .., hd], &[o, w1], [yl @ .., o2]) if w1 == hd + 1 && hl == yl && *o2 == o => {
            Ok((hl.iter().product(), *hd, o))
        }
        (a, b, c) => candle_core::bail!(
            "fused head: h […, H], [W | b] [O, H + 1] and y […, O] do not fit: {a:?}, {b:?}, {c:?}"
        ),
    }
}

/// The head and the loss in training as one op: `(h [N, H], [W | b] [9, H + 1],
/// y [N, 9]) → mean((h·Wᵀ + b − y)²)`, a scalar; its backward gives `∂L/∂h` and
/// `∂L/∂[W | b]` (the targets take no gradient).
#[derive(Debug, Clone, Default)]
pub struct FusedHeadMse {
    /// The residual `h·Wᵀ + b − y` of the forward pass, for the backward pass.
    residual: Arc<Mutex<Vec<f32>>>,
}

impl CustomOp3 for FusedHeadMse {
    fn name(&self) -> &'static str {
        "fused-head-mse"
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
        let (n, hd, o) = head_dims(l1, l2, l3)?;
        let (h, w, y) = (
            slice(s1, l1, "h")?,
            slice(s2, l2, "[W | b]")?,
            slice(s3, l3, "y")?,
        );
        let mut wt = vec![0.0f32; hd * o];
        let mut r = vec![0.0f32; n * o];
        for (j, row) in w.chunks(hd + 1).enumerate() {
            for k in 0..hd {
                wt[k * o + j] = row[k];
            }
        }
        for (rr, yr) in r.chunks_mut(o).zip(y.chunks(o)) {
            for j in 0..o {
                rr[j] = w[j * (hd + 1) + hd] - yr[j];
            }
        }
        crate::lstm::gemm(n, o, hd, h, false, &wt, false, 1.0, &mut r);
        let loss = r.iter().map(|&v| (v as f64) * (v as f64)).sum::<f64>() / (n * o).max(1) as f64;
        if let Ok(mut slot) = self.residual.lock() {
            *slot = r;
        }
        Ok((CpuStorage::F32(vec![loss as f32]), Shape::from(())))
    }

    fn bwd(
        &self,
        h: &Tensor,
        w: &Tensor,
        y: &Tensor,
        _res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (n, hd, o) = head_dims(h.layout(), w.layout(), y.layout())?;
        let g = grad_res.to_scalar::<f32>()? as f64;
        let r = self.residual.lock().map(|r| r.clone()).unwrap_or_default();
        if r.len() != n * o {
            candle_core::bail!("fused head: backward without a forward pass");
        }
        let scale = (2.0 * g / (n * o).max(1) as f64) as f32;
        let dpred: Vec<f32> = r.iter().map(|v| v * scale).collect();
        let (hs, ws) = (
            h.flatten_all()?.to_vec1::<f32>()?,
            w.flatten_all()?.to_vec1::<f32>()?,
        );
        let wm: Vec<f32> = ws
            .chunks(hd + 1)
            .flat_map(|row| row[..hd].iter().copied())
            .collect();
        // ∂L/∂h = dpred · W; ∂L/∂W = dpredᵀ · h; ∂L/∂b = Σ dpred
        let mut dh = vec![0.0f32; n * hd];
        crate::lstm::gemm(n, hd, o, &dpred, false, &wm, false, 0.0, &mut dh);
        let mut dw = vec![0.0f32; o * hd];
        crate::lstm::gemm(o, hd, n, &dpred, true, &hs, false, 0.0, &mut dw);
        let mut dw_aug = vec![0.0f32; o * (hd + 1)];
        for j in 0..o {
            dw_aug[j * (hd + 1)..j * (hd + 1) + hd].copy_from_slice(&dw[j * hd..(j + 1) * hd]);
            dw_aug[j * (hd + 1) + hd] = dpred.iter().skip(j).step_by(o).sum();
        }
        let dev = h.device();
        Ok((
            Some(Tensor::from_vec(dh, h.shape(), dev)?),
            Some(Tensor::from_vec(dw_aug, (o, hd + 1), dev)?),
            None,
        ))
    }
}
