//! HOLD, LAND and TAKEOFF: their references and commands, ground contact,
//! and the restart after a departure or a crash.

use super::*;

/// A departure or crash this soon (flight seconds) after the last one
/// continues a run of them (a hard-over elevator departs 1–6 s after each
/// restart).
pub const DEPARTURE_WINDOW: f64 = 15.0;
/// The health stays DIVERGED (HEARTBEAT CRITICAL) this long after each
/// departure or crash, s.
pub const DIVERGED_HEALTH: f64 = 5.0;
/// From this many departures in a run on, the vehicle says once that it
/// keeps departing and stops wording each departure and restart.
pub const DEPARTURE_LOOP: u32 = 3;
/// While it keeps departing, it says so again at most this often.
const LOOP_REMINDER: f64 = 30.0;

impl Vehicle {
    /// Count a departure or crash at flight time `t` into the run
    /// ([`DepartureRun`]): `(new, loud)`. Not `new` while the last one was
    /// not restarted from (`MW_AUTO_RESET` 0 or a failed reset): the same
    /// departure, not counted or said again. `loud`: its restart is to be
    /// worded (false from the [`DEPARTURE_LOOP`]-th of a run on, which
    /// says so itself).
    pub(super) fn count_departure(&mut self, t: f64) -> (bool, bool) {
        if self.still_departed {
            self.departures.last = t;
            return (false, !self.departing_repeatedly());
        }
        let auto_reset = self.params.get(idx::AUTO_RESET) >= 0.5;
        let r = &mut self.departures;
        if t - r.last < DEPARTURE_WINDOW {
            r.count += 1;
        } else {
            r.count = 1;
            r.since = t;
        }
        r.last = t;
        let (count, since) = (r.count, r.since);
        if count == DEPARTURE_LOOP || (count > DEPARTURE_LOOP && t - r.said >= LOOP_REMINDER) {
            r.said = t;
            let failed = if self.failed_channels() != 0 {
                "; a failure is injected: clear it (MAV_CMD_INJECT_FAILURE type 0)"
            } else {
                ""
            };
            let restarts = if auto_reset {
                "restarts go on, worded again"
            } else {
                "worded again"
            };
            self.note(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                format!(
                    "Departing repeatedly: {count} departures since t={since:.1}s, each within \
                     {DEPARTURE_WINDOW:.0} s of the last; {restarts} once it flies \
                     {DEPARTURE_WINDOW:.0} s{failed}"
                ),
            );
        }
        (true, count < DEPARTURE_LOOP)
    }

    /// Whether a failure text is to be said now: always outside a run of
    /// departures; in one, only if the run has not said it yet (a restart
    /// into the same failure says it again, a new failure is new).
    pub(super) fn say_in_run(&mut self, text: &str) -> bool {
        if self.departures.count == 0 {
            return true;
        }
        if self.run_texts.iter().any(|t| t == text) {
            return false;
        }
        self.run_texts.push(text.to_string());
        true
    }

    /// A commanded reset (MORPHWING_RESET) ends any run of departures.
    pub(super) fn end_departure_run(&mut self) {
        self.departures = DepartureRun::default();
        self.still_departed = false;
        self.run_texts.clear();
    }

    /// Whether the vehicle is in a run of departures past
    /// [`DEPARTURE_LOOP`] (its departure texts muted).
    pub(super) fn departing_repeatedly(&self) -> bool {
        self.departures.count >= DEPARTURE_LOOP
    }

    /// End the run of departures once `t` is [`DEPARTURE_WINDOW`] past the
    /// last one (saying so if it was a loop); whether the last departure
    /// is less than [`DIVERGED_HEALTH`] ago.
    pub(super) fn departure_run_on(&mut self, t: f64) -> bool {
        let r = self.departures;
        if r.count == 0 {
            return false;
        }
        if t - r.last < DEPARTURE_WINDOW {
            return t - r.last < DIVERGED_HEALTH;
        }
        if r.count >= DEPARTURE_LOOP {
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!(
                    "Flying again: {} departures from t={:.1}s to t={:.1}s",
                    r.count, r.since, r.last
                ),
            );
        }
        self.departures.count = 0;
        self.run_texts.clear();
        false
    }

    /// Enter HOLD's reference: the heading of the flown path and the
    /// present height are what HOLD keeps (with feedback).
    pub(super) fn enter_hold(&mut self) {
        let p = self.flight_path();
        let chi = if p.x.hypot(p.y) > 1e-6 {
            p.y.atan2(p.x)
        } else {
            0.0
        };
        // The path angle starts from the flown one (slewed from there).
        self.climb_angle = (-p.z).clamp(-0.5, 0.5).asin();
        // Never lower than HOLD_MIN_HEIGHT above home.
        let z = self.flight.state()[crate::dynamics::POS + 2];
        self.hold_ref = (chi, z.min(START_HEIGHT - HOLD_MIN_HEIGHT));
        self.flight.reset_integrator();
        self.flight.reset_turn();
    }

    /// Height of the centre of gravity above home (the ground plane), m.
    pub fn height(&self) -> f64 {
        START_HEIGHT - self.flight.state()[crate::dynamics::POS + 2]
    }

    /// On the ground after a landing.
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// The last touchdown: (sink rate m/s, ground speed m/s, time s).
    pub fn touchdown(&self) -> Option<(f64, f64, f64)> {
        self.touchdown
    }

    /// The MAVLink landed state.
    pub fn landed_state(&self) -> MavLandedState {
        if self.landed {
            MavLandedState::MAV_LANDED_STATE_ON_GROUND
        } else {
            match self.mode {
                Mode::Land => MavLandedState::MAV_LANDED_STATE_LANDING,
                Mode::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
                _ => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            }
        }
    }

    /// Enter LAND (with feedback: the glide is a tilted path frame).
    pub(super) fn start_land(&mut self) -> (MavResult, i32) {
        if self.landed {
            return (MavResult::MAV_RESULT_ACCEPTED, 0);
        }
        if self.flight.feedback().is_none() {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Land refused: needs the feedback (MW_FB_ENABLE 1)",
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if self.mode != Mode::Land {
            self.mode = Mode::Land;
            self.enter_hold();
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!(
                    "Landing: glide at {LAND_SINK_RATE} m/s, flare below {:.0} m",
                    LAND_SINK_RATE * LAND_FLARE_TIME
                ),
            );
        }
        (MavResult::MAV_RESULT_ACCEPTED, 0)
    }

    /// Enter TAKEOFF to `height` above home: a climb when airborne, a hand
    /// launch (trimmed at `LAUNCH_HEIGHT`) from the ground.
    pub(super) fn start_takeoff(&mut self, height: f64) -> (MavResult, i32) {
        let d = &params::DEFS[idx::TAKEOFF_ALT];
        if !(height.is_finite() && height >= d.min && height <= d.max) {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                format!(
                    "Takeoff refused: altitude {height:.1} m above home outside {}..{} m",
                    d.min, d.max
                ),
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if self.flight.feedback().is_none() {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Takeoff refused: needs the feedback (MW_FB_ENABLE 1)",
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if !self.armed {
            self.note(
                MavSeverity::MAV_SEVERITY_WARNING,
                "Takeoff refused: disarmed (arm first)",
            );
            return (MavResult::MAV_RESULT_DENIED, 0);
        }
        if self.landed {
            let x = *self.flight.state();
            let c_nb = dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned());
            let fwd = c_nb * Vector3::x();
            let heading = fwd.y.atan2(fwd.x);
            let level = TrimTarget {
                speed: self.params.get(idx::AIRSPEED),
                alpha: self.params.get(idx::HOLD_ALPHA),
                beta: 0.0,
                roll: 0.0,
            };
            let g = match Guidance::new(self.model.clone(), Self::settings(&self.params), &level) {
                Ok(g) => g,
                Err(e) => {
                    self.note(
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        format!("Takeoff refused: no trim to launch into: {e}"),
                    );
                    return (MavResult::MAV_RESULT_FAILED, 0);
                }
            };
            let t = self.flight.time();
            self.flight.restart(g, t);
            let mut pos = x.fixed_rows::<3>(crate::dynamics::POS).into_owned();
            pos.z = START_HEIGHT - LAUNCH_HEIGHT;
            self.flight.place(pos, heading);
            self.landed = false;
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Launched at {LAUNCH_HEIGHT} m, climbing to {height:.0} m"),
            );
        } else {
            // In the air TAKEOFF goes to its altitude whichever way it is.
            let now = -self.flight.state()[crate::dynamics::POS + 2] + START_HEIGHT;
            let way = if height >= now {
                "climbing"
            } else {
                "descending"
            };
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Takeoff: {way} to {height:.0} m from {now:.0} m, then HOLD"),
            );
        }
        self.takeoff_height = height;
        self.mode = Mode::Takeoff;
        self.setpoint = None;
        self.enter_hold();
        (MavResult::MAV_RESULT_ACCEPTED, 0)
    }

    /// The climb rate (m/s) HOLD, TAKEOFF and LAND command at height `h`.
    pub(super) fn climb_command(&self, h: f64) -> f64 {
        match self.mode {
            Mode::Land => -(h / LAND_FLARE_TIME).clamp(LAND_TOUCHDOWN_SINK, LAND_SINK_RATE),
            Mode::Takeoff => ((self.takeoff_height - h) / HOLD_HEIGHT_TIME)
                .clamp(-HOLD_CLIMB_RATE, HOLD_CLIMB_RATE),
            _ => ((-self.hold_ref.1 + START_HEIGHT - h) / HOLD_HEIGHT_TIME)
                .clamp(-HOLD_CLIMB_RATE, HOLD_CLIMB_RATE),
        }
    }

    /// Ground contact at the end of a tick: a landing (LAND, gentle, level)
    /// or a crash.
    pub(super) fn ground_contact(&mut self, t: f64) {
        let x = *self.flight.state();
        let c_nb = dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned());
        let v_n = c_nb * x.fixed_rows::<3>(crate::dynamics::VEL).into_owned();
        let (sink, ground) = (v_n.z, v_n.x.hypot(v_n.y));
        let (roll, pitch, yaw) = euler_321(&c_nb);
        self.touchdown = Some((sink, ground, t));
        let gentle = sink <= LAND_MAX_SINK
            && roll.abs() <= LAND_MAX_ATTITUDE
            && pitch.abs() <= LAND_MAX_ATTITUDE;
        if self.mode == Mode::Land && gentle {
            self.stats.landings += 1;
            self.landed = true;
            self.armed = false;
            self.setpoint = None;
            // At rest where it touched down, level at its heading.
            let mut rest = crate::dynamics::State::from_vec(&x);
            rest.pos_n.z = START_HEIGHT;
            rest.quat = crate::dynamics::frames::quat_from_euler(0.0, 0.0, yaw);
            rest.v_b = Vector3::zeros();
            rest.w_b = Vector3::zeros();
            self.flight.rest(rest.to_vec(), 0.0);
            self.note(
                MavSeverity::MAV_SEVERITY_INFO,
                format!("Landed at {sink:.2} m/s sink, {ground:.1} m/s; disarmed"),
            );
            return;
        }
        let (new, loud) = self.count_departure(t);
        if new {
            self.stats.crashes += 1;
        }
        if new && loud {
            self.note(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                format!(
                    "Crashed in {} at {sink:.1} m/s sink, roll {:.0}, pitch {:.0} deg",
                    self.mode.name(),
                    roll.to_degrees(),
                    pitch.to_degrees()
                ),
            );
        }
        self.restart_after("crash", loud);
    }

    /// Restart in level trim and HOLD after a departure or a crash (when
    /// `MW_AUTO_RESET` is on), saying so if `loud`; the health shows it
    /// (DIVERGED for [`DIVERGED_HEALTH`] after it).
    pub(super) fn restart_after(&mut self, what: &str, loud: bool) {
        let speed = self.params.get(idx::AIRSPEED);
        self.health = Health::Diverged;
        self.still_departed = true;
        if self.params.get(idx::AUTO_RESET) >= 0.5 {
            self.stats.resets += 1;
            let level = TrimTarget {
                speed,
                alpha: self.params.get(idx::HOLD_ALPHA),
                beta: 0.0,
                roll: 0.0,
            };
            match self.reset_to(&level) {
                Err(e) => {
                    if loud {
                        self.note(
                            MavSeverity::MAV_SEVERITY_EMERGENCY,
                            format!("Reset failed: {e}"),
                        );
                    }
                }
                Ok(()) => {
                    self.still_departed = false;
                    if loud {
                        self.note(
                            MavSeverity::MAV_SEVERITY_WARNING,
                            format!("Restarted in level trim after the {what}, HOLD"),
                        );
                    }
                }
            }
        }
    }

    /// What HOLD holds: (heading rad from north, height above home m). The
    /// heading includes what a turn still in progress at HOLD entry turned
    /// while its bank was taken out.
    pub fn hold_reference(&self) -> (f64, f64) {
        (
            angle_wrap(self.hold_ref.0 + self.flight.turn_heading()),
            -self.hold_ref.1 + START_HEIGHT,
        )
    }
}
