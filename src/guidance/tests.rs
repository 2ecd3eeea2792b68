use super::*;
use crate::aircraft::Aircraft;
use crate::dynamics::DIHEDRAL;
use crate::trim::ConstraintSide;

fn model() -> Model {
    Model::new(&Aircraft::default()).unwrap()
}

/// From a 30° turn, a wings-level target beyond the sideslip edge: with
/// `slide` (roll first) the command unwinds the roll and comes to the
/// same edge point as from level flight (roll 0); without it the straight
/// way from the turn stops at the edge with roll left over (the paper's
/// open loop keeps that). And a roll target met at an edge: the roll
/// still comes, the angles drawn in.
/// A converged solve whose controls moved more than the continuity bound
/// allows is a typed branch jump (not "did not converge"), with the
/// jump and the step; the same step within the bound is a trim.
#[test]
fn a_converged_solve_off_the_branch_is_a_branch_jump() {
    let m = model();
    let level = TrimTarget {
        speed: 25.0,
        alpha: 0.0,
        beta: 0.0,
        roll: 0.0,
    };
    let mut g = Guidance::new(&m, GuidanceSettings::default(), &level).unwrap();
    let from = g.last;
    let to = TrimTarget {
        alpha: 0.2,
        ..level
    };
    // Bound 0: any control motion beyond 0.02 rad is "another branch".
    match g.solve_within(&to, &from, 0.0) {
        Err(TrimError::BranchJump {
            jump,
            step,
            residual_norm,
            ..
        }) => {
            assert!(jump > 0.02 && (step - 0.2).abs() < 1e-12, "{jump} {step}");
            assert!(residual_norm < 1e-6, "{residual_norm}");
        }
        other => panic!("{other:?}"),
    }
    let ok = g.solve_within(&to, &from, g.settings.max_jump_ratio);
    assert!(ok.is_ok(), "{ok:?}");
    let text = TrimError::BranchJump {
        jump: 0.5,
        step: 0.01,
        iterations: 4,
        residual_norm: 1e-12,
    }
    .to_string();
    assert!(
        text.contains("another branch") && text.contains("0.500 rad"),
        "{text}"
    );
}

#[test]
fn roll_goes_first_and_is_not_left_at_the_edge() {
    let m = model();
    let turn = TrimTarget::coordinated_turn(25.0, 0.0, 30f64.to_radians());
    let want = TrimTarget {
        speed: 25.0,
        alpha: 0.0,
        beta: 1.5,
        roll: 0.0,
    };
    let run = |slide: bool, from: &TrimTarget| {
        let settings = GuidanceSettings {
            slide,
            ..GuidanceSettings::default()
        };
        let mut g = Guidance::new(&m, settings, from).unwrap();
        let mut c = *g.command();
        // 5 s: the roll unwinds in about 2 s.
        for _ in 0..250 {
            c = *g.tick(&want, 0.02).unwrap();
        }
        c
    };
    let from_level = run(
        true,
        &TrimTarget {
            roll: 0.0,
            beta: 0.0,
            ..turn
        },
    );
    assert!(from_level.clamped, "{from_level:?}");
    assert!(from_level.commanded.roll.abs() < 1e-9, "{from_level:?}");
    let edge = from_level.commanded.beta;
    assert!(edge > 0.1 && edge < 1.0, "the sideslip edge at {edge}");
    let slid = run(true, &turn);
    assert!(slid.clamped);
    assert!(
        slid.commanded.roll.abs() < 1e-3,
        "roll unwound: {:?}",
        slid.commanded
    );
    assert!(
        (slid.commanded.beta - edge).abs() < 2e-3,
        "{:?} vs edge {edge}",
        slid.commanded
    );
    let stuck = run(false, &turn);
    assert!(
        stuck.commanded.roll > 0.05,
        "without slide: {:?}",
        stuck.commanded
    );
    // At the sideslip edge, a roll target beyond it: the roll comes.
    let settings = GuidanceSettings {
        slide: true,
        ..GuidanceSettings::default()
    };
    let mut g = Guidance::new(&m, settings, &from_level.commanded).unwrap();
    let banked = TrimTarget { roll: 0.6, ..want };
    let mut c = *g.command();
    for _ in 0..250 {
        c = *g.tick(&banked, 0.02).unwrap();
    }
    assert!(
        (c.commanded.roll - 0.6).abs() < 1e-3 && c.clamped,
        "{:?}",
        c.commanded
    );
}

/// A coordinated turn at α ≈ 0 has β ≈ 0 with the sign of rounding:
/// the active wing must not follow that sign tick by tick (each switch
/// moves the closed loop's morph input to the other wing). Beyond the
/// band it still switches with the sign of β.
#[test]
fn rounding_sized_sideslip_does_not_switch_the_active_wing() {
    let m = model();
    let turn = |alpha: f64| TrimTarget::coordinated_turn(25.0, alpha, 30f64.to_radians());
    let mut g = Guidance::new(&m, GuidanceSettings::default(), &turn(1e-7)).unwrap();
    let first = g.command().controls.active;
    for k in 0..50 {
        let a = if k % 2 == 0 { -1e-7 } else { 1e-7 };
        let c = g.tick(&turn(a), 0.02).unwrap();
        assert!(c.healthy);
        assert_eq!(
            c.controls.active, first,
            "tick {k}: β {:e}",
            c.commanded.beta
        );
    }
    for beta in [0.05, -0.05] {
        let t = TrimTarget {
            speed: 25.0,
            alpha: 0.0,
            beta,
            roll: 0.0,
        };
        let mut c = *g.command();
        for _ in 0..100 {
            c = *g.tick(&t, 0.02).unwrap();
        }
        assert_eq!(c.controls.active, g.settings().morph.active_wing(beta));
    }
}

#[test]
fn holds_and_rejects_non_finite_targets() {
    let m = model();
    let t0 = TrimTarget {
        speed: 25.0,
        alpha: 0.0,
        beta: 0.0,
        roll: 0.0,
    };
    let mut g = Guidance::new(&m, GuidanceSettings::default(), &t0).unwrap();
    let before = *g.command();
    let bad = TrimTarget {
        alpha: f64::NAN,
        ..t0
    };
    let e = g.tick(&bad, 0.02).unwrap_err().to_string();
    assert!(e.contains("alpha"), "{e}");
    assert_eq!(*g.command(), before, "a rejected target changes nothing");
    let c = g
        .tick(
            &TrimTarget {
                alpha: 0.1,
                beta: 0.05,
                ..t0
            },
            0.2,
        )
        .unwrap();
    assert!(c.healthy && !c.clamped);
    assert!((c.commanded.alpha - 0.1).abs() < 1e-15);
}

#[test]
fn far_targets_are_approached_in_substeps_and_clamped_at_the_edge() {
    let m = model();
    let t0 = TrimTarget {
        speed: 25.0,
        alpha: 0.0,
        beta: 0.0,
        roll: 0.0,
    };
    let mut g = Guidance::new(&m, GuidanceSettings::default(), &t0).unwrap();
    // 1.2 rad of sideslip is far outside the trim space.
    let far = TrimTarget { beta: 1.2, ..t0 };
    let mut last_beta = 0.0;
    for _ in 0..200 {
        let c = *g.tick(&far, 0.02).unwrap();
        assert!(
            c.commanded.beta >= last_beta - 1e-12,
            "moves monotonically towards the target"
        );
        last_beta = c.commanded.beta;
    }
    let c = g.command();
    assert!(c.clamped, "{c:?}");
    assert!(c.limiting_control.is_some());
    assert!(c.commanded.beta > 0.05 && c.commanded.beta < 1.2);
    // The commanded point is a real trim point.
    let x = c.commanded.state(&m);
    let d = m.rhs(&x, &c.controls.inputs());
    let r = nalgebra::Vector6::new(d[7], d[8], d[9], d[10], d[11], d[12]).norm();
    assert!(r < 1e-8, "residual {r}");
}

/// The fold's α at sideslip `beta` (Γ `gamma`, inboard dihedral): where
/// the straight way up in α at that β stops, open loop (no margin).
fn fold_at(m: &Model, gamma: f64, beta: f64) -> f64 {
    let settings = GuidanceSettings {
        morph: MorphConfig {
            gamma,
            ..MorphConfig::default()
        },
        max_substep: 0.01,
        ..GuidanceSettings::default()
    };
    let from = TrimTarget {
        speed: 25.0,
        alpha: 0.0,
        beta,
        roll: 0.0,
    };
    let mut g = Guidance::new(m, settings, &from).unwrap();
    let up = TrimTarget { alpha: 0.6, ..from };
    for _ in 0..400 {
        g.tick(&up, 0.02).unwrap();
    }
    let c = g.command();
    assert!(c.clamped && c.limiting_control == Some(FOLD), "{c:?}");
    c.commanded.alpha
}

fn closed_loop_settings(gamma: f64) -> GuidanceSettings {
    GuidanceSettings {
        morph: MorphConfig {
            gamma,
            ..MorphConfig::default()
        },
        edge_margin: 0.06,
        edge_probe: 0.02,
        rudder_edge: crate::mission::run::RUDDER_EDGE,
        edge_brake: crate::mission::run::EDGE_BRAKE,
        max_accel: crate::mission::run::MAX_ACCEL,
        slide: true,
        ..GuidanceSettings::default()
    }
}

/// Beyond the fold (α 0.4, β 0), reached from the corner of the fold
/// and the sideslip edge: with `slide` the command moves along the edge
/// to the nearest reachable point (β back to zero, α at the fold, the
/// margin inside it); the straight way (the paper's open loop) stays in
/// the corner, where the paper's multiaxis scroll departed.
#[test]
fn a_target_beyond_the_fold_is_held_at_the_nearest_edge_point() {
    let m = model();
    let corner = TrimTarget {
        speed: 25.0,
        alpha: fold_at(&m, 0.3, -0.25) - 0.005,
        beta: -0.25,
        roll: 0.0,
    };
    let beyond = TrimTarget {
        alpha: 0.4,
        beta: 0.0,
        ..corner
    };
    let fly = |settings: GuidanceSettings| {
        let mut g = Guidance::new(&m, settings, &corner).unwrap();
        for _ in 0..400 {
            g.tick(&beyond, 0.02).unwrap();
        }
        *g.command()
    };
    let slid = fly(closed_loop_settings(0.3));
    assert!(slid.clamped, "{slid:?}");
    assert!(
        slid.commanded.beta.abs() < 0.03,
        "slid to β ≈ 0: {:?}",
        slid.commanded
    );
    assert!(
        slid.commanded.alpha > 0.12,
        "up the fold: {:?}",
        slid.commanded
    );
    let straight = fly(GuidanceSettings {
        slide: false,
        ..closed_loop_settings(0.3)
    });
    assert!(
        straight.commanded.beta < -0.15,
        "the straight way stays in the corner: {:?}",
        straight.commanded
    );
}

/// With `slide` the command moves at most `max_rate`·dt a tick, also
/// between the held point, the edge and a target that comes back
/// inside (the rapid scroll at T = 5 s, whose target leaves the trim
/// space and returns twice a period); and a target just below the fold
/// in α at a large sideslip, near no edge on the ray from level flight,
/// is held back in α (the α probe).
#[test]
fn the_command_moves_at_the_slew_rate_and_is_held_off_the_fold() {
    let m = model();
    let path = TargetPath::Scroll {
        period: 5.0,
        alpha_amp: 0.3,
        beta_amp: 0.4,
        alpha_cp: 0.0,
        beta_cp: 0.0,
    };
    let at = |t: f64| {
        let (alpha, beta) = path.at(t);
        TrimTarget {
            speed: 25.0,
            alpha,
            beta,
            roll: 0.0,
        }
    };
    let s = closed_loop_settings(0.0);
    let mut g = Guidance::new(&m, s, &at(0.0)).unwrap();
    let mut prev = g.command().commanded;
    let (mut worst, mut clamped) = (0.0f64, 0);
    for k in 1..=750 {
        let c = *g.tick(&at(k as f64 * 0.02), 0.02).unwrap();
        worst = worst.max(distance(&prev, &c.commanded));
        clamped += usize::from(c.clamped);
        prev = c.commanded;
    }
    assert!(clamped > 100, "the scroll leaves the space: {clamped}");
    assert!(
        worst <= s.max_rate * 0.02 + 1e-9,
        "largest step of the command {worst} rad"
    );
    // The first sideslip (Γ 0, towards the rudder edge) where the ray's
    // probe trims 0.015 rad below the fold (the fold is nearly level in
    // β there, so the ray's probe rises by less than that): the case the
    // α probe is for (the rapid scroll's corner).
    let found = [-0.3, -0.28, -0.26, -0.24, -0.22]
        .into_iter()
        .find_map(|beta| {
            let fold = fold_at(&m, 0.0, beta);
            let near_fold = TrimTarget {
                alpha: fold - 0.015,
                beta,
                ..at(0.0)
            };
            let level = level_of(&near_fold);
            let d = distance(&level, &near_fold);
            let on_ray = lerp(&level, &near_fold, (d + s.edge_probe) / d);
            let open = GuidanceSettings {
                morph: s.morph,
                ..GuidanceSettings::default()
            };
            let g = Guidance::new(&m, open, &near_fold).ok()?;
            let c = g.command().controls;
            crate::trim::trim_two_angle(&m, &on_ray, &s.morph, Some(&c), &s.newton)
                .ok()
                .map(|_| (fold, near_fold))
        });
    let (fold, near_fold) = found.expect("a point below the fold with the ray's probe inside");
    let mut g = Guidance::new(&m, s, &near_fold).unwrap();
    let mut c = *g.command();
    for _ in 0..100 {
        c = *g.tick(&near_fold, 0.02).unwrap();
    }
    assert!(c.clamped, "{c:?}");
    assert!(
        c.commanded.alpha < fold - 0.05,
        "held the margin below the fold: {:?}",
        c.commanded
    );
    assert!((c.commanded.beta - near_fold.beta).abs() < 1e-9);
}

/// The holding map's step at 50 m/s, Γ 0.3 inboard, sweep as the morph
/// DOF: from level flight a 1 s ramp to `goal` (α, β), then held, 100
/// ticks of 20 ms. The last command and the ticks clamped by the sweep
/// limit.
fn sweep_step_at_50(alpha: f64, beta: f64) -> (GuidanceCommand, usize) {
    let (c, by_sweep, _) = sweep_step(50.0, 0.3, ConstraintSide::Inboard, alpha, beta);
    (c, by_sweep)
}

/// [`sweep_step_at_50`] at speed `u`, Γ `gamma` and constraint `side`;
/// also the ticks clamped by a fold.
fn sweep_step(
    u: f64,
    gamma: f64,
    side: ConstraintSide,
    alpha: f64,
    beta: f64,
) -> (GuidanceCommand, usize, usize) {
    let m = model();
    let settings = GuidanceSettings {
        morph: MorphConfig {
            gamma,
            side,
            dof: MorphDof::Sweep,
            held_sweep: 0.0,
            held: Default::default(),
        },
        ..closed_loop_settings(gamma)
    };
    let mut g = Guidance::new(&m, settings, &TrimTarget::level(u, 0.0)).unwrap();
    let dt = 0.02;
    let mut clamped_by_sweep = 0;
    let mut clamped_by_fold = 0;
    for k in 1..=100 {
        let s = (k as f64 * dt).min(1.0);
        let t = TrimTarget {
            alpha: s * alpha,
            beta: s * beta,
            ..TrimTarget::level(u, 0.0)
        };
        let c = g.tick(&t, dt).unwrap();
        if c.limiting_control == Some(Limit::Sweep) {
            clamped_by_sweep += 1;
        }
        if c.limiting_control == Some(FOLD) {
            clamped_by_fold += 1;
        }
    }
    (*g.command(), clamped_by_sweep, clamped_by_fold)
}

/// Sweep trims reached along different paths lie on different branches:
/// at 50 m/s, Γ 0 inboard, the ramp from level flight to (0.1, 0.025)
/// leaves zero sweep on a positive sweep whose branch folds at α ≈ 0.037
/// (sweep 0.42); the target trims at sweep −0.52, reached out in β from
/// the symmetric trim at α 0.1. Stopped by the fold, the guidance flies
/// that way round (level flight, along β = 0, out in β) and commands the
/// target unclamped (it was held at the fold, near level flight).
#[test]
fn a_sweep_target_past_a_fold_of_the_ray_is_reached_round_it() {
    let (c, _, by_fold) = sweep_step(50.0, 0.0, ConstraintSide::Inboard, 0.1, 0.025);
    // The fold was met (the case this handles) ...
    assert!(by_fold > 0);
    // ... and the target reached on the other sign of sweep.
    assert!(!c.clamped, "{:?}", c.limiting_control);
    assert!((c.commanded.alpha - 0.1).abs() < 1e-9);
    assert!((c.commanded.beta - 0.025).abs() < 1e-9);
    assert!(c.controls.morph < -0.4, "sweep {}", c.controls.morph);
}

/// Sweep as the morph DOF at 50 m/s, Γ 0.3 inboard: from level flight the
/// continuation leaves zero sweep on the small negative branch, which
/// folds before (α, β) = (−0.125, 0.05) (the guidance held such targets
/// back at the sweep limit); the branch choice takes the positive one,
/// on which the target trims, and the command reaches it unclamped.
#[test]
fn leaving_zero_sweep_takes_the_branch_that_reaches_the_target() {
    let (c, _) = sweep_step_at_50(-0.125, 0.05);
    assert!(!c.clamped, "{:?}", c.limiting_control);
    assert!((c.commanded.alpha + 0.125).abs() < 1e-9);
    assert!((c.commanded.beta - 0.05).abs() < 1e-9);
    assert!(c.controls.morph > 0.3, "sweep {}", c.controls.morph);
}

/// The branch chosen on leaving zero sweep is chosen from targets near
/// level flight, where the two signs reach equally far: the ramp to
/// (−0.2, 0.025) at 50 m/s, Γ 0.3 inboard, leaves zero sweep on the
/// negative branch and meets the sweep limit at α ≈ −0.12. Clamped by the
/// sweep limit, the guidance tries the other sign (continued from half-way
/// along the ray from level flight) and, since that branch reaches the
/// target, commands it unclamped on positive sweep.
#[test]
fn a_target_clamped_by_the_sweep_limit_is_reached_on_the_other_sign() {
    let (c, clamped_by_sweep) = sweep_step_at_50(-0.2, 0.025);
    // The negative branch was met (the case this handles) ...
    assert!(clamped_by_sweep > 0);
    // ... and left for the positive one, which holds the target.
    assert!(!c.clamped, "{:?}", c.limiting_control);
    assert!((c.commanded.alpha + 0.2).abs() < 1e-9);
    assert!((c.commanded.beta - 0.025).abs() < 1e-9);
    assert!(c.controls.morph > 0.3, "sweep {}", c.controls.morph);
}

/// A failed wing frozen near where the flown trim has it (its angle is
/// the trim's plus the feedback's share) has a trim of the new
/// configuration next to the flown one (the wing held at its angle, the
/// other one morphing): the reconfiguration takes it, the controls move
/// little; frozen exactly at the trim's angle, the flown trim itself. At
/// (0.05, 0.275), 25 m/s, Γ 0.3 inboard, with the left dihedral stuck
/// 0.01 rad off the trim's (as measured in that flight), the cold solve
/// from level flight ends on another branch (right dihedral 0.48, thrust
/// twice the flown trim's), and that jump rolled the aircraft off in 0.4 s.
#[test]
fn reconfiguring_around_a_frozen_wing_keeps_the_flown_trim() {
    let m = model();
    let level = TrimTarget::level(25.0, 0.0);
    let target = TrimTarget {
        beta: 0.275,
        ..TrimTarget::level(25.0, 0.05)
    };
    let mut g = Guidance::new(&m, closed_loop_settings(0.3), &level).unwrap();
    for _ in 0..300 {
        g.tick(&target, 0.02).unwrap();
    }
    let flown = *g.command();
    assert!(!flown.clamped, "{flown:?}");
    assert_eq!(flown.controls.active, crate::dynamics::Side::Left);
    let (left, right) = flown.controls.wing_angles();
    let frozen_at = |offset: f64| MorphConfig {
        gamma: left[DIHEDRAL] + offset,
        side: ConstraintSide::Left,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    };
    let reconfigured = |offset: f64| {
        let mut h = g.clone();
        h.set_morph_towards(frozen_at(offset)).unwrap();
        *h.command()
    };
    let moved = |c: &GuidanceCommand| {
        let (l, r) = c.controls.wing_angles();
        let wings = l
            .iter()
            .chain(r.iter())
            .zip(left.iter().chain(right.iter()))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        (wings, (c.controls.thrust - flown.controls.thrust).abs())
    };
    let exact = reconfigured(0.0);
    assert_eq!(exact.controls.config, frozen_at(0.0));
    assert_eq!(exact.controls.active, crate::dynamics::Side::Right);
    assert_eq!(exact.commanded, flown.commanded);
    let (w, t) = moved(&exact);
    assert!(w < 1e-6 && t < 1e-6, "{w} {t}: {exact:?}");
    let off = reconfigured(0.01);
    let (w, t) = moved(&off);
    assert!(w < 0.05 && t < 1.0, "{w} {t}: {off:?}");
    // The cold solve (the reconfiguration before) landed elsewhere, on a
    // branch its continuation had stepped onto over a fold (thrust more
    // than 5 N off). Its continuation now solves such steps back
    // (trim::cold::follow) and lands next to the warm reconfiguration
    // (0.3 N of thrust, 0.04 rad of symmetric incidence apart: two nearby
    // solutions of the same target and constraint).
    let cold = solve_cold(
        &m,
        &flown.commanded,
        &frozen_at(0.01),
        &ColdSettings::default(),
    )
    .unwrap();
    assert!(
        (cold.controls.thrust - off.controls.thrust).abs() < 1.0,
        "{cold:?} against {off:?}"
    );
}

/// At the rudder-limited rim the trim rudder is steep (at 25 m/s, Γ 0.3
/// inboard, α −0.175: 0.64 rad at β 0.325, 0.85 at β 0.345, limit 0.87),
/// and a target there left the feedback nothing in one direction: the
/// step's overshoot stalled the fin and the Dutch roll departed. An edge
/// probe whose trim has the rudder past 95 % of its limit is the
/// rudder's edge: the target is clamped by the rudder and held the margin
/// inside, where the trim rudder leaves authority.
#[test]
fn a_target_at_the_rudder_limited_rim_is_held_inside_it() {
    let m = model();
    let target = TrimTarget {
        beta: 0.325,
        ..TrimTarget::level(25.0, -0.175)
    };
    let mut g =
        Guidance::new(&m, closed_loop_settings(0.3), &TrimTarget::level(25.0, 0.0)).unwrap();
    for _ in 0..300 {
        g.tick(&target, 0.02).unwrap();
    }
    let c = *g.command();
    // The target itself trims ...
    let at = crate::trim::trim_two_angle(
        &m,
        &target,
        &g.settings().morph,
        Some(&c.controls),
        &g.settings().newton,
    )
    .unwrap();
    let limit = m
        .aircraft()
        .surface_limit(crate::aircraft::ControlRole::Rudder);
    assert!(at.controls.rudder.abs() < g.settings().rudder_edge * limit);
    // ... but lies within a probe of the rim: held inside, by the rudder.
    assert!(c.clamped, "{c:?}");
    assert_eq!(c.limiting_control, Some(Limit::Rudder));
    assert!(c.commanded.beta < 0.3, "{:?}", c.commanded);
    assert!(
        c.controls.rudder.abs() < 0.6,
        "rudder {}",
        c.controls.rudder
    );
}

/// At 25 m/s, Γ 0 outboard sweep, (0.05, 0.05) trims on a fold of the
/// branch (sweep 0.58) past a hole in the trim space ((0.025, 0.025) does
/// not trim): the continuation gets there, but the held point inside the
/// edge does not solve. The command then stays where it is (level flight
/// here, clamped by the fold) instead of commanding the fold itself, which
/// it did by a 0.58-rad sweep step in one tick, and the flight departed.
#[test]
fn an_edge_whose_held_point_does_not_solve_keeps_the_command() {
    let (c, _, by_fold) = sweep_step(25.0, 0.0, ConstraintSide::Outboard, 0.05, 0.05);
    assert!(by_fold > 0);
    assert!(c.clamped && c.limiting_control == Some(FOLD), "{c:?}");
    assert!(
        c.commanded.alpha.abs() < 1e-9 && c.commanded.beta.abs() < 1e-9,
        "{:?}",
        c.commanded
    );
    assert!(c.controls.morph.abs() < 0.05, "sweep {}", c.controls.morph);
}

/// The command's per-tick moves flying a 1-s ramp from level flight to
/// (−0.15, 0.35) at 25 m/s, Γ 0.3 inboard (the rudder-limited rim), with
/// `edge_brake` set as given: (distance moved, clamped) per tick.
fn ramp_into_the_rim(edge_brake: f64, max_accel: f64) -> Vec<(f64, bool, f64)> {
    let m = model();
    let settings = GuidanceSettings {
        edge_brake,
        max_accel,
        ..closed_loop_settings(0.3)
    };
    let end = TrimTarget {
        beta: 0.35,
        ..TrimTarget::level(25.0, -0.15)
    };
    let level = TrimTarget::level(25.0, 0.0);
    let mut g = Guidance::new(&m, settings, &level).unwrap();
    let mut prev = g.command().commanded;
    let mut prev_target = level;
    (1..=100)
        .map(|k| {
            let s = (k as f64 * 0.02).min(1.0);
            let target = lerp(&level, &end, s);
            let c = *g.tick(&target, 0.02).unwrap();
            let moved = distance(&prev, &c.commanded);
            let target_moved = distance(&prev_target, &target);
            (prev, prev_target) = (c.commanded, target);
            (moved, c.clamped, target_moved)
        })
        .collect()
}

/// Flown at a 1-s ramp's speed (0.38 rad/s) into the rudder's rim, the
/// command went on at that speed until the probe met the edge and then
/// came back 0.06 rad at once; the sideslip overshot to 0.43 rad and the
/// fin stalled. Braking towards the edge (`edge_brake`) slows the command
/// before the clamp: its speed over the last ticks before the clamp is a
/// fraction of the ramp's (measured 0.19 rad/s against 0.38; the
/// acceleration limit alone leaves it at the ramp's).
#[test]
fn a_ramp_into_the_rim_slows_down_before_the_edge() {
    let ramp_step = 0.38 * 0.02;
    for (brake, slow) in [(crate::mission::run::EDGE_BRAKE, true), (0.0, false)] {
        let moves = ramp_into_the_rim(brake, crate::mission::run::MAX_ACCEL);
        let first = moves.iter().position(|m| m.1).expect("clamped at the rim");
        let before: Vec<f64> = moves[first.saturating_sub(3)..first]
            .iter()
            .map(|m| m.0)
            .collect();
        let fastest = before.iter().cloned().fold(0.0, f64::max);
        assert_eq!(fastest < 0.6 * ramp_step, slow, "brake {brake}: {before:?}");
    }
}

/// The command catches up at most at `max_accel`: along the ramp into the
/// rim (braking on) no tick moves it further than its last move plus
/// `max_accel`·dt², or than the target itself moved. Without the limit the
/// command, held back by braking, leapt 0.019 rad in a tick after 0.003
/// when a probe let go (seen in 30° turns at Γ 0.3, where such a leap
/// departed).
#[test]
fn the_command_catches_up_at_most_at_max_accel() {
    let dt: f64 = 0.02;
    let brake = crate::mission::run::EDGE_BRAKE;
    for accel in [crate::mission::run::MAX_ACCEL, 0.0] {
        let moves = ramp_into_the_rim(brake, accel);
        let worst = moves
            .windows(2)
            .map(|w| w[1].0 - (w[0].0 + crate::mission::run::MAX_ACCEL * dt * dt).max(w[1].2))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(
            worst <= 1e-9,
            accel > 0.0,
            "max_accel {accel}: worst leap {worst} rad"
        );
    }
}

/// A target that moves in steps (OFFBOARD setpoints slower than the
/// guidance rate: here 0.01 rad every third tick) is followed step by step:
/// the acceleration limit holds back catching up, not following. Held to
/// the acceleration from rest at every step, the command lagged the
/// pymavlink scroll by twice the error at `--speedup 50`.
#[test]
fn a_target_moving_in_steps_is_followed_at_once() {
    let m = model();
    let mut g =
        Guidance::new(&m, closed_loop_settings(0.0), &TrimTarget::level(25.0, 0.0)).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..60 {
        let target = TrimTarget::level(25.0, 0.01 * (k / 3 + 1) as f64);
        let c = *g.tick(&target, 0.02).unwrap();
        worst = worst.max(distance(&c.commanded, &target));
    }
    assert!(
        worst < 1e-9,
        "the command lagged the stepping target by {worst} rad"
    );
}

/// A held target repeats the same three edge probes from the same point
/// every tick, to the same verdict: once they have passed they are not
/// solved again until the point or the settings change, and the command
/// is the same bit for bit. A point whose probe fails is probed on every
/// tick (nothing is remembered of a failure).
#[test]
fn passed_edge_probes_are_not_solved_again_at_a_held_point() {
    let m = model();
    let at = TrimTarget {
        speed: 25.0,
        alpha: 0.1,
        beta: 0.1,
        roll: 0.0,
    };
    let mut g = Guidance::new(&m, closed_loop_settings(0.3), &at).unwrap();
    let first = *g.tick(&at, 0.02).unwrap();
    assert!(first.solves >= 3, "the three probes: {first:?}");
    assert!(!first.clamped, "{first:?}");
    for _ in 0..5 {
        let again = *g.tick(&at, 0.02).unwrap();
        assert!(again.solves < 3, "no probes again: {again:?}");
        assert_eq!(again.controls, first.controls);
        assert_eq!(again.commanded, first.commanded);
    }
    // The point moves: probed again.
    let moved = TrimTarget { beta: 0.11, ..at };
    let c = *g.tick(&moved, 0.02).unwrap();
    assert!(c.solves >= 4, "moved and probed: {c:?}");
    // Other settings: probed again at the same point.
    let mut h = Guidance::new(&m, closed_loop_settings(0.3), &at).unwrap();
    h.tick(&at, 0.02).unwrap();
    let mut other = closed_loop_settings(0.3);
    other.edge_probe = 0.03;
    h.settings = other;
    assert!(h.tick(&at, 0.02).unwrap().solves >= 3);

    // Next to the fold the α probe fails: every tick probes and bisects,
    // and the command stays clamped.
    let near = TrimTarget {
        alpha: fold_at(&m, 0.3, 0.1) - 0.005,
        ..at
    };
    let mut e = Guidance::new(&m, closed_loop_settings(0.3), &near).unwrap();
    for _ in 0..3 {
        let c = *e.tick(&near, 0.02).unwrap();
        assert!(c.clamped, "{c:?}");
        assert!(
            c.solves > EDGE_BISECTIONS as u32,
            "probed and bisected: {c:?}"
        );
    }
}
