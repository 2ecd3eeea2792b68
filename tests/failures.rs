//! Actuator failures in headless missions: a stuck dihedral on the
//! actively morphing wing at interior trims of the healthy map at Γ 0.3
//! (the target): the flight stays controlled and either holds the
//! target within 1° or is clamped at the reduced space's edge with the
//! reason; bad `[[fault]]` entries are named.

use morphwing::mission::run::run_mission;
use morphwing::mission::spec::MissionSpec;

#[path = "support/specs.rs"]
mod specs;

fn spec(alpha: f64, beta: f64, fault: &str) -> MissionSpec {
    specs::hold_spec(alpha, beta, 30.0, fault)
}

/// A step from level flight at 2 s to (α, β) (the holding map's flight):
/// at the failure the feedback still has a share in the stuck wing's
/// angle, so the wing is frozen off the target's trim.
fn step_spec(speed: f64, alpha: f64, beta: f64, fault: &str) -> MissionSpec {
    step_spec_with(speed, "dihedral", alpha, beta, 30.0, fault)
}

/// [`step_spec`] with the morph DOF and the duration.
fn step_spec_with(
    speed: f64,
    morph: &str,
    alpha: f64,
    beta: f64,
    duration: f64,
    fault: &str,
) -> MissionSpec {
    let text = format!(
        "name = \"step-test\"\n[vehicle]\nspeed = {speed:?}\ngamma = 0.3\nconstraint = \"inboard\"\nmorph = \"{morph}\"\n\
         [path]\nkind = \"step\"\nalpha1 = {alpha:?}\nbeta1 = {beta:?}\nat = 2.0\nramp = 1.0\n\
         [run]\nduration = {duration:?}\nmode = \"guidance\"\n{fault}\n"
    );
    match MissionSpec::from_toml_str(&text, "step-test.toml") {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

/// The largest α or β error of a flight from `t0` on, rad.
fn worst_error_after(r: &morphwing::mission::run::MissionResult, t0: f64) -> f64 {
    r.samples
        .iter()
        .filter(|s| s.t >= t0)
        .map(|s| {
            (s.response.0 - s.target.0)
                .abs()
                .max((s.response.1 - s.target.1).abs())
        })
        .fold(0.0f64, f64::max)
}

#[test]
fn a_stuck_active_wing_dihedral_is_held_or_clamped_never_a_departure() {
    let (mut held, mut clamped) = (0, 0);
    // Held trims near level flight; and steps to large sideslip (|β|
    // 0.275–0.3), failed 2 s after the step while the feedback still has a
    // share in the wing's angle, where the reconfiguration's cold solve
    // from level flight ended on another branch of the reduced trim space
    // and the jump departed; and at 50 m/s to the fold at α 0.35, where the
    // wing sticks at its limit beyond the held trim's angle and the command
    // jumped to a held point the reduced space reaches only 0.6 rad of
    // morph away.
    let points = [0.0, 0.1, 0.2]
        .into_iter()
        .flat_map(|a| [-0.2, -0.1, 0.1, 0.2].map(|b| (a, b, None)))
        .chain(
            [
                (25.0, 0.05, 0.275),
                (25.0, -0.1, 0.3),
                (25.0, 0.15, 0.3),
                (50.0, 0.35, 0.075),
            ]
            .into_iter()
            .flat_map(|(u, a, b)| [(a, -b, Some(u)), (a, b, Some(u))]),
        );
    let n = points.clone().count();
    for (alpha, beta, step) in points {
        // β ≥ 0: the right wing is inboard and constrained, the left
        // one morphs; β < 0 the other way round.
        let wing = if beta >= 0.0 { "left" } else { "right" };
        let fault = format!("[[fault]]\nat = 5.0\nchannel = \"{wing}_dihedral\"\nkind = \"stuck\"");
        let r = run_mission(&match step {
            Some(speed) => step_spec(speed, alpha, beta, &fault),
            None => spec(alpha, beta, &fault),
        });
        assert!(r.error.is_none(), "({alpha}, {beta}): {:?}", r.error);
        let last: Vec<_> = r.samples.iter().filter(|s| s.t >= 25.0).collect();
        let err = last
            .iter()
            .map(|s| {
                (s.response.0 - s.target.0)
                    .abs()
                    .max((s.response.1 - s.target.1).abs())
            })
            .fold(0.0f64, f64::max);
        let end = last.last().expect("samples");
        if err.to_degrees() < 1.0 {
            held += 1;
        } else {
            assert!(
                end.clamped && end.limiting.is_some(),
                "({alpha}, {beta}): error {:.2}° and not clamped",
                err.to_degrees()
            );
            clamped += 1;
        }
    }
    eprintln!("stuck active-wing dihedral: {held} held, {clamped} clamped of {n}");
}

/// A slow active-wing dihedral (a tenth of its rate) is a constraint too:
/// failed in level flight at 1 s, before a step at 2 s to (0.1, ±0.2),
/// that wing stays at its angle when it failed (the guidance commands
/// it there) and the other wing does the morphing; the target is held
/// within 1°. Flown through without the reconfiguration, the slow wing
/// would move to the trim's angle (0.3 → 0.6 rad and more) at 0.3 rad/s.
#[test]
fn a_slow_active_wing_dihedral_is_a_constraint_and_the_step_is_held() {
    use morphwing::dynamics::DIHEDRAL;
    for beta in [-0.2, 0.2] {
        let wing = if beta >= 0.0 { "left" } else { "right" };
        let fault = format!("[[fault]]\nat = 1.0\nchannel = \"{wing}_dihedral\"\nkind = \"slow\"");
        let r = run_mission(&step_spec(25.0, 0.1, beta, &fault));
        assert!(r.error.is_none(), "{beta}: {:?}", r.error);
        let angle = |s: &morphwing::mission::run::MissionSample| {
            let (slow, other) = if beta >= 0.0 {
                (&s.u.left, &s.u.right)
            } else {
                (&s.u.right, &s.u.left)
            };
            (slow.angles[DIHEDRAL], other.angles[DIHEDRAL])
        };
        let at_failure = r
            .samples
            .iter()
            .find(|s| s.t >= 1.0)
            .map(|s| angle(s).0)
            .expect("samples");
        let (mut slow_moved, mut other_moved) = (0.0f64, 0.0f64);
        for s in &r.samples {
            let (a, b) = angle(s);
            if s.t >= 1.0 {
                slow_moved = slow_moved.max((a - at_failure).abs());
            }
            other_moved = other_moved.max((b - 0.3).abs());
        }
        assert!(
            slow_moved < 1e-3,
            "{beta}: the slow wing moved {slow_moved} rad"
        );
        assert!(
            other_moved > 0.05,
            "{beta}: the other wing moved {other_moved} rad only"
        );
        let err = worst_error_after(&r, 25.0);
        assert!(
            err.to_degrees() < 1.0,
            "{beta}: error {:.2}°",
            err.to_degrees()
        );
    }
}

/// A sweep-DOF flight at 25 m/s Γ 0.3 inboard with a step at 2 s to
/// `(alpha, beta)` and the sweep of `wing` stuck at `at` s.
fn sweep_spec(alpha: f64, beta: f64, wing: &str, at: f64) -> MissionSpec {
    let fault = format!("[[fault]]\nat = {at:?}\nchannel = \"{wing}_sweep\"\nkind = \"stuck\"");
    step_spec_with(25.0, "sweep", alpha, beta, 60.0, &fault)
}

/// The largest roll of a flight from `t0` on, rad.
fn worst_roll_after(r: &morphwing::mission::run::MissionResult, t0: f64) -> f64 {
    r.samples
        .iter()
        .filter(|s| s.t >= t0)
        .map(|s| s.response.2.abs())
        .fold(0.0f64, f64::max)
}

/// A stuck sweep of the active wing (sweep DOF) changes the DOF: that wing
/// is held where it froze and the other wing morphs in dihedral, which its
/// trim has at Γ. Kept in the sweep DOF (tried in session 20) the other
/// wing swept from 0, where sweep has no yaw derivative: (−0.1, ±0.05) at
/// 25 m/s Γ 0.3 inboard departed within 6 s, the guidance switching that
/// sweep between signs. Flown through with the full design it was held
/// within 1.18°; with reduced-input gains alone (session 22) within
/// 0.001° when stuck on the target's trim (5 s), but stuck in level flight
/// before the step (1 s) it ended 23° off in β, banked 29°, where the full
/// design departed at 15 s. Reconfigured, both are held within 0.05°, the
/// wings within 0.5° of level.
#[test]
fn a_stuck_active_wing_sweep_reconfigures_to_the_other_wings_dihedral() {
    for at in [5.0, 1.0] {
        for beta in [0.05, -0.05] {
            // β ≥ 0: the right wing is inboard and constrained, the left
            // one sweeps (also at β = 0, the level flight at 1 s).
            let wing = if beta >= 0.0 { "left" } else { "right" };
            let r = run_mission(&sweep_spec(-0.1, beta, wing, at));
            assert!(r.error.is_none(), "{at} s, β {beta}: {:?}", r.error);
            let err = worst_error_after(&r, 30.0);
            assert!(
                err.to_degrees() < 0.05,
                "{at} s, β {beta}: error {:.3}°",
                err.to_degrees()
            );
            let roll = worst_roll_after(&r, 30.0);
            assert!(
                roll.to_degrees() < 0.5,
                "{at} s, β {beta}: roll {:.2}°",
                roll.to_degrees()
            );
        }
    }
}

/// A stuck sweep of the constrained wing waits (its sweep is where the
/// constraint has it; reconfiguring at once took the active wing's sweep
/// to 0 in one tick, 17–27 rad/s): when the target's sideslip changes sign
/// and the guidance would make the failed wing the active one, the flight
/// reconfigures, near β = 0, without a jump (every wing angle below
/// 2 rad/s; measured 0.47), and the new target is held within 0.05°.
/// With the full design flown through it ended 11.6° off in β; with
/// reduced-input gains alone 19.7°, rolling to 33°.
#[test]
fn a_stuck_constrained_wing_sweep_reconfigures_when_that_wing_would_morph() {
    for (wing, b) in [("right", 0.1), ("left", -0.1)] {
        let text = format!(
            "name = \"stuck-sweep-switch\"\n[vehicle]\nspeed = 25.0\ngamma = 0.3\nconstraint = \"inboard\"\nmorph = \"sweep\"\n\
             [path]\nkind = \"waypoints\"\npoints = [\n\
             {{ t = 0.0, alpha = 0.0, beta = 0.0 }},\n{{ t = 3.0, alpha = 0.05, beta = {b:?} }},\n\
             {{ t = 10.0, alpha = 0.05, beta = {b:?} }},\n{{ t = 13.0, alpha = 0.05, beta = {:?} }},\n]\n\
             [run]\nduration = 45.0\nmode = \"guidance\"\n\
             [[fault]]\nat = 5.0\nchannel = \"{wing}_sweep\"\nkind = \"stuck\"\n",
            -b
        );
        let spec = match MissionSpec::from_toml_str(&text, "stuck-sweep-switch.toml") {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let r = run_mission(&spec);
        assert!(r.error.is_none(), "{wing}: {:?}", r.error);
        let err = worst_error_after(&r, 25.0);
        assert!(
            err.to_degrees() < 0.05,
            "{wing}: error {:.3}°",
            err.to_degrees()
        );
        let mut fastest = 0.0f64;
        for w in r.samples.windows(2) {
            let dt = w[1].t - w[0].t;
            for (a, b) in [(&w[0].u.left, &w[1].u.left), (&w[0].u.right, &w[1].u.right)] {
                for k in 0..3 {
                    fastest = fastest.max((b.angles[k] - a.angles[k]).abs() / dt);
                }
            }
        }
        assert!(
            fastest < 2.0,
            "{wing}: a wing angle moved at {fastest:.2} rad/s"
        );
    }
}

#[test]
fn bad_faults_are_named() {
    for (fault, word) in [
        (
            "[[fault]]\nat = 0.5\nchannel = \"left_wing\"\nkind = \"stuck\"",
            "fault[0].channel",
        ),
        // At or after the end of the 1 s run: it would never happen.
        (
            "[[fault]]\nat = 1.0\nchannel = \"rudder\"\nkind = \"stuck\"",
            "not before the end of the run",
        ),
        (
            "[[fault]]\nat = -1.0\nchannel = \"rudder\"\nkind = \"stuck\"",
            "fault[0].at",
        ),
        (
            "[[fault]]\nat = 0.5\nchannel = \"rudder\"\nkind = \"jammed\"",
            "jammed",
        ),
    ] {
        specs::assert_spec_error(fault, word);
    }
}

/// A frozen sweep whose reconfiguration finds no trim (a hard-over to the
/// stop, −0.8 rad, at (−0.1, 0.05)) is flown through with the full design,
/// and the flight does not try again every tick: no tick after the
/// failure reports a reconfiguration, and it stays in flight.
#[test]
fn a_sweep_reconfiguration_without_a_trim_is_not_retried_every_tick() {
    use morphwing::flight::{Command, Flight, Frame};
    use morphwing::guidance::actuator::FailureKind;
    use morphwing::guidance::Guidance;
    use morphwing::trim::TrimTarget;
    let spec = sweep_spec(-0.1, 0.05, "left", 5.0);
    let model = match morphwing::dynamics::Model::new(&morphwing::aircraft::Aircraft::default()) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let target = TrimTarget {
        speed: 25.0,
        alpha: -0.1,
        beta: 0.05,
        roll: 0.0,
    };
    let settings = morphwing::mission::run::guidance_settings(&spec);
    let g = match Guidance::new(&model, settings, &target) {
        Ok(g) => g,
        Err(e) => panic!("{e}"),
    };
    let mut f = Flight::new(
        &model,
        g,
        morphwing::mission::run::flight_config(&spec),
        0.0,
    );
    let fly = |f: &mut Flight, n: usize| {
        let mut reconfigured = 0;
        for _ in 0..n {
            let tick = f.tick(
                Command::Track(&target),
                &Frame::default(),
                true,
                &[],
                |_, _, _| {},
            );
            assert!(tick.departure.is_none(), "{:?}", tick.departure);
            reconfigured += usize::from(tick.reconfigured.is_some());
        }
        reconfigured
    };
    fly(&mut f, 100);
    let said = f.fail(3, FailureKind::HardOver);
    assert!(said.contains("not reconfigured"), "{said}");
    assert_eq!(fly(&mut f, 500), 0);
}

/// A second failure keeps the sweep reconfiguration
/// (`mission_specs/examples/stuck_sweep.toml`: the constrained wing's sweep
/// stuck at 5 s, reconfigured at the sideslip reversal, then the elevator
/// stuck at 20 s, flown on reduced-input gains). Before the fix the
/// elevator's failure took the guidance "back to its healthy
/// configuration" (the reconfigured flight has the other wing active), the
/// stuck sweep the morph input again, and the flight departed at 28.6 s.
#[test]
fn a_second_failure_keeps_the_sweep_reconfiguration() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("mission_specs/examples/stuck_sweep.toml");
    let spec = match MissionSpec::from_file(&path) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let r = run_mission(&spec);
    assert!(r.error.is_none(), "{:?}", r.error);
    assert!(r.passed(), "{:?}", r.checks);
}

/// Thrust, elevator or rudder frozen at 1 s, in level flight, before a step
/// at 2 s (25 m/s Γ 0.3 inboard), or at 5 s on the target's trim: the trim
/// holds the control and solves for the freedom its job goes to
/// (`trim::HeldSurfaces`: the path angle, the airspeed, a skidding turn).
/// Every flight stays in control; a target the held trim reaches is held
/// within 0.05° (measured ≤ 0.017°), one beyond it is clamped with the
/// reason. Before the held trims these steps settled
/// where the five inputs left put them, unclamped: elevator 2.3–9.2° off in
/// α, rudder 1.7–8.6° off in β (README, "Reduced-input gains").
#[test]
fn a_frozen_thrust_elevator_or_rudder_is_held_in_the_trim_and_the_step_held_or_clamped() {
    // (channel, kind, failed at s, α, β, held: else clamped)
    let cases = [
        ("thrust", "stuck", 1.0, 0.1, 0.1, true),
        ("thrust", "off", 1.0, 0.1, 0.1, true),
        ("thrust", "hard_over", 1.0, 0.1, 0.1, true),
        ("elevator", "stuck", 1.0, 0.0, -0.15, true),
        ("elevator", "stuck", 1.0, 0.2, 0.0, false),
        ("rudder", "stuck", 1.0, 0.1, 0.1, true),
        ("rudder", "stuck", 1.0, -0.1, 0.05, true),
        ("rudder", "stuck", 1.0, 0.0, -0.15, false),
        // Off on the target's trim: the rudder trails from −0.127 rad to 0
        // and the held trim follows it at a pace the wing can follow (its
        // dihedral goes from 0.39 to −0.67 rad); solved for 0 at once, the
        // wing was commanded 0.63 rad in one tick and the flight departed.
        ("rudder", "off", 5.0, 0.1, 0.1, true),
    ];
    for (channel, kind, at, alpha, beta, held) in cases {
        let fault = format!("[[fault]]\nat = {at:?}\nchannel = \"{channel}\"\nkind = \"{kind}\"");
        let r = run_mission(&step_spec_with(25.0, "dihedral", alpha, beta, 40.0, &fault));
        let name = format!("{channel} {kind} at {at} s ({alpha}, {beta})");
        assert!(r.error.is_none(), "{name}: {:?}", r.error);
        let err = worst_error_after(&r, 30.0).to_degrees();
        let last: Vec<_> = r.samples.iter().filter(|s| s.t >= 30.0).collect();
        let end = last.last().expect("samples");
        if held {
            assert!(err < 0.05, "{name}: {err:.3}° off");
            assert!(!end.clamped, "{name}: clamped by {:?}", end.limiting);
        } else {
            assert!(
                end.clamped && end.limiting.is_some(),
                "{name}: {err:.2}° off and not clamped"
            );
        }
        let (first, fin) = (last[0], end);
        let dt = fin.t - first.t;
        match channel {
            // 60 N climbs (at 0.67 rad), the engine off glides (−0.145
            // rad); stuck at the level trim's 11.4 N the flight stays
            // within a few cm/s of level.
            "thrust" => {
                let climb = -(fin.x[2] - first.x[2]) / dt;
                let ok = match kind {
                    "hard_over" => climb > 10.0,
                    "off" => climb < -2.0,
                    _ => climb.abs() < 0.5,
                };
                assert!(ok, "{name}: climbs at {climb:.2} m/s");
            }
            // A held sideslip without the rudder is a turn.
            "rudder" if held => {
                let yaw = |s: &morphwing::mission::run::MissionSample| {
                    let q = s.x.fixed_rows::<4>(morphwing::dynamics::QUAT).into_owned();
                    morphwing::dynamics::frames::euler_321(
                        &morphwing::dynamics::frames::dcm_from_quat(&q),
                    )
                    .2
                };
                let turned = (yaw(fin) - yaw(first)).sin().abs();
                assert!(turned > 0.05, "{name}: turned {turned:.3}");
            }
            _ => {}
        }
    }
}

/// Why an elevator or rudder run away to its stop (FAILURE_TYPE_WRONG,
/// ±0.87 rad) is flown through, not held: with the surface held there, no
/// (α, β) of the ±0.6 rad grid has a trim, whatever the freedom the held
/// slot solves for (airspeed 0.6–1.6 U for the elevator, a skidding turn
/// up to ±0.5 rad/s for the rudder). The same search finds the held trims
/// of a surface held near its trim value, so it can find them.
#[test]
fn an_elevator_or_rudder_at_its_stop_has_no_held_trim_anywhere() {
    use morphwing::aircraft::Aircraft;
    use morphwing::dynamics::Model;
    use morphwing::trim::cold::{solve_cold, ColdSettings};
    use morphwing::trim::{ConstraintSide, MorphConfig, MorphDof, TrimTarget};
    let model = Model::new(&Aircraft::default()).unwrap();
    let count = |elevator: Option<f64>, rudder: Option<f64>| {
        let mut config = MorphConfig {
            gamma: 0.3,
            side: ConstraintSide::Inboard,
            dof: MorphDof::Dihedral,
            held_sweep: 0.0,
            held: Default::default(),
        };
        config.held.elevator = elevator;
        config.held.rudder = rudder;
        let mut n = 0;
        for i in 0..=12 {
            for j in 0..=12 {
                let t = TrimTarget {
                    speed: 25.0,
                    alpha: -0.6 + 0.1 * i as f64,
                    beta: -0.6 + 0.1 * j as f64,
                    roll: 0.0,
                };
                n += solve_cold(&model, &t, &config, &ColdSettings::default()).is_ok() as usize;
            }
        }
        n
    };
    for stop in [0.87, -0.87] {
        assert_eq!(count(Some(stop), None), 0, "elevator at {stop}");
        assert_eq!(count(None, Some(stop)), 0, "rudder at {stop}");
    }
    // Near the trim values the same search finds held trims.
    let (e, r) = (count(Some(0.1248), None), count(None, Some(0.1)));
    eprintln!("held trims on the 13 x 13 grid: elevator 0.1248 {e}, rudder 0.1 {r}");
    assert!(e > 0 && r > 10, "elevator {e}, rudder {r}");
}

/// A channel that answers half a second late (DELAYED) is designed out of
/// the feedback and flies the trim's commands alone, late: a step from
/// level flight to (0.1, 0.1) with each of the surfaces, incidences and
/// dihedrals delayed from 1 s is flown without departing and settles on the
/// target. Fed back late, the loop's corrections came out of phase and the
/// aircraft departed even from level flight within 30 s (elevator, rudder,
/// either incidence).
#[test]
fn a_delayed_channel_is_flown_by_the_trim_and_the_step_is_held() {
    let mut bad = Vec::new();
    for ch in [
        "elevator",
        "rudder",
        "left_incidence",
        "right_incidence",
        "left_dihedral",
        "right_dihedral",
    ] {
        let fault = format!("[[fault]]\nat = 1.0\nchannel = \"{ch}\"\nkind = \"delayed\"");
        let r = run_mission(&step_spec(25.0, 0.1, 0.1, &fault));
        let worst = worst_error_after(&r, 15.0);
        eprintln!(
            "delayed {ch}: error {:?}, largest α/β error after 15 s {:.3}°",
            r.error,
            worst.to_degrees()
        );
        if r.error.is_some() || r.metrics.is_none() || worst > 1f64.to_radians() {
            bad.push(format!("{ch}: {:?}, {:.2}°", r.error, worst.to_degrees()));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("; "));
}
