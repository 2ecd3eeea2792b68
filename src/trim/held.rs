//! Controls a failure holds ([`HeldSurfaces`]) and the flight-state
//! freedoms the two-angle trim solves for in their slots.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{two_angle_limits, Control, Controls, Limit, MorphConfig, TrimTarget};
use crate::dynamics::{Model, State, StateVec};

/// Controls a failure holds where it leaves them (off, stuck, hard-over):
/// thrust (N), elevator and rudder (rad). Each one's slot of the two-angle
/// trim then carries the flight-state freedom that its job goes to, so that
/// the trim keeps six unknowns and the target's α, β and roll are still
/// met where the controls left can meet them:
///
/// - held **thrust**: the flight-path angle ([`Controls::path`], climb
///   positive): the axial force balance is met by climbing or descending
///   (a glide with the engine off), at the target's airspeed.
/// - held **elevator**: the airspeed ([`Controls::speed_offset`], m/s from
///   the target's): with the tail's lift set by α and the held elevator,
///   the pitch moment (∝ q) fixes the symmetric incidence, and the lift
///   then equals the weight at one dynamic pressure only. Sweeping both
///   wings moves their lift about the centre of mass too, but measured
///   here it trims α only within ≈ 0.02 rad of the held elevator's (the
///   tail's static stability outweighs it), so the airspeed is the freedom.
/// - held **rudder**: the turn rate ([`Controls::turn`], rad/s about the
///   local vertical, beyond a coordinated turn's): the fin's side force and
///   yaw moment at the target's sideslip are balanced in a skidding turn
///   (yaw damping, the centripetal side force) instead of by the rudder.
///   The constrained wing's dihedral gives no third lateral effector: with
///   both wings' dihedral free their sum acts on the longitudinal balance.
///
/// These are the freedoms the feedback's reduced-input gains give up for
/// the same lost input (`guidance::feedback::Reduction`): the pitch
/// attitude's integrator for thrust, the airspeed's for the elevator, the
/// heading's for the rudder.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeldSurfaces {
    /// The held thrust, N.
    #[serde(default)]
    pub thrust: Option<f64>,
    /// The held elevator, rad.
    #[serde(default)]
    pub elevator: Option<f64>,
    /// The held rudder, rad.
    #[serde(default)]
    pub rudder: Option<f64>,
}

impl HeldSurfaces {
    /// Neither surface held.
    pub const NONE: Self = Self {
        thrust: None,
        elevator: None,
        rudder: None,
    };

    /// True when nothing is held.
    pub fn is_none(&self) -> bool {
        self.thrust.is_none() && self.elevator.is_none() && self.rudder.is_none()
    }

    /// The held value of a control, if it is held.
    pub fn get(&self, c: Control) -> Option<f64> {
        match c {
            Control::Thrust => self.thrust,
            Control::Elevator => self.elevator,
            Control::Rudder => self.rudder,
            _ => None,
        }
    }
}

/// [`two_angle_limits`] for a morph configuration at airspeed `speed`: the
/// slot of a held control ([`HeldSurfaces`]) is bounded by the freedom that
/// stands in for it and reports the held control as the limit (the path
/// angle within ±[`HELD_PATH_MAX`], the airspeed within
/// [`HELD_SPEED_RANGE`] of `speed`, the turn within ±[`HELD_TURN_MAX`]).
pub fn config_limits(
    ac: &crate::aircraft::Aircraft,
    config: &MorphConfig,
    speed: f64,
) -> [(Limit, f64, f64); 6] {
    let mut lim = two_angle_limits(ac, config.dof);
    let h = config.held;
    let mut set = |c: Control, lo: f64, hi: f64| lim[c.index()] = (lim[c.index()].0, lo, hi);
    if h.thrust.is_some() {
        set(Control::Thrust, -HELD_PATH_MAX, HELD_PATH_MAX);
    }
    if h.elevator.is_some() {
        let [lo, hi] = HELD_SPEED_RANGE;
        set(Control::Elevator, (lo - 1.0) * speed, (hi - 1.0) * speed);
    }
    if h.rudder.is_some() {
        set(Control::Rudder, -HELD_TURN_MAX, HELD_TURN_MAX);
    }
    lim
}

/// Largest flight-path angle a held thrust trims at, rad (57°: full thrust,
/// 60 N, climbs at 0.67 rad at 25 m/s).
pub const HELD_PATH_MAX: f64 = 1.0;
/// Airspeed range a held elevator trims in, as fractions of the target's.
pub const HELD_SPEED_RANGE: [f64; 2] = [0.6, 1.6];
/// Largest turn rate a held rudder trims at beyond the coordinated one,
/// rad/s.
pub const HELD_TURN_MAX: f64 = 0.5;

/// The airspeed of the trim of `target` with controls `c`: the target's,
/// plus the offset a held elevator trims at ([`HeldSurfaces`]).
pub fn trim_speed(target: &TrimTarget, c: &Controls) -> f64 {
    target.speed
        + if c.config.held.elevator.is_some() {
            c.speed_offset
        } else {
            0.0
        }
}

/// The turn rate about the local vertical of the trim of `target` with
/// controls `c`, rad/s: the coordinated turn's at the trim's airspeed
/// ([`TrimTarget::turn_rate`]), plus the skidding turn a held rudder trims
/// in ([`HeldSurfaces`]). The path frame the target is relative to turns at
/// this rate.
pub fn trim_turn_rate(model: &Model, target: &TrimTarget, c: &Controls) -> f64 {
    let coordinated = TrimTarget {
        speed: trim_speed(target, c),
        ..*target
    }
    .turn_rate(model.gravity());
    coordinated
        + if c.config.held.rudder.is_some() {
            c.turn
        } else {
            0.0
        }
}

/// The trim state of `target` with the freedoms of the held controls
/// (`c.config.held`, [`HeldSurfaces`]): the airspeed offset, the
/// flight-path angle and the extra turn rate; [`TrimTarget::state`] when
/// nothing is held.
pub fn held_state(model: &Model, target: &TrimTarget, c: &Controls) -> StateVec {
    let h = c.config.held;
    if h.is_none() {
        return target.state(model);
    }
    let speed = trim_speed(target, c);
    let path = if h.thrust.is_some() { c.path } else { 0.0 };
    let turn = trim_turn_rate(model, target, c);
    let mut s = State::flight(
        speed,
        target.alpha,
        target.beta,
        target.roll,
        path,
        Vector3::zeros(),
    );
    if turn != 0.0 {
        let c_nb = crate::dynamics::frames::dcm_from_quat(&s.quat);
        s.w_b = c_nb.transpose() * Vector3::new(0.0, 0.0, turn);
    }
    s.to_vec()
}
