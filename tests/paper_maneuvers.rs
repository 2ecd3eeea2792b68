//! Issue 10's edge target: "a target beyond the edge is clamped and held at
//! the edge without departure: all 20 paper maneuvers run to the end
//! without departing".
//!
//! Each of the twenty specs of `mission_specs/paper` is flown closed loop
//! (`feedback = "lqr"`), both as written (the paper's precomputed
//! feed-forward plus the LQR, what the README's comparison reports) and
//! with the onboard guidance computing the trims in the loop (what the
//! vehicle flies). Twelve of them ask for α or β beyond our trim space.
//! Asserted for every run: no departure and no guidance error (the whole
//! duration is flown), wings level within 10° (the target roll is zero),
//! and the flown α and β near the trim space: α ≤ 21° (the tail-stall fold
//! is at 15°; measured up to 19.8° in the overshoot at the edge), |β| ≤ 24°
//! (the rudder edge is at 17–20°; measured up to 21.5°), that is, held at
//! the edge rather than flown through it. Before the edge slide, the
//! command's slew limit, the α/β probes and the feedback's wing hand-over
//! (issue 10, session 10) seven of them departed, the other five beyond
//! the space reached α 56° or rolled 179° on the way.
//!
//! The open loop (the paper's method) is not asserted here: beyond the
//! space it departs, as the README's comparison shows.

use morphwing::mission::spec::{FeedbackMode, GuidanceMode, MissionSpec};
use morphwing::mission::{collect_spec_files, run_many, MissionResult};

fn paper_specs() -> Vec<MissionSpec> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("mission_specs/paper");
    let files = collect_spec_files(&[dir]).expect("paper specs");
    let specs: Vec<MissionSpec> = files
        .iter()
        .map(|f| MissionSpec::from_file(f).expect("spec"))
        .collect();
    assert_eq!(specs.len(), 20, "the paper's twenty maneuvers");
    specs
}

fn judge_roll(
    label: &str,
    results: &[MissionResult],
    roll_max_deg: &dyn Fn(&str) -> f64,
) -> Vec<String> {
    let mut bad = Vec::new();
    for r in results {
        let name = format!("{label} {}", r.spec.name);
        let Some(m) = &r.metrics else {
            bad.push(format!("{name}: no metrics ({:?})", r.error));
            continue;
        };
        let last = r.samples.last().map_or(0.0, |s| s.t);
        let (mut a_max, mut b_max) = (0.0f64, 0.0f64);
        for s in &r.samples {
            a_max = a_max.max(s.response.0.abs());
            b_max = b_max.max(s.response.1.abs());
        }
        eprintln!(
            "{name}: {:.1} s flown, α max {:.1}°, β max {:.1}°, roll max {:.1}°, error {:?}",
            last,
            a_max.to_degrees(),
            b_max.to_degrees(),
            m.roll_abs_max.to_degrees(),
            r.error
        );
        if let Some(e) = &r.error {
            bad.push(format!("{name}: {e}"));
        }
        if last < r.spec.run.duration - 0.05 {
            bad.push(format!("{name}: stopped at {last:.2} s"));
        }
        if m.roll_abs_max.to_degrees() > roll_max_deg(&r.spec.name) {
            bad.push(format!("{name}: roll {:.1}°", m.roll_abs_max.to_degrees()));
        }
        if a_max.to_degrees() > 21.0 || b_max.to_degrees() > 24.0 {
            bad.push(format!(
                "{name}: α {:.1}°, β {:.1}° (through the edge)",
                a_max.to_degrees(),
                b_max.to_degrees()
            ));
        }
    }
    bad
}

/// The twenty flown closed loop, as written (the precomputed feed-forward)
/// and with the onboard guidance, each spec changed by `set` first; what
/// [`judge_roll`] finds wrong.
fn fly_both(
    tag: &str,
    set: &dyn Fn(&mut MissionSpec),
    roll_max_deg: &dyn Fn(&str) -> f64,
) -> Vec<String> {
    let mut bad = Vec::new();
    for (label, mode) in [
        ("precomputed+lqr", None),
        ("guidance+lqr", Some(GuidanceMode::Guidance)),
    ] {
        let specs: Vec<MissionSpec> = paper_specs()
            .into_iter()
            .map(|mut s| {
                s.run.feedback = Some(FeedbackMode::Lqr);
                if let Some(m) = mode {
                    s.run.mode = m;
                }
                set(&mut s);
                s
            })
            .collect();
        let results = run_many(&specs, 2, &|_| {});
        bad.extend(judge_roll(&format!("{label}{tag}"), &results, roll_max_deg));
    }
    bad
}

/// With the defaults (the feedback's stall protection at 0.17 rad and the
/// gain redesigns spread over ticks) the twenty run to the end with the
/// wings level within 4° (measured 2.6°).
#[test]
fn all_twenty_paper_maneuvers_run_to_the_end_closed_loop() {
    let bad = fly_both("", &|_| {}, &|_| 4.0);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Without the stall protection, designed at once, a probed edge let go at
/// once, the rudder's edge at the limit itself (the defaults before
/// session 16), the twenty run to the end with the wings level within 10°
/// (measured ≤ 3.8°), the rapid scroll at T = 5 s, Γ 0 inboard within 30°
/// (measured 25.2°). The roll at the clamp of the rapid scrolls is chaotic
/// without the protection: spread, the rapid scroll at T = 5 s, Γ 0.3
/// outboard, rolls to 13°, and with the probed edge kept 3 ticks to 42°
/// (the feedback's incidence share stalls a wing at the clamp). Chaotic
/// also in the sense that small changes of the model decide it: with the
/// actuators' C² quintic segments (until session 28) the rapid scroll at
/// T = 5 s, Γ 0 inboard rolled to 4.6° at rtol 1e-9 and tighter but to
/// 24–25° at 1e-6 and at 1e-8; with the C¹ cubic segments it rolls to
/// 25.2° (precomputed) and 24.2° (onboard guidance) at every tolerance from
/// 1e-6 to 1e-11. These are flown at rtol 1e-9, where the answer does not
/// depend on the integrator.
#[test]
fn without_the_stall_protection_designed_at_once_the_twenty_still_run_to_the_end() {
    let unprotected = |s: &mut MissionSpec| {
        s.run.rtol = 1e-9;
        s.run.atol = 1e-11;
        s.run.stall_protect = Some(f64::INFINITY);
        s.run.spread_design = Some(false);
        s.run.edge_keep_ticks = Some(0);
        // The rudder's edge (session 19) is a default of the protected
        // loop too: without it, as before.
        s.run.rudder_edge = Some(1.0);
        // So are braking at the edge and the command's acceleration limit
        // (session 20).
        s.run.edge_brake = Some(0.0);
        s.run.max_accel = Some(0.0);
    };
    let roll_max = |name: &str| {
        if name == "paper-rapid-scroll-T5-g0-inboard" {
            30.0
        } else {
            10.0
        }
    };
    let bad = fly_both("-protect", &unprotected, &roll_max);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
