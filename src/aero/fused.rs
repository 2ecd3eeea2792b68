//! Flapped-section tables by data fusion (elevator, rudder of the
//! `physical` aero profile).
//!
//! The approach of the paper's own data source (Selig's full-envelope
//! synthesis: a viscous panel code where the flow is attached, full-range
//! experiment and a post-stall plate model beyond), on a 2-D grid over
//! angle of attack and flap deflection:
//!
//! 1. **Attached flow: XFOIL.** The polars of
//!    `data/naca0012_flap40_re250k_xfoil.csv` (generated and recorded by
//!    `scripts/xfoil_sections.py`: XFOIL 6.99, NACA 0012 with a plain flap
//!    of cf/c 0.4, Re 2.5 × 10⁵, Ncrit 9, δ = 0…50° in 2.5° steps, α in
//!    0.25° steps). Per deflection the *attached window* runs from α = 0
//!    outwards to the stall on each side: the largest |cl| before cl falls
//!    [`STALL_DROP`] below it, or the end of the converged data, or a gap
//!    of more than [`MAX_GAP_DEG`] in it, whichever comes first. Inside the
//!    window the table is the XFOIL polar (linear between its points),
//!    after a 3-point median that removes isolated points (a low-Re sweep
//!    converges single points onto a neighbouring laminar-bubble solution).
//! 2. **Post-stall: a flat plate along the deflected chord** (leading edge
//!    to deflected trailing edge, at θ = α + Δα_geo(δ)). Up to |θ| = 30° its
//!    normal force alone, cn = cd₉₀·sin θ (cl = cd₉₀ sin θ cos θ,
//!    cd = cd₀ + cd₉₀ sin² θ, with the table's cd at 0 and 90°): a stalled
//!    section, whatever the table says at that angle (the tables are
//!    attached flow below 11°, and the window of a flapped section can end
//!    where its chord angle is small). From 45° on, the full-range
//!    Sheldahl–Klimas / Critzos table on the deflected chord
//!    ([`FlapAt`](super::flap::FlapAt)'s separated flow, the moment moved
//!    onto that chord; its cm is used throughout), smoothly in between. In
//!    reversed flow (|α| > 90°) the thin-airfoil leading-edge-flap model of
//!    [`FlapModel`], which is separated flow between 30° and 150° and so
//!    joins at 90° continuously.
//! 3. **Join.** Beyond the window's edge α_e the XFOIL value's offset from
//!    the post-stall model decays as (1 − x)², x = |α − α_e|/[`JOIN_WIDTH_DEG`]:
//!    continuous at α_e, falling at once (so the stall angle and cl_max stay
//!    XFOIL's), and smooth into the plate model.
//! 4. **Symmetry.** The δ = 0 column is built from the α ≥ 0 polar and
//!    mirrored (cl, cm odd, cd even, exactly); negative deflections are the
//!    mirror image (α, δ) → (−α, −δ) of the positive ones, exactly.
//!
//! Lookup: a uniform grid of 0.25° in α over ±180° and 2.5° in δ over the
//! polars' range, bilinear: O(1), continuous in α and δ everywhere
//! (including ±180°), exact at the grid's nodes.
//!
//! # Validity
//! XFOIL's laminar-separation-bubble physics at Re 2.5 × 10⁵ is in the
//! attached window (the lift slope near α = 0 is steeper than beyond 3°,
//! the moment has a dip at 3.5°); quasi-steady, no hysteresis (the sweeps
//! start from α = 0, the branch a flight reaches from attached flow); one
//! Reynolds number (the tail's at 25 m/s; 5 × 10⁵ at 50 m/s is not
//! modelled). Where XFOIL does not converge the window ends early and the
//! plate model takes over.

use std::f64::consts::PI;

use super::csv;
use super::error::AeroError;
use super::flap::{chord_rotation, FlapModel};
use super::section::{wrap_pi, Column, SectionCoeffs, SectionTable};

const DEG: f64 = PI / 180.0;

/// The compiled-in XFOIL polars (NACA 0012, cf/c 0.4, Re 2.5 × 10⁵).
pub const XFOIL_NACA0012_FLAP40: &str = include_str!("data/naca0012_flap40_re250k_xfoil.csv");
/// Name of the compiled-in polars (as in error messages).
pub const XFOIL_NACA0012_FLAP40_NAME: &str = "src/aero/data/naca0012_flap40_re250k_xfoil.csv";

/// Grid step in α, deg.
pub const ALPHA_STEP_DEG: f64 = 0.25;
/// Width of the join from the XFOIL window into the post-stall model, deg.
pub const JOIN_WIDTH_DEG: f64 = 6.0;
/// A fall of |cl| this far below its running maximum marks the stall.
pub const STALL_DROP: f64 = 0.1;
/// Largest α gap inside the window bridged linearly, deg; a larger gap
/// ends the window.
pub const MAX_GAP_DEG: f64 = 4.0;
/// Each polar needs a converged point this close to α = 0 (deg), where its
/// window starts.
pub const NEAR_ZERO_DEG: f64 = 1.0;
/// Half-width of the median filter on the polars, deg (5 points at 0.25°).
pub const MEDIAN_HALF_WIDTH_DEG: f64 = 0.25;
/// The polars must cover at least ±this about α = 0 without a larger gap.
pub const MIN_WINDOW_DEG: f64 = 2.0;

/// Upper end of XFOIL's clean cm in the default NACA 0012 tables, deg: the
/// cl peak of their Sheldahl–Klimas lift (10°), beyond which that lift
/// stalls and the tabulated cm (which stalls with it) takes over.
pub const CLEAN_CM_XFOIL_TO_DEG: f64 = 10.0;
/// Width of the join from XFOIL's clean cm into the tabulated cm, deg.
pub const CLEAN_CM_JOIN_DEG: f64 = 2.0;

/// Deflected-chord angle (rad) up to which the post-stall model is the
/// flat plate's normal force alone (30°), and from which it is the
/// tabulated full-range data on the deflected chord (45°), smoothly between.
pub const PLATE_TABLE_FROM: f64 = 30.0 * DEG;
/// See [`PLATE_TABLE_FROM`].
pub const PLATE_TABLE_TO: f64 = 45.0 * DEG;

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

const HEADER: [&str; 5] = ["delta_deg", "alpha_deg", "cl", "cd", "cm"];

/// One XFOIL point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XfoilPoint {
    /// Angle of attack of the undeflected chord, deg.
    pub alpha_deg: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Drag coefficient.
    pub cd: f64,
    /// Moment coefficient about the quarter chord, nose up.
    pub cm: f64,
}

/// The generator's polars: per deflection (0, Δ, 2Δ, …) the converged
/// points in increasing α.
#[derive(Debug, Clone, PartialEq)]
pub struct XfoilPolars {
    name: String,
    chord_ratio: f64,
    reynolds: f64,
    deltas_deg: Vec<f64>,
    polars: Vec<Vec<XfoilPoint>>,
}

impl XfoilPolars {
    /// Parse the format of `scripts/xfoil_sections.py`: `#` comments (two
    /// of them required: `# chord_ratio: E` and `# reynolds: RE`), the
    /// header `delta_deg,alpha_deg,cl,cd,cm`, then rows grouped by δ in
    /// increasing order, α strictly increasing within a group. The δ groups
    /// must be 0, Δ, 2Δ, … (uniform) and each must have a point within
    /// [`NEAR_ZERO_DEG`] of α = 0. Every problem names `name`, the line, the
    /// column and the value.
    pub fn from_csv_str(name: &str, text: &str) -> Result<Self, AeroError> {
        let err = |line: usize, problem: String| csv::error(name, line, problem);
        let (mut chord_ratio, mut reynolds) = (None, None);
        let (rows, _) = csv::read(name, text, &HEADER, |line, c| {
            for (key, slot) in [
                ("chord_ratio:", &mut chord_ratio),
                ("reynolds:", &mut reynolds),
            ] {
                if let Some(v) = c.strip_prefix(key) {
                    let v = v.trim();
                    match v.parse::<f64>() {
                        Ok(x) if x.is_finite() && x > 0.0 => *slot = Some(x),
                        _ => {
                            return Err(err(
                                line,
                                format!("`{key}` `{v}` is not a positive number"),
                            ))
                        }
                    }
                }
            }
            Ok(())
        })?;
        let mut deltas: Vec<f64> = Vec::new();
        let mut polars: Vec<Vec<XfoilPoint>> = Vec::new();
        for (line, fields) in rows {
            let mut v = [0.0; 5];
            for (j, f) in fields.iter().enumerate() {
                v[j] = match f.parse::<f64>() {
                    Ok(x) if x.is_finite() => x,
                    Ok(_) => return Err(err(line, format!("{}: `{f}` is not finite", HEADER[j]))),
                    Err(_) => {
                        return Err(err(line, format!("{}: `{f}` is not a number", HEADER[j])))
                    }
                };
            }
            let [delta, alpha, cl, cd, cm] = v;
            if !(-180.0..=180.0).contains(&alpha) {
                return Err(err(line, format!("alpha_deg {alpha} is outside -180..180")));
            }
            match deltas.last() {
                Some(&d) if delta == d => {}
                Some(&d) if delta < d => {
                    return Err(err(
                        line,
                        format!(
                            "delta_deg {delta} after {d}: the deflection groups must be in \
                             increasing order"
                        ),
                    ))
                }
                _ => {
                    deltas.push(delta);
                    polars.push(Vec::new());
                }
            }
            let group = polars
                .last_mut()
                .ok_or_else(|| err(line, "no group".into()))?;
            if let Some(p) = group.last() {
                if alpha <= p.alpha_deg {
                    return Err(err(
                        line,
                        format!(
                            "alpha_deg {alpha} is not greater than the previous row's {} at \
                             delta_deg {delta} (the alpha column must increase strictly)",
                            p.alpha_deg
                        ),
                    ));
                }
            }
            group.push(XfoilPoint {
                alpha_deg: alpha,
                cl,
                cd,
                cm,
            });
        }
        let table_err = |problem: String| AeroError::Table {
            table: name.to_string(),
            problem,
        };
        let chord_ratio =
            chord_ratio.ok_or_else(|| table_err("no `# chord_ratio:` line".into()))?;
        let reynolds = reynolds.ok_or_else(|| table_err("no `# reynolds:` line".into()))?;
        if deltas.len() < 2 {
            return Err(table_err(format!(
                "delta_deg: {} deflection group(s); at least two are needed (0 and one more)",
                deltas.len()
            )));
        }
        let step = deltas[1] - deltas[0];
        for (i, &d) in deltas.iter().enumerate() {
            let want = i as f64 * step;
            if deltas[0] != 0.0 || (d - want).abs() > 1e-9 {
                return Err(table_err(format!(
                    "delta_deg {d}: the deflection groups must be 0, {step}, {}, … (uniform from 0)",
                    2.0 * step
                )));
            }
        }
        for (d, pol) in deltas.iter().zip(&polars) {
            if !pol.iter().any(|p| p.alpha_deg.abs() <= NEAR_ZERO_DEG) {
                return Err(table_err(format!(
                    "delta_deg {d}: no point within {NEAR_ZERO_DEG} deg of alpha_deg 0"
                )));
            }
        }
        Ok(Self {
            name: name.to_string(),
            chord_ratio,
            reynolds,
            deltas_deg: deltas,
            polars,
        })
    }

    /// Read and parse a polars file ([`Self::from_csv_str`], named by its
    /// path); a file that cannot be read is an error naming it.
    pub fn from_file(path: &std::path::Path) -> Result<Self, AeroError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| AeroError::Table {
            table: name.clone(),
            problem: format!("cannot read the polars file: {e}"),
        })?;
        Self::from_csv_str(&name, &text)
    }

    /// The compiled-in polars ([`XFOIL_NACA0012_FLAP40`]).
    pub fn naca0012_flap40() -> Result<Self, AeroError> {
        Self::from_csv_str(XFOIL_NACA0012_FLAP40_NAME, XFOIL_NACA0012_FLAP40)
    }

    /// Name given at parsing.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Flap chord ratio cf/c of the polars.
    pub fn chord_ratio(&self) -> f64 {
        self.chord_ratio
    }

    /// Reynolds number of the polars.
    pub fn reynolds(&self) -> f64 {
        self.reynolds
    }

    /// The deflections, deg (0, Δ, 2Δ, …).
    pub fn deltas_deg(&self) -> &[f64] {
        &self.deltas_deg
    }

    /// The converged points at deflection group `i`.
    pub fn polar(&self, i: usize) -> &[XfoilPoint] {
        &self.polars[i]
    }
}

/// The clean section's quarter-chord cm over 0..180° with XFOIL's δ = 0
/// polar in the attached range: XFOIL's points (0.25° apart) for
/// 0 ≤ α ≤ [`CLEAN_CM_XFOIL_TO_DEG`] (cm(0) = 0 exactly), the offset to
/// `tabulated` decaying as (1 − x)² over [`CLEAN_CM_JOIN_DEG`], then
/// `tabulated`'s own points. No breakpoint of a coarse table (the Lazauskas
/// tabulation has 2° steps whose slope changes from +0.29 to +0.95 /rad at
/// 6°) sits in the wing's trim range.
pub fn smooth_clean_cm(polars: &XfoilPolars, tabulated: &Column) -> Result<Column, AeroError> {
    let bad = |problem: String| AeroError::Table {
        table: polars.name.clone(),
        problem,
    };
    let pts: Vec<XfoilPoint> = polars.polars[0]
        .iter()
        .copied()
        .filter(|p| (0.0..=CLEAN_CM_XFOIL_TO_DEG).contains(&p.alpha_deg))
        .collect();
    let covered = pts
        .windows(2)
        .all(|w| w[1].alpha_deg - w[0].alpha_deg <= MAX_GAP_DEG)
        && pts.first().map(|p| p.alpha_deg) == Some(0.0)
        && pts.last().map(|p| p.alpha_deg) == Some(CLEAN_CM_XFOIL_TO_DEG);
    if !covered {
        return Err(bad(format!(
            "delta_deg 0: the polar does not cover alpha_deg 0..{CLEAN_CM_XFOIL_TO_DEG} without a \
             gap of more than {MAX_GAP_DEG} deg"
        )));
    }
    let at = |a: f64| {
        tabulated
            .interpolate(a)
            .ok_or_else(|| bad(format!("the tabulated cm does not cover alpha_deg {a}")))
    };
    let mut out: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| (p.alpha_deg, if p.alpha_deg == 0.0 { 0.0 } else { p.cm }))
        .collect();
    let a_e = CLEAN_CM_XFOIL_TO_DEG;
    let off = out[out.len() - 1].1 - at(a_e)?;
    let n = (CLEAN_CM_JOIN_DEG / ALPHA_STEP_DEG).round() as usize;
    for k in 1..=n {
        let a = a_e + k as f64 * ALPHA_STEP_DEG;
        let x = (a - a_e) / CLEAN_CM_JOIN_DEG;
        out.push((a, at(a)? + off * (1.0 - x) * (1.0 - x)));
    }
    let end = a_e + CLEAN_CM_JOIN_DEG;
    out.extend(tabulated.points.iter().copied().filter(|&(a, _)| a > end));
    Ok(Column::new(out))
}

/// Where the XFOIL data are used at one deflection: α_lo ≤ α ≤ α_hi (deg),
/// each the stall (largest |cl|) or the end of usable data on that side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttachedWindow {
    /// Deflection, deg.
    pub delta_deg: f64,
    /// Lower edge, deg.
    pub alpha_lo_deg: f64,
    /// Upper edge, deg.
    pub alpha_hi_deg: f64,
    /// cl at the lower edge.
    pub cl_lo: f64,
    /// cl at the upper edge.
    pub cl_hi: f64,
}

/// The fused flapped-section table (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct FusedFlapTable {
    name: String,
    chord_ratio: f64,
    /// Largest |δ| of the grid, rad.
    delta_max: f64,
    /// δ step, rad.
    delta_step: f64,
    /// Number of δ columns (odd: −max … max).
    nd: usize,
    /// Number of α nodes per column (−180° … 180°).
    na: usize,
    /// Column-major: `data[j * na + i]`.
    data: Vec<SectionCoeffs>,
    /// Per δ ≥ 0 group, its attached window.
    windows: Vec<AttachedWindow>,
}

/// The attached window of one polar (α ≥ 0 side when `up`, else α ≤ 0):
/// its last index and whether it ended at a stall.
fn window_edge(pol: &[XfoilPoint], i0: usize, up: bool) -> usize {
    let sign = if up { 1.0 } else { -1.0 };
    let mut best = i0;
    let mut i = i0;
    loop {
        let next = if up {
            if i + 1 >= pol.len() {
                break;
            }
            i + 1
        } else {
            if i == 0 {
                break;
            }
            i - 1
        };
        if (pol[next].alpha_deg - pol[i].alpha_deg).abs() > MAX_GAP_DEG {
            break;
        }
        i = next;
        if sign * pol[i].cl > sign * pol[best].cl {
            best = i;
        } else if sign * pol[i].cl < sign * pol[best].cl - STALL_DROP {
            break;
        }
    }
    best
}

/// The polar with XFOIL's isolated points removed: a median over the points
/// within ±[`MEDIAN_HALF_WIDTH_DEG`] (three at 0.25°; XFOIL converges single
/// points of a low-Re sweep onto a neighbouring bubble solution). Odd
/// symmetric: a mirrored polar stays mirrored. A peak loses at most the
/// difference to its higher neighbour.
fn smoothed(pol: &[XfoilPoint]) -> Vec<XfoilPoint> {
    fn median(v: &mut [f64]) -> f64 {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    }
    let near = |i: usize, half: f64| {
        let a = pol[i].alpha_deg;
        let lo = pol.partition_point(|p| p.alpha_deg < a - half - 1e-9);
        let hi = pol.partition_point(|p| p.alpha_deg <= a + half + 1e-9);
        lo..hi
    };
    let med = (0..pol.len())
        .map(|i| {
            let r = near(i, MEDIAN_HALF_WIDTH_DEG);
            let mut cl: Vec<f64> = pol[r.clone()].iter().map(|p| p.cl).collect();
            let mut cd: Vec<f64> = pol[r.clone()].iter().map(|p| p.cd).collect();
            let mut cm: Vec<f64> = pol[r].iter().map(|p| p.cm).collect();
            XfoilPoint {
                alpha_deg: pol[i].alpha_deg,
                cl: median(&mut cl),
                cd: median(&mut cd),
                cm: median(&mut cm),
            }
        })
        .collect();
    med
}

/// Linear interpolation in a polar (points sorted by α, `a` inside).
fn polar_at(pol: &[XfoilPoint], a: f64) -> SectionCoeffs {
    let k = pol
        .partition_point(|p| p.alpha_deg <= a)
        .clamp(1, pol.len() - 1);
    let (p, q) = (&pol[k - 1], &pol[k]);
    let t = ((a - p.alpha_deg) / (q.alpha_deg - p.alpha_deg)).clamp(0.0, 1.0);
    SectionCoeffs {
        cl: p.cl + t * (q.cl - p.cl),
        cd: p.cd + t * (q.cd - p.cd),
        cm: p.cm + t * (q.cm - p.cm),
    }
}

fn mirror(c: SectionCoeffs) -> SectionCoeffs {
    SectionCoeffs {
        cl: -c.cl,
        cd: c.cd,
        cm: -c.cm,
    }
}

impl FusedFlapTable {
    /// Fuse `polars` with the post-stall model of `table` under the
    /// thin-airfoil flap `flap` (its chord ratio must be the polars'; its
    /// deflection limit must lie inside the polars' range).
    pub fn build(
        polars: &XfoilPolars,
        table: &SectionTable,
        flap: &FlapModel,
    ) -> Result<Self, AeroError> {
        let bad = |problem: String| AeroError::Table {
            table: polars.name.clone(),
            problem,
        };
        if (polars.chord_ratio - flap.chord_ratio()).abs() > 1e-6 {
            return Err(bad(format!(
                "chord_ratio {} of the polars is not the flap's {} (generate polars for it with \
                 scripts/xfoil_sections.py --hinge {})",
                polars.chord_ratio,
                flap.chord_ratio(),
                1.0 - flap.chord_ratio()
            )));
        }
        let step_deg = polars.deltas_deg[1];
        let max_deg = *polars.deltas_deg.last().unwrap_or(&0.0);
        if flap.limit() > max_deg * DEG + 1e-12 {
            return Err(bad(format!(
                "delta_deg: the flap's limit {:.4} rad ({:.2} deg) is outside the polars' range \
                 ±{max_deg} deg (nothing is extrapolated)",
                flap.limit(),
                flap.limit() / DEG
            )));
        }
        let na = (360.0 / ALPHA_STEP_DEG).round() as usize + 1;
        let ngrp = polars.deltas_deg.len();
        let nd = 2 * ngrp - 1;
        let mut data = vec![SectionCoeffs::default(); nd * na];
        let mut windows = Vec::with_capacity(ngrp);
        for (g, &d_deg) in polars.deltas_deg.iter().enumerate() {
            // δ = 0: the α ≥ 0 polar, mirrored (exactly symmetric).
            let pol: Vec<XfoilPoint> = if g == 0 {
                let up: Vec<XfoilPoint> = polars.polars[0]
                    .iter()
                    .copied()
                    .filter(|p| p.alpha_deg >= 0.0)
                    .collect();
                let mut all: Vec<XfoilPoint> = up
                    .iter()
                    .rev()
                    .filter(|p| p.alpha_deg > 0.0)
                    .map(|p| XfoilPoint {
                        alpha_deg: -p.alpha_deg,
                        cl: -p.cl,
                        cd: p.cd,
                        cm: -p.cm,
                    })
                    .collect();
                all.extend(up.iter().map(|p| XfoilPoint {
                    cl: if p.alpha_deg == 0.0 { 0.0 } else { p.cl },
                    cm: if p.alpha_deg == 0.0 { 0.0 } else { p.cm },
                    ..*p
                }));
                all
            } else {
                polars.polars[g].clone()
            };
            let pol = smoothed(&pol);
            let i0 = pol
                .iter()
                .enumerate()
                .filter(|(_, p)| p.alpha_deg.abs() <= NEAR_ZERO_DEG)
                .min_by(|a, b| a.1.alpha_deg.abs().total_cmp(&b.1.alpha_deg.abs()))
                .map(|(i, _)| i)
                .ok_or_else(|| {
                    bad(format!(
                        "delta_deg {d_deg}: no point within {NEAR_ZERO_DEG} deg of alpha_deg 0"
                    ))
                })?;
            let (ilo, ihi) = (window_edge(&pol, i0, false), window_edge(&pol, i0, true));
            let (alo, ahi) = (pol[ilo].alpha_deg, pol[ihi].alpha_deg);
            if ahi < MIN_WINDOW_DEG || alo > -MIN_WINDOW_DEG {
                return Err(bad(format!(
                    "delta_deg {d_deg}: the converged data about alpha_deg 0 cover only \
                     {alo}..{ahi} deg (a gap of more than {MAX_GAP_DEG} deg or a stall within \
                     ±{MIN_WINDOW_DEG} deg)"
                )));
            }
            windows.push(AttachedWindow {
                delta_deg: d_deg,
                alpha_lo_deg: alo,
                alpha_hi_deg: ahi,
                cl_lo: pol[ilo].cl,
                cl_hi: pol[ihi].cl,
            });
            let att = &pol[ilo..=ihi];
            let fa = flap.at(d_deg * DEG);
            let rot = chord_rotation(flap.chord_ratio(), d_deg * DEG);
            let (cd0, cd90) = (table.coeffs(0.0).cd, table.coeffs(0.5 * PI).cd);
            let outside = |a_deg: f64| -> SectionCoeffs {
                let a = a_deg * DEG;
                if wrap_pi(a).abs() > 0.5 * PI {
                    return fa.coeffs(table, a);
                }
                let plate = fa.separated_coeffs(table, a);
                // The stalled flat plate along the deflected chord below
                // PLATE_TABLE_FROM (the table there is attached flow).
                let th = wrap_pi(a + rot);
                let v =
                    smoothstep((th.abs() - PLATE_TABLE_FROM) / (PLATE_TABLE_TO - PLATE_TABLE_FROM));
                let (st, ct) = th.sin_cos();
                let (cl_fp, cd_fp) = (cd90 * st * ct, cd0 + cd90 * st * st);
                SectionCoeffs {
                    cl: cl_fp + v * (plate.cl - cl_fp),
                    cd: cd_fp + v * (plate.cd - cd_fp),
                    cm: plate.cm,
                }
            };
            let edge_lo = polar_at(att, alo);
            let edge_hi = polar_at(att, ahi);
            let (off_lo, off_hi) = (diff(edge_lo, outside(alo)), diff(edge_hi, outside(ahi)));
            let jp = ngrp - 1 + g;
            let jm = ngrp - 1 - g;
            for i in 0..na {
                let a = -180.0 + i as f64 * ALPHA_STEP_DEG;
                let c = if (alo..=ahi).contains(&a) {
                    polar_at(att, a)
                } else {
                    let (x, off) = if a > ahi {
                        ((a - ahi) / JOIN_WIDTH_DEG, off_hi)
                    } else {
                        ((alo - a) / JOIN_WIDTH_DEG, off_lo)
                    };
                    let o = outside(a);
                    if x < 1.0 {
                        let w = (1.0 - x) * (1.0 - x);
                        SectionCoeffs {
                            cl: o.cl + w * off.cl,
                            cd: o.cd + w * off.cd,
                            cm: o.cm + w * off.cm,
                        }
                    } else {
                        o
                    }
                };
                data[jp * na + i] = c;
                // (α, −δ) is the mirror of (−α, δ); node −α is na − 1 − i.
                data[jm * na + (na - 1 - i)] = mirror(c);
            }
        }
        // The ±180° nodes are one angle: make them equal exactly.
        for j in 0..nd {
            let c = data[j * na];
            data[j * na + na - 1] = c;
        }
        if data
            .iter()
            .any(|c| !(c.cl.is_finite() && c.cd.is_finite() && c.cm.is_finite()))
        {
            return Err(bad("the fused table has a non-finite value".into()));
        }
        Ok(Self {
            name: polars.name.clone(),
            chord_ratio: polars.chord_ratio,
            delta_max: max_deg * DEG,
            delta_step: step_deg * DEG,
            nd,
            na,
            data,
            windows,
        })
    }

    /// The polars' name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Flap chord ratio cf/c.
    pub fn chord_ratio(&self) -> f64 {
        self.chord_ratio
    }

    /// Largest |δ| of the table, rad.
    pub fn delta_max(&self) -> f64 {
        self.delta_max
    }

    /// The attached windows, one per δ ≥ 0 group.
    pub fn windows(&self) -> &[AttachedWindow] {
        &self.windows
    }

    /// How far the deflection moves the stall-relevant angle (rad, added to
    /// α): minus the centre of the attached window, interpolated in δ (odd
    /// in δ; 0 at δ = 0). α + shift reaches ±(the clean stall) about where
    /// the flapped section stalls.
    pub fn stall_shift(&self, delta: f64) -> f64 {
        let d = delta.abs().min(self.delta_max);
        let s = d / self.delta_step;
        let k = (s as usize).min(self.windows.len() - 2);
        let t = s - k as f64;
        let centre = |w: &AttachedWindow| 0.5 * (w.alpha_lo_deg + w.alpha_hi_deg) * DEG;
        let c = centre(&self.windows[k])
            + t * (centre(&self.windows[k + 1]) - centre(&self.windows[k]));
        if delta < 0.0 {
            c
        } else {
            -c
        }
    }

    /// The table at one deflection (clamped to the table's range): the
    /// column and weight, computed once per surface and evaluation.
    #[inline]
    pub fn at(&self, delta: f64) -> FusedAt<'_> {
        let d = if delta.is_nan() {
            0.0
        } else {
            delta.clamp(-self.delta_max, self.delta_max)
        };
        let s = (d + self.delta_max) / self.delta_step;
        let j = (s as usize).min(self.nd - 2);
        FusedAt {
            table: self,
            b0: j * self.na,
            w: s - j as f64,
        }
    }

    /// Coefficients at `alpha` (rad, any finite value) and `delta` (rad).
    pub fn coeffs(&self, alpha: f64, delta: f64) -> SectionCoeffs {
        self.at(delta).coeffs(alpha)
    }
}

fn diff(a: SectionCoeffs, b: SectionCoeffs) -> SectionCoeffs {
    SectionCoeffs {
        cl: a.cl - b.cl,
        cd: a.cd - b.cd,
        cm: a.cm - b.cm,
    }
}

/// A [`FusedFlapTable`] at one deflection (from [`FusedFlapTable::at`]).
#[derive(Debug, Clone, Copy)]
pub struct FusedAt<'a> {
    table: &'a FusedFlapTable,
    b0: usize,
    w: f64,
}

impl FusedAt<'_> {
    /// Coefficients at `alpha` (rad, wrapped to ±π; NaN gives NaN).
    #[inline(always)]
    pub fn coeffs(&self, alpha: f64) -> SectionCoeffs {
        let t = self.table;
        let a = wrap_pi(alpha);
        let s = (a + PI) * (1.0 / (ALPHA_STEP_DEG * DEG));
        // NaN casts to 0 (the result stays NaN through `f`).
        let i = (s as usize).min(t.na - 2);
        let f = s - i as f64;
        let (p0, p1) = (self.b0 + i, self.b0 + t.na + i);
        let (c00, c01, c10, c11) = (t.data[p0], t.data[p0 + 1], t.data[p1], t.data[p1 + 1]);
        let w = self.w;
        let lerp2 = |x00: f64, x01: f64, x10: f64, x11: f64| {
            let lo = x00 + f * (x01 - x00);
            let hi = x10 + f * (x11 - x10);
            lo + w * (hi - lo)
        };
        SectionCoeffs {
            cl: lerp2(c00.cl, c01.cl, c10.cl, c11.cl),
            cd: lerp2(c00.cd, c01.cd, c10.cd, c11.cd),
            cm: lerp2(c00.cm, c01.cm, c10.cm, c11.cm),
        }
    }
}

#[cfg(test)]
mod tests;
