//! The blade-element strips: the flow at a strip, its load, the sums over
//! a surface.

use super::*;

/// Load of one blade-element strip in the strip's own axes: force
/// `fc·ĉ + fn·n̂` and pitching moment `m` (about the quarter chord, along
/// the surface's moment axis n̂ × ĉ).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct StripLoad {
    pub(super) fc: f64,
    pub(super) fn_: f64,
    pub(super) m: f64,
}

/// Running sums of the strip loads along one strip line (see `loads_with`).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct StripSums {
    pub(super) fc: f64,
    pub(super) fn_: f64,
    pub(super) s_fc: f64,
    pub(super) s_fn: f64,
    pub(super) m: f64,
}

impl StripSums {
    #[inline(always)]
    pub(super) fn add(&mut self, s: f64, l: &StripLoad) {
        self.fc += l.fc;
        self.fn_ += l.fn_;
        self.s_fc += s * l.fc;
        self.s_fn += s * l.fn_;
        self.m += l.m;
    }

    /// Two stations at once, each pair summed first (mirror-image pairs then
    /// give mirror-image sums bit for bit).
    #[inline(always)]
    pub(super) fn add_pair(&mut self, sa: f64, a: &StripLoad, sb: f64, b: &StripLoad) {
        self.fc += a.fc + b.fc;
        self.fn_ += a.fn_ + b.fn_;
        self.s_fc += sa * a.fc + sb * b.fc;
        self.s_fn += sa * a.fn_ + sb * b.fn_;
        self.m += a.m + b.m;
    }

    /// Force and moment about S of strips at `origin + s·dir`.
    #[inline(always)]
    pub(super) fn loads(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        c: &Vector3<f64>,
        n: &Vector3<f64>,
        moment_axis: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let f = self.fc * c + self.fn_ * n;
        let first = self.s_fc * c + self.s_fn * n;
        let m = origin.cross(&f) + dir.cross(&first) + self.m * moment_axis;
        (f, m)
    }
}

/// Strip sums of one fixed surface whose station velocities have chordwise
/// and normal components `bc + t·sc`, `bn + t·sn` at station coordinate `t`.
/// The flow angles of all strips first (independent of each other: their
/// divisions and square roots overlap), then the lookups and loads in the
/// order 0, n − 1, 1, n − 2, … (the order the sink sees), summed in pairs
/// from both ends, so a surface symmetric about the x–z plane contributes no
/// lateral rounding. Surfaces with more than `MAX_FLOW` stations compute each
/// flow when it is needed (same results).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn surface_strips<S: StationSink>(
    s: &FixedSurface,
    surface: usize,
    bc: f64,
    bn: f64,
    sc: f64,
    sn: f64,
    coeffs: impl Fn(f64) -> SectionCoeffs,
    sink: &mut S,
) -> StripSums {
    const MAX_FLOW: usize = 8;
    let t = &s.station_t[..];
    let nst = t.len();
    let mut acc = StripSums::default();
    let flow_at = |j: usize| strip_flow(bc + t[j] * sc, bn + t[j] * sn);
    if nst <= MAX_FLOW {
        let mut flows = [(0.0, 0.0, 0.0, 0.0, 0.0); MAX_FLOW];
        for (fl, &tj) in flows.iter_mut().zip(t) {
            *fl = strip_flow(bc + tj * sc, bn + tj * sn);
        }
        let flows = &flows[..nst];
        for j in 0..nst / 2 {
            let jb = nst - 1 - j;
            let a = strip_load_from_flow(flows[j], s.k_force, s.moment_len, &coeffs, |a, sp| {
                sink.station(surface, j, a, sp)
            });
            let b = strip_load_from_flow(flows[jb], s.k_force, s.moment_len, &coeffs, |a, sp| {
                sink.station(surface, jb, a, sp)
            });
            acc.add_pair(t[j], &a, t[jb], &b);
        }
        if nst % 2 == 1 {
            let j = nst / 2;
            let a = strip_load_from_flow(flows[j], s.k_force, s.moment_len, &coeffs, |a, sp| {
                sink.station(surface, j, a, sp)
            });
            acc.add(t[j], &a);
        }
    } else {
        let mut one = |j: usize| {
            strip_load_from_flow(flow_at(j), s.k_force, s.moment_len, &coeffs, |a, sp| {
                sink.station(surface, j, a, sp)
            })
        };
        for j in 0..nst / 2 {
            let a = one(j);
            let b = one(nst - 1 - j);
            acc.add_pair(t[j], &a, t[nst - 1 - j], &b);
        }
        if nst % 2 == 1 {
            acc.add(t[nst / 2], &one(nst / 2));
        }
    }
    acc
}

/// Flow at one strip: `(vc, vn, V², V, α)`; `V² < 1e-18` counts as no flow
/// (then V = α = 0).
#[inline(always)]
pub(super) fn strip_flow(vc: f64, vn: f64) -> (f64, f64, f64, f64, f64) {
    let v2 = vc * vc + vn * vn;
    if v2 < 1e-18 {
        return (vc, vn, v2, 0.0, 0.0);
    }
    (vc, vn, v2, v2.sqrt(), atan2_odd(vn, vc))
}

/// Load of one blade-element strip from its flow ([`strip_flow`] of the
/// chordwise and normal components `vc`, `vn` of its in-plane velocity).
/// `k_force` is ρ·semichord·strip width.
#[inline(always)]
pub(super) fn strip_load_from_flow(
    (vc, vn, v2, speed, alpha): (f64, f64, f64, f64, f64),
    k_force: f64,
    moment_len: f64,
    coeffs: impl FnOnce(f64) -> SectionCoeffs,
    record: impl FnOnce(f64, f64),
) -> StripLoad {
    if v2 < 1e-18 {
        record(0.0, 0.0);
        return StripLoad::default();
    }
    record(alpha, speed);
    let co = coeffs(alpha);
    // Lift ⟂ in-plane velocity, drag along −velocity (Eq. 3):
    // f = kV·(cl·(vn ĉ − vc n̂) − cd·(vc ĉ + vn n̂)).
    let kv = k_force * speed;
    StripLoad {
        fc: kv * (co.cl * vn - co.cd * vc),
        fn_: -kv * (co.cl * vc + co.cd * vn),
        // Standard section cm: M′ = ½ρV²c²·cm = ρV²·b·(2b)·cm, moment_len
        // 2b (see the module docs); the paper profile's Eq. 3 as written,
        // ρV²b²·C_M, moment_len b.
        m: k_force * moment_len * v2 * co.cm,
    }
}
