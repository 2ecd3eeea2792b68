//! `morphwing aircraft show|dump`: the aircraft, its mass properties and sections.

use crate::*;

#[derive(Subcommand)]
pub(crate) enum AircraftCmd {
    /// Print the definition (TOML) and its mass properties, neutral point and
    /// static margin.
    #[command(after_help = EX_AIRCRAFT_SHOW, verbatim_doc_comment)]
    Show {
        #[command(flatten)]
        aircraft: AircraftArg,
        /// Also write the TOML to this file, to edit and pass back with --aircraft.
        #[arg(long, value_name = "FILE")]
        write: Option<PathBuf>,
        /// Airspeed for the neutral point, m/s.
        #[arg(long, default_value_t = 25.0, allow_hyphen_values = true)]
        speed: f64,
        /// Also write the elevator's section data into this folder:
        /// sections.csv and sections.svg (cl, cd, cm over α at δ −30…30°:
        /// the fused table, XFOIL's points, the thin-airfoil flap model).
        #[arg(long, value_name = "DIR")]
        sections: Option<PathBuf>,
    },
}

/// The static margin the aircraft flies with at the level-flight trim of
/// `alpha` (pitch plane, Γ 0; the trim's elevator and incidence held),
/// with that trim.
pub(crate) fn level_trim_margin(
    model: &Model,
    speed: f64,
    alpha: f64,
) -> Result<(morphwing::dynamics::StaticMargin, trim::TrimPoint), TrimError> {
    let cs = trim::cold::ColdSettings::default();
    let tp = trim::cold::solve_cold_pitch_plane(model, speed, alpha, 0.0, &cs)?;
    Ok((
        model.static_margin_at(speed, alpha, &tp.controls.inputs()),
        tp,
    ))
}

pub(crate) fn aircraft_show(ac: &Aircraft, write: Option<&Path>, speed: f64) -> Result<i32> {
    if !(speed.is_finite() && speed > 0.0) {
        bail!("--speed must be an airspeed > 0 m/s, got {speed}");
    }
    let toml = ac.to_toml();
    println!("{toml}");
    let model = Model::new(ac)?;
    let mp = ac.mass_properties([0.0; 3], [0.0; 3]);
    let sm = model.static_margin(speed);
    let i = mp.inertia_cg_b;
    println!("# --- mass properties (wings at zero morph) ---");
    println!("# total mass      {:.3} kg", mp.mass);
    println!(
        "# centre of mass  x {:.4} m, y {:.4} m, z {:.4} m (from S, body axes)",
        mp.cg_b.x, mp.cg_b.y, mp.cg_b.z
    );
    println!(
        "# inertia about CG [kg m²]: Ixx {:.4}  Iyy {:.4}  Izz {:.4}  Ixz {:.4}",
        i[(0, 0)],
        i[(1, 1)],
        i[(2, 2)],
        i[(0, 2)]
    );
    println!(
        "# neutral point   x {:.4} m at {speed} m/s",
        sm.neutral_point_x
    );
    println!(
        "# static margin   {:.1} % of the wing chord ({:.3} m) at zero morph and zero elevator",
        100.0 * sm.margin,
        sm.chord
    );
    // The margin the aircraft flies with: at trims of the level-flight
    // branch, with their elevator and incidence.
    println!("# static margin at the level-flight trims ({speed} m/s, pitch plane, Γ 0; the trim's elevator and incidence held):");
    for alpha in [-0.1, 0.0, 0.1, 0.15, 0.2, 0.25] {
        match level_trim_margin(&model, speed, alpha) {
            Ok((m, tp)) => {
                println!(
                    "#   α {alpha:+.2} rad: {:+6.1} %  (elevator {:+.3} rad, incidence {:+.3} rad, neutral point x {:.4} m)",
                    100.0 * m.margin,
                    tp.controls.elevator,
                    tp.controls.incidence_sym,
                    m.neutral_point_x
                );
            }
            Err(e) => println!("#   α {alpha:+.2} rad: no trim ({e})"),
        }
    }
    if let Some(p) = write {
        std::fs::write(p, &toml).with_context(|| format!("writing {}", p.display()))?;
        eprintln!("wrote {}", p.display());
    }
    Ok(0)
}

/// `aircraft show --sections DIR`: the elevator's section coefficients over
/// α ∈ [−30°, 30°] at δ = −30, −20, −10, 0, 10, 20, 30°, from the fused
/// table, the thin-airfoil flap model and XFOIL's own points (δ ≥ 0 as
/// computed, δ < 0 their mirror image): the surface's `polars` file, else
/// the compiled-in polars.
pub(crate) fn write_sections(ac: &Aircraft, dir: &Path) -> Result<()> {
    use morphwing::aero::{FlapModel, FusedFlapTable, SectionTable, XfoilPolars};
    let tail = ac
        .stabilizers
        .iter()
        .find(|s| s.control.is_some())
        .context("--sections: the aircraft has no flapped surface")?;
    let cs = tail.control.as_ref().context("--sections: no control")?;
    let table = SectionTable::by_name(&tail.airfoil)?;
    let thin = FlapModel::new(&cs.flap);
    let polars = match &cs.polars {
        Some(f) => XfoilPolars::from_file(f)?,
        None => XfoilPolars::naca0012_flap40()?,
    };
    let fused = FusedFlapTable::build(&polars, &table, &thin)
        .with_context(|| format!("--sections: surface `{}`", tail.name))?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let deltas = [-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0];
    let alphas: Vec<f64> = (0..=240).map(|k| -30.0 + 0.25 * k as f64).collect();
    let deg = std::f64::consts::PI / 180.0;
    let mut csv = String::from("delta_deg,alpha_deg,source,cl,cd,cm\n");
    let mut panels = [
        Panel::new(
            "cl (solid: fused, dashed: thin-airfoil flap)",
            "alpha (deg)",
            "cl",
        ),
        Panel::new("cd", "alpha (deg)", "cd"),
        Panel::new("cm about c/4", "alpha (deg)", "cm"),
    ];
    let mut xfoil_panel = Panel::new(
        "cl: fused table (solid) and XFOIL points (dashed)",
        "alpha (deg)",
        "cl",
    );
    for (k, &d) in deltas.iter().enumerate() {
        let at = fused.at(d * deg);
        let f: Vec<_> = alphas.iter().map(|&a| at.coeffs(a * deg)).collect();
        let t: Vec<_> = alphas
            .iter()
            .map(|&a| thin.coeffs(&table, a * deg, d * deg))
            .collect();
        for (a, (cf, ct)) in alphas.iter().zip(f.iter().zip(&t)) {
            csv += &format!("{d},{a},fused,{:.5},{:.5},{:.5}\n", cf.cl, cf.cd, cf.cm);
            csv += &format!(
                "{d},{a},thin_airfoil,{:.5},{:.5},{:.5}\n",
                ct.cl, ct.cd, ct.cm
            );
        }
        let label = format!("δ {d:+.0}°");
        let picks: [fn(&morphwing::aero::SectionCoeffs) -> f64; 3] = [|c| c.cl, |c| c.cd, |c| c.cm];
        for (j, pick) in picks.iter().enumerate() {
            panels[j].series.push(
                Series::new(label.clone(), alphas.clone(), f.iter().map(pick).collect())
                    .with_color(k),
            );
            panels[j].series.push(
                Series::new(String::new(), alphas.clone(), t.iter().map(pick).collect())
                    .with_color(k)
                    .dashed(),
            );
        }
        xfoil_panel = xfoil_panel.with_series(
            Series::new(label, alphas.clone(), f.iter().map(|c| c.cl).collect()).with_color(k),
        );
        // XFOIL's points at |δ| (mirrored for δ < 0).
        let g = polars
            .deltas_deg()
            .iter()
            .position(|&x| x == d.abs())
            .context("--sections: no polar at this deflection")?;
        let s = if d < 0.0 { -1.0 } else { 1.0 };
        let mut pts: Vec<(f64, f64, f64, f64)> = polars
            .polar(g)
            .iter()
            .map(|q| (s * q.alpha_deg, s * q.cl, q.cd, s * q.cm))
            .filter(|q| q.0.abs() <= 30.0)
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        for q in &pts {
            csv += &format!("{d},{},xfoil,{:.5},{:.5},{:.5}\n", q.0, q.1, q.2, q.3);
        }
        xfoil_panel = xfoil_panel.with_series(
            Series::new(
                String::new(),
                pts.iter().map(|q| q.0).collect(),
                pts.iter().map(|q| q.1).collect(),
            )
            .with_color(k)
            .dashed(),
        );
    }
    let csv_path = dir.join("sections.csv");
    std::fs::write(&csv_path, csv).with_context(|| format!("writing {}", csv_path.display()))?;
    let svg = dir.join("sections.svg");
    let mut all = vec![xfoil_panel];
    all.extend(panels);
    plot::write_panels(
        &svg,
        &format!(
            "{} section: fused XFOIL/plate table (cf/c {})",
            tail.name, cs.flap.chord_ratio
        ),
        &all,
        2,
    )?;
    eprintln!("wrote {} and {}", csv_path.display(), svg.display());
    Ok(())
}
