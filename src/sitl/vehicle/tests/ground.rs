//! LAND, ground contact, TAKEOFF, HOLD after a maneuver.

use super::*;

pub(super) fn run_until(v: &mut Vehicle, seconds: f64, stop: impl Fn(&Vehicle) -> bool) -> bool {
    let mut out = Vec::new();
    for _ in 0..(seconds / v.dt()).round() as usize {
        v.tick(&mut out);
        out.clear();
        if stop(v) {
            return true;
        }
    }
    false
}

pub(super) fn extended_landed_state(v: &Vehicle) -> MavLandedState {
    match v.message(
        EXTENDED_SYS_STATE_DATA::ID,
        v.time(),
        v.state(),
        &Inputs::default(),
    ) {
        Some(MavMessage::EXTENDED_SYS_STATE(e)) => e.landed_state,
        m => panic!("no EXTENDED_SYS_STATE: {m:?}"),
    }
}

/// LAND (MAV_CMD_NAV_LAND, MAVSDK `action.land()`) from 100 m: glide,
/// flare, touchdown below 1 m/s sink (the target), wings level,
/// then disarmed and at rest on the ground (EXTENDED_SYS_STATE ON_GROUND,
/// height 0, zero speed) while time runs on; OFFBOARD is refused there.
#[test]
fn land_glides_flares_touches_down_and_disarms() {
    let mut v = vehicle(VehicleConfig::default());
    assert_eq!(
        cmd(&mut v, MavCmd::MAV_CMD_NAV_LAND, [0.0; 7]),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(v.mode(), Mode::Land);
    assert_eq!(
        extended_landed_state(&v),
        MavLandedState::MAV_LANDED_STATE_LANDING
    );
    assert!(
        run_until(&mut v, 200.0, |v| v.landed()),
        "no touchdown in 200 s"
    );
    let (sink, ground, t) = v.touchdown().expect("touchdown recorded");
    eprintln!("touchdown at t = {t:.1} s: sink {sink:.3} m/s, ground speed {ground:.2} m/s");
    assert!(sink < 1.0 && sink > 0.0, "sink {sink}");
    assert_eq!(
        (v.stats().landings, v.stats().crashes, v.stats().resets),
        (1, 0, 0)
    );
    assert!(!v.armed());
    assert_eq!(
        extended_landed_state(&v),
        MavLandedState::MAV_LANDED_STATE_ON_GROUND
    );
    let t_land = v.time();
    run(&mut v, 5.0, None);
    assert!(
        (v.time() - t_land - 5.0).abs() < 1e-9,
        "time runs on the ground"
    );
    assert!(v.height().abs() < 1e-12);
    assert!(FlightSnapshot::of(v.state()).airspeed < 1e-12);
    assert!(euler_of(&v).0.abs() < 1e-12 && euler_of(&v).1.abs() < 1e-12);
    let q = q_of(0.0, 0.0);
    assert_eq!(offboard_at(&mut v, q), MavResult::MAV_RESULT_DENIED);
    assert!(v.landed());
}

/// Any ground contact outside LAND is a crash: in the paper's open loop
/// (MW_FB_ENABLE 0) HOLD's level trim is spirally unstable and spirals
/// down into the ground; the crash is reported and counted, and the
/// vehicle restarts trimmed in HOLD at the start height (as after a
/// departure). LAND itself needs the feedback and is refused here.
#[test]
fn ground_contact_outside_land_is_a_crash_and_restarts() {
    let mut v = vehicle(VehicleConfig::default());
    assert!(v.apply_param(params::idx::FB_ENABLE, 0.0).is_ok());
    assert_eq!(
        cmd(&mut v, MavCmd::MAV_CMD_NAV_LAND, [0.0; 7]),
        MavResult::MAV_RESULT_DENIED
    );
    // A small upset starts the spiral.
    assert_eq!(
        offboard_at(&mut v, q_of(0.0, 0.05)),
        MavResult::MAV_RESULT_ACCEPTED
    );
    run(&mut v, 2.0, Some(q_of(0.0, 0.05)));
    enter_hold(&mut v);
    assert!(
        run_until(&mut v, 900.0, |v| v.stats().crashes > 0),
        "no crash in 900 s of open-loop HOLD (height {:.1} m, {} resets)",
        v.height(),
        v.stats().resets
    );
    assert_eq!(v.stats().landings, 0);
    assert_eq!(v.stats().resets, 1);
    assert!(!v.landed());
    assert_eq!(v.mode(), Mode::Hold);
    assert!(
        (v.height() - START_HEIGHT).abs() < 1.0,
        "restarted at {:.1} m",
        v.height()
    );
    let (sink, _, t) = v.touchdown().expect("the contact is recorded");
    eprintln!("open-loop crash at t = {t:.1} s, sink {sink:.2} m/s");
    assert!(sink > 0.0);
}

/// TAKEOFF while airborne climbs to MIS_TAKEOFF_ALT and then holds it;
/// from the ground after a landing (armed again) it is a hand launch that
/// climbs to the altitude given in param7 (AMSL) and holds. HOLD never
/// holds below HOLD_MIN_HEIGHT.
#[test]
fn takeoff_climbs_to_its_altitude_then_holds() {
    let mut v = vehicle(VehicleConfig::default());
    assert!(v.apply_param(params::idx::TAKEOFF_ALT, 130.0).is_ok());
    let nan = f32::NAN;
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, nan, nan, nan, nan]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        extended_landed_state(&v),
        MavLandedState::MAV_LANDED_STATE_TAKEOFF
    );
    // AUTO.TAKEOFF is an AUTO mode (PX4 sets the flag, as for LOITER).
    let MavMessage::HEARTBEAT(h) = v.heartbeat() else {
        panic!("a heartbeat")
    };
    assert!(h
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED));
    let (_, texts) = super::texts_wind_faults::drained_texts(&mut v);
    assert!(texts.contains("climbing to 130 m from 100 m"), "{texts}");
    assert!(
        run_until(&mut v, 120.0, |v| v.mode() == Mode::Hold),
        "TAKEOFF never completed"
    );
    run(&mut v, 60.0, None);
    assert!(
        (v.height() - 130.0).abs() < 2.0,
        "held at {:.2} m",
        v.height()
    );
    // Land, then launch from the ground.
    cmd(&mut v, MavCmd::MAV_CMD_NAV_LAND, [0.0; 7]);
    assert!(run_until(&mut v, 300.0, |v| v.landed()));
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, nan, nan, nan, (HOME.2 + 40.0) as f32]
        ),
        MavResult::MAV_RESULT_DENIED,
        "disarmed"
    );
    cmd(
        &mut v,
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, nan, nan, nan, (HOME.2 + 40.0) as f32]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(!v.landed());
    assert!(
        run_until(&mut v, 120.0, |v| v.mode() == Mode::Hold),
        "launch never completed"
    );
    run(&mut v, 30.0, None);
    assert!(
        (v.height() - 40.0).abs() < 2.0,
        "held at {:.2} m",
        v.height()
    );
    assert_eq!(v.stats().crashes, 0);
    // HOLD entered low climbs to HOLD_MIN_HEIGHT.
    assert_eq!(
        cmd(
            &mut v,
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            [0.0, 0.0, 0.0, nan, nan, nan, (HOME.2 + 1.0) as f32]
        ),
        MavResult::MAV_RESULT_DENIED,
        "below the smallest take-off altitude"
    );
    // NaN is "not given" (MIS_TAKEOFF_ALT); ±∞ is a value outside the
    // range, refused (it used to be taken as NaN).
    for h in [f32::INFINITY, f32::NEG_INFINITY] {
        assert_eq!(
            cmd(
                &mut v,
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                [0.0, 0.0, 0.0, nan, nan, nan, h]
            ),
            MavResult::MAV_RESULT_DENIED,
            "altitude {h}"
        );
    }
}

/// The HOLD target after the paper's multiaxis scroll (Fig. 11,
/// T = 10 s, Γ = 0.3 inboard, flown in OFFBOARD as the target path of
/// mission_specs/paper/multiaxis_scroll_T10.toml): over five minutes of
/// HOLD the heading stays within 2° of HOLD's reference; after 30 s of
/// recovery the height stays within 5 m and the wings level within 2°
/// (the recovery's height transient, ~5 m, is printed).
#[test]
fn hold_after_the_multiaxis_scroll_keeps_heading_and_height() {
    let spec = crate::mission::MissionSpec::from_file(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("mission_specs/paper/multiaxis_scroll_T10.toml"),
    )
    .expect("spec");
    let mut v = vehicle(VehicleConfig {
        morph: MorphConfig {
            gamma: spec.vehicle.gamma,
            side: spec.vehicle.constraint,
            dof: spec.vehicle.morph,
            held_sweep: 0.0,
            held: Default::default(),
        },
        ..VehicleConfig::default()
    });
    let mut out = Vec::new();
    let (a0, b0) = spec.path.at(0.0);
    assert_eq!(
        offboard_at(&mut v, q_of(a0, b0)),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let t0 = v.time();
    while v.time() - t0 < spec.run.duration {
        let (a, b) = spec.path.at(v.time() - t0);
        setpoint(&mut v, q_of(a, b));
        v.tick(&mut out);
        out.clear();
    }
    assert_eq!(v.stats().resets, 0, "departed during the scroll");
    assert_eq!(enter_hold(&mut v), MavResult::MAV_RESULT_ACCEPTED);
    let (chi0, h0) = v.hold_reference();
    let (mut all, mut late) = ((0.0f64, 0.0f64, 0.0f64), (0.0f64, 0.0f64, 0.0f64));
    for k in 0..(300.0 / v.dt()) as usize {
        v.tick(&mut out);
        out.clear();
        let p = v.flight_path();
        let e = (
            angle_diff(p.y.atan2(p.x), chi0),
            (v.height() - h0).abs(),
            euler_of(&v).0.abs(),
        );
        all = (all.0.max(e.0), all.1.max(e.1), all.2.max(e.2));
        if k as f64 * v.dt() >= 30.0 {
            late = (late.0.max(e.0), late.1.max(e.1), late.2.max(e.2));
        }
    }
    let deg = |x: (f64, f64, f64)| (x.0.to_degrees(), x.1, x.2.to_degrees());
    eprintln!(
        "HOLD after the multiaxis scroll: whole 300 s heading {:.3}°, height {:.2} m, roll {:.2}°; after 30 s {:.3}°, {:.2} m, {:.3}°",
        deg(all).0, deg(all).1, deg(all).2, deg(late).0, deg(late).1, deg(late).2
    );
    assert_eq!(v.stats().resets, 0, "departed in HOLD");
    assert!(
        all.0.to_degrees() < 2.0 && late.1 < 5.0 && late.2.to_degrees() < 2.0,
        "whole {:?}, after 30 s {:?}",
        deg(all),
        deg(late)
    );
}
