//! The air the aircraft flies through: steady wind, a discrete 1 − cos
//! gust and Dryden turbulence ([`dryden`]), seeded and deterministic.
//!
//! [`WindSettings`] is what a user sets (`[wind]` in a mission spec,
//! `sim --wind/--turbulence/--seed`, the `SIM_WIND_*`/`SIM_TURB*`
//! parameters of `serve`); [`Atmosphere`] turns it into the
//! [`AirMotion`] the flight model's right-hand side takes
//! ([`crate::dynamics::Model::rhs_air`]), one guidance tick at a time:
//!
//! - **Steady wind** `mean` (NED, m/s, the velocity of the air: `[0, 5, 0]`
//!   blows towards the east).
//! - **Gust**: `U(s) = A/2 (1 − cos 2πs/L)` over `0 ≤ s ≤ L`, along a
//!   direction, with `s` the distance flown through it at the airspeed of
//!   the moment it starts (the frozen gust of CS-25.341, gradient distance
//!   `L/2`).
//! - **Turbulence**: the six Dryden components, linear ones in the
//!   MIL-F-8785C low-altitude axes (u along the horizontal flight path
//!   through the air, w down), rotational ones in body axes; drawn at the
//!   tick's end and linear in time within the tick. The filters see the
//!   airspeed and the height above ground.
//!
//! No wind, gust or turbulence leaves the flight bit for bit as in still
//! air.

pub mod dryden;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

pub use dryden::{Component, Dryden, Intensity, Scales, Severity};

use crate::dynamics::{AirMotion, StateVec, POS, QUAT, VEL};

/// Height above ground of a flight whose runner has no ground (the
/// headless missions), m: 100 m, where light turbulence has σ_w ≈ 0.77 m/s.
pub const DEFAULT_HEIGHT: f64 = 100.0;

fn default_height() -> f64 {
    DEFAULT_HEIGHT
}

fn default_up() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}

/// A discrete gust.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GustSettings {
    /// Time the aircraft enters the gust, s.
    pub at: f64,
    /// Peak gust velocity, m/s.
    pub amplitude: f64,
    /// Gust length (twice the gradient distance), m.
    pub length: f64,
    /// Direction the gust air moves in, NED (normalized; default up,
    /// `[0, 0, −1]`).
    #[serde(
        default = "default_up",
        deserialize_with = "crate::aircraft::exact::array"
    )]
    pub direction: [f64; 3],
}

/// What the air does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSettings {
    /// Steady wind, NED, m/s (the velocity of the air).
    #[serde(default, deserialize_with = "crate::aircraft::exact::array")]
    pub mean: [f64; 3],
    /// A discrete gust.
    #[serde(default)]
    pub gust: Option<GustSettings>,
    /// Dryden turbulence by severity.
    #[serde(default)]
    pub turbulence: Option<Severity>,
    /// Dryden turbulence by its vertical intensity σ_w, m/s (instead of
    /// `turbulence`).
    #[serde(default)]
    pub sigma: Option<f64>,
    /// Seed of the turbulence's noise.
    #[serde(default)]
    pub seed: u64,
    /// Height above ground at the start (z = 0), m, for the turbulence's
    /// scale lengths and intensities where the runner has no ground.
    #[serde(default = "default_height")]
    pub height: f64,
}

impl Default for WindSettings {
    fn default() -> Self {
        Self {
            mean: [0.0; 3],
            gust: None,
            turbulence: None,
            sigma: None,
            seed: 0,
            height: DEFAULT_HEIGHT,
        }
    }
}

/// Largest steady wind or gust accepted, m/s.
pub const MAX_WIND: f64 = 100.0;
/// Largest σ_w accepted, m/s.
pub const MAX_SIGMA: f64 = 30.0;

impl WindSettings {
    /// Still air.
    pub fn still() -> Self {
        Self::default()
    }

    /// The turbulence intensity, if any.
    pub fn intensity(&self) -> Option<Intensity> {
        match (self.turbulence, self.sigma) {
            (_, Some(s)) if s > 0.0 => Some(Intensity::Sigma(s)),
            (Some(v), None) => Some(Intensity::Severity(v)),
            _ => None,
        }
    }

    /// Nothing moves: no wind, no gust, no turbulence.
    pub fn is_still(&self) -> bool {
        self.mean == [0.0; 3]
            && self.gust.is_none_or(|g| g.amplitude == 0.0)
            && self.intensity().is_none()
    }

    /// Check every field: `Err((field, problem))`, the field as in a spec
    /// (`wind.gust.length`).
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let m = self.mean;
        if !m.iter().all(|v| v.is_finite()) || Vector3::from(m).norm() > MAX_WIND {
            return Err((
                "wind.mean",
                format!("{m:?} must be finite and at most {MAX_WIND} m/s"),
            ));
        }
        if self.turbulence.is_some() && self.sigma.is_some() {
            return Err(("wind.sigma", "give turbulence or sigma, not both".into()));
        }
        if let Some(s) = self.sigma {
            if !(s.is_finite() && (0.0..=MAX_SIGMA).contains(&s)) {
                return Err(("wind.sigma", format!("{s} must be in [0, {MAX_SIGMA}] m/s")));
            }
        }
        if !(self.height.is_finite() && self.height > 0.0 && self.height <= 20_000.0) {
            return Err((
                "wind.height",
                format!("{} must be in (0, 20000] m", self.height),
            ));
        }
        if let Some(g) = &self.gust {
            if !(g.at.is_finite() && g.at >= 0.0) {
                return Err(("wind.gust.at", format!("{} must be ≥ 0 s", g.at)));
            }
            if !(g.amplitude.is_finite() && g.amplitude.abs() <= MAX_WIND) {
                return Err((
                    "wind.gust.amplitude",
                    format!("{} must be finite and at most {MAX_WIND} m/s", g.amplitude),
                ));
            }
            // A gust shorter than a metre passes in less than a guidance
            // tick at 50 m/s, and within a few chords, where quasisteady
            // aerodynamics do not hold; the integrator could step over it
            // and the flight be still air's (1 mm: byte for byte).
            if !(g.length.is_finite() && (MIN_GUST_LENGTH..=10_000.0).contains(&g.length)) {
                return Err((
                    "wind.gust.length",
                    format!(
                        "{} must be in [{MIN_GUST_LENGTH}, 10000] m (a shorter gust passes within a tick and a few chords)",
                        g.length
                    ),
                ));
            }
            let d = Vector3::from(g.direction);
            if !(d.iter().all(|v| v.is_finite()) && d.norm() > 1e-9) {
                return Err((
                    "wind.gust.direction",
                    format!("{:?} must be a finite non-zero vector", g.direction),
                ));
            }
        }
        Ok(())
    }
}

/// The shortest discrete gust, m ([`WindSettings::validate`]).
pub const MIN_GUST_LENGTH: f64 = 1.0;

/// The gust velocity (NED) at time `t` for a gust entered at airspeed
/// `speed`.
pub fn gust_velocity(g: &GustSettings, speed: f64, t: f64) -> Vector3<f64> {
    let s = speed * (t - g.at);
    if !(s > 0.0 && s < g.length) {
        return Vector3::zeros();
    }
    let d = Vector3::from(g.direction).normalize();
    let u = 0.5 * g.amplitude * (1.0 - (std::f64::consts::TAU * s / g.length).cos());
    d * u
}

/// The air along one flight.
#[derive(Debug, Clone)]
pub struct Atmosphere {
    settings: WindSettings,
    dryden: Option<Dryden>,
    /// Airspeed at which the gust is flown through, once entered.
    gust_speed: Option<f64>,
    /// Down coordinate of the ground (NED, m): height = ground − z.
    ground_down: f64,
    /// Turbulence at the start and the end of the current tick.
    turb: [AirMotion; 2],
    tick: [f64; 2],
    started: bool,
    /// The steady wind at the start and the end of the current tick (it
    /// moves to a changed setting at [`WIND_SHIFT_RATE`]).
    mean: [Vector3<f64>; 2],
}

/// How fast the steady wind moves to a new setting in flight, m/s per s: a
/// wind shift, not a step (a 6 m/s crosswind step at 25 m/s is a 14°
/// sideslip step, beyond the trim space).
pub const WIND_SHIFT_RATE: f64 = 1.0;

impl Atmosphere {
    /// The air of `settings` for an aircraft of span `span` (m). The
    /// settings must be valid ([`WindSettings::validate`]).
    pub fn new(settings: &WindSettings, span: f64) -> Self {
        Self::shifting(settings, span, Vector3::from(settings.mean))
    }

    /// As [`Atmosphere::new`], with the steady wind at `mean_now` (NED,
    /// m/s) moving to the setting at [`WIND_SHIFT_RATE`].
    pub fn shifting(settings: &WindSettings, span: f64, mean_now: Vector3<f64>) -> Self {
        Self {
            settings: *settings,
            dryden: settings
                .intensity()
                .map(|i| Dryden::new(i, span, settings.seed)),
            gust_speed: None,
            ground_down: settings.height,
            turb: [AirMotion::STILL; 2],
            tick: [0.0; 2],
            started: false,
            mean: [mean_now; 2],
        }
    }

    /// Change the settings in flight: the turbulence carries on when its
    /// intensity and seed stay, and restarts (stationary) otherwise; a gust
    /// not yet entered waits for its new start.
    pub fn update(&mut self, settings: &WindSettings, span: f64) {
        let keep = settings.intensity() == self.settings.intensity()
            && settings.seed == self.settings.seed;
        if !keep {
            self.dryden = settings
                .intensity()
                .map(|i| Dryden::new(i, span, settings.seed));
            self.started = false;
            self.turb = [AirMotion::STILL; 2];
        }
        if settings.gust != self.settings.gust {
            self.gust_speed = None;
        }
        self.settings = *settings;
    }

    /// The settings.
    pub fn settings(&self) -> &WindSettings {
        &self.settings
    }

    /// Put the ground at NED down coordinate `down` (m): the height the
    /// turbulence sees is `down − z`.
    pub fn set_ground(&mut self, down: f64) {
        self.ground_down = down;
    }

    /// The steady wind now (at the end of the last tick), NED, m/s.
    pub fn mean_n(&self) -> Vector3<f64> {
        self.mean[1]
    }

    /// The steady wind as an [`AirMotion`] (what the air data of the
    /// guidance and feedback refers to: the mean air, as a wind estimator
    /// gives it).
    pub fn mean(&self) -> AirMotion {
        AirMotion {
            wind_n: self.mean_n(),
            rot_b: Vector3::zeros(),
        }
    }

    /// Start a tick `[t0, t0 + dt]` from state `x`: the turbulence at the
    /// tick's end is drawn (its start is the last tick's end), and a gust
    /// that starts in the tick takes the airspeed of `x`.
    pub fn begin_tick(&mut self, t0: f64, dt: f64, x: &StateVec) {
        let q = x.fixed_rows::<4>(QUAT).into_owned();
        let v_b = x.fixed_rows::<3>(VEL).into_owned();
        let c_nb = crate::dynamics::frames::dcm_from_quat(&q);
        let v_air_n = c_nb * v_b - self.mean_n();
        let speed = v_air_n.norm();
        // The steady wind moves towards its setting.
        let goal = Vector3::from(self.settings.mean);
        let step = goal - self.mean[1];
        let max = WIND_SHIFT_RATE * dt;
        let next = if step.norm() > max {
            self.mean[1] + step * (max / step.norm())
        } else {
            goal
        };
        self.mean = [self.mean[1], next];
        self.tick = [t0, t0 + dt];
        if let Some(g) = &self.settings.gust {
            if self.gust_speed.is_none() && t0 + dt > g.at {
                self.gust_speed = Some(speed);
            }
        }
        let Some(d) = self.dryden.as_mut() else {
            return;
        };
        let height = self.ground_down - x[POS + 2];
        let heading = if v_air_n.x.hypot(v_air_n.y) > 1e-6 {
            v_air_n.y.atan2(v_air_n.x)
        } else {
            let c = c_nb.column(0);
            c.y.atan2(c.x)
        };
        let (s, c) = heading.sin_cos();
        let to_air = |lin: [f64; 3], rot: [f64; 3]| AirMotion {
            wind_n: Vector3::new(c * lin[0] - s * lin[1], s * lin[0] + c * lin[1], lin[2]),
            rot_b: Vector3::from(rot),
        };
        if !self.started {
            // The first draw is the filters' stationary state: the tick's
            // start.
            let (lin, rot) = d.step(dt, speed, height);
            self.turb[1] = to_air(lin, rot);
            self.started = true;
        }
        let (lin, rot) = d.step(dt, speed, height);
        self.turb = [self.turb[1], to_air(lin, rot)];
        self.tick = [t0, t0 + dt];
    }

    /// The turbulence alone at time `t` of the current tick.
    pub fn turbulence_at(&self, t: f64) -> AirMotion {
        if self.dryden.is_none() {
            return AirMotion::STILL;
        }
        let [t0, t1] = self.tick;
        let s = if t1 > t0 {
            ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        AirMotion::lerp(&self.turb[0], &self.turb[1], s)
    }

    /// The air at time `t` of the current tick: steady wind, gust and
    /// turbulence.
    pub fn at(&self, t: f64) -> AirMotion {
        let mut a = self.turbulence_at(t);
        let [t0, t1] = self.tick;
        a.wind_n += if t1 > t0 && self.mean[0] != self.mean[1] {
            let s = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
            self.mean[0] + (self.mean[1] - self.mean[0]) * s
        } else {
            self.mean[1]
        };
        if let (Some(g), Some(v)) = (&self.settings.gust, self.gust_speed) {
            a.wind_n += gust_velocity(g, v, t);
        }
        a
    }
}
