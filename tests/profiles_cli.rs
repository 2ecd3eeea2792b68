//! `morphwing profiles`: the aero profiles side by side. The table's trim
//! space is the `trim-space` command's for each profile, the paper profile's
//! α edge lies beyond the physical one's fold (its deflection shifts the
//! whole section curve), the maneuvers are flown per profile, and bad
//! arguments are named.

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_morphwing"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("morphwing-profiles-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run morphwing")
}

fn json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn the_table_holds_each_profiles_trim_space_and_the_paper_edge_lies_beyond_the_fold() {
    let out = scratch("maps");
    let o = out.to_str().unwrap();
    let r = run(&[
        "profiles",
        "--profiles",
        "physical,paper",
        "--speeds",
        "25",
        "--gammas",
        "0.3",
        "--n",
        "25",
        "--no-missions",
        "--out",
        o,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j = json(&out.join("profiles.json"));
    let reports = j.as_array().unwrap();
    assert_eq!(reports.len(), 2);
    let amax = |k: usize| {
        reports[k]["maps"][0]["alpha_max_at_beta0_deg"]
            .as_f64()
            .unwrap()
    };
    assert!(
        amax(1) > amax(0) + 3.0,
        "paper {} vs physical {}",
        amax(1),
        amax(0)
    );
    // Each map is the trim-space command's for that profile.
    for (k, p) in ["physical", "paper"].iter().enumerate() {
        let ts = scratch(&format!("ts-{p}"));
        let r = run(&[
            "trim-space",
            "--aero-profile",
            p,
            "--gamma",
            "0.3",
            "--n-alpha",
            "25",
            "--n-beta",
            "25",
            "--json",
            "--out",
            ts.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let t: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        let o = &t["origin_branch"];
        let m = &reports[k]["maps"][0];
        assert_eq!(o["points"], m["points"], "{p}");
        let a = o["alpha_max_at_beta0"].as_f64().unwrap().to_degrees();
        assert!(
            (a - m["alpha_max_at_beta0_deg"].as_f64().unwrap()).abs() < 1e-9,
            "{p}"
        );
        let _ = std::fs::remove_dir_all(&ts);
    }
    let md = std::fs::read_to_string(out.join("profiles.md")).unwrap();
    assert!(
        md.starts_with("| | physical | paper | Pons & Cirak |"),
        "{md}"
    );
    let csv = std::fs::read_to_string(out.join("profiles.csv")).unwrap();
    assert!(csv.starts_with("profile,quantity,speed_mps,gamma_rad,alpha_rad,value\n"));
    assert!(csv.contains("paper,area_rad2,25,0.3,,"));
    let svg = std::fs::read_to_string(out.join("trim_space_outlines.svg")).unwrap();
    assert!(svg.contains("physical") && svg.contains("paper"));
    let _ = std::fs::remove_dir_all(&out);
}

/// `profiles` for `profile` on a 7-point grid at 25 m/s, Γ 0, with one
/// maneuver (the paper's yaw scroll, T 40), into `out`.
fn one_maneuver(profile: &str, out: &std::path::Path) -> Vec<String> {
    [
        "profiles",
        "--profiles",
        profile,
        "--speeds",
        "25",
        "--gammas",
        "0",
        "--n",
        "7",
        "--specs",
        "mission_specs/paper/yaw_scroll_T40.toml",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

#[test]
fn the_maneuvers_are_flown_per_profile_as_written_and_closed_loop() {
    let out = scratch("missions");
    let args = one_maneuver("paper", &out);
    let r = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j = json(&out.join("profiles.json"));
    let sets = j[0]["missions"].as_array().unwrap();
    assert_eq!(sets.len(), 2);
    for (s, fb) in sets.iter().zip(["as written", "lqr"]) {
        assert_eq!(s["feedback"], fb);
        assert_eq!(s["flown"], 1);
        assert_eq!(s["departed"], 0);
        assert_eq!(s["flights"][0]["name"], "paper-yaw-scroll-T40");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `--aircraft` is the aircraft of the maneuvers too, not only of the
/// maps: a draggier body needs more thrust along the same scroll.
#[test]
fn the_maneuvers_fly_the_given_aircraft() {
    let out = scratch("aircraft");
    std::fs::create_dir_all(&out).unwrap();
    let file = out.join("draggy.toml");
    let text =
        morphwing::aircraft::DEFAULT_AIRCRAFT_TOML.replacen("cd_axial = 0.8", "cd_axial = 2.0", 1);
    assert!(text.contains("cd_axial = 2.0"));
    std::fs::write(&file, text).unwrap();
    let thrust = |aircraft: Option<&std::path::Path>| {
        let o = out.join("run");
        let mut args = one_maneuver("physical", &o);
        if let Some(a) = aircraft {
            args.extend(["--aircraft".to_string(), a.display().to_string()]);
        }
        let r = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let j = json(&o.join("profiles.json"));
        j[0]["missions"][0]["flights"][0]["thrust_max_g"]
            .as_f64()
            .unwrap()
    };
    let (default, draggy) = (thrust(None), thrust(Some(&file)));
    // Level-flight thrust 11.3 N, 9.6 N of it the body's axial drag at 0.8:
    // at 2.0 it needs ~14 N more.
    assert!(
        draggy > default + 0.1,
        "thrust {draggy} g with cd_axial 2.0, {default} g with 0.8"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_arguments_are_named() {
    for (args, word) in [
        (vec!["--profiles", "physical,nonsense"], "nonsense"),
        (vec!["--specs", "no/such/dir"], "no/such/dir"),
        (vec!["--n", "3"], "--n"),
        (vec!["--speeds", "0"], "--speeds"),
        (vec!["--gammas", "nan"], "--gammas"),
    ] {
        let out = scratch("bad");
        let mut a = vec!["profiles"];
        a.extend(&args);
        a.extend(["--out", out.to_str().unwrap()]);
        let r = run(&a);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(e.contains(word), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote output");
    }
}
