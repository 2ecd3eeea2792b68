//! Mission spec files (TOML): vehicle setup, initial trim, target path,
//! duration, guidance mode and actuator model, pass criteria.
//!
//! Unknown fields are errors; every error names the file, the field and the
//! problem. See `mission_specs/README.md` for the format with examples.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::guidance::{ActuatorModel, TargetPath};
use crate::trim::{ConstraintSide, MorphDof};

/// An error in a spec file.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// Unreadable file.
    #[error("{path}: cannot read")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// A spec path that does not exist.
    #[error("{path}: no such file or folder")]
    NotFound {
        /// The path as given.
        path: String,
    },
    /// TOML syntax or schema error (the message names the field and line).
    #[error("{path}: {message}")]
    Parse {
        /// File.
        path: String,
        /// What is wrong, with the field.
        message: String,
    },
    /// A value out of range.
    #[error("{path}: field `{field}`: {problem}")]
    Invalid {
        /// File.
        path: String,
        /// Dotted field name.
        field: String,
        /// The problem.
        problem: String,
    },
}

/// The vehicle and its morph configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// Aircraft TOML file, relative to the spec file (default: built-in UAV).
    #[serde(default)]
    pub aircraft: Option<PathBuf>,
    /// Aerodynamic profile, overriding the aircraft file's (`physical` or
    /// `paper`, [`crate::aircraft::AeroProfile`]).
    #[serde(default)]
    pub aero_profile: Option<crate::aircraft::AeroProfile>,
    /// Airspeed U_tg, m/s.
    pub speed: f64,
    /// Dihedral constraint Γ, rad.
    #[serde(default)]
    pub gamma: f64,
    /// Constrained side.
    #[serde(default)]
    pub constraint: ConstraintSide,
    /// Single-wing morph DOF.
    #[serde(default)]
    pub morph: MorphDof,
    /// Roll target, rad.
    #[serde(default)]
    pub roll: f64,
}

/// How commands are produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GuidanceMode {
    /// The paper's §6.1: the trim control path along the target path,
    /// computed before the flight (it knows the path one tick ahead).
    Precomputed,
    /// The onboard guidance in the loop: one trim solve per tick for the
    /// current target (one tick of lag).
    #[default]
    Guidance,
}

/// Feedback around the trim feed-forward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeedbackMode {
    /// The gain-scheduled LQR with integral action
    /// ([`crate::guidance::feedback`]).
    Lqr,
    /// None: the paper's open loop.
    None,
}

fn default_rate() -> f64 {
    50.0
}
fn default_rtol() -> f64 {
    1e-6
}
fn default_atol() -> f64 {
    1e-8
}

/// Run settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Duration, s.
    pub duration: f64,
    /// Guidance mode.
    #[serde(default)]
    pub mode: GuidanceMode,
    /// Guidance (and sample) rate, Hz.
    #[serde(default = "default_rate")]
    pub guidance_rate_hz: f64,
    /// Actuator model.
    #[serde(default)]
    pub actuator: ActuatorModel,
    /// Dormand–Prince relative tolerance.
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Dormand–Prince absolute tolerance.
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// Feedback: `"lqr"` or `"none"`. Default: `lqr` in `guidance` mode,
    /// `none` in `precomputed` mode (the paper's §6.1 open loop).
    #[serde(default)]
    pub feedback: Option<FeedbackMode>,
    /// How far inside the trim-space edge the guidance holds a target
    /// beyond it, rad in (α, β, roll). Default: 0.06 with feedback (room
    /// for the loop), 0 without (the paper's open loop holds at the edge).
    #[serde(default)]
    pub edge_margin: Option<f64>,
    /// Ticks a probed edge is kept while the probes pass again
    /// ([`crate::guidance::GuidanceSettings::edge_keep_ticks`]). Default 3
    /// with feedback, 0 without.
    #[serde(default)]
    pub edge_keep_ticks: Option<u32>,
    /// The fraction of the rudder's limit past which an edge probe's trim
    /// counts as the rudder's edge
    /// ([`crate::guidance::GuidanceSettings::rudder_edge`]), in (0, 1].
    /// Default 0.95 with feedback, 1 (the limit itself) without.
    #[serde(default)]
    pub rudder_edge: Option<f64>,
    /// Braking time towards the edge, s
    /// ([`crate::guidance::GuidanceSettings::edge_brake`]), in [0, 10]
    /// (0: none). Default 0.3 with feedback, 0 without.
    #[serde(default)]
    pub edge_brake: Option<f64>,
    /// Largest growth of the command's speed, rad/s²
    /// ([`crate::guidance::GuidanceSettings::max_accel`]), ≥ 0 (0:
    /// unlimited). Default 2 with feedback, 0 without.
    #[serde(default)]
    pub max_accel: Option<f64>,
    /// Largest slew rate of the commanded trim target, rad/s (the
    /// guidance's `max_rate`). Default 1.
    #[serde(default)]
    pub max_rate: Option<f64>,
    /// Bryson scales of the LQR (`[run.weights]`; every field optional).
    #[serde(default)]
    pub weights: crate::guidance::feedback::FeedbackWeights,
    /// The feedback's stall protection, rad of wing station angle of
    /// attack ([`crate::guidance::feedback::FeedbackSettings::stall_protect`]).
    /// Default 0.17; `inf` turns it off.
    #[serde(default)]
    pub stall_protect: Option<f64>,
    /// Spread gain redesigns over guidance ticks
    /// ([`crate::guidance::feedback::FeedbackSettings::spread`]). Default
    /// true; false designs at once.
    #[serde(default)]
    pub spread_design: Option<bool>,
    /// Gust feed-forward from air data
    /// ([`crate::guidance::feedback::FeedbackSettings::gust_feedforward`]).
    /// Default true; false leaves gusts to the feedback alone.
    #[serde(default)]
    pub gust_feedforward: Option<bool>,
    /// How fast the stall protection may move the morph command beyond
    /// the loop's own motion, rad/s
    /// ([`crate::guidance::feedback::FeedbackSettings::protect_rate`]).
    /// Default 2; `inf` leaves it unlimited.
    #[serde(default)]
    pub protect_rate: Option<f64>,
}

impl RunSpec {
    /// The feedback in effect (the explicit one, else the mode's default).
    pub fn feedback(&self) -> FeedbackMode {
        self.feedback.unwrap_or(match self.mode {
            GuidanceMode::Guidance => FeedbackMode::Lqr,
            GuidanceMode::Precomputed => FeedbackMode::None,
        })
    }
}

/// Pass criteria (all optional; angles in rad). Tracking errors are
/// response − target over `window`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Criteria {
    /// Evaluation window [t0, t1], s (default: after the path's ramp or
    /// initialization leg to the end).
    #[serde(default, deserialize_with = "crate::aircraft::exact::option")]
    pub window: Option<[f64; 2]>,
    /// Max RMS of the α error.
    pub alpha_rms_max: Option<f64>,
    /// Max |α error|.
    pub alpha_err_max: Option<f64>,
    /// Max RMS of the β error.
    pub beta_rms_max: Option<f64>,
    /// Max |β error|.
    pub beta_err_max: Option<f64>,
    /// Max RMS of the roll error.
    pub roll_rms_max: Option<f64>,
    /// Max |roll error| (roll − the roll target: the bank of a turn).
    pub roll_err_max: Option<f64>,
    /// Max |roll|.
    pub roll_max: Option<f64>,
    /// Max commanded thrust, in g (thrust / weight).
    pub thrust_max_g: Option<f64>,
    /// Require the unsteadiness analysis to find the maneuver quasisteady.
    pub quasisteady: Option<bool>,
    /// Max fraction of ticks with the target clamped to the trim-space edge.
    pub clamped_fraction_max: Option<f64>,
}

/// What a `[[fault]]` does to its channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultAction {
    /// Clear the channel's failure.
    Ok,
    /// See [`crate::guidance::actuator::FailureKind::Off`].
    Off,
    /// Frozen where it is.
    Stuck,
    /// Runs away to its stop.
    HardOver,
    /// A tenth of its nominal rate.
    Slow,
    /// Half a second late.
    Delayed,
}

impl FaultAction {
    /// The failure, `None` for `ok`.
    pub fn failure(self) -> Option<crate::guidance::actuator::FailureKind> {
        use crate::guidance::actuator::FailureKind as K;
        match self {
            FaultAction::Ok => None,
            FaultAction::Off => Some(K::Off),
            FaultAction::Stuck => Some(K::Stuck),
            FaultAction::HardOver => Some(K::HardOver),
            FaultAction::Slow => Some(K::Slow),
            FaultAction::Delayed => Some(K::Delayed),
        }
    }
}

/// An actuator failure injected during a mission (`[[fault]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// Time, s.
    pub at: f64,
    /// Channel: thrust, elevator, rudder, left_sweep, left_dihedral,
    /// left_incidence, right_sweep, right_dihedral, right_incidence.
    pub channel: String,
    /// What happens to it.
    pub kind: FaultAction,
}

/// The most guidance ticks (and samples) a mission or `sim` run may have:
/// 10⁶, 5.6 h at 50 Hz. Every sample is kept for the report, so a longer
/// run is refused rather than aborting in the allocator.
pub const MAX_TICKS: u64 = 1_000_000;

/// A whole mission spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionSpec {
    /// Name (used for output folders and JUnit).
    pub name: String,
    /// What it shows.
    #[serde(default)]
    pub description: String,
    /// Free tags (e.g. `quick` for the CI subset, `paper`).
    #[serde(default)]
    pub tags: Vec<String>,
    /// Vehicle setup.
    pub vehicle: VehicleSpec,
    /// Target path.
    pub path: TargetPath,
    /// Run settings.
    pub run: RunSpec,
    /// Pass criteria.
    #[serde(default)]
    pub criteria: Criteria,
    /// The air: steady wind, gust, turbulence (still air without).
    #[serde(default)]
    pub wind: Option<crate::atmosphere::WindSettings>,
    /// Actuator failures injected during the run (`[[fault]]`).
    #[serde(default, rename = "fault")]
    pub faults: Vec<FaultSpec>,
    /// The file it came from (set by the loader).
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

impl MissionSpec {
    /// Parse and validate; `path` names the file in errors.
    pub fn from_toml_str(text: &str, path: &str) -> Result<Self, SpecError> {
        let spec: MissionSpec = toml::from_str(text).map_err(|e| SpecError::Parse {
            path: path.into(),
            message: unknown_field_at_its_line(text, &e)
                .or_else(|| invalid_type_at_its_line(text, &e))
                .or_else(|| named_at_its_value(text, &e).map(|m| with_allowed(text, &e, m)))
                .unwrap_or_else(|| e.to_string())
                .trim_end()
                .replace('\n', "\n    "),
        })?;
        spec.validate(path).map_err(|e| match e {
            SpecError::Invalid {
                path,
                field,
                problem,
            } => {
                let problem = match field_snippet(text, &field) {
                    Some(at) => format!("{problem}\n{at}"),
                    None => problem,
                };
                SpecError::Invalid {
                    path,
                    field,
                    problem,
                }
            }
            e => e,
        })?;
        Ok(spec)
    }

    /// Read a spec file.
    pub fn from_file(path: &Path) -> Result<Self, SpecError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| {
            if source.kind() == std::io::ErrorKind::NotFound {
                SpecError::NotFound { path: p.clone() }
            } else {
                SpecError::Io {
                    path: p.clone(),
                    source,
                }
            }
        })?;
        let mut s = Self::from_toml_str(&text, &p)?;
        s.source = Some(path.to_path_buf());
        // The aircraft file is part of the spec: one that does not load is
        // the spec's error (bad input), not a mission that failed.
        let ac = match s.aircraft_path() {
            Some(a) => {
                crate::aircraft::Aircraft::from_file(&a).map_err(|e| SpecError::Invalid {
                    path: p.clone(),
                    field: "vehicle.aircraft".into(),
                    problem: e.to_string(),
                })?
            }
            None => crate::aircraft::Aircraft::default(),
        };
        // Γ is a dihedral the wings can take.
        let [lo, hi] = ac.wing.limits.dihedral;
        if !(lo..=hi).contains(&s.vehicle.gamma) {
            return Err(SpecError::Invalid {
                path: p,
                field: "vehicle.gamma".into(),
                problem: format!(
                    "{} rad is outside the wings' dihedral limits [{lo}, {hi}] rad",
                    s.vehicle.gamma
                ),
            });
        }
        Ok(s)
    }

    /// The aircraft file, resolved against the spec's folder.
    pub fn aircraft_path(&self) -> Option<PathBuf> {
        self.vehicle.aircraft.as_ref().map(|a| match &self.source {
            Some(src) if a.is_relative() => src.parent().unwrap_or(Path::new(".")).join(a),
            _ => a.clone(),
        })
    }

    fn validate(&self, path: &str) -> Result<(), SpecError> {
        let bad = |field: &str, problem: String| SpecError::Invalid {
            path: path.into(),
            field: field.into(),
            problem,
        };
        if let Some(w) = &self.wind {
            w.validate().map_err(|(f, p)| bad(f, p))?;
            // A gust after the end never happens, as a fault there would
            // not: the mission would pass without it.
            if let Some(g) = &w.gust {
                let d = self.run.duration;
                if d.is_finite() && d > 0.0 && g.at >= d {
                    return Err(bad(
                        "wind.gust.at",
                        format!(
                            "{} s is not before the end of the run (run.duration {d} s)",
                            g.at
                        ),
                    ));
                }
            }
        }
        for (i, f) in self.faults.iter().enumerate() {
            if !(f.at.is_finite() && f.at >= 0.0) {
                return Err(bad(
                    &format!("fault[{i}].at"),
                    format!("{} must be ≥ 0 s", f.at),
                ));
            }
            // A fault after the end never happens: the mission would pass
            // without it.
            if self.run.duration.is_finite() && self.run.duration > 0.0 && f.at >= self.run.duration
            {
                return Err(bad(
                    &format!("fault[{i}].at"),
                    format!(
                        "{} s is not before the end of the run (run.duration {} s)",
                        f.at, self.run.duration
                    ),
                ));
            }
            if crate::guidance::actuator::channel_of(&f.channel).is_none() {
                return Err(bad(
                    &format!("fault[{i}].channel"),
                    format!(
                        "{:?} is not a channel ({})",
                        f.channel,
                        crate::guidance::actuator::CHANNEL_NAMES.join(", ")
                    ),
                ));
            }
        }
        if self.name.trim().is_empty() || self.name.contains(['/', '\\']) {
            return Err(bad(
                "name",
                "must be a non-empty name without slashes".into(),
            ));
        }
        let v = &self.vehicle;
        if !(v.speed.is_finite() && v.speed > 0.0) {
            return Err(bad("vehicle.speed", format!("{} must be > 0 m/s", v.speed)));
        }
        for (f, x) in [("vehicle.gamma", v.gamma), ("vehicle.roll", v.roll)] {
            if !(x.is_finite() && x.abs() < std::f64::consts::FRAC_PI_2) {
                return Err(bad(f, format!("{x} must be a finite angle below π/2 rad")));
            }
        }
        self.path.validate().map_err(|p| {
            let field = p.split([' ', '=']).next().unwrap_or("").to_string();
            bad(&format!("path.{field}"), p)
        })?;
        let r = &self.run;
        if !(r.duration.is_finite() && r.duration > 0.0) {
            return Err(bad("run.duration", format!("{} must be > 0 s", r.duration)));
        }
        if !(r.guidance_rate_hz.is_finite()
            && r.guidance_rate_hz >= 1.0
            && r.guidance_rate_hz <= 1000.0)
        {
            return Err(bad(
                "run.guidance_rate_hz",
                format!("{} must be in [1, 1000] Hz", r.guidance_rate_hz),
            ));
        }
        if !(r.rtol > 0.0 && r.rtol < 1e-2 && r.atol > 0.0 && r.atol.is_finite()) {
            return Err(bad(
                "run.rtol",
                "rtol must be in (0, 1e-2) and atol > 0".into(),
            ));
        }
        let ticks = r.duration * r.guidance_rate_hz;
        if ticks > MAX_TICKS as f64 {
            return Err(bad(
                "run.duration",
                format!(
                    "{} s at {} Hz is {ticks:.3e} guidance ticks; at most {MAX_TICKS} (the samples are kept for the report)",
                    r.duration, r.guidance_rate_hz
                ),
            ));
        }
        r.actuator.validate().map_err(|p| bad("run.actuator", p))?;
        r.weights.validate().map_err(|p| bad("run.weights", p))?;
        if let Some(n) = r.edge_keep_ticks {
            if n > 50 {
                return Err(bad(
                    "run.edge_keep_ticks",
                    format!("{n} must be in 0..=50 ticks"),
                ));
            }
        }
        if let Some(f) = r.rudder_edge {
            if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                return Err(bad(
                    "run.rudder_edge",
                    format!("{f} must be a fraction of the rudder's limit in (0, 1]"),
                ));
            }
        }
        if let Some(t) = r.edge_brake {
            if !(t.is_finite() && (0.0..=10.0).contains(&t)) {
                return Err(bad(
                    "run.edge_brake",
                    format!("{t} must be a braking time in [0, 10] s"),
                ));
            }
        }
        if let Some(a) = r.max_accel {
            if !(a.is_finite() && a >= 0.0) {
                return Err(bad(
                    "run.max_accel",
                    format!("{a} must be an acceleration >= 0 rad/s^2 (0: unlimited)"),
                ));
            }
        }
        if let Some(m) = r.edge_margin {
            if !(m.is_finite() && (0.0..=0.5).contains(&m)) {
                return Err(bad(
                    "run.edge_margin",
                    format!("{m} must be in [0, 0.5] rad"),
                ));
            }
        }
        if let Some(a) = r.stall_protect {
            crate::guidance::feedback::check_stall_protect(a)
                .map_err(|p| bad("run.stall_protect", p))?;
        }
        if let Some(m) = r.protect_rate {
            crate::guidance::feedback::check_protect_rate(m)
                .map_err(|p| bad("run.protect_rate", p))?;
        }
        if let Some(m) = r.max_rate {
            if !(m.is_finite() && (0.01..=10.0).contains(&m)) {
                return Err(bad(
                    "run.max_rate",
                    format!("{m} must be in [0.01, 10] rad/s"),
                ));
            }
        }
        let c = &self.criteria;
        if let Some([a, b]) = c.window {
            if !(a.is_finite() && b.is_finite() && 0.0 <= a && a < b && b <= r.duration) {
                return Err(bad(
                    "criteria.window",
                    format!("[{a}, {b}] must satisfy 0 ≤ t0 < t1 ≤ run.duration"),
                ));
            }
        }
        for (f, x) in [
            ("criteria.alpha_rms_max", c.alpha_rms_max),
            ("criteria.alpha_err_max", c.alpha_err_max),
            ("criteria.beta_rms_max", c.beta_rms_max),
            ("criteria.beta_err_max", c.beta_err_max),
            ("criteria.roll_rms_max", c.roll_rms_max),
            ("criteria.roll_err_max", c.roll_err_max),
            ("criteria.roll_max", c.roll_max),
            ("criteria.thrust_max_g", c.thrust_max_g),
            ("criteria.clamped_fraction_max", c.clamped_fraction_max),
        ] {
            if let Some(x) = x {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(bad(f, format!("{x} must be a number ≥ 0")));
                }
            }
        }
        Ok(())
    }

    /// The evaluation window.
    pub fn window(&self) -> [f64; 2] {
        if let Some(w) = self.criteria.window {
            return w;
        }
        let start = match &self.path {
            TargetPath::Scroll { period, .. } => 0.5 * period,
            TargetPath::Rectangle { init_time, .. } => *init_time,
            TargetPath::Step { at, ramp, .. } => at + ramp,
            _ => 0.0,
        };
        [start.min(0.5 * self.run.duration), self.run.duration]
    }
}

/// An unknown field's error, pointing at the line that has the field.
///
/// A section whose type is chosen by a field (`[path] kind = "scroll"`)
/// is read whole before its fields are checked, so `toml` reports an
/// unknown field at the section's header; this finds the key in that
/// section (up to the next header) and reports its line and column in the
/// same format. `None` when the error is another one or the key is not
/// found (the error is then shown as `toml` gives it).
fn unknown_field_at_its_line(text: &str, e: &toml::de::Error) -> Option<String> {
    let field = e
        .message()
        .strip_prefix("unknown field `")?
        .split('`')
        .next()?;
    caret_at_key(text, e.span()?.start, field, e.message())
}

/// A wrongly typed value's error in such a section (`invalid type: string
/// "ten", expected f64` at `[path]`), pointing at the key whose value is
/// the one the message quotes, and naming it. `None` when the error is
/// another one or no key of the section holds that value.
fn invalid_type_at_its_line(text: &str, e: &toml::de::Error) -> Option<String> {
    let found = e.message().strip_prefix("invalid type: ")?;
    let found = found.rsplit_once(", expected ").map_or(found, |(f, _)| f);
    let start = e.span()?.start;
    // The section: its header's dotted name (`[path]`, `[wind.gust]`).
    let header = text.get(start..)?.lines().next()?.trim();
    let name = header.strip_prefix('[')?.strip_suffix(']')?.trim();
    let doc: toml::Table = toml::from_str(text).ok()?;
    let mut table = &doc;
    for part in name.split('.') {
        table = table.get(part.trim())?.as_table()?;
    }
    let quoted = |v: &toml::Value| -> bool {
        use toml::Value as V;
        match v {
            V::String(x) => found == format!("string {x:?}"),
            V::Integer(i) => found == format!("integer `{i}`"),
            V::Float(f) => {
                found == format!("floating point `{f}`")
                    || found == format!("floating point `{f:?}`")
            }
            V::Boolean(b) => found == format!("boolean `{b}`"),
            V::Array(_) => found == "sequence",
            V::Table(_) => found == "map",
            V::Datetime(_) => found.starts_with("datetime") || found == "map",
        }
    };
    let (key, _) = table.iter().find(|(_, v)| quoted(v))?;
    caret_at_key(text, start, key, &format!("field `{key}`: {}", e.message()))
}

/// `toml`'s error with the dotted name of the field whose value it points
/// at (`duration = "twenty"` under `[run]`: field `run.duration`), which
/// its own message leaves out: the key before `=` on the span's line, under
/// the nearest table header above it.
fn named_at_its_value(text: &str, e: &toml::de::Error) -> Option<String> {
    let start = e.span()?.start;
    let line_start = text.get(..start)?.rfind('\n').map_or(0, |i| i + 1);
    let line = text.get(line_start..)?.lines().next()?;
    let (key, _) = line.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('[') || key.contains([' ', '{', ',']) {
        return None;
    }
    let header = text
        .get(..line_start)?
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|h| h.trim_matches(['[', ']']).trim().to_string());
    let field = match header {
        Some(h) if !h.is_empty() => format!("{h}.{key}"),
        _ => key.to_string(),
    };
    let full = e.to_string();
    let (first, rest) = full.split_once('\n').unwrap_or((&full, ""));
    Some(format!("{first}, field `{field}`\n{rest}"))
}

/// A value that must be one of a set of names but is no string (`kind =
/// 2`, as PX4's FAILURE_TYPE numbers it; `turbulence = 2`, as `SIM_TURB`):
/// `message` with the names the field takes, read from serde's own error
/// for a string that is none of them (so the list cannot go stale).
fn with_allowed(text: &str, e: &toml::de::Error, message: String) -> String {
    let Some(span) = e.span() else {
        return message;
    };
    if !e.message().contains("wanted string") {
        return message;
    }
    let (Some(before), Some(after)) = (text.get(..span.start), text.get(span.end..)) else {
        return message;
    };
    let probe = format!("{before}\"?\"{after}");
    let Err(p) = toml::from_str::<MissionSpec>(&probe) else {
        return message;
    };
    match p.message().split_once("expected one of ") {
        Some((_, names)) => {
            // The one such field with another way to say it as a number.
            let sigma = if message.contains("field `wind.turbulence`") {
                "; or sigma = σ_w in m/s"
            } else {
                ""
            };
            format!(
                "{}\n    (a string: one of {}{sigma})\n",
                message.trim_end(),
                names.trim_end()
            )
        }
        None => message,
    }
}

/// The error `message` in `toml`'s format with the caret under `field`,
/// the first key of that name in the section whose header is at byte
/// `start` (up to the next header).
fn caret_at_key(text: &str, start: usize, field: &str, message: &str) -> Option<String> {
    let mut offset = 0;
    for (i, line) in text.lines().enumerate() {
        let line_start = offset;
        offset += line.len() + 1;
        if offset <= start {
            continue;
        }
        if line_start > start && line.trim_start().starts_with('[') {
            return None;
        }
        // The key: at the line's start or after `{`/`,` of an inline table.
        let mut from = 0;
        while let Some(k) = line[from..].find(field) {
            let at = from + k;
            let before = line[..at].trim_end();
            let after = line[at + field.len()..].trim_start();
            let key_start = before.is_empty() || before.ends_with('{') || before.ends_with(',');
            if key_start && (after.starts_with('=') || after.starts_with('.')) {
                let n = i + 1;
                let col = line[..at].chars().count() + 1;
                return Some(format!(
                    "TOML parse error at line {n}, column {col}\n{}\n{message}",
                    caret_lines(n, line, col - 1, field)
                ));
            }
            from = at + field.len();
        }
    }
    None
}

/// Where a checked field is in the spec's text, as `toml` shows a parse
/// error's place: the line with a caret under the key (indented to follow
/// the message). `field` is the checks' dotted name: `run.duration`,
/// `wind.gust.length`, `fault[1].at`, `name`. `None` when the key is not
/// written out on its own line (a default, an inline table).
fn field_snippet(text: &str, field: &str) -> Option<String> {
    let (section, key) = match field.rsplit_once('.') {
        Some((s, k)) => (s, k),
        None => ("", field),
    };
    // `fault[1]` → the second `[[fault]]` table.
    let (name, index) = match section.split_once('[') {
        Some((n, rest)) => (n, rest.strip_suffix(']')?.parse::<usize>().ok()?),
        None => (section, 0),
    };
    let mut seen: std::collections::HashMap<String, usize> = Default::default();
    let mut inside = name.is_empty();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            let array = t.starts_with("[[");
            let h = t.trim_start_matches('[');
            let h = h.split(']').next().unwrap_or("").trim();
            let n = if array {
                let c = seen.entry(h.to_string()).or_insert(0);
                *c += 1;
                *c - 1
            } else {
                0
            };
            inside = h == name && n == index;
            continue;
        }
        if !inside {
            continue;
        }
        let Some(rest) = t.strip_prefix(key) else {
            continue;
        };
        if rest.trim_start().starts_with('=') {
            let col = line[..line.len() - line.trim_start().len()].chars().count();
            let at = caret_lines(i + 1, line, col, key);
            return Some(
                at.lines()
                    .map(|l| format!("    {l}"))
                    .collect::<Vec<_>>()
                    .join("\n"),
            );
        }
    }
    None
}

/// `toml`'s picture of a place: line `n` of the text, `line`, with a caret
/// under `key` at character column `col` (0-based).
fn caret_lines(n: usize, line: &str, col: usize, key: &str) -> String {
    let pad = " ".repeat(n.to_string().len());
    format!(
        "{pad} |\n{n} | {line}\n{pad} | {}{}",
        " ".repeat(col),
        "^".repeat(key.chars().count())
    )
}

/// Collect `*.toml` spec files from paths (files, or folders searched
/// recursively), sorted.
pub fn collect_spec_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, SpecError> {
    let mut out = Vec::new();
    fn walk(p: &Path, out: &mut Vec<PathBuf>, given: bool) -> Result<(), SpecError> {
        let io = |source| SpecError::Io {
            path: p.display().to_string(),
            source,
        };
        if p.is_dir() {
            let mut entries: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(io)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .collect();
            entries.sort();
            for e in entries {
                if e.is_dir() || e.extension().is_some_and(|x| x == "toml") {
                    walk(&e, out, false)?;
                }
            }
        } else if p.exists() {
            // In a folder, a TOML file with none of a spec's parts is
            // another kind of file (an aircraft beside its specs), not a
            // broken spec; a file given by name is always a spec.
            if given || !is_other_toml(p) {
                out.push(p.to_path_buf());
            }
        } else {
            return Err(SpecError::NotFound {
                path: p.display().to_string(),
            });
        }
        Ok(())
    }
    for p in paths {
        walk(p, &mut out, true)?;
    }
    Ok(out)
}

/// A TOML file that parses and has none of a spec's tables (`[vehicle]`,
/// `[path]`, `[run]`): e.g. an aircraft file kept
/// beside the specs that use it. A file that does not parse is not
/// "other": it is reported as the spec it may be meant to be.
fn is_other_toml(p: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(p) else {
        return false;
    };
    match text.parse::<toml::Table>() {
        Ok(t) => !["vehicle", "path", "run"]
            .iter()
            .any(|k| t.contains_key(*k)),
        Err(_) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
[vehicle]
speed = 25.0
gamma = 0.3
constraint = "inboard"
[path]
kind = "scroll"
period = 10.0
beta_amp = 0.4
[run]
duration = 20.0
[criteria]
beta_rms_max = 0.05
"#;

    #[test]
    fn parses_a_good_spec() {
        let s = MissionSpec::from_toml_str(GOOD, "good.toml").unwrap();
        assert_eq!(s.window(), [5.0, 20.0]);
        assert_eq!(s.run.guidance_rate_hz, 50.0);
    }

    #[test]
    fn unknown_fields_and_bad_values_name_file_and_field() {
        let e = MissionSpec::from_toml_str(&GOOD.replace("gamma", "gama"), "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.toml") && e.contains("gama"), "{e}");
        let e =
            MissionSpec::from_toml_str(&GOOD.replace("period = 10.0", "period = -1.0"), "bad.toml")
                .unwrap_err()
                .to_string();
        assert!(e.contains("bad.toml") && e.contains("path.period"), "{e}");
        let e = MissionSpec::from_toml_str(
            &GOOD.replace("kind = \"scroll\"", "kind = \"spiral\""),
            "bad.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("spiral"), "{e}");
        let e = MissionSpec::from_toml_str(
            &GOOD.replace("duration = 20.0", "duration = nan"),
            "bad.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("run.duration"), "{e}");
        for (field, bads) in [
            ("stall_protect", ["nan", "0.0", "2.0", "-inf"]),
            ("rudder_edge", ["nan", "0.0", "1.5", "-0.9"]),
            ("edge_brake", ["nan", "-0.1", "11.0", "inf"]),
            ("max_accel", ["nan", "-1.0", "inf", "-inf"]),
            ("protect_rate", ["nan", "0.0", "-1.0", "-inf"]),
        ] {
            for bad in bads {
                let e = MissionSpec::from_toml_str(
                    &GOOD.replace(
                        "duration = 20.0",
                        &format!("duration = 20.0\n{field} = {bad}"),
                    ),
                    "bad.toml",
                )
                .unwrap_err()
                .to_string();
                assert!(
                    e.contains("bad.toml") && e.contains(&format!("run.{field}")),
                    "{e}"
                );
            }
        }
        let ok = MissionSpec::from_toml_str(
            &GOOD.replace(
                "duration = 20.0",
                "duration = 20.0\nstall_protect = 0.17\nspread_design = true",
            ),
            "ok.toml",
        )
        .unwrap();
        assert_eq!(
            (ok.run.stall_protect, ok.run.spread_design),
            (Some(0.17), Some(true))
        );
        // `inf` turns the protection off; `spread_design = false` designs
        // at once.
        let off = MissionSpec::from_toml_str(
            &GOOD.replace(
                "duration = 20.0",
                "duration = 20.0\nstall_protect = inf\nspread_design = false\ngust_feedforward = false",
            ),
            "off.toml",
        )
        .unwrap();
        assert_eq!(
            (
                off.run.stall_protect,
                off.run.spread_design,
                off.run.gust_feedforward
            ),
            (Some(f64::INFINITY), Some(false), Some(false))
        );
        // A non-boolean is named.
        let e = MissionSpec::from_toml_str(
            &GOOD.replace("duration = 20.0", "duration = 20.0\ngust_feedforward = 1"),
            "bad.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("gust_feedforward"), "{e}");
        let e = MissionSpec::from_toml_str(
            &GOOD.replace(
                "beta_rms_max = 0.05",
                "beta_rms_max = 0.05\nwindow = [3.0, 99.0]",
            ),
            "bad.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("criteria.window"), "{e}");
        let e = MissionSpec::from_toml_str("name = \"x\"\n[vehicle\n", "broken.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("broken.toml"), "{e}");
    }

    #[test]
    fn runs_too_long_angles_past_90_degrees_late_gusts_and_long_arrays_are_refused() {
        // (replace, with, the field named, a word of the problem)
        for (from, to, field, word) in [
            ("duration = 20.0", "duration = 1e9", "run.duration", "ticks"),
            (
                "duration = 20.0",
                "duration = 20001.0",
                "run.duration",
                "ticks",
            ),
            ("beta_amp = 0.4", "beta_amp = 5.0", "path.beta_amp", "π/2"),
            (
                "beta_amp = 0.4",
                "beta_amp = 0.8\nbeta_cp = 0.8",
                "path.beta_amp",
                "π/2",
            ),
            (
                "[criteria]",
                "[wind.gust]\nat = 20.0\namplitude = 2.0\nlength = 10.0\n[criteria]",
                "wind.gust.at",
                "end of the run",
            ),
            (
                "[criteria]",
                "[criteria]\nwindow = [6.0, 7.0, 8.0]",
                "window",
                "invalid length 3",
            ),
            (
                "[criteria]",
                "[wind]\nmean = [0.0, 4.0, 0.0, 9.0]\n[criteria]",
                "mean",
                "invalid length 4",
            ),
        ] {
            let e = MissionSpec::from_toml_str(&GOOD.replace(from, to), "bad.toml")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("bad.toml") && e.contains(field) && e.contains(word),
                "{to}: {e}"
            );
        }
        // A wrongly typed value: the field is named beside the caret.
        let e = MissionSpec::from_toml_str(
            &GOOD.replace("duration = 20.0", "duration = \"twenty\""),
            "bad.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("field `run.duration`") && e.contains("^"), "{e}");
        // The largest run allowed and an angle just below 90° are read.
        let ok = GOOD
            .replace("duration = 20.0", "duration = 20000.0")
            .replace("beta_amp = 0.4", "beta_amp = 1.5");
        MissionSpec::from_toml_str(&ok, "ok.toml").unwrap();
        let hold = GOOD
            .replace(
                "kind = \"scroll\"",
                "kind = \"hold\"\nalpha = 3.0\nbeta = 0.0",
            )
            .replace("period = 10.0\nbeta_amp = 0.4\n", "");
        let e = MissionSpec::from_toml_str(&hold, "hold.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("path.alpha") && e.contains("π/2"), "{e}");
    }

    #[test]
    fn a_gamma_past_the_wings_dihedral_limits_is_the_specs_error() {
        let dir = std::env::temp_dir().join(format!("mw_gamma_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("g.toml");
        std::fs::write(&f, GOOD.replace("gamma = 0.3", "gamma = 1.55")).unwrap();
        let e = MissionSpec::from_file(&f).unwrap_err().to_string();
        assert!(
            e.contains("vehicle.gamma") && e.contains("dihedral limits"),
            "{e}"
        );
        std::fs::write(&f, GOOD.replace("gamma = 0.3", "gamma = 1.5")).unwrap();
        MissionSpec::from_file(&f).unwrap();
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_folder_skips_toml_files_that_are_not_specs_but_a_named_one_is_read() {
        let dir = std::env::temp_dir().join(format!("mw_collect_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a_spec.toml"), GOOD).unwrap();
        // An aircraft file (no [vehicle], [path] or [run]) and a broken one.
        std::fs::write(
            dir.join("my_uav.toml"),
            "name = \"uav\"\nair_density = 1.2\n",
        )
        .unwrap();
        std::fs::write(dir.join("broken.toml"), "name = \"x\"\n[vehicle\n").unwrap();
        let found = collect_spec_files(std::slice::from_ref(&dir)).unwrap();
        let names: Vec<String> = found
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a_spec.toml", "broken.toml"]);
        let named = collect_spec_files(&[dir.join("my_uav.toml")]).unwrap();
        assert_eq!(named.len(), 1);
        std::fs::remove_dir_all(&dir).ok();
    }

    /// The caret of an unknown field points at the line with the typo,
    /// also in a section read whole first (`[path]`, chosen by `kind`),
    /// where `toml` points at the header.
    #[test]
    fn an_unknown_field_is_shown_at_its_line() {
        // GOOD starts with a newline: `beta_amp` is on line 10.
        let e = MissionSpec::from_toml_str(&GOOD.replace("beta_amp", "beta_anp"), "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 10, column 1"), "{e}");
        assert!(
            e.contains("10 | beta_anp = 0.4") && e.contains("| ^^^^^^^^\n"),
            "{e}"
        );
        assert!(e.contains("unknown field `beta_anp`"), "{e}");
        assert!(!e.contains("| [path]"), "{e}");
        // In a plain section the location was right already, and stays.
        let e = MissionSpec::from_toml_str(&GOOD.replace("gamma", "gama"), "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 5, column 1") && e.contains("5 | gama = 0.3"),
            "{e}"
        );
        // An inline table.
        let text = GOOD
            .replace(
                "[path]\nkind = \"scroll\"\nperiod = 10.0\nbeta_amp = 0.4\n",
                "",
            )
            .replace(
                "name = \"t\"\n",
                "name = \"t\"\npath = { kind = \"scroll\", period = 10.0, beta_anp = 0.4 }\n",
            );
        let e = MissionSpec::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown field `beta_anp`") && e.contains("line 3, column 42"),
            "{e}"
        );
    }

    #[test]
    fn a_missing_spec_says_so_with_its_path() {
        let e = MissionSpec::from_file(Path::new("no/such/spec.toml"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "no/such/spec.toml: no such file or folder");
        let e = collect_spec_files(&[PathBuf::from("no/such/folder")])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "no/such/folder: no such file or folder");
    }
}
