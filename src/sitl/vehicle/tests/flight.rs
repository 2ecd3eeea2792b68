//! OFFBOARD holds, HOLD, coordinated turns.

use super::*;

/// The attitudes the issue found unheld in OFFBOARD at the default Γ = 0
/// (open-loop spiral and real divergences there): with the feedback on
/// (the default) each is held within 1° in pitch and heading and 2° in
/// roll, 20 s after 10 s to settle; with MW_FB_ENABLE = 0 (the paper's
/// open loop) at least one is not, so the test can tell the two apart.
#[test]
fn offboard_holds_attitudes_the_open_loop_cannot() {
    let targets = [(12.0f64, -8.0f64), (8.0, 6.0), (-5.0, 10.0)];
    let mut open_loop_worst = 0.0f64;
    for fb in [1.0, 0.0] {
        for &(pitch_deg, heading_deg) in &targets {
            let mut v = vehicle(VehicleConfig::default());
            let mut out = Vec::new();
            assert!(v.apply_param(params::idx::FB_ENABLE, fb).is_ok());
            let (pitch, yaw) = (pitch_deg.to_radians(), heading_deg.to_radians());
            let q = q_euler(0.0, pitch, yaw);
            assert_eq!(offboard_at(&mut v, q), MavResult::MAV_RESULT_ACCEPTED);
            run(&mut v, 10.0, Some(q));
            let mut worst = (0.0f64, 0.0f64, 0.0f64);
            for _ in 0..(20.0 / v.dt()) as usize {
                setpoint(&mut v, q);
                v.tick(&mut out);
                out.clear();
                let (r, p, y) = euler_of(&v);
                worst.0 = worst.0.max(angle_diff(p, pitch));
                worst.1 = worst.1.max(angle_diff(y, yaw));
                worst.2 = worst.2.max(r.abs());
            }
            let (dp, dy, dr) = (
                worst.0.to_degrees(),
                worst.1.to_degrees(),
                worst.2.to_degrees(),
            );
            if fb > 0.5 {
                assert_eq!(v.stats().resets, 0, "departed at {pitch_deg}/{heading_deg}");
                assert!(
                    dp < 1.0 && dy < 1.0 && dr < 2.0,
                    "pitch {pitch_deg}° heading {heading_deg}°: errors pitch {dp:.3}° heading {dy:.3}° roll {dr:.3}°"
                );
            } else {
                open_loop_worst = open_loop_worst.max(dp.max(dy).max(dr / 2.0));
            }
        }
    }
    assert!(
        open_loop_worst > 1.0 || open_loop_worst.is_nan(),
        "the open loop held every target too (worst {open_loop_worst:.3}°): the test cannot tell"
    );
}

/// HOLD is a hold: after a maneuver (10 s of OFFBOARD at an attitude: the
/// issue's pitch 0.1 rad / heading −0.15 rad, and the three attitudes the
/// client tests hold) HOLD keeps the heading of the path it was entered on
/// within 2° and the height within 5 m for 5 minutes, wings level.
#[test]
fn hold_keeps_heading_and_height_after_a_maneuver() {
    for (pitch, heading) in [
        (0.1f64, -0.15f64),
        (12f64.to_radians(), (-8f64).to_radians()),
        (8f64.to_radians(), 6f64.to_radians()),
        ((-5f64).to_radians(), 10f64.to_radians()),
    ] {
        let mut v = vehicle(VehicleConfig::default());
        let q = q_euler(0.0, pitch, heading);
        offboard_at(&mut v, q);
        run(&mut v, 10.0, Some(q));
        assert_eq!(enter_hold(&mut v), MavResult::MAV_RESULT_ACCEPTED);
        let (chi0, h0) = v.hold_reference();
        let mut out = Vec::new();
        let (mut dchi, mut dh, mut roll) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..(300.0 / v.dt()) as usize {
            v.tick(&mut out);
            out.clear();
            if k as f64 * v.dt() < 30.0 {
                continue; // the recovery from the maneuver
            }
            let p = v.flight_path();
            dchi = dchi.max(angle_diff(p.y.atan2(p.x), chi0));
            let h = -v.state()[crate::dynamics::POS + 2] + START_HEIGHT;
            dh = dh.max((h - h0).abs());
            roll = roll.max(euler_of(&v).0.abs());
        }
        assert_eq!(v.stats().resets, 0, "departed after ({pitch}, {heading})");
        assert!(
            dchi.to_degrees() < 2.0 && dh < 5.0 && roll.to_degrees() < 2.0,
            "after ({pitch}, {heading}): heading {:.3}°, height {dh:.2} m, roll {:.3}°",
            dchi.to_degrees(),
            roll.to_degrees()
        );
    }
}

/// A roll target is a coordinated level turn (issue target: bank within 2°
/// of ±30° in a steady turn, height within ±5 m over 30 s): the turn rate
/// is measured from the flown heading and checked against g·tan φ / U, the
/// sideslip stays near zero, and the aircraft turns the way it banks. After
/// the turn, wings level again, the target's heading is relative to the
/// turned path.
#[test]
fn roll_targets_fly_coordinated_level_turns() {
    for bank_deg in [30.0f64, -30.0] {
        let mut v = vehicle(VehicleConfig::default());
        let bank = bank_deg.to_radians();
        let pitch = 0.05;
        // The yaw of a turn target is ignored: north, as MAVSDK's example.
        let q = q_euler(bank, pitch, 0.0);
        assert_eq!(offboard_at(&mut v, q), MavResult::MAV_RESULT_ACCEPTED);
        run(&mut v, 10.0, Some(q));
        let h0 = -v.state()[crate::dynamics::POS + 2];
        let chi_path = |v: &Vehicle| {
            let p = v.flight_path();
            p.y.atan2(p.x)
        };
        let (chi0, t0) = (chi_path(&v), v.time());
        let mut out = Vec::new();
        let (mut droll, mut dh, mut beta) = (0.0f64, 0.0f64, 0.0f64);
        let mut turned = 0.0;
        let mut last = chi0;
        for _ in 0..(30.0 / v.dt()) as usize {
            setpoint(&mut v, q);
            v.tick(&mut out);
            out.clear();
            let (r, _, _) = euler_of(&v);
            droll = droll.max((r - bank).abs());
            dh = dh.max((-v.state()[crate::dynamics::POS + 2] - h0).abs());
            beta = beta.max(FlightSnapshot::of(v.state()).beta.abs());
            let chi = chi_path(&v);
            turned += angle_wrap(chi - last);
            last = chi;
        }
        assert_eq!(v.stats().resets, 0, "departed at bank {bank_deg}°");
        let rate = turned / (v.time() - t0);
        let expected = v.flight().model().gravity() * bank.tan() / 25.0;
        eprintln!(
            "bank {bank_deg}°: roll error {:.2e}°, height {dh:.3} m, turn rate {rate:.5} (coordinated {expected:.5}) rad/s, |β| {:.2e}°",
            droll.to_degrees(),
            beta.to_degrees()
        );
        assert!(
            droll.to_degrees() < 2.0 && dh < 5.0,
            "bank {bank_deg}°: roll error {:.3}°, height {dh:.2} m",
            droll.to_degrees()
        );
        assert!(
            (rate - expected).abs() < 0.02 * expected.abs(),
            "bank {bank_deg}°: turn rate {rate:.4} rad/s, coordinated {expected:.4}"
        );
        assert!(
            beta.to_degrees() < 0.5,
            "sideslip {:.3}°",
            beta.to_degrees()
        );
        // Wings level again: straight flight on the turned path.
        let q0 = q_euler(0.0, pitch, chi_path(&v));
        run(&mut v, 20.0, Some(q0));
        let chi1 = chi_path(&v);
        run(&mut v, 10.0, Some(q0));
        assert!(
            angle_diff(chi_path(&v), chi1).to_degrees() < 1.0 && euler_of(&v).0.abs() < 0.02,
            "after the turn: heading moved {:.2}°, roll {:.2}°",
            angle_diff(chi_path(&v), chi1).to_degrees(),
            euler_of(&v).0.to_degrees()
        );
    }
}

/// MAVSDK's offboard_attitude example ends its turns with
/// `Attitude(0, 0, 0)`: wings level facing north, wherever the turns left
/// the heading. Facing north from a path heading south-west is a sideslip
/// far beyond the trim space: the target is clamped to the sideslip edge,
/// and that edge is held (wings level, height kept, no departure) for every
/// heading the turn may have left, including headings near ±180° from the
/// target, where the sign of the wanted sideslip flips. Measured before the
/// fix (guidance without the slide and the swing onto the target's ray):
/// from 13 s of a 30° turn a departure, from 14 s a steady 3.7 m/s descent
/// at 6° nose-down into the ground at roll −2.5°.
#[test]
fn wings_level_after_a_turn_holds_a_yaw_beyond_the_sideslip_edge() {
    for (turn_s, yaw_deg) in [(13.0, 0.0), (14.0, 0.0), (14.0, 240.0), (6.0, 0.0)] {
        let mut v = vehicle(VehicleConfig::default());
        let q_turn = q_euler(30f64.to_radians(), 0.0, 0.0);
        assert_eq!(offboard_at(&mut v, q_turn), MavResult::MAV_RESULT_ACCEPTED);
        run(&mut v, turn_s, Some(q_turn));
        let q_level = q_euler(0.0, 0.0, f64::to_radians(yaw_deg));
        run(&mut v, 10.0, Some(q_level));
        let h0 = -v.state()[crate::dynamics::POS + 2];
        let (mut droll, mut dh) = (0.0f64, 0.0f64);
        let mut out = Vec::new();
        for _ in 0..(20.0 / v.dt()) as usize {
            setpoint(&mut v, q_level);
            v.tick(&mut out);
            out.clear();
            droll = droll.max(euler_of(&v).0.abs());
            dh = dh.max((-v.state()[crate::dynamics::POS + 2] - h0).abs());
        }
        let s = v.stats();
        eprintln!(
            "turn {turn_s} s, yaw {yaw_deg}°: roll ≤ {:.3}°, height ±{dh:.3} m, resets {}, clamped {}",
            droll.to_degrees(),
            s.resets,
            v.command().clamped
        );
        assert_eq!(
            s.resets + s.crashes,
            0,
            "turn {turn_s} s, yaw {yaw_deg}°: departed or crashed"
        );
        assert!(
            droll.to_degrees() < 1.0 && dh < 1.0,
            "turn {turn_s} s, yaw {yaw_deg}°: roll up to {:.2}°, height moved {dh:.2} m",
            droll.to_degrees()
        );
    }
}

/// A turn reversal (+30° to −30° at pitch 3°, as test_turn_land.py flies
/// it) keeps the straight way of the guidance: reversing the bank first
/// with the old sideslip kept departed within 2 s.
#[test]
fn a_turn_reversal_at_pitch_three_degrees_holds() {
    let mut v = vehicle(VehicleConfig::default());
    let pitch = 3f64.to_radians();
    let q1 = q_euler(30f64.to_radians(), pitch, 0.0);
    assert_eq!(offboard_at(&mut v, q1), MavResult::MAV_RESULT_ACCEPTED);
    run(&mut v, 30.0, Some(q1));
    let q2 = q_euler(-30f64.to_radians(), pitch, 0.0);
    run(&mut v, 15.0, Some(q2));
    let s = v.stats();
    assert_eq!(s.resets + s.crashes, 0, "departed in the reversal");
    let roll = euler_of(&v).0.to_degrees();
    assert!((roll + 30.0).abs() < 2.0, "roll {roll:.2}°");
}

/// Every stream sample due by a tick's end comes out in that tick: in
/// lockstep the client reads it before the step's ACK. The 20 Hz morph
/// state at 50 Hz ticks: after tick k (t = 0.02 k) exactly
/// ⌊t / 0.05⌋ + 1 samples (one at 0); before, the sums of intervals and of
/// ticks rounded apart and 156 of 1000 came a tick late.
#[test]
fn a_sample_due_at_the_end_of_a_tick_is_sent_in_that_tick() {
    let mut v = vehicle(VehicleConfig::default());
    let mut out = Vec::new();
    let mut sent = 0usize;
    let mut late = Vec::new();
    for k in 1..=1000usize {
        v.tick(&mut out);
        let t1 = k as f64 * v.dt();
        for (ts, m) in out.drain(..) {
            if matches!(m, MavMessage::MORPHWING_MORPH_STATE(_)) {
                assert!(ts <= t1 + 1e-12, "sample at {ts} in the tick ending {t1}");
                sent += 1;
            }
        }
        let due = (t1 / 0.05 + 1e-6).floor() as usize + 1;
        if sent != due {
            late.push(format!("{t1:.2}: {sent} of {due}"));
        }
    }
    assert!(
        late.is_empty(),
        "{} ticks short: {}",
        late.len(),
        late.join(", ")
    );
}
