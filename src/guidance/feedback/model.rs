//! The linear model the gains are designed on: the continuous augmented
//! model at a trim (A, B and the input-rate and -acceleration terms B1, B2)
//! and its exact discretization along the actuators' segments.

use super::*;

/// The continuous linear model at a trim point, states
/// `[δv_b, δω_b, δθ, (δh), z_α, z_β, z_roll]`:
/// `ẋ = A x + B u + B1 u̇ + B2 ü`. `B1` and `B2` are the morph-rate and
/// morph-acceleration effects (station velocities and the inertial loads
/// of moving wings, the paper's f₀): a wing that moves exchanges angular
/// momentum with the fuselage, which a static `B` cannot show.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input matrix.
    pub b: DMatrix<f64>,
    /// Input-rate matrix.
    pub b1: DMatrix<f64>,
    /// Input-acceleration matrix.
    pub b2: DMatrix<f64>,
}

/// The model's inputs for the control set `c` with the six feedback
/// inputs moving at `rate` and `accel` (per input).
pub(super) fn moving_inputs(
    c: &Controls,
    rate: &[f64; N_INPUTS],
    accel: &[f64; N_INPUTS],
) -> Inputs {
    let mut inp = c.inputs();
    let base = c.inputs();
    let u0 = c.values();
    for j in 0..N_INPUTS {
        if rate[j] == 0.0 && accel[j] == 0.0 {
            continue;
        }
        // The wing angles are linear in the inputs: one unit step gives
        // the input's direction in the nine channels.
        let mut u = u0;
        u[j] += 1.0;
        let e = c.with_values(&u).inputs();
        for k in 0..3 {
            let dl = e.left.angles[k] - base.left.angles[k];
            let dr = e.right.angles[k] - base.right.angles[k];
            inp.left.rates[k] += dl * rate[j];
            inp.right.rates[k] += dr * rate[j];
            inp.left.accels[k] += dl * accel[j];
            inp.right.accels[k] += dr * accel[j];
        }
    }
    inp
}

/// The continuous augmented model at a trim point (see [`LinearModel`]).
pub fn continuous_model(model: &Model, point: &TrimPoint) -> LinearModel {
    continuous_model_reduced(model, point, &Reduction::NONE)
}

/// Rate (1/s) at which a dropped integrator's state decays in the design
/// model ([`Reduction`]): a stable mode no input reaches and no weight
/// sees, so that the pair stays stabilizable and the gain ignores it.
pub const DROPPED_INTEGRATOR_DECAY: f64 = 1.0;

/// [`continuous_model`] on a reduced input set: the frozen inputs' columns
/// of `B`, `B1`, `B2` are zero (the plant does not feel them), and each
/// dropped integrator is a decoupled stable state
/// ([`DROPPED_INTEGRATOR_DECAY`]).
pub fn continuous_model_reduced(
    model: &Model,
    point: &TrimPoint,
    reduction: &Reduction,
) -> LinearModel {
    let x_tr = point.state(model);
    let inputs = point.controls.inputs();
    let steps = JacobianSteps::for_speed(point.target.speed);
    let f = |x: &StateVec| model.rhs(x, &inputs);
    let (a12, _) = jacobian(&f, &x_tr, &steps);
    let n_x = N_CORE;
    let n = n_x + N_INT;
    let mut a = DMatrix::zeros(n, n);
    for i in 0..N_CORE {
        for j in 0..N_CORE {
            a[(i, j)] = a12[(i, j)];
        }
    }
    // Integrator rows: ż = C δx. The airspeed, α and β rows are their
    // derivatives by central differences through the same retraction; the
    // attitude rows pick their states.
    for (r, kind) in INTEGRATED.iter().enumerate() {
        if reduction.dropped[r] {
            a[(n_x + r, n_x + r)] = -DROPPED_INTEGRATOR_DECAY;
            continue;
        }
        match kind {
            Integrated::Alpha | Integrated::Beta | Integrated::Airspeed => {
                let k = match kind {
                    Integrated::Alpha => 0,
                    Integrated::Beta => 1,
                    _ => 3,
                };
                for j in 0..N_CORE {
                    let h = steps_of(&steps, j);
                    let mut d = ErrVec::zeros();
                    d[j] = h;
                    let p = measured(&retract(&x_tr, &d));
                    let m = measured(&retract(&x_tr, &(-d)));
                    a[(n_x + r, j)] = (p[k] - m[k]) / (2.0 * h);
                }
            }
            Integrated::Attitude(k) => a[(n_x + r, E_ATT + k)] = 1.0,
        }
    }
    // B, B1, B2: central differences of the error rate over the inputs,
    // their rates and their accelerations.
    let u0 = point.controls.values();
    let column = |inp_of: &dyn Fn(f64) -> Inputs, h: f64, out: &mut DMatrix<f64>, j: usize| {
        let rate = |s: f64| {
            let inp = inp_of(s);
            let g = |x: &StateVec| model.rhs(x, &inp);
            error_rate(&g, &x_tr, &ErrVec::zeros())
        };
        let (p, m) = (rate(h), rate(-h));
        for i in 0..N_CORE {
            out[(i, j)] = (p[i] - m[i]) / (2.0 * h);
        }
    };
    let mut b = DMatrix::zeros(n, N_INPUTS);
    let mut b1 = DMatrix::zeros(n, N_INPUTS);
    let mut b2 = DMatrix::zeros(n, N_INPUTS);
    let zero = [0.0; N_INPUTS];
    // A frozen input's columns stay zero: the plant does not feel it.
    for j in (0..N_INPUTS).filter(|&j| !reduction.frozen[j]) {
        let h = if j == 0 {
            1e-3 * u0[0].abs().max(1.0)
        } else {
            1e-5
        };
        column(
            &|s| {
                let mut u = u0;
                u[j] += s;
                point.controls.with_values(&u).inputs()
            },
            h,
            &mut b,
            j,
        );
        // Thrust, elevator and rudder are massless and rate-free.
        if j >= 3 {
            let unit = |s: f64| {
                let mut v = zero;
                v[j] = s;
                v
            };
            column(
                &|s| moving_inputs(&point.controls, &unit(s), &zero),
                1e-4,
                &mut b1,
                j,
            );
            column(
                &|s| moving_inputs(&point.controls, &zero, &unit(s)),
                1e-2,
                &mut b2,
                j,
            );
        }
    }
    LinearModel { a, b, b1, b2 }
}

/// The air-motion matrix `E` at a trim point (rows the error states of
/// [`LinearModel`], [`N_GUST`] columns): the error rate's response to the
/// air's velocity in body axes (m/s, the direction it moves) and to its
/// rotation `(p_g, q_g, r_g)` (rad/s), as the stations see them
/// ([`Model::rhs_air`]), by the central differences of `B`. Computed only
/// when the air moves ([`FeedbackSettings::gust_feedforward`]): still-air
/// designs do not pay for it.
pub fn gust_model(model: &Model, point: &TrimPoint) -> DMatrix<f64> {
    let x_tr = point.state(model);
    let inputs = point.controls.inputs();
    let n = N_CORE + N_INT;
    let c_nb = dcm_from_quat(&x_tr.fixed_rows::<4>(QUAT).into_owned());
    let mut e = DMatrix::zeros(n, N_GUST);
    for j in 0..N_GUST {
        let h = if j < 3 {
            1e-4 * point.target.speed.max(1.0)
        } else {
            1e-5
        };
        let rate = |s: f64| {
            let mut unit = Vector3::zeros();
            unit[j % 3] = s;
            let air = if j < 3 {
                AirMotion {
                    wind_n: c_nb * unit,
                    rot_b: Vector3::zeros(),
                }
            } else {
                AirMotion {
                    wind_n: Vector3::zeros(),
                    rot_b: unit,
                }
            };
            let g = |x: &StateVec| model.rhs_air(x, &inputs, &air);
            error_rate(&g, &x_tr, &ErrVec::zeros())
        };
        let (p, m) = (rate(h), rate(-h));
        for i in 0..N_CORE {
            e[(i, j)] = (p[i] - m[i]) / (2.0 * h);
        }
    }
    e
}

pub(super) fn steps_of(s: &JacobianSteps, j: usize) -> f64 {
    match j / 3 {
        0 => s.vel,
        1 => s.omega,
        _ => s.att,
    }
}

/// Five-point Gauss–Legendre nodes and weights on [−1, 1].
pub(super) const GAUSS5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Discretization over one tick of `dt` for the vehicle's actuators: the
/// command `u_k` is reached at the *end* of the tick along the perfect
/// actuator's cubic segment ([`crate::guidance::actuator::perfect_segment`])
/// from the previous command `u_{k−1}` and rate `r_{k−1}`. With
/// `E(s) = exp(A s)`,
///
/// ```text
/// x_{k+1} = E(h) x_k + ∫₀ʰ E(h − s) [B u(s) + B1 u̇(s) + B2 ü(s)] ds
///         = Φ x_k + P₀ u_{k−1} + P₁ r_{k−1} + P₂ u_k,
/// ```
///
/// the integral by five-point Gauss–Legendre (the segment is a cubic and
/// `E` smooth: the rule is exact to ~(‖A‖h)¹⁰). The discrete state is
/// `ξ = [x; u_{k−1}; r_{k−1}]`, `r_k = (u_k − u_{k−1})/h`:
/// `Ad = [[Φ, P₀, P₁], [0, 0, 0], [0, −I/h, 0]]`, `Bd = [[P₂], [I], [I/h]]`.
///
/// A zero-order-hold design that ignores the ramp and the wing's momentum
/// puts a pole near −1.9: the loop flutters tick to tick.
pub fn discretize_actuated(lin: &LinearModel, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    use crate::guidance::actuator::perfect_segment;
    let (n, m) = (lin.a.nrows(), lin.b.ncols());
    let phi = (&lin.a * dt).exp();
    let mut p = [
        DMatrix::zeros(n, m),
        DMatrix::zeros(n, m),
        DMatrix::zeros(n, m),
    ];
    for (xi, wi) in GAUSS5 {
        let s = 0.5 * dt * (1.0 + xi);
        let e = (&lin.a * (dt - s)).exp();
        let w = 0.5 * dt * wi;
        // Unit responses of the segment to u_{k−1}, r_{k−1}, u_k.
        let basis = [
            perfect_segment(dt, 1.0, 0.0, 0.0, s),
            perfect_segment(dt, 0.0, 1.0, 0.0, s),
            perfect_segment(dt, 0.0, 0.0, 1.0, s),
        ];
        for (pk, (y, v, a)) in p.iter_mut().zip(basis) {
            let f = &lin.b * y + &lin.b1 * v + &lin.b2 * a;
            *pk += &e * f * w;
        }
    }
    let mut ad = DMatrix::zeros(n + 2 * m, n + 2 * m);
    ad.view_mut((0, 0), (n, n)).copy_from(&phi);
    ad.view_mut((0, n), (n, m)).copy_from(&p[0]);
    ad.view_mut((0, n + m), (n, m)).copy_from(&p[1]);
    for i in 0..m {
        ad[(n + 2 * m - m + i, n + i)] = -1.0 / dt;
    }
    let mut bd = DMatrix::zeros(n + 2 * m, m);
    bd.view_mut((0, 0), (n, m)).copy_from(&p[2]);
    for i in 0..m {
        bd[(n + i, i)] = 1.0;
        bd[(n + m + i, i)] = 1.0 / dt;
    }
    (ad, bd)
}
