//! The stall protection of the feedback's wing inputs
//! ([`FeedbackSettings::stall_protect`]).

use super::*;

/// Stall protection ([`FeedbackSettings::stall_protect`]): the
/// feedback's shares of the inputs that turn a wing (its incidence, `i_left
/// = i_s + i_a`, `i_right = i_s − i_a`, and the morph DOF on the wing it
/// moves, `trim.active`) are scaled back, per wing, where with the
/// commanded controls at the flown state the wing's largest station angle
/// of attack is past the protection angle and further past it than with
/// the trim's own wing inputs: by the factor that brings it back to the
/// angle (the station angles are near linear in those shares over a tick's
/// command), all of the shares where the trim's wing inputs alone are past
/// it, and then the wing's incidence is also taken below the trim's until
/// the wing is back at the angle (an angle-of-attack limiter). A share that
/// draws the wing back out of the stall is left alone. True if the wing
/// inputs were changed.
pub(super) fn protect_wings(
    a_p: f64,
    model: &Model,
    x_path: &StateVec,
    trim: &Controls,
    u0: &[f64; N_INPUTS],
    u: &mut [f64; N_INPUTS],
) -> bool {
    use crate::dynamics::Side;
    // [wing] → (largest, smallest) station α with the inputs `v`.
    let peaks = |v: &[f64; N_INPUTS]| {
        let mut p = [(f64::NEG_INFINITY, f64::INFINITY); 2];
        for f in model.station_flow(x_path, &trim.with_values(v).inputs()) {
            if f.surface < 2 {
                let q = &mut p[f.surface];
                *q = (q.0.max(f.alpha), q.1.min(f.alpha));
            }
        }
        p
    };
    let mut bare = *u;
    bare[3..6].copy_from_slice(&u0[3..6]);
    let (with, without) = (peaks(u), peaks(&bare));
    // The factor on each wing's shares.
    let scale: [f64; 2] = std::array::from_fn(|w| {
        let ((hi1, lo1), (hi0, lo0)) = (with[w], without[w]);
        let up = if hi1 > a_p && hi1 > hi0 {
            ((a_p - hi0) / (hi1 - hi0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let down = if lo1 < -a_p && lo1 < lo0 {
            ((-a_p - lo0) / (lo1 - lo0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let k = up.min(down);
        if k.is_finite() {
            k
        } else {
            1.0
        }
    });
    // An angle-of-attack limiter: where the trim's own wing inputs are
    // past the angle at the flown state (a gust, a disturbed flight), the
    // wing's incidence is taken below the trim's by what brings its peak
    // back to the angle, by the slope from a probe 0.05 rad lower (at most
    // 0.2 rad; above −angle the same the other way).
    let mut lower = [0.0; 2];
    for w in 0..2 {
        let ((hi1, lo1), (hi0, lo0)) = (with[w], without[w]);
        let past = if hi1 > a_p && hi0 > a_p {
            hi0 - a_p
        } else if lo1 < -a_p && lo0 < -a_p {
            lo0 + a_p
        } else {
            continue;
        };
        const PROBE: f64 = 0.05;
        let mut v = bare;
        v[3] -= 0.5 * PROBE;
        v[4] += if w == 0 { -0.5 * PROBE } else { 0.5 * PROBE };
        let p = peaks(&v)[w];
        let slope = if past > 0.0 {
            (hi0 - p.0) / PROBE
        } else {
            (lo0 - p.1) / PROBE
        };
        // A wing whose peak hardly moves with its incidence (deep in the
        // stall, or its peak elsewhere) is left to the shares' cut.
        if slope > 0.2 {
            lower[w] = (past / slope).clamp(-0.2, 0.2);
        }
    }
    if scale == [1.0; 2] && lower == [0.0; 2] {
        return false;
    }
    let trim_i = [u0[3] + u0[4], u0[3] - u0[4]];
    let d: [f64; 2] = std::array::from_fn(|w| {
        let cmd = if w == 0 { u[3] + u[4] } else { u[3] - u[4] };
        cmd - trim_i[w]
    });
    let i: [f64; 2] = std::array::from_fn(|w| trim_i[w] + scale[w] * d[w] - lower[w]);
    u[3] = 0.5 * (i[0] + i[1]);
    u[4] = 0.5 * (i[0] - i[1]);
    let m = match trim.active {
        Side::Left => 0,
        Side::Right => 1,
    };
    u[5] = u0[5] + scale[m] * (u[5] - u0[5]);
    true
}
