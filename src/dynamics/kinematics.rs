//! Prescribed wing motion: orientation, relative angular velocity and
//! acceleration, centre-of-mass motion of each wing relative to the fuselage.
//!
//! Rotation order (see [`crate::aircraft`]): intrinsic Z (sweep) → X
//! (dihedral) → Y (incidence), `R_bw = Rz(a) Rx(b) Ry(c)` with signed angles
//! `(a, b, c) = (Λ, −Γ, i)` for the right wing and `(−Λ, Γ, i)` for the left,
//! so equal morph angles give a mirror-symmetric shape. The relative angular
//! velocity is `u = ȧ e_z + ḃ e_x' + ċ e_y''` with the intermediate axes
//! `e_x' = Rz(a) x̂`, `e_y'' = Rz(a) Rx(b) ŷ`; its body-frame derivative adds
//! the rotation of those axes, `u̇ = ä e_z + b̈ e_x' + c̈ e_y'' + ḃ ė_x' + ċ ė_y''`.

use nalgebra::{Matrix3, Vector3};

pub use crate::aircraft::geometry::{hinge_b, wing_rotation, Side, DIHEDRAL, INCIDENCE, SWEEP};
use crate::aircraft::BodyInertia;

/// Prescribed morph of one wing: angles `[sweep, dihedral, incidence]` (rad)
/// and their first and second time derivatives.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WingMorph {
    /// Angles, rad.
    pub angles: [f64; 3],
    /// Rates, rad/s.
    pub rates: [f64; 3],
    /// Accelerations, rad/s².
    pub accels: [f64; 3],
}

impl WingMorph {
    /// A wing held still at `angles`.
    pub fn fixed(angles: [f64; 3]) -> Self {
        Self {
            angles,
            ..Self::default()
        }
    }
}

/// Everything the equations of motion and the aerodynamics need about one
/// wing's prescribed motion, in body axes.
#[derive(Debug, Clone, Copy)]
pub struct WingKinematics {
    /// Wing → body rotation.
    pub r_bw: Matrix3<f64>,
    /// Relative angular velocity of the wing w.r.t. the fuselage.
    pub u_b: Vector3<f64>,
    /// Its body-frame time derivative.
    pub u_dot_b: Vector3<f64>,
    /// Hinge position.
    pub hinge_b: Vector3<f64>,
    /// Wing centre of mass `p`, its B-frame velocity `ṗ` and acceleration `p̈`.
    pub cg_b: Vector3<f64>,
    /// `ṗ`.
    pub cg_dot_b: Vector3<f64>,
    /// `p̈`.
    pub cg_ddot_b: Vector3<f64>,
    /// Central inertia in body axes `J = R J° Rᵀ`.
    pub inertia_b: Matrix3<f64>,
    /// Chord direction (towards the leading edge).
    pub chord_b: Vector3<f64>,
    /// Section normal (positive angle of attack is flow towards it).
    pub normal_b: Vector3<f64>,
    /// Unit span direction, root → tip.
    pub span_b: Vector3<f64>,
}

/// Kinematics of one wing for the prescribed morph.
pub fn wing_kinematics(
    side: Side,
    morph: &WingMorph,
    hinge_b: Vector3<f64>,
    body: &BodyInertia,
) -> WingKinematics {
    let sg = side.signs();
    let a = sg[0] * morph.angles[0];
    let b = sg[1] * morph.angles[1];
    let c = sg[2] * morph.angles[2];
    let (da, db, dc) = (
        sg[0] * morph.rates[0],
        sg[1] * morph.rates[1],
        sg[2] * morph.rates[2],
    );
    let (dda, ddb, ddc) = (
        sg[0] * morph.accels[0],
        sg[1] * morph.accels[1],
        sg[2] * morph.accels[2],
    );
    // R = Rz(a) Rx(b) Ry(c) in closed form (the zero entries of the
    // elementary rotations dropped: the same products and sums as the
    // matrix products, without the exact zeros).
    let (sa, ca) = a.sin_cos();
    let (sb, cb) = b.sin_cos();
    let (sc, cc) = c.sin_cos();
    // Rz(a) Rx(b), row by row.
    let (m01, m02) = (-sa * cb, sa * sb);
    let (m11, m12) = (ca * cb, -ca * sb);
    let r = Matrix3::new(
        ca * cc - m02 * sc,
        m01,
        ca * sc + m02 * cc,
        sa * cc - m12 * sc,
        m11,
        sa * sc + m12 * cc,
        -(cb * sc),
        sb,
        cb * cc,
    );
    let e1 = Vector3::z();
    // Rz(a) x̂ and Rz(a) Rx(b) ŷ.
    let e2 = Vector3::new(ca, sa, 0.0);
    let e3 = Vector3::new(m01, m11, sb);
    let u = da * e1 + db * e2 + dc * e3;
    let e2d = (da * e1).cross(&e2);
    let e3d = (da * e1 + db * e2).cross(&e3);
    let ud = dda * e1 + ddb * e2 + ddc * e3 + db * e2d + dc * e3d;
    let rho = r * side.mirror(body.cg);
    let rho_d = u.cross(&rho);
    let rho_dd = ud.cross(&rho) + u.cross(&rho_d);
    let span_sign = match side {
        Side::Right => 1.0,
        Side::Left => -1.0,
    };
    WingKinematics {
        r_bw: r,
        u_b: u,
        u_dot_b: ud,
        hinge_b,
        cg_b: hinge_b + rho,
        cg_dot_b: rho_d,
        cg_ddot_b: rho_dd,
        inertia_b: r * body.inertia * r.transpose(),
        chord_b: r.column(0).into_owned(),
        normal_b: r.column(2).into_owned(),
        span_b: span_sign * r.column(1).into_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aircraft::Aircraft;

    fn body() -> BodyInertia {
        Aircraft::default().wing_body()
    }

    #[test]
    fn signs_of_the_morph_angles() {
        let h = Vector3::zeros();
        for side in [Side::Left, Side::Right] {
            let k = |ang| wing_kinematics(side, &WingMorph::fixed(ang), h, &body());
            // Sweep back: tip moves aft.
            assert!(k([0.3, 0.0, 0.0]).span_b.x < -0.2);
            // Dihedral up: tip moves up (−z).
            assert!(k([0.0, 0.3, 0.0]).span_b.z < -0.2);
            // Incidence: leading edge up (chord tilts to −z).
            assert!(k([0.0, 0.0, 0.3]).chord_b.z < -0.2);
        }
        // Equal angles: mirror images.
        let ang = [0.2, -0.3, 0.4];
        let l = wing_kinematics(Side::Left, &WingMorph::fixed(ang), h, &body());
        let r = wing_kinematics(Side::Right, &WingMorph::fixed(ang), h, &body());
        assert!((Side::Left.mirror(r.cg_b) - l.cg_b).norm() < 1e-14);
        assert!((Side::Left.mirror(r.chord_b) - l.chord_b).norm() < 1e-14);
    }

    /// The analytic rates and accelerations match finite differences of the
    /// orientation along a smooth trajectory.
    #[test]
    fn rates_match_finite_differences() {
        let traj = |t: f64| {
            let ang = [0.3 * t.sin(), 0.5 * (1.3 * t).cos(), 0.2 * t * t];
            let rates = [0.3 * t.cos(), -0.65 * (1.3 * t).sin(), 0.4 * t];
            let accels = [-0.3 * t.sin(), -0.845 * (1.3 * t).cos(), 0.4];
            WingMorph {
                angles: ang,
                rates,
                accels,
            }
        };
        let h = 1e-5;
        let hinge = Vector3::new(0.8, 0.1, 0.0);
        for side in [Side::Left, Side::Right] {
            for &t in &[0.1, 0.7, 1.9] {
                let k = |t| wing_kinematics(side, &traj(t), hinge, &body());
                let (k0, kp, km) = (k(t), k(t + h), k(t - h));
                let rdot = (kp.r_bw - km.r_bw) / (2.0 * h);
                let w = rdot * k0.r_bw.transpose();
                let u_fd = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                assert!((u_fd - k0.u_b).norm() < 1e-8, "{side:?} u");
                let ud_fd = (kp.u_b - km.u_b) / (2.0 * h);
                assert!((ud_fd - k0.u_dot_b).norm() < 1e-7, "{side:?} udot");
                let pd_fd = (kp.cg_b - km.cg_b) / (2.0 * h);
                assert!((pd_fd - k0.cg_dot_b).norm() < 1e-9);
                let pdd_fd = (kp.cg_dot_b - km.cg_dot_b) / (2.0 * h);
                assert!((pdd_fd - k0.cg_ddot_b).norm() < 1e-7);
            }
        }
    }
}
