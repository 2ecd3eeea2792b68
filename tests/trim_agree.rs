//! Trim solvers agree with each other and converge across configurations.

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::Model;
use morphwing::trim::cold::{solve_cold, ColdSettings};
use morphwing::trim::{
    trim_pitch_plane, ConstraintSide, MorphConfig, MorphDof, NewtonSettings, TrimTarget,
};
use nalgebra::Vector6;

/// At β = 0 the two-angle solver reproduces the pitch-plane trim: no rudder,
/// no asymmetric incidence, the active wing at the constraint.
#[test]
fn pitch_plane_and_two_angle_solvers_agree_at_zero_sideslip() {
    let m = Model::new(&Aircraft::default()).unwrap();
    for &gamma in &[0.0, 0.3] {
        for &alpha in &[-0.1, 0.0, 0.12] {
            let p =
                trim_pitch_plane(&m, 25.0, alpha, gamma, None, &NewtonSettings::default()).unwrap();
            let cfg = MorphConfig {
                gamma,
                side: ConstraintSide::Inboard,
                dof: MorphDof::Dihedral,
                held_sweep: 0.0,
                held: Default::default(),
            };
            let t = solve_cold(
                &m,
                &TrimTarget::level(25.0, alpha),
                &cfg,
                &ColdSettings::default(),
            )
            .unwrap();
            let (a, b) = (&p.controls, &t.controls);
            assert!(
                (a.thrust - b.thrust).abs() < 1e-7,
                "thrust {} vs {}",
                a.thrust,
                b.thrust
            );
            assert!((a.elevator - b.elevator).abs() < 1e-8);
            assert!((a.incidence_sym - b.incidence_sym).abs() < 1e-8);
            assert!(b.rudder.abs() < 1e-8 && b.incidence_asym.abs() < 1e-8);
            assert!(
                (b.morph - gamma).abs() < 1e-8,
                "active wing at the constraint"
            );
        }
    }
}

/// Cold trims converge everywhere inside the trim space at 25 and 50 m/s
/// for Γ ∈ {0, 0.3}, both constraint sides and both morph DOFs, are true
/// trims, and land on the mapped branch. "Inside" is taken from the
/// continuation map itself: every grid point of the level-flight branch
/// whose four grid neighbours are on it too. (Sweep control's trim space is
/// small — at 50 m/s with Γ = 0.3 outboard |β| < 0.7° — so its grid is
/// finer in β: the paper's "poorer performance" of sweep.) Dihedral-control
/// trims land on the mapped branch.
#[test]
fn trim_converges_everywhere_inside_the_trim_space_in_every_configuration() {
    use morphwing::trim::space::{linspace, map_trim_space, GridSpec, MapSettings};
    let m = Model::new(&Aircraft::default()).unwrap();
    let mut checked = 0;
    for &speed in &[25.0, 50.0] {
        for &gamma in &[0.0, 0.3] {
            for side in [ConstraintSide::Inboard, ConstraintSide::Outboard] {
                for dof in [MorphDof::Dihedral, MorphDof::Sweep] {
                    let config = MorphConfig {
                        gamma,
                        side,
                        dof,
                        held_sweep: 0.0,
                        held: Default::default(),
                    };
                    let betas = match dof {
                        MorphDof::Dihedral => linspace(-0.3, 0.3, 13),
                        MorphDof::Sweep => linspace(-0.03, 0.03, 13),
                    };
                    let spec = GridSpec {
                        alphas: linspace(-0.15, 0.2, 8),
                        betas,
                        speed,
                        roll: 0.0,
                        config,
                    };
                    let map = map_trim_space(&m, &spec, &MapSettings::default(), &|_, _| {})
                        .unwrap_or_else(|e| panic!("{speed} m/s {config:?}: map: {e}"));
                    let (na, nb) = (map.spec.alphas.len(), map.spec.betas.len());
                    let on = |i: usize, j: usize| {
                        let p = &map.points[i * nb + j];
                        p.feasible && p.branch == Some(0)
                    };
                    let mut interior = 0;
                    for i in 1..na - 1 {
                        for j in 1..nb - 1 {
                            if !(on(i, j)
                                && on(i - 1, j)
                                && on(i + 1, j)
                                && on(i, j - 1)
                                && on(i, j + 1))
                            {
                                continue;
                            }
                            interior += 1;
                            let mp = &map.points[i * nb + j];
                            let target = TrimTarget {
                                speed,
                                alpha: mp.alpha,
                                beta: mp.beta,
                                roll: 0.0,
                            };
                            let p = solve_cold(&m, &target, &config, &ColdSettings::default())
                                .unwrap_or_else(|e| {
                                    panic!(
                                        "{speed} m/s {config:?} ({}, {}): {e}",
                                        mp.alpha, mp.beta
                                    )
                                });
                            let d = m.rhs(&p.state(&m), &p.controls.inputs());
                            let r = Vector6::new(d[7], d[8], d[9], d[10], d[11], d[12]).norm();
                            assert!(r < 1e-8, "{speed} m/s {config:?}: residual {r}");
                            let c = mp.controls.expect("feasible point has controls");
                            // Dihedral control has one trim per target here;
                            // sweep control has two near zero sweep (± a root
                            // of β), and the cold solve keeps the one with
                            // the least sweep, which may be the other one.
                            assert!(
                                dof == MorphDof::Sweep
                                    || (c.morph - p.controls.morph).abs() < 1e-5
                                        && (c.rudder - p.controls.rudder).abs() < 1e-5,
                                "{speed} m/s {config:?} ({}, {}): cold solve on another branch",
                                mp.alpha,
                                mp.beta
                            );
                        }
                    }
                    assert!(
                        interior > 0,
                        "{speed} m/s {config:?}: no interior point mapped"
                    );
                    checked += interior;
                }
            }
        }
    }
    assert!(checked > 100, "{checked} points");
}

/// `sim` starts from the trim `trim` reports (the same continuation from
/// level flight), also where Newton from neutral controls lands on another
/// branch (α 0.24: a stalled wing and 43 N of thrust for 12 N).
#[test]
fn sim_starts_from_the_trim_that_trim_reports() {
    let bin = env!("CARGO_BIN_EXE_morphwing");
    let out = std::env::temp_dir().join(format!("mw_sim_trim_{}", std::process::id()));
    for alpha in ["-0.15", "0.2", "0.24", "0.26"] {
        let sim = std::process::Command::new(bin)
            .args(["sim", "--alpha", alpha, "--duration", "0.1", "--out"])
            .arg(&out)
            .output()
            .expect("run sim");
        assert!(
            sim.status.success(),
            "{}",
            String::from_utf8_lossy(&sim.stderr)
        );
        let err = String::from_utf8_lossy(&sim.stderr);
        let sim_thrust: f64 = err
            .split("trimmed: thrust ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no trimmed thrust in: {err}"));
        let trim = std::process::Command::new(bin)
            .args(["trim", "--alpha", alpha, "--json"])
            .output()
            .expect("run trim");
        let j: serde_json::Value = serde_json::from_slice(&trim.stdout).expect("trim JSON");
        let trim_thrust = j["thrust_n"].as_f64().expect("thrust_n");
        assert!(
            (sim_thrust - trim_thrust).abs() < 2e-3,
            "α {alpha}: sim {sim_thrust} N, trim {trim_thrust} N"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// A `trim` outside the trim space says where the space ends on the way from
/// level flight and why, and the command it suggests trims (issue 12: `trim
/// --alpha 1.2` answered only "did not converge"). The edge is checked
/// against the definition: the suggested point trims, and a point 0.02 rad
/// further out on the same ray does not.
#[test]
fn trim_outside_the_trim_space_names_the_edge_and_a_command_that_trims() {
    let bin = env!("CARGO_BIN_EXE_morphwing");
    let trim = |args: &[String]| {
        std::process::Command::new(bin)
            .arg("trim")
            .args(args)
            .output()
            .expect("run trim")
    };
    let cases: [(&[&str], &str); 4] = [
        (&["--alpha", "1.2"], "folds"),
        (&["--alpha", "-0.5"], "elevator at its limit"),
        (&["--alpha", "0.3", "--beta", "0.4"], "rudder at its limit"),
        // The morph configuration given is in the suggestion too.
        (
            &[
                "--alpha",
                "0.35",
                "--beta",
                "0.2",
                "--gamma",
                "0.3",
                "--constraint",
                "inboard",
            ],
            "folds",
        ),
    ];
    for (args, reason) in cases {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        let out = trim(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("the trim space ends on the way from level flight")
                && err.contains(reason),
            "{args:?}: {err}"
        );
        let suggested: Vec<String> = err
            .split("nearest trim on that way: morphwing trim ")
            .nth(1)
            .unwrap_or_else(|| panic!("no suggestion in: {err}"))
            .lines()
            .next()
            .unwrap_or_default()
            .split_whitespace()
            .map(str::to_string)
            .collect();
        let ok = trim(&suggested);
        assert!(
            ok.status.success(),
            "{suggested:?} does not trim: {}",
            String::from_utf8_lossy(&ok.stderr)
        );
        // 0.02 rad further out on the ray from level flight.
        let mut beyond = suggested.clone();
        let mut norm = 0.0f64;
        let angle = |w: &[String]| ["--alpha", "--beta", "--roll"].contains(&w[0].as_str());
        for w in beyond.chunks(2) {
            if angle(w) {
                norm += w[1].parse::<f64>().unwrap().powi(2);
            }
        }
        let k = (norm.sqrt() + 0.02) / norm.sqrt();
        for w in beyond.chunks_mut(2) {
            if angle(w) {
                w[1] = format!("{}", k * w[1].parse::<f64>().unwrap());
            }
        }
        if args.contains(&"--gamma".to_string()) {
            assert!(
                suggested
                    .join(" ")
                    .ends_with("--gamma 0.3 --constraint inboard"),
                "{suggested:?}"
            );
        }
        let no = trim(&beyond);
        assert!(
            !no.status.success(),
            "{beyond:?} trims: the edge is further out"
        );
    }
    // JSON names it too.
    let j = trim(&["--alpha".into(), "1.2".into(), "--json".into()]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).expect("trim JSON");
    assert_eq!(v["converged"], false);
    assert_eq!(v["edge"]["limiting_control"], "branch_fold");
    let a = v["edge"]["alpha_rad"].as_f64().expect("edge alpha");
    assert!((0.2..0.3).contains(&a), "edge α {a}");
}

/// `stability` outside the trim space names the edge the same way, and its
/// suggested command runs (exit 0).
#[test]
fn stability_outside_the_trim_space_names_the_edge() {
    let bin = env!("CARGO_BIN_EXE_morphwing");
    let out = std::process::Command::new(bin)
        .args(["stability", "--alpha", "1.2"])
        .output()
        .expect("run stability");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("the trim space ends on the way from level flight") && err.contains("folds"),
        "{err}"
    );
    let suggested: Vec<&str> = err
        .split("nearest trim on that way: morphwing ")
        .nth(1)
        .unwrap_or_else(|| panic!("no suggestion in: {err}"))
        .lines()
        .next()
        .unwrap_or_default()
        .split_whitespace()
        .collect();
    assert_eq!(suggested.first(), Some(&"stability"), "{suggested:?}");
    let ok = std::process::Command::new(bin)
        .args(&suggested)
        .output()
        .expect("run the suggestion");
    assert!(
        ok.status.success(),
        "{suggested:?}: {}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

/// A Γ that is not a number is bad input on every command that takes it:
/// exit 2, the option named (it used to reach the solver: "did not
/// converge, residual inf", exit 1).
#[test]
fn a_non_finite_gamma_is_named_bad_input() {
    let bin = env!("CARGO_BIN_EXE_morphwing");
    let out_dir = std::env::temp_dir().join(format!("mw_gamma_nan_{}", std::process::id()));
    let o = out_dir.to_str().unwrap();
    for args in [
        vec!["trim", "--gamma", "nan"],
        vec!["trim", "--alpha", "0.1", "--beta", "0.1", "--gamma", "inf"],
        vec!["stability", "--gamma", "nan"],
        vec!["trim-space", "--gamma=-inf", "--out", o],
        vec![
            "serve",
            "--gamma",
            "nan",
            "--no-default-links",
            "--link",
            "25990:127.0.0.1:25991",
        ],
    ] {
        let out = std::process::Command::new(bin)
            .args(&args)
            .output()
            .expect("run morphwing");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--gamma must be a finite number"),
            "{args:?}: {err}"
        );
    }
    assert!(!out_dir.exists(), "nothing written");
}

/// `sim` flies what it is given within the aircraft's limits only: a
/// thrust or a wing angle past its stop (on the command line or in a
/// schedule) and two values of one channel at one time (a step) are bad
/// input, exit 2, named.
#[test]
fn sim_refuses_inputs_past_the_stops_and_steps() {
    let bin = env!("CARGO_BIN_EXE_morphwing");
    let dir = std::env::temp_dir().join(format!("mw_sim_limits_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let past = dir.join("past.toml");
    std::fs::write(&past, "[[keyframe]]\nt = 1.0\nright = { dihedral = 5.0 }\n").unwrap();
    let step = dir.join("step.toml");
    std::fs::write(
        &step,
        "[[keyframe]]\nt = 1.0\nelevator = 0.1\n[[keyframe]]\nt = 1.0\nelevator = 0.2\n",
    )
    .unwrap();
    let out = dir.join("out");
    for (args, words) in [
        (
            vec!["--thrust".to_string(), "500".into()],
            vec!["thrust = 500 N", "0 … 60 N"],
        ),
        (
            vec!["--schedule".to_string(), past.display().to_string()],
            vec![
                "past.toml",
                "t = 1",
                "right_dihedral = 5 rad",
                "-1.5 … 1.5 rad",
            ],
        ),
        (
            vec!["--schedule".to_string(), step.display().to_string()],
            vec!["step.toml", "keyframe 1", "elevator = 0.2", "is a step"],
        ),
    ] {
        let r = std::process::Command::new(bin)
            .args(["sim", "--duration", "2", "--out"])
            .arg(&out)
            .args(&args)
            .output()
            .expect("run sim");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        for w in words {
            assert!(err.contains(w), "{args:?}: no `{w}` in {err}");
        }
    }
    assert!(!out.exists(), "nothing written");
    std::fs::remove_dir_all(&dir).ok();
}
