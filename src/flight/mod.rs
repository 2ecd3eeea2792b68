//! One flight loop: guidance → feedback → actuators → integrator →
//! departure rule, stepped one guidance tick at a time.
//!
//! The headless mission runner, the SITL vehicle and the runner over MAVLink
//! all fly through [`Flight::tick`], so a lockstep flight over the wire is
//! the headless one.
//!
//! - The command of a tick is either a target for the onboard guidance
//!   ([`Command::Track`], one trim solve per tick) or a trim command
//!   computed before the flight ([`Command::Feedforward`], the paper's
//!   §6.1 precomputed path).
//! - With feedback on ([`FlightConfig::feedback`]) the gain-scheduled LQR of
//!   [`crate::guidance::feedback`] corrects around the trim; the flown state
//!   is expressed in the path frame ([`Frame`]) the target is relative to.
//! - The actuators ([`ActuatorBank`]) turn the tick's command into C¹
//!   segments; Dormand–Prince integrates the full model over the tick, with
//!   dense-output samples at the times the caller asks for.
//! - A target with roll is a coordinated turn ([`crate::trim`]): the path
//!   frame the feedback measures in turns with the commanded trim's turn
//!   rate, about the local vertical, from the caller's frame
//!   ([`Flight::turn_heading`], reset by [`Flight::reset_turn`]).
//! - The air ([`Flight::set_wind`], [`crate::atmosphere`]): steady wind,
//!   gust and turbulence act on the aerodynamics through
//!   [`Model::rhs_air`]. The guidance's air data (the feedback's velocity
//!   error, the departure rule, [`Flight::air_state`]) is relative to the
//!   steady wind, as an autopilot's wind estimate gives it: gusts and
//!   turbulence are disturbances the loop rejects, not measurements.
//! - A departure from controlled flight (|α| > 70°, |ω| > 10 rad/s, airspeed
//!   below 30 % of the guidance airspeed, a non-finite state, a failed
//!   integration) is reported as a typed [`Departure`].

use nalgebra::{Matrix3, Vector3};

use crate::aircraft::{Aircraft, ControlRole};
use crate::atmosphere::{Atmosphere, WindSettings};
use crate::dynamics::{
    normalize_quat, AirMotion, FlightSnapshot, Inputs, Model, ModelRef, StateVec, OMEGA,
};
use crate::guidance::feedback::{
    to_path_frame, Feedback, FeedbackOutput, FeedbackSettings, InputLimits,
};
use crate::guidance::{
    actuator::{nominal_rate, to_channels, ChannelFault, FailureKind, CHANNELS, CHANNEL_NAMES},
    ActuatorBank, ActuatorModel, Guidance, GuidanceCommand, GuidanceError,
};
use crate::integrate::{Dopri5, DopriSettings, IntegrateError};
use crate::trim::{Control, MorphDof, TrimTarget};

/// |α| beyond which a flight counts as departed (70°).
pub const DEPARTURE_ALPHA: f64 = 70.0 * std::f64::consts::PI / 180.0;
/// Body rate beyond which a flight counts as departed, rad/s.
pub const DEPARTURE_RATE: f64 = 10.0;
/// Airspeed below which a flight counts as departed, as a fraction of the
/// guidance airspeed.
pub const DEPARTURE_SPEED_FRACTION: f64 = 0.3;

/// Why a flight left controlled flight.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Departure {
    /// The state is not finite.
    #[error("non-finite state")]
    NonFinite,
    /// Airspeed below [`DEPARTURE_SPEED_FRACTION`] of the guidance airspeed.
    #[error("airspeed {0:.1} m/s")]
    Airspeed(f64),
    /// |α| beyond [`DEPARTURE_ALPHA`] (value in rad).
    #[error("angle of attack {:.0}°", .0.to_degrees())]
    AngleOfAttack(f64),
    /// |ω| beyond [`DEPARTURE_RATE`], rad/s.
    #[error("body rate {0:.1} rad/s")]
    BodyRate(f64),
    /// The integrator failed.
    #[error("integration failed ({0})")]
    Integration(IntegrateError),
}

/// Why the flown state `x` counts as departed at guidance airspeed
/// `speed`, if it does: the one rule every runner shares.
pub fn departure(x: &StateVec, speed: f64) -> Option<Departure> {
    if !x.iter().all(|v| v.is_finite()) {
        return Some(Departure::NonFinite);
    }
    let s = FlightSnapshot::of(x);
    let w = x.fixed_rows::<3>(OMEGA).norm();
    if s.airspeed < DEPARTURE_SPEED_FRACTION * speed {
        Some(Departure::Airspeed(s.airspeed))
    } else if s.alpha.abs() > DEPARTURE_ALPHA {
        Some(Departure::AngleOfAttack(s.alpha))
    } else if w > DEPARTURE_RATE {
        Some(Departure::BodyRate(w))
    } else {
        None
    }
}

/// Per-channel position limits of the actuators, in the order of
/// [`crate::guidance::actuator::CHANNELS`]: thrust, elevator, rudder, left
/// sweep/dihedral/incidence, right sweep/dihedral/incidence.
pub fn channel_limits(ac: &Aircraft) -> ([f64; CHANNELS], [f64; CHANNELS]) {
    let (el, ru) = (
        ac.surface_limit(ControlRole::Elevator),
        ac.surface_limit(ControlRole::Rudder),
    );
    let l = &ac.wing.limits;
    let lo = [
        ac.thrust.limits[0],
        -el,
        -ru,
        l.sweep[0],
        l.dihedral[0],
        l.incidence[0],
        l.sweep[0],
        l.dihedral[0],
        l.incidence[0],
    ];
    let hi = [
        ac.thrust.limits[1],
        el,
        ru,
        l.sweep[1],
        l.dihedral[1],
        l.incidence[1],
        l.sweep[1],
        l.dihedral[1],
        l.incidence[1],
    ];
    (lo, hi)
}

/// The feedback's input limits for a morph DOF.
pub fn input_limits(ac: &Aircraft, dof: MorphDof) -> InputLimits {
    let l = &ac.wing.limits;
    InputLimits {
        thrust: ac.thrust.limits,
        elevator: ac.surface_limit(ControlRole::Elevator),
        rudder: ac.surface_limit(ControlRole::Rudder),
        incidence: l.incidence,
        morph: match dof {
            MorphDof::Dihedral => l.dihedral,
            MorphDof::Sweep => l.sweep,
        },
    }
}

/// The path frame a target is relative to: `c_np` rotates path axes to
/// NED, `origin` is its origin in NED (only the height matters, for HOLD).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Path → NED rotation.
    pub c_np: Matrix3<f64>,
    /// Origin, NED, m.
    pub origin: Vector3<f64>,
}

impl Default for Frame {
    fn default() -> Self {
        Self {
            c_np: Matrix3::identity(),
            origin: Vector3::zeros(),
        }
    }
}

impl Frame {
    /// The frame of a flight path of unit direction `path_n` (NED): yaw χ,
    /// then climb γ.
    pub fn of_path(path_n: &Vector3<f64>, origin: Vector3<f64>) -> Self {
        let chi = path_n.y.atan2(path_n.x);
        let gam = (-path_n.z).clamp(-1.0, 1.0).asin();
        Self {
            c_np: crate::dynamics::frames::rot_z(chi) * crate::dynamics::frames::rot_y(gam),
            origin,
        }
    }

    /// A level frame at heading `chi` (rad from north).
    pub fn level(chi: f64, origin: Vector3<f64>) -> Self {
        Self {
            c_np: crate::dynamics::frames::rot_z(chi),
            origin,
        }
    }
}

/// What the held trim wanted and had, and the target it was at
/// ([`Flight::follow_held`]).
type HeldFollow = ([Option<f64>; 3], [Option<f64>; 3], TrimTarget);

/// The loop's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightConfig {
    /// Guidance tick, s.
    pub dt: f64,
    /// Integrator settings (`h_max` is set to `dt`, `reach_end` to
    /// [`TICK_REACH_END`]).
    pub dopri: DopriSettings,
    /// Actuator model.
    pub actuator: ActuatorModel,
    /// Feedback, or `None` for the paper's open loop.
    pub feedback: Option<FeedbackSettings>,
}

/// What a tick flies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command<'a> {
    /// The onboard guidance solves the trim of this target in the loop.
    Track(&'a TrimTarget),
    /// A trim command computed before the flight.
    Feedforward(&'a GuidanceCommand),
}

/// What one tick did.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// The trim command in effect (the feed-forward).
    pub command: GuidanceCommand,
    /// The guidance refused the tick's target (the last command stays).
    pub rejected: Option<GuidanceError>,
    /// The feedback's output, when it ran.
    pub feedback: Option<FeedbackOutput>,
    /// The inputs commanded to the actuators.
    pub inputs: Inputs,
    /// The flight departed in this tick.
    pub departure: Option<Departure>,
    /// The guidance was reconfigured at this tick's start (a frozen sweep's
    /// wing became the active one, see [`Flight::fail`]): what it did, for
    /// the operator.
    pub reconfigured: Option<String>,
}

/// The fraction of a channel's nominal rate ([`FAULT_RATES`]) the held
/// trim may move it by in a tick while it follows a failed channel
/// ([`Flight::follow_held`]).
pub const HELD_FOLLOW_RATE: f64 = 0.5;

/// What the trim does about the held controls, for the operator.
fn held_description(h: &crate::trim::HeldSurfaces) -> String {
    let mut parts = Vec::new();
    if let Some(v) = h.thrust {
        parts.push(format!(
            "thrust held at {v:.1} N, the trim climbs or descends on it"
        ));
    }
    if let Some(v) = h.elevator {
        parts.push(format!(
            "elevator held at {v:.3} rad, the trim flies alpha by the airspeed"
        ));
    }
    if let Some(v) = h.rudder {
        parts.push(format!(
            "rudder held at {v:.3} rad, the trim flies beta in a skidding turn"
        ));
    }
    parts.join("; ")
}

/// Set channel `ch` ([`CHANNEL_NAMES`] order) of `u` to `v`.
fn set_channel(u: &mut Inputs, ch: usize, v: f64) {
    match ch {
        0 => u.thrust = v,
        1 => u.elevator = v,
        2 => u.rudder = v,
        3..=5 => u.left.angles[ch - 3] = v,
        6..=8 => u.right.angles[ch - 6] = v,
        _ => {}
    }
}

/// The share of the rest of a tick that a step proposal must cover to be
/// stretched to the tick's end ([`DopriSettings::reach_end`]). Measured on
/// the 60 s closed-loop hold in moderate turbulence (README, "What it
/// costs"): 1.30 steps (9.0 rhs) per tick without, 1.10 (7.9) at 0.7.
pub const TICK_REACH_END: f64 = 0.7;

/// The integrator settings of a tick of length `dt`: steps no longer than
/// the tick, and a proposal that covers most of what is left of the tick
/// finishes it.
fn tick_dopri(dopri: &DopriSettings, dt: f64) -> DopriSettings {
    DopriSettings {
        h_max: dt,
        reach_end: TICK_REACH_END,
        ..*dopri
    }
}

/// The flight loop of one vehicle.
#[derive(Debug, Clone)]
pub struct Flight<'m> {
    model: ModelRef<'m>,
    guidance: Guidance<'m>,
    feedback: Option<Feedback>,
    limits: InputLimits,
    lo: [f64; CHANNELS],
    hi: [f64; CHANNELS],
    cfg: FlightConfig,
    bank: ActuatorBank,
    dp: Dopri5<13>,
    x: StateVec,
    t: f64,
    /// The inputs commanded in the last tick (the trim's before the first).
    commanded: Inputs,
    /// The feedback's output in the last tick.
    last_feedback: Option<FeedbackOutput>,
    /// Heading the commanded turns have turned the path frame by since the
    /// last [`Flight::reset_turn`], rad.
    turn_heading: f64,
    /// Of that, what held rudders' skidding turns turned
    /// ([`Flight::commanded_turn_heading`]), rad.
    skid_heading: f64,
    /// Thrust, elevator, rudder failed hard-over towards a value the trim
    /// has no solution at ([`Flight::trims_held_at`]): not held.
    held_untrimmed: [bool; 3],
    /// Where the held trim stopped following its channels (no trim a step
    /// further), and where the channels were: not tried again until either
    /// moves ([`Flight::follow_held`]).
    held_follow_stopped: Option<HeldFollow>,
    /// The operator was told where the held trim stopped (once a failure).
    held_follow_said: bool,
    /// Wind, gust and turbulence; `None` in still air.
    atmosphere: Option<Atmosphere>,
    /// The morph configuration without failures, while a failure has
    /// reconfigured the guidance.
    healthy_morph: Option<crate::trim::MorphConfig>,
    /// The wing whose frozen sweep waits for the guidance to make it the
    /// active one ([`Flight::fail`]).
    sweep_wait: Option<crate::dynamics::Side>,
}

impl<'m> Flight<'m> {
    /// Start at the guidance's current trim at time `t0` (straight flight
    /// along north at the origin).
    pub fn new(
        model: impl Into<ModelRef<'m>>,
        guidance: Guidance<'m>,
        cfg: FlightConfig,
        t0: f64,
    ) -> Self {
        let model = model.into();
        let ac = model.aircraft();
        let (lo, hi) = channel_limits(ac);
        let limits = input_limits(ac, guidance.settings().morph.dof);
        let start = *guidance.command();
        let x = start.commanded.state(&model);
        let bank = ActuatorBank::new(cfg.actuator, &start.controls.inputs(), t0, lo, hi);
        let dp = Dopri5::new(tick_dopri(&cfg.dopri, cfg.dt));
        Self {
            model,
            guidance,
            feedback: cfg.feedback.map(Feedback::new),
            limits,
            lo,
            hi,
            cfg,
            bank,
            dp,
            x,
            t: t0,
            commanded: start.controls.inputs(),
            last_feedback: None,
            turn_heading: 0.0,
            skid_heading: 0.0,
            held_untrimmed: [false; 3],
            held_follow_stopped: None,
            held_follow_said: false,
            atmosphere: None,
            healthy_morph: None,
            sweep_wait: None,
        }
    }

    /// Fail actuator channel `ch` ([`CHANNEL_NAMES`]) as `kind` now. A
    /// frozen (off, stuck, hard-over) or slow dihedral of one wing with
    /// the dihedral DOF reconfigures the guidance: that wing becomes the
    /// constrained one at its frozen angle and the other wing morphs, the
    /// trim is re-solved and the feedback's gains redesigned on it. A
    /// frozen or slow sweep with the sweep DOF makes its wing the held one
    /// and the other wing morphs in dihedral, at once if the failed wing is
    /// the active one, else when the guidance would make it active (the
    /// tick reports it, [`Tick::reconfigured`]); see
    /// [`Self::reconfigure`]. Other failures are flown through by the
    /// feedback; while a channel is off or stuck its
    /// gains are designed without the feedback input that channel carries,
    /// and with one integrator fewer for it
    /// ([`crate::guidance::feedback::Reduction`]). Returns what happened,
    /// for the operator.
    pub fn fail(&mut self, ch: usize, kind: FailureKind) -> String {
        if ch >= CHANNELS {
            return format!("no actuator channel {}", ch + 1);
        }
        self.bank.fail(ch, kind, self.t);
        let value = self.bank.faults()[ch].as_ref().map(|f| f.value);
        if ch <= 2 {
            // A hard-over's stop without a trim is flown through (no steady
            // flight exists with the surface there). An off channel is
            // followed by the trim as far as trims go (`follow_held`), and
            // the feedback flies the rest: flown through instead, an
            // elevator off in level HOLD (0.124 → 0 rad) dived into the
            // ground in 12 s; followed to 0.048 rad, where the trims end,
            // it flies on.
            self.held_untrimmed[ch] =
                kind == FailureKind::HardOver && value.is_some_and(|v| !self.trims_held_at(ch, v));
            self.held_follow_stopped = None;
            self.held_follow_said = false;
        }
        let what = match (kind, value) {
            (FailureKind::Stuck | FailureKind::Off | FailureKind::HardOver, Some(v)) => {
                format!("{} {} at {v:.3}", CHANNEL_NAMES[ch], kind.name())
            }
            _ => format!("{} {}", CHANNEL_NAMES[ch], kind.name()),
        };
        format!("{what}; {}", self.reconfigure())
    }

    /// Clear the failure of channel `ch`; the guidance returns to its
    /// healthy configuration when no failure needs another.
    pub fn clear_fault(&mut self, ch: usize) -> String {
        if ch >= CHANNELS {
            return format!("no actuator channel {}", ch + 1);
        }
        self.bank.clear(ch);
        if ch <= 2 {
            self.held_untrimmed[ch] = false;
            self.held_follow_stopped = None;
            self.held_follow_said = false;
        }
        format!("{} recovered; {}", CHANNEL_NAMES[ch], self.reconfigure())
    }

    /// The failure of every channel.
    pub fn faults(&self) -> &[Option<ChannelFault>; CHANNELS] {
        self.bank.faults()
    }

    /// Where the trim holds channel `ch` (thrust, elevator, rudder) while it
    /// is frozen (off, stuck, hard-over): where it is now. An off or
    /// hard-over channel still on its way to where it stays is followed by
    /// the trim tick by tick ([`Self::follow_held`]), so that the held trim
    /// moves with it instead of jumping to the end of its travel (measured:
    /// a rudder off at 5 s at (0.1, 0.1), solved at once for 0, converged
    /// onto another branch with the active wing 1.08 rad away and departed
    /// in one tick).
    fn held_position(&self, ch: usize) -> Option<f64> {
        if ch > 2 || self.held_untrimmed[ch] {
            return None;
        }
        self.bank.faults()[ch]
            .as_ref()
            .filter(|f| f.kind.frozen())
            .map(|f| match f.kind {
                FailureKind::Stuck => f.value,
                _ => self.bank.position(ch, self.t),
            })
    }

    /// Whether the guidance's configuration with channel `ch` (thrust,
    /// elevator, rudder) held at `v` has a trim at the commanded target (warm
    /// from the commanded controls, or cold), or at the target's α without
    /// sideslip, or in level flight (probed when a
    /// hard-over channel fails, before it gets there): a surface run
    /// to its stop (0.87 rad) has none, and is flown through by the
    /// feedback as before rather than followed into it.
    fn trims_held_at(&self, ch: usize, v: f64) -> bool {
        let mut cfg = self.guidance.settings().morph;
        if let Some(slot) = cfg.held.get_mut(Control::ALL[ch]) {
            *slot = Some(v);
        }
        let t = self.guidance.command().commanded;
        let cold = crate::trim::ColdSettings::default();
        let model: &Model = &self.model;
        let guess = self.guidance.command().controls.carried_to(cfg, t.beta);
        if crate::trim::trim_two_angle(model, &t, &cfg, Some(&guess), &cold.newton).is_ok() {
            return true;
        }
        std::iter::once(t)
            .chain(crate::guidance::fallbacks_of(&t))
            .any(|at| crate::trim::solve_cold(model, &at, &cfg, &cold).is_ok())
    }

    /// The held controls' trim follows their channels while they move
    /// ([`Self::held_position`]), at a pace the other channels can follow:
    /// the guidance re-solves warm ([`Guidance::retrim_held`]) with the held
    /// values stepped towards the channels' positions by the largest of 1,
    /// ½, ¼, … ⅟₆₄ of the way whose trim moves no channel by more than
    /// [`HELD_FOLLOW_RATE`] of its nominal rate in a tick (a rudder that
    /// trails from −0.127 rad to 0 at 3 rad/s takes the held trim's wing
    /// dihedral from 0.39 to −0.67 rad, 8.4 rad per rad of rudder: followed
    /// at once, the wing was commanded 0.63 rad in one tick and the flight
    /// departed). Until the trim has caught up the feedback flies the
    /// difference.
    fn follow_held(&mut self) -> Option<String> {
        let now = self.guidance.settings().morph;
        if now.held.is_none() {
            return None;
        }
        // Channels 0–2 are the controls Control::ALL[0..3] (thrust,
        // elevator, rudder).
        let want = [0, 1, 2].map(|ch| self.held_position(ch));
        let have = [0, 1, 2].map(|ch| now.held.get(Control::ALL[ch]));
        let close = want.iter().zip(&have).all(|(w, h)| match (w, h) {
            (Some(w), Some(h)) => (w - h).abs() < 1e-9,
            _ => true,
        });
        let at = self.guidance.command().commanded;
        if close || self.held_follow_stopped == Some((want, have, at)) {
            return None;
        }
        let dt = self.cfg.dt;
        let accept = |a: &crate::trim::Controls, b: &crate::trim::Controls| {
            let (ua, ub) = (to_channels(&a.inputs()), to_channels(&b.inputs()));
            (0..CHANNELS).all(|ch| {
                (ua[ch] - ub[ch]).abs() <= HELD_FOLLOW_RATE * nominal_rate(ch) * dt + 1e-9
            })
        };
        for k in 0..=6 {
            let f = 0.5f64.powi(k);
            let step = |w: Option<f64>, h: Option<f64>| match (w, h) {
                (Some(w), Some(h)) => Some(h + f * (w - h)),
                _ => h,
            };
            let mut cfg = now;
            for ch in 0..3 {
                if let Some(slot) = cfg.held.get_mut(Control::ALL[ch]) {
                    *slot = step(want[ch], have[ch]);
                }
            }
            if self.guidance.retrim_held(cfg, &[0.99, 0.97, 0.9], accept) {
                return None;
            }
        }
        // No trim a step further: the trim stays where it is, the
        // feedback flies the rest; said once.
        self.held_follow_stopped = Some((want, have, at));
        if std::mem::replace(&mut self.held_follow_said, true) {
            return None;
        }
        let parts: Vec<String> = (0..3)
            .filter_map(|ch| match (want[ch], have[ch]) {
                (Some(w), Some(h)) if (w - h).abs() >= 1e-9 => Some(format!(
                    "{} held in the trim at {h:.3}, not its {w:.3}",
                    CHANNEL_NAMES[ch]
                )),
                _ => None,
            })
            .collect();
        Some(format!(
            "{}: no trim further on; the feedback flies the rest",
            parts.join(", ")
        ))
    }

    /// A frozen (or slow) sweep with the sweep DOF that waited on the
    /// constrained wing is on the wing the guidance now has active.
    fn sweep_reconfiguration_due(&self) -> bool {
        self.sweep_wait == Some(self.guidance.command().controls.active)
    }

    /// Fit the guidance to the failures: see [`Flight::fail`].
    fn reconfigure(&mut self) -> String {
        use crate::dynamics::Side;
        use crate::trim::{ConstraintSide, MorphDof};
        let healthy = self.healthy_morph.unwrap_or(self.guidance.settings().morph);
        // A slow channel becomes a constraint too, at its angle when it
        // failed (what it commands from then on, so it stays there): the
        // other wing morphs at the full rate instead of the trim waiting
        // on a tenth of it.
        let frozen = |ch: usize| {
            self.bank.faults()[ch]
                .as_ref()
                .filter(|f| f.kind.frozen() || f.kind == FailureKind::Slow)
                .map(|f| f.value)
        };
        // The morph DOF's channels: dihedral 4 and 7, sweep 3 and 6. A
        // frozen dihedral makes its wing the constrained one at that
        // dihedral (Γ) and the other wing morphs. A frozen sweep of the
        // active wing changes the DOF: that wing is held (at Γ, its sweep
        // where it froze, `MorphConfig::held_sweep`) and the other wing
        // morphs in dihedral, which its trim has at Γ (linear there). Kept
        // in the sweep DOF, the other wing would sweep from 0, where sweep
        // acts quadratically (no yaw derivative) and the reduced trim starts
        // on a fold (session 20: (−0.1, ±0.05) and (−0.125, 0.025) at 25 m/s
        // Γ 0.3 inboard departed within 15 s, the guidance switching the
        // new active wing's sweep between signs). A frozen sweep of the
        // constrained wing waits: that wing's sweep is where the constraint
        // has it, and reconfiguring now would take the active wing's sweep
        // to 0 in one tick (17–27 rad/s, 12° of β error, measured); the
        // flight reconfigures when the guidance makes that wing the active
        // one ([`Flight::tick`]), at β ≈ 0 where both sweeps are near 0.
        let (lch, rch) = match healthy.dof {
            MorphDof::Dihedral => (4, 7),
            MorphDof::Sweep => (3, 6),
        };
        let (left, right) = (frozen(lch), frozen(rch));
        let active = self.guidance.command().controls.active;
        let already = self.healthy_morph.is_some();
        self.sweep_wait = None;
        let waiting = healthy.dof == MorphDof::Sweep
            && self.healthy_morph.is_none()
            && match (left, right) {
                (Some(_), None) => active == Side::Right,
                (None, Some(_)) => active == Side::Left,
                _ => false,
            };
        if waiting {
            self.sweep_wait = Some(if left.is_some() {
                Side::Left
            } else {
                Side::Right
            });
        }
        let wanted = match (healthy.dof, left, right) {
            (MorphDof::Dihedral, Some(v), None) => Some((Side::Left, v)),
            (MorphDof::Dihedral, None, Some(v)) => Some((Side::Right, v)),
            // At once for the active wing; kept once reconfigured (the
            // other wing is active then).
            (MorphDof::Sweep, Some(v), None) if active == Side::Left || already => {
                Some((Side::Left, v))
            }
            (MorphDof::Sweep, None, Some(v)) if active == Side::Right || already => {
                Some((Side::Right, v))
            }
            _ => None,
        };
        // Thrust, elevator and rudder frozen (off, stuck, hard-over: where
        // each stays) are held in the trim, each slot carrying the flight
        // state freedom its job goes to (`trim::HeldSurfaces`).
        let positions: [Option<f64>; 3] = std::array::from_fn(|ch| self.held_position(ch));
        let stays = |ch: usize| positions.get(ch).copied().flatten();
        let held = crate::trim::HeldSurfaces {
            thrust: stays(0),
            elevator: stays(1),
            rudder: stays(2),
        };
        // Named where each held channel stays (an off or hard-over one is
        // followed there, `Flight::follow_held`).
        let end =
            |ch: usize, now: Option<f64>| now.and(self.bank.faults()[ch].as_ref().map(|f| f.value));
        let held_text = held_description(&crate::trim::HeldSurfaces {
            thrust: end(0, held.thrust),
            elevator: end(1, held.elevator),
            rudder: end(2, held.rudder),
        });
        let note_rest = || {
            // Failures the reconfiguration does not cover.
            let n = (0..CHANNELS)
                .filter(|&ch| self.bank.faults()[ch].is_some())
                .filter(|&ch| !((wanted.is_some() || waiting) && (ch == lch || ch == rch)))
                .filter(|&ch| ch > 2 || stays(ch).is_none())
                .count();
            if n == 0 {
                String::new()
            } else if left.is_some() && right.is_some() {
                format!(
                    "; both {}s failed: no morph control left, flown without reconfiguration",
                    healthy.dof.name()
                )
            } else {
                "; other failures are flown through by the feedback, its gains designed without the inputs they freeze".into()
            }
        };
        if wanted.is_none() && !held.is_none() {
            let cfg = crate::trim::MorphConfig { held, ..healthy };
            if self.guidance.settings().morph == cfg {
                return format!("guidance already reconfigured{}", note_rest());
            }
            return match self.guidance.set_morph_towards(cfg) {
                Ok(()) => {
                    self.healthy_morph = Some(healthy);
                    if let Some(f) = self.feedback.as_mut() {
                        f.reset();
                    }
                    format!("reconfigured: {held_text}{}", note_rest())
                }
                Err(e) => format!("no trim with {held_text} ({e}); not reconfigured"),
            };
        }
        match wanted {
            Some((side, v)) => {
                let side = match side {
                    Side::Left => ConstraintSide::Left,
                    Side::Right => ConstraintSide::Right,
                };
                // The frozen wing is held at its dihedral, as Γ (and its
                // sweep where it froze).
                let cfg = match healthy.dof {
                    MorphDof::Dihedral => crate::trim::MorphConfig {
                        gamma: v,
                        side,
                        held,
                        ..healthy
                    },
                    MorphDof::Sweep => crate::trim::MorphConfig {
                        gamma: healthy.gamma,
                        side,
                        dof: MorphDof::Dihedral,
                        held_sweep: v,
                        held,
                    },
                };
                let held_note = if held.is_none() {
                    String::new()
                } else {
                    format!("; {held_text}")
                };
                if self.guidance.settings().morph == cfg {
                    return format!("guidance already reconfigured{}", note_rest());
                }
                match self.guidance.set_morph_towards(cfg) {
                    Ok(()) => {
                        self.healthy_morph = Some(healthy);
                        self.limits = input_limits(self.model.aircraft(), cfg.dof);
                        if let Some(f) = self.feedback.as_mut() {
                            f.reset();
                        }
                        let other = match side {
                            ConstraintSide::Left => "right",
                            _ => "left",
                        };
                        match healthy.dof {
                            MorphDof::Dihedral => format!(
                                "reconfigured: the {other} wing morphs, the {} one held at {v:.3} rad ({}){held_note}{}",
                                cfg.side.name(),
                                cfg.dof.name(),
                                note_rest()
                            ),
                            MorphDof::Sweep => format!(
                                "reconfigured: the {other} wing morphs in dihedral, the {} one held at sweep {v:.3} rad, dihedral {:.3} rad{held_note}{}",
                                cfg.side.name(),
                                cfg.gamma,
                                note_rest()
                            ),
                        }
                    }
                    Err(e) => {
                        format!(
                            "no trim with the {} wing held at {v:.3} rad ({e}); not reconfigured",
                            cfg.side.name()
                        )
                    }
                }
            }
            None => {
                let both = left.is_some() && right.is_some();
                if let (Some(h), false) = (self.healthy_morph, both) {
                    if self.guidance.set_morph_towards(h).is_ok() {
                        self.healthy_morph = None;
                        self.limits = input_limits(self.model.aircraft(), h.dof);
                        if let Some(f) = self.feedback.as_mut() {
                            f.reset();
                        }
                        return format!(
                            "guidance back to its healthy configuration{}",
                            note_rest()
                        );
                    }
                }
                let n = self.bank.faults().iter().filter(|f| f.is_some()).count();
                if waiting {
                    format!(
                        "the constrained wing's sweep, held where the constraint has it; the guidance reconfigures to the dihedral DOF when that wing would morph{}",
                        note_rest()
                    )
                } else if n == 0 {
                    "no failures".into()
                } else if left.is_some() && right.is_some() {
                    note_rest().trim_start_matches("; ").to_string()
                } else if self
                    .bank
                    .faults()
                    .iter()
                    .flatten()
                    .any(|f| matches!(f.kind, FailureKind::Off | FailureKind::Stuck))
                {
                    "not a morph constraint: flown through by the feedback, its gains designed without the inputs it freezes".into()
                } else if self
                    .bank
                    .faults()
                    .iter()
                    .flatten()
                    .any(|f| f.kind == FailureKind::Delayed)
                {
                    "not a morph constraint: the feedback's gains designed without it, it flies the trim's commands, late".into()
                } else {
                    // Slow, hard-over: the channel still moves (or runs to
                    // its stop); the full design flies it.
                    "not a morph constraint: flown through by the feedback".into()
                }
            }
        }
    }

    /// Start the flight in the air of `wind`: the steady wind blows from
    /// the start and the flight moves with it (trimmed relative to the
    /// air). `wind` must be valid ([`WindSettings::validate`]).
    pub fn start_in_wind(&mut self, wind: &WindSettings) {
        self.atmosphere =
            (!wind.is_still()).then(|| Atmosphere::new(wind, self.model.aircraft().wingspan()));
        self.move_with_air();
        self.dp.invalidate_derivative();
    }

    /// Change the air in flight to `wind`: the steady wind shifts to it at
    /// [`crate::atmosphere::WIND_SHIFT_RATE`]; the turbulence carries on
    /// where it was when its intensity and seed stay; the ground stays
    /// where it was set. `wind` must be valid ([`WindSettings::validate`]).
    pub fn set_wind(&mut self, wind: &WindSettings) {
        let span = self.model.aircraft().wingspan();
        match self.atmosphere.as_mut() {
            Some(a) => a.update(wind, span),
            None if wind.is_still() => {}
            None => {
                self.atmosphere = Some(Atmosphere::shifting(wind, span, Vector3::zeros()));
            }
        }
        self.dp.invalidate_derivative();
    }

    /// Carry the flight with the steady wind: its velocity relative to the
    /// air becomes what it was relative to the ground (a trim started in
    /// still air is then the same trim in the wind, not a wind step).
    pub fn move_with_air(&mut self) {
        let w = self.mean_air().wind_n;
        if w == Vector3::zeros() {
            return;
        }
        use crate::dynamics::{frames::dcm_from_quat, QUAT, VEL};
        let q = self.x.fixed_rows::<4>(QUAT).into_owned();
        let v = self.x.fixed_rows::<3>(VEL) + dcm_from_quat(&q).transpose() * w;
        self.x.fixed_rows_mut::<3>(VEL).copy_from(&v);
        self.dp.invalidate_derivative();
    }

    /// The air, when it moves.
    pub fn atmosphere(&self) -> Option<&Atmosphere> {
        self.atmosphere.as_ref()
    }

    /// Put the ground (for the turbulence's height) at NED down `down`, m.
    pub fn set_ground(&mut self, down: f64) {
        if let Some(a) = self.atmosphere.as_mut() {
            a.set_ground(down);
        }
    }

    /// The steady wind as air motion (still air without one).
    pub fn mean_air(&self) -> AirMotion {
        self.atmosphere
            .as_ref()
            .map(|a| a.mean())
            .unwrap_or(AirMotion::STILL)
    }

    /// All the air's motion at the flight's time (steady wind, gust,
    /// turbulence): what a pitot or a vane sees.
    pub fn air_now(&self) -> AirMotion {
        self.atmosphere
            .as_ref()
            .map(|a| a.at(self.t))
            .unwrap_or(AirMotion::STILL)
    }

    /// The flown state with its velocity relative to the steady wind (the
    /// air data of the guidance: α, β and airspeed through the mean air).
    pub fn air_state(&self) -> StateVec {
        self.mean_air().air_relative(&self.x)
    }

    /// Move the flight, as it is, to position `pos_n` (NED, m) and turn it
    /// by `heading` (rad, about the local vertical): body velocity, rates
    /// and everything relative to the body stay (a restart somewhere else).
    pub fn place(&mut self, pos_n: Vector3<f64>, heading: f64) {
        use crate::dynamics::{frames::quat_mul, POS, QUAT};
        let q = self.x.fixed_rows::<4>(QUAT).into_owned();
        let (s, c) = (0.5 * heading).sin_cos();
        let qz = nalgebra::Vector4::new(c, 0.0, 0.0, s);
        self.x
            .fixed_rows_mut::<4>(QUAT)
            .copy_from(&quat_mul(&qz, &q));
        self.x.fixed_rows_mut::<3>(POS).copy_from(&pos_n);
        self.dp.invalidate_derivative();
    }

    /// At rest on the ground: the state becomes `x` (the caller's, e.g. zero
    /// velocity at the touchdown point) and time runs on by `dt` without
    /// integrating, until a restart.
    pub fn rest(&mut self, x: StateVec, dt: f64) {
        self.x = x;
        self.t += dt;
    }

    /// The heading (rad, positive right) the commanded turns have turned
    /// the caller's path frame by since the last [`Self::reset_turn`].
    pub fn turn_heading(&self) -> f64 {
        self.turn_heading
    }

    /// The part of [`Self::turn_heading`] that the coordinated turns of the
    /// commanded targets turned, rad: without the skidding turns a held
    /// rudder's trims fly (`trim::HeldSurfaces`). Attitude targets are read
    /// relative to the path turned by this: a client holding one attitude
    /// keeps one sideslip to the path while the skid turns it (the target's
    /// heading cannot be held without the rudder; its angle to the path is).
    pub fn commanded_turn_heading(&self) -> f64 {
        crate::aero::section::wrap_pi(self.turn_heading - self.skid_heading)
    }

    /// Re-anchor the turning path frame on the caller's frame (a new
    /// reference path: a mode change, a new OFFBOARD session).
    pub fn reset_turn(&mut self) {
        self.turn_heading = 0.0;
        self.skid_heading = 0.0;
    }

    /// `frame` turned by [`Self::turn_heading`] about the local vertical:
    /// the path frame the feedback measures in.
    pub fn turned(&self, frame: &Frame) -> Frame {
        if self.turn_heading == 0.0 {
            return *frame;
        }
        Frame {
            c_np: crate::dynamics::frames::rot_z(self.turn_heading) * frame.c_np,
            origin: frame.origin,
        }
    }

    /// Restart trimmed with a new guidance at time `t0` (state, actuators,
    /// integrator and feedback start over; the air carries on, and the
    /// trim is flown relative to it).
    pub fn restart(&mut self, guidance: Guidance<'m>, t0: f64) {
        let mut fresh = Self::new(self.model.clone(), guidance, self.cfg, t0);
        fresh.atmosphere = self.atmosphere.take();
        fresh.move_with_air();
        // A broken actuator stays broken, and a hard-over without a trim
        // stays flown through (restarted, it was held in the trim where the
        // restart found it: "held at 0.183, not its 0.724").
        for (ch, f) in self.bank.faults().iter().enumerate() {
            if let Some(f) = f {
                fresh.bank.fail(ch, f.kind, t0);
                fresh.bank.set_fault_value(ch, f.value);
            }
        }
        fresh.held_untrimmed = self.held_untrimmed;
        if fresh.bank.faults().iter().any(|f| f.is_some()) {
            fresh.reconfigure();
        }
        let counters = self.feedback.as_ref().map(|f| *f.counters());
        *self = fresh;
        if let (Some(f), Some(c)) = (self.feedback.as_mut(), counters) {
            f.restore_counters(c);
        }
    }

    /// Replace the guidance in flight (a morph-configuration change): the
    /// state and actuators carry on, the feedback's gains are redesigned.
    pub fn set_guidance(&mut self, guidance: Guidance<'m>) {
        self.limits = input_limits(self.model.aircraft(), guidance.settings().morph.dof);
        self.guidance = guidance;
        if let Some(f) = self.feedback.as_mut() {
            f.reset();
        }
        self.dp = Dopri5::new(tick_dopri(&self.cfg.dopri, self.cfg.dt));
        // A failed wing stays failed: the new guidance's configuration is
        // the healthy one to return to.
        if self.bank.faults().iter().any(|f| f.is_some()) {
            self.healthy_morph = None;
            self.reconfigure();
        }
    }

    /// Change the morph configuration (Γ, side, DOF) in flight: re-solves
    /// the trim; the feedback's gains are redesigned.
    pub fn set_morph(
        &mut self,
        morph: crate::trim::MorphConfig,
    ) -> Result<(), crate::trim::TrimError> {
        if self.healthy_morph.is_some() {
            // A failure holds the guidance: the new setting is what it
            // returns to.
            self.healthy_morph = Some(morph);
            self.reconfigure();
            return Ok(());
        }
        self.guidance.set_morph(morph)?;
        self.limits = input_limits(self.model.aircraft(), morph.dof);
        if let Some(f) = self.feedback.as_mut() {
            f.reset();
        }
        Ok(())
    }

    /// The inputs commanded in the last tick (trim plus feedback).
    pub fn commanded(&self) -> &Inputs {
        &self.commanded
    }

    /// The feedback's output in the last tick.
    pub fn last_feedback(&self) -> Option<&FeedbackOutput> {
        self.last_feedback.as_ref()
    }

    /// Change the integrator settings (tolerances).
    pub fn set_dopri(&mut self, dopri: DopriSettings) {
        self.cfg.dopri = dopri;
        self.dp = Dopri5::new(tick_dopri(&dopri, self.cfg.dt));
    }

    /// Change the tick length.
    pub fn set_dt(&mut self, dt: f64) {
        self.cfg.dt = dt;
        self.set_dopri(self.cfg.dopri);
    }

    /// Turn the feedback on (with these settings) or off. Turning it on
    /// starts with a zero integrator.
    pub fn set_feedback(&mut self, settings: Option<FeedbackSettings>) {
        if settings == self.cfg.feedback {
            return;
        }
        let counters = self.feedback.as_ref().map(|f| *f.counters());
        self.cfg.feedback = settings;
        self.feedback = settings.map(Feedback::new);
        if let (Some(f), Some(c)) = (self.feedback.as_mut(), counters) {
            f.restore_counters(c);
        }
    }

    /// Turn the feedback's gust feed-forward on or off in flight
    /// ([`FeedbackSettings::gust_feedforward`]), the loop's state kept.
    pub fn set_gust_feedforward(&mut self, on: bool) {
        if let (Some(c), Some(f)) = (self.cfg.feedback.as_mut(), self.feedback.as_mut()) {
            c.gust_feedforward = on;
            f.set_gust_feedforward(on);
        }
    }

    /// Set the rate of the stall protection's morph cut in flight
    /// ([`FeedbackSettings::protect_rate`]), the loop's state kept.
    pub fn set_protect_rate(&mut self, rate: f64) {
        if let (Some(c), Some(f)) = (self.cfg.feedback.as_mut(), self.feedback.as_mut()) {
            c.protect_rate = rate;
            f.set_protect_rate(rate);
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The configuration.
    pub fn config(&self) -> &FlightConfig {
        &self.cfg
    }

    /// The flown state.
    pub fn state(&self) -> &StateVec {
        &self.x
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The guidance.
    pub fn guidance(&self) -> &Guidance<'m> {
        &self.guidance
    }

    /// The feedback, when on.
    pub fn feedback(&self) -> Option<&Feedback> {
        self.feedback.as_ref()
    }

    /// Zero the feedback's integrator (a new target leg, a mode change).
    pub fn reset_integrator(&mut self) {
        if let Some(f) = self.feedback.as_mut() {
            f.reset_integrator();
        }
    }

    /// The actuators' inputs at time `t` (within the last tick).
    pub fn inputs_at(&self, t: f64) -> Inputs {
        self.bank.inputs_at(t)
    }

    /// Fly one tick of `dt`: the command, referenced to `frame`, thrust cut
    /// when not `armed`; `observer` gets the state and inputs at each of
    /// `sample_times` inside the tick.
    pub fn tick<O>(
        &mut self,
        cmd: Command<'_>,
        frame: &Frame,
        armed: bool,
        sample_times: &[f64],
        mut observer: O,
    ) -> Tick
    where
        O: FnMut(f64, &StateVec, &Inputs),
    {
        let reconfigured = self.sweep_reconfiguration_due().then(|| self.reconfigure());
        let reconfigured = match (reconfigured, self.follow_held()) {
            (Some(a), Some(b)) => Some(format!("{a}; {b}")),
            (a, b) => a.or(b),
        };
        let dt = self.cfg.dt;
        let (t0, t1) = (self.t, self.t + dt);
        let (command, rejected) = match cmd {
            Command::Track(target) => match self.guidance.tick(target, dt) {
                Ok(c) => (*c, None),
                Err(e) => (*self.guidance.command(), Some(e)),
            },
            Command::Feedforward(c) => (*c, None),
        };
        let frame = self.turned(frame);
        // The air data at the tick's start; then the air of the tick.
        let mean = self.mean_air();
        if let Some(a) = self.atmosphere.as_mut() {
            a.begin_tick(t0, dt, &self.x);
        }
        // Channels frozen where they failed (off, stuck) or late (delayed):
        // the feedback designs its gains without them, and a delayed
        // channel flies the trim's command alone (late), not the loop's:
        // fed back half a second late, the loop's corrections came out of
        // phase and the aircraft departed from level flight within 30 s
        // (elevator, rudder, either incidence). A hard-over is flown through with
        // the full design: its channel ends at a stop far from the trim the
        // gains are designed at, and freed of its pitch integrator the loop
        // turned full thrust into a climb past the vertical (README,
        // "Reduced-input gains").
        let failed: [bool; CHANNELS] = std::array::from_fn(|ch| {
            self.bank.faults()[ch].as_ref().is_some_and(|f| {
                matches!(
                    f.kind,
                    FailureKind::Off | FailureKind::Stuck | FailureKind::Delayed
                )
            })
        });
        let feedback = match self.feedback.as_mut() {
            Some(fb) => {
                fb.set_failed_channels(failed);
                let point = command.point();
                let x_air = mean.air_relative(&self.x);
                let x_path = to_path_frame(&x_air, &frame.c_np, &frame.origin);
                // The wings' flow for the stall protection: relative to
                // all of the air (what the stations see), not the mean.
                let all = self.atmosphere.as_ref().map(|a| a.at(t0));
                let x_stall = match all {
                    Some(air) if !air.is_still() => {
                        let mut xs = air.air_relative(&self.x);
                        let w = xs.fixed_rows::<3>(OMEGA) - air.rot_b;
                        xs.fixed_rows_mut::<3>(OMEGA).copy_from(&w);
                        xs
                    }
                    _ => x_path,
                };
                Some(fb.update_in_air(&self.model, &point, &x_path, &x_stall, &self.limits, dt))
            }
            None => None,
        };
        let controls = feedback.map(|f| f.controls).unwrap_or(command.controls);
        let mut inputs = controls.inputs();
        let delayed: [bool; CHANNELS] = std::array::from_fn(|ch| {
            self.bank.faults()[ch]
                .as_ref()
                .is_some_and(|f| f.kind == FailureKind::Delayed)
        });
        if feedback.is_some() && delayed.contains(&true) {
            let trim = to_channels(&command.controls.inputs());
            for ch in (0..CHANNELS).filter(|&ch| delayed[ch]) {
                set_channel(&mut inputs, ch, trim[ch]);
            }
        }
        if !armed {
            inputs.thrust = 0.0;
        }
        self.bank.command(&inputs, t0, dt);
        self.dp.invalidate_derivative();
        let model: &Model = &self.model;
        let bank = &self.bank;
        let atm = self.atmosphere.as_ref();
        let mut f = |t: f64, x: &StateVec| match atm {
            None => model.rhs(x, &bank.inputs_at(t)),
            Some(a) => model.rhs_air(x, &bank.inputs_at(t), &a.at(t)),
        };
        let mut t = t0;
        // The quaternion is renormalised once per tick, not after every
        // step: the right-hand side does not depend on its norm
        // (`dcm_from_quat` normalises), and a projection inside the tick
        // would change the state after each accepted step and cost the
        // next step its first-same-as-last derivative (one rhs in seven).
        // The drift over one tick is of the order of the step tolerance.
        let res = self.dp.integrate_dense(
            &mut f,
            &mut t,
            &mut self.x,
            t1,
            sample_times.iter(),
            &mut |_: &mut StateVec| {},
            &mut |ts, xs| observer(ts, xs, &bank.inputs_at(ts)),
        );
        normalize_quat(&mut self.x);
        self.t = t1;
        self.commanded = inputs;
        self.last_feedback = feedback;
        // The reference path turns with the commanded trim (zero when wings
        // level and no held rudder's skidding turn); wrapped to (−π, π].
        let turn = crate::trim::trim_turn_rate(&self.model, &command.commanded, &command.controls);
        if turn != 0.0 {
            self.turn_heading = crate::aero::section::wrap_pi(self.turn_heading + turn * dt);
        }
        if command.controls.config.held.rudder.is_some() && command.controls.turn != 0.0 {
            self.skid_heading =
                crate::aero::section::wrap_pi(self.skid_heading + command.controls.turn * dt);
        }
        let departure = match res {
            Err(e) => Some(Departure::Integration(e)),
            Ok(_) => departure(&self.air_state(), command.commanded.speed),
        };
        Tick {
            command,
            rejected,
            feedback,
            inputs,
            departure,
            reconfigured,
        }
    }

    /// The integrator's work counters over the flight.
    pub fn integrator_stats(&self) -> crate::integrate::Stats {
        self.dp.stats()
    }

    /// The channel limits of the actuators.
    pub fn channel_limits(&self) -> ([f64; CHANNELS], [f64; CHANNELS]) {
        (self.lo, self.hi)
    }
}
