//! Tests of the integrators. Convergence numbers are printed with
//! `cargo test --lib integrate -- --nocapture`.

use super::*;
use nalgebra::{SVector, UnitQuaternion, Vector3};
use std::cell::Cell;

type V1 = SVector<f64, 1>;
type V2 = SVector<f64, 2>;
type V4 = SVector<f64, 4>;
type V7 = SVector<f64, 7>;

fn noop<const N: usize>() -> impl FnMut(&mut SVector<f64, N>) {
    |_x: &mut SVector<f64, N>| {}
}

/// Harmonic oscillator x'' = -x, x(0) = 1, x'(0) = 0.
fn osc(_t: f64, x: &V2) -> V2 {
    V2::new(x[1], -x[0])
}

fn osc_exact(t: f64) -> V2 {
    V2::new(t.cos(), -t.sin())
}

fn rk4_error_decay(h: f64) -> f64 {
    let mut f = |_t: f64, x: &V1| -x;
    let (mut t, mut x) = (0.0, V1::new(1.0));
    Rk4::new(h)
        .advance(&mut f, &mut t, &mut x, 2.0, &mut noop())
        .unwrap();
    assert_eq!(t, 2.0);
    (x[0] - (-2.0f64).exp()).abs()
}

fn rk4_error_osc(h: f64) -> f64 {
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    Rk4::new(h)
        .advance(&mut osc, &mut t, &mut x, 10.0, &mut noop())
        .unwrap();
    (x - osc_exact(10.0)).amax()
}

#[test]
fn rk4_global_order_4_on_decay() {
    let e: Vec<f64> = [0.1, 0.05, 0.025, 0.0125]
        .iter()
        .map(|&h| rk4_error_decay(h))
        .collect();
    for w in e.windows(2) {
        let ratio = w[0] / w[1];
        eprintln!(
            "rk4 decay: err {:.3e} -> {:.3e}, ratio {ratio:.2}",
            w[0], w[1]
        );
        assert!((14.5..17.5).contains(&ratio), "ratio {ratio}");
    }
}

#[test]
fn rk4_global_order_4_on_oscillator() {
    let e: Vec<f64> = [0.1, 0.05, 0.025]
        .iter()
        .map(|&h| rk4_error_osc(h))
        .collect();
    for w in e.windows(2) {
        let ratio = w[0] / w[1];
        eprintln!(
            "rk4 oscillator: err {:.3e} -> {:.3e}, ratio {ratio:.2}",
            w[0], w[1]
        );
        assert!((14.5..17.5).contains(&ratio), "ratio {ratio}");
    }
}

#[test]
fn rk4_lands_exactly_and_projects_every_step() {
    let mut f = |_t: f64, x: &V1| -x;
    for (h, t_end, expect_steps) in [
        (0.3, 1.0, 4),           // 0.3, 0.6, 0.9, then a 0.1 step
        (0.1, 1.0, 10),          // 10·0.1 ≠ 1.0 in floating point, still 10 steps
        (0.1, 1.0 + 1e-12, 10),  // remainder < 1e-9·h: last step stretched, no sliver
        (0.1, 1.0 + 1e-8, 11),   // genuine short last step
        (0.25, 0.25 * 1e-10, 0), // remainder < 1e-9·h from the start
    ] {
        let (mut t, mut x) = (0.0, V1::new(1.0));
        let mut calls = 0;
        let stats = Rk4::new(h)
            .advance(&mut f, &mut t, &mut x, t_end, &mut |_x: &mut V1| calls += 1)
            .unwrap();
        assert_eq!(t, t_end);
        assert_eq!(stats.steps, expect_steps, "h {h} t_end {t_end}");
        assert_eq!(calls, stats.steps);
        assert_eq!(stats.rhs_evals, 4 * stats.steps);
        if expect_steps > 0 {
            assert!((x[0] - (-t_end).exp()).abs() < 1e-4);
        }
    }
}

#[test]
fn rk4_projection_is_applied() {
    // Rotation in the plane with a projection back onto the unit circle.
    let mut f = |_t: f64, x: &V2| V2::new(-x[1], x[0]);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    Rk4::new(0.5)
        .advance(&mut f, &mut t, &mut x, 100.0, &mut |x: &mut V2| {
            x.normalize_mut();
        })
        .unwrap();
    assert!((x.norm() - 1.0).abs() < 1e-15);
}

#[test]
fn rk4_reports_non_finite_with_time() {
    let mut f = |t: f64, x: &V1| if t > 1.0 { V1::new(f64::NAN) } else { -x };
    let (mut t, mut x) = (0.0, V1::new(1.0));
    let err = Rk4::new(0.3)
        .advance(&mut f, &mut t, &mut x, 2.0, &mut noop())
        .unwrap_err();
    let IntegrateError::NonFinite { t: te } = err else {
        panic!("{err:?}")
    };
    assert_eq!(te, t);
    assert!(te <= 1.0 && te + 0.3 > 1.0, "t = {te}");
    assert!(x[0].is_finite());
    // A non-finite initial state is reported at once.
    let (mut t, mut x) = (0.5, V1::new(f64::INFINITY));
    let err = Rk4::new(0.3)
        .advance(&mut f, &mut t, &mut x, 2.0, &mut noop())
        .unwrap_err();
    assert_eq!(err, IntegrateError::NonFinite { t: 0.5 });
    // A projection producing NaN is reported, state left at the step start.
    let (mut t, mut x) = (0.0, V1::new(1.0));
    let mut n = 0;
    let mut bad = |x: &mut V1| {
        n += 1;
        if n == 3 {
            x[0] = f64::NAN
        }
    };
    let err = Rk4::new(0.25)
        .advance(&mut f, &mut t, &mut x, 2.0, &mut bad)
        .unwrap_err();
    assert_eq!(err, IntegrateError::NonFinite { t: 0.5 });
    assert_eq!(t, 0.5);
    assert!(x[0].is_finite());
}

#[test]
fn rk4_step_too_small() {
    let mut f = |_t: f64, x: &V1| -x;
    let (mut t, mut x) = (1e10, V1::new(1.0));
    let err = Rk4::new(1e-7)
        .advance(&mut f, &mut t, &mut x, 1e10 + 1.0, &mut noop())
        .unwrap_err();
    assert!(
        matches!(err, IntegrateError::StepTooSmall { .. }),
        "{err:?}"
    );
}

// ---------------------------------------------------------------- DOPRI5

/// Global error of the bare fixed-step DP5 step on the oscillator at t = 10.
fn dp5_fixed_error(h: f64) -> f64 {
    let n = (10.0 / h).round() as usize;
    let mut x = V2::new(1.0, 0.0);
    let mut f = osc;
    for k in 0..n {
        x = dopri5_step(&mut f, k as f64 * h, &x, h).0;
    }
    (x - osc_exact(n as f64 * h)).amax()
}

#[test]
fn dp5_fixed_step_global_order_5() {
    let e: Vec<f64> = [0.4, 0.2, 0.1]
        .iter()
        .map(|&h| dp5_fixed_error(h))
        .collect();
    for w in e.windows(2) {
        let ratio = w[0] / w[1];
        eprintln!(
            "dp5 fixed h oscillator: err {:.3e} -> {:.3e}, ratio {ratio:.2} (2^5 = 32)",
            w[0], w[1]
        );
        assert!((28.0..36.0).contains(&ratio), "ratio {ratio}");
    }
}

#[test]
fn dp5_error_estimate_is_order_5_locally() {
    // The embedded estimate of one step scales like h^5 (4th-order pair).
    let est = |h: f64| dopri5_step(&mut |_t: f64, x: &V1| -x, 0.0, &V1::new(1.0), h).1[0].abs();
    let (e1, e2) = (est(0.2), est(0.1));
    let ratio = e1 / e2;
    eprintln!("dp5 local error estimate ratio (h halved): {ratio:.2} (2^5 = 32)");
    assert!((28.0..36.0).contains(&ratio), "ratio {ratio}");
}

#[test]
fn dense_output_has_local_order_5() {
    // One step of forced size h (tolerance loose so it is accepted); the
    // continuous extension at the midpoint has local error O(h^5).
    let mid_err = |h: f64| {
        let settings = DopriSettings {
            rtol: 1.0,
            atol: 1.0,
            h_init: h,
            h_max: h,
            ..Default::default()
        };
        let mut s = Dopri5::new(settings);
        let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
        s.step(&mut osc, &mut t, &mut x, 10.0, &mut noop()).unwrap();
        assert_eq!(t, h);
        assert_eq!(s.dense_output(2.0 * h), None);
        (s.dense_output(0.5 * h).unwrap() - osc_exact(0.5 * h)).amax()
    };
    let (e1, e2, e3) = (mid_err(0.4), mid_err(0.2), mid_err(0.1));
    eprintln!(
        "dense output midpoint local error: {e1:.3e}, {e2:.3e}, {e3:.3e}; ratios {:.2}, {:.2}",
        e1 / e2,
        e2 / e3
    );
    assert!((26.0..38.0).contains(&(e1 / e2)));
    assert!((26.0..38.0).contains(&(e2 / e3)));
}

/// Adaptive run of the oscillator over 10 periods: (max error, stats).
fn dp5_osc(rtol: f64) -> (f64, Stats) {
    let mut s = Dopri5::new(DopriSettings::with_tolerances(rtol, rtol));
    let t_end = 20.0 * std::f64::consts::PI;
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let mut stats = s
        .advance(&mut osc, &mut t, &mut x, t_end / 10.0, &mut noop())
        .unwrap();
    let one_period = (x - osc_exact(t)).amax();
    stats += s
        .advance(&mut osc, &mut t, &mut x, t_end, &mut noop())
        .unwrap();
    assert_eq!(t, t_end);
    assert_eq!(s.stats(), stats);
    let ten_periods = (x - osc_exact(t_end)).amax();
    eprintln!("dp5 oscillator rtol {rtol:.0e}: error after 1 period {one_period:.3e}, after 10 {ten_periods:.3e}");
    (ten_periods, stats)
}

#[test]
fn dp5_adaptive_accuracy_and_step_count_scaling() {
    let rtols = [1e-4, 1e-6, 1e-8, 1e-10];
    let runs: Vec<(f64, Stats)> = rtols.iter().map(|&r| dp5_osc(r)).collect();
    for (r, (e, st)) in rtols.iter().zip(&runs) {
        eprintln!(
            "dp5 oscillator 10 periods rtol=atol={r:.0e}: err {e:.3e} ({:.2}·tol), steps {}, rejected {}, evals {}",
            e / r,
            st.steps,
            st.rejected,
            st.rhs_evals
        );
        // The global error grows linearly, ≈ 2·tol per period.
        assert!(*e <= 30.0 * r, "error {e} vs tol {r}");
        // FSAL with a no-op projection: 6 per attempt + initial f + HINIT.
        assert_eq!(st.rhs_evals, 6 * (st.steps + st.rejected) + 2);
    }
    for w in runs.windows(2) {
        assert!(w[1].0 < w[0].0 / 10.0, "error must drop with rtol");
    }
    // Least-squares slope of log(steps) against log(rtol): expect -1/5.
    let pts: Vec<(f64, f64)> = rtols
        .iter()
        .zip(&runs)
        .map(|(r, (_, s))| (r.ln(), (s.steps as f64).ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    eprintln!("dp5 steps ∝ rtol^{slope:.3} (expected -0.2)");
    assert!((-0.23..-0.17).contains(&slope), "slope {slope}");
}

#[test]
fn dense_output_matches_exact_and_does_not_shorten_steps() {
    let settings = DopriSettings::with_tolerances(1e-8, 1e-8);
    let t_end = 20.0;
    let dt = 0.01;
    let mut s = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let mut n = 0usize;
    let mut max_err: f64 = 0.0;
    let mut last_sample = f64::NAN;
    let stats = s
        .integrate_dense(
            &mut osc,
            &mut t,
            &mut x,
            t_end,
            (0..).map(|k| k as f64 * dt),
            &mut noop(),
            &mut |ts: f64, xs: &V2| {
                n += 1;
                last_sample = ts;
                max_err = max_err.max((xs - osc_exact(ts)).amax());
            },
        )
        .unwrap();
    assert_eq!(t, t_end);
    // Samples 0, 0.01, ..., up to the last k·dt <= 20 (1999·0.01 < 20 < 2000·0.01 in f64? check both).
    let expected = (0..)
        .map(|k| k as f64 * dt)
        .take_while(|&s| s <= t_end)
        .count();
    assert_eq!(n, expected);
    assert!(last_sample <= t_end);
    // Same steps as one plain advance: sampling costs no steps.
    let mut s2 = Dopri5::new(settings);
    let (mut t2, mut x2) = (0.0, V2::new(1.0, 0.0));
    let stats2 = s2
        .advance(&mut osc, &mut t2, &mut x2, t_end, &mut noop())
        .unwrap();
    assert_eq!(stats, stats2);
    assert_eq!(x, x2);
    let end_err = (x - osc_exact(t_end)).amax();
    eprintln!(
        "dense output: {n} samples over {} steps, max sample error {max_err:.3e}, end error {end_err:.3e} (rtol 1e-8)",
        stats.steps
    );
    assert!(stats.steps < n / 10, "samples must fall between steps");
    assert!(max_err <= 10.0 * 1e-8, "max sample error {max_err}");
}

#[test]
fn dense_samples_at_ends_and_beyond() {
    let mut s = Dopri5::<2>::default();
    let (mut t, mut x) = (1.0, osc_exact(1.0));
    let x0 = x;
    let mut seen = Vec::new();
    s.integrate_dense(
        &mut osc,
        &mut t,
        &mut x,
        3.0,
        &[1.0, 1.0, 2.5, 3.0, 3.5][..],
        &mut noop(),
        &mut |ts: f64, xs: &V2| seen.push((ts, *xs)),
    )
    .unwrap();
    assert_eq!(seen.len(), 4);
    assert_eq!(seen[0], (1.0, x0));
    assert_eq!(seen[1], (1.0, x0));
    assert_eq!(seen[3], (3.0, x));
    assert!((seen[2].1 - osc_exact(2.5)).amax() < 1e-5);
}

#[test]
#[should_panic(expected = "non-decreasing")]
fn dense_rejects_decreasing_samples() {
    let mut s = Dopri5::<2>::default();
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let _ = s.integrate_dense(
        &mut osc,
        &mut t,
        &mut x,
        10.0,
        [5.0, 1.0],
        &mut noop(),
        &mut |_, _| {},
    );
}

/// Kepler problem, GM = 1.
fn kepler(_t: f64, x: &V4) -> V4 {
    let r3 = (x[0] * x[0] + x[1] * x[1]).powf(1.5);
    V4::new(x[2], x[3], -x[0] / r3, -x[1] / r3)
}

fn kepler_energy(x: &V4) -> f64 {
    0.5 * (x[2] * x[2] + x[3] * x[3]) - 1.0 / (x[0] * x[0] + x[1] * x[1]).sqrt()
}

#[test]
fn kepler_orbit_conserves_energy_and_closes() {
    // e = 0.5, a = 1 (period 2π), start at periapsis.
    let x0 = V4::new(0.5, 0.0, 0.0, 3.0f64.sqrt());
    let e0 = kepler_energy(&x0);
    let l0 = 0.5 * 3.0f64.sqrt();
    assert!((e0 + 0.5).abs() < 1e-15);
    for rtol in [1e-8, 1e-10] {
        let mut s = Dopri5::new(DopriSettings::with_tolerances(rtol, rtol * 1e-2));
        let (mut t, mut x) = (0.0, x0);
        let mut max_de: f64 = 0.0;
        let mut max_dl: f64 = 0.0;
        let period = 2.0 * std::f64::consts::PI;
        let mut stats = Stats::default();
        for k in 1..=10 {
            stats += s
                .advance(&mut kepler, &mut t, &mut x, k as f64 * period, &mut noop())
                .unwrap();
            max_de = max_de.max((kepler_energy(&x) - e0).abs() / e0.abs());
            max_dl = max_dl.max((x[0] * x[3] - x[1] * x[2] - l0).abs() / l0);
        }
        let closure = (x - x0).amax();
        eprintln!(
            "kepler e=0.5, 10 orbits, rtol {rtol:.0e}: rel energy drift {max_de:.2e}, rel ang. mom. drift {max_dl:.2e}, \
             return error {closure:.2e}, steps {} (+{} rejected)",
            stats.steps, stats.rejected
        );
        assert!(max_de <= 100.0 * rtol, "energy drift {max_de}");
        assert!(max_dl <= 100.0 * rtol, "angular momentum drift {max_dl}");
        assert!(closure <= 1e4 * rtol, "return error {closure}");
    }
}

/// Torque-free rigid body: state (q_w, q_x, q_y, q_z, ω_x, ω_y, ω_z), body rates.
const INERTIA: [f64; 3] = [1.0, 2.0, 3.0];

fn rigid_body(_t: f64, s: &V7) -> V7 {
    let (w, x, y, z) = (s[0], s[1], s[2], s[3]);
    let om = Vector3::new(s[4], s[5], s[6]);
    let i = Vector3::from(INERTIA);
    // q̇ = ½ q ⊗ (0, ω)
    let qd = [
        0.5 * (-x * om[0] - y * om[1] - z * om[2]),
        0.5 * (w * om[0] + y * om[2] - z * om[1]),
        0.5 * (w * om[1] + z * om[0] - x * om[2]),
        0.5 * (w * om[2] + x * om[1] - y * om[0]),
    ];
    // I ω̇ = −ω × Iω
    let od = (-om.cross(&i.component_mul(&om))).component_div(&i);
    V7::from([qd[0], qd[1], qd[2], qd[3], od[0], od[1], od[2]])
}

fn renormalise_quaternion(s: &mut V7) {
    let n = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + s[3] * s[3]).sqrt();
    for k in 0..4 {
        s[k] /= n;
    }
}

fn inertial_angular_momentum(s: &V7) -> Vector3<f64> {
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(s[0], s[1], s[2], s[3]));
    let l_body = Vector3::new(INERTIA[0] * s[4], INERTIA[1] * s[5], INERTIA[2] * s[6]);
    q * l_body
}

#[test]
fn rigid_body_with_quaternion_projection_conserves_invariants() {
    // Close to the unstable intermediate axis: the body tumbles.
    let s0 = V7::from([1.0, 0.0, 0.0, 0.0, 0.05, 1.0, 0.1]);
    let energy = |s: &V7| {
        0.5 * (INERTIA[0] * s[4] * s[4] + INERTIA[1] * s[5] * s[5] + INERTIA[2] * s[6] * s[6])
    };
    let (e0, l0) = (energy(&s0), inertial_angular_momentum(&s0));
    let rtol = 1e-9;
    let mut st = Dopri5::new(DopriSettings::with_tolerances(rtol, 1e-12));
    let (mut t, mut s) = (0.0, s0);
    let mut projections = 0usize;
    let mut project = |s: &mut V7| {
        projections += 1;
        renormalise_quaternion(s)
    };
    let mut min_wy = f64::INFINITY;
    let mut max_qn: f64 = 0.0;
    let mut samples = 0usize;
    let stats = st
        .integrate_dense(
            &mut rigid_body,
            &mut t,
            &mut s,
            50.0,
            (0..).map(|k| k as f64 * 0.25),
            &mut project,
            &mut |_t: f64, s: &V7| {
                samples += 1;
                min_wy = min_wy.min(s[5]);
                max_qn = max_qn.max((s.fixed_rows::<4>(0).norm() - 1.0).abs());
            },
        )
        .unwrap();
    assert_eq!(t, 50.0);
    assert_eq!(samples, 201);
    // Once per accepted step, plus once per interpolated sample.
    assert!(projections >= stats.steps && projections <= stats.steps + samples);
    let de = (energy(&s) - e0).abs() / e0;
    let dl = (inertial_angular_momentum(&s) - l0).norm() / l0.norm();
    let qn = (s.fixed_rows::<4>(0).norm() - 1.0).abs();
    eprintln!(
        "rigid body t=50, rtol 1e-9: rel energy err {de:.2e}, rel inertial L err {dl:.2e}, |q|-1 {qn:.1e} \
         (samples {max_qn:.1e}), min ω_y {min_wy:.3}, steps {}, rejected {}, evals {}",
        stats.steps, stats.rejected, stats.rhs_evals
    );
    assert!(de < 1e-7 && dl < 1e-7, "energy {de}, L {dl}");
    assert!(qn < 1e-15 && max_qn < 1e-15);
    // The body really tumbles (ω_y changes sign), so this is not trivial.
    assert!(min_wy < -0.5, "min ω_y {min_wy}");
}

#[test]
fn fsal_is_recomputed_exactly_when_projection_changes_state() {
    // x0' = -x0, x1' = 0; projection either does nothing or bumps x1.
    let mut f = |_t: f64, x: &V2| V2::new(-x[0], 0.0);
    let settings = DopriSettings::with_tolerances(1e-8, 1e-10);

    let mut s = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let a = s.advance(&mut f, &mut t, &mut x, 5.0, &mut noop()).unwrap();
    assert_eq!(a.rhs_evals, 2 + 6 * (a.steps + a.rejected));

    let mut s = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let b = s
        .advance(&mut f, &mut t, &mut x, 5.0, &mut |x: &mut V2| x[1] += 1.0)
        .unwrap();
    // One fresh evaluation at the start of every step after the first.
    assert_eq!(b.rhs_evals, 2 + 6 * (b.steps + b.rejected) + (b.steps - 1));
    assert_eq!(x[1], b.steps as f64);
    assert!((x[0] - (-5.0f64).exp()).abs() < 1e-8);
    eprintln!(
        "fsal: no-op projection {} evals / {} steps; changing projection {} evals / {} steps",
        a.rhs_evals, a.steps, b.rhs_evals, b.steps
    );
}

#[test]
fn advance_lands_exactly_and_keeps_unclipped_step() {
    let settings = DopriSettings::default();
    let mut s = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    // One long call: the controller finds the natural step size.
    let warm = s
        .advance(&mut osc, &mut t, &mut x, 1.0, &mut noop())
        .unwrap();
    assert_eq!(t, 1.0);
    let h_natural = s.step_size();
    // Then 1000 short frames: every step is clipped to the frame.
    let dt = 1e-3;
    let mut projections = 0usize;
    let mut frames = Stats::default();
    let mut h_min_seen = f64::INFINITY;
    for k in 1..=1000 {
        let t_end = 1.0 + k as f64 * dt;
        frames += s
            .advance(&mut osc, &mut t, &mut x, t_end, &mut |_x: &mut V2| {
                projections += 1
            })
            .unwrap();
        assert_eq!(t, t_end);
        h_min_seen = h_min_seen.min(s.step_size());
    }
    eprintln!(
        "frames of {dt}: step proposal {h_natural:.3} before, min {h_min_seen:.3} during, {:.3} after ({} warm-up steps)",
        s.step_size(),
        warm.steps
    );
    assert_eq!(projections, frames.steps);
    assert_eq!(frames.steps, 1000, "one clipped step per frame");
    assert_eq!(frames.rejected, 0);
    assert_eq!(frames.rhs_evals, 6 * 1000, "FSAL reused across calls");
    // Without remembering the unclipped step the proposal would be <= 10·dt.
    assert!(h_min_seen >= h_natural, "proposal shrank to {h_min_seen}");
    assert!((x - osc_exact(t)).amax() < 1e-5);

    // Frames longer than the step: at most one extra (clipped) step per frame.
    let mut r = Dopri5::new(settings);
    let (mut tr, mut xr) = (0.0, V2::new(1.0, 0.0));
    let long = r
        .advance(&mut osc, &mut tr, &mut xr, 10.0, &mut noop())
        .unwrap();
    let mut s = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let mut frames = Stats::default();
    for k in 1..=10 {
        frames += s
            .advance(&mut osc, &mut t, &mut x, k as f64, &mut noop())
            .unwrap();
    }
    assert_eq!(t, 10.0);
    assert!(
        frames.steps <= long.steps + 10,
        "{} vs {}",
        frames.steps,
        long.steps
    );
}

/// Frames of `ratio` times the oscillator's natural step, advanced with
/// `reach_end`: (steps, rejections, rhs) per frame and the final error.
fn frames_of(ratio: f64, reach_end: f64) -> (f64, f64, f64, f64) {
    let settings = DopriSettings {
        reach_end,
        ..DopriSettings::default()
    };
    let mut s = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    s.advance(&mut osc, &mut t, &mut x, 1.0, &mut noop())
        .unwrap();
    let dt = ratio * s.step_size();
    let n = 200;
    let mut st = Stats::default();
    for k in 1..=n {
        let t_end = 1.0 + k as f64 * dt;
        st += s
            .advance(&mut osc, &mut t, &mut x, t_end, &mut noop())
            .unwrap();
        assert_eq!(t, t_end);
    }
    let per = |v: usize| v as f64 / n as f64;
    (
        per(st.steps),
        per(st.rejected),
        per(st.rhs_evals),
        (x - osc_exact(t)).amax(),
    )
}

#[test]
fn a_proposal_that_covers_most_of_a_frame_finishes_it() {
    // Frames a little longer than the proposal take two steps each by
    // DOPRI5's rule; with `reach_end` most take one, stretched to the
    // frame's end when the last step's error predicts it passes, and held
    // to the same error per step.
    for ratio in [1.02, 1.05, 1.1] {
        let (steps, _, rhs, err) = frames_of(ratio, 1.0);
        let (s_steps, _, s_rhs, s_err) = frames_of(ratio, 0.7);
        eprintln!("frames of {ratio} h: {steps} steps ({rhs} rhs), err {err:.1e}; stretched {s_steps} ({s_rhs}), err {s_err:.1e}");
        assert!(
            steps >= 1.7 && s_steps < 1.55,
            "{steps} -> {s_steps} steps per frame"
        );
        assert!(s_rhs < 0.85 * rhs, "{rhs} -> {s_rhs} rhs per frame");
        // Fewer, longer steps: the error grows, within the tolerance's
        // order over 200 frames (rtol 1e-6).
        assert!(s_err < 1e-5, "{s_err:.2e} against {err:.2e}");
    }
    // Frames the stretched step would not pass: no worse than without.
    for ratio in [1.2, 1.3, 1.4, 1.6, 2.5] {
        let (_, _, rhs, _) = frames_of(ratio, 1.0);
        let (_, _, s_rhs, s_err) = frames_of(ratio, 0.7);
        assert!(
            s_rhs <= rhs + 1e-9,
            "frames of {ratio} h: {rhs} -> {s_rhs} rhs"
        );
        assert!(s_err < 1e-5);
    }
    // Never past h_max: a frame of 1.5 h_max takes two steps, where the
    // error alone would allow one.
    let mut s = Dopri5::new(DopriSettings {
        h_max: 0.1,
        reach_end: 0.5,
        ..DopriSettings::default()
    });
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    s.advance(&mut osc, &mut t, &mut x, 1.0, &mut noop())
        .unwrap();
    let st = s
        .advance(&mut osc, &mut t, &mut x, 1.15, &mut noop())
        .unwrap();
    assert_eq!((st.steps, st.rejected), (2, 0));
    // Off by default.
    assert_eq!(DopriSettings::default().reach_end, 1.0);
}

#[test]
fn state_change_between_calls_is_detected_and_invalidate_works() {
    let lambda = Cell::new(-1.0);
    let mut f = |_t: f64, x: &V1| x * lambda.get();
    let mut s = Dopri5::new(DopriSettings::with_tolerances(1e-9, 1e-12));
    let (mut t, mut x) = (0.0, V1::new(1.0));
    s.advance(&mut f, &mut t, &mut x, 1.0, &mut noop()).unwrap();
    // Discontinuous change of the state: detected, no stale derivative.
    x *= 2.0;
    s.advance(&mut f, &mut t, &mut x, 2.0, &mut noop()).unwrap();
    assert!((x[0] - 2.0 * (-2.0f64).exp()).abs() < 1e-8, "{}", x[0]);
    // Change of the right-hand side: caller invalidates the derivative.
    lambda.set(-3.0);
    s.invalidate_derivative();
    let h = s.step_size();
    s.advance(&mut f, &mut t, &mut x, 2.5, &mut noop()).unwrap();
    assert!(h > 0.0);
    assert!(
        (x[0] - 2.0 * (-2.0f64).exp() * (-1.5f64).exp()).abs() < 1e-8,
        "{}",
        x[0]
    );
    // reset forgets the step size too.
    s.reset();
    assert_eq!(s.step_size(), 0.0);
    assert_eq!(s.dense_output(t), None);
}

#[test]
fn dp5_reports_non_finite_with_time() {
    let mut f = |t: f64, x: &V1| if t > 1.0 { V1::new(f64::NAN) } else { -x };
    let mut s = Dopri5::<1>::default();
    let (mut t, mut x) = (0.0, V1::new(1.0));
    let err = s
        .advance(&mut f, &mut t, &mut x, 2.0, &mut noop())
        .unwrap_err();
    let IntegrateError::NonFinite { t: te } = err else {
        panic!("{err:?}")
    };
    eprintln!("dp5 NaN for t>1: {err} after {:?}", s.stats());
    assert_eq!(te, t);
    assert!(te <= 1.0 && te > 1.0 - 1e-9, "t = {te}");
    assert!((x[0] - (-te).exp()).abs() < 1e-6);
    // Non-finite initial state and derivative.
    let (mut t, mut x) = (0.0, V1::new(f64::NAN));
    let err = Dopri5::<1>::default()
        .advance(&mut f, &mut t, &mut x, 2.0, &mut noop())
        .unwrap_err();
    assert_eq!(err, IntegrateError::NonFinite { t: 0.0 });
    let (mut t, mut x) = (1.5, V1::new(1.0));
    let err = Dopri5::<1>::default()
        .advance(&mut f, &mut t, &mut x, 2.0, &mut noop())
        .unwrap_err();
    assert_eq!(err, IntegrateError::NonFinite { t: 1.5 });
}

#[test]
fn dp5_blow_up_is_reported_not_hung() {
    // x' = x², x(0) = 1: x = 1/(1 − t) blows up at t = 1.
    let mut f = |_t: f64, x: &V1| V1::new(x[0] * x[0]);
    let mut s = Dopri5::<1>::default();
    let (mut t, mut x) = (0.0, V1::new(1.0));
    let err = s
        .advance(&mut f, &mut t, &mut x, 2.0, &mut noop())
        .unwrap_err();
    eprintln!(
        "x'=x² from x(0)=1: {err} (x = {:.3e}) after {:?}",
        x[0],
        s.stats()
    );
    match err {
        IntegrateError::StepTooSmall { t: te, .. } | IntegrateError::NonFinite { t: te } => {
            assert_eq!(te, t);
            // The numerical blow-up time is within the tolerance of t = 1.
            assert!((te - 1.0).abs() < 1e-4, "t = {te}");
        }
        e => panic!("unexpected {e:?}"),
    }
    assert!(s.stats().steps + s.stats().rejected < s.settings.max_steps);
}

#[test]
fn dp5_max_steps() {
    let mut s = Dopri5::new(DopriSettings {
        max_steps: 5,
        ..Default::default()
    });
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let err = s
        .advance(&mut osc, &mut t, &mut x, 100.0, &mut noop())
        .unwrap_err();
    assert_eq!(err, IntegrateError::MaxSteps { t, steps: 5 });
    assert!(t > 0.0 && t < 100.0);
    // The limit is per call: continuing in short calls works.
    let t_next = t + 0.1;
    s.advance(&mut osc, &mut t, &mut x, t_next, &mut noop())
        .unwrap();
    assert_eq!(t, t_next);
    assert!(err.to_string().contains("maximum number of steps (5)"));
}

#[test]
fn fixed_initial_step_and_h_max_are_honoured() {
    let settings = DopriSettings {
        h_init: 1e-3,
        h_max: 0.05,
        ..Default::default()
    };
    let mut s = Dopri5::new(settings);
    let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
    let mut prev = 0.0;
    let mut first = true;
    while t < 2.0 {
        s.step(&mut osc, &mut t, &mut x, 2.0, &mut noop()).unwrap();
        if first {
            assert_eq!(t, 1e-3);
            first = false;
        }
        assert!(t - prev <= 0.05 * (1.0 + 1e-12));
        prev = t;
    }
    assert_eq!(t, 2.0);
}

mod props {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn rk4_always_lands_on_t_end(h in 1e-3f64..0.2, t0 in -5.0f64..5.0, len in 0.0f64..10.0) {
            let mut f = |_t: f64, x: &V1| -x;
            let t_end = t0 + len;
            let (mut t, mut x) = (t0, V1::new(1.0));
            let st = Rk4::new(h).advance(&mut f, &mut t, &mut x, t_end, &mut noop()).unwrap();
            prop_assert_eq!(t, t_end);
            prop_assert!(st.steps as f64 <= (t_end - t0) / h + 1.0 + 1e-6);
            prop_assert!((x[0] - (-(t_end - t0)).exp()).abs() < 1e-3);
        }

        #[test]
        fn dp5_always_lands_on_t_end(ends in proptest::collection::vec(0.0f64..3.0, 1..8)) {
            let mut s = Dopri5::<2>::default();
            let (mut t, mut x) = (0.0, V2::new(1.0, 0.0));
            let mut te = 0.0;
            for d in ends {
                te += d;
                s.advance(&mut osc, &mut t, &mut x, te, &mut noop()).unwrap();
                prop_assert_eq!(t, te);
            }
            prop_assert!((x - osc_exact(te)).amax() < 1e-4);
        }
    }
}

/// A rigid body's quaternion and rates, with the inertial frame turned by
/// the unit quaternion `p` (the attitude becomes `p ⊗ q`; the body rates
/// stay): the same motion, resolved differently.
fn turned(p: &nalgebra::UnitQuaternion<f64>, s: &V7) -> V7 {
    let q = nalgebra::Quaternion::new(s[0], s[1], s[2], s[3]);
    let r = p.quaternion() * q;
    V7::from([r.w, r.i, r.j, r.k, s[4], s[5], s[6]])
}

const RIGID_BODY_BLOCKS: [ErrorBlock; 2] = [
    ErrorBlock {
        start: 0,
        len: 4,
        floor: None,
    },
    ErrorBlock {
        start: 4,
        len: 3,
        floor: None,
    },
];

fn rigid_body_steps(blocks: Option<&'static [ErrorBlock]>, s0: &V7) -> (Stats, V7) {
    let mut st = Dopri5::new(DopriSettings {
        blocks,
        ..DopriSettings::with_tolerances(1e-6, 1e-8)
    });
    let (mut t, mut s) = (0.0, *s0);
    let stats = st
        .advance(&mut rigid_body, &mut t, &mut s, 20.0, &mut noop())
        .unwrap();
    (stats, s)
}

#[test]
fn block_error_norm_does_not_depend_on_the_frame_and_componentwise_does() {
    // Spinning about the major axis with a wobble (stable: rounding does
    // not grow).
    let s0 = V7::from([1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 1.0]);
    let (base_b, end_b) = rigid_body_steps(Some(&RIGID_BODY_BLOCKS), &s0);
    let (base_c, _) = rigid_body_steps(None, &s0);
    let mut componentwise_differs = false;
    for (axis, angle) in [
        (Vector3::x(), 0.7),
        (Vector3::new(1.0, 2.0, -0.5), 2.1),
        (Vector3::z(), -1.3),
    ] {
        let p = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
        let s1 = turned(&p, &s0);
        let (b, end) = rigid_body_steps(Some(&RIGID_BODY_BLOCKS), &s1);
        let (c, _) = rigid_body_steps(None, &s1);
        eprintln!(
            "turned by {angle} rad: block norm {} steps (unturned {}), component-wise {} (unturned {})",
            b.steps, base_b.steps, c.steps, base_c.steps
        );
        // The same steps, and the same motion turned.
        assert_eq!((b.steps, b.rejected), (base_b.steps, base_b.rejected));
        let d = (end - turned(&p, &end_b)).norm();
        assert!(d < 1e-10, "turned end state off by {d}");
        componentwise_differs |= c.steps != base_c.steps;
    }
    assert!(
        componentwise_differs,
        "the component-wise norm should depend on the frame here"
    );
}

#[test]
fn one_component_blocks_are_the_componentwise_norm_and_floors_loosen() {
    const SINGLES: [ErrorBlock; 7] = {
        let mut b = [ErrorBlock {
            start: 0,
            len: 1,
            floor: None,
        }; 7];
        let mut i = 0;
        while i < 7 {
            b[i].start = i;
            i += 1;
        }
        b
    };
    let s0 = V7::from([1.0, 0.0, 0.0, 0.0, 0.05, 1.0, 0.1]);
    let (a, xa) = rigid_body_steps(None, &s0);
    let (b, xb) = rigid_body_steps(Some(&SINGLES), &s0);
    assert_eq!(a, b);
    assert_eq!(xa, xb);
    // A small decaying component floored by a large steady one: measured
    // against the large one's magnitude, it needs fewer steps, and its
    // error stays within that looser scale.
    const FLOORED: [ErrorBlock; 2] = [
        ErrorBlock {
            start: 0,
            len: 1,
            floor: Some((1, 1.0)),
        },
        ErrorBlock {
            start: 1,
            len: 1,
            floor: None,
        },
    ];
    let run = |blocks: Option<&'static [ErrorBlock]>| {
        let mut st = Dopri5::new(DopriSettings {
            blocks,
            ..DopriSettings::with_tolerances(1e-6, 1e-8)
        });
        let (mut t, mut x) = (0.0, V2::new(1e-3, 1.0));
        let mut f = |_t: f64, x: &V2| V2::new(-10.0 * x[0], 0.0);
        let s = st
            .advance(&mut f, &mut t, &mut x, 1.0, &mut noop())
            .unwrap();
        (s, (x[0] - 1e-3 * (-10.0f64).exp()).abs())
    };
    let ((c, ec), (d, ed)) = (run(Some(&FLOORED)), run(None));
    eprintln!(
        "floored: {} steps, error {ec:.1e}; component-wise {} steps, error {ed:.1e}",
        c.steps, d.steps
    );
    assert!(c.steps < d.steps, "floored {} vs {}", c.steps, d.steps);
    assert!(ec < 1e-6 && ed < ec, "{ec} {ed}");
}

#[test]
#[should_panic(expected = "error blocks cover 6 components of 7")]
fn error_blocks_must_cover_the_state() {
    const SHORT: [ErrorBlock; 2] = [
        ErrorBlock {
            start: 0,
            len: 4,
            floor: None,
        },
        ErrorBlock {
            start: 4,
            len: 2,
            floor: None,
        },
    ];
    let _ = Dopri5::<7>::new(DopriSettings {
        blocks: Some(&SHORT),
        ..DopriSettings::default()
    });
}

#[test]
#[should_panic(expected = "must start at component 4")]
fn error_blocks_must_not_overlap() {
    const OVERLAP: [ErrorBlock; 2] = [
        ErrorBlock {
            start: 0,
            len: 4,
            floor: None,
        },
        ErrorBlock {
            start: 3,
            len: 4,
            floor: None,
        },
    ];
    let _ = Dopri5::<7>::new(DopriSettings {
        blocks: Some(&OVERLAP),
        ..DopriSettings::default()
    });
}
