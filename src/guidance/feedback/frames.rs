//! The path frame the feedback's errors are taken in: a state expressed in
//! it, and the quaternion of a rotation matrix.

use super::*;

/// The state `x` (NED) expressed in a path frame: rotated by `c_np`ᵀ
/// (path → NED rotation) about `origin` (the path frame's origin in NED).
pub fn to_path_frame(
    x: &StateVec,
    c_np: &nalgebra::Matrix3<f64>,
    origin: &Vector3<f64>,
) -> StateVec {
    use crate::dynamics::frames::{dcm_from_quat, quat_mul};
    use crate::dynamics::QUAT;
    let mut out = *x;
    let p = x.fixed_rows::<3>(POS).into_owned() - origin;
    out.fixed_rows_mut::<3>(POS)
        .copy_from(&(c_np.transpose() * p));
    let q_pn = quat_of_dcm(&c_np.transpose());
    let q = x.fixed_rows::<4>(QUAT).into_owned();
    let qp = quat_mul(&q_pn, &q);
    out.fixed_rows_mut::<4>(QUAT).copy_from(&qp);
    debug_assert!((dcm_from_quat(&qp) - c_np.transpose() * dcm_from_quat(&q)).norm() < 1e-9);
    out
}

/// Unit quaternion `(w, x, y, z)` of a rotation matrix (Shepperd).
pub fn quat_of_dcm(c: &nalgebra::Matrix3<f64>) -> nalgebra::Vector4<f64> {
    let tr = c[(0, 0)] + c[(1, 1)] + c[(2, 2)];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        nalgebra::Vector4::new(
            0.25 * s,
            (c[(2, 1)] - c[(1, 2)]) / s,
            (c[(0, 2)] - c[(2, 0)]) / s,
            (c[(1, 0)] - c[(0, 1)]) / s,
        )
    } else if c[(0, 0)] > c[(1, 1)] && c[(0, 0)] > c[(2, 2)] {
        let s = (1.0 + c[(0, 0)] - c[(1, 1)] - c[(2, 2)]).sqrt() * 2.0;
        nalgebra::Vector4::new(
            (c[(2, 1)] - c[(1, 2)]) / s,
            0.25 * s,
            (c[(0, 1)] + c[(1, 0)]) / s,
            (c[(0, 2)] + c[(2, 0)]) / s,
        )
    } else if c[(1, 1)] > c[(2, 2)] {
        let s = (1.0 + c[(1, 1)] - c[(0, 0)] - c[(2, 2)]).sqrt() * 2.0;
        nalgebra::Vector4::new(
            (c[(0, 2)] - c[(2, 0)]) / s,
            (c[(0, 1)] + c[(1, 0)]) / s,
            0.25 * s,
            (c[(1, 2)] + c[(2, 1)]) / s,
        )
    } else {
        let s = (1.0 + c[(2, 2)] - c[(0, 0)] - c[(1, 1)]).sqrt() * 2.0;
        nalgebra::Vector4::new(
            (c[(1, 0)] - c[(0, 1)]) / s,
            (c[(0, 2)] + c[(2, 0)]) / s,
            (c[(1, 2)] + c[(2, 1)]) / s,
            0.25 * s,
        )
    };
    q.normalize()
}
