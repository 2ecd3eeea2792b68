//! Trim-space and stability benchmarks (a bench binary, not a timed test):
//! one linearization + mode identification at a trim point, and the 2-D
//! trim-space map of 100 × 100 = 10 000 points (target ≤ 1 s).
//!
//! `cargo bench --bench trim_space [-- --json FILE]`
//!
//! Without `--bench` (as under `cargo test --all-targets`) it only checks
//! that each case runs, on a small grid.

use std::path::PathBuf;
use std::time::Instant;

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::Model;
use morphwing::stability::{identify_modes, linearize, stability_report};
use morphwing::trim::{
    map_trim_space, trim_pitch_plane, trim_two_angle, ConstraintSide, GridSpec, MapSettings,
    MorphConfig, MorphDof, NewtonSettings, TrimTarget,
};

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let full = args.iter().any(|a| a == "--bench");
    let json_path = args
        .windows(2)
        .find(|w| w[0] == "--json")
        .map(|w| PathBuf::from(&w[1]));
    let model = Model::new(&Aircraft::default()).expect("default aircraft");
    let settings = NewtonSettings::default();

    // 1. Linearization + modes: at level flight (25 m/s) and at a two-angle
    // trim of the paper's multiaxis configuration (α 0.05, β 0.1).
    let level = trim_pitch_plane(&model, 25.0, 0.0, 0.0, None, &settings).expect("level trim");
    let cfg = MorphConfig {
        gamma: 0.3,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    };
    let target = TrimTarget {
        speed: 25.0,
        alpha: 0.05,
        beta: 0.1,
        roll: 0.0,
    };
    let two = trim_two_angle(&model, &target, &cfg, Some(&level.controls), &settings)
        .expect("two-angle trim");
    let reps = if full { 2000 } else { 3 };
    let mut lin_json = Vec::new();
    for (name, point) in [
        ("level, 25 m/s", &level),
        ("two-angle a 0.05 b 0.1, G 0.3", &two),
    ] {
        let (mut t_lin, mut t_modes, mut t_report) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..reps {
            let s = Instant::now();
            let lin = linearize(&model, point);
            let l = s.elapsed().as_secs_f64();
            let modes = identify_modes(&lin);
            t_lin.push(l * 1e6);
            t_modes.push((s.elapsed().as_secs_f64() - l) * 1e6);
            assert!(modes.is_ok(), "{name}: modes");
            let s = Instant::now();
            std::hint::black_box(stability_report(&model, point));
            t_report.push(s.elapsed().as_secs_f64() * 1e6);
        }
        let (lp, mp, rp) = (
            percentile(&mut t_lin, 0.5),
            percentile(&mut t_modes, 0.5),
            percentile(&mut t_report, 0.5),
        );
        println!(
            "linearize + modes ({name}): p50 {lp:.1} µs + {mp:.1} µs; \
             stability_report p50 {rp:.1} µs ({reps} reps)"
        );
        lin_json.push(serde_json::json!({"point": name, "linearize_us": lp, "modes_us": mp, "stability_report_us": rp}));
    }

    // 2. The 2-D trim-space map: 100 × 100 over ±0.6 rad at 25 m/s, Γ = 0,
    // inboard, dihedral (what `morphwing trim-space --n-alpha 100
    // --n-beta 100` maps), default settings (all cores, branch labels).
    let n = if full { 100 } else { 11 };
    let map_cfg = MorphConfig {
        gamma: 0.0,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    };
    let spec = GridSpec::uniform((-0.6, 0.6), n, (-0.6, 0.6), n, 25.0, map_cfg);
    let mut map_json = Vec::new();
    for (name, ms) in [
        ("default (all cores)", MapSettings::default()),
        (
            "1 thread",
            MapSettings {
                threads: 1,
                ..MapSettings::default()
            },
        ),
    ] {
        let runs = if full { 5 } else { 1 };
        let mut walls = Vec::new();
        let mut feasible = 0;
        for _ in 0..runs {
            let s = Instant::now();
            let map = map_trim_space(&model, &spec, &ms, &|_, _| {}).expect("trim-space map");
            walls.push(s.elapsed().as_secs_f64());
            feasible = map.extents().all.points;
        }
        let best = percentile(&mut walls.clone(), 0.0);
        let med = percentile(&mut walls, 0.5);
        println!(
            "trim-space map {n}x{n} ({name}): median {med:.3} s, best {best:.3} s; \
             {feasible} feasible points"
        );
        map_json.push(serde_json::json!({"settings": name, "n_alpha": n, "n_beta": n, "median_s": med, "best_s": best, "feasible": feasible}));
    }
    if !full {
        println!(
            "trim_space bench: smoke run ok (use `cargo bench --bench trim_space` for figures)"
        );
        return;
    }
    if let Some(p) = json_path {
        let j = serde_json::json!({"linearize_modes": lin_json, "trim_space_map": map_json});
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).ok();
        }
        std::fs::write(&p, serde_json::to_string_pretty(&j).unwrap_or_default())
            .expect("write json");
        println!("wrote {}", p.display());
    }
}
