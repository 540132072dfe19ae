use rustfft::{num_complex::Complex, FftPlanner};

/// Peak frequency \[Hz\] of a uniformly sampled signal: the paper's frequency label and
/// frequency command (the FFT peak of `θ_s1`).
///
/// The mean is removed, a Hann window applied, the signal zero-padded to at least four
/// times its length (a power of two), and the peak bin refined by fitting a parabola
/// through the log-magnitudes of the peak bin and its two neighbours (sub-bin
/// interpolation). Returns `None` for fewer than 8 samples, a non-positive sample rate,
/// a constant signal or non-finite values.
pub fn peak_frequency_hz(samples: &[f64], sample_rate_hz: f64) -> Option<f64> {
    let n = samples.len();
    if n < 8 || !(sample_rate_hz > 0.0) || samples.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mean = samples.iter().sum::<f64>() / n as f64;
    let len = (4 * n).next_power_of_two();
    let mut buf: Vec<Complex<f64>> = samples
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let hann = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
            Complex::new((x - mean) * hann, 0.0)
        })
        .chain(std::iter::repeat(Complex::new(0.0, 0.0)))
        .take(len)
        .collect();
    FftPlanner::new().plan_fft_forward(len).process(&mut buf);
    let mag: Vec<f64> = buf[..len / 2].iter().map(|c| c.norm()).collect();
    let (peak, &max) = mag
        .iter()
        .enumerate()
        .skip(1)
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if !(max > 0.0) {
        return None;
    }
    let offset = if peak + 1 < mag.len() {
        let (a, b, c) = (
            mag[peak - 1].max(1e-300).ln(),
            max.ln(),
            mag[peak + 1].max(1e-300).ln(),
        );
        let den = a - 2.0 * b + c;
        if den.abs() > 1e-12 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    } else {
        0.0
    };
    Some((peak as f64 + offset) * sample_rate_hz / len as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(f_hz: f64, rate: f64, seconds: f64, phase: f64) -> Vec<f64> {
        let n = (seconds * rate) as usize;
        (0..n)
            .map(|k| {
                0.3 + 0.2 * (2.0 * std::f64::consts::PI * f_hz * k as f64 / rate + phase).sin()
            })
            .collect()
    }

    #[test]
    fn finds_known_frequencies_between_bins() {
        // 15 s at 1 kHz: the raw bin spacing is 1/15 Hz = 0.067 Hz; the interpolated peak
        // must land within 0.005 Hz for the paper's demonstration frequencies.
        for f in [0.61, 0.85, 1.10, 1.22, 1.47, 1.59, 1.83, 2.17] {
            let est = peak_frequency_hz(&sine(f, 1000.0, 15.0, 0.3), 1000.0).expect("a peak");
            assert!((est - f).abs() < 0.005, "{f} Hz estimated as {est}");
        }
    }

    #[test]
    fn works_on_50_hz_policy_rate_and_with_a_harmonic() {
        let rate = 50.0;
        let s: Vec<f64> = (0..500)
            .map(|k| {
                let t = k as f64 / rate;
                (2.0 * std::f64::consts::PI * 1.3 * t).sin()
                    + 0.3 * (2.0 * std::f64::consts::PI * 3.9 * t).sin()
            })
            .collect();
        let est = peak_frequency_hz(&s, rate).expect("a peak");
        assert!((est - 1.3).abs() < 0.01, "{est}");
    }

    #[test]
    fn rejects_degenerate_input() {
        assert_eq!(peak_frequency_hz(&[1.0; 4], 1000.0), None);
        assert_eq!(peak_frequency_hz(&[2.0; 100], 1000.0), None);
        assert_eq!(peak_frequency_hz(&sine(1.0, 100.0, 2.0, 0.0), 0.0), None);
        let mut s = sine(1.0, 100.0, 2.0, 0.0);
        s[3] = f64::NAN;
        assert_eq!(peak_frequency_hz(&s, 100.0), None);
    }
}
