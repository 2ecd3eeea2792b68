//! The fixed lifting surfaces and their flap section data.

use super::*;
use std::path::{Path, PathBuf};

/// One fixed lifting surface, split into blade-element strips.
#[derive(Debug, Clone)]
pub(super) struct FixedSurface {
    pub(super) name: String,
    /// Mid-span point of the quarter-chord line, body axes.
    pub(super) centre_b: Vector3<f64>,
    /// Unit span direction.
    pub(super) span_dir_b: Vector3<f64>,
    /// Station k is at `centre_b + station_t[k] · span_dir_b`; mirror-image
    /// stations (k, n − 1 − k) have exactly opposite `t`.
    pub(super) station_t: Vec<f64>,
    /// ρ · semichord · strip width.
    pub(super) k_force: f64,
    pub(super) semichord: f64,
    /// Section moment per unit span over k_force·V²·cm: the chord c
    /// (standard), or the semichord b (the paper profile's Eq. 3).
    pub(super) moment_len: f64,
    pub(super) chord_b: Vector3<f64>,
    pub(super) normal_b: Vector3<f64>,
    pub(super) moment_axis_b: Vector3<f64>,
    pub(super) table: usize,
    pub(super) flap: Option<(ControlRole, SurfaceFlap, f64)>,
}

/// The section model of a flapped surface.
#[derive(Debug, Clone)]
pub(super) enum SurfaceFlap {
    /// Analytic (thin-airfoil plain flap, or the paper's whole-curve shift).
    Analytic(FlapModel),
    /// The fused XFOIL/plate table.
    Fused(Arc<FusedFlapTable>),
}

/// A [`SurfaceFlap`] at one deflection.
pub(super) enum SurfaceFlapAt<'a> {
    Analytic(FlapAt),
    Fused(FusedAt<'a>),
}

impl SurfaceFlap {
    #[inline]
    pub(super) fn at(&self, delta: f64) -> SurfaceFlapAt<'_> {
        match self {
            Self::Analytic(m) => SurfaceFlapAt::Analytic(m.at(delta)),
            Self::Fused(t) => SurfaceFlapAt::Fused(t.at(delta)),
        }
    }

    pub(super) fn stall_shift(&self, delta: f64) -> f64 {
        match self {
            Self::Analytic(m) => m.stall_shift(delta),
            Self::Fused(t) => t.stall_shift(delta.clamp(-t.delta_max(), t.delta_max())),
        }
    }
}

/// The fused tables built so far by [`Model::new`], one per (section table,
/// chord ratio, limit), and the polars they are built from (parsed once).
#[derive(Default)]
pub(super) struct FusedCache {
    /// Per polars file (`None`: the compiled-in polars), parsed once.
    pub(super) polars: Vec<(Option<PathBuf>, XfoilPolars)>,
    pub(super) built: Vec<(FusedKey, Arc<FusedFlapTable>)>,
}

/// (section table, chord ratio, limit, polars file).
pub(super) type FusedKey = (String, u64, u64, Option<PathBuf>);

/// The fused table of a flapped surface on section table `table`, from
/// the polars file `polars` or, without one, the compiled-in NACA 0012
/// polars; an error names the aircraft file `path` and `field`.
pub(super) fn fused_flap(
    cache: &mut FusedCache,
    table: &SectionTable,
    path: &str,
    airfoil: &str,
    flap: &FlapModel,
    polars: Option<&Path>,
    field: &str,
) -> Result<Arc<FusedFlapTable>, AircraftError> {
    let invalid = |problem: String| AircraftError::Invalid {
        path: path.to_string(),
        field: field.into(),
        problem,
    };
    let file = polars.map(Path::to_path_buf);
    let key = (
        table.name().to_string(),
        flap.chord_ratio().to_bits(),
        flap.limit().to_bits(),
        file.clone(),
    );
    if let Some((_, t)) = cache.built.iter().find(|(k, _)| *k == key) {
        return Ok(t.clone());
    }
    // The compiled-in polars are NACA 0012's; a polars file is the user's
    // statement of what the section is.
    if file.is_none() && !airfoil.starts_with("naca0012") {
        return Err(invalid(format!(
            "the fused polars are for NACA 0012, this surface's airfoil is `{airfoil}`; set \
             section_data = \"thin_airfoil\" (or give its own polars)"
        )));
    }
    let k = match cache.polars.iter().position(|(f, _)| *f == file) {
        Some(k) => k,
        None => {
            let p = match &file {
                Some(f) => XfoilPolars::from_file(f),
                None => XfoilPolars::naca0012_flap40(),
            }
            .map_err(|e| invalid(e.to_string()))?;
            cache.polars.push((file.clone(), p));
            cache.polars.len() - 1
        }
    };
    let polars = &cache.polars[k].1;
    let t = Arc::new(
        FusedFlapTable::build(polars, table, flap)
            .map_err(|e| invalid(format!("{e}; or set section_data = \"thin_airfoil\"")))?,
    );
    cache.built.push((key, t.clone()));
    Ok(t)
}
