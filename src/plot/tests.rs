use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::axis::{clip_polyline, data_range, fmt_num};
use super::*;

fn temp_svg(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!(
        "morphwing_plot_{}_{}_{n}.svg",
        std::process::id(),
        name
    ))
}

/// Read, delete, and check the SVG envelope.
fn read_svg(path: &Path) -> String {
    let s = std::fs::read_to_string(path).unwrap();
    std::fs::remove_file(path).ok();
    assert!(s.starts_with("<svg"), "{}", &s[..s.len().min(200)]);
    assert!(s.trim_end().ends_with("</svg>"));
    assert_eq!(s.matches("<text").count(), s.matches("</text>").count());
    s
}

fn has_text(svg: &str, text: &str) -> bool {
    // plotters-svg writes `<text …>\nTEXT\n</text>`.
    svg.contains(&format!(">\n{text}\n</text>"))
}

fn polylines(svg: &str) -> usize {
    svg.matches("<polyline").count()
}

fn time_history(n: usize, f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let y = t.iter().map(|&t| f(t)).collect();
    (t, y)
}

#[test]
fn panels_grid_with_text_legend_and_reference_lines() {
    let (t, a) = time_history(300, |t| (3.0 * t).sin());
    let (_, b) = time_history(300, |t| (3.0 * t).cos());
    let mut with_nan = b.clone();
    with_nan[100] = f64::NAN;
    with_nan[200] = f64::INFINITY;
    let mut damping = Panel::new("Damping", "time [s]", "ζ [-]")
        .with_series(Series::new("alpha", t.clone(), a.clone()))
        .with_series(Series::new("alpha_cmd", t.clone(), b.clone()).dashed());
    damping.h_lines.push(RefLine::new(0.5, "κ = 0.01"));
    damping.v_lines.push(RefLine::new(1.0, "step"));
    let panels = vec![
        damping,
        Panel::new("With gaps", "time [s]", "q [rad/s]").with_series(Series::new(
            "q",
            t.clone(),
            with_nan,
        )),
        Panel::new("Constant", "time [s]", "V [m/s]").with_series(Series::new(
            "V",
            t.clone(),
            vec![15.0; t.len()],
        )),
        Panel::new("Empty", "time [s]", "nothing").with_series(Series::new("none", vec![], vec![])),
        Panel::new("No series", "x", "y"),
    ];
    let path = temp_svg("panels");
    write_panels(&path, "Step response <test> & more", &panels, 2).unwrap();
    let svg = read_svg(&path);
    assert!(has_text(&svg, "Step response &lt;test&gt; &amp; more"));
    for text in [
        "Damping",
        "time [s]",
        "ζ [-]",
        "q [rad/s]",
        "alpha",
        "alpha_cmd",
        "κ = 0.01",
        "step",
        "15",
    ] {
        assert!(has_text(&svg, text), "missing text {text}");
    }
    // Legend only for the panel with two series.
    assert!(!has_text(&svg, "q") && !has_text(&svg, "V"));
    // Panel 1: α, α_cmd (dashed: one polyline per dash), 2 legend glyph pieces each;
    // q split in 3 by NaN/inf; V.
    let n = polylines(&svg);
    assert!(n >= 10, "{n} polylines");
    assert!(svg.contains(r##"stroke="#1F77B4""##) && svg.contains(r##"stroke="#FF7F0E""##));
    // Gridlines light grey.
    assert!(svg.contains("#D7D7D7"));
}

#[test]
fn xy_and_log_axes() {
    let f: Vec<f64> = (1..=200).map(|i| 0.05 * i as f64).collect();
    let p: Vec<f64> = f.iter().map(|f| 1.0 / (1.0 + f * f)).collect();
    let mut spectrum = Panel::new("PSD", "frequency [Hz]", "power")
        .with_series(Series::new("p", f.clone(), p.clone()))
        .with_series(
            Series::new("with zero", vec![0.0, 1.0, 2.0], vec![1.0, 0.0, 0.5]).with_color(3),
        );
    spectrum.log_x = true;
    spectrum.log_y = true;
    let path = temp_svg("log");
    write_xy(&path, &spectrum).unwrap();
    let svg = read_svg(&path);
    for text in [
        "PSD",
        "frequency [Hz]",
        "power",
        "0.01",
        "0.1",
        "1",
        "10",
        "with zero",
    ] {
        assert!(has_text(&svg, text), "missing {text}");
    }
    assert!(svg.contains("#D62728")); // colour index 3

    let mut locus = Panel::new("α–β locus", "β [deg]", "α [deg]")
        .with_series(Series::new(
            "target",
            vec![0.0, 5.0, 10.0],
            vec![0.0, 2.0, 4.0],
        ))
        .with_series(Series::new(
            "response",
            vec![0.0, 6.0, 30.0],
            vec![0.0, 2.5, 30.0],
        ));
    locus.x_range = Some((0.0, 10.0));
    locus.y_range = Some((0.0, 5.0));
    let path = temp_svg("xy");
    write_xy(&path, &locus).unwrap();
    let svg = read_svg(&path);
    assert!(has_text(&svg, "α–β locus") && has_text(&svg, "target") && has_text(&svg, "response"));
}

#[test]
fn heatmaps() {
    let xs: Vec<f64> = (0..20).map(|i| -10.0 + i as f64).collect();
    let ys: Vec<f64> = (0..15).map(|i| i as f64 * 2.0).collect();
    let values: Vec<Vec<Option<f64>>> = ys
        .iter()
        .map(|&a| {
            xs.iter()
                .map(|&b| {
                    if a + b > 30.0 {
                        None
                    } else {
                        Some(a * 0.5 - b * 0.1)
                    }
                })
                .collect()
        })
        .collect();
    let mut values_nan = values.clone();
    values_nan[0][0] = Some(f64::NAN);
    let path = temp_svg("heat");
    write_heatmap(
        &path,
        "Elevator trim",
        "β [deg]",
        "α [deg]",
        &xs,
        &ys,
        &values_nan,
        "δe [deg]",
    )
    .unwrap();
    let svg = read_svg(&path);
    for text in ["Elevator trim", "β [deg]", "α [deg]", "δe [deg]"] {
        assert!(has_text(&svg, text), "missing {text}");
    }
    assert!(svg.matches("<rect").count() >= xs.len() * ys.len() + 128);
    assert!(svg.contains("#C8C8C8"));

    // All None and a single cell still work.
    let path = temp_svg("heat_none");
    write_heatmap(&path, "", "x", "y", &[1.0], &[2.0], &[vec![None]], "z").unwrap();
    read_svg(&path);

    let cats: Vec<Vec<Option<usize>>> = values
        .iter()
        .map(|r| {
            r.iter()
                .map(|v| v.map(|v| usize::from(v > 3.0) + usize::from(v > 8.0)))
                .collect()
        })
        .collect();
    let path = temp_svg("cat");
    write_category_map(
        &path,
        "Limiting control",
        "β",
        "α",
        &xs,
        &ys,
        &cats,
        &["elevator", "aileron", "rudder"],
    )
    .unwrap();
    let svg = read_svg(&path);
    for text in [
        "Limiting control",
        "elevator",
        "aileron",
        "rudder",
        "infeasible",
    ] {
        assert!(has_text(&svg, text), "missing {text}");
    }
}

#[test]
fn errors_name_the_path() {
    let path = temp_svg("bad");
    let bad = Panel::new("", "", "").with_series(Series::new("s", vec![1.0, 2.0], vec![1.0]));
    let e = write_xy(&path, &bad).unwrap_err();
    assert!(matches!(e, PlotError::InvalidInput { .. }));
    assert!(e.to_string().contains("morphwing_plot_") && e.to_string().contains("'s'"));
    assert!(!path.exists());
    let e = write_heatmap(
        &path,
        "",
        "",
        "",
        &[2.0, 1.0],
        &[0.0],
        &[vec![None, None]],
        "",
    )
    .unwrap_err();
    assert!(matches!(e, PlotError::InvalidInput { .. }));
    let e = write_category_map(&path, "", "", "", &[1.0], &[0.0], &[vec![Some(2)]], &["a"])
        .unwrap_err();
    assert!(matches!(e, PlotError::InvalidInput { .. }));
    let mut bad_range = Panel::new("", "", "");
    bad_range.log_y = true;
    bad_range.y_range = Some((0.0, 1.0));
    assert!(matches!(
        write_xy(&path, &bad_range),
        Err(PlotError::InvalidInput { .. })
    ));
    assert!(matches!(
        write_panels(&path, "", &[], 2),
        Err(PlotError::InvalidInput { .. })
    ));
    let missing = std::env::temp_dir()
        .join("morphwing_no_such_dir_xyz")
        .join("a.svg");
    let e = write_xy(&missing, &Panel::new("", "", "")).unwrap_err();
    assert!(matches!(e, PlotError::Io { .. }) && e.to_string().contains("a.svg"));
}

#[test]
fn clipping_ranges_and_ticks() {
    let x = [0.0, 1.0, 2.0, f64::NAN, 3.0, 4.0];
    let y = [0.0, 2.0, 0.0, 0.0, 0.0, 0.5];
    let pieces = clip_polyline(&x, &y, (&(0.0..4.0), false), (&(0.0..1.0), false));
    // Up to y = 1, back in from y = 1 to (2, 0); the NaN breaks; then 3→4.
    assert_eq!(pieces.len(), 3);
    let close = |a: &[(f64, f64)], b: &[(f64, f64)]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(p, q)| (p.0 - q.0).abs() < 1e-6 && (p.1 - q.1).abs() < 1e-6)
    };
    assert!(close(&pieces[0], &[(0.0, 0.0), (0.5, 1.0)]), "{pieces:?}");
    assert!(close(&pieces[1], &[(1.5, 1.0), (2.0, 0.0)]), "{pieces:?}");
    assert!(close(&pieces[2], &[(3.0, 0.0), (4.0, 0.5)]), "{pieces:?}");
    // Entirely outside: nothing; log axes skip non-positive values.
    assert!(clip_polyline(
        &[0.0, 1.0],
        &[5.0, 6.0],
        (&(0.0..1.0), false),
        (&(0.0..1.0), false)
    )
    .is_empty());
    let pieces = clip_polyline(
        &[1.0, 2.0, 3.0, 4.0],
        &[1.0, 0.0, 1.0, 2.0],
        (&(1.0..10.0), true),
        (&(0.1..10.0), true),
    );
    assert_eq!(pieces.len(), 1);
    assert!(close(&pieces[0], &[(3.0, 1.0), (4.0, 2.0)]), "{pieces:?}");
    let r = data_range([2.0, 2.0].into_iter(), false, true);
    assert!(r.start < 2.0 && r.end > 2.0);
    assert_eq!(data_range(std::iter::empty(), false, true), 0.0..1.0);
    let r = data_range([0.02, 0.5, -1.0].into_iter(), true, true);
    assert!((r.start - 0.01).abs() < 1e-12 && (r.end - 1.0).abs() < 1e-12);
    assert_eq!(fmt_num(0.30000000000000004), "0.3");
    assert_eq!(fmt_num(-2.5), "-2.5");
    assert_eq!(fmt_num(1e-5), "1e-5");
    assert_eq!(fmt_num(250000.0), "2.5e5");
    assert_eq!(fmt_num(0.0), "0");
}
