//! Mission runner tests: each can fail.

use std::path::{Path, PathBuf};
use std::process::Command;

use morphwing::mission::{run_mission, MissionSpec};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn spec(rel: &str) -> MissionSpec {
    MissionSpec::from_file(&root().join(rel)).unwrap()
}

/// A hold at a trim point tracks with (numerically) zero error: the guidance
/// commands the exact trim and the aircraft is stable there.
#[test]
fn hold_at_a_trim_point_tracks_with_zero_error() {
    let r = run_mission(&spec("mission_specs/examples/hold_trim.toml"));
    let m = r.metrics.as_ref().unwrap();
    assert!(r.error.is_none(), "{:?}", r.error);
    assert!(
        m.alpha.max < 1e-5 && m.beta.max < 1e-5 && m.roll_abs_max < 1e-5,
        "{m:?}"
    );
    assert!(r.passed());
}

/// The paper's key §6.2 finding: at the same period, yaw-axis tracking is
/// more precise (relative to the amplitude) than pitch-axis tracking, and the
/// imprecision of yaw tracking shows in roll instead.
#[test]
fn yaw_axis_tracking_beats_pitch_axis_tracking() {
    for t in [10, 20] {
        let p = run_mission(&spec(&format!(
            "mission_specs/paper/pitch_scroll_T{t}.toml"
        )));
        let y = run_mission(&spec(&format!("mission_specs/paper/yaw_scroll_T{t}.toml")));
        let (pm, ym) = (p.metrics.unwrap(), y.metrics.unwrap());
        let pitch_rel = pm.alpha.rms / 0.2;
        let yaw_rel = ym.beta.rms / 0.2;
        assert!(
            yaw_rel < 0.5 * pitch_rel,
            "T = {t}: yaw {yaw_rel:.3} vs pitch {pitch_rel:.3}"
        );
        assert!(
            ym.roll_abs_max > 10.0 * ym.beta.rms,
            "yaw imprecision should appear in roll"
        );
    }
}

/// Commands of the precomputed control path are independent of the period
/// up to time scaling (the paper's Fig. 12C).
#[test]
fn precomputed_commands_are_independent_of_the_period() {
    let a = spec("mission_specs/paper/yaw_scroll_T10.toml");
    let mut b = a.clone();
    if let morphwing::guidance::TargetPath::Scroll { period, .. } = &mut b.path {
        *period = 20.0;
    }
    b.run.duration = 60.0;
    let (ra, rb) = (run_mission(&a), run_mission(&b));
    // Compare commands at the same phase: sample k of run a ↔ 2k of run b.
    let mut worst: f64 = 0.0;
    for k in (100..1400).step_by(37) {
        let (ua, ub) = (&ra.samples[k].u, &rb.samples[2 * k].u);
        worst = worst
            .max((ua.rudder - ub.rudder).abs())
            .max((ua.left.angles[1] - ub.left.angles[1]).abs());
    }
    assert!(
        worst < 2e-3,
        "commands differ by {worst} rad at equal phase"
    );
}

/// A malformed spec fails with a message naming the file and the field.
#[test]
fn malformed_specs_get_precise_messages() {
    let dir = std::env::temp_dir().join(format!("morphwing-bad-spec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good =
        std::fs::read_to_string(root().join("mission_specs/examples/hold_trim.toml")).unwrap();
    let cases = [
        (
            "unknown.toml",
            good.replace("gamma = 0.3", "gamma = 0.3\nwingspan = 2.0"),
            "wingspan",
        ),
        (
            "negative.toml",
            good.replace("duration = 20.0", "duration = -5.0"),
            "run.duration",
        ),
        // A checked value's place, as a parse error's: the line, the caret.
        (
            "negative_caret.toml",
            good.replace("duration = 20.0", "duration = -5.0"),
            "| duration = -5.0\n       | ^^^^^^^^",
        ),
        (
            "syntax.toml",
            good.replace("[path]", "[path"),
            "syntax.toml",
        ),
        (
            "kind.toml",
            good.replace("kind = \"hold\"", "kind = \"loop\""),
            "loop",
        ),
        // The aircraft file is the spec's: one that is not there is bad
        // input (exit 2), not a failed mission.
        (
            "aircraft.toml",
            good.replace("[vehicle]", "[vehicle]\naircraft = \"no_such_aircraft.toml\""),
            "vehicle.aircraft",
        ),
        // A wrongly typed value inside the tagged `[path]`: the caret under
        // its key, the field named (toml alone points at `[path]`).
        (
            "typed.toml",
            good.replace("beta = 0.1", "beta = \"ten\""),
            "line 15, column 1\n       |\n    15 | beta = \"ten\"\n       | ^^^^\n    field `beta`: invalid type",
        ),
    ];
    for (name, text, needle) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let e = MissionSpec::from_file(&p).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
        // The binary refuses it with exit status 2 and the same message.
        let out = Command::new(env!("CARGO_BIN_EXE_morphwing"))
            .args(["mission", "run"])
            .arg(&p)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{name}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(needle));
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Each mission's report and JUnit case carry that mission's own wall time:
/// three missions flown one after another (`--jobs 1`) add up to no more
/// than the whole run, and the last, a third as long as the first, takes
/// less time than it (times from the batch's start, as before, grow).
#[test]
fn each_mission_reports_its_own_wall_time() {
    let out_dir = std::env::temp_dir().join(format!("morphwing-wall-{}", std::process::id()));
    let junit = out_dir.join("junit.xml");
    let names = [
        "paper-yaw-scroll-T10",
        "paper-yaw-scroll-T20",
        "paper-yaw-scroll-T30",
    ];
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_morphwing"))
        .args(["mission", "run", "--jobs", "1", "--out"])
        .arg(&out_dir)
        .arg("--junit")
        .arg(&junit)
        .args(names.map(|n| {
            format!(
                "mission_specs/paper/{}.toml",
                n.trim_start_matches("paper-").replace('-', "_")
            )
        }))
        .output()
        .unwrap();
    let total = start.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let walls: Vec<f64> = names
        .iter()
        .map(|n| {
            let r: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(out_dir.join(n).join("report.json")).unwrap(),
            )
            .unwrap();
            let w = r["wall_s"].as_f64().unwrap();
            let rt = r["realtime_factor"].as_f64().unwrap();
            let d = r["duration_s"].as_f64().unwrap();
            assert!(
                w > 0.0 && (rt * w - d).abs() < 1e-6 * d.max(1.0),
                "{n}: {w} s, {rt}x, {d} s"
            );
            w
        })
        .collect();
    let sum: f64 = walls.iter().sum();
    assert!(
        sum <= total,
        "missions {walls:?} s add up to {sum} s, the run took {total} s"
    );
    let xml = std::fs::read_to_string(&junit).unwrap();
    for (n, w) in names.iter().zip(&walls) {
        assert!(
            xml.contains(&format!("name=\"{n}\"")),
            "{n} in the JUnit file"
        );
        let case = xml
            .split("<testcase")
            .find(|c| c.contains(&format!("name=\"{n}\"")))
            .unwrap();
        let t: f64 = case
            .split("time=\"")
            .nth(1)
            .and_then(|x| x.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        assert!((t - w).abs() < 1e-3, "{n}: JUnit time {t} s, report {w} s");
    }
    std::fs::remove_dir_all(&out_dir).ok();
}

/// The quick subset of the paper set and examples runs through the binary,
/// passes, and writes reports, plots and JUnit.
#[test]
fn quick_subset_runs_and_passes() {
    let out_dir = std::env::temp_dir().join(format!("morphwing-quick-{}", std::process::id()));
    let junit = out_dir.join("junit.xml");
    let out = Command::new(env!("CARGO_BIN_EXE_morphwing"))
        .args(["mission", "run", "mission_specs", "--tag", "quick", "--out"])
        .arg(&out_dir)
        .arg("--junit")
        .arg(&junit)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(
        xml.contains("<testsuite")
            && xml.contains("paper-yaw-scroll-T10")
            && !xml.contains("<failure")
    );
    for f in [
        "report.json",
        "timeseries.csv",
        "locus.svg",
        "tracking.svg",
        "spectra.svg",
        "tip_alpha.svg",
        "controls.svg",
    ] {
        assert!(
            Path::new(&out_dir)
                .join("paper-yaw-scroll-T10")
                .join(f)
                .exists(),
            "{f}"
        );
    }
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("paper-yaw-scroll-T10/report.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["passed"], true);
    assert!(report["spectra"].as_array().unwrap().len() == 4);
    std::fs::remove_dir_all(&out_dir).ok();
}

/// A failing criterion makes the run fail with a non-zero exit status.
#[test]
fn a_failing_criterion_fails_the_run() {
    let dir = std::env::temp_dir().join(format!("morphwing-fail-spec-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join("mission_specs/paper/pitch_scroll_T10.toml"))
        .unwrap()
        .replace("alpha_rms_max = 0.05", "alpha_rms_max = 0.0001");
    let p = dir.join("strict.toml");
    std::fs::write(&p, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_morphwing"))
        .args(["mission", "run", "--out"])
        .arg(dir.join("out"))
        .arg(&p)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("alpha_rms_max"));
    std::fs::remove_dir_all(&dir).ok();
}

/// The same mission flown over MAVLink against a spawned lockstep vehicle
/// (`serve --lockstep`, SET_ATTITUDE_TARGET per tick, MORPHWING_STEP) gives
/// the headless runner's result: the same physics and guidance, with only
/// the f32 rounding of the wire in between.
#[test]
fn a_mission_over_mavlink_matches_the_headless_run() {
    use morphwing::mission::remote::{run_mission_remote, RemoteOptions, Via};
    let s = spec("mission_specs/paper/yaw_scroll_T10.toml");
    let headless = run_mission(&s);
    let opts = RemoteOptions {
        via: Via::Spawn,
        bin: PathBuf::from(env!("CARGO_BIN_EXE_morphwing")),
        timeout: std::time::Duration::from_secs(10),
    };
    let wire = run_mission_remote(&s, &opts);
    assert!(wire.error.is_none(), "{:?}", wire.error);
    assert!(headless.passed() && wire.passed(), "{}", wire.reason());
    let (h, w) = (
        headless.metrics.as_ref().expect("metrics"),
        wire.metrics.as_ref().expect("metrics"),
    );
    for (name, a, b) in [
        ("alpha rms", h.alpha.rms, w.alpha.rms),
        ("alpha max", h.alpha.max, w.alpha.max),
        ("beta rms", h.beta.rms, w.beta.rms),
        ("beta max", h.beta.max, w.beta.max),
        ("roll max", h.roll_abs_max, w.roll_abs_max),
    ] {
        assert!((a - b).abs() < 2e-5, "{name}: headless {a} vs MAVLink {b}");
    }
    assert!((h.thrust_max_n - w.thrust_max_n).abs() < 1e-3);
    assert!(wire.samples.len() + 2 >= headless.samples.len());
}

/// A mission with roll is a coordinated level turn: the closed loop holds
/// the bank, α and β (an NPAS step inside the turn) and the height, and the
/// ground track is a circle of radius U²/(g·tan φ) (fitted by least squares
/// to the flown positions: an independent check of the turn rate). The
/// open loop (the paper's feed-forward) does not hold it.
#[test]
fn a_banked_mission_is_a_coordinated_level_turn() {
    let s = spec("mission_specs/examples/turn_bank30_step.toml");
    let r = run_mission(&s);
    assert!(r.error.is_none(), "{:?}", r.error);
    assert!(r.passed(), "{:?}", r.checks);
    let win: Vec<_> = r.samples.iter().filter(|x| x.t >= 15.0).collect();
    // Kåsa fit: x² + y² = 2a·x + 2b·y + c, r² = c + a² + b².
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in &win {
        let (n, e, d) = (x.x[0], x.x[1], x.x[2]);
        let row = nalgebra::Vector3::new(2.0 * n, 2.0 * e, 1.0);
        ata += row * row.transpose();
        atb += row * (n * n + e * e);
        zmin = zmin.min(d);
        zmax = zmax.max(d);
    }
    let p = ata.lu().solve(&atb).expect("circle fit");
    let radius = (p[2] + p[0] * p[0] + p[1] * p[1]).sqrt();
    let g = morphwing::aircraft::Aircraft::default().gravity;
    let expected = s.vehicle.speed.powi(2) / (g * s.vehicle.roll.tan());
    eprintln!(
        "turn radius {radius:.2} m (U²/(g tan φ) = {expected:.2} m), height band {:.4} m",
        zmax - zmin
    );
    assert!(
        (radius - expected).abs() < 0.01 * expected,
        "radius {radius} vs {expected}"
    );
    assert!(zmax - zmin < 0.5, "height band {} m", zmax - zmin);
    let mut open = s.clone();
    open.run.feedback = Some(morphwing::mission::spec::FeedbackMode::None);
    assert!(
        !run_mission(&open).passed(),
        "the open loop held the turn too"
    );
}

/// Next to the tail-stall fold at 50 m/s, outboard dihedral, the probe
/// along β meets the fold and its solve converges on one tick and not on
/// the next; keeping the probed edge (`[run] edge_keep_ticks`, 3 by
/// default with feedback) holds the step exactly. Let go at once
/// (`edge_keep_ticks = 0`) the command switches between two trims 0.27 rad
/// of dihedral apart every tick and the aircraft departs at 2.9 s (checked
/// by hand, session 16).
#[test]
fn a_step_next_to_the_fold_is_held_with_the_probed_edge_kept() {
    for (gamma, beta) in [(0.0, 0.025), (0.3, -0.025)] {
        let text = format!(
            "name = \"fold-step\"\n[vehicle]\nspeed = 50.0\ngamma = {gamma:?}\n\
             constraint = \"outboard\"\n[path]\nkind = \"step\"\nalpha1 = 0.3\n\
             beta1 = {beta:?}\nat = 2.0\nramp = 1.0\n[run]\nduration = 60.0\n\
             mode = \"guidance\"\n[criteria]\nwindow = [30.0, 60.0]\n\
             alpha_err_max = 0.0087\nbeta_err_max = 0.0087\nroll_err_max = 0.0175\n"
        );
        let s = MissionSpec::from_toml_str(&text, "fold-step.toml").expect("spec");
        let r = run_mission(&s);
        assert!(r.passed(), "Γ {gamma}, β {beta}: {}", r.reason());
    }
}
