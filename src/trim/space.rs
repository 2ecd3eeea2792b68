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
    trim_pitch_plane, trim_two_angle_cached, ColdSettings, Controls, MorphConfig, MorphDof,
    NewtonSettings, TrimCache, TrimError, TrimPoint, TrimTarget,
};
use crate::aircraft::ControlRole;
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
    pub limiting_control: Option<&'static str>,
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
                limiting_control: Some(limiting_control),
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
            PointStatus::Limited => self.limiting_control.unwrap_or("limited"),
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

/// Limits of the two-angle controls, as [`super::trim_two_angle`] sets them.
fn control_limits(model: &Model, dof: MorphDof) -> [(&'static str, f64, f64); 6] {
    let ac = model.aircraft();
    let (el, ru) = (
        ac.surface_limit(ControlRole::Elevator),
        ac.surface_limit(ControlRole::Rudder),
    );
    let inc = ac.wing.limits.incidence;
    let half = 0.5 * (inc[1] - inc[0]);
    let (mname, m) = match dof {
        MorphDof::Dihedral => ("dihedral", ac.wing.limits.dihedral),
        MorphDof::Sweep => ("sweep", ac.wing.limits.sweep),
    };
    [
        ("thrust", ac.thrust.limits[0], ac.thrust.limits[1]),
        ("elevator", -el, el),
        ("rudder", -ru, ru),
        ("incidence_sym", inc[0], inc[1]),
        ("incidence_asym", -half, half),
        (mname, m[0], m[1]),
    ]
}

fn control_values(c: &Controls) -> [f64; 6] {
    [
        c.thrust,
        c.elevator,
        c.rudder,
        c.incidence_sym,
        c.incidence_asym,
        c.morph,
    ]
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

/// Newton iterations of a probe from a distant solution.
const PROBE_ITERATIONS: usize = 8;

/// Tried-from directions of a point (bit mask).
const FROM_BETA_IN: u8 = 1;
const FROM_BETA_OUT: u8 = 2;
const FROM_ALPHA_IN: u8 = 4;
const FROM_ALPHA_OUT: u8 = 8;

/// Shared, read-only context of one map.
struct Ctx<'a> {
    model: &'a Model,
    config: MorphConfig,
    speed: f64,
    roll: f64,
    settings: MapSettings,
}

impl Ctx<'_> {
    fn target(&self, alpha: f64, beta: f64) -> TrimTarget {
        TrimTarget {
            speed: self.speed,
            alpha,
            beta,
            roll: self.roll,
        }
    }

    fn solve(
        &self,
        alpha: f64,
        beta: f64,
        guess: &Controls,
        cache: &mut TrimCache,
    ) -> Result<TrimPoint, TrimError> {
        let t = self.target(alpha, beta);
        trim_two_angle_cached(
            self.model,
            &t,
            &self.config,
            Some(guess),
            &self.settings.newton,
            cache,
        )
    }

    /// As [`Self::solve`] with at most [`PROBE_ITERATIONS`] Newton
    /// iterations (points with no feasible neighbour).
    fn probe(
        &self,
        alpha: f64,
        beta: f64,
        guess: &Controls,
        cache: &mut TrimCache,
    ) -> Result<TrimPoint, TrimError> {
        let newton = NewtonSettings {
            max_iter: self.settings.newton.max_iter.min(PROBE_ITERATIONS),
            ..self.settings.newton
        };
        let t = self.target(alpha, beta);
        trim_two_angle_cached(self.model, &t, &self.config, Some(guess), &newton, cache)
    }

    /// Sub-stepped continuation from a trim point (coarse grids).
    fn bridge(&self, from: &TrimPoint, alpha: f64, beta: f64) -> Option<TrimPoint> {
        let t = self.target(alpha, beta);
        let gap = (from.target.alpha - alpha)
            .abs()
            .max((from.target.beta - beta).abs());
        if gap <= self.settings.max_step * (1.0 + 1e-9) {
            return None;
        }
        let out = continue_two_angle(self.model, from, &t, &self.config, &self.settings.cold(2));
        match out {
            Ok(o) if o.stop.is_none() => Some(o.last),
            _ => None,
        }
    }
}

/// One solved entry during the sweep: the result plus the trim point (for
/// predictors and bridges).
#[derive(Clone)]
struct Entry {
    point: MapPoint,
    trim: Option<TrimPoint>,
    tried: u8,
}

impl Entry {
    fn new(alpha: f64, beta: f64, r: Result<TrimPoint, TrimError>, tried: u8) -> Self {
        Entry {
            point: MapPoint::from_result(alpha, beta, &r),
            trim: r.ok(),
            tried,
        }
    }
    fn controls(&self) -> Option<&Controls> {
        self.trim.as_ref().map(|t| &t.controls)
    }
}

/// The β = 0 column: continuation in α outward from the origin over the
/// given α values (already in outward order).
fn column_sweep(
    ctx: &Ctx<'_>,
    origin: &TrimPoint,
    origin_cache: &TrimCache,
    alphas: &[f64],
) -> Vec<(Entry, TrimCache)> {
    let mut out: Vec<(Entry, TrimCache)> = Vec::with_capacity(alphas.len());
    let mut last_ok = *origin;
    let mut last_cache = origin_cache.clone();
    let mut prev: Option<TrimPoint> = None; // the ok point before last_ok
    let mut last_was_ok = true;
    for &a in alphas {
        let mut cache = last_cache.clone();
        let mut err: Option<TrimError> = None;
        let mut res = None;
        // Secant predictor along α when the last two points are feasible.
        if let (true, Some(p)) = (last_was_ok, prev) {
            let da = last_ok.target.alpha - p.target.alpha;
            if da != 0.0 {
                let g = extrapolate(
                    &last_ok.controls,
                    &p.controls,
                    (a - last_ok.target.alpha) / da,
                );
                match ctx.solve(a, 0.0, &g, &mut cache) {
                    Ok(t) => res = Some(t),
                    Err(e) => note(&mut err, e),
                }
            }
        }
        if res.is_none() {
            let mut c2 = last_cache.clone();
            let r = if last_was_ok {
                ctx.solve(a, 0.0, &last_ok.controls, &mut c2)
            } else {
                ctx.probe(a, 0.0, &last_ok.controls, &mut c2)
            };
            match r {
                Ok(t) => {
                    res = Some(t);
                    cache = c2;
                }
                Err(e) => note(&mut err, e),
            }
        }
        if res.is_none() && last_was_ok {
            if let Some(t) = ctx.bridge(&last_ok, a, 0.0) {
                res = Some(t);
                cache = TrimCache::default();
            }
        }
        match res {
            Some(t) => {
                prev = if last_was_ok { Some(last_ok) } else { None };
                last_ok = t;
                last_cache = cache.clone();
                last_was_ok = true;
                out.push((Entry::new(a, 0.0, Ok(t), FROM_ALPHA_IN), cache));
            }
            None => {
                last_was_ok = false;
                let e = err.expect("an attempt was made");
                out.push((
                    Entry::new(a, 0.0, Err(e), FROM_ALPHA_IN),
                    TrimCache::default(),
                ));
            }
        }
    }
    out
}

/// One quadrant: rows in outward α order (`rows[r]` = index into the column
/// and the α list), each row outward in β over `betas` (outward order).
/// Returns `entries[r][j]` for the β values (the column is not repeated).
fn quadrant_sweep(
    ctx: &Ctx<'_>,
    column: &[(Entry, TrimCache)],
    rows: &[usize],
    alphas: &[f64],
    betas: &[f64],
    done: &dyn Fn(usize),
) -> Vec<Vec<Entry>> {
    let nb = betas.len();
    let active = betas
        .first()
        .map(|&b| ctx.config.active_wing(b))
        .unwrap_or(Side::Left);
    let mut out: Vec<Vec<Entry>> = Vec::with_capacity(rows.len());
    // The most recent feasible point of this quadrant (deep-infeasible
    // points start from it).
    let mut last_any: Option<TrimPoint> = None;
    for (r, &ia) in rows.iter().enumerate() {
        let a = alphas[ia];
        let (col, col_cache) = &column[ia];
        let col_c = col.controls().map(|c| switch_side(c, active));
        let prev_row = if r > 0 { Some(&out[r - 1]) } else { None };
        let prev_col_c = if r > 0 {
            column[rows[r - 1]]
                .0
                .controls()
                .map(|c| switch_side(c, active))
        } else {
            None
        };
        let mut row: Vec<Entry> = Vec::with_capacity(nb);
        let mut cache = if col.trim.is_some() {
            col_cache.clone()
        } else {
            TrimCache::default()
        };
        let mut last_ok_in_row: Option<TrimPoint> = col.trim;
        if let Some(t) = col.trim {
            last_any = Some(t);
        }
        for (j, &b) in betas.iter().enumerate() {
            // Inward neighbours: along β (j − 1, or the column) and along α.
            let left_entry: Option<&Entry> = if j > 0 { Some(&row[j - 1]) } else { None };
            let left: Option<Controls> = match left_entry {
                Some(e) => e.controls().copied(),
                None => col_c,
            };
            let left_trim: Option<TrimPoint> = match left_entry {
                Some(e) => e.trim,
                None => col.trim.map(|t| TrimPoint {
                    controls: switch_side(&t.controls, active),
                    ..t
                }),
            };
            let left2: Option<Controls> = match j {
                0 => None,
                1 => col_c,
                _ => row[j - 2].controls().copied(),
            };
            let below: Option<&Entry> = prev_row.map(|p| &p[j]);
            let below_c = below.and_then(|e| e.controls().copied());
            let below_left: Option<Controls> = match (prev_row, j) {
                (None, _) => None,
                (Some(_), 0) => prev_col_c,
                (Some(p), _) => p[j - 1].controls().copied(),
            };
            let mut tried = 0u8;
            let mut err: Option<TrimError> = None;
            let mut res: Option<TrimPoint> = None;
            // 1. Predictor: bilinear from the three inward neighbours, else a
            // secant along the row.
            let beta_at = |k: usize| if k == 0 { 0.0 } else { betas[k - 1] };
            let pred = match (left, below_c, below_left, left2) {
                (Some(l), Some(bc), Some(bl), _) => Some(bilinear(&l, &bc, &bl)),
                (Some(l), _, _, Some(l2)) => {
                    // Neighbours at β index j − 1 and j − 2 (0 = the column).
                    let (b1, b2) = (beta_at(j), beta_at(j.saturating_sub(1)));
                    let d = b1 - b2;
                    (d != 0.0).then(|| extrapolate(&l, &l2, (b - b1) / d))
                }
                _ => None,
            };
            if let Some(g) = pred {
                let mut c = cache.clone();
                match ctx.solve(a, b, &g, &mut c) {
                    Ok(t) => {
                        res = Some(t);
                        cache = c;
                    }
                    Err(e) => note(&mut err, e),
                }
                tried |= FROM_BETA_IN;
                if below_c.is_some() {
                    tried |= FROM_ALPHA_IN;
                }
            }
            // 2. The inward neighbour along β.
            if res.is_none() {
                if let Some(l) = left {
                    let mut c = cache.clone();
                    match ctx.solve(a, b, &l, &mut c) {
                        Ok(t) => {
                            res = Some(t);
                            cache = c;
                        }
                        Err(e) => note(&mut err, e),
                    }
                    tried |= FROM_BETA_IN;
                }
            }
            // 3. The inward neighbour along α.
            if res.is_none() {
                if let Some(bc) = below_c {
                    let mut c = TrimCache::default();
                    match ctx.solve(a, b, &bc, &mut c) {
                        Ok(t) => {
                            res = Some(t);
                            cache = c;
                        }
                        Err(e) => note(&mut err, e),
                    }
                    tried |= FROM_ALPHA_IN;
                }
            }
            // 4. Coarse grid: bridge from a feasible neighbour.
            if res.is_none() {
                let from = left_trim.or(below.and_then(|e| e.trim));
                if let Some(f) = from {
                    if let Some(t) = ctx.bridge(&f, a, b) {
                        res = Some(t);
                        cache = TrimCache::default();
                    }
                }
            }
            // 5. No feasible neighbour: probe from the last feasible
            // solution (fewer iterations: most such points are far outside).
            if res.is_none() && left.is_none() && below_c.is_none() {
                if let Some(f) = last_ok_in_row.or(last_any) {
                    let g = switch_side(&f.controls, active);
                    let mut c = TrimCache::default();
                    match ctx.probe(a, b, &g, &mut c) {
                        Ok(t) => {
                            res = Some(t);
                            cache = c;
                        }
                        Err(e) => note(&mut err, e),
                    }
                }
            }
            let entry = match res {
                Some(t) => {
                    last_ok_in_row = Some(t);
                    last_any = Some(t);
                    Entry::new(a, b, Ok(t), tried)
                }
                None => {
                    let e = err.unwrap_or(TrimError::NoConvergence {
                        iterations: 0,
                        residual_norm: f64::NAN,
                    });
                    Entry::new(a, b, Err(e), tried)
                }
            };
            row.push(entry);
            done(1);
        }
        out.push(row);
    }
    out
}

/// Repair one β half in place: `half[ia][j]` (j = 0 nearest β = 0), with
/// the column for j = 0's inward neighbour.
fn repair_half(
    ctx: &Ctx<'_>,
    column: &[(Entry, TrimCache)],
    half: &mut [Vec<Entry>],
    zero_row: usize,
) {
    let na = half.len();
    if na == 0 || half[0].is_empty() {
        return;
    }
    let nb = half[0].len();
    let active = ctx.config.active_wing(half[0][0].point.beta);
    for _pass in 0..16 {
        let mut changed = false;
        for ia in 0..na {
            for j in 0..nb {
                let e = &half[ia][j];
                if e.trim.is_some() || e.point.status == PointStatus::Invalid {
                    continue;
                }
                // Neighbours: (direction bit, controls).
                let mut cands: Vec<(u8, Controls)> = Vec::new();
                let in_bit_alpha = |from: usize| {
                    // Towards α = 0 is "inward".
                    let toward_zero = (from as isize - zero_row as isize).abs()
                        < (ia as isize - zero_row as isize).abs();
                    if toward_zero {
                        FROM_ALPHA_IN
                    } else {
                        FROM_ALPHA_OUT
                    }
                };
                let beta_in = if j > 0 {
                    half[ia][j - 1].controls().copied()
                } else {
                    column[ia].0.controls().map(|c| switch_side(c, active))
                };
                if let Some(c) = beta_in {
                    cands.push((FROM_BETA_IN, c));
                }
                if j + 1 < nb {
                    if let Some(c) = half[ia][j + 1].controls() {
                        cands.push((FROM_BETA_OUT, *c));
                    }
                }
                for nbr in [ia.wrapping_sub(1), ia + 1] {
                    if nbr < na {
                        if let Some(c) = half[nbr][j].controls() {
                            cands.push((in_bit_alpha(nbr), *c));
                        }
                    }
                }
                let (a, b) = (e.point.alpha, e.point.beta);
                let mut tried = e.tried;
                let mut found = None;
                for (bit, c) in cands {
                    if tried & bit != 0 {
                        continue;
                    }
                    tried |= bit;
                    if let Ok(t) = ctx.solve(a, b, &c, &mut TrimCache::default()) {
                        found = Some(t);
                        break;
                    }
                }
                let e = &mut half[ia][j];
                e.tried = tried;
                if let Some(t) = found {
                    *e = Entry::new(a, b, Ok(t), tried);
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
}

/// Repair the β = 0 column from its feasible neighbours: along α, then the
/// first β > 0 point, then the first β < 0 point (switched to the β ≥ 0
/// wing), until nothing changes.
fn repair_column(ctx: &Ctx<'_>, column: &mut [(Entry, TrimCache)], halves: &[Vec<Vec<Entry>>; 2]) {
    let na = column.len();
    let active = ctx.config.active_wing(0.0);
    // Sources already tried, per point: bit 0/1 the α neighbours, 2/3 the
    // β halves.
    let mut tried = vec![0u8; na];
    for _pass in 0..16 {
        let mut changed = false;
        for ia in 0..na {
            let e = &column[ia].0;
            if e.trim.is_some() || e.point.status == PointStatus::Invalid {
                continue;
            }
            let mut cands: Vec<(u8, Controls)> = Vec::new();
            for (bit, nbr) in [(1u8, ia.wrapping_sub(1)), (2, ia + 1)] {
                if let Some(c) = column.get(nbr).and_then(|c| c.0.controls()) {
                    cands.push((bit, *c));
                }
            }
            for (bit, h) in [4u8, 8].into_iter().zip(halves) {
                if let Some(c) = h.get(ia).and_then(|r| r.first()).and_then(|e| e.controls()) {
                    cands.push((bit, switch_side(c, active)));
                }
            }
            let a = e.point.alpha;
            let mut found = None;
            for (bit, c) in cands {
                if tried[ia] & bit != 0 {
                    continue;
                }
                tried[ia] |= bit;
                if let Ok(t) = ctx.solve(a, 0.0, &c, &mut TrimCache::default()) {
                    found = Some(t);
                    break;
                }
            }
            if let Some(t) = found {
                column[ia].0 = Entry::new(a, 0.0, Ok(t), column[ia].0.tried);
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

/// Run `tasks` on up to `threads` scoped worker threads; results in task order.
fn run_parallel<T: Send, R: Send>(
    threads: usize,
    tasks: Vec<T>,
    f: impl Fn(T) -> R + Sync,
) -> Vec<R> {
    let n = tasks.len();
    let slots: Vec<Mutex<Option<T>>> = tasks.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let work = || loop {
        let k = next.fetch_add(1, Ordering::Relaxed);
        if k >= n {
            break;
        }
        let t = slots[k]
            .lock()
            .expect("task slot")
            .take()
            .expect("task once");
        let r = f(t);
        *results[k].lock().expect("result slot") = Some(r);
    };
    let workers = threads.clamp(1, n.max(1));
    if workers <= 1 {
        work();
    } else {
        std::thread::scope(|s| {
            for _ in 0..workers {
                s.spawn(work);
            }
        });
    }
    results
        .into_iter()
        .map(|m| m.into_inner().expect("result").expect("every task ran"))
        .collect()
}

fn thread_count(settings: &MapSettings) -> usize {
    if settings.threads > 0 {
        settings.threads
    } else {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    }
}

/// Map the two-angle trim space over `spec`'s (α, β) grid by natural
/// continuation from the level trim at (0, 0) (see the module docs). With a
/// non-zero roll the seed is continued from (0, 0, 0) to (0, 0, roll); if
/// that seed cannot be trimmed (e.g. sweep control cannot hold a banked
/// wings-level state at α = 0), its error is returned.
/// `progress(done, total)` is called from the worker threads as grid points
/// are finished.
pub fn map_trim_space(
    model: &Model,
    spec: &GridSpec,
    settings: &MapSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<TrimSpaceMap, TrimError> {
    let alphas = sorted_axis(&spec.alphas, "alphas")?;
    let betas = sorted_axis(&spec.betas, "betas")?;
    let ctx = Ctx {
        model,
        config: spec.config,
        speed: spec.speed,
        roll: spec.roll,
        settings: *settings,
    };
    ctx.target(0.0, 0.0).validate()?;
    if !(settings.max_step.is_finite() && settings.max_step > 0.0) {
        return Err(TrimError::InvalidTarget {
            field: "max_step",
            value: settings.max_step,
            problem: "continuation step must be finite and > 0",
        });
    }
    let (na, nb) = (alphas.len(), betas.len());
    let total = na * nb;
    let counter = AtomicUsize::new(0);
    let done = |k: usize| {
        let d = counter.fetch_add(k, Ordering::Relaxed) + k;
        progress(d.min(total), total);
    };
    let threads = thread_count(settings);

    // Origin (with the target roll), and its Jacobian cache.
    let mut origin = origin_trim(model, spec.speed, &spec.config, &settings.newton)?;
    if spec.roll != 0.0 {
        origin = continue_two_angle(
            model,
            &origin,
            &ctx.target(0.0, 0.0),
            &spec.config,
            &settings.cold(5),
        )?
        .into_result()?;
    }
    let mut origin_cache = TrimCache::default();
    let origin = ctx
        .solve(0.0, 0.0, &origin.controls, &mut origin_cache)
        .unwrap_or(origin);

    // 1. The β = 0 column, up and down from α = 0.
    let up: Vec<usize> = (0..na).filter(|&i| alphas[i] >= 0.0).collect();
    let down: Vec<usize> = (0..na).rev().filter(|&i| alphas[i] < 0.0).collect();
    let zero_in_betas = betas.iter().position(|&b| b == 0.0);
    let col_parts = run_parallel(threads, vec![up.clone(), down.clone()], |idx| {
        let a: Vec<f64> = idx.iter().map(|&i| alphas[i]).collect();
        let r = column_sweep(&ctx, &origin, &origin_cache, &a);
        if zero_in_betas.is_some() {
            done(r.len());
        }
        r
    });
    let mut column: Vec<Option<(Entry, TrimCache)>> = vec![None; na];
    for (idx, part) in [&up, &down].into_iter().zip(col_parts) {
        for (&i, e) in idx.iter().zip(part) {
            column[i] = Some(e);
        }
    }
    let mut column: Vec<(Entry, TrimCache)> = column
        .into_iter()
        .map(|c| c.expect("every α on the column"))
        .collect();

    // 2. Quadrants.
    let pos: Vec<usize> = (0..nb).filter(|&j| betas[j] > 0.0).collect();
    let neg: Vec<usize> = (0..nb).rev().filter(|&j| betas[j] < 0.0).collect();
    let mut tasks = Vec::new();
    for rows in [&up, &down] {
        for cols in [&pos, &neg] {
            if !rows.is_empty() && !cols.is_empty() {
                tasks.push((rows.clone(), cols.clone()));
            }
        }
    }
    let quads = run_parallel(threads, tasks.clone(), |(rows, cols)| {
        let b: Vec<f64> = cols.iter().map(|&j| betas[j]).collect();
        quadrant_sweep(&ctx, &column, &rows, &alphas, &b, &done)
    });

    // Assemble the halves: half[ia][k] for the k-th β outward.
    let mut halves: [Vec<Vec<Entry>>; 2] = [Vec::new(), Vec::new()];
    for (h, cols) in [&pos, &neg].into_iter().enumerate() {
        if cols.is_empty() {
            continue;
        }
        let mut grid: Vec<Option<Vec<Entry>>> = vec![None; na];
        for ((rows, c), q) in tasks.iter().zip(&quads) {
            if c != cols {
                continue;
            }
            for (&ia, row) in rows.iter().zip(q) {
                grid[ia] = Some(row.clone());
            }
        }
        halves[h] = grid
            .into_iter()
            .map(|r| r.expect("every row mapped"))
            .collect();
    }

    // 3. Repair, one β half per thread.
    let zero_row = up.first().copied().unwrap_or(na.saturating_sub(1));
    if settings.repair {
        let hs: Vec<Vec<Vec<Entry>>> = halves.into_iter().collect();
        let repaired = run_parallel(threads, hs, |mut h| {
            repair_half(&ctx, &column, &mut h, zero_row);
            h
        });
        let mut it = repaired.into_iter();
        halves = [it.next().unwrap_or_default(), it.next().unwrap_or_default()];
        repair_column(&ctx, &mut column, &halves);
    }

    // Assemble the grid.
    let blank = MapPoint::from_result(
        0.0,
        0.0,
        &Err(TrimError::NoConvergence {
            iterations: 0,
            residual_norm: f64::NAN,
        }),
    );
    let mut points = vec![blank; total];
    for ia in 0..na {
        if let Some(j0) = zero_in_betas {
            points[ia * nb + j0] = column[ia].0.point;
        }
        for (h, cols) in [&pos, &neg].into_iter().enumerate() {
            for (k, &j) in cols.iter().enumerate() {
                points[ia * nb + j] = halves[h][ia][k].point;
            }
        }
    }
    let limits = control_limits(model, spec.config.dof);
    let (branches, branch_stops) = if settings.branches {
        label_branches(&ctx, &alphas, &betas, &mut points, &limits, threads)
    } else {
        (0, Vec::new())
    };
    progress(total, total);
    Ok(TrimSpaceMap {
        spec: GridSpec {
            alphas,
            betas,
            ..spec.clone()
        },
        points,
        origin,
        limits,
        branches,
        branch_stops,
    })
}

/// Largest control difference between two trims relative to the control
/// ranges (the active wing of `b` is brought to `a`'s side first).
fn control_distance(a: &Controls, b: &Controls, limits: &[(&'static str, f64, f64); 6]) -> f64 {
    let b = switch_side(b, a.active);
    let (va, vb) = (control_values(a), control_values(&b));
    (0..6)
        .map(|k| (va[k] - vb[k]).abs() / (limits[k].2 - limits[k].1).max(1e-12))
        .fold(0.0, f64::max)
}

fn find(parent: &mut [usize], mut k: usize) -> usize {
    while parent[k] != k {
        parent[k] = parent[parent[k]];
        k = parent[k];
    }
    k
}

/// Where continuation from one feasible grid point towards an adjacent one on
/// another branch stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct BranchStop {
    /// Index of the starting point in [`TrimSpaceMap::points`].
    pub from: usize,
    /// Index of the neighbour.
    pub to: usize,
    /// The limiting control, `no_trim` (a fold: no trim with every control
    /// free) or `other_branch` (the path reaches the neighbour's target on a
    /// different solution).
    pub reason: &'static str,
}

/// Continue from grid point `from` to the target of grid point `to` in
/// steps of an eighth of the gap: `Ok(())` when it lands on `to`'s
/// solution, else why it stopped (see [`BranchStop::reason`]).
fn walk_between(
    ctx: &Ctx<'_>,
    pts: &[MapPoint],
    limits: &[(&'static str, f64, f64); 6],
    from: usize,
    to: usize,
) -> Result<(), &'static str> {
    let (f, t) = (&pts[from], &pts[to]);
    let (Some(cf), Some(ct)) = (f.controls, t.controls) else {
        return Err("invalid");
    };
    let start = TrimPoint {
        target: ctx.target(f.alpha, f.beta),
        controls: cf,
        residual_norm: f.residual_norm,
        iterations: 0,
        evaluations: 0,
    };
    let gap = (f.alpha - t.alpha).abs().max((f.beta - t.beta).abs());
    let cold = ColdSettings {
        max_step: (gap / 8.0).max(1e-6),
        ..ctx.settings.cold(3)
    };
    let target = ctx.target(t.alpha, t.beta);
    match continue_two_angle(ctx.model, &start, &target, &ctx.config, &cold) {
        Ok(o) => match o.stop {
            None if control_distance(&ct, &o.last.controls, limits) < 1e-5 => Ok(()),
            None => Err("other_branch"),
            Some(e) => Err(MapPoint::from_result(t.alpha, t.beta, &Err(e)).limit_label()),
        },
        Err(_) => Err("invalid"),
    }
}

/// Label the trim branches of the feasible points (see
/// [`MapSettings::branches`]); returns the number of branches and where the
/// continuation between adjacent points of different branches stops.
fn label_branches(
    ctx: &Ctx<'_>,
    alphas: &[f64],
    betas: &[f64],
    points: &mut [MapPoint],
    limits: &[(&'static str, f64, f64); 6],
    threads: usize,
) -> (usize, Vec<BranchStop>) {
    let (na, nb) = (alphas.len(), betas.len());
    let mut parent: Vec<usize> = (0..points.len()).collect();
    // A smooth step changes a control by about its range per rad at most
    // (measured: ≲ 0.8/rad); allow twice that per grid step.
    let step = |a: &[f64], i: usize| {
        let lo = if i > 0 { a[i] - a[i - 1] } else { 0.0 };
        let hi = if i + 1 < a.len() {
            a[i + 1] - a[i]
        } else {
            0.0
        };
        lo.max(hi)
    };
    let mut suspicious: Vec<(usize, usize)> = Vec::new();
    for ia in 0..na {
        for ib in 0..nb {
            let k = ia * nb + ib;
            let Some(ck) = points[k].controls else {
                continue;
            };
            for (ja, jb, h) in [
                (ia + 1, ib, step(alphas, ia)),
                (ia, ib + 1, step(betas, ib)),
            ] {
                if ja >= na || jb >= nb {
                    continue;
                }
                let q = ja * nb + jb;
                let Some(cq) = points[q].controls else {
                    continue;
                };
                if control_distance(&ck, &cq, limits) <= (2.0 * h).max(0.01) {
                    let (rk, rq) = (find(&mut parent, k), find(&mut parent, q));
                    parent[rk] = rq;
                } else {
                    suspicious.push((k, q));
                }
            }
        }
    }
    // Verify the suspicious edges on the rim of the origin's branch by fine
    // continuation (from the branch outward first), growing the branch until
    // no rim edge is left; other branches are joined by smooth edges only.
    let i0 = nearest_index(alphas, 0.0);
    let j0 = nearest_index(betas, 0.0);
    let origin = i0 * nb + j0;
    let mut stops = Vec::new();
    let mut done = vec![false; suspicious.len()];
    let mut growing = points[origin].feasible;
    while growing {
        let root = find(&mut parent, origin);
        let mut todo: Vec<(usize, usize, usize)> = Vec::new(); // (edge, from, to)
        for (e, &(k, q)) in suspicious.iter().enumerate() {
            if done[e] {
                continue;
            }
            let (rk, rq) = (find(&mut parent, k), find(&mut parent, q));
            match (rk == root, rq == root) {
                (true, true) => done[e] = true,
                (true, false) => todo.push((e, k, q)),
                (false, true) => todo.push((e, q, k)),
                _ => {}
            }
        }
        if todo.is_empty() {
            growing = false;
            continue;
        }
        let pts: &[MapPoint] = points;
        let chunks: Vec<Vec<(usize, usize, usize)>> = {
            let per = todo.len().div_ceil(threads.max(1)).max(1);
            todo.chunks(per).map(|c| c.to_vec()).collect()
        };
        // Each direction: Ok(()) joined, Err(label) where the path from
        // `from` stopped (a control, `no_trim`, or `other_branch` when it
        // reached the target on a different solution).
        let checked = run_parallel(threads, chunks, |edges| {
            edges
                .into_iter()
                .map(|(e, from, to)| {
                    let forward = walk_between(ctx, pts, limits, from, to);
                    let backward = match forward {
                        Ok(()) => Ok(()),
                        Err(_) => walk_between(ctx, pts, limits, to, from),
                    };
                    (e, from, to, forward, backward)
                })
                .collect::<Vec<_>>()
        });
        for (e, from, to, fw, bw) in checked.into_iter().flatten() {
            done[e] = true;
            if fw.is_ok() || bw.is_ok() {
                let (rk, rq) = (find(&mut parent, from), find(&mut parent, to));
                parent[rk] = rq;
            } else {
                for (f, t, r) in [(from, to, fw), (to, from, bw)] {
                    if let Err(reason) = r {
                        stops.push(BranchStop {
                            from: f,
                            to: t,
                            reason,
                        });
                    }
                }
            }
        }
    }
    // Number the components: the origin's first, then by size.
    let origin_root = points[origin].feasible.then(|| find(&mut parent, origin));
    let n = points.len();
    let mut size = vec![0usize; n];
    for (k, p) in points.iter().enumerate() {
        if p.feasible {
            size[find(&mut parent, k)] += 1;
        }
    }
    let mut roots: Vec<usize> = (0..n).filter(|&r| size[r] > 0).collect();
    roots.sort_by(|&a, &b| {
        let (oa, ob) = (Some(a) == origin_root, Some(b) == origin_root);
        ob.cmp(&oa).then(size[b].cmp(&size[a])).then(a.cmp(&b))
    });
    let mut id = vec![usize::MAX; n];
    for (i, &r) in roots.iter().enumerate() {
        // Without a feasible origin point there is no branch 0.
        id[r] = if origin_root.is_some() { i } else { i + 1 };
    }
    for (k, p) in points.iter_mut().enumerate() {
        if p.feasible {
            p.branch = Some(id[find(&mut parent, k)]);
        }
    }
    (roots.len(), stops)
}

/// Outermost feasible β of one α row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RowBounds {
    /// Angle of attack of the row, rad.
    pub alpha: f64,
    /// Smallest feasible β, rad (`None`: no feasible point in the row).
    pub beta_min: Option<f64>,
    /// Largest feasible β, rad.
    pub beta_max: Option<f64>,
}

/// Outermost feasible α of one β column.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ColumnBounds {
    /// Sideslip of the column, rad.
    pub beta: f64,
    /// Smallest feasible α, rad.
    pub alpha_min: Option<f64>,
    /// Largest feasible α, rad.
    pub alpha_max: Option<f64>,
}

/// The boundary of the feasible region.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Boundary {
    /// Per α row, ascending α.
    pub rows: Vec<RowBounds>,
    /// Per β column, ascending β.
    pub columns: Vec<ColumnBounds>,
    /// A closed outline `(β, α)` in rad: up the β-max side of the rows, back
    /// down the β-min side (exact where every row's feasible set is one
    /// interval).
    pub polygon: Vec<(f64, f64)>,
}

/// How often a control bounds the trim space.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LimitCount {
    /// Control name, `no_trim` (no trim with every control free: past a
    /// fold of the branch) or `other_branch` (a trim exists there, but on a
    /// branch not continuously connected to this region).
    pub control: String,
    /// Number of points.
    pub count: usize,
}

/// Which feasible points a summary or boundary covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    /// Every feasible point, any branch.
    AllFeasible,
    /// The branch connected to level flight at the origin.
    OriginBranch,
}

/// Extents of one region of a map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionExtents {
    /// The region.
    pub region: Region,
    /// Points in the region.
    pub points: usize,
    /// Fraction of the grid points in the region.
    pub fraction: f64,
    /// Area of the region (sum of its cells' areas), rad².
    pub area_rad2: f64,
    /// Largest α in the β = 0 column, rad.
    pub alpha_max_at_beta0: Option<f64>,
    /// Smallest α in the β = 0 column, rad.
    pub alpha_min_at_beta0: Option<f64>,
    /// Largest |β| in the α = 0 row, rad.
    pub beta_abs_max_at_alpha0: Option<f64>,
    /// Largest |β| anywhere, rad.
    pub beta_abs_max: Option<f64>,
    /// Largest α anywhere, rad.
    pub alpha_max: Option<f64>,
    /// Smallest α anywhere, rad.
    pub alpha_min: Option<f64>,
    /// What stops the region at its edge: over the grid points outside it
    /// with a 4-neighbour inside, the limiting control (most frequent
    /// first).
    pub edge_limits: Vec<LimitCount>,
    /// Over the region's points with a 4-neighbour outside, the control
    /// closest to its limit (relative to its range), most frequent first.
    pub edge_nearest_limit: Vec<LimitCount>,
}

/// Summary of a trim-space map (`--json` friendly).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimSpaceExtents {
    /// Airspeed, m/s.
    pub speed: f64,
    /// Roll, rad.
    pub roll: f64,
    /// Morph configuration.
    pub config: MorphConfig,
    /// Grid size (α rows, β columns).
    pub grid: (usize, usize),
    /// All points.
    pub total_points: usize,
    /// The β of the column used for the "at β = 0" figures (the grid column
    /// nearest 0), rad.
    pub beta0_column: f64,
    /// The α of the row used for the "at α = 0" figures, rad.
    pub alpha0_row: f64,
    /// Every feasible point.
    pub all: RegionExtents,
    /// The branch connected to level flight (the paper's trim space).
    pub origin_branch: RegionExtents,
    /// Number of trim branches found.
    pub branches: usize,
    /// The limiting control over all infeasible points.
    pub all_limits: Vec<LimitCount>,
}

fn counts(labels: impl Iterator<Item = &'static str>) -> Vec<LimitCount> {
    let mut v: Vec<LimitCount> = Vec::new();
    for l in labels {
        match v.iter_mut().find(|c| c.control == l) {
            Some(c) => c.count += 1,
            None => v.push(LimitCount {
                control: l.to_string(),
                count: 1,
            }),
        }
    }
    v.sort_by(|a, b| b.count.cmp(&a.count).then(a.control.cmp(&b.control)));
    v
}

/// Cell widths around the centres `v` (midpoints; the end cells mirror).
fn cell_widths(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    if n == 1 {
        return vec![0.0];
    }
    (0..n)
        .map(|k| {
            let lo = if k == 0 {
                v[0]
            } else {
                0.5 * (v[k - 1] + v[k])
            };
            let hi = if k + 1 == n {
                v[n - 1]
            } else {
                0.5 * (v[k] + v[k + 1])
            };
            let pad = if k == 0 {
                0.5 * (v[1] - v[0])
            } else if k + 1 == n {
                0.5 * (v[n - 1] - v[n - 2])
            } else {
                0.0
            };
            hi - lo + pad
        })
        .collect()
}

fn nearest_index(v: &[f64], x: f64) -> usize {
    let mut best = 0;
    for (k, &y) in v.iter().enumerate() {
        if (y - x).abs() < (v[best] - x).abs() {
            best = k;
        }
    }
    best
}

fn fmin(v: impl Iterator<Item = f64>) -> Option<f64> {
    v.fold(None, |m, x| Some(m.map_or(x, |m: f64| m.min(x))))
}

fn fmax(v: impl Iterator<Item = f64>) -> Option<f64> {
    v.fold(None, |m, x| Some(m.map_or(x, |m: f64| m.max(x))))
}

impl TrimSpaceMap {
    /// Number of α rows and β columns.
    pub fn shape(&self) -> (usize, usize) {
        (self.spec.alphas.len(), self.spec.betas.len())
    }

    /// The point at α index `ia`, β index `ib`.
    pub fn at(&self, ia: usize, ib: usize) -> &MapPoint {
        &self.points[ia * self.spec.betas.len() + ib]
    }

    fn neighbours(&self, ia: usize, ib: usize) -> impl Iterator<Item = &MapPoint> + '_ {
        let (na, nb) = self.shape();
        [
            (ia.wrapping_sub(1), ib),
            (ia + 1, ib),
            (ia, ib.wrapping_sub(1)),
            (ia, ib + 1),
        ]
        .into_iter()
        .filter(move |&(i, j)| i < na && j < nb)
        .map(move |(i, j)| self.at(i, j))
    }

    fn in_region(&self, p: &MapPoint, region: Region) -> bool {
        match region {
            Region::AllFeasible => p.feasible,
            Region::OriginBranch => p.on_origin_branch(),
        }
    }

    /// Per-row and per-column outermost feasible points, and an outline.
    pub fn boundary(&self) -> Boundary {
        self.boundary_of(Region::AllFeasible)
    }

    /// As [`Self::boundary`], for one region.
    pub fn boundary_of(&self, region: Region) -> Boundary {
        let (na, nb) = self.shape();
        let (al, be) = (&self.spec.alphas, &self.spec.betas);
        let inside = |ia: usize, ib: usize| self.in_region(self.at(ia, ib), region);
        let rows: Vec<RowBounds> = (0..na)
            .map(|ia| {
                let f = (0..nb).filter(|&ib| inside(ia, ib));
                RowBounds {
                    alpha: al[ia],
                    beta_min: fmin(f.clone().map(|ib| be[ib])),
                    beta_max: fmax(f.map(|ib| be[ib])),
                }
            })
            .collect();
        let columns = (0..nb)
            .map(|ib| {
                let f = (0..na).filter(|&ia| inside(ia, ib));
                ColumnBounds {
                    beta: be[ib],
                    alpha_min: fmin(f.clone().map(|ia| al[ia])),
                    alpha_max: fmax(f.map(|ia| al[ia])),
                }
            })
            .collect();
        let mut polygon: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| r.beta_max.map(|b| (b, r.alpha)))
            .collect();
        polygon.extend(
            rows.iter()
                .rev()
                .filter_map(|r| r.beta_min.map(|b| (b, r.alpha))),
        );
        if let Some(&p) = polygon.first() {
            polygon.push(p);
        }
        Boundary {
            rows,
            columns,
            polygon,
        }
    }

    /// Extents of one region.
    pub fn region_extents(&self, region: Region) -> RegionExtents {
        let (na, nb) = self.shape();
        let (al, be) = (&self.spec.alphas, &self.spec.betas);
        let j0 = nearest_index(be, 0.0);
        let i0 = nearest_index(al, 0.0);
        let inside = |p: &MapPoint| self.in_region(p, region);
        let members = || self.points.iter().filter(|p| inside(p));
        let (wa, wb) = (cell_widths(al), cell_widths(be));
        let mut area = 0.0;
        let mut edge = Vec::new();
        let mut edge_near = Vec::new();
        for (ia, &wia) in wa.iter().enumerate() {
            for (ib, &wib) in wb.iter().enumerate() {
                let p = self.at(ia, ib);
                if inside(p) {
                    area += wia * wib;
                    if self.neighbours(ia, ib).any(|q| !inside(q)) {
                        edge_near.push(self.nearest_limit(p));
                    }
                } else if self.neighbours(ia, ib).any(inside) {
                    edge.push(if p.feasible {
                        // What stops continuation from the region into it.
                        let k = ia * nb + ib;
                        self.branch_stops
                            .iter()
                            .find(|s| s.to == k && inside(&self.points[s.from]))
                            .map_or("other_branch", |s| s.reason)
                    } else {
                        p.limit_label()
                    });
                }
            }
        }
        let n = members().count();
        let col = || (0..na).filter(|&i| inside(self.at(i, j0))).map(|i| al[i]);
        RegionExtents {
            region,
            points: n,
            fraction: n as f64 / (na * nb) as f64,
            area_rad2: area,
            alpha_max_at_beta0: fmax(col()),
            alpha_min_at_beta0: fmin(col()),
            beta_abs_max_at_alpha0: fmax(
                (0..nb)
                    .filter(|&j| inside(self.at(i0, j)))
                    .map(|j| be[j].abs()),
            ),
            beta_abs_max: fmax(members().map(|p| p.beta.abs())),
            alpha_max: fmax(members().map(|p| p.alpha)),
            alpha_min: fmin(members().map(|p| p.alpha)),
            edge_limits: counts(edge.into_iter()),
            edge_nearest_limit: counts(edge_near.into_iter()),
        }
    }

    /// The summary: extents, area, and what bounds the space, for every
    /// feasible point and for the branch connected to level flight.
    pub fn extents(&self) -> TrimSpaceExtents {
        let (na, nb) = self.shape();
        let (al, be) = (&self.spec.alphas, &self.spec.betas);
        TrimSpaceExtents {
            speed: self.spec.speed,
            roll: self.spec.roll,
            config: self.spec.config,
            grid: (na, nb),
            total_points: na * nb,
            beta0_column: be[nearest_index(be, 0.0)],
            alpha0_row: al[nearest_index(al, 0.0)],
            all: self.region_extents(Region::AllFeasible),
            origin_branch: self.region_extents(Region::OriginBranch),
            branches: self.branches,
            all_limits: counts(
                self.points
                    .iter()
                    .filter(|p| !p.feasible)
                    .map(|p| p.limit_label()),
            ),
        }
    }

    /// The control of a feasible point closest to a limit (relative to its
    /// range).
    fn nearest_limit(&self, p: &MapPoint) -> &'static str {
        let Some(c) = p.controls else {
            return "none";
        };
        let v = control_values(&c);
        let mut best = ("none", f64::INFINITY);
        for (k, &(name, lo, hi)) in self.limits.iter().enumerate() {
            let span = (hi - lo).max(1e-12);
            let margin = ((v[k] - lo).min(hi - v[k])) / span;
            if margin < best.1 {
                best = (name, margin);
            }
        }
        best.0
    }

    /// Every point as CSV (header line first).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "alpha_rad,beta_rad,feasible,limiting_control,residual_norm,iterations,thrust_n,\
elevator_rad,rudder_rad,incidence_sym_rad,incidence_asym_rad,morph_rad,left_sweep_rad,\
left_dihedral_rad,left_incidence_rad,right_sweep_rad,right_dihedral_rad,right_incidence_rad,\
active_wing,status,branch\n",
        );
        for p in &self.points {
            let lim = p.limiting_control.unwrap_or("");
            s.push_str(&format!(
                "{},{},{},{},{:e},{},",
                p.alpha, p.beta, p.feasible, lim, p.residual_norm, p.iterations
            ));
            match &p.controls {
                Some(c) => {
                    let (l, r) = c.wing_angles();
                    s.push_str(&format!(
                        "{},{},{},{},{},{},{},{},{},{},{},{},{},",
                        c.thrust,
                        c.elevator,
                        c.rudder,
                        c.incidence_sym,
                        c.incidence_asym,
                        c.morph,
                        l[0],
                        l[1],
                        l[2],
                        r[0],
                        r[1],
                        r[2],
                        c.active.name()
                    ));
                }
                None => s.push_str(",,,,,,,,,,,,,"),
            }
            s.push_str(p.status.name());
            s.push(',');
            if let Some(b) = p.branch {
                s.push_str(&b.to_string());
            }
            s.push('\n');
        }
        s
    }

    fn describe(&self) -> String {
        let c = &self.spec.config;
        let side = c.side.name();
        let dof = match c.dof {
            MorphDof::Dihedral => "dihedral",
            MorphDof::Sweep => "sweep",
        };
        format!(
            "U = {} m/s, Γ = {} rad, {side} constraint, {dof} control",
            self.spec.speed, c.gamma
        )
    }

    /// Heatmaps over (β, α) in degrees like the paper's Fig. 5 — elevator,
    /// rudder, morph DOF, thrust, asymmetric and symmetric incidence, with
    /// infeasible cells grey — and a category map of the limiting control.
    /// Returns the files written (`trim_space_*.svg` in `dir`).
    pub fn write_plots(&self, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let (na, nb) = self.shape();
        let xs: Vec<f64> = self.spec.betas.iter().map(|b| b.to_degrees()).collect();
        let ys: Vec<f64> = self.spec.alphas.iter().map(|a| a.to_degrees()).collect();
        let desc = self.describe();
        let morph = match self.spec.config.dof {
            MorphDof::Dihedral => "active-wing dihedral",
            MorphDof::Sweep => "active-wing sweep",
        };
        type Field = fn(&Controls) -> f64;
        let fields: [(&str, &str, &str, Field); 6] = [
            ("elevator", "elevator", "elevator (deg)", |c| {
                c.elevator.to_degrees()
            }),
            ("rudder", "rudder", "rudder (deg)", |c| {
                c.rudder.to_degrees()
            }),
            ("morph", morph, "morph angle (deg)", |c| {
                c.morph.to_degrees()
            }),
            ("thrust", "thrust", "thrust (N)", |c| c.thrust),
            (
                "incidence_asym",
                "asymmetric incidence",
                "asymmetric incidence (deg)",
                |c| c.incidence_asym.to_degrees(),
            ),
            (
                "incidence_sym",
                "symmetric incidence",
                "symmetric incidence (deg)",
                |c| c.incidence_sym.to_degrees(),
            ),
        ];
        let mut written = Vec::new();
        for (file, what, bar, f) in fields {
            let values: Vec<Vec<Option<f64>>> = (0..na)
                .map(|ia| {
                    (0..nb)
                        .map(|ib| self.at(ia, ib).controls.map(|c| f(&c)))
                        .collect()
                })
                .collect();
            let path = dir.join(format!("trim_space_{file}.svg"));
            plot::write_heatmap(
                &path,
                &format!("Trim space: {what} ({desc})"),
                "sideslip β (deg)",
                "angle of attack α (deg)",
                &xs,
                &ys,
                &values,
                bar,
            )?;
            written.push(path);
        }
        // Limiting control: feasible (origin branch, other branch) first,
        // then the labels found.
        let label = |p: &MapPoint| match (p.feasible, p.branch) {
            (true, Some(0)) | (true, None) => "feasible",
            (true, Some(_)) => "feasible (other branch)",
            _ => p.limit_label(),
        };
        let mut names: Vec<&'static str> = vec!["feasible"];
        for p in &self.points {
            let l = label(p);
            if p.status != PointStatus::Invalid && !names.contains(&l) {
                names.push(l);
            }
        }
        let cats: Vec<Vec<Option<usize>>> = (0..na)
            .map(|ia| {
                (0..nb)
                    .map(|ib| {
                        let p = self.at(ia, ib);
                        if p.status == PointStatus::Invalid {
                            None
                        } else {
                            names.iter().position(|&n| n == label(p))
                        }
                    })
                    .collect()
            })
            .collect();
        let path = dir.join("trim_space_limiting_control.svg");
        plot::write_category_map(
            &path,
            &format!("Trim space: limiting control ({desc})"),
            "sideslip β (deg)",
            "angle of attack α (deg)",
            &xs,
            &ys,
            &cats,
            &names,
        )?;
        written.push(path);
        Ok(written)
    }
}

/// Trim-space extents at several airspeeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedSweep {
    /// One summary per airspeed, in the order given.
    pub extents: Vec<TrimSpaceExtents>,
    /// (max − min) / mean of the origin branch's area over the speeds (the
    /// paper: < 5 % from 25 to 50 m/s).
    pub area_variation: f64,
    /// The same for the area of every feasible point.
    pub area_variation_all: f64,
}

/// Map the trim space of `spec` at each airspeed in `speeds` and summarise
/// each map (the maps run one after another, each on all threads).
pub fn sweep_speeds(
    model: &Model,
    spec: &GridSpec,
    speeds: &[f64],
    settings: &MapSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SpeedSweep, TrimError> {
    let mut extents = Vec::with_capacity(speeds.len());
    let per = spec.alphas.len() * spec.betas.len();
    for (k, &u) in speeds.iter().enumerate() {
        let s = GridSpec {
            speed: u,
            ..spec.clone()
        };
        let off = k * per;
        let total = per * speeds.len();
        let m = map_trim_space(model, &s, settings, &|d, _| progress(off + d, total))?;
        extents.push(m.extents());
    }
    let variation = |areas: Vec<f64>| {
        if areas.is_empty() {
            return 0.0;
        }
        let mean = areas.iter().sum::<f64>() / areas.len() as f64;
        let lo = areas.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = areas.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if mean > 0.0 {
            (hi - lo) / mean
        } else {
            0.0
        }
    };
    let area_variation = variation(extents.iter().map(|e| e.origin_branch.area_rad2).collect());
    let area_variation_all = variation(extents.iter().map(|e| e.all.area_rad2).collect());
    Ok(SpeedSweep {
        extents,
        area_variation,
        area_variation_all,
    })
}

/// One α of the pitch-plane map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchPoint {
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Trimmed within the control limits.
    pub feasible: bool,
    /// Detailed status.
    pub status: PointStatus,
    /// Thrust, elevator, symmetric incidence (feasible points only).
    pub controls: Option<Controls>,
    /// The control at its limit (`Limited` points only).
    pub limiting_control: Option<&'static str>,
    /// ‖residual‖₂.
    pub residual_norm: f64,
    /// Newton iterations (0 when not reported).
    pub iterations: usize,
}

/// The pitch-plane trim space (Fig. 4).
#[derive(Debug, Clone, PartialEq)]
pub struct PitchPlaneMap {
    /// Airspeed, m/s.
    pub speed: f64,
    /// Symmetric dihedral of both wings, rad.
    pub gamma: f64,
    /// Points in ascending α.
    pub points: Vec<PitchPoint>,
    /// Limits of thrust, elevator and symmetric incidence.
    pub limits: [(&'static str, f64, f64); 3],
}

/// Summary of a pitch-plane map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PitchPlaneExtents {
    /// Airspeed, m/s.
    pub speed: f64,
    /// Dihedral, rad.
    pub gamma: f64,
    /// Largest α reached by continuation from α = 0 without a gap, rad.
    pub alpha_max: Option<f64>,
    /// Smallest such α, rad.
    pub alpha_min: Option<f64>,
    /// What stops the space above `alpha_max` (a control or `no_trim`).
    pub upper_limit: Option<String>,
    /// What stops it below `alpha_min`.
    pub lower_limit: Option<String>,
}

/// Map the pitch-plane trim space over `alphas` at `speed` with both wings
/// at dihedral `gamma`: continuation outward from level trim at α = 0 (grid
/// gaps larger than `settings.max_step` are sub-stepped); past the edge the
/// remaining points are tried from the last feasible solution.
pub fn map_pitch_plane(
    model: &Model,
    speed: f64,
    alphas: &[f64],
    gamma: f64,
    settings: &MapSettings,
) -> Result<PitchPlaneMap, TrimError> {
    let alphas = sorted_axis(alphas, "alphas")?;
    let level = level_trim(model, speed, gamma, &settings.newton)?;
    let cold = settings.cold(5);
    let up: Vec<usize> = (0..alphas.len()).filter(|&i| alphas[i] >= 0.0).collect();
    let down: Vec<usize> = (0..alphas.len())
        .rev()
        .filter(|&i| alphas[i] < 0.0)
        .collect();
    let mut points: Vec<Option<PitchPoint>> = vec![None; alphas.len()];
    for dir in [up, down] {
        let mut last = level;
        let mut last_ok = true;
        for i in dir {
            let a = alphas[i];
            let r = if last_ok {
                continue_pitch_plane(model, &last, a, &cold).and_then(|o| o.into_result())
            } else {
                trim_pitch_plane(
                    model,
                    speed,
                    a,
                    gamma,
                    Some(&last.controls),
                    &settings.newton,
                )
            };
            let m = MapPoint::from_result(a, 0.0, &r);
            if let Ok(p) = r {
                last = p;
                last_ok = true;
            } else {
                last_ok = false;
            }
            points[i] = Some(PitchPoint {
                alpha: a,
                feasible: m.feasible,
                status: m.status,
                controls: m.controls,
                limiting_control: m.limiting_control,
                residual_norm: m.residual_norm,
                iterations: m.iterations,
            });
        }
    }
    let l = control_limits(model, MorphDof::Dihedral);
    Ok(PitchPlaneMap {
        speed,
        gamma,
        points: points.into_iter().map(|p| p.expect("every α")).collect(),
        limits: [l[0], l[1], l[3]],
    })
}

impl PitchPlaneMap {
    /// The contiguous feasible range around α = 0 and what ends it.
    pub fn extents(&self) -> PitchPlaneExtents {
        let n = self.points.len();
        let i0 = nearest_index(
            &self.points.iter().map(|p| p.alpha).collect::<Vec<_>>(),
            0.0,
        );
        let label = |p: &PitchPoint| match p.status {
            PointStatus::Limited => p.limiting_control.unwrap_or("limited").to_string(),
            s => s.name().to_string(),
        };
        let (mut alpha_max, mut alpha_min, mut upper, mut lower) = (None, None, None, None);
        if n > 0 && self.points[i0].feasible {
            let mut i = i0;
            while i + 1 < n && self.points[i + 1].feasible {
                i += 1;
            }
            alpha_max = Some(self.points[i].alpha);
            upper = self.points.get(i + 1).map(label);
            let mut k = i0;
            while k > 0 && self.points[k - 1].feasible {
                k -= 1;
            }
            alpha_min = Some(self.points[k].alpha);
            lower = if k > 0 {
                Some(label(&self.points[k - 1]))
            } else {
                None
            };
        }
        PitchPlaneExtents {
            speed: self.speed,
            gamma: self.gamma,
            alpha_max,
            alpha_min,
            upper_limit: upper,
            lower_limit: lower,
        }
    }

    /// Every point as CSV (header line first).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "alpha_rad,feasible,limiting_control,residual_norm,iterations,thrust_n,elevator_rad,incidence_sym_rad,status\n",
        );
        for p in &self.points {
            s.push_str(&format!(
                "{},{},{},{:e},{},",
                p.alpha,
                p.feasible,
                p.limiting_control.unwrap_or(""),
                p.residual_norm,
                p.iterations
            ));
            match &p.controls {
                Some(c) => s.push_str(&format!("{},{},{},", c.thrust, c.elevator, c.incidence_sym)),
                None => s.push_str(",,,"),
            }
            s.push_str(p.status.name());
            s.push('\n');
        }
        s
    }

    /// Fig. 4: thrust, symmetric incidence and elevator against α (deg),
    /// with the control limits as dashed lines; infeasible α break the lines.
    pub fn write_plot(&self, path: &Path) -> Result<(), PlotError> {
        let x: Vec<f64> = self.points.iter().map(|p| p.alpha.to_degrees()).collect();
        let y = |f: fn(&Controls) -> f64| -> Vec<f64> {
            self.points
                .iter()
                .map(|p| p.controls.map_or(f64::NAN, |c| f(&c)))
                .collect()
        };
        let lim = |k: usize, scale: f64| {
            let (_, lo, hi) = self.limits[k];
            vec![
                RefLine::new(lo * scale, "limit"),
                RefLine::new(hi * scale, "limit"),
            ]
        };
        let deg = 180.0 / std::f64::consts::PI;
        let panels = [
            Panel {
                h_lines: lim(0, 1.0),
                ..Panel::new("thrust", "angle of attack α (deg)", "thrust (N)")
                    .with_series(Series::new("thrust", x.clone(), y(|c| c.thrust)))
            },
            Panel {
                h_lines: lim(2, deg),
                ..Panel::new(
                    "symmetric wing incidence",
                    "angle of attack α (deg)",
                    "incidence (deg)",
                )
                .with_series(Series::new(
                    "incidence",
                    x.clone(),
                    y(|c| c.incidence_sym.to_degrees()),
                ))
            },
            Panel {
                h_lines: lim(1, deg),
                ..Panel::new("elevator", "angle of attack α (deg)", "elevator (deg)").with_series(
                    Series::new("elevator", x.clone(), y(|c| c.elevator.to_degrees())),
                )
            },
        ];
        plot::write_panels(
            path,
            &format!(
                "Pitch-plane trim space, U = {} m/s, Γ = {} rad",
                self.speed, self.gamma
            ),
            &panels,
            3,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aircraft::Aircraft;
    use crate::trim::cold::{solve_cold, solve_cold_pitch_plane};
    use crate::trim::ConstraintSide;
    use std::sync::OnceLock;

    fn model() -> &'static Model {
        static M: OnceLock<Model> = OnceLock::new();
        M.get_or_init(|| Model::new(&Aircraft::default()).unwrap())
    }

    fn config(gamma: f64, side: ConstraintSide, dof: MorphDof) -> MorphConfig {
        MorphConfig { gamma, side, dof }
    }

    /// The test map: 25 m/s, Γ = 0, inboard, dihedral; α ∈ [−0.6, 0.6] and
    /// β ∈ [−0.5, 0.5] in 0.05 rad steps (β-symmetric grid).
    fn base_map() -> &'static TrimSpaceMap {
        static MAP: OnceLock<TrimSpaceMap> = OnceLock::new();
        MAP.get_or_init(|| {
            let cfg = config(0.0, ConstraintSide::Inboard, MorphDof::Dihedral);
            let spec = GridSpec::uniform((-0.6, 0.6), 25, (-0.5, 0.5), 21, 25.0, cfg);
            map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {}).unwrap()
        })
    }

    /// ‖(v̇, ω̇)‖ re-evaluated from the controls through `Model::rhs`, with
    /// the state built independently of the trim code.
    fn residual(m: &Model, speed: f64, alpha: f64, beta: f64, roll: f64, c: &Controls) -> f64 {
        crate::trim::check::residual(m, speed, alpha, beta, roll, c)
    }

    fn within_limits(map: &TrimSpaceMap, c: &Controls) -> bool {
        control_values(c)
            .iter()
            .zip(&map.limits)
            .all(|(v, (_, lo, hi))| *v >= lo - 1e-12 && *v <= hi + 1e-12)
    }

    #[test]
    fn every_feasible_point_is_a_trim_within_the_limits() {
        let map = base_map();
        let mut n = 0;
        for p in map.points.iter().filter(|p| p.feasible) {
            let c = p.controls.expect("feasible points carry controls");
            let r = residual(model(), 25.0, p.alpha, p.beta, 0.0, &c);
            assert!(r <= 1e-8, "({}, {}): residual {r:e}", p.alpha, p.beta);
            assert!(within_limits(map, &c), "({}, {}) {c:?}", p.alpha, p.beta);
            assert_eq!(c.active, map.spec.config.active_wing(p.beta));
            n += 1;
        }
        assert!(n > 50, "only {n} feasible points");
        for p in map.points.iter().filter(|p| !p.feasible) {
            assert!(p.controls.is_none() && p.branch.is_none());
        }
    }

    #[test]
    fn the_map_is_a_bounded_region_around_the_origin() {
        let map = base_map();
        let (na, nb) = map.shape();
        let i0 = nearest_index(&map.spec.alphas, 0.0);
        let j0 = nearest_index(&map.spec.betas, 0.0);
        assert_eq!(map.spec.alphas[i0], 0.0);
        assert_eq!(map.spec.betas[j0], 0.0);
        let o = map.at(i0, j0);
        assert!(o.feasible && o.on_origin_branch());
        // A neighbourhood of the origin is feasible, on the origin branch.
        for (di, dj) in [(-1, 0), (1, 0), (0, -1), (0, 1), (2, 2), (-2, -2)] {
            let p = map.at((i0 as isize + di) as usize, (j0 as isize + dj) as usize);
            assert!(p.on_origin_branch(), "{p:?}");
        }
        // Bounded: infeasible points on the grid edge, with named limits.
        let edge: Vec<&MapPoint> = (0..na)
            .flat_map(|i| [map.at(i, 0), map.at(i, nb - 1)])
            .chain((0..nb).flat_map(|j| [map.at(0, j), map.at(na - 1, j)]))
            .collect();
        let infeasible = edge.iter().filter(|p| !p.feasible).count();
        assert!(
            infeasible > edge.len() / 2,
            "{infeasible} of {}",
            edge.len()
        );
        let named = map
            .points
            .iter()
            .filter(|p| p.status == PointStatus::Limited)
            .filter(|p| {
                matches!(
                    p.limiting_control,
                    Some(
                        "thrust"
                            | "elevator"
                            | "rudder"
                            | "incidence_sym"
                            | "incidence_asym"
                            | "dihedral"
                    )
                )
            })
            .count();
        assert!(named > 20, "{named} named limits");
        let e = map.extents();
        let ob = &e.origin_branch;
        assert!(ob.points >= 20 && ob.points < na * nb / 2, "{ob:?}");
        assert!(ob.alpha_max.unwrap() > 0.1 && ob.alpha_max.unwrap() < 0.6);
        assert!(ob.alpha_min.unwrap() < -0.1 && ob.alpha_min.unwrap() > -0.6);
        assert!(ob.beta_abs_max.unwrap() > 0.1 && ob.beta_abs_max.unwrap() < 0.5);
        // The origin branch ends at negative α on the elevator limit.
        assert!(ob.edge_limits.iter().any(|l| l.control == "elevator"));
        // The boundary outline is closed and lies on the grid.
        let b = map.boundary_of(Region::OriginBranch);
        assert!(b.polygon.len() > 4);
        assert_eq!(b.polygon.first(), b.polygon.last());
        let row0 = b.rows[i0];
        assert!(row0.beta_min.unwrap() < 0.0 && row0.beta_max.unwrap() > 0.0);
        // The summary serializes (for --json).
        let j = serde_json::to_value(&e).unwrap();
        assert!(j["origin_branch"]["alpha_max"].is_number());
    }

    #[test]
    fn the_map_is_mirror_symmetric_in_sideslip() {
        let map = base_map();
        let (na, nb) = map.shape();
        let mut compared = 0;
        for ia in 0..na {
            for ib in 0..nb {
                let (p, q) = (map.at(ia, ib), map.at(ia, nb - 1 - ib));
                assert_eq!(p.beta, -q.beta);
                assert_eq!(p.feasible, q.feasible, "({}, ±{})", p.alpha, p.beta);
                assert_eq!(p.status, q.status, "({}, ±{})", p.alpha, p.beta);
                // (Other branches are numbered by size; mirror images tie.)
                let on = |p: &MapPoint| p.on_origin_branch();
                assert_eq!(on(p), on(q), "({}, ±{})", p.alpha, p.beta);
                let (Some(a), Some(b)) = (p.controls, q.controls) else {
                    continue;
                };
                if p.beta == 0.0 {
                    assert!(a.rudder.abs() < 1e-9 && a.incidence_asym.abs() < 1e-9);
                    continue;
                }
                assert_ne!(a.active, b.active);
                let tol = 1e-6;
                let close = |x: f64, y: f64| (x - y).abs() <= tol * (1.0 + x.abs());
                assert!(close(a.thrust, b.thrust), "{a:?} vs {b:?}");
                assert!(close(a.elevator, b.elevator), "{a:?} vs {b:?}");
                assert!(close(a.incidence_sym, b.incidence_sym), "{a:?} vs {b:?}");
                assert!(close(a.morph, b.morph), "{a:?} vs {b:?}");
                assert!(close(a.rudder, -b.rudder), "{a:?} vs {b:?}");
                assert!(close(a.incidence_asym, -b.incidence_asym), "{a:?} vs {b:?}");
                compared += 1;
            }
        }
        assert!(compared > 50);
    }

    #[test]
    fn continuation_and_cold_solves_agree_inside_the_space() {
        let map = base_map();
        let cfg = map.spec.config;
        let s = ColdSettings::default();
        let mut n = 0;
        for (a, b) in [
            (0.1, 0.1),
            (0.2, -0.2),
            (-0.1, 0.15),
            (0.0, 0.25),
            (0.15, -0.05),
        ] {
            let ia = nearest_index(&map.spec.alphas, a);
            let ib = nearest_index(&map.spec.betas, b);
            let p = map.at(ia, ib);
            assert!(p.on_origin_branch(), "({a}, {b}) {p:?}");
            let t = TrimTarget {
                speed: 25.0,
                alpha: p.alpha,
                beta: p.beta,
                roll: 0.0,
            };
            let cold = solve_cold(model(), &t, &cfg, &s).unwrap();
            let (c, m) = (cold.controls, p.controls.unwrap());
            assert_eq!(c.active, m.active);
            let d = control_values(&c)
                .iter()
                .zip(control_values(&m))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(d < 1e-6, "({a}, {b}): {c:?} vs {m:?}");
            assert!(residual(model(), 25.0, t.alpha, t.beta, 0.0, &c) <= 1e-8);
            n += 1;
        }
        assert_eq!(n, 5);
    }

    #[test]
    fn an_out_of_reach_target_names_the_limiting_control() {
        let cfg = config(0.0, ConstraintSide::Inboard, MorphDof::Dihedral);
        let s = ColdSettings::default();
        // Far nose-down: the elevator runs out (the paper's Fig. 4 bound).
        let t = TrimTarget::level(25.0, -0.5);
        match solve_cold(model(), &t, &cfg, &s) {
            Err(TrimError::OutsideTrimSpace {
                limiting_control,
                best,
                ..
            }) => {
                assert_eq!(limiting_control, "elevator");
                assert!(best.elevator.abs() > 0.86, "{best:?}");
            }
            other => panic!("expected OutsideTrimSpace, got {other:?}"),
        }
        // Far sideslip at moderate α: the rudder runs out.
        let t = TrimTarget {
            speed: 25.0,
            alpha: 0.1,
            beta: 0.45,
            roll: 0.0,
        };
        match solve_cold(model(), &t, &cfg, &s) {
            Err(TrimError::OutsideTrimSpace {
                limiting_control, ..
            }) => assert_eq!(limiting_control, "rudder"),
            other => panic!("expected OutsideTrimSpace, got {other:?}"),
        }
        // The pitch-plane variant says the same at α = −0.5.
        match solve_cold_pitch_plane(model(), 25.0, -0.5, 0.0, &s) {
            Err(TrimError::OutsideTrimSpace {
                limiting_control, ..
            }) => assert_eq!(limiting_control, "elevator"),
            other => panic!("expected OutsideTrimSpace, got {other:?}"),
        }
        // And the map agrees at those points.
        let map = base_map();
        let ia = nearest_index(&map.spec.alphas, -0.5);
        let p = map.at(ia, nearest_index(&map.spec.betas, 0.0));
        assert_eq!(p.limiting_control, Some("elevator"));
    }

    #[test]
    fn the_pitch_plane_map_follows_the_elevator_held_branch() {
        let alphas = linspace(-0.4, 0.4, 33);
        let pp = map_pitch_plane(model(), 25.0, &alphas, 0.0, &MapSettings::default()).unwrap();
        for p in pp.points.iter().filter(|p| p.feasible) {
            let c = p.controls.unwrap();
            assert!(residual(model(), 25.0, p.alpha, 0.0, 0.0, &c) <= 1e-8);
        }
        let e = pp.extents();
        // Level flight at α = 0, and a contiguous range around it that
        // ends at negative α on the elevator.
        assert!(e.alpha_max.unwrap() >= 0.2 && e.alpha_min.unwrap() <= -0.2);
        assert_eq!(e.lower_limit.as_deref(), Some("elevator"));
        // On the continued branch the tail lift is held by the elevator and
        // the wing angle of attack by the incidence: α + i stays near its
        // level value and thrust stays near the level-flight drag.
        let level = pp.points[16].controls.unwrap();
        assert_eq!(pp.points[16].alpha, 0.0);
        for p in pp
            .points
            .iter()
            .filter(|p| p.feasible && p.alpha.abs() <= 0.2)
        {
            let c = p.controls.unwrap();
            let wing = p.alpha + c.incidence_sym;
            assert!((wing - level.incidence_sym).abs() < 0.03, "{p:?}");
            assert!(c.thrust < 1.2 * level.thrust, "{p:?}");
        }
        let csv = pp.to_csv();
        assert_eq!(csv.lines().count(), 34);
    }

    #[test]
    fn csv_has_every_point_and_the_documented_columns() {
        let map = base_map();
        let csv = map.to_csv();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        for col in [
            "alpha_rad",
            "beta_rad",
            "feasible",
            "limiting_control",
            "residual_norm",
            "iterations",
            "thrust_n",
            "elevator_rad",
            "rudder_rad",
            "incidence_sym_rad",
            "incidence_asym_rad",
            "morph_rad",
            "left_dihedral_rad",
            "right_incidence_rad",
            "active_wing",
        ] {
            assert!(header.contains(&col), "{col}");
        }
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), map.points.len());
        assert!(rows.iter().all(|r| r.len() == header.len()));
    }

    #[test]
    fn plots_are_written() {
        let dir = std::env::temp_dir().join(format!("morphwing-space-{}", std::process::id()));
        let files = base_map().write_plots(&dir).unwrap();
        assert_eq!(files.len(), 7);
        for f in &files {
            let text = std::fs::read_to_string(f).unwrap();
            assert!(text.starts_with("<svg") || text.contains("<svg"), "{f:?}");
        }
        let pp = map_pitch_plane(
            model(),
            25.0,
            &linspace(-0.3, 0.3, 13),
            0.0,
            &MapSettings::default(),
        )
        .unwrap();
        let f = dir.join("pitch_plane.svg");
        pp.write_plot(&f).unwrap();
        assert!(std::fs::metadata(&f).unwrap().len() > 1000);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_grids_are_refused() {
        let cfg = MorphConfig::default();
        let mut spec = GridSpec::uniform((-0.1, 0.1), 3, (-0.1, 0.1), 3, 25.0, cfg);
        spec.betas.push(f64::NAN);
        let r = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {});
        assert!(matches!(
            r,
            Err(TrimError::InvalidTarget { field: "betas", .. })
        ));
        spec.betas.clear();
        let r = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {});
        assert!(matches!(r, Err(TrimError::InvalidTarget { .. })));
        let spec = GridSpec::uniform((-0.1, 0.1), 3, (-0.1, 0.1), 3, -5.0, cfg);
        let r = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {});
        assert!(matches!(
            r,
            Err(TrimError::InvalidTarget { field: "speed", .. })
        ));
        // A grid that reaches |α| ≥ 90° marks those points invalid.
        let spec = GridSpec::uniform((0.0, 1.6), 3, (0.0, 0.0), 1, 25.0, cfg);
        let m = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {}).unwrap();
        assert_eq!(m.points[2].status, PointStatus::Invalid);
    }

    #[test]
    fn progress_reaches_the_total() {
        let cfg = MorphConfig::default();
        let spec = GridSpec::uniform((-0.1, 0.1), 5, (-0.1, 0.1), 4, 25.0, cfg);
        let last = Mutex::new((0, 0));
        let m = map_trim_space(model(), &spec, &MapSettings::default(), &|d, t| {
            let mut l = last.lock().unwrap();
            assert!(d <= t);
            *l = (l.0.max(d), t);
        })
        .unwrap();
        assert_eq!(*last.lock().unwrap(), (20, 20));
        // No β = 0 column on this grid: every point still solved.
        assert!(m.points.iter().all(|p| p.feasible));
    }

    #[test]
    fn maps_with_roll_and_other_configurations_are_trims() {
        for (gamma, side, dof, roll) in [
            (0.3, ConstraintSide::Outboard, MorphDof::Dihedral, 0.1),
            (0.3, ConstraintSide::Inboard, MorphDof::Sweep, 0.0),
            (0.0, ConstraintSide::Inboard, MorphDof::Dihedral, -0.1),
        ] {
            let mut spec = GridSpec::uniform(
                (-0.2, 0.3),
                11,
                (-0.3, 0.3),
                13,
                30.0,
                config(gamma, side, dof),
            );
            spec.roll = roll;
            let map = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {})
                .unwrap_or_else(|e| panic!("{spec:?}: {e}"));
            assert!(map.origin.residual_norm <= 1e-8);
            assert_eq!(map.origin.target.roll, roll);
            let mut n = 0;
            for p in map.points.iter().filter(|p| p.feasible) {
                let c = p.controls.unwrap();
                let r = residual(model(), 30.0, p.alpha, p.beta, roll, &c);
                assert!(r <= 1e-8, "{spec:?} ({}, {}): {r:e}", p.alpha, p.beta);
                assert!(within_limits(&map, &c));
                n += 1;
            }
            assert!(n >= 5, "{spec:?}: {n} feasible");
            let e = map.extents();
            assert!(e.origin_branch.points >= 5, "{e:?}");
        }
    }
}
