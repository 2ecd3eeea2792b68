//! Mission outputs: a terminal summary line, `report.json`, a CSV time
//! series, SVG plots like the paper's Figs. 9–15, and JUnit XML.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::run::MissionResult;
use super::spectra::KAPPA_THRESHOLD;
use crate::dynamics::POS;
use crate::plot::{self, Panel, RefLine, Series};

/// Column header of [`summary_line`] rows.
pub const TABLE_HEADER: &str =
    "result mission                                 α rms°    α max°    β rms°    β max°    roll°   T [g]  result details";

/// One summary line: PASS/FAIL, name, tracking (deg), max roll (deg),
/// thrust (g), and the reason.
pub fn summary_line(r: &MissionResult) -> String {
    let verdict = if r.passed() {
        "PASS"
    } else if r.flown() {
        "FAIL"
    } else {
        "ERROR"
    };
    match &r.metrics {
        Some(m) => format!(
            "{verdict:<6} {:<38} {:>7.3} {:>9.3} {:>9.3} {:>9.3} {:>8.2} {:>7.3}  {}, {}",
            r.spec.name,
            m.alpha.rms.to_degrees(),
            m.alpha.max.to_degrees(),
            m.beta.rms.to_degrees(),
            m.beta.max.to_degrees(),
            m.roll_abs_max.to_degrees(),
            m.thrust_max_g,
            if m.quasisteady {
                "quasisteady"
            } else {
                "UNSTEADY"
            },
            r.reason()
        ),
        None => format!("{verdict:<6} {:<38} {}", r.spec.name, r.reason()),
    }
}

/// `report.json`: the spec as flown, the verdict, the metrics, the checks
/// and the spectra.
#[derive(Serialize)]
pub struct MissionReport<'a> {
    name: &'a str,
    description: &'a str,
    source: Option<String>,
    passed: bool,
    reason: String,
    error: &'a Option<String>,
    duration_s: f64,
    wall_s: f64,
    realtime_factor: f64,
    vehicle: &'a super::spec::VehicleSpec,
    path: &'a crate::guidance::path::TargetPath,
    run: &'a super::spec::RunSpec,
    criteria: &'a super::spec::Criteria,
    wind: &'a Option<crate::atmosphere::WindSettings>,
    faults: &'a [super::spec::FaultSpec],
    metrics: &'a Option<super::run::Metrics>,
    checks: &'a [super::run::Check],
    /// What the feedback did: its largest and RMS share per input (in the
    /// order of `feedback_inputs`), ticks and counters.
    feedback: &'a super::run::FeedbackReport,
    feedback_inputs: [&'static str; crate::guidance::feedback::N_INPUTS],
    spectra: &'a [super::spectra::SurfaceSpectrum],
    kappa_threshold: f64,
}

/// The JSON report of a mission flown in `wall_s` of wall clock.
pub fn report_json(r: &MissionResult, wall_s: f64) -> MissionReport<'_> {
    MissionReport {
        name: &r.spec.name,
        description: &r.spec.description,
        source: r.spec.source.as_ref().map(|p| p.display().to_string()),
        passed: r.passed(),
        reason: r.reason(),
        error: &r.error,
        duration_s: r.spec.run.duration,
        wall_s,
        realtime_factor: if wall_s > 0.0 {
            r.spec.run.duration / wall_s
        } else {
            0.0
        },
        vehicle: &r.spec.vehicle,
        path: &r.spec.path,
        run: &r.spec.run,
        criteria: &r.spec.criteria,
        wind: &r.spec.wind,
        faults: &r.spec.faults,
        metrics: &r.metrics,
        checks: &r.checks,
        feedback: &r.feedback,
        feedback_inputs: crate::guidance::feedback::INPUT_NAMES,
        spectra: &r.spectra,
        kappa_threshold: KAPPA_THRESHOLD,
    }
}

/// The CSV time series.
pub fn timeseries_csv(r: &MissionResult) -> String {
    let mut s = String::from(
        "t_s,alpha_tg_rad,beta_tg_rad,roll_tg_rad,alpha_rad,beta_rad,roll_rad,airspeed_mps,x_n_m,y_e_m,z_d_m,",
    );
    for (i, n) in crate::guidance::actuator::CHANNEL_NAMES.iter().enumerate() {
        let _ = write!(s, "{n}_{},", if i == 0 { "n" } else { "rad" });
    }
    s.push_str("clamped,limiting_control");
    for n in &r.surfaces {
        let _ = write!(s, ",tip_alpha_{n}_rad,tip_speed_{n}_mps");
    }
    s.push('\n');
    for m in &r.samples {
        let u = &m.u;
        let _ = write!(
            s,
            "{:.4},{:.7},{:.7},{:.7},{:.7},{:.7},{:.7},{:.5},{:.4},{:.4},{:.4},",
            m.t,
            m.target.0,
            m.target.1,
            m.target.2,
            m.response.0,
            m.response.1,
            m.response.2,
            m.airspeed,
            m.x[POS],
            m.x[POS + 1],
            m.x[POS + 2],
        );
        // The nine actuator channels (thrust in N to 5 decimals, angles in
        // rad to 7).
        for (i, v) in crate::guidance::actuator::to_channels(u).iter().enumerate() {
            let _ = write!(s, "{v:.*},", if i == 0 { 5 } else { 7 });
        }
        let _ = write!(s, "{},{}", m.clamped as u8, m.limiting.unwrap_or(""));
        for (a, v) in &m.tips {
            let _ = write!(s, ",{a:.7},{v:.5}");
        }
        s.push('\n');
    }
    s
}

/// Write report.json, timeseries.csv and the plots into `dir`.
pub fn write_outputs(r: &MissionResult, dir: &Path, wall_s: f64) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    // A mission that no longer flies (or fails before its first sample)
    // leaves no plots of an earlier run beside its new report.
    for f in OUTPUT_FILES {
        match std::fs::remove_file(dir.join(f)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    std::fs::write(
        dir.join("report.json"),
        serde_json::to_string_pretty(&report_json(r, wall_s)).unwrap_or_default(),
    )?;
    std::fs::write(dir.join("timeseries.csv"), timeseries_csv(r))?;
    if !r.samples.is_empty() {
        write_plots(r, dir).map_err(|e| std::io::Error::other(e.to_string()))?;
    }
    Ok(())
}

/// The files [`write_outputs`] writes in a mission's folder.
pub const OUTPUT_FILES: [&str; 7] = [
    "report.json",
    "timeseries.csv",
    "locus.svg",
    "tracking.svg",
    "controls.svg",
    "tip_alpha.svg",
    "spectra.svg",
];

fn write_plots(r: &MissionResult, dir: &Path) -> Result<(), plot::PlotError> {
    let deg = |v: f64| v.to_degrees();
    let t: Vec<f64> = r.samples.iter().map(|s| s.t).collect();
    let col = |f: &dyn Fn(&super::run::MissionSample) -> f64| {
        r.samples.iter().map(f).collect::<Vec<f64>>()
    };
    let name = &r.spec.name;
    // Fig. 9A/11A: target and response loci in (β, α).
    let locus = Panel::new(
        format!("{name}: target vs response"),
        "sideslip β [deg]",
        "angle of attack α [deg]",
    )
    .with_series(
        Series::new(
            "target",
            col(&|s| deg(s.target.1)),
            col(&|s| deg(s.target.0)),
        )
        .dashed(),
    )
    .with_series(Series::new(
        "response",
        col(&|s| deg(s.response.1)),
        col(&|s| deg(s.response.0)),
    ));
    plot::write_xy(&dir.join("locus.svg"), &locus)?;
    // Histories: α, β, roll (Fig. 10A–C, 11B).
    let hist = vec![
        Panel::new("Angle of attack", "t [s]", "deg")
            .with_series(Series::new("target", t.clone(), col(&|s| deg(s.target.0))).dashed())
            .with_series(Series::new(
                "response",
                t.clone(),
                col(&|s| deg(s.response.0)),
            )),
        Panel::new("Sideslip", "t [s]", "deg")
            .with_series(Series::new("target", t.clone(), col(&|s| deg(s.target.1))).dashed())
            .with_series(Series::new(
                "response",
                t.clone(),
                col(&|s| deg(s.response.1)),
            )),
        Panel::new("Roll", "t [s]", "deg")
            .with_series(Series::new("target", t.clone(), col(&|s| deg(s.target.2))).dashed())
            .with_series(Series::new(
                "response",
                t.clone(),
                col(&|s| deg(s.response.2)),
            )),
        Panel::new("Airspeed", "t [s]", "m/s").with_series(Series::new(
            "airspeed",
            t.clone(),
            col(&|s| s.airspeed),
        )),
    ];
    plot::write_panels(
        &dir.join("tracking.svg"),
        &format!("{name}: tracking"),
        &hist,
        2,
    )?;
    // Controls (Fig. 12C).
    let ctl = vec![
        Panel::new("Surfaces", "t [s]", "deg")
            .with_series(Series::new(
                "elevator",
                t.clone(),
                col(&|s| deg(s.u.elevator)),
            ))
            .with_series(Series::new("rudder", t.clone(), col(&|s| deg(s.u.rudder)))),
        Panel::new("Thrust", "t [s]", "N").with_series(Series::new(
            "thrust",
            t.clone(),
            col(&|s| s.u.thrust),
        )),
        Panel::new("Dihedral", "t [s]", "deg")
            .with_series(Series::new(
                "left",
                t.clone(),
                col(&|s| deg(s.u.left.angles[1])),
            ))
            .with_series(Series::new(
                "right",
                t.clone(),
                col(&|s| deg(s.u.right.angles[1])),
            )),
        Panel::new("Incidence and sweep", "t [s]", "deg")
            .with_series(Series::new(
                "left incidence",
                t.clone(),
                col(&|s| deg(s.u.left.angles[2])),
            ))
            .with_series(Series::new(
                "right incidence",
                t.clone(),
                col(&|s| deg(s.u.right.angles[2])),
            ))
            .with_series(Series::new(
                "left sweep",
                t.clone(),
                col(&|s| deg(s.u.left.angles[0])),
            ))
            .with_series(Series::new(
                "right sweep",
                t.clone(),
                col(&|s| deg(s.u.right.angles[0])),
            )),
    ];
    plot::write_panels(
        &dir.join("controls.svg"),
        &format!("{name}: commands"),
        &ctl,
        2,
    )?;
    // Tip angles of attack (Fig. 9B/10D/11C) and their κ spectra (9C/10E/11D).
    let mut tips = Panel::new(
        format!("{name}: lifting-surface tip effective angle of attack"),
        "t [s]",
        "deg",
    );
    for (i, n) in r.surfaces.iter().enumerate() {
        tips = tips.with_series(Series::new(
            n.clone(),
            t.clone(),
            col(&|s| deg(s.tips[i].0)),
        ));
    }
    plot::write_xy(&dir.join("tip_alpha.svg"), &tips)?;
    let mut spec_panel = Panel::new(
        format!("{name}: reduced-frequency spectra (min/max-V bounds)"),
        "reduced frequency κ",
        "amplitude [deg]",
    );
    spec_panel.log_x = true;
    spec_panel.log_y = true;
    spec_panel
        .v_lines
        .push(RefLine::new(KAPPA_THRESHOLD, "κ = 0.01"));
    for (i, s) in r.spectra.iter().enumerate() {
        let amp: Vec<f64> = s.amplitude.iter().map(|a| a.to_degrees()).collect();
        spec_panel = spec_panel
            .with_series(
                Series::new(
                    format!("{} (κ hi)", s.surface),
                    s.kappa_hi.clone(),
                    amp.clone(),
                )
                .with_color(i),
            )
            .with_series(
                Series::new(format!("{} (κ lo)", s.surface), s.kappa_lo.clone(), amp)
                    .with_color(i)
                    .dashed(),
            );
        if let (Some(p), true) = (r.spec.path.period(), i == 0) {
            let w = std::f64::consts::TAU / p;
            let semis = s
                .kappa_hi
                .first()
                .zip(s.omega.first())
                .map(|(k, o)| k / o)
                .unwrap_or(0.0);
            spec_panel
                .v_lines
                .push(RefLine::new(semis * w, "target 1/T"));
        }
    }
    plot::write_xy(&dir.join("spectra.svg"), &spec_panel)?;
    Ok(())
}

/// Text as XML 1.0 character data or attribute value: the markup
/// characters escaped, and the control characters XML 1.0 cannot carry at
/// all (anything below U+0020 but tab, newline and carriage return; a spec
/// name may hold one) written as U+FFFD.
fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\t' | '\n' | '\r' => o.push(c),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => o.push('\u{FFFD}'),
            c => o.push(c),
        }
    }
    o
}

/// JUnit XML for CI (one test case per mission): a mission that flew and
/// missed its criteria (or departed) is a `<failure>`; one that never flew
/// (its initial trim refused, no vehicle answering over MAVLink) an
/// `<error>`, as CI systems tell a broken test from a failing one.
pub fn junit_xml(results: &[(MissionResult, f64)]) -> String {
    let errors = results.iter().filter(|(r, _)| !r.flown()).count();
    let failures = results
        .iter()
        .filter(|(r, _)| !r.passed() && r.flown())
        .count();
    let total: f64 = results.iter().map(|(_, w)| w).sum();
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n<testsuite name=\"morphwing missions\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\" time=\"{total:.3}\">\n",
        results.len()
    );
    for (r, w) in results {
        let src = r
            .spec
            .source
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        let _ = write!(
            s,
            "  <testcase classname=\"mission\" name=\"{}\" file=\"{}\" time=\"{w:.3}\">",
            xml_escape(&r.spec.name),
            xml_escape(&src)
        );
        if !r.flown() {
            let _ = write!(
                s,
                "<error message=\"{}\">{}</error>",
                xml_escape(&r.reason()),
                xml_escape(&summary_line(r))
            );
        } else if !r.passed() {
            let _ = write!(
                s,
                "<failure message=\"{}\">{}</failure>",
                xml_escape(&r.reason()),
                xml_escape(&summary_line(r))
            );
        } else {
            let _ = write!(
                s,
                "<system-out>{}</system-out>",
                xml_escape(&summary_line(r))
            );
        }
        s.push_str("</testcase>\n");
    }
    s.push_str("</testsuite>\n</testsuites>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::MissionSpec;

    const HOLD: &str = r#"
name = "hold"
[vehicle]
speed = 25.0
[path]
kind = "hold"
alpha = 0.05
beta = 0.0
[run]
duration = 0.2
[criteria]
alpha_rms_max = 1.0
"#;

    #[test]
    fn junit_tells_a_mission_that_never_flew_from_one_that_failed_and_stays_xml() {
        let spec = MissionSpec::from_toml_str(HOLD, "hold.toml").unwrap();
        let flown = crate::mission::run_mission(&spec);
        assert!(flown.passed(), "{}", flown.reason());
        let mut failing = spec.clone();
        failing.name = "tight".into();
        failing.criteria.alpha_rms_max = Some(0.0);
        let failing = crate::mission::run_mission(&failing);
        assert!(failing.flown() && !failing.passed());
        let mut odd = spec.clone();
        odd.name = "ctl\u{1}x<&>".into();
        // A flight that departs before its evaluation window has samples
        // but no metrics: it flew and failed.
        let mut early = spec.clone();
        early.name = "early".into();
        early.criteria.window = Some([0.15, 0.2]);
        let mut early = crate::mission::run_mission(&early);
        early.samples.truncate(3);
        early.metrics = None;
        early.error = Some("departed from controlled flight at t = 0.06 s".into());
        assert!(early.flown() && summary_line(&early).starts_with("FAIL"));
        let never = MissionResult::failed(&odd, "initial trim: refused".into(), 0.0);
        assert!(!never.flown() && summary_line(&never).starts_with("ERROR"));
        let xml = junit_xml(&[(flown, 0.1), (failing, 0.1), (early, 0.1), (never, 0.0)]);
        assert!(
            xml.contains("tests=\"4\" failures=\"2\" errors=\"1\""),
            "{xml}"
        );
        assert_eq!(xml.matches("<failure ").count(), 2, "{xml}");
        assert_eq!(xml.matches("<error ").count(), 1, "{xml}");
        // No character XML 1.0 cannot carry; the markup escaped.
        assert!(xml.chars().all(|c| c >= ' ' || c == '\n'), "{xml:?}");
        assert!(xml.contains("ctl\u{FFFD}x&lt;&amp;&gt;"), "{xml}");
    }

    #[test]
    fn a_mission_folder_keeps_no_plots_of_an_earlier_run() {
        let dir = std::env::temp_dir().join(format!("mw_outputs_{}", std::process::id()));
        let spec = MissionSpec::from_toml_str(HOLD, "hold.toml").unwrap();
        let r = crate::mission::run_mission(&spec);
        write_outputs(&r, &dir, r.wall_s).unwrap();
        assert!(dir.join("locus.svg").exists());
        let never = MissionResult::failed(&spec, "initial trim: refused".into(), 0.0);
        write_outputs(&never, &dir, 0.0).unwrap();
        assert!(!dir.join("locus.svg").exists() && dir.join("report.json").exists());
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
                .unwrap();
        assert_eq!(j["passed"], false);
        // The report carries the spec's air and faults and the feedback.
        write_outputs(&r, &dir, r.wall_s).unwrap();
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
                .unwrap();
        for k in ["wind", "faults", "feedback", "feedback_inputs"] {
            assert!(j.get(k).is_some(), "{k} missing from report.json");
        }
        assert_eq!(j["feedback"]["max_delta"].as_array().map(Vec::len), Some(6));
        std::fs::remove_dir_all(&dir).ok();
    }
}
