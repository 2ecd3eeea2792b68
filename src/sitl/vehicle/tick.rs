//! The vehicle's tick: the flight path, the trim target of the attitude
//! target, one guidance + flight tick, and the telemetry samples inside it.

use super::*;

/// How far past a tick's end a stream sample may be due and still be taken
/// in that tick, s: rounding, not time (the shortest interval is 1 ms).
const DUE_SLACK: f64 = 1e-9;

impl Vehicle {
    /// Unit direction of the flown path (NED).
    pub fn flight_path(&self) -> Vector3<f64> {
        let x = &self.flight.air_state();
        let v_n = dcm_from_quat(&x.fixed_rows::<4>(QUAT).into_owned())
            * x.fixed_rows::<3>(VEL).into_owned();
        let n = v_n.norm();
        if n > 1e-6 && n.is_finite() {
            v_n / n
        } else {
            Vector3::x()
        }
    }

    /// The path the attitude targets are relative to now: the path at
    /// OFFBOARD entry, turned by the coordinated turns flown since (not by
    /// a held rudder's skidding turn: [`Flight::commanded_turn_heading`]).
    pub fn reference_path(&self) -> Vector3<f64> {
        crate::dynamics::frames::rot_z(self.flight.commanded_turn_heading()) * self.path_ref
    }

    /// The trim target the guidance flies now.
    ///
    /// OFFBOARD: the attitude's 3-2-1 angles relative to the reference path
    /// ([`Self::reference_path`]). Wings level (|roll| below
    /// [`TURN_ROLL_MIN`]) is the NPAS target: pitch → α, heading → β = −(yaw
    /// relative to the path). A roll is a coordinated level turn at that
    /// bank with zero aerodynamic sideslip
    /// ([`TrimTarget::coordinated_turn`]); its yaw is ignored (the heading changes all
    /// the turn long, as in a fixed-wing autopilot's attitude mode).
    pub fn trim_target(&self) -> TrimTarget {
        let speed = self.params.get(idx::AIRSPEED);
        match (self.mode, self.setpoint) {
            (Mode::Offboard, Some((q, _))) => {
                let (a, b, r) = target_from_attitude(&q, &self.reference_path());
                // The guidance clamps to the trim space; keep the angles in
                // its domain (|angle| < 90°) first.
                let lim = 1.5;
                let (a, b, r) = (a.clamp(-lim, lim), b.clamp(-lim, lim), r.clamp(-lim, lim));
                if r.abs() >= TURN_ROLL_MIN {
                    TrimTarget::coordinated_turn(speed, a, r)
                } else {
                    TrimTarget {
                        speed,
                        alpha: a,
                        beta: b,
                        roll: 0.0,
                    }
                }
            }
            _ => TrimTarget {
                speed,
                alpha: self.params.get(idx::HOLD_ALPHA),
                beta: 0.0,
                roll: 0.0,
            },
        }
    }

    /// The stream samples due in (t0, t1] (and at 0 at the start), in time
    /// order: (sample time, stream).
    pub(super) fn due_times(&mut self, t0: f64, t1: f64) -> Vec<(f64, usize)> {
        let mut due = Vec::new();
        for (i, s) in self.streams.iter_mut().enumerate() {
            if s.interval <= 0.0 {
                continue;
            }
            if s.next < t0 {
                // Catch up without a burst (after a rate change or reset).
                s.next = t0;
            }
            // A sample due at the tick's end belongs to this tick, though
            // the sums of intervals and of ticks round apart (4.6000000001
            // against 4.6): taken a tick late, it reached a lockstep client
            // after the next step's ACK (156 of 1000 20 Hz samples).
            while s.next <= t1 + DUE_SLACK {
                if s.next > t0 || (t0 == 0.0 && s.next == 0.0) {
                    due.push((s.next.min(t1), i));
                }
                s.next += s.interval;
            }
        }
        due.sort_by(|a, b| a.0.total_cmp(&b.0));
        due
    }

    /// Advance one guidance tick; telemetry sampled inside it goes to `out`
    /// with its simulation time; immediate messages (STATUSTEXT) with the
    /// tick's start time.
    pub fn tick(&mut self, out: &mut Vec<Timed>) {
        if self.landed {
            self.tick_on_ground(out);
            return;
        }
        let dt = self.dt();
        let t0 = self.flight.time();
        let t1 = t0 + dt;
        // Failsafe: OFFBOARD without setpoints.
        if self.mode == Mode::Offboard {
            let last = self.setpoint.map(|(_, ts)| ts).unwrap_or(f64::NEG_INFINITY);
            if t0 - last > self.offboard_timeout() {
                self.offboard_failsafe();
            }
        }
        if self.mode != Mode::Offboard {
            self.path_ref = self.flight_path();
        }
        let target = self.trim_target();
        let closed = self.flight.feedback().is_some();
        // The frame the target is relative to. HOLD with feedback keeps the
        // heading it was entered with (wings level) and its height by an
        // outer loop on the inner attitude loop: the path frame is tilted to
        // the climb angle that closes the height error in HOLD_HEIGHT_TIME
        // (at most HOLD_CLIMB_RATE); TAKEOFF climbs the same way to its
        // altitude, LAND tilts it to the glide and the flare
        // (`climb_command`); without feedback HOLD trims level flight along
        // whatever path is flown.
        let origin = Vector3::zeros();
        let frame = match self.mode {
            Mode::Hold | Mode::Takeoff | Mode::Land if closed => {
                // With the thrust held by a failure the trim's path angle is
                // its own (`trim::HeldSurfaces`: the glide of an engine that
                // is off): the height is not held, the frame eases level.
                let held_thrust = self
                    .flight
                    .guidance()
                    .settings()
                    .morph
                    .held
                    .thrust
                    .is_some();
                let climb = if held_thrust {
                    0.0
                } else {
                    self.climb_command(self.height())
                };
                let want = (climb / target.speed.max(1.0)).clamp(-0.5, 0.5).asin();
                let step = CLIMB_ANGLE_RATE * dt;
                self.climb_angle += (want - self.climb_angle).clamp(-step, step);
                let gamma = self.climb_angle;
                let chi = self.hold_ref.0;
                let dir = Vector3::new(
                    gamma.cos() * chi.cos(),
                    gamma.cos() * chi.sin(),
                    -gamma.sin(),
                );
                Frame::of_path(&dir, origin)
            }
            _ => Frame::of_path(&self.path_ref, origin),
        };
        let due = self.due_times(t0, t1);
        let mut times: Vec<f64> = due.iter().map(|d| d.0).collect();
        times.dedup();
        let mut samples: Vec<(f64, StateVec, Inputs)> = Vec::with_capacity(times.len());
        let tick = self.flight.tick(
            Command::Track(&target),
            &frame,
            self.armed,
            &times,
            |ts, xs, u| samples.push((ts, *xs, *u)),
        );
        // A restart into the same failure words its reconfiguration again:
        // said once in a run of departures ([`Vehicle::say_in_run`]).
        if let Some(text) = &tick.reconfigured {
            if self.say_in_run(text) {
                self.note(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    format!("Failure: {text}"),
                );
            }
        }
        let departing = self.departure_run_on(t0);
        match &tick.rejected {
            None => {
                if departing {
                    self.health = Health::Diverged;
                } else if self.health != Health::TargetRejected || self.mode != Mode::Offboard {
                    self.health = if tick.command.healthy {
                        Health::Ok
                    } else {
                        Health::SolveFailed
                    };
                }
            }
            Some(e) => {
                self.health = Health::TargetRejected;
                tracing::debug!("guidance refused {target:?}: {e}");
            }
        }
        // The feedback's gain design: said when it fails (and when its
        // reason changes), and once when gains are back; not on every
        // retry (a design that cannot succeed is retried every tick).
        if let Some(fb) = &tick.feedback {
            if fb.design_failed {
                // The kind of failure, not its text (an unstable design's
                // carries a number that moves with the point).
                let err = self.flight.feedback().and_then(|f| f.last_error()).cloned();
                let kind = err.as_ref().map(std::mem::discriminant);
                if kind.is_some() && self.feedback_open_loop != kind {
                    let why = err.map(|e| e.to_string()).unwrap_or_default();
                    self.note(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        format!(
                            "Feedback gains failed at a {:.3} b {:.3}: {why}; open loop",
                            tick.command.commanded.alpha, tick.command.commanded.beta
                        ),
                    );
                    self.feedback_open_loop = kind;
                }
            } else if fb.active && self.feedback_open_loop.take().is_some() {
                self.note(
                    MavSeverity::MAV_SEVERITY_INFO,
                    format!(
                        "Feedback gains designed at a {:.3} b {:.3}: closed loop again",
                        tick.command.commanded.alpha, tick.command.commanded.beta
                    ),
                );
            }
        } else {
            self.feedback_open_loop = None;
        }
        self.stats.ticks += 1;
        for (ts, i) in due {
            let Some((_, xs, u)) = samples.iter().find(|s| s.0 == ts) else {
                continue;
            };
            let (xs, u) = (*xs, *u);
            self.emit(i, ts, &xs, &u, out);
        }
        // Departure or divergence: report and restart.
        if let Some(why) = tick.departure {
            // The same departure, not restarted from, is not said again
            // (and restarted now if MW_AUTO_RESET has been turned on since).
            let (new, loud) = self.count_departure(t1);
            if new && loud {
                self.note(
                    MavSeverity::MAV_SEVERITY_CRITICAL,
                    format!("Departed at t={t1:.1}s: {why}"),
                );
            }
            self.restart_after("departure", loud);
        } else if self.height() <= 0.0 {
            self.ground_contact(t1);
        } else {
            // Flying, not departed: a departure from here on is a new one.
            self.still_departed = false;
            if self.mode == Mode::Takeoff
                && (self.height() - self.takeoff_height).abs() <= TAKEOFF_DONE
            {
                self.mode = Mode::Hold;
                self.enter_hold();
                self.hold_ref.1 = START_HEIGHT - self.takeoff_height;
                self.note(
                    MavSeverity::MAV_SEVERITY_INFO,
                    format!("Takeoff complete at {:.1} m: HOLD", self.height()),
                );
            }
        }
    }

    /// A tick on the ground: time runs, the telemetry samples the vehicle at
    /// rest, nothing is integrated.
    pub(super) fn tick_on_ground(&mut self, out: &mut Vec<Timed>) {
        let dt = self.dt();
        let t0 = self.flight.time();
        let x = *self.flight.state();
        let u = *self.flight.commanded();
        for (ts, i) in self.due_times(t0, t0 + dt) {
            self.emit(i, ts, &x, &u, out);
        }
        self.flight.rest(x, dt);
        self.stats.ticks += 1;
    }

    /// Stream `i`'s message(s) at time `ts` of state `x` and inputs `u`.
    pub(super) fn emit(
        &mut self,
        i: usize,
        ts: f64,
        x: &StateVec,
        u: &Inputs,
        out: &mut Vec<Timed>,
    ) {
        let id = self.streams[i].id;
        if id == NAMED_VALUE_FLOAT_DATA::ID {
            for k in 0..NAMED_VALUES.len() {
                out.push((ts, self.named_value(k, ts, x, u)));
            }
            self.stats.telemetry += NAMED_VALUES.len() as u64;
        } else if let Some(m) = self.message(id, ts, x, u) {
            out.push((ts, m));
            self.stats.telemetry += 1;
        }
    }
}
