//! Nonlinear perturbation responses: the yaw-perturbation deviation metrics
//! of Eq. 7 and the fits that compare simulated responses with eigenvalues.

use std::f64::consts::{FRAC_PI_2, PI};

use serde::Serialize;

use crate::dynamics::frames::{dcm_from_quat, euler_321, quat_mul, rot_z};
use crate::dynamics::{normalize_quat, Inputs, Model, StateVec, QUAT, VEL};
use crate::integrate::{Dopri5, DopriSettings, IntegrateError};
use crate::trim::TrimPoint;

/// A sampled nonlinear response.
#[derive(Debug, Clone)]
pub struct Response {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// States at the sample times.
    pub x: Vec<StateVec>,
    /// Set if the integration stopped early.
    pub error: Option<IntegrateError>,
}

/// Simulate the model from `x0` with constant `inputs` to `t_end`, sampled
/// every `sample_dt` (dense output, so sampling does not shorten steps).
pub fn simulate_constant(
    model: &Model,
    x0: &StateVec,
    inputs: &Inputs,
    t_end: f64,
    sample_dt: f64,
    settings: DopriSettings,
) -> Response {
    let n = (t_end / sample_dt).round().max(1.0) as usize;
    let times = (0..=n).map(|k| (k as f64 * sample_dt).min(t_end));
    let mut out = Response {
        t: Vec::with_capacity(n + 1),
        x: Vec::with_capacity(n + 1),
        error: None,
    };
    let mut f = |_t: f64, x: &StateVec| model.rhs(x, inputs);
    let mut dp = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, *x0);
    let mut obs = |ts: f64, xs: &StateVec| {
        out.t.push(ts);
        out.x.push(*xs);
    };
    let r = dp.integrate_dense(
        &mut f,
        &mut t,
        &mut x,
        t_end,
        times,
        &mut normalize_quat,
        &mut obs,
    );
    out.error = r.err();
    out
}

/// Settings of the yaw-perturbation test (the paper's §5.2 values by
/// default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct YawPerturbation {
    /// Yaw perturbation Δψ, rad (0.05).
    pub delta_psi: f64,
    /// End time t_end, s (15).
    pub t_end: f64,
    /// Dormand–Prince relative tolerance (1e-8).
    pub rtol: f64,
    /// Dormand–Prince absolute tolerance (1e-10).
    pub atol: f64,
}

impl Default for YawPerturbation {
    fn default() -> Self {
        Self {
            delta_psi: 0.05,
            t_end: 15.0,
            rtol: 1e-8,
            atol: 1e-10,
        }
    }
}

/// Result of the yaw-perturbation test at one trim point (Eq. 7).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct YawDeviation {
    /// δψ = |ψ(t_end) − ψ_tr| / Δψ.
    pub delta_psi: f64,
    /// δφ = |φ(t_end) − φ_tr| / Δψ.
    pub delta_phi: f64,
    /// ψ(t_end) − ψ_tr (unwrapped), rad.
    pub psi_rel_rad: f64,
    /// φ(t_end) − φ_tr, rad.
    pub phi_rel_rad: f64,
    /// Time reached, s (t_end unless the run stopped).
    pub t_reached_s: f64,
    /// The run left the small-perturbation regime: the integration failed
    /// or the flight departed (airspeed outside 0.3–3 U or |α| > 80°; the
    /// run stops and the metrics are those at `t_reached_s`), or the
    /// attitude strayed more than 90° in roll or 180° in yaw from the trim
    /// (the run continues to t_end).
    pub diverged: bool,
    /// Why the run stopped early.
    pub reason: Option<String>,
}

/// The yaw-perturbed initial state: the attitude turned by Δψ about the NED
/// down axis through S, the NED velocity kept as trimmed (so the body sees
/// a sideslip change of about −Δψ·cos α), rates and position unchanged.
pub fn yaw_perturbed_state(x_trim: &StateVec, delta_psi: f64) -> StateVec {
    let mut x = *x_trim;
    let q = x_trim.fixed_rows::<4>(QUAT).into_owned();
    let c_tr = dcm_from_quat(&q);
    let v_n = c_tr * x_trim.fixed_rows::<3>(VEL).into_owned();
    let (s, c) = (0.5 * delta_psi).sin_cos();
    let q_yaw = nalgebra::Vector4::new(c, 0.0, 0.0, s);
    let q1 = quat_mul(&q_yaw, &q);
    x.fixed_rows_mut::<4>(QUAT).copy_from(&q1);
    let c1 = rot_z(delta_psi) * c_tr;
    x.fixed_rows_mut::<3>(VEL)
        .copy_from(&(c1.transpose() * v_n));
    x
}

fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - tau * ((a + std::f64::consts::PI) / tau).floor()
}

/// The yaw-perturbation deviation metrics (Eq. 7) at a trim point.
pub fn yaw_deviation(model: &Model, point: &TrimPoint, settings: &YawPerturbation) -> YawDeviation {
    yaw_deviation_state(
        model,
        &point.state(model),
        &point.controls.inputs(),
        settings,
    )
}

/// [`yaw_deviation`] from a trim state and its inputs.
pub fn yaw_deviation_state(
    model: &Model,
    x_trim: &StateVec,
    inputs: &Inputs,
    settings: &YawPerturbation,
) -> YawDeviation {
    let euler = |x: &StateVec| euler_321(&dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned()));
    let (phi_tr, _, psi_tr) = euler(x_trim);
    let speed_tr = x_trim.fixed_rows::<3>(VEL).norm();
    let mut x = yaw_perturbed_state(x_trim, settings.delta_psi);
    let mut dp = Dopri5::new(DopriSettings {
        rtol: settings.rtol,
        atol: settings.atol,
        ..DopriSettings::default()
    });
    let mut f = |_t: f64, x: &StateVec| model.rhs(x, inputs);
    let chunk = 0.1;
    let mut t = 0.0;
    let mut psi_prev = euler(&x).2;
    let mut psi_unwrapped = wrap(psi_prev - psi_tr);
    let mut reason: Option<String> = None;
    let mut excursion: Option<String> = None;
    let n = (settings.t_end / chunk).ceil().max(1.0) as usize;
    for k in 1..=n {
        let t1 = (k as f64 * chunk).min(settings.t_end);
        if let Err(e) = dp.advance(&mut f, &mut t, &mut x, t1, &mut normalize_quat) {
            reason = Some(e.to_string());
            break;
        }
        if !x.iter().all(|v| v.is_finite()) {
            reason = Some("non-finite state".into());
            break;
        }
        let (phi, _, psi) = euler(&x);
        psi_unwrapped += wrap(psi - psi_prev);
        psi_prev = psi;
        let v = x.fixed_rows::<3>(VEL);
        let sp = v.norm();
        let alpha = v.z.atan2(v.x);
        if !(0.3 * speed_tr..=3.0 * speed_tr).contains(&sp) || alpha.abs() > 1.4 {
            reason = Some(format!(
                "departed at t = {t:.2} s (airspeed {sp:.1} m/s, alpha {:.0} deg)",
                alpha.to_degrees()
            ));
            break;
        }
        let phi_rel = wrap(phi - phi_tr);
        if excursion.is_none() && (phi_rel.abs() > FRAC_PI_2 || psi_unwrapped.abs() > PI) {
            excursion = Some(format!(
                "attitude excursion at t = {t:.2} s (roll {:.0} deg, yaw {:.0} deg from trim)",
                phi_rel.to_degrees(),
                psi_unwrapped.to_degrees()
            ));
        }
    }
    let reason = reason.or(excursion);
    let (phi, _, _) = euler(&x);
    let phi_rel = wrap(phi - phi_tr);
    let dpsi = settings.delta_psi.abs().max(f64::MIN_POSITIVE);
    YawDeviation {
        delta_psi: psi_unwrapped.abs() / dpsi,
        delta_phi: phi_rel.abs() / dpsi,
        psi_rel_rad: psi_unwrapped,
        phi_rel_rad: phi_rel,
        t_reached_s: t,
        diverged: reason.is_some(),
        reason,
    }
}

/// Period and damping of a sampled damped oscillation
/// `y ≈ A e^{σt} cos(ω_d t + φ)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OscillationFit {
    /// Damped period from the zero crossings, s.
    pub period_s: f64,
    /// Growth rate σ from the successive-extremum ratios, 1/s.
    pub sigma: f64,
    /// Natural frequency √(σ² + ω_d²), rad/s.
    pub omega_n: f64,
    /// Damping ratio −σ/ω_n.
    pub zeta: f64,
    /// Zero crossings used.
    pub crossings: usize,
    /// Extrema used.
    pub extrema: usize,
}

/// Least-squares slope of `y` against `x`.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Fit period and damping: the period from the (linearly interpolated) zero
/// crossings, twice the least-squares slope of crossing time against
/// crossing index; σ from the least-squares slope of ln|extremum| against
/// extremum time (parabolic interpolation of each extremum between two
/// crossings). Needs ≥ 3 crossings; `None` otherwise.
pub fn fit_damped_oscillation(t: &[f64], y: &[f64]) -> Option<OscillationFit> {
    let n = t.len().min(y.len());
    let mut cross = Vec::new();
    let mut cross_idx = Vec::new();
    for k in 1..n {
        let (a, b) = (y[k - 1], y[k]);
        if (a < 0.0 && b >= 0.0) || (a > 0.0 && b <= 0.0) {
            let s = a / (a - b);
            cross.push(t[k - 1] + s * (t[k] - t[k - 1]));
            cross_idx.push(k);
        }
    }
    if cross.len() < 3 {
        return None;
    }
    let idx: Vec<f64> = (0..cross.len()).map(|i| i as f64).collect();
    let half = slope(&idx, &cross);
    let mut et = Vec::new();
    let mut ea = Vec::new();
    for w in cross_idx.windows(2) {
        let (k0, k1) = (w[0], w[1]);
        let mut km = k0;
        for k in k0..k1 {
            if y[k].abs() > y[km].abs() {
                km = k;
            }
        }
        let (tm, am) = if km > 0 && km + 1 < n {
            // Parabola through three samples (uniform spacing assumed).
            let (ym, y0, yp) = (y[km - 1], y[km], y[km + 1]);
            let den = ym - 2.0 * y0 + yp;
            let d = if den != 0.0 {
                0.5 * (ym - yp) / den
            } else {
                0.0
            };
            let d = d.clamp(-1.0, 1.0);
            let h = t[km + 1] - t[km];
            (t[km] + d * h, y0 - 0.25 * (ym - yp) * d)
        } else {
            (t[km], y[km])
        };
        if am.abs() > 0.0 {
            et.push(tm);
            ea.push(am.abs().ln());
        }
    }
    if et.len() < 2 {
        return None;
    }
    let sigma = slope(&et, &ea);
    let period = 2.0 * half;
    let wd = std::f64::consts::TAU / period;
    let wn = (sigma * sigma + wd * wd).sqrt();
    Some(OscillationFit {
        period_s: period,
        sigma,
        omega_n: wn,
        zeta: -sigma / wn,
        crossings: cross.len(),
        extrema: et.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_synthetic_damped_oscillation() {
        let (sigma, wd) = (-0.35, 2.7);
        let t: Vec<f64> = (0..8000).map(|k| k as f64 * 1e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 1e-3 * (sigma * t).exp() * (wd * t + 0.4).cos())
            .collect();
        let f = fit_damped_oscillation(&t, &y).unwrap();
        assert!(
            (f.period_s - std::f64::consts::TAU / wd).abs() < 1e-4,
            "{f:?}"
        );
        assert!((f.sigma - sigma).abs() < 1e-4, "{f:?}");
        assert!(fit_damped_oscillation(&t[..100], &y[..100]).is_none());
    }
}
