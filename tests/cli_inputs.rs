//! The analysis commands' answers to their options: `sim` starts on the
//! trim `trim` reports (β, Γ and the constraint included), bad input is
//! refused with the option named (exit 2), and the nearest-trim suggestion
//! reproduces the trim it suggests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_morphwing"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "morphwing-cli-inputs-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run morphwing")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The first data row of a sim.csv, by column name.
fn first_row(csv: &Path) -> std::collections::HashMap<String, f64> {
    let text = std::fs::read_to_string(csv).unwrap_or_else(|e| panic!("{}: {e}", csv.display()));
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let row: Vec<f64> = lines
        .next()
        .expect("a row")
        .split(',')
        .map(|v| v.parse().expect("number"))
        .collect();
    head.iter().map(|h| h.to_string()).zip(row).collect()
}

/// Bad input: exit 2 and every word in the message.
fn refused(args: &[&str], words: &[&str]) {
    let o = run(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for w in words {
        assert!(err.contains(w), "{args:?}: no `{w}` in {err}");
    }
}

/// `sim --beta` (and Γ) starts on `trim --json`'s two-angle trim: the same
/// controls, and the flight holds the sideslip (it drifted 8.6° → −0.5° in
/// 2 s from the β = 0 pitch-plane trim it used to start on).
#[test]
fn sim_starts_on_the_trim_that_trim_reports_with_beta_and_gamma() {
    let out = scratch("sim-trim");
    for extra in [
        &["--alpha", "0.1", "--beta", "0.15"][..],
        &["--alpha", "0.1", "--beta", "0.15", "--gamma", "0.3"][..],
    ] {
        let t = run(&[&["trim", "--json"][..], extra].concat());
        assert!(t.status.success(), "{extra:?}: {}", stderr(&t));
        let j: serde_json::Value = serde_json::from_slice(&t.stdout).expect("trim JSON");
        assert_eq!(j["control_set"], "two-angle");
        let o = out.to_str().unwrap();
        let s = run(&[&["sim", "--duration", "1", "--out", o][..], extra].concat());
        let err = stderr(&s);
        assert!(s.status.success(), "{extra:?}: {err}");
        assert!(err.contains("two-angle trim"), "{extra:?}: {err}");
        let row = first_row(&out.join("sim.csv"));
        let close = |col: &str, v: &serde_json::Value| {
            let want = v.as_f64().unwrap();
            assert!(
                (row[col] - want).abs() < 1e-6,
                "{extra:?}: {col} sim {} vs trim {want}",
                row[col]
            );
        };
        close("thrust_n", &j["thrust_n"]);
        close("elevator_rad", &j["elevator_rad"]);
        close("rudder_rad", &j["rudder_rad"]);
        for (side, key) in [("left", "left_wing"), ("right", "right_wing")] {
            for a in ["sweep", "dihedral", "incidence"] {
                close(&format!("{side}_{a}_rad"), &j[key][format!("{a}_rad")]);
            }
        }
        // Trimmed: the sideslip holds over the second.
        let text = std::fs::read_to_string(out.join("sim.csv")).unwrap();
        let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let b = head.iter().position(|h| *h == "beta_rad").unwrap();
        for line in text.lines().skip(1) {
            let beta: f64 = line.split(',').nth(b).unwrap().parse().unwrap();
            assert!((beta - 0.15).abs() < 1e-3, "{extra:?}: β {beta}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Γ past the wing's dihedral limits (±1.5 rad) is bad input in every
/// command, named; as is a Γ for a `sim` that is not trimmed.
#[test]
fn gamma_past_the_dihedral_limits_is_refused_by_every_command() {
    let out = scratch("gamma");
    let o = out.to_str().unwrap();
    for args in [
        &["trim", "--gamma", "3"][..],
        &["trim", "--gamma", "5"][..],
        &["stability", "--gamma", "5"][..],
        &["trim-space", "--gamma", "5", "--out", o][..],
        &["sim", "--gamma", "2", "--no-trim", "--out", o][..],
        &["sim", "--gamma", "-1.6", "--out", o][..],
    ] {
        refused(
            args,
            &["--gamma", "within the aircraft's limits [-1.5, 1.5] rad"],
        );
    }
    refused(
        &["sim", "--gamma", "0.3", "--no-trim", "--out", o],
        &["--gamma", "--no-trim"],
    );
    assert!(!out.exists(), "nothing written");
}

/// `stability --pitch-plane` with a sideslip or a bank is refused as
/// `trim`'s is (it dropped β and the roll).
#[test]
fn stability_pitch_plane_refuses_a_sideslip_or_a_bank() {
    for cmd in ["trim", "stability"] {
        refused(
            &[cmd, "--pitch-plane", "--alpha", "0.05", "--beta", "0.2"],
            &["--pitch-plane needs --beta 0 and --roll 0"],
        );
        refused(
            &[cmd, "--pitch-plane", "--roll", "0.1"],
            &["--pitch-plane needs --beta 0 and --roll 0"],
        );
    }
}

/// The nearest-trim suggestion keeps the options that change the answer
/// (the aircraft file, the profile, Γ): the command it prints trims, and
/// trims the profile it was asked about (it ran the physical one).
#[test]
fn the_nearest_trim_suggestion_reproduces_the_trim() {
    let dir = scratch("nearest");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("my uav.toml");
    let w = run(&["aircraft", "show", "--write", file.to_str().unwrap()]);
    assert!(w.status.success(), "{}", stderr(&w));
    let f = file.to_str().unwrap();
    for (args, want) in [
        (
            vec!["trim", "--aero-profile", "paper", "--alpha", "0.6"],
            vec!["--aero-profile paper"],
        ),
        (
            vec!["stability", "--aero-profile", "paper", "--alpha", "0.6"],
            vec!["--aero-profile paper"],
        ),
        (
            vec![
                "trim",
                "--aircraft",
                f,
                "--gamma",
                "0.3",
                "--alpha",
                "0.6",
                "--beta",
                "0.1",
            ],
            vec!["--aircraft '", "--gamma 0.3"],
        ),
    ] {
        let o = run(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        let line = err
            .lines()
            .find_map(|l| l.split("nearest trim on that way: morphwing ").nth(1))
            .unwrap_or_else(|| panic!("{args:?}: no suggestion in {err}"));
        for w in &want {
            assert!(line.contains(w), "{args:?}: no `{w}` in {line}");
        }
        // A POSIX shell's words: the file is in single quotes.
        let mut words: Vec<String> = Vec::new();
        for (i, part) in line.split('\'').enumerate() {
            if i % 2 == 1 {
                words.push(part.to_string());
            } else {
                words.extend(part.split_whitespace().map(str::to_string));
            }
        }
        let s = run(&words);
        assert!(s.status.success(), "{line}: {}", stderr(&s));
        if words[0] == "trim" {
            // The paper profile's trim, not the physical one's.
            let mut j = words.clone();
            j.push("--json".into());
            let a: serde_json::Value = serde_json::from_slice(&run(&j).stdout).unwrap();
            let phys: Vec<String> = j
                .iter()
                .filter(|w| *w != "--aero-profile" && *w != "paper")
                .cloned()
                .collect();
            let b: serde_json::Value = serde_json::from_slice(&run(&phys).stdout).unwrap();
            if line.contains("paper") {
                assert!(
                    (a["thrust_n"].as_f64().unwrap() - b["thrust_n"].as_f64().unwrap_or(0.0)).abs()
                        > 0.1,
                    "{line}: the paper trim is the physical one's"
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `aircraft show --speed` must be an airspeed (NaN, 0 and negative printed
/// a NaN neutral point, exit 0).
#[test]
fn aircraft_show_refuses_a_speed_that_is_not_an_airspeed() {
    for v in ["nan", "0", "-5", "inf"] {
        refused(&["aircraft", "show", "--speed", v], &["--speed", "> 0 m/s"]);
    }
}

/// The built-in aircraft as a file in `dir` (`aircraft show --write`),
/// with `edit` applied, written as `name`.
fn aircraft_file(dir: &Path, name: &str, edit: &dyn Fn(String) -> String) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let base = dir.join("base.toml");
    if !base.exists() {
        let w = run(&["aircraft", "show", "--write", base.to_str().unwrap()]);
        assert!(w.status.success(), "{}", stderr(&w));
    }
    let text = std::fs::read_to_string(&base).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, edit(text)).unwrap();
    p
}

/// Out-of-range aircraft fields are refused at load, naming the file and
/// the field: a control-surface limit past the flap model's (0, 1] rad
/// (accepted under `physical`, then `sim --elevator 3` flew; `fused` named
/// the model's clamped 1 rad), and stations, thickness ratio and masses
/// past sane bounds (1e8 stations hung, 1e30 kg "did not converge").
#[test]
fn aircraft_fields_out_of_range_are_refused_naming_file_and_field() {
    let dir = scratch("aircraft-ranges");
    let cases: [(&str, &str, &str, &str); 6] = [
        (
            "limit_rad = 0.87",
            "limit_rad = 5.0",
            "stabilizers[0].control.limit_rad",
            "(0, 1] rad",
        ),
        (
            "stations = 8",
            "stations = 100000000",
            "wing.stations",
            "1 to 1000",
        ),
        (
            "thickness_ratio = 0.12",
            "thickness_ratio = 5.0",
            "wing.thickness_ratio",
            "(0, 0.5]",
        ),
        ("mass = 4.0", "mass = 1e30", "fuselage.mass", "1e4] kg"),
        (
            "mass = 1.7",
            "mass = -1.0",
            "balance_mass.mass",
            "[0, 1e4] kg",
        ),
        ("mass = 1.0", "mass = 0.0", "wing.mass", "(0, 1e4] kg"),
    ];
    for (k, (from, to, field, range)) in cases.iter().enumerate() {
        let name = format!("bad{k}.toml");
        let f = aircraft_file(&dir, &name, &|t| {
            assert!(t.contains(from), "no `{from}` in the written aircraft");
            t.replacen(from, to, 1)
        });
        let f = f.to_str().unwrap();
        for profile in ["physical", "fused"] {
            refused(
                &["trim", "--aircraft", f, "--aero-profile", profile],
                &[&name, field, range],
            );
        }
    }
    refused(
        &[
            "sim",
            "--aircraft",
            aircraft_file(&dir, "bad0.toml", &|t| {
                t.replacen("limit_rad = 0.87", "limit_rad = 5.0", 1)
            })
            .to_str()
            .unwrap(),
            "--elevator",
            "3",
            "--out",
            dir.join("sim").to_str().unwrap(),
        ],
        &["bad0.toml", "limit_rad"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The fused profile's polars errors name the aircraft file (they named
/// `aircraft <model>`), and one deflection group is worded plainly (it read
/// "at least 0 and one more are needed").
#[test]
fn fused_polars_errors_name_the_aircraft_file() {
    let dir = scratch("polars");
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("src/aero/data/naca0012_flap40_re250k_xfoil.csv"),
    )
    .unwrap();
    std::fs::write(
        dir.join("cr03.csv"),
        src.replace("# chord_ratio: 0.4", "# chord_ratio: 0.3"),
    )
    .unwrap();
    let one: String = src
        .lines()
        .filter(|l| l.starts_with('#') || l.starts_with("delta") || l.starts_with("0,"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("one.csv"), one).unwrap();
    for (csv, words) in [
        ("cr03.csv", &["chord_ratio 0.3 of the polars"][..]),
        (
            "one.csv",
            &["1 deflection group(s); at least two are needed"][..],
        ),
    ] {
        let name = format!("with_{csv}.toml");
        let f = aircraft_file(&dir, &name, &|t| {
            t.replacen(
                "section_data = \"fused\"",
                &format!("section_data = \"fused\"\npolars = \"{csv}\""),
                1,
            )
        });
        let o = run(&[
            "trim",
            "--aircraft",
            f.to_str().unwrap(),
            "--aero-profile",
            "fused",
        ]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{csv}: {err}");
        assert!(err.contains(&name), "{csv}: no file name in {err}");
        assert!(!err.contains("<model>"), "{csv}: {err}");
        for w in words {
            assert!(err.contains(w), "{csv}: no `{w}` in {err}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `sim` ends at --duration (a shorter last interval; it stopped at the
/// last whole sample period: 0.90 s of 1, 0.00 s of 0.001) and says the
/// RK4 step it takes (it said "dt 10 s" and took 0.5 s steps).
#[test]
fn sim_runs_to_the_duration_and_reports_the_rk4_step_taken() {
    let out = scratch("duration");
    let o = out.to_str().unwrap();
    for (duration, sample_dt, rows) in [
        ("1", "0.3", 5),
        ("0.001", "0.02", 2),
        ("1", "100", 2),
        ("2", "0.02", 101),
    ] {
        let r = run(&[
            "sim",
            "--duration",
            duration,
            "--sample-dt",
            sample_dt,
            "--out",
            o,
        ]);
        assert!(r.status.success(), "{duration}/{sample_dt}: {}", stderr(&r));
        let text = std::fs::read_to_string(out.join("sim.csv")).unwrap();
        let data: Vec<&str> = text.lines().skip(1).collect();
        assert_eq!(data.len(), rows, "{duration}/{sample_dt}");
        let t_end: f64 = data[rows - 1].split(',').next().unwrap().parse().unwrap();
        let want: f64 = duration.parse().unwrap();
        assert!(
            (t_end - want).abs() < 1e-12,
            "{duration}/{sample_dt}: ends at {t_end}"
        );
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert!((s["duration_s"].as_f64().unwrap() - want).abs() < 1e-12);
    }
    let r = run(&[
        "sim",
        "--integrator",
        "rk4",
        "--dt",
        "10",
        "--sample-dt",
        "0.5",
        "--duration",
        "1",
        "--out",
        o,
    ]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(
        text.contains("RK4 dt 0.5 s (--dt 10 s cut to the --sample-dt period)"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// Negative and infinite numbers reach the commands' own range checks
/// (clap answered "unexpected argument '-5' found").
#[test]
fn negative_numbers_get_the_commands_own_range_messages() {
    let out = scratch("negative");
    let o = out.to_str().unwrap();
    for (args, words) in [
        (
            &["stability", "--lqr-rate", "-5"][..],
            &["--lqr-rate -5", "[1, 1000] Hz"][..],
        ),
        (
            &["sim", "--turbulence", "-1", "--out", o][..],
            &["--turbulence", "-1"][..],
        ),
        (
            &["sim", "--height", "-5", "--turbulence", "light", "--out", o][..],
            &["--height", "-5"][..],
        ),
        (
            &["sim", "--duration", "-1", "--out", o][..],
            &["--duration", "positive", "-1"][..],
        ),
        (
            &["sim", "--sample-dt", "-0.1", "--out", o][..],
            &["--sample-dt", "-0.1"][..],
        ),
        (
            &["sim", "--seed", "-1", "--out", o][..],
            &["--seed", "'-1'"][..],
        ),
        (
            &["sim", "--alpha", "-inf", "--out", o][..],
            &["--alpha", "finite", "-inf"][..],
        ),
        (
            &["trim", "--alpha", "-inf"][..],
            &["alpha", "-inf", "not a finite number"][..],
        ),
        (
            &["trim-space", "--speed", "-3", "--out", o][..],
            &["--speed", "-3"][..],
        ),
        (
            &["aircraft", "show", "--speed", "-5"][..],
            &["--speed", "-5"][..],
        ),
        (
            &["turbulence", "--duration", "-1", "--out", o][..],
            &["--duration"][..],
        ),
        (
            &["turbulence", "--level", "-1", "--out", o][..],
            &["--level", "-1"][..],
        ),
        (
            &["profiles", "--speeds", "-25", "--out", o][..],
            &["--speeds", "-25"][..],
        ),
    ] {
        refused(args, words);
        let err = stderr(&run(args));
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
    assert!(!out.exists(), "nothing written");
}

/// `trim-space --speeds` prints the extents per speed (it printed only
/// the --speed summary), and the "wrote" line lists what is written.
#[test]
fn trim_space_prints_the_speed_sweep_and_lists_every_file_written() {
    let out = scratch("trim-space");
    let o = out.to_str().unwrap();
    let r = run(&[
        "trim-space",
        "--n-alpha",
        "5",
        "--n-beta",
        "5",
        "--speeds",
        "25,30,40",
        "--stability",
        "--deviation",
        "--out",
        o,
    ]);
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(text.contains("speed sweep"), "{text}");
    for u in ["25", "30", "40"] {
        assert!(
            text.lines()
                .any(|l| l.trim_start().starts_with(&format!("{u} ")) && l.contains('…')),
            "no row for {u} m/s in {text}"
        );
    }
    let wrote = text
        .lines()
        .find(|l| l.contains("wrote"))
        .expect("a wrote line");
    for f in [
        "trim_space.csv",
        "extents.json",
        "pitch_plane.*",
        "speed_sweep.json",
        "dutch_roll.csv",
        "dutch_roll.svg",
        "deviation.csv",
        "delta_psi.svg",
        "delta_phi.svg",
    ] {
        assert!(wrote.contains(f), "no {f} in {wrote}");
        if !f.ends_with('*') {
            assert!(out.join(f).exists(), "{f} listed, not written");
        }
    }
    refused(
        &["trim-space", "--speeds", "25,0", "--out", o],
        &["--speeds", "> 0 m/s"],
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// No "-0.000" in `sim`'s and `trim`'s text (the level flight printed
/// altitude −0.00 and roll −0.00°), and `sim`'s "wrote" line lists
/// summary.json.
#[test]
fn text_output_prints_zero_without_a_sign_and_sim_lists_summary_json() {
    let out = scratch("zeros");
    let o = out.to_str().unwrap();
    let negative_zero = |text: &str| {
        text.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
            .any(|w| w.starts_with("-0") && w.trim_start_matches(['-', '0', '.']).is_empty())
    };
    for args in [
        &["sim", "--duration", "2", "--out", o][..],
        &["sim", "--alpha", "0.05", "--duration", "2", "--out", o][..],
        &["trim"][..],
        &["trim", "--alpha", "0.1", "--beta", "0.15"][..],
    ] {
        let r = run(args);
        assert!(r.status.success(), "{args:?}: {}", stderr(&r));
        let text = format!("{}{}", String::from_utf8_lossy(&r.stdout), stderr(&r));
        assert!(!negative_zero(&text), "{args:?}: a -0 in {text}");
        if args[0] == "sim" {
            let wrote = text.lines().find(|l| l.contains("wrote")).expect("wrote");
            for f in ["sim.csv", "sim.svg", "summary.json"] {
                assert!(wrote.contains(f), "no {f} in {wrote}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `trim-space --fault` with a held surface that has no level-flight trim
/// (an elevator at 0.5 rad) says so, naming the fault, instead of a bare
/// "trim did not converge".
#[test]
fn a_fault_without_a_level_trim_is_named() {
    let out = scratch("fault-no-level");
    refused(
        &[
            "trim-space",
            "--fault",
            "elevator=0.5",
            "--n-alpha",
            "3",
            "--n-beta",
            "3",
            "--out",
            out.to_str().unwrap_or("out"),
        ],
        &[
            "--fault \"elevator=0.5\"",
            "no trim at the map's start",
            "where the healthy aircraft has one",
        ],
    );
}
