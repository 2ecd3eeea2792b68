//! A map as CSV and as plots.

use super::*;
use crate::trim::Control;

impl TrimSpaceMap {
    /// Every point as CSV (header line first).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "alpha_rad,beta_rad,feasible,limiting_control,residual_norm,iterations,thrust_n,\
elevator_rad,rudder_rad,incidence_sym_rad,incidence_asym_rad,morph_rad,left_sweep_rad,\
left_dihedral_rad,left_incidence_rad,right_sweep_rad,right_dihedral_rad,right_incidence_rad,\
active_wing,status,branch,path_rad,speed_offset_mps,turn_rad_s\n",
        );
        for p in &self.points {
            let lim = p.limiting_control.map_or("", Limit::name);
            s.push_str(&format!(
                "{},{},{},{},{:e},{},",
                p.alpha, p.beta, p.feasible, lim, p.residual_norm, p.iterations
            ));
            match &p.controls {
                Some(c) => {
                    let (l, r) = c.wing_angles();
                    // The control values, not a held control's slot (its
                    // freedom has its own column, below).
                    let u = c.inputs();
                    let mut v = c.values();
                    v[0] = u.thrust;
                    v[1] = u.elevator;
                    v[2] = u.rudder;
                    for v in v.iter().chain(&l).chain(&r) {
                        s.push_str(&format!("{v},"));
                    }
                    s.push_str(c.active.name());
                    s.push(',');
                }
                None => s.push_str(",,,,,,,,,,,,,"),
            }
            s.push_str(p.status.name());
            s.push(',');
            if let Some(b) = p.branch {
                s.push_str(&b.to_string());
            }
            // The held controls' freedoms (`trim::HeldSurfaces`), 0 when
            // nothing is held.
            match &p.controls {
                Some(c) => s.push_str(&format!(",{},{},{}", c.path, c.speed_offset, c.turn)),
                None => s.push_str(",,,"),
            }
            s.push('\n');
        }
        s
    }

    fn describe(&self) -> String {
        let c = &self.spec.config;
        let side = c.side.name();
        let dof = match c.dof {
            MorphDof::Dihedral => "dihedral",
            MorphDof::Sweep => "sweep",
        };
        format!(
            "U = {} m/s, Γ = {} rad, {side} constraint, {dof} control",
            self.spec.speed, c.gamma
        )
    }

    /// Heatmaps over (β, α) in degrees like the paper's Fig. 5 — elevator,
    /// rudder, morph DOF, thrust, asymmetric and symmetric incidence, with
    /// infeasible cells grey — and a category map of the limiting control.
    /// Returns the files written (`trim_space_*.svg` in `dir`).
    pub fn write_plots(&self, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
        std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let (na, nb) = self.shape();
        let xs: Vec<f64> = self.spec.betas.iter().map(|b| b.to_degrees()).collect();
        let ys: Vec<f64> = self.spec.alphas.iter().map(|a| a.to_degrees()).collect();
        let desc = self.describe();
        let morph = match self.spec.config.dof {
            MorphDof::Dihedral => "active-wing dihedral",
            MorphDof::Sweep => "active-wing sweep",
        };
        // One heat map per two-angle control: (control, what, colour bar).
        let fields: [(Control, &str, &str); 6] = [
            (Control::Elevator, "elevator", "elevator (deg)"),
            (Control::Rudder, "rudder", "rudder (deg)"),
            (Control::Morph, morph, "morph angle (deg)"),
            (Control::Thrust, "thrust", "thrust (N)"),
            (
                Control::IncidenceAsym,
                "asymmetric incidence",
                "asymmetric incidence (deg)",
            ),
            (
                Control::IncidenceSym,
                "symmetric incidence",
                "symmetric incidence (deg)",
            ),
        ];
        let mut written = Vec::new();
        let held = self.spec.config.held;
        for (control, what, bar) in fields {
            // A held control's map shows the freedom its slot solves for
            // (`trim::HeldSurfaces`), in a file of that name.
            let (what, bar, file) = match (control, held.get(control).is_some()) {
                (Control::Thrust, true) => ("path angle (thrust held)", "path angle (deg)", "path"),
                (Control::Elevator, true) => (
                    "airspeed offset (elevator held)",
                    "airspeed offset (m/s)",
                    "speed_offset",
                ),
                (Control::Rudder, true) => ("turn rate (rudder held)", "turn rate (deg/s)", "turn"),
                _ => (what, bar, control.name()),
            };
            // Thrust and the airspeed offset are shown in N and m/s, the
            // angles and the turn rate in degrees.
            let f = |c: &Controls| match control {
                Control::Thrust if held.thrust.is_none() => c.thrust,
                Control::Elevator if held.elevator.is_some() => c.speed_offset,
                _ => c.get(control).to_degrees(),
            };
            let values: Vec<Vec<Option<f64>>> = (0..na)
                .map(|ia| {
                    (0..nb)
                        .map(|ib| self.at(ia, ib).controls.map(|c| f(&c)))
                        .collect()
                })
                .collect();
            let path = dir.join(format!("trim_space_{file}.svg"));
            plot::write_heatmap(
                &path,
                &format!("Trim space: {what} ({desc})"),
                "sideslip β (deg)",
                "angle of attack α (deg)",
                &xs,
                &ys,
                &values,
                bar,
            )?;
            written.push(path);
        }
        // Limiting control: feasible (origin branch, other branch) first,
        // then the labels found.
        let label = |p: &MapPoint| match (p.feasible, p.branch) {
            (true, Some(0)) | (true, None) => "feasible",
            (true, Some(_)) => "feasible (other branch)",
            _ => p.limit_label(),
        };
        let mut names: Vec<&'static str> = vec!["feasible"];
        for p in &self.points {
            let l = label(p);
            if p.status != PointStatus::Invalid && !names.contains(&l) {
                names.push(l);
            }
        }
        let cats: Vec<Vec<Option<usize>>> = (0..na)
            .map(|ia| {
                (0..nb)
                    .map(|ib| {
                        let p = self.at(ia, ib);
                        if p.status == PointStatus::Invalid {
                            None
                        } else {
                            names.iter().position(|&n| n == label(p))
                        }
                    })
                    .collect()
            })
            .collect();
        let path = dir.join("trim_space_limiting_control.svg");
        plot::write_category_map(
            &path,
            &format!("Trim space: limiting control ({desc})"),
            "sideslip β (deg)",
            "angle of attack α (deg)",
            &xs,
            &ys,
            &cats,
            &names,
        )?;
        written.push(path);
        Ok(written)
    }
}
