//! Guidance and mission benchmarks (a bench binary, not a timed test):
//! one guidance tick along a multiaxis scroll (p50 / p99 over thousands of
//! ticks), the same with the LQR feedback (gains cached and redesigned
//! every tick), a whole scroll mission's wall time, and the full paper
//! set's wall time on all cores.
//!
//! `cargo bench --bench missions [-- --json FILE]`

use std::path::PathBuf;
use std::time::Instant;

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::Model;
use morphwing::flight::{input_limits, Command, Flight, FlightConfig, Frame};
use morphwing::guidance::feedback::{Feedback, FeedbackSettings};
use morphwing::guidance::{ActuatorModel, Guidance, GuidanceSettings, TargetPath};
use morphwing::integrate::DopriSettings;
use morphwing::mission::{collect_spec_files, run_many, run_mission, MissionSpec};
use morphwing::trim::{ConstraintSide, MorphConfig, MorphDof, TrimTarget};

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // `cargo bench` passes --bench; `cargo test --all-targets` does not: then
    // only check that the benchmark runs (one short mission), quickly.
    if !args.iter().any(|a| a == "--bench") {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let spec = MissionSpec::from_file(&root.join("mission_specs/examples/hold_trim.toml"))
            .expect("spec");
        assert!(run_mission(&spec).passed());
        println!("missions bench: smoke run ok (use `cargo bench --bench missions` for figures)");
        return;
    }
    let json_path = args
        .windows(2)
        .find(|w| w[0] == "--json")
        .map(|w| PathBuf::from(&w[1]));
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));

    // 1. Guidance tick along the paper's multiaxis scroll (the part inside
    // the trim space: T = 25 s, first 15 s), 50 Hz, repeated.
    let model = Model::new(&Aircraft::default()).expect("default aircraft");
    let path = TargetPath::Scroll {
        period: 25.0,
        alpha_amp: 0.2,
        beta_amp: 0.4,
        alpha_cp: 0.2,
        beta_cp: 0.0,
    };
    let settings = GuidanceSettings {
        morph: MorphConfig {
            gamma: 0.3,
            side: ConstraintSide::Inboard,
            dof: MorphDof::Dihedral,
            held_sweep: 0.0,
            held: Default::default(),
        },
        ..GuidanceSettings::default()
    };
    let mut ticks = Vec::new();
    for _rep in 0..5 {
        let t0 = TrimTarget {
            speed: 25.0,
            alpha: 0.0,
            beta: 0.0,
            roll: 0.0,
        };
        let mut g = Guidance::new(&model, settings, &t0).expect("initial trim");
        for k in 0..750 {
            let t = k as f64 * 0.02;
            let (a, b) = path.at(t);
            let target = TrimTarget {
                speed: 25.0,
                alpha: a,
                beta: b,
                roll: 0.0,
            };
            let s = Instant::now();
            let _ = std::hint::black_box(g.tick(&target, 0.02));
            ticks.push(s.elapsed().as_secs_f64() * 1e6);
        }
    }
    let (p50, p99, max) = {
        let mut v = ticks.clone();
        (
            percentile(&mut v, 0.5),
            percentile(&mut v, 0.99),
            percentile(&mut v, 1.0),
        )
    };
    println!("guidance tick (multiaxis scroll, {} ticks): p50 {p50:.1} µs, p99 {p99:.1} µs, max {max:.1} µs", ticks.len());

    // 1b. Guidance tick with feedback: the closed loop flies the same scroll
    // (Flight, LQR on), and a mirror guidance + feedback is timed on the
    // flown states, once redesigning the gains when the commanded trim
    // moved more than 0.02 rad (the default) or 0.005 rad, and at every
    // tick; spread over ticks (the default) or designed at once; with the
    // default stall protection (0.17 rad).
    let mut fb_json = Vec::new();
    for (regain, spread) in [(0.02, false), (0.02, true), (0.005, false), (0.0, false)] {
        let fs = FeedbackSettings {
            regain_step: regain,
            spread,
            ..FeedbackSettings::default()
        };
        let cfg = FlightConfig {
            dt: 0.02,
            dopri: DopriSettings::default(),
            actuator: ActuatorModel::Perfect,
            feedback: Some(fs),
        };
        let limits = input_limits(model.aircraft(), MorphDof::Dihedral);
        let mut samples = Vec::new();
        let (mut designs, mut immediate) = (0, 0);
        for _rep in 0..3 {
            let t0 = TrimTarget::level(25.0, 0.0);
            let g = Guidance::new(&model, settings, &t0).expect("initial trim");
            let mut flight = Flight::new(&model, g.clone(), cfg, 0.0);
            let mut mirror = g;
            let mut fb = Feedback::new(fs);
            for k in 0..750 {
                let (a, b) = path.at(k as f64 * 0.02);
                let target = TrimTarget {
                    speed: 25.0,
                    alpha: a,
                    beta: b,
                    roll: 0.0,
                };
                let x = *flight.state();
                let s = Instant::now();
                let c = *mirror.tick(&target, 0.02).expect("target");
                let point = c.point();
                std::hint::black_box(fb.update(&model, &point, &x, &limits, 0.02));
                samples.push(s.elapsed().as_secs_f64() * 1e6);
                flight.tick(
                    Command::Track(&target),
                    &Frame::default(),
                    true,
                    &[],
                    |_, _, _| {},
                );
            }
            designs += fb.counters().designs;
            immediate += fb.counters().immediate_designs;
        }
        let mut v = samples.clone();
        let (q50, q99, qmax) = (
            percentile(&mut v, 0.5),
            percentile(&mut v, 0.99),
            percentile(&mut v, 1.0),
        );
        println!(
            "guidance tick + LQR feedback (regain step {regain} rad{}, {} ticks, {designs} designs, {immediate} of them within a tick): p50 {q50:.1} µs, p99 {q99:.1} µs, max {qmax:.1} µs",
            match (spread, regain == 0.02) {
                (true, true) => ", design spread over ticks (the default)",
                (true, false) => ", design spread over ticks",
                (false, _) => ", designed at once",
            },
            samples.len()
        );
        fb_json.push(serde_json::json!({"regain_step": regain, "spread": spread, "p50": q50, "p99": q99, "max": qmax, "ticks": samples.len(), "designs": designs, "immediate_designs": immediate}));
    }

    // 2. Whole missions, one thread: a 30 s and a 90 s yaw scroll (the
    // costliest kind: the Dutch roll is excited all along), a 120 s pitch
    // scroll and a 60 s waypoint mission.
    let mut single = Vec::new();
    for rel in [
        "mission_specs/paper/yaw_scroll_T10.toml",
        "mission_specs/paper/yaw_scroll_T30.toml",
        "mission_specs/paper/pitch_scroll_T40.toml",
        "mission_specs/examples/waypoints.toml",
    ] {
        let spec = MissionSpec::from_file(&root.join(rel)).expect("spec");
        let mut walls = Vec::new();
        for _ in 0..5 {
            let s = Instant::now();
            let r = run_mission(&spec);
            walls.push(s.elapsed().as_secs_f64());
            std::hint::black_box(r.samples.len());
        }
        let w = percentile(&mut walls, 0.5);
        println!(
            "mission {:<28} {:>6.1} s simulated in {:>7.1} ms wall: {:>6.0}× real time",
            spec.name,
            spec.run.duration,
            w * 1e3,
            spec.run.duration / w
        );
        single.push(serde_json::json!({"name": spec.name, "duration_s": spec.run.duration, "wall_s": w, "realtime_factor": spec.run.duration / w}));
    }

    // 3. The full paper set, all cores.
    let files = collect_spec_files(&[root.join("mission_specs/paper")]).expect("paper specs");
    let specs: Vec<MissionSpec> = files
        .iter()
        .map(|f| MissionSpec::from_file(f).expect("spec"))
        .collect();
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let s = Instant::now();
    let results = run_many(&specs, threads, &|_| {});
    let wall = s.elapsed().as_secs_f64();
    let sim: f64 = specs.iter().map(|s| s.run.duration).sum();
    let passed = results.iter().filter(|r| r.passed()).count();
    println!("paper set: {} missions ({passed} pass), {sim:.0} s simulated in {wall:.2} s wall on {threads} threads", specs.len());

    // 4. What turbulence costs: the 60 s closed-loop hold in moderate
    // Dryden turbulence against the same hold in still air, interleaved,
    // median of 7 runs each.
    let turb =
        MissionSpec::from_file(&root.join("mission_specs/examples/hold_turbulence_moderate.toml"))
            .expect("turbulence spec");
    let mut still = turb.clone();
    still.wind = None;
    let (mut wt, mut ws) = (Vec::new(), Vec::new());
    for _ in 0..7 {
        for (spec, out) in [(&still, &mut ws), (&turb, &mut wt)] {
            let s = Instant::now();
            let r = run_mission(spec);
            out.push(s.elapsed().as_secs_f64());
            assert!(r.error.is_none(), "{:?}", r.error);
        }
    }
    let (mt, ms) = (percentile(&mut wt, 0.5), percentile(&mut ws, 0.5));
    let d = turb.run.duration;
    println!(
        "turbulence cost: 60 s hold, still air {:.0}x real time, moderate turbulence {:.0}x ({:+.1} % wall time)",
        d / ms,
        d / mt,
        100.0 * (mt / ms - 1.0)
    );
    // Where the time goes: the integrator's steps per tick in each flight
    // (the flight loop of the runner, driven directly).
    let steps_per_tick = |spec: &MissionSpec| {
        let v = &spec.vehicle;
        let settings = morphwing::mission::run::guidance_settings(spec);
        let target = TrimTarget {
            speed: v.speed,
            alpha: 0.1,
            beta: 0.1,
            roll: 0.0,
        };
        let g = Guidance::new(&model, settings, &target).expect("trim");
        let mut f = Flight::new(&model, g, morphwing::mission::run::flight_config(spec), 0.0);
        if let Some(w) = &spec.wind {
            f.start_in_wind(w);
        }
        let n = (spec.run.duration * spec.run.guidance_rate_hz).round() as usize;
        for _ in 0..n {
            f.tick(
                Command::Track(&target),
                &Frame::default(),
                true,
                &[],
                |_, _, _| {},
            );
        }
        let st = f.integrator_stats();
        (st.steps as f64 / n as f64, st.rhs_evals as f64 / n as f64)
    };
    let (ss, se) = steps_per_tick(&still);
    let (ts, te) = steps_per_tick(&turb);
    println!(
        "  integrator per tick: still air {ss:.2} steps ({se:.1} rhs), turbulence {ts:.2} steps ({te:.1} rhs)"
    );
    // The generator alone.
    let mut dry = morphwing::atmosphere::Dryden::new(
        morphwing::atmosphere::Intensity::Severity(morphwing::atmosphere::Severity::Moderate),
        2.0,
        1,
    );
    let s = Instant::now();
    let mut acc = 0.0;
    for _ in 0..1_000_000 {
        acc += dry.step(0.02, 25.0, 100.0).0[2];
    }
    let gen_us = s.elapsed().as_secs_f64();
    println!("  Dryden step (six components): {gen_us:.3} µs ({acc:.1e})");
    let turbulence = serde_json::json!({"still_wall_s": ms, "turbulence_wall_s": mt, "still_realtime_factor": d / ms, "turbulence_realtime_factor": d / mt, "steps_per_tick": {"still": ss, "turbulence": ts}, "rhs_per_tick": {"still": se, "turbulence": te}, "dryden_step_us": gen_us});

    if let Some(p) = json_path {
        let j = serde_json::json!({
            "turbulence_cost": turbulence,
            "guidance_tick_us": {"p50": p50, "p99": p99, "max": max, "ticks": ticks.len()},
            "guidance_feedback_tick_us": fb_json,
            "missions": single,
            "paper_set": {"missions": specs.len(), "passed": passed, "simulated_s": sim, "wall_s": wall, "threads": threads},
        });
        if let Some(d) = p.parent() {
            std::fs::create_dir_all(d).ok();
        }
        std::fs::write(&p, serde_json::to_string_pretty(&j).unwrap_or_default())
            .expect("write json");
        println!("wrote {}", p.display());
    }
}
