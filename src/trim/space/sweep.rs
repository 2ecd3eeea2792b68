//! The grid sweep of [`map_trim_space`]: the β = 0 column, the four
//! quadrants in parallel, the repair pass, then branch labelling.

use super::*;

/// Newton iterations of a probe from a distant solution.
pub(super) const PROBE_ITERATIONS: usize = 8;

/// Tried-from directions of a point (bit mask).
pub(super) const FROM_BETA_IN: u8 = 1;
pub(super) const FROM_BETA_OUT: u8 = 2;
pub(super) const FROM_ALPHA_IN: u8 = 4;
pub(super) const FROM_ALPHA_OUT: u8 = 8;

/// Shared, read-only context of one map.
pub(super) struct Ctx<'a> {
    pub(super) model: &'a Model,
    pub(super) config: MorphConfig,
    pub(super) speed: f64,
    pub(super) roll: f64,
    pub(super) settings: MapSettings,
}

impl Ctx<'_> {
    pub(super) fn target(&self, alpha: f64, beta: f64) -> TrimTarget {
        TrimTarget {
            speed: self.speed,
            alpha,
            beta,
            roll: self.roll,
        }
    }

    fn solve(
        &self,
        alpha: f64,
        beta: f64,
        guess: &Controls,
        cache: &mut TrimCache,
    ) -> Result<TrimPoint, TrimError> {
        let t = self.target(alpha, beta);
        trim_two_angle_cached(
            self.model,
            &t,
            &self.config,
            Some(guess),
            &self.settings.newton,
            cache,
        )
    }

    /// As [`Self::solve`] with at most [`PROBE_ITERATIONS`] Newton
    /// iterations (points with no feasible neighbour).
    fn probe(
        &self,
        alpha: f64,
        beta: f64,
        guess: &Controls,
        cache: &mut TrimCache,
    ) -> Result<TrimPoint, TrimError> {
        let newton = NewtonSettings {
            max_iter: self.settings.newton.max_iter.min(PROBE_ITERATIONS),
            ..self.settings.newton
        };
        let t = self.target(alpha, beta);
        trim_two_angle_cached(self.model, &t, &self.config, Some(guess), &newton, cache)
    }

    /// Sub-stepped continuation from a trim point (coarse grids).
    fn bridge(&self, from: &TrimPoint, alpha: f64, beta: f64) -> Option<TrimPoint> {
        let t = self.target(alpha, beta);
        let gap = (from.target.alpha - alpha)
            .abs()
            .max((from.target.beta - beta).abs());
        if gap <= self.settings.max_step * (1.0 + 1e-9) {
            return None;
        }
        let out = continue_two_angle(self.model, from, &t, &self.config, &self.settings.cold(2));
        match out {
            Ok(o) if o.stop.is_none() => Some(o.last),
            _ => None,
        }
    }
}

/// One solved entry during the sweep: the result plus the trim point (for
/// predictors and bridges).
#[derive(Clone)]
pub(super) struct Entry {
    point: MapPoint,
    trim: Option<TrimPoint>,
    tried: u8,
}

impl Entry {
    fn new(alpha: f64, beta: f64, r: Result<TrimPoint, TrimError>, tried: u8) -> Self {
        Entry {
            point: MapPoint::from_result(alpha, beta, &r),
            trim: r.ok(),
            tried,
        }
    }
    fn controls(&self) -> Option<&Controls> {
        self.trim.as_ref().map(|t| &t.controls)
    }
}

/// The β = 0 column: continuation in α outward from the origin over the
/// given α values (already in outward order).
pub(super) fn column_sweep(
    ctx: &Ctx<'_>,
    origin: &TrimPoint,
    origin_cache: &TrimCache,
    alphas: &[f64],
) -> Vec<(Entry, TrimCache)> {
    let mut out: Vec<(Entry, TrimCache)> = Vec::with_capacity(alphas.len());
    let mut last_ok = *origin;
    let mut last_cache = origin_cache.clone();
    let mut prev: Option<TrimPoint> = None; // the ok point before last_ok
    let mut last_was_ok = true;
    for &a in alphas {
        let mut cache = last_cache.clone();
        let mut err: Option<TrimError> = None;
        let mut res = None;
        // Secant predictor along α when the last two points are feasible.
        if let (true, Some(p)) = (last_was_ok, prev) {
            let da = last_ok.target.alpha - p.target.alpha;
            if da != 0.0 {
                let g = extrapolate(
                    &last_ok.controls,
                    &p.controls,
                    (a - last_ok.target.alpha) / da,
                );
                match ctx.solve(a, 0.0, &g, &mut cache) {
                    Ok(t) => res = Some(t),
                    Err(e) => note(&mut err, e),
                }
            }
        }
        if res.is_none() {
            let mut c2 = last_cache.clone();
            let r = if last_was_ok {
                ctx.solve(a, 0.0, &last_ok.controls, &mut c2)
            } else {
                ctx.probe(a, 0.0, &last_ok.controls, &mut c2)
            };
            keep(r, c2, &mut res, &mut cache, &mut err);
        }
        if res.is_none() && last_was_ok {
            if let Some(t) = ctx.bridge(&last_ok, a, 0.0) {
                res = Some(t);
                cache = TrimCache::default();
            }
        }
        match res {
            Some(t) => {
                prev = if last_was_ok { Some(last_ok) } else { None };
                last_ok = t;
                last_cache = cache.clone();
                last_was_ok = true;
                out.push((Entry::new(a, 0.0, Ok(t), FROM_ALPHA_IN), cache));
            }
            None => {
                last_was_ok = false;
                let e = err.expect("an attempt was made");
                out.push((
                    Entry::new(a, 0.0, Err(e), FROM_ALPHA_IN),
                    TrimCache::default(),
                ));
            }
        }
    }
    out
}

/// One quadrant: rows in outward α order (`rows[r]` = index into the column
/// and the α list), each row outward in β over `betas` (outward order).
/// Returns `entries[r][j]` for the β values (the column is not repeated).
pub(super) fn quadrant_sweep(
    ctx: &Ctx<'_>,
    column: &[(Entry, TrimCache)],
    rows: &[usize],
    alphas: &[f64],
    betas: &[f64],
    done: &dyn Fn(usize),
) -> Vec<Vec<Entry>> {
    let nb = betas.len();
    let active = betas
        .first()
        .map(|&b| ctx.config.active_wing(b))
        .unwrap_or(Side::Left);
    let mut out: Vec<Vec<Entry>> = Vec::with_capacity(rows.len());
    // The most recent feasible point of this quadrant (deep-infeasible
    // points start from it).
    let mut last_any: Option<TrimPoint> = None;
    for (r, &ia) in rows.iter().enumerate() {
        let a = alphas[ia];
        let (col, col_cache) = &column[ia];
        let col_c = col.controls().map(|c| switch_side(c, active));
        let prev_row = if r > 0 { Some(&out[r - 1]) } else { None };
        let prev_col_c = if r > 0 {
            column[rows[r - 1]]
                .0
                .controls()
                .map(|c| switch_side(c, active))
        } else {
            None
        };
        let mut row: Vec<Entry> = Vec::with_capacity(nb);
        let mut cache = if col.trim.is_some() {
            col_cache.clone()
        } else {
            TrimCache::default()
        };
        let mut last_ok_in_row: Option<TrimPoint> = col.trim;
        if let Some(t) = col.trim {
            last_any = Some(t);
        }
        for (j, &b) in betas.iter().enumerate() {
            // Inward neighbours: along β (j − 1, or the column) and along α.
            let left_entry: Option<&Entry> = if j > 0 { Some(&row[j - 1]) } else { None };
            let left: Option<Controls> = match left_entry {
                Some(e) => e.controls().copied(),
                None => col_c,
            };
            let left_trim: Option<TrimPoint> = match left_entry {
                Some(e) => e.trim,
                None => col.trim.map(|t| TrimPoint {
                    controls: switch_side(&t.controls, active),
                    ..t
                }),
            };
            let left2: Option<Controls> = match j {
                0 => None,
                1 => col_c,
                _ => row[j - 2].controls().copied(),
            };
            let below: Option<&Entry> = prev_row.map(|p| &p[j]);
            let below_c = below.and_then(|e| e.controls().copied());
            let below_left: Option<Controls> = match (prev_row, j) {
                (None, _) => None,
                (Some(_), 0) => prev_col_c,
                (Some(p), _) => p[j - 1].controls().copied(),
            };
            let mut tried = 0u8;
            let mut err: Option<TrimError> = None;
            let mut res: Option<TrimPoint> = None;
            // 1. Predictor: bilinear from the three inward neighbours, else a
            // secant along the row.
            let beta_at = |k: usize| if k == 0 { 0.0 } else { betas[k - 1] };
            let pred = match (left, below_c, below_left, left2) {
                (Some(l), Some(bc), Some(bl), _) => Some(bilinear(&l, &bc, &bl)),
                (Some(l), _, _, Some(l2)) => {
                    // Neighbours at β index j − 1 and j − 2 (0 = the column).
                    let (b1, b2) = (beta_at(j), beta_at(j.saturating_sub(1)));
                    let d = b1 - b2;
                    (d != 0.0).then(|| extrapolate(&l, &l2, (b - b1) / d))
                }
                _ => None,
            };
            if let Some(g) = pred {
                let mut c = cache.clone();
                let r = ctx.solve(a, b, &g, &mut c);
                keep(r, c, &mut res, &mut cache, &mut err);
                tried |= FROM_BETA_IN;
                if below_c.is_some() {
                    tried |= FROM_ALPHA_IN;
                }
            }
            // 2. The inward neighbour along β.
            if res.is_none() {
                if let Some(l) = left {
                    let mut c = cache.clone();
                    let r = ctx.solve(a, b, &l, &mut c);
                    keep(r, c, &mut res, &mut cache, &mut err);
                    tried |= FROM_BETA_IN;
                }
            }
            // 3. The inward neighbour along α.
            if res.is_none() {
                if let Some(bc) = below_c {
                    let mut c = TrimCache::default();
                    let r = ctx.solve(a, b, &bc, &mut c);
                    keep(r, c, &mut res, &mut cache, &mut err);
                    tried |= FROM_ALPHA_IN;
                }
            }
            // 4. Coarse grid: bridge from a feasible neighbour.
            if res.is_none() {
                let from = left_trim.or(below.and_then(|e| e.trim));
                if let Some(f) = from {
                    if let Some(t) = ctx.bridge(&f, a, b) {
                        res = Some(t);
                        cache = TrimCache::default();
                    }
                }
            }
            // 5. No feasible neighbour: probe from the last feasible
            // solution (fewer iterations: most such points are far outside).
            if res.is_none() && left.is_none() && below_c.is_none() {
                if let Some(f) = last_ok_in_row.or(last_any) {
                    let g = switch_side(&f.controls, active);
                    let mut c = TrimCache::default();
                    let r = ctx.probe(a, b, &g, &mut c);
                    keep(r, c, &mut res, &mut cache, &mut err);
                }
            }
            let entry = match res {
                Some(t) => {
                    last_ok_in_row = Some(t);
                    last_any = Some(t);
                    Entry::new(a, b, Ok(t), tried)
                }
                None => {
                    let e = err.unwrap_or(TrimError::NoConvergence {
                        iterations: 0,
                        residual_norm: f64::NAN,
                    });
                    Entry::new(a, b, Err(e), tried)
                }
            };
            row.push(entry);
            done(1);
        }
        out.push(row);
    }
    out
}

/// One attempt's outcome: a trim is kept with the cache it was solved
/// with; an error is noted.
fn keep(
    r: Result<TrimPoint, TrimError>,
    c: TrimCache,
    res: &mut Option<TrimPoint>,
    cache: &mut TrimCache,
    err: &mut Option<TrimError>,
) {
    match r {
        Ok(t) => {
            *res = Some(t);
            *cache = c;
        }
        Err(e) => note(err, e),
    }
}

/// Repair one β half in place: `half[ia][j]` (j = 0 nearest β = 0), with
/// the column for j = 0's inward neighbour.
pub(super) fn repair_half(
    ctx: &Ctx<'_>,
    column: &[(Entry, TrimCache)],
    half: &mut [Vec<Entry>],
    zero_row: usize,
) {
    let na = half.len();
    if na == 0 || half[0].is_empty() {
        return;
    }
    let nb = half[0].len();
    let active = ctx.config.active_wing(half[0][0].point.beta);
    for _pass in 0..16 {
        let mut changed = false;
        for ia in 0..na {
            for j in 0..nb {
                let e = &half[ia][j];
                if e.trim.is_some() || e.point.status == PointStatus::Invalid {
                    continue;
                }
                // Neighbours: (direction bit, controls).
                let mut cands: Vec<(u8, Controls)> = Vec::new();
                let in_bit_alpha = |from: usize| {
                    // Towards α = 0 is "inward".
                    let toward_zero = (from as isize - zero_row as isize).abs()
                        < (ia as isize - zero_row as isize).abs();
                    if toward_zero {
                        FROM_ALPHA_IN
                    } else {
                        FROM_ALPHA_OUT
                    }
                };
                let beta_in = if j > 0 {
                    half[ia][j - 1].controls().copied()
                } else {
                    column[ia].0.controls().map(|c| switch_side(c, active))
                };
                if let Some(c) = beta_in {
                    cands.push((FROM_BETA_IN, c));
                }
                if j + 1 < nb {
                    if let Some(c) = half[ia][j + 1].controls() {
                        cands.push((FROM_BETA_OUT, *c));
                    }
                }
                for nbr in [ia.wrapping_sub(1), ia + 1] {
                    if nbr < na {
                        if let Some(c) = half[nbr][j].controls() {
                            cands.push((in_bit_alpha(nbr), *c));
                        }
                    }
                }
                let (a, b) = (e.point.alpha, e.point.beta);
                let mut tried = e.tried;
                let mut found = None;
                for (bit, c) in cands {
                    if tried & bit != 0 {
                        continue;
                    }
                    tried |= bit;
                    if let Ok(t) = ctx.solve(a, b, &c, &mut TrimCache::default()) {
                        found = Some(t);
                        break;
                    }
                }
                let e = &mut half[ia][j];
                e.tried = tried;
                if let Some(t) = found {
                    *e = Entry::new(a, b, Ok(t), tried);
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
}

/// Repair the β = 0 column from its feasible neighbours: along α, then the
/// first β > 0 point, then the first β < 0 point (switched to the β ≥ 0
/// wing), until nothing changes.
pub(super) fn repair_column(
    ctx: &Ctx<'_>,
    column: &mut [(Entry, TrimCache)],
    halves: &[Vec<Vec<Entry>>; 2],
) {
    let na = column.len();
    let active = ctx.config.active_wing(0.0);
    // Sources already tried, per point: bit 0/1 the α neighbours, 2/3 the
    // β halves.
    let mut tried = vec![0u8; na];
    for _pass in 0..16 {
        let mut changed = false;
        for ia in 0..na {
            let e = &column[ia].0;
            if e.trim.is_some() || e.point.status == PointStatus::Invalid {
                continue;
            }
            let mut cands: Vec<(u8, Controls)> = Vec::new();
            for (bit, nbr) in [(1u8, ia.wrapping_sub(1)), (2, ia + 1)] {
                if let Some(c) = column.get(nbr).and_then(|c| c.0.controls()) {
                    cands.push((bit, *c));
                }
            }
            for (bit, h) in [4u8, 8].into_iter().zip(halves) {
                if let Some(c) = h.get(ia).and_then(|r| r.first()).and_then(|e| e.controls()) {
                    cands.push((bit, switch_side(c, active)));
                }
            }
            let a = e.point.alpha;
            let mut found = None;
            for (bit, c) in cands {
                if tried[ia] & bit != 0 {
                    continue;
                }
                tried[ia] |= bit;
                if let Ok(t) = ctx.solve(a, 0.0, &c, &mut TrimCache::default()) {
                    found = Some(t);
                    break;
                }
            }
            if let Some(t) = found {
                column[ia].0 = Entry::new(a, 0.0, Ok(t), column[ia].0.tried);
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
}

/// Run `tasks` on up to `threads` scoped worker threads; results in task order.
pub(super) fn run_parallel<T: Send, R: Send>(
    threads: usize,
    tasks: Vec<T>,
    f: impl Fn(T) -> R + Sync,
) -> Vec<R> {
    let n = tasks.len();
    let slots: Vec<Mutex<Option<T>>> = tasks.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let work = || loop {
        let k = next.fetch_add(1, Ordering::Relaxed);
        if k >= n {
            break;
        }
        let t = slots[k]
            .lock()
            .expect("task slot")
            .take()
            .expect("task once");
        let r = f(t);
        *results[k].lock().expect("result slot") = Some(r);
    };
    let workers = threads.clamp(1, n.max(1));
    if workers <= 1 {
        work();
    } else {
        std::thread::scope(|s| {
            for _ in 0..workers {
                s.spawn(work);
            }
        });
    }
    results
        .into_iter()
        .map(|m| m.into_inner().expect("result").expect("every task ran"))
        .collect()
}

pub(super) fn thread_count(settings: &MapSettings) -> usize {
    if settings.threads > 0 {
        settings.threads
    } else {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    }
}

/// Map the two-angle trim space over `spec`'s (α, β) grid by natural
/// continuation from the level trim at (0, 0) (see the module docs). With a
/// non-zero roll the seed is continued from (0, 0, 0) to (0, 0, roll); if
/// that seed cannot be trimmed (e.g. sweep control cannot hold a banked
/// wings-level state at α = 0), its error is returned.
/// `progress(done, total)` is called from the worker threads as grid points
/// are finished.
pub fn map_trim_space(
    model: &Model,
    spec: &GridSpec,
    settings: &MapSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<TrimSpaceMap, TrimError> {
    let alphas = sorted_axis(&spec.alphas, "alphas")?;
    let betas = sorted_axis(&spec.betas, "betas")?;
    let ctx = Ctx {
        model,
        config: spec.config,
        speed: spec.speed,
        roll: spec.roll,
        settings: *settings,
    };
    ctx.target(0.0, 0.0).validate()?;
    if !(settings.max_step.is_finite() && settings.max_step > 0.0) {
        return Err(TrimError::InvalidTarget {
            field: "max_step",
            value: settings.max_step,
            problem: "continuation step must be finite and > 0",
        });
    }
    let (na, nb) = (alphas.len(), betas.len());
    let total = na * nb;
    let counter = AtomicUsize::new(0);
    let done = |k: usize| {
        let d = counter.fetch_add(k, Ordering::Relaxed) + k;
        progress(d.min(total), total);
    };
    let threads = thread_count(settings);

    // Origin (with the target roll), and its Jacobian cache.
    let mut origin = origin_trim(model, spec.speed, &spec.config, &settings.newton)?;
    if spec.roll != 0.0 {
        origin = continue_two_angle(
            model,
            &origin,
            &ctx.target(0.0, 0.0),
            &spec.config,
            &settings.cold(5),
        )?
        .into_result()?;
    }
    let mut origin_cache = TrimCache::default();
    let origin = ctx
        .solve(0.0, 0.0, &origin.controls, &mut origin_cache)
        .unwrap_or(origin);

    // 1. The β = 0 column, up and down from α = 0.
    let up: Vec<usize> = (0..na).filter(|&i| alphas[i] >= 0.0).collect();
    let down: Vec<usize> = (0..na).rev().filter(|&i| alphas[i] < 0.0).collect();
    let zero_in_betas = betas.iter().position(|&b| b == 0.0);
    let col_parts = run_parallel(threads, vec![up.clone(), down.clone()], |idx| {
        let a: Vec<f64> = idx.iter().map(|&i| alphas[i]).collect();
        let r = column_sweep(&ctx, &origin, &origin_cache, &a);
        if zero_in_betas.is_some() {
            done(r.len());
        }
        r
    });
    let mut column: Vec<Option<(Entry, TrimCache)>> = vec![None; na];
    for (idx, part) in [&up, &down].into_iter().zip(col_parts) {
        for (&i, e) in idx.iter().zip(part) {
            column[i] = Some(e);
        }
    }
    let mut column: Vec<(Entry, TrimCache)> = column
        .into_iter()
        .map(|c| c.expect("every α on the column"))
        .collect();

    // 2. Quadrants.
    let pos: Vec<usize> = (0..nb).filter(|&j| betas[j] > 0.0).collect();
    let neg: Vec<usize> = (0..nb).rev().filter(|&j| betas[j] < 0.0).collect();
    let mut tasks = Vec::new();
    for rows in [&up, &down] {
        for cols in [&pos, &neg] {
            if !rows.is_empty() && !cols.is_empty() {
                tasks.push((rows.clone(), cols.clone()));
            }
        }
    }
    let quads = run_parallel(threads, tasks.clone(), |(rows, cols)| {
        let b: Vec<f64> = cols.iter().map(|&j| betas[j]).collect();
        quadrant_sweep(&ctx, &column, &rows, &alphas, &b, &done)
    });

    // Assemble the halves: half[ia][k] for the k-th β outward.
    let mut halves: [Vec<Vec<Entry>>; 2] = [Vec::new(), Vec::new()];
    for (h, cols) in [&pos, &neg].into_iter().enumerate() {
        if cols.is_empty() {
            continue;
        }
        let mut grid: Vec<Option<Vec<Entry>>> = vec![None; na];
        for ((rows, c), q) in tasks.iter().zip(&quads) {
            if c != cols {
                continue;
            }
            for (&ia, row) in rows.iter().zip(q) {
                grid[ia] = Some(row.clone());
            }
        }
        halves[h] = grid
            .into_iter()
            .map(|r| r.expect("every row mapped"))
            .collect();
    }

    // 3. Repair, one β half per thread.
    let zero_row = up.first().copied().unwrap_or(na.saturating_sub(1));
    if settings.repair {
        let hs: Vec<Vec<Vec<Entry>>> = halves.into_iter().collect();
        let repaired = run_parallel(threads, hs, |mut h| {
            repair_half(&ctx, &column, &mut h, zero_row);
            h
        });
        let mut it = repaired.into_iter();
        halves = [it.next().unwrap_or_default(), it.next().unwrap_or_default()];
        repair_column(&ctx, &mut column, &halves);
    }

    // Assemble the grid.
    let blank = MapPoint::from_result(
        0.0,
        0.0,
        &Err(TrimError::NoConvergence {
            iterations: 0,
            residual_norm: f64::NAN,
        }),
    );
    let mut points = vec![blank; total];
    for ia in 0..na {
        if let Some(j0) = zero_in_betas {
            points[ia * nb + j0] = column[ia].0.point;
        }
        for (h, cols) in [&pos, &neg].into_iter().enumerate() {
            for (k, &j) in cols.iter().enumerate() {
                points[ia * nb + j] = halves[h][ia][k].point;
            }
        }
    }
    let limits = control_limits(model, &spec.config, spec.speed);
    let (branches, branch_stops) = if settings.branches {
        label_branches(&ctx, &alphas, &betas, &mut points, &limits, threads)
    } else {
        (0, Vec::new())
    };
    progress(total, total);
    Ok(TrimSpaceMap {
        spec: GridSpec {
            alphas,
            betas,
            ..spec.clone()
        },
        points,
        origin,
        limits,
        branches,
        branch_stops,
    })
}
