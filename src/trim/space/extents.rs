//! What a map spans: the outermost feasible point of each row and column,
//! the limiting controls along the edge, extents per region.

use super::*;

/// Outermost feasible β of one α row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RowBounds {
    /// Angle of attack of the row, rad.
    pub alpha: f64,
    /// Smallest feasible β, rad (`None`: no feasible point in the row).
    pub beta_min: Option<f64>,
    /// Largest feasible β, rad.
    pub beta_max: Option<f64>,
}

/// Outermost feasible α of one β column.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ColumnBounds {
    /// Sideslip of the column, rad.
    pub beta: f64,
    /// Smallest feasible α, rad.
    pub alpha_min: Option<f64>,
    /// Largest feasible α, rad.
    pub alpha_max: Option<f64>,
}

/// The boundary of the feasible region.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Boundary {
    /// Per α row, ascending α.
    pub rows: Vec<RowBounds>,
    /// Per β column, ascending β.
    pub columns: Vec<ColumnBounds>,
    /// A closed outline `(β, α)` in rad: up the β-max side of the rows, back
    /// down the β-min side (exact where every row's feasible set is one
    /// interval).
    pub polygon: Vec<(f64, f64)>,
}

/// How often a control bounds the trim space.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LimitCount {
    /// Control name, `no_trim` (no trim with every control free: past a
    /// fold of the branch) or `other_branch` (a trim exists there, but on a
    /// branch not continuously connected to this region).
    pub control: String,
    /// Number of points.
    pub count: usize,
}

/// Which feasible points a summary or boundary covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    /// Every feasible point, any branch.
    AllFeasible,
    /// The branch connected to level flight at the origin.
    OriginBranch,
}

/// Extents of one region of a map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionExtents {
    /// The region.
    pub region: Region,
    /// Points in the region.
    pub points: usize,
    /// Fraction of the grid points in the region.
    pub fraction: f64,
    /// Area of the region (sum of its cells' areas), rad².
    pub area_rad2: f64,
    /// Largest α in the β = 0 column, rad.
    pub alpha_max_at_beta0: Option<f64>,
    /// Smallest α in the β = 0 column, rad.
    pub alpha_min_at_beta0: Option<f64>,
    /// Largest |β| in the α = 0 row, rad.
    pub beta_abs_max_at_alpha0: Option<f64>,
    /// Largest |β| anywhere, rad.
    pub beta_abs_max: Option<f64>,
    /// Largest α anywhere, rad.
    pub alpha_max: Option<f64>,
    /// Smallest α anywhere, rad.
    pub alpha_min: Option<f64>,
    /// What stops the region at its edge: over the grid points outside it
    /// with a 4-neighbour inside, the limiting control (most frequent
    /// first).
    pub edge_limits: Vec<LimitCount>,
    /// Over the region's points with a 4-neighbour outside, the control
    /// closest to its limit (relative to its range), most frequent first.
    pub edge_nearest_limit: Vec<LimitCount>,
}

/// Summary of a trim-space map (`--json` friendly).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimSpaceExtents {
    /// Airspeed, m/s.
    pub speed: f64,
    /// Roll, rad.
    pub roll: f64,
    /// Morph configuration.
    pub config: MorphConfig,
    /// Grid size (α rows, β columns).
    pub grid: (usize, usize),
    /// All points.
    pub total_points: usize,
    /// The β of the column used for the "at β = 0" figures (the grid column
    /// nearest 0), rad.
    pub beta0_column: f64,
    /// The α of the row used for the "at α = 0" figures, rad.
    pub alpha0_row: f64,
    /// Every feasible point.
    pub all: RegionExtents,
    /// The branch connected to level flight (the paper's trim space).
    pub origin_branch: RegionExtents,
    /// Number of trim branches found.
    pub branches: usize,
    /// The limiting control over all infeasible points.
    pub all_limits: Vec<LimitCount>,
}

pub(super) fn counts(labels: impl Iterator<Item = &'static str>) -> Vec<LimitCount> {
    let mut v: Vec<LimitCount> = Vec::new();
    for l in labels {
        match v.iter_mut().find(|c| c.control == l) {
            Some(c) => c.count += 1,
            None => v.push(LimitCount {
                control: l.to_string(),
                count: 1,
            }),
        }
    }
    v.sort_by(|a, b| b.count.cmp(&a.count).then(a.control.cmp(&b.control)));
    v
}

/// Cell widths around the centres `v` (midpoints; the end cells mirror).
pub(super) fn cell_widths(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    if n == 1 {
        return vec![0.0];
    }
    (0..n)
        .map(|k| {
            let lo = if k == 0 {
                v[0]
            } else {
                0.5 * (v[k - 1] + v[k])
            };
            let hi = if k + 1 == n {
                v[n - 1]
            } else {
                0.5 * (v[k] + v[k + 1])
            };
            let pad = if k == 0 {
                0.5 * (v[1] - v[0])
            } else if k + 1 == n {
                0.5 * (v[n - 1] - v[n - 2])
            } else {
                0.0
            };
            hi - lo + pad
        })
        .collect()
}

pub(super) fn nearest_index(v: &[f64], x: f64) -> usize {
    let mut best = 0;
    for (k, &y) in v.iter().enumerate() {
        if (y - x).abs() < (v[best] - x).abs() {
            best = k;
        }
    }
    best
}

pub(super) fn fmin(v: impl Iterator<Item = f64>) -> Option<f64> {
    v.fold(None, |m, x| Some(m.map_or(x, |m: f64| m.min(x))))
}

pub(super) fn fmax(v: impl Iterator<Item = f64>) -> Option<f64> {
    v.fold(None, |m, x| Some(m.map_or(x, |m: f64| m.max(x))))
}

impl TrimSpaceMap {
    /// Number of α rows and β columns.
    pub fn shape(&self) -> (usize, usize) {
        (self.spec.alphas.len(), self.spec.betas.len())
    }

    /// The point at α index `ia`, β index `ib`.
    pub fn at(&self, ia: usize, ib: usize) -> &MapPoint {
        &self.points[ia * self.spec.betas.len() + ib]
    }

    fn neighbours(&self, ia: usize, ib: usize) -> impl Iterator<Item = &MapPoint> + '_ {
        let (na, nb) = self.shape();
        [
            (ia.wrapping_sub(1), ib),
            (ia + 1, ib),
            (ia, ib.wrapping_sub(1)),
            (ia, ib + 1),
        ]
        .into_iter()
        .filter(move |&(i, j)| i < na && j < nb)
        .map(move |(i, j)| self.at(i, j))
    }

    fn in_region(&self, p: &MapPoint, region: Region) -> bool {
        match region {
            Region::AllFeasible => p.feasible,
            Region::OriginBranch => p.on_origin_branch(),
        }
    }

    /// Per-row and per-column outermost feasible points, and an outline.
    pub fn boundary(&self) -> Boundary {
        self.boundary_of(Region::AllFeasible)
    }

    /// As [`Self::boundary`], for one region.
    pub fn boundary_of(&self, region: Region) -> Boundary {
        let (na, nb) = self.shape();
        let (al, be) = (&self.spec.alphas, &self.spec.betas);
        let inside = |ia: usize, ib: usize| self.in_region(self.at(ia, ib), region);
        let rows: Vec<RowBounds> = (0..na)
            .map(|ia| {
                let f = (0..nb).filter(|&ib| inside(ia, ib));
                RowBounds {
                    alpha: al[ia],
                    beta_min: fmin(f.clone().map(|ib| be[ib])),
                    beta_max: fmax(f.map(|ib| be[ib])),
                }
            })
            .collect();
        let columns = (0..nb)
            .map(|ib| {
                let f = (0..na).filter(|&ia| inside(ia, ib));
                ColumnBounds {
                    beta: be[ib],
                    alpha_min: fmin(f.clone().map(|ia| al[ia])),
                    alpha_max: fmax(f.map(|ia| al[ia])),
                }
            })
            .collect();
        let mut polygon: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| r.beta_max.map(|b| (b, r.alpha)))
            .collect();
        polygon.extend(
            rows.iter()
                .rev()
                .filter_map(|r| r.beta_min.map(|b| (b, r.alpha))),
        );
        if let Some(&p) = polygon.first() {
            polygon.push(p);
        }
        Boundary {
            rows,
            columns,
            polygon,
        }
    }

    /// Extents of one region.
    pub fn region_extents(&self, region: Region) -> RegionExtents {
        let (na, nb) = self.shape();
        let (al, be) = (&self.spec.alphas, &self.spec.betas);
        let j0 = nearest_index(be, 0.0);
        let i0 = nearest_index(al, 0.0);
        let inside = |p: &MapPoint| self.in_region(p, region);
        let members = || self.points.iter().filter(|p| inside(p));
        let (wa, wb) = (cell_widths(al), cell_widths(be));
        let mut area = 0.0;
        let mut edge = Vec::new();
        let mut edge_near = Vec::new();
        for (ia, &wia) in wa.iter().enumerate() {
            for (ib, &wib) in wb.iter().enumerate() {
                let p = self.at(ia, ib);
                if inside(p) {
                    area += wia * wib;
                    if self.neighbours(ia, ib).any(|q| !inside(q)) {
                        edge_near.push(self.nearest_limit(p));
                    }
                } else if self.neighbours(ia, ib).any(inside) {
                    edge.push(if p.feasible {
                        // What stops continuation from the region into it.
                        let k = ia * nb + ib;
                        self.branch_stops
                            .iter()
                            .find(|s| s.to == k && inside(&self.points[s.from]))
                            .map_or("other_branch", |s| s.reason)
                    } else {
                        p.limit_label()
                    });
                }
            }
        }
        let n = members().count();
        let col = || (0..na).filter(|&i| inside(self.at(i, j0))).map(|i| al[i]);
        RegionExtents {
            region,
            points: n,
            fraction: n as f64 / (na * nb) as f64,
            area_rad2: area,
            alpha_max_at_beta0: fmax(col()),
            alpha_min_at_beta0: fmin(col()),
            beta_abs_max_at_alpha0: fmax(
                (0..nb)
                    .filter(|&j| inside(self.at(i0, j)))
                    .map(|j| be[j].abs()),
            ),
            beta_abs_max: fmax(members().map(|p| p.beta.abs())),
            alpha_max: fmax(members().map(|p| p.alpha)),
            alpha_min: fmin(members().map(|p| p.alpha)),
            edge_limits: counts(edge.into_iter()),
            edge_nearest_limit: counts(edge_near.into_iter()),
        }
    }

    /// The summary: extents, area, and what bounds the space, for every
    /// feasible point and for the branch connected to level flight.
    pub fn extents(&self) -> TrimSpaceExtents {
        let (na, nb) = self.shape();
        let (al, be) = (&self.spec.alphas, &self.spec.betas);
        TrimSpaceExtents {
            speed: self.spec.speed,
            roll: self.spec.roll,
            config: self.spec.config,
            grid: (na, nb),
            total_points: na * nb,
            beta0_column: be[nearest_index(be, 0.0)],
            alpha0_row: al[nearest_index(al, 0.0)],
            all: self.region_extents(Region::AllFeasible),
            origin_branch: self.region_extents(Region::OriginBranch),
            branches: self.branches,
            all_limits: counts(
                self.points
                    .iter()
                    .filter(|p| !p.feasible)
                    .map(|p| p.limit_label()),
            ),
        }
    }

    /// The control of a feasible point closest to a limit (relative to its
    /// range).
    fn nearest_limit(&self, p: &MapPoint) -> &'static str {
        let Some(c) = p.controls else {
            return "none";
        };
        let v = c.values();
        let mut best = ("none", f64::INFINITY);
        for (k, &(name, lo, hi)) in self.limits.iter().enumerate() {
            let span = (hi - lo).max(1e-12);
            let margin = ((v[k] - lo).min(hi - v[k])) / span;
            if margin < best.1 {
                best = (name, margin);
            }
        }
        best.0
    }
}
