//! Micro-benchmarks of the flight model (SPEC §9): one right-hand-side
//! evaluation at the default station count (with and without the per-station
//! flow diagnostics), one RK4 and one Dormand–Prince step, and the trim
//! solves of the guidance (warm-started from a neighbouring target) and of a
//! cold start; one section-table lookup and one flapped-section evaluation
//! (the innermost calls of the blade-element sum).
//!
//! ```text
//! cargo bench --bench flight_model
//! cargo bench --bench flight_model -- rhs      # a subset, by name
//! ```
//!
//! Criterion is kept short (3 s measurement, 30 samples per case) so that
//! the whole file runs in well under a minute on the 2-core reference
//! machine. The simulated-seconds-per-wall-second figures and the JSBSim
//! comparison are in `benches/realtime.rs`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use morphwing::aircraft::Aircraft;
use morphwing::dynamics::{Inputs, Model, State, StateVec, WingMorph};
use morphwing::integrate::{dopri5_step, rk4_step};
use morphwing::trim::cold::{solve_cold, ColdSettings};
use morphwing::trim::{
    trim_two_angle, trim_two_angle_cached, ConstraintSide, Controls, MorphConfig, MorphDof,
    NewtonSettings, TrimCache, TrimTarget,
};
use nalgebra::Vector3;

/// A generic maneuvering state and input: α ≈ 0.1, β ≈ 0.05, roll 0.2, all
/// body rates non-zero, both wings morphing (different angles, non-zero
/// rates and accelerations), elevator and rudder deflected, thrust on.
fn maneuver() -> (StateVec, Inputs) {
    let x = State::flight(25.0, 0.1, 0.05, 0.2, 0.0, Vector3::new(0.3, -0.2, 0.1)).to_vec();
    let u = Inputs {
        thrust: 12.0,
        elevator: -0.05,
        rudder: 0.04,
        left: WingMorph {
            angles: [0.1, 0.25, 0.04],
            rates: [0.3, -0.5, 0.2],
            accels: [1.0, -2.0, 0.5],
        },
        right: WingMorph {
            angles: [-0.05, 0.35, 0.06],
            rates: [-0.2, 0.6, -0.3],
            accels: [-0.5, 1.5, 0.8],
        },
    };
    (x, u)
}

fn model() -> Model {
    Model::new(&Aircraft::default()).expect("default aircraft")
}

fn bench_rhs(c: &mut Criterion) {
    let m = model();
    let (x, u) = maneuver();
    let n: usize =
        m.surface_station_counts().iter().sum::<usize>() + m.aircraft().fuselage.stations;
    let mut g = c.benchmark_group("rhs");
    g.bench_function(format!("default stations ({n} aero stations)"), |b| {
        b.iter(|| m.rhs(black_box(&x), black_box(&u)))
    });
    // In moving air (a gust of 2 m/s with a rotational part, as Dryden
    // turbulence gives): the flights in wind call this instead.
    let air = morphwing::dynamics::AirMotion {
        wind_n: Vector3::new(1.0, -1.5, 0.8),
        rot_b: Vector3::new(0.02, -0.01, 0.015),
    };
    g.bench_function(format!("in moving air ({n} aero stations)"), |b| {
        b.iter(|| m.rhs_air(black_box(&x), black_box(&u), black_box(&air)))
    });
    // The paper profile (whole-curve flap shift, Eq. 3 moments): the same
    // state and inputs.
    let paper = Model::new(&Aircraft {
        aero_profile: morphwing::aircraft::AeroProfile::Paper,
        ..Aircraft::default()
    })
    .expect("paper profile");
    g.bench_function(format!("paper profile ({n} aero stations)"), |b| {
        b.iter(|| paper.rhs(black_box(&x), black_box(&u)))
    });
    // The fused profile (2-D XFOIL/plate tables on the tail and fin, the
    // smooth-cm wing table): the same state and inputs.
    let fused = Model::new(&Aircraft {
        aero_profile: morphwing::aircraft::AeroProfile::Fused,
        ..Aircraft::default()
    })
    .expect("fused profile");
    g.bench_function(format!("fused profile ({n} aero stations)"), |b| {
        b.iter(|| fused.rhs(black_box(&x), black_box(&u)))
    });
    g.bench_function("with station_flow diagnostics", |b| {
        b.iter(|| m.station_flow(black_box(&x), black_box(&u)))
    });
    // Where the time goes: the external loads alone (all strips, gravity,
    // thrust) and the prescribed wing kinematics alone; the rest of an rhs
    // evaluation is the mass-matrix assembly and solve.
    g.bench_function("breakdown: loads() alone", |b| {
        b.iter(|| m.loads(black_box(&x), black_box(&u)))
    });
    g.bench_function("breakdown: wing_kinematics() alone", |b| {
        b.iter(|| m.wing_kinematics(black_box(&u)))
    });
    g.finish();
}

fn bench_steps(c: &mut Criterion) {
    let m = model();
    let (x, u) = maneuver();
    let mut f = |_t: f64, x: &StateVec| m.rhs(x, &u);
    let mut g = c.benchmark_group("step");
    g.bench_function("rk4 (4 rhs)", |b| {
        b.iter(|| rk4_step(&mut f, 0.0, black_box(&x), black_box(1e-3)))
    });
    g.bench_function("dormand-prince (7 rhs, bare)", |b| {
        b.iter(|| dopri5_step(&mut f, 0.0, black_box(&x), black_box(0.02)))
    });
    g.finish();
}

/// The paper's multiaxis configuration: Γ = 0.3 rad, inboard, dihedral.
fn config() -> MorphConfig {
    MorphConfig {
        gamma: 0.3,
        side: ConstraintSide::Inboard,
        dof: MorphDof::Dihedral,
        held_sweep: 0.0,
        held: Default::default(),
    }
}

fn target() -> TrimTarget {
    TrimTarget {
        speed: 25.0,
        alpha: 0.1,
        beta: 0.2,
        roll: 0.0,
    }
}

fn bench_trim(c: &mut Criterion) {
    let m = model();
    let cfg = config();
    let tg = target();
    let settings = NewtonSettings::default();
    let cold = ColdSettings::default();
    // The converged controls of the neighbouring target β − 0.01: what the
    // guidance has from its previous tick.
    let neighbour = TrimTarget {
        beta: tg.beta - 0.01,
        ..tg
    };
    let prev: Controls = solve_cold(&m, &neighbour, &cfg, &cold)
        .expect("neighbouring target is inside the trim space")
        .controls;
    let warm = trim_two_angle(&m, &tg, &cfg, Some(&prev), &settings).expect("warm trim");
    let mut primed = TrimCache::default();
    trim_two_angle_cached(&m, &neighbour, &cfg, Some(&prev), &settings, &mut primed)
        .expect("neighbour trim");
    let cached = trim_two_angle_cached(&m, &tg, &cfg, Some(&prev), &settings, &mut primed.clone())
        .expect("cached warm trim");
    let robust = solve_cold(&m, &tg, &cfg, &cold).expect("cold trim");
    // A plain Newton solve from neutral controls does not reach every target
    // (the full-range tables have several trim branches; that is what
    // `solve_cold` is for): bench it at the first of these targets where it
    // converges.
    let from_none = [(0.1, 0.2), (0.05, 0.1), (0.05, 0.05), (0.0, 0.02)]
        .into_iter()
        .map(|(alpha, beta)| TrimTarget { alpha, beta, ..tg })
        .map(|t| (t, trim_two_angle(&m, &t, &cfg, None, &settings)))
        .inspect(|(t, r)| {
            if let Err(e) = r {
                println!(
                    "cold two-angle from neutral at alpha {}, beta {}: fails ({e})",
                    t.alpha, t.beta
                );
            }
        })
        .find_map(|(t, r)| r.ok().map(|p| (t, p)));
    println!(
        "trim target U 25, alpha 0.1, beta 0.2, Gamma 0.3 inboard dihedral: warm {} it / {} rhs; \
         warm + cached Jacobian {} it / {} rhs; solve_cold {} it / {} rhs",
        warm.iterations,
        warm.evaluations,
        cached.iterations,
        cached.evaluations,
        robust.iterations,
        robust.evaluations
    );
    if let Some((t, p)) = &from_none {
        println!(
            "cold two-angle from neutral converges at alpha {}, beta {}: {} it / {} rhs",
            t.alpha, t.beta, p.iterations, p.evaluations
        );
    }

    let mut g = c.benchmark_group("trim");
    g.bench_function(
        "warm two-angle (alpha 0.1 beta 0.2, from beta - 0.01)",
        |b| b.iter(|| trim_two_angle(&m, black_box(&tg), &cfg, Some(black_box(&prev)), &settings)),
    );
    g.bench_function("warm two-angle, cached Jacobian (guidance tick)", |b| {
        b.iter_batched_ref(
            || primed.clone(),
            |cache| trim_two_angle_cached(&m, black_box(&tg), &cfg, Some(&prev), &settings, cache),
            criterion::BatchSize::SmallInput,
        )
    });
    if let Some((t, _)) = from_none {
        g.bench_function(
            format!(
                "cold two-angle from neutral (None), alpha {} beta {}",
                t.alpha, t.beta
            ),
            |b| b.iter(|| trim_two_angle(&m, black_box(&t), &cfg, None, &settings)),
        );
    }
    g.bench_function(
        "cold two-angle, trim::cold::solve_cold (alpha 0.1 beta 0.2)",
        |b| b.iter(|| solve_cold(&m, black_box(&tg), &cfg, &cold)),
    );
    g.finish();
}

fn bench_sections(c: &mut Criterion) {
    use morphwing::aero::flap::{FlapConfig, FlapModel};
    use morphwing::aero::section::SectionTable;
    let t = SectionTable::naca0012_default();
    let flap = FlapModel::new(&FlapConfig {
        chord_ratio: 0.4,
        limit_rad: 0.87,
    });
    let mut g = c.benchmark_group("section");
    // Angles over the full range, so the lookup's branches all run.
    let alphas: Vec<f64> = (0..6200).map(|i| -3.1 + i as f64 * 1e-3).collect();
    g.bench_function("SectionTable::coeffs, 6200 angles over ±3.1 rad", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &a in &alphas {
                let k = t.coeffs(black_box(a));
                acc += k.cl + k.cd + k.cm;
            }
            acc
        })
    });
    g.bench_function("FlapModel::coeffs (E 0.4, δ 0.3), 6200 angles", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &a in &alphas {
                let k = flap.coeffs(&t, black_box(a), black_box(0.3));
                acc += k.cl + k.cd + k.cm;
            }
            acc
        })
    });
    let polars = morphwing::aero::XfoilPolars::naca0012_flap40().expect("compiled-in polars");
    let fused = morphwing::aero::FusedFlapTable::build(&polars, &t, &flap).expect("fuse");
    g.bench_function("FusedFlapTable at(δ 0.3).coeffs, 6200 angles", |b| {
        b.iter(|| {
            let at = fused.at(black_box(0.3));
            let mut acc = 0.0;
            for &a in &alphas {
                let k = at.coeffs(black_box(a));
                acc += k.cl + k.cd + k.cm;
            }
            acc
        })
    });
    g.finish();
}

/// The LQR design of the feedback at one trim, stage by stage: the
/// linearization, the discretization along the actuator segments, one
/// doubling step of the Riccati equation (~12 converge), the whole design.
fn bench_lqr(c: &mut Criterion) {
    use morphwing::guidance::feedback::{
        continuous_model, discretize_actuated, Design, FeedbackWeights, Sda,
    };
    let m = model();
    let tp = solve_cold(&m, &target(), &config(), &ColdSettings::default()).expect("trim");
    let w = FeedbackWeights::default();
    let d = Design::new(&m, &tp, &w, 0.02).expect("design");
    let mut g = c.benchmark_group("lqr");
    g.bench_function("linearization (continuous_model)", |b| {
        b.iter(|| continuous_model(&m, black_box(&tp)))
    });
    g.bench_function("discretization (discretize_actuated)", |b| {
        b.iter(|| discretize_actuated(black_box(&d.lin), 0.02))
    });
    g.bench_function("one doubling step (27 states)", |b| {
        b.iter_batched(
            || Sda::new(&d.ad, &d.bd, &d.q, &d.r).expect("sda"),
            |mut sda| sda.step().map(|x| x.is_some()),
            criterion::BatchSize::SmallInput,
        )
    });
    g.bench_function("whole design (Design::new)", |b| {
        b.iter(|| Design::new(&m, black_box(&tp), &w, 0.02))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    targets = bench_rhs, bench_steps, bench_trim, bench_sections, bench_lqr
}
criterion_main!(benches);
