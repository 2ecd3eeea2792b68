//! `morphwing trim`: one trim point.

use crate::*;

#[derive(Args)]
pub(crate) struct TrimArgs {
    #[command(flatten)]
    pub(crate) aircraft: AircraftArg,
    /// Airspeed U, m/s.
    #[arg(long, default_value_t = 25.0, allow_negative_numbers = true)]
    pub(crate) speed: f64,
    /// Angle of attack α, rad.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(crate) alpha: f64,
    /// Sideslip β, rad (non-zero, or any of --roll/--constraint/--morph, selects the two-angle set).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(crate) beta: f64,
    /// Bank, rad: a non-zero roll is the coordinated level turn at that bank
    /// (turn rate g·tan φ / U, positive turns right).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(crate) roll: f64,
    /// Dihedral constraint Γ, rad.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(crate) gamma: f64,
    /// Which wing is held at Γ.
    #[arg(long, value_enum)]
    pub(crate) constraint: Option<SideArg>,
    /// Single-wing morph DOF.
    #[arg(long, value_enum)]
    pub(crate) morph: Option<DofArg>,
    /// Force the pitch-plane control set (thrust, elevator, symmetric incidence).
    #[arg(long)]
    pub(crate) pitch_plane: bool,
    /// Machine-readable output.
    #[arg(long)]
    pub(crate) json: bool,
}

/// The coordinated turn of a trim target, for JSON reports (`null` when
/// wings level).
pub(crate) fn turn_json(t: &TrimTarget, gravity: f64) -> serde_json::Value {
    let w = t.turn_rate(gravity);
    if w == 0.0 {
        return serde_json::Value::Null;
    }
    serde_json::json!({
        "rate_rad_s": w,
        "radius_m": t.speed / w.abs(),
        "load_factor": 1.0 / t.roll.cos(),
    })
}

pub(crate) fn run_trim(a: TrimArgs) -> Result<i32> {
    let ac = a.aircraft.load()?;
    let model = Model::new(&ac)?;
    let two_angle = !a.pitch_plane
        && (a.beta != 0.0 || a.roll != 0.0 || a.constraint.is_some() || a.morph.is_some());
    let config = morph_config(a.gamma, a.constraint, a.morph);
    let target = TrimTarget {
        speed: a.speed,
        alpha: a.alpha,
        beta: a.beta,
        roll: a.roll,
    };
    if a.pitch_plane && (a.beta != 0.0 || a.roll != 0.0) {
        bail!("--pitch-plane needs --beta 0 and --roll 0");
    }
    let res = solve_point(&model, &target, &config, two_angle);
    let set = if two_angle {
        "two-angle"
    } else {
        "pitch-plane"
    };
    match res {
        Ok(tp) => {
            let c = &tp.controls;
            let (l, r) = c.wing_angles();
            if a.json {
                let j = serde_json::json!({
                    "converged": true,
                    "control_set": set,
                    "residual_norm": tp.residual_norm,
                    "iterations": tp.iterations,
                    "target": { "speed_mps": a.speed, "alpha_rad": a.alpha, "beta_rad": a.beta, "roll_rad": a.roll },
                    "thrust_n": c.thrust, "elevator_rad": c.elevator, "rudder_rad": c.rudder,
                    "incidence_sym_rad": c.incidence_sym, "incidence_asym_rad": c.incidence_asym,
                    "active_wing": c.active.name(),
                    "left_wing": { "sweep_rad": l[0], "dihedral_rad": l[1], "incidence_rad": l[2] },
                    "right_wing": { "sweep_rad": r[0], "dihedral_rad": r[1], "incidence_rad": r[2] },
                    "limiting_control": null,
                    "turn": turn_json(&target, model.gravity()),
                });
                println!("{}", serde_json::to_string_pretty(&j)?);
            } else {
                println!("trim ({set}) at U {:.2} m/s, α {:.4} rad, β {:.4} rad, roll {:.4} rad: converged in {} iterations, residual {:.2e}", a.speed, a.alpha, a.beta, a.roll, tp.iterations, tp.residual_norm);
                println!(
                    "  thrust          {:10.4} N  ({:.3} g)",
                    c.thrust,
                    c.thrust / (model.mass() * ac.gravity)
                );
                println!(
                    "  elevator        {:10.4} rad ({:.2}°)",
                    c.elevator,
                    c.elevator.to_degrees()
                );
                println!(
                    "  rudder          {:10.4} rad ({:.2}°)",
                    c.rudder,
                    c.rudder.to_degrees()
                );
                println!(
                    "  wing            {:>10} {:>10} {:>10}  [rad]",
                    "sweep", "dihedral", "incidence"
                );
                println!(
                    "  left            {:10.4} {:10.4} {:10.4}",
                    l[0], l[1], l[2]
                );
                println!(
                    "  right           {:10.4} {:10.4} {:10.4}",
                    r[0], r[1], r[2]
                );
                let turn = target.turn_rate(model.gravity());
                if turn != 0.0 {
                    println!(
                        "  turn            {:10.4} rad/s ({:.2}°/s), radius {:.1} m, load factor {:.3} (coordinated level turn at this bank)",
                        turn,
                        turn.to_degrees(),
                        a.speed / turn.abs(),
                        1.0 / a.roll.cos()
                    );
                }
                if two_angle {
                    println!(
                        "  active wing     {} (constraint Γ = {} rad, {:?})",
                        c.active.name(),
                        a.gamma,
                        config.side
                    );
                }
            }
            Ok(0)
        }
        Err(e) => {
            // Where the trim space ends on the way there, and why.
            let edge = match &e {
                TrimError::InvalidTarget { .. } => None,
                _ => morphwing::guidance::edge_towards(&model, &target, &config)
                    .ok()
                    .flatten(),
            };
            if a.json {
                let (lim, norm, it) = match &e {
                    TrimError::OutsideTrimSpace {
                        limiting_control,
                        residual_norm,
                        ..
                    } => (Some(*limiting_control), Some(*residual_norm), None),
                    TrimError::NoConvergence {
                        residual_norm,
                        iterations,
                    }
                    | TrimError::BranchJump {
                        residual_norm,
                        iterations,
                        ..
                    } => (None, Some(*residual_norm), Some(*iterations)),
                    TrimError::InvalidTarget { .. } => (None, None, None),
                };
                let edge = edge.as_ref().map(|(p, lim)| {
                    serde_json::json!({
                        "speed_mps": p.target.speed, "alpha_rad": p.target.alpha,
                        "beta_rad": p.target.beta, "roll_rad": p.target.roll,
                        "limiting_control": lim,
                    })
                });
                let j = serde_json::json!({
                    "converged": false, "control_set": set, "error": e.to_string(),
                    "limiting_control": lim, "residual_norm": norm, "iterations": it,
                    "edge": edge,
                });
                println!("{}", serde_json::to_string_pretty(&j)?);
            } else {
                eprintln!("error: {e}");
                if let Some((p, lim)) = &edge {
                    eprint_edge("trim", &p.target, *lim, a.gamma, a.constraint, a.morph);
                }
            }
            Ok(match e {
                TrimError::InvalidTarget { .. } => 2,
                _ => 1,
            })
        }
    }
}
