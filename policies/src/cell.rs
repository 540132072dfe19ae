//! The LSTM cell's element-wise work, forward and backward, vectorised over the hidden
//! units with `pulp` (AVX2 + FMA on x86-64, NEON on aarch64, scalar elsewhere, chosen
//! at run time).
//!
//! Gate order is PyTorch's, i, f, g, o; `z` holds one row's `4H` pre-activations:
//!
//! ```text
//! i, f, o = σ(z_i, z_f, z_o)   g = tanh(z_g)   c = f ⊙ c + i ⊙ g   h = o ⊙ tanh(c)
//! ```
//!
//! `tanh` is a rational approximation (odd degree-13 numerator over even degree-6
//! denominator, the form and coefficients Eigen uses for float `tanh`), clamped where
//! it saturates; `σ(x) = (1 + tanh(x/2)) / 2`. No `exp`, so it vectorises; the error
//! against `f64` is below 5e-7, a few ulp (tested). The training op and step-by-step inference
//! share these functions, so both compute the same cell.

use pulp::Simd;

/// Where the approximation saturates: `tanh(±7.905…)` rounds to ±1 in `f32`.
const TANH_CLAMP: f32 = 7.905_311;
const ALPHA: [f32; 7] = [
    4.893_524_6e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_672e-11,
    2.000_188e-13,
    -2.760_768_5e-16,
];
const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347e-4, 1.198_258_4e-6];

#[inline(always)]
fn tanh_v<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    let x = s.min_f32s(
        s.max_f32s(x, s.splat_f32s(-TANH_CLAMP)),
        s.splat_f32s(TANH_CLAMP),
    );
    let x2 = s.mul_f32s(x, x);
    let mut p = s.splat_f32s(ALPHA[6]);
    for &a in ALPHA[..6].iter().rev() {
        p = s.mul_add_e_f32s(p, x2, s.splat_f32s(a));
    }
    let mut q = s.splat_f32s(BETA[3]);
    for &b in BETA[..3].iter().rev() {
        q = s.mul_add_e_f32s(q, x2, s.splat_f32s(b));
    }
    s.div_f32s(s.mul_f32s(x, p), q)
}

#[inline(always)]
fn sigmoid_v<S: Simd>(s: S, x: S::f32s) -> S::f32s {
    let half = s.splat_f32s(0.5);
    s.mul_add_e_f32s(tanh_v(s, s.mul_f32s(x, half)), half, half)
}

/// `tanh x` of this module's approximation, one value.
#[cfg(test)]
fn tanh(x: f32) -> f32 {
    tanh_v(pulp::Scalar::new(), x)
}

/// `σ(x)` of this module's approximation, one value.
#[cfg(test)]
fn sigmoid(x: f32) -> f32 {
    sigmoid_v(pulp::Scalar::new(), x)
}

/// Runs `body(simd, lo, hi)` over `0..n` in blocks of the SIMD width; the last block may
/// be partial (`hi − lo` < lanes), which `load`/`store` below handle.
#[inline(always)]
fn blocks<S: Simd>(s: S, n: usize, mut body: impl FnMut(S, usize, usize)) {
    let lanes = S::F32_LANES;
    let mut lo = 0;
    while lo < n {
        let hi = n.min(lo + lanes);
        body(s, lo, hi);
        lo = hi;
    }
}

#[inline(always)]
fn load<S: Simd>(s: S, v: &[f32], at: usize, (lo, hi): (usize, usize)) -> S::f32s {
    let v = &v[at + lo..at + hi];
    match S::as_simd_f32s(v) {
        // a whole block: a plain load (pulp's masked load is an out-of-line call)
        (&[x], []) => x,
        _ => s.partial_load_f32s(v),
    }
}

#[inline(always)]
fn store<S: Simd>(s: S, v: &mut [f32], at: usize, (lo, hi): (usize, usize), x: S::f32s) {
    let v = &mut v[at + lo..at + hi];
    match S::as_mut_simd_f32s(v) {
        ([slot], []) => *slot = x,
        _ => s.partial_store_f32s(v, x),
    }
}

/// One row forward: activates the gates in `z` (4H, in place) and advances `c` and `h`
/// (H each).
pub(crate) fn forward(z: &mut [f32], c: &mut [f32], h: &mut [f32]) {
    struct Op<'a>(&'a mut [f32], &'a mut [f32], &'a mut [f32]);
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) {
            let Op(z, c, h) = self;
            let hd = c.len();
            assert!(
                z.len() == 4 * hd && h.len() == hd,
                "cell: 4H gates, H units"
            );
            blocks(s, hd, |s, lo, hi| {
                let b = (lo, hi);
                let i = sigmoid_v(s, load(s, z, 0, b));
                let f = sigmoid_v(s, load(s, z, hd, b));
                let g = tanh_v(s, load(s, z, 2 * hd, b));
                let o = sigmoid_v(s, load(s, z, 3 * hd, b));
                let cn = s.mul_add_e_f32s(f, load(s, c, 0, b), s.mul_f32s(i, g));
                store(s, c, 0, b, cn);
                store(s, h, 0, b, s.mul_f32s(o, tanh_v(s, cn)));
                for (k, v) in [i, f, g, o].into_iter().enumerate() {
                    store(s, z, k * hd, b, v);
                }
            });
        }
    }
    pulp::Arch::new().dispatch(Op(z, c, h));
}

/// One row backward through one step. In: the activated gates `a` (4H), the cell
/// state `c` and the previous one `c_prev` (H; zeros at the first step), `∂L/∂h` of
/// this step from above (`grad_h`) and from the next step (`dh_next`), and
/// `dc_next = ∂L/∂c` from the next step. Out: `a` becomes `∂L/∂z` (4H) and `dc_next`
/// becomes `∂L/∂c_{t−1}`.
pub(crate) fn backward(
    a: &mut [f32],
    (c, c_prev): (&[f32], &[f32]),
    (grad_h, dh_next): (&[f32], &[f32]),
    dc_next: &mut [f32],
) {
    struct Op<'a> {
        a: &'a mut [f32],
        c: &'a [f32],
        c_prev: &'a [f32],
        grad_h: &'a [f32],
        dh_next: &'a [f32],
        dc_next: &'a mut [f32],
    }
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, s: S) {
            let Op {
                a,
                c,
                c_prev,
                grad_h,
                dh_next,
                dc_next,
            } = self;
            let hd = c.len();
            assert!(
                a.len() == 4 * hd && [c_prev, grad_h, dh_next].iter().all(|v| v.len() == hd),
                "cell backward: 4H gates, H units"
            );
            let one = s.splat_f32s(1.0);
            blocks(s, hd, |s, lo, hi| {
                let b = (lo, hi);
                let (i, f) = (load(s, a, 0, b), load(s, a, hd, b));
                let (g, o) = (load(s, a, 2 * hd, b), load(s, a, 3 * hd, b));
                let tc = tanh_v(s, load(s, c, 0, b));
                let dh = s.add_f32s(load(s, grad_h, 0, b), load(s, dh_next, 0, b));
                // dc = dh·o·(1 − tanh²c) + dc_next
                let dtc = s.sub_f32s(one, s.mul_f32s(tc, tc));
                let dc = s.mul_add_e_f32s(s.mul_f32s(dh, o), dtc, load(s, dc_next, 0, b));
                let di = s.mul_f32s(s.mul_f32s(dc, g), s.mul_f32s(i, s.sub_f32s(one, i)));
                let df = s.mul_f32s(
                    s.mul_f32s(dc, load(s, c_prev, 0, b)),
                    s.mul_f32s(f, s.sub_f32s(one, f)),
                );
                let dg = s.mul_f32s(s.mul_f32s(dc, i), s.sub_f32s(one, s.mul_f32s(g, g)));
                let dout = s.mul_f32s(s.mul_f32s(dh, tc), s.mul_f32s(o, s.sub_f32s(one, o)));
                for (k, v) in [di, df, dg, dout].into_iter().enumerate() {
                    store(s, a, k * hd, b, v);
                }
                store(s, dc_next, 0, b, s.mul_f32s(dc, f));
            });
        }
    }
    pulp::Arch::new().dispatch(Op {
        a,
        c,
        c_prev,
        grad_h,
        dh_next,
        dc_next,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_and_sigmoid_are_within_5e_7_of_f64_everywhere() {
        let mut worst = (0.0f64, 0.0f64);
        let mut x = -20.0f64;
        while x <= 20.0 {
            let xf = x as f32;
            let t = (tanh(xf) as f64 - (xf as f64).tanh()).abs();
            let sg = (sigmoid(xf) as f64 - 1.0 / (1.0 + (-(xf as f64)).exp())).abs();
            worst = (worst.0.max(t), worst.1.max(sg));
            x += 1.0e-3;
        }
        assert!(worst.0 < 5e-7, "tanh error {:e}", worst.0);
        assert!(worst.1 < 5e-7, "sigmoid error {:e}", worst.1);
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!((tanh(50.0), tanh(-50.0)), (1.0, -1.0));
        // odd symmetry, exactly: the clamp and the polynomials are symmetric
        for x in [0.1f32, 0.7, 2.5, 6.0] {
            assert_eq!(tanh(-x), -tanh(x));
        }
    }

    /// The cell written out one unit at a time in `f64`.
    fn reference_step(z: &[f32], c: &[f32]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let hd = c.len();
        let sig = |x: f32| 1.0 / (1.0 + (-(x as f64)).exp());
        let (mut gates, mut cn, mut h) = (vec![0.0; 4 * hd], vec![0.0; hd], vec![0.0; hd]);
        for j in 0..hd {
            let (i, f) = (sig(z[j]), sig(z[hd + j]));
            let (g, o) = ((z[2 * hd + j] as f64).tanh(), sig(z[3 * hd + j]));
            cn[j] = f * c[j] as f64 + i * g;
            h[j] = o * cn[j].tanh();
            for (k, v) in [i, f, g, o].into_iter().enumerate() {
                gates[k * hd + j] = v;
            }
        }
        (gates, cn, h)
    }

    #[test]
    fn the_vectorised_cell_matches_the_equations_for_widths_that_are_not_a_multiple_of_the_lanes() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for hd in [1, 5, 8, 13, 50, 64] {
            let z0: Vec<f32> = (0..4 * hd).map(|_| rng.gen_range(-4.0..4.0)).collect();
            let c0: Vec<f32> = (0..hd).map(|_| rng.gen_range(-2.0..2.0)).collect();
            let (gates, cn, hn) = reference_step(&z0, &c0);
            let (mut z, mut c, mut h) = (z0.clone(), c0.clone(), vec![0.0; hd]);
            forward(&mut z, &mut c, &mut h);
            let close =
                |a: &[f32], b: &[f64]| a.iter().zip(b).all(|(x, y)| (*x as f64 - y).abs() < 1e-6);
            assert!(close(&z, &gates), "gates, H = {hd}");
            assert!(close(&c, &cn) && close(&h, &hn), "state, H = {hd}");

            // backward against central differences of L = Σ wh·h + Σ wc·c
            let wh: Vec<f32> = (0..hd).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let wc: Vec<f32> = (0..hd).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let (mut dz, mut dc) = (z.clone(), wc.clone());
            backward(&mut dz, (&c, &c0), (&wh, &vec![0.0; hd]), &mut dc);
            let loss = |z: &[f32], c: &[f32]| {
                let (_, cn, hn) = reference_step(z, c);
                (0..hd)
                    .map(|j| wh[j] as f64 * hn[j] + wc[j] as f64 * cn[j])
                    .sum::<f64>()
            };
            // the central difference of `f` in coordinate `k` of `v`
            let central = |v: &[f32], k: usize, f: &dyn Fn(&[f32]) -> f64| {
                let eps = 1e-3f32;
                let (mut up, mut dn) = (v.to_vec(), v.to_vec());
                up[k] += eps;
                dn[k] -= eps;
                (f(&up) - f(&dn)) / (2.0 * eps as f64)
            };
            for k in 0..4 * hd {
                let num = central(&z0, k, &|z| loss(z, &c0));
                assert!(
                    (dz[k] as f64 - num).abs() < 1e-3,
                    "∂L/∂z[{k}], H = {hd}: {} vs {num}",
                    dz[k]
                );
            }
            for j in 0..hd {
                let num = central(&c0, j, &|c| loss(&z0, c));
                assert!(
                    (dc[j] as f64 - num).abs() < 1e-3,
                    "∂L/∂c_prev[{j}], H = {hd}"
                );
            }
        }
    }
}
