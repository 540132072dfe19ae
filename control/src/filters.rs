/// First-order low-pass filter `g/(s+g)`, backward-Euler at period `T`.
#[derive(Debug, Clone, Copy)]
pub struct LowPass {
    g_t: f64,
    y: f64,
}

impl LowPass {
    /// A filter with cut-off `cutoff_rad_s` run every `period_s`, starting at `initial`.
    pub fn new(cutoff_rad_s: f64, period_s: f64, initial: f64) -> Self {
        Self {
            g_t: cutoff_rad_s * period_s,
            y: initial,
        }
    }

    /// Feeds `x[k]`, returns `y[k]`.
    pub fn update(&mut self, x: f64) -> f64 {
        self.y = (self.y + self.g_t * x) / (1.0 + self.g_t);
        self.y
    }

    /// The last output.
    pub fn value(&self) -> f64 {
        self.y
    }
}

/// Pseudo-derivative `g·s/(s+g)` (a differentiator behind a first-order low-pass),
/// backward-Euler at period `T`: the paper's velocity estimate.
#[derive(Debug, Clone, Copy)]
pub struct PseudoDerivative {
    cutoff_rad_s: f64,
    g_t: f64,
    last_x: Option<f64>,
    v: f64,
}

impl PseudoDerivative {
    /// A differentiator with cut-off `cutoff_rad_s` run every `period_s`.
    pub fn new(cutoff_rad_s: f64, period_s: f64) -> Self {
        Self {
            cutoff_rad_s,
            g_t: cutoff_rad_s * period_s,
            last_x: None,
            v: 0.0,
        }
    }

    /// Feeds `x[k]`, returns the velocity estimate `v[k]`. The first sample only
    /// primes the filter (no step from zero) and returns 0.
    pub fn update(&mut self, x: f64) -> f64 {
        let dx = self.last_x.map_or(0.0, |last| x - last);
        self.last_x = Some(x);
        self.v = (self.v + self.cutoff_rad_s * dx) / (1.0 + self.g_t);
        self.v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Steady-state amplitude and phase of a filter's response to a unit sine,
    /// fitted by projecting the last whole periods onto sin and cos.
    fn fit_sine(y: &[f64], w: f64, t: f64, from: usize) -> (f64, f64) {
        let (mut s, mut c) = (0.0, 0.0);
        for (k, &v) in y.iter().enumerate().skip(from) {
            let ph = w * k as f64 * t;
            s += v * ph.sin();
            c += v * ph.cos();
        }
        let n = (y.len() - from) as f64;
        let (a_s, a_c) = (2.0 * s / n, 2.0 * c / n);
        (a_s.hypot(a_c), a_c.atan2(a_s))
    }

    #[test]
    fn pseudo_derivative_of_a_sine_matches_the_closed_form() {
        // x = sin(ωt) through g·s/(s+g): amplitude ω·g/√(g²+ω²), phase π/2 − atan(ω/g).
        let (g, t) = (40.0, 1e-3);
        for f_hz in [0.5, 2.0, 5.0] {
            let w = 2.0 * PI * f_hz;
            let mut pd = PseudoDerivative::new(g, t);
            // 10 whole periods, fit over the last 5.
            let n = (10.0 / f_hz / t).round() as usize;
            let y: Vec<f64> = (0..n)
                .map(|k| pd.update((w * k as f64 * t).sin()))
                .collect();
            let (amp, phase) = fit_sine(&y, w, t, n / 2);
            let amp_ref = w * g / (g * g + w * w).sqrt();
            let phase_ref = PI / 2.0 - (w / g).atan();
            assert!(
                (amp / amp_ref - 1.0).abs() < 0.03,
                "f={f_hz}: amp {amp} vs {amp_ref}"
            );
            // Backward Euler adds about half a sample of lag: ωT/2 rad.
            assert!(
                (phase - phase_ref).abs() < w * t + 1e-3,
                "f={f_hz}: phase {phase} vs {phase_ref}"
            );
        }
    }

    #[test]
    fn pseudo_derivative_of_a_ramp_settles_on_the_slope() {
        let mut pd = PseudoDerivative::new(40.0, 1e-3);
        let mut v = 0.0;
        for k in 0..1000 {
            v = pd.update(0.7 * k as f64 * 1e-3);
        }
        // after 1 s = 40 time constants the error has decayed to e^-40·0.7
        approx::assert_relative_eq!(v, 0.7, max_relative = 1e-9);
    }

    #[test]
    fn low_pass_step_response_follows_the_exponential() {
        // unit step into g/(s+g): y(t) = 1 − e^{−gt}; backward Euler: 1 − (1+gT)^{−k}.
        let (g, t) = (40.0, 1e-3);
        let mut lp = LowPass::new(g, t, 0.0);
        for k in 1..=100 {
            let y = lp.update(1.0);
            let exact = 1.0 - (-g * k as f64 * t).exp();
            assert!((y - exact).abs() < 0.01, "k={k}: {y} vs {exact}");
        }
    }
}
