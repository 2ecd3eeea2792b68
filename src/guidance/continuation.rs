//! The guidance's trim continuation: one warm-started solve with a
//! continuity bound ([`Guidance::solve_within`]), the continuation towards
//! a target in bounded sub-steps that stops at a control limit or the
//! branch fold ([`Guidance::continue_towards`]), and the choice of the
//! sweep branch where a trim leaves zero sweep
//! ([`Guidance::choose_sweep_side`]) and again where the sweep limit
//! clamps it ([`Guidance::switch_sweep_side`]).

use super::*;

/// Sweep (rad) below which a trim counts as at zero sweep, where the sign
/// of the sweep is chosen ([`Guidance::choose_sweep_side`]).
pub(super) const SWEEP_SIDE_CHOICE: f64 = 0.05;

/// How far from level flight (rad) the two sweep branches are compared
/// ([`Guidance::choose_sweep_side`]).
const SWEEP_SIDE_REACH: f64 = 0.35;

/// The continuation step of that comparison, rad.
const SWEEP_SIDE_STEP: f64 = 0.02;

/// How much further (rad, summed over the two probes) the other sweep
/// branch must reach to be taken: switching branches moves the sweep by a
/// finite step at once (seen: a switch for 0.005 rad of reach, onto a
/// trim at −0.008 sweep, departed at 25 m/s Γ 0.3 outboard).
const SWEEP_SIDE_GAIN: f64 = 0.05;

/// A way round a fold of the sweep branch: the command goes to level
/// flight, along the symmetric plane to the target's α, and out in β to
/// the target ([`Guidance::plan_detour`]). The waypoints follow the target
/// (a ramped step moves it while the way is flown).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Detour {
    /// The next waypoint of [`detour_via`] (0: level flight, 1: β = 0 at
    /// the target's α); past the last the way ends and the target is aimed
    /// at.
    pub(super) next: usize,
    /// The sign of the target's sideslip it was planned for.
    pub(super) sign: f64,
    /// The waypoint aimed at last tick.
    pub(super) aimed: TrimTarget,
}

/// The waypoints of a [`Detour`] to `to`.
fn detour_via(to: &TrimTarget) -> [TrimTarget; 2] {
    [level_of(to), TrimTarget { beta: 0.0, ..*to }]
}

/// The outcome of one continuation ([`Guidance::continue_towards`]).
pub(super) struct Continuation {
    /// The last trim reached.
    pub(super) base: TrimPoint,
    /// The target itself was reached.
    pub(super) reached: bool,
    /// A solve failed on the way.
    pub(super) failed_any: bool,
    /// The control limit met, if a limit stopped the way.
    pub(super) limiting: Option<Limit>,
    /// Trim solves made.
    pub(super) solves: u32,
}

impl Guidance<'_> {
    pub(super) fn solve(
        &mut self,
        target: &TrimTarget,
        from: &TrimPoint,
    ) -> Result<TrimPoint, TrimError> {
        self.solve_within(target, from, self.settings.max_jump_ratio)
    }

    /// [`Self::solve`] with a given continuity bound: a converged solution
    /// whose controls moved more than `ratio` per radian of target motion
    /// (plus 0.02 rad) counts as another branch.
    pub(super) fn solve_within(
        &mut self,
        target: &TrimTarget,
        from: &TrimPoint,
        ratio: f64,
    ) -> Result<TrimPoint, TrimError> {
        let warm = trim_two_angle_cached(
            &self.model,
            target,
            &self.settings.morph,
            Some(&from.controls),
            &self.settings.newton,
            &mut self.cache,
        );
        // Sweep is a quadratic yaw effector about zero sweep: from a trim at
        // (near) zero sweep the warm Newton meets a singular Jacobian. The
        // cold solve starts off that point and keeps the least sweep
        // (trim::cold); it is tried there only, as it costs several solves.
        let p = match warm {
            Err(TrimError::NoConvergence { .. })
                if self.settings.morph.dof == MorphDof::Sweep
                    && from.controls.morph.abs() < 0.05 =>
            {
                let cold = ColdSettings {
                    newton: self.settings.newton,
                    ..ColdSettings::default()
                };
                solve_cold(&self.model, target, &self.settings.morph, &cold)?
            }
            r => r?,
        };
        // Continuity: a converged solution whose controls jumped is on
        // another branch (the continuation stepped over a fold).
        let (a, b) = (&from.controls, &p.controls);
        let jump = a.jump(b);
        let step = distance(&from.target, &p.target).max(1e-3);
        if a.active == b.active && jump > ratio * step + 0.02 {
            return Err(TrimError::BranchJump {
                jump,
                step,
                iterations: p.iterations,
                residual_norm: p.residual_norm,
            });
        }
        Ok(p)
    }

    /// Natural continuation from `from` towards `target` in sub-steps of at
    /// most `max_substep` (at most `max_substeps`), bisecting towards the
    /// edge at the first failure.
    pub(super) fn continue_towards(
        &mut self,
        from: TrimPoint,
        target: &TrimTarget,
    ) -> Continuation {
        let mut solves = 0u32;
        let mut base = from;
        let mut limiting: Option<Limit> = None;
        let mut reached = false;
        let mut failed_any = false;
        let d = distance(&base.target, target).max((base.target.speed - target.speed).abs() / 5.0);
        let n =
            ((d / self.settings.max_substep).ceil() as usize).clamp(1, self.settings.max_substeps);
        let start = base.target;
        let step_len = if d > 0.0 {
            (self.settings.max_substep / d).min(1.0)
        } else {
            1.0
        };
        for k in 1..=n {
            let s = if k == n && (k as f64) * step_len >= 1.0 - 1e-12 {
                1.0
            } else {
                (k as f64 * step_len).min(1.0)
            };
            let goal = if s >= 1.0 {
                *target
            } else {
                lerp(&start, target, s)
            };
            solves += 1;
            match self.solve(&goal, &base) {
                Ok(p) => {
                    base = p;
                    if s >= 1.0 {
                        reached = true;
                        break;
                    }
                }
                Err(e) => {
                    failed_any = true;
                    if let TrimError::OutsideTrimSpace {
                        limiting_control, ..
                    } = e
                    {
                        limiting = Some(limiting_control);
                    }
                    // Bisect between the last feasible point and the failure.
                    let (mut lo, mut hi) = (base.target, goal);
                    for _ in 0..self.settings.bisections {
                        let mid = lerp(&lo, &hi, 0.5);
                        solves += 1;
                        match self.solve(&mid, &base) {
                            Ok(p) => {
                                base = p;
                                lo = mid;
                            }
                            Err(e) => {
                                if let TrimError::OutsideTrimSpace {
                                    limiting_control, ..
                                } = e
                                {
                                    limiting = Some(limiting_control);
                                }
                                hi = mid;
                            }
                        }
                    }
                    break;
                }
            }
        }
        Continuation {
            base,
            reached,
            failed_any,
            limiting,
            solves,
        }
    }

    /// Sweep is a quadratic effector about zero: a trim leaving zero sweep
    /// can take either sign, and the two branches reach different parts of
    /// the trim space (at 50 m/s, Γ 0.3 inboard, the sideslip trims at α
    /// −0.15…−0.25 are on positive sweep only; the negative branch meets the
    /// sweep limit before them). When the commanded trim leaves zero sweep,
    /// a trim of the other sign at the same target is solved too (from a
    /// guess of the same size, at least 0.3 rad), both are continued in
    /// small steps along the ray from level flight through the requested
    /// target and along β outwards at its α, each out to
    /// [`SWEEP_SIDE_REACH`], and the other is taken only when it gets
    /// [`SWEEP_SIDE_GAIN`] further in sum (the way a step or a setpoint is
    /// going) at a finite sweep of its own; otherwise the continuation's
    /// trim is kept. The solves it took.
    pub(super) fn choose_sweep_side(
        &mut self,
        base: &mut TrimPoint,
        requested: &TrimTarget,
    ) -> u32 {
        let level = level_of(requested);
        let d = distance(&level, requested);
        if d < 1e-6 {
            return 0;
        }
        let far = lerp(&level, requested, SWEEP_SIDE_REACH / d);
        let p = *base;
        let Some(q) = self.other_sign_trim(&p, &p.target) else {
            return 1;
        };
        // The other probe: along β outwards at the target's α (the
        // sideslip a branch can still trim; the small-sweep branch folds).
        let wide = TrimTarget {
            beta: requested.beta.signum() * SWEEP_SIDE_REACH,
            ..*requested
        };
        let gap = |c: &Continuation, to: &TrimTarget| {
            if c.reached {
                0.0
            } else {
                distance(&c.base.target, to)
            }
        };
        // In small steps: a 0.05-rad step hops onto the other branch within
        // the continuity bound (near zero sweep even these can; keeping each
        // probe on its sign was tried, README "The holding map").
        let saved = self.settings;
        self.settings.max_substep = SWEEP_SIDE_STEP;
        self.settings.max_substeps = (SWEEP_SIDE_REACH / SWEEP_SIDE_STEP).ceil() as usize + 1;
        let mut solves = 1;
        let mut total = [0.0; 2];
        for (i, from) in [p, q].into_iter().enumerate() {
            for to in [far, wide] {
                let c = self.continue_towards(from, &to);
                solves += c.solves;
                total[i] += gap(&c, &to);
            }
        }
        self.settings = saved;
        if total[1] < total[0] - SWEEP_SIDE_GAIN {
            *base = q;
        }
        solves
    }

    /// Clamped by the sweep limit, the other sign of sweep may trim the
    /// target: the branch chosen on leaving zero sweep (from targets near
    /// level flight, where both signs reach equally far) is not always the
    /// one that reaches it. The other sign is found half-way along the ray
    /// from level flight to `target` (a trim of the other sign from a guess
    /// of the same size, at least 0.3 rad) and continued from there to
    /// `target`; when that gets there, at a finite sweep of its own on the
    /// same active wing, it replaces the clamped continuation. (Solved at
    /// `target` directly, from the clamped trim's controls, the same guess
    /// converged on a trim with the wing stalled and departed.)
    pub(super) fn switch_sweep_side(&mut self, run: &mut Continuation, target: &TrimTarget) {
        let p = run.base;
        let half = lerp(&level_of(target), target, 0.5);
        run.solves += 1;
        let Some(q) = self.other_sign_trim(&p, &half) else {
            return;
        };
        let c = self.continue_towards(q, target);
        run.solves += c.solves;
        if c.reached && other_sign(&p.controls, &c.base.controls) {
            *run = Continuation {
                solves: run.solves,
                ..c
            };
        }
    }

    /// The target the command aims at this tick: `target`, or on a way
    /// round a fold ([`Self::plan_detour`]) its next waypoint not yet
    /// reached. A target that turns, or whose sideslip changes sign or
    /// vanishes, drops the way.
    pub(super) fn detour_aim(&mut self, target: &TrimTarget) -> TrimTarget {
        let Some(d) = &mut self.detour else {
            return *target;
        };
        if target.roll != 0.0 || target.beta * d.sign <= 0.0 {
            self.detour = None;
            return *target;
        }
        if d.next < 2 && distance(&self.last.target, &d.aimed) < 1e-9 {
            d.next += 1;
        }
        if d.next >= 2 {
            self.detour = None;
            return *target;
        }
        d.aimed = detour_via(target)[d.next];
        d.aimed
    }

    /// Sweep trims reached along different paths lie on different
    /// branches: the straight way from level flight to (0.1, 0.025) at
    /// 50 m/s, Γ 0 inboard, leaves zero sweep on a positive sweep whose
    /// branch folds at α 0.037 (sweep 0.42), while out in β from the
    /// symmetric trim at α 0.1 (the trim-space map's way, row by row from
    /// β = 0) the sweep grows smoothly to −0.52. Stopped by a fold, a
    /// wings-level target off the symmetric plane is tried that way from
    /// `p`, the point flown: back to level flight, along β = 0 (symmetric
    /// trims at zero sweep, where both signs meet) to the target's α, and
    /// out in β, each leg in 0.02-rad steps. When all three
    /// reach their ends the way is flown (at the slew rate, one leg after
    /// the other, the waypoints following the target); otherwise `None`.
    /// The solves it took.
    pub(super) fn plan_detour(&mut self, p: &TrimPoint, to: &TrimTarget) -> (Option<Detour>, u32) {
        if to.beta == 0.0 || to.roll != 0.0 || p.target.roll != 0.0 {
            return (None, 0);
        }
        let via = detour_via(to);
        let saved = self.settings;
        self.settings.max_substep = SWEEP_SIDE_STEP;
        self.settings.max_substeps = 1000;
        // Out of zero sweep the sweep grows like the root of β (the sweep
        // moves 0.29 rad in the first 0.01 of β at 50 m/s, Γ 0): the
        // looser continuity bound of the held point's steps, as in flight.
        self.settings.max_jump_ratio = HELD_JUMP_RATIO;
        let mut from = *p;
        let mut solves = 0;
        let mut ok = true;
        for leg in [via[0], via[1], *to] {
            let c = self.continue_towards(from, &leg);
            solves += c.solves;
            if !c.reached {
                ok = false;
                break;
            }
            from = c.base;
        }
        self.settings = saved;
        let d = ok.then_some(Detour {
            next: 0,
            sign: to.beta.signum(),
            aimed: via[0],
        });
        (d, solves)
    }

    /// The trim at `at` on the other sign of sweep from `p`'s: solved from
    /// `p`'s controls with the sweep mirrored (at least 0.3 rad), kept when
    /// it lands on the other sign at a finite sweep on the same active wing
    /// (a solve that lands back near zero is the same branch).
    fn other_sign_trim(&mut self, p: &TrimPoint, at: &TrimTarget) -> Option<TrimPoint> {
        let guess = Controls {
            morph: -p.controls.morph.signum() * p.controls.morph.abs().max(0.3),
            ..p.controls
        };
        trim_two_angle_cached(
            &self.model,
            at,
            &self.settings.morph,
            Some(&guess),
            &self.settings.newton,
            &mut self.cache,
        )
        .ok()
        .filter(|q| other_sign(&p.controls, &q.controls))
    }
}

/// `q` is on the other sign of sweep from `p`, at a finite sweep, on the
/// same active wing.
fn other_sign(p: &Controls, q: &Controls) -> bool {
    q.morph * p.morph < 0.0 && q.morph.abs() >= SWEEP_SIDE_CHOICE && q.active == p.active
}
