//! Branch labelling of a map: union–find over neighbouring points whose
//! controls are continuous, and where continuation stops between branches.

use super::*;

/// Largest control difference between two trims relative to the control
/// ranges (the active wing of `b` is brought to `a`'s side first).
pub(super) fn control_distance(
    a: &Controls,
    b: &Controls,
    limits: &[(&'static str, f64, f64); 6],
) -> f64 {
    let b = switch_side(b, a.active);
    let (va, vb) = (a.values(), b.values());
    (0..6)
        .map(|k| (va[k] - vb[k]).abs() / (limits[k].2 - limits[k].1).max(1e-12))
        .fold(0.0, f64::max)
}

pub(super) fn find(parent: &mut [usize], mut k: usize) -> usize {
    while parent[k] != k {
        parent[k] = parent[parent[k]];
        k = parent[k];
    }
    k
}

/// Where continuation from one feasible grid point towards an adjacent one on
/// another branch stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct BranchStop {
    /// Index of the starting point in [`TrimSpaceMap::points`].
    pub from: usize,
    /// Index of the neighbour.
    pub to: usize,
    /// The limiting control, `no_trim` (a fold: no trim with every control
    /// free) or `other_branch` (the path reaches the neighbour's target on a
    /// different solution).
    pub reason: &'static str,
}

/// Continue from grid point `from` to the target of grid point `to` in
/// steps of an eighth of the gap: `Ok(())` when it lands on `to`'s
/// solution, else why it stopped (see [`BranchStop::reason`]).
pub(super) fn walk_between(
    ctx: &Ctx<'_>,
    pts: &[MapPoint],
    limits: &[(&'static str, f64, f64); 6],
    from: usize,
    to: usize,
) -> Result<(), &'static str> {
    let (f, t) = (&pts[from], &pts[to]);
    let (Some(cf), Some(ct)) = (f.controls, t.controls) else {
        return Err("invalid");
    };
    let start = TrimPoint {
        target: ctx.target(f.alpha, f.beta),
        controls: cf,
        residual_norm: f.residual_norm,
        iterations: 0,
        evaluations: 0,
    };
    let gap = (f.alpha - t.alpha).abs().max((f.beta - t.beta).abs());
    let cold = ColdSettings {
        max_step: (gap / 8.0).max(1e-6),
        ..ctx.settings.cold(3)
    };
    let target = ctx.target(t.alpha, t.beta);
    match continue_two_angle(ctx.model, &start, &target, &ctx.config, &cold) {
        Ok(o) => match o.stop {
            None if control_distance(&ct, &o.last.controls, limits) < 1e-5 => Ok(()),
            None => Err("other_branch"),
            // The continuation's own check found the step onto the other
            // branch (trim::cold::follow).
            Some(TrimError::BranchJump { .. }) => Err("other_branch"),
            Some(e) => Err(MapPoint::from_result(t.alpha, t.beta, &Err(e)).limit_label()),
        },
        Err(_) => Err("invalid"),
    }
}

/// Label the trim branches of the feasible points (see
/// [`MapSettings::branches`]); returns the number of branches and where the
/// continuation between adjacent points of different branches stops.
pub(super) fn label_branches(
    ctx: &Ctx<'_>,
    alphas: &[f64],
    betas: &[f64],
    points: &mut [MapPoint],
    limits: &[(&'static str, f64, f64); 6],
    threads: usize,
) -> (usize, Vec<BranchStop>) {
    let (na, nb) = (alphas.len(), betas.len());
    let mut parent: Vec<usize> = (0..points.len()).collect();
    // A smooth step changes a control by about its range per rad at most
    // (measured: ≲ 0.8/rad); allow twice that per grid step.
    let step = |a: &[f64], i: usize| {
        let lo = if i > 0 { a[i] - a[i - 1] } else { 0.0 };
        let hi = if i + 1 < a.len() {
            a[i + 1] - a[i]
        } else {
            0.0
        };
        lo.max(hi)
    };
    let mut suspicious: Vec<(usize, usize)> = Vec::new();
    for ia in 0..na {
        for ib in 0..nb {
            let k = ia * nb + ib;
            let Some(ck) = points[k].controls else {
                continue;
            };
            for (ja, jb, h) in [
                (ia + 1, ib, step(alphas, ia)),
                (ia, ib + 1, step(betas, ib)),
            ] {
                if ja >= na || jb >= nb {
                    continue;
                }
                let q = ja * nb + jb;
                let Some(cq) = points[q].controls else {
                    continue;
                };
                if control_distance(&ck, &cq, limits) <= (2.0 * h).max(0.01) {
                    let (rk, rq) = (find(&mut parent, k), find(&mut parent, q));
                    parent[rk] = rq;
                } else {
                    suspicious.push((k, q));
                }
            }
        }
    }
    // Verify the suspicious edges on the rim of the origin's branch by fine
    // continuation (from the branch outward first), growing the branch until
    // no rim edge is left; other branches are joined by smooth edges only.
    let i0 = nearest_index(alphas, 0.0);
    let j0 = nearest_index(betas, 0.0);
    let origin = i0 * nb + j0;
    let mut stops = Vec::new();
    let mut done = vec![false; suspicious.len()];
    let mut growing = points[origin].feasible;
    while growing {
        let root = find(&mut parent, origin);
        let mut todo: Vec<(usize, usize, usize)> = Vec::new(); // (edge, from, to)
        for (e, &(k, q)) in suspicious.iter().enumerate() {
            if done[e] {
                continue;
            }
            let (rk, rq) = (find(&mut parent, k), find(&mut parent, q));
            match (rk == root, rq == root) {
                (true, true) => done[e] = true,
                (true, false) => todo.push((e, k, q)),
                (false, true) => todo.push((e, q, k)),
                _ => {}
            }
        }
        if todo.is_empty() {
            growing = false;
            continue;
        }
        let pts: &[MapPoint] = points;
        let chunks: Vec<Vec<(usize, usize, usize)>> = {
            let per = todo.len().div_ceil(threads.max(1)).max(1);
            todo.chunks(per).map(|c| c.to_vec()).collect()
        };
        // Each direction: Ok(()) joined, Err(label) where the path from
        // `from` stopped (a control, `no_trim`, or `other_branch` when it
        // reached the target on a different solution).
        let checked = run_parallel(threads, chunks, |edges| {
            edges
                .into_iter()
                .map(|(e, from, to)| {
                    let forward = walk_between(ctx, pts, limits, from, to);
                    let backward = match forward {
                        Ok(()) => Ok(()),
                        Err(_) => walk_between(ctx, pts, limits, to, from),
                    };
                    (e, from, to, forward, backward)
                })
                .collect::<Vec<_>>()
        });
        for (e, from, to, fw, bw) in checked.into_iter().flatten() {
            done[e] = true;
            if fw.is_ok() || bw.is_ok() {
                let (rk, rq) = (find(&mut parent, from), find(&mut parent, to));
                parent[rk] = rq;
            } else {
                for (f, t, r) in [(from, to, fw), (to, from, bw)] {
                    if let Err(reason) = r {
                        stops.push(BranchStop {
                            from: f,
                            to: t,
                            reason,
                        });
                    }
                }
            }
        }
    }
    // Number the components: the origin's first, then by size.
    let origin_root = points[origin].feasible.then(|| find(&mut parent, origin));
    let n = points.len();
    let mut size = vec![0usize; n];
    for (k, p) in points.iter().enumerate() {
        if p.feasible {
            size[find(&mut parent, k)] += 1;
        }
    }
    let mut roots: Vec<usize> = (0..n).filter(|&r| size[r] > 0).collect();
    roots.sort_by(|&a, &b| {
        let (oa, ob) = (Some(a) == origin_root, Some(b) == origin_root);
        ob.cmp(&oa).then(size[b].cmp(&size[a])).then(a.cmp(&b))
    });
    let mut id = vec![usize::MAX; n];
    for (i, &r) in roots.iter().enumerate() {
        // Without a feasible origin point there is no branch 0.
        id[r] = if origin_root.is_some() { i } else { i + 1 };
    }
    for (k, p) in points.iter_mut().enumerate() {
        if p.feasible {
            p.branch = Some(id[find(&mut parent, k)]);
        }
    }
    (roots.len(), stops)
}
