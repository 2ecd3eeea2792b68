//! The atmosphere: Dryden turbulence against its model spectra, the gust's
//! shape, seeds, and the flight model's view of moving air (Galilean
//! invariance, rotational turbulence as a body rotation).

use morphwing::atmosphere::dryden::{octave_bands, psd, scales, welch_psd};
use morphwing::atmosphere::{Component, Dryden, Intensity, Severity};

/// A record of the six components at fixed airspeed and height.
fn record(intensity: Intensity, seed: u64, v: f64, h: f64, dt: f64, n: usize) -> Vec<[f64; 6]> {
    let mut d = Dryden::new(intensity, 2.0, seed);
    (0..n)
        .map(|_| {
            let (l, r) = d.step(dt, v, h);
            [l[0], l[1], l[2], r[0], r[1], r[2]]
        })
        .collect()
}

/// Octave-band errors of the Welch estimate averaged over `seeds` records
/// of `n` samples, for every component.
fn band_errors(
    int: Intensity,
    seeds: std::ops::RangeInclusive<u64>,
    n: usize,
) -> Vec<(Component, f64, f64)> {
    let (v, h, dt, b) = (25.0, 100.0, 0.01, 2.0);
    let sc = scales(h, int);
    let records: Vec<_> = seeds.map(|s| record(int, s, v, h, dt, n)).collect();
    let mut out = Vec::new();
    for (i, c) in Component::ALL.into_iter().enumerate() {
        let mut acc: Vec<(f64, f64, f64)> = Vec::new();
        for rec in &records {
            let x: Vec<f64> = rec.iter().map(|r| r[i]).collect();
            let (om, ph) = welch_psd(&x, dt, 1 << 14);
            let bands = octave_bands(&om, &ph, |w| psd(c, w, v, b, &sc), 0.1, 10.0);
            if acc.is_empty() {
                acc = bands.iter().map(|(lo, _, m)| (*lo, 0.0, *m)).collect();
            }
            for (a, (_, e, _)) in acc.iter_mut().zip(&bands) {
                a.1 += e / records.len() as f64;
            }
        }
        assert!(acc.len() >= 6, "{}: {} bands", c.name(), acc.len());
        out.extend(acc.into_iter().map(|(lo, e, m)| (c, lo, e / m - 1.0)));
    }
    out
}

#[test]
fn turbulence_records_have_the_dryden_spectra_per_octave() {
    // Four records of 1 h at 100 Hz (25 m/s, 100 m, moderate), Welch with
    // 164 s Hann segments, octave bands 0.1-10 rad/s. One 1 h record
    // scatters by ~10 % (rms) in the lowest bands (seeds 1-8 measured:
    // no bias, extremes +28 %); the mean of four has ~5 %, so 15 % is
    // three of its standard errors. A wrong gain, length or filter order
    // is off by tens of percent to factors.
    let errs = band_errors(Intensity::Severity(Severity::Moderate), 1..=4, 360_000);
    for (c, lo, rel) in &errs {
        assert!(
            rel.abs() < 0.15,
            "{} band from {lo} rad/s: {:+.1} %",
            c.name(),
            100.0 * rel
        );
    }
}

#[test]
fn turbulence_is_zero_mean_and_a_seed_gives_one_record() {
    let int = Intensity::Severity(Severity::Light);
    let a = record(int, 7, 25.0, 100.0, 0.02, 90_000);
    let b = record(int, 7, 25.0, 100.0, 0.02, 90_000);
    let c = record(int, 8, 25.0, 100.0, 0.02, 90_000);
    assert_eq!(a, b, "same seed, same record");
    assert_ne!(a, c, "another seed, another record");
    // 30 min: the mean of each component against its standard error
    // (σ·√(2τ/T), τ = L_u/V the longest correlation time).
    let sc = scales(100.0, int);
    let t = 90_000.0 * 0.02;
    for i in 0..6 {
        let x: Vec<f64> = a.iter().map(|r| r[i]).collect();
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
        let se = sd * (2.0 * sc.length[0] / 25.0 / t).sqrt();
        assert!(sd > 0.0);
        assert!(
            mean.abs() < 4.0 * se,
            "component {i}: mean {mean} vs standard error {se}"
        );
    }
}

/// The linear components keep their σ whatever the airspeed does: flown
/// at an airspeed that swings between 2 and 40 m/s every 0.5 s (a tumbling
/// aircraft) the v and w components' standard deviations over an hour stay
/// within 25 % of σ_v, σ_w (they are the same at every airspeed, frozen
/// field) and never exceed 6 σ. (The filters' canonical states carried over
/// unscaled across the airspeed's changes ran away to ~100 σ.)
#[test]
fn the_turbulence_keeps_its_intensity_when_the_airspeed_swings() {
    let int = Intensity::Severity(Severity::Severe);
    let (h, dt) = (100.0, 0.01);
    let sc = scales(h, int);
    let mut d = Dryden::new(int, 2.0, 3);
    let n = 360_000;
    let (mut s2, mut peak) = ([0.0f64; 3], [0.0f64; 3]);
    for k in 0..n {
        let v = if (k / 50) % 2 == 0 { 2.0 } else { 40.0 };
        let (l, _) = d.step(dt, v, h);
        for i in 0..3 {
            s2[i] += l[i] * l[i] / n as f64;
            peak[i] = peak[i].max(l[i].abs());
        }
    }
    for i in 1..3 {
        let (sd, want) = (s2[i].sqrt(), sc.sigma[i]);
        assert!(
            (sd / want - 1.0).abs() < 0.25 && peak[i] < 6.0 * want,
            "component {i}: σ {sd:.2} m/s (model {want:.2}), peak {:.1} m/s",
            peak[i]
        );
    }
}

#[test]
fn a_gust_is_one_minus_cosine_over_its_length() {
    use morphwing::atmosphere::{gust_velocity, GustSettings};
    let g = GustSettings {
        at: 2.0,
        amplitude: 4.0,
        length: 50.0,
        direction: [0.0, 0.0, -2.0],
    };
    let v = 25.0;
    assert_eq!(gust_velocity(&g, v, 1.9).norm(), 0.0);
    assert_eq!(gust_velocity(&g, v, 2.0 + 50.0 / v + 0.01).norm(), 0.0);
    // Peak half-way, straight up.
    let peak = gust_velocity(&g, v, 2.0 + 25.0 / v);
    assert!((peak.z + 4.0).abs() < 1e-12 && peak.x == 0.0 && peak.y == 0.0);
    // A quarter in: half the amplitude.
    assert!((gust_velocity(&g, v, 2.0 + 12.5 / v).z + 2.0).abs() < 1e-12);
}

mod air {
    use morphwing::aircraft::Aircraft;
    use morphwing::dynamics::frames::{dcm_from_quat, quat_from_euler};
    use morphwing::dynamics::{AirMotion, Inputs, Model, State, StateVec, WingMorph};
    use nalgebra::Vector3;

    fn setup() -> (Model, StateVec, Inputs) {
        let m = Model::new(&Aircraft::default()).expect("default aircraft");
        let s = State {
            pos_n: Vector3::new(1.0, -2.0, -30.0),
            quat: quat_from_euler(0.2, 0.1, 0.7),
            v_b: Vector3::new(24.0, 1.5, 2.0),
            w_b: Vector3::new(0.3, -0.2, 0.1),
        };
        let u = Inputs {
            thrust: 8.0,
            elevator: -0.05,
            rudder: 0.02,
            left: WingMorph::fixed([0.1, 0.2, 0.03]),
            right: WingMorph::fixed([-0.05, 0.1, 0.01]),
        };
        (m, s.to_vec(), u)
    }

    #[test]
    fn a_steady_wind_is_a_galilean_change_of_frame() {
        // Flying at inertial velocity v_b in a uniform wind W is flying at
        // v_r = v_b − C_bn W in still air. The body-frame derivatives then
        // differ only by the frame's rotation of the constant wind,
        // v̇_r = v̇_b + ω × C_bn W; rates and attitude agree exactly.
        let (m, x, u) = setup();
        let air = AirMotion {
            wind_n: Vector3::new(4.0, -6.0, 1.0),
            rot_b: Vector3::zeros(),
        };
        let q = x.fixed_rows::<4>(3).into_owned();
        let mut x_rel = x;
        let v = x.fixed_rows::<3>(7) - dcm_from_quat(&q).transpose() * air.wind_n;
        x_rel.fixed_rows_mut::<3>(7).copy_from(&v);
        let a = m.rhs_air(&x, &u, &air);
        let mut b = m.rhs(&x_rel, &u);
        let w_b = x.fixed_rows::<3>(10).into_owned();
        let shift = w_b.cross(&(dcm_from_quat(&q).transpose() * air.wind_n));
        for k in 0..3 {
            b[7 + k] -= shift[k];
        }
        for i in 3..13 {
            assert!(
                (a[i] - b[i]).abs() < 1e-12 * (1.0 + b[i].abs()),
                "state {i}: {} vs {}",
                a[i],
                b[i]
            );
        }
        // Position moves with the inertial velocity.
        let p = dcm_from_quat(&q) * x.fixed_rows::<3>(7);
        for i in 0..3 {
            assert!((a[i] - p[i]).abs() < 1e-12);
        }
        // The wind does change the loads, and still air is the plain rhs,
        // bit for bit.
        assert!((a - m.rhs(&x, &u)).norm() > 1e-3);
        assert_eq!(m.rhs_air(&x, &u, &AirMotion::STILL), m.rhs(&x, &u));
    }

    #[test]
    fn rotational_turbulence_is_the_aerodynamics_of_the_relative_rotation() {
        // Air rotating at ω_g gives the aerodynamic loads of the airframe
        // rotating at ω − ω_g in still air; the inertial terms keep ω, so
        // compare loads, not accelerations.
        let (m, x, u) = setup();
        let rot = Vector3::new(0.4, -0.1, 0.25);
        let air = AirMotion {
            wind_n: Vector3::zeros(),
            rot_b: rot,
        };
        let mut x_rel = x;
        let w = x.fixed_rows::<3>(10) - rot;
        x_rel.fixed_rows_mut::<3>(10).copy_from(&w);
        let a = m.loads_air(&x, &u, &air);
        let b = m.loads(&x_rel, &u);
        assert!((a.force_b - b.force_b).norm() < 1e-12 * b.force_b.norm());
        assert!((a.moment_s_b - b.moment_s_b).norm() < 1e-12 * b.moment_s_b.norm().max(1.0));
        // A roll gust changes the rolling moment: it acts through the span.
        let l0 = m.loads(&x, &u).moment_s_b.x;
        assert!(
            (a.moment_s_b.x - l0).abs() > 1e-3,
            "roll moment {l0} vs {}",
            a.moment_s_b.x
        );
    }
}

#[test]
fn the_turbulence_command_writes_its_check_and_refuses_bad_input() {
    use std::process::Command;
    let out = std::env::temp_dir().join(format!("mw-turb-{}", std::process::id()));
    let r = Command::new(env!("CARGO_BIN_EXE_morphwing"))
        .args([
            "turbulence",
            "--duration",
            "600",
            "--segment",
            "8192",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("run");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("check.json")).expect("check.json"))
            .expect("json");
    assert!(j["bands"].as_array().is_some_and(|b| b.len() >= 30));
    for f in ["psd.csv", "psd.svg", "bands.csv"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&out);
    for bad in [
        &["--level", "stormy"][..],
        &["--speed", "nan"],
        &["--segment", "10"],
    ] {
        let r = Command::new(env!("CARGO_BIN_EXE_morphwing"))
            .arg("turbulence")
            .args(bad)
            .output()
            .expect("run");
        assert_eq!(r.status.code(), Some(2), "{bad:?}");
        let e = String::from_utf8_lossy(&r.stderr);
        assert!(e.contains(bad[0]), "{bad:?}: {e}");
    }
}

/// `sim` draws the turbulence every 0.02 s whatever `--sample-dt` says:
/// the flight at its end is the same state, to the last digit, sampled
/// every 0.02, 0.01 or 0.03 s, with either integrator. (Drawn at every
/// sample, the sampling changed the flight: 2 m of position and 0.2 rad of
/// roll after 5 s.)
#[test]
fn the_sampling_does_not_change_a_turbulent_sim() {
    let dir = std::env::temp_dir().join(format!("mw_sim_sampling_{}", std::process::id()));
    for integrator in ["dopri", "rk4"] {
        let last: Vec<String> = ["0.02", "0.01", "0.03"]
            .iter()
            .map(|dt| {
                let out = dir.join(format!("{integrator}_{dt}"));
                let r = std::process::Command::new(env!("CARGO_BIN_EXE_morphwing"))
                    .args([
                        "sim",
                        "--duration",
                        "3",
                        "--turbulence",
                        "moderate",
                        "--seed",
                        "1",
                    ])
                    .args(["--sample-dt", dt, "--integrator", integrator, "--out"])
                    .arg(&out)
                    .output()
                    .expect("run sim");
                assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
                let csv = std::fs::read_to_string(out.join("sim.csv")).unwrap();
                let row = csv.lines().last().unwrap().to_string();
                assert!(row.starts_with("3.0"), "{integrator} {dt}: last row {row}");
                row
            })
            .collect();
        assert!(
            last.iter().all(|r| *r == last[0]),
            "{integrator}: {:#?}",
            last
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
