//! Tests of the stability module on the default aircraft: the classical
//! modes, eigenvalues against nonlinear simulation, growth of unstable
//! modes, the yaw-perturbation metrics and the maps.

use nalgebra::DMatrix;

use super::*;
use crate::aircraft::Aircraft;
use crate::dynamics::StateVec;
use crate::integrate::DopriSettings;
use crate::trim::{
    trim_pitch_plane, trim_two_angle, ConstraintSide, Controls, MorphConfig, MorphDof,
};

fn model() -> Model {
    Model::new(&Aircraft::default()).unwrap()
}

fn level_trim(m: &Model) -> TrimPoint {
    trim_pitch_plane(m, 25.0, 0.0, 0.0, None, &Default::default()).unwrap()
}

fn gamma03() -> MorphConfig {
    MorphConfig {
        gamma: 0.3,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    }
}

/// Two-angle trim at (α, β), reached by natural continuation in steps of
/// ≤ 0.05 rad from (0, 0): first along β, then along α.
fn two_angle(m: &Model, cfg: &MorphConfig, alpha: f64, beta: f64) -> TrimPoint {
    let mut guess: Option<Controls> = None;
    let mut path = Vec::new();
    let nb = (beta.abs() / 0.05).ceil().max(1.0) as usize;
    for k in 0..=nb {
        path.push((0.0, beta * k as f64 / nb as f64));
    }
    let na = (alpha.abs() / 0.05).ceil().max(1.0) as usize;
    for k in 1..=na {
        path.push((alpha * k as f64 / na as f64, beta));
    }
    let mut last = None;
    for (a, b) in path {
        let t = TrimTarget {
            speed: 25.0,
            alpha: a,
            beta: b,
            roll: 0.0,
        };
        let tp = trim_two_angle(m, &t, cfg, guess.as_ref(), &Default::default())
            .unwrap_or_else(|e| panic!("trim at ({a}, {b}): {e}"));
        guess = Some(tp.controls);
        last = Some(tp);
    }
    last.unwrap()
}

fn kinds(ms: &ModeSet) -> Vec<(ModeKind, bool)> {
    ms.modes.iter().map(|m| (m.kind, m.oscillatory)).collect()
}

fn classical() -> Vec<(ModeKind, bool)> {
    vec![
        (ModeKind::ShortPeriod, true),
        (ModeKind::Phugoid, true),
        (ModeKind::DutchRoll, true),
        (ModeKind::RollSubsidence, false),
        (ModeKind::Spiral, false),
    ]
}

#[test]
fn level_trim_has_the_five_classical_modes() {
    let m = model();
    let tp = level_trim(&m);
    let lin = linearize(&m, &tp);
    let ms = identify_modes(&lin).unwrap();
    assert_eq!(kinds(&ms), classical(), "{ms:#?}");
    assert!(ms.heading_coupling < 1e-9, "{}", ms.heading_coupling);
    // Symmetric flight: the axes decouple exactly.
    for md in &ms.modes {
        let lon = matches!(md.kind, ModeKind::ShortPeriod | ModeKind::Phugoid);
        let share = if lon {
            md.longitudinal_share
        } else {
            md.lateral_share
        };
        assert!(share > 1.0 - 1e-9, "{:?}: {share}", md.kind);
        assert!(md.residual < 1e-9 * ms.a_flight.norm(), "{md:?}");
        assert!(!md.coupled);
    }
    let sp = ms.find(ModeKind::ShortPeriod).unwrap();
    let ph = ms.find(ModeKind::Phugoid).unwrap();
    let dr = ms.find(ModeKind::DutchRoll).unwrap();
    let rs = ms.find(ModeKind::RollSubsidence).unwrap();
    let spiral = ms.find(ModeKind::Spiral).unwrap();
    assert!(sp.omega_n > 5.0 * ph.omega_n);
    assert!(rs.omega_n > 20.0 * spiral.omega_n);
    // Short period dominated by (α, q), phugoid by (V, γ), Dutch roll by
    // (β, r), roll by p, spiral by (μ, χ).
    let share = |md: &Mode, c: usize| md.shape[c].share;
    // (At 25 m/s and 8 kg the short period heaves: γ is a large part.)
    assert!(share(sp, Y_ALPHA) + share(sp, Y_Q) + share(sp, Y_GAMMA) > 0.95);
    assert!(sp.shape[Y_ALPHA].magnitude == 1.0 && share(sp, Y_V) < 0.01);
    assert!(share(ph, Y_V) + share(ph, Y_GAMMA) + share(ph, Y_Q) > 0.8);
    assert!(share(ph, Y_ALPHA) < 0.05);
    assert!(share(dr, Y_BETA) + share(dr, Y_R) > 0.5);
    assert!(share(rs, Y_P) + share(rs, Y_MU) > 0.9 && share(rs, Y_CHI) < 0.05);
    assert!(share(spiral, Y_MU) + share(spiral, Y_CHI) > 0.5);
    assert!(share(spiral, Y_BETA) < 0.05);
    // The 8 modes plus 4 zeros (heading, position) are the 12-state spectrum.
    let zeros = ms.spectrum_12.iter().filter(|z| z.norm() < 1e-6).count();
    assert_eq!(zeros, 4, "{:?}", ms.spectrum_12);
    for md in &ms.modes {
        let lam = md.eigenvalue();
        assert!(ms
            .spectrum_12
            .iter()
            .any(|z| (z - lam).norm() < 1e-6 * (1.0 + lam.norm())));
    }
    // Derived quantities.
    assert!((sp.zeta - (-sp.re / sp.omega_n)).abs() < 1e-15);
    assert!((dr.period_s.unwrap() - std::f64::consts::TAU / dr.im).abs() < 1e-12);
    assert!(dr.stable && dr.time_to_half_s.is_some() && dr.time_to_double_s.is_none());
    assert!(rs.period_s.is_none());
}

#[test]
fn two_angle_trim_with_dihedral_constraint_has_the_five_modes() {
    let m = model();
    let tp = two_angle(&m, &gamma03(), 0.1, 0.1);
    let ms = identify_modes(&linearize(&m, &tp)).unwrap();
    assert_eq!(kinds(&ms), classical(), "{ms:#?}");
    assert!(ms.heading_coupling < 1e-9);
    assert!(ms.all_stable(), "{ms:#?}");
    // Asymmetric flight couples the axes, but the fast modes stay clean.
    for k in [
        ModeKind::ShortPeriod,
        ModeKind::DutchRoll,
        ModeKind::RollSubsidence,
    ] {
        let md = ms.find(k).unwrap();
        let own = if k == ModeKind::ShortPeriod {
            md.longitudinal_share
        } else {
            md.lateral_share
        };
        assert!(own > 0.8, "{k:?} {own}");
    }
    let r = stability_report(&m, &tp);
    assert!(r.error.is_none() && r.all_stable);
    let text = r.to_string();
    for name in [
        "short period",
        "phugoid",
        "Dutch roll",
        "roll subsidence",
        "spiral",
    ] {
        assert!(text.contains(name), "{text}");
    }
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["modes"].as_array().unwrap().len(), 5);
    assert_eq!(json["modes"][2]["kind"], "dutch_roll");
}

#[test]
fn jacobian_is_insensitive_to_the_difference_step() {
    let m = model();
    let tp = level_trim(&m);
    let base = JacobianSteps::for_speed(25.0);
    let ev = |k: f64| {
        let lin = linearize_state(&m, &tp.state(&m), &tp.controls.inputs(), &base.scaled(k));
        identify_modes(&lin).unwrap()
    };
    let (a, b, c) = (ev(1.0), ev(0.1), ev(10.0));
    let mut worst = 0.0f64;
    for ((x, y), z) in a.modes.iter().zip(&b.modes).zip(&c.modes) {
        assert_eq!(x.kind, y.kind);
        assert_eq!(x.kind, z.kind);
        let l = x.eigenvalue();
        for o in [y, z] {
            worst = worst.max((l - o.eigenvalue()).norm() / l.norm());
        }
    }
    eprintln!("eigenvalues with steps x0.1 / x10: max relative change {worst:.1e}");
    assert!(worst < 1e-4, "{worst}");
}

/// Initial state exciting `mode` (real part of its eigenvector) so that
/// flight coordinate `coord` oscillates (or grows) with amplitude `amp`.
fn excite(lin: &Linearization, ms: &ModeSet, mode: &Mode, coord: usize, amp: f64) -> StateVec {
    let t = ms.transform.map(|v| C64::new(v, 0.0));
    let v = nalgebra::SVector::<C64, 9>::from_iterator(mode.eigenvector[..9].iter().copied());
    let y = t * v;
    let re: Vec<f64> = mode.eigenvector.iter().map(|z| z.re).collect();
    let dx = ErrVec::from_column_slice(&re);
    lin.state_of(&(dx * (amp / y[coord].norm())))
}

/// Deviation of flight coordinate `c` from trim along a response.
fn coord_history(resp: &Response, x_trim: &StateVec, c: usize) -> Vec<f64> {
    let y0 = flight_coordinates(x_trim)[c];
    resp.x
        .iter()
        .map(|x| flight_coordinates(x)[c] - y0)
        .collect()
}

fn tight() -> DopriSettings {
    DopriSettings::with_tolerances(1e-11, 1e-13)
}

#[test]
fn dutch_roll_period_and_damping_match_a_nonlinear_simulation() {
    let m = model();
    let tp = level_trim(&m);
    let lin = linearize(&m, &tp);
    let ms = identify_modes(&lin).unwrap();
    let dr = ms.dutch_roll().unwrap();
    let x0 = excite(&lin, &ms, dr, Y_BETA, 2e-3);
    let resp = simulate_constant(&m, &x0, &lin.inputs, 5.0, 1e-3, tight());
    assert!(resp.error.is_none());
    let beta = coord_history(&resp, &lin.x_trim, Y_BETA);
    let peak = beta.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(peak > 1e-3 && peak < 3e-3, "excitation {peak}");
    let fit = fit_damped_oscillation(&resp.t, &beta).unwrap();
    let (t_lin, z_lin) = (dr.period_s.unwrap(), dr.zeta);
    eprintln!(
        "Dutch roll: eigen T = {t_lin:.5} s, zeta = {z_lin:.5}; simulated T = {:.5} s, zeta = {:.5} ({} crossings)",
        fit.period_s, fit.zeta, fit.crossings
    );
    assert!(fit.crossings >= 8);
    assert!((fit.period_s / t_lin - 1.0).abs() < 0.01, "{fit:?}");
    assert!((fit.zeta / z_lin - 1.0).abs() < 0.03, "{fit:?}");
}

#[test]
fn phugoid_period_and_damping_match_a_nonlinear_simulation() {
    let m = model();
    let tp = level_trim(&m);
    let lin = linearize(&m, &tp);
    let ms = identify_modes(&lin).unwrap();
    let ph = ms.find(ModeKind::Phugoid).unwrap();
    let x0 = excite(&lin, &ms, ph, Y_V, 0.1);
    let resp = simulate_constant(&m, &x0, &lin.inputs, 70.0, 0.01, tight());
    assert!(resp.error.is_none());
    let v = coord_history(&resp, &lin.x_trim, Y_V);
    let fit = fit_damped_oscillation(&resp.t, &v).unwrap();
    let (t_lin, z_lin) = (ph.period_s.unwrap(), ph.zeta);
    eprintln!(
        "phugoid: eigen T = {t_lin:.4} s, zeta = {z_lin:.4}; simulated T = {:.4} s, zeta = {:.4} ({} crossings)",
        fit.period_s, fit.zeta, fit.crossings
    );
    assert!((fit.period_s / t_lin - 1.0).abs() < 0.02, "{fit:?}");
    assert!((fit.zeta / z_lin - 1.0).abs() < 0.05, "{fit:?}");
}

/// Modal coordinate `η(t) = uᵀ y₈(t)` (left eigenvector u of the 8-state
/// flight matrix) along a response.
fn modal_history(ms: &ModeSet, mode: &Mode, resp: &Response, x_trim: &StateVec) -> Vec<C64> {
    let keep: Vec<usize> = (0..9).filter(|&i| i != Y_CHI).collect();
    let a8 = DMatrix::from_fn(8, 8, |i, j| ms.a_flight[(keep[i], keep[j])]);
    let (u, _) = eigen::eigenvector(&a8.transpose(), mode.eigenvalue());
    let y0 = flight_coordinates(x_trim);
    resp.x
        .iter()
        .map(|x| {
            let y = flight_coordinates(x);
            keep.iter()
                .enumerate()
                .map(|(i, &k)| u[i] * (y[k] - y0[k]))
                .sum()
        })
        .collect()
}

/// Least-squares (σ, ω) of `η(t) ≈ η₀ e^{(σ + iω)t}` over the samples.
fn fit_exponential(t: &[f64], eta: &[C64]) -> (f64, f64) {
    let mut arg = Vec::with_capacity(eta.len());
    let mut prev = eta[0].arg();
    let mut acc = prev;
    for z in eta {
        let a = z.arg();
        let mut d = a - prev;
        while d > std::f64::consts::PI {
            d -= std::f64::consts::TAU;
        }
        while d < -std::f64::consts::PI {
            d += std::f64::consts::TAU;
        }
        acc += d;
        prev = a;
        arg.push(acc);
    }
    let ln: Vec<f64> = eta.iter().map(|z| z.norm().ln()).collect();
    let slope = |y: &[f64]| {
        let n = t.len() as f64;
        let mt = t.iter().sum::<f64>() / n;
        let my = y.iter().sum::<f64>() / n;
        let sxy: f64 = t.iter().zip(y).map(|(a, b)| (a - mt) * (b - my)).sum();
        let sxx: f64 = t.iter().map(|a| (a - mt) * (a - mt)).sum();
        sxy / sxx
    };
    (slope(&ln), slope(&arg).abs())
}

#[test]
fn short_period_matches_a_nonlinear_simulation() {
    // ζ ≈ 0.9: the response is gone within one period, so the period and
    // damping are fitted from the short-period modal coordinate of the
    // simulated nonlinear response instead of zero crossings.
    let m = model();
    let tp = level_trim(&m);
    let lin = linearize(&m, &tp);
    let ms = identify_modes(&lin).unwrap();
    let sp = ms.find(ModeKind::ShortPeriod).unwrap();
    let x0 = excite(&lin, &ms, sp, Y_ALPHA, 1e-5);
    let resp = simulate_constant(&m, &x0, &lin.inputs, 1.2, 1e-3, tight());
    assert!(resp.error.is_none());
    let eta = modal_history(&ms, sp, &resp, &lin.x_trim);
    let (sigma, wd) = fit_exponential(&resp.t, &eta);
    let period = std::f64::consts::TAU / wd;
    let zeta = -sigma / (sigma * sigma + wd * wd).sqrt();
    eprintln!(
        "short period: eigen T = {:.5} s, zeta = {:.5}; simulated T = {period:.5} s, zeta = {zeta:.5}",
        sp.period_s.unwrap(),
        sp.zeta
    );
    assert!((period / sp.period_s.unwrap() - 1.0).abs() < 0.01);
    assert!((zeta / sp.zeta - 1.0).abs() < 0.01);
    // And α itself follows: |α(t)| stays under the envelope amp·e^{σt} and
    // touches it (no other mode is excited to first order).
    let alpha = coord_history(&resp, &lin.x_trim, Y_ALPHA);
    let mut touch = 0.0f64;
    for (t, a) in resp.t.iter().zip(&alpha) {
        let env = 1e-5 * (sp.re * t).exp();
        assert!(a.abs() <= env * 1.001 + 1e-12, "t = {t}: {a} > {env}");
        touch = touch.max(a.abs() / env);
    }
    assert!(touch > 0.99, "{touch}");
}

#[test]
fn unstable_spiral_grows_at_the_eigenvalue_rate() {
    // Zero dihedral: the spiral mode is unstable (the paper's §5.2).
    let m = model();
    let tp = level_trim(&m);
    let lin = linearize(&m, &tp);
    let ms = identify_modes(&lin).unwrap();
    let sp = ms.find(ModeKind::Spiral).unwrap();
    assert!(!sp.stable && !sp.oscillatory, "{sp:?}");
    let x0 = excite(&lin, &ms, sp, Y_MU, 1e-3);
    let resp = simulate_constant(&m, &x0, &lin.inputs, 25.0, 0.05, tight());
    assert!(resp.error.is_none());
    // Bank angle: ln|μ| slope over 5..25 s.
    let mu = coord_history(&resp, &lin.x_trim, Y_MU);
    let k0 = 100;
    let ln: Vec<C64> = mu[k0..].iter().map(|v| C64::new(v.abs(), 0.0)).collect();
    let (rate, _) = fit_exponential(&resp.t[k0..], &ln);
    eprintln!(
        "spiral: eigen sigma = {:.5} 1/s, simulated growth {rate:.5} 1/s (bank {:.2e} -> {:.2e} rad)",
        sp.re,
        mu[0],
        mu[mu.len() - 1]
    );
    assert!((rate / sp.re - 1.0).abs() < 0.05);
    assert!(mu[mu.len() - 1].abs() > 5.0 * mu[0].abs());
}

#[test]
fn unstable_dutch_roll_at_negative_alpha_grows_at_the_eigenvalue_rate() {
    // The paper's Fig. 7: Γ = 0.3 rad inboard, Dutch roll unstable for α < 0.
    let m = model();
    let tp = two_angle(&m, &gamma03(), -0.2, 0.1);
    let lin = linearize(&m, &tp);
    let ms = identify_modes(&lin).unwrap();
    let dr = ms.dutch_roll().unwrap();
    assert!(!dr.stable, "{dr:?}");
    assert_eq!(ms.modes.iter().filter(|m| !m.stable).count(), 1, "{ms:#?}");
    let x0 = excite(&lin, &ms, dr, Y_BETA, 1e-4);
    let resp = simulate_constant(&m, &x0, &lin.inputs, 8.0, 1e-3, tight());
    assert!(resp.error.is_none());
    let beta = coord_history(&resp, &lin.x_trim, Y_BETA);
    let fit = fit_damped_oscillation(&resp.t, &beta).unwrap();
    eprintln!(
        "unstable Dutch roll: eigen sigma = {:.4} 1/s, T = {:.4} s; simulated sigma = {:.4} 1/s, T = {:.4} s",
        dr.re,
        dr.period_s.unwrap(),
        fit.sigma,
        fit.period_s
    );
    assert!((fit.sigma / dr.re - 1.0).abs() < 0.1, "{fit:?}");
    assert!((fit.period_s / dr.period_s.unwrap() - 1.0).abs() < 0.02);
    let end = beta[beta.len() - 500..]
        .iter()
        .fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(end > 5.0 * 1e-4, "departure {end}");
}

#[test]
fn a_stable_trim_point_stays_put_for_20_seconds() {
    let m = model();
    let tp = two_angle(&m, &gamma03(), 0.1, 0.1);
    assert!(stability_report(&m, &tp).all_stable);
    let x_tr = tp.state(&m);
    let resp = simulate_constant(
        &m,
        &x_tr,
        &tp.controls.inputs(),
        20.0,
        0.1,
        DopriSettings::with_tolerances(1e-10, 1e-12),
    );
    assert!(resp.error.is_none());
    assert!((resp.t[resp.t.len() - 1] - 20.0).abs() < 1e-12);
    let y0 = flight_coordinates(&x_tr);
    let mut worst = [0.0f64; 9];
    for x in &resp.x {
        let y = flight_coordinates(x);
        for i in 0..9 {
            worst[i] = worst[i].max((y[i] - y0[i]).abs());
        }
    }
    eprintln!("max deviation over 20 s: {worst:?}");
    assert!(worst[Y_V] < 1e-6, "{worst:?}");
    for c in [Y_ALPHA, Y_BETA, Y_P, Y_Q, Y_R, Y_MU, Y_GAMMA, Y_CHI] {
        assert!(worst[c] < 1e-7, "{}: {worst:?}", FLIGHT_COORDS[c]);
    }
}

#[test]
fn yaw_perturbation_is_a_sideslip_step_and_metrics_follow_dihedral() {
    let m = model();
    let level = level_trim(&m);
    let x0 = yaw_perturbed_state(&level.state(&m), 0.05);
    let (v_tr, v0) = (
        flight_coordinates(&level.state(&m)),
        flight_coordinates(&x0),
    );
    // Same NED velocity: airspeed and path kept, β steps by −Δψ.
    assert!((v0[Y_V] - v_tr[Y_V]).abs() < 1e-12);
    assert!((v0[Y_BETA] - (v_tr[Y_BETA] - 0.05)).abs() < 1e-3);
    assert!((v0[Y_CHI] - v_tr[Y_CHI]).abs() < 1e-12 && (v0[Y_GAMMA] - v_tr[Y_GAMMA]).abs() < 1e-12);
    let s = YawPerturbation::default();
    let d0 = yaw_deviation(&m, &level, &s);
    let stable = two_angle(&m, &gamma03(), 0.1, 0.1);
    let d3 = yaw_deviation(&m, &stable, &s);
    eprintln!("level Γ = 0: {d0:?}\nΓ = 0.3 (α, β) = (0.1, 0.1): {d3:?}");
    for d in [&d0, &d3] {
        assert!(!d.diverged && (d.t_reached_s - 15.0).abs() < 1e-9, "{d:?}");
        assert!(d.delta_psi.is_finite() && d.delta_phi.is_finite());
    }
    // Spiral unstable at Γ = 0: the bank grows; with Γ = 0.3 it decays.
    assert!(d0.delta_phi > 0.1, "{d0:?}");
    assert!(d3.delta_phi < 0.2 * d0.delta_phi, "{d3:?}");
    assert!(d3.delta_psi < d0.delta_psi);
}

#[test]
fn maps_over_a_small_trim_grid() {
    let m = model();
    let cfg = gamma03();
    let alphas = [-0.2, -0.1, 0.0, 0.1];
    let betas = [0.0, 0.1];
    let mut pts: Vec<MapPoint> = Vec::new();
    for &b in &betas {
        for &a in &alphas {
            pts.push((a, b, Some(two_angle(&m, &cfg, a, b))));
        }
    }
    pts.push((0.5, 0.1, None));
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let progress = |done: usize, total: usize| {
        assert!(done <= total);
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    };
    let cells = dutch_roll_map(&m, &pts, &progress);
    assert_eq!(cells.len(), pts.len());
    assert_eq!(calls.load(std::sync::atomic::Ordering::Relaxed), pts.len());
    for (c, p) in cells.iter().zip(&pts) {
        assert_eq!((c.alpha, c.beta), (p.0, p.1));
        if p.2.is_none() {
            assert!(!c.feasible && c.dutch_roll.is_none());
            continue;
        }
        let dr = c.dutch_roll.as_ref().expect("Dutch roll identified");
        // Fig. 7A: unstable at α = −0.2, stable for α ≥ 0.
        if c.alpha < -0.15 {
            assert!(!dr.stable && dr.zeta < 0.0, "{c:?}");
        }
        if c.alpha >= 0.0 {
            assert!(dr.stable && dr.zeta > 0.0, "{c:?}");
        }
    }
    let csv = dutch_roll_csv(&cells);
    assert_eq!(csv.lines().count(), pts.len() + 1);
    let dir = std::env::temp_dir().join(format!("morphwing-stability-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    plot_dutch_roll_map(&dir.join("dr.svg"), "Dutch roll, Γ = 0.3 inboard", &cells).unwrap();
    write_dutch_roll_csv(&dir.join("dr.csv"), &cells).unwrap();
    // Deviation map on a subset.
    let sub: Vec<MapPoint> = pts.iter().filter(|p| p.1 > 0.0).cloned().collect();
    let dev = deviation_map(&m, &sub, &YawPerturbation::default(), &|_, _| {});
    assert_eq!(dev.len(), sub.len());
    for c in &dev {
        match &c.deviation {
            Some(d) => assert!(d.delta_psi.is_finite() && d.delta_phi.is_finite()),
            None => assert!(c.alpha == 0.5),
        }
    }
    eprintln!("{}", deviation_csv(&dev));
    plot_deviation_maps(
        &dir.join("dpsi.svg"),
        &dir.join("dphi.svg"),
        "Γ = 0.3",
        &dev,
    )
    .unwrap();
    write_deviation_csv(&dir.join("dev.csv"), &dev).unwrap();
    assert!(std::fs::read_to_string(dir.join("dr.svg"))
        .unwrap()
        .contains("<svg"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_gives_an_error_not_a_panic() {
    let m = model();
    let mut tp = level_trim(&m);
    tp.controls.thrust = f64::NAN;
    let r = stability_report(&m, &tp);
    assert!(r.error.is_some() && r.modes.is_empty(), "{r:?}");
    assert!(r.to_string().contains("no modes"));
    let d = yaw_deviation(&m, &tp, &YawPerturbation::default());
    assert!(d.diverged, "{d:?}");
}
