//! Simulated seconds per wall second, headless (SPEC §9), and the same
//! figures for JSBSim's stock c172x on this machine.
//!
//! ```text
//! cargo bench --bench realtime
//! cargo bench --bench realtime -- --json out/bench.json
//! cargo bench --bench realtime -- --quick          # fewer repeats, quick JSBSim run
//! cargo bench --bench realtime -- --no-jsbsim      # our figures only
//! ```
//!
//! The run (60 s, not a steady trim): the paper's two-angle control set with
//! Γ = 0.3 rad, inboard, dihedral as the morph DOF. Start trimmed at 25 m/s,
//! α = β = 0; an elevator doublet (±0.02 rad, 3–5 s); then all controls
//! move smoothly (C², quintic) to the trim at β = 0.15 (8 → 28 s: the
//! outboard wing's dihedral, both incidences, rudder, elevator, thrust) and
//! back (28 → 48 s), open loop. The morph rates and accelerations feed the
//! multibody equations. The aircraft sideslips up to ≈ 9° and, banking up
//! to ≈ 47°, turns through more than a full circle of heading (≈ 460°) at
//! 23–37 m/s, losing ≈ 100 m (the ranges are printed on every run).
//!
//! Integrators, each repeated and reported as the median:
//! * Dormand–Prince 5(4) at the mission tolerance (`MISSION_TOLERANCE`,
//!   rtol 1e-6, atol 1e-8), one `advance` over the 60 s with the step capped
//!   at 0.05 s (as `sim` caps it for its 20 Hz output) — the figure compared
//!   with JSBSim — and, for reference, without a cap;
//! * the same stepped frame by frame at 50 Hz (how missions and the SITL loop
//!   drive it: one `advance` per frame, FSAL invalidated every frame);
//! * `sim::simulate` with 20 Hz samples (including the per-sample flow
//!   diagnostics);
//! * classic RK4 at 1 kHz (the fixed-step real-time option), and at 120 Hz
//!   for reference.
//!
//! JSBSim: `scripts/bench_jsbsim.py --json <tmp>` run with `.venv/bin/python`
//! (created by `scripts/test.sh`), timing `fdm.run()` of the c172x at its
//! native 120 Hz and at 1 kHz. The ratios compare our real-time factors with
//! JSBSim's: DP/JSBSim(120 Hz) and RK4 1 kHz/JSBSim(1 kHz).
//!
//! Cargo passes `--bench` to harness-less bench binaries; unknown flags are
//! ignored.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::{normalize_quat, Model, StateVec};
use morphwing::integrate::{Dopri5, DopriSettings, Rk4, Stats};
use morphwing::sim::{simulate, Integrator, Sample, Schedule, SimSettings, MISSION_TOLERANCE};
use morphwing::trim::{
    solve_cold, ColdSettings, ConstraintSide, Controls, MorphConfig, MorphDof, TrimTarget,
};
use serde_json::{json, Value};

const DURATION: f64 = 60.0;
const SPEED: f64 = 25.0;

struct Args {
    json: Option<PathBuf>,
    quick: bool,
    jsbsim: bool,
}

fn parse_args() -> Args {
    let mut a = Args {
        json: None,
        quick: false,
        jsbsim: true,
    };
    // `cargo test --all-targets` runs bench binaries without `--bench`: then
    // only a quick smoke run (no JSBSim), so the test suite stays fast.
    if !std::env::args().any(|a| a == "--bench") {
        a.quick = true;
        a.jsbsim = false;
    }
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        match s.as_str() {
            "--json" => a.json = it.next().map(PathBuf::from),
            "--quick" => a.quick = true,
            "--no-jsbsim" => a.jsbsim = false,
            "-h" | "--help" => {
                println!(
                    "realtime bench: cargo bench --bench realtime -- [--json FILE] [--quick] \
                     [--no-jsbsim]"
                );
                std::process::exit(0);
            }
            _ => {} // --bench and whatever else cargo or criterion pass
        }
    }
    a
}

/// The maneuver schedule (absolute values; smooth quintic segments between
/// each channel's keyframes, holds after its last one) from two trim points
/// of the paper's two-angle control set: `t0` the start, `t1` a sideslipped
/// one. An elevator doublet of ±`d` rad at 3–5 s; then every control moves
/// slowly from `t0` to `t1` (8 → 28 s: the active wing's dihedral rises
/// from Γ, incidences, rudder, elevator and thrust follow) and back
/// (28 → 48 s).
fn maneuver_toml(t0: &Controls, t1: &Controls, d: f64) -> String {
    let e0 = t0.elevator;
    let mut keys: Vec<(f64, String)> = vec![
        (3.0, format!("elevator = {e0}")),
        (3.5, format!("elevator = {}", e0 - d)),
        (4.5, format!("elevator = {}", e0 + d)),
        (5.0, format!("elevator = {e0}")),
    ];
    for (t, c) in [(8.0, t0), (28.0, t1), (48.0, t0)] {
        let (l, r) = c.wing_angles();
        keys.push((
            t,
            format!(
                "thrust = {}\nelevator = {}\nrudder = {}\nleft = {{ sweep = {}, dihedral = {}, incidence = {} }}\nright = {{ sweep = {}, dihedral = {}, incidence = {} }}",
                c.thrust, c.elevator, c.rudder, l[0], l[1], l[2], r[0], r[1], r[2]
            ),
        ));
    }
    keys.sort_by(|a, b| a.0.total_cmp(&b.0));
    keys.iter()
        .map(|(t, k)| format!("[[keyframe]]\nt = {t:?}\n{k}\n"))
        .collect()
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One measured case.
struct Case {
    name: &'static str,
    key: &'static str,
    wall_s: Vec<f64>,
    stats: Stats,
    final_state: StateVec,
}

impl Case {
    fn median_wall(&self) -> f64 {
        median(&mut self.wall_s.clone())
    }
    fn rtf(&self) -> f64 {
        DURATION / self.median_wall()
    }
    /// Real-time factor of the fastest repetition (least disturbed by other
    /// load on the machine).
    fn rtf_best(&self) -> f64 {
        DURATION / self.wall_s.iter().copied().fold(f64::INFINITY, f64::min)
    }
    fn us_per_rhs(&self) -> f64 {
        self.median_wall() / self.stats.rhs_evals as f64 * 1e6
    }
    fn to_json(&self) -> Value {
        let mut w = self.wall_s.clone();
        w.sort_by(|a, b| a.partial_cmp(b).unwrap());
        json!({
            "name": self.name,
            "sim_seconds": DURATION,
            "reps": self.wall_s.len(),
            "wall_s_median": self.median_wall(),
            "wall_s_min": w[0],
            "wall_s_max": w[w.len() - 1],
            "realtime_factor": self.rtf(),
            "realtime_factor_best": self.rtf_best(),
            "steps": self.stats.steps,
            "rejected": self.stats.rejected,
            "rhs_evals": self.stats.rhs_evals,
            "us_per_rhs": self.us_per_rhs(),
        })
    }
}

fn measure(
    name: &'static str,
    key: &'static str,
    reps: usize,
    mut run: impl FnMut() -> (Stats, StateVec),
) -> Case {
    run(); // warm-up
    let mut wall_s = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = run();
        wall_s.push(t0.elapsed().as_secs_f64());
        last = Some(r);
    }
    let (stats, final_state) = last.expect("reps ≥ 1");
    Case {
        name,
        key,
        wall_s,
        stats,
        final_state,
    }
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}

fn logical_cores() -> usize {
    std::fs::read_to_string("/proc/cpuinfo")
        .map(|s| s.lines().filter(|l| l.starts_with("processor")).count())
        .ok()
        .filter(|&n| n > 0)
        .unwrap_or(0)
}

/// Run the JSBSim script; `Err` says why it could not.
fn run_jsbsim(root: &Path, quick: bool) -> Result<Value, String> {
    let py = root.join(".venv/bin/python");
    let script = root.join("scripts/bench_jsbsim.py");
    if !py.exists() {
        return Err(format!("{} does not exist", py.display()));
    }
    let out = std::env::temp_dir().join(format!("morphwing_jsbsim_{}.json", std::process::id()));
    let mut cmd = Command::new(&py);
    cmd.arg(&script).arg("--json").arg(&out).current_dir(root);
    if quick {
        cmd.arg("--quick");
    }
    println!(
        "running {} {} --json {}{}",
        py.display(),
        script.display(),
        out.display(),
        if quick { " --quick" } else { "" }
    );
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run {}: {e}", py.display()))?;
    let text = std::fs::read_to_string(&out);
    let _ = std::fs::remove_file(&out);
    let text = text.map_err(|e| format!("script exited with {status}, no JSON ({e})"))?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| format!("bad JSON from the script: {e}"))?;
    if !status.success() {
        println!("note: bench_jsbsim.py exited with {status} (its JSON is used anyway)");
    }
    Ok(v)
}

fn main() {
    let args = parse_args();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let reps = if args.quick { 3 } else { 7 };

    // ---- the maneuver -----------------------------------------------------
    let model = Model::new(&Aircraft::default()).expect("default aircraft");
    let config = MorphConfig {
        gamma: 0.3,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    };
    let cold = ColdSettings::default();
    let tg0 = TrimTarget {
        speed: SPEED,
        alpha: 0.0,
        beta: 0.0,
        roll: 0.0,
    };
    let tg1 = TrimTarget { beta: 0.15, ..tg0 };
    let t0 = solve_cold(&model, &tg0, &config, &cold).expect("start trim");
    let t1 = solve_cold(&model, &tg1, &config, &cold).expect("sideslip trim");
    let schedule = Schedule::from_toml_str(
        &maneuver_toml(&t0.controls, &t1.controls, 0.02),
        "<realtime maneuver>",
        t0.controls.inputs(),
    )
    .expect("maneuver schedule");
    let x0 = t0.state(&model);
    let (rtol, atol) = match MISSION_TOLERANCE {
        Integrator::Dopri { rtol, atol } => (rtol, atol),
        Integrator::Rk4 { .. } => unreachable!("missions use Dormand–Prince"),
    };
    let machine = json!({
        "cpu_model": cpu_model(),
        "logical_cores": logical_cores(),
        "available_parallelism": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    });
    println!(
        "machine: {} ({} logical cores)",
        machine["cpu_model"].as_str().unwrap_or("?"),
        machine["logical_cores"]
    );

    // The trajectory once (1 Hz samples), to show it is a maneuver and sane.
    let traj = simulate(
        &model,
        &x0,
        &schedule,
        &SimSettings {
            duration: DURATION,
            sample_dt: 1.0,
            integrator: MISSION_TOLERANCE,
        },
    );
    if let Some(e) = traj.error {
        eprintln!("error: the maneuver run failed: {e}");
        std::process::exit(1);
    }
    let range = |f: &dyn Fn(&Sample) -> f64| {
        traj.samples
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                let v = f(s);
                (lo.min(v), hi.max(v))
            })
    };
    let deg = f64::to_degrees;
    let ranges = [
        ("airspeed_mps", range(&|s| s.snap.airspeed)),
        ("alpha_deg", range(&|s| deg(s.snap.alpha))),
        ("beta_deg", range(&|s| deg(s.snap.beta))),
        ("roll_deg", range(&|s| deg(s.snap.euler.0))),
        ("pitch_deg", range(&|s| deg(s.snap.euler.1))),
        ("left_dihedral_deg", range(&|s| deg(s.u.left.angles[1]))),
        ("altitude_m", range(&|s| -s.x[2])),
    ];
    // Heading turned through (yaw unwrapped), deg.
    let heading_change = deg(traj
        .samples
        .windows(2)
        .fold((0.0, 0.0), |(yaw, max): (f64, f64), w| {
            let mut d = w[1].snap.euler.2 - w[0].snap.euler.2;
            if d > std::f64::consts::PI {
                d -= std::f64::consts::TAU;
            } else if d < -std::f64::consts::PI {
                d += std::f64::consts::TAU;
            }
            (yaw + d, max.max((yaw + d).abs()))
        })
        .1);
    println!(
        "maneuver: 60 s from trim at 25 m/s (Gamma 0.3 inboard): elevator doublet, then a slow \
         sideslip to beta 0.15 and back, open loop"
    );
    println!(
        "  {}; heading change up to {heading_change:.0} deg",
        ranges
            .iter()
            .map(|(k, (lo, hi))| format!("{k} {lo:.1}..{hi:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    );

    // ---- the measurements -------------------------------------------------
    let rhs = |t: f64, x: &StateVec| model.rhs(x, &schedule.inputs_at(t));
    let dp_settings = DopriSettings {
        rtol,
        atol,
        h_max: 0.05,
        ..DopriSettings::default()
    };
    let mut cases = Vec::new();
    // One `advance` over the whole flight.
    let whole = |settings: DopriSettings| {
        let mut dp = Dopri5::new(settings);
        let (mut t, mut x) = (0.0, x0);
        let st = dp
            .advance(&mut { rhs }, &mut t, &mut x, DURATION, &mut normalize_quat)
            .expect("DP run");
        (st, x)
    };
    // One `advance` per 50 Hz frame (FSAL invalidated every frame), the
    // quaternion renormalised after every step or once per frame (as
    // `Flight::tick` does).
    let frames = |settings: DopriSettings, every_step: bool| {
        let dt = 0.02;
        let mut dp = Dopri5::new(DopriSettings {
            h_max: dt,
            ..settings
        });
        let (mut t, mut x) = (0.0, x0);
        let mut st = Stats::default();
        let n = (DURATION / dt).round() as usize;
        for k in 0..n {
            dp.invalidate_derivative();
            let t1 = (k + 1) as f64 * dt;
            st += if every_step {
                dp.advance(&mut { rhs }, &mut t, &mut x, t1, &mut normalize_quat)
            } else {
                dp.advance(&mut { rhs }, &mut t, &mut x, t1, &mut |_: &mut StateVec| {})
            }
            .expect("DP frame");
            normalize_quat(&mut x);
        }
        (st, x)
    };
    // The flight error norm (what missions, `serve` and `sim` fly since
    // session 24): the state as four vectors.
    let flight_settings = DopriSettings {
        blocks: Some(&morphwing::dynamics::FLIGHT_ERROR_BLOCKS),
        ..dp_settings
    };
    cases.push(measure(
        "Dormand-Prince, mission tolerance, h_max 0.05 s",
        "dopri_mission",
        reps,
        || whole(dp_settings),
    ));
    cases.push(measure(
        "Dormand-Prince, mission tolerance, no step cap",
        "dopri_mission_uncapped",
        reps,
        || whole(DopriSettings::with_tolerances(rtol, atol)),
    ));
    cases.push(measure(
        "Dormand-Prince, mission tolerance, 50 Hz frames",
        "dopri_mission_50hz_frames",
        reps,
        || frames(dp_settings, true),
    ));
    cases.push(measure(
        "Dormand-Prince, mission tolerance, flight error norm, h_max 0.05 s",
        "dopri_mission_flight_norm",
        reps,
        || whole(flight_settings),
    ));
    cases.push(measure(
        "Dormand-Prince, mission tolerance, flight error norm, 50 Hz frames",
        "dopri_mission_flight_norm_50hz_frames",
        reps,
        || frames(flight_settings, false),
    ));
    cases.push(measure(
        "sim::simulate, mission tolerance, 20 Hz samples",
        "simulate_mission_20hz",
        reps,
        || {
            let r = simulate(
                &model,
                &x0,
                &schedule,
                &SimSettings {
                    duration: DURATION,
                    sample_dt: 0.05,
                    integrator: MISSION_TOLERANCE,
                },
            );
            assert!(r.error.is_none());
            (r.stats, r.samples.last().unwrap().x)
        },
    ));
    for (name, key, dt) in [
        ("RK4, 1 kHz", "rk4_1khz", 1e-3),
        ("RK4, 120 Hz", "rk4_120hz", 1.0 / 120.0),
    ] {
        cases.push(measure(name, key, reps, || {
            let mut rk = Rk4::new(dt);
            let (mut t, mut x) = (0.0, x0);
            let st = rk
                .advance(&mut { rhs }, &mut t, &mut x, DURATION, &mut normalize_quat)
                .expect("RK4 run");
            (st, x)
        }));
    }
    // Accuracy against a tight Dormand–Prince reference (position and
    // velocity at 60 s).
    let reference = {
        let mut dp = Dopri5::new(DopriSettings {
            rtol: 1e-11,
            atol: 1e-13,
            h_max: 0.05,
            ..DopriSettings::default()
        });
        let (mut t, mut x) = (0.0, x0);
        dp.advance(&mut { rhs }, &mut t, &mut x, DURATION, &mut normalize_quat)
            .expect("reference run");
        x
    };
    let err = |x: &StateVec| {
        (
            (x.fixed_rows::<3>(0) - reference.fixed_rows::<3>(0)).norm(),
            (x.fixed_rows::<3>(7) - reference.fixed_rows::<3>(7)).norm(),
        )
    };
    // One rhs evaluation on its own (at the state halfway through the run).
    let rhs_us = {
        let xm = traj.samples[traj.samples.len() / 2].x;
        let um = schedule.inputs_at(30.0);
        let n = 200_000;
        let mut v: Vec<f64> = (0..reps)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..n {
                    std::hint::black_box(model.rhs(std::hint::black_box(&xm), &um));
                }
                t.elapsed().as_secs_f64() / n as f64 * 1e6
            })
            .collect();
        median(&mut v)
    };

    println!();
    println!(
        "{:<50}{:>11}{:>9}{:>9}{:>10}{:>10}{:>11}{:>11}",
        "ours (60 s maneuver, median of reps)",
        "RT factor",
        "(best)",
        "steps",
        "rhs",
        "us/rhs",
        "err pos m",
        "err vel"
    );
    for c in &cases {
        let (ep, ev) = err(&c.final_state);
        println!(
            "{:<50}{:>10.0}x{:>8.0}x{:>9}{:>10}{:>10.3}{:>11.1e}{:>11.1e}",
            c.name,
            c.rtf(),
            c.rtf_best(),
            c.stats.steps,
            c.stats.rhs_evals,
            c.us_per_rhs(),
            ep,
            ev
        );
    }
    println!("one rhs evaluation alone: {rhs_us:.3} us");

    // ---- JSBSim -------------------------------------------------------------
    let jsb = if args.jsbsim {
        println!();
        match run_jsbsim(&root, args.quick) {
            Ok(v) => Some(v),
            Err(why) => {
                println!("JSBSim comparison skipped: {why}.");
                println!(
                    "  To get it: bash scripts/test.sh --no-rust   (or: python3.11 -m venv .venv && \
                     .venv/bin/pip install jsbsim==1.2.1), then rerun this bench."
                );
                None
            }
        }
    } else {
        None
    };
    let case = |key: &str| cases.iter().find(|c| c.key == key).expect("case");
    let dp = case("dopri_mission");
    let rk = case("rk4_1khz");
    let mut ratios = Value::Null;
    if let Some(j) = &jsb {
        let f = |k: &str, f: &str| j[k][f].as_f64();
        if let (Some(j120), Some(j1k)) = (
            f("c172x_120hz", "realtime_factor"),
            f("c172x_1khz", "realtime_factor"),
        ) {
            let r_dp = dp.rtf() / j120;
            let r_rk = rk.rtf() / j1k;
            let r_frames = case("dopri_mission_50hz_frames").rtf() / j120;
            let r_sim = case("simulate_mission_20hz").rtf() / j120;
            println!();
            println!(
                "{:<58}{:>12}{:>12}{:>8}  target",
                "comparison (same machine)", "ours", "JSBSim", "ratio"
            );
            let row = |name: &str, ours: f64, theirs: f64, target: Option<f64>| {
                let r = ours / theirs;
                println!(
                    "{name:<58}{ours:>11.0}x{theirs:>11.0}x{r:>8.2}  {}",
                    match target {
                        Some(t) => format!("{} {t}", if r >= t { "met, >=" } else { "MISSED, <" }),
                        None => String::new(),
                    }
                );
            };
            row(
                "DP mission tol. vs c172x at 120 Hz (RT factor)",
                dp.rtf(),
                j120,
                Some(1.5),
            );
            row(
                "DP mission tol., 50 Hz frames vs c172x 120 Hz",
                case("dopri_mission_50hz_frames").rtf(),
                j120,
                None,
            );
            row(
                "sim::simulate 20 Hz samples vs c172x 120 Hz",
                case("simulate_mission_20hz").rtf(),
                j120,
                None,
            );
            row(
                "RK4 1 kHz vs c172x at 1 kHz (RT factor)",
                rk.rtf(),
                j1k,
                Some(2.5),
            );
            if let (Some(u120), Some(u1k)) = (
                f("c172x_120hz", "us_per_step"),
                f("c172x_1khz", "us_per_step"),
            ) {
                println!(
                    "per step: JSBSim c172x {u120:.2} us (120 Hz), {u1k:.2} us (1 kHz); ours: one rhs \
                     {rhs_us:.3} us, one RK4 step {:.2} us",
                    rk.us_per_rhs() * 4.0
                );
            }
            if let Some(tm) = j["c172x_trim_ms"].as_f64() {
                println!(
                    "JSBSim c172x full trim: {tm:.2} ms (see benches/flight_model.rs for ours)"
                );
            }
            // Best repetition against best repetition (the least disturbed
            // by other load on the machine).
            let best = |k: &str| match (f(k, "dt_s"), f(k, "us_per_step_min")) {
                (Some(dt), Some(us)) if us > 0.0 => Some(dt / (us * 1e-6)),
                _ => None,
            };
            let (b_dp, b_rk) = match (best("c172x_120hz"), best("c172x_1khz")) {
                (Some(b120), Some(b1k)) => {
                    let (a, b) = (dp.rtf_best() / b120, rk.rtf_best() / b1k);
                    println!(
                        "best repetition vs best repetition: DP/JSBSim(120 Hz) {a:.2}, \
                         RK4 1 kHz/JSBSim(1 kHz) {b:.2}"
                    );
                    (json!(a), json!(b))
                }
                _ => (Value::Null, Value::Null),
            };
            ratios = json!({
                "dopri_mission_vs_jsbsim_120hz_best": b_dp,
                "rk4_1khz_vs_jsbsim_1khz_best": b_rk,
                "dopri_mission_vs_jsbsim_120hz": r_dp,
                "dopri_mission_50hz_frames_vs_jsbsim_120hz": r_frames,
                "simulate_mission_20hz_vs_jsbsim_120hz": r_sim,
                "rk4_1khz_vs_jsbsim_1khz": r_rk,
                "targets": {
                    "dopri_mission_vs_jsbsim_120hz": 1.5,
                    "rk4_1khz_vs_jsbsim_1khz": 2.5,
                },
                "met": {
                    "dopri_mission_vs_jsbsim_120hz": r_dp >= 1.5,
                    "rk4_1khz_vs_jsbsim_1khz": r_rk >= 2.5,
                },
            });
        } else {
            println!("JSBSim JSON lacks the real-time factors; no ratios.");
        }
    }

    if let Some(path) = &args.json {
        let doc = json!({
            "bench": "realtime",
            "command": "cargo bench --bench realtime -- --json FILE",
            "machine": machine,
            "quick": args.quick,
            "maneuver": {
                "description": "60 s open loop from the two-angle trim at 25 m/s, alpha 0, beta 0 \
                    (Gamma 0.3 inboard, dihedral DOF): elevator doublet +-0.02 rad at 3-5 s, then \
                    all controls smoothly to the trim at beta 0.15 (8-28 s) and back (28-48 s)",
                "duration_s": DURATION,
                "ranges": ranges.iter().map(|(k, (lo, hi))| (k.to_string(), json!([lo, hi])))
                    .collect::<serde_json::Map<_, _>>(),
                "max_heading_change_deg": heading_change,
            },
            "rhs_us": rhs_us,
            "ours": cases.iter().map(|c| {
                let mut v = c.to_json();
                let (ep, ev) = err(&c.final_state);
                v["final_position_error_m"] = json!(ep);
                v["final_velocity_error_mps"] = json!(ev);
                (c.key.to_string(), v)
            }).collect::<serde_json::Map<_, _>>(),
            "jsbsim": jsb.clone().unwrap_or(Value::Null),
            "ratios": ratios,
        });
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            let _ = std::fs::create_dir_all(dir);
        }
        match std::fs::write(path, serde_json::to_string_pretty(&doc).unwrap() + "\n") {
            Ok(()) => println!("\nwrote {}", path.display()),
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", path.display());
                std::process::exit(1);
            }
        }
    }
}
