//! The closed loop's gains stabilize the whole trim space (issue: "a test
//! asserts that the closed-loop eigenvalues are stable at every interior
//! point of the level-flight branch of the maps at 25 m/s, Γ 0 and 0.3,
//! both sides, both DOFs").
//!
//! For each of the eight configurations the trim-space map of the command
//! line's default grid (49 × 49 over ±0.6 rad) is built, and at every
//! interior point of its level-flight branch (all four grid neighbours on
//! the branch too) the LQR is designed as the vehicle designs it (50 Hz,
//! default weights, OFFBOARD's states). Asserted: every design succeeds,
//! the spectral radius of `Ad − Bd·K` is below 1 (computed here again from
//! the matrices, not taken from the design), the Riccati residual is below
//! 1e-8 relative, and at least some of these points are open-loop unstable
//! (an airframe mode with a positive real part: the assertion is about
//! stabilization, not about stable points).

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::Model;
use morphwing::guidance::feedback::{spectral_radius, Design, FeedbackWeights};
use morphwing::trim::space::{map_trim_space, GridSpec, MapSettings};
use morphwing::trim::{ConstraintSide, MorphConfig, MorphDof, TrimPoint, TrimTarget};

#[test]
fn the_lqr_stabilizes_every_interior_point_of_the_level_flight_branch() {
    let m = Model::new(&Aircraft::default()).expect("model");
    let mut report = Vec::new();
    for gamma in [0.0, 0.3] {
        for side in [ConstraintSide::Inboard, ConstraintSide::Outboard] {
            for dof in [MorphDof::Dihedral, MorphDof::Sweep] {
                let config = MorphConfig {
                    gamma,
                    side,
                    dof,
                    held_sweep: 0.0,
                    held: Default::default(),
                };
                let spec = GridSpec::uniform((-0.6, 0.6), 49, (-0.6, 0.6), 49, 25.0, config);
                let map =
                    map_trim_space(&m, &spec, &MapSettings::default(), &|_, _| {}).expect("map");
                let (na, nb) = (map.spec.alphas.len(), map.spec.betas.len());
                let on = |ia: usize, ib: usize| {
                    map.points[ia * nb + ib].feasible && map.points[ia * nb + ib].branch == Some(0)
                };
                let (mut n, mut open_unstable, mut worst) = (0, 0, 0.0f64);
                for ia in 1..na - 1 {
                    for ib in 1..nb - 1 {
                        if !(on(ia, ib)
                            && on(ia - 1, ib)
                            && on(ia + 1, ib)
                            && on(ia, ib - 1)
                            && on(ia, ib + 1))
                        {
                            continue;
                        }
                        let p = &map.points[ia * nb + ib];
                        let point = TrimPoint {
                            target: TrimTarget {
                                speed: 25.0,
                                alpha: p.alpha,
                                beta: p.beta,
                                roll: 0.0,
                            },
                            controls: p.controls.expect("feasible point has controls"),
                            residual_norm: p.residual_norm,
                            iterations: 0,
                            evaluations: 0,
                        };
                        let d = Design::new(&m, &point, &FeedbackWeights::default(), 0.02)
                            .unwrap_or_else(|e| {
                                panic!("{config:?} at ({}, {}): {e}", p.alpha, p.beta)
                            });
                        let rho = spectral_radius(&(&d.ad - &d.bd * &d.k));
                        assert!(
                            rho < 1.0,
                            "{config:?} at ({}, {}): closed-loop spectral radius {rho}",
                            p.alpha,
                            p.beta
                        );
                        assert!(d.residual < 1e-8, "residual {:e}", d.residual);
                        // Open loop: the airframe's own modes (the core 9×9
                        // block of the continuous model; its zero is the
                        // neutral heading).
                        let a9 = d.lin.a.view((0, 0), (9, 9)).into_owned();
                        let ev =
                            morphwing::stability::eigen::eigenvalues(&a9).expect("eigenvalues");
                        if ev.iter().any(|l| l.re > 1e-4) {
                            open_unstable += 1;
                        }
                        worst = worst.max(rho);
                        n += 1;
                    }
                }
                assert!(n > 20, "{config:?}: only {n} interior points");
                report.push(format!(
                    "{config:?}: {n} interior points, {open_unstable} open-loop unstable, worst closed-loop |λ| {worst:.5} ({:.3} /s)",
                    worst.ln() / 0.02
                ));
                assert!(open_unstable > 0, "{config:?}: no open-loop unstable point");
            }
        }
    }
    println!("{}", report.join("\n"));
}
