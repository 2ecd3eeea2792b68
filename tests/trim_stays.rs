//! "A simulation started at a stable trim point stays there" (SPEC §3).
//!
//! Each case trims in the pitch plane (thrust, elevator, symmetric
//! incidence) at (U, α) with both wings at dihedral Γ, then integrates the
//! full nonlinear model with Dormand–Prince at rtol 1e-9 for 20 s under the
//! constant trim inputs.
//!
//! # The band, from physics
//! At an exact trim the only drivers of drift are the trim residual r
//! (‖r‖ ≤ the Newton tolerance, 1e-9 m/s², rad/s²) and the integrator.
//! The integrator contributes only rounding here: Dormand–Prince's local
//! error is proportional to high derivatives of the solution, and these are
//! of the size of r. So the drift is the response of the linearized
//! longitudinal dynamics ẏ = A y + r, y(0) = 0, whose size this file
//! computes for the worst residual direction (sum of the responses to each
//! unit residual component, times 1e-9) and the worst time in [0, 20 s].
//! The asserted band is twice that bound plus a rounding floor (1e-11 m/s,
//! 1e-12 rad); the lateral states must stay exactly at zero (a symmetric
//! aircraft in symmetric flight, |β| ≤ 1e-13).
//!
//! Only the longitudinal states are linearized: by the exact symmetry of
//! the model (asserted), the lateral states are never excited from a
//! symmetric trim.
//!
//! # Unstable points are reported, not hidden
//! A trim point whose linearization has an eigenvalue with positive real
//! part is not a stable trim point: the residual seeds the unstable mode and
//! the drift grows like e^{λt}. For such a point the test asserts instead
//! that the simulated drift grows at the rate λ of the linearization (so the
//! drift is the physics of the trim point, not an integrator artefact) and
//! says so on stdout. At 25 m/s and Γ = 0 this is the case for α = 0.15
//! (see `alpha_0_15_at_25_mps_is_unstable_and_drifts_on_its_unstable_mode`).

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::{Inputs, Model, State, StateVec};
use morphwing::sim::{simulate, Integrator, Schedule, SimSettings};
use morphwing::trim::{trim_pitch_plane, NewtonSettings, TrimPoint};
use nalgebra::{Complex, Matrix4, Vector3, Vector4};

const DURATION: f64 = 20.0;
/// Floors for rounding (the states are O(25 m/s) and O(0.1 rad)).
const U_FLOOR: f64 = 1e-11;
const ANGLE_FLOOR: f64 = 1e-12;

fn model() -> Model {
    Model::new(&Aircraft::default()).expect("default aircraft")
}

fn trim(m: &Model, speed: f64, alpha: f64, gamma: f64) -> TrimPoint {
    let settings = NewtonSettings::default();
    let tp = trim_pitch_plane(m, speed, alpha, gamma, None, &settings)
        .unwrap_or_else(|e| panic!("trim at U {speed}, alpha {alpha}, gamma {gamma}: {e}"));
    assert!(tp.residual_norm <= settings.tol, "{}", tp.residual_norm);
    tp
}

/// Longitudinal state (u, w, q, θ) → full state at the trim point's
/// position and zero lateral states.
fn full_state(speed: f64, y: &Vector4<f64>) -> StateVec {
    let mut s = State::flight(speed, y[3], 0.0, 0.0, 0.0, Vector3::zeros());
    s.v_b = Vector3::new(y[0], 0.0, y[1]);
    s.w_b = Vector3::new(0.0, y[2], 0.0);
    s.to_vec()
}

/// Longitudinal Jacobian at the trim (central differences).
fn longitudinal_jacobian(m: &Model, speed: f64, y0: &Vector4<f64>, u: &Inputs) -> Matrix4<f64> {
    let f = |y: &Vector4<f64>| {
        let d = m.rhs(&full_state(speed, y), u);
        Vector4::new(d[7], d[9], d[11], y[2])
    };
    let mut a = Matrix4::zeros();
    for k in 0..4 {
        let h = 1e-6;
        let (mut p, mut n) = (*y0, *y0);
        p[k] += h;
        n[k] -= h;
        a.set_column(k, &((f(&p) - f(&n)) / (2.0 * h)));
    }
    a
}

/// Worst-case linear response over [0, DURATION] of (airspeed, α) to a
/// residual of norm `r` in (u̇, ẇ, q̇): Σ_k |c · y_k(t)| · r, sup over t,
/// with y_k the response to the unit residual e_k (RK4, 1 ms steps).
fn linear_bound(a: &Matrix4<f64>, y0: &Vector4<f64>, r: f64) -> (f64, f64) {
    let (u0, w0) = (y0[0], y0[1]);
    let v2 = u0 * u0 + w0 * w0;
    let c_speed = Vector4::new(u0, w0, 0.0, 0.0) / v2.sqrt();
    let c_alpha = Vector4::new(-w0, u0, 0.0, 0.0) / v2;
    let h = 1e-3;
    let n = (DURATION / h).round() as usize;
    let mut ys = [Vector4::zeros(); 3];
    let (mut bu, mut ba): (f64, f64) = (0.0, 0.0);
    for _ in 0..n {
        for (k, y) in ys.iter_mut().enumerate() {
            let mut e = Vector4::zeros();
            e[k] = 1.0;
            let f = |y: &Vector4<f64>| a * y + e;
            let k1 = f(y);
            let k2 = f(&(*y + k1 * (0.5 * h)));
            let k3 = f(&(*y + k2 * (0.5 * h)));
            let k4 = f(&(*y + k3 * h));
            *y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
        }
        bu = bu.max(ys.iter().map(|y| c_speed.dot(y).abs()).sum::<f64>());
        ba = ba.max(ys.iter().map(|y| c_alpha.dot(y).abs()).sum::<f64>());
    }
    (bu * r, ba * r)
}

/// What a trim point did over DURATION.
struct Outcome {
    eigenvalues: Vec<Complex<f64>>,
    /// Max |Δairspeed|, |Δα|, |β| over the run, m/s, rad, rad.
    max_du: f64,
    max_da: f64,
    max_beta: f64,
    /// The asserted band for (ΔU, Δα) (stable points).
    band: (f64, f64),
    /// |ΔU| at 10 s and at 20 s.
    du_10: f64,
    du_20: f64,
}

impl Outcome {
    fn max_real(&self) -> f64 {
        self.eigenvalues
            .iter()
            .map(|c| c.re)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

fn run(speed: f64, alpha: f64, gamma: f64) -> Outcome {
    let m = model();
    let tp = trim(&m, speed, alpha, gamma);
    let u = tp.controls.inputs();
    let x0 = tp.state(&m);
    let s0 = State::from_vec(&x0);
    let y0 = Vector4::new(s0.v_b.x, s0.v_b.z, 0.0, alpha);
    let a = longitudinal_jacobian(&m, speed, &y0, &u);
    let eigenvalues: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    let (bu, ba) = linear_bound(&a, &y0, NewtonSettings::default().tol);
    let band = (2.0 * bu + U_FLOOR, 2.0 * ba + ANGLE_FLOOR);

    let r = simulate(
        &m,
        &x0,
        &Schedule::constant(u),
        &SimSettings {
            duration: DURATION,
            sample_dt: 0.05,
            integrator: Integrator::Dopri {
                rtol: 1e-9,
                atol: 1e-12,
            },
        },
    );
    assert!(r.error.is_none(), "integration failed: {:?}", r.error);
    assert_eq!(r.samples.last().unwrap().t, DURATION);
    let first = &r.samples[0].snap;
    assert!((first.alpha - alpha).abs() < 1e-15 && (first.airspeed - speed).abs() < 1e-12);
    let (mut max_du, mut max_da, mut max_beta): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let (mut du_10, mut du_20) = (0.0, 0.0);
    for s in &r.samples {
        let du = (s.snap.airspeed - speed).abs();
        max_du = max_du.max(du);
        max_da = max_da.max((s.snap.alpha - alpha).abs());
        // Every lateral quantity stays at zero: sideslip, roll, yaw, and
        // the lateral rates and velocity.
        let lateral = [
            s.snap.beta,
            s.snap.euler.0,
            s.snap.euler.2,
            s.x[8],
            s.x[10],
            s.x[12],
        ];
        max_beta = max_beta.max(lateral.iter().fold(0.0, |a: f64, v| a.max(v.abs())));
        if (s.t - 10.0).abs() < 1e-9 {
            du_10 = du;
        }
        if s.t == DURATION {
            du_20 = du;
        }
    }
    let o = Outcome {
        eigenvalues,
        max_du,
        max_da,
        max_beta,
        band,
        du_10,
        du_20,
    };
    println!(
        "U {speed} m/s, alpha {alpha}, Gamma {gamma}: trim residual {:.1e}; longitudinal \
         eigenvalues {}",
        tp.residual_norm,
        o.eigenvalues
            .iter()
            .map(|c| format!("{:.3}{:+.3}i", c.re, c.im))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "  over {DURATION} s: max |dU| {:.2e} m/s (band {:.2e}), max |dalpha| {:.2e} rad \
         (band {:.2e}), max lateral {:.1e}; steps {}, rhs evals {}",
        o.max_du, o.band.0, o.max_da, o.band.1, o.max_beta, r.stats.steps, r.stats.rhs_evals
    );
    o
}

/// Stable: within the band; unstable: the drift grows at the rate of the
/// unstable eigenvalue.
fn check(o: &Outcome, what: &str) {
    assert!(
        o.max_beta <= 1e-13,
        "{what}: lateral states left zero: {:e}",
        o.max_beta
    );
    let lam = o.max_real();
    if lam < 0.0 {
        assert!(
            o.max_du <= o.band.0,
            "{what}: |dU| {:e} m/s outside the band {:e}",
            o.max_du,
            o.band.0
        );
        assert!(
            o.max_da <= o.band.1,
            "{what}: |dalpha| {:e} rad outside the band {:e}",
            o.max_da,
            o.band.1
        );
    } else {
        let rate = (o.du_20 / o.du_10).ln() / 10.0;
        println!(
            "  UNSTABLE trim point: eigenvalue {lam:.4} /s (time to double {:.2} s); the \
             drift grows at {rate:.4} /s",
            std::f64::consts::LN_2 / lam
        );
        assert!(
            (rate / lam - 1.0).abs() < 0.1,
            "{what}: drift grows at {rate} /s, the linearization says {lam} /s"
        );
    }
}

/// The level trim at the default airspeed (the SPEC's case): stable, and it
/// stays to within the residual-driven band.
#[test]
fn level_trim_at_25_mps_alpha_0_stays() {
    let o = run(25.0, 0.0, 0.0);
    assert!(o.max_real() < 0.0, "alpha 0 must be a stable trim point");
    check(&o, "U 25, alpha 0");
    // The band itself is tight: far below the guidance's resolution.
    assert!(o.band.0 < 1e-6 && o.band.1 < 1e-8, "band {:?}", o.band);
}

/// α = 0.15 where the trim point is stable: at the default airspeed with
/// the paper's Γ = 0.3 dihedral, and at 30 m/s.
#[test]
fn trim_at_alpha_0_15_stays_where_it_is_stable() {
    for (speed, gamma) in [(25.0, 0.3), (30.0, 0.0)] {
        let o = run(speed, 0.15, gamma);
        assert!(
            o.max_real() < 0.0,
            "U {speed}, Gamma {gamma}, alpha 0.15 is expected to be stable"
        );
        check(&o, &format!("U {speed}, Gamma {gamma}, alpha 0.15"));
        assert!(o.band.0 < 1e-6 && o.band.1 < 1e-8, "band {:?}", o.band);
    }
}

/// At 25 m/s with flat wings (Γ = 0), α = 0.15 is NOT a stable trim point
/// of this model: the frozen-control static margin about the centre of mass
/// is negative there (≈ −5 % of the chord; +4 % at α = 0), because the
/// tail's (leading-edge-equivalent) section angle of ≈ 6.7° and the wing's
/// ≈ 5.5° sit where the NACA 0012 cm table rises with α (+0.005/° from 4° to
/// 6°, +0.016/° from 6° to 8°), which moves each section's aerodynamic
/// centre forward of its quarter chord. The linearization has a real
/// eigenvalue ≈ +0.29 /s (time to double ≈ 2.4 s); the trim residual
/// (≈ 4e-10) seeds it and the drift grows at that rate (≈ 1e-6 m/s after
/// 20 s). This test checks exactly that, so it fails if the drift were
/// anything but the unstable mode — and, should the model change so that
/// the point becomes stable, it checks the tight band instead.
#[test]
fn alpha_0_15_at_25_mps_is_unstable_and_drifts_on_its_unstable_mode() {
    let o = run(25.0, 0.15, 0.0);
    check(&o, "U 25, Gamma 0, alpha 0.15");
}
