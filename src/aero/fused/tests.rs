use super::*;
use crate::aero::FlapConfig;

fn flap() -> FlapModel {
    FlapModel::new(&FlapConfig {
        chord_ratio: 0.4,
        limit_rad: 0.87,
    })
}

fn fused() -> (XfoilPolars, FusedFlapTable) {
    let p = XfoilPolars::naca0012_flap40().expect("compiled-in polars parse");
    let t = FusedFlapTable::build(&p, &SectionTable::naca0012_default(), &flap())
        .expect("compiled-in polars fuse");
    (p, t)
}

#[test]
fn compiled_in_polars_parse_and_fuse() {
    let (p, t) = fused();
    assert_eq!(p.chord_ratio(), 0.4);
    assert_eq!(p.reynolds(), 2.5e5);
    assert_eq!(p.deltas_deg().len(), 21);
    assert_eq!(t.windows().len(), 21);
    assert!((t.delta_max() - 50.0 * DEG).abs() < 1e-12);
}

/// Inside the windows the table is XFOIL's polar after the scatter filter:
/// every point within 0.05 in cl and 0.01 in cm of what XFOIL wrote, except
/// the isolated points the filter removes (at most 2 %, each within 0.25).
#[test]
fn follows_the_xfoil_points_inside_the_window() {
    let (p, t) = fused();
    let (mut checked, mut outliers) = (0, 0);
    for (g, w) in t.windows().iter().enumerate() {
        let d = w.delta_deg * DEG;
        for q in p.polar(g) {
            // δ = 0 is built from its α ≥ 0 half.
            if (g == 0 && q.alpha_deg < 0.0)
                || q.alpha_deg < w.alpha_lo_deg
                || q.alpha_deg > w.alpha_hi_deg
            {
                continue;
            }
            let c = t.coeffs(q.alpha_deg * DEG, d);
            let (ecl, ecm) = ((c.cl - q.cl).abs(), (c.cm - q.cm).abs());
            assert!(
                ecl <= 0.25 && ecm <= 0.05,
                "delta {} alpha {}: table {c:?}, xfoil {q:?}",
                w.delta_deg,
                q.alpha_deg
            );
            if ecl > 0.05 || ecm > 0.01 {
                outliers += 1;
            }
            checked += 1;
        }
    }
    assert!(checked > 1500, "only {checked} points inside the windows");
    assert!(
        outliers as f64 <= 0.02 * checked as f64,
        "{outliers} of {checked} points off by more than 0.05 in cl or 0.01 in cm"
    );
}

/// The target of the physical profile: stall angle and cl_max of the
/// flapped section within 1° and 0.05 of XFOIL's for |δ| ≤ 30°, on both
/// sides (the α < 0 side of δ > 0 is the α > 0 side of a trailing-edge-up
/// flap). XFOIL's own extremum is searched over its converged points up to
/// its first stall drop, independently of the window logic, over every
/// point the sweeps found.
#[test]
fn stall_angle_and_cl_max_match_xfoil_up_to_30_degrees() {
    let (p, t) = fused();
    for (g, &d_deg) in p.deltas_deg().iter().enumerate() {
        if d_deg > 30.0 {
            continue;
        }
        let pol = p.polar(g);
        for up in [true, false] {
            if g == 0 && !up {
                continue; // the mirror of the α > 0 side
            }
            let sign = if up { 1.0 } else { -1.0 };
            // XFOIL: walk out from 0 until cl falls 0.3 below its best (its
            // point-to-point scatter reaches 0.25).
            let mut pts: Vec<&XfoilPoint> =
                pol.iter().filter(|q| sign * q.alpha_deg >= 0.0).collect();
            if !up {
                pts.reverse();
            }
            let mut best = pts[0];
            for q in &pts {
                if sign * q.cl > sign * best.cl {
                    best = q;
                } else if sign * q.cl < sign * best.cl - 0.3 {
                    break;
                }
            }
            // The table: its extremum from 0 to 1° past XFOIL's stall (0.05°
            // grid), and no more lift over the 5° after it: the stall is
            // neither moved nor smoothed away. (Further out the stalled
            // plate's lift may come back: a plate at 15° has cl ≈ 0.45.)
            let grid = |lo: f64, hi: f64| {
                let n = ((hi - lo) / 0.05).round() as usize;
                (0..=n).map(move |k| lo + k as f64 * 0.05)
            };
            let stall = best.alpha_deg.abs();
            let (mut ta, mut tc) = (0.0, t.coeffs(0.0, d_deg * DEG).cl);
            for a in grid(0.0, stall + 1.0) {
                let c = t.coeffs(sign * a * DEG, d_deg * DEG).cl;
                if sign * c > sign * tc {
                    (ta, tc) = (sign * a, c);
                }
            }
            for a in grid(stall + 1.0, stall + 5.0) {
                let c = t.coeffs(sign * a * DEG, d_deg * DEG).cl;
                assert!(
                    sign * c <= sign * best.cl + 0.05,
                    "delta {d_deg}: cl {c:.3} at {:.2} deg beyond the stall ({:.3})",
                    sign * a,
                    best.cl
                );
            }
            assert!(
                (ta - best.alpha_deg).abs() <= 1.0 && (tc - best.cl).abs() <= 0.05,
                "delta {d_deg} {}: table stall {tc:.3} at {ta:.2} deg, XFOIL {:.3} at {:.2} deg",
                if up { "up" } else { "down" },
                best.cl,
                best.alpha_deg
            );
        }
    }
}

#[test]
fn mirror_symmetry_is_exact() {
    let (_, t) = fused();
    let mut k = 0u64;
    for i in 0..4000 {
        k = k
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let a = ((k >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * PI;
        let d = ((i as f64 * 0.6180339887) % 1.0 - 0.5) * 2.0 * 0.87;
        let c = t.coeffs(a, d);
        let m = t.coeffs(-a, -d);
        assert!(
            (c.cl + m.cl).abs() < 1e-12
                && (c.cd - m.cd).abs() < 1e-12
                && (c.cm + m.cm).abs() < 1e-12,
            "alpha {a} delta {d}: {c:?} vs mirror {m:?}"
        );
    }
    // δ = 0 at α = 0: no lift, no moment, exactly.
    let z = t.coeffs(0.0, 0.0);
    assert_eq!((z.cl, z.cm), (0.0, 0.0));
}

fn max_step(f: impl Fn(f64) -> SectionCoeffs, lo: f64, hi: f64, n: usize) -> f64 {
    let mut prev = f(lo);
    let mut worst: f64 = 0.0;
    for k in 1..=n {
        let c = f(lo + (hi - lo) * k as f64 / n as f64);
        worst = worst
            .max((c.cl - prev.cl).abs())
            .max((c.cd - prev.cd).abs())
            .max((c.cm - prev.cm).abs());
        prev = c;
    }
    worst
}

/// Continuous in α (over ±180°, through the wrap) and in δ: on steps of
/// 1e-4° the coefficients move by less than 2e-3 (the steepest XFOIL
/// segment is ≈ 1.6 per degree, so a continuous table moves ≤ 2e-4; a
/// jump of the join would show as ≥ 0.01).
#[test]
fn continuous_in_alpha_and_delta() {
    let (_, t) = fused();
    for d_deg in [-50.0, -31.3, -10.0, -2.5, 0.0, 1.1, 7.5, 22.5, 40.0, 50.0] {
        let d = d_deg * DEG;
        let worst = max_step(|a| t.coeffs(a, d), -PI - 0.01, PI + 0.01, 3_600_000);
        assert!(worst < 2e-3, "delta {d_deg}: a step of {worst} in alpha");
    }
    for a_deg in [
        -170.0, -90.0, -30.0, -14.2, -3.0, 0.0, 6.0, 12.9, 18.0, 45.0, 179.9,
    ] {
        let a = a_deg * DEG;
        let worst = max_step(|d| t.coeffs(a, d), -0.87, 0.87, 1_000_000);
        assert!(worst < 2e-3, "alpha {a_deg}: a step of {worst} in delta");
    }
}

/// Beyond the window and its join the table is the post-stall model: the
/// plate model of the thin-airfoil flap where the deflected chord is at
/// 45° or more, the reversed-flow model past 90°, and the stalled flat
/// plate's normal force below 30°, exactly.
#[test]
fn post_stall_is_the_plate_model() {
    let (_, t) = fused();
    let table = SectionTable::naca0012_default();
    let m = flap();
    for d_deg in [0.0, 10.0, 25.0, 50.0] {
        let fa = m.at(d_deg * DEG);
        for a_deg in [45.0, 60.0, 89.0, -70.0, -85.0] {
            let c = t.coeffs(a_deg * DEG, d_deg * DEG);
            let r = fa.separated_coeffs(&table, a_deg * DEG);
            assert!(
                (c.cl - r.cl).abs() < 1e-9 && (c.cm - r.cm).abs() < 1e-9,
                "{d_deg} {a_deg}"
            );
        }
        for a_deg in [120.0, 175.0, -150.0] {
            let c = t.coeffs(a_deg * DEG, d_deg * DEG);
            let r = fa.coeffs(&table, a_deg * DEG);
            assert!(
                (c.cl - r.cl).abs() < 1e-9 && (c.cm - r.cm).abs() < 1e-9,
                "{d_deg} {a_deg}"
            );
        }
    }
    let (cd0, cd90) = (table.coeffs(0.0).cd, table.coeffs(0.5 * PI).cd);
    for (d_deg, a_deg) in [(15.0, -25.0), (0.0, 24.0), (-10.0, 25.0)] {
        let th = a_deg * DEG + crate::aero::flap::chord_rotation(0.4, d_deg * DEG);
        let c = t.coeffs(a_deg * DEG, d_deg * DEG);
        let (cl, cd) = (cd90 * th.sin() * th.cos(), cd0 + cd90 * th.sin() * th.sin());
        assert!(
            (c.cl - cl).abs() < 1e-9 && (c.cd - cd).abs() < 1e-9,
            "{d_deg} {a_deg}: {c:?}"
        );
    }
}

/// Small deflections against thin-airfoil theory (Glauert, cf/c 0.4):
/// flap effectiveness τ = (dcl/dδ)/(dcl/dα) = 0.748 and dcm/dδ = −0.588
/// /rad at α = 0, and dcl/dδ = 2πτ = 4.70 /rad. XFOIL's viscous
/// effectiveness at Re 2.5e5 is expected somewhat below the inviscid one
/// (the boundary layer decambers the flap); its lift slopes are above 2π
/// near α = 0 (the laminar bubble), so dcl/dδ may exceed 2πτ.
#[test]
fn small_deflections_follow_thin_airfoil_theory() {
    let (_, t) = fused();
    let d = 5.0 * DEG;
    let dcl = (t.coeffs(0.0, d).cl - t.coeffs(0.0, -d).cl) / (2.0 * d);
    let dcm = (t.coeffs(0.0, d).cm - t.coeffs(0.0, -d).cm) / (2.0 * d);
    let tau = crate::aero::flap::glauert_tau(0.4);
    let glauert_cm = crate::aero::flap::glauert_dcm_ddelta(0.4);
    let a = 1.0 * DEG;
    let dcl_da = (t.coeffs(a, 0.0).cl - t.coeffs(-a, 0.0).cl) / (2.0 * a);
    let r_tau = dcl / dcl_da / tau;
    let r_cl = dcl / (2.0 * PI * tau);
    let r_cm = dcm / glauert_cm;
    assert!(
        (0.75..=1.1).contains(&r_tau),
        "tau {:.3} = {r_tau:.2} x Glauert",
        dcl / dcl_da
    );
    assert!(
        (0.7..=1.2).contains(&r_cl),
        "dcl/ddelta {dcl:.3} = {r_cl:.2} x Glauert"
    );
    assert!(
        (0.6..=1.2).contains(&r_cm),
        "dcm/ddelta {dcm:.3} = {r_cm:.2} x Glauert"
    );
}

#[test]
fn bad_polars_are_named_with_line_column_and_value() {
    let good = "# chord_ratio: 0.4\n# reynolds: 250000\ndelta_deg,alpha_deg,cl,cd,cm\n\
                0,-1,-0.1,0.01,0\n0,0,0,0.01,0\n0,1,0.1,0.01,0\n\
                5,-1,0.2,0.01,-0.03\n5,0,0.3,0.01,-0.03\n5,1,0.4,0.01,-0.03\n";
    assert!(XfoilPolars::from_csv_str("t.csv", good).is_ok());
    let cases = [
        (
            good.replace("0,1,0.1", "0,-2,0.1"),
            "line 6",
            "alpha_deg -2",
        ),
        (good.replace("5,-1", "2,-1"), "t.csv", "delta_deg"),
        (
            good.replace("# chord_ratio: 0.4\n", ""),
            "t.csv",
            "chord_ratio",
        ),
        (
            good.replace("0,0,0,0.01", "0,0,x,0.01"),
            "line 5",
            "cl: `x`",
        ),
        (good.replace("delta_deg,", "delta,"), "line 3", "header"),
        (
            good.replace("5,-1,", "5,-3,")
                .replace("5,0,0.3,0.01,-0.03\n", "")
                .replace("5,1,", "5,3,"),
            "t.csv",
            "within 1 deg of alpha_deg 0",
        ),
        (
            good.replace("5,1,0.4,0.01,-0.03", "4,1,0.4,0.01,-0.03"),
            "line 9",
            "increasing order",
        ),
    ];
    for (text, where_, what) in cases {
        let e = XfoilPolars::from_csv_str("t.csv", &text)
            .expect_err(what)
            .to_string();
        assert!(
            e.contains(where_) && e.contains(what),
            "`{e}` should name {where_} and {what}"
        );
    }
    // A deflection limit beyond the polars' range is refused, not extrapolated.
    let p = XfoilPolars::from_csv_str("t.csv", good).unwrap_or_else(|e| panic!("{e}"));
    let e = FusedFlapTable::build(&p, &SectionTable::naca0012_default(), &flap())
        .expect_err("0.87 rad is beyond 5 deg")
        .to_string();
    assert!(
        e.contains("t.csv") && e.contains("delta_deg") && e.contains("0.8700"),
        "{e}"
    );
    // A chord ratio the polars are not for.
    let other = FlapModel::new(&FlapConfig {
        chord_ratio: 0.3,
        limit_rad: 0.05,
    });
    let e = FusedFlapTable::build(&p, &SectionTable::naca0012_default(), &other)
        .expect_err("0.3 is not 0.4")
        .to_string();
    assert!(e.contains("chord_ratio 0.4") && e.contains("0.3"), "{e}");
}

/// XFOIL's zero-lift angle of a polar, deg: where cl crosses 0 between two
/// converged points at most 0.5° apart (the last such crossing), if any.
fn xfoil_zero_lift_deg(pol: &[XfoilPoint]) -> Option<f64> {
    pol.windows(2)
        .rev()
        .filter(|w| w[1].alpha_deg - w[0].alpha_deg <= 0.5 && w[0].cl <= 0.0 && w[1].cl >= 0.0)
        .filter(|w| w[1].cl > w[0].cl)
        .map(|w| w[0].alpha_deg - w[0].cl * (w[1].alpha_deg - w[0].alpha_deg) / (w[1].cl - w[0].cl))
        .next()
}

/// The flap's large-deflection fall-off (η_d, a smooth fit of the DATCOM
/// trend) against an independent reference: the zero-lift shift of the
/// plain-flap and paper models is τ·η_d(δ)·δ, and XFOIL's flapped polars
/// put the zero-lift angle of the same section within 0.5° of it up to
/// 12.5°, within 3° (ours is the larger: more elevator effectiveness,
/// optimistic) over 15–32.5°, and within 1° from 35° to 45°: at the
/// elevator limit the shift is XFOIL's (18.7° at 50°; Glauert's linear τ
/// would give 37.4°).
#[test]
fn the_large_deflection_falloff_follows_xfoils_zero_lift_shift() {
    let p = XfoilPolars::naca0012_flap40().expect("compiled-in polars parse");
    let f = flap();
    let mut checked = 0;
    for (g, &d) in p.deltas_deg().iter().enumerate() {
        if d == 0.0 {
            continue;
        }
        let Some(z) = xfoil_zero_lift_deg(p.polar(g)) else {
            continue;
        };
        let xfoil = -z;
        let ours = f.tau() * crate::aero::flap::effective_deflection(d * DEG) / DEG;
        let diff = ours - xfoil;
        let ok = if d <= 12.5 {
            diff.abs() <= 0.5
        } else if d < 35.0 {
            (0.0..=3.0).contains(&diff)
        } else {
            diff.abs() <= 1.0
        };
        assert!(ok, "δ {d}°: ours {ours:.2}°, XFOIL {xfoil:.2}°");
        checked += 1;
    }
    assert!(
        checked >= 15,
        "only {checked} deflections with a zero-lift crossing"
    );
}
