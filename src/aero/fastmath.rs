//! A fast, exactly odd `atan2` for the blade-element strips.
//!
//! [`atan2_odd`] replaces the C library's `atan2` (≈ 12 ns a call on the
//! reference machine, 32 calls per right-hand side) in the strip loads. It is
//! built so that the flight model keeps its exact mirror symmetries:
//!
//! * **exactly odd**: `atan2_odd(-y, x) == -atan2_odd(y, x)` bit for bit for
//!   every `x`, `y` (the magnitude is computed from `|y|`, the sign of `y`
//!   is applied last), including signed zeros;
//! * the result lies in `[-π, π]`, with `atan2_odd(±0, x < 0) = ±π` and
//!   `atan2_odd(±0, +0) = ±0` like `f64::atan2`;
//! * **accuracy**: |error| ≤ 2e-15 rad over the whole circle (a few units
//!   in the last place; tested against `f64::atan2` in the unit tests
//!   below; the polynomial alone is good to 3e-16 in its reduced range).
//!
//! Method: octant reduction on `(|y|, |x|)` to `|z| ≤ tan(π/8)` with one
//! division (`z = ay/ax`, `−ax/ay` or `(ay − ax)/(ay + ax)`), an odd
//! degree-19 polynomial for `atan z` (weighted least squares on Chebyshev
//! nodes, near-minimax), then `π/4`, `π/2`, `π − ·` and the sign.
//! Non-finite input: NaN in gives NaN out; `(±∞, ±∞)` gives NaN (the strips
//! never see it; `f64::atan2` would give a multiple of π/4).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// tan(π/8) = √2 − 1.
const TAN_PI_8: f64 = 0.414_213_562_373_095_03;

/// Coefficients of `atan z = z + z·s·(C0 + s·(C1 + …))`, `s = z²`,
/// `|z| ≤ tan(π/8)`.
const C: [f64; 9] = [
    -0.3333333333314515,
    0.19999999965815057,
    -0.1428571195415883,
    0.11111029070233669,
    -0.0908921710200291,
    0.07670604821571152,
    -0.06489862879320532,
    0.0497664221304054,
    -0.02471482388735716,
];

/// `atan z` for `|z| ≤ tan(π/8)` (odd in z).
#[inline(always)]
fn atan_reduced(z: f64) -> f64 {
    let s = z * z;
    // Two independent Horner chains in s² (shorter dependency chain).
    let s2 = s * s;
    let even = C[0] + s2 * (C[2] + s2 * (C[4] + s2 * (C[6] + s2 * C[8])));
    let odd = C[1] + s2 * (C[3] + s2 * (C[5] + s2 * C[7]));
    let p = even + s * odd;
    z + z * s * p
}

/// `atan2(y, x)` in `[-π, π]`, exactly odd in `y` (see the module docs for
/// the error bound and the special cases).
#[inline(always)]
pub fn atan2_odd(y: f64, x: f64) -> f64 {
    let ay = y.abs();
    let ax = x.abs();
    // Angle of (ax, ay) in [0, π/2].
    let a = if ay <= TAN_PI_8 * ax {
        // Also (0, 0): 0/0 is avoided by the branch below.
        if ax == 0.0 {
            0.0
        } else {
            atan_reduced(ay / ax)
        }
    } else if ax <= TAN_PI_8 * ay {
        FRAC_PI_2 - atan_reduced(ax / ay)
    } else {
        FRAC_PI_4 + atan_reduced((ay - ax) / (ay + ax))
    };
    let a = if x.is_sign_negative() { PI - a } else { a };
    // NaN input: `a` is NaN (every comparison above is false and the last
    // branch divides NaN), and copysign keeps it NaN.
    a.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    use crate::aero::test_rng::Lcg;

    /// The documented error bound (2e-15 rad) against the C library over
    /// the whole circle, at many scales, and exact oddness.
    #[test]
    fn accurate_and_exactly_odd() {
        let mut rng = Lcg(2024);
        let mut worst: f64 = 0.0;
        for k in 0..400_000 {
            let th = (rng.next_f64() * 2.0 - 1.0) * PI;
            let r = 10f64.powf(rng.next_f64() * 12.0 - 6.0);
            let (mut y, mut x) = (r * th.sin(), r * th.cos());
            if k % 7 == 0 {
                // Near the octant boundaries and the axes.
                let b = [0.0, TAN_PI_8, 1.0, 1.0 / TAN_PI_8, 1e300][k % 5];
                x = r;
                y = r * b * (1.0 + (rng.next_f64() - 0.5) * 1e-12);
            }
            let got = atan2_odd(y, x);
            let want = y.atan2(x);
            worst = worst.max((got - want).abs());
            assert_eq!(atan2_odd(-y, x).to_bits(), (-got).to_bits(), "({y}, {x})");
            assert!((-PI..=PI).contains(&got));
        }
        assert!(worst <= 2e-15, "max |error| {worst:e} rad");
    }

    /// What the fast atan2 changes in the section coefficients the strips
    /// use: over a dense sweep of flow directions (10⁶ over the circle, plus
    /// 10⁵ over ±30°), |Δcl|, |Δcd|, |Δcm| of the default table at
    /// `atan2_odd` vs at `f64::atan2` stay below 1e-13 (6e-15 observed), ten orders of
    /// magnitude below the data's own resolution (cl, cd tabulated to
    /// 1e-4..1e-3).
    #[test]
    fn section_coefficients_change_by_less_than_1e_13() {
        let t = crate::aero::SectionTable::naca0012_default();
        let mut worst = [0.0f64; 3];
        let n = 1_000_000;
        let m = 100_000;
        for k in 0..n + m {
            let th = if k < n {
                -PI + TAU * (k as f64 + 0.37) / n as f64
            } else {
                (-30.0 + 60.0 * (k - n) as f64 / m as f64).to_radians()
            };
            let (vn, vc) = (25.0 * th.sin(), 25.0 * th.cos());
            let a = t.coeffs(atan2_odd(vn, vc));
            let b = t.coeffs(vn.atan2(vc));
            worst[0] = worst[0].max((a.cl - b.cl).abs());
            worst[1] = worst[1].max((a.cd - b.cd).abs());
            worst[2] = worst[2].max((a.cm - b.cm).abs());
        }
        println!(
            "max |dcl| {:e}, |dcd| {:e}, |dcm| {:e}",
            worst[0], worst[1], worst[2]
        );
        assert!(worst.iter().all(|&w| w < 1e-13), "{worst:?}");
    }

    #[test]
    fn special_values() {
        assert_eq!(atan2_odd(0.0, 1.0).to_bits(), 0f64.to_bits());
        assert_eq!(atan2_odd(-0.0, 1.0).to_bits(), (-0f64).to_bits());
        assert_eq!(atan2_odd(0.0, -1.0), PI);
        assert_eq!(atan2_odd(-0.0, -1.0), -PI);
        assert_eq!(atan2_odd(0.0, 0.0), 0.0);
        assert_eq!(atan2_odd(0.0, -0.0), PI);
        assert_eq!(atan2_odd(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2_odd(-1.0, 0.0), -FRAC_PI_2);
        assert_eq!(atan2_odd(1.0, 1.0), FRAC_PI_4);
        assert!(atan2_odd(f64::NAN, 1.0).is_nan());
        assert!(atan2_odd(1.0, f64::NAN).is_nan());
        assert!((atan2_odd(1.0, f64::INFINITY)).abs() < 1e-300);
        assert_eq!(atan2_odd(f64::INFINITY, 1.0), FRAC_PI_2);
    }
}
