//! `morphwing turbulence`: the Dryden generator's records and spectra.

use crate::*;
use serde::Serialize;

/// `check.json` of `morphwing turbulence`: the record's settings, scales,
/// sample intensities and the octave-band comparison with the model.
#[derive(Serialize)]
struct CheckJson<'a> {
    level: &'a str,
    speed_mps: f64,
    height_m: f64,
    span_m: f64,
    duration_s: f64,
    dt_s: f64,
    seed: u64,
    segment: usize,
    scales: ScalesJson,
    sample_sigma: [f64; 6],
    bands: Vec<BandJson>,
    worst_relative_error: f64,
    wall_s: f64,
}

#[derive(Serialize)]
struct ScalesJson {
    length_m: [f64; 3],
    sigma_mps: [f64; 3],
}

#[derive(Serialize)]
struct BandJson {
    component: &'static str,
    band_start_radps: f64,
    estimate: f64,
    model: f64,
    relative_error: f64,
}

#[derive(Args)]
pub(crate) struct TurbulenceArgs {
    /// light, moderate, severe, or a vertical intensity σ_w in m/s.
    #[arg(long, default_value = "moderate", allow_negative_numbers = true)]
    pub(crate) level: String,
    /// Airspeed, m/s.
    #[arg(long, default_value_t = 25.0, allow_hyphen_values = true)]
    pub(crate) speed: f64,
    /// Height above ground, m.
    #[arg(long, default_value_t = morphwing::atmosphere::DEFAULT_HEIGHT, allow_hyphen_values = true)]
    pub(crate) height: f64,
    /// Wingspan, m (default: the aircraft's).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) span: Option<f64>,
    /// Record length, s of simulation time.
    #[arg(long, default_value_t = 3600.0, allow_hyphen_values = true)]
    pub(crate) duration: f64,
    /// Sample interval, s.
    #[arg(long, default_value_t = 0.01, allow_hyphen_values = true)]
    pub(crate) dt: f64,
    /// Seed.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub(crate) seed: u64,
    /// Welch segment length, samples (a power of two is fastest).
    #[arg(long, default_value_t = 16384, allow_negative_numbers = true)]
    pub(crate) segment: usize,
    /// Output folder.
    #[arg(long, default_value = "out/turbulence")]
    pub(crate) out: PathBuf,
}

pub(crate) fn run_turbulence(a: TurbulenceArgs) -> Result<i32> {
    use morphwing::atmosphere::dryden::spectrum_check;
    use morphwing::atmosphere::{Component, Intensity, Severity, MAX_SIGMA};
    let intensity = match (Severity::parse(&a.level), a.level.parse::<f64>()) {
        (Some(v), _) => Intensity::Severity(v),
        (None, Ok(s)) if s.is_finite() && s > 0.0 && s <= MAX_SIGMA => Intensity::Sigma(s),
        _ => bail!(
            "--level {:?}: expected light, moderate, severe or a σ_w in (0, {MAX_SIGMA}] m/s",
            a.level
        ),
    };
    for (flag, v, lo, hi) in [
        ("--speed", a.speed, 1.0, 200.0),
        ("--height", a.height, 1.0, 20_000.0),
        ("--duration", a.duration, 1.0, 86_400.0),
        ("--dt", a.dt, 1e-4, 1.0),
    ] {
        if !(v.is_finite() && v >= lo && v <= hi) {
            bail!("{flag} {v}: must be in [{lo}, {hi}]");
        }
    }
    let span = match a.span {
        Some(b) if b.is_finite() && b > 0.0 && b < 100.0 => b,
        Some(b) => bail!("--span {b}: must be in (0, 100) m"),
        None => Aircraft::default().wingspan(),
    };
    let n = (a.duration / a.dt).round() as usize;
    if a.segment < 64 || a.segment > n {
        bail!(
            "--segment {}: must be at least 64 samples and at most the record ({n})",
            a.segment
        );
    }
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} samples  {elapsed_precise}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let wall = Instant::now();
    let c = spectrum_check(
        intensity,
        a.speed,
        a.height,
        span,
        a.dt,
        a.duration,
        a.seed,
        a.segment,
        (0.1, 10.0),
        &|k, _| bar.set_position(k as u64),
    );
    bar.finish_and_clear();
    let wall_s = wall.elapsed().as_secs_f64();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut csv = String::from("omega_radps");
    for comp in Component::ALL {
        csv += &format!(",{0}_estimate,{0}_model", comp.name());
    }
    csv.push('\n');
    for (k, w) in c.omega.iter().enumerate() {
        csv += &format!("{w}");
        for i in 0..6 {
            csv += &format!(",{},{}", c.estimate[i][k], c.model[i][k]);
        }
        csv.push('\n');
    }
    std::fs::write(a.out.join("psd.csv"), csv)?;
    let mut bands = String::from("component,band_start_radps,estimate,model,relative_error\n");
    for (comp, lo, e, m) in &c.bands {
        bands += &format!("{},{lo},{e},{m},{}\n", comp.name(), e / m - 1.0);
    }
    std::fs::write(a.out.join("bands.csv"), bands)?;
    let units = [
        "(m/s)²/(rad/s)",
        "(m/s)²/(rad/s)",
        "(m/s)²/(rad/s)",
        "(rad/s)²/(rad/s)",
        "(rad/s)²/(rad/s)",
        "(rad/s)²/(rad/s)",
    ];
    let panels: Vec<Panel> = Component::ALL
        .into_iter()
        .enumerate()
        .map(|(i, comp)| {
            Panel {
                log_x: true,
                log_y: true,
                ..Panel::new(
                    format!("{} (σ {:.3})", comp.name(), c.sigma[i]),
                    "ω (rad/s)",
                    format!("PSD {}", units[i]),
                )
            }
            .with_series(Series::new(
                "estimate (Welch)",
                c.omega.clone(),
                c.estimate[i].clone(),
            ))
            .with_series(Series::new("Dryden model", c.omega.clone(), c.model[i].clone()).dashed())
        })
        .collect();
    morphwing::plot::write_panels(
        &a.out.join("psd.svg"),
        &format!(
            "Dryden turbulence: {:.0} s record, {} m/s, {} m; estimate vs MIL-F-8785C",
            a.duration, a.speed, a.height
        ),
        &panels,
        3,
    )?;
    let worst = c.worst();
    let check = CheckJson {
        level: &a.level,
        speed_mps: a.speed,
        height_m: a.height,
        span_m: span,
        duration_s: a.duration,
        dt_s: a.dt,
        seed: a.seed,
        segment: a.segment,
        scales: ScalesJson {
            length_m: c.scales.length,
            sigma_mps: c.scales.sigma,
        },
        sample_sigma: c.sigma,
        bands: c
            .bands
            .iter()
            .map(|&(comp, lo, e, m)| BandJson {
                component: comp.name(),
                band_start_radps: lo,
                estimate: e,
                model: m,
                relative_error: e / m - 1.0,
            })
            .collect(),
        worst_relative_error: worst,
        wall_s,
    };
    std::fs::write(
        a.out.join("check.json"),
        serde_json::to_string_pretty(&check)?,
    )?;
    println!(
        "scales: L_u = L_v = {:.1} m, L_w = {:.1} m; σ_u = σ_v = {:.3} m/s, σ_w = {:.3} m/s",
        c.scales.length[0], c.scales.length[2], c.scales.sigma[0], c.scales.sigma[2]
    );
    for comp in Component::ALL {
        let row: Vec<String> = c
            .bands
            .iter()
            .filter(|b| b.0 == comp)
            .map(|(_, lo, e, m)| format!("{lo:.1}: {:+.0} %", 100.0 * (e / m - 1.0)))
            .collect();
        println!("  {}  {}", comp.name(), row.join("  "));
    }
    println!(
        "worst octave band {:.1} % (0.1-10 rad/s); {} samples in {wall_s:.2} s; wrote {} (psd.csv, psd.svg, bands.csv, check.json)",
        100.0 * worst,
        n,
        a.out.display()
    );
    Ok(0)
}
