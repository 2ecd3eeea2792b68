//! Plain trailing-edge flap (elevator, rudder) on a full-range section
//! table.
//!
//! # Signs
//! `delta > 0` moves the trailing edge towards the side of the section's
//! positive-alpha normal (the pressure side at positive alpha: trailing edge
//! *down* on an elevator), which **increases** cl at small alpha and gives a
//! nose-down cm increment. Alpha is the angle of attack of the *undeflected*
//! chord line (rad, any finite value); coefficients are as in
//! [`SectionTable`] (cm about the quarter chord of the undeflected chord,
//! positive nose-up, all based on the full chord c).
//!
//! # Model
//! E = cf/c is the flap chord ratio (hinge at x/c = 1 − E).
//!
//! 1. **Thin-airfoil (Glauert) constants** (`CONTROL_SURFACE_NOTES.md` §1;
//!    Houghton & Carpenter Eq. 4.52; Schlichting & Truckenbrodt Eq. 12.7):
//!    θf = arccos(2E − 1), τ = 1 − (θf − sin θf)/π,
//!    dcm/dδ = −½ sin θf (1 − cos θf). τ is split into the part that loads
//!    the leading edge like a change of incidence, k = 1 − θf/π (the A₀
//!    Fourier coefficient of the flap camber line), and the part that is
//!    pure camber lift, c = sin θf / π (A₁), with τ = k + c.
//! 2. **Large-deflection fall-off** η_d(|δ|) ([`deflection_effectiveness`]):
//!    the handbook trend for plain flaps (USAF DATCOM §6.1.1.1 K′, Roskam
//!    Part VI, Phillips §1.7; quoted *from memory* in the notes: ≈ 1 below
//!    about 10°, ≈ 0.5 at 40–60°). Ours is a smooth fit of that trend, not
//!    data: η_d = 1 up to 10°, η_d(50°) = 0.5, η_d(57.3°) = 0.45, and the
//!    effective deflection δₑ = η_d·δ increases monotonically with δ.
//! 3. **Attached flow** (flow attached on the main element, forward or
//!    reversed): the clean table is evaluated at the *leading-edge
//!    equivalent angle* αₗₑ = α + k·δₑ, and the camber part is added
//!    analytically:
//!    * `cl = cl(αₗₑ) ± 2π·c·δₑ`,
//!    * `cd = cd(α + (k ± c)·δₑ)` (forward: the notes' equivalent angle
//!      α + τ·δₑ),
//!    * `cm = cm(αₗₑ) + dcm/dδ·δₑ`,
//!
//!    with `+` in forward flow and `−` in reversed flow. In the linear range
//!    this is exactly the notes' "clean table at α + τ·η_d·δ plus
//!    dcm·η_d·δ" (lift slope a₀·k + 2π·c ≈ 2π·τ). It differs where the clean
//!    table stalls: stall is reached when αₗₑ (not α + τδₑ) reaches the
//!    clean stall angle. The stall angle therefore still decreases with
//!    trailing-edge-down deflection, but cl_max *increases* by ≈ 2 sin θf·δₑ,
//!    as plain-flap experiments show. The notes' pure equivalent-angle form
//!    cannot do that: on the default SK81 Re 360k table (cl collapsing from
//!    0.98 to 0.28 between 10° and 13°) it makes cl at α = 0 *fall* with
//!    flap deflection beyond δ ≈ 0.21–0.41 rad for every E (tested below),
//!    which a trim solver could not use.
//! 4. **Separated flow** (main element stalled): a flat plate whose chord
//!    runs from the leading edge to the deflected trailing edge, rotated by
//!    `Δα_geo = atan(E sin δ / (1 − E + E cos δ))` ([`chord_rotation`]): cl
//!    and cd are the clean table at α + Δα_geo. For cm, the clean table's
//!    force system at α + Δα_geo (its cl, cd and its cm about its own
//!    quarter chord) is moved rigidly onto the effective chord, with the
//!    clean chord's mid-point placed on the mid-point of the effective chord
//!    and its direction along it, and its moment is transferred back to the
//!    quarter chord of the undeflected chord. At high alpha, where the table's
//!    centre of pressure is near mid-chord, the centre of pressure is thus
//!    moved to the mid-point of the effective chord (the notes' §3 check:
//!    0.25 + 0.546/2.08 ≈ 0.51c on TN 3361). Force coefficients are not
//!    rescaled by the effective chord length (≥ 0.88c for E ≤ 0.5, |δ| ≤ 1).
//! 5. **Blend**: weight of attached flow
//!    `w = 1 − smoothstep((|αₗₑ| − 15°)/15°)` near α = 0 and
//!    `w = 1 − smoothstep((180° − |αₗₑ| − 15°)/15°)` near ±180° (αₗₑ wrapped
//!    to ±180°); separated flow everywhere else. The two attached zones never
//!    touch (w = 0 for 30° ≤ |αₗₑ| ≤ 150°), so switching the ± sign at
//!    |αₗₑ| = 90° is continuous.
//! 6. **Reversed flow** (|α| near 180°): the flap sits at the leading edge
//!    of the reversed section and acts as a leading-edge flap. The same thin
//!    airfoil theory in the reversed frame gives the same leading-edge shift
//!    k, the camber lift with the opposite sign (so the lift effectiveness is
//!    the small τ_LE = k − c, e.g. 0.08 for E = 0.3) and, after moving the
//!    reversed-frame quarter-chord lift to the real quarter chord (taken at
//!    α = 180°), the same dcm/dδ. The model is odd under (α, δ) → (−α, −δ)
//!    for cl and cm and even for cd, like the symmetric section.
//!
//! With `delta == 0` the result is exactly `table.coeffs(alpha)`. All parts
//! and weights are continuous, so the coefficients are continuous in alpha
//! and delta everywhere (finite for any finite alpha and |δ| ≤ 1 rad; the
//! formulas remain continuous for |δ| < π).
//!
//! # Limits
//! * Quasi-steady: no hinge-moment model, no flap-rate or dynamic-stall
//!   effects, no hysteresis (see Leishman 1994 for unsteady flap lift).
//! * η_d and the blend are trends and choices, not fits to flap data; the
//!   primary data (NACA Report 721, Abbott & von Doenhoff ch. 8) were not
//!   available. An unsealed hinge gap lowers the effectiveness further.
//! * On the default low-Re table the clean stall is abrupt (10–13°), and
//!   the flapped section inherits it shifted by −k·δₑ. For E > 0.4 the
//!   leading-edge shift alone reaches that stall at α = 0 within the travel,
//!   so cl(α = 0) then falls with more deflection (first decrease at
//!   δ = 0.79, 0.61, 0.46 rad for E = 0.42, 0.45, 0.5); for E ≤ 0.4 it
//!   increases monotonically up to 0.87 rad, for E = 0.4 only barely
//!   (cl(0) = 1.75 at 0.5 rad, 1.77 at 0.87 rad).
//! * Flap form drag when α and δ have opposite signs is underestimated
//!   (the drag follows α + τ·δₑ, which is then small).
//! * The reference method for the full envelope is Selig, AIAA 2010-7635
//!   and J. Aircraft 51(6) 2014 (doi 10.2514/1.C032370); its flap equations
//!   were not available, the blend above is our own.

use std::cell::OnceCell;
use std::f64::consts::{FRAC_PI_2, PI};

use serde::{Deserialize, Serialize};

use super::error::AeroError;
use super::section::{wrap_pi, SectionCoeffs, SectionTable};

const DEG: f64 = PI / 180.0;

/// Leading-edge-equivalent |angle| (rad) where the blend to separated flow
/// starts (15°).
pub const STALL_BLEND_START: f64 = 15.0 * DEG;
/// Leading-edge-equivalent |angle| (rad) beyond which the flow is treated as
/// fully separated (30°).
pub const STALL_BLEND_END: f64 = 30.0 * DEG;

/// η_d = 1 up to this deflection (10°).
const ETA_KNEE: f64 = 10.0 * DEG;
/// Final slope dδₑ/dδ of the effective deflection at large δ.
const ETA_FINAL_SLOPE: f64 = 0.1;
/// Width of the smooth slope change after the knee, chosen so that
/// η_d(50°) = 0.5 exactly: δₑ(50°) = 50° − (1 − 0.1)(50° − 10° − W/2) = 25°.
const ETA_RAMP: f64 = 2.0 * (40.0 - 25.0 / (1.0 - ETA_FINAL_SLOPE)) * DEG;

/// Geometry and travel of a plain trailing-edge flap, as written in the
/// aircraft file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlapConfig {
    /// Flap chord over section chord, E = cf/c, in (0, 1).
    pub chord_ratio: f64,
    /// Mechanical deflection limit, rad (deflections are clamped to ±limit by
    /// the caller), in (0, 1].
    pub limit_rad: f64,
}

impl FlapConfig {
    /// Check the ranges: 0 < chord_ratio < 1, 0 < limit_rad ≤ 1 rad (the
    /// range in which [`FlapModel::coeffs`] is specified).
    pub fn validate(&self) -> Result<(), AeroError> {
        if !(self.chord_ratio > 0.0 && self.chord_ratio < 1.0) {
            return Err(AeroError::Flap {
                problem: format!("chord_ratio {} must be in (0, 1)", self.chord_ratio),
            });
        }
        if !(self.limit_rad > 0.0 && self.limit_rad <= 1.0) {
            return Err(AeroError::Flap {
                problem: format!("limit_rad {} must be in (0, 1]", self.limit_rad),
            });
        }
        Ok(())
    }
}

/// Glauert hinge angle θf = arccos(2E − 1), rad (E clamped to [0, 1]).
pub fn glauert_hinge_angle(chord_ratio: f64) -> f64 {
    (2.0 * chord_ratio.clamp(0.0, 1.0) - 1.0).acos()
}

/// Thin-airfoil flap effectiveness τ = −dα₀/dδ = 1 − (θf − sin θf)/π.
pub fn glauert_tau(chord_ratio: f64) -> f64 {
    let th = glauert_hinge_angle(chord_ratio);
    1.0 - (th - th.sin()) / PI
}

/// Thin-airfoil quarter-chord moment derivative
/// dcm/dδ = −½ sin θf (1 − cos θf), per rad (negative: nose-down for
/// trailing edge down).
pub fn glauert_dcm_ddelta(chord_ratio: f64) -> f64 {
    let th = glauert_hinge_angle(chord_ratio);
    -0.5 * th.sin() * (1.0 - th.cos())
}

/// Effective deflection δₑ = η_d(|δ|)·δ (rad), odd in δ, twice continuously
/// differentiable and strictly increasing.
///
/// δₑ = δ up to 10°; beyond, its slope falls smoothly (smoothstep) from 1 to
/// 0.1 over 10°..34.4° and stays 0.1; the ramp width is set by
/// η_d(50°) = 0.5.
pub fn effective_deflection(delta: f64) -> f64 {
    let d = delta.abs();
    let x = (d - ETA_KNEE) / ETA_RAMP;
    let k = 1.0 - ETA_FINAL_SLOPE;
    let de = if x <= 0.0 {
        d
    } else if x < 1.0 {
        // ∫ smoothstep = x³ − x⁴/2
        d - k * ETA_RAMP * (x * x * x - 0.5 * x * x * x * x)
    } else {
        d - k * (d - ETA_KNEE - 0.5 * ETA_RAMP)
    };
    de.copysign(delta)
}

/// Large-deflection effectiveness η_d(|δ|) = δₑ/δ (1 up to 10°, 0.5 at 50°,
/// 0.45 at 1 rad). A smooth fit of the handbook trend (DATCOM K′), not data.
pub fn deflection_effectiveness(delta_abs: f64) -> f64 {
    let d = delta_abs.abs();
    if d <= ETA_KNEE {
        1.0
    } else {
        effective_deflection(d) / d
    }
}

/// Rotation of the effective chord line (leading edge to deflected trailing
/// edge), `atan(E sin δ / (1 − E + E cos δ))`, rad. For E = 0.5 it is δ/2.
pub fn chord_rotation(chord_ratio: f64, delta: f64) -> f64 {
    let (s, c) = delta.sin_cos();
    (chord_ratio * s).atan2(1.0 - chord_ratio * (1.0 - c))
}

#[inline]
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Plain trailing-edge flap model on a full-range [`SectionTable`] (see the
/// module documentation for the model, signs and limits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlapModel {
    chord_ratio: f64,
    limit: f64,
    tau: f64,
    dcm: f64,
    /// Leading-edge shift k (per rad of δₑ).
    le_shift: f64,
    /// Camber-lift part c = sin θf/π (τ = k + c).
    camber: f64,
    /// The paper profile's whole-curve shift instead of the plain-flap
    /// model ([`FlapModel::whole_curve_shift`]).
    whole_curve: bool,
}

impl FlapModel {
    /// Model for a configuration. Never fails: the chord ratio is clamped to
    /// [0, 1] and the limit to [0, 1] rad (NaN becomes 0); use
    /// [`FlapConfig::validate`] to reject such configurations instead.
    pub fn new(config: &FlapConfig) -> Self {
        let e = if config.chord_ratio.is_nan() {
            0.0
        } else {
            config.chord_ratio.clamp(0.0, 1.0)
        };
        let limit = if config.limit_rad.is_nan() {
            0.0
        } else {
            config.limit_rad.clamp(0.0, 1.0)
        };
        let th = glauert_hinge_angle(e);
        Self {
            chord_ratio: e,
            limit,
            tau: glauert_tau(e),
            dcm: glauert_dcm_ddelta(e),
            le_shift: 1.0 - th / PI,
            camber: th.sin() / PI,
            whole_curve: false,
        }
    }

    /// The paper profile's flap ([`crate::aircraft::AeroProfile::Paper`]):
    /// the deflection shifts the *whole* section curve, stall included, by
    /// the flap's effective angle, and adds the thin-airfoil moment:
    /// `cl, cd = table(α + τ·δₑ)`, `cm = cm(α + τ·δₑ) + dcm/dδ·δₑ`, with the
    /// same τ, dcm/dδ and large-deflection fall-off δₑ = η_d·δ as the
    /// plain-flap model, at every α (also reversed and separated flow:
    /// the paper's section data are "parameterized with respect to
    /// stabilizer deflections" and nothing more is said). This is the
    /// equivalent-angle form of the control-surface notes; it lets the tail
    /// keep its lift to the elevator limit, as §4 states. `delta == 0` is
    /// exactly the clean table.
    pub fn whole_curve_shift(config: &FlapConfig) -> Self {
        Self {
            whole_curve: true,
            ..Self::new(config)
        }
    }

    /// How far the deflection `delta` moves the angle that decides the
    /// stall (rad, added to α): the leading-edge-equivalent shift k·δₑ of
    /// the plain-flap model (its attached flow stalls where α + k·δₑ
    /// reaches the clean stall), or τ·δₑ for the whole-curve shift.
    pub fn stall_shift(&self, delta: f64) -> f64 {
        let de = effective_deflection(self.clamp_deflection(delta));
        if self.whole_curve {
            self.tau * de
        } else {
            self.le_shift * de
        }
    }

    /// Whether this is the paper profile's whole-curve shift.
    pub fn is_whole_curve_shift(&self) -> bool {
        self.whole_curve
    }

    /// Flap chord ratio E = cf/c.
    pub fn chord_ratio(&self) -> f64 {
        self.chord_ratio
    }

    /// Deflection limit, rad.
    pub fn limit(&self) -> f64 {
        self.limit
    }

    /// `delta` clamped to ±limit.
    pub fn clamp_deflection(&self, delta: f64) -> f64 {
        delta.clamp(-self.limit, self.limit)
    }

    /// Thin-airfoil flap effectiveness τ (forward flow).
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// Thin-airfoil dcm/dδ about the quarter chord, per rad.
    pub fn dcm_ddelta(&self) -> f64 {
        self.dcm
    }

    /// Leading-edge shift k = 1 − θf/π: αₗₑ = α + k·δₑ.
    pub fn leading_edge_shift(&self) -> f64 {
        self.le_shift
    }

    /// Camber-lift fraction c = sin θf/π (τ = k + c); the camber lift is
    /// ±2π·c·δₑ.
    pub fn camber_fraction(&self) -> f64 {
        self.camber
    }

    /// Lift effectiveness in reversed flow (leading-edge flap), τ_LE = k − c.
    pub fn reversed_flow_tau(&self) -> f64 {
        self.le_shift - self.camber
    }

    /// Weight of the attached-flow model at leading-edge-equivalent angle
    /// `a_le`, and the sign of the camber lift (+1 forward, −1 reversed).
    #[inline(always)]
    fn attached_weight(a_le: f64) -> (f64, f64) {
        let y = wrap_pi(a_le).abs();
        let width = STALL_BLEND_END - STALL_BLEND_START;
        if y < FRAC_PI_2 {
            (1.0 - smoothstep((y - STALL_BLEND_START) / width), 1.0)
        } else {
            (1.0 - smoothstep((PI - y - STALL_BLEND_START) / width), -1.0)
        }
    }

    /// Everything of the model that depends on the deflection only,
    /// computed once: [`FlapAt::coeffs`] then costs one or two table
    /// lookups per angle of attack (three in the stall blend). The flight
    /// model prepares this once per surface and right-hand side instead of
    /// once per strip. `self.at(delta).coeffs(table, alpha)` is bit for bit
    /// [`FlapModel::coeffs`]`(table, alpha, delta)` (which is implemented
    /// that way).
    #[inline]
    pub fn at(&self, delta: f64) -> FlapAt {
        let de = effective_deflection(delta);
        FlapAt {
            chord_ratio: self.chord_ratio,
            delta,
            zero: delta == 0.0,
            le_de: self.le_shift * de,
            cd_shift: [
                (self.le_shift + self.camber) * de,
                (self.le_shift - self.camber) * de,
            ],
            camber_cl: 2.0 * PI * self.camber * de,
            dcm_de: self.dcm * de,
            whole_shift: if self.whole_curve {
                Some(self.tau * de)
            } else {
                None
            },
            separated: OnceCell::new(),
        }
    }

    /// Section coefficients at angle of attack `alpha` (rad, of the
    /// undeflected chord, any finite value) with flap deflection `delta`
    /// (rad, positive trailing edge towards the positive-alpha normal side;
    /// specified for |δ| ≤ 1). `delta == 0` returns exactly
    /// `table.coeffs(alpha)`. Continuous in both arguments.
    pub fn coeffs(&self, table: &SectionTable, alpha: f64, delta: f64) -> SectionCoeffs {
        if delta == 0.0 {
            return table.coeffs(alpha);
        }
        self.at(delta).coeffs(table, alpha)
    }
}

/// A [`FlapModel`] at one fixed deflection (from [`FlapModel::at`]): the
/// deflection-dependent constants of the attached part, and those of the
/// separated part once the first angle of attack needs them (they cost
/// trigonometry that attached flow does not).
#[derive(Debug, Clone, PartialEq)]
pub struct FlapAt {
    chord_ratio: f64,
    delta: f64,
    /// `delta == 0`: the clean table, exactly.
    zero: bool,
    /// k·δₑ (leading-edge shift).
    le_de: f64,
    /// (k ± c)·δₑ: the drag angle shift, forward and reversed flow.
    cd_shift: [f64; 2],
    /// 2π·c·δₑ (camber lift, forward flow).
    camber_cl: f64,
    /// dcm/dδ·δₑ.
    dcm_de: f64,
    /// τ·δₑ: the whole-curve shift of the paper profile, if that.
    whole_shift: Option<f64>,
    /// Geometry of the separated-flow plate, on first use.
    separated: OnceCell<SeparatedGeometry>,
}

/// The bent flat plate of the separated-flow part at one deflection.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SeparatedGeometry {
    /// Rotation of the effective chord, rad.
    rot: f64,
    /// Offset of the moved quarter chord from the real one (x, z), chords.
    rx: f64,
    rz: f64,
}

impl SeparatedGeometry {
    fn new(e: f64, delta: f64) -> Self {
        let (sd, cd) = delta.sin_cos();
        // Deflected trailing edge; x aft along the undeflected chord from the
        // leading edge, z towards the suction side at positive alpha (the
        // trailing edge moves to −z for δ > 0).
        let (tx, tz) = (1.0 - e * (1.0 - cd), -e * sd);
        let rot = (-tz).atan2(tx);
        let len = (tx * tx + tz * tz).sqrt();
        let (ex, ez) = (tx / len, tz / len);
        Self {
            rot,
            // Quarter chord of the clean chord centred on the effective
            // chord's mid-point, relative to the real quarter chord (0.25, 0).
            rx: 0.5 * tx - 0.25 * ex - 0.25,
            rz: 0.5 * tz - 0.25 * ez,
        }
    }
}

impl FlapAt {
    /// Attached-flow part (forward `sign = 1`, reversed `sign = −1`).
    #[inline(always)]
    fn attached(&self, table: &SectionTable, alpha: f64, a_le: f64, sign: f64) -> SectionCoeffs {
        let le = table.coeffs(a_le);
        let shift = if sign > 0.0 {
            self.cd_shift[0]
        } else {
            self.cd_shift[1]
        };
        let cd = table.coeffs(alpha + shift).cd;
        SectionCoeffs {
            cl: le.cl + sign * self.camber_cl,
            cd,
            cm: le.cm + self.dcm_de,
        }
    }

    /// The separated-flow part alone (the bent flat plate along the
    /// effective chord), at any alpha: the post-stall model of the fused
    /// tables ([`crate::aero::fused`]).
    pub fn separated_coeffs(&self, table: &SectionTable, alpha: f64) -> SectionCoeffs {
        self.separated(table, alpha)
    }

    /// Separated-flow part: bent flat plate along the effective chord.
    fn separated(&self, table: &SectionTable, alpha: f64) -> SectionCoeffs {
        let g = self
            .separated
            .get_or_init(|| SeparatedGeometry::new(self.chord_ratio, self.delta));
        let s = table.coeffs(alpha + g.rot);
        // Force in the same axes: drag along the flow u = (cos α, sin α),
        // lift along (−sin α, cos α).
        let (sa, ca) = alpha.sin_cos();
        let fx = -s.cl * sa + s.cd * ca;
        let fz = s.cl * ca + s.cd * sa;
        SectionCoeffs {
            cl: s.cl,
            cd: s.cd,
            // Nose-up moment of force F at offset r: r_z F_x − r_x F_z.
            cm: s.cm + g.rz * fx - g.rx * fz,
        }
    }

    /// Section coefficients at angle of attack `alpha` (rad, of the
    /// undeflected chord) at this deflection: see [`FlapModel::coeffs`].
    #[inline(always)]
    pub fn coeffs(&self, table: &SectionTable, alpha: f64) -> SectionCoeffs {
        if self.zero {
            return table.coeffs(alpha);
        }
        if let Some(shift) = self.whole_shift {
            let c = table.coeffs(alpha + shift);
            return SectionCoeffs {
                cm: c.cm + self.dcm_de,
                ..c
            };
        }
        let a_le = alpha + self.le_de;
        let (w, sign) = FlapModel::attached_weight(a_le);
        if w >= 1.0 {
            return self.attached(table, alpha, a_le, sign);
        }
        self.blended(table, alpha, a_le, w, sign)
    }

    /// Separated flow, or the blend of attached and separated flow.
    #[inline(never)]
    fn blended(
        &self,
        table: &SectionTable,
        alpha: f64,
        a_le: f64,
        w: f64,
        sign: f64,
    ) -> SectionCoeffs {
        let sep = self.separated(table, alpha);
        if w <= 0.0 {
            return sep;
        }
        let att = self.attached(table, alpha, a_le, sign);
        SectionCoeffs {
            cl: sep.cl + w * (att.cl - sep.cl),
            cd: sep.cd + w * (att.cd - sep.cd),
            cm: sep.cm + w * (att.cm - sep.cm),
        }
    }
}

#[cfg(test)]
mod tests;
