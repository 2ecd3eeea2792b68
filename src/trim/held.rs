//! Controls a failure holds ([`HeldSurfaces`]) and the flight-state
//! freedoms the two-angle trim solves for in their slots.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{two_angle_limits, Control, Controls, Limit, MorphConfig, TrimTarget};
use crate::dynamics::frames::{dcm_from_quat, quat_from_euler, quat_mul};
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
///   here (25 m/s Γ 0.3, the elevator at level flight's) α ±0.05 rad had
///   no trim by it (the tail's static stability outweighs it), so the
///   airspeed is the freedom.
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

    /// The held value of thrust, elevator or rudder, to set (`None` for
    /// the other controls, which are never held).
    pub fn get_mut(&mut self, c: Control) -> Option<&mut Option<f64>> {
        match c {
            Control::Thrust => Some(&mut self.thrust),
            Control::Elevator => Some(&mut self.elevator),
            Control::Rudder => Some(&mut self.rudder),
            _ => None,
        }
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
/// (`c.config.held`, [`HeldSurfaces`]): at the trim's airspeed
/// ([`trim_speed`]), the level trim state pitched up with its path by the
/// path angle (the body-axis velocity, and so α and β, unchanged), turning
/// at the trim's rate ([`trim_turn_rate`]); [`TrimTarget::state`] when
/// nothing is held.
pub fn held_state(model: &Model, target: &TrimTarget, c: &Controls) -> StateVec {
    let h = c.config.held;
    if h.is_none() {
        return target.state(model);
    }
    let speed = trim_speed(target, c);
    let path = if h.thrust.is_some() { c.path } else { 0.0 };
    let turn = trim_turn_rate(model, target, c);
    // The level trim state, its path and body pitched up together by the
    // path angle about the horizontal: the body-axis velocity, and so the
    // air angles, stay the level trim's.
    let mut s = State::flight(
        speed,
        target.alpha,
        target.beta,
        target.roll,
        0.0,
        Vector3::zeros(),
    );
    if path != 0.0 {
        s.quat = quat_mul(&quat_from_euler(0.0, path, 0.0), &s.quat);
    }
    if turn != 0.0 {
        let c_nb = dcm_from_quat(&s.quat);
        s.w_b = c_nb.transpose() * Vector3::new(0.0, 0.0, turn);
    }
    s.to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aircraft::Aircraft;
    use crate::dynamics::frames::euler_321;
    use crate::dynamics::{FlightSnapshot, Model, QUAT, VEL};
    use crate::integrate::{Dopri5, DopriSettings};
    use crate::trim::{
        cold::{solve_cold, ColdSettings},
        trim_two_angle, ConstraintSide, MorphDof, TrimPoint,
    };
    use std::sync::OnceLock;

    fn model() -> &'static Model {
        static M: OnceLock<Model> = OnceLock::new();
        M.get_or_init(|| Model::new(&Aircraft::default()).expect("model"))
    }

    fn config(held: HeldSurfaces) -> MorphConfig {
        MorphConfig {
            gamma: 0.3,
            side: ConstraintSide::Inboard,
            dof: MorphDof::Dihedral,
            held_sweep: 0.0,
            held,
        }
    }

    fn healthy(alpha: f64, beta: f64) -> TrimPoint {
        let t = TrimTarget {
            speed: 25.0,
            alpha,
            beta,
            roll: 0.0,
        };
        solve_cold(
            model(),
            &t,
            &config(HeldSurfaces::NONE),
            &ColdSettings::default(),
        )
        .expect("healthy trim")
    }

    /// Each control held where the healthy trim has it: the held trim is the
    /// healthy one, its freedom zero (the reconfiguration at a failure on the
    /// trim does not move the command).
    #[test]
    fn a_control_held_at_its_trim_value_leaves_the_trim() {
        for (alpha, beta) in [(0.0, 0.0), (0.1, 0.1), (-0.1, -0.15), (0.2, 0.05)] {
            let p = healthy(alpha, beta);
            let c = p.controls;
            for held in [
                HeldSurfaces {
                    thrust: Some(c.thrust),
                    ..HeldSurfaces::NONE
                },
                HeldSurfaces {
                    elevator: Some(c.elevator),
                    ..HeldSurfaces::NONE
                },
                HeldSurfaces {
                    rudder: Some(c.rudder),
                    ..HeldSurfaces::NONE
                },
            ] {
                let cfg = config(held);
                let guess = c.carried_to(cfg, beta);
                let q = trim_two_angle(model(), &p.target, &cfg, Some(&guess), &Default::default())
                    .unwrap_or_else(|e| panic!("({alpha}, {beta}) {held:?}: {e}"));
                let d = q.controls;
                assert!(
                    d.path.abs() < 1e-6 && d.speed_offset.abs() < 1e-5 && d.turn.abs() < 1e-6,
                    "({alpha}, {beta}) {held:?}: {d:?}"
                );
                let (a, b) = (c.inputs(), d.inputs());
                assert!((a.thrust - b.thrust).abs() < 1e-5, "{a:?} {b:?}");
                assert!((a.elevator - b.elevator).abs() < 1e-6, "{a:?} {b:?}");
                assert!((a.rudder - b.rudder).abs() < 1e-6, "{a:?} {b:?}");
                assert!((c.incidence_sym - d.incidence_sym).abs() < 1e-6);
                assert!((c.morph - d.morph).abs() < 1e-6);
            }
        }
    }

    /// A held trim is the steady motion it claims, checked by integrating
    /// the full dynamics from it with its inputs (not by its residual):
    /// the body velocity and rates stay, the body-axis α and β are the
    /// target's, the aircraft climbs at U·sin γ (position), turns at the
    /// trim's rate (attitude) and flies at the trim's airspeed.
    #[test]
    fn held_trims_are_the_steady_motions_they_claim() {
        let level = healthy(0.0, 0.0).controls;
        let cases = [
            // The engine off: a glide.
            (
                HeldSurfaces {
                    thrust: Some(0.0),
                    ..HeldSurfaces::NONE
                },
                0.1,
                0.1,
            ),
            // Full thrust: a climb.
            (
                HeldSurfaces {
                    thrust: Some(60.0),
                    ..HeldSurfaces::NONE
                },
                0.05,
                -0.1,
            ),
            // The elevator stuck at level flight's: α −0.04 is faster.
            (
                HeldSurfaces {
                    elevator: Some(level.elevator),
                    ..HeldSurfaces::NONE
                },
                -0.04,
                0.05,
            ),
            // The rudder stuck at 0: a sideslip is a skidding turn.
            (
                HeldSurfaces {
                    rudder: Some(0.0),
                    ..HeldSurfaces::NONE
                },
                0.1,
                0.1,
            ),
        ];
        for (held, alpha, beta) in cases {
            let cfg = config(held);
            let target = TrimTarget {
                speed: 25.0,
                alpha,
                beta,
                roll: 0.0,
            };
            let p = solve_cold(model(), &target, &cfg, &ColdSettings::default())
                .unwrap_or_else(|e| panic!("{held:?}: {e}"));
            let c = p.controls;
            let moved = c.path.abs() + c.speed_offset.abs() / 25.0 + c.turn.abs();
            assert!(moved > 0.02, "{held:?}: the freedom did not move: {c:?}");
            let x0 = p.state(model());
            let s0 = FlightSnapshot::of(&x0);
            assert!((s0.alpha - alpha).abs() < 1e-12, "{held:?}: α {}", s0.alpha);
            assert!((s0.beta - beta).abs() < 1e-12, "{held:?}: β {}", s0.beta);
            let speed = 25.0
                + if held.elevator.is_some() {
                    c.speed_offset
                } else {
                    0.0
                };
            assert!((s0.airspeed - speed).abs() < 1e-9);
            let u = c.inputs();
            let mut dp = Dopri5::new(DopriSettings::with_tolerances(1e-10, 1e-12));
            let (mut t, mut x) = (0.0, x0);
            let mut f = |_t: f64, x: &StateVec| model().rhs(x, &u);
            let duration = 2.0;
            dp.advance(
                &mut f,
                &mut t,
                &mut x,
                duration,
                &mut crate::dynamics::normalize_quat,
            )
            .expect("integration");
            let dv = (x.fixed_rows::<6>(VEL) - x0.fixed_rows::<6>(VEL)).norm();
            assert!(dv < 1e-3, "{held:?}: body velocity and rates moved {dv}");
            // Climb: −Δz = U·sin γ·t.
            let climb = -(x[2] - x0[2]) / duration;
            let want = speed * c.path.sin();
            assert!(
                (climb - want).abs() < 1e-3,
                "{held:?}: climbs {climb} m/s, the trim says {want}"
            );
            // Turn: the heading (yaw of the path) changes at the trim's rate.
            let yaw =
                |x: &StateVec| euler_321(&dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned())).2;
            let rate = (yaw(&x) - yaw(&x0)) / duration;
            let want = trim_turn_rate(model(), &target, &c);
            assert!(
                (rate - want).abs() < 1e-3,
                "{held:?}: turns at {rate} rad/s, the trim says {want}"
            );
        }
    }
}
