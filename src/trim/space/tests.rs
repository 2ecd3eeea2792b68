use super::*;
use crate::aircraft::Aircraft;
use crate::trim::cold::{solve_cold, solve_cold_pitch_plane};
use crate::trim::ConstraintSide;
use std::sync::OnceLock;

fn model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(|| Model::new(&Aircraft::default()).unwrap())
}

fn config(gamma: f64, side: ConstraintSide, dof: MorphDof) -> MorphConfig {
    MorphConfig {
        gamma,
        side,
        dof,
        held_sweep: 0.0,
        held: Default::default(),
    }
}

/// The test map: 25 m/s, Γ = 0, inboard, dihedral; α ∈ [−0.6, 0.6] and
/// β ∈ [−0.5, 0.5] in 0.05 rad steps (β-symmetric grid).
fn base_map() -> &'static TrimSpaceMap {
    static MAP: OnceLock<TrimSpaceMap> = OnceLock::new();
    MAP.get_or_init(|| {
        let cfg = config(0.0, ConstraintSide::Inboard, MorphDof::Dihedral);
        let spec = GridSpec::uniform((-0.6, 0.6), 25, (-0.5, 0.5), 21, 25.0, cfg);
        map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {}).unwrap()
    })
}

/// ‖(v̇, ω̇)‖ re-evaluated from the controls through `Model::rhs`, with
/// the state built independently of the trim code.
fn residual(m: &Model, speed: f64, alpha: f64, beta: f64, roll: f64, c: &Controls) -> f64 {
    crate::trim::check::residual(m, speed, alpha, beta, roll, c)
}

fn within_limits(map: &TrimSpaceMap, c: &Controls) -> bool {
    c.values()
        .iter()
        .zip(&map.limits)
        .all(|(v, (_, lo, hi))| *v >= lo - 1e-12 && *v <= hi + 1e-12)
}

#[test]
fn every_feasible_point_is_a_trim_within_the_limits() {
    let map = base_map();
    let mut n = 0;
    for p in map.points.iter().filter(|p| p.feasible) {
        let c = p.controls.expect("feasible points carry controls");
        let r = residual(model(), 25.0, p.alpha, p.beta, 0.0, &c);
        assert!(r <= 1e-8, "({}, {}): residual {r:e}", p.alpha, p.beta);
        assert!(within_limits(map, &c), "({}, {}) {c:?}", p.alpha, p.beta);
        assert_eq!(c.active, map.spec.config.active_wing(p.beta));
        n += 1;
    }
    assert!(n > 50, "only {n} feasible points");
    for p in map.points.iter().filter(|p| !p.feasible) {
        assert!(p.controls.is_none() && p.branch.is_none());
    }
}

#[test]
fn the_map_is_a_bounded_region_around_the_origin() {
    let map = base_map();
    let (na, nb) = map.shape();
    let i0 = nearest_index(&map.spec.alphas, 0.0);
    let j0 = nearest_index(&map.spec.betas, 0.0);
    assert_eq!(map.spec.alphas[i0], 0.0);
    assert_eq!(map.spec.betas[j0], 0.0);
    let o = map.at(i0, j0);
    assert!(o.feasible && o.on_origin_branch());
    // A neighbourhood of the origin is feasible, on the origin branch.
    for (di, dj) in [(-1, 0), (1, 0), (0, -1), (0, 1), (2, 2), (-2, -2)] {
        let p = map.at((i0 as isize + di) as usize, (j0 as isize + dj) as usize);
        assert!(p.on_origin_branch(), "{p:?}");
    }
    // Bounded: infeasible points on the grid edge, with named limits.
    let edge: Vec<&MapPoint> = (0..na)
        .flat_map(|i| [map.at(i, 0), map.at(i, nb - 1)])
        .chain((0..nb).flat_map(|j| [map.at(0, j), map.at(na - 1, j)]))
        .collect();
    let infeasible = edge.iter().filter(|p| !p.feasible).count();
    assert!(
        infeasible > edge.len() / 2,
        "{infeasible} of {}",
        edge.len()
    );
    let named = map
        .points
        .iter()
        .filter(|p| p.status == PointStatus::Limited)
        .filter(|p| {
            matches!(
                p.limiting_control.map(Limit::name),
                Some(
                    "thrust"
                        | "elevator"
                        | "rudder"
                        | "incidence_sym"
                        | "incidence_asym"
                        | "dihedral"
                )
            )
        })
        .count();
    assert!(named > 20, "{named} named limits");
    let e = map.extents();
    let ob = &e.origin_branch;
    assert!(ob.points >= 20 && ob.points < na * nb / 2, "{ob:?}");
    assert!(ob.alpha_max.unwrap() > 0.1 && ob.alpha_max.unwrap() < 0.6);
    assert!(ob.alpha_min.unwrap() < -0.1 && ob.alpha_min.unwrap() > -0.6);
    assert!(ob.beta_abs_max.unwrap() > 0.1 && ob.beta_abs_max.unwrap() < 0.5);
    // The origin branch ends at negative α on the elevator limit.
    assert!(ob.edge_limits.iter().any(|l| l.control == "elevator"));
    // The boundary outline is closed and lies on the grid.
    let b = map.boundary_of(Region::OriginBranch);
    assert!(b.polygon.len() > 4);
    assert_eq!(b.polygon.first(), b.polygon.last());
    let row0 = b.rows[i0];
    assert!(row0.beta_min.unwrap() < 0.0 && row0.beta_max.unwrap() > 0.0);
    // The summary serializes (for --json).
    let j = serde_json::to_value(&e).unwrap();
    assert!(j["origin_branch"]["alpha_max"].is_number());
}

#[test]
fn the_map_is_mirror_symmetric_in_sideslip() {
    let map = base_map();
    let (na, nb) = map.shape();
    let mut compared = 0;
    for ia in 0..na {
        for ib in 0..nb {
            let (p, q) = (map.at(ia, ib), map.at(ia, nb - 1 - ib));
            assert_eq!(p.beta, -q.beta);
            assert_eq!(p.feasible, q.feasible, "({}, ±{})", p.alpha, p.beta);
            assert_eq!(p.status, q.status, "({}, ±{})", p.alpha, p.beta);
            // (Other branches are numbered by size; mirror images tie.)
            let on = |p: &MapPoint| p.on_origin_branch();
            assert_eq!(on(p), on(q), "({}, ±{})", p.alpha, p.beta);
            let (Some(a), Some(b)) = (p.controls, q.controls) else {
                continue;
            };
            if p.beta == 0.0 {
                assert!(a.rudder.abs() < 1e-9 && a.incidence_asym.abs() < 1e-9);
                continue;
            }
            assert_ne!(a.active, b.active);
            let tol = 1e-6;
            let close = |x: f64, y: f64| (x - y).abs() <= tol * (1.0 + x.abs());
            assert!(close(a.thrust, b.thrust), "{a:?} vs {b:?}");
            assert!(close(a.elevator, b.elevator), "{a:?} vs {b:?}");
            assert!(close(a.incidence_sym, b.incidence_sym), "{a:?} vs {b:?}");
            assert!(close(a.morph, b.morph), "{a:?} vs {b:?}");
            assert!(close(a.rudder, -b.rudder), "{a:?} vs {b:?}");
            assert!(close(a.incidence_asym, -b.incidence_asym), "{a:?} vs {b:?}");
            compared += 1;
        }
    }
    assert!(compared > 50);
}

#[test]
fn continuation_and_cold_solves_agree_inside_the_space() {
    let map = base_map();
    let cfg = map.spec.config;
    let s = ColdSettings::default();
    let mut n = 0;
    for (a, b) in [
        (0.1, 0.1),
        (0.2, -0.2),
        (-0.1, 0.15),
        (0.0, 0.25),
        (0.15, -0.05),
    ] {
        let ia = nearest_index(&map.spec.alphas, a);
        let ib = nearest_index(&map.spec.betas, b);
        let p = map.at(ia, ib);
        assert!(p.on_origin_branch(), "({a}, {b}) {p:?}");
        let t = TrimTarget {
            speed: 25.0,
            alpha: p.alpha,
            beta: p.beta,
            roll: 0.0,
        };
        let cold = solve_cold(model(), &t, &cfg, &s).unwrap();
        let (c, m) = (cold.controls, p.controls.unwrap());
        assert_eq!(c.active, m.active);
        let d = c
            .values()
            .iter()
            .zip(m.values())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-6, "({a}, {b}): {c:?} vs {m:?}");
        assert!(residual(model(), 25.0, t.alpha, t.beta, 0.0, &c) <= 1e-8);
        n += 1;
    }
    assert_eq!(n, 5);
}

#[test]
fn an_out_of_reach_target_names_the_limiting_control() {
    let cfg = config(0.0, ConstraintSide::Inboard, MorphDof::Dihedral);
    let s = ColdSettings::default();
    // Far nose-down: the elevator runs out (the paper's Fig. 4 bound).
    let t = TrimTarget::level(25.0, -0.5);
    match solve_cold(model(), &t, &cfg, &s) {
        Err(TrimError::OutsideTrimSpace {
            limiting_control,
            best,
            ..
        }) => {
            assert_eq!(limiting_control.name(), "elevator");
            assert!(best.elevator.abs() > 0.86, "{best:?}");
        }
        other => panic!("expected OutsideTrimSpace, got {other:?}"),
    }
    // Far sideslip at moderate α: the rudder runs out.
    let t = TrimTarget {
        speed: 25.0,
        alpha: 0.1,
        beta: 0.45,
        roll: 0.0,
    };
    match solve_cold(model(), &t, &cfg, &s) {
        Err(TrimError::OutsideTrimSpace {
            limiting_control, ..
        }) => assert_eq!(limiting_control.name(), "rudder"),
        other => panic!("expected OutsideTrimSpace, got {other:?}"),
    }
    // The pitch-plane variant says the same at α = −0.5.
    match solve_cold_pitch_plane(model(), 25.0, -0.5, 0.0, &s) {
        Err(TrimError::OutsideTrimSpace {
            limiting_control, ..
        }) => assert_eq!(limiting_control.name(), "elevator"),
        other => panic!("expected OutsideTrimSpace, got {other:?}"),
    }
    // And the map agrees at those points.
    let map = base_map();
    let ia = nearest_index(&map.spec.alphas, -0.5);
    let p = map.at(ia, nearest_index(&map.spec.betas, 0.0));
    assert_eq!(p.limiting_control.map(Limit::name), Some("elevator"));
}

#[test]
fn the_pitch_plane_map_follows_the_elevator_held_branch() {
    let alphas = linspace(-0.4, 0.4, 33);
    let pp = map_pitch_plane(model(), 25.0, &alphas, 0.0, &MapSettings::default()).unwrap();
    for p in pp.points.iter().filter(|p| p.feasible) {
        let c = p.controls.unwrap();
        assert!(residual(model(), 25.0, p.alpha, 0.0, 0.0, &c) <= 1e-8);
    }
    let e = pp.extents();
    // Level flight at α = 0, and a contiguous range around it that
    // ends at negative α on the elevator.
    assert!(e.alpha_max.unwrap() >= 0.2 && e.alpha_min.unwrap() <= -0.2);
    assert_eq!(e.lower_limit.as_deref(), Some("elevator"));
    // On the continued branch the tail lift is held by the elevator and
    // the wing angle of attack by the incidence: α + i stays near its
    // level value and thrust stays near the level-flight drag.
    let level = pp.points[16].controls.unwrap();
    assert_eq!(pp.points[16].alpha, 0.0);
    for p in pp
        .points
        .iter()
        .filter(|p| p.feasible && p.alpha.abs() <= 0.2)
    {
        let c = p.controls.unwrap();
        let wing = p.alpha + c.incidence_sym;
        assert!((wing - level.incidence_sym).abs() < 0.03, "{p:?}");
        assert!(c.thrust < 1.2 * level.thrust, "{p:?}");
    }
    let csv = pp.to_csv();
    assert_eq!(csv.lines().count(), 34);
}

#[test]
fn csv_has_every_point_and_the_documented_columns() {
    let map = base_map();
    let csv = map.to_csv();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "alpha_rad",
        "beta_rad",
        "feasible",
        "limiting_control",
        "residual_norm",
        "iterations",
        "thrust_n",
        "elevator_rad",
        "rudder_rad",
        "incidence_sym_rad",
        "incidence_asym_rad",
        "morph_rad",
        "left_dihedral_rad",
        "right_incidence_rad",
        "active_wing",
    ] {
        assert!(header.contains(&col), "{col}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), map.points.len());
    assert!(rows.iter().all(|r| r.len() == header.len()));
}

#[test]
fn plots_are_written() {
    let dir = std::env::temp_dir().join(format!("morphwing-space-{}", std::process::id()));
    let files = base_map().write_plots(&dir).unwrap();
    assert_eq!(files.len(), 7);
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        assert!(text.starts_with("<svg") || text.contains("<svg"), "{f:?}");
    }
    let pp = map_pitch_plane(
        model(),
        25.0,
        &linspace(-0.3, 0.3, 13),
        0.0,
        &MapSettings::default(),
    )
    .unwrap();
    let f = dir.join("pitch_plane.svg");
    pp.write_plot(&f).unwrap();
    assert!(std::fs::metadata(&f).unwrap().len() > 1000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_grids_are_refused() {
    let cfg = MorphConfig::default();
    let mut spec = GridSpec::uniform((-0.1, 0.1), 3, (-0.1, 0.1), 3, 25.0, cfg);
    spec.betas.push(f64::NAN);
    let r = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {});
    assert!(matches!(
        r,
        Err(TrimError::InvalidTarget { field: "betas", .. })
    ));
    spec.betas.clear();
    let r = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {});
    assert!(matches!(r, Err(TrimError::InvalidTarget { .. })));
    let spec = GridSpec::uniform((-0.1, 0.1), 3, (-0.1, 0.1), 3, -5.0, cfg);
    let r = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {});
    assert!(matches!(
        r,
        Err(TrimError::InvalidTarget { field: "speed", .. })
    ));
    // A grid that reaches |α| ≥ 90° marks those points invalid.
    let spec = GridSpec::uniform((0.0, 1.6), 3, (0.0, 0.0), 1, 25.0, cfg);
    let m = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {}).unwrap();
    assert_eq!(m.points[2].status, PointStatus::Invalid);
}

#[test]
fn progress_reaches_the_total() {
    let cfg = MorphConfig::default();
    let spec = GridSpec::uniform((-0.1, 0.1), 5, (-0.1, 0.1), 4, 25.0, cfg);
    let last = Mutex::new((0, 0));
    let m = map_trim_space(model(), &spec, &MapSettings::default(), &|d, t| {
        let mut l = last.lock().unwrap();
        assert!(d <= t);
        *l = (l.0.max(d), t);
    })
    .unwrap();
    assert_eq!(*last.lock().unwrap(), (20, 20));
    // No β = 0 column on this grid: every point still solved.
    assert!(m.points.iter().all(|p| p.feasible));
}

#[test]
fn maps_with_roll_and_other_configurations_are_trims() {
    for (gamma, side, dof, roll) in [
        (0.3, ConstraintSide::Outboard, MorphDof::Dihedral, 0.1),
        (0.3, ConstraintSide::Inboard, MorphDof::Sweep, 0.0),
        (0.0, ConstraintSide::Inboard, MorphDof::Dihedral, -0.1),
    ] {
        let mut spec = GridSpec::uniform(
            (-0.2, 0.3),
            11,
            (-0.3, 0.3),
            13,
            30.0,
            config(gamma, side, dof),
        );
        spec.roll = roll;
        let map = map_trim_space(model(), &spec, &MapSettings::default(), &|_, _| {})
            .unwrap_or_else(|e| panic!("{spec:?}: {e}"));
        assert!(map.origin.residual_norm <= 1e-8);
        assert_eq!(map.origin.target.roll, roll);
        let mut n = 0;
        for p in map.points.iter().filter(|p| p.feasible) {
            let c = p.controls.unwrap();
            let r = residual(model(), 30.0, p.alpha, p.beta, roll, &c);
            assert!(r <= 1e-8, "{spec:?} ({}, {}): {r:e}", p.alpha, p.beta);
            assert!(within_limits(&map, &c));
            n += 1;
        }
        assert!(n >= 5, "{spec:?}: {n} feasible");
        let e = map.extents();
        assert!(e.origin_branch.points >= 5, "{e:?}");
    }
}
