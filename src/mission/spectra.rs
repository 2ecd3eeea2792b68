//! Unsteadiness analysis (Pons & Cirak §6.2): amplitude spectra of the
//! lifting-surface tip effective angle of attack, mapped to reduced frequency
//! κ = bω/V with the min/max-airspeed bounds, and the share of content above
//! the quasisteady threshold κ = 0.01.
//!
//! Method: the history (uniformly sampled) has its mean removed, is
//! multiplied by a Hann window, and transformed (rustfft); the single-sided
//! amplitude is `A_k = 2|X_k| / Σ w_n` (a sinusoid of amplitude a gives a
//! peak of height a). With `b` the semichord and `V` the tip's in-plane
//! airspeed, `κ_lo = bω/max V` and `κ_hi = bω/min V` bound the true reduced
//! frequency of each bin; the verdict uses the conservative `κ_hi`.
//!
//! Verdict (ours; the paper gives numbers, not a rule): quasisteady when, on
//! every surface, the peak amplitude above the threshold is ≤ 0.5° and the
//! share of spectral power above it is ≤ 1 %. The share is a ratio: on a
//! surface whose angle barely moves (the tail in a pure yaw scroll) a
//! few thousandths of a degree of feedback activity make it ~100 %. Content
//! whose peak above the threshold is below [`SHARE_FLOOR`] (0.05°, a tenth
//! of the peak limit) is therefore quasisteady whatever its share.

use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;

/// The quasisteady threshold on κ.
pub const KAPPA_THRESHOLD: f64 = 0.01;
/// Verdict limit on the peak amplitude above the threshold, rad (0.5°).
pub const PEAK_LIMIT: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Verdict limit on the power share above the threshold.
pub const SHARE_LIMIT: f64 = 0.01;
/// Peak amplitude above the threshold below which the share is not judged,
/// rad (0.05°).
pub const SHARE_FLOOR: f64 = 0.05 * std::f64::consts::PI / 180.0;

/// Spectrum of one surface's tip angle of attack.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurfaceSpectrum {
    /// Surface name.
    pub surface: String,
    /// Angular frequency of each bin, rad/s.
    #[serde(skip)]
    pub omega: Vec<f64>,
    /// Single-sided amplitude, rad.
    #[serde(skip)]
    pub amplitude: Vec<f64>,
    /// κ at each bin with max V (lower bound).
    #[serde(skip)]
    pub kappa_lo: Vec<f64>,
    /// κ at each bin with min V (upper bound).
    #[serde(skip)]
    pub kappa_hi: Vec<f64>,
    /// Min and max tip airspeed, m/s.
    pub speed_range: (f64, f64),
    /// Share of spectral power above κ = 0.01 (upper-bound κ).
    pub share_above: f64,
    /// Peak amplitude above κ = 0.01 (upper-bound κ), rad.
    pub peak_above: f64,
    /// Amplitude at the target forcing frequency, rad (if a period is known).
    pub target_peak: Option<f64>,
    /// (peak above / target peak)² — the paper's "power factor".
    pub power_factor: Option<f64>,
    /// Peak-to-peak range of the history, rad.
    pub range: f64,
}

impl SurfaceSpectrum {
    /// Quasisteady by our verdict rule.
    pub fn quasisteady(&self) -> bool {
        self.peak_above <= PEAK_LIMIT
            && (self.share_above <= SHARE_LIMIT || self.peak_above <= SHARE_FLOOR)
    }
}

/// Analyse one uniformly sampled history `alpha` (rad) with tip speeds
/// `speed` (m/s), sample period `dt`, semichord `b`, and an optional target
/// period.
pub fn analyse(
    surface: &str,
    alpha: &[f64],
    speed: &[f64],
    dt: f64,
    b: f64,
    period: Option<f64>,
) -> SurfaceSpectrum {
    let n = alpha.len();
    let (vmin, vmax) = speed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let range = alpha.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - alpha.iter().cloned().fold(f64::INFINITY, f64::min);
    if n < 4 || vmin.is_nan() || vmin <= 0.0 {
        return SurfaceSpectrum {
            surface: surface.into(),
            omega: vec![],
            amplitude: vec![],
            kappa_lo: vec![],
            kappa_hi: vec![],
            speed_range: (vmin, vmax),
            share_above: 0.0,
            peak_above: 0.0,
            target_peak: None,
            power_factor: None,
            range: if range.is_finite() { range } else { 0.0 },
        };
    }
    let mean = alpha.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n)
        .map(|i| 0.5 * (1.0 - (std::f64::consts::TAU * i as f64 / (n - 1) as f64).cos()))
        .collect();
    let wsum: f64 = w.iter().sum();
    let mut buf: Vec<Complex<f64>> = alpha
        .iter()
        .zip(&w)
        .map(|(a, wi)| Complex::new((a - mean) * wi, 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let half = n / 2;
    let df = 1.0 / (n as f64 * dt);
    let omega: Vec<f64> = (1..=half)
        .map(|k| std::f64::consts::TAU * k as f64 * df)
        .collect();
    let amplitude: Vec<f64> = (1..=half).map(|k| 2.0 * buf[k].norm() / wsum).collect();
    let kappa_lo: Vec<f64> = omega.iter().map(|o| b * o / vmax).collect();
    let kappa_hi: Vec<f64> = omega.iter().map(|o| b * o / vmin).collect();
    let total: f64 = amplitude.iter().map(|a| a * a).sum();
    let mut above = 0.0;
    let mut peak_above: f64 = 0.0;
    for (a, k) in amplitude.iter().zip(&kappa_hi) {
        if *k > KAPPA_THRESHOLD {
            above += a * a;
            peak_above = peak_above.max(*a);
        }
    }
    let target_peak = period.map(|p| {
        let w0 = std::f64::consts::TAU / p;
        // Largest amplitude within ±1 bin of the forcing frequency.
        let k0 = ((w0 / (std::f64::consts::TAU * df)).round() as isize - 1).max(1) as usize;
        (k0..=k0 + 2)
            .filter(|k| *k <= half)
            .map(|k| amplitude[k - 1])
            .fold(0.0, f64::max)
    });
    let power_factor = target_peak
        .filter(|t| *t > 0.0)
        .map(|t| (peak_above / t).powi(2));
    SurfaceSpectrum {
        surface: surface.into(),
        omega,
        amplitude,
        kappa_lo,
        kappa_hi,
        speed_range: (vmin, vmax),
        share_above: if total > 0.0 { above / total } else { 0.0 },
        peak_above,
        target_peak,
        power_factor,
        range,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pure sinusoid's spectral peak sits at the right κ with the right
    /// amplitude.
    #[test]
    fn sinusoid_gives_the_right_kappa_and_amplitude() {
        let (dt, n) = (0.02, 5000); // 100 s
        let f = 0.5; // Hz → ω = π rad/s
        let amp = 0.03;
        let alpha: Vec<f64> = (0..n)
            .map(|i| 0.1 + amp * (std::f64::consts::TAU * f * i as f64 * dt).sin())
            .collect();
        let speed = vec![20.0; n];
        let b = 0.075;
        let s = analyse("t", &alpha, &speed, dt, b, Some(1.0 / f));
        let (k, a) =
            s.amplitude.iter().enumerate().fold(
                (0, 0.0),
                |(bk, ba), (k, a)| if *a > ba { (k, *a) } else { (bk, ba) },
            );
        let kappa_expected = b * std::f64::consts::TAU * f / 20.0;
        assert!(
            (s.kappa_hi[k] - kappa_expected).abs() < 0.01 * kappa_expected,
            "{} vs {kappa_expected}",
            s.kappa_hi[k]
        );
        assert!((a - amp).abs() < 0.02 * amp, "amplitude {a}");
        // κ = 0.0118 > 0.01: the whole signal is above the threshold.
        assert!(s.share_above > 0.99 && !s.quasisteady());
        // Slow the same sinusoid down five times: now quasisteady.
        let slow: Vec<f64> = (0..n)
            .map(|i| 0.1 + amp * (std::f64::consts::TAU * f / 5.0 * i as f64 * dt).sin())
            .collect();
        let s = analyse("t", &slow, &speed, dt, b, Some(5.0 / f));
        assert!(
            s.share_above < 1e-3 && s.quasisteady(),
            "{:?}",
            (s.share_above, s.peak_above)
        );
        // A near-still surface with 0.02° of fast jitter: all of its power
        // is above the threshold, but far below the floor: quasisteady.
        // The same jitter at 0.2° is not.
        for (jitter_deg, expect) in [(0.02, true), (0.2, false)] {
            let j = f64::to_radians(jitter_deg);
            let still: Vec<f64> = (0..n)
                .map(|i| 0.1 + j * (std::f64::consts::TAU * f * i as f64 * dt).sin())
                .collect();
            let s = analyse("t", &still, &speed, dt, b, None);
            assert!(s.share_above > 0.99);
            assert_eq!(s.quasisteady(), expect, "{jitter_deg}°: {:?}", s.peak_above);
        }
    }

    #[test]
    fn speed_bounds_order_kappa() {
        let alpha: Vec<f64> = (0..256).map(|i| (i as f64 * 0.3).sin()).collect();
        let speed: Vec<f64> = (0..256).map(|i| 20.0 + (i % 7) as f64).collect();
        let s = analyse("t", &alpha, &speed, 0.02, 0.075, None);
        assert_eq!(s.speed_range, (20.0, 26.0));
        assert!(s.kappa_lo.iter().zip(&s.kappa_hi).all(|(a, b)| a < b));
    }
}
