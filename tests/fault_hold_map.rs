//! The holding map with a failed morph channel (`trim-space --hold …
//! --hold-stuck-morph T`): every point is flown with the active wing's
//! dihedral stuck at `T`, and judged held, clamped at the reduced edge with
//! the reason, or neither.

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::Model;
use morphwing::mission::hold_map::{hold_map, HoldSettings};
use morphwing::trim::space::{map_trim_space, GridSpec, MapSettings};
use morphwing::trim::{ConstraintSide, MorphConfig, MorphDof};

/// Near level flight (α 0…0.1, β ±0.1 at Γ 0.3 inboard, 25 m/s) a stuck
/// active-wing dihedral is reconfigured around and every point is held
/// within 1° with no departure; and the fault was flown (the errors differ
/// from the healthy map's).
#[test]
fn a_stuck_active_wing_dihedral_is_held_near_level_flight() {
    let model = Model::new(&Aircraft::default()).unwrap();
    let config = MorphConfig {
        gamma: 0.3,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    };
    let spec = GridSpec::uniform((0.0, 0.1), 3, (-0.1, 0.1), 3, 25.0, config);
    let map = map_trim_space(&model, &spec, &MapSettings::default(), &|_, _| {}).unwrap();
    let mut healthy = HoldSettings::new(20.0);
    healthy.angle_tol = 1f64.to_radians();
    let mut failed = healthy.clone();
    failed.stuck_morph_at = Some(5.0);
    let h = hold_map(&map, &healthy, &|_, _| {}).unwrap();
    let f = hold_map(&map, &failed, &|_, _| {}).unwrap();
    assert_eq!(f.flown, 9);
    assert_eq!(f.departures, 0);
    assert_eq!(f.stuck_morph_at, Some(5.0));
    for c in &f.cells {
        assert!(c.held, "({}, {}) not held: {c:?}", c.alpha, c.beta);
    }
    // The sideslip points fly a different (reconfigured) flight.
    let moved = h
        .cells
        .iter()
        .zip(&f.cells)
        .filter(|(a, b)| a.beta != 0.0 && a.alpha_err_max != b.alpha_err_max)
        .count();
    assert!(moved >= 4, "{moved} of 6 sideslip points changed");
}

/// `trim-space --fault` with the sweep DOF maps the reduced space with that
/// wing's sweep held (`left_sweep=RAD`, `right_sweep=RAD`); a sweep fault
/// without `--morph sweep`, an angle outside the sweep limits or another
/// channel is refused with the input named.
#[test]
fn trim_space_maps_a_failed_sweep_and_names_bad_faults() {
    use std::process::Command;
    let bin = env!("CARGO_BIN_EXE_morphwing");
    let dir = std::env::temp_dir().join(format!("mw_fault_sweep_{}", std::process::id()));
    let run = |extra: &[&str]| {
        Command::new(bin)
            .args(["trim-space", "--n-alpha", "3", "--n-beta", "3"])
            .args(["--alpha", "0", "0.1", "--beta", "-0.1", "0.1", "--json"])
            .arg("--out")
            .arg(&dir)
            .args(extra)
            .output()
            .expect("runs")
    };
    let ok = run(&["--morph", "sweep", "--fault", "right_sweep=0.3"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("trim_space.csv")).expect("map written");
    assert!(csv.lines().count() > 9, "{csv}");
    assert!(dir.join("healthy").join("trim_space.csv").exists());
    for (args, word) in [
        (vec!["--fault", "right_sweep=0.3"], "--morph sweep"),
        (
            vec!["--morph", "sweep", "--fault", "left_sweep=2.0"],
            "sweep limits",
        ),
        (
            vec!["--morph", "sweep", "--fault", "left_incidence=0.1"],
            "\"left_incidence\"",
        ),
        (
            vec!["--morph", "sweep", "--fault", "rudder=0.1"],
            "dihedral DOF",
        ),
        (vec!["--fault", "elevator=2.0"], "elevator limits"),
        (vec!["--fault", "thrust=-1"], "thrust limits"),
        (
            vec!["--morph", "sweep", "--fault", "left_sweep=nan"],
            "not a number",
        ),
    ] {
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(word),
            "{args:?}: {err}"
        );
    }
    // A held rudder: mapped with its freedom, the skidding turn, in the
    // CSV (zero at β = 0, where the rudder's trim value is 0 too).
    let ok = run(&["--fault", "rudder=0.0"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("trim_space.csv")).expect("map written");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect(n);
    let (b, turn, rudder) = (col("beta_rad"), col("turn_rad_s"), col("rudder_rad"));
    let mut turning = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        if f[turn].is_empty() {
            continue;
        }
        let (beta, w, r): (f64, f64, f64) = (
            f[b].parse().expect("beta"),
            f[turn].parse().expect("turn"),
            f[rudder].parse().expect("rudder"),
        );
        assert_eq!(r, 0.0, "{l}");
        if beta.abs() > 0.05 {
            assert!(w.abs() > 0.05, "{l}");
            turning += 1;
        }
    }
    assert!(turning > 0, "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
}
