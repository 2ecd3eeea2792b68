//! `morphwing trim`: one trim point.

use crate::*;

#[derive(Args)]
pub(crate) struct TrimArgs {
    #[command(flatten)]
    pub(crate) aircraft: AircraftArg,
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    #[command(flatten)]
    pub(crate) morph: MorphArgs,
    /// Force the pitch-plane control set (thrust, elevator, symmetric incidence).
    #[arg(long)]
    pub(crate) pitch_plane: bool,
    /// Machine-readable output.
    #[arg(long)]
    pub(crate) json: bool,
}

impl TrimArgs {
    /// The two-angle control set: not forced to the pitch plane, and a
    /// sideslip, a bank, a constraint side or a morph DOF given.
    pub(crate) fn two_angle(&self) -> bool {
        let t = &self.target;
        !self.pitch_plane && (t.beta != 0.0 || t.roll != 0.0 || self.morph.named())
    }
}

impl TrimArgs {
    /// --pitch-plane with a sideslip or a bank is refused (the pitch-plane
    /// set trims neither).
    pub(crate) fn check_pitch_plane(&self) -> Result<()> {
        let t = &self.target;
        if self.pitch_plane && (t.beta != 0.0 || t.roll != 0.0) {
            bail!(
                "--pitch-plane needs --beta 0 and --roll 0, got --beta {} --roll {}",
                t.beta,
                t.roll
            );
        }
        Ok(())
    }

    /// The options besides the target that change the trim, as given (for
    /// the nearest-trim command line).
    pub(crate) fn edge_opts(&self) -> String {
        format!(
            "{}{}{}",
            self.aircraft.args(),
            self.morph.args(),
            if self.pitch_plane {
                " --pitch-plane"
            } else {
                ""
            }
        )
    }
}

pub(crate) fn run_trim(a: TrimArgs) -> Result<i32> {
    let ac = a.aircraft.load()?;
    let model = Model::new(&ac)?;
    let two_angle = a.two_angle();
    let config = a.morph.config(&ac)?;
    let target = a.target.target();
    a.check_pitch_plane()?;
    let res = solve_point(&model, &target, &config, two_angle);
    let set = trim::report::control_set(two_angle);
    // Where the trim space ends on the way there, and why.
    let edge = match &res {
        Err(TrimError::InvalidTarget { .. }) | Ok(_) => None,
        Err(_) => morphwing::guidance::edge_towards(&model, &target, &config)
            .ok()
            .flatten(),
    };
    if a.json {
        let report =
            trim::report::TrimReport::new(&target, two_angle, &res, edge.as_ref(), model.gravity());
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    match res {
        Ok(tp) => {
            let c = &tp.controls;
            let (l, r) = c.wing_angles();
            if !a.json {
                println!("trim ({set}) at U {:.2} m/s, α {:.4} rad, β {:.4} rad, roll {:.4} rad: converged in {} iterations, residual {:.2e}", target.speed, target.alpha, target.beta, target.roll, tp.iterations, tp.residual_norm);
                println!(
                    "  thrust          {:10.4} N  ({:.3} g)",
                    z(c.thrust, 4),
                    z(c.thrust / (model.mass() * ac.gravity), 3)
                );
                println!(
                    "  elevator        {:10.4} rad ({:.2}°)",
                    z(c.elevator, 4),
                    z(c.elevator.to_degrees(), 2)
                );
                println!(
                    "  rudder          {:10.4} rad ({:.2}°)",
                    z(c.rudder, 4),
                    z(c.rudder.to_degrees(), 2)
                );
                println!(
                    "  wing            {:>10} {:>10} {:>10}  [rad]",
                    "sweep", "dihedral", "incidence"
                );
                println!(
                    "  left            {:10.4} {:10.4} {:10.4}",
                    z(l[0], 4),
                    z(l[1], 4),
                    z(l[2], 4)
                );
                println!(
                    "  right           {:10.4} {:10.4} {:10.4}",
                    z(r[0], 4),
                    z(r[1], 4),
                    z(r[2], 4)
                );
                let turn = target.turn_rate(model.gravity());
                if turn != 0.0 {
                    println!(
                        "  turn            {:10.4} rad/s ({:.2}°/s), radius {:.1} m, load factor {:.3} (coordinated level turn at this bank)",
                        turn,
                        turn.to_degrees(),
                        target.speed / turn.abs(),
                        1.0 / target.roll.cos()
                    );
                }
                if two_angle {
                    println!(
                        "  active wing     {} (constraint Γ = {} rad, {:?})",
                        c.active.name(),
                        config.gamma,
                        config.side
                    );
                }
            }
            Ok(0)
        }
        Err(e) => {
            if !a.json {
                eprintln!("error: {e}");
                if let Some((p, lim)) = &edge {
                    eprint_edge("trim", &p.target, *lim, &a.edge_opts());
                }
            }
            Ok(match e {
                TrimError::InvalidTarget { .. } => 2,
                _ => 1,
            })
        }
    }
}
