//! Matrix–vector products for the policy's 20 ms step, with the arithmetic of
//! [`crate::lstm::gemm`] (matrixmultiply's `sgemm`) bit for bit, at a fraction of its
//! cost.
//!
//! `sgemm` packs both operands on every call; for one input row against a weight
//! matrix that is most of the work (the packing of `W` took a quarter of an erasing
//! trial's profile). [`Gemv`] transposes `W` once and keeps it. Its sums are the ones
//! `sgemm` forms: for each output, the products over `k` in blocks of
//! [`SGEMM_KC`] inputs, each block a chain `acc = x_k·w_k + acc` from zero, fused
//! multiply–adds exactly when `sgemm` picks a fused kernel on this CPU, and every block
//! then added to the output once. So replacing `gemm` by `Gemv` changes no policy's
//! output on any machine, which keeps a model's selection and its evaluation what they
//! were (a plain loop with another order flipped the ranking of `simbench select`).

/// matrixmultiply's `S_KC` (its sgemm's depth block, `archparam_defaults.rs`).
pub(crate) const SGEMM_KC: usize = 256;

/// Whether matrixmultiply's sgemm runs a fused multiply–add kernel here (its
/// `sgemm_kernel::detect`: AVX-512F, or FMA with AVX2, on x86; NEON on aarch64).
fn sgemm_is_fused() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
            || (std::arch::is_x86_feature_detected!("fma")
                && std::arch::is_x86_feature_detected!("avx2"))
    }
    #[cfg(target_arch = "aarch64")]
    {
        std::arch::is_aarch64_feature_detected!("neon")
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    {
        false
    }
}

/// `y += W·x` for a fixed row-major `W` of `n` rows and `k` columns (see the module
/// docs for the arithmetic).
#[derive(Debug, Clone)]
pub(crate) struct Gemv {
    n: usize,
    k: usize,
    /// `Wᵀ`, `[k, n]` row-major: one input's weights to every output are contiguous.
    wt: Vec<f32>,
    fused: bool,
    /// The CPU can run the fused chain as vector FMAs.
    fma: bool,
    /// One depth block's sums.
    acc: Vec<f32>,
}

impl Gemv {
    /// Keeps `w` (`[n, k]` row-major) transposed.
    pub(crate) fn new(w: &[f32], n: usize, k: usize) -> Self {
        assert_eq!(w.len(), n * k, "gemv: W is not {n}×{k}");
        let mut wt = vec![0.0; n * k];
        for r in 0..n {
            for c in 0..k {
                wt[c * n + r] = w[r * k + c];
            }
        }
        Self {
            n,
            k,
            wt,
            fused: sgemm_is_fused(),
            fma: has_fma(),
            acc: vec![0.0; n],
        }
    }

    /// `y += W·x`, as `gemm(1, n, k, x, false, W, true, 1.0, y)` computes it.
    pub(crate) fn acc(&mut self, x: &[f32], y: &mut [f32]) {
        assert!(
            x.len() == self.k && y.len() == self.n,
            "gemv: x has {} values and y {}, expected {} and {}",
            x.len(),
            y.len(),
            self.k,
            self.n
        );
        for (block, xs) in x.chunks(SGEMM_KC).enumerate() {
            let wt = &self.wt[block * SGEMM_KC * self.n..];
            self.acc.fill(0.0);
            if self.fused {
                fused_chain(xs, wt, &mut self.acc, self.fma);
            } else {
                plain_chain(xs, wt, &mut self.acc);
            }
            for (yj, a) in y.iter_mut().zip(&self.acc) {
                *yj += a;
            }
        }
    }
}

/// Whether this CPU runs [`fused_chain_fma`] (FMA and AVX2).
fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `acc_j = x_k·w_kj + acc_j` over `k` with one rounding per step; `fma`: the CPU has
/// FMA and AVX2 ([`has_fma`]), so the loop can run as vector FMAs.
fn fused_chain(x: &[f32], wt: &[f32], acc: &mut [f32], fma: bool) {
    #[cfg(target_arch = "x86_64")]
    {
        if fma {
            // SAFETY: `fma` says the CPU has FMA and AVX2, all this function needs.
            #[allow(unsafe_code)]
            unsafe {
                return fused_chain_fma(x, wt, acc);
            }
        }
    }
    let _ = fma;
    chain(x, wt, acc, f32::mul_add);
}

/// [`fused_chain`] compiled for FMA, so the loop becomes vector FMAs.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma,avx2")]
fn fused_chain_fma(x: &[f32], wt: &[f32], acc: &mut [f32]) {
    chain(x, wt, acc, f32::mul_add);
}

/// `acc_j = (x_k·w_kj) + acc_j` over `k`, a rounding after the product and the sum.
fn plain_chain(x: &[f32], wt: &[f32], acc: &mut [f32]) {
    chain(x, wt, acc, |x, w, a| x * w + a);
}

#[inline(always)]
fn chain(x: &[f32], wt: &[f32], acc: &mut [f32], step: impl Fn(f32, f32, f32) -> f32) {
    let n = acc.len();
    for (&xk, row) in x.iter().zip(wt.chunks_exact(n)) {
        for (a, &w) in acc.iter_mut().zip(row) {
            *a = step(xk, w, *a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn products_are_those_of_sgemm_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // the policy's shapes, odd sizes, and depths across sgemm's 256-deep blocks
        for (n, k) in [
            (200, 81),
            (200, 50),
            (9, 50),
            (7, 3),
            (33, 256),
            (40, 257),
            (24, 600),
        ] {
            let w: Vec<f32> = (0..n * k).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let mut gemv = Gemv::new(&w, n, k);
            for _ in 0..3 {
                let x: Vec<f32> = (0..k).map(|_| rng.gen_range(-3.0..3.0)).collect();
                let y0: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
                let mut want = y0.clone();
                crate::lstm::gemm(1, n, k, &x, false, &w, true, 1.0, &mut want);
                let mut got = y0.clone();
                gemv.acc(&x, &mut got);
                let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "{n}×{k}: differs from sgemm");
            }
        }
    }

    #[test]
    fn both_arithmetics_are_what_they_claim() {
        // a sum that one rounding and two roundings give differently
        let (x, w) = ([1.0 + f32::EPSILON], [1.0 - f32::EPSILON]);
        let (mut fused, mut plain) = ([-1.0f32], [-1.0f32]);
        fused_chain(&x, &w, &mut fused, has_fma());
        let mut fused_scalar = [-1.0f32];
        fused_chain(&x, &w, &mut fused_scalar, false);
        assert_eq!(fused_scalar, fused);
        plain_chain(&x, &w, &mut plain);
        assert_eq!(plain[0], 0.0);
        assert_eq!(fused[0], -f32::EPSILON * f32::EPSILON);
    }
}
