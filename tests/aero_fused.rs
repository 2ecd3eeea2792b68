//! The `fused` aero profile in the flight model: the elevator's force is
//! the fused table's, rebuilt from the station flows (not from the model's
//! strip code); the profile's wing cm and body drag; its bad input.

use morphwing::aero::{FlapConfig, FlapModel, FusedFlapTable, SectionTable, XfoilPolars};
use morphwing::aircraft::{AeroProfile, Aircraft, FlapSectionData};
use morphwing::dynamics::{Inputs, Model, State, StationFlow, WingMorph};
use nalgebra::Vector3;

fn aircraft(profile: AeroProfile) -> Aircraft {
    Aircraft {
        aero_profile: profile,
        ..Aircraft::default()
    }
}

fn inputs(elevator: f64) -> Inputs {
    Inputs {
        thrust: 0.0,
        elevator,
        rudder: 0.0,
        left: WingMorph::default(),
        right: WingMorph::default(),
    }
}

/// In straight flight (β = 0, no rates) every tail station sees the same
/// flow, and only the tail's coefficients change with the elevator: the
/// change of the total force has the magnitude q·S_tail·|Δ(cl, cd)| (lift
/// and drag directions are orthonormal and the same for both deflections),
/// with the coefficients of the fused table under `fused` and of the
/// thin-airfoil flap under `physical` and under `fused` with
/// `section_data = "thin_airfoil"`.
#[test]
fn the_elevator_force_is_the_fused_tables() {
    let ac = Aircraft::default();
    let h = &ac.stabilizers[0];
    let cs = h
        .control
        .as_ref()
        .expect("the default tail has an elevator");
    let table = SectionTable::by_name(&h.airfoil).unwrap();
    let analytic = FlapModel::new(&cs.flap);
    let polars = XfoilPolars::naca0012_flap40().unwrap();
    let fused = FusedFlapTable::build(&polars, &table, &analytic).unwrap();
    let mut thin = aircraft(AeroProfile::Fused);
    for s in &mut thin.stabilizers {
        if let Some(c) = s.control.as_mut() {
            c.section_data = FlapSectionData::ThinAirfoil;
        }
    }
    let models = [
        (
            "fused",
            Model::new(&aircraft(AeroProfile::Fused)).unwrap(),
            true,
        ),
        (
            "physical",
            Model::new(&aircraft(AeroProfile::Physical)).unwrap(),
            false,
        ),
        ("fused, thin_airfoil", Model::new(&thin).unwrap(), false),
    ];
    let mut checked = 0;
    for (name, m, uses_table) in &models {
        for alpha in [-0.1, 0.05, 0.2, 0.35] {
            let x = State::flight(25.0, alpha, 0.0, 0.0, 0.0, Vector3::zeros()).to_vec();
            for (d0, d1) in [(0.0, -0.2), (-0.1, 0.3), (0.2, -0.6)] {
                let df = m.loads(&x, &inputs(d1)).force_b - m.loads(&x, &inputs(d0)).force_b;
                let flows: Vec<StationFlow> = m.station_flow(&x, &inputs(d0));
                let tail: Vec<&StationFlow> = flows.iter().filter(|s| s.surface == 2).collect();
                assert_eq!(tail.len(), h.stations);
                let (a, v) = (tail[0].alpha, tail[0].speed);
                assert!(tail
                    .iter()
                    .all(|s| (s.alpha - a).abs() < 1e-12 && (s.speed - v).abs() < 1e-9));
                let (c0, c1) = if *uses_table {
                    (fused.coeffs(a, d0), fused.coeffs(a, d1))
                } else {
                    (
                        analytic.coeffs(&table, a, d0),
                        analytic.coeffs(&table, a, d1),
                    )
                };
                let q_s = 0.5 * ac.air_density * v * v * h.chord * h.span;
                let want = q_s * (c1.cl - c0.cl).hypot(c1.cd - c0.cd);
                assert!(
                    (df.norm() - want).abs() < 1e-9 * want.max(1.0),
                    "{name}, α {alpha}, δ {d0} → {d1}: |ΔF| {} N, table {want} N",
                    df.norm()
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 36);
    // And the two models differ (the test would not see a mix-up otherwise).
    let x = State::flight(25.0, 0.2, 0.0, 0.0, 0.0, Vector3::zeros()).to_vec();
    let f = |m: &Model| m.loads(&x, &inputs(-0.3)).force_b;
    assert!((f(&models[0].1) - f(&models[2].1)).norm() > 0.5);
}

/// The profile's other two choices: the wing's cm is XFOIL's in the
/// attached range (table `naca0012_xfoil_cm`), and the axial body drag is
/// `cd_axial_streamlined` (0.08) on πr².
#[test]
fn wing_cm_and_body_drag_of_the_fused_profile() {
    let ac = Aircraft::default();
    assert_eq!(ac.fuselage.cd_axial_streamlined, 0.08);
    let fused = Model::new(&aircraft(AeroProfile::Fused)).unwrap();
    let mut thin = aircraft(AeroProfile::Fused);
    thin.fuselage.cd_axial_streamlined = 0.0;
    let no_axial = Model::new(&thin).unwrap();
    let x = State::flight(25.0, 0.0, 0.0, 0.0, 0.0, Vector3::zeros()).to_vec();
    let u = inputs(0.0);
    let dx = no_axial.loads(&x, &u).force_b.x - fused.loads(&x, &u).force_b.x;
    let f = &ac.fuselage;
    let want = 0.5 * ac.air_density * 0.08 * std::f64::consts::PI * f.radius.powi(2) * 25.0 * 25.0;
    assert!((dx - want).abs() < 1e-9, "axial drag {dx} N, want {want} N");
    // The smooth cm: XFOIL's 0.25° points, where the Lazauskas table
    // interpolates its 2° rows.
    let xf = SectionTable::naca0012_xfoil_cm();
    let laz = SectionTable::naca0012_default();
    let r = 5.0_f64.to_radians();
    assert_eq!(xf.coeffs(r).cl, laz.coeffs(r).cl);
    assert_eq!(xf.coeffs(r).cm, -0.0108);
    assert!((laz.coeffs(r).cm - (-0.017)).abs() < 1e-12);
}

/// A flapped surface the compiled-in polars are not for is refused under
/// `fused`, naming the field and the way out; `thin_airfoil` builds.
#[test]
fn fused_needs_polars_for_the_flap() {
    let mut ac = aircraft(AeroProfile::Fused);
    if let Some(c) = ac.stabilizers[0].control.as_mut() {
        c.flap = FlapConfig {
            chord_ratio: 0.3,
            limit_rad: 0.8,
        };
    }
    let e = Model::new(&ac)
        .expect_err("no polars for cf/c 0.3")
        .to_string();
    assert!(
        e.contains("stabilizers[0].control.section_data")
            && e.contains("chord_ratio 0.4")
            && e.contains("thin_airfoil"),
        "{e}"
    );
    if let Some(c) = ac.stabilizers[0].control.as_mut() {
        c.section_data = FlapSectionData::ThinAirfoil;
    }
    assert!(Model::new(&ac).is_ok());
    let text = morphwing::aircraft::DEFAULT_AIRCRAFT_TOML.replace(
        "control = { role = \"elevator\", chord_ratio = 0.4, limit_rad = 0.87 }",
        "control = { role = \"elevator\", chord_ratio = 0.4, limit_rad = 0.87, section_data = \"xfoil\" }",
    );
    let e = Aircraft::from_toml_str(&text, "mine.toml")
        .expect_err("unknown section_data")
        .to_string();
    assert!(e.contains("mine.toml") && e.contains("xfoil"), "{e}");
}

/// The default aircraft under `fused` with `polars = FILE` on both
/// controls, written as `aircraft.toml` into `dir` (FILE as given: relative
/// to `dir` when relative), and read back by [`Aircraft::from_file`].
fn with_polars(dir: &std::path::Path, file: &str, section_data: &str) -> Result<Aircraft, String> {
    std::fs::create_dir_all(dir).unwrap();
    let mut text = morphwing::aircraft::DEFAULT_AIRCRAFT_TOML.to_string();
    for role in ["elevator", "rudder"] {
        text = text.replace(
            &format!("control = {{ role = \"{role}\", chord_ratio = 0.4, limit_rad = 0.87 }}"),
            &format!(
                "control = {{ role = \"{role}\", chord_ratio = 0.4, limit_rad = 0.87, \
                 section_data = \"{section_data}\", polars = \"{file}\" }}"
            ),
        );
    }
    assert_eq!(text.matches("polars =").count(), 2, "both controls edited");
    text = text.replacen("aero_profile = \"physical\"", "aero_profile = \"fused\"", 1);
    let path = dir.join("aircraft.toml");
    std::fs::write(&path, text).unwrap();
    let ac = Aircraft::from_file(&path).map_err(|e| e.to_string())?;
    assert_eq!(ac.aero_profile, AeroProfile::Fused);
    Ok(ac)
}

fn test_dir(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("mw_polars_{name}_{}", std::process::id()))
}

/// A polars file is read relative to the aircraft file's folder, and a
/// file with the compiled-in polars' text gives the compiled-in model bit
/// for bit: the file is what the model flies.
#[test]
fn a_polars_file_is_what_the_fused_model_flies() {
    let dir = test_dir("same");
    std::fs::create_dir_all(dir.join("data")).unwrap();
    std::fs::write(
        dir.join("data/mine.csv"),
        morphwing::aero::fused::XFOIL_NACA0012_FLAP40,
    )
    .unwrap();
    let ac = with_polars(&dir, "data/mine.csv", "fused").unwrap();
    let file = ac.stabilizers[0].control.as_ref().unwrap().polars.clone();
    assert_eq!(file, Some(dir.join("data/mine.csv")));
    let mine = Model::new(&ac).unwrap();
    let builtin = Model::new(&aircraft(AeroProfile::Fused)).unwrap();
    for (a, b, el) in [(0.0, 0.0, 0.0), (0.2, 0.1, -0.3), (0.35, -0.2, 0.5)] {
        let x = State::flight(25.0, a, b, 0.0, 0.0, Vector3::new(0.1, -0.2, 0.05)).to_vec();
        let mut u = inputs(el);
        u.rudder = -0.2;
        assert_eq!(
            mine.rhs(&x, &u),
            builtin.rhs(&x, &u),
            "α {a}, β {b}, δe {el}"
        );
    }
    // Another file is another model: the elevator's force follows it.
    let scaled: String = morphwing::aero::fused::XFOIL_NACA0012_FLAP40
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            match f.as_slice() {
                [d, a, cl, cd, cm] if d.parse::<f64>().is_ok() => {
                    let cl: f64 = cl.parse().unwrap();
                    format!("{d},{a},{:.4},{cd},{cm}\n", 0.9 * cl)
                }
                _ => format!("{l}\n"),
            }
        })
        .collect();
    std::fs::write(dir.join("data/scaled.csv"), scaled).unwrap();
    let weaker = Model::new(&with_polars(&dir, "data/scaled.csv", "fused").unwrap()).unwrap();
    let x = State::flight(25.0, 0.05, 0.0, 0.0, 0.0, Vector3::zeros()).to_vec();
    let z = |m: &Model, el: f64| m.loads(&x, &inputs(el)).force_b.z;
    let (d_builtin, d_weaker) = (
        z(&builtin, 0.2) - z(&builtin, 0.0),
        z(&weaker, 0.2) - z(&weaker, 0.0),
    );
    assert!(
        d_builtin < 0.0 && (d_weaker / d_builtin - 0.9).abs() < 0.02,
        "elevator's lift change {d_weaker} N against {d_builtin} N"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped forced-transition polars (`--xtr 0.05`): they parse and
/// fuse, and they have no laminar bubble, which the free-transition ones
/// do: XFOIL's clean lift slope over |α| ≤ 2.5° equals the one over 3–7°
/// within 10 % (free transition: 1.6 times steeper near 0).
#[test]
fn the_forced_transition_polars_have_no_bubble() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let file = root.join("src/aero/data/naca0012_flap40_re250k_xtr005_xfoil.csv");
    let tripped = XfoilPolars::from_file(&file).unwrap();
    let free = XfoilPolars::naca0012_flap40().unwrap();
    let slope = |p: &XfoilPolars, lo: f64, hi: f64| {
        let pts: Vec<_> = p
            .polar(0)
            .iter()
            .filter(|q| q.alpha_deg >= lo && q.alpha_deg <= hi)
            .collect();
        let n = pts.len() as f64;
        let (ma, mc) = (
            pts.iter().map(|q| q.alpha_deg).sum::<f64>() / n,
            pts.iter().map(|q| q.cl).sum::<f64>() / n,
        );
        let sxy: f64 = pts.iter().map(|q| (q.alpha_deg - ma) * (q.cl - mc)).sum();
        let sxx: f64 = pts.iter().map(|q| (q.alpha_deg - ma).powi(2)).sum();
        sxy / sxx * 180.0 / std::f64::consts::PI
    };
    let (t0, t1) = (slope(&tripped, -2.5, 2.5), slope(&tripped, 3.0, 7.0));
    let (f0, f1) = (slope(&free, -2.5, 2.5), slope(&free, 3.0, 7.0));
    assert!(
        (t0 / t1 - 1.0).abs() < 0.1,
        "tripped: {t0:.2} /rad near 0, {t1:.2} /rad at 3–7°"
    );
    assert!(
        f0 / f1 > 1.4,
        "free: {f0:.2} /rad near 0, {f1:.2} /rad at 3–7°"
    );
    let ac = Aircraft::default();
    let h = &ac.stabilizers[0];
    let table = SectionTable::by_name(&h.airfoil).unwrap();
    let flap = FlapModel::new(&h.control.as_ref().unwrap().flap);
    assert!(FusedFlapTable::build(&tripped, &table, &flap).is_ok());
}

/// Bad polars files: a file that is not there, a non-monotonic α (the
/// file, line, column and value named), polars on a control that does not
/// read them, polars for another chord ratio; every error names the field.
#[test]
fn bad_polars_files_are_named() {
    let dir = test_dir("bad");
    let e = with_polars(&dir, "missing.csv", "fused").expect_err("missing");
    assert!(
        e.contains("stabilizers[0].control.polars")
            && e.contains("missing.csv")
            && e.contains("cannot read"),
        "{e}"
    );
    let mut lines: Vec<String> = morphwing::aero::fused::XFOIL_NACA0012_FLAP40
        .lines()
        .map(String::from)
        .collect();
    let k = lines.iter().position(|l| l.starts_with("0,1.5,")).unwrap();
    lines[k] = lines[k].replacen("0,1.5,", "0,1.2,", 1);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bad.csv"), lines.join("\n")).unwrap();
    let e = with_polars(&dir, "bad.csv", "fused").expect_err("non-monotonic");
    assert!(
        e.contains("bad.csv")
            && e.contains(&format!("line {}", k + 1))
            && e.contains("alpha_deg 1.2")
            && e.contains("increase strictly"),
        "{e}"
    );
    std::fs::write(
        dir.join("good.csv"),
        morphwing::aero::fused::XFOIL_NACA0012_FLAP40,
    )
    .unwrap();
    let e = with_polars(&dir, "good.csv", "thin_airfoil").expect_err("not read");
    assert!(
        e.contains("control.polars") && e.contains("section_data = \"fused\""),
        "{e}"
    );
    let mut ac = with_polars(&dir, "good.csv", "fused").unwrap();
    if let Some(c) = ac.stabilizers[0].control.as_mut() {
        c.flap.chord_ratio = 0.3;
    }
    let e = Model::new(&ac)
        .map(|_| ())
        .expect_err("cf/c 0.3")
        .to_string();
    assert!(
        e.contains("stabilizers[0].control.polars")
            && e.contains("good.csv")
            && e.contains("chord_ratio 0.4"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
