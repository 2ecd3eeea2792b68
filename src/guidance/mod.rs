//! QNPAS guidance: attitude targets in, morph and surface commands out, by
//! natural continuation of the trim problem in time (Pons & Cirak §6.1,
//! Eq. 8).
//!
//! Pure: no clock, no I/O. At each tick [`Guidance::tick`] takes the target
//! (α, β, roll, U), solves the two-angle trim warm-started from its last
//! solution, handles the inboard/outboard switch with the sign of the
//! *target* β, and outputs thrust, elevator, rudder and every morph angle.
//!
//! - A target that is not finite (or not physical: U ≤ 0, |angle| ≥ 90°) is
//!   rejected with an error and changes nothing.
//! - A large jump is followed in sub-steps of at most `max_substep` rad
//!   (natural continuation), with a bounded number of solves per tick.
//! - A target outside the trim space is not an error: the guidance moves to
//!   the farthest reachable trim state on the straight way to it (bisection),
//!   holds there, and reports `clamped` with the limiting control. With
//!   [`GuidanceSettings::slide`] (the closed loop) a turn is unwound first,
//!   so that it is not left half unwound at a sideslip edge.
//!   [`edge_towards`] finds the edge on the ray from level flight.
//! - A solve that fails keeps the last good command (`healthy = false`).
//!
//! The guidance is open loop, as in the paper: it commands the trim
//! configuration of the target and never reads the flown state.

pub mod actuator;
mod continuation;
pub mod feedback;
pub mod path;

use serde::Serialize;

pub use actuator::{ActuatorBank, ActuatorModel};
pub use path::{scroll_ramp, TargetPath, Waypoint};

use crate::dynamics::{Model, ModelRef};
use crate::trim::{
    cold::{solve_cold, ColdSettings},
    trim_two_angle, trim_two_angle_cached, Controls, Limit, MorphConfig, MorphDof, NewtonSettings,
    TrimCache, TrimError, TrimPoint, TrimTarget,
};
use continuation::{Continuation, Detour, SWEEP_SIDE_CHOICE};

/// Guidance settings, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceSettings {
    /// The two-angle morph configuration (Γ, constraint side, morph DOF).
    pub morph: MorphConfig,
    /// Newton settings of each solve.
    pub newton: NewtonSettings,
    /// Largest continuation sub-step in (α, β, roll), rad. Default 0.05.
    pub max_substep: f64,
    /// Largest number of continuation sub-steps per tick. Default 6.
    pub max_substeps: usize,
    /// Bisection steps towards the trim-space edge. Default 4.
    pub bisections: usize,
    /// Largest rate at which the commanded trim target moves in
    /// (α, β, roll), rad/s. Default 1.0. A target that jumps (a step, or
    /// re-entry into the trim space far from where the guidance held at its
    /// edge) is approached at this rate instead of in one tick, which would
    /// be a violent command step.
    pub max_rate: f64,
    /// Largest change of any surface or morph angle per radian of target
    /// motion (plus 0.02 rad) before a converged solution is taken to be on
    /// another trim branch. Default 6.
    pub max_jump_ratio: f64,
    /// Distance, in (α, β, roll) rad, the guidance holds inside the edge
    /// of the trim space when a target is beyond it. 0 (the paper's open
    /// loop) holds at the edge itself; with feedback a margin leaves the
    /// loop authority (at a control limit there is none in one direction)
    /// and keeps it off a fold of the trim branch, where the linearization
    /// loses a direction. Default 0.
    pub edge_margin: f64,
    /// How far beyond a reached target the guidance looks for the edge,
    /// rad (0: it does not). A target closer to the edge than this is held
    /// back at `edge_margin` inside, so that the aircraft does not fly into
    /// the edge at speed. Default 0; the closed loop uses 0.02 (less than
    /// the 0.025-rad step of the default trim-space grid).
    pub edge_probe: f64,
    /// After a probe met the edge, the probed edge is kept (at the same
    /// offset from the reached point) until the probes have passed this
    /// many ticks in a row (0: let go at once). Near a fold the probe's
    /// solve can converge on one tick and fail on the next; the held point
    /// then comes and goes tick by tick, and where the trim is steep the
    /// command switching between the two trims departs (seen at 50 m/s
    /// outboard dihedral, (0.3, ±0.025): the morph moves 0.27 rad between
    /// them). Default 0; the closed loop uses 3.
    pub edge_keep_ticks: u32,
    /// The fraction of the rudder's limit past which an edge probe's trim
    /// counts as the rudder's edge (the probes of [`Guidance::tick`]): near its
    /// limit the rudder leaves the feedback next to nothing in one
    /// direction. Default 1 (the limit itself); the closed loop uses 0.95.
    pub rudder_edge: f64,
    /// Braking time towards the edge, s (0: no braking). Each tick the way
    /// ahead of the command (`edge_probe`, what it or the target, the
    /// faster, moves in `edge_brake`, and one tick's slew) is probed, and where that
    /// meets the edge at a distance δ the command moves at most at
    /// (δ − `edge_probe`) / `edge_brake`, and not slower than
    /// [`BRAKE_FLOOR_RATE`]: it comes to the edge slowing down instead of
    /// at the target's speed. Flown at the speed of a 1-s step (0.38 rad/s
    /// at (−0.15, 0.35), 25 m/s, Γ 0.3 inboard) into the rudder's edge, the
    /// held point came 0.06 rad behind the command at once, the sideslip
    /// overshot to 0.43, the fin stalled and the bank wandered to 80°.
    /// Default 0; the closed loop uses 0.3.
    pub edge_brake: f64,
    /// Largest growth of the command's speed, rad/s² (0: unlimited): the
    /// command's speed in (α, β, roll) grows by at most `max_accel`·dt per
    /// tick, or to the distance the target itself moved in the tick if
    /// that is more, so that a command held back (at an edge, by braking,
    /// by the slew rate) does not catch up in a leap, while a target that
    /// moves in steps is followed. Seen in 30° turns at
    /// Γ 0.3, (0.125, 0.325): the command leapt back towards the edge after
    /// a probe let go and the flight departed. Default 0; the closed loop
    /// uses 2.
    pub max_accel: f64,
    /// Unwind turns first: out of a turn into a wings-level target the
    /// roll moves before the angles, and at the edge a roll not yet reached
    /// still moves on with the angles drawn in as needed (see
    /// [`Guidance::tick`]), instead of the straight way that stops wherever
    /// it meets the edge. Default false (the paper's open loop); the closed
    /// loop sets it.
    pub slide: bool,
}

impl Default for GuidanceSettings {
    fn default() -> Self {
        Self {
            morph: MorphConfig::default(),
            newton: NewtonSettings::default(),
            max_substep: 0.05,
            max_substeps: 6,
            bisections: 4,
            max_rate: 1.0,
            max_jump_ratio: 6.0,
            edge_margin: 0.0,
            edge_probe: 0.0,
            edge_keep_ticks: 0,
            rudder_edge: 1.0,
            edge_brake: 0.0,
            max_accel: 0.0,
            slide: false,
        }
    }
}

/// Why a target was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuidanceError {
    /// The target is not usable (NaN, U ≤ 0, |angle| ≥ 90°).
    #[error("target rejected: {0}")]
    Rejected(TrimError),
    /// No trim at the initial condition.
    #[error("no initial trim: {0}")]
    NoInitialTrim(TrimError),
}

/// The `limiting_control` reported when the continuation meets a fold of the
/// trim branch rather than a control limit.
pub const FOLD: Limit = Limit::Fold;

/// Bisections of an edge probe that does not solve (the braking look-ahead
/// and the α/β/ray probes at a held point): 1/8 of the probe's length.
const EDGE_BISECTIONS: usize = 3;

/// Continuity bound of the steps from the edge to the held point (0.01
/// rad each).
const HELD_JUMP_RATIO: f64 = 25.0;

/// The slowest a braking command moves ([`GuidanceSettings::edge_brake`]),
/// rad/s: braking alone would approach the point `edge_probe` inside the
/// edge without ever reaching it.
pub const BRAKE_FLOOR_RATE: f64 = 0.05;

/// The roll moves along an edge at this fraction of `max_rate`: along an
/// edge the trim is steepest (the rudder at its limit at a sideslip edge).
const SLIDE_RATE: f64 = 0.25;

/// Ticks between tries of the other sign of sweep while the sweep limit
/// clamps the target.
const SWEEP_RETRY_TICKS: u32 = 25;

/// The guidance output of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GuidanceCommand {
    /// The commanded trim controls.
    #[serde(skip)]
    pub controls: Controls,
    /// The target the commands trim (equals `requested` unless clamped or
    /// still on the way).
    pub commanded: TrimTarget,
    /// The latest requested target.
    pub requested: TrimTarget,
    /// The requested target is outside the trim space: holding at its edge.
    pub clamped: bool,
    /// The control that limits, when clamped.
    pub limiting_control: Option<Limit>,
    /// The last solve succeeded.
    pub healthy: bool,
    /// Failed solves so far.
    pub failures: u64,
    /// Trim solves of this tick.
    pub solves: u32,
}

impl GuidanceCommand {
    /// The commanded trim as a trim point (its solve statistics unset).
    pub fn point(&self) -> TrimPoint {
        TrimPoint {
            target: self.commanded,
            controls: self.controls,
            residual_norm: 0.0,
            iterations: 0,
            evaluations: 0,
        }
    }
}

/// Level flight (zero α, β, roll) at the speed of `t`: the origin of the
/// rays the edge margin is measured along.
fn level_of(t: &TrimTarget) -> TrimTarget {
    TrimTarget {
        alpha: 0.0,
        beta: 0.0,
        roll: 0.0,
        ..*t
    }
}

/// Where a trim with fewer controls is looked for when `t` has none: `t`
/// without its sideslip and roll, then level flight at its speed (the
/// next ticks continue from there towards `t`).
pub fn fallbacks_of(t: &TrimTarget) -> [TrimTarget; 2] {
    [
        TrimTarget {
            beta: 0.0,
            roll: 0.0,
            ..*t
        },
        level_of(t),
    ]
}

/// The onboard guidance.
#[derive(Debug, Clone)]
pub struct Guidance<'m> {
    model: ModelRef<'m>,
    settings: GuidanceSettings,
    last: TrimPoint,
    /// The point held inside the edge while clamped (with `edge_margin`).
    held: Option<TrimPoint>,
    /// A probed edge kept while the probes pass again
    /// ([`GuidanceSettings::edge_keep_ticks`]):
    /// the held target's offset from the reached point, the limit, and the
    /// ticks the probes have passed since.
    sticky: Option<(TrimTarget, Limit, u32)>,
    /// Ticks until the other sign of sweep is tried again while clamped by
    /// the sweep limit ([`Self::switch_sweep_side`]).
    sweep_retry: u32,
    /// The way round a fold of the sweep branch being flown
    /// ([`Self::plan_detour`]).
    detour: Option<Detour>,
    /// Ticks until a way round the fold is looked for again.
    detour_retry: u32,
    /// The command's speed over the last tick, rad/s
    /// ([`GuidanceSettings::max_accel`], [`GuidanceSettings::edge_brake`]).
    cmd_speed: f64,
    out: GuidanceCommand,
    cache: TrimCache,
    /// The point whose three edge probes last passed, and the settings
    /// they passed with: probed again only when either changes (a held
    /// target repeats the same three solves from the same point every
    /// tick, to the same verdict).
    probes_passed: Option<(TrimTarget, Controls, GuidanceSettings)>,
}

fn distance(a: &TrimTarget, b: &TrimTarget) -> f64 {
    ((a.alpha - b.alpha).powi(2) + (a.beta - b.beta).powi(2) + (a.roll - b.roll).powi(2)).sqrt()
}

fn lerp(a: &TrimTarget, b: &TrimTarget, s: f64) -> TrimTarget {
    TrimTarget {
        speed: a.speed + s * (b.speed - a.speed),
        alpha: a.alpha + s * (b.alpha - a.alpha),
        beta: a.beta + s * (b.beta - a.beta),
        roll: a.roll + s * (b.roll - a.roll),
    }
}

/// Where the trim space ends on the straight way from level flight (at the
/// target's speed) to `target`: the last trim the guidance's continuation
/// reaches, and the control limit that stops it (`None` for the fold of
/// the branch, [`FOLD`]'s case). `Ok(None)` when the target itself trims.
/// This is how far a request that does not trim can be met, and why not
/// further: the CLI's answer to `trim` outside the trim space.
pub fn edge_towards(
    model: &Model,
    target: &TrimTarget,
    morph: &MorphConfig,
) -> Result<Option<(TrimPoint, Limit)>, GuidanceError> {
    target.validate().map_err(GuidanceError::Rejected)?;
    let settings = GuidanceSettings {
        morph: *morph,
        max_rate: 0.0,
        // The flight's per-tick steps (≤ 0.02 rad): larger steps can pass
        // over the fold onto another branch.
        max_substep: 0.01,
        max_substeps: 1000,
        bisections: 12,
        // Near a limit the trim is steep (the elevator moves ~14 rad per
        // rad of α next to its stop, where its effectiveness falls off):
        // the looser bound of the held point's steps, so that the edge
        // found is the limit and not a false branch jump before it.
        max_jump_ratio: HELD_JUMP_RATIO,
        ..GuidanceSettings::default()
    };
    let mut g = Guidance::new(model, settings, &level_of(target))?;
    let c = *g.tick(target, 1.0)?;
    if !c.clamped {
        return Ok(None);
    }
    // The fine steps near a limit can stop on a control jump before Newton
    // meets the bound: what lies a coarse step (0.05 rad) further out names
    // the limit (or the fold, when that still fails without a bound).
    let edge = c.point();
    let level = level_of(target);
    let d = distance(&level, &edge.target).max(1e-9);
    let probe = lerp(&level, &edge.target, (d + 0.05) / d);
    let limiting = match crate::trim::trim_two_angle(
        model,
        &probe,
        morph,
        Some(&edge.controls),
        &settings.newton,
    ) {
        Err(TrimError::OutsideTrimSpace {
            limiting_control, ..
        }) => limiting_control,
        _ => c.limiting_control.unwrap_or(FOLD),
    };
    Ok(Some((edge, limiting)))
}

impl<'m> Guidance<'m> {
    /// Start trimmed at `initial` (a robust cold solve).
    pub fn new(
        model: impl Into<ModelRef<'m>>,
        settings: GuidanceSettings,
        initial: &TrimTarget,
    ) -> Result<Self, GuidanceError> {
        let model = model.into();
        initial.validate().map_err(GuidanceError::Rejected)?;
        let cold = ColdSettings {
            newton: settings.newton,
            ..ColdSettings::default()
        };
        let p = solve_cold(&model, initial, &settings.morph, &cold)
            .map_err(GuidanceError::NoInitialTrim)?;
        Ok(Self::from_point(model, settings, p))
    }

    /// Start at a known trim point.
    pub fn from_point(
        model: impl Into<ModelRef<'m>>,
        settings: GuidanceSettings,
        point: TrimPoint,
    ) -> Self {
        let model = model.into();
        let out = GuidanceCommand {
            controls: point.controls,
            commanded: point.target,
            requested: point.target,
            clamped: false,
            limiting_control: None,
            healthy: true,
            failures: 0,
            solves: 0,
        };
        Self {
            model,
            settings,
            last: point,
            held: None,
            sticky: None,
            sweep_retry: 0,
            detour: None,
            detour_retry: 0,
            cmd_speed: 0.0,
            out,
            cache: Default::default(),
            probes_passed: None,
        }
    }

    /// The current command.
    pub fn command(&self) -> &GuidanceCommand {
        &self.out
    }

    /// The settings.
    pub fn settings(&self) -> &GuidanceSettings {
        &self.settings
    }

    /// Change the morph configuration (Γ, side, DOF): re-solves from the
    /// current commanded target.
    pub fn set_morph(&mut self, morph: MorphConfig) -> Result<(), TrimError> {
        let cold = ColdSettings {
            newton: self.settings.newton,
            ..ColdSettings::default()
        };
        let p = solve_cold(&self.model, &self.last.target, &morph, &cold)?;
        self.settings.morph = morph;
        self.last = p;
        self.detour = None;
        self.out.controls = p.controls;
        Ok(())
    }

    /// [`Self::set_morph`], falling back to the commanded target without
    /// its sideslip and roll, then to level flight at its airspeed, when the
    /// target has no trim in the new configuration (a failed wing shrinks
    /// the trim space): the next ticks continue from there towards the
    /// target and hold at the new edge.
    pub fn set_morph_towards(&mut self, morph: MorphConfig) -> Result<(), TrimError> {
        let t = self.last.target;
        // First the trim next to the flown one: Newton from the current
        // controls carried over to the new configuration. A wing frozen
        // where the trim has it leaves the flown trim a trim of the new
        // configuration, which this finds at once; the cold solve's
        // continuation from level flight can end on another branch (at
        // 25 m/s, (0.05, 0.275), left dihedral stuck at 0.729: right 0.48,
        // thrust 26 N where the flown trim has 0.30 and 13 N) and the jump
        // rolls the aircraft off. At the flown point, not the continuation's: at an edge the
        // command is held inside it, and the new configuration's edge lies
        // elsewhere (solved at the continuation's target, the command
        // jumped 0.05 rad in β in one tick at the rudder-limited edge and
        // departed). The next ticks continue from here at the slew rate.
        let flown = self.out.commanded;
        let guess = self.out.controls.carried_to(morph, flown.beta);
        if let Ok(p) = trim_two_angle(
            &self.model,
            &flown,
            &morph,
            Some(&guess),
            &self.settings.newton,
        ) {
            self.adopt(morph, p);
            return Ok(());
        }
        let first = match self.set_morph(morph) {
            Ok(()) => return Ok(()),
            Err(e) => e,
        };
        for fallback in fallbacks_of(&t) {
            let saved = self.last;
            self.last.target = fallback;
            match self.set_morph(morph) {
                Ok(()) => return Ok(()),
                Err(_) => self.last = saved,
            }
        }
        Err(first)
    }

    /// Fly the trim `p` of the configuration `morph` from now on (found
    /// next to the flown one: the way there and the held edge start over).
    fn adopt(&mut self, morph: MorphConfig, p: TrimPoint) {
        self.settings.morph = morph;
        self.last = p;
        self.held = None;
        self.sticky = None;
        self.detour = None;
        self.out.controls = p.controls;
        self.out.commanded = p.target;
    }

    /// Re-solve the trim for held controls that moved (a failed thrust,
    /// elevator or rudder on its way to where it stays, `trim::HeldSurfaces`):
    /// Newton warm from the commanded controls at the commanded target or,
    /// where that has no trim with the new values, at the first of
    /// `towards_level` (fractions of the way from level flight, e.g. 0.98)
    /// that does; a solution counts only if `accept(old, new)` (the caller's
    /// bound on how far the command may move at once). The next ticks
    /// continue from there towards the target and hold at the new edge.
    /// Nothing changes when none is accepted.
    pub fn retrim_held(
        &mut self,
        morph: MorphConfig,
        towards_level: &[f64],
        accept: impl Fn(&Controls, &Controls) -> bool,
    ) -> bool {
        let flown = self.out.commanded;
        let guess = self.out.controls.carried_to(morph, flown.beta);
        let level = level_of(&flown);
        for &f in std::iter::once(&1.0).chain(towards_level) {
            let at = lerp(&level, &flown, f);
            let Ok(p) = trim_two_angle(
                &self.model,
                &at,
                &morph,
                Some(&guess),
                &self.settings.newton,
            ) else {
                continue;
            };
            if !accept(&self.out.controls, &p.controls) {
                continue;
            }
            self.adopt(morph, p);
            return true;
        }
        false
    }

    /// Bisect [`EDGE_BISECTIONS`] times between the trim `lo` and the
    /// target `hi` that does not solve from it: the last trim reached, and
    /// the last limit met on the way other than the fold.
    fn bisect_edge(&mut self, mut lo: TrimPoint, mut hi: TrimTarget) -> (TrimPoint, Option<Limit>) {
        let mut met = None;
        for _ in 0..EDGE_BISECTIONS {
            let mid = lerp(&lo.target, &hi, 0.5);
            self.out.solves += 1;
            match self.probe_solve(&mid, &lo) {
                Ok(q) => lo = q,
                Err(l) => {
                    if l != FOLD {
                        met = Some(l);
                    }
                    hi = mid;
                }
            }
        }
        (lo, met)
    }

    /// An edge probe's solve ([`Self::tick`]): the trim at `t` from `from`,
    /// or what bounds it there, a control limit or the fold ([`FOLD`]). A
    /// trim with the rudder past [`GuidanceSettings::rudder_edge`] of its
    /// limit counts as the rudder's edge: the feedback has next to nothing
    /// left there in one direction, and the fin's effectiveness falls away
    /// (at 25 m/s,
    /// Γ 0.3 inboard, α −0.175, the trim rudder goes from 0.64 to 0.85 rad
    /// between β 0.325 and 0.345); the step's overshoot past such a target
    /// stalled the fin and the Dutch roll departed.
    fn probe_solve(&mut self, t: &TrimTarget, from: &TrimPoint) -> Result<TrimPoint, Limit> {
        match self.solve_within(t, from, HELD_JUMP_RATIO) {
            Ok(q) => {
                let limit = self
                    .model
                    .aircraft()
                    .surface_limit(crate::aircraft::ControlRole::Rudder);
                if q.controls.rudder.abs() > self.settings.rudder_edge * limit {
                    Err(Limit::Rudder)
                } else {
                    Ok(q)
                }
            }
            Err(TrimError::OutsideTrimSpace {
                limiting_control, ..
            }) => Err(limiting_control),
            Err(_) => Err(FOLD),
        }
    }

    /// How far the command may move this tick from `before` towards `out`:
    /// the slew step `reach`, less where the way ahead meets the edge
    /// ([`GuidanceSettings::edge_brake`]) and where the command's speed
    /// would grow faster than [`GuidanceSettings::max_accel`].
    fn command_reach(
        &mut self,
        before: &TrimPoint,
        out: &TrimPoint,
        reach: f64,
        dt: f64,
        target_moved: f64,
    ) -> f64 {
        let mut reach = reach;
        if dt <= 0.0 {
            return reach;
        }
        let d = distance(&before.target, &out.target);
        let tau = self.settings.edge_brake;
        if tau > 0.0 && d > 1e-9 {
            // The probes leave the solver's kept Jacobian as it was: the
            // rest of the guidance solves as without braking (a Jacobian
            // from a probe near a fold made a held point solve that had
            // not, at 50 m/s Γ 0 inboard (0.25, ±0.075)).
            let kept = self.cache.clone();
            // At the faster of the command's and the target's speed: a
            // command slowed by braking would otherwise look less far
            // ahead, miss the edge, and go on at the target's speed.
            let speed = self.cmd_speed.max(target_moved / dt);
            let look = self.settings.edge_probe + speed * tau + reach;
            let probe = lerp(&before.target, &out.target, look / d);
            self.out.solves += 1;
            if self.probe_solve(&probe, before).is_err() {
                // Bisect for the edge on the way ahead.
                let (lo, _) = self.bisect_edge(*before, probe);
                let delta = distance(&before.target, &lo.target);
                let rate = ((delta - self.settings.edge_probe) / tau).max(BRAKE_FLOOR_RATE);
                reach = reach.min(rate * dt);
            }
            self.cache = kept;
        }
        if self.settings.max_accel > 0.0 {
            // Catching up is limited, following is not: a target that
            // moves in steps (OFFBOARD setpoints slower than the guidance
            // rate, or late) moves the command by its step at once; held
            // to the acceleration from rest instead, the command lagged
            // the pymavlink scroll by twice the error at --speedup 50.
            let accel = (self.cmd_speed + self.settings.max_accel * dt) * dt;
            reach = reach.min(accel.max(target_moved));
        }
        reach
    }

    /// One guidance tick of `dt` seconds towards `target`.
    pub fn tick(
        &mut self,
        target: &TrimTarget,
        dt: f64,
    ) -> Result<&GuidanceCommand, GuidanceError> {
        target.validate().map_err(GuidanceError::Rejected)?;
        let before = self.out.point();
        // How far the target itself moved since the last tick: the
        // command's acceleration limit never holds it back from that.
        let target_moved = distance(&self.out.requested, target);
        self.out.requested = *target;
        // On a way round a fold the command aims at its next waypoint.
        let requested = self.detour_aim(target);
        // Slew limit: the commanded target moves at most max_rate·dt.
        let reach = self.settings.max_rate * dt.max(0.0);
        let dist = distance(&self.last.target, &requested);
        let slewed = dist > reach && reach > 0.0;
        let limited = if slewed
            && self.settings.slide
            && requested.roll == 0.0
            && self.last.target.roll != 0.0
        {
            // Wings level first: out of a turn, the roll moves by up to the
            // whole step, the angles (and speed) with what is left of it. A
            // roll that lingers is a turn that goes on (the path frame turns
            // with it); from a turn to a target beyond the sideslip edge the
            // straight way met the edge with most of the bank still on. A
            // turn reversal (to another roll) keeps the straight way: roll
            // first there reversed the bank with the old sideslip kept (a
            // skid) and departed.
            let last = self.last.target;
            let droll = (requested.roll - last.roll).clamp(-reach, reach);
            let rest = reach - droll.abs();
            let ang = ((requested.alpha - last.alpha).powi(2)
                + (requested.beta - last.beta).powi(2))
            .sqrt();
            let s_ang = if ang > 0.0 {
                (rest / ang).min(1.0)
            } else {
                1.0
            };
            TrimTarget {
                speed: last.speed + s_ang * (requested.speed - last.speed),
                alpha: last.alpha + s_ang * (requested.alpha - last.alpha),
                beta: last.beta + s_ang * (requested.beta - last.beta),
                roll: last.roll + droll,
            }
        } else if slewed {
            lerp(&self.last.target, &requested, reach / dist)
        } else {
            requested
        };
        let target = &limited;
        let saved_ratio = self.settings.max_jump_ratio;
        if self.detour.is_some() {
            // The way round a fold is flown with the bound it was planned
            // with (Self::plan_detour).
            self.settings.max_jump_ratio = HELD_JUMP_RATIO;
        }
        let mut run = self.continue_towards(self.last, target);
        self.settings.max_jump_ratio = saved_ratio;
        if self.settings.slide
            && self.settings.morph.dof == MorphDof::Sweep
            && self.last.controls.morph.abs() < SWEEP_SIDE_CHOICE
            && run.base.controls.morph.abs() >= SWEEP_SIDE_CHOICE
        {
            run.solves += self.choose_sweep_side(&mut run.base, &requested);
        }
        if self.settings.slide
            && self.settings.morph.dof == MorphDof::Sweep
            && !run.reached
            && run.limiting == Some(Limit::Sweep)
        {
            if self.sweep_retry == 0 {
                self.switch_sweep_side(&mut run, target);
                self.sweep_retry = SWEEP_RETRY_TICKS;
            } else {
                self.sweep_retry -= 1;
            }
        }
        if self.detour.is_some() && !run.reached && run.failed_any {
            // A leg that does not get through drops the way.
            self.detour = None;
        }
        if self.settings.slide
            && self.settings.morph.dof == MorphDof::Sweep
            && !run.reached
            && run.failed_any
            && run.limiting.is_none()
            && self.detour.is_none()
        {
            if self.detour_retry == 0 {
                self.detour_retry = SWEEP_RETRY_TICKS;
                // From the point flown (held inside the edge): next to
                // the fold the trim is steep and the way back from the
                // continuation's last point does not solve.
                let (d, n) = self.plan_detour(&before, &requested);
                run.solves += n;
                if d.is_some() {
                    self.detour = d;
                    run.base = before;
                }
            } else {
                self.detour_retry -= 1;
            }
        }
        // At the edge with the roll not yet where it is wanted, the roll
        // keeps its priority: it moves on (at SLIDE_RATE of the slew rate)
        // with the angles as they are or, where that leaves the trim space,
        // drawn towards level flight (to 3/4, 1/2, 1/4 of them, or zero: one
        // solve each; level flight is always inside). Targets without a
        // roll change (the NPAS scrolls) are untouched: their edge is where
        // the straight way meets it, as in the paper.
        if self.settings.slide && !run.reached && run.failed_any {
            let stop = run.base.target;
            let droll = requested.roll - stop.roll;
            if droll.abs() > 1e-9 {
                let step = SLIDE_RATE
                    * if reach > 0.0 {
                        reach
                    } else {
                        self.settings.max_substep
                    };
                for f in [1.0, 0.75, 0.5, 0.25, 0.0] {
                    let toward = TrimTarget {
                        alpha: f * stop.alpha,
                        beta: f * stop.beta,
                        roll: requested.roll,
                        ..stop
                    };
                    let gap = distance(&stop, &toward);
                    let goal = lerp(&stop, &toward, (step / gap.max(1e-12)).min(1.0));
                    run.solves += 1;
                    // Near an edge the trim is steep: the looser
                    // continuity bound of the held point's steps.
                    if let Ok(p) = self.solve_within(&goal, &run.base, HELD_JUMP_RATIO) {
                        run.base = p;
                        break;
                    }
                }
            }
        }
        // At the edge with the roll where it is wanted, the point moves
        // along the edge towards the target: the held point is the nearest
        // reachable one, not wherever the straight way met the edge. A
        // scroll that leaves the trim space and circles back (the paper's
        // multiaxis scroll beyond our fold) was otherwise held in a corner
        // of the space (the fold at the sideslip edge) while the target
        // went round, and departed there. One step per tick of what the
        // slew rate leaves after the straight way's progress, in the first direction of a fan about the
        // target's (±30°, ±60°, ±85°) that trims and comes closer, with
        // the ordinary continuity bound (a step over a fold onto another
        // branch is refused).
        if self.settings.slide
            && !run.reached
            && run.failed_any
            && (requested.roll - run.base.target.roll).abs() <= 1e-9
        {
            let stop = run.base.target;
            let step = if reach > 0.0 {
                reach
            } else {
                self.settings.max_substep
            };
            let (da, db) = (requested.alpha - stop.alpha, requested.beta - stop.beta);
            let gap = da.hypot(db);
            if gap > 1e-6 && distance(&self.last.target, &stop) < step - 1e-6 {
                let (ua, ub) = (da / gap, db / gap);
                // What the straight way moved this tick counts against the
                // step: the point moves at most at the slew rate.
                let moved = distance(&self.last.target, &stop);
                let len = (step - moved).min(gap);
                for deg in [30.0f64, -30.0, 60.0, -60.0, 85.0, -85.0] {
                    let (s, c) = deg.to_radians().sin_cos();
                    let goal = TrimTarget {
                        alpha: stop.alpha + len * (c * ua - s * ub),
                        beta: stop.beta + len * (s * ua + c * ub),
                        ..stop
                    };
                    run.solves += 1;
                    if let Ok(p) = self.solve(&goal, &run.base) {
                        if distance(&p.target, &requested) < distance(&stop, &requested) - 1e-9 {
                            run.base = p;
                            break;
                        }
                    }
                }
            }
        }
        let Continuation {
            base,
            reached,
            failed_any,
            mut limiting,
            solves,
        } = run;
        // A non-limit failure is a fold of the trim branch (with the abrupt
        // stall of the section data, lift curves fold over): continuation
        // cannot pass it, and the solutions beyond belong to another branch
        // (e.g. a stalled tail). The guidance treats the fold as the edge of
        // the trim space rather than jumping branches mid-maneuver.
        if !reached && failed_any && limiting.is_none() {
            limiting = Some(FOLD);
        }
        let progressed = base.target != self.last.target || reached;
        self.out.solves = solves;
        if progressed || !failed_any {
            self.last = base;
            self.out.controls = base.controls;
            self.out.commanded = base.target;
            self.out.healthy = true;
        } else {
            self.out.healthy = limiting.is_some();
            if limiting.is_none() {
                self.out.failures += 1;
            }
        }
        self.out.clamped = !reached && limiting.is_some();
        self.out.limiting_control = if self.out.clamped { limiting } else { None };
        // Hold a margin inside the edge. The continuation stays where it is
        // (at the edge while the target stays beyond it: stationary); the
        // command is the point `edge_margin` inside the edge on the ray from
        // level flight at the target's speed, solved warm from the last
        // such point: a deterministic function of the edge, no jitter.
        // A reached target is probed `edge_margin` further out on that ray,
        // so that a target approaching the edge is held back before the
        // aircraft gets there (folds are where the linearization loses a
        // direction; flying into one at speed overshoots it).
        let m = self.settings.edge_margin;
        // (start, held target): the continuation to the held point starts
        // at the reached point.
        let mut edge: Option<(TrimPoint, TrimTarget)> = None;
        let along_ray = |e: &TrimTarget| {
            let level = level_of(e);
            let d = distance(&level, e);
            lerp(e, &level, (m / d.max(1e-9)).min(1.0))
        };
        if m > 0.0 && self.settings.edge_probe > 0.0 {
            let p = self.last;
            let level = level_of(&p.target);
            let d = distance(&level, &p.target);
            if self.out.clamped {
                edge = Some((p, along_ray(&p.target)));
                self.sticky = None;
            } else if d > 1e-6 {
                // Probes: on the ray from level flight, then along α and
                // along β outwards (a target near the fold in α at a large
                // sideslip is near no edge on the ray, and flying into the
                // fold there pitched the aircraft through it). The first
                // that fails is bisected for the edge, and the point held
                // `edge_margin` inside it the way that probe went.
                let sign = |x: f64| if x >= 0.0 { 1.0 } else { -1.0 };
                let probe_ray = lerp(&level, &p.target, (d + self.settings.edge_probe) / d);
                let probe_a = TrimTarget {
                    alpha: p.target.alpha + sign(p.target.alpha) * self.settings.edge_probe,
                    ..p.target
                };
                let probe_b = TrimTarget {
                    beta: p.target.beta + sign(p.target.beta) * self.settings.edge_probe,
                    ..p.target
                };
                let key = (p.target, p.controls, self.settings);
                let passed_before = self.probes_passed == Some(key);
                self.probes_passed = None;
                let all = [probe_ray, probe_a, probe_b];
                let probes: &[TrimTarget] = if passed_before { &[] } else { &all };
                for (k, &probe) in probes.iter().enumerate() {
                    self.out.solves += 1;
                    let Err(mut lim) = self.probe_solve(&probe, &p) else {
                        continue;
                    };
                    // Bisect for the edge between the target and the probe.
                    let (lo, met) = self.bisect_edge(p, probe);
                    if let Some(l) = met {
                        lim = l;
                    }
                    self.out.clamped = true;
                    self.out.limiting_control = Some(lim);
                    let e = lo.target;
                    let held = match k {
                        0 => along_ray(&e),
                        1 => TrimTarget {
                            alpha: sign(e.alpha) * (e.alpha.abs() - m).max(0.0),
                            ..e
                        },
                        _ => TrimTarget {
                            beta: sign(e.beta) * (e.beta.abs() - m).max(0.0),
                            ..e
                        },
                    };
                    edge = Some((p, held));
                    if self.settings.edge_keep_ticks > 0 {
                        let off = TrimTarget {
                            speed: 0.0,
                            alpha: held.alpha - p.target.alpha,
                            beta: held.beta - p.target.beta,
                            roll: held.roll - p.target.roll,
                        };
                        self.sticky = Some((off, lim, 0));
                    }
                    break;
                }
                if edge.is_none() {
                    self.probes_passed = Some(key);
                    // The probes passed: a probed edge is kept, at the same
                    // offset from the reached point, until they have passed
                    // `edge_keep_ticks` ticks in a row.
                    if let Some((off, lim, n)) = self.sticky {
                        if n + 1 < self.settings.edge_keep_ticks {
                            self.sticky = Some((off, lim, n + 1));
                            self.out.clamped = true;
                            self.out.limiting_control = Some(lim);
                            let held = TrimTarget {
                                alpha: p.target.alpha + off.alpha,
                                beta: p.target.beta + off.beta,
                                roll: p.target.roll + off.roll,
                                ..p.target
                            };
                            edge = Some((p, held));
                        } else {
                            self.sticky = None;
                        }
                    }
                }
            } else {
                self.sticky = None;
            }
        } else {
            self.sticky = None;
        }
        if let Some((start, held)) = edge {
            // Warm from the last held point when it is near; otherwise by
            // continuation from the start in steps of at most 0.01 rad (a
            // single Newton solve far from its start can land on another
            // branch with the same target).
            self.held = match self.held.filter(|h| distance(&h.target, &held) < 0.01) {
                Some(h) => {
                    self.out.solves += 1;
                    self.solve_within(&held, &h, HELD_JUMP_RATIO).ok()
                }
                None => {
                    let n = ((distance(&start.target, &held) / 0.01).ceil() as usize).clamp(1, 50);
                    let mut q = Some(start);
                    for k in 1..=n {
                        let goal = lerp(&start.target, &held, k as f64 / n as f64);
                        self.out.solves += 1;
                        // Near an edge the trim is steep (the rudder moves
                        // ~10 rad per rad at a rudder-limited edge): small
                        // steps with a looser continuity bound.
                        q = q
                            .and_then(|from| self.solve_within(&goal, &from, HELD_JUMP_RATIO).ok());
                    }
                    q
                }
            };
        } else {
            self.held = None;
        }
        // With sweep, at an edge whose held point does not solve, the
        // command stays where it is (a trim, flown) rather than going to
        // the edge itself: at 25 m/s, Γ 0 outboard sweep, (0.05, 0.05) lies
        // on a fold past a hole in the trim space, and the command went
        // there in one 0.58-rad sweep step (the slew-limited step below
        // jumps with sweep) and departed. With dihedral that step does
        // not jump, and going on from the held point there reaches targets
        // next to a fold (50 m/s, Γ 0 outboard, (0.3, ±0.025): held at β 0
        // when the command stayed).
        let edge_unsolved =
            self.settings.morph.dof == MorphDof::Sweep && edge.is_some() && self.held.is_none();
        let mut out = match self.held {
            Some(h) => h,
            None if edge_unsolved => before,
            None => self.last,
        };
        // The command itself moves at most at the slew rate: between the
        // held point, the edge and a target that comes back inside, the
        // command would otherwise jump (0.04 rad in a tick, seen where a
        // rapid scroll came back inside at the corner of a rudder edge and
        // the fold: the aircraft pitched through the fold to 20°).
        if self.settings.slide && reach > 0.0 {
            let d = distance(&before.target, &out.target);
            let reach = self.command_reach(&before, &out, reach, dt, target_moved);
            if d > reach + 1e-9 {
                let goal = lerp(&before.target, &out.target, reach / d);
                self.out.solves += 1;
                // With dihedral, a step that does not solve leaves the
                // command where it was: jumping to the far point instead
                // departed at 50 m/s on a reconfigured wing frozen at its
                // limit past the fold (the held point needed the other wing
                // 0.6 rad away). With sweep the far point may be the other
                // sign's branch, taken on purpose (choose_sweep_side,
                // switch_sweep_side); staying lost those points (25 m/s
                // Γ 0 inboard sweep 116 -> 115 of 122 held).
                out = match self.solve_within(&goal, &before, HELD_JUMP_RATIO) {
                    Ok(p) => p,
                    Err(_) if self.settings.morph.dof == MorphDof::Dihedral => before,
                    Err(_) => out,
                };
            }
        }
        if dt > 0.0 {
            self.cmd_speed = distance(&before.target, &out.target) / dt;
        }
        self.out.controls = out.controls;
        self.out.commanded = out.target;
        if !reached && failed_any && limiting.is_none() && progressed {
            // Progress, but a non-limit failure stopped us: count it.
            self.out.failures += 1;
        }
        Ok(&self.out)
    }
}

#[cfg(test)]
mod tests;
