//! `morphwing stability`: the linearization, the modes and the LQR design at a trim.

use crate::*;
use morphwing::guidance::feedback::DesignOutcome;
use serde::Serialize;

#[derive(Args)]
pub(crate) struct StabilityArgs {
    #[command(flatten)]
    pub(crate) point: TrimArgs,
    /// Skip the yaw-perturbation simulation (δψ, δφ of Eq. 7).
    #[arg(long)]
    pub(crate) no_perturbation: bool,
    /// Also design the closed loop's LQR at this trim (the gains the
    /// vehicle and `guidance` missions fly with): spectral radius and
    /// slowest closed-loop mode; with --json the discrete model, weights,
    /// Riccati solution and gain matrices.
    #[arg(long)]
    pub(crate) lqr: bool,
    /// Guidance rate of the LQR design, Hz.
    #[arg(long, default_value_t = 50.0, allow_hyphen_values = true)]
    pub(crate) lqr_rate: f64,
}

/// `morphwing stability --json`: the report, with the yaw perturbation
/// and the LQR design when asked for.
#[derive(Serialize)]
struct StabilityJson<'a> {
    #[serde(flatten)]
    report: &'a morphwing::stability::StabilityReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    yaw_perturbation: Option<&'a morphwing::stability::YawDeviation>,
    #[serde(skip_serializing_if = "Option::is_none")]
    lqr: Option<DesignOutcome>,
}

pub(crate) fn run_stability(a: StabilityArgs) -> Result<i32> {
    let t = &a.point;
    if !(a.lqr_rate.is_finite() && (1.0..=1000.0).contains(&a.lqr_rate)) {
        bail!("--lqr-rate {}: must be in [1, 1000] Hz", a.lqr_rate);
    }
    let ac = t.aircraft.load()?;
    let model = Model::new(&ac)?;
    // The same control set and trim as `morphwing trim` with these options.
    let two_angle = t.two_angle();
    let config = t.morph.config(&ac)?;
    let target = t.target.target();
    t.check_pitch_plane()?;
    let point = match solve_point(&model, &target, &config, two_angle) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: no trim at this point: {e}");
            if !matches!(e, TrimError::InvalidTarget { .. }) {
                if let Ok(Some((p, lim))) =
                    morphwing::guidance::edge_towards(&model, &target, &config)
                {
                    eprint_edge("stability", &p.target, lim, &t.edge_opts());
                }
            }
            return Ok(match e {
                TrimError::InvalidTarget { .. } => 2,
                _ => 1,
            });
        }
    };
    let report = morphwing::stability::stability_report(&model, &point);
    let dev = (!a.no_perturbation)
        .then(|| morphwing::stability::yaw_deviation(&model, &point, &Default::default()));
    let lqr = a.lqr.then(|| {
        morphwing::guidance::feedback::Design::new(
            &model,
            &point,
            &Default::default(),
            1.0 / a.lqr_rate,
        )
    });
    if a.point.json {
        let out = StabilityJson {
            report: &report,
            yaw_perturbation: dev.as_ref(),
            lqr: lqr.as_ref().map(DesignOutcome::from),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("{report}");
        match &lqr {
            Some(Ok(d)) => println!(
                "LQR at {} Hz ({} states): spectral radius {:.5}, slowest closed-loop mode {:.3} /s, Riccati residual {:.1e}",
                a.lqr_rate,
                d.ad.nrows(),
                d.spectral_radius(),
                d.spectral_radius().ln() / d.dt,
                d.residual
            ),
            Some(Err(e)) => println!("LQR: {e}"),
            None => {}
        }
        if let Some(d) = &dev {
            println!(
                "yaw perturbation Δψ = 0.05 rad, t_end = 15 s (Eq. 7): δψ = {:.3}, δφ = {:.3}{}",
                d.delta_psi,
                d.delta_phi,
                if d.diverged { "  (diverged)" } else { "" }
            );
        }
    }
    Ok(0)
}
