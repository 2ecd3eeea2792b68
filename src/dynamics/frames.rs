//! Frames and attitude: quaternions, direction-cosine matrices, Euler angles.
//!
//! One convention everywhere: the unit quaternion `q = (w, x, y, z)` (Hamilton
//! product) rotates body vectors into NED, `v_n = C_nb(q) v_b`. Euler angles
//! are the aerospace 3-2-1 sequence (yaw ψ about z, then pitch θ about y, then
//! roll φ about x), used only for input and reporting: the state carries the
//! quaternion, so there is no gimbal lock (the 3-2-1 angles themselves are
//! singular at θ = ±90°, where roll and yaw become one and `euler_321` picks
//! roll = 0 continuity-free; use the quaternion there).

use nalgebra::{Matrix3, Vector3, Vector4};

/// Direction-cosine matrix `C_nb` (body → NED) of a quaternion `(w, x, y, z)`.
/// The quaternion is normalised first.
#[inline]
pub fn dcm_from_quat(q: &Vector4<f64>) -> Matrix3<f64> {
    let n = q.norm();
    let (w, x, y, z) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// Quaternion `(w, x, y, z)` of 3-2-1 Euler angles (roll φ, pitch θ, yaw ψ).
pub fn quat_from_euler(roll: f64, pitch: f64, yaw: f64) -> Vector4<f64> {
    let (sr, cr) = (0.5 * roll).sin_cos();
    let (sp, cp) = (0.5 * pitch).sin_cos();
    let (sy, cy) = (0.5 * yaw).sin_cos();
    Vector4::new(
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
}

/// 3-2-1 Euler angles `(roll, pitch, yaw)` of a body → NED matrix.
pub fn euler_321(c_nb: &Matrix3<f64>) -> (f64, f64, f64) {
    let pitch = (-c_nb[(2, 0)]).clamp(-1.0, 1.0).asin();
    let roll = c_nb[(2, 1)].atan2(c_nb[(2, 2)]);
    let yaw = c_nb[(1, 0)].atan2(c_nb[(0, 0)]);
    (roll, pitch, yaw)
}

/// Quaternion kinematics `q̇ = ½ q ⊗ (0, ω_b)`.
#[inline]
pub fn quat_derivative(q: &Vector4<f64>, w_b: &Vector3<f64>) -> Vector4<f64> {
    let (q0, qv) = (q[0], Vector3::new(q[1], q[2], q[3]));
    let d = q0 * w_b + qv.cross(w_b);
    0.5 * Vector4::new(-qv.dot(w_b), d.x, d.y, d.z)
}

/// Hamilton product `a ⊗ b` of quaternions `(w, x, y, z)`.
pub fn quat_mul(a: &Vector4<f64>, b: &Vector4<f64>) -> Vector4<f64> {
    let av = Vector3::new(a[1], a[2], a[3]);
    let bv = Vector3::new(b[1], b[2], b[3]);
    let v = a[0] * bv + b[0] * av + av.cross(&bv);
    Vector4::new(a[0] * b[0] - av.dot(&bv), v.x, v.y, v.z)
}

/// Quaternion of a rotation vector `θ` (axis · angle), `exp(θ/2)`.
pub fn quat_from_rotvec(theta: &Vector3<f64>) -> Vector4<f64> {
    let a = theta.norm();
    if a < 1e-12 {
        return Vector4::new(1.0, 0.5 * theta.x, 0.5 * theta.y, 0.5 * theta.z).normalize();
    }
    let (s, c) = (0.5 * a).sin_cos();
    let k = s / a;
    Vector4::new(c, k * theta.x, k * theta.y, k * theta.z)
}

/// Angle of attack `α = atan2(w, u)` and sideslip `β = asin(v / |V|)` of a
/// body-axis velocity, with the airspeed `|V|`.
#[inline]
pub fn air_angles(v_b: &Vector3<f64>) -> (f64, f64, f64) {
    let speed = v_b.norm();
    let alpha = v_b.z.atan2(v_b.x);
    let beta = if speed > 0.0 {
        (v_b.y / speed).clamp(-1.0, 1.0).asin()
    } else {
        0.0
    };
    (alpha, beta, speed)
}

pub use crate::aircraft::geometry::{rot_x, rot_y, rot_z};

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn euler_round_trip(r in -3.1f64..3.1, p in -1.5f64..1.5, y in -3.1f64..3.1) {
            let c = dcm_from_quat(&quat_from_euler(r, p, y));
            let (r2, p2, y2) = euler_321(&c);
            prop_assert!((r - r2).abs() < 1e-9 && (p - p2).abs() < 1e-9 && (y - y2).abs() < 1e-9);
            // Same as the matrix product Rz Ry Rx.
            let m = rot_z(y) * rot_y(p) * rot_x(r);
            prop_assert!((m - c).norm() < 1e-12);
        }

        #[test]
        fn dcm_is_orthonormal(w in -1.0f64..1.0, x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0) {
            let q = Vector4::new(w, x, y, z);
            prop_assume!(q.norm() > 1e-3);
            let c = dcm_from_quat(&q);
            prop_assert!((c * c.transpose() - Matrix3::identity()).norm() < 1e-12);
            prop_assert!((c.determinant() - 1.0).abs() < 1e-12);
        }

        #[test]
        fn product_composes_rotations(a in prop::array::uniform3(-2.0f64..2.0), b in prop::array::uniform3(-2.0f64..2.0)) {
            let qa = quat_from_rotvec(&Vector3::from(a));
            let qb = quat_from_rotvec(&Vector3::from(b));
            let lhs = dcm_from_quat(&quat_mul(&qa, &qb));
            let rhs = dcm_from_quat(&qa) * dcm_from_quat(&qb);
            prop_assert!((lhs - rhs).norm() < 1e-12);
        }
    }

    #[test]
    fn quaternion_rate_matches_finite_difference() {
        let q = quat_from_euler(0.3, -0.4, 1.2);
        let w = Vector3::new(0.7, -0.2, 0.5);
        let h = 1e-6;
        let q2 = quat_mul(&q, &quat_from_rotvec(&(w * h)));
        let fd = (q2 - q) / h;
        assert!((fd - quat_derivative(&q, &w)).norm() < 1e-6);
    }

    #[test]
    fn air_angles_level_flight() {
        let (a, b, s) = air_angles(&Vector3::new(25.0 * 0.3f64.cos(), 0.0, 25.0 * 0.3f64.sin()));
        assert!((a - 0.3).abs() < 1e-12 && b.abs() < 1e-12 && (s - 25.0).abs() < 1e-12);
    }
}
