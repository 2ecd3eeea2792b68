//! SVG charts for simulation and analysis reports.
//!
//! Pure functions: data in, an SVG file out. Built on `plotters`' SVG backend
//! without any font feature: that backend writes text as SVG `<text>` elements
//! (the viewer renders the glyphs) and plotters' built-in font-less layout
//! estimate sizes the label areas, so titles, tick labels and legends need no
//! fonts on the machine that writes the file.
//!
//! - [`write_panels`] / [`write_xy`]: line charts (time histories, loci, spectra);
//! - [`write_heatmap`] / [`write_category_map`]: maps over a 2-D grid.

mod axis;
mod heatmap;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use axis::{clip_polyline, data_range, Axis};
pub use heatmap::{write_category_map, write_heatmap};

/// Why a chart could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The data handed in cannot be charted (mismatched lengths, bad ranges, …).
    #[error("{}: invalid plot input: {message}", .path.display())]
    InvalidInput {
        /// The SVG file that was to be written.
        path: PathBuf,
        /// What is wrong with the input.
        message: String,
    },
    /// Plotters failed while laying out or drawing the chart.
    #[error("{}: drawing failed: {message}", .path.display())]
    Draw {
        /// The SVG file that was to be written.
        path: PathBuf,
        /// The plotters error.
        message: String,
    },
    /// The finished SVG could not be written.
    #[error("{}: cannot write SVG: {source}", .path.display())]
    Io {
        /// The SVG file that was to be written.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// How a series' line is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineStyle {
    /// Continuous line.
    #[default]
    Solid,
    /// Dashed line (e.g. a target or command next to the response).
    Dashed,
}

/// One line of a chart: points `(x[i], y[i])`. Non-finite points break the line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, same length as `x`.
    pub y: Vec<f64>,
    /// Solid or dashed.
    pub style: LineStyle,
    /// Palette index; `None` uses the series' position in its panel.
    pub color: Option<usize>,
}

impl Series {
    /// A solid series coloured by its position in the panel.
    pub fn new(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            name: name.into(),
            x,
            y,
            ..Default::default()
        }
    }

    /// The same series, dashed.
    pub fn dashed(mut self) -> Self {
        self.style = LineStyle::Dashed;
        self
    }

    /// The same series with palette colour `index`.
    pub fn with_color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
}

/// A labelled horizontal or vertical reference line, e.g. "κ = 0.01".
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    /// Position on the axis it crosses.
    pub value: f64,
    /// Text drawn next to the line (may be empty).
    pub label: String,
}

impl RefLine {
    /// A reference line at `value` labelled `label`.
    pub fn new(value: f64, label: impl Into<String>) -> Self {
        RefLine {
            value,
            label: label.into(),
        }
    }
}

/// One set of axes with its series. Fill the optional fields with `..Default::default()`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Panel caption (empty: none).
    pub title: String,
    /// Abscissa label.
    pub x_label: String,
    /// Ordinate label.
    pub y_label: String,
    /// The lines; a legend is drawn when there is more than one.
    pub series: Vec<Series>,
    /// Fixed x range `(min, max)`; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range `(min, max)`; `None` fits the data with 5 % padding.
    pub y_range: Option<(f64, f64)>,
    /// Horizontal reference lines (at y values).
    pub h_lines: Vec<RefLine>,
    /// Vertical reference lines (at x values).
    pub v_lines: Vec<RefLine>,
    /// Logarithmic x axis (non-positive x are skipped).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive y are skipped).
    pub log_y: bool,
}

impl Panel {
    /// An empty panel with a caption and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Default::default()
        }
    }

    /// The same panel with one more series.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
}

/// Write a figure of `panels` laid out row by row in `columns` columns, under `title`.
pub fn write_panels(
    path: &Path,
    title: &str,
    panels: &[Panel],
    columns: usize,
) -> Result<(), PlotError> {
    if panels.is_empty() || columns == 0 {
        return Err(Fail::Input("need at least one panel and one column".into()).at(path));
    }
    let cols = columns.min(panels.len());
    let rows = panels.len().div_ceil(cols);
    let (pw, ph) = if panels.len() == 1 {
        (900, 600)
    } else {
        (720, 480)
    };
    let title_h = if title.is_empty() { 0 } else { 50 };
    let size = (pw * cols as u32, ph * rows as u32 + title_h);
    write_svg(path, size, |root| {
        let area = if title.is_empty() {
            root.clone()
        } else {
            root.titled(title, ("sans-serif", 30))?
        };
        for (a, p) in area.split_evenly((rows, cols)).iter().zip(panels) {
            draw_panel(a, p)?;
        }
        Ok(())
    })
}

/// Write a single panel (its `title` is the figure caption).
pub fn write_xy(path: &Path, panel: &Panel) -> Result<(), PlotError> {
    write_panels(path, "", std::slice::from_ref(panel), 1)
}

/// Tableau-10 palette.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Internal failure, given its path by [`Fail::at`].
pub(crate) enum Fail {
    Input(String),
    Draw(String),
}

impl Fail {
    fn at(self, path: &Path) -> PlotError {
        let path = path.to_path_buf();
        match self {
            Fail::Input(message) => PlotError::InvalidInput { path, message },
            Fail::Draw(message) => PlotError::Draw { path, message },
        }
    }
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Fail {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Fail::Draw(e.to_string())
    }
}

/// Render into a string with `draw`, then write the file.
pub(crate) fn write_svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<(), Fail>,
) -> Result<(), PlotError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        let res = root
            .fill(&WHITE)
            .map_err(Fail::from)
            .and_then(|_| draw(&root));
        res.and_then(|_| root.present().map_err(Fail::from))
            .map_err(|f| f.at(path))?;
    }
    std::fs::write(path, buf).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Validate a fixed range or fit one to the data.
fn axis_range(
    fixed: Option<(f64, f64)>,
    values: impl Iterator<Item = f64>,
    log: bool,
    pad: bool,
    which: &str,
) -> Result<std::ops::Range<f64>, Fail> {
    match fixed {
        Some((lo, hi)) if lo.is_finite() && hi.is_finite() && lo < hi && (!log || lo > 0.0) => {
            Ok(lo..hi)
        }
        Some((lo, hi)) => Err(Fail::Input(format!("bad fixed {which} range ({lo}, {hi})"))),
        None => Ok(data_range(values, log, pad)),
    }
}

fn label_font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size)
        .into_font()
        .color(&RGBColor(40, 40, 40))
}

fn draw_panel(area: &Area<'_>, p: &Panel) -> Result<(), Fail> {
    for s in &p.series {
        if s.x.len() != s.y.len() {
            let (nx, ny) = (s.x.len(), s.y.len());
            return Err(Fail::Input(format!(
                "series '{}' has {nx} x but {ny} y values",
                s.name
            )));
        }
    }
    let xs = p.series.iter().flat_map(|s| s.x.iter().copied());
    let ys = p.series.iter().flat_map(|s| s.y.iter().copied());
    let xr = axis_range(
        p.x_range,
        xs.chain(p.v_lines.iter().map(|l| l.value)),
        p.log_x,
        false,
        "x",
    )?;
    let yr = axis_range(
        p.y_range,
        ys.chain(p.h_lines.iter().map(|l| l.value)),
        p.log_y,
        true,
        "y",
    )?;

    let mut builder = ChartBuilder::on(area);
    builder
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(75);
    if !p.title.is_empty() {
        builder.caption(&p.title, ("sans-serif", 22));
    }
    let mut chart = builder.build_cartesian_2d(
        Axis::new(xr.clone(), p.log_x),
        Axis::new(yr.clone(), p.log_y),
    )?;
    chart
        .configure_mesh()
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240))
        .max_light_lines(4)
        .label_style(label_font(15))
        .axis_desc_style(label_font(18))
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .draw()?;

    let ref_style = RGBColor(90, 90, 90).stroke_width(1);
    let inside = |v: f64, r: &std::ops::Range<f64>| v.is_finite() && v >= r.start && v <= r.end;
    // Horizontal lines are labelled at their left end (the legend lives at the
    // upper right), vertical ones at their top; nudged off the line by a few pixels.
    let h = p.h_lines.iter().filter(|l| inside(l.value, &yr)).map(|l| {
        let ends = [(xr.start, l.value), (xr.end, l.value)];
        (
            l,
            ends,
            ends[0],
            Pos::new(HPos::Left, VPos::Bottom),
            (6, -3),
        )
    });
    let v = p.v_lines.iter().filter(|l| inside(l.value, &xr)).map(|l| {
        let ends = [(l.value, yr.start), (l.value, yr.end)];
        (l, ends, ends[1], Pos::new(HPos::Left, VPos::Top), (4, 4))
    });
    for (l, ends, at, anchor, offset) in h.chain(v) {
        chart.draw_series(DashedLineSeries::new(ends, 6, 4, ref_style))?;
        let text = Text::new(l.label.clone(), offset, label_font(14).pos(anchor));
        chart.draw_series([EmptyElement::at(at) + text])?;
    }

    for (i, s) in p.series.iter().enumerate() {
        let color = PALETTE[s.color.unwrap_or(i) % PALETTE.len()];
        let style = color.stroke_width(2);
        let mut pieces = clip_polyline(&s.x, &s.y, (&xr, p.log_x), (&yr, p.log_y)).into_iter();
        // The first piece (possibly empty) carries the legend entry.
        for (k, piece) in std::iter::once(pieces.next().unwrap_or_default())
            .chain(pieces)
            .enumerate()
        {
            let anno = match s.style {
                LineStyle::Solid => chart.draw_series(LineSeries::new(piece, style))?,
                LineStyle::Dashed => {
                    chart.draw_series(DashedLineSeries::new(piece, 8, 5, style))?
                }
            };
            if k == 0 && p.series.len() > 1 {
                let gap = if s.style == LineStyle::Dashed { 4 } else { 0 };
                anno.label(s.name.as_str()).legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new([(0, 0), (10 - gap, 0)], style)
                        + PathElement::new([(10 + gap, 0), (20, 0)], style)
                });
            }
        }
    }
    if p.series.len() > 1 {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(label_font(15))
            .draw()?;
    }
    Ok(())
}
