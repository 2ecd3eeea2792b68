//! Axis machinery shared by the chart kinds: a linear-or-log coordinate with
//! our own tick formatting, automatic range selection and polyline clipping.

use std::ops::Range;

use plotters::coord::combinators::{IntoLogRange, LogCoord};
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;

/// One chart axis: linear, or base-10 logarithmic (values must be > 0).
pub(crate) enum Axis {
    Lin(RangedCoordf64),
    Log(LogCoord<f64>),
}

impl Axis {
    pub(crate) fn new(range: Range<f64>, log: bool) -> Self {
        if log {
            // Widen by a hair so that round-off in plotters' decade search
            // (ceil(ln(start) / ln 10)) cannot drop the end ticks.
            let range = range.start * (1.0 - 1e-9)..range.end * (1.0 + 1e-9);
            Axis::Log(range.log_scale().into())
        } else {
            Axis::Lin(range.into())
        }
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        match self {
            Axis::Lin(a) => a.map(value, limit),
            Axis::Log(a) => a.map(value, limit),
        }
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        match self {
            Axis::Lin(a) => {
                // Snap accumulated round-off (e.g. 5.5e-17) to an exact zero tick.
                let r = a.range();
                let tiny = 1e-9 * (r.end - r.start).abs();
                let mut points = a.key_points(hint);
                points
                    .iter_mut()
                    .filter(|v| v.abs() < tiny)
                    .for_each(|v| *v = 0.0);
                points
            }
            Axis::Log(a) => a.key_points(hint),
        }
    }

    fn range(&self) -> Range<f64> {
        match self {
            Axis::Lin(a) => a.range(),
            Axis::Log(a) => a.range(),
        }
    }
}

impl ValueFormatter<f64> for Axis {
    fn format(value: &f64) -> String {
        fmt_num(*value)
    }
}

/// Short tick label: 6 significant digits, exponent notation outside [1e-3, 1e5).
pub(crate) fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let r: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    if (1e-3..1e5).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

/// Forward map to "axis space" (identity, or log10); NaN for values a log axis cannot show.
pub(crate) fn fwd(v: f64, log: bool) -> f64 {
    match (log, v > 0.0) {
        (false, _) => v,
        (true, true) => v.log10(),
        (true, false) => f64::NAN,
    }
}

fn inv(v: f64, log: bool) -> f64 {
    if log {
        10f64.powf(v)
    } else {
        v
    }
}

/// Range covering the finite (and, for log, positive) `values`. Empty data gives
/// 0..1 (1..10 on log axes); a degenerate range is widened; `pad` adds 5 % each side;
/// log ranges are widened to whole decades so that tick marks exist.
pub(crate) fn data_range(values: impl Iterator<Item = f64>, log: bool, pad: bool) -> Range<f64> {
    let (mut lo, mut hi) = values
        .map(|v| fwd(v, log))
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        (lo, hi) = (0.0, 1.0);
    } else if hi - lo <= 1e-12 * lo.abs().max(hi.abs()) {
        let d = if log || lo == 0.0 {
            0.5
        } else {
            0.1 * lo.abs()
        };
        (lo, hi) = (lo - d, hi + d);
    } else if pad && !log {
        let d = 0.05 * (hi - lo);
        (lo, hi) = (lo - d, hi + d);
    }
    if log {
        (lo, hi) = (lo.floor(), hi.ceil());
    }
    inv(lo, log)..inv(hi, log)
}

/// Split the polyline `(x[i], y[i])` into pieces inside the box `xr × yr`, breaking
/// at non-finite (or, on log axes, non-positive) points. Pieces have ≥ 2 points.
pub(crate) fn clip_polyline(
    x: &[f64],
    y: &[f64],
    (xr, log_x): (&Range<f64>, bool),
    (yr, log_y): (&Range<f64>, bool),
) -> Vec<Vec<(f64, f64)>> {
    let (x0, x1) = (fwd(xr.start, log_x), fwd(xr.end, log_x));
    let (y0, y1) = (fwd(yr.start, log_y), fwd(yr.end, log_y));
    let (ex, ey) = (1e-9 * (x1 - x0).abs(), 1e-9 * (y1 - y0).abs());
    let bx = [
        x0.min(x1) - ex,
        x0.max(x1) + ex,
        y0.min(y1) - ey,
        y0.max(y1) + ey,
    ];
    let back = |(u, v): (f64, f64)| (inv(u, log_x), inv(v, log_y));

    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut flush = |cur: &mut Vec<(f64, f64)>| {
        if cur.len() >= 2 {
            out.push(cur.iter().copied().map(back).collect());
        }
        cur.clear();
    };
    let mut prev = None;
    for (&xi, &yi) in x.iter().zip(y) {
        let p = (fwd(xi, log_x), fwd(yi, log_y));
        if !(p.0.is_finite() && p.1.is_finite()) {
            flush(&mut cur);
            prev = None;
            continue;
        }
        if let Some(q) = prev {
            match clip_segment(q, p, bx) {
                Some((a, b, entered, exited)) => {
                    if entered || cur.is_empty() {
                        flush(&mut cur);
                        cur.push(a);
                    }
                    cur.push(b);
                    if exited {
                        flush(&mut cur);
                    }
                }
                None => flush(&mut cur),
            }
        }
        prev = Some(p);
    }
    flush(&mut cur);
    out
}

type Pt = (f64, f64);

/// Liang–Barsky clip of segment p→q to `[xmin, xmax, ymin, ymax]`; returns the clipped
/// endpoints and whether the start / end was moved.
fn clip_segment(p: Pt, q: Pt, b: [f64; 4]) -> Option<(Pt, Pt, bool, bool)> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pk, qk) in [
        (-dx, p.0 - b[0]),
        (dx, b[1] - p.0),
        (-dy, p.1 - b[2]),
        (dy, b[3] - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    let at = |t: f64| (p.0 + t * dx, p.1 + t * dy);
    Some((at(t0), at(t1), t0 > 0.0, t1 < 1.0))
}
