//! An independent second formulation of the multibody dynamics agrees with
//! the Newton–Euler right-hand side on a morphing maneuver in flight.
//!
//! The second formulation is Kirchhoff's form of Lagrange's equations in the
//! body quasi-velocities ν = (v, ω):
//!
//! ```text
//! d/dt(∂T/∂v) + ω × ∂T/∂v = F
//! d/dt(∂T/∂ω) + ω × ∂T/∂ω + v × ∂T/∂v = M_S
//! ```
//!
//! with the kinetic energy T(ν, t) computed directly from the bodies' poses.
//! It shares no dynamics code with the model: the wing poses are built here
//! from `nalgebra` axis-angle rotations and the mirror reflection (not the
//! signed Z-X-Y angles of `dynamics::kinematics`), the pose rates come from
//! finite differences in time, and ∂T/∂ν, its Hessian (the mass matrix) and
//! its explicit time derivative are finite differences of T (exact up to
//! rounding, since T is quadratic in ν). Only the external loads (aero,
//! gravity, thrust) are taken from the model.

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::frames::{dcm_from_quat, quat_derivative};
use morphwing::dynamics::{normalize_quat, Inputs, Model, State, StateVec, WingMorph};
use morphwing::integrate::rk4_step;
use nalgebra::{Matrix3, Matrix6, Rotation3, Vector3, Vector6};

struct Body {
    mass: f64,
    cg: Vector3<f64>,
    inertia: Matrix3<f64>,
}

struct Lagrange {
    fixed: Vec<Body>,
    wing_mass: f64,
    wing_cg_r: Vector3<f64>,
    wing_inertia_r: Matrix3<f64>,
    hinge_r: Vector3<f64>,
}

/// The morph trajectory (angles only, as functions of time).
fn angles(t: f64) -> ([f64; 3], [f64; 3]) {
    (
        [
            0.3 * (1.5 * t).sin(),
            0.4 * (2.0 * t + 0.3).sin(),
            0.05 + 0.1 * (3.0 * t).sin(),
        ],
        [
            0.2 * (1.1 * t + 1.0).sin(),
            -0.3 * (2.5 * t).sin(),
            0.05 + 0.08 * (2.2 * t).cos(),
        ],
    )
}

/// The same trajectory with analytic rates and accelerations, for the model.
fn inputs(t: f64) -> Inputs {
    let h = 1e-4;
    // Rates/accels by differentiating `angles` analytically would duplicate
    // the formula; use high-order differences (error ~1e-12).
    let d = |f: &dyn Fn(f64) -> f64| {
        let r = (-f(t + 2.0 * h) + 8.0 * f(t + h) - 8.0 * f(t - h) + f(t - 2.0 * h)) / (12.0 * h);
        let a = (-f(t + 2.0 * h) + 16.0 * f(t + h) - 30.0 * f(t) + 16.0 * f(t - h)
            - f(t - 2.0 * h))
            / (12.0 * h * h);
        (r, a)
    };
    let mut left = WingMorph::default();
    let mut right = WingMorph::default();
    for i in 0..3 {
        left.angles[i] = angles(t).0[i];
        right.angles[i] = angles(t).1[i];
        let (r, a) = d(&|s| angles(s).0[i]);
        left.rates[i] = r;
        left.accels[i] = a;
        let (r, a) = d(&|s| angles(s).1[i]);
        right.rates[i] = r;
        right.accels[i] = a;
    }
    Inputs {
        thrust: 15.0,
        elevator: -0.05,
        rudder: 0.02,
        left,
        right,
    }
}

fn mirror() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0))
}

impl Lagrange {
    fn new(ac: &Aircraft) -> Self {
        let w = &ac.wing;
        let (a, b, l) = (0.5 * w.chord, 0.5 * w.chord * w.thickness_ratio, w.span);
        Self {
            fixed: ac
                .fixed_bodies()
                .into_iter()
                .map(|b| Body {
                    mass: b.mass,
                    cg: b.cg,
                    inertia: b.inertia,
                })
                .collect(),
            wing_mass: w.mass,
            wing_cg_r: Vector3::new(-0.25 * w.chord, 0.5 * l, 0.0),
            wing_inertia_r: Matrix3::from_diagonal(&Vector3::new(
                w.mass * (b * b / 4.0 + l * l / 12.0),
                w.mass * (a * a + b * b) / 4.0,
                w.mass * (a * a / 4.0 + l * l / 12.0),
            )),
            hinge_r: Vector3::new(w.hinge[0], w.hinge[1], w.hinge[2]),
        }
    }

    /// Pose (centre, orientation) of each wing at time t.
    fn poses(&self, t: f64) -> [(Vector3<f64>, Matrix3<f64>); 2] {
        let rot = |ang: [f64; 3]| -> Matrix3<f64> {
            // Right wing: sweep back about +z, dihedral up about −x, incidence about +y.
            (Rotation3::from_axis_angle(&Vector3::z_axis(), ang[0])
                * Rotation3::from_axis_angle(&-Vector3::x_axis(), ang[1])
                * Rotation3::from_axis_angle(&Vector3::y_axis(), ang[2]))
            .into_inner()
        };
        let (l, r) = angles(t);
        let rr = rot(r);
        let rl = mirror() * rot(l) * mirror();
        let m = mirror();
        [
            (m * self.hinge_r + rl * (m * self.wing_cg_r), rl),
            (self.hinge_r + rr * self.wing_cg_r, rr),
        ]
    }

    /// Kinetic energy at quasi-velocities ν and time t.
    fn energy(&self, nu: &Vector6<f64>, t: f64) -> f64 {
        let v = Vector3::new(nu[0], nu[1], nu[2]);
        let w = Vector3::new(nu[3], nu[4], nu[5]);
        let mut e = 0.0;
        for b in &self.fixed {
            let vel = v + w.cross(&b.cg);
            e += 0.5 * b.mass * vel.norm_squared() + 0.5 * w.dot(&(b.inertia * w));
        }
        let h = 1e-3;
        let now = self.poses(t);
        let stencil = [
            self.poses(t + 2.0 * h),
            self.poses(t + h),
            self.poses(t - h),
            self.poses(t - 2.0 * h),
        ];
        for i in 0..2 {
            let (s2, s1, m1, m2) = (
                &stencil[0][i],
                &stencil[1][i],
                &stencil[2][i],
                &stencil[3][i],
            );
            let pdot = (-s2.0 + 8.0 * s1.0 - 8.0 * m1.0 + m2.0) / (12.0 * h);
            let rdot = (-s2.1 + 8.0 * s1.1 - 8.0 * m1.1 + m2.1) / (12.0 * h);
            let (p, r) = now[i];
            let s = rdot * r.transpose();
            let u = Vector3::new(
                s[(2, 1)] - s[(1, 2)],
                s[(0, 2)] - s[(2, 0)],
                s[(1, 0)] - s[(0, 1)],
            ) * 0.5;
            let j = r * self.wing_inertia_r * r.transpose();
            let vel = v + w.cross(&p) + pdot;
            let om = w + u;
            e += 0.5 * self.wing_mass * vel.norm_squared() + 0.5 * om.dot(&(j * om));
        }
        e
    }

    fn gradient(&self, nu: &Vector6<f64>, t: f64) -> Vector6<f64> {
        let h = 1.0; // T is quadratic in ν: central differences are exact.
        Vector6::from_fn(|i, _| {
            let mut a = *nu;
            let mut b = *nu;
            a[i] += h;
            b[i] -= h;
            (self.energy(&a, t) - self.energy(&b, t)) / (2.0 * h)
        })
    }

    fn rhs(&self, model: &Model, x: &StateVec, t: f64) -> StateVec {
        let s = State::from_vec(x);
        let nu = Vector6::new(s.v_b.x, s.v_b.y, s.v_b.z, s.w_b.x, s.w_b.y, s.w_b.z);
        let g = self.gradient(&nu, t);
        let mut a = Matrix6::zeros();
        for j in 0..6 {
            let mut p = nu;
            let mut m = nu;
            p[j] += 1.0;
            m[j] -= 1.0;
            a.set_column(j, &((self.gradient(&p, t) - self.gradient(&m, t)) / 2.0));
        }
        let h = 1e-3;
        let gdot = (-self.gradient(&nu, t + 2.0 * h) + 8.0 * self.gradient(&nu, t + h)
            - 8.0 * self.gradient(&nu, t - h)
            + self.gradient(&nu, t - 2.0 * h))
            / (12.0 * h);
        let p = Vector3::new(g[0], g[1], g[2]);
        let hh = Vector3::new(g[3], g[4], g[5]);
        let loads = model.loads(x, &inputs(t));
        let f = loads.force_b - s.w_b.cross(&p);
        let m = loads.moment_s_b - s.w_b.cross(&hh) - s.v_b.cross(&p);
        let q = Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z) - gdot;
        let nudot = a.cholesky().expect("mass matrix is SPD").solve(&q);
        let mut dx = StateVec::zeros();
        let c = dcm_from_quat(&s.quat);
        dx.fixed_rows_mut::<3>(0).copy_from(&(c * s.v_b));
        dx.fixed_rows_mut::<4>(3)
            .copy_from(&quat_derivative(&s.quat, &s.w_b));
        for i in 0..6 {
            dx[7 + i] = nudot[i];
        }
        dx
    }
}

#[test]
fn lagrange_and_newton_euler_agree_on_a_morphing_maneuver() {
    let ac = Aircraft::default();
    let model = Model::new(&ac).unwrap();
    let lag = Lagrange::new(&ac);
    let x0 = State::flight(25.0, 0.05, 0.02, 0.05, 0.0, Vector3::new(0.05, -0.02, 0.03)).to_vec();

    // Right-hand sides agree pointwise.
    for &t in &[0.0, 0.37, 1.2] {
        let a = model.rhs(&x0, &inputs(t));
        let b = lag.rhs(&model, &x0, t);
        assert!(
            (a - b).norm() < 1e-6 * (1.0 + a.norm()),
            "t = {t}: {:e}",
            (a - b).norm()
        );
    }

    // And so do trajectories over a 2 s maneuver.
    let h = 4e-3;
    let (mut xa, mut xb) = (x0, x0);
    let mut t = 0.0;
    let mut fa = |t: f64, x: &StateVec| model.rhs(x, &inputs(t));
    let mut fb = |t: f64, x: &StateVec| lag.rhs(&model, x, t);
    for _ in 0..500 {
        xa = rk4_step(&mut fa, t, &xa, h);
        xb = rk4_step(&mut fb, t, &xb, h);
        normalize_quat(&mut xa);
        normalize_quat(&mut xb);
        t += h;
    }
    let moved = (xa - x0).norm();
    let diff = (xa - xb).norm();
    assert!(moved > 10.0, "the maneuver should go somewhere ({moved})");
    assert!(
        diff < 1e-5 * moved,
        "trajectories differ by {diff:e} after {t} s (moved {moved})"
    );
    // The morph changed the rates substantially (not a trivial comparison).
    let dw = (State::from_vec(&xa).w_b - State::from_vec(&x0).w_b).norm();
    assert!(dw > 0.05, "Δω = {dw}");
}
