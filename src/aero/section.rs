//! Full-range (±180°) two-dimensional section coefficients as a
//! piecewise-linear table.
//!
//! # What it models
//! A [`SectionTable`] gives the quasi-steady section lift, drag and
//! quarter-chord pitching-moment coefficients `cl, cd, cm` of an airfoil at
//! any angle of attack. Alpha is in **radians**, measured from the chord
//! line; `cl` is perpendicular to the free stream, `cd` parallel to it, `cm`
//! is about the quarter chord, positive nose-up (the conventions of the
//! sources). Any finite alpha is accepted and wrapped into `[-π, π)`.
//!
//! The three coefficients live on **one merged breakpoint grid**, the union
//! of the breakpoints of each source column, so that linear interpolation on
//! the merged grid is exactly each column's own linear interpolation. A
//! lookup is O(1): a uniform bin index (0.25° bins, finer for denser
//! tables) holds the segment of each bin's mid-point, followed by a short
//! scan (none on the default table, whose breakpoints sit on bin edges).
//! About 4 ns per lookup in a release build.
//!
//! # Building tables
//! * [`SectionColumns::from_csv_str`] parses the `alpha_deg,cl,cd,cm` CSV
//!   format of `src/aero/data/` (empty fields allowed: that column has no
//!   breakpoint on that row).
//! * [`Column`] has the small editing steps used to assemble the default
//!   table (restrict, remove a linear offset, join).
//! * [`SectionColumns::symmetric_completion`] turns 0..180° data of a
//!   symmetric section into −180..180°: `cl(−a) = −cl(a)`, `cd(−a) = cd(a)`,
//!   `cm(−a) = −cm(a)`.
//! * [`SectionTable::from_columns`] / [`SectionTable::from_csv_str`] build
//!   the lookup table from full-range columns.
//! * [`SectionTable::naca0012_default`] is the compiled-in NACA 0012 table
//!   (see below and `src/aero/data/README.md`).
//!
//! # The default NACA 0012 table
//! * `cl`, `cd`: Sheldahl & Klimas, SAND80-2114 (1981), synthesized table
//!   for Re = 360 000 (0..180°; cd(65°) corrected to 1.575 in the shared
//!   data, see the README).
//! * `cm`, 0..22°: the same report at Re = 360 000 as tabulated by
//!   L. Lazauskas.
//! * `cm`, 25..180°: Critzos, Heyson & Boswinkle, NACA TN 3361 (1955),
//!   Re = 1.8 × 10⁶, digitized by M. Cel; only the 0..180° half (the half
//!   traceable to the report). Its digitization has a zero offset (cm is
//!   −0.0149 on −12..15° and −0.0405 at 180° although a symmetric section
//!   has cm(0) = cm(180°) = 0); the linear-in-alpha offset through those two
//!   values is subtracted. This moves the centre of pressure at 90° from
//!   0.51c to 0.499c with TN 3361's own cd(90°) = 2.08, i.e. onto mid-chord,
//!   as expected for a plate normal to the flow.
//! * Between 22° and 25° cm is linear; the negative half is by symmetry.
//!
//! # Where it stops being valid
//! * Quasi-steady, no hysteresis, no dynamic stall: one value per alpha,
//!   whatever the history.
//! * Sheldahl–Klimas tables are *synthesized* (experiment plus calculation).
//!   At Re 360k the lift collapses abruptly and without hysteresis between
//!   10° and 13° (cl 0.981 at 10°, 0.913 at 11°, 0.483 at 12°, 0.276 at
//!   13°) while cd only jumps at 14°; at 160k the collapse is at 10°. Expect
//!   very steep (but continuous) slopes there.
//! * The Critzos cm above 25° is from Re 1.8 × 10⁶, seven times the UAV's
//!   Re ≈ 2.5 × 10⁵, and from a digitization of plots. The Lazauskas cm is
//!   a secondary tabulation with "anomalies corrected" by its author; it is
//!   not monotone before stall (−0.022 at 4°, +0.026 at 10°).
//! * The two sources of the default table disagree on the flat-plate drag
//!   (cd(90°) = 1.80 in SK81, 2.08 in TN 3361), so the default table's centre
//!   of pressure at 90° is at 0.54c instead of mid-chord.
//! * 2-D data: no aspect-ratio, sweep or tip correction.

use std::f64::consts::{PI, TAU};

use super::csv;
use super::error::AeroError;

/// Section coefficients at one angle of attack.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionCoeffs {
    /// Lift coefficient (perpendicular to the free stream).
    pub cl: f64,
    /// Drag coefficient (along the free stream).
    pub cd: f64,
    /// Pitching-moment coefficient about the quarter chord, positive nose-up.
    pub cm: f64,
}

/// One breakpoint of a [`SectionTable`]: the exact stored angle (rad) and
/// the coefficients there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breakpoint {
    /// Angle of attack, rad, in `[-π, π]`.
    pub alpha: f64,
    /// Coefficients at `alpha`.
    pub coeffs: SectionCoeffs,
}

/// Reynolds numbers of the Sheldahl–Klimas NACA 0012 tables shipped in
/// `src/aero/data/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SheldahlKlimasRe {
    /// Re = 160 000 (abrupt stall at 10°).
    Re160k,
    /// Re = 360 000 (the default; abrupt stall at 11–12°).
    Re360k,
    /// Re = 700 000 (stall at 12–14°).
    Re700k,
}

/// Wrap an angle (rad) into `[-π, π)`. Exactly `±π` both map to `-π`.
/// Non-finite input gives NaN.
#[inline]
pub fn wrap_pi(alpha: f64) -> f64 {
    if (-PI..PI).contains(&alpha) {
        return alpha;
    }
    let w = (alpha + PI).rem_euclid(TAU) - PI;
    // rem_euclid can round up to TAU itself.
    if w >= PI {
        w - TAU
    } else {
        w
    }
}

/// Breakpoints of one coefficient: `(alpha_deg, value)` pairs. The
/// constructors in this module produce strictly increasing, finite alphas;
/// [`SectionTable::from_columns`] checks that again.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Column {
    /// `(alpha in degrees, value)`, strictly increasing in alpha.
    pub points: Vec<(f64, f64)>,
}

impl Column {
    /// A column from its points (not checked here).
    pub fn new(points: Vec<(f64, f64)>) -> Self {
        Self { points }
    }

    /// `true` if the column has no breakpoint.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Alpha range `(first, last)` in degrees, if not empty.
    pub fn range(&self) -> Option<(f64, f64)> {
        Some((self.points.first()?.0, self.points.last()?.0))
    }

    /// The column's own linear interpolation at `alpha_deg` (exactly the
    /// stored value at a breakpoint); `None` outside its range.
    pub fn interpolate(&self, alpha_deg: f64) -> Option<f64> {
        let p = &self.points;
        match p.binary_search_by(|q| q.0.total_cmp(&alpha_deg)) {
            Ok(i) => Some(p[i].1),
            Err(i) if i == 0 || i == p.len() => None,
            Err(i) => {
                let (a0, v0) = p[i - 1];
                let (a1, v1) = p[i];
                Some(v0 + (alpha_deg - a0) / (a1 - a0) * (v1 - v0))
            }
        }
    }

    /// The breakpoints with `lo <= alpha_deg <= hi`.
    pub fn restricted(&self, lo: f64, hi: f64) -> Self {
        Self::new(
            self.points
                .iter()
                .copied()
                .filter(|&(a, _)| a >= lo && a <= hi)
                .collect(),
        )
    }

    /// Subtract the offset that is linear in alpha and equals the column's
    /// value at `a0_deg` and at `a1_deg`, so that the result is exactly zero
    /// at both (used to remove the Critzos digitization offset). `None` if
    /// either angle is outside the column or they coincide.
    pub fn without_linear_offset(&self, a0_deg: f64, a1_deg: f64) -> Option<Self> {
        let v0 = self.interpolate(a0_deg)?;
        let v1 = self.interpolate(a1_deg)?;
        let span = a1_deg - a0_deg;
        if span == 0.0 || !span.is_finite() {
            return None;
        }
        Some(Self::new(
            self.points
                .iter()
                .map(|&(a, v)| {
                    let t = (a - a0_deg) / span;
                    // v0·(1−t) + v1·t is exactly v0 at t = 0 and v1 at t = 1.
                    (a, v - (v0 * (1.0 - t) + v1 * t))
                })
                .collect(),
        ))
    }

    /// This column followed by `upper`, whose first alpha must be greater
    /// than this column's last (`None` otherwise). An empty side is allowed.
    pub fn joined(&self, upper: &Column) -> Option<Self> {
        if let (Some((_, last)), Some((first, _))) = (self.range(), upper.range()) {
            if first.partial_cmp(&last) != Some(std::cmp::Ordering::Greater) {
                return None;
            }
        }
        let mut points = self.points.clone();
        points.extend_from_slice(&upper.points);
        Some(Self::new(points))
    }
}

/// Raw section data as three independent columns (before merging into a
/// [`SectionTable`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SectionColumns {
    /// Table name (used in error messages and as [`SectionTable::name`]).
    pub name: String,
    /// Lift coefficient.
    pub cl: Column,
    /// Drag coefficient.
    pub cd: Column,
    /// Quarter-chord moment coefficient.
    pub cm: Column,
}

const HEADER: [&str; 4] = ["alpha_deg", "cl", "cd", "cm"];
const COLUMN_NAMES: [&str; 3] = ["cl", "cd", "cm"];

impl SectionColumns {
    /// Parse the CSV format of `src/aero/data/`: a header line
    /// `alpha_deg,cl,cd,cm`, then one row per angle (degrees, strictly
    /// increasing, within ±180). A coefficient field may be empty: that
    /// column has no breakpoint there. Blank lines and lines starting with
    /// `#` are skipped; a UTF-8 byte-order mark and `\r\n` endings are
    /// accepted. Every problem is reported with `name` and the line number.
    pub fn from_csv_str(name: &str, text: &str) -> Result<Self, AeroError> {
        let err = |line: usize, problem: String| csv::error(name, line, problem);
        let (rows, last_line) = csv::read(name, text, &HEADER, |_, _| Ok(()))?;
        let mut out = SectionColumns {
            name: name.to_string(),
            ..Default::default()
        };
        let mut prev_alpha: Option<f64> = None;
        for (line, fields) in rows {
            let number = |field: &str, what: &str| -> Result<f64, AeroError> {
                let v: f64 = field
                    .parse()
                    .map_err(|_| err(line, format!("{what}: `{field}` is not a number")))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(err(line, format!("{what}: `{field}` is not finite")))
                }
            };
            if fields[0].is_empty() {
                return Err(err(line, "alpha_deg is empty".into()));
            }
            let alpha = number(fields[0], "alpha_deg")?;
            if !(-180.0..=180.0).contains(&alpha) {
                return Err(err(line, format!("alpha_deg {alpha} is outside -180..180")));
            }
            if let Some(p) = prev_alpha {
                if alpha <= p {
                    return Err(err(
                        line,
                        format!(
                            "alpha_deg {alpha} is not greater than the previous row's {p} \
                             (rows must be strictly increasing)"
                        ),
                    ));
                }
            }
            prev_alpha = Some(alpha);
            for (j, col) in [&mut out.cl, &mut out.cd, &mut out.cm]
                .into_iter()
                .enumerate()
            {
                let f = fields[j + 1];
                if !f.is_empty() {
                    col.points.push((alpha, number(f, COLUMN_NAMES[j])?));
                }
            }
        }
        if prev_alpha.is_none() {
            return Err(err(last_line, "no data rows after the header".into()));
        }
        Ok(out)
    }

    fn columns(&self) -> [(&'static str, &Column); 3] {
        [("cl", &self.cl), ("cd", &self.cd), ("cm", &self.cm)]
    }

    /// Complete 0..180° data of a **symmetric** section to −180..180° by
    /// `cl(−a) = −cl(a)`, `cd(−a) = cd(a)`, `cm(−a) = −cm(a)`.
    ///
    /// Every non-empty column must start at 0° and end at 180°, and cl and cm
    /// must be zero (|value| ≤ 1e-12) at both ends, otherwise the mirrored
    /// table would jump there; such data are rejected (subtract an offset
    /// first, see [`Column::without_linear_offset`]).
    pub fn symmetric_completion(&self) -> Result<Self, AeroError> {
        let bad = |problem: String| AeroError::Table {
            table: self.name.clone(),
            problem,
        };
        let mut out = SectionColumns {
            name: self.name.clone(),
            ..Default::default()
        };
        for (j, (cname, col)) in self.columns().into_iter().enumerate() {
            let odd = cname != "cd";
            let Some((first, last)) = col.range() else {
                continue;
            };
            if first != 0.0 || last != 180.0 {
                return Err(bad(format!(
                    "column {cname}: symmetric completion needs data from 0 to 180 deg, \
                     found {first}..{last}"
                )));
            }
            let mut pts = col.points.clone();
            if odd {
                for end in [0, pts.len() - 1] {
                    let (a, v) = pts[end];
                    if v.abs() > 1e-12 {
                        return Err(bad(format!(
                            "column {cname}: value {v} at {a} deg must be 0 for an odd \
                             coefficient of a symmetric section"
                        )));
                    }
                    pts[end].1 = 0.0;
                }
            }
            let sign = if odd { -1.0 } else { 1.0 };
            let mut full: Vec<(f64, f64)> = pts
                .iter()
                .rev()
                .filter(|p| p.0 > 0.0)
                .map(|&(a, v)| (-a, sign * v))
                .collect();
            full.extend_from_slice(&pts);
            let target = match j {
                0 => &mut out.cl,
                1 => &mut out.cd,
                _ => &mut out.cm,
            };
            *target = Column::new(full);
        }
        Ok(out)
    }
}

/// One linear segment, laid out for the lookup (64 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    a0: f64,
    inv_h: f64,
    cl0: f64,
    dcl: f64,
    cd0: f64,
    dcd: f64,
    cm0: f64,
    dcm: f64,
}

/// Minimum number of lookup bins over 2π (0.25° bins).
const MIN_BINS: usize = 1440;
/// Upper limit of the bin count for very dense tables (the scan copes).
const MAX_BINS: usize = 1 << 18;

/// Names known to [`SectionTable::by_name`].
pub const TABLE_NAMES: [&str; 5] = [
    "naca0012",
    "naca0012_re160k",
    "naca0012_re360k",
    "naca0012_re700k",
    "naca0012_xfoil_cm",
];

const SK_160K: &str = include_str!("data/naca0012_sheldahl-klimas_re160k.csv");
const SK_360K: &str = include_str!("data/naca0012_sheldahl-klimas_re360k.csv");
const SK_700K: &str = include_str!("data/naca0012_sheldahl-klimas_re700k.csv");
const LAZAUSKAS_CM_360K: &str =
    include_str!("data/naca0012_sheldahl-klimas-lazauskas_cm-only_re360k.csv");
const CRITZOS_1800K: &str = include_str!("data/naca0012_critzos-tn3361_re1800k.csv");

/// Full-range piecewise-linear section table over alpha ∈ [−π, π] (rad),
/// with cl, cd and cm on one merged breakpoint grid and O(1) lookup.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionTable {
    name: String,
    breakpoints: Vec<Breakpoint>,
    segments: Vec<Segment>,
    /// Segment index holding the mid-point of each uniform bin.
    bins: Vec<u32>,
    /// Bins per radian.
    bin_scale: f64,
}

impl SectionTable {
    /// Build from full-range columns: each of cl, cd, cm must have at least
    /// two finite, strictly increasing breakpoints starting at exactly −180°
    /// and ending at exactly 180°, with equal values at both ends (|Δ| ≤
    /// 1e-9, so the table is continuous through ±180°; the +180° row then
    /// takes the −180° values exactly). The columns are merged on the union
    /// of their breakpoints.
    pub fn from_columns(columns: &SectionColumns) -> Result<Self, AeroError> {
        let bad = |problem: String| AeroError::Table {
            table: columns.name.clone(),
            problem,
        };
        for (cname, col) in columns.columns() {
            let p = &col.points;
            if p.len() < 2 {
                return Err(bad(format!(
                    "column {cname} has {} breakpoint(s), needs at least 2",
                    p.len()
                )));
            }
            if let Some(&(a, v)) = p.iter().find(|(a, v)| !a.is_finite() || !v.is_finite()) {
                return Err(bad(format!("column {cname}: non-finite point ({a}, {v})")));
            }
            if let Some(w) = p.windows(2).find(|w| w[1].0 <= w[0].0) {
                return Err(bad(format!(
                    "column {cname}: alpha {} deg does not increase after {} deg",
                    w[1].0, w[0].0
                )));
            }
            let (first, last) = (p[0], p[p.len() - 1]);
            if first.0 != -180.0 || last.0 != 180.0 {
                return Err(bad(format!(
                    "column {cname} covers {}..{} deg; a full-range table needs -180..180 \
                     (for 0..180 data of a symmetric section use symmetric_completion)",
                    first.0, last.0
                )));
            }
            if (first.1 - last.1).abs() > 1e-9 {
                return Err(bad(format!(
                    "column {cname}: value at -180 deg ({}) differs from the value at 180 deg \
                     ({}); the table would jump at ±180",
                    first.1, last.1
                )));
            }
        }
        let mut grid: Vec<f64> = columns
            .columns()
            .iter()
            .flat_map(|(_, c)| c.points.iter().map(|p| p.0))
            .collect();
        grid.sort_by(f64::total_cmp);
        grid.dedup();
        let n = grid.len();
        let mut breakpoints = Vec::with_capacity(n);
        for (i, &deg) in grid.iter().enumerate() {
            // Interior angles use to_radians() so that callers hitting a
            // breakpoint with `deg.to_radians()` land on it exactly.
            let alpha = if i == 0 {
                -PI
            } else if i == n - 1 {
                PI
            } else {
                deg.to_radians()
            };
            let eval = |c: &Column| c.interpolate(if i == n - 1 { -180.0 } else { deg });
            // All columns span −180..180, so interpolation cannot fail.
            let (Some(cl), Some(cd), Some(cm)) =
                (eval(&columns.cl), eval(&columns.cd), eval(&columns.cm))
            else {
                return Err(bad(format!("internal: no value at {deg} deg")));
            };
            breakpoints.push(Breakpoint {
                alpha,
                coeffs: SectionCoeffs { cl, cd, cm },
            });
        }
        Ok(Self::from_breakpoints(columns.name.clone(), breakpoints))
    }

    /// Build the lookup structures from a validated breakpoint list.
    fn from_breakpoints(name: String, breakpoints: Vec<Breakpoint>) -> Self {
        let segments: Vec<Segment> = breakpoints
            .windows(2)
            .map(|w| {
                let (p, q) = (w[0], w[1]);
                Segment {
                    a0: p.alpha,
                    inv_h: 1.0 / (q.alpha - p.alpha),
                    cl0: p.coeffs.cl,
                    dcl: q.coeffs.cl - p.coeffs.cl,
                    cd0: p.coeffs.cd,
                    dcd: q.coeffs.cd - p.coeffs.cd,
                    cm0: p.coeffs.cm,
                    dcm: q.coeffs.cm - p.coeffs.cm,
                }
            })
            .collect();
        let min_h = breakpoints
            .windows(2)
            .map(|w| w[1].alpha - w[0].alpha)
            .fold(f64::INFINITY, f64::min);
        let wanted = (2.0 * TAU / min_h).ceil();
        let nbins = if wanted.is_finite() {
            (wanted as usize).clamp(MIN_BINS, MAX_BINS)
        } else {
            MIN_BINS
        };
        let bin_scale = nbins as f64 / TAU;
        // Each bin stores the segment holding its mid-point: where bin edges
        // coincide with breakpoints (whole or quarter degrees), every lookup
        // in the bin then lands on it without scanning.
        let bins = (0..nbins)
            .map(|b| {
                let mid = -PI + (b as f64 + 0.5) / bin_scale;
                let i = segments.partition_point(|s| s.a0 <= mid);
                i.saturating_sub(1).min(segments.len() - 1) as u32
            })
            .collect();
        Self {
            name,
            breakpoints,
            segments,
            bins,
            bin_scale,
        }
    }

    /// Parse a **full-range** (−180..180°) CSV table (format of
    /// [`SectionColumns::from_csv_str`]) and build the table.
    pub fn from_csv_str(name: &str, text: &str) -> Result<Self, AeroError> {
        Self::from_columns(&SectionColumns::from_csv_str(name, text)?)
    }

    /// Parse 0..180° CSV data of a **symmetric** section, complete it by
    /// symmetry ([`SectionColumns::symmetric_completion`]) and build the
    /// table.
    pub fn from_symmetric_half_csv_str(name: &str, text: &str) -> Result<Self, AeroError> {
        Self::from_columns(&SectionColumns::from_csv_str(name, text)?.symmetric_completion()?)
    }

    /// The quarter-chord cm column of the default NACA 0012 tables over
    /// 0..180°: Lazauskas (SK81, Re 360k) for 0..22°, then Critzos TN 3361
    /// (0..180° half, linear zero offset removed) from 25°.
    pub fn naca0012_default_cm_half() -> Result<Column, AeroError> {
        let laz = SectionColumns::from_csv_str(
            "naca0012_sheldahl-klimas-lazauskas_cm-only_re360k",
            LAZAUSKAS_CM_360K,
        )?
        .cm;
        let critzos_name = "naca0012_critzos-tn3361_re1800k";
        let critzos = SectionColumns::from_csv_str(critzos_name, CRITZOS_1800K)?.cm;
        let bad = |problem: &str| AeroError::Table {
            table: critzos_name.into(),
            problem: problem.into(),
        };
        let critzos = critzos
            .restricted(0.0, 180.0)
            .without_linear_offset(0.0, 180.0)
            .ok_or_else(|| bad("cm does not cover 0..180 deg"))?
            .restricted(25.0, 180.0);
        laz.restricted(0.0, 22.0)
            .joined(&critzos)
            .ok_or_else(|| bad("Lazauskas and Critzos cm do not join"))
    }

    /// The cm column of the default NACA 0012 tables over 0..180°: XFOIL's
    /// clean cm (Re 2.5 × 10⁵) for 0..10°, joined over 2° to
    /// [`Self::naca0012_default_cm_half`] ([`super::fused::smooth_clean_cm`]).
    pub fn naca0012_smooth_cm_half() -> Result<Column, AeroError> {
        let polars = super::fused::XfoilPolars::naca0012_flap40()?;
        super::fused::smooth_clean_cm(&polars, &Self::naca0012_default_cm_half()?)
    }

    /// NACA 0012 with cl and cd from the Sheldahl–Klimas table at the given
    /// Reynolds number and the default cm (Lazauskas Re 360k + corrected
    /// Critzos, for every Re), completed by symmetry. Named
    /// `naca0012_re160k` / `naca0012_re360k` / `naca0012_re700k`.
    pub fn naca0012_sheldahl_klimas(re: SheldahlKlimasRe) -> Self {
        let (name, text) = match re {
            SheldahlKlimasRe::Re160k => ("naca0012_re160k", SK_160K),
            SheldahlKlimasRe::Re360k => ("naca0012_re360k", SK_360K),
            SheldahlKlimasRe::Re700k => ("naca0012_re700k", SK_700K),
        };
        Self::naca0012_assembled(name, text)
            .expect("compiled-in NACA 0012 data are valid (checked by the unit tests)")
    }

    /// The default NACA 0012 table, named `naca0012`: cl, cd from
    /// Sheldahl–Klimas Re 360k; cm from Lazauskas (0..22°) joined to the
    /// offset-corrected Critzos TN 3361 cm (25..180°); completed by symmetry
    /// to −180..180°. See the module documentation and
    /// `src/aero/data/README.md`.
    pub fn naca0012_default() -> Self {
        Self::naca0012_assembled("naca0012", SK_360K)
            .expect("compiled-in NACA 0012 data are valid (checked by the unit tests)")
    }

    /// NACA 0012 as [`Self::naca0012_default`] but with the smooth cm of
    /// [`Self::naca0012_smooth_cm_half`] (XFOIL's clean cm for 0..10°),
    /// named `naca0012_xfoil_cm`: the wing section of the `fused` profile.
    pub fn naca0012_xfoil_cm() -> Self {
        Self::naca0012_assembled_with("naca0012_xfoil_cm", SK_360K, true)
            .expect("compiled-in NACA 0012 data are valid (checked by the unit tests)")
    }

    fn naca0012_assembled(name: &str, sk_text: &str) -> Result<Self, AeroError> {
        Self::naca0012_assembled_with(name, sk_text, false)
    }

    fn naca0012_assembled_with(
        name: &str,
        sk_text: &str,
        smooth_cm: bool,
    ) -> Result<Self, AeroError> {
        let sk = SectionColumns::from_csv_str(name, sk_text)?;
        let half = SectionColumns {
            name: name.to_string(),
            cl: sk.cl,
            cd: sk.cd,
            cm: if smooth_cm {
                Self::naca0012_smooth_cm_half()?
            } else {
                Self::naca0012_default_cm_half()?
            },
        };
        Self::from_columns(&half.symmetric_completion()?)
    }

    /// A compiled-in table by name (see [`TABLE_NAMES`]): `naca0012` (the
    /// default), `naca0012_re160k`, `naca0012_re360k`, `naca0012_re700k`.
    pub fn by_name(name: &str) -> Result<Self, AeroError> {
        match name {
            "naca0012" => Ok(Self::naca0012_default()),
            "naca0012_re160k" => Ok(Self::naca0012_sheldahl_klimas(SheldahlKlimasRe::Re160k)),
            "naca0012_re360k" => Ok(Self::naca0012_sheldahl_klimas(SheldahlKlimasRe::Re360k)),
            "naca0012_re700k" => Ok(Self::naca0012_sheldahl_klimas(SheldahlKlimasRe::Re700k)),
            "naca0012_xfoil_cm" => Ok(Self::naca0012_xfoil_cm()),
            _ => Err(AeroError::UnknownTable {
                name: name.to_string(),
                known: TABLE_NAMES.join(", "),
            }),
        }
    }

    /// The table's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The merged breakpoints, from alpha = −π to alpha = π (the last row
    /// repeats the first row's coefficients).
    pub fn breakpoints(&self) -> &[Breakpoint] {
        &self.breakpoints
    }

    /// Coefficients at `alpha` (rad). Any finite alpha is wrapped into
    /// `[-π, π)` first (so `coeffs(a) == coeffs(a + 2π)` up to rounding of
    /// the wrap); a non-finite alpha gives NaN coefficients. Exact at the
    /// breakpoints, linear in between, continuous everywhere including ±π.
    #[inline(always)]
    pub fn coeffs(&self, alpha: f64) -> SectionCoeffs {
        let a = wrap_pi(alpha);
        let segs = &self.segments;
        let nseg = segs.len();
        // NaN casts to 0, large values saturate; both are then clamped.
        let b = ((a + PI) * self.bin_scale) as usize;
        let mut i = self.bins[b.min(self.bins.len() - 1)] as usize;
        while i + 1 < nseg && a >= segs[i + 1].a0 {
            i += 1;
        }
        while i > 0 && a < segs[i].a0 {
            i -= 1;
        }
        let s = &segs[i];
        let t = (a - s.a0) * s.inv_h;
        SectionCoeffs {
            cl: s.cl0 + t * s.dcl,
            cd: s.cd0 + t * s.dcd,
            cm: s.cm0 + t * s.dcm,
        }
    }
}

#[cfg(test)]
mod tests;
