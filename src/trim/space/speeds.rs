//! Trim-space extents over several airspeeds.

use super::*;

/// Trim-space extents at several airspeeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedSweep {
    /// One summary per airspeed, in the order given.
    pub extents: Vec<TrimSpaceExtents>,
    /// (max − min) / mean of the origin branch's area over the speeds (the
    /// paper: < 5 % from 25 to 50 m/s).
    pub area_variation: f64,
    /// The same for the area of every feasible point.
    pub area_variation_all: f64,
}

/// Map the trim space of `spec` at each airspeed in `speeds` and summarise
/// each map (the maps run one after another, each on all threads).
pub fn sweep_speeds(
    model: &Model,
    spec: &GridSpec,
    speeds: &[f64],
    settings: &MapSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SpeedSweep, TrimError> {
    let mut extents = Vec::with_capacity(speeds.len());
    let per = spec.alphas.len() * spec.betas.len();
    for (k, &u) in speeds.iter().enumerate() {
        let s = GridSpec {
            speed: u,
            ..spec.clone()
        };
        let off = k * per;
        let total = per * speeds.len();
        let m = map_trim_space(model, &s, settings, &|d, _| progress(off + d, total))?;
        extents.push(m.extents());
    }
    let variation = |areas: Vec<f64>| {
        if areas.is_empty() {
            return 0.0;
        }
        let mean = areas.iter().sum::<f64>() / areas.len() as f64;
        let lo = areas.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = areas.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if mean > 0.0 {
            (hi - lo) / mean
        } else {
            0.0
        }
    };
    let area_variation = variation(extents.iter().map(|e| e.origin_branch.area_rad2).collect());
    let area_variation_all = variation(extents.iter().map(|e| e.all.area_rad2).collect());
    Ok(SpeedSweep {
        extents,
        area_variation,
        area_variation_all,
    })
}
