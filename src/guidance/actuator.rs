//! Actuators between guidance ticks: every channel (thrust, elevator,
//! rudder, six wing angles) follows a C¹ cubic Hermite segment per tick,
//! matching the previous segment's position and rate, so the multibody
//! model always gets finite morph rates and accelerations (a step would be
//! an infinite inertial load; `docs/multibody.md`). The acceleration is
//! linear inside a tick and may jump between ticks: a finite step of the
//! inertial load, which the flight loop integrates from each tick's start.
//! (A C² quintic, tried until session 28, has an acceleration that is
//! continuous but a fourth derivative of order Δu/h⁴: Dormand–Prince's
//! error estimate, which sees the fourth derivative of the right-hand side's
//! time dependence, took 2.2 steps per tick wherever the commands moved, as
//! in every closed-loop tick in turbulence, against 1.0 in a still hold.)
//!
//! - [`ActuatorModel::Perfect`] (the paper's): each segment ends exactly at
//!   the new command at the next tick, with the end rate of a straight line
//!   from the previous position (so commands that change at a constant rate
//!   are followed exactly, with zero acceleration).
//! - [`ActuatorModel::RateLimited`]: a first-order lag of the given bandwidth
//!   towards the command, with the per-tick change clamped by the rate limit
//!   and the position clamped to the channel limits, then the same C¹
//!   segment. A simple, documented servo model, not a specific servo.

use serde::{Deserialize, Serialize};

use crate::dynamics::{Inputs, WingMorph};

/// Actuator model, selectable per mission.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ActuatorModel {
    /// Reaches each command by the next tick.
    #[default]
    Perfect,
    /// Lagged, rate- and position-limited.
    RateLimited {
        /// First-order bandwidth, Hz.
        bandwidth_hz: f64,
        /// Rate limit of the control surfaces, rad/s.
        surface_rate: f64,
        /// Rate limit of the wing morph angles, rad/s.
        morph_rate: f64,
        /// Rate limit of thrust, N/s.
        thrust_rate: f64,
    },
}

impl ActuatorModel {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        if let ActuatorModel::RateLimited {
            bandwidth_hz,
            surface_rate,
            morph_rate,
            thrust_rate,
        } = self
        {
            for (n, v) in [
                ("bandwidth_hz", bandwidth_hz),
                ("surface_rate", surface_rate),
                ("morph_rate", morph_rate),
                ("thrust_rate", thrust_rate),
            ] {
                if !(v.is_finite() && *v > 0.0) {
                    return Err(format!("actuator.{n} = {v} must be > 0"));
                }
            }
        }
        Ok(())
    }
}

/// A cubic segment `y(s) = Σ c_i s^i`, s = t − t0 ∈ [0, h].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Segment {
    t0: f64,
    h: f64,
    c: [f64; 4],
}

impl Segment {
    fn hold(t0: f64, y: f64) -> Self {
        Self {
            t0,
            h: 0.0,
            c: [y, 0.0, 0.0, 0.0],
        }
    }

    /// From (y0, v0) to (y1, v1) over h.
    fn hermite(t0: f64, h: f64, y0: f64, v0: f64, y1: f64, v1: f64) -> Self {
        // What the end misses of the start's straight line, and the end
        // rate's change.
        let d = y1 - y0 - v0 * h;
        let e = v1 - v0;
        Self {
            t0,
            h,
            c: [
                y0,
                v0,
                (3.0 * d - e * h) / (h * h),
                (e * h - 2.0 * d) / (h * h * h),
            ],
        }
    }

    /// (value, rate, acceleration) at t, clamped to the segment's interval.
    #[inline(always)]
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let c = &self.c;
        let s = (t - self.t0).clamp(0.0, self.h);
        let y = c[0] + s * (c[1] + s * (c[2] + s * c[3]));
        let v = c[1] + s * (2.0 * c[2] + s * 3.0 * c[3]);
        let a = 2.0 * c[2] + s * 6.0 * c[3];
        (y, v, a)
    }
}

/// (value, rate, acceleration) at `s` ∈ [0, h] of the segment every tick
/// flies with the perfect actuator model: from (y0, v0) to
/// (y1, (y1 − y0)/h). Linear in (y0, v0, y1); the feedback's
/// discretization integrates the linear model along it.
pub fn perfect_segment(h: f64, y0: f64, v0: f64, y1: f64, s: f64) -> (f64, f64, f64) {
    Segment::hermite(0.0, h, y0, v0, y1, (y1 - y0) / h).eval(s)
}

/// Magnitudes below this (in rad, rad/s, rad/s², N, ...) are set to zero at
/// the start of each segment. A channel that lags towards zero otherwise
/// decays geometrically, tick after tick, into the subnormal range
/// (≈ 1e-308), where every floating-point operation on it, in the
/// actuator and in the whole right-hand side (wing kinematics, loads), takes
/// a microcode assist ~100× slower than normal: the 30 s yaw scroll spent
/// over half its time there. 1e-60 is far below anything that can change a
/// sum with physical quantities (their ulp is ≥ 1e-20).
const FLUSH_TINY: f64 = 1e-60;

#[inline(always)]
fn flush_tiny(x: f64) -> f64 {
    if x.abs() < FLUSH_TINY {
        0.0
    } else {
        x
    }
}

/// Number of actuated channels.
pub const CHANNELS: usize = 9;

/// The positions of `u` per channel, in [`CHANNEL_NAMES`] order (thrust in N).
pub fn to_channels(u: &Inputs) -> [f64; CHANNELS] {
    [
        u.thrust,
        u.elevator,
        u.rudder,
        u.left.angles[0],
        u.left.angles[1],
        u.left.angles[2],
        u.right.angles[0],
        u.right.angles[1],
        u.right.angles[2],
    ]
}

/// The channels' names, in order (the ACTUATOR_OUTPUT_STATUS mirror's
/// channels 1–9).
pub const CHANNEL_NAMES: [&str; CHANNELS] = [
    "thrust",
    "elevator",
    "rudder",
    "left_sweep",
    "left_dihedral",
    "left_incidence",
    "right_sweep",
    "right_dihedral",
    "right_incidence",
];

/// The channel of a name in [`CHANNEL_NAMES`].
pub fn channel_of(name: &str) -> Option<usize> {
    CHANNEL_NAMES.iter().position(|n| *n == name)
}

/// How an actuator channel fails (the failure types of
/// `MAV_CMD_INJECT_FAILURE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// Unpowered (FAILURE_TYPE_OFF): no thrust; a control surface trails
    /// at zero deflection; a wing angle holds (its drive is not
    /// back-drivable).
    Off,
    /// Frozen where it was (FAILURE_TYPE_STUCK).
    Stuck,
    /// Runs away to the stop on the side it was on, at the nominal rates of
    /// [`FAULT_RATES`] (FAILURE_TYPE_WRONG).
    HardOver,
    /// Follows its commands at [`SLOW_FRACTION`] of the nominal rates
    /// (FAILURE_TYPE_SLOW).
    Slow,
    /// Follows its commands [`DELAY`] late (FAILURE_TYPE_DELAYED).
    Delayed,
}

impl FailureKind {
    /// All kinds.
    pub const ALL: [FailureKind; 5] = [
        FailureKind::Off,
        FailureKind::Stuck,
        FailureKind::HardOver,
        FailureKind::Slow,
        FailureKind::Delayed,
    ];

    /// Name in specs and messages.
    pub fn name(self) -> &'static str {
        match self {
            FailureKind::Off => "off",
            FailureKind::Stuck => "stuck",
            FailureKind::HardOver => "hard_over",
            FailureKind::Slow => "slow",
            FailureKind::Delayed => "delayed",
        }
    }

    /// From MAVLink's FAILURE_TYPE (0, OK, is `None` here).
    pub fn from_mavlink(t: u32) -> Option<Self> {
        match t {
            1 => Some(FailureKind::Off),
            2 => Some(FailureKind::Stuck),
            4 => Some(FailureKind::HardOver),
            5 => Some(FailureKind::Slow),
            6 => Some(FailureKind::Delayed),
            _ => None,
        }
    }

    /// The channel can no longer be commanded at all (its position is
    /// fixed from the injection on, or runs to a fixed stop).
    pub fn frozen(self) -> bool {
        matches!(
            self,
            FailureKind::Off | FailureKind::Stuck | FailureKind::HardOver
        )
    }
}

/// Nominal rates of a failing channel (thrust N/s, surfaces rad/s, wing
/// angles rad/s): a hard-over runs away at them, a slow channel moves at
/// [`SLOW_FRACTION`] of them.
pub const FAULT_RATES: [f64; 3] = [50.0, 3.0, 1.0];
/// Rate fraction of a slow channel.
pub const SLOW_FRACTION: f64 = 0.1;
/// Command delay of a delayed channel, s.
pub const DELAY: f64 = 0.5;

/// The nominal rate of channel `ch` ([`FAULT_RATES`]).
pub fn nominal_rate(ch: usize) -> f64 {
    match ch {
        0 => FAULT_RATES[0],
        1 | 2 => FAULT_RATES[1],
        _ => FAULT_RATES[2],
    }
}

/// A failed channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelFault {
    /// How it failed.
    pub kind: FailureKind,
    /// When, s.
    pub at: f64,
    /// Where it stays or runs to (Off, Stuck, HardOver), in the channel's
    /// unit.
    pub value: f64,
    /// Commands on their way (Delayed).
    queue: std::collections::VecDeque<f64>,
}

/// All actuators of the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorBank {
    model: ActuatorModel,
    seg: [Segment; CHANNELS],
    lo: [f64; CHANNELS],
    hi: [f64; CHANNELS],
    faults: [Option<ChannelFault>; CHANNELS],
}

impl ActuatorBank {
    /// At rest at `initial`, with per-channel position limits.
    pub fn new(
        model: ActuatorModel,
        initial: &Inputs,
        t0: f64,
        lo: [f64; CHANNELS],
        hi: [f64; CHANNELS],
    ) -> Self {
        let y = to_channels(initial);
        let seg = std::array::from_fn(|i| Segment::hold(t0, y[i]));
        Self {
            model,
            seg,
            lo,
            hi,
            faults: Default::default(),
        }
    }

    /// Fail channel `ch` (see [`CHANNEL_NAMES`]) as `kind` at time `t` (a
    /// tick boundary); a failed channel fails anew.
    pub fn fail(&mut self, ch: usize, kind: FailureKind, t: f64) {
        if ch >= CHANNELS {
            return;
        }
        let y = self.seg[ch].eval(t).0;
        let value = match kind {
            FailureKind::Off if ch == 0 => 0.0f64.clamp(self.lo[0], self.hi[0]),
            FailureKind::Off if ch <= 2 => 0.0,
            FailureKind::HardOver if ch == 0 || y >= 0.0 => self.hi[ch],
            FailureKind::HardOver => self.lo[ch],
            _ => y,
        };
        self.faults[ch] = Some(ChannelFault {
            kind,
            at: t,
            value,
            queue: Default::default(),
        });
    }

    /// Clear the failure of channel `ch`: it follows its commands again
    /// from where it is.
    pub fn clear(&mut self, ch: usize) {
        if let Some(f) = self.faults.get_mut(ch) {
            *f = None;
        }
    }

    /// Set where a failed (off, stuck, hard-over) channel stays (a restart
    /// keeps a stuck actuator where it stuck).
    pub fn set_fault_value(&mut self, ch: usize, value: f64) {
        if let Some(Some(f)) = self.faults.get_mut(ch) {
            f.value = value;
        }
    }

    /// The failure of every channel.
    pub fn faults(&self) -> &[Option<ChannelFault>; CHANNELS] {
        &self.faults
    }

    /// A channel's position at time `t`.
    pub fn position(&self, ch: usize, t: f64) -> f64 {
        self.seg.get(ch).map(|s| s.eval(t).0).unwrap_or(f64::NAN)
    }

    /// Start the next tick's segments at `t0` (the end of the previous ones)
    /// towards the commands `cmd`, lasting `h` seconds.
    pub fn command(&mut self, cmd: &Inputs, t0: f64, h: f64) {
        let target = to_channels(cmd);
        for (i, &cmd_i) in target.iter().enumerate() {
            let (y0, v0, _) = self.seg[i].eval(t0);
            let (y0, v0) = (flush_tiny(y0), flush_tiny(v0));
            let mut y1 = flush_tiny(cmd_i).clamp(self.lo[i], self.hi[i]);
            if let ActuatorModel::RateLimited {
                bandwidth_hz,
                surface_rate,
                morph_rate,
                thrust_rate,
            } = self.model
            {
                let lag = 1.0 - (-std::f64::consts::TAU * bandwidth_hz * h).exp();
                let rate = match i {
                    0 => thrust_rate,
                    1 | 2 => surface_rate,
                    _ => morph_rate,
                };
                let dy = ((y1 - y0) * lag).clamp(-rate * h, rate * h);
                y1 = (y0 + dy).clamp(self.lo[i], self.hi[i]);
            }
            let mut v1 = (y1 - y0) / h;
            if let Some(f) = self.faults[i].as_mut() {
                let rate = nominal_rate(i);
                match f.kind {
                    FailureKind::Off | FailureKind::Stuck if (f.value - y0).abs() < 1e-12 => {
                        y1 = f.value;
                        v1 = 0.0;
                    }
                    FailureKind::Off | FailureKind::Stuck | FailureKind::HardOver => {
                        y1 = y0 + (f.value - y0).clamp(-rate * h, rate * h);
                        v1 = if y1 == f.value { 0.0 } else { (y1 - y0) / h };
                    }
                    FailureKind::Slow => {
                        let r = SLOW_FRACTION * rate;
                        y1 = y0 + (y1 - y0).clamp(-r * h, r * h);
                        v1 = (y1 - y0) / h;
                    }
                    FailureKind::Delayed => {
                        let n = ((DELAY / h).round() as usize).max(1);
                        if f.queue.is_empty() {
                            f.queue.extend(std::iter::repeat_n(y0, n));
                        }
                        f.queue.push_back(y1);
                        y1 = f.queue.pop_front().unwrap_or(y0);
                        v1 = (y1 - y0) / h;
                    }
                }
            }
            self.seg[i] = Segment::hermite(t0, h, y0, v0, y1, v1);
        }
    }

    /// The inputs (with morph rates and accelerations) at time t.
    #[inline]
    pub fn inputs_at(&self, t: f64) -> Inputs {
        let mut e = [(0.0, 0.0, 0.0); CHANNELS];
        for (ei, seg) in e.iter_mut().zip(&self.seg) {
            *ei = seg.eval(t);
        }
        let wing = |k: usize| WingMorph {
            angles: [e[k].0, e[k + 1].0, e[k + 2].0],
            rates: [e[k].1, e[k + 1].1, e[k + 2].1],
            accels: [e[k].2, e[k + 1].2, e[k + 2].2],
        };
        Inputs {
            thrust: e[0].0,
            elevator: e[1].0,
            rudder: e[2].0,
            left: wing(3),
            right: wing(6),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_meets_its_boundary_conditions() {
        let s = Segment::hermite(1.0, 0.2, 0.3, -0.5, 0.7, 1.5);
        let (y, v, _) = s.eval(1.0);
        assert!((y - 0.3).abs() < 1e-14 && (v + 0.5).abs() < 1e-12);
        let (y, v, _) = s.eval(1.2);
        assert!((y - 0.7).abs() < 1e-12 && (v - 1.5).abs() < 1e-10);
        // The rate and acceleration are the value's derivatives.
        let d = 1e-6;
        for t in [1.03, 1.1, 1.17] {
            let (_, v, a) = s.eval(t);
            let (yp, vp, _) = s.eval(t + d);
            let (ym, vm, _) = s.eval(t - d);
            assert!((v - (yp - ym) / (2.0 * d)).abs() < 1e-7, "rate at {t}");
            assert!(
                (a - (vp - vm) / (2.0 * d)).abs() < 1e-6,
                "acceleration at {t}"
            );
        }
    }

    #[test]
    fn perfect_actuator_follows_a_ramp_exactly_and_is_c1() {
        let lo = [-1e9; CHANNELS];
        let hi = [1e9; CHANNELS];
        let mut b = ActuatorBank::new(ActuatorModel::Perfect, &Inputs::default(), 0.0, lo, hi);
        let h = 0.02;
        let mut last = (0.0, 0.0, 0.0);
        for k in 0..100 {
            let t0 = k as f64 * h;
            // A ramp at 0.5 rad/s.
            let cmd = Inputs {
                elevator: 0.5 * (t0 + h),
                ..Default::default()
            };
            let rate_before = b.seg[1].eval(t0).1;
            b.command(&cmd, t0, h);
            let u0 = b.inputs_at(t0);
            // Continuity of value and rate across ticks.
            assert!((u0.elevator - last.0).abs() < 1e-12);
            assert!((b.seg[1].eval(t0).1 - rate_before).abs() < 1e-12);
            let u1 = b.inputs_at(t0 + h);
            assert!((u1.elevator - cmd.elevator).abs() < 1e-12);
            if k >= 5 {
                // After the start-up transient the segment is the straight
                // line of the ramp, with zero acceleration.
                let um = b.inputs_at(t0 + 0.5 * h);
                assert!((um.elevator - 0.5 * (t0 + 0.5 * h)).abs() < 1e-9, "k = {k}");
                assert!((b.seg[1].eval(t0 + 0.5 * h).1 - 0.5).abs() < 1e-9);
                assert!(b.seg[1].eval(t0 + 0.5 * h).2.abs() < 1e-6);
            }
            last = (u1.elevator, 0.0, 0.0);
        }
    }

    #[test]
    fn rate_limit_is_respected() {
        let lo = [-1.0; CHANNELS];
        let hi = [1.0; CHANNELS];
        let model = ActuatorModel::RateLimited {
            bandwidth_hz: 50.0,
            surface_rate: 1.0,
            morph_rate: 0.5,
            thrust_rate: 100.0,
        };
        let mut b = ActuatorBank::new(model, &Inputs::default(), 0.0, lo, hi);
        let mut cmd = Inputs {
            elevator: 0.8,
            ..Default::default()
        };
        cmd.right.angles[1] = 0.8;
        let h = 0.02;
        for k in 0..10 {
            b.command(&cmd, k as f64 * h, h);
        }
        let u = b.inputs_at(0.2);
        assert!(u.elevator <= 0.2 + 1e-9, "{}", u.elevator); // 1 rad/s × 0.2 s
        assert!(u.right.angles[1] <= 0.1 + 1e-9);
    }

    fn bank() -> ActuatorBank {
        let lo = [0.0, -0.4, -0.4, -0.5, -0.5, -0.3, -0.5, -0.5, -0.3];
        let hi = [20.0, 0.4, 0.4, 0.5, 0.8, 0.3, 0.5, 0.8, 0.3];
        let mut u = Inputs {
            thrust: 10.0,
            elevator: 0.1,
            ..Inputs::default()
        };
        u.right.angles[1] = 0.2;
        ActuatorBank::new(ActuatorModel::Perfect, &u, 0.0, lo, hi)
    }

    /// Fly `n` ticks of 20 ms commanding `cmd` each tick.
    fn fly(b: &mut ActuatorBank, t0: f64, n: usize, cmd: impl Fn(usize) -> Inputs) -> f64 {
        let h = 0.02;
        let mut t = t0;
        for k in 0..n {
            b.command(&cmd(k), t, h);
            t += h;
        }
        t
    }

    #[test]
    fn failed_channels_do_what_their_failure_says() {
        let cmd = |k: usize| {
            let mut u = Inputs {
                thrust: 12.0,
                elevator: -0.1,
                ..Inputs::default()
            };
            u.right.angles[1] = 0.2 + 0.001 * k as f64;
            u
        };
        // Stuck: the right dihedral stays at 0.2 whatever it is commanded.
        let mut b = bank();
        b.fail(7, FailureKind::Stuck, 0.0);
        let t = fly(&mut b, 0.0, 100, cmd);
        assert!((b.position(7, t) - 0.2).abs() < 1e-12);
        assert!((b.position(1, t) + 0.1).abs() < 1e-12, "the others follow");
        // Hard-over: the elevator (at +0.1) runs to +0.4 at 3 rad/s: 0.1 s.
        let mut b = bank();
        b.fail(1, FailureKind::HardOver, 0.0);
        fly(&mut b, 0.0, 2, cmd);
        let mid = b.position(1, 0.04);
        assert!((mid - (0.1 + 3.0 * 0.04)).abs() < 1e-9, "{mid}");
        let t = fly(&mut b, 0.04, 10, cmd);
        assert!((b.position(1, t) - 0.4).abs() < 1e-12);
        // Off: no thrust (at its nominal 50 N/s), a surface trails to zero.
        let mut b = bank();
        b.fail(0, FailureKind::Off, 0.0);
        b.fail(1, FailureKind::Off, 0.0);
        let t = fly(&mut b, 0.0, 20, cmd);
        assert_eq!((b.position(0, t), b.position(1, t)), (0.0, 0.0));
        // Slow: a tenth of 3 rad/s towards −0.1 from +0.1.
        let mut b = bank();
        b.fail(1, FailureKind::Slow, 0.0);
        let t = fly(&mut b, 0.0, 25, cmd);
        assert!((b.position(1, t) - (0.1 - 0.3 * 0.5)).abs() < 1e-9);
        // Delayed: the command arrives 0.5 s (25 ticks) late.
        let mut b = bank();
        b.fail(0, FailureKind::Delayed, 0.0);
        let t = fly(&mut b, 0.0, 25, cmd);
        assert!(
            (b.position(0, t) - 10.0).abs() < 1e-12,
            "still the old value"
        );
        let t = fly(&mut b, t, 1, cmd);
        assert!((b.position(0, t) - 12.0).abs() < 1e-12, "then the command");
        // Cleared: follows again.
        let mut b = bank();
        b.fail(7, FailureKind::Stuck, 0.0);
        let t = fly(&mut b, 0.0, 10, cmd);
        b.clear(7);
        let t = fly(&mut b, t, 1, |k| {
            let mut u = cmd(k);
            u.right.angles[1] = 0.3;
            u
        });
        assert!((b.position(7, t) - 0.3).abs() < 1e-12);
        assert!(b.faults().iter().all(|f| f.is_none()));
    }
}
