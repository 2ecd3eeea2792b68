//! The wings' geometry as the aircraft defines it: left and right, the
//! morph-angle triple, the rotation order of a wing (intrinsic Z (sweep) →
//! X (dihedral) → Y (incidence), `R_bw = Rz(a) Rx(b) Ry(c)` with signed
//! angles `(a, b, c) = (Λ, −Γ, i)` for the right wing and `(−Λ, Γ, i)` for
//! the left, so that equal morph angles give a mirror-symmetric shape) and
//! the root hinges. The mass properties here and the equations of motion
//! in [`crate::dynamics`] both use it.

use nalgebra::{Matrix3, Vector3};

use super::{v3, Aircraft};

/// Index of sweep in a morph-angle triple.
pub const SWEEP: usize = 0;
/// Index of dihedral in a morph-angle triple.
pub const DIHEDRAL: usize = 1;
/// Index of incidence in a morph-angle triple.
pub const INCIDENCE: usize = 2;

/// Left or right wing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The left (port) wing, span towards −y.
    Left,
    /// The right (starboard) wing, span towards +y.
    Right,
}

impl Side {
    /// Mirror a right-wing vector for this side (y → −y on the left).
    #[inline]
    pub fn mirror(self, v: Vector3<f64>) -> Vector3<f64> {
        match self {
            Side::Right => v,
            Side::Left => Vector3::new(v.x, -v.y, v.z),
        }
    }

    /// Signs of (sweep, dihedral, incidence) in the Z-X-Y rotation.
    #[inline]
    pub(crate) fn signs(self) -> [f64; 3] {
        match self {
            Side::Right => [1.0, -1.0, 1.0],
            Side::Left => [-1.0, 1.0, 1.0],
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// Rotation about x by `a` (active, right-handed).
#[inline]
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y by `a`.
#[inline]
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z by `a`.
#[inline]
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Orientation `R_bw` (wing → body) of a wing at the given angles.
pub fn wing_rotation(side: Side, angles: [f64; 3]) -> Matrix3<f64> {
    let s = side.signs();
    rot_z(s[0] * angles[0]) * rot_x(s[1] * angles[1]) * rot_y(s[2] * angles[2])
}

/// Root hinge position of a wing in body axes.
pub fn hinge_b(ac: &Aircraft, side: Side) -> Vector3<f64> {
    side.mirror(v3(ac.wing.hinge))
}
