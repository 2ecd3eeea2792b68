//! Closed-loop QNPAS: a gain-scheduled LQR around the trim feed-forward.
//!
//! The guidance commands the trim of the target (the paper's open loop).
//! That holds a target only where its trim is stable and the model exact.
//! This module closes the loop around it:
//!
//! ```text
//! u = u_trim(target) − K(trim) · [δx; z]
//! ```
//!
//! - `δx = [δv_b, δω_b, δθ]` is the flown state's error from the commanded
//!   trim state in the linearization's error coordinates
//!   ([`crate::stability::linearize`]: body velocity and rate differences,
//!   body-frame attitude rotation vector), in the *path frame* the target is
//!   relative to. Position is not fed back: HOLD keeps its height by an
//!   outer loop that tilts the path frame (`sitl::vehicle`).
//! - `z` integrates the airspeed, α and β errors (response − commanded
//!   trim) and the three attitude-error components (roll among them), so
//!   that a model error (or wind) leaves no steady offset in what the target
//!   names: the attitude *and* its angles to the flight path. Six
//!   integrators for six inputs pin the steady state to the trim itself;
//!   integrating α, β and roll alone leaves equilibria with the right α, β
//!   on a path 2° off level (near the tail's stall, with 11 N more thrust),
//!   and without the airspeed one at the wrong speed (22 N more thrust next
//!   to a fold).
//! - The inputs are the two-angle trim controls: thrust, elevator, rudder,
//!   symmetric and asymmetric incidence and the active wing's morph DOF.
//! - `K` is a **discrete** LQR at the guidance rate: `(A, B)` is the model's
//!   own central-difference linearization at the commanded trim (A as
//!   [`crate::stability::jacobian`], B by the same differences over the six
//!   inputs), discretized with a zero-order hold by the matrix exponential of
//!   `[[A, B], [0, 0]]·dt`, and the Riccati equation solved by the
//!   structure-preserving doubling algorithm (Chu, Fan & Lin 2005). Discrete
//!   because the command is held for a whole tick (20 ms at 50 Hz, against a
//!   pitch divergence of up to ~6 /s near the fold): the continuous design
//!   would ignore that delay where it matters most.
//! - Weights by Bryson's rule ([`FeedbackWeights`]): each state and input is
//!   scaled by the largest excursion one would accept.
//! - Saturation: the command is clamped to the actuator limits and to the
//!   feedback's authority ([`FeedbackSettings::authority`]); an integrator
//!   holds while its growth would push a clamped channel further into its
//!   limit (conditional integration, the anti-windup), and every integrator
//!   is bounded. Near the trim-space edge the
//!   feedback has only the authority the trim leaves, by construction.
//! - Stall protection ([`FeedbackSettings::stall_protect`], 0.17 rad by
//!   default; `[run] stall_protect`, `mission run --stall-protect`, `inf`
//!   turns it off): the feedback's shares of the inputs that turn a wing
//!   (its incidence, and the morph DOF on the wing it moves: in sideslip
//!   dihedral turns the stations too) are scaled back, per wing, where they
//!   would push the wing's largest station angle of attack past the
//!   protection angle, evaluated on the flown state with the commanded
//!   controls (two right-hand sides per tick), in the flow the wing meets
//!   (relative to all of the air: gusts and turbulence included). Past the
//!   section's lift maximum the lift gain of those inputs turns over and
//!   the linear law, designed on the attached-flow slope, pushes deeper: at
//!   the clamp of the rapid scrolls a wing was driven to 30° of station α,
//!   and the roll that followed is chaotic in the controller's settings
//!   (4.6° to 88° over the regain steps tried). At 0.17 rad it is ≤ 2.6°
//!   over the same settings, and the holding maps lose fewer points. (Judged
//!   against the mean air instead, the protection took the roll authority
//!   of a wing the gusts had not pushed near the stall, and the
//!   moderate-turbulence hold departed.) At 0.19 to 0.26 rad the paper
//!   maneuvers roll to 23°–180° (README, "Closed loop").
//! - The protection's rate limit ([`FeedbackSettings::protect_rate`],
//!   2 rad/s by default): the stall protection's cut moves the morph
//!   command at most that fast beyond the loop's own motion, so that it
//!   cannot take a wing's share off in one tick (the morph's inertial
//!   reaction and the design's actuator-rate state then drive a
//!   tick-to-tick oscillation).
//! - Scheduling: gains are recomputed when the commanded trim moved more than
//!   [`FeedbackSettings::regain_step`] (0.02 rad in α, β, roll) since the last
//!   design, or the active wing or the reference changed kind; in between the
//!   last gains are used. A redesign is spread over ~6 ticks
//!   ([`FeedbackSettings::spread`], the default) while the last gains fly
//!   on, unless the trim outruns it ([`FeedbackSettings::urgent_step`]);
//!   measured in `benches/missions.rs`.
//! - A design that fails (no stabilizing Riccati solution, a non-finite
//!   matrix) is reported and the loop falls back to the open-loop trim for
//!   that tick: never a NaN command.

use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::dynamics::DIHEDRAL;
use crate::dynamics::{
    frames::dcm_from_quat, AirMotion, FlightSnapshot, Inputs, Model, StateVec, OMEGA, POS, QUAT,
    VEL,
};
use crate::stability::linearize::{error_rate, local, retract};
use crate::stability::{eigen, jacobian, ErrVec, JacobianSteps, E_ATT};
use crate::trim::{ConstraintSide, Control, Controls, MorphDof, TrimPoint, TrimTarget};

/// The default stall protection, rad of wing station angle of attack
/// ([`FeedbackSettings::stall_protect`]).
pub const DEFAULT_STALL_PROTECT: f64 = 0.17;

/// Check a stall protection angle: finite within [0.05, 1] rad, or +∞
/// (off). The problem, worded, when not.
pub fn check_stall_protect(a: f64) -> Result<(), String> {
    if a == f64::INFINITY || (a.is_finite() && (0.05..=1.0).contains(&a)) {
        Ok(())
    } else {
        Err(format!("{a} must be in [0.05, 1] rad, or inf (off)"))
    }
}

/// Number of feedback inputs.
pub const N_INPUTS: usize = 6;
/// The feedback inputs' names, in the order of `K`'s rows (the two-angle
/// controls, [`Control::ALL`]).
pub const INPUT_NAMES: [&str; N_INPUTS] = Control::NAMES;
/// Core error states `[δv_b, δω_b, δθ]`.
const N_CORE: usize = 9;
/// Air-motion components of the gust feed-forward: the air's velocity in
/// body axes and its rotation ([`gust_model`]).
pub const N_GUST: usize = 6;
/// Largest number of integrated errors.
const N_INT: usize = 6;

/// An integrated error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Integrated {
    Alpha,
    Beta,
    /// Attitude-error component (0 roll, 1 pitch, 2 yaw axis).
    Attitude(usize),
    /// Airspeed error.
    Airspeed,
}

/// The Bryson scale of an integrated error: rad·s for angles; the
/// airspeed's (m) is its scale times the angle integral's time
/// (`integral / attitude`, 1 s by default).
fn integral_scale(w: &FeedbackWeights, kind: Integrated) -> f64 {
    match kind {
        Integrated::Airspeed => w.velocity * w.integral / w.attitude,
        _ => w.integral,
    }
}

/// What is integrated: the airspeed, α, β and the three attitude-error
/// components.
///
/// Six integrators for six inputs pin the steady state to the trim itself:
/// airspeed, α and β fix the body velocity, the attitude fixes the rest.
/// With fewer the nonlinear closed loop has other equilibria a transient
/// can settle on (seen: α, β and attitude exact at the wrong airspeed with
/// 22 N more thrust next to a fold; α, β exact on a path 2° off level).
const INTEGRATED: [Integrated; N_INT] = [
    Integrated::Airspeed,
    Integrated::Alpha,
    Integrated::Beta,
    Integrated::Attitude(0),
    Integrated::Attitude(1),
    Integrated::Attitude(2),
];

/// Bryson's-rule scales: the largest acceptable excursion of each state and
/// input. `Q = diag(1/scale²)`, `R = diag(1/scale²)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeedbackWeights {
    /// Body velocity error, m/s.
    pub velocity: f64,
    /// Body rate error, rad/s.
    pub rate: f64,
    /// Attitude error, rad.
    pub attitude: f64,
    /// Integrated α, β and attitude errors, rad·s.
    pub integral: f64,
    /// Thrust, N.
    pub thrust: f64,
    /// Elevator and rudder, rad.
    pub surface: f64,
    /// Symmetric and asymmetric incidence, rad.
    pub incidence: f64,
    /// The active morph DOF, rad.
    pub morph: f64,
}

impl Default for FeedbackWeights {
    fn default() -> Self {
        Self {
            velocity: 1.0,
            rate: 0.5,
            attitude: 0.02,
            integral: 0.02,
            thrust: 10.0,
            surface: 0.15,
            incidence: 0.1,
            morph: 0.2,
        }
    }
}

impl FeedbackWeights {
    /// Check every scale is finite and positive; names the bad one.
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("velocity", self.velocity),
            ("rate", self.rate),
            ("attitude", self.attitude),
            ("integral", self.integral),
            ("thrust", self.thrust),
            ("surface", self.surface),
            ("incidence", self.incidence),
            ("morph", self.morph),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "feedback weight {n} = {v}: must be a finite number > 0"
                ));
            }
        }
        Ok(())
    }

    fn input_scales(&self) -> [f64; N_INPUTS] {
        [
            self.thrust,
            self.surface,
            self.surface,
            self.incidence,
            self.incidence,
            self.morph,
        ]
    }
}

/// Feedback settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackSettings {
    /// Bryson weights.
    pub weights: FeedbackWeights,
    /// Redesign the gains when the commanded trim moved more than this in
    /// (α, β, roll), rad. 0 = every tick. Default 0.02.
    pub regain_step: f64,
    /// Bound of each integrated angle error, rad·s (the airspeed's scales
    /// with its weight). Default 0.3.
    pub integral_limit: f64,
    /// Attitude errors are clipped to ±this before the gain, rad (a linear
    /// law far outside its validity would only saturate). Default 0.4.
    pub attitude_clip: f64,
    /// Velocity errors are clipped to ±this, m/s. Default 6.
    pub velocity_clip: f64,
    /// Rate errors are clipped to ±this, rad/s. Default 2.
    pub rate_clip: f64,
    /// Largest feedback share per input ([`INPUT_NAMES`] order), in the
    /// input's units. The linearization holds near its trim; past a stall
    /// an effector's gain changes sign and a linear law pushes deeper in
    /// (seen: +0.25 rad of symmetric incidence stalling the wing with 35 N
    /// of extra thrust). Defaults: unbounded for thrust, elevator and
    /// rudder (their limits bound them), 0.2 and 0.25 rad for symmetric and
    /// asymmetric incidence, 0.5 rad for the morph DOF; a share at its
    /// bound counts as saturation.
    pub authority: [f64; N_INPUTS],
    /// Spread a redesign over guidance ticks ([`DesignJob`]): the last
    /// gains fly on until the new ones, designed for the commanded trim
    /// where the redesign started, are ready ~6 ticks (0.12 s at 50 Hz)
    /// later, so that no tick carries a whole design (~0.58 ms; guidance
    /// tick p99 ~0.16 ms instead of ~0.57 ms, `benches/missions.rs`). The
    /// first design, one after the active wing changed, and one the trim
    /// outran ([`FeedbackSettings::urgent_step`]) are computed at once.
    /// Default true (with the stall protection on, the default). Without
    /// the stall protection the rapid scroll at T = 5 s, Γ 0.3 outboard,
    /// rolls to 13° spread (4.6° designed at once); that roll is chaotic
    /// in the controller's settings, not a measure of staleness: designed
    /// at once with a regain step of 0.01 rad it is 44°; the feedback had
    /// stalled a wing by its incidence share. With the stall protection at
    /// 0.17 rad the paper maneuvers fly the same spread as at once (largest
    /// roll over the 40 runs 2.5° against 2.6°, none departs). (Designing
    /// for where the trim was predicted to be when ready, extrapolated over
    /// the job's ticks, made 7 of the 20 depart: at the trim-space edge the
    /// extrapolated trim is past the clamp, next to the fold.)
    pub spread: bool,
    /// With `spread`, a redesign is computed at once instead when the gains
    /// in use were designed further than this from the commanded trim (in
    /// the measure of `regain_step`): the trim moves faster than a spread
    /// design can follow (a step's slew at `max_rate`, a rapid scroll).
    /// Default 0.04 rad (twice `regain_step`). Measured: at 0.03 more than
    /// 1 % of the ticks along the multiaxis scroll carry a whole design
    /// again (p99 0.72 ms); without it (∞) the 25 m/s sweep holding map
    /// holds 110 of 122 interior points with 9 departures, against 114
    /// with 4 at 0.04 and 116 with 4 designed at once.
    pub urgent_step: f64,
    /// Largest share of the integrators per input (within `authority`).
    /// Default unbounded. (Bounded tightly it stops the loop short of
    /// targets it otherwise holds; unbounded, a fast large target change
    /// can settle on another trim branch with the same target: every
    /// output exact, but e.g. 24 N of thrust for 11.)
    pub integral_authority: [f64; N_INPUTS],
    /// Stall protection, rad: the feedback does not push a wing's station
    /// angle of attack past this (its incidence and morph shares on that
    /// wing are scaled back; where the trim's own wing inputs are past it
    /// at the flown state, an angle-of-attack limiter lowers that wing's
    /// incidence below the trim's, `protect_wings`). The station
    /// angles are those of the flow the wing meets: relative to all of the
    /// air, gusts and turbulence included ([`Feedback::update_in_air`]).
    /// Default [`DEFAULT_STALL_PROTECT`], ∞ = off. 0.17 rad (9.7°) is just
    /// below the NACA 0012 section's lift maximum at 10° (Sheldahl–Klimas
    /// Re 3.6e5), where the lift gain of those inputs turns over; measured
    /// with it in the module doc.
    pub stall_protect: f64,
    /// Gust feed-forward from air data: the inputs shift by
    /// [`gust_feedforward`]'s `F` times the gust the aircraft meets (its body-axis
    /// velocity relative to the mean air, and the air's rotation), so that
    /// the loop regulates about the equilibrium in the gust rather than
    /// waiting for the aircraft to respond to it. It assumes the gust is
    /// measured (air data against inertial data, here perfect). In still
    /// air there is nothing to shift: the flight is bit for bit the one
    /// without. Default true.
    pub gust_feedforward: bool,
    /// How fast the stall protection may move the morph command beyond
    /// the loop's own motion, rad/s: each tick the protected command moves
    /// from the last tick's at most by the larger of `protect_rate·dt` and
    /// what the unprotected command would have moved (the trim's own motion
    /// is not counted: the command is measured from the trim). The loop's
    /// own commands are not limited. Default [`DEFAULT_PROTECT_RATE`], ∞ =
    /// unlimited. Without it the protection can take a wing's whole morph
    /// share off in one tick (0.4 rad of dihedral in 20 ms in the
    /// moderate-turbulence hold, seed 2): the morph's inertial reaction
    /// rolls the fuselage by 0.16 rad within the tick, the actuator-rate
    /// state the design sees jumps to 20 rad/s, and the loop answers at the
    /// guidance's Nyquist rate (the share alternates tick to tick) until it
    /// departs. (Limiting the loop's own morph share as well held the
    /// turbulence rolls lower, but slowed the transient after a stuck wing's
    /// reconfiguration, where the other wing must morph at up to 3 rad/s:
    /// two edge points of the 50 m/s Γ 0 outboard stuck map departed.)
    pub protect_rate: f64,
}

/// The default rate of the stall protection's morph cut, rad/s
/// ([`FeedbackSettings::protect_rate`]); measured in the README ("The
/// protection's rate limit"): the moderate-turbulence hold flies all of
/// seeds 1–10 without departing at 0.5 to 4 rad/s (two depart without the
/// limit), with or without the gust feed-forward at 2; the paper
/// maneuvers fly as without it; below 2 rad/s the protection's cut is too
/// slow for the sweep DOF (at 0.5 five points of the 25 m/s Γ 0.3 inboard
/// sweep holding map depart, at 1.25 three of four of them).
pub const DEFAULT_PROTECT_RATE: f64 = 2.0;

/// Check a protection rate: positive (∞ = unlimited), not NaN.
pub fn check_protect_rate(r: f64) -> Result<(), String> {
    if r > 0.0 {
        Ok(())
    } else {
        Err(format!("{r} must be a rate > 0 per s (inf: unlimited)"))
    }
}

impl Default for FeedbackSettings {
    fn default() -> Self {
        Self {
            weights: FeedbackWeights::default(),
            regain_step: 0.02,
            integral_limit: 0.3,
            attitude_clip: 0.4,
            velocity_clip: 6.0,
            rate_clip: 2.0,
            authority: [f64::INFINITY, f64::INFINITY, f64::INFINITY, 0.2, 0.25, 0.5],
            integral_authority: [f64::INFINITY; N_INPUTS],
            spread: true,
            urgent_step: 0.04,
            stall_protect: DEFAULT_STALL_PROTECT,
            gust_feedforward: true,
            protect_rate: DEFAULT_PROTECT_RATE,
        }
    }
}

/// (α, β, roll, airspeed) of a state (the flown response the missions
/// judge; the integrators use α, β and airspeed).
fn measured(x: &StateVec) -> [f64; 4] {
    let s = FlightSnapshot::of(x);
    [s.alpha, s.beta, s.euler.0, s.airspeed]
}

/// Counters of the feedback loop (in `--stats-json` and report.json).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct FeedbackCounters {
    /// Gain designs computed.
    pub designs: u64,
    /// Of these, designs computed within one tick (the first, after an
    /// active-wing switch, without [`FeedbackSettings::spread`], and when
    /// the trim outran a spread one: [`FeedbackSettings::urgent_step`]).
    pub immediate_designs: u64,
    /// Designs that failed (the tick fell back to the open loop).
    pub design_failures: u64,
    /// Ticks flown open loop because no gains were available.
    pub open_loop_ticks: u64,
    /// Ticks with at least one channel at its limit.
    pub saturated_ticks: u64,
    /// Ticks with an integrated error at its bound.
    pub integrator_limited_ticks: u64,
    /// Ticks whose wing shares the stall protection cut
    /// ([`FeedbackSettings::stall_protect`]).
    pub stall_protected_ticks: u64,
    /// Ticks whose morph command the protection's rate limit held
    /// ([`FeedbackSettings::protect_rate`]).
    pub protect_rate_limited_ticks: u64,
}

/// The feedback's output of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackOutput {
    /// The closed-loop controls (clamped to the limits).
    pub controls: Controls,
    /// Feedback share per input (closed-loop − trim), after clamping.
    pub delta: [f64; N_INPUTS],
    /// A channel is at its limit.
    pub saturated: bool,
    /// Gains were available (false = open loop this tick).
    pub active: bool,
    /// The design failed this tick (reason in [`Feedback::last_error`]).
    pub design_failed: bool,
}

/// How far the commanded trim moved from `from` to `to`: the sum of the
/// angle changes, rad, and the airspeed change per 25 m/s.
fn moved(from: &TrimTarget, to: &TrimTarget) -> f64 {
    (from.alpha - to.alpha).abs()
        + (from.beta - to.beta).abs()
        + (from.roll - to.roll).abs()
        + (from.speed - to.speed).abs() / 25.0
}

/// The gain-scheduled LQR with integral action.
#[derive(Debug, Clone)]
pub struct Feedback {
    settings: FeedbackSettings,
    design: Option<(Design, TrimTarget, crate::dynamics::Side)>,
    /// A redesign in progress (with [`FeedbackSettings::spread`]).
    job: Option<DesignJob>,
    z: [f64; N_INT],
    /// The previous tick's command deviation from its trim (the segment's
    /// start) and its rate.
    u_prev: Option<([f64; N_INPUTS], [f64; N_INPUTS])>,
    counters: FeedbackCounters,
    last_error: Option<DesignError>,
    /// The wing whose morph DOF the feedback moves: the trim's active wing,
    /// kept through an inboard/outboard switch while the feedback still
    /// holds it off its trim (see [`Feedback::feedback_point`]).
    wing: Option<crate::dynamics::Side>,
    /// The gust feed-forward of the gains in use ([`gust_feedforward`]),
    /// computed on the first tick in moving air after each design; `None`
    /// inside when it could not be computed (the gust is then left to the
    /// feedback).
    gust_ff: Option<Option<DMatrix<f64>>>,
    /// The actuator channels frozen where they failed (off, stuck; the
    /// flight loop sets them): the gains are designed without the inputs
    /// they carry ([`Reduction`]).
    failed: [bool; crate::guidance::actuator::CHANNELS],
}

/// The feedback keeps its morph input on the wing it was moving, after the
/// trim's inboard/outboard switch, while its share there exceeds this
/// (rad); below it the input moves to the trim's active wing, a step of at
/// most this.
pub const HANDOVER_SHARE: f64 = 0.02;

/// Control limits in the feedback's input space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputLimits {
    /// Thrust [lo, hi], N.
    pub thrust: [f64; 2],
    /// |elevator| ≤, rad.
    pub elevator: f64,
    /// |rudder| ≤, rad.
    pub rudder: f64,
    /// Per-wing incidence [lo, hi], rad.
    pub incidence: [f64; 2],
    /// Active morph [lo, hi], rad.
    pub morph: [f64; 2],
}

impl Feedback {
    /// A loop with no gains yet and a zero integrator.
    pub fn new(settings: FeedbackSettings) -> Self {
        Self {
            settings,
            design: None,
            job: None,
            z: [0.0; N_INT],
            u_prev: None,
            counters: FeedbackCounters::default(),
            last_error: None,
            wing: None,
            gust_ff: None,
            failed: [false; crate::guidance::actuator::CHANNELS],
        }
    }

    /// Tell the loop which actuator channels are frozen
    /// ([`crate::guidance::actuator::CHANNEL_NAMES`] order): from the next
    /// tick the gains are designed without the inputs those channels carry
    /// and with the integrators that leaves unheld dropped ([`Reduction`]);
    /// clearing a failure brings the full design back.
    pub fn set_failed_channels(&mut self, failed: [bool; crate::guidance::actuator::CHANNELS]) {
        self.failed = failed;
    }

    /// The wing whose morph DOF the feedback moves.
    pub fn wing(&self) -> Option<crate::dynamics::Side> {
        self.wing
    }

    /// The trim point as the feedback designs for and commands from: the
    /// commanded trim itself, except across the paper's inboard/outboard
    /// switch (β through zero, dihedral DOF). There the trim's morph moves
    /// to the other wing in one tick; the feedback's share on the old wing
    /// (up to 0.5 rad, seen at 0.36 rad in the rapid scrolls) would drop to
    /// zero in that tick, and with it whatever it was holding: with
    /// perfect actuators the wing jumped in one tick and the aircraft
    /// departed at 12–19 rad/s (6 of the 7 paper maneuvers that departed,
    /// each within 0.1 s of a β sign change). Instead the point is
    /// relabelled with the old wing as the morph input (at its trim angle,
    /// Γ, the constrained value) and the new active wing at its trim angle
    /// as the fixed one: the same wing angles, the same trim, and the
    /// feedback's deviations carry over unchanged. The input moves to the
    /// trim's active wing once its share there is below
    /// [`HANDOVER_SHARE`]. Only for the inboard/outboard constraints with
    /// the dihedral DOF (a fixed-side constraint never switches; a sweep
    /// trim has no value for the fixed wing's sweep).
    fn feedback_point(&mut self, point: &TrimPoint) -> TrimPoint {
        let c = &point.controls;
        let switching = matches!(
            c.config.side,
            ConstraintSide::Inboard | ConstraintSide::Outboard
        ) && c.config.dof == MorphDof::Dihedral;
        let share = self.u_prev.map_or(0.0, |(d, _)| d[5]);
        match self.wing {
            Some(w) if switching && w != c.active && share.abs() > HANDOVER_SHARE => {
                let (l, r) = c.wing_angles();
                let (own, other) = match w {
                    crate::dynamics::Side::Left => (l, r),
                    crate::dynamics::Side::Right => (r, l),
                };
                let mut q = *point;
                q.controls.active = w;
                q.controls.morph = own[DIHEDRAL];
                q.controls.config.gamma = other[DIHEDRAL];
                q
            }
            _ => {
                self.wing = Some(c.active);
                *point
            }
        }
    }

    /// Settings.
    pub fn settings(&self) -> &FeedbackSettings {
        &self.settings
    }

    /// Counters so far.
    pub fn counters(&self) -> &FeedbackCounters {
        &self.counters
    }

    /// The integrated errors ([`integrated`] order: airspeed, α, β, δθx,
    /// δθy, δθz without a height reference).
    pub fn integrator(&self) -> [f64; N_INT] {
        self.z
    }

    /// The current design, if any.
    pub fn design(&self) -> Option<&Design> {
        self.design.as_ref().map(|d| &d.0)
    }

    /// Why the last design failed, if it did.
    pub fn last_error(&self) -> Option<&DesignError> {
        self.last_error.as_ref()
    }

    /// Forget the integrator and gains (after a reset or a mode change).
    pub fn reset(&mut self) {
        self.z = [0.0; N_INT];
        self.design = None;
        self.job = None;
        self.u_prev = None;
        self.wing = None;
    }

    /// Carry counters over from an earlier loop (a restart).
    pub fn restore_counters(&mut self, c: FeedbackCounters) {
        self.counters = c;
    }

    /// Zero the integrator only.
    pub fn reset_integrator(&mut self) {
        self.z = [0.0; N_INT];
    }

    fn needs_design(&self, point: &TrimPoint, dt: f64) -> bool {
        match &self.design {
            None => true,
            Some((d, t, side)) => {
                *side != point.controls.active
                    || (d.dt - dt).abs() > 1e-12
                    || moved(t, &point.target) > self.settings.regain_step
            }
        }
    }

    /// The gains in use were designed further from `point` than
    /// [`FeedbackSettings::urgent_step`]: the commanded trim outruns a
    /// spread redesign.
    fn stale(&self, point: &TrimPoint) -> bool {
        self.design
            .as_ref()
            .is_some_and(|(_, t, _)| moved(t, &point.target) > self.settings.urgent_step)
    }

    /// A tick flown open loop (the trim's controls), counted.
    fn open_loop(&mut self, trim: Controls, design_failed: bool) -> FeedbackOutput {
        self.counters.open_loop_ticks += 1;
        self.u_prev = None;
        FeedbackOutput {
            controls: trim,
            delta: [0.0; N_INPUTS],
            saturated: false,
            active: false,
            design_failed,
        }
    }

    /// Turn the gust feed-forward on or off
    /// ([`FeedbackSettings::gust_feedforward`]); gains, integrators and
    /// counters are kept.
    pub fn set_gust_feedforward(&mut self, on: bool) {
        self.settings.gust_feedforward = on;
    }

    /// Set the rate of the stall protection's morph cut
    /// ([`FeedbackSettings::protect_rate`]); gains, integrators and
    /// counters are kept.
    pub fn set_protect_rate(&mut self, rate: f64) {
        self.settings.protect_rate = rate;
    }

    /// One tick: the closed-loop controls for the flown state `x_path`
    /// (expressed in the path frame of the commanded trim `point`).
    pub fn update(
        &mut self,
        model: &Model,
        point: &TrimPoint,
        x_path: &StateVec,
        limits: &InputLimits,
        dt: f64,
    ) -> FeedbackOutput {
        self.update_in_air(model, point, x_path, x_path, limits, dt)
    }

    /// [`Feedback::update`] where the wings' station flow differs from the
    /// one of `x_path` (gusts, turbulence): `x_stall`'s body velocity and
    /// rates are the ones relative to all of the air at the tick's start,
    /// the flow the stall protection checks; `x_path` stays the
    /// guidance's air data (relative to the steady wind), as in `update`.
    /// Their difference is the gust the feed-forward cancels
    /// ([`FeedbackSettings::gust_feedforward`]).
    pub fn update_in_air(
        &mut self,
        model: &Model,
        point: &TrimPoint,
        x_path: &StateVec,
        x_stall: &StateVec,
        limits: &InputLimits,
        dt: f64,
    ) -> FeedbackOutput {
        let relabelled = self.feedback_point(point);
        let point = &relabelled;
        let reduction = Reduction::for_failures(&point.controls, &self.failed);
        let mut design_failed = false;
        // Gains that cannot serve this point at all (none yet, the other
        // wing active, another tick length) are designed at once; a point
        // that only moved starts a spread redesign while the last gains fly.
        let usable = self.design.as_ref().is_some_and(|(d, _, side)| {
            *side == point.controls.active && (d.dt - dt).abs() <= 1e-12 && d.reduction == reduction
        });
        let outcome = if !usable
            || ((!self.settings.spread || self.stale(point)) && self.needs_design(point, dt))
        {
            self.job = None;
            self.counters.designs += 1;
            self.counters.immediate_designs += 1;
            Some((
                Design::reduced(model, point, &self.settings.weights, dt, &reduction),
                point.target,
                point.controls.active,
            ))
        } else {
            if self.job.is_none() && self.needs_design(point, dt) {
                self.counters.designs += 1;
                self.job = Some(DesignJob::reduced(
                    point,
                    &self.settings.weights,
                    dt,
                    &reduction,
                ));
            }
            match self.job.as_mut().map(|j| (j.advance(model), *j.point())) {
                Some((Some(r), p)) => {
                    self.job = None;
                    Some((r, p.target, p.controls.active))
                }
                _ => None,
            }
        };
        if let Some((r, target, side)) = outcome {
            match r {
                Ok(d) => {
                    self.design = Some((d, target, side));
                    self.gust_ff = None;
                    self.last_error = None;
                }
                Err(e) => {
                    self.counters.design_failures += 1;
                    self.last_error = Some(e);
                    self.design = None;
                    design_failed = true;
                }
            }
        }
        let trim = point.controls;
        let u0 = trim.values();
        let Some((d, _, _)) = &self.design else {
            return self.open_loop(trim, design_failed);
        };
        let s = &self.settings;
        let x_tr = point.state(model);
        let dx = local(&x_tr, x_path);
        let (n_x, n_int) = (N_CORE, N_INT);
        let mut e = DVector::zeros(n_x + n_int + 2 * N_INPUTS);
        for i in 0..N_CORE {
            let clip = match i / 3 {
                0 => s.velocity_clip,
                1 => s.rate_clip,
                _ => s.attitude_clip,
            };
            e[i] = dx[i].clamp(-clip, clip);
        }
        let y = measured(x_path);
        // The trim's own aerodynamic angles: the target's α, β are Euler
        // angles to the path, equal to them only wings level.
        let y_tr = measured(&x_tr);
        let err: [f64; N_INT] = std::array::from_fn(|i| {
            let (v, clip) = match INTEGRATED[i] {
                Integrated::Alpha => (y[0] - y_tr[0], s.attitude_clip),
                Integrated::Beta => (y[1] - y_tr[1], s.attitude_clip),
                Integrated::Attitude(k) => (dx[E_ATT + k], s.attitude_clip),
                Integrated::Airspeed => (y[3] - y_tr[3], s.velocity_clip),
            };
            if v.is_finite() && !d.reduction.dropped[i] {
                v.clamp(-clip, clip)
            } else {
                0.0
            }
        });
        for i in 0..n_int {
            if d.reduction.dropped[i] {
                self.z[i] = 0.0;
            }
            e[n_x + i] = self.z[i];
        }
        let (prev, prev_rate) = self.u_prev.unwrap_or(([0.0; N_INPUTS], [0.0; N_INPUTS]));
        // The gust's equilibrium shift: the loop regulates about it (the
        // actuator states measured from it too, so the gain does not undo
        // it).
        // The gust in body axes: the air's velocity relative to the mean
        // air, and its rotation (body axes are the same in the path frame).
        let gust: [f64; N_GUST] = std::array::from_fn(|k| {
            let i = if k < 3 { VEL + k } else { OMEGA + k - 3 };
            x_path[i] - x_stall[i]
        });
        let moving = gust.iter().any(|g| *g != 0.0) && gust.iter().all(|g| g.is_finite());
        let ff = if s.gust_feedforward && moving {
            self.gust_ff
                .get_or_insert_with(|| gust_feedforward(d, &gust_model(model, point)))
                .as_ref()
        } else {
            None
        };
        let shift: [f64; N_INPUTS] = match ff {
            Some(f) => std::array::from_fn(|j| {
                let v: f64 = (0..N_GUST).map(|k| f[(j, k)] * gust[k]).sum();
                v.clamp(-s.authority[j], s.authority[j])
            }),
            None => [0.0; N_INPUTS],
        };
        for i in 0..N_INPUTS {
            e[n_x + n_int + i] = prev[i] - shift[i];
            e[n_x + n_int + N_INPUTS + i] = prev_rate[i];
        }
        if !e.iter().all(|v| v.is_finite()) {
            return self.open_loop(trim, design_failed);
        }
        // The integrators' share, bounded on its own: it corrects model
        // error near the trim. Unbounded it can carry the loop onto another
        // trim branch with the same target (seen after a fast 12° return:
        // every output exact, thrust 24 N for 11, a wing at −0.29 rad).
        let mut e_int = DVector::zeros(e.len());
        for i in 0..n_int {
            e_int[n_x + i] = e[n_x + i];
        }
        let du_int = -(&d.k * &e_int);
        let du_rest = -(&d.k * &e) - &du_int;
        let int_held: [f64; N_INPUTS] = std::array::from_fn(|j| {
            let a = s.integral_authority[j];
            if du_int[j] > a {
                1.0
            } else if du_int[j] < -a {
                -1.0
            } else {
                0.0
            }
        });
        let du: [f64; N_INPUTS] = std::array::from_fn(|j| {
            shift[j]
                + du_rest[j]
                + du_int[j].clamp(-s.integral_authority[j], s.integral_authority[j])
        });
        let mut u: [f64; N_INPUTS] =
            std::array::from_fn(|i| u0[i] + du[i].clamp(-s.authority[i], s.authority[i]));
        let raw: [f64; N_INPUTS] = std::array::from_fn(|i| u0[i] + du[i]);
        // A held control's slot carries a flight-state freedom of the trim
        // (`trim::HeldSurfaces`), not an input: it stays the trim's.
        let held = trim.config.held;
        for (j, c) in [Control::Thrust, Control::Elevator, Control::Rudder]
            .into_iter()
            .enumerate()
        {
            if held.get(c).is_some() {
                u[j] = u0[j];
            }
        }
        if held.thrust.is_none() {
            u[0] = u[0].clamp(limits.thrust[0], limits.thrust[1]);
        }
        if held.elevator.is_none() {
            u[1] = u[1].clamp(-limits.elevator, limits.elevator);
        }
        if held.rudder.is_none() {
            u[2] = u[2].clamp(-limits.rudder, limits.rudder);
        }
        u[5] = u[5].clamp(limits.morph[0], limits.morph[1]);
        // Incidence: each wing (sym ± asym) within its limits, the
        // asymmetric part giving way first (roll authority is the smaller
        // need when a wing is at its stop).
        let [ilo, ihi] = limits.incidence;
        let within_stops = |u: &mut [f64; N_INPUTS]| {
            u[3] = u[3].clamp(ilo, ihi);
            let room = (ihi - u[3]).min(u[3] - ilo).max(0.0);
            u[4] = u[4].clamp(-room, room);
        };
        within_stops(&mut u);
        let unprotected = u;
        if s.stall_protect.is_finite()
            && protect_wings(s.stall_protect, model, x_stall, &trim, &u0, &mut u)
        {
            self.counters.stall_protected_ticks += 1;
            // The limiter may take a wing's incidence off the trim's:
            // each wing within its stops again.
            within_stops(&mut u);
        }
        // The protection's rate limit on the morph command, from the last
        // tick's (measured from the trim); the limits win over it.
        let last = u0[5] + prev[5];
        let m = (s.protect_rate * dt).max((unprotected[5] - last).abs());
        if m.is_finite() && (u[5] - last).abs() > m {
            self.counters.protect_rate_limited_ticks += 1;
            u[5] = u[5]
                .clamp(last - m, last + m)
                .clamp(limits.morph[0], limits.morph[1]);
        }
        // Which way each channel is held at a limit (+1 above, −1 below).
        let held: [f64; N_INPUTS] = std::array::from_fn(|j| {
            let d = raw[j] - u[j];
            if d.abs() > 1e-12 {
                d.signum()
            } else {
                int_held[j]
            }
        });
        let saturated = held.iter().any(|h| *h != 0.0);
        if saturated {
            self.counters.saturated_ticks += 1;
        }
        // Conditional integration (anti-windup): an integrator holds while
        // its growth would push a channel further into its limit, and runs
        // otherwise (freezing every integrator at any saturation leaves a
        // loop whose channel stays at a limit with a frozen offset).
        let mut limited = false;
        for (i, kind) in INTEGRATED.iter().enumerate() {
            let step = dt * err[i];
            let winds = (0..N_INPUTS).any(|j| held[j] * (-d.k[(j, n_x + i)] * step) > 0.0);
            if winds {
                continue;
            }
            let lim = s.integral_limit * integral_scale(&s.weights, *kind) / s.weights.integral;
            let z = self.z[i] + step;
            let zl = z.clamp(-lim, lim);
            limited |= zl != z;
            self.z[i] = zl;
        }
        if limited {
            self.counters.integrator_limited_ticks += 1;
        }
        let delta: [f64; N_INPUTS] = std::array::from_fn(|i| u[i] - u0[i]);
        let rate = std::array::from_fn(|i| (delta[i] - prev[i]) / dt);
        self.u_prev = Some((delta, rate));
        FeedbackOutput {
            controls: trim.with_values(&u),
            delta,
            saturated,
            active: true,
            design_failed,
        }
    }
}

mod design;
mod frames;
mod model;
mod protect;
mod reduce;
mod riccati;

pub use design::*;
pub use frames::*;
pub use model::*;
use protect::protect_wings;
pub use reduce::*;
pub use riccati::*;

#[cfg(test)]
mod tests;
