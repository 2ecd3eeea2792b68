use super::*;
use approx::assert_relative_eq;

fn model(e: f64) -> FlapModel {
    FlapModel::new(&FlapConfig {
        chord_ratio: e,
        limit_rad: 0.87,
    })
}

/// The notes' pure equivalent-angle variant (everything at α + τδₑ),
/// kept for comparison only.
fn equivalent_angle_variant(e: f64) -> FlapModel {
    let mut m = model(e);
    m.le_shift = m.tau;
    m.camber = 0.0;
    m
}

#[test]
fn glauert_values_match_the_notes_table() {
    // E, theta_f (deg), tau, dcl/ddelta, dcm/ddelta from
    // CONTROL_SURFACE_NOTES.md §1 (rounded as printed).
    let rows = [
        (0.15, 134.4, 0.481, 3.02, -0.607),
        (0.20, 126.9, 0.550, 3.46, -0.640),
        (0.25, 120.0, 0.609, 3.83, -0.650),
        (0.30, 113.6, 0.661, 4.15, -0.642),
        (0.40, 101.5, 0.748, 4.70, -0.588),
        (0.50, 90.0, 0.818, 5.14, -0.500),
    ];
    for (e, th, tau, dcl, dcm) in rows {
        assert!(
            (glauert_hinge_angle(e).to_degrees() - th).abs() < 0.05,
            "{e}"
        );
        assert!(
            (glauert_tau(e) - tau).abs() < 5e-4,
            "tau {e}: {}",
            glauert_tau(e)
        );
        // The notes print 3.46 at E = 0.2 for 3.4546 (rounded up), hence
        // a tolerance of 0.006 instead of half a unit of the last digit.
        assert!((2.0 * PI * glauert_tau(e) - dcl).abs() < 6e-3, "dcl {e}");
        assert!((glauert_dcm_ddelta(e) - dcm).abs() < 5e-4, "dcm {e}");
        // The arcsin form of tau (Schlichting & Truckenbrodt).
        let alt = 2.0 / PI * ((e * (1.0 - e)).sqrt() + e.sqrt().asin());
        assert_relative_eq!(glauert_tau(e), alt, epsilon = 1e-12);
        let m = model(e);
        assert_relative_eq!(
            m.leading_edge_shift() + m.camber_fraction(),
            m.tau(),
            epsilon = 1e-12
        );
    }
    // LE-flap effectiveness in reversed flow = 1 − tau(1 − E).
    let m = model(0.3);
    assert_relative_eq!(
        m.reversed_flow_tau(),
        1.0 - glauert_tau(0.7),
        epsilon = 1e-12
    );
    assert!((m.reversed_flow_tau() - 0.077).abs() < 1e-3);
}

#[test]
fn effectiveness_fall_off() {
    assert_eq!(deflection_effectiveness(0.0), 1.0);
    assert_eq!(deflection_effectiveness(5.0 * DEG), 1.0);
    assert_eq!(deflection_effectiveness(10.0 * DEG), 1.0);
    assert_relative_eq!(deflection_effectiveness(50.0 * DEG), 0.5, epsilon = 1e-12);
    assert!((deflection_effectiveness(1.0) - 0.45).abs() < 0.01);
    assert!(deflection_effectiveness(20.0 * DEG) > 0.9);
    let mut prev_eta = 1.0;
    let mut prev_de = 0.0;
    let mut prev_slope = 1.0;
    let h = 1e-4;
    for k in 1..=12_000 {
        let d = k as f64 * h;
        let eta = deflection_effectiveness(d);
        let de = effective_deflection(d);
        assert!(eta <= prev_eta + 1e-15 && de > prev_de, "at {d}");
        // Slope continuous (no kink) and ≥ 0.1.
        let slope = (de - prev_de) / h;
        assert!(
            (slope - prev_slope).abs() < 2e-3 && slope >= 0.0999,
            "at {d}"
        );
        assert_eq!(effective_deflection(-d), -de);
        prev_eta = eta;
        prev_de = de;
        prev_slope = slope;
    }
}

#[test]
fn chord_rotation_matches_the_notes() {
    for (k, d) in [10.0, 20.0, 30.0, 40.0, 50.0].iter().enumerate() {
        let r = chord_rotation(0.5, d * DEG) / DEG;
        assert_relative_eq!(r, d / 2.0, epsilon = 1e-9);
        let q = chord_rotation(0.25, d * DEG) / DEG;
        let expect = [2.5, 5.0, 7.4, 9.7, 11.9][k];
        assert!((q - expect).abs() < 0.06, "{d}: {q}");
    }
}

#[test]
fn zero_deflection_is_the_clean_table_exactly() {
    let t = SectionTable::naca0012_default();
    for e in [0.15, 0.4, 0.5] {
        let m = model(e);
        for k in -1000..=1000 {
            let a = k as f64 * 0.0071;
            assert_eq!(m.coeffs(&t, a, 0.0), t.coeffs(a));
            assert_eq!(m.coeffs(&t, a, -0.0), t.coeffs(a));
        }
    }
}

#[test]
fn small_deflection_lift_slope_is_two_pi_tau() {
    let t = SectionTable::naca0012_default();
    for e in [0.15, 0.25, 0.3, 0.4, 0.5] {
        let m = model(e);
        let h = 1e-4;
        let dcl = (m.coeffs(&t, 0.0, h).cl - m.coeffs(&t, 0.0, -h).cl) / (2.0 * h);
        // Table slope at 0 is 0.11/deg.
        let a0 = 0.11 / DEG;
        assert_relative_eq!(
            dcl,
            a0 * m.leading_edge_shift() + 2.0 * PI * m.camber_fraction(),
            max_relative = 1e-9
        );
        assert!(
            (dcl / (2.0 * PI * m.tau()) - 1.0).abs() < 0.01,
            "{e}: {dcl}"
        );
        // cm: the table's own cm slope at 0 (Lazauskas, −0.01 per 2°)
        // seen through the LE shift, plus the thin-airfoil dcm/dδ.
        let dcm = (m.coeffs(&t, 0.0, h).cm - m.coeffs(&t, 0.0, -h).cm) / (2.0 * h);
        let table_cm_slope = -0.01 / (2.0 * DEG);
        assert_relative_eq!(
            dcm,
            m.dcm_ddelta() + m.leading_edge_shift() * table_cm_slope,
            max_relative = 1e-9
        );
        // Linear range: same as the notes' clean table at α + τ·δ.
        let (a, d) = (1.0 * DEG, 4.0 * DEG);
        let notes = t.coeffs(a + m.tau() * d).cl;
        assert!((m.coeffs(&t, a, d).cl / notes - 1.0).abs() < 0.005, "{e}");
    }
}

fn first_decrease(m: &FlapModel, t: &SectionTable) -> Option<f64> {
    let mut prev = f64::NEG_INFINITY;
    for k in 0..=870 {
        let d = k as f64 * 1e-3;
        let cl = m.coeffs(t, 0.0, d).cl;
        if cl <= prev {
            return Some(d);
        }
        prev = cl;
    }
    None
}

#[test]
fn lift_increases_monotonically_with_deflection_at_zero_alpha() {
    let t = SectionTable::naca0012_default();
    for e in [0.15, 0.2, 0.25, 0.3, 0.35, 0.4] {
        let m = model(e);
        assert_eq!(first_decrease(&m, &t), None, "E = {e}");
        assert!(m.coeffs(&t, 0.0, 0.87).cl > 1.2, "E = {e}");
    }
    // E = 0.5: the LE shift reaches the table's abrupt stall (documented).
    let d = first_decrease(&model(0.5), &t).expect("known dip at E = 0.5");
    assert!(d > 0.4, "{d}");
}

#[test]
fn pure_equivalent_angle_variant_is_not_monotone_on_this_table() {
    // Why the model splits tau: the notes' form stalls at α = 0 with
    // moderate deflection on the low-Re SK81 table, for every E.
    let t = SectionTable::naca0012_default();
    for e in [0.15, 0.3, 0.4, 0.5] {
        let d = first_decrease(&equivalent_angle_variant(e), &t);
        assert!(matches!(d, Some(x) if x < 0.45), "E = {e}: {d:?}");
    }
}

#[test]
fn odd_even_symmetry_and_finite_everywhere() {
    let t = SectionTable::naca0012_default();
    let m = model(0.4);
    for i in -360..=360 {
        let a = i as f64 * 0.5 * DEG + 1e-3;
        for j in -20..=20 {
            let d = j as f64 * 0.05;
            let p = m.coeffs(&t, a, d);
            let q = m.coeffs(&t, -a, -d);
            assert!(p.cl.is_finite() && p.cd.is_finite() && p.cm.is_finite());
            assert!(p.cd > 0.0);
            assert_relative_eq!(q.cl, -p.cl, epsilon = 1e-10);
            assert_relative_eq!(q.cd, p.cd, epsilon = 1e-10);
            assert_relative_eq!(q.cm, -p.cm, epsilon = 1e-10);
        }
    }
    for a in [1e6, -1e6, 12345.678, PI, -PI] {
        let c = m.coeffs(&t, a, 0.9);
        assert!(c.cl.is_finite() && c.cd.is_finite() && c.cm.is_finite());
    }
}

/// Largest |Δ| of any coefficient between neighbouring samples.
fn max_jump(samples: impl Iterator<Item = SectionCoeffs>) -> f64 {
    let mut prev: Option<SectionCoeffs> = None;
    let mut worst: f64 = 0.0;
    for c in samples {
        if let Some(p) = prev {
            worst = worst
                .max((c.cl - p.cl).abs())
                .max((c.cd - p.cd).abs())
                .max((c.cm - p.cm).abs());
        }
        prev = Some(c);
    }
    worst
}

#[test]
fn continuous_in_alpha_and_delta_over_the_full_range() {
    let t = SectionTable::naca0012_default();
    for e in [0.15, 0.4, 0.5] {
        let m = model(e);
        // Alpha sweeps through ±180° (step 0.02°) at fixed delta.
        let na = 18_000;
        let ha = 2.0 * PI / na as f64;
        for j in -50..=50 {
            let d = j as f64 * 0.02;
            let jump = max_jump((0..=na + 10).map(|i| m.coeffs(&t, -PI + i as f64 * ha, d)));
            assert!(jump < 0.02, "E {e} delta {d}: alpha jump {jump}");
        }
        // Delta sweeps through 0 (step 0.001 rad) at fixed alpha.
        for i in 0..720 {
            let a = -PI + i as f64 * 0.5 * DEG + 0.013;
            let jump = max_jump((-1000..=1000).map(|k| m.coeffs(&t, a, k as f64 * 1e-3)));
            assert!(jump < 0.03, "E {e} alpha {a}: delta jump {jump}");
        }
        // Refining the delta step shrinks the jumps (no hidden step).
        for a in [0.0, 11.0 * DEG, 25.0 * DEG, 150.0 * DEG, PI - 1e-3, -PI] {
            let coarse = max_jump((-100..=100).map(|k| m.coeffs(&t, a, k as f64 * 1e-2)));
            let fine = max_jump((-1000..=1000).map(|k| m.coeffs(&t, a, k as f64 * 1e-3)));
            assert!(
                fine < 0.3 * coarse + 1e-9,
                "E {e} alpha {a}: {coarse} {fine}"
            );
        }
    }
}

#[test]
fn reversed_flow_acts_like_a_leading_edge_flap() {
    let t = SectionTable::naca0012_default();
    let m = model(0.4);
    let h = 1e-4;
    let fwd = (m.coeffs(&t, 0.0, h).cl - m.coeffs(&t, 0.0, -h).cl) / (2.0 * h);
    for a in [PI, -PI, PI - 1e-9] {
        let rev = (m.coeffs(&t, a, h).cl - m.coeffs(&t, a, -h).cl) / (2.0 * h);
        // Same sense (the effective chord rotates nose-up) but much weaker.
        assert!(rev > 0.0 && rev < 0.4 * fwd, "{rev} vs {fwd}");
        let dcm = (m.coeffs(&t, a, h).cm - m.coeffs(&t, a, -h).cm) / (2.0 * h);
        assert!(dcm.is_finite());
    }
    // Exactly at ±180° both sides agree.
    for d in [-0.8, -0.2, 0.3, 0.87] {
        let p = m.coeffs(&t, PI, d);
        let q = m.coeffs(&t, -PI, d);
        assert_relative_eq!(p.cl, q.cl, epsilon = 1e-12);
        assert_relative_eq!(p.cm, q.cm, epsilon = 1e-12);
    }
}

#[test]
fn separated_flow_centre_of_pressure_on_effective_chord() {
    let t = SectionTable::naca0012_default();
    for e in [0.25, 0.4, 0.5] {
        let m = model(e);
        for (a_deg, d) in [(90.0, 0.5), (70.0, -0.87), (120.0, 0.3), (-80.0, 0.87)] {
            let a: f64 = a_deg * DEG;
            // Fully separated at these angles.
            assert_eq!(
                FlapModel::attached_weight(a + m.le_shift * effective_deflection(d)).0,
                0.0
            );
            let c = m.coeffs(&t, a, d);
            let rot = chord_rotation(e, d);
            let clean = t.coeffs(a + rot);
            assert_eq!((c.cl, c.cd), (clean.cl, clean.cd));
            // Independent check in the plate's own axes: the moment about
            // the effective chord's mid-point equals the clean table's
            // moment about its own mid-chord at the rotated angle.
            let ap = a + rot;
            let fz_plate = clean.cl * ap.cos() + clean.cd * ap.sin();
            let m_mid_clean = clean.cm + 0.25 * fz_plate;
            let (tx, tz) = (1.0 - e * (1.0 - d.cos()), -e * d.sin());
            let (mx, mz) = (0.5 * tx - 0.25, 0.5 * tz);
            let fx = -c.cl * a.sin() + c.cd * a.cos();
            let fzb = c.cl * a.cos() + c.cd * a.sin();
            // Moment about M = moment about c/4 + (c/4 − M) × F.
            let m_mid = c.cm + (-mz) * fx - (-mx) * fzb;
            assert_relative_eq!(m_mid, m_mid_clean, epsilon = 1e-12);
        }
    }
}

#[test]
fn trailing_edge_down_lowers_the_stall_angle_but_raises_cl_max() {
    let t = SectionTable::naca0012_default();
    let m = model(0.4);
    let peak = |d: f64| {
        (-200..=400)
            .map(|k| {
                let a = k as f64 * 0.05 * DEG;
                (m.coeffs(&t, a, d).cl, a)
            })
            .fold(
                (f64::NEG_INFINITY, 0.0),
                |b, x| if x.0 > b.0 { x } else { b },
            )
    };
    let (cl0, a0) = peak(0.0);
    let (cl1, a1) = peak(15.0 * DEG);
    assert!(a1 < a0 && cl1 > cl0 + 0.2, "{cl0}@{a0} {cl1}@{a1}");
}

#[test]
fn config_deserializes_flat_and_strict() {
    let c: FlapConfig = toml::from_str("chord_ratio = 0.4\nlimit_rad = 0.87\n").unwrap();
    assert_eq!(
        c,
        FlapConfig {
            chord_ratio: 0.4,
            limit_rad: 0.87
        }
    );
    assert!(c.validate().is_ok());
    assert!(toml::from_str::<FlapConfig>("chord_ratio = 0.4\nlimit_rad = 0.87\nx = 1\n").is_err());
    assert!(toml::from_str::<FlapConfig>("chord_ratio = 0.4\n").is_err());
    // As the aircraft file uses it: flattened next to another field.
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Control {
        #[allow(dead_code)]
        role: String,
        #[serde(flatten)]
        flap: FlapConfig,
    }
    let s: Control =
        toml::from_str("role = \"elevator\"\nchord_ratio = 0.4\nlimit_rad = 0.87\n").unwrap();
    assert_eq!(s.flap.chord_ratio, 0.4);
    for bad in [
        FlapConfig {
            chord_ratio: 0.0,
            limit_rad: 0.5,
        },
        FlapConfig {
            chord_ratio: 1.0,
            limit_rad: 0.5,
        },
        FlapConfig {
            chord_ratio: 0.3,
            limit_rad: 1.2,
        },
        FlapConfig {
            chord_ratio: f64::NAN,
            limit_rad: 0.5,
        },
    ] {
        assert!(bad.validate().is_err());
        let m = FlapModel::new(&bad);
        assert!(m.chord_ratio().is_finite() && m.limit() <= 1.0);
    }
    let m = model(0.4);
    assert_eq!(m.clamp_deflection(2.0), 0.87);
    assert_eq!(m.clamp_deflection(-2.0), -0.87);
}
