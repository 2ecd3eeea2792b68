//! The blade-element aerodynamics against things it must reproduce (SPEC §2):
//! convergence in the station count, whole-aircraft linear theory, the
//! neutral point, symmetry, and the flat-plate drag at 90°. Every test can
//! fail; none compares the model with a snapshot of itself.
//!
//! Run with `cargo test --release --test aero_convergence -- --nocapture` to
//! see the convergence table.

use std::f64::consts::{FRAC_PI_2, PI};

use morphwing::aero::SectionTable;
use morphwing::aircraft::Aircraft;
use morphwing::dynamics::{Inputs, LoadSwitches, Loads, Model, State, StateVec, WingMorph};
use nalgebra::{Vector3, Vector4};

const U: f64 = 25.0;

/// Aerodynamics only: no gravity, no thrust.
fn aero_only(ac: &Aircraft) -> Model {
    let mut m = Model::new(ac).expect("valid aircraft");
    m.switches = LoadSwitches {
        aero: true,
        gravity: false,
        thrust: false,
    };
    m
}

/// The default aircraft with the given station counts (wing panels, every
/// stabilizer, fuselage).
fn stations(wing: usize, stab: usize, fus: usize) -> Aircraft {
    let mut ac = Aircraft::default();
    ac.wing.stations = wing;
    for s in &mut ac.stabilizers {
        s.stations = stab;
    }
    ac.fuselage.stations = fus;
    ac
}

/// The default aircraft without fuselage drag (the lifting surfaces only).
fn no_fuselage_drag(mut ac: Aircraft) -> Aircraft {
    ac.fuselage.cd_crossflow = 0.0;
    ac.fuselage.cd_axial = 0.0;
    ac
}

/// Keep only the stabilizers whose name is listed.
fn only_stabilizers(mut ac: Aircraft, keep: &[&str]) -> Aircraft {
    ac.stabilizers.retain(|s| keep.contains(&s.name.as_str()));
    ac
}

fn dynamic_pressure(ac: &Aircraft) -> f64 {
    0.5 * ac.air_density * U * U
}

fn wing_area(ac: &Aircraft) -> f64 {
    2.0 * ac.wing.span * ac.wing.chord
}

fn stabilizer_area(ac: &Aircraft, name: &str) -> f64 {
    let s = ac
        .stabilizers
        .iter()
        .find(|s| s.name == name)
        .expect("stabilizer present");
    s.span * s.chord
}

/// A generic maneuvering state: α = 0.1, β = 0.05, roll 0.2, all body
/// rates non-zero, both wings morphing (different angles and rates on each
/// side), elevator and rudder deflected.
fn maneuver() -> (StateVec, Inputs) {
    let x = State::flight(U, 0.1, 0.05, 0.2, 0.0, Vector3::new(0.6, 0.4, -0.3)).to_vec();
    let u = Inputs {
        thrust: 0.0,
        elevator: 0.08,
        rudder: -0.06,
        left: WingMorph {
            angles: [0.1, 0.2, 0.05],
            rates: [0.4, -0.8, 0.6],
            accels: [0.0; 3],
        },
        right: WingMorph {
            angles: [-0.05, 0.35, -0.02],
            rates: [-0.3, 1.1, -0.5],
            accels: [0.0; 3],
        },
    };
    (x, u)
}

/// Relative errors (force, moment) of `l` against `r`.
fn rel_err(l: &Loads, r: &Loads) -> (f64, f64) {
    (
        (l.force_b - r.force_b).norm() / r.force_b.norm(),
        (l.moment_s_b - r.moment_s_b).norm() / r.moment_s_b.norm(),
    )
}

const COUNTS: [usize; 6] = [2, 4, 8, 16, 32, 64];
const N_REF: usize = 256;

/// Station-count convergence of the total aerodynamic force and moment at a
/// maneuvering state, all surfaces and the fuselage refined together, against
/// N = 256.
///
/// The midpoint rule converges like N⁻² where the integrand is smooth; the
/// section tables are piecewise linear in α, and where a table breakpoint
/// falls inside a surface's α range (here the horizontal tail with its
/// deflected elevator) the error still falls like N⁻² on average but not
/// monotonically for small N. Asserted: monotone decrease from N = 8 on, at
/// least a factor 8 (order ≥ 1) from 8 to 64, and order 2 (factor 4 per
/// doubling, within ±15 %) for the moment and for the smooth contributors
/// refined one at a time (wings; fuselage).
#[test]
fn loads_converge_with_the_station_count() {
    let (x, u) = maneuver();
    let reference = aero_only(&stations(N_REF, N_REF, N_REF)).loads(&x, &u);
    let errs: Vec<(usize, f64, f64)> = COUNTS
        .iter()
        .map(|&n| {
            let (ef, em) = rel_err(&aero_only(&stations(n, n, n)).loads(&x, &u), &reference);
            (n, ef, em)
        })
        .collect();
    let default = aero_only(&Aircraft::default()).loads(&x, &u);
    let (df, dm) = rel_err(&default, &reference);
    let ac = Aircraft::default();
    println!(
        "station-count convergence at alpha 0.1, beta 0.05, rates and morph rates non-zero \
         (relative to N = {N_REF}):"
    );
    println!("{:>6} {:>12} {:>12}", "N", "err |F|", "err |M_S|");
    for (n, ef, em) in &errs {
        println!("{n:>6} {ef:>12.3e} {em:>12.3e}");
    }
    println!(
        "default counts (wing {}, {}, fuselage {}): err |F| {df:.3e}, err |M_S| {dm:.3e}",
        ac.wing.stations,
        ac.stabilizers
            .iter()
            .map(|s| format!("{} {}", s.name, s.stations))
            .collect::<Vec<_>>()
            .join(", "),
        ac.fuselage.stations
    );

    let at = |n: usize| errs.iter().find(|e| e.0 == n).copied().unwrap();
    for w in errs.windows(2).filter(|w| w[0].0 >= 8) {
        assert!(
            w[1].1 < w[0].1 && w[1].2 < w[0].2,
            "error must decrease from N = {} to N = {}: {:?} -> {:?}",
            w[0].0,
            w[1].0,
            w[0],
            w[1]
        );
    }
    let (e8, e64) = (at(8), at(64));
    assert!(
        e64.1 < e8.1 / 8.0,
        "force: err(64) {} vs err(8) {}",
        e64.1,
        e8.1
    );
    assert!(
        e64.2 < e8.2 / 8.0,
        "moment: err(64) {} vs err(8) {}",
        e64.2,
        e8.2
    );
    // The moment is dominated by the smooth spanwise integrands: order 2.
    for w in errs.windows(2).filter(|w| w[0].0 >= 4 && w[1].0 <= 32) {
        let ratio = w[0].2 / w[1].2;
        assert!(
            (3.4..=4.6).contains(&ratio),
            "moment error ratio {ratio} from N = {} to {} (midpoint rule: 4)",
            w[0].0,
            w[1].0
        );
    }
    // The default counts are accurate to well under 0.1 % at this state.
    assert!(df < 1e-3 && dm < 1e-3, "default counts: {df:e}, {dm:e}");

    // Each smooth contributor alone (the others at N_REF): order 2.
    type Variant = fn(usize) -> Aircraft;
    let parts: [(&str, Variant); 2] = [
        ("wings", |n| stations(n, N_REF, N_REF)),
        ("fuselage", |n| stations(N_REF, N_REF, n)),
    ];
    for (name, mk) in parts {
        let e: Vec<(f64, f64)> = COUNTS
            .iter()
            .map(|&n| rel_err(&aero_only(&mk(n)).loads(&x, &u), &reference))
            .collect();
        println!(
            "{name} refined alone: err |F| {:?}",
            e.iter().map(|v| format!("{:.2e}", v.0)).collect::<Vec<_>>()
        );
        for k in 1..4 {
            // N = 4 → 8, 8 → 16, 16 → 32 (32 → 64 is biased by the
            // reference's own error).
            for (which, a, b) in [
                ("force", e[k].0, e[k + 1].0),
                ("moment", e[k].1, e[k + 1].1),
            ] {
                let ratio = a / b;
                assert!(
                    (3.4..=4.6).contains(&ratio),
                    "{name} {which}: error ratio {ratio} from N = {} to {}",
                    COUNTS[k],
                    COUNTS[k + 1]
                );
            }
        }
    }
}

/// Loads at straight flight at angle of attack `alpha`, zero rates, the
/// given inputs.
fn loads_at(m: &Model, alpha: f64, beta: f64, u: &Inputs) -> Loads {
    let x = State::flight(U, alpha, beta, 0.0, 0.0, Vector3::zeros()).to_vec();
    m.loads(&x, u)
}

/// Lift (perpendicular to the velocity, in the body x–z plane, up positive)
/// and drag at straight flight at `alpha` (β = 0).
fn lift_drag(l: &Loads, alpha: f64) -> (f64, f64) {
    let (s, c) = alpha.sin_cos();
    let f = l.force_b;
    (f.x * s - f.z * c, -(f.x * c + f.z * s))
}

/// dL/dα and −dM_y/dα / dF_z/dα (the body-x position about which the
/// pitching moment does not change, ignoring the tiny z offset of the centre
/// of mass) by central differences over ±1°.
fn slopes(m: &Model) -> (f64, f64) {
    let da = 1f64.to_radians();
    let u = Inputs::default();
    let (lp, lm) = (loads_at(m, da, 0.0, &u), loads_at(m, -da, 0.0, &u));
    let dl = (lift_drag(&lp, da).0 - lift_drag(&lm, -da).0) / (2.0 * da);
    let dm = (lp.moment_s_b.y - lm.moment_s_b.y) / (2.0 * da);
    let dfz = (lp.force_b.z - lm.force_b.z) / (2.0 * da);
    (dl, -dm / dfz)
}

/// Whole-aircraft linear theory: with 2-D section data on every strip and
/// no downwash, the lift slope is q·a₀·ΣS over the horizontal surfaces,
/// a₀ ≈ 2π; the wing-only and stabilizer-only parts likewise; and the
/// pitching-moment slope puts the neutral point at the lift-weighted mean of
/// the quarter-chord positions (plus the section cm slope), where
/// `Model::static_margin` reports it.
#[test]
fn lift_slope_and_neutral_point_follow_linear_theory() {
    let ac = Aircraft::default();
    let q = dynamic_pressure(&ac);
    let (s_w, s_h) = (wing_area(&ac), stabilizer_area(&ac, "hs"));
    // The section table's own slope over ±1° (linear there).
    let table = SectionTable::by_name(&ac.wing.airfoil).unwrap();
    let da = 1f64.to_radians();
    let a0 = (table.coeffs(da).cl - table.coeffs(-da).cl) / (2.0 * da);
    let cm_a = (table.coeffs(da).cm - table.coeffs(-da).cm) / (2.0 * da);
    let two_pi = 2.0 * PI;

    let all = aero_only(&no_fuselage_drag(ac.clone()));
    let wing = aero_only(&no_fuselage_drag(only_stabilizers(ac.clone(), &[])));
    let wing_hs = aero_only(&no_fuselage_drag(only_stabilizers(ac.clone(), &["hs"])));
    let (dl_all, _) = slopes(&all);
    let (dl_wing, x_np_wing) = slopes(&wing);
    let (dl_wh, x_np_moment) = slopes(&wing_hs);
    let dl_stab = dl_wh - dl_wing;
    let dl_fin = dl_all - dl_wh;
    // With the fuselage drag on.
    let (dl_fus, _) = slopes(&aero_only(&ac));
    println!(
        "section lift slope a0 = {a0:.4} /rad (2 pi = {two_pi:.4}), cm_alpha = {cm_a:.4} /rad"
    );
    for (name, dl, area) in [
        ("whole aircraft", dl_all, s_w + s_h),
        ("wings", dl_wing, s_w),
        ("horizontal tail", dl_stab, s_h),
        ("whole, with fuselage", dl_fus, s_w + s_h),
    ] {
        let cla = dl / (q * area);
        println!(
            "{name:<22} dL/dalpha = {dl:9.3} N/rad, /(q S) = {cla:.4} /rad ({:+.2} % vs 2 pi, \
             {:+.3} % vs a0)",
            100.0 * (cla / two_pi - 1.0),
            100.0 * (cla / a0 - 1.0)
        );
        // Linear theory of 2-D strips: 2π within a few per cent.
        assert!(
            (cla / two_pi - 1.0).abs() < 0.03,
            "{name}: lift slope {cla} vs 2π"
        );
    }
    // Exactly the table's slope on each horizontal surface: no downwash, no
    // interference, no other term.
    assert!((dl_wing / (q * a0 * s_w) - 1.0).abs() < 1e-9, "wings");
    assert!((dl_stab / (q * a0 * s_h) - 1.0).abs() < 1e-9, "tail");
    // The fin (spanwise flow dropped: it sees only u) has no lift, but its
    // profile drag is body-fixed (along −x), so it tilts against the
    // velocity: dL/dα = −q·cd(0)·S_fin (times cos²·sin(Δα)/Δα of the
    // central difference).
    let s_v = stabilizer_area(&ac, "vs");
    let fin_expect = -q * table.coeffs(0.0).cd * s_v * da.cos().powi(2) * da.sin() / da;
    println!("fin: dL/dalpha = {dl_fin:.5} N/rad (its drag tilting: {fin_expect:.5})");
    assert!(
        (dl_fin / fin_expect - 1.0).abs() < 1e-6,
        "fin {dl_fin} vs {fin_expect}"
    );
    // The fuselage: its axial drag tilts the same way (−D_axial per rad,
    // ≈ 1 %); its cross-flow drag ∝ sin α·|sin α| adds a lift component
    // that is odd in α but of second order, seen by the finite ±1° only.
    let f = &ac.fuselage;
    let d_axial = q * f.cd_axial * PI * f.radius * f.radius;
    let k_cross = q * f.cd_crossflow * 2.0 * f.radius * f.length;
    let fus_expect =
        -d_axial * da.cos().powi(2) * da.sin() / da + k_cross * da.sin().powi(2) * da.cos() / da;
    println!(
        "fuselage: changes dL/dalpha by {:.5} N/rad (axial drag tilting + cross-flow: {fus_expect:.5})",
        dl_fus - dl_all
    );
    assert!(
        ((dl_fus - dl_all) / fus_expect - 1.0).abs() < 1e-6,
        "fuselage changes the lift slope by {} (expected {fus_expect})",
        dl_fus - dl_all
    );

    // Neutral point, independently: quarter-chord positions (body x, wings
    // at zero morph: the hinge line; tail: its root quarter-chord line),
    // weighted by the measured lift slopes, plus the section cm slope
    // (M_S = Σ x_ac,i L_i + Σ q c_i S_i cm_i, so
    // x_np = −dM/dF_z = (Σ x_i dL_i + q cm_α Σ c_i S_i) / Σ dL_i).
    let x_w = ac.wing.hinge[0];
    let x_h = ac.stabilizers.iter().find(|s| s.name == "hs").unwrap().root[0];
    let c_w = ac.wing.chord;
    let c_h = ac
        .stabilizers
        .iter()
        .find(|s| s.name == "hs")
        .unwrap()
        .chord;
    let x_qc = (x_w * dl_wing + x_h * dl_stab) / (dl_wing + dl_stab);
    let x_qc_area = (x_w * s_w + x_h * s_h) / (s_w + s_h);
    let x_np_ind = x_qc + q * cm_a * (c_w * s_w + c_h * s_h) / (dl_wing + dl_stab);
    // The tail alone (an aircraft without wings cannot be built; the tail's
    // centre follows from the wing's and the pair's).
    let x_np_stab = (x_np_moment * dl_wh - x_np_wing * dl_wing) / dl_stab;
    let sm = Model::new(&ac).unwrap().static_margin(U);
    println!(
        "neutral point (body x from S): quarter-chord, area-weighted {x_qc_area:.5} m, \
         lift-weighted {x_qc:.5} m; with section cm slope {x_np_ind:.5} m; \
         from dM/dalpha {x_np_moment:.5} m; Model::static_margin {:.5} m \
         (cg {:.5} m, margin {:.4} c)",
        sm.neutral_point_x, sm.cg_x, sm.margin
    );
    println!(
        "  part by part: wing x_np {x_np_wing:.5} m (quarter chord {x_w}, cm shift {:+.5}), \
         tail x_np {x_np_stab:.5} m (quarter chord {x_h}, cm shift {:+.5})",
        q * cm_a * c_w * s_w / dl_wing,
        q * cm_a * c_h * s_h / dl_stab
    );
    assert!(
        (x_qc - x_qc_area).abs() < 1e-9,
        "same airfoil: weights are the areas"
    );
    // Each surface's aerodynamic centre: quarter chord + c·cm_α/a₀.
    // (Agreement to 0.05 mm: the moment-based values divide by dF_z/dα,
    // which also holds the profile drag, 0.1 % of the lift slope.)
    let x_ac_w = x_w + c_w * cm_a / a0;
    let x_ac_h = x_h + c_h * cm_a / a0;
    assert!(
        (x_np_wing - x_ac_w).abs() < 5e-5,
        "wing: {x_np_wing} vs {x_ac_w}"
    );
    assert!(
        (x_np_stab - x_ac_h).abs() < 5e-5,
        "tail: {x_np_stab} vs {x_ac_h}"
    );
    assert!(
        (x_np_moment - x_np_ind).abs() < 5e-5,
        "from the moment slope {x_np_moment} vs from the lift slopes {x_np_ind}"
    );
    // Model::static_margin (fuselage drag on, ±1e-3 rad) agrees to 0.1 mm.
    assert!(
        (sm.neutral_point_x - x_np_ind).abs() < 1e-4,
        "static_margin {} vs independent {x_np_ind}",
        sm.neutral_point_x
    );
    // And the margin it reports is (x_cg − x_np)/c with that neutral point.
    let cg = ac.mass_properties([0.0; 3], [0.0; 3]).cg_b.x;
    assert!((sm.cg_x - cg).abs() < 1e-12);
    let margin = (cg - x_np_ind) / c_w;
    assert!(
        (sm.margin - margin).abs() < 1e-3,
        "{} vs {margin}",
        sm.margin
    );
}

/// β = 0 with a symmetric morph (including symmetric morph rates), pitch
/// rate and elevator: no lateral force, rolling or yawing moment, at any α.
/// With zero morph and zero elevator the lift is odd and the drag even in
/// α over the full range, and without the (off-axis, z < 0) fin the pitching
/// moment about S is odd too.
#[test]
fn symmetric_flight_has_no_lateral_loads_and_odd_lift() {
    let ac = Aircraft::default();
    let full = Model::new(&ac).unwrap();
    let sym = WingMorph {
        angles: [0.3, 0.25, 0.07],
        rates: [0.5, -0.9, 0.4],
        accels: [2.0, 1.0, -3.0],
    };
    let u = Inputs {
        thrust: 12.0,
        elevator: -0.2,
        rudder: 0.0,
        left: sym,
        right: sym,
    };
    for &alpha in &[-2.5, -1.2, -0.4, -0.1, 0.0, 0.05, 0.2, 0.6, 1.4, 2.8] {
        let x = State::flight(U, alpha, 0.0, 0.0, 0.0, Vector3::new(0.0, 0.7, 0.0)).to_vec();
        let l = full.loads(&x, &u);
        let scale = l.force_b.norm() + l.moment_s_b.norm();
        for (name, v) in [
            ("side force", l.force_b.y),
            ("rolling moment", l.moment_s_b.x),
            ("yawing moment", l.moment_s_b.z),
        ] {
            assert!(
                v.abs() <= 1e-13 * scale,
                "alpha {alpha}: {name} {v:e} (scale {scale})"
            );
        }
        let d = full.rhs(&x, &u);
        for (i, name) in [(8, "v_dot"), (10, "p_dot"), (12, "r_dot")] {
            assert!(d[i].abs() < 1e-12, "alpha {alpha}: {name} = {:e}", d[i]);
        }
    }

    let m = aero_only(&ac);
    let no_fin = aero_only(&only_stabilizers(ac.clone(), &["hs"]));
    let zero = Inputs::default();
    let mut max_lift: f64 = 0.0;
    let alphas: Vec<f64> = (1..36).map(|k| k as f64 * 0.087).collect();
    for &a in &alphas {
        let (lp, dp) = lift_drag(&loads_at(&m, a, 0.0, &zero), a);
        let (lm, dm) = lift_drag(&loads_at(&m, -a, 0.0, &zero), -a);
        max_lift = max_lift.max(lp.abs());
        let tol = 1e-12 * (lp.abs() + dp.abs() + 1.0);
        assert!((lp + lm).abs() < tol, "alpha {a}: lift {lp} vs {lm}");
        assert!((dp - dm).abs() < tol, "alpha {a}: drag {dp} vs {dm}");
        let (mp, mm) = (
            loads_at(&no_fin, a, 0.0, &zero).moment_s_b.y,
            loads_at(&no_fin, -a, 0.0, &zero).moment_s_b.y,
        );
        assert!(
            (mp + mm).abs() < 1e-12 * (mp.abs() + 1.0),
            "alpha {a}: pitching moment {mp} vs {mm} (no fin)"
        );
    }
    assert!(max_lift > 100.0, "the range includes real lift: {max_lift}");
    let (l0, _) = lift_drag(&loads_at(&m, 0.0, 0.0, &zero), 0.0);
    assert!(l0.abs() < 1e-12, "zero lift at zero alpha: {l0}");
}

/// At 90° angle of attack a surface is a flat plate broadside on: its drag is
/// the table's cd(90°)·q·S and its lift cl(90°)·q·S, nothing else (no
/// fuselage, no induced or interference term); a fin edge-on to the same
/// flow (spanwise flow only) carries nothing.
#[test]
fn drag_at_ninety_degrees_is_the_section_value() {
    let ac0 = no_fuselage_drag(Aircraft::default());
    let q = dynamic_pressure(&ac0);
    let table = SectionTable::by_name(&ac0.wing.airfoil).unwrap();
    let c90 = table.coeffs(FRAC_PI_2);
    // Body velocity straight down the body z axis: α = 90° on the wing and
    // the tail, purely spanwise on the fin.
    let x = State {
        pos_n: Vector3::zeros(),
        quat: Vector4::new(1.0, 0.0, 0.0, 0.0),
        v_b: Vector3::new(0.0, 0.0, U),
        w_b: Vector3::zeros(),
    }
    .to_vec();
    let u = Inputs::default();
    let f = |ac: Aircraft| aero_only(&ac).loads(&x, &u).force_b;
    let wing = f(only_stabilizers(ac0.clone(), &[]));
    let wing_hs = f(only_stabilizers(ac0.clone(), &["hs"]));
    let wing_vs = f(only_stabilizers(ac0.clone(), &["vs"]));
    let hs = wing_hs - wing;
    println!(
        "alpha 90 deg: cd = {}, cl = {}; wing drag {:.4} N (expected {:.4}), tail drag {:.4} N \
         (expected {:.4})",
        c90.cd,
        c90.cl,
        -wing.z,
        c90.cd * q * wing_area(&ac0),
        -hs.z,
        c90.cd * q * stabilizer_area(&ac0, "hs")
    );
    for (name, force, area) in [
        ("wings", wing, wing_area(&ac0)),
        ("horizontal tail", hs, stabilizer_area(&ac0, "hs")),
    ] {
        let drag = -force.z;
        let lift = force.x;
        let expect_d = c90.cd * q * area;
        let expect_l = c90.cl * q * area;
        assert!(
            (drag - expect_d).abs() < 1e-12 * expect_d,
            "{name}: drag {drag} vs cd(90°) q S = {expect_d}"
        );
        assert!(
            (lift - expect_l).abs() < 1e-12 * expect_d,
            "{name}: lift {lift} vs cl(90°) q S = {expect_l}"
        );
        assert!(
            force.y.abs() < 1e-12 * expect_d,
            "{name}: side force {}",
            force.y
        );
    }
    assert!(
        (wing_vs - wing).norm() < 1e-12 * wing.norm(),
        "edge-on fin adds {:?}",
        wing_vs - wing
    );
    // cd(90°) of the default table is the Sheldahl–Klimas flat-plate value.
    assert!((c90.cd - 1.8).abs() < 1e-12, "cd(90°) = {}", c90.cd);
}
