use super::*;
use crate::aircraft::Aircraft;
use crate::flight::{Command, Flight, FlightConfig, Frame};
use crate::guidance::{Guidance, GuidanceSettings};
use crate::integrate::DopriSettings;
use crate::trim::{MorphConfig, TrimTarget};

fn model() -> Model {
    Model::new(&Aircraft::default()).unwrap()
}

/// The discrete model predicts the nonlinear flight: one tick of the full
/// model (Dormand–Prince through the actuators' cubic segments, moving
/// wings and all) after a one-tick command step on each input agrees with
/// `Bd·δu` to 3 % of the response's norm. A zero-order-hold model misses the
/// dihedral's momentum exchange by a factor of ~60 (the flutter it caused).
#[test]
fn discrete_model_predicts_one_tick_of_the_nonlinear_flight() {
    let m = model();
    for (alpha, beta) in [(0.0, 0.15), (0.1, -0.2), (0.2, 0.0)] {
        let t0 = TrimTarget {
            speed: 25.0,
            alpha,
            beta,
            roll: 0.0,
        };
        let g = Guidance::new(&m, GuidanceSettings::default(), &t0).unwrap();
        let c = *g.command();
        let point = c.point();
        let dt = 0.02;
        let lin = continuous_model(&m, &point);
        let (_, bd) = discretize_actuated(&lin, dt);
        for j in 0..N_INPUTS {
            let cfg = FlightConfig {
                dt,
                dopri: DopriSettings::default(),
                actuator: crate::guidance::ActuatorModel::Perfect,
                feedback: None,
            };
            let mut f = Flight::new(&m, g.clone(), cfg, 0.0);
            let mut cmd = c;
            let mut u = c.controls.values();
            let h = if j == 0 { 0.1 } else { 1e-3 };
            u[j] += h;
            cmd.controls = c.controls.with_values(&u);
            f.tick(
                Command::Feedforward(&cmd),
                &Frame::default(),
                true,
                &[],
                |_, _, _| {},
            );
            let dx = local(&point.state(&m), f.state());
            let mut du = DVector::zeros(N_INPUTS);
            du[j] = h;
            let pred = &bd * &du;
            let nonlinear = DVector::from_iterator(N_CORE, (0..N_CORE).map(|i| dx[i]));
            let linear = DVector::from_iterator(N_CORE, (0..N_CORE).map(|i| pred[i]));
            let rel = (&nonlinear - &linear).norm() / nonlinear.norm();
            assert!(
                rel < 0.03,
                "({alpha}, {beta}) input {}: relative error {rel:.4}\nnonlinear {nonlinear}\nlinear {linear}",
                INPUT_NAMES[j]
            );
        }
    }
}

/// The doubling solver against the scalar DARE in closed form,
/// `x = a²x − (abx)²/(r + b²x) + q`, i.e. `b²x² + (r − a²r − qb²)x − qr = 0`,
/// for a stable and an unstable `a`; and it refuses an unstabilizable pair.
#[test]
fn riccati_solver_matches_the_scalar_closed_form_and_refuses_unstabilizable() {
    for (a, b, q, r) in [
        (0.9f64, 0.5f64, 2.0f64, 0.3f64),
        (1.3, 0.2, 1.0, 4.0),
        (-2.0, 1.0, 0.5, 1.0),
    ] {
        let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
        let x_exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        let x = solve_dare(&m(a), &m(b), &m(q), &m(r)).unwrap();
        assert!(
            (x[(0, 0)] - x_exact).abs() < 1e-10 * x_exact,
            "a {a}: {} vs {x_exact}",
            x[(0, 0)]
        );
        assert!(dare_residual(&m(a), &m(b), &m(q), &m(r), &x) < 1e-12);
    }
    // Mode 2 unstable and not reachable from the input.
    let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.5]);
    let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    assert!(solve_dare(&a, &b, &q, &r).is_err());
}

/// The designed loop is stable where the open loop is not, and the Riccati
/// solution solves its equation.
#[test]
fn designs_stabilize_unstable_trims() {
    let m = model();
    for (alpha, beta, gamma) in [
        (0.0, 0.0, 0.0),
        (0.1, 0.15, 0.0),
        (0.2, 0.0, 0.0),
        (0.1, -0.3, 0.3),
    ] {
        let settings = GuidanceSettings {
            morph: crate::trim::MorphConfig {
                gamma,
                ..Default::default()
            },
            ..Default::default()
        };
        let t = TrimTarget {
            speed: 25.0,
            alpha,
            beta,
            roll: 0.0,
        };
        let g = Guidance::new(&m, settings, &t).unwrap();
        let c = g.command();
        let point = c.point();
        let d = Design::new(&m, &point, &FeedbackWeights::default(), 0.02).unwrap();
        assert!(d.spectral_radius() < 1.0);
        assert!(d.residual < 1e-9, "residual {:e}", d.residual);
    }
    // (0.2, 0) is the pitch divergence: the open loop's Ad has |λ| > 1.
    let g = Guidance::new(
        &m,
        GuidanceSettings::default(),
        &TrimTarget::level(25.0, 0.2),
    )
    .unwrap();
    let c = g.command();
    let point = c.point();
    let d = Design::new(&m, &point, &FeedbackWeights::default(), 0.02).unwrap();
    assert!(
        spectral_radius(&d.ad) > 1.0,
        "open loop {}",
        spectral_radius(&d.ad)
    );
}

/// A state that is not a number gives the trim's controls (open loop for
/// the tick, counted), never a NaN command.
#[test]
fn a_non_finite_state_falls_back_to_the_trim() {
    let m = model();
    let g = Guidance::new(
        &m,
        GuidanceSettings::default(),
        &TrimTarget::level(25.0, 0.05),
    )
    .unwrap();
    let c = g.command();
    let point = c.point();
    let mut fb = Feedback::new(FeedbackSettings::default());
    let mut x = point.state(&m);
    x[crate::dynamics::VEL] = f64::NAN;
    let lim = crate::flight::input_limits(m.aircraft(), crate::trim::MorphDof::Dihedral);
    let out = fb.update(&m, &point, &x, &lim, 0.02);
    assert!(!out.active);
    assert_eq!(out.controls, point.controls);
    assert_eq!(fb.counters().open_loop_ticks, 1);
    assert!(out.controls.values().iter().all(|v| v.is_finite()));
}

/// A design spread over ticks is the design computed at once, bit for bit,
/// a fixed number of stages later (the linearization, the discretization,
/// then the doubling steps three a tick); and a loop with `spread` keeps
/// flying its last gains meanwhile: it holds a target it redesigns for.
#[test]
fn a_spread_design_is_the_same_design_a_few_ticks_later() {
    let m = model();
    let w = FeedbackWeights::default();
    for (alpha, beta) in [(0.0, 0.0), (0.1, 0.15), (-0.1, -0.2)] {
        let t = TrimTarget {
            speed: 25.0,
            alpha,
            beta,
            roll: 0.0,
        };
        let g = Guidance::new(&m, GuidanceSettings::default(), &t).unwrap();
        let point = g.command().point();
        let at_once = Design::new(&m, &point, &w, 0.02).unwrap();
        let mut job = DesignJob::new(&point, &w, 0.02);
        let mut stages = 1;
        let spread = loop {
            if let Some(r) = job.advance(&m) {
                break r.unwrap();
            }
            stages += 1;
        };
        assert_eq!(spread, at_once, "at ({alpha}, {beta})");
        // ~12 doubling steps: 2 + 4 or 5 stages.
        assert!((5..=8).contains(&stages), "{stages} stages");
    }
    // A loop that spreads its redesigns holds a step it redesigns along.
    let fs = FeedbackSettings {
        spread: true,
        ..FeedbackSettings::default()
    };
    let cfg = FlightConfig {
        dt: 0.02,
        dopri: DopriSettings::default(),
        actuator: crate::guidance::ActuatorModel::Perfect,
        feedback: Some(fs),
    };
    let t0 = TrimTarget::level(25.0, 0.0);
    let g = Guidance::new(&m, GuidanceSettings::default(), &t0).unwrap();
    let mut f = Flight::new(&m, g, cfg, 0.0);
    let target = TrimTarget {
        speed: 25.0,
        alpha: 0.1,
        beta: 0.1,
        roll: 0.0,
    };
    for _ in 0..1500 {
        let tick = f.tick(
            Command::Track(&target),
            &Frame::default(),
            true,
            &[],
            |_, _, _| {},
        );
        assert!(tick.departure.is_none());
    }
    let s = FlightSnapshot::of(f.state());
    assert!(
        (s.alpha - 0.1).abs() < 1e-3 && (s.beta - 0.1).abs() < 1e-3,
        "α {}, β {}",
        s.alpha,
        s.beta
    );
    assert!(f.feedback().unwrap().counters().designs > 2);
}

/// With `spread`, a redesign past `regain_step` starts a job while the
/// last gains fly; one past `urgent_step` (the trim outran the job) is
/// computed at once, and the job is dropped.
#[test]
fn a_spread_loop_designs_at_once_when_the_trim_outruns_it() {
    let m = model();
    let fs = FeedbackSettings {
        spread: true,
        ..FeedbackSettings::default()
    };
    assert!(fs.regain_step < 0.03 && 0.03 < fs.urgent_step && fs.urgent_step < 0.05);
    let point_at = |alpha: f64| {
        let t = TrimTarget {
            speed: 25.0,
            alpha,
            beta: 0.0,
            roll: 0.0,
        };
        Guidance::new(&m, GuidanceSettings::default(), &t)
            .unwrap()
            .command()
            .point()
    };
    let lim = crate::flight::input_limits(m.aircraft(), crate::trim::MorphDof::Dihedral);
    let mut fb = Feedback::new(fs);
    let p0 = point_at(0.0);
    fb.update(&m, &p0, &p0.state(&m), &lim, 0.02);
    let first = fb.design().unwrap().clone();
    assert_eq!(
        (fb.counters().designs, fb.counters().immediate_designs),
        (1, 1)
    );
    // Moved 0.03: a spread redesign starts; the first gains still fly.
    let p1 = point_at(0.03);
    fb.update(&m, &p1, &p1.state(&m), &lim, 0.02);
    assert_eq!(
        (fb.counters().designs, fb.counters().immediate_designs),
        (2, 1)
    );
    assert_eq!(fb.design().unwrap(), &first);
    // Moved 0.05 from the gains in use: designed at once, for this point.
    let p2 = point_at(0.05);
    fb.update(&m, &p2, &p2.state(&m), &lim, 0.02);
    assert_eq!(
        (fb.counters().designs, fb.counters().immediate_designs),
        (3, 2)
    );
    let at_once = Design::new(&m, &p2, &fs.weights, 0.02).unwrap();
    assert_eq!(fb.design().unwrap(), &at_once);
    // The dropped job does not land later: the next ticks at the same
    // point keep the design for it.
    for _ in 0..10 {
        fb.update(&m, &p2, &p2.state(&m), &lim, 0.02);
    }
    assert_eq!(fb.design().unwrap(), &at_once);
    assert_eq!(fb.counters().designs, 3);
}

/// The inboard/outboard switch does not take the feedback's morph input
/// off the wing it is moving: with a share above [`HANDOVER_SHARE`] on the
/// old wing, the point the feedback designs and commands from is the same
/// trim (the same wing angles, state and other controls) relabelled with
/// the old wing as the morph input; at or below it, the point is the trim
/// itself and the input moves to the trim's active wing. Never for a
/// fixed-side constraint (a failed wing) or the sweep DOF.
#[test]
fn the_feedback_keeps_its_wing_through_the_inboard_outboard_switch() {
    use crate::dynamics::Side;
    let m = model();
    let t = TrimTarget {
        speed: 25.0,
        alpha: 0.05,
        beta: -0.05,
        roll: 0.0,
    };
    let settings = GuidanceSettings {
        morph: MorphConfig {
            gamma: 0.3,
            ..MorphConfig::default()
        },
        ..GuidanceSettings::default()
    };
    let g = Guidance::new(&m, settings, &t).unwrap();
    let point = g.command().point();
    let new = point.controls.active;
    let old = match new {
        Side::Left => Side::Right,
        Side::Right => Side::Left,
    };
    let mut fb = Feedback::new(FeedbackSettings::default());
    fb.wing = Some(old);
    fb.u_prev = Some(([0.0, 0.0, 0.0, 0.0, 0.0, 0.1], [0.0; N_INPUTS]));
    let q = fb.feedback_point(&point);
    assert_eq!(q.controls.active, old);
    assert_eq!(fb.wing(), Some(old));
    assert_eq!(q.controls.wing_angles(), point.controls.wing_angles());
    assert_eq!(q.target, point.target);
    assert_eq!(q.controls.inputs(), point.controls.inputs());
    assert!((q.controls.morph - 0.3).abs() < 1e-12, "the old wing at Γ");
    // The share spent: the input moves to the trim's active wing.
    fb.u_prev = Some(([0.0, 0.0, 0.0, 0.0, 0.0, HANDOVER_SHARE], [0.0; N_INPUTS]));
    assert_eq!(fb.feedback_point(&point), point);
    assert_eq!(fb.wing(), Some(new));
    // A fixed-side constraint and the sweep DOF are never relabelled.
    for config in [
        MorphConfig {
            side: ConstraintSide::Right,
            ..point.controls.config
        },
        MorphConfig {
            dof: MorphDof::Sweep,
            ..point.controls.config
        },
    ] {
        let mut p = point;
        p.controls.config = config;
        fb.wing = Some(old);
        fb.u_prev = Some(([0.0, 0.0, 0.0, 0.0, 0.0, 0.3], [0.0; N_INPUTS]));
        assert_eq!(fb.feedback_point(&p), p, "{config:?}");
    }
}

/// The stall protection cuts a wing's incidence share back to where the
/// wing's largest station angle of attack is at the protection angle, only
/// on a wing the share pushes past it; where the trim's own incidence is
/// past it, the limiter lowers the incidence to the angle.
#[test]
fn the_stall_protection_cuts_only_a_share_that_stalls_a_wing() {
    let m = model();
    let t0 = TrimTarget {
        speed: 25.0,
        alpha: 0.1,
        beta: 0.0,
        roll: 0.0,
    };
    let g = Guidance::new(&m, GuidanceSettings::default(), &t0).unwrap();
    let trim = g.command().controls;
    let x = g.command().point().state(&m);
    let u0 = trim.values();
    let peaks = |u: &[f64; N_INPUTS]| {
        let mut p = [(f64::NEG_INFINITY, f64::INFINITY); 2];
        for f in m.station_flow(&x, &trim.with_values(u).inputs()) {
            if f.surface < 2 {
                let q = &mut p[f.surface];
                *q = (q.0.max(f.alpha), q.1.min(f.alpha));
            }
        }
        p
    };
    let a_p = 0.17;
    assert!(peaks(&u0)[0].0 < a_p, "the trim's wings are attached");
    // +0.2 rad on both wings: past the protection, cut back to it.
    let mut u = u0;
    u[3] += 0.2;
    assert!(
        peaks(&u)[0].0 > a_p + 0.05,
        "unprotected, the share stalls the wings"
    );
    assert!(protect_wings(a_p, &m, &x, &trim, &u0, &mut u));
    for (w, (hi, _)) in peaks(&u).iter().enumerate() {
        assert!((hi - a_p).abs() < 0.01, "wing {w}: peak α {hi}");
    }
    assert!(
        u[3] > u0[3] + 0.05,
        "only what is past the protection is cut"
    );
    // Asymmetric: the left wing pushed up is cut, the right one pushed
    // down (away from the stall) is left alone.
    let mut u = u0;
    u[4] += 0.2;
    let right_before = u[3] - u[4];
    assert!(protect_wings(a_p, &m, &x, &trim, &u0, &mut u));
    assert!((peaks(&u)[0].0 - a_p).abs() < 0.01);
    assert!(
        (u[3] - u[4] - right_before).abs() < 1e-12,
        "right wing untouched"
    );
    // A share away from the stall, or none, is never cut.
    let mut u = u0;
    u[3] -= 0.2;
    assert!(!protect_wings(a_p, &m, &x, &trim, &u0, &mut u));
    let mut u = u0;
    assert!(!protect_wings(a_p, &m, &x, &trim, &u0, &mut u));
    assert_eq!(u, u0);
    // Where the trim's own wing inputs are past the angle at the flown
    // state (here an angle of 0.05 rad, below where the trim's wings sit),
    // the limiter takes both wings' incidence below the trim's until their
    // peaks are back at it.
    let low = 0.05;
    assert!(peaks(&u0).iter().all(|(hi, _)| *hi > low + 0.03));
    let mut u = u0;
    assert!(protect_wings(low, &m, &x, &trim, &u0, &mut u));
    for (w, (hi, _)) in peaks(&u).iter().enumerate() {
        assert!((hi - low).abs() < 0.01, "wing {w}: peak α {hi}");
    }
    assert!(u[3] < u0[3] - 0.02, "the incidence is lowered");
    // In sideslip the morph DOF (dihedral) turns the active wing's stations
    // too: a share that stalls it is cut back like an incidence share.
    let t1 = TrimTarget { beta: -0.3, ..t0 };
    let g = Guidance::new(&m, GuidanceSettings::default(), &t1).unwrap();
    let trim = g.command().controls;
    let x = g.command().point().state(&m);
    let u0 = trim.values();
    let w = match trim.active {
        crate::dynamics::Side::Left => 0,
        crate::dynamics::Side::Right => 1,
    };
    let peak = |u: &[f64; N_INPUTS]| {
        m.station_flow(&x, &trim.with_values(u).inputs())
            .iter()
            .filter(|f| f.surface == w)
            .fold(f64::NEG_INFINITY, |p, f| p.max(f.alpha))
    };
    let pushed = [0.5, -0.5]
        .into_iter()
        .map(|d| {
            let mut u = u0;
            u[5] += d;
            u
        })
        .find(|u| peak(u) > a_p + 0.02);
    let mut u = pushed.expect("a morph share that stalls the active wing");
    assert!(protect_wings(a_p, &m, &x, &trim, &u0, &mut u));
    assert!((peak(&u) - a_p).abs() < 0.01, "peak α {}", peak(&u));
    assert!((u[5] - u0[5]).abs() > 0.01, "only what is past it is cut");
}

/// The air-motion matrix against the state matrix: a uniform gust `g` is
/// the aircraft moving at `−g` through still air as far as the
/// aerodynamics goes, and in straight flight (no body rates, so no
/// `ω × v` term) nothing else in the velocity and rate rows depends on
/// the velocity, so `E`'s velocity columns are `−A`'s there. And the gust
/// feed-forward cancels what it can: `B_v F + E_v` is small against `E_v`.
#[test]
fn the_gust_matrix_is_minus_the_velocity_columns_and_the_feedforward_cancels_it() {
    let m = model();
    for (alpha, beta) in [(0.0, 0.0), (0.1, 0.1), (0.15, -0.2)] {
        let t0 = TrimTarget {
            speed: 25.0,
            alpha,
            beta,
            roll: 0.0,
        };
        let g = Guidance::new(&m, GuidanceSettings::default(), &t0).unwrap();
        let point = g.command().point();
        let lin = continuous_model(&m, &point);
        let gm = gust_model(&m, &point);
        for i in 0..6 {
            for j in 0..3 {
                let (e, a) = (gm[(i, j)], lin.a[(i, j)]);
                assert!(
                    (e + a).abs() <= 1e-4 * a.abs().max(1.0),
                    "({alpha}, {beta}) row {i} col {j}: E {e} against −A {}",
                    -a
                );
            }
        }
        let d = Design::new(&m, &point, &FeedbackWeights::default(), 0.02).unwrap();
        let bv = lin.b.rows(0, 6).into_owned();
        let ev = gm.rows(0, 6).into_owned();
        let ff = gust_feedforward(&d, &gm).unwrap();
        let left = &bv * &ff + &ev;
        let ratio = left.norm() / ev.norm();
        assert!(ratio < 0.1, "({alpha}, {beta}): ‖B F + E‖/‖E‖ = {ratio}");
    }
}

/// Γ 0.3 inboard with the morph DOF `dof`.
fn inboard_settings(dof: MorphDof) -> GuidanceSettings {
    GuidanceSettings {
        morph: MorphConfig {
            gamma: 0.3,
            side: ConstraintSide::Inboard,
            dof,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// A frozen input: [`Reduction::for_failures`] names the inputs whose
/// channels are all frozen (the elevator; the active wing's morph DOF, not
/// the other wing's; the symmetric incidence only with both wings' stuck)
/// and drops one integrator per frozen input (pitch attitude for a
/// longitudinal input, yaw attitude for the rudder, roll attitude for a
/// wing input). Without the dropped integrator the design has no
/// stabilizing solution (five inputs cannot pin six integrated errors: the
/// iteration fails, or leaves a mode on the unit circle); with it the gain
/// is stabilizing, its frozen input's row and the dropped integrator's
/// column are zero, and the healthy design is unchanged by the reduction
/// machinery.
#[test]
fn a_design_without_a_frozen_input_drops_one_integrator_and_stabilizes() {
    use crate::guidance::actuator::CHANNELS;
    let m = model();
    let settings = inboard_settings(MorphDof::Sweep);
    let t = TrimTarget {
        speed: 25.0,
        alpha: -0.1,
        beta: 0.05,
        roll: 0.0,
    };
    let g = Guidance::new(&m, settings, &t).unwrap();
    let point = g.command().point();
    let fail = |chs: &[usize]| {
        let mut f = [false; CHANNELS];
        for &c in chs {
            f[c] = true;
        }
        Reduction::for_failures(&point.controls, &f)
    };
    assert!(fail(&[]).is_none());
    // Channels: 0 thrust, 1 elevator, 2 rudder, 3–5 left sweep, dihedral,
    // incidence, 6–8 the right ones. β > 0 inboard: the left wing sweeps.
    assert_eq!(point.controls.active, crate::dynamics::Side::Left);
    let r = fail(&[1]);
    assert_eq!(r.frozen, [false, true, false, false, false, false]);
    assert_eq!(r.dropped, [false, false, false, false, true, false]);
    let r = fail(&[3]);
    assert_eq!(r.frozen, [false, false, false, false, false, true]);
    assert_eq!(r.dropped, [false, false, false, true, false, false]);
    let r = fail(&[2]);
    assert_eq!(r.dropped, [false, false, false, false, false, true]);
    assert!(fail(&[6]).is_none(), "the constrained wing's sweep");
    assert!(fail(&[5]).is_none(), "one wing's incidence");
    let r = fail(&[5, 8]);
    assert_eq!(r.frozen, [false, false, false, true, true, false]);
    assert_eq!(r.dropped, [false, false, false, true, true, false]);
    let w = FeedbackWeights::default();
    for chs in [&[1usize][..], &[2], &[0], &[3], &[1, 3]] {
        let r = fail(chs);
        let kept = Reduction {
            dropped: [false; N_INT],
            ..r
        };
        // No solution, or one that leaves an integrator's mode on the
        // unit circle (seen: spectral radius 1 + 3e-15).
        if let Ok(d) = Design::reduced(&m, &point, &w, 0.02, &kept) {
            let rho = d.spectral_radius();
            assert!(rho > 1.0 - 1e-9, "{chs:?}: six integrators, ρ {rho}");
        }
        let d =
            Design::reduced(&m, &point, &w, 0.02, &r).unwrap_or_else(|e| panic!("{chs:?}: {e}"));
        assert!(d.spectral_radius() < 1.0, "{chs:?}");
        for j in (0..N_INPUTS).filter(|&j| r.frozen[j]) {
            let row = d.k.row(j).amax();
            assert!(row < 1e-9 * d.k.amax(), "{chs:?}: input {j} row {row:e}");
        }
        for i in (0..N_INT).filter(|&i| r.dropped[i]) {
            let col = d.k.column(N_CORE + i).amax();
            assert!(
                col < 1e-9 * d.k.amax(),
                "{chs:?}: integrator {i} column {col:e}"
            );
        }
    }
    let healthy = Design::new(&m, &point, &w, 0.02).unwrap();
    let none = Design::reduced(&m, &point, &w, 0.02, &Reduction::NONE).unwrap();
    assert_eq!(healthy, none);
}

/// In flight: a stuck elevator (or rudder, or thrust) is designed around
/// from the next tick (the design's [`Reduction`] names it, the feedback's
/// share in it stays zero instead of winding up against a channel that
/// does not move), the hold goes on within 0.05° in α and β, and clearing
/// the failure brings the full design back.
#[test]
fn a_frozen_channel_is_designed_around_in_flight_and_cleared() {
    use crate::guidance::actuator::FailureKind;
    let m = model();
    let settings = inboard_settings(MorphDof::Dihedral);
    let cfg = FlightConfig {
        dt: 0.02,
        dopri: DopriSettings::default(),
        actuator: crate::guidance::ActuatorModel::Perfect,
        feedback: Some(FeedbackSettings::default()),
    };
    let target = TrimTarget {
        speed: 25.0,
        alpha: 0.1,
        beta: 0.1,
        roll: 0.0,
    };
    // Channel, its feedback input.
    for (ch, input) in [(1usize, 1usize), (2, 2), (0, 0)] {
        let g = Guidance::new(&m, settings, &target).unwrap();
        let mut f = Flight::new(&m, g, cfg, 0.0);
        let fly = |f: &mut Flight, n: usize| {
            let mut last = None;
            for _ in 0..n {
                let tick = f.tick(
                    Command::Track(&target),
                    &Frame::default(),
                    true,
                    &[],
                    |_, _, _| {},
                );
                assert!(tick.departure.is_none(), "channel {ch}");
                last = tick.feedback;
            }
            last
        };
        fly(&mut f, 100);
        assert!(f.feedback().unwrap().design().unwrap().reduction.is_none());
        f.fail(ch, FailureKind::Stuck);
        let out = fly(&mut f, 1500).unwrap();
        let r = f.feedback().unwrap().design().unwrap().reduction;
        assert!(r.frozen[input], "channel {ch}: {r:?}");
        assert_eq!(r.dropped.iter().filter(|d| **d).count(), 1);
        assert!(
            out.delta[input].abs() < 1e-9,
            "channel {ch}: share {}",
            out.delta[input]
        );
        let s = FlightSnapshot::of(f.state());
        let err = (s.alpha - 0.1).abs().max((s.beta - 0.1).abs());
        assert!(
            err.to_degrees() < 0.05,
            "channel {ch}: {:.3}°",
            err.to_degrees()
        );
        f.clear_fault(ch);
        fly(&mut f, 5);
        assert!(f.feedback().unwrap().design().unwrap().reduction.is_none());
    }
}

/// A control the trim holds (`trim::HeldSurfaces`): its slot carries the
/// trim's flight-state freedom and moves no channel, so the reduction
/// freezes it (failed or not, as a hard-over is) and drops the integrator
/// of the freedom it gave up: the pitch attitude's for a held thrust (the
/// path angle), the airspeed's for a held elevator (the airspeed), the
/// heading's for a held rudder (the turn). The design on the held trim's
/// state is stabilizing with those rows and columns zero.
#[test]
fn a_held_control_is_frozen_and_drops_the_integrator_of_its_freedom() {
    use crate::guidance::actuator::CHANNELS;
    use crate::trim::{trim_two_angle, HeldSurfaces};
    let m = model();
    let settings = inboard_settings(MorphDof::Dihedral);
    let t = TrimTarget {
        speed: 25.0,
        alpha: 0.05,
        beta: 0.05,
        roll: 0.0,
    };
    let g = Guidance::new(&m, settings, &t).unwrap();
    let healthy = g.command().point();
    let c = healthy.controls;
    let w = FeedbackWeights::default();
    for (held, ch, slot, dropped) in [
        (
            HeldSurfaces {
                thrust: Some(c.thrust + 5.0),
                ..HeldSurfaces::NONE
            },
            0usize,
            0usize,
            4usize,
        ),
        (
            HeldSurfaces {
                elevator: Some(c.elevator - 0.01),
                ..HeldSurfaces::NONE
            },
            1,
            1,
            0,
        ),
        (
            HeldSurfaces {
                rudder: Some(c.rudder + 0.02),
                ..HeldSurfaces::NONE
            },
            2,
            2,
            5,
        ),
    ] {
        let cfg = crate::trim::MorphConfig { held, ..c.config };
        let guess = c.carried_to(cfg, t.beta);
        let point = trim_two_angle(&m, &t, &cfg, Some(&guess), &Default::default())
            .unwrap_or_else(|e| panic!("{held:?}: {e}"));
        for failed_ch in [false, true] {
            let mut f = [false; CHANNELS];
            f[ch] = failed_ch;
            let r = Reduction::for_failures(&point.controls, &f);
            let mut frozen = [false; N_INPUTS];
            frozen[slot] = true;
            let mut drop = [false; N_INT];
            drop[dropped] = true;
            assert_eq!(r.frozen, frozen, "{held:?}");
            assert_eq!(r.dropped, drop, "{held:?}");
            let d = Design::reduced(&m, &point, &w, 0.02, &r)
                .unwrap_or_else(|e| panic!("{held:?}: {e}"));
            assert!(d.spectral_radius() < 1.0, "{held:?}");
            assert!(d.k.row(slot).amax() < 1e-9 * d.k.amax(), "{held:?}");
        }
    }
}
