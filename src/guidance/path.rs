//! Target paths in (α, β, roll) for QNPAS maneuvers (Pons & Cirak §6–7).
//!
//! - [`TargetPath::Scroll`]: Eq. 9, `α = r(t)(α̂ cos(2πt/T) + α_cp)`,
//!   `β = r(t)(β̂ sin(2πt/T) + β_cp)` with the ramp
//!   `r = ½(1 − cos(2πt/T))` for `t ≤ T/2`, 1 after. A pitch-axis scroll is
//!   the special case β̂ = β_cp = 0, a yaw-axis scroll α̂ = α_cp = 0.
//! - [`TargetPath::Rectangle`]: §7.2, the rectangle with left/right β bounds
//!   (l, r) and upper/lower α bounds (u, b), traversed at constant speed in
//!   the (β, α) plane once per period T after an initialization leg from
//!   (0, 0) to (α, β) = (u, 0) lasting `init_time`. Starting from the middle
//!   of the top edge it goes towards r, down, across to l, up, and back.
//! - [`TargetPath::Hold`] and [`TargetPath::Step`]: constant targets, a step
//!   at a time (smoothed over `ramp` seconds with a C² quintic).
//! - [`TargetPath::Waypoints`]: piecewise-linear (t, α, β) waypoints.
//!
//! All angles in radians; the roll target is `roll` (default 0) throughout.

use serde::{Deserialize, Serialize};

/// One (t, α, β) waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// Time, s.
    pub t: f64,
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Sideslip, rad.
    pub beta: f64,
}

/// A target path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TargetPath {
    /// The scroll of Eq. 9.
    Scroll {
        /// Period T, s.
        period: f64,
        /// α amplitude α̂, rad.
        #[serde(default)]
        alpha_amp: f64,
        /// β amplitude β̂, rad.
        #[serde(default)]
        beta_amp: f64,
        /// α centre point α_cp, rad.
        #[serde(default)]
        alpha_cp: f64,
        /// β centre point β_cp, rad.
        #[serde(default)]
        beta_cp: f64,
    },
    /// The rectangle of §7.2.
    Rectangle {
        /// Period of one lap, s.
        period: f64,
        /// Left bound (β, negative), rad.
        left: f64,
        /// Right bound (β, positive), rad.
        right: f64,
        /// Upper bound (α), rad.
        upper: f64,
        /// Lower bound (α), rad.
        lower: f64,
        /// Duration of the initialization leg (0,0) → (u, 0), s.
        init_time: f64,
    },
    /// Hold one target.
    Hold {
        /// α, rad.
        alpha: f64,
        /// β, rad.
        beta: f64,
    },
    /// A step from one target to another.
    Step {
        /// Initial α, rad.
        #[serde(default)]
        alpha0: f64,
        /// Initial β, rad.
        #[serde(default)]
        beta0: f64,
        /// Final α, rad.
        alpha1: f64,
        /// Final β, rad.
        beta1: f64,
        /// Step time, s.
        at: f64,
        /// Smoothing (C² quintic) duration, s (≥ 0).
        #[serde(default)]
        ramp: f64,
    },
    /// Piecewise-linear waypoints (held before the first and after the last).
    Waypoints {
        /// The waypoints, in increasing time.
        points: Vec<Waypoint>,
    },
}

/// The ramp r(t) of Eq. 9.
pub fn scroll_ramp(t: f64, period: f64) -> f64 {
    if t <= 0.0 {
        0.0
    } else if t <= 0.5 * period {
        0.5 * (1.0 - (std::f64::consts::TAU * t / period).cos())
    } else {
        1.0
    }
}

fn smootherstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

impl TargetPath {
    /// Check the parameters; the message names the parameter.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(format!("{name} = {v} is not a finite number"))
            }
        };
        // Every angle the path reaches is one the trim can take: below
        // π/2 in magnitude (the trim refuses the rest, and a mission found
        // out only at its first tick there).
        let angle = |name: &str, v: f64| {
            finite(name, v)?;
            if v.abs() < std::f64::consts::FRAC_PI_2 {
                Ok(())
            } else {
                Err(format!(
                    "{name} = {v} rad: the target's |angle| must be below π/2 (90°)"
                ))
            }
        };
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} = {v} must be > 0"))
            }
        };
        match self {
            TargetPath::Scroll {
                period,
                alpha_amp,
                beta_amp,
                alpha_cp,
                beta_cp,
            } => {
                positive("period", *period)?;
                finite("alpha_amp", *alpha_amp)?;
                finite("beta_amp", *beta_amp)?;
                finite("alpha_cp", *alpha_cp)?;
                finite("beta_cp", *beta_cp)?;
                for (n, amp, cp) in [
                    ("alpha_amp", alpha_amp, alpha_cp),
                    ("beta_amp", beta_amp, beta_cp),
                ] {
                    if amp.abs() + cp.abs() >= std::f64::consts::FRAC_PI_2 {
                        return Err(format!(
                            "{n} = {amp} rad: with its centre {cp} the scroll reaches {:.4} rad; the target's |angle| must stay below π/2 (90°)",
                            amp.abs() + cp.abs()
                        ));
                    }
                }
                Ok(())
            }
            TargetPath::Rectangle {
                period,
                left,
                right,
                upper,
                lower,
                init_time,
            } => {
                positive("period", *period)?;
                angle("left", *left)?;
                angle("right", *right)?;
                angle("upper", *upper)?;
                angle("lower", *lower)?;
                if !(init_time.is_finite() && *init_time >= 0.0) {
                    return Err(format!("init_time = {init_time} must be ≥ 0"));
                }
                if left >= right {
                    return Err(format!("left ({left}) must be < right ({right})"));
                }
                if lower >= upper {
                    return Err(format!("lower ({lower}) must be < upper ({upper})"));
                }
                if !(*left <= 0.0 && *right >= 0.0) {
                    return Err("the rectangle must straddle β = 0 (left ≤ 0 ≤ right)".into());
                }
                Ok(())
            }
            TargetPath::Hold { alpha, beta } => {
                angle("alpha", *alpha)?;
                angle("beta", *beta)
            }
            TargetPath::Step {
                alpha0,
                beta0,
                alpha1,
                beta1,
                at,
                ramp,
            } => {
                for (n, v) in [
                    ("alpha0", alpha0),
                    ("beta0", beta0),
                    ("alpha1", alpha1),
                    ("beta1", beta1),
                ] {
                    angle(n, *v)?;
                }
                finite("at", *at)?;
                if !(ramp.is_finite() && *ramp >= 0.0) {
                    return Err(format!("ramp = {ramp} must be ≥ 0"));
                }
                Ok(())
            }
            TargetPath::Waypoints { points } => {
                if points.is_empty() {
                    return Err("points must have at least one waypoint".into());
                }
                for (i, p) in points.iter().enumerate() {
                    finite(&format!("points[{i}].t"), p.t)?;
                    angle(&format!("points[{i}].alpha"), p.alpha)?;
                    angle(&format!("points[{i}].beta"), p.beta)?;
                    if i > 0 && p.t <= points[i - 1].t {
                        return Err(format!(
                            "points[{i}].t = {} must be after points[{}].t",
                            p.t,
                            i - 1
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// Target (α, β) at time t.
    pub fn at(&self, t: f64) -> (f64, f64) {
        match *self {
            TargetPath::Scroll {
                period,
                alpha_amp,
                beta_amp,
                alpha_cp,
                beta_cp,
            } => {
                let r = scroll_ramp(t, period);
                let ph = std::f64::consts::TAU * t / period;
                (
                    r * (alpha_amp * ph.cos() + alpha_cp),
                    r * (beta_amp * ph.sin() + beta_cp),
                )
            }
            TargetPath::Rectangle {
                period,
                left,
                right,
                upper,
                lower,
                init_time,
            } => {
                if t < init_time {
                    let s = if init_time > 0.0 { t / init_time } else { 1.0 };
                    return (s * upper, 0.0);
                }
                // Perimeter in the (β, α) plane, from (0, u) clockwise: → r, ↓ b, ← l, ↑ u, → 0.
                let w = right - left;
                let h = upper - lower;
                let legs = [right, h, w, h, -left];
                let perim: f64 = legs.iter().sum();
                let mut d = ((t - init_time) / period).fract() * perim;
                let corners = [
                    (0.0, upper),
                    (right, upper),
                    (right, lower),
                    (left, lower),
                    (left, upper),
                    (0.0, upper),
                ];
                for (k, len) in legs.iter().enumerate() {
                    if d <= *len || k == legs.len() - 1 {
                        let s = if *len > 0.0 {
                            (d / len).clamp(0.0, 1.0)
                        } else {
                            1.0
                        };
                        let (b0, a0) = corners[k];
                        let (b1, a1) = corners[k + 1];
                        return (a0 + s * (a1 - a0), b0 + s * (b1 - b0));
                    }
                    d -= len;
                }
                (upper, 0.0)
            }
            TargetPath::Hold { alpha, beta } => (alpha, beta),
            TargetPath::Step {
                alpha0,
                beta0,
                alpha1,
                beta1,
                at,
                ramp,
            } => {
                let s = if ramp > 0.0 {
                    smootherstep((t - at) / ramp)
                } else if t >= at {
                    1.0
                } else {
                    0.0
                };
                (alpha0 + s * (alpha1 - alpha0), beta0 + s * (beta1 - beta0))
            }
            TargetPath::Waypoints { ref points } => {
                let first = points[0];
                if t <= first.t {
                    return (first.alpha, first.beta);
                }
                for w in points.windows(2) {
                    if t <= w[1].t {
                        let s = (t - w[0].t) / (w[1].t - w[0].t);
                        return (
                            w[0].alpha + s * (w[1].alpha - w[0].alpha),
                            w[0].beta + s * (w[1].beta - w[0].beta),
                        );
                    }
                }
                let last = points[points.len() - 1];
                (last.alpha, last.beta)
            }
        }
    }

    /// The path's characteristic period, s (for spectra: the target forcing
    /// frequency), if it has one.
    pub fn period(&self) -> Option<f64> {
        match self {
            TargetPath::Scroll { period, .. } | TargetPath::Rectangle { period, .. } => {
                Some(*period)
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scroll matches Eq. 9 evaluated independently.
    #[test]
    fn scroll_is_equation_nine() {
        let (t_p, aa, ba, acp, bcp) = (10.0, 0.2, 0.4, 0.2, 0.1);
        let p = TargetPath::Scroll {
            period: t_p,
            alpha_amp: aa,
            beta_amp: ba,
            alpha_cp: acp,
            beta_cp: bcp,
        };
        for k in 0..=300 {
            let t = k as f64 * 0.1;
            let r = if t <= t_p / 2.0 {
                0.5 * (1.0 - (2.0 * std::f64::consts::PI * t / t_p).cos())
            } else {
                1.0
            };
            let a = r * (aa * (2.0 * std::f64::consts::PI * t / t_p).cos() + acp);
            let b = r * (ba * (2.0 * std::f64::consts::PI * t / t_p).sin() + bcp);
            let (ga, gb) = p.at(t);
            assert!((ga - a).abs() < 1e-15 && (gb - b).abs() < 1e-15, "t = {t}");
        }
        // The ramp is continuous and reaches 1 at T/2 with zero slope.
        assert_eq!(scroll_ramp(0.0, t_p), 0.0);
        assert!((scroll_ramp(5.0, t_p) - 1.0).abs() < 1e-15);
        assert!((scroll_ramp(4.999, t_p) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn rectangle_visits_its_corners_in_order() {
        let p = TargetPath::Rectangle {
            period: 40.0,
            left: -0.3,
            right: 0.3,
            upper: 0.3,
            lower: -0.1,
            init_time: 5.0,
        };
        p.validate().unwrap();
        assert_eq!(p.at(0.0), (0.0, 0.0));
        let (a, b) = p.at(5.0);
        assert!((a - 0.3).abs() < 1e-12 && b.abs() < 1e-12);
        // Perimeter 0.3 + 0.4 + 0.6 + 0.4 + 0.3 = 2.0 → 20 s per unit.
        let (a, b) = p.at(5.0 + 40.0 * 0.15); // top-right corner
        assert!((a - 0.3).abs() < 1e-12 && (b - 0.3).abs() < 1e-12);
        let (a, b) = p.at(5.0 + 40.0 * 0.35); // bottom-right
        assert!((a + 0.1).abs() < 1e-12 && (b - 0.3).abs() < 1e-12);
        let (a, b) = p.at(5.0 + 40.0 * 0.65); // bottom-left
        assert!((a + 0.1).abs() < 1e-12 && (b + 0.3).abs() < 1e-12);
        let (a, b) = p.at(5.0 + 40.0); // back to the start
        assert!((a - 0.3).abs() < 1e-9 && b.abs() < 1e-9);
    }

    #[test]
    fn waypoints_and_steps() {
        let p = TargetPath::Waypoints {
            points: vec![
                Waypoint {
                    t: 1.0,
                    alpha: 0.0,
                    beta: 0.0,
                },
                Waypoint {
                    t: 3.0,
                    alpha: 0.2,
                    beta: -0.1,
                },
            ],
        };
        assert_eq!(p.at(0.0), (0.0, 0.0));
        let (a, b) = p.at(2.0);
        assert!((a - 0.1).abs() < 1e-15 && (b + 0.05).abs() < 1e-15);
        assert_eq!(p.at(9.0), (0.2, -0.1));
        let s = TargetPath::Step {
            alpha0: 0.0,
            beta0: 0.0,
            alpha1: 0.1,
            beta1: 0.0,
            at: 2.0,
            ramp: 1.0,
        };
        assert_eq!(s.at(1.9).0, 0.0);
        assert!((s.at(2.5).0 - 0.05).abs() < 1e-15);
        assert_eq!(s.at(3.1).0, 0.1);
        let bad = TargetPath::Waypoints {
            points: vec![
                Waypoint {
                    t: 1.0,
                    alpha: 0.0,
                    beta: 0.0,
                },
                Waypoint {
                    t: 1.0,
                    alpha: 0.1,
                    beta: 0.0,
                },
            ],
        };
        assert!(bad.validate().unwrap_err().contains("points[1].t"));
    }
}
