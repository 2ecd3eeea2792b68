//! Trim-space maps by natural continuation (the paper's §4, Figs. 4–6).
//!
//! # The two-angle map ([`map_trim_space`])
//! Over a rectilinear (α, β) grid at one airspeed and roll, for any dihedral
//! constraint Γ, constraint side and morph DOF. The map grows outward from
//! the level trim at (α, β) = (0, 0):
//!
//! 1. the β = 0 column (its own column, whether or not 0 is on the β grid):
//!    continuation in α from the origin, upwards and downwards;
//! 2. four quadrants (α ≥ 0 / α < 0 × β > 0 / β < 0), run in parallel with
//!    `std::thread::scope`: row by row outward from α = 0, each row outward
//!    from its β = 0 point. The β < 0 halves warm-start from the β = 0
//!    column with the active wing switched (inboard/outboard switch, exactly
//!    as [`super::trim_two_angle`] handles a guess of the other side). Each
//!    point tries, in order, a bilinear predictor from its three inward
//!    neighbours (or a secant along the row), its inward neighbour along the
//!    row, its inward neighbour along α, and — when the grid is coarser than
//!    [`MapSettings::max_step`] — sub-stepped continuation from a neighbour;
//!    Newton reuses the neighbour's Jacobian ([`super::trim_two_angle_cached`]).
//!    Past the edge of the trim space the rows keep going from the last
//!    feasible solution (the space need not be convex) with a short probe
//!    (at most 8 Newton iterations); infeasible points record the limiting
//!    control;
//! 3. a repair pass retries every infeasible point that has a feasible
//!    neighbour it was not tried from (outward neighbours found later), in
//!    each β half and then on the β = 0 column, until nothing changes;
//! 4. branch labelling ([`MapSettings::branches`]).
//!
//! A point is *feasible* when Newton converges (‖r‖ ≤ tolerance) with every
//! control inside its bounds. Infeasible points are [`PointStatus::Limited`]
//! (Newton stalls against a control bound: that control limits) or
//! [`PointStatus::NoTrim`] (no convergence with every control free — in
//! practice past a fold of the trim branch, i.e. past a stall).
//!
//! # Branches
//! The full-range section tables stall abruptly (NACA 0012, ≈ 11–12°), so
//! the trim equations have several solution branches: e.g. past α ≈ 0.27
//! rad at 25 m/s the elevator-held branch folds (the horizontal tail
//! stalls) and a second branch with the tail stalled and about twice the
//! thrust exists above it; at large |β| the fin stalls in the same way.
//! "Keep going past the edge" finds such points, so the map labels them:
//! [`MapPoint::branch`] is `Some(0)` on the branch continuously connected to
//! level flight — the paper's trim space, reachable by quasi-static
//! continuation (QNPAS) — and the summary ([`TrimSpaceMap::extents`])
//! reports both that branch and every feasible point.
//!
//! # The pitch-plane map ([`map_pitch_plane`])
//! Fig. 4: thrust, symmetric incidence and elevator against α, continued
//! both ways from α = 0, with the control limits drawn.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::Serialize;

use super::cold::{continue_pitch_plane, continue_two_angle, extrapolate, level_trim, origin_trim};
use super::{
    trim_pitch_plane, trim_two_angle_cached, ColdSettings, Controls, Limit, MorphConfig, MorphDof,
    NewtonSettings, TrimCache, TrimError, TrimPoint, TrimTarget,
};
use crate::dynamics::{Model, Side};
use crate::plot::{self, Panel, PlotError, RefLine, Series};

/// The grid and the flight condition of a two-angle trim-space map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridSpec {
    /// Angles of attack, rad (any order; sorted and deduplicated by the map).
    pub alphas: Vec<f64>,
    /// Sideslip angles, rad (any order; sorted and deduplicated).
    pub betas: Vec<f64>,
    /// Airspeed, m/s.
    pub speed: f64,
    /// Roll, rad (0 for the paper's maps).
    pub roll: f64,
    /// Morph configuration (Γ, constraint side, morph DOF).
    pub config: MorphConfig,
}

/// `n` evenly spaced values from `lo` to `hi` inclusive (`[lo]` for n ≤ 1).
/// The second half is measured from `hi`, so a range symmetric about 0
/// gives an exactly mirror-symmetric grid (and an exact 0 for odd `n`).
pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![lo],
        _ => {
            let m = (n - 1) as f64;
            (0..n)
                .map(|k| {
                    if 2 * k < n - 1 {
                        lo + (hi - lo) * (k as f64 / m)
                    } else if 2 * k == n - 1 {
                        0.5 * (lo + hi)
                    } else {
                        hi - (hi - lo) * ((n - 1 - k) as f64 / m)
                    }
                })
                .collect()
        }
    }
}

impl GridSpec {
    /// A uniform `n_alpha × n_beta` grid over `alpha_range × beta_range`.
    pub fn uniform(
        alpha_range: (f64, f64),
        n_alpha: usize,
        beta_range: (f64, f64),
        n_beta: usize,
        speed: f64,
        config: MorphConfig,
    ) -> Self {
        Self {
            alphas: linspace(alpha_range.0, alpha_range.1, n_alpha),
            betas: linspace(beta_range.0, beta_range.1, n_beta),
            speed,
            roll: 0.0,
            config,
        }
    }
}

/// Settings of the map builders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapSettings {
    /// Newton settings of every point.
    pub newton: NewtonSettings,
    /// Continuation step, rad: neighbours farther apart than this are bridged
    /// by sub-stepped continuation when a direct warm start fails, and the
    /// origin/β = 0 column use steps no larger. Default 0.05.
    pub max_step: f64,
    /// Run the repair pass (retry infeasible points from every feasible
    /// neighbour). Default true.
    pub repair: bool,
    /// Worker threads; 0 = the machine's available parallelism. At most four
    /// run (one per quadrant). Default 0.
    pub threads: usize,
    /// Label the trim branches ([`MapPoint::branch`]). Adjacent feasible
    /// points are on one branch when their controls differ by no more than
    /// a smooth step (twice the grid spacing, relative to each control's
    /// range, per rad); on the rim of the origin's branch a larger jump is
    /// checked by fine continuation (an eighth of the spacing), which joins
    /// the points if it lands on the neighbour's solution and otherwise
    /// records why it stopped ([`TrimSpaceMap::branch_stops`]). Default true.
    pub branches: bool,
}

impl Default for MapSettings {
    fn default() -> Self {
        Self {
            newton: NewtonSettings::default(),
            max_step: 0.05,
            repair: true,
            threads: 0,
            branches: true,
        }
    }
}

impl MapSettings {
    fn cold(&self, halvings: u32) -> ColdSettings {
        ColdSettings {
            newton: self.newton,
            max_step: self.max_step,
            max_halvings: halvings,
            ..ColdSettings::default()
        }
    }
}

/// What the solver found at a grid point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointStatus {
    /// Trimmed with every control inside its limits.
    Feasible,
    /// Outside the trim space: a control is at its limit.
    Limited,
    /// No trim found although no control is at a limit (past a fold of the
    /// trim branch, e.g. a stall).
    NoTrim,
    /// The target itself is invalid (|angle| ≥ 90°).
    Invalid,
}

impl PointStatus {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            PointStatus::Feasible => "feasible",
            PointStatus::Limited => "limited",
            PointStatus::NoTrim => "no_trim",
            PointStatus::Invalid => "invalid",
        }
    }
}

/// One grid point of a two-angle map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Sideslip, rad.
    pub beta: f64,
    /// Trimmed within the control limits.
    pub feasible: bool,
    /// Detailed status.
    pub status: PointStatus,
    /// The trim controls (feasible points only).
    pub controls: Option<Controls>,
    /// The control at its limit (`Limited` points only).
    pub limiting_control: Option<Limit>,
    /// ‖residual‖₂ of the trim (feasible) or of the best point found.
    pub residual_norm: f64,
    /// Newton iterations of the accepted solve (0 when not reported).
    pub iterations: usize,
    /// Trim branch of a feasible point: `Some(0)` is the branch connected
    /// to level flight at the origin by continuous paths over the grid,
    /// other branches are numbered by size (`None` when infeasible or when
    /// branches were not labelled).
    pub branch: Option<usize>,
}

impl MapPoint {
    fn from_result(alpha: f64, beta: f64, r: &Result<TrimPoint, TrimError>) -> Self {
        let base = MapPoint {
            alpha,
            beta,
            feasible: false,
            status: PointStatus::Invalid,
            controls: None,
            limiting_control: None,
            residual_norm: f64::NAN,
            iterations: 0,
            branch: None,
        };
        match r {
            Ok(p) => MapPoint {
                feasible: true,
                status: PointStatus::Feasible,
                controls: Some(p.controls),
                residual_norm: p.residual_norm,
                iterations: p.iterations,
                ..base
            },
            Err(TrimError::OutsideTrimSpace {
                limiting_control,
                residual_norm,
                ..
            }) => MapPoint {
                status: PointStatus::Limited,
                limiting_control: Some(*limiting_control),
                residual_norm: *residual_norm,
                ..base
            },
            Err(
                TrimError::NoConvergence {
                    iterations,
                    residual_norm,
                }
                | TrimError::BranchJump {
                    iterations,
                    residual_norm,
                    ..
                },
            ) => MapPoint {
                status: PointStatus::NoTrim,
                residual_norm: *residual_norm,
                iterations: *iterations,
                ..base
            },
            Err(TrimError::InvalidTarget { .. }) => base,
        }
    }

    /// On the branch connected to level flight at the origin.
    pub fn on_origin_branch(&self) -> bool {
        self.branch == Some(0)
    }

    /// The name used for this point in the limiting-control map and counts:
    /// the control name, `no_trim`, `invalid` or `feasible`.
    pub fn limit_label(&self) -> &'static str {
        match self.status {
            PointStatus::Limited => self.limiting_control.map_or("limited", Limit::name),
            s => s.name(),
        }
    }
}

/// A two-angle trim-space map: `points[ia * betas.len() + ib]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrimSpaceMap {
    /// The grid as mapped (axes sorted ascending, deduplicated).
    pub spec: GridSpec,
    /// Every grid point, α-major.
    pub points: Vec<MapPoint>,
    /// The trim at the origin (α = β = 0) the map grew from.
    pub origin: TrimPoint,
    /// Lower and upper limits of the six controls (thrust, elevator,
    /// rudder, symmetric and asymmetric incidence, morph DOF).
    pub limits: [(&'static str, f64, f64); 6],
    /// Number of trim branches found (0 when not labelled).
    pub branches: usize,
    /// Where continuation stops between adjacent points of different
    /// branches (both directions).
    pub branch_stops: Vec<BranchStop>,
}

/// Limits of the two-angle controls, named, as [`super::trim_two_angle`]
/// sets them ([`super::config_limits`]).
fn control_limits(
    model: &Model,
    config: &MorphConfig,
    speed: f64,
) -> [(&'static str, f64, f64); 6] {
    super::config_limits(model.aircraft(), config, speed).map(|(l, lo, hi)| (l.name(), lo, hi))
}

fn sorted_axis(v: &[f64], field: &'static str) -> Result<Vec<f64>, TrimError> {
    let mut out = v.to_vec();
    if let Some(&bad) = out.iter().find(|x| !x.is_finite()) {
        return Err(TrimError::InvalidTarget {
            field,
            value: bad,
            problem: "grid values must be finite",
        });
    }
    if out.is_empty() {
        return Err(TrimError::InvalidTarget {
            field,
            value: f64::NAN,
            problem: "the grid axis is empty",
        });
    }
    out.sort_by(f64::total_cmp);
    out.dedup();
    Ok(out)
}

/// The guess for a point on the other side of the inboard/outboard switch,
/// exactly as `trim_two_angle` converts it.
fn switch_side(c: &Controls, active: Side) -> Controls {
    if c.active == active {
        return *c;
    }
    Controls {
        morph: Controls::neutral(c.config, 0.0).morph,
        incidence_asym: -c.incidence_asym,
        active,
        ..*c
    }
}

/// `a + b − c` of the continuous controls (bilinear predictor).
fn bilinear(a: &Controls, b: &Controls, c: &Controls) -> Controls {
    Controls {
        thrust: a.thrust + b.thrust - c.thrust,
        elevator: a.elevator + b.elevator - c.elevator,
        rudder: a.rudder + b.rudder - c.rudder,
        incidence_sym: a.incidence_sym + b.incidence_sym - c.incidence_sym,
        incidence_asym: a.incidence_asym + b.incidence_asym - c.incidence_asym,
        morph: a.morph + b.morph - c.morph,
        path: a.path + b.path - c.path,
        speed_offset: a.speed_offset + b.speed_offset - c.speed_offset,
        turn: a.turn + b.turn - c.turn,
        ..*a
    }
}

/// Prefer an error that names a control, then the smaller residual.
fn better_error(a: TrimError, b: TrimError) -> TrimError {
    let rank = |e: &TrimError| match e {
        TrimError::OutsideTrimSpace { residual_norm, .. } => (0, *residual_norm),
        TrimError::NoConvergence { residual_norm, .. }
        | TrimError::BranchJump { residual_norm, .. } => (1, *residual_norm),
        TrimError::InvalidTarget { .. } => (2, 0.0),
    };
    let (ra, rb) = (rank(&a), rank(&b));
    if rb.0 < ra.0 || (rb.0 == ra.0 && rb.1 < ra.1) {
        b
    } else {
        a
    }
}

/// Keep the more informative of two errors in `slot`.
fn note(slot: &mut Option<TrimError>, e: TrimError) {
    *slot = Some(match slot.take() {
        Some(x) => better_error(x, e),
        None => e,
    });
}

mod branches;
mod extents;
mod output;
mod pitch;
mod speeds;
mod sweep;
#[cfg(test)]
mod tests;

pub use branches::*;
pub use extents::*;
pub use pitch::*;
pub use speeds::*;
pub use sweep::*;
