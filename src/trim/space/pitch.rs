//! The pitch-plane map: one α axis at β = 0, every branch.

use super::*;

/// One α of the pitch-plane map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchPoint {
    /// Angle of attack, rad.
    pub alpha: f64,
    /// Trimmed within the control limits.
    pub feasible: bool,
    /// Detailed status.
    pub status: PointStatus,
    /// Thrust, elevator, symmetric incidence (feasible points only).
    pub controls: Option<Controls>,
    /// The control at its limit (`Limited` points only).
    pub limiting_control: Option<Limit>,
    /// ‖residual‖₂.
    pub residual_norm: f64,
    /// Newton iterations (0 when not reported).
    pub iterations: usize,
}

/// The pitch-plane trim space (Fig. 4).
#[derive(Debug, Clone, PartialEq)]
pub struct PitchPlaneMap {
    /// Airspeed, m/s.
    pub speed: f64,
    /// Symmetric dihedral of both wings, rad.
    pub gamma: f64,
    /// Points in ascending α.
    pub points: Vec<PitchPoint>,
    /// Limits of thrust, elevator and symmetric incidence.
    pub limits: [(&'static str, f64, f64); 3],
}

/// Summary of a pitch-plane map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PitchPlaneExtents {
    /// Airspeed, m/s.
    pub speed: f64,
    /// Dihedral, rad.
    pub gamma: f64,
    /// Largest α reached by continuation from α = 0 without a gap, rad.
    pub alpha_max: Option<f64>,
    /// Smallest such α, rad.
    pub alpha_min: Option<f64>,
    /// What stops the space above `alpha_max` (a control or `no_trim`).
    pub upper_limit: Option<String>,
    /// What stops it below `alpha_min`.
    pub lower_limit: Option<String>,
}

/// Map the pitch-plane trim space over `alphas` at `speed` with both wings
/// at dihedral `gamma`: continuation outward from level trim at α = 0 (grid
/// gaps larger than `settings.max_step` are sub-stepped); past the edge the
/// remaining points are tried from the last feasible solution.
pub fn map_pitch_plane(
    model: &Model,
    speed: f64,
    alphas: &[f64],
    gamma: f64,
    settings: &MapSettings,
) -> Result<PitchPlaneMap, TrimError> {
    let alphas = sorted_axis(alphas, "alphas")?;
    let level = level_trim(model, speed, gamma, &settings.newton)?;
    let cold = settings.cold(5);
    let up: Vec<usize> = (0..alphas.len()).filter(|&i| alphas[i] >= 0.0).collect();
    let down: Vec<usize> = (0..alphas.len())
        .rev()
        .filter(|&i| alphas[i] < 0.0)
        .collect();
    let mut points: Vec<Option<PitchPoint>> = vec![None; alphas.len()];
    for dir in [up, down] {
        let mut last = level;
        let mut last_ok = true;
        for i in dir {
            let a = alphas[i];
            let r = if last_ok {
                continue_pitch_plane(model, &last, a, &cold).and_then(|o| o.into_result())
            } else {
                trim_pitch_plane(
                    model,
                    speed,
                    a,
                    gamma,
                    Some(&last.controls),
                    &settings.newton,
                )
            };
            let m = MapPoint::from_result(a, 0.0, &r);
            if let Ok(p) = r {
                last = p;
                last_ok = true;
            } else {
                last_ok = false;
            }
            points[i] = Some(PitchPoint {
                alpha: a,
                feasible: m.feasible,
                status: m.status,
                controls: m.controls,
                limiting_control: m.limiting_control,
                residual_norm: m.residual_norm,
                iterations: m.iterations,
            });
        }
    }
    let l = control_limits(model, &MorphConfig::default(), 25.0);
    Ok(PitchPlaneMap {
        speed,
        gamma,
        points: points.into_iter().map(|p| p.expect("every α")).collect(),
        limits: [l[0], l[1], l[3]],
    })
}

impl PitchPlaneMap {
    /// The contiguous feasible range around α = 0 and what ends it.
    pub fn extents(&self) -> PitchPlaneExtents {
        let n = self.points.len();
        let i0 = nearest_index(
            &self.points.iter().map(|p| p.alpha).collect::<Vec<_>>(),
            0.0,
        );
        let label = |p: &PitchPoint| match p.status {
            PointStatus::Limited => p
                .limiting_control
                .map_or("limited", Limit::name)
                .to_string(),
            s => s.name().to_string(),
        };
        let (mut alpha_max, mut alpha_min, mut upper, mut lower) = (None, None, None, None);
        if n > 0 && self.points[i0].feasible {
            let mut i = i0;
            while i + 1 < n && self.points[i + 1].feasible {
                i += 1;
            }
            alpha_max = Some(self.points[i].alpha);
            upper = self.points.get(i + 1).map(label);
            let mut k = i0;
            while k > 0 && self.points[k - 1].feasible {
                k -= 1;
            }
            alpha_min = Some(self.points[k].alpha);
            lower = if k > 0 {
                Some(label(&self.points[k - 1]))
            } else {
                None
            };
        }
        PitchPlaneExtents {
            speed: self.speed,
            gamma: self.gamma,
            alpha_max,
            alpha_min,
            upper_limit: upper,
            lower_limit: lower,
        }
    }

    /// Every point as CSV (header line first).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "alpha_rad,feasible,limiting_control,residual_norm,iterations,thrust_n,elevator_rad,incidence_sym_rad,status\n",
        );
        for p in &self.points {
            s.push_str(&format!(
                "{},{},{},{:e},{},",
                p.alpha,
                p.feasible,
                p.limiting_control.map_or("", Limit::name),
                p.residual_norm,
                p.iterations
            ));
            match &p.controls {
                Some(c) => s.push_str(&format!("{},{},{},", c.thrust, c.elevator, c.incidence_sym)),
                None => s.push_str(",,,"),
            }
            s.push_str(p.status.name());
            s.push('\n');
        }
        s
    }

    /// Fig. 4: thrust, symmetric incidence and elevator against α (deg),
    /// with the control limits as dashed lines; infeasible α break the lines.
    pub fn write_plot(&self, path: &Path) -> Result<(), PlotError> {
        let x: Vec<f64> = self.points.iter().map(|p| p.alpha.to_degrees()).collect();
        let y = |f: fn(&Controls) -> f64| -> Vec<f64> {
            self.points
                .iter()
                .map(|p| p.controls.map_or(f64::NAN, |c| f(&c)))
                .collect()
        };
        let lim = |k: usize, scale: f64| {
            let (_, lo, hi) = self.limits[k];
            vec![
                RefLine::new(lo * scale, "limit"),
                RefLine::new(hi * scale, "limit"),
            ]
        };
        let deg = 180.0 / std::f64::consts::PI;
        let panels = [
            Panel {
                h_lines: lim(0, 1.0),
                ..Panel::new("thrust", "angle of attack α (deg)", "thrust (N)")
                    .with_series(Series::new("thrust", x.clone(), y(|c| c.thrust)))
            },
            Panel {
                h_lines: lim(2, deg),
                ..Panel::new(
                    "symmetric wing incidence",
                    "angle of attack α (deg)",
                    "incidence (deg)",
                )
                .with_series(Series::new(
                    "incidence",
                    x.clone(),
                    y(|c| c.incidence_sym.to_degrees()),
                ))
            },
            Panel {
                h_lines: lim(1, deg),
                ..Panel::new("elevator", "angle of attack α (deg)", "elevator (deg)").with_series(
                    Series::new("elevator", x.clone(), y(|c| c.elevator.to_degrees())),
                )
            },
        ];
        plot::write_panels(
            path,
            &format!(
                "Pitch-plane trim space, U = {} m/s, Γ = {} rad",
                self.speed, self.gamma
            ),
            &panels,
            3,
        )
    }
}
