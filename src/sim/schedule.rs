//! Scheduled (open-loop) inputs: keyframes in a small TOML file, joined by
//! quintic "smootherstep" segments so that every channel has a continuous
//! value, rate and acceleration (the multibody equations need the second
//! derivative of every morph angle; a step would be an infinite inertial
//! load).
//!
//! ```toml
//! # t in seconds, angles in radians, thrust in newtons
//! [[keyframe]]
//! t = 2.0
//! elevator = -0.05
//! [[keyframe]]
//! t = 4.0
//! right = { dihedral = 0.3 }
//! both = { incidence = 0.05 }   # sets left and right alike
//! ```
//! Each channel (thrust, elevator, rudder and the six wing angles) has its own
//! keyframes: only the keyframes that name it. Before its first keyframe a
//! channel starts from the base value (the constant or trimmed input at t = 0)
//! and after its last one it holds.

use serde::Deserialize;

use crate::dynamics::{Inputs, WingMorph};

/// Errors reading a schedule.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    /// Unreadable file.
    #[error("cannot read schedule {path}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML or schema error (unknown fields are errors).
    #[error("schedule {path}: {message}")]
    Parse {
        /// File.
        path: String,
        /// Parser message with the field.
        message: String,
    },
    /// A bad value.
    #[error("schedule {path}: keyframe {index}: {problem}")]
    Invalid {
        /// File.
        path: String,
        /// Keyframe index (0-based).
        index: usize,
        /// Problem.
        problem: String,
    },
}

/// Optional wing angles in a keyframe.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WingKeys {
    /// Sweep, rad.
    pub sweep: Option<f64>,
    /// Dihedral, rad.
    pub dihedral: Option<f64>,
    /// Incidence, rad.
    pub incidence: Option<f64>,
}

/// One keyframe as written in the file.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Keyframe {
    /// Time, s.
    pub t: f64,
    /// Thrust, N.
    pub thrust: Option<f64>,
    /// Elevator, rad.
    pub elevator: Option<f64>,
    /// Rudder, rad.
    pub rudder: Option<f64>,
    /// Left wing angles.
    pub left: Option<WingKeys>,
    /// Right wing angles.
    pub right: Option<WingKeys>,
    /// Both wings alike (overridden by `left`/`right` for the same angle).
    pub both: Option<WingKeys>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScheduleFile {
    #[serde(default)]
    keyframe: Vec<Keyframe>,
}

/// One channel: sorted (t, value) knots.
#[derive(Debug, Clone, Default, PartialEq)]
struct Channel {
    knots: Vec<(f64, f64)>,
}

impl Channel {
    /// Value, rate and acceleration at t, starting from `base` at t = 0.
    fn eval(&self, base: f64, t: f64) -> (f64, f64, f64) {
        let mut prev = (0.0, base);
        for &(tk, yk) in &self.knots {
            if t < tk {
                let dt = tk - prev.0;
                if dt <= 0.0 {
                    return (prev.1, 0.0, 0.0);
                }
                let s = ((t - prev.0) / dt).clamp(0.0, 1.0);
                let dy = yk - prev.1;
                let s2 = s * s;
                let s3 = s2 * s;
                let v = prev.1 + dy * s3 * (10.0 - 15.0 * s + 6.0 * s2);
                let r = dy * 30.0 * s2 * (1.0 - s) * (1.0 - s) / dt;
                let a = dy * 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (dt * dt);
                return (v, r, a);
            }
            prev = (tk, yk);
        }
        (prev.1, 0.0, 0.0)
    }
}

/// A smooth input schedule over a base input.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Schedule {
    /// Base inputs (t = 0 values for channels that have keyframes later, and
    /// the constant values of channels that have none).
    pub base: Inputs,
    thrust: Channel,
    elevator: Channel,
    rudder: Channel,
    wings: [[Channel; 3]; 2],
}

impl Schedule {
    /// Constant inputs.
    pub fn constant(base: Inputs) -> Self {
        Self {
            base,
            ..Self::default()
        }
    }

    /// Parse a TOML schedule over `base`; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: &str, base: Inputs) -> Result<Self, ScheduleError> {
        let file: ScheduleFile = toml::from_str(text).map_err(|e| ScheduleError::Parse {
            path: path.into(),
            message: e.to_string(),
        })?;
        let mut s = Self::constant(base);
        let mut last_t = 0.0;
        for (i, k) in file.keyframe.iter().enumerate() {
            let bad = |p: String| ScheduleError::Invalid {
                path: path.into(),
                index: i,
                problem: p,
            };
            if !k.t.is_finite() || k.t < 0.0 {
                return Err(bad(format!("t = {} must be a finite time ≥ 0", k.t)));
            }
            if k.t < last_t {
                return Err(bad(format!(
                    "t = {} is before the previous keyframe ({last_t})",
                    k.t
                )));
            }
            last_t = k.t;
            let push =
                |ch: &mut Channel, v: Option<f64>, name: &str| -> Result<(), ScheduleError> {
                    if let Some(v) = v {
                        if !v.is_finite() {
                            return Err(bad(format!("{name} = {v} is not a finite number")));
                        }
                        // Two values at one time are a step: the segments
                        // are C², a step an infinite inertial load.
                        if let Some(&(tp, vp)) = ch.knots.last() {
                            if tp == k.t && vp != v {
                                return Err(bad(format!(
                                    "{name} = {v} at t = {} after {vp} at the same time is a \
                                     step (the segments are smooth; a step would be an \
                                     infinite inertial load): give it a later time",
                                    k.t
                                )));
                            }
                        }
                        ch.knots.push((k.t, v));
                    }
                    Ok(())
                };
            push(&mut s.thrust, k.thrust, "thrust")?;
            push(&mut s.elevator, k.elevator, "elevator")?;
            push(&mut s.rudder, k.rudder, "rudder")?;
            for (w, side) in [(0usize, &k.left), (1usize, &k.right)] {
                let both = k.both.clone().unwrap_or_default();
                let own = side.clone().unwrap_or_default();
                let wing = if w == 0 { "left" } else { "right" };
                // One channel, one value at one time: a wing's own angle
                // and `both`'s are two (the own one silently won).
                let pick = |a: Option<f64>, b: Option<f64>, angle: &str| match (a, b) {
                    (Some(a), Some(b)) => Err(bad(format!(
                        "t = {}: {wing}.{angle} = {a} and both.{angle} = {b} set the {wing} \
                         {angle} twice at one time: give one",
                        k.t
                    ))),
                    (a, b) => Ok(a.or(b)),
                };
                push(
                    &mut s.wings[w][0],
                    pick(own.sweep, both.sweep, "sweep")?,
                    "sweep",
                )?;
                push(
                    &mut s.wings[w][1],
                    pick(own.dihedral, both.dihedral, "dihedral")?,
                    "dihedral",
                )?;
                push(
                    &mut s.wings[w][2],
                    pick(own.incidence, both.incidence, "incidence")?,
                    "incidence",
                )?;
            }
        }
        Ok(s)
    }

    /// The first value outside `[lo, hi]` per channel (the order of
    /// [`crate::guidance::actuator::CHANNEL_NAMES`]: thrust, elevator,
    /// rudder, left sweep/dihedral/incidence, right …): `(channel, time of
    /// its keyframe or None for the base inputs, value)`.
    pub fn outside(&self, lo: &[f64; 9], hi: &[f64; 9]) -> Option<(usize, Option<f64>, f64)> {
        let base = crate::guidance::actuator::to_channels(&self.base);
        let chans = [
            &self.thrust,
            &self.elevator,
            &self.rudder,
            &self.wings[0][0],
            &self.wings[0][1],
            &self.wings[0][2],
            &self.wings[1][0],
            &self.wings[1][1],
            &self.wings[1][2],
        ];
        let out = |c: usize, v: f64| !(lo[c] - 1e-12..=hi[c] + 1e-12).contains(&v);
        for c in 0..9 {
            if out(c, base[c]) {
                return Some((c, None, base[c]));
            }
            if let Some(&(t, v)) = chans[c].knots.iter().find(|(_, v)| out(c, *v)) {
                return Some((c, Some(t), v));
            }
        }
        None
    }

    /// Read a TOML schedule file.
    pub fn from_file(path: &std::path::Path, base: Inputs) -> Result<Self, ScheduleError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScheduleError::Io {
            path: p.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &p, base)
    }

    /// The inputs (with morph rates and accelerations) at time t.
    pub fn inputs_at(&self, t: f64) -> Inputs {
        let b = &self.base;
        let mut u = *b;
        u.thrust = self.thrust.eval(b.thrust, t).0;
        u.elevator = self.elevator.eval(b.elevator, t).0;
        u.rudder = self.rudder.eval(b.rudder, t).0;
        for (w, base) in [(0usize, &b.left), (1usize, &b.right)] {
            let mut m = WingMorph::default();
            for a in 0..3 {
                let (v, r, acc) = self.wings[w][a].eval(base.angles[a], t);
                m.angles[a] = v;
                m.rates[a] = r + if self.wings[w][a].knots.is_empty() {
                    base.rates[a]
                } else {
                    0.0
                };
                m.accels[a] = acc
                    + if self.wings[w][a].knots.is_empty() {
                        base.accels[a]
                    } else {
                        0.0
                    };
            }
            if w == 0 {
                u.left = m;
            } else {
                u.right = m;
            }
        }
        u
    }

    /// Time of the last keyframe (0 if none).
    pub fn last_keyframe(&self) -> f64 {
        let mut t: f64 = 0.0;
        for ch in [&self.thrust, &self.elevator, &self.rudder]
            .into_iter()
            .chain(self.wings.iter().flatten())
        {
            if let Some(&(tk, _)) = ch.knots.last() {
                t = t.max(tk);
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
[[keyframe]]
t = 1.0
elevator = -0.1
[[keyframe]]
t = 3.0
right = { dihedral = 0.4 }
left = { dihedral = 0.2 }
both = { incidence = 0.1 }
"#;

    #[test]
    fn smooth_and_hits_the_knots() {
        let s = Schedule::from_toml_str(TEXT, "t.toml", Inputs::default()).unwrap();
        assert_eq!(s.inputs_at(0.0).elevator, 0.0);
        assert!((s.inputs_at(1.0).elevator + 0.1).abs() < 1e-15);
        assert!((s.inputs_at(5.0).elevator + 0.1).abs() < 1e-15);
        let u = s.inputs_at(3.0);
        assert!((u.right.angles[1] - 0.4).abs() < 1e-15);
        assert!((u.left.angles[1] - 0.2).abs() < 1e-15);
        assert!((u.left.angles[2] - 0.1).abs() < 1e-15);
        // Rates and accelerations are the derivatives of the values.
        let h = 1e-6;
        for &t in &[0.3, 1.7, 2.2, 2.9] {
            let (a, b, c) = (s.inputs_at(t - h), s.inputs_at(t), s.inputs_at(t + h));
            let rate = (c.right.angles[1] - a.right.angles[1]) / (2.0 * h);
            assert!((rate - b.right.rates[1]).abs() < 1e-6);
            let acc = (c.right.rates[1] - a.right.rates[1]) / (2.0 * h);
            assert!((acc - b.right.accels[1]).abs() < 1e-5);
        }
        assert_eq!(s.last_keyframe(), 3.0);
    }

    #[test]
    fn errors_name_the_file_and_field() {
        let e = Schedule::from_toml_str(
            "[[keyframe]]\nt = 1\nelevatr = 0.1\n",
            "s.toml",
            Inputs::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("s.toml") && e.contains("elevatr"), "{e}");
        let e = Schedule::from_toml_str(
            "[[keyframe]]\nt = 2\n[[keyframe]]\nt = 1\n",
            "s.toml",
            Inputs::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("keyframe 1"), "{e}");
        let e = Schedule::from_toml_str(
            "[[keyframe]]\nt = 1\nthrust = nan\n",
            "s.toml",
            Inputs::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("thrust"), "{e}");
    }

    #[test]
    fn a_wing_angle_and_both_at_one_keyframe_are_refused() {
        let e = Schedule::from_toml_str(
            "[[keyframe]]\nt = 1.5\nboth = { dihedral = 0.3 }\nright = { dihedral = 0.2 }\n",
            "s.toml",
            Inputs::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("s.toml")
                && e.contains("t = 1.5")
                && e.contains("right.dihedral = 0.2")
                && e.contains("both.dihedral = 0.3")
                && e.contains("twice"),
            "{e}"
        );
    }
}
