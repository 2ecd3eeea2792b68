//! Trim: zero translational and angular acceleration at a given airspeed and
//! orientation (Pons & Cirak Eq. 4 / Eq. 8), solved for the controls by a
//! bounded Newton method ([`newton`]) on the same right-hand side the
//! simulator integrates.
//!
//! # The trim state
//! Level flight at airspeed U, heading north at the instant the state
//! describes, with the fuselage at 3-2-1 Euler angles (yaw −β, pitch α,
//! roll φ) relative to the flight path and static wings
//! ([`State::flight`]); for φ = 0 these α, β are exactly the body-axis angle
//! of attack and sideslip. The residual is the body acceleration `(v̇, ω̇)`.
//!
//! # Roll is a coordinated turn
//! A banked straight flight is not a trim of a fixed-wing aircraft (the
//! tilted lift has nowhere to go), so a target with roll φ is the steady
//! level turn a fixed-wing autopilot flies at that bank: the path turns about
//! the local vertical at `Ω = g·tan φ / U` ([`TrimTarget::turn_rate`],
//! positive φ — right wing down — turns right), the body rates are
//! `ω_b = C_bn·(0, 0, Ω)` ([`TrimTarget::state`]), and the trim balances the
//! body accelerations of that rotating motion (constant body velocity and
//! rates; gravity is constant in body axes because the rotation is about the
//! vertical). At this Ω the horizontal component of the tilted lift is the
//! centripetal force `m·U·Ω`, so no side force is needed at β = 0. α and β
//! keep their meaning relative to the (turning) path frame; φ = 0 is
//! straight flight, bit for bit as before.
//!
//! # Control sets
//! - *Pitch plane* (β = φ = 0): thrust, elevator, symmetric incidence; the
//!   residual is `(u̇, ẇ, q̇)`. Both wings sit at dihedral Γ.
//! - *Two-angle*: thrust, elevator, rudder, symmetric and asymmetric
//!   incidence (`i_left = i_s + i_a`, `i_right = i_s − i_a`) and one
//!   single-wing morph DOF. With [`MorphDof::Dihedral`] the active wing's
//!   dihedral is free and the other wing is held at Γ; with
//!   [`MorphDof::Sweep`] the active wing's sweep is free, the other wing's
//!   sweep is 0 and both wings sit at dihedral Γ. The constrained wing is
//!   chosen *inboard* or *outboard* of the yawed state: β > 0 (nose left of
//!   the flight path) makes the right wing inboard (the paper's §4), and the
//!   choice switches with the sign of the *target* β (§6.1); β = 0 counts as
//!   positive.
//!
//! A target that needs a control past its limit is outside the trim space:
//! the solver stalls against that bound and reports it as the limiting
//! control.

pub mod cold;
mod held;
pub mod limit;
pub mod newton;
pub mod report;
pub mod space;

use nalgebra::{SVector, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::aircraft::ControlRole;
use crate::dynamics::{Inputs, Model, Side, State, StateVec, WingMorph, DIHEDRAL, SWEEP};
pub use cold::{solve_cold, solve_cold_pitch_plane, ColdSettings, PathOutcome};
pub use held::{
    config_limits, held_state, trim_speed, trim_turn_rate, HeldSurfaces, HELD_PATH_MAX,
    HELD_SPEED_RANGE, HELD_TURN_MAX,
};
pub use limit::{Control, Limit};
pub use newton::{Failure, NewtonSettings, Residual, Solution};
pub use space::{
    map_pitch_plane, map_trim_space, sweep_speeds, GridSpec, MapPoint, MapSettings, PitchPlaneMap,
    TrimSpaceExtents, TrimSpaceMap,
};

/// Errors of a trim solve, as values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrimError {
    /// A target value is not usable.
    #[error("invalid trim target: {field} = {value}: {problem}")]
    InvalidTarget {
        /// Which argument.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Why it is refused.
        problem: &'static str,
    },
    /// Newton did not converge although no control was at a limit.
    #[error("trim did not converge: residual {residual_norm:.3e} after {iterations} iterations")]
    NoConvergence {
        /// Iterations taken.
        iterations: usize,
        /// Final residual norm.
        residual_norm: f64,
    },
    /// Newton converged, but to another branch of the trim space: the
    /// controls moved far more than the step from the last trim warrants
    /// (a continuation across a fold lands on the far side).
    #[error(
        "trim jumped to another branch: the controls moved {jump:.3} rad for a {step:.4} rad step (Newton converged, residual {residual_norm:.1e})"
    )]
    BranchJump {
        /// Largest control change, rad (sweep-like channels as their
        /// effect).
        jump: f64,
        /// Distance of the target from the last trim, rad.
        step: f64,
        /// Iterations taken.
        iterations: usize,
        /// Final residual norm.
        residual_norm: f64,
    },
    /// The target is outside the trim space: a control is at its limit.
    #[error(
        "outside the trim space: {limiting_control} at its limit (residual {residual_norm:.3e})"
    )]
    OutsideTrimSpace {
        /// The control that limits (e.g. [`Limit::Elevator`]).
        limiting_control: Limit,
        /// Residual norm at the best point.
        residual_norm: f64,
        /// Best controls found (at the edge of the trim space).
        best: Box<Controls>,
    },
}

/// A trim target: airspeed and fuselage orientation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrimTarget {
    /// Airspeed U, m/s.
    pub speed: f64,
    /// Angle of attack α (pitch), rad.
    pub alpha: f64,
    /// Sideslip β (minus yaw relative to the path), rad.
    pub beta: f64,
    /// Roll, rad.
    pub roll: f64,
}

impl TrimTarget {
    /// Level, wings-level flight at `speed` and `alpha`.
    pub fn level(speed: f64, alpha: f64) -> Self {
        Self {
            speed,
            alpha,
            beta: 0.0,
            roll: 0.0,
        }
    }

    /// Check the target is finite and physical.
    pub fn validate(&self) -> Result<(), TrimError> {
        let inv = |field, value, problem| {
            Err(TrimError::InvalidTarget {
                field,
                value,
                problem,
            })
        };
        if !self.speed.is_finite() {
            return inv("speed", self.speed, "not a finite number");
        }
        if self.speed <= 0.0 {
            return inv("speed", self.speed, "airspeed must be > 0 m/s");
        }
        let half_pi = std::f64::consts::FRAC_PI_2;
        for (f, v) in [
            ("alpha", self.alpha),
            ("beta", self.beta),
            ("roll", self.roll),
        ] {
            if !v.is_finite() {
                return inv(f, v, "not a finite number");
            }
            if v.abs() >= half_pi {
                return inv(f, v, "|angle| must be below 90° (π/2 rad)");
            }
        }
        Ok(())
    }

    /// The coordinated level turn at `bank` with the fuselage pitched `alpha`
    /// to the path: zero *aerodynamic* sideslip, which takes the Euler
    /// β = −atan(sin α · tan φ) (a body pitched up and rolled about its own
    /// x axis otherwise sees the path from the side: v_b = U·(cos β sin α
    /// sin φ + sin β cos φ)).
    pub fn coordinated_turn(speed: f64, alpha: f64, bank: f64) -> Self {
        Self {
            speed,
            alpha,
            beta: -(alpha.sin() * bank.tan()).atan(),
            roll: bank,
        }
    }

    /// The coordinated level turn rate about the local vertical at this
    /// bank, `Ω = g·tan φ / U`, rad/s (0 for wings level; positive turns
    /// right). `gravity` is the model's ([`Model::gravity`]).
    pub fn turn_rate(&self, gravity: f64) -> f64 {
        if self.roll == 0.0 {
            return 0.0;
        }
        gravity * self.roll.tan() / self.speed
    }

    /// The trim state of `model`: heading north at this instant, body rates
    /// of the coordinated turn ([`Self::turn_rate`]; zero for wings level).
    pub fn state(&self, model: &Model) -> StateVec {
        let turn = self.turn_rate(model.gravity());
        let mut s = State::flight(
            self.speed,
            self.alpha,
            self.beta,
            self.roll,
            0.0,
            Vector3::zeros(),
        );
        if turn != 0.0 {
            let c_nb = crate::dynamics::frames::dcm_from_quat(&s.quat);
            s.w_b = c_nb.transpose() * Vector3::new(0.0, 0.0, turn);
        }
        s.to_vec()
    }
}

/// Single-wing morph degree of freedom of the two-angle control set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MorphDof {
    /// Dihedral of the active wing (the paper's better choice).
    #[default]
    Dihedral,
    /// Sweep of the active wing.
    Sweep,
}

impl MorphDof {
    /// The DOF's index in a wing's `[sweep, dihedral, incidence]` angles.
    pub fn angle_index(self) -> usize {
        match self {
            MorphDof::Dihedral => DIHEDRAL,
            MorphDof::Sweep => SWEEP,
        }
    }

    /// Its name in specs, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            MorphDof::Dihedral => "dihedral",
            MorphDof::Sweep => "sweep",
        }
    }
}

/// Which wing is held at the constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ConstraintSide {
    /// The inboard wing is constrained; the outboard one morphs.
    #[default]
    Inboard,
    /// The outboard wing is constrained; the inboard one morphs.
    Outboard,
    /// The left wing is constrained whatever the sideslip; the right one
    /// morphs (a failed left wing).
    Left,
    /// The right wing is constrained whatever the sideslip; the left one
    /// morphs (a failed right wing).
    Right,
}

impl ConstraintSide {
    /// Its name in specs, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            ConstraintSide::Inboard => "inboard",
            ConstraintSide::Outboard => "outboard",
            ConstraintSide::Left => "left",
            ConstraintSide::Right => "right",
        }
    }
}

/// The morph configuration of the two-angle problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MorphConfig {
    /// Dihedral constraint Γ, rad.
    pub gamma: f64,
    /// Constrained side.
    pub side: ConstraintSide,
    /// Active morph DOF.
    pub dof: MorphDof,
    /// The constrained wing's sweep, rad: 0, unless a failure froze that
    /// wing's sweep elsewhere (with [`MorphDof::Sweep`] the guidance then
    /// holds that wing there and the other one sweeps; see
    /// `Flight::fail`).
    #[serde(default)]
    pub held_sweep: f64,
    /// Controls a failure holds, each slot carrying the flight-state
    /// freedom its job goes to ([`HeldSurfaces`]); none when healthy.
    #[serde(default)]
    pub held: HeldSurfaces,
}

impl Default for MorphConfig {
    fn default() -> Self {
        Self {
            gamma: 0.0,
            side: ConstraintSide::Inboard,
            dof: MorphDof::Dihedral,
            held_sweep: 0.0,
            held: HeldSurfaces::NONE,
        }
    }
}

/// Sideslip (rad) below which a warm-started two-angle trim keeps the
/// active wing of its start instead of switching with the sign of β: the
/// sign of a sideslip that small is rounding (a coordinated turn at α ≈ 0
/// has β = −atan(sin α tan φ) ≈ ±1e-6 from an f32 attitude target), and a
/// switch moves the morph DOF to the other wing, which for the closed loop
/// changes what its morph input means mid-flight (measured: a 30° turn
/// entered at pitch 0 departed within 12 s whenever the rounding flipped
/// the sign). The trims on either side differ by a morph angle of the order
/// of β itself.
pub const ACTIVE_WING_BAND: f64 = 2e-3;

impl MorphConfig {
    /// The actively morphing wing for a target sideslip β (β ≥ 0: right wing
    /// inboard).
    pub fn active_wing(&self, beta: f64) -> Side {
        let right_inboard = beta >= 0.0;
        let constrain_right = match self.side {
            ConstraintSide::Inboard => right_inboard,
            ConstraintSide::Outboard => !right_inboard,
            ConstraintSide::Left => false,
            ConstraintSide::Right => true,
        };
        if constrain_right {
            Side::Left
        } else {
            Side::Right
        }
    }
}

/// Trim controls by name (SI units, rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Controls {
    /// Thrust, N.
    pub thrust: f64,
    /// Elevator, rad.
    pub elevator: f64,
    /// Rudder, rad.
    pub rudder: f64,
    /// Symmetric incidence, rad.
    pub incidence_sym: f64,
    /// Asymmetric incidence, rad (left = sym + asym, right = sym − asym).
    pub incidence_asym: f64,
    /// Value of the active wing's morph DOF, rad.
    pub morph: f64,
    /// The active wing.
    pub active: Side,
    /// The morph configuration.
    pub config: MorphConfig,
    /// The flight-path angle, rad (climb positive), while the thrust is held
    /// ([`HeldSurfaces`]); 0 otherwise.
    #[serde(default)]
    pub path: f64,
    /// The airspeed's offset from the target's, m/s, while the elevator is
    /// held ([`HeldSurfaces`]); 0 otherwise.
    #[serde(default)]
    pub speed_offset: f64,
    /// The turn rate about the local vertical beyond the target's
    /// coordinated one, rad/s (positive turns right), while the rudder is
    /// held ([`HeldSurfaces`]); 0 otherwise.
    #[serde(default)]
    pub turn: f64,
}

impl Controls {
    /// Zero surfaces, wings at the constraint.
    pub fn neutral(config: MorphConfig, beta: f64) -> Self {
        Self {
            thrust: 0.0,
            elevator: 0.0,
            rudder: 0.0,
            incidence_sym: 0.0,
            incidence_asym: 0.0,
            morph: match config.dof {
                MorphDof::Dihedral => config.gamma,
                MorphDof::Sweep => 0.0,
            },
            active: config.active_wing(beta),
            config,
            path: 0.0,
            speed_offset: 0.0,
            turn: 0.0,
        }
        .with_held()
    }

    /// The held controls ([`HeldSurfaces`]) at their held values, and the
    /// freedoms of the controls not held at 0.
    fn with_held(mut self) -> Self {
        let h = self.config.held;
        match h.thrust {
            Some(v) => self.thrust = v,
            None => self.path = 0.0,
        }
        match h.elevator {
            Some(v) => self.elevator = v,
            None => self.speed_offset = 0.0,
        }
        match h.rudder {
            Some(v) => self.rudder = v,
            None => self.turn = 0.0,
        }
        self
    }

    /// The value of one of the six two-angle controls: the slot of a held
    /// surface carries the morph DOF that stands in for it
    /// ([`HeldSurfaces`]).
    pub fn get(&self, c: Control) -> f64 {
        let held = self.config.held;
        match c {
            Control::Thrust if held.thrust.is_some() => self.path,
            Control::Thrust => self.thrust,
            Control::Elevator if held.elevator.is_some() => self.speed_offset,
            Control::Elevator => self.elevator,
            Control::Rudder if held.rudder.is_some() => self.turn,
            Control::Rudder => self.rudder,
            Control::IncidenceSym => self.incidence_sym,
            Control::IncidenceAsym => self.incidence_asym,
            Control::Morph => self.morph,
        }
    }

    /// The value of one of the six two-angle controls, to set.
    pub fn get_mut(&mut self, c: Control) -> &mut f64 {
        let held = self.config.held;
        match c {
            Control::Thrust if held.thrust.is_some() => &mut self.path,
            Control::Thrust => &mut self.thrust,
            Control::Elevator if held.elevator.is_some() => &mut self.speed_offset,
            Control::Elevator => &mut self.elevator,
            Control::Rudder if held.rudder.is_some() => &mut self.turn,
            Control::Rudder => &mut self.rudder,
            Control::IncidenceSym => &mut self.incidence_sym,
            Control::IncidenceAsym => &mut self.incidence_asym,
            Control::Morph => &mut self.morph,
        }
    }

    /// The six two-angle controls in [`Control::ALL`] order (the order of
    /// [`two_angle_limits`] and of the feedback's inputs).
    pub fn values(&self) -> [f64; 6] {
        Control::ALL.map(|c| self.get(c))
    }

    /// This control set with the six two-angle controls replaced by `v`
    /// ([`Control::ALL`] order); the active wing and the configuration kept.
    pub fn with_values(&self, v: &[f64; 6]) -> Controls {
        let mut out = *self;
        for c in Control::ALL {
            *out.get_mut(c) = v[c.index()];
        }
        out
    }

    /// How far the controls moved from `self` to `other`, rad: the largest
    /// change of the elevator, the rudder and each wing angle, the sweep
    /// (with the sweep DOF) compared as s·|s|, the quantity that moves
    /// smoothly (sweep is a quadratic yaw effector about zero, so near
    /// zero it grows like the root of β). A converged trim that moved much
    /// more than its step warrants is on another branch: the continuation
    /// stepped over a fold.
    pub fn jump(&self, other: &Controls) -> f64 {
        let (al, ar) = self.wing_angles();
        let (bl, br) = other.wing_angles();
        let sweep = self.config.dof == MorphDof::Sweep;
        let like = |x: f64, i: usize| if i == 0 && sweep { x * x.abs() } else { x };
        let mut jump = (self.elevator - other.elevator)
            .abs()
            .max((self.rudder - other.rudder).abs());
        for i in 0..3 {
            jump = jump
                .max((like(al[i], i) - like(bl[i], i)).abs())
                .max((like(ar[i], i) - like(br[i], i)).abs());
        }
        jump
    }

    /// Wing angles `[sweep, dihedral, incidence]` of (left, right).
    pub fn wing_angles(&self) -> ([f64; 3], [f64; 3]) {
        let g = self.config.gamma;
        let mut l = [0.0, g, self.incidence_sym + self.incidence_asym];
        let mut r = [0.0, g, self.incidence_sym - self.incidence_asym];
        let idx = self.config.dof.angle_index();
        match self.active {
            Side::Left => {
                l[idx] = self.morph;
                r[SWEEP] = self.config.held_sweep;
            }
            Side::Right => {
                r[idx] = self.morph;
                l[SWEEP] = self.config.held_sweep;
            }
        }
        (l, r)
    }

    /// These controls as a warm start in another morph configuration at
    /// sideslip `beta`: the same surfaces, thrust and incidences, and the
    /// new active wing's morph DOF where that wing has it now.
    pub fn carried_to(&self, config: MorphConfig, beta: f64) -> Controls {
        let (l, r) = self.wing_angles();
        let active = config.active_wing(beta);
        let idx = config.dof.angle_index();
        let inputs = self.inputs();
        Controls {
            morph: match active {
                Side::Left => l[idx],
                Side::Right => r[idx],
            },
            active,
            config,
            thrust: inputs.thrust,
            elevator: inputs.elevator,
            rudder: inputs.rudder,
            ..*self
        }
        .with_held()
    }

    /// The model inputs (static wings).
    pub fn inputs(&self) -> Inputs {
        let (l, r) = self.wing_angles();
        let held = self.config.held;
        Inputs {
            thrust: held.thrust.unwrap_or(self.thrust),
            elevator: held.elevator.unwrap_or(self.elevator),
            rudder: held.rudder.unwrap_or(self.rudder),
            left: WingMorph::fixed(l),
            right: WingMorph::fixed(r),
        }
    }
}

/// A converged trim point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimPoint {
    /// The target.
    pub target: TrimTarget,
    /// The controls.
    pub controls: Controls,
    /// ‖residual‖₂ (m/s², rad/s²).
    pub residual_norm: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
}

impl TrimPoint {
    /// The trim state vector of `model` (see [`TrimTarget::state`]; with
    /// the freedoms of held controls, [`held_state`]).
    pub fn state(&self, model: &Model) -> StateVec {
        held_state(model, &self.target, &self.controls)
    }
}

fn control_limit(model: &Model, role: ControlRole) -> f64 {
    model.aircraft().surface_limit(role)
}

/// The pitch-plane residual: (u̇, ẇ, q̇) in (thrust, elevator, incidence).
struct PitchPlane<'a> {
    model: &'a Model,
    x: StateVec,
    gamma: f64,
    lo: SVector<f64, 3>,
    hi: SVector<f64, 3>,
}

impl PitchPlane<'_> {
    fn inputs(&self, c: &SVector<f64, 3>) -> Inputs {
        let w = WingMorph::fixed([0.0, self.gamma, c[2]]);
        Inputs {
            thrust: c[0],
            elevator: c[1],
            rudder: 0.0,
            left: w,
            right: w,
        }
    }
}

impl Residual<3> for PitchPlane<'_> {
    fn residual(&self, c: &SVector<f64, 3>) -> SVector<f64, 3> {
        let d = self.model.rhs(&self.x, &self.inputs(c));
        SVector::<f64, 3>::new(d[7], d[9], d[11])
    }
    fn bounds(&self) -> (SVector<f64, 3>, SVector<f64, 3>) {
        (self.lo, self.hi)
    }
    fn names(&self) -> [Limit; 3] {
        [Limit::Thrust, Limit::Elevator, Limit::IncidenceSym]
    }
}

/// The bounds of the two-angle control set (thrust, elevator, rudder,
/// symmetric and asymmetric incidence, the active wing's morph DOF), each
/// with the [`Limit`] it reports: the one source the trim solve, the maps
/// and their branch labelling use. The asymmetric incidence may take half
/// the incidence range either way.
pub fn two_angle_limits(ac: &crate::aircraft::Aircraft, dof: MorphDof) -> [(Limit, f64, f64); 6] {
    let inc = ac.wing.limits.incidence;
    let half = 0.5 * (inc[1] - inc[0]);
    Control::ALL.map(|c| {
        let (lo, hi) = match c {
            Control::Thrust => (ac.thrust.limits[0], ac.thrust.limits[1]),
            Control::Elevator => {
                let el = ac.surface_limit(ControlRole::Elevator);
                (-el, el)
            }
            Control::Rudder => {
                let ru = ac.surface_limit(ControlRole::Rudder);
                (-ru, ru)
            }
            Control::IncidenceSym => (inc[0], inc[1]),
            Control::IncidenceAsym => (-half, half),
            Control::Morph => {
                let m = match dof {
                    MorphDof::Dihedral => ac.wing.limits.dihedral,
                    MorphDof::Sweep => ac.wing.limits.sweep,
                };
                (m[0], m[1])
            }
        };
        (c.limit(dof), lo, hi)
    })
}

/// The two-angle residual: (v̇, ω̇) in six controls.
struct TwoAngle<'a> {
    model: &'a Model,
    target: TrimTarget,
    x: StateVec,
    config: MorphConfig,
    active: Side,
    lo: Vector6<f64>,
    hi: Vector6<f64>,
}

impl TwoAngle<'_> {
    fn controls(&self, c: &Vector6<f64>) -> Controls {
        let mut out = Controls::neutral(self.config, 0.0);
        out.active = self.active;
        out.with_values(&[c[0], c[1], c[2], c[3], c[4], c[5]])
    }
}

impl Residual<6> for TwoAngle<'_> {
    fn residual(&self, c: &Vector6<f64>) -> Vector6<f64> {
        let ctl = self.controls(c);
        let d = if ctl.config.held.is_none() {
            self.model.rhs(&self.x, &ctl.inputs())
        } else {
            let x = held_state(self.model, &self.target, &ctl);
            self.model.rhs(&x, &ctl.inputs())
        };
        Vector6::new(d[7], d[8], d[9], d[10], d[11], d[12])
    }
    fn bounds(&self) -> (Vector6<f64>, Vector6<f64>) {
        (self.lo, self.hi)
    }
    fn names(&self) -> [Limit; 6] {
        config_limits(self.model.aircraft(), &self.config, self.target.speed).map(|(l, _, _)| l)
    }
}

fn map_failure<const N: usize>(
    f: Failure<N>,
    names: [Limit; N],
    best: impl Fn(&SVector<f64, N>) -> Controls,
) -> TrimError {
    match f {
        Failure::NoConvergence {
            residual_norm,
            iterations,
            ..
        } => TrimError::NoConvergence {
            iterations,
            residual_norm,
        },
        Failure::AtBounds {
            x,
            residual_norm,
            limiting,
            ..
        } => TrimError::OutsideTrimSpace {
            limiting_control: names[limiting],
            residual_norm,
            best: Box::new(best(&x)),
        },
    }
}

/// Pitch-plane trim at (U, α) with both wings at dihedral `gamma`, from an
/// initial guess (warm start) or neutral controls.
pub fn trim_pitch_plane(
    model: &Model,
    speed: f64,
    alpha: f64,
    gamma: f64,
    guess: Option<&Controls>,
    settings: &NewtonSettings,
) -> Result<TrimPoint, TrimError> {
    let target = TrimTarget::level(speed, alpha);
    target.validate()?;
    let ac = model.aircraft();
    let el = control_limit(model, ControlRole::Elevator);
    let inc = ac.wing.limits.incidence;
    let p = PitchPlane {
        model,
        x: target.state(model),
        gamma,
        lo: SVector::<f64, 3>::new(ac.thrust.limits[0], -el, inc[0]),
        hi: SVector::<f64, 3>::new(ac.thrust.limits[1], el, inc[1]),
    };
    let config = MorphConfig {
        gamma,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    };
    let to_controls = |c: &SVector<f64, 3>| Controls {
        thrust: c[0],
        elevator: c[1],
        rudder: 0.0,
        incidence_sym: c[2],
        incidence_asym: 0.0,
        morph: gamma,
        active: Side::Left,
        config,
        path: 0.0,
        speed_offset: 0.0,
        turn: 0.0,
    };
    let g = guess
        .copied()
        .unwrap_or_else(|| Controls::neutral(config, 0.0));
    let x0 = SVector::<f64, 3>::new(g.thrust, g.elevator, g.incidence_sym);
    match newton::solve(&p, &x0, settings) {
        Ok(s) => Ok(TrimPoint {
            target,
            controls: to_controls(&s.x),
            residual_norm: s.residual_norm,
            iterations: s.iterations,
            evaluations: s.evaluations,
        }),
        Err(f) => Err(map_failure(f, p.names(), to_controls)),
    }
}

/// Two-angle trim at (U, α, β, roll) for a morph configuration, warm-started
/// from `guess` when given (its morph value is carried over only if the
/// active wing is the same).
pub fn trim_two_angle(
    model: &Model,
    target: &TrimTarget,
    config: &MorphConfig,
    guess: Option<&Controls>,
    settings: &NewtonSettings,
) -> Result<TrimPoint, TrimError> {
    trim_two_angle_cached(
        model,
        target,
        config,
        guess,
        settings,
        &mut TrimCache::default(),
    )
}

/// A Jacobian kept between nearby two-angle solves (see
/// [`newton::solve_cached`]); invalidated when the active wing or the morph
/// configuration changes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrimCache {
    jac: Option<nalgebra::Matrix6<f64>>,
    key: Option<(Side, MorphConfig)>,
}

/// As [`trim_two_angle`], reusing `cache` (the guidance tick).
pub fn trim_two_angle_cached(
    model: &Model,
    target: &TrimTarget,
    config: &MorphConfig,
    guess: Option<&Controls>,
    settings: &NewtonSettings,
    cache: &mut TrimCache,
) -> Result<TrimPoint, TrimError> {
    target.validate()?;
    let lim = config_limits(model.aircraft(), config, target.speed);
    // A warm start keeps its active wing while |β| < ACTIVE_WING_BAND.
    let active = match guess {
        Some(g) if g.config == *config && target.beta.abs() < ACTIVE_WING_BAND => g.active,
        _ => config.active_wing(target.beta),
    };
    let p = TwoAngle {
        model,
        target: *target,
        x: target.state(model),
        config: *config,
        active,
        lo: Vector6::from_fn(|i, _| lim[i].1),
        hi: Vector6::from_fn(|i, _| lim[i].2),
    };
    let neutral = Controls::neutral(*config, target.beta);
    let g = match guess {
        Some(g) if g.config == *config => {
            let mut g = *g;
            if g.active != active {
                // Switched sides: the proxy DOF restarts from the constraint.
                g.morph = neutral.morph;
                g.incidence_asym = -g.incidence_asym;
                g.active = active;
            }
            g
        }
        _ => neutral,
    };
    let x0 = Vector6::from_row_slice(&g.values());
    if cache.key != Some((active, *config)) {
        cache.jac = None;
        cache.key = Some((active, *config));
    }
    match newton::solve_cached(&p, &x0, settings, &mut cache.jac) {
        Ok(s) => Ok(TrimPoint {
            target: *target,
            controls: p.controls(&s.x),
            residual_norm: s.residual_norm,
            iterations: s.iterations,
            evaluations: s.evaluations,
        }),
        Err(f) => Err(map_failure(f, p.names(), |c| p.controls(c))),
    }
}

/// Test support: the trim residual rebuilt from the controls without the
/// trim code's state (the turn's body rates from the Euler angles directly).
#[cfg(test)]
pub(crate) mod check {
    use super::Controls;
    use crate::dynamics::{Model, State};
    use nalgebra::Vector3;

    /// ‖(v̇, ω̇)‖ at (U, α, β, φ) in the coordinated turn
    /// `Ω = g·tan φ / U`: the local vertical in body axes is
    /// `(−sin θ, sin φ cos θ, cos φ cos θ)` with pitch θ = α on a level path.
    pub(crate) fn residual(
        m: &Model,
        speed: f64,
        alpha: f64,
        beta: f64,
        roll: f64,
        c: &Controls,
    ) -> f64 {
        let turn = m.gravity() * roll.tan() / speed;
        let down_b = Vector3::new(
            -alpha.sin(),
            roll.sin() * alpha.cos(),
            roll.cos() * alpha.cos(),
        );
        let x = State::flight(speed, alpha, beta, roll, 0.0, turn * down_b).to_vec();
        m.rhs(&x, &c.inputs())
            .fixed_rows::<6>(crate::dynamics::VEL)
            .norm()
    }
}
