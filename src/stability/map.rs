//! Stability maps over the trim space: Dutch-roll damping (the paper's
//! Fig. 7A) and the yaw-perturbation deviations δψ, δφ (Eq. 7), computed in
//! parallel, with CSV and SVG writers.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::Serialize;

use super::linearize::linearize;
use super::modes::{identify_modes, Mode, ModeKind};
use super::perturb::{yaw_deviation, YawDeviation, YawPerturbation};
use crate::dynamics::Model;
use crate::plot::{write_heatmap, PlotError};
use crate::trim::TrimPoint;

/// One map point: (α, β) in rad and the trim there (`None`: infeasible).
pub type MapPoint = (f64, f64, Option<TrimPoint>);

/// Progress callback `(done, total)`, called from the worker threads.
pub type Progress<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// Dutch roll at one map point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DutchRollCell {
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Sideslip, rad.
    pub beta: f64,
    /// A trim exists here.
    pub feasible: bool,
    /// The oscillatory Dutch roll (ζ, ω_n, period, …), if identified.
    pub dutch_roll: Option<Mode>,
    /// All modes stable (feasible points with an eigen-decomposition).
    pub all_stable: Option<bool>,
    /// Labels of the unstable modes.
    pub unstable: Vec<ModeKind>,
    /// Why no modes (eigen-decomposition failure).
    pub error: Option<String>,
}

/// Yaw-perturbation deviations at one map point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviationCell {
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Sideslip, rad.
    pub beta: f64,
    /// The metrics (`None`: infeasible point).
    pub deviation: Option<YawDeviation>,
}

/// Map `f` over `items` on all available cores (std threads, work stealing
/// by an atomic index), reporting `(done, total)` after every item.
pub(crate) fn par_map<T: Sync, R: Send>(
    items: &[T],
    f: &(dyn Fn(&T) -> R + Sync),
    progress: Progress,
) -> Vec<R> {
    let n = items.len();
    let threads = std::thread::available_parallelism()
        .map_or(1, |k| k.get())
        .min(n)
        .max(1);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let mut slots: Vec<Option<R>> = (0..n).map(|_| None).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut local = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            break;
                        }
                        local.push((i, f(&items[i])));
                        progress(done.fetch_add(1, Ordering::Relaxed) + 1, n);
                    }
                    local
                })
            })
            .collect();
        for h in handles {
            match h.join() {
                Ok(v) => v.into_iter().for_each(|(i, r)| slots[i] = Some(r)),
                Err(e) => std::panic::resume_unwind(e),
            }
        }
    });
    slots.into_iter().flatten().collect()
}

/// The Dutch roll over a set of trim points.
pub fn dutch_roll_map(
    model: &Model,
    points: &[MapPoint],
    progress: Progress,
) -> Vec<DutchRollCell> {
    par_map(
        points,
        &|(alpha, beta, tp): &MapPoint| {
            let mut cell = DutchRollCell {
                alpha: *alpha,
                beta: *beta,
                feasible: tp.is_some(),
                dutch_roll: None,
                all_stable: None,
                unstable: Vec::new(),
                error: None,
            };
            if let Some(tp) = tp {
                match identify_modes(&linearize(model, tp)) {
                    Ok(ms) => {
                        cell.dutch_roll = ms.dutch_roll().cloned();
                        cell.all_stable = Some(ms.all_stable());
                        cell.unstable = ms
                            .modes
                            .iter()
                            .filter(|m| !m.stable)
                            .map(|m| m.kind)
                            .collect();
                    }
                    Err(e) => cell.error = Some(e.to_string()),
                }
            }
            cell
        },
        progress,
    )
}

/// The yaw-perturbation deviations over a set of trim points.
pub fn deviation_map(
    model: &Model,
    points: &[MapPoint],
    settings: &YawPerturbation,
    progress: Progress,
) -> Vec<DeviationCell> {
    par_map(
        points,
        &|(alpha, beta, tp): &MapPoint| DeviationCell {
            alpha: *alpha,
            beta: *beta,
            deviation: tp.as_ref().map(|tp| yaw_deviation(model, tp, settings)),
        },
        progress,
    )
}

fn opt(v: Option<f64>) -> String {
    v.filter(|v| v.is_finite())
        .map_or(String::new(), |v| format!("{v:.9}"))
}

/// CSV of a Dutch-roll map (one row per point; empty fields where there is
/// no value).
pub fn dutch_roll_csv(cells: &[DutchRollCell]) -> String {
    let mut s = String::from(
        "alpha_rad,beta_rad,alpha_deg,beta_deg,feasible,dr_zeta,dr_omega_n_radps,dr_period_s,\
         dr_re_per_s,dr_im_radps,dr_stable,dr_lateral_share,all_stable,unstable_modes\n",
    );
    for c in cells {
        let dr = c.dutch_roll.as_ref();
        let _ = writeln!(
            s,
            "{:.9},{:.9},{:.6},{:.6},{},{},{},{},{},{},{},{},{},{}",
            c.alpha,
            c.beta,
            c.alpha.to_degrees(),
            c.beta.to_degrees(),
            c.feasible,
            opt(dr.map(|m| m.zeta)),
            opt(dr.map(|m| m.omega_n)),
            opt(dr.and_then(|m| m.period_s)),
            opt(dr.map(|m| m.re)),
            opt(dr.map(|m| m.im)),
            dr.map_or(String::new(), |m| m.stable.to_string()),
            opt(dr.map(|m| m.lateral_share)),
            c.all_stable.map_or(String::new(), |b| b.to_string()),
            c.unstable
                .iter()
                .map(|k| k.name().replace(' ', "_"))
                .collect::<Vec<_>>()
                .join(";"),
        );
    }
    s
}

/// CSV of a deviation map.
pub fn deviation_csv(cells: &[DeviationCell]) -> String {
    let mut s = String::from(
        "alpha_rad,beta_rad,alpha_deg,beta_deg,feasible,delta_psi,delta_phi,psi_rel_rad,phi_rel_rad,\
         t_reached_s,diverged\n",
    );
    for c in cells {
        let d = c.deviation.as_ref();
        let _ = writeln!(
            s,
            "{:.9},{:.9},{:.6},{:.6},{},{},{},{},{},{},{}",
            c.alpha,
            c.beta,
            c.alpha.to_degrees(),
            c.beta.to_degrees(),
            d.is_some(),
            opt(d.map(|d| d.delta_psi)),
            opt(d.map(|d| d.delta_phi)),
            opt(d.map(|d| d.psi_rel_rad)),
            opt(d.map(|d| d.phi_rel_rad)),
            opt(d.map(|d| d.t_reached_s)),
            d.map_or(String::new(), |d| d.diverged.to_string()),
        );
    }
    s
}

/// Write [`dutch_roll_csv`] to a file.
pub fn write_dutch_roll_csv(path: &Path, cells: &[DutchRollCell]) -> std::io::Result<()> {
    std::fs::write(path, dutch_roll_csv(cells))
}

/// Write [`deviation_csv`] to a file.
pub fn write_deviation_csv(path: &Path, cells: &[DeviationCell]) -> std::io::Result<()> {
    std::fs::write(path, deviation_csv(cells))
}

/// Distinct sorted values (merged within 1e-9 rad).
fn axis_values(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}

fn nearest(axis: &[f64], x: f64) -> usize {
    let mut best = 0;
    for (i, a) in axis.iter().enumerate() {
        if (a - x).abs() < (axis[best] - x).abs() {
            best = i;
        }
    }
    best
}

/// Grid `(β° axis, α° axis, values[iα][iβ])` of scattered map points.
fn grid(points: &[(f64, f64, Option<f64>)]) -> (Vec<f64>, Vec<f64>, Vec<Vec<Option<f64>>>) {
    let betas = axis_values(points.iter().map(|p| p.1));
    let alphas = axis_values(points.iter().map(|p| p.0));
    let mut vals = vec![vec![None; betas.len()]; alphas.len()];
    for &(a, b, v) in points {
        if !(a.is_finite() && b.is_finite()) {
            continue;
        }
        vals[nearest(&alphas, a)][nearest(&betas, b)] = v;
    }
    let deg = |v: Vec<f64>| v.into_iter().map(f64::to_degrees).collect::<Vec<_>>();
    (deg(betas), deg(alphas), vals)
}

/// SVG heatmap of the Dutch-roll damping ratio over (β, α) in degrees; grey
/// cells are infeasible or have no oscillatory Dutch roll.
pub fn plot_dutch_roll_map(
    path: &Path,
    title: &str,
    cells: &[DutchRollCell],
) -> Result<(), PlotError> {
    let pts: Vec<_> = cells
        .iter()
        .map(|c| (c.alpha, c.beta, c.dutch_roll.as_ref().map(|m| m.zeta)))
        .collect();
    let (xs, ys, vals) = grid(&pts);
    write_heatmap(
        path,
        title,
        "sideslip β (deg)",
        "angle of attack α (deg)",
        &xs,
        &ys,
        &vals,
        "Dutch roll damping ratio ζ",
    )
}

/// SVG heatmaps of δψ (to `psi_path`) and δφ (to `phi_path`) over (β, α)
/// in degrees; diverged runs are drawn grey.
pub fn plot_deviation_maps(
    psi_path: &Path,
    phi_path: &Path,
    title: &str,
    cells: &[DeviationCell],
) -> Result<(), PlotError> {
    let pick = |f: fn(&YawDeviation) -> f64| -> Vec<(f64, f64, Option<f64>)> {
        cells
            .iter()
            .map(|c| {
                let v = c.deviation.as_ref().filter(|d| !d.diverged).map(f);
                (c.alpha, c.beta, v)
            })
            .collect()
    };
    let (xs, ys, vals) = grid(&pick(|d| d.delta_psi));
    write_heatmap(
        psi_path,
        &format!("{title}: yaw deviation δψ"),
        "sideslip β (deg)",
        "angle of attack α (deg)",
        &xs,
        &ys,
        &vals,
        "δψ = |ψ(t_end) − ψ_tr| / Δψ",
    )?;
    let (xs, ys, vals) = grid(&pick(|d| d.delta_phi));
    write_heatmap(
        phi_path,
        &format!("{title}: roll deviation δφ"),
        "sideslip β (deg)",
        "angle of attack α (deg)",
        &xs,
        &ys,
        &vals,
        "δφ = |φ(t_end)| / Δψ",
    )
}
