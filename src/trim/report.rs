//! The `trim` command's machine-readable report (`morphwing trim --json`):
//! a converged trim with its controls, or why there is none and where the
//! trim space ends on the way there. Typed and serde-serialised, so that
//! the keys are written in one place.

use serde::Serialize;

use super::{Limit, TrimError, TrimPoint, TrimTarget};

/// A trim target in the report's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TargetReport {
    /// Airspeed, m/s.
    pub speed_mps: f64,
    /// Angle of attack to the path, rad.
    pub alpha_rad: f64,
    /// Sideslip, rad.
    pub beta_rad: f64,
    /// Bank, rad.
    pub roll_rad: f64,
}

impl From<&TrimTarget> for TargetReport {
    fn from(t: &TrimTarget) -> Self {
        Self {
            speed_mps: t.speed,
            alpha_rad: t.alpha,
            beta_rad: t.beta,
            roll_rad: t.roll,
        }
    }
}

/// One wing's angles, rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WingReport {
    /// Sweep, rad.
    pub sweep_rad: f64,
    /// Dihedral, rad.
    pub dihedral_rad: f64,
    /// Incidence, rad.
    pub incidence_rad: f64,
}

impl From<[f64; 3]> for WingReport {
    fn from(a: [f64; 3]) -> Self {
        Self {
            sweep_rad: a[0],
            dihedral_rad: a[1],
            incidence_rad: a[2],
        }
    }
}

/// The coordinated turn of a banked trim.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TurnReport {
    /// Turn rate about the vertical, rad/s (positive right).
    pub rate_rad_s: f64,
    /// Turn radius, m.
    pub radius_m: f64,
    /// Load factor 1/cos φ.
    pub load_factor: f64,
}

impl TurnReport {
    /// The turn of `t` (`None` wings level).
    pub fn of(t: &TrimTarget, gravity: f64) -> Option<Self> {
        let w = t.turn_rate(gravity);
        (w != 0.0).then(|| Self {
            rate_rad_s: w,
            radius_m: t.speed / w.abs(),
            load_factor: 1.0 / t.roll.cos(),
        })
    }
}

/// Where the trim space ends on the way from level flight to a target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EdgeReport {
    /// The last trim on the way.
    #[serde(flatten)]
    pub target: TargetReport,
    /// The control at its limit there, or the fold.
    pub limiting_control: Limit,
}

/// `morphwing trim --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TrimReport {
    /// A trim.
    Converged(Box<TrimSolution>),
    /// No trim.
    Failed(TrimFailure),
}

/// A converged trim.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimSolution {
    /// Always true.
    pub converged: bool,
    /// `two-angle` or `pitch-plane`.
    pub control_set: &'static str,
    /// Residual norm of the body accelerations.
    pub residual_norm: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// The target.
    pub target: TargetReport,
    /// Thrust, N.
    pub thrust_n: f64,
    /// Elevator, rad.
    pub elevator_rad: f64,
    /// Rudder, rad.
    pub rudder_rad: f64,
    /// Symmetric incidence, rad.
    pub incidence_sym_rad: f64,
    /// Asymmetric incidence, rad.
    pub incidence_asym_rad: f64,
    /// The morphing wing.
    pub active_wing: &'static str,
    /// Left wing angles.
    pub left_wing: WingReport,
    /// Right wing angles.
    pub right_wing: WingReport,
    /// Always `null` (the key of [`TrimFailure`]).
    pub limiting_control: Option<Limit>,
    /// The coordinated turn (`null` wings level).
    pub turn: Option<TurnReport>,
}

/// No trim at the target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimFailure {
    /// Always false.
    pub converged: bool,
    /// `two-angle` or `pitch-plane`.
    pub control_set: &'static str,
    /// The error.
    pub error: String,
    /// The control at its limit, if the target is outside the trim space.
    pub limiting_control: Option<Limit>,
    /// The residual where the solver stopped.
    pub residual_norm: Option<f64>,
    /// Newton iterations, when it did not converge.
    pub iterations: Option<usize>,
    /// Where the trim space ends on the way there.
    pub edge: Option<EdgeReport>,
}

/// The control set's name in the report.
pub fn control_set(two_angle: bool) -> &'static str {
    if two_angle {
        "two-angle"
    } else {
        "pitch-plane"
    }
}

impl TrimReport {
    /// The report of a trim solve: `res` at `target`, with the
    /// edge on the way there (failures only) and gravity for the turn.
    pub fn new(
        target: &TrimTarget,
        two_angle: bool,
        res: &Result<TrimPoint, TrimError>,
        edge: Option<&(TrimPoint, Limit)>,
        gravity: f64,
    ) -> Self {
        let control_set = control_set(two_angle);
        match res {
            Ok(tp) => {
                let c = &tp.controls;
                let (l, r) = c.wing_angles();
                Self::Converged(Box::new(TrimSolution {
                    converged: true,
                    control_set,
                    residual_norm: tp.residual_norm,
                    iterations: tp.iterations,
                    target: target.into(),
                    thrust_n: c.thrust,
                    elevator_rad: c.elevator,
                    rudder_rad: c.rudder,
                    incidence_sym_rad: c.incidence_sym,
                    incidence_asym_rad: c.incidence_asym,
                    active_wing: c.active.name(),
                    left_wing: l.into(),
                    right_wing: r.into(),
                    limiting_control: None,
                    turn: TurnReport::of(target, gravity),
                }))
            }
            Err(e) => {
                let (limiting_control, residual_norm, iterations) = match e {
                    TrimError::OutsideTrimSpace {
                        limiting_control,
                        residual_norm,
                        ..
                    } => (Some(*limiting_control), Some(*residual_norm), None),
                    TrimError::NoConvergence {
                        residual_norm,
                        iterations,
                    }
                    | TrimError::BranchJump {
                        residual_norm,
                        iterations,
                        ..
                    } => (None, Some(*residual_norm), Some(*iterations)),
                    TrimError::InvalidTarget { .. } => (None, None, None),
                };
                Self::Failed(TrimFailure {
                    converged: false,
                    control_set,
                    error: e.to_string(),
                    limiting_control,
                    residual_norm,
                    iterations,
                    edge: edge.map(|(p, lim)| EdgeReport {
                        target: (&p.target).into(),
                        limiting_control: *lim,
                    }),
                })
            }
        }
    }
}
