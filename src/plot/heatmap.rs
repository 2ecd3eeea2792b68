//! Maps of a scalar (or a category) over a rectilinear 2-D grid.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axis::{data_range, Axis};
use super::{label_font, write_svg, Area, Fail, PlotError, PALETTE};

/// Colour of cells with no value (infeasible points).
const NO_VALUE: RGBColor = RGBColor(200, 200, 200);

/// Write a colour map of `values[iy][ix]` over the grid `xs × ys` (cell centres,
/// strictly increasing), with a colour bar labelled `colorbar_label`.
/// `None` (or non-finite) cells are drawn grey.
#[allow(clippy::too_many_arguments)]
pub fn write_heatmap(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    ys: &[f64],
    values: &[Vec<Option<f64>>],
    colorbar_label: &str,
) -> Result<(), PlotError> {
    let finite = |v: &Option<f64>| v.filter(|v| v.is_finite());
    let vr = data_range(values.iter().flatten().filter_map(finite), false, false);
    let color = |ix: usize, iy: usize| match finite(&values[iy][ix]) {
        Some(v) => colormap((v - vr.start) / (vr.end - vr.start)),
        None => NO_VALUE,
    };
    write_svg(path, (1050, 650), |root| {
        check_grid(xs, ys, values)?;
        let (map, side) = split(root, title, 150)?;
        draw_grid(&map, x_label, y_label, xs, ys, color)?;
        // Colour bar: a narrow chart, same margins as the map so the heights match.
        let mut bar = ChartBuilder::on(&side)
            .margin(14)
            .margin_left(10)
            .x_label_area_size(50)
            .set_label_area_size(LabelAreaPosition::Right, 80)
            .build_cartesian_2d(Axis::new(0.0..1.0, false), Axis::new(vr.clone(), false))?;
        let n = 128;
        let step = (vr.end - vr.start) / n as f64;
        bar.draw_series((0..n).map(|k| {
            let v0 = vr.start + k as f64 * step;
            let c = colormap((k as f64 + 0.5) / n as f64);
            Rectangle::new([(0.0, v0), (1.0, v0 + step)], c.filled())
        }))?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(label_font(15))
            .axis_desc_style(label_font(18))
            .y_desc(colorbar_label)
            .draw()?;
        Ok(())
    })
}

/// Write a map of `categories[iy][ix]` (an index into `names`) over the grid
/// `xs × ys`, with a legend of the names; `None` cells are grey ("infeasible").
#[allow(clippy::too_many_arguments)]
pub fn write_category_map<S: AsRef<str>>(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    ys: &[f64],
    categories: &[Vec<Option<usize>>],
    names: &[S],
) -> Result<(), PlotError> {
    let longest = names
        .iter()
        .map(|s| s.as_ref().chars().count())
        .max()
        .unwrap_or(0);
    let side_w = (70 + 9 * longest.max(10) as u32).min(400);
    let color = |ix: usize, iy: usize| match categories[iy][ix] {
        Some(c) => PALETTE[c % PALETTE.len()],
        None => NO_VALUE,
    };
    write_svg(path, (900 + side_w, 650), |root| {
        check_grid(xs, ys, categories)?;
        if let Some(c) = categories
            .iter()
            .flatten()
            .flatten()
            .find(|&&c| c >= names.len())
        {
            return Err(Fail::Input(format!(
                "category {c} has no name ({} names)",
                names.len()
            )));
        }
        let (map, side) = split(root, title, side_w)?;
        draw_grid(&map, x_label, y_label, xs, ys, color)?;
        let mut entries: Vec<(&str, RGBColor)> = names
            .iter()
            .enumerate()
            .map(|(k, s)| (s.as_ref(), PALETTE[k % PALETTE.len()]))
            .collect();
        if categories.iter().flatten().any(Option::is_none) {
            entries.push(("infeasible", NO_VALUE));
        }
        let font = label_font(16).pos(Pos::new(HPos::Left, VPos::Center));
        for (k, (name, c)) in entries.into_iter().enumerate() {
            let y = 40 + 28 * k as i32;
            side.draw(&Rectangle::new([(10, y - 9), (28, y + 9)], c.filled()))?;
            side.draw(&Text::new(name, (38, y), font.clone()))?;
        }
        Ok(())
    })
}

fn check_grid<T>(xs: &[f64], ys: &[f64], cells: &[Vec<T>]) -> Result<(), Fail> {
    let increasing = |v: &[f64]| {
        !v.is_empty() && v.iter().all(|x| x.is_finite()) && v.windows(2).all(|w| w[0] < w[1])
    };
    if !increasing(xs) || !increasing(ys) {
        return Err(Fail::Input(
            "grid coordinates must be finite, non-empty and strictly increasing".into(),
        ));
    }
    if cells.len() != ys.len() || cells.iter().any(|row| row.len() != xs.len()) {
        let msg = format!(
            "cells must be {} rows of {} (indexed [iy][ix])",
            ys.len(),
            xs.len()
        );
        return Err(Fail::Input(msg));
    }
    Ok(())
}

/// Global title on top, then the map on the left and a `side_w` wide strip on the right.
fn split<'a>(root: &Area<'a>, title: &str, side_w: u32) -> Result<(Area<'a>, Area<'a>), Fail> {
    let area = if title.is_empty() {
        root.clone()
    } else {
        root.titled(title, ("sans-serif", 26))?
    };
    let w = area.dim_in_pixel().0;
    Ok(area.split_horizontally(w.saturating_sub(side_w)))
}

/// Cell boundaries around the centres `v`: midpoints, half a step beyond the ends.
fn edges(v: &[f64]) -> Vec<f64> {
    if v.len() == 1 {
        return vec![v[0] - 0.5, v[0] + 0.5];
    }
    let n = v.len();
    let mut e = vec![v[0] - 0.5 * (v[1] - v[0])];
    e.extend(v.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    e.push(v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]));
    e
}

fn draw_grid(
    area: &Area<'_>,
    x_label: &str,
    y_label: &str,
    xs: &[f64],
    ys: &[f64],
    color: impl Fn(usize, usize) -> RGBColor,
) -> Result<(), Fail> {
    let (ex, ey) = (edges(xs), edges(ys));
    let (nx, ny) = (xs.len(), ys.len());
    let mut chart = ChartBuilder::on(area)
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(75)
        .build_cartesian_2d(
            Axis::new(ex[0]..ex[nx], false),
            Axis::new(ey[0]..ey[ny], false),
        )?;
    let (ex, ey, color) = (&ex, &ey, &color);
    chart.draw_series((0..ny).flat_map(|iy| {
        (0..nx).map(move |ix| {
            Rectangle::new(
                [(ex[ix], ey[iy]), (ex[ix + 1], ey[iy + 1])],
                color(ix, iy).filled(),
            )
        })
    }))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style(label_font(15))
        .axis_desc_style(label_font(18))
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()?;
    Ok(())
}

/// Viridis-like colour for `t` in [0, 1].
fn colormap(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68., 1., 84.),
        (59., 82., 139.),
        (33., 145., 140.),
        (94., 201., 98.),
        (253., 231., 37.),
    ];
    let s = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |u: f64, v: f64| (u + f * (v - u)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
