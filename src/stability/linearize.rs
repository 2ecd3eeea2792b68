//! Numerical linearization of the nonlinear model in 12-state error
//! coordinates (see the module docs of [`crate::stability`]).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector4};

use crate::dynamics::frames::{dcm_from_quat, quat_from_rotvec, quat_mul};
use crate::dynamics::{Inputs, Model, StateVec, OMEGA, POS, QUAT, VEL};
use crate::trim::TrimPoint;

/// Dimension of the error state `δx = [δv_b, δω_b, δθ, δr_n]`.
pub const N_ERR: usize = 12;
/// Error-state vector.
pub type ErrVec = SVector<f64, N_ERR>;
/// Error-state matrix.
pub type ErrMatrix = SMatrix<f64, N_ERR, N_ERR>;
/// Index of δv_b (body velocity perturbation, m/s) in the error state.
pub const E_VEL: usize = 0;
/// Index of δω_b (body rate perturbation, rad/s).
pub const E_OMEGA: usize = 3;
/// Index of δθ (body-frame attitude rotation vector, rad).
pub const E_ATT: usize = 6;
/// Index of δr_n (NED position perturbation, m).
pub const E_POS: usize = 9;

/// Central-difference steps of the Jacobian, one per error-state block.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JacobianSteps {
    /// Velocity step, m/s.
    pub vel: f64,
    /// Rate step, rad/s.
    pub omega: f64,
    /// Attitude step, rad.
    pub att: f64,
    /// Position step, m.
    pub pos: f64,
}

impl JacobianSteps {
    /// The default steps at airspeed `speed`: `1e-5·U` m/s, `1e-5·U/(1 m)`
    /// rad/s, `1e-5` rad and `1e-2` m. These are near the `ε^{1/3}·scale`
    /// optimum of a central difference (truncation `O(h²)` against rounding
    /// `O(ε/h)`), with the scale of a rate taken as U over a 1 m arm (the
    /// wing semispan is 0.8 m), so that every perturbation changes the local
    /// station velocities by ~`1e-5·U`.
    pub fn for_speed(speed: f64) -> Self {
        let u = speed.abs().max(1.0);
        Self {
            vel: 1e-5 * u,
            omega: 1e-5 * u,
            att: 1e-5,
            pos: 1e-2,
        }
    }

    /// All steps multiplied by `k` (for convergence checks).
    pub fn scaled(&self, k: f64) -> Self {
        Self {
            vel: self.vel * k,
            omega: self.omega * k,
            att: self.att * k,
            pos: self.pos * k,
        }
    }

    fn step(&self, j: usize) -> f64 {
        match j / 3 {
            0 => self.vel,
            1 => self.omega,
            2 => self.att,
            _ => self.pos,
        }
    }
}

/// The linearized model `δẋ = A δx` about a trim state.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// The Jacobian in error coordinates `[δv_b, δω_b, δθ, δr_n]`.
    pub a: ErrMatrix,
    /// The trim state (13-state form).
    pub x_trim: StateVec,
    /// The (constant) inputs of the trim.
    pub inputs: Inputs,
    /// Error-coordinate rate at δx = 0: the trim residual (`v̇`, `ω̇` and,
    /// for an exact straight-flight trim, zeros elsewhere).
    pub residual: ErrVec,
    /// Difference steps used.
    pub steps: JacobianSteps,
}

impl Linearization {
    /// The full state for an error state (the retraction
    /// `q = q_tr ⊗ exp(δθ/2)`, `v = v_tr + δv`, …).
    pub fn state_of(&self, dx: &ErrVec) -> StateVec {
        retract(&self.x_trim, dx)
    }

    /// The 9×9 block in `[δv_b, δω_b, δθ]` (closed: nothing depends on
    /// position).
    pub fn a9(&self) -> SMatrix<f64, 9, 9> {
        self.a.fixed_view::<9, 9>(0, 0).into_owned()
    }
}

/// Skew-symmetric cross-product matrix.
pub(crate) fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Quaternion conjugate (inverse of a unit quaternion).
pub(crate) fn quat_conj(q: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(q[0], -q[1], -q[2], -q[3])
}

/// Rotation vector θ of a unit quaternion (`q = exp(θ/2)`), shortest way.
pub(crate) fn rotvec_from_quat(q: &Vector4<f64>) -> Vector3<f64> {
    let q = q.normalize();
    let (w, v) = if q[0] < 0.0 {
        (-q[0], -Vector3::new(q[1], q[2], q[3]))
    } else {
        (q[0], Vector3::new(q[1], q[2], q[3]))
    };
    let s = v.norm();
    if s < 1e-12 {
        return 2.0 * v;
    }
    let angle = 2.0 * s.atan2(w);
    v * (angle / s)
}

/// Inverse of the right Jacobian of SO(3): `θ̇ = J_r⁻¹(θ) ω_rel`.
fn right_jacobian_inv(th: &Vector3<f64>) -> Matrix3<f64> {
    let a = th.norm();
    let k = skew(th);
    let c = if a < 1e-4 {
        1.0 / 12.0 + a * a / 720.0
    } else {
        1.0 / (a * a) - (1.0 + a.cos()) / (2.0 * a * a.sin())
    };
    Matrix3::identity() + 0.5 * k + c * k * k
}

/// `x = x_tr ⊞ δx`.
pub(crate) fn retract(x_tr: &StateVec, dx: &ErrVec) -> StateVec {
    let mut x = *x_tr;
    let q_tr = x_tr.fixed_rows::<4>(QUAT).into_owned();
    let th = dx.fixed_rows::<3>(E_ATT).into_owned();
    let q = quat_mul(&q_tr, &quat_from_rotvec(&th));
    x.fixed_rows_mut::<4>(QUAT).copy_from(&q);
    for i in 0..3 {
        x[VEL + i] += dx[E_VEL + i];
        x[OMEGA + i] += dx[E_OMEGA + i];
        x[POS + i] += dx[E_POS + i];
    }
    x
}

/// `δx = x ⊟ x_tr`.
pub(crate) fn local(x_tr: &StateVec, x: &StateVec) -> ErrVec {
    let mut dx = ErrVec::zeros();
    let q_tr = x_tr.fixed_rows::<4>(QUAT).into_owned();
    let q = x.fixed_rows::<4>(QUAT).into_owned();
    let th = rotvec_from_quat(&quat_mul(&quat_conj(&q_tr), &q));
    dx.fixed_rows_mut::<3>(E_ATT).copy_from(&th);
    for i in 0..3 {
        dx[E_VEL + i] = x[VEL + i] - x_tr[VEL + i];
        dx[E_OMEGA + i] = x[OMEGA + i] - x_tr[OMEGA + i];
        dx[E_POS + i] = x[POS + i] - x_tr[POS + i];
    }
    dx
}

/// The exact error-coordinate rate `δẋ(δx)` for a rhs `f` about `x_tr`
/// (reference: the trim motion with constant body velocity and rates; for
/// `ω_tr = 0` the straight line `r_tr(t) = r_tr + C_nb v_tr t`).
pub(crate) fn error_rate<F: Fn(&StateVec) -> StateVec>(
    f: &F,
    x_tr: &StateVec,
    dx: &ErrVec,
) -> ErrVec {
    let x = retract(x_tr, dx);
    let xd = f(&x);
    let mut r = ErrVec::zeros();
    for i in 0..3 {
        r[E_VEL + i] = xd[VEL + i];
        r[E_OMEGA + i] = xd[OMEGA + i];
    }
    let th = dx.fixed_rows::<3>(E_ATT).into_owned();
    let c_e = dcm_from_quat(&quat_from_rotvec(&th));
    let w = x.fixed_rows::<3>(OMEGA).into_owned();
    let w_tr = x_tr.fixed_rows::<3>(OMEGA).into_owned();
    let th_dot = right_jacobian_inv(&th) * (w - c_e.transpose() * w_tr);
    r.fixed_rows_mut::<3>(E_ATT).copy_from(&th_dot);
    let c = dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned());
    let c_tr = dcm_from_quat(&x_tr.fixed_rows::<4>(QUAT).into_owned());
    let v = x.fixed_rows::<3>(VEL).into_owned();
    let v_tr = x_tr.fixed_rows::<3>(VEL).into_owned();
    r.fixed_rows_mut::<3>(E_POS)
        .copy_from(&(c * v - c_tr * v_tr));
    r
}

/// Central-difference Jacobian of any 13-state rhs `f` in error coordinates
/// about `x_tr`; returns `(A, δẋ(0))`.
pub fn jacobian<F: Fn(&StateVec) -> StateVec>(
    f: &F,
    x_tr: &StateVec,
    steps: &JacobianSteps,
) -> (ErrMatrix, ErrVec) {
    let mut a = ErrMatrix::zeros();
    for j in 0..N_ERR {
        let h = steps.step(j);
        let mut d = ErrVec::zeros();
        d[j] = h;
        let fp = error_rate(f, x_tr, &d);
        let fm = error_rate(f, x_tr, &(-d));
        a.set_column(j, &((fp - fm) / (2.0 * h)));
    }
    (a, error_rate(f, x_tr, &ErrVec::zeros()))
}

/// Linearize the model at a state with constant inputs.
pub fn linearize_state(
    model: &Model,
    x_trim: &StateVec,
    inputs: &Inputs,
    steps: &JacobianSteps,
) -> Linearization {
    let mut x_tr = *x_trim;
    crate::dynamics::normalize_quat(&mut x_tr);
    let f = |x: &StateVec| model.rhs(x, inputs);
    let (a, residual) = jacobian(&f, &x_tr, steps);
    Linearization {
        a,
        x_trim: x_tr,
        inputs: *inputs,
        residual,
        steps: *steps,
    }
}

/// Linearize the model at a trim point (Pons & Cirak Eq. 5–6), with the
/// default steps [`JacobianSteps::for_speed`].
pub fn linearize(model: &Model, point: &TrimPoint) -> Linearization {
    linearize_state(
        model,
        &point.state(model),
        &point.controls.inputs(),
        &JacobianSteps::for_speed(point.target.speed),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::frames::{quat_derivative, quat_from_euler};

    /// A synthetic rigid body whose accelerations are linear in (v, ω) plus
    /// gravity: `v̇ = K1 (v − v0) + K2 ω + C_nbᵀ g_n`, `ω̇ = K3 (v − v_tr) + K4 ω`,
    /// with exact quaternion and position kinematics. Its error-coordinate
    /// Jacobian is known in closed form.
    #[test]
    fn linearizes_a_known_system() {
        let k = |s: f64| {
            Matrix3::from_fn(|i, j| {
                s * (((i * 3 + j) * (i + 2)) as f64 * 0.37).sin() + if i == j { s } else { 0.0 }
            })
        };
        let (k1, k2, k3, k4) = (k(1.0), k(0.5), k(-0.2), k(2.0));
        let g_n = Vector3::new(0.0, 0.0, 9.81);
        let q_tr = quat_from_euler(0.2, 0.3, -0.4);
        let c_tr = dcm_from_quat(&q_tr);
        let v_tr = Vector3::new(24.0, 1.5, 3.0);
        let v0 = v_tr - k1.try_inverse().unwrap() * (-(c_tr.transpose() * g_n));
        let f = |x: &StateVec| {
            let q = x.fixed_rows::<4>(QUAT).into_owned();
            let v = x.fixed_rows::<3>(VEL).into_owned();
            let w = x.fixed_rows::<3>(OMEGA).into_owned();
            let c = dcm_from_quat(&q);
            let mut d = StateVec::zeros();
            d.fixed_rows_mut::<3>(POS).copy_from(&(c * v));
            d.fixed_rows_mut::<4>(QUAT)
                .copy_from(&quat_derivative(&q, &w));
            d.fixed_rows_mut::<3>(VEL)
                .copy_from(&(k1 * (v - v0) + k2 * w + c.transpose() * g_n));
            d.fixed_rows_mut::<3>(OMEGA)
                .copy_from(&(k3 * (v - v_tr) + k4 * w));
            d
        };
        let mut x_tr = StateVec::zeros();
        x_tr.fixed_rows_mut::<4>(QUAT).copy_from(&q_tr);
        x_tr.fixed_rows_mut::<3>(VEL).copy_from(&v_tr);
        x_tr[POS] = 100.0;
        let (a, res) = jacobian(&f, &x_tr, &JacobianSteps::for_speed(25.0));
        // Closed form. Gravity in body axes: C(q_tr e)ᵀ g = (I − [δθ]×) g_b.
        let g_b = c_tr.transpose() * g_n;
        let mut e = ErrMatrix::zeros();
        e.fixed_view_mut::<3, 3>(E_VEL, E_VEL).copy_from(&k1);
        e.fixed_view_mut::<3, 3>(E_VEL, E_OMEGA).copy_from(&k2);
        e.fixed_view_mut::<3, 3>(E_VEL, E_ATT)
            .copy_from(&skew(&g_b));
        e.fixed_view_mut::<3, 3>(E_OMEGA, E_VEL).copy_from(&k3);
        e.fixed_view_mut::<3, 3>(E_OMEGA, E_OMEGA).copy_from(&k4);
        e.fixed_view_mut::<3, 3>(E_ATT, E_OMEGA)
            .copy_from(&Matrix3::identity());
        e.fixed_view_mut::<3, 3>(E_POS, E_VEL).copy_from(&c_tr);
        e.fixed_view_mut::<3, 3>(E_POS, E_ATT)
            .copy_from(&(-c_tr * skew(&v_tr)));
        let err = (a - e).abs().max();
        assert!(err < 1e-7, "max |A − A_exact| = {err:e}\n{a}\n{e}");
        assert!(res.norm() < 1e-9, "trim residual {res}");
    }

    #[test]
    fn retraction_and_local_coordinates_invert() {
        let mut x = StateVec::zeros();
        x.fixed_rows_mut::<4>(QUAT)
            .copy_from(&quat_from_euler(0.1, -0.7, 2.0));
        x[VEL] = 25.0;
        let dx =
            ErrVec::from_fn(|i, _| 0.01 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 });
        let back = local(&x, &retract(&x, &dx));
        assert!((back - dx).norm() < 1e-13);
        // The attitude rate: J_r⁻¹ against a finite difference of log.
        let th = Vector3::new(0.4, -0.3, 0.9);
        let w = Vector3::new(0.3, 1.0, -0.5);
        let h = 1e-6;
        let q = quat_from_rotvec(&th);
        let q2 = quat_mul(&q, &quat_from_rotvec(&(w * h)));
        let fd = (rotvec_from_quat(&q2) - th) / h;
        assert!((fd - right_jacobian_inv(&th) * w).norm() < 1e-5);
    }
}
