//! Cold trim solves that do not depend on a lucky initial guess.
//!
//! A bounded Newton iteration started from neutral controls finds *a* root of
//! the trim residual, but with full-range section tables that root is not
//! unique: the NACA 0012 data stall abruptly near 12°, so at high angle of
//! attack there are several trim branches (e.g. one with the horizontal tail
//! stalled and a large thrust). The branch the paper means (§4: the tail lift
//! held by the elevator, the wing angle of attack held by the incidence) is
//! the one connected to level flight at α = 0.
//!
//! [`solve_cold`] therefore
//! 1. trims level flight at (U, α = 0) in the pitch plane from neutral
//!    controls (with a few fall-back guesses), lifts it to the two-angle
//!    control set at (U, 0, 0, 0) — at β = 0 and zero roll the symmetric
//!    pitch-plane solution is exactly a two-angle trim — and
//! 2. follows the straight segment in (α, β, roll) to the target by natural
//!    continuation ([`continue_two_angle`]): steps of at most
//!    [`ColdSettings::max_step`] rad, a secant predictor, and the step halved
//!    (down to `max_step / 2^`[`ColdSettings::max_halvings`]) when Newton fails.
//!
//! If the segment leaves the trim space (and the α-then-β path of the maps
//! does not reach the target either), the error of the first point past
//! the edge is returned ([`TrimError::OutsideTrimSpace`] names the limiting
//! control; [`TrimError::NoConvergence`] there means a fold of the branch —
//! a stall — with every control free); the last trim point reached is
//! available from [`continue_two_angle`]. [`solve_cold_pitch_plane`] is the
//! same for the pitch-plane control set.
//!
//! Cost (default aircraft, 2-core VM): about 0.03 ms at the origin, 0.2–0.4
//! ms for targets 0.2–0.35 rad away, 1–2 ms for a target outside the trim
//! space (the halved steps at the edge).

use super::{
    trim_pitch_plane, trim_two_angle, Control, Controls, MorphConfig, MorphDof, NewtonSettings,
    TrimError, TrimPoint, TrimTarget,
};
use crate::dynamics::Model;

/// Settings of the cold solve and of path continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColdSettings {
    /// Newton settings of every solve along the path.
    pub newton: NewtonSettings,
    /// Largest change of α, β or roll per continuation step, rad. Default 0.05.
    pub max_step: f64,
    /// Largest airspeed change per step, m/s (paths that change speed).
    /// Default 2.5.
    pub max_speed_step: f64,
    /// A failed step is halved down to `max_step / 2^max_halvings`; when a
    /// step that small fails, the path is declared to leave the trim space
    /// there. Default 5 (smallest step `max_step / 32`, about 0.09°).
    pub max_halvings: u32,
}

impl Default for ColdSettings {
    fn default() -> Self {
        Self {
            newton: NewtonSettings::default(),
            max_step: 0.05,
            max_speed_step: 2.5,
            max_halvings: 5,
        }
    }
}

/// The end of a continuation path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathOutcome {
    /// The last trim point reached along the path (the target's own trim if
    /// `stop` is `None`).
    pub last: TrimPoint,
    /// Fraction of the path covered, 0…1 (1 when the target was reached).
    pub fraction: f64,
    /// Why the path stopped early (`None`: the target was reached). For an
    /// `OutsideTrimSpace` error this is the first point past the edge.
    pub stop: Option<TrimError>,
    /// Accepted continuation steps.
    pub steps: usize,
    /// Newton iterations over the whole path.
    pub iterations: usize,
    /// Residual evaluations over the whole path.
    pub evaluations: usize,
}

impl PathOutcome {
    /// The target's trim point, or the error where the path left the trim
    /// space. Iterations and evaluations are summed over the path.
    pub fn into_result(self) -> Result<TrimPoint, TrimError> {
        match self.stop {
            None => Ok(TrimPoint {
                iterations: self.iterations,
                evaluations: self.evaluations,
                ..self.last
            }),
            Some(e) => Err(e),
        }
    }
}

fn check_settings(s: &ColdSettings) -> Result<(), TrimError> {
    let bad = |field, value| {
        Err(TrimError::InvalidTarget {
            field,
            value,
            problem: "continuation step must be finite and > 0",
        })
    };
    if !(s.max_step.is_finite() && s.max_step > 0.0) {
        return bad("max_step", s.max_step);
    }
    if !(s.max_speed_step.is_finite() && s.max_speed_step > 0.0) {
        return bad("max_speed_step", s.max_speed_step);
    }
    Ok(())
}

fn lerp(a: &TrimTarget, b: &TrimTarget, s: f64) -> TrimTarget {
    let l = |x: f64, y: f64| x + s * (y - x);
    TrimTarget {
        speed: l(a.speed, b.speed),
        alpha: l(a.alpha, b.alpha),
        beta: l(a.beta, b.beta),
        roll: l(a.roll, b.roll),
    }
}

/// Linear extrapolation `a + t (a − b)` of the continuous controls (same
/// active wing and configuration as `a`).
pub(crate) fn extrapolate(a: &Controls, b: &Controls, t: f64) -> Controls {
    a.with_values(&Control::ALL.map(|c| a.get(c) + t * (a.get(c) - b.get(c))))
}

/// A continuation step whose controls moved more than this per radian of
/// target motion, plus [`JUMP_FLOOR`] ([`Controls::jump`]), is checked for
/// a branch jump by solving back (`follow`). Smooth steps along the pitch
/// plane move ≈ 1.3 rad/rad.
pub const SUSPECT_RATIO: f64 = 2.0;
/// See [`SUSPECT_RATIO`], rad.
pub const JUMP_FLOOR: f64 = 0.02;
/// A step solved back is on its own branch when it returns within this of
/// the point it left, rad ([`Controls::jump`]; the solves converge to
/// ~1e-10).
pub const RETURN_TOLERANCE: f64 = 1e-4;

/// A generic one-parameter continuation: `solve(s, guess)` trims the point
/// at path parameter `s` from a guess; `predict(cur, prev, ratio)` builds a
/// secant guess. Returns (last accepted point, fraction, stop error, steps,
/// iterations, evaluations).
fn follow(
    from: &TrimPoint,
    n_min_steps: f64,
    len: f64,
    settings: &ColdSettings,
    solve: impl Fn(f64, &Controls) -> Result<TrimPoint, TrimError>,
    secant_ok: impl Fn(&Controls, &Controls, f64) -> bool,
) -> PathOutcome {
    let ds_max = 1.0 / n_min_steps.max(1.0);
    let mut s = 0.0;
    let mut ds = ds_max;
    // The path's counts start at zero: the start point's own solve is not
    // part of the path.
    let mut cur = TrimPoint {
        iterations: 0,
        evaluations: 0,
        ..*from
    };
    let mut prev: Option<(f64, Controls)> = None;
    let (mut steps, mut iterations, mut evaluations) = (0, 0, 0);
    // The smallest step: near a fold of the trim branch (e.g. the tail
    // stall) the accepted steps would otherwise shrink without end.
    let ds_min = ds_max * 0.5f64.powi(settings.max_halvings.min(60) as i32);
    while s < 1.0 {
        let s_try = if s + ds >= 1.0 - 1e-12 { 1.0 } else { s + ds };
        let h = s_try - s;
        let mut result = None;
        // Secant predictor first (when the previous step is on the same
        // wing), then the plain previous solution.
        if let Some((s_prev, c_prev)) = &prev {
            if secant_ok(&cur.controls, c_prev, s_try) {
                let g = extrapolate(&cur.controls, c_prev, h / (s - s_prev));
                result = Some(solve(s_try, &g));
            }
        }
        let ok = matches!(result, Some(Ok(_)));
        if !ok {
            let r = solve(s_try, &cur.controls);
            // Keep the plain attempt's outcome (its error is the one that
            // names the limiting control from the nearest trim point).
            result = Some(r);
        }
        // Continuity: a converged trim whose controls moved more than the
        // step warrants may be on another branch (the step went over a
        // fold; seen: `trim --alpha 0.33` past the tail's fold at 0.267
        // landed on a stalled-tail branch, elevator −0.20 → −0.01 rad and
        // thrust 12.6 → 24.4 N in one 0.047-rad step, and said
        // "converged"). Such a step is solved back to where it came from:
        // on the same branch that returns to the point it left; from
        // another branch it lands elsewhere (or nowhere), and the step
        // counts as failed: halved, and at the smallest step the path stops
        // there. (A bound on the motion alone cannot tell: near a rudder-
        // limited edge the trim is steep on its own branch, ~10 rad/rad.)
        let result = result.map(|r| {
            r.and_then(|p| {
                let step = (h * len).max(1e-3);
                let jump = cur.controls.jump(&p.controls);
                if cur.controls.active != p.controls.active
                    || jump <= SUSPECT_RATIO * step + JUMP_FLOOR
                {
                    return Ok(p);
                }
                let back = solve(s, &p.controls);
                let returned = back
                    .as_ref()
                    .is_ok_and(|b| b.controls.jump(&cur.controls) <= RETURN_TOLERANCE);
                if returned {
                    Ok(p)
                } else {
                    Err(TrimError::BranchJump {
                        jump,
                        step,
                        iterations: p.iterations,
                        residual_norm: p.residual_norm,
                    })
                }
            })
        });
        match result.expect("an attempt was made") {
            Ok(p) => {
                iterations += p.iterations;
                evaluations += p.evaluations;
                prev = Some((s, cur.controls));
                cur = p;
                s = s_try;
                steps += 1;
                ds = (ds * 2.0).min(ds_max);
            }
            Err(e) => {
                if h <= ds_min * (1.0 + 1e-9) {
                    return PathOutcome {
                        last: cur,
                        fraction: s,
                        stop: Some(e),
                        steps,
                        iterations,
                        evaluations,
                    };
                }
                ds = (0.5 * h).max(ds_min);
            }
        }
    }
    PathOutcome {
        last: cur,
        fraction: 1.0,
        stop: None,
        steps,
        iterations,
        evaluations,
    }
}

/// Level pitch-plane trim at (U, α = 0) with both wings at dihedral `gamma`,
/// from neutral controls and, failing that, a few physically motivated
/// guesses (some thrust, some incidence). The evaluation count is that of
/// the successful attempt.
pub fn level_trim(
    model: &Model,
    speed: f64,
    gamma: f64,
    newton: &NewtonSettings,
) -> Result<TrimPoint, TrimError> {
    let config = MorphConfig {
        gamma,
        ..MorphConfig::default()
    };
    let weight = model.mass() * model.aircraft().gravity;
    let mut first_err = None;
    let guesses = [
        None,
        Some((0.1, 0.0, 0.05)),
        Some((0.2, 0.1, 0.1)),
        Some((0.3, -0.1, 0.2)),
        Some((0.05, 0.2, 0.0)),
    ];
    for g in guesses {
        let guess = g.map(|(t, e, i)| Controls {
            thrust: t * weight,
            elevator: e,
            incidence_sym: i,
            ..Controls::neutral(config, 0.0)
        });
        match trim_pitch_plane(model, speed, 0.0, gamma, guess.as_ref(), newton) {
            Ok(p) => return Ok(p),
            Err(e) => {
                if let TrimError::InvalidTarget { .. } = e {
                    return Err(e);
                }
                first_err.get_or_insert(e);
            }
        }
    }
    Err(first_err.expect("at least one attempt"))
}

/// The two-angle trim at (U, 0, 0, 0) for `config`, lifted from the level
/// pitch-plane trim (exact at β = 0, zero roll by symmetry).
pub fn origin_trim(
    model: &Model,
    speed: f64,
    config: &MorphConfig,
    newton: &NewtonSettings,
) -> Result<TrimPoint, TrimError> {
    let level = level_trim(model, speed, config.gamma, newton)?;
    let guess = Controls {
        thrust: level.controls.thrust,
        elevator: level.controls.elevator,
        incidence_sym: level.controls.incidence_sym,
        ..Controls::neutral(*config, 0.0)
    };
    let target = TrimTarget::level(speed, 0.0);
    let mut p = trim_two_angle(model, &target, config, Some(&guess), newton)?;
    p.iterations += level.iterations;
    p.evaluations += level.evaluations;
    Ok(p)
}

/// Follow the straight segment from the trim point `from` to `to` (in
/// airspeed, α, β and roll) by natural continuation in the two-angle control
/// set. The active wing follows the sign of the target β along the way (the
/// inboard/outboard switch where β crosses zero).
pub fn continue_two_angle(
    model: &Model,
    from: &TrimPoint,
    to: &TrimTarget,
    config: &MorphConfig,
    settings: &ColdSettings,
) -> Result<PathOutcome, TrimError> {
    to.validate()?;
    check_settings(settings)?;
    let a = from.target;
    let ang = (to.alpha - a.alpha)
        .abs()
        .max((to.beta - a.beta).abs())
        .max((to.roll - a.roll).abs());
    let n = (ang / settings.max_step).max((to.speed - a.speed).abs() / settings.max_speed_step);
    Ok(follow(
        from,
        n.ceil(),
        ang,
        settings,
        |s, g| trim_two_angle(model, &lerp(&a, to, s), config, Some(g), &settings.newton),
        |cur, prev, s| {
            let active = config.active_wing(lerp(&a, to, s).beta);
            cur.active == active && prev.active == active
        },
    ))
}

/// Robust cold two-angle trim at `target`: level trim at (U, 0, 0, 0), then
/// continuation along the straight segment to (α, β, roll). If that segment
/// leaves the trim space, the path the trim-space maps take is tried too —
/// first along α at β = 0 (with the target roll), then along β — since the
/// space need not be convex; if neither reaches the target, the error is
/// the straight segment's (where it first leaves the trim space).
/// Iterations and evaluations of the result are summed over the path taken.
pub fn solve_cold(
    model: &Model,
    target: &TrimTarget,
    config: &MorphConfig,
    settings: &ColdSettings,
) -> Result<TrimPoint, TrimError> {
    target.validate()?;
    check_settings(settings)?;
    let origin = origin_trim(model, target.speed, config, &settings.newton)?;
    let mut out = continue_two_angle(model, &origin, target, config, settings)?;
    out.iterations += origin.iterations;
    out.evaluations += origin.evaluations;
    if out.stop.is_none() || target.beta == 0.0 || target.alpha == 0.0 {
        return out.into_result();
    }
    // α first, then β.
    let corner = TrimTarget {
        beta: 0.0,
        ..*target
    };
    let leg = continue_two_angle(model, &origin, &corner, config, settings)?;
    if leg.stop.is_none() {
        let mut second = continue_two_angle(model, &leg.last, target, config, settings)?;
        if second.stop.is_none() {
            second.iterations += origin.iterations + leg.iterations;
            second.evaluations += origin.evaluations + leg.evaluations;
            return second.into_result();
        }
        // Sweep of one wing is a quadratic yaw effector about zero sweep:
        // the trim's sweep grows like a root of β there and the Jacobian is
        // singular at the symmetric start, so continuation in β from it can
        // stall. Start Newton off the singular point instead, on either side,
        // and keep the converged trim with the least sweep.
        if config.dof == MorphDof::Sweep {
            let base = leg.last.controls;
            let mut best: Option<TrimPoint> = None;
            for m in [0.15, -0.15, 0.3, -0.3, 0.6, -0.6] {
                let guess = Controls {
                    morph: m,
                    active: config.active_wing(target.beta),
                    ..base
                };
                if let Ok(p) = trim_two_angle(model, target, config, Some(&guess), &settings.newton)
                {
                    if best.is_none_or(|b| p.controls.morph.abs() < b.controls.morph.abs()) {
                        best = Some(p);
                    }
                }
            }
            if let Some(p) = best {
                return Ok(p);
            }
        }
    }
    out.into_result()
}

/// Follow the pitch plane from the trim point `from` to angle of attack
/// `alpha` (same airspeed and dihedral) by natural continuation.
pub fn continue_pitch_plane(
    model: &Model,
    from: &TrimPoint,
    alpha: f64,
    settings: &ColdSettings,
) -> Result<PathOutcome, TrimError> {
    let a = from.target;
    TrimTarget::level(a.speed, alpha).validate()?;
    check_settings(settings)?;
    let gamma = from.controls.config.gamma;
    let n = ((alpha - a.alpha).abs() / settings.max_step).ceil();
    Ok(follow(
        from,
        n,
        (alpha - a.alpha).abs(),
        settings,
        |s, g| {
            let al = a.alpha + s * (alpha - a.alpha);
            trim_pitch_plane(model, a.speed, al, gamma, Some(g), &settings.newton)
        },
        |_, _, _| true,
    ))
}

/// Robust cold pitch-plane trim at (U, α) with both wings at dihedral
/// `gamma`: level trim at α = 0, then continuation in α.
pub fn solve_cold_pitch_plane(
    model: &Model,
    speed: f64,
    alpha: f64,
    gamma: f64,
    settings: &ColdSettings,
) -> Result<TrimPoint, TrimError> {
    TrimTarget::level(speed, alpha).validate()?;
    check_settings(settings)?;
    let level = level_trim(model, speed, gamma, &settings.newton)?;
    let mut out = continue_pitch_plane(model, &level, alpha, settings)?;
    out.iterations += level.iterations;
    out.evaluations += level.evaluations;
    out.into_result()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aircraft::Aircraft;
    use crate::dynamics::Side;
    use crate::trim::{ConstraintSide, MorphDof};

    fn model() -> Model {
        Model::new(&Aircraft::default()).unwrap()
    }

    /// ‖(v̇, ω̇)‖ from the controls through `Model::rhs`, state built
    /// independently ([`crate::trim::check::residual`]).
    fn residual(m: &Model, t: &TrimTarget, c: &Controls) -> f64 {
        crate::trim::check::residual(m, t.speed, t.alpha, t.beta, t.roll, c)
    }

    #[test]
    fn cold_two_angle_solves_reach_targets_in_every_configuration() {
        let m = model();
        let s = ColdSettings::default();
        // α = 0.1, β = 0.2 is the point a Newton solve from neutral controls
        // does not reach (see the module docs); the others cover each side,
        // sign of β and morph DOF.
        let cases = [
            (0.1, 0.2, 0.0, ConstraintSide::Inboard, MorphDof::Dihedral),
            (0.2, -0.3, 0.0, ConstraintSide::Inboard, MorphDof::Dihedral),
            (-0.2, 0.2, 0.3, ConstraintSide::Inboard, MorphDof::Dihedral),
            (0.1, 0.2, 0.0, ConstraintSide::Outboard, MorphDof::Dihedral),
            (0.1, -0.2, 0.3, ConstraintSide::Outboard, MorphDof::Dihedral),
            (0.1, 0.05, 0.0, ConstraintSide::Inboard, MorphDof::Sweep),
        ];
        for (alpha, beta, gamma, side, dof) in cases {
            let cfg = MorphConfig {
                gamma,
                side,
                dof,
                held_sweep: 0.0,
                held: Default::default(),
            };
            let t = TrimTarget {
                speed: 25.0,
                alpha,
                beta,
                roll: 0.0,
            };
            let p = solve_cold(&m, &t, &cfg, &s)
                .unwrap_or_else(|e| panic!("({alpha}, {beta}) {cfg:?}: {e}"));
            assert_eq!(p.target, t);
            assert_eq!(p.controls.active, cfg.active_wing(beta));
            let r = residual(&m, &t, &p.controls);
            assert!(r <= 1e-8, "({alpha}, {beta}) {cfg:?}: residual {r:e}");
            // The level-flight branch: thrust near the level-flight drag.
            assert!(p.controls.thrust < 20.0, "{p:?}");
            assert!(p.evaluations > p.iterations);
        }
    }

    #[test]
    fn cold_pitch_plane_follows_the_branch_connected_to_level_flight() {
        let m = model();
        let s = ColdSettings::default();
        let level = solve_cold_pitch_plane(&m, 25.0, 0.0, 0.0, &s).unwrap();
        let p = solve_cold_pitch_plane(&m, 25.0, 0.25, 0.0, &s).unwrap();
        let t = TrimTarget::level(25.0, 0.25);
        assert!(residual(&m, &t, &p.controls) <= 1e-8);
        // Tail lift held by the elevator (trailing edge up), wing angle of
        // attack held by the incidence, thrust near the level value.
        let c = p.controls;
        assert!(c.elevator < level.controls.elevator - 0.2, "{c:?}");
        let wing = 0.25 + c.incidence_sym;
        assert!((wing - level.controls.incidence_sym).abs() < 0.03, "{c:?}");
        assert!(c.thrust < 1.2 * level.controls.thrust, "{c:?}");
    }

    #[test]
    fn a_path_past_a_fold_stops_there_with_the_last_trim() {
        // The elevator-held tail stalls near α ≈ 0.27 rad at 25 m/s (the
        // NACA 0012 table's abrupt stall): the branch folds, Newton finds
        // no trim with every control free just past it.
        let m = model();
        let s = ColdSettings::default();
        let level = level_trim(&m, 25.0, 0.0, &s.newton).unwrap();
        let out = continue_pitch_plane(&m, &level, 0.35, &s).unwrap();
        let stop = out.stop.clone().expect("the path stops");
        assert!(matches!(stop, TrimError::NoConvergence { .. }), "{stop:?}");
        let a = out.last.target.alpha;
        assert!(a > 0.2 && a < 0.35 && out.fraction < 1.0, "{out:?}");
        assert!((out.fraction * 0.35 - a).abs() < 1e-12);
        assert!(residual(&m, &out.last.target, &out.last.controls) <= 1e-8);
        assert_eq!(out.into_result(), Err(stop));
    }

    #[test]
    fn no_alpha_past_the_tail_fold_trims_on_another_branch() {
        // Past the fold at 0.267 rad the continuation used to land on a
        // stalled-tail branch for some targets (0.33, 0.36, 0.38, 0.405:
        // "converged" at 25–29 N of thrust, elevator near −0.04) and stop
        // at the fold for others (0.27, 0.3, 0.4): a step over the fold is
        // now solved back and refused.
        let m = model();
        let s = ColdSettings::default();
        let level = level_trim(&m, 25.0, 0.0, &s.newton).unwrap();
        for a in [0.27, 0.3, 0.33, 0.36, 0.38, 0.4, 0.405] {
            let out = continue_pitch_plane(&m, &level, a, &s).unwrap();
            assert!(out.stop.is_some(), "α {a}: {:?}", out.last);
            let end = out.last.target.alpha;
            assert!((end - 0.267).abs() < 0.003, "α {a}: ends at {end}");
        }
        // Up to the fold the branch is followed as before: the elevator
        // moves smoothly to the tail's stall.
        let at = solve_cold_pitch_plane(&m, 25.0, 0.26, 0.0, &s).unwrap();
        assert!((at.controls.elevator + 0.200).abs() < 0.002, "{at:?}");
        assert!(at.controls.thrust < 13.0, "{at:?}");
    }

    #[test]
    fn continuation_through_zero_sideslip_switches_the_active_wing() {
        let m = model();
        let s = ColdSettings::default();
        let cfg = MorphConfig::default();
        let t = |beta| TrimTarget {
            speed: 25.0,
            alpha: 0.1,
            beta,
            roll: 0.0,
        };
        let start = solve_cold(&m, &t(0.2), &cfg, &s).unwrap();
        let out = continue_two_angle(&m, &start, &t(-0.2), &cfg, &s).unwrap();
        assert!(out.stop.is_none(), "{out:?}");
        let (a, b) = (start.controls, out.last.controls);
        assert_eq!(a.active, Side::Left);
        assert_eq!(b.active, Side::Right);
        // Γ = 0: the mirror image.
        assert!((a.rudder + b.rudder).abs() < 1e-6, "{a:?} {b:?}");
        assert!((a.incidence_asym + b.incidence_asym).abs() < 1e-6);
        assert!((a.morph - b.morph).abs() < 1e-6);
        assert!((a.thrust - b.thrust).abs() < 1e-6);
    }

    #[test]
    fn bad_targets_and_settings_are_refused() {
        let m = model();
        let cfg = MorphConfig::default();
        let s = ColdSettings::default();
        let t = TrimTarget {
            speed: 25.0,
            alpha: f64::NAN,
            beta: 0.0,
            roll: 0.0,
        };
        assert!(matches!(
            solve_cold(&m, &t, &cfg, &s),
            Err(TrimError::InvalidTarget { field: "alpha", .. })
        ));
        let bad = ColdSettings { max_step: 0.0, ..s };
        assert!(matches!(
            solve_cold(&m, &TrimTarget::level(25.0, 0.1), &cfg, &bad),
            Err(TrimError::InvalidTarget {
                field: "max_step",
                ..
            })
        ));
        assert!(matches!(
            solve_cold_pitch_plane(&m, 0.0, 0.1, 0.0, &s),
            Err(TrimError::InvalidTarget { field: "speed", .. })
        ));
    }
}
