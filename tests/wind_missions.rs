//! Missions in moving air: a steady wind is held through (the loop flies
//! relative to the air and drifts with it), still-air specs are unchanged
//! bit for bit, turbulence and gusts fly without departing, and bad `[wind]`
//! fields are named.

use morphwing::mission::run::{run_mission, MissionResult};
use morphwing::mission::spec::MissionSpec;

#[path = "support/specs.rs"]
mod specs;

fn spec(extra: &str, duration: f64) -> MissionSpec {
    specs::hold_spec(0.1, 0.1, duration, extra)
}

fn last_errors(r: &MissionResult, from: f64) -> (f64, f64, f64) {
    let mut m = (0.0f64, 0.0f64, 0.0f64);
    for s in r.samples.iter().filter(|s| s.t >= from) {
        m.0 = m.0.max((s.response.0 - s.target.0).abs());
        m.1 = m.1.max((s.response.1 - s.target.1).abs());
        m.2 = m.2.max(s.response.2.abs());
    }
    m
}

#[test]
fn a_steady_wind_is_flown_through_and_drifts_the_track() {
    let still = run_mission(&spec("", 20.0));
    let windy = run_mission(&spec("[wind]\nmean = [3.0, 6.0, 0.0]", 20.0));
    assert!(
        still.error.is_none() && windy.error.is_none(),
        "{:?}",
        windy.error
    );
    // Relative to the air the flight is the still-air one (the loop's air
    // data is relative to the steady wind): α, β and roll agree closely...
    let (ea, eb, er) = last_errors(&windy, 5.0);
    assert!(ea < 1e-3 && eb < 1e-3 && er < 1e-3, "{ea} {eb} {er}");
    // ...and the ground track is the still-air one carried by the wind.
    let (a, b) = (still.samples.last().unwrap(), windy.samples.last().unwrap());
    let drift = windy.samples.last().unwrap().t * nalgebra::Vector2::new(3.0, 6.0);
    let d = (b.x.fixed_rows::<2>(0) - a.x.fixed_rows::<2>(0) - drift).norm();
    assert!(d < 0.5, "track off the drifted still-air track by {d} m");
    assert!((b.airspeed - a.airspeed).abs() < 0.05);
}

#[test]
fn still_air_settings_change_nothing() {
    let plain = run_mission(&spec("", 5.0));
    let still = run_mission(&spec("[wind]\nmean = [0.0, 0.0, 0.0]\nseed = 3", 5.0));
    assert_eq!(plain.samples.len(), still.samples.len());
    for (a, b) in plain.samples.iter().zip(&still.samples) {
        assert_eq!(a.x, b.x, "t = {}", a.t);
    }
}

#[test]
fn turbulence_and_a_gust_are_flown_without_departing() {
    for extra in [
        "[wind]\nturbulence = \"light\"\nseed = 1",
        "[wind]\nturbulence = \"moderate\"\nseed = 2",
        "[wind.gust]\nat = 5.0\namplitude = 3.0\nlength = 50.0",
    ] {
        let r = run_mission(&spec(extra, 30.0));
        assert!(r.error.is_none(), "{extra}: {:?}", r.error);
        // The air did move the aircraft.
        let (ea, _, _) = last_errors(&r, 2.0);
        assert!(ea > 1e-3, "{extra}: α error {ea}");
    }
    // The same seed flies the same flight.
    let a = run_mission(&spec("[wind]\nturbulence = \"light\"\nseed = 1", 3.0));
    let b = run_mission(&spec("[wind]\nturbulence = \"light\"\nseed = 1", 3.0));
    let xa: Vec<_> = a.samples.iter().map(|s| s.x).collect();
    let xb: Vec<_> = b.samples.iter().map(|s| s.x).collect();
    assert_eq!(xa, xb);
}

/// Largest rate of the left (active) wing's dihedral between samples,
/// rad/s.
fn max_dihedral_rate(r: &MissionResult) -> f64 {
    r.samples
        .windows(2)
        .map(|w| (w[1].u.left.angles[1] - w[0].u.left.angles[1]).abs() / (w[1].t - w[0].t))
        .fold(0.0, f64::max)
}

/// The stall protection's cut moves the morph command at most 2 rad/s
/// beyond the loop's own motion (`protect_rate`): every record of the
/// moderate-turbulence hold, seeds 1–10, flies its 60 s without departing.
/// Without the limit the protection takes a wing's whole dihedral share off
/// in one tick, the loop answers at the guidance's Nyquist rate and the
/// aircraft departs: seeds 3 and 4 at 48.1 and 41.1 s (session 25; before
/// the turbulence filters' states were rescaled at airspeed changes, the
/// records differed and seeds 2 and 4 departed, seed 2 at 25 rad/s).
#[test]
fn moderate_turbulence_is_flown_through_by_every_seed_with_the_protection_rate_limit() {
    for seed in 1..=10 {
        let r = run_mission(&spec(
            &format!("[wind]\nturbulence = \"moderate\"\nseed = {seed}"),
            60.0,
        ));
        assert!(r.error.is_none(), "seed {seed}: {:?}", r.error);
        assert!(r.samples.last().is_some_and(|s| s.t >= 60.0 - 1e-9));
        if seed == 4 {
            // The limit did act in this record.
            let held = r
                .feedback
                .counters
                .map_or(0, |c| c.protect_rate_limited_ticks);
            assert!(held > 0, "seed 4: the limit never held the protection");
        }
    }
    let r = run_mission(&spec(
        "protect_rate = inf\n[wind]\nturbulence = \"moderate\"\nseed = 4",
        60.0,
    ));
    assert!(r.error.is_some(), "unlimited: no departure");
    assert!(max_dihedral_rate(&r) > 10.0);
}

/// RMS of the α and β errors from `from` on.
fn rms_errors(r: &MissionResult, from: f64) -> (f64, f64) {
    let (mut a, mut b, mut n) = (0.0, 0.0, 0usize);
    for s in r.samples.iter().filter(|s| s.t >= from) {
        a += (s.response.0 - s.target.0).powi(2);
        b += (s.response.1 - s.target.1).powi(2);
        n += 1;
    }
    ((a / n as f64).sqrt(), (b / n as f64).sqrt())
}

/// The light-turbulence target, 0.2° RMS in α and β over a 60 s
/// hold at (0.1, 0.1), Γ 0.3 inboard, 25 m/s, is met with the gust
/// feed-forward (the default), and not by the feedback alone.
#[test]
fn the_gust_feedforward_holds_light_turbulence_within_a_fifth_of_a_degree() {
    let extra = "[wind]\nturbulence = \"light\"\nseed = 1";
    let on = run_mission(&spec(extra, 60.0));
    let mut alone = spec(extra, 60.0);
    alone.run.gust_feedforward = Some(false);
    let off = run_mission(&alone);
    assert!(on.error.is_none() && off.error.is_none());
    let tol = 0.2f64.to_radians();
    let (a_on, b_on) = rms_errors(&on, 5.0);
    let (a_off, b_off) = rms_errors(&off, 5.0);
    assert!(a_on < tol && b_on < tol, "with: α {a_on}, β {b_on} rad");
    assert!(
        a_off > tol && b_off > tol,
        "without: α {a_off}, β {b_off} rad"
    );
}

#[test]
fn bad_wind_fields_are_named() {
    for (extra, word) in [
        ("[wind]\nmean = [1.0, nan, 0.0]", "wind.mean"),
        ("[wind]\nsigma = -1.0", "wind.sigma"),
        ("[wind]\nturbulence = \"light\"\nsigma = 1.0", "wind.sigma"),
        (
            "[wind.gust]\nat = 1.0\namplitude = 3.0\nlength = 0.0",
            "wind.gust.length",
        ),
        (
            "[wind.gust]\nat = 1.0\namplitude = 3.0\nlength = 5.0\ndirection = [0.0, 0.0, 0.0]",
            "wind.gust.direction",
        ),
        ("[wind]\nheight = 0.0", "wind.height"),
        (
            "[wind.gust]\nat = 1.0\namplitude = 100.0\nlength = 0.001",
            "wind.gust.length",
        ),
        // A level or failure number where a name goes: the names it takes.
        (
            "[wind]\nturbulence = 2",
            "(a string: one of `light`, `moderate`, `severe`; or sigma = σ_w in m/s)",
        ),
        (
            "[[fault]]\nat = 1.0\nchannel = \"right_dihedral\"\nkind = 2",
            "(a string: one of `ok`, `off`, `stuck`, `hard_over`, `slow`, `delayed`)",
        ),
        ("[wind]\nturbulence = \"stormy\"", "stormy"),
        ("[wind]\nspeed = 3.0", "speed"),
    ] {
        specs::assert_spec_error(extra, word);
    }
}

/// The closed-loop hold of `spec`, driven tick by tick with the mission's
/// flight configuration and `dopri` (None: the mission's): α, β every tick
/// and the integrator's steps per tick.
fn hold_angles(
    spec: &MissionSpec,
    dopri: Option<morphwing::integrate::DopriSettings>,
) -> (Vec<(f64, f64)>, f64) {
    use morphwing::flight::{Command, Flight, Frame};
    use morphwing::trim::TrimTarget;
    let model = morphwing::dynamics::Model::new(&morphwing::aircraft::Aircraft::default()).unwrap();
    let target = TrimTarget {
        speed: spec.vehicle.speed,
        alpha: 0.1,
        beta: 0.1,
        roll: 0.0,
    };
    let settings = morphwing::mission::run::guidance_settings(spec);
    let g = morphwing::guidance::Guidance::new(&model, settings, &target).unwrap();
    let mut cfg = morphwing::mission::run::flight_config(spec);
    if let Some(d) = dopri {
        cfg.dopri = d;
    }
    let mut f = Flight::new(&model, g, cfg, 0.0);
    f.start_in_wind(spec.wind.as_ref().unwrap());
    let n = (spec.run.duration * spec.run.guidance_rate_hz).round() as usize;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let tick = f.tick(
            Command::Track(&target),
            &Frame::default(),
            true,
            &[],
            |_, _, _| {},
        );
        assert!(tick.departure.is_none(), "{:?}", tick.departure);
        let x = f.state();
        let (u, v, w) = (x[7], x[8], x[9]);
        out.push((w.atan2(u), (v / (u * u + v * v + w * w).sqrt()).asin()));
    }
    (out, f.integrator_stats().steps as f64 / n as f64)
}

#[test]
fn the_flight_error_norm_holds_a_turbulent_flight_to_a_tight_reference_in_a_third_of_the_steps() {
    let spec = spec("[wind]\nturbulence = \"moderate\"\nseed = 1", 10.0);
    let mission = morphwing::mission::run::flight_config(&spec).dopri;
    assert!(
        mission.blocks.is_some(),
        "missions fly the flight error norm"
    );
    let reference = morphwing::integrate::DopriSettings {
        rtol: 1e-10,
        atol: 1e-12,
        blocks: None,
        ..mission
    };
    let componentwise = morphwing::integrate::DopriSettings {
        blocks: None,
        ..mission
    };
    let (r, rs) = hold_angles(&spec, Some(reference));
    let (b, bs) = hold_angles(&spec, None);
    let (c, cs) = hold_angles(&spec, Some(componentwise));
    let worst = |a: &[(f64, f64)]| {
        a.iter().zip(&r).fold(0.0f64, |m, (x, y)| {
            m.max((x.0 - y.0).abs()).max((x.1 - y.1).abs())
        })
    };
    let (eb, ec) = (worst(&b).to_degrees(), worst(&c).to_degrees());
    eprintln!(
        "10 s hold, moderate turbulence: flight norm {bs:.2} steps/tick, α/β within {eb:.1e}°; \
         component-wise {cs:.2}, {ec:.1e}°; reference {rs:.1} steps/tick"
    );
    assert!(eb < 0.01, "flight norm off the reference by {eb}°");
    assert!(ec < 0.01, "component-wise off the reference by {ec}°");
    assert!(
        bs < cs / 2.5,
        "flight norm {bs} steps per tick against {cs}"
    );
}

/// The actuators' C¹ segments and the ticks' stretched last steps
/// ([`morphwing::flight::TICK_REACH_END`]): the closed loop's tick-to-tick
/// commands in turbulence cost the integrator about one step per tick, as
/// a still hold does (the C² quintic took 2.2), and the flight stays
/// within a hundredth of a degree of a tight reference.
#[test]
fn a_turbulent_closed_loop_hold_takes_about_one_step_per_tick() {
    let spec = spec("[wind]\nturbulence = \"moderate\"\nseed = 1", 10.0);
    let mission = morphwing::mission::run::flight_config(&spec).dopri;
    let reference = morphwing::integrate::DopriSettings {
        rtol: 1e-10,
        atol: 1e-12,
        ..mission
    };
    let (r, _) = hold_angles(&spec, Some(reference));
    let (b, steps) = hold_angles(&spec, None);
    let worst = b.iter().zip(&r).fold(0.0f64, |m, (x, y)| {
        m.max((x.0 - y.0).abs()).max((x.1 - y.1).abs())
    });
    eprintln!(
        "10 s hold, moderate turbulence: {steps:.3} steps per tick, α/β within {:.1e}° of the reference",
        worst.to_degrees()
    );
    assert!(steps < 1.2, "{steps} steps per tick");
    assert!(
        worst.to_degrees() < 0.01,
        "off the reference by {}°",
        worst.to_degrees()
    );
}
