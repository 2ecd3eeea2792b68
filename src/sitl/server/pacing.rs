//! The pacing schedule of a paced (not lockstep) vehicle as a pure type:
//! which simulation time a wall-clock instant stands for, the slips after
//! a stall ([`MAX_CATCHUP`]) or a slow message ([`HANDLE_SLIP_MIN`]), and
//! the stall guard that holds a speed-up flight while the OFFBOARD setpoint
//! stream is late ([`GUARD_FACTOR`]).
//!
//! Wall-clock instants are seconds since the server's start, passed in by
//! the caller: the type reads no clock, so every rule is unit-tested with
//! made-up times (below), and the runner only converts its `Instant`s.

use super::{
    GUARD_FACTOR, GUARD_MIN, GUARD_MIN_FLIGHT, HANDLE_SLIP_MIN, MAX_CATCHUP, MAX_CATCHUP_WALL,
};

/// The running mean of a setpoint stream's interval after a new `gap`
/// (either clock): a stall, a gap far beyond the mean, moves it by at most
/// 10 %, so the stall guard's allowance does not balloon just after a
/// stall, when the next one is most likely (this VM's pauses come in
/// clusters); a real change of cadence is learnt within a few dozen
/// setpoints. The first gap (`mean` 0) seeds it.
pub(super) fn cadence(mean: f64, gap: f64) -> f64 {
    let gap = gap.clamp(0.0, 1.0);
    if mean > 0.0 {
        0.9 * mean + 0.1 * gap.min(2.0 * mean)
    } else {
        gap.max(1e-4)
    }
}

/// What the schedule did so far (the exit report's pacing figures).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct PacingCounters {
    /// Stalls and slow messages after which the schedule slipped.
    pub(super) slips: u64,
    /// Simulation time the slips gave up, s.
    pub(super) slipped: f64,
    /// Holds of the stall guard.
    pub(super) guard_holds: u64,
    /// Wall-clock time the stall guard held the simulation, s.
    pub(super) guard_held: f64,
}

/// One scheduling round's plan ([`Pacer::round`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Round {
    /// Fly up to this simulation time, s.
    pub(super) target: f64,
    /// The stream has been silent `COM_OF_LOSS_T`: fail safe.
    pub(super) failsafe: bool,
}

/// The pacing schedule (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Pacer {
    speedup: f64,
    /// Wall-clock instant of simulation time 0 (later after each slip or
    /// hold: [`Pacer::delay`]).
    epoch: f64,
    /// Arrival of the last SET_ATTITUDE_TARGET and the simulation time it
    /// met.
    last_setpoint: Option<f64>,
    last_setpoint_sim: f64,
    /// The stream's mean interval, wall clock and simulation time.
    interval: f64,
    interval_sim: f64,
    /// While the stall guard holds: since when, and when it gives up.
    held: Option<(f64, f64)>,
    counters: PacingCounters,
}

impl Pacer {
    /// A schedule at `speedup` with simulation time 0 at wall time `start`.
    pub(super) fn new(speedup: f64, start: f64) -> Self {
        Self {
            speedup,
            epoch: start,
            last_setpoint: None,
            last_setpoint_sim: 0.0,
            interval: 0.0,
            interval_sim: 0.0,
            held: None,
            counters: PacingCounters::default(),
        }
    }

    /// The counters so far.
    pub(super) fn counters(&self) -> PacingCounters {
        self.counters
    }

    /// The simulation time wall-clock instant `wall` stands for (0 before
    /// the epoch).
    pub(super) fn sim_at(&self, wall: f64) -> f64 {
        (wall - self.epoch).max(0.0) * self.speedup
    }

    /// The wall-clock instant of simulation time `t`.
    pub(super) fn wall_of(&self, t: f64) -> f64 {
        self.epoch + (t / self.speedup).max(0.0)
    }

    /// Delay the schedule by `secs` of wall clock: the simulation time of
    /// every later instant drops by `secs` × speed-up.
    pub(super) fn delay(&mut self, secs: f64) {
        self.epoch += secs.max(0.0);
    }

    /// A message took `took` s of wall clock to handle (a re-trim): past
    /// [`HANDLE_SLIP_MIN`] the schedule waits for it, as it slips on a
    /// stall, rather than flying that time on before the commands queued
    /// behind it are read.
    pub(super) fn handled(&mut self, took: f64) {
        if took > HANDLE_SLIP_MIN {
            self.delay(took);
            self.counters.slips += 1;
            self.counters.slipped += took * self.speedup;
        }
    }

    /// A SET_ATTITUDE_TARGET arrived at wall time `wall`, the vehicle at
    /// simulation time `sim`: the stream's cadence in both clocks.
    pub(super) fn on_setpoint(&mut self, wall: f64, sim: f64) {
        if let Some(last) = self.last_setpoint {
            self.interval = cadence(self.interval, wall - last);
            self.interval_sim = cadence(self.interval_sim, sim - self.last_setpoint_sim);
        }
        self.last_setpoint = Some(wall);
        self.last_setpoint_sim = sim;
    }

    /// While the stall guard holds, the wall time it gives up at.
    pub(super) fn held_until(&self) -> Option<f64> {
        self.held.map(|(_, until)| until)
    }

    /// Plan the round at wall time `wall`, the vehicle at simulation time
    /// `sim`, OFFBOARD or not, with `loss_time` the OFFBOARD loss timeout
    /// (`COM_OF_LOSS_T`, s of wall clock).
    ///
    /// The stall guard (speed-up, OFFBOARD, a stream seen): the flight goes
    /// at most an allowance past the simulation time of the last setpoint
    /// (the stream's cadence in either clock, K × the wall-clock one or the
    /// one in simulation time, × [`GUARD_FACTOR`], and at least
    /// [`GUARD_MIN`] of wall clock and [`GUARD_MIN_FLIGHT`] of flight).
    /// Held, it creeps on in real time (as the same stall would fly at
    /// speed-up 1), so that a client waiting for telemetry beyond the pin
    /// gets it rather than a deadlock; the schedule moves so that `wall`
    /// maps to the crept pin. After `loss_time` without a setpoint the
    /// round asks for the failsafe.
    ///
    /// Then the catch-up bound: a schedule more than the larger of
    /// [`MAX_CATCHUP`] and [`MAX_CATCHUP_WALL`] × speed-up behind slips by
    /// the rest.
    pub(super) fn round(&mut self, wall: f64, sim: f64, offboard: bool, loss_time: f64) -> Round {
        let k = self.speedup;
        let mut target = self.sim_at(wall);
        let mut failsafe = false;
        let was_held = self.held.take().map(|(since, _)| since);
        if let (true, true, Some(last)) = (k > 1.0, offboard, self.last_setpoint) {
            let wait = (GUARD_FACTOR * self.interval).max(GUARD_MIN);
            let until = last + loss_time.max(wait);
            let allow = (wait * k)
                .max(GUARD_FACTOR * self.interval_sim)
                .max(GUARD_MIN_FLIGHT);
            let pin = self.last_setpoint_sim + allow;
            if wall >= until {
                failsafe = true;
            } else if target > pin {
                let since = was_held.unwrap_or_else(|| {
                    self.counters.guard_holds += 1;
                    tracing::debug!(
                        sim,
                        last_setpoint_sim = self.last_setpoint_sim,
                        allow,
                        "stall guard holds"
                    );
                    wall
                });
                self.held = Some((since, until));
                let pin = pin + (wall - since).max(0.0);
                if target > pin {
                    let hold = (target - pin) / k;
                    self.delay(hold);
                    self.counters.guard_held += hold;
                    target = pin;
                }
            }
        }
        let behind = target - sim;
        let catchup = MAX_CATCHUP.max(MAX_CATCHUP_WALL * k);
        if behind > catchup {
            let slip = behind - catchup;
            self.delay(slip / k);
            self.counters.slips += 1;
            tracing::debug!(sim, slip, "schedule slips");
            self.counters.slipped += slip;
            target -= slip;
        }
        Round { target, failsafe }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stall_moves_the_stream_cadence_by_at_most_ten_percent() {
        let mut m = cadence(0.0, 0.001);
        assert_eq!(m, 0.001, "the first gap seeds the mean");
        for _ in 0..50 {
            m = cadence(m, 0.001);
        }
        let stalled = cadence(m, 0.050);
        assert!(stalled <= 1.1 * m + 1e-12, "{m} -> {stalled}");
        assert!(stalled > m);
    }

    #[test]
    fn a_new_cadence_is_learnt_within_a_few_dozen_setpoints() {
        // A 1 kHz stream (a script at 20 Hz of flight, 50x) becomes MAVSDK's
        // 20 Hz of wall clock, and back.
        let mut m: f64 = 0.001;
        let mut n = 0;
        while (m - 0.05).abs() > 0.005 {
            m = cadence(m, 0.05);
            n += 1;
            assert!(n < 80, "not learnt after {n} setpoints: {m}");
        }
        for _ in 0..60 {
            m = cadence(m, 0.001);
        }
        assert!((m - 0.001).abs() < 0.0002, "{m}");
    }

    /// A pacer at 50× fed a 20 Hz (wall clock) setpoint stream up to wall
    /// time `until`, flying each round to its target. (Until the second
    /// setpoint the stream's cadence is unknown and the guard allows
    /// [`GUARD_MIN_FLIGHT`]: one hold in the first interval.)
    fn streamed(until: f64) -> (Pacer, f64) {
        let mut p = Pacer::new(50.0, 0.0);
        let mut sim = 0.0;
        let mut wall = 0.0;
        while wall < until {
            p.on_setpoint(wall, sim);
            for i in 1..=5 {
                let w = wall + 0.01 * i as f64;
                let r = p.round(w, sim, true, 1.0);
                assert!(!r.failsafe);
                sim = r.target;
            }
            wall += 0.05;
        }
        (p, sim)
    }

    #[test]
    fn paced_time_follows_the_wall_clock_times_the_speed_up() {
        let mut p = Pacer::new(50.0, 2.0);
        assert_eq!(p.sim_at(1.0), 0.0, "nothing before the epoch");
        assert!((p.sim_at(3.0) - 50.0).abs() < 1e-9);
        assert!((p.wall_of(50.0) - 3.0).abs() < 1e-12);
        p.delay(0.5);
        assert!((p.sim_at(3.0) - 25.0).abs() < 1e-9);
        // A round that is on time neither slips nor holds (no stream).
        let r = p.round(3.0, 24.9, true, 1.0);
        assert_eq!(
            r,
            Round {
                target: p.sim_at(3.0),
                failsafe: false
            }
        );
        assert_eq!(p.counters(), PacingCounters::default());
    }

    #[test]
    fn a_steady_stream_is_never_held_once_its_cadence_is_known() {
        let (first, _) = streamed(0.05);
        assert_eq!(first.counters().guard_holds, 1, "the first interval");
        let (p, sim) = streamed(2.0);
        assert_eq!(p.counters().guard_holds, 1, "{:?}", p.counters());
        assert_eq!(p.counters().slips, 0);
        // 2 s of wall clock less the first interval's hold.
        assert!(sim > 95.0 && sim <= 100.0 + 1e-9, "{sim}");
    }

    #[test]
    fn a_late_stream_holds_the_flight_at_its_allowance_and_creeps_on() {
        let (mut p, mut sim) = streamed(1.0);
        let last_sim = p.last_setpoint_sim;
        let last = p.last_setpoint.unwrap_or(0.0);
        let held_before = p.counters().guard_held;
        // The client stalls for 0.3 s of wall clock (15 s of flight at 50×).
        let allow = (GUARD_FACTOR * 0.05 * 50.0).max(GUARD_MIN_FLIGHT);
        let mut first = None;
        for i in 1..=30 {
            let w = last + 0.01 * i as f64;
            let r = p.round(w, sim, true, 1.0);
            sim = r.target;
            if p.held_until().is_some() && first.is_none() {
                first = Some(w);
            }
        }
        let since = first.unwrap_or(f64::NAN);
        assert_eq!(p.counters().guard_holds, 2, "one hold, however long");
        // Held at the pin plus real time since the hold began.
        let pin = last_sim + allow + (last + 0.3 - since);
        assert!((sim - pin).abs() < 1e-6, "flew to {sim}, pin {pin}");
        assert!(
            sim < last_sim + allow + 0.31,
            "{sim}: not 15 s on a stale target"
        );
        // The schedule moved by the flight not flown, in wall clock.
        let held = p.counters().guard_held - held_before;
        let expect = (0.3 * 50.0 - allow - (last + 0.3 - since)) / 50.0;
        assert!(
            (held - expect).abs() < 1e-6,
            "{held} s held, {expect} s expected"
        );
        // The stream resumes: the hold ends and the flight goes on at speed.
        p.on_setpoint(last + 0.31, sim);
        let r = p.round(last + 0.32, sim, true, 1.0);
        assert!(p.held_until().is_none());
        assert!(
            (r.target - sim - 1.0).abs() < 1e-6,
            "{} -> {}",
            sim,
            r.target
        );
    }

    #[test]
    fn the_guard_holds_only_offboard_and_at_speed_up() {
        let (mut p, sim) = streamed(1.0);
        let last = p.last_setpoint.unwrap_or(0.0);
        let r = p.round(last + 0.3, sim, false, 1.0);
        assert_eq!(p.counters().guard_holds, 1, "not OFFBOARD: no hold");
        // It flies on at speed, up to the catch-up bound.
        let catchup = MAX_CATCHUP.max(MAX_CATCHUP_WALL * 50.0);
        assert!(
            (r.target - sim - catchup).abs() < 1e-6,
            "{sim} -> {}",
            r.target
        );
        let mut q = Pacer::new(1.0, 0.0);
        q.on_setpoint(0.0, 0.0);
        let r = q.round(0.15, 0.0, true, 1.0);
        assert_eq!(q.counters().guard_holds, 0, "real time never holds");
        assert!((r.target - 0.15).abs() < 1e-12);
    }

    #[test]
    fn a_silent_stream_fails_safe_after_the_loss_time() {
        let (mut p, sim) = streamed(1.0);
        let last = p.last_setpoint.unwrap_or(0.0);
        assert!(!p.round(last + 0.9, sim, true, 1.0).failsafe);
        assert!(p.round(last + 1.0, sim, true, 1.0).failsafe);
    }

    #[test]
    fn a_stall_slips_the_schedule_beyond_the_catch_up_bound() {
        let mut p = Pacer::new(50.0, 0.0);
        // Descheduled for 0.2 s of wall clock: 10 s of flight behind.
        let r = p.round(0.2, 0.0, false, 1.0);
        let catchup = MAX_CATCHUP.max(MAX_CATCHUP_WALL * 50.0);
        assert!((r.target - catchup).abs() < 1e-9, "{}", r.target);
        assert_eq!(p.counters().slips, 1);
        assert!((p.counters().slipped - (10.0 - catchup)).abs() < 1e-9);
        // The schedule moved: the same instant now stands for the target.
        assert!((p.sim_at(0.2) - catchup).abs() < 1e-9);
        // A slow message slips it by its own time; a quick one does not.
        p.handled(HANDLE_SLIP_MIN / 2.0);
        assert_eq!(p.counters().slips, 1);
        p.handled(0.01);
        assert_eq!(p.counters().slips, 2);
        assert!((p.sim_at(0.21) - catchup).abs() < 1e-9);
    }
}
