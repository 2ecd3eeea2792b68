//! The holding map: fly a hold at every point of a trim-space map and record
//! which targets are held.
//!
//! Every feasible point of the level-flight branch (branch 0 of a
//! [`TrimSpaceMap`]) is flown as a mission: trimmed level flight at the
//! map's airspeed, bank (a map at a non-zero roll is one of coordinated
//! turns) and morph configuration, a C² step (1 s) at t = 2 s to the
//! point's (α, β), held to the end, through the full nonlinear model with
//! the guidance in the loop (and the feedback, unless turned off). A point
//! is *held* when over the judging window (the second half by default) the
//! α and β errors stay within their tolerances (default 0.5°), the roll
//! error within its tolerance (1°), and the flight does not depart (a target
//! held back at the trim-space edge shows as its error). The *interior* points are those whose four grid
//! neighbours are on the branch too (one grid step inside the edge); the
//! headline figure is the fraction of interior points held.

use std::path::Path;

use serde::Serialize;

use super::run::{run_many, MissionResult};
use super::spec::{FeedbackMode, MissionSpec};
use crate::trim::space::TrimSpaceMap;
use crate::trim::MorphDof;

/// How the holds are flown and judged.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldSettings {
    /// Flight time, s.
    pub duration: f64,
    /// Start of the judging window, s (it ends at `duration`).
    pub window_start: f64,
    /// α and β tolerance, rad.
    pub angle_tol: f64,
    /// |roll| tolerance, rad.
    pub roll_tol: f64,
    /// Feedback around the trim.
    pub feedback: FeedbackMode,
    /// Aircraft file of the map's model (None: built-in).
    pub aircraft: Option<std::path::PathBuf>,
    /// Worker threads.
    pub threads: usize,
    /// The feedback's stall protection, rad (`[run] stall_protect`; None:
    /// the default).
    pub stall_protect: Option<f64>,
    /// Spread gain redesigns over ticks (`[run] spread_design`; None: the
    /// default).
    pub spread_design: Option<bool>,
    /// Fail the active wing's morph channel (the map's DOF on the wing that
    /// moves at the point's trim) stuck at this time, s (a `[[fault]]` of
    /// kind `stuck`): the map of what the reconfiguration holds. None: no
    /// fault.
    pub stuck_morph_at: Option<f64>,
}

impl HoldSettings {
    /// `duration` s of flight judged over its second half, 0.5° in α and
    /// β, 1° in roll, with feedback.
    pub fn new(duration: f64) -> Self {
        Self {
            duration,
            window_start: 0.5 * duration,
            angle_tol: 0.5f64.to_radians(),
            roll_tol: 1.0f64.to_radians(),
            feedback: FeedbackMode::Lqr,
            aircraft: None,
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            stall_protect: None,
            spread_design: None,
            stuck_morph_at: None,
        }
    }
}

/// The outcome at one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldCell {
    /// Target α, rad.
    pub alpha: f64,
    /// Target β, rad.
    pub beta: f64,
    /// All four grid neighbours are on the level-flight branch.
    pub interior: bool,
    /// Held within the tolerances, no departure.
    pub held: bool,
    /// Departed (the reason), or the run's error.
    pub error: Option<String>,
    /// Max |α error| over the window, rad.
    pub alpha_err_max: f64,
    /// Max |β error| over the window, rad.
    pub beta_err_max: f64,
    /// Max |roll error| over the window (roll − the map's bank), rad.
    pub roll_err_max: f64,
    /// Fraction of ticks with the target clamped at the trim-space edge.
    pub clamped_fraction: f64,
    /// Not held, but clamped at the (reduced) trim-space edge with the
    /// limiting control reported for at least [`CLAMPED_HOLD`] of the
    /// flight, without a departure: a target outside what is left.
    pub clamped: bool,
}

/// Share of a flight's ticks a target not held must be clamped to count as
/// clamped at the edge ([`HoldCell::clamped`]).
pub const CLAMPED_HOLD: f64 = 0.5;

/// The holding map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldMap {
    /// Flight time, s.
    pub duration: f64,
    /// Judging window, s.
    pub window: [f64; 2],
    /// α/β tolerance, rad.
    pub angle_tol: f64,
    /// Roll tolerance, rad.
    pub roll_tol: f64,
    /// Feedback flown.
    pub feedback: FeedbackMode,
    /// Points flown (the level-flight branch).
    pub flown: usize,
    /// Interior points.
    pub interior: usize,
    /// Interior points held.
    pub interior_held: usize,
    /// `interior_held / interior`.
    pub interior_fraction: f64,
    /// Points of the branch held (interior or not).
    pub held: usize,
    /// Departures anywhere on the branch.
    pub departures: usize,
    /// Points not held but clamped at the edge ([`HoldCell::clamped`]).
    pub clamped: usize,
    /// Of these, interior points.
    pub interior_clamped: usize,
    /// The failed channel's stuck time, s ([`HoldSettings::stuck_morph_at`]).
    pub stuck_morph_at: Option<f64>,
    /// Every flown point.
    pub cells: Vec<HoldCell>,
    /// The grid axes (for the plot).
    #[serde(skip)]
    pub alphas: Vec<f64>,
    /// β axis.
    #[serde(skip)]
    pub betas: Vec<f64>,
}

/// The holding map's counts (in `trim-space --hold --json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HoldSummary {
    /// Interior points.
    pub interior: usize,
    /// Interior points held.
    pub interior_held: usize,
    /// `interior_held / interior`.
    pub interior_fraction: f64,
    /// Points flown (the level-flight branch).
    pub flown: usize,
    /// Points of the branch held.
    pub held: usize,
    /// Departures anywhere on the branch.
    pub departures: usize,
    /// Points not held but clamped at the edge.
    pub clamped: usize,
    /// Of these, interior points.
    pub interior_clamped: usize,
}

impl HoldMap {
    /// The counts.
    pub fn summary(&self) -> HoldSummary {
        HoldSummary {
            interior: self.interior,
            interior_held: self.interior_held,
            interior_fraction: self.interior_fraction,
            flown: self.flown,
            held: self.held,
            departures: self.departures,
            clamped: self.clamped,
            interior_clamped: self.interior_clamped,
        }
    }
}

fn spec_for(
    map: &TrimSpaceMap,
    s: &HoldSettings,
    alpha: f64,
    beta: f64,
    active: Option<crate::dynamics::Side>,
) -> Result<MissionSpec, String> {
    let c = map.spec.config;
    let aircraft = match &s.aircraft {
        Some(p) => {
            let abs = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
            format!("aircraft = {:?}\n", abs.display().to_string())
        }
        None => String::new(),
    };
    let text = format!(
        "name = \"hold_a{alpha:+.4}_b{beta:+.4}\"\n\
         [vehicle]\n{aircraft}speed = {speed:?}\ngamma = {gamma:?}\nroll = {roll:?}\n\
         constraint = \"{side}\"\nmorph = \"{dof}\"\n\
         [path]\nkind = \"step\"\nalpha1 = {alpha:?}\nbeta1 = {beta:?}\nat = 2.0\nramp = 1.0\n\
         [run]\nduration = {dur:?}\nmode = \"guidance\"\nfeedback = \"{fb}\"\n{extra}\
         [criteria]\nwindow = [{w0:?}, {dur:?}]\n\
         alpha_err_max = {tol:?}\nbeta_err_max = {tol:?}\nroll_err_max = {rtol:?}\n",
        speed = map.spec.speed,
        roll = map.spec.roll,
        gamma = c.gamma,
        side = c.side.name(),
        dof = match c.dof {
            MorphDof::Dihedral => "dihedral",
            MorphDof::Sweep => "sweep",
        },
        dur = s.duration,
        fb = match s.feedback {
            FeedbackMode::Lqr => "lqr",
            FeedbackMode::None => "none",
        },
        w0 = s.window_start,
        tol = s.angle_tol,
        rtol = s.roll_tol,
        extra = {
            let mut e = String::new();
            if let Some(a) = s.stall_protect {
                e += &format!("stall_protect = {a:?}\n");
            }
            if let Some(b) = s.spread_design {
                e += &format!("spread_design = {b}\n");
            }
            e
        },
    );
    let text = match (s.stuck_morph_at, active) {
        (Some(at), Some(side)) => format!(
            "{text}[[fault]]\nat = {at:?}\nchannel = \"{side}_{dof}\"\nkind = \"stuck\"\n",
            side = match side {
                crate::dynamics::Side::Left => "left",
                crate::dynamics::Side::Right => "right",
            },
            dof = match c.dof {
                MorphDof::Dihedral => "dihedral",
                MorphDof::Sweep => "sweep",
            },
        ),
        _ => text,
    };
    MissionSpec::from_toml_str(&text, "(holding map)").map_err(|e| e.to_string())
}

/// Fly the holds over `map`'s level-flight branch; `progress(done, total)`.
pub fn hold_map(
    map: &TrimSpaceMap,
    settings: &HoldSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<HoldMap, String> {
    if !(settings.duration.is_finite() && settings.duration > 4.0) {
        return Err(format!(
            "hold duration {} s: must be more than 4 s (the step is at 2–3 s)",
            settings.duration
        ));
    }
    if !(settings.window_start >= 3.0 && settings.window_start < settings.duration) {
        return Err(format!(
            "hold window start {} s: must be in [3, {}) s",
            settings.window_start, settings.duration
        ));
    }
    let alphas = map.spec.alphas.clone();
    let betas = map.spec.betas.clone();
    let (na, nb) = (alphas.len(), betas.len());
    let on_branch = |ia: usize, ib: usize| {
        map.points
            .get(ia * nb + ib)
            .is_some_and(|p| p.feasible && p.branch == Some(0))
    };
    let mut flown = Vec::new();
    for (ia, &alpha) in alphas.iter().enumerate() {
        for (ib, &beta) in betas.iter().enumerate() {
            if !on_branch(ia, ib) {
                continue;
            }
            let interior = ia > 0
                && ib > 0
                && ia + 1 < na
                && ib + 1 < nb
                && on_branch(ia - 1, ib)
                && on_branch(ia + 1, ib)
                && on_branch(ia, ib - 1)
                && on_branch(ia, ib + 1);
            let active = map
                .points
                .get(ia * nb + ib)
                .and_then(|p| p.controls)
                .map(|c| c.active);
            flown.push((alpha, beta, interior, active));
        }
    }
    let specs: Vec<MissionSpec> = flown
        .iter()
        .map(|&(a, b, _, side)| spec_for(map, settings, a, b, side))
        .collect::<Result<_, _>>()?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = specs.len();
    let results: Vec<MissionResult> = run_many(&specs, settings.threads, &|_| {
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d, total);
    });
    let cells: Vec<HoldCell> = flown
        .iter()
        .zip(&results)
        .map(|(&(alpha, beta, interior, _), r)| {
            let m = r.metrics.as_ref();
            let held = r.passed();
            let clamped_fraction = m.map_or(f64::NAN, |m| m.clamped_fraction);
            HoldCell {
                alpha,
                beta,
                interior,
                held,
                clamped: !held && r.error.is_none() && clamped_fraction >= CLAMPED_HOLD,
                error: r.error.clone(),
                alpha_err_max: m.map_or(f64::NAN, |m| m.alpha.max),
                beta_err_max: m.map_or(f64::NAN, |m| m.beta.max),
                roll_err_max: m.map_or(f64::NAN, |m| m.roll.max),
                clamped_fraction,
            }
        })
        .collect();
    let interior = cells.iter().filter(|c| c.interior).count();
    let interior_held = cells.iter().filter(|c| c.interior && c.held).count();
    Ok(HoldMap {
        duration: settings.duration,
        window: [settings.window_start, settings.duration],
        angle_tol: settings.angle_tol,
        roll_tol: settings.roll_tol,
        feedback: settings.feedback,
        flown: cells.len(),
        interior,
        interior_held,
        interior_fraction: if interior > 0 {
            interior_held as f64 / interior as f64
        } else {
            0.0
        },
        held: cells.iter().filter(|c| c.held).count(),
        clamped: cells.iter().filter(|c| c.clamped).count(),
        interior_clamped: cells.iter().filter(|c| c.interior && c.clamped).count(),
        stuck_morph_at: settings.stuck_morph_at,
        departures: cells
            .iter()
            .filter(|c| c.error.as_deref().is_some_and(|e| e.contains("departed")))
            .count(),
        cells,
        alphas,
        betas,
    })
}

impl HoldMap {
    /// CSV: one row per flown point (angles in rad).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "alpha_rad,beta_rad,interior,held,clamped,alpha_err_max_rad,beta_err_max_rad,roll_err_max_rad,clamped_fraction,error\n",
        );
        for c in &self.cells {
            s += &format!(
                "{:.6},{:.6},{},{},{},{:.6e},{:.6e},{:.6e},{:.4},{}\n",
                c.alpha,
                c.beta,
                u8::from(c.interior),
                u8::from(c.held),
                u8::from(c.clamped),
                c.alpha_err_max,
                c.beta_err_max,
                c.roll_err_max,
                c.clamped_fraction,
                c.error.as_deref().unwrap_or("").replace([',', '\n'], ";")
            );
        }
        s
    }

    /// The map as an SVG category plot (held / not held / departed, with
    /// the edge points apart), α up, β across, in degrees.
    pub fn write_plot(&self, path: &Path, title: &str) -> Result<(), crate::plot::PlotError> {
        let names = [
            "held (interior)",
            "not held (interior)",
            "departed",
            "held (edge)",
            "not held (edge)",
            "clamped at the edge, with the reason",
        ];
        let xs: Vec<f64> = self.betas.iter().map(|b| b.to_degrees()).collect();
        let ys: Vec<f64> = self.alphas.iter().map(|a| a.to_degrees()).collect();
        let mut cats = vec![vec![None; xs.len()]; ys.len()];
        for c in &self.cells {
            let ia = self.alphas.iter().position(|a| *a == c.alpha);
            let ib = self.betas.iter().position(|b| *b == c.beta);
            if let (Some(ia), Some(ib)) = (ia, ib) {
                let departed = c.error.as_deref().is_some_and(|e| e.contains("departed"));
                cats[ia][ib] = Some(match (departed, c.interior, c.held) {
                    (true, _, _) => 2,
                    _ if c.clamped => 5,
                    (false, true, true) => 0,
                    (false, true, false) => 1,
                    (false, false, true) => 3,
                    (false, false, false) => 4,
                });
            }
        }
        crate::plot::write_category_map(
            path,
            title,
            "sideslip β (deg)",
            "angle of attack α (deg)",
            &xs,
            &ys,
            &cats,
            &names,
        )
    }
}
