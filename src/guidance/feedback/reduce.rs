//! The reduced input set of a gain design around frozen actuator channels
//! ([`Reduction`]).

use super::*;
use crate::guidance::actuator::{to_channels, CHANNELS};

/// What a design goes without: the feedback inputs whose actuator channels
/// are frozen (off, stuck, hard-over), and the integrated errors it stops
/// holding.
///
/// Six integrators pin six outputs at the trim with six inputs; with five
/// the augmented pair is not stabilizable (the integrators' steady state
/// needs as many independent inputs as integrated outputs), so each frozen
/// input drops one integrator, the one whose output the lost input's axis
/// can give up. A longitudinal input (thrust, elevator, symmetric
/// incidence) drops the pitch attitude's: the path angle settles where the
/// five inputs that are left balance the forces (the aircraft climbs or
/// descends at the α, β, roll and airspeed it was told); an elevator the
/// trim holds (`trim::HeldSurfaces`) drops the airspeed's, the freedom its
/// trim solves for. A lost rudder
/// drops the yaw attitude's (the heading); a lost wing input (the active
/// wing's morph DOF, the asymmetric incidence) the roll attitude's (the
/// aircraft banks as far as the side force needs). Measured (25 m/s Γ 0.3
/// inboard, README "Reduced-input gains"): with the rudder stuck at 0
/// before a step to a sideslip the five inputs cannot hold, dropping the
/// heading's integrator the flight settles at a steady β short of the
/// target, wings within 5° of level, where dropping the roll's it banked
/// 17–20° in a 15 s limit cycle; with the active wing's sweep stuck at 5 s
/// of the holding map's flights, dropping the roll's every interior point
/// is held but two clamped, where dropping the heading's five are not held
/// (rolled over at α 0) and one departs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reduction {
    /// Feedback inputs ([`INPUT_NAMES`] order) the design goes without.
    pub frozen: [bool; N_INPUTS],
    /// Integrated errors ([`Feedback::integrator`] order) it drops.
    pub dropped: [bool; N_INT],
}

/// The integrators a lost longitudinal input drops, in order of preference
/// (pitch attitude, airspeed, α).
const LONGITUDINAL_DROPS: [usize; 3] = [4, 0, 1];
/// The integrators a held elevator drops when the trim flies its job by
/// the airspeed (`trim::HeldSurfaces`): airspeed, pitch attitude, α.
const HELD_ELEVATOR_DROPS: [usize; 3] = [0, 4, 1];
/// The integrators a lost rudder drops (yaw attitude, roll attitude, β).
const RUDDER_DROPS: [usize; 3] = [5, 3, 2];
/// The integrators a lost asymmetric incidence or active-wing morph DOF
/// drops (roll attitude, yaw attitude, β).
const WING_DROPS: [usize; 3] = [3, 5, 2];

impl Reduction {
    /// The full input set.
    pub const NONE: Self = Self {
        frozen: [false; N_INPUTS],
        dropped: [false; N_INT],
    };

    /// True for the full input set.
    pub fn is_none(&self) -> bool {
        *self == Self::NONE
    }

    /// The reduction at the control set `controls` when the actuator
    /// channels `failed` ([`crate::guidance::actuator::CHANNEL_NAMES`]
    /// order) are frozen: an input is frozen when a step in it moves only
    /// frozen channels (the symmetric incidence moves both wings: one stuck
    /// wing leaves it half, and it stays), or none (the slot of a control
    /// the trim holds, `trim::HeldSurfaces`).
    pub fn for_failures(controls: &Controls, failed: &[bool; CHANNELS]) -> Self {
        if !failed.iter().any(|f| *f) && controls.config.held.is_none() {
            return Self::NONE;
        }
        let u0 = controls.values();
        let base = to_channels(&controls.inputs());
        let mut r = Self::NONE;
        for j in 0..N_INPUTS {
            let mut u = u0;
            u[j] += 1e-3;
            let moved = to_channels(&controls.with_values(&u).inputs());
            let touched: Vec<usize> = (0..CHANNELS)
                .filter(|&c| (moved[c] - base[c]).abs() > 1e-9)
                .collect();
            // A held control's slot moves no channel: it carries a flight
            // state freedom of the trim (`trim::HeldSurfaces`), not an
            // input.
            r.frozen[j] = touched.iter().all(|&c| failed[c]);
        }
        let held = controls.config.held;
        for j in (0..N_INPUTS).filter(|&j| r.frozen[j]) {
            let drops = match j {
                // The held elevator's trim frees the airspeed.
                1 if held.elevator.is_some() => HELD_ELEVATOR_DROPS,
                0 | 1 | 3 => LONGITUDINAL_DROPS,
                2 => RUDDER_DROPS,
                _ => WING_DROPS,
            };
            if let Some(&i) = drops.iter().find(|&&i| !r.dropped[i]) {
                r.dropped[i] = true;
            }
        }
        r
    }
}
