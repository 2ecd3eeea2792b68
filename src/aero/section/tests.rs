use super::*;
use approx::assert_relative_eq;

use crate::aero::test_rng::Lcg;

/// Degrees to the stored breakpoint angle (±180° are exactly ±π).
fn rad(a: f64) -> f64 {
    if a.abs() == 180.0 {
        a.signum() * PI
    } else {
        a.to_radians()
    }
}

fn default_half_columns() -> SectionColumns {
    let sk = SectionColumns::from_csv_str("sk", SK_360K).unwrap();
    SectionColumns {
        name: "half".into(),
        cl: sk.cl,
        cd: sk.cd,
        cm: SectionTable::naca0012_default_cm_half().unwrap(),
    }
}

#[test]
fn default_table_covers_full_range_and_is_named() {
    let t = SectionTable::naca0012_default();
    assert_eq!(t.name(), "naca0012");
    let bp = t.breakpoints();
    assert_eq!(bp[0].alpha, -PI);
    assert_eq!(bp[bp.len() - 1].alpha, PI);
    // SK81 grid: 0..27 by 1 and 30..180 by 5 = 59 rows, mirrored: 117.
    assert_eq!(bp.len(), 117);
    // The smooth-cm variant adds the 0.25° points over 0..12° that are
    // not whole degrees (36): 95, mirrored: 189.
    let x = SectionTable::naca0012_xfoil_cm();
    assert_eq!(x.name(), "naca0012_xfoil_cm");
    assert_eq!(x.breakpoints().len(), 189);
    assert_eq!(bp[0].coeffs, bp[bp.len() - 1].coeffs);
    for w in bp.windows(2) {
        assert!(w[1].alpha > w[0].alpha);
    }
}

#[test]
fn zero_lift_and_symmetry() {
    let t = SectionTable::naca0012_default();
    let c0 = t.coeffs(0.0);
    assert_eq!(c0.cl, 0.0);
    assert_eq!(c0.cm, 0.0);
    assert_eq!(t.coeffs(PI).cl, 0.0);
    assert_eq!(t.coeffs(PI).cm, 0.0);
    let mut rng = Lcg(7);
    for k in 0..2000 {
        let a = if k < 360 {
            (k as f64 * 0.5).to_radians()
        } else {
            rng.next_f64() * PI
        };
        let p = t.coeffs(a);
        let m = t.coeffs(-a);
        assert_relative_eq!(m.cl, -p.cl, epsilon = 1e-12);
        assert_relative_eq!(m.cd, p.cd, epsilon = 1e-12);
        assert_relative_eq!(m.cm, -p.cm, epsilon = 1e-12);
    }
}

#[test]
fn lift_slope_near_two_pi() {
    let t = SectionTable::naca0012_default();
    // Least-squares slope through the origin over ±4°.
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for k in -40..=40 {
        let a = (k as f64 * 0.1).to_radians();
        sxy += a * t.coeffs(a).cl;
        sxx += a * a;
    }
    let slope = sxy / sxx;
    // SK81: 0.11 per degree = 6.3025 per radian.
    assert_relative_eq!(slope, 0.11 * 180.0 / PI, max_relative = 1e-9);
    assert!((slope / TAU - 1.0).abs() < 0.10, "slope {slope}");
}

#[test]
fn drag_at_90_deg_is_the_csv_value() {
    let t = SectionTable::naca0012_default();
    let row = SK_360K
        .lines()
        .find(|l| l.starts_with("90,"))
        .expect("90 deg row");
    let cd90: f64 = row.split(',').nth(2).unwrap().parse().unwrap();
    assert_eq!(cd90, 1.8);
    assert_eq!(t.coeffs(90f64.to_radians()).cd, cd90);
    assert_eq!(t.coeffs(-90f64.to_radians()).cd, cd90);
}

#[test]
fn reproduces_every_source_row_exactly() {
    let t = SectionTable::naca0012_default();
    let sk = SectionColumns::from_csv_str("sk", SK_360K).unwrap();
    assert_eq!(sk.cl.points.len(), 59);
    for &(a, v) in &sk.cl.points {
        let r = rad(a);
        assert_eq!(t.coeffs(r).cl, v, "cl at {a}");
        assert_eq!(t.coeffs(-r).cl, -v, "cl at -{a}");
    }
    for &(a, v) in &sk.cd.points {
        let r = rad(a);
        assert_eq!(t.coeffs(r).cd, v, "cd at {a}");
        assert_eq!(t.coeffs(-r).cd, v, "cd at -{a}");
    }
    let laz = SectionColumns::from_csv_str("laz", LAZAUSKAS_CM_360K).unwrap();
    assert_eq!(laz.cm.points.len(), 16);
    for &(a, v) in &laz.cm.points {
        assert_eq!(t.coeffs(a.to_radians()).cm, v, "cm at {a}");
    }
    // The smooth-cm variant: Lazauskas beyond the join from XFOIL's
    // clean cm (10..12°), XFOIL's clean cm for 0 < α ≤ 10° exactly, and
    // the same cl as the default.
    let x = SectionTable::naca0012_xfoil_cm();
    for &(a, v) in laz.cm.points.iter().filter(|p| p.0 > 12.0) {
        assert_eq!(x.coeffs(a.to_radians()).cm, v, "cm at {a}");
    }
    let xf = crate::aero::XfoilPolars::naca0012_flap40().unwrap();
    let mut n = 0;
    for q in xf
        .polar(0)
        .iter()
        .filter(|q| q.alpha_deg > 0.0 && q.alpha_deg <= 10.0)
    {
        let r = q.alpha_deg.to_radians();
        assert_eq!(x.coeffs(r).cm, q.cm, "cm at {}", q.alpha_deg);
        assert_eq!(x.coeffs(-r).cm, -q.cm, "cm at -{}", q.alpha_deg);
        n += 1;
    }
    assert_eq!(n, 40);
    for &(a, v) in &sk.cl.points {
        assert_eq!(x.coeffs(rad(a)).cl, v, "cl at {a}");
    }
    // Critzos rows from 25°, with the documented offset removed.
    let cr = SectionColumns::from_csv_str("cr", CRITZOS_1800K).unwrap();
    let (c0, c180) = (-0.0149, -0.0405);
    let mut n = 0;
    for &(a, v) in cr.cm.points.iter().filter(|p| p.0 >= 25.0) {
        let corrected = v - (c0 * (1.0 - a / 180.0) + c180 * a / 180.0);
        let got = t.coeffs(rad(a)).cm;
        assert_relative_eq!(got, corrected, epsilon = 1e-15);
        n += 1;
    }
    assert_eq!(n, 34);
    assert_eq!(t.coeffs(PI).cm, 0.0);
    // Spot values of the corrected Critzos cm.
    assert_relative_eq!(t.coeffs(90f64.to_radians()).cm, -0.5181, epsilon = 1e-12);
    assert_relative_eq!(t.coeffs(25f64.to_radians()).cm, -0.11104, epsilon = 1e-5);
}

#[test]
fn full_range_csv_reproduces_rows_and_wraps() {
    // The whole Critzos file (both halves, as published) as a full-range
    // table, exercising the non-symmetric path.
    let t = SectionTable::from_csv_str("critzos", CRITZOS_1800K).unwrap();
    let cols = SectionColumns::from_csv_str("critzos", CRITZOS_1800K).unwrap();
    assert_eq!(t.breakpoints().len(), 113);
    for (&(a, cl), (&(_, cd), &(_, cm))) in cols
        .cl
        .points
        .iter()
        .zip(cols.cd.points.iter().zip(cols.cm.points.iter()))
    {
        let r = rad(a);
        let c = t.coeffs(r);
        assert_eq!((c.cl, c.cd, c.cm), (cl, cd, cm), "row {a}");
    }
    assert_eq!(t.coeffs(PI), t.coeffs(-PI));
}

#[test]
fn wrap_around() {
    let t = SectionTable::naca0012_default();
    let mut rng = Lcg(11);
    for _ in 0..5000 {
        let a = (rng.next_f64() * 2.0 - 1.0) * PI;
        let c = t.coeffs(a);
        for k in [-3.0, -1.0, 1.0, 2.0, 17.0] {
            let d = t.coeffs(a + k * TAU);
            assert_relative_eq!(c.cl, d.cl, epsilon = 1e-11);
            assert_relative_eq!(c.cd, d.cd, epsilon = 1e-11);
            assert_relative_eq!(c.cm, d.cm, epsilon = 1e-11);
        }
    }
    assert_eq!(t.coeffs(PI), t.coeffs(-PI));
    assert_eq!(t.coeffs(3.0 * PI), t.coeffs(-PI));
    assert_eq!(wrap_pi(PI), -PI);
    assert_eq!(wrap_pi(-PI), -PI);
    assert!(wrap_pi(1e300).is_finite());
    assert!((-PI..PI).contains(&wrap_pi(-1e-300 - PI)));
    // Continuity through ±π.
    let e = 1e-9;
    let (l, r) = (t.coeffs(PI - e), t.coeffs(-PI + e));
    assert!((l.cl - r.cl).abs() < 1e-6 && (l.cd - r.cd).abs() < 1e-6);
    assert!(t.coeffs(f64::NAN).cl.is_nan());
    assert!(t.coeffs(f64::INFINITY).cd.is_nan());
}

#[test]
fn lookup_matches_brute_force_interpolation_of_source_columns() {
    let t = SectionTable::naca0012_default();
    // Reference: each completed source column's own interpolation (deg).
    let full = default_half_columns().symmetric_completion().unwrap();
    let mut rng = Lcg(42);
    for _ in 0..10_000 {
        let deg = rng.next_f64() * 360.0 - 180.0;
        let c = t.coeffs(deg.to_radians());
        let cl = full.cl.interpolate(deg).unwrap();
        let cd = full.cd.interpolate(deg).unwrap();
        let cm = full.cm.interpolate(deg).unwrap();
        assert_relative_eq!(c.cl, cl, epsilon = 1e-12);
        assert_relative_eq!(c.cd, cd, epsilon = 1e-12);
        assert_relative_eq!(c.cm, cm, epsilon = 1e-12);
    }
}

#[test]
fn alternative_reynolds_numbers() {
    for (re, name, stall_drop_deg) in [
        (SheldahlKlimasRe::Re160k, "naca0012_re160k", 10.0),
        (SheldahlKlimasRe::Re360k, "naca0012_re360k", 12.0),
        (SheldahlKlimasRe::Re700k, "naca0012_re700k", 14.0),
    ] {
        let t = SectionTable::naca0012_sheldahl_klimas(re);
        assert_eq!(t.name(), name);
        assert_eq!(SectionTable::by_name(name).unwrap(), t);
        let before = t.coeffs((stall_drop_deg - 2.0f64).to_radians()).cl;
        let after = t.coeffs(stall_drop_deg.to_radians()).cl;
        assert!(after < 0.7 * before, "{name}: {before} -> {after}");
    }
    let d = SectionTable::naca0012_default();
    let s = SectionTable::naca0012_sheldahl_klimas(SheldahlKlimasRe::Re360k);
    assert_eq!(d.breakpoints(), s.breakpoints());
    assert!(matches!(
        SectionTable::by_name("st50"),
        Err(AeroError::UnknownTable { .. })
    ));
}

fn csv_err(text: &str) -> (usize, String) {
    match SectionColumns::from_csv_str("t", text) {
        Err(e @ AeroError::Csv { line, .. }) => {
            let s = e.to_string();
            assert!(
                s.contains("`t`") && s.contains(&format!("line {line}")),
                "{s}"
            );
            (line, s)
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn bad_csv_names_the_line() {
    assert_eq!(csv_err("alpha,cl,cd,cm\n0,0,0,0\n").0, 1);
    assert_eq!(csv_err("").0, 1);
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n").0, 1);
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,0.1,x,0\n").0, 3);
    assert!(csv_err("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,0.1,x,0\n")
        .1
        .contains("cd"));
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n0,0,0.01\n").0, 2);
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n0,0,0.01,0,5\n").0, 2);
    assert_eq!(
        csv_err("alpha_deg,cl,cd,cm\n\n1,0,0.01,0\n1,0,0.01,0\n").0,
        4
    );
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n2,0,0.01,0\n1,0,0.01,0\n").0, 3);
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n,0,0.01,0\n").0, 2);
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n0,nan,0.01,0\n").0, 2);
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n0,0,inf,0\n").0, 2);
    assert_eq!(csv_err("alpha_deg,cl,cd,cm\n190,0,0.01,0\n").0, 2);
    assert_eq!(
        csv_err("alpha_deg,cl,cd,cm\n# c\n0,0,0.01,0\n5,1e,0,0\n").0,
        4
    );
    // Accepted: BOM, CRLF, comments, empty fields.
    let ok = "\u{feff}alpha_deg,cl,cd,cm\r\n# comment\r\n0,0,0.01,\r\n10,,0.02,0\r\n";
    let c = SectionColumns::from_csv_str("t", ok).unwrap();
    assert_eq!(c.cl.points, vec![(0.0, 0.0)]);
    assert_eq!(c.cd.points, vec![(0.0, 0.01), (10.0, 0.02)]);
    assert_eq!(c.cm.points, vec![(10.0, 0.0)]);
}

#[test]
fn bad_tables_are_errors_not_panics() {
    let half = "alpha_deg,cl,cd,cm\n0,0,0.01,0\n90,0.1,2,-0.5\n180,0,0.02,0\n";
    // Half data are not a full-range table.
    let e = SectionTable::from_csv_str("h", half).unwrap_err();
    assert!(e.to_string().contains("symmetric_completion"), "{e}");
    let t = SectionTable::from_symmetric_half_csv_str("h", half).unwrap();
    assert_eq!(t.breakpoints().len(), 5);
    assert_eq!(t.coeffs((-90f64).to_radians()).cl, -0.1);
    // Non-zero odd coefficient at 0 or 180 deg.
    let off = "alpha_deg,cl,cd,cm\n0,0,0.01,-0.01\n180,0,0.02,0\n";
    let e = SectionTable::from_symmetric_half_csv_str("o", off).unwrap_err();
    assert!(
        e.to_string().contains("cm") && e.to_string().contains("`o`"),
        "{e}"
    );
    // Not periodic.
    let np = "alpha_deg,cl,cd,cm\n-180,0,0.02,0\n180,0,0.03,0\n";
    let e = SectionTable::from_csv_str("np", np).unwrap_err();
    assert!(e.to_string().contains("cd"), "{e}");
    // Missing column.
    let mc = "alpha_deg,cl,cd,cm\n-180,0,0.02,\n180,0,0.02,\n";
    assert!(SectionTable::from_csv_str("mc", mc).is_err());
    // Hand-built columns with bad order.
    let mut cols = SectionColumns::from_csv_str("x", np).unwrap();
    cols.cd = Column::new(vec![(-180.0, 0.0), (0.0, 1.0), (-10.0, 1.0), (180.0, 0.0)]);
    assert!(SectionTable::from_columns(&cols).is_err());
    cols.cd = Column::new(vec![(-180.0, 0.0), (0.0, f64::NAN), (180.0, 0.0)]);
    assert!(SectionTable::from_columns(&cols).is_err());
}

#[test]
fn column_helpers() {
    let c = Column::new(vec![(0.0, 1.0), (10.0, 3.0), (20.0, 2.0)]);
    assert_eq!(c.interpolate(5.0), Some(2.0));
    assert_eq!(c.interpolate(20.0), Some(2.0));
    assert_eq!(c.interpolate(-1.0), None);
    assert_eq!(c.interpolate(21.0), None);
    let z = c.without_linear_offset(0.0, 20.0).unwrap();
    assert_eq!(z.points[0].1, 0.0);
    assert_eq!(z.points[2].1, 0.0);
    assert_relative_eq!(z.points[1].1, 1.5);
    assert!(c.without_linear_offset(0.0, 30.0).is_none());
    assert_eq!(c.restricted(5.0, 20.0).points.len(), 2);
    assert!(c.joined(&c).is_none());
    let up = Column::new(vec![(25.0, 0.0)]);
    assert_eq!(c.joined(&up).unwrap().points.len(), 4);
}

#[test]
fn bins_handle_dense_and_coarse_tables() {
    // Very uneven grid: 0.01° steps near zero, one huge segment.
    let mut pts = vec![(-180.0, 0.0)];
    for k in -50..=50 {
        pts.push((k as f64 * 0.01, (k as f64 * 0.01).sin()));
    }
    pts.push((180.0, 0.0));
    let col = Column::new(pts);
    let cols = SectionColumns {
        name: "dense".into(),
        cl: col.clone(),
        cd: col.clone(),
        cm: col.clone(),
    };
    let t = SectionTable::from_columns(&cols).unwrap();
    let mut rng = Lcg(3);
    for _ in 0..20_000 {
        let deg = if rng.next_f64() < 0.5 {
            rng.next_f64() * 1.2 - 0.6
        } else {
            rng.next_f64() * 360.0 - 180.0
        };
        let c = t.coeffs(deg.to_radians());
        assert_relative_eq!(c.cl, col.interpolate(deg).unwrap(), epsilon = 1e-12);
    }
}
