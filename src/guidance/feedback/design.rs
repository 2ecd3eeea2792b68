//! A gain design at one trim: at once ([`Design::new`]) or in stages over
//! guidance ticks ([`DesignJob`]); the weights, the gain.

use super::*;

/// Why a gain design failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// Every feedback input is frozen by failures: nothing to feed back.
    #[error("no control left to feed back (every input's channels failed)")]
    NoInputs,
    /// A linearization or discretization produced a non-finite number.
    #[error("non-finite linearization")]
    NonFinite,
    /// The doubling iteration did not converge (the pair is not
    /// stabilizable, or the weights make it ill-conditioned).
    #[error("Riccati iteration did not converge (not stabilizable?)")]
    NoConvergence,
    /// A matrix to invert was singular.
    #[error("singular matrix in the Riccati iteration")]
    Singular,
    /// The closed loop is not stable (the doubling iteration's `A_k` did
    /// not vanish; its norm).
    #[error("closed loop not stable (doubling iterate norm {0:.3e})")]
    Unstable(f64),
}

/// A gain design at one trim point.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The continuous model (n states: the 9 core ones and the integrators).
    pub lin: LinearModel,
    /// Discrete state matrix of `[x; u_{k−1}; r_{k−1}]`
    /// ([`discretize_actuated`]).
    pub ad: DMatrix<f64>,
    /// Discrete input matrix.
    pub bd: DMatrix<f64>,
    /// State weight.
    pub q: DMatrix<f64>,
    /// Input weight.
    pub r: DMatrix<f64>,
    /// Riccati solution.
    pub x: DMatrix<f64>,
    /// Gain (6 × (n + 12)), on `[δx; z; δu_{k−1}; δr_{k−1}]`.
    pub k: DMatrix<f64>,
    /// Relative Riccati residual ‖…‖/‖X‖.
    pub residual: f64,
    /// Sample time, s.
    pub dt: f64,
    /// The inputs it was designed without and the integrators it drops.
    pub reduction: Reduction,
}

/// Rows of a matrix.
fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// A design for a report (`morphwing stability --lqr --json`): sample
/// time, the discrete model, the weights, the Riccati solution, the gain,
/// its residual and spectral radius, matrices as rows of numbers (for an
/// independent check of the solver).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignReport {
    /// Sample time, s.
    pub dt: f64,
    /// The inputs, in the order of the gain's rows.
    pub inputs: [&'static str; N_INPUTS],
    /// Spectral radius of the closed loop.
    pub spectral_radius: f64,
    /// Relative Riccati residual.
    pub riccati_residual: f64,
    /// Continuous state matrix.
    pub a: Vec<Vec<f64>>,
    /// Continuous input matrix.
    pub b: Vec<Vec<f64>>,
    /// Discrete state matrix.
    pub ad: Vec<Vec<f64>>,
    /// Discrete input matrix.
    pub bd: Vec<Vec<f64>>,
    /// State weight.
    pub q: Vec<Vec<f64>>,
    /// Input weight.
    pub r: Vec<Vec<f64>>,
    /// Riccati solution.
    pub x: Vec<Vec<f64>>,
    /// Gain.
    pub k: Vec<Vec<f64>>,
}

/// A design, or why there is none, for a report.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum DesignOutcome {
    /// The design.
    Design(Box<DesignReport>),
    /// Why it failed.
    Failed {
        /// The error.
        error: String,
    },
}

impl From<&Result<Design, DesignError>> for DesignOutcome {
    fn from(r: &Result<Design, DesignError>) -> Self {
        match r {
            Ok(d) => Self::Design(Box::new(d.report())),
            Err(e) => Self::Failed {
                error: e.to_string(),
            },
        }
    }
}

impl Design {
    /// Spectral radius of the closed loop `Ad − Bd K` (an eigenvalue
    /// computation: the design itself certifies stability by the doubling
    /// iteration's `A_k → 0`, cheaper than this).
    pub fn spectral_radius(&self) -> f64 {
        spectral_radius(&(&self.ad - &self.bd * &self.k))
    }

    /// The design for a report ([`DesignReport`]).
    pub fn report(&self) -> DesignReport {
        DesignReport {
            dt: self.dt,
            inputs: INPUT_NAMES,
            spectral_radius: self.spectral_radius(),
            riccati_residual: self.residual,
            a: rows(&self.lin.a),
            b: rows(&self.lin.b),
            ad: rows(&self.ad),
            bd: rows(&self.bd),
            q: rows(&self.q),
            r: rows(&self.r),
            x: rows(&self.x),
            k: rows(&self.k),
        }
    }

    /// Design the gains at a trim point for sample time `dt`.
    pub fn new(
        model: &Model,
        point: &TrimPoint,
        weights: &FeedbackWeights,
        dt: f64,
    ) -> Result<Self, DesignError> {
        Self::reduced(model, point, weights, dt, &Reduction::NONE)
    }

    /// [`Design::new`] without the frozen inputs of `reduction` and with
    /// its integrators dropped ([`Reduction`]).
    pub fn reduced(
        model: &Model,
        point: &TrimPoint,
        weights: &FeedbackWeights,
        dt: f64,
        reduction: &Reduction,
    ) -> Result<Self, DesignError> {
        let mut job = DesignJob::reduced(point, weights, dt, reduction);
        loop {
            if let Some(d) = job.advance(model) {
                return d;
            }
        }
    }
}

/// Doubling iterations a [`DesignJob`] runs per guidance tick.
pub const SDA_STEPS_PER_TICK: usize = 3;

/// A gain design in stages, so that a redesign can be spread over
/// guidance ticks instead of stalling one ([`FeedbackSettings::spread`]):
/// the linearization (~60 µs), the discretization and weights (~70 µs),
/// then [`SDA_STEPS_PER_TICK`] doubling steps a tick (~35 µs each; ~12 to
/// converge), then the gain. The numbers are those of [`Design::new`],
/// which runs the same stages at once: bit for bit the same design, and a
/// deterministic number of ticks later.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignJob {
    point: TrimPoint,
    weights: FeedbackWeights,
    dt: f64,
    reduction: Reduction,
    stage: JobStage,
}

#[derive(Debug, Clone, PartialEq)]
pub(super) enum JobStage {
    Start,
    Linearized(Box<LinearModel>),
    Riccati(Box<RiccatiStage>),
    Done,
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct RiccatiStage {
    pub(super) lin: LinearModel,
    pub(super) ad: DMatrix<f64>,
    pub(super) bd: DMatrix<f64>,
    pub(super) q: DMatrix<f64>,
    pub(super) r: DMatrix<f64>,
    pub(super) sda: Sda,
}

impl DesignJob {
    /// A design of the gains at `point` for sample time `dt`, not started.
    pub fn new(point: &TrimPoint, weights: &FeedbackWeights, dt: f64) -> Self {
        Self::reduced(point, weights, dt, &Reduction::NONE)
    }

    /// [`DesignJob::new`] on a reduced input set ([`Reduction`]).
    pub fn reduced(
        point: &TrimPoint,
        weights: &FeedbackWeights,
        dt: f64,
        reduction: &Reduction,
    ) -> Self {
        Self {
            point: *point,
            weights: *weights,
            dt,
            reduction: *reduction,
            stage: JobStage::Start,
        }
    }

    /// The trim point designed for.
    pub fn point(&self) -> &TrimPoint {
        &self.point
    }

    /// Run the next stage: `Some` with the design (or why it failed) once
    /// finished, `None` while stages remain.
    pub fn advance(&mut self, model: &Model) -> Option<Result<Design, DesignError>> {
        match std::mem::replace(&mut self.stage, JobStage::Done) {
            JobStage::Start => {
                if self.reduction.frozen.iter().all(|&f| f) {
                    return Some(Err(DesignError::NoInputs));
                }
                let lin = continuous_model_reduced(model, &self.point, &self.reduction);
                if ![&lin.a, &lin.b, &lin.b1, &lin.b2]
                    .iter()
                    .all(|m| m.iter().all(|v| v.is_finite()))
                {
                    return Some(Err(DesignError::NonFinite));
                }
                self.stage = JobStage::Linearized(Box::new(lin));
                None
            }
            JobStage::Linearized(lin) => {
                let (ad, bd) = discretize_actuated(&lin, self.dt);
                let (q, r) =
                    weight_matrices(&self.weights, lin.a.nrows(), self.dt, &self.reduction);
                match Sda::new(&ad, &bd, &q, &r) {
                    Ok(sda) => {
                        self.stage = JobStage::Riccati(Box::new(RiccatiStage {
                            lin: *lin,
                            ad,
                            bd,
                            q,
                            r,
                            sda,
                        }));
                        None
                    }
                    Err(e) => Some(Err(e)),
                }
            }
            JobStage::Riccati(mut st) => {
                for _ in 0..SDA_STEPS_PER_TICK {
                    match st.sda.step() {
                        Err(e) => return Some(Err(e)),
                        Ok(Some(x)) => return Some(finish(*st, x, self.dt, self.reduction)),
                        Ok(None) => {}
                    }
                }
                self.stage = JobStage::Riccati(st);
                None
            }
            JobStage::Done => Some(Err(DesignError::NoConvergence)),
        }
    }
}

/// `Q` and `R` of the discrete design: Bryson's scales, per tick (the
/// continuous weights times `dt`); the actuator states and the integrators
/// `reduction` drops carry no weight.
pub(super) fn weight_matrices(
    weights: &FeedbackWeights,
    n0: usize,
    dt: f64,
    reduction: &Reduction,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut qd = DVector::zeros(n0 + 2 * N_INPUTS);
    for i in 0..N_CORE {
        let s = match i / 3 {
            0 => weights.velocity,
            1 => weights.rate,
            _ => weights.attitude,
        };
        qd[i] = 1.0 / (s * s);
    }
    for (i, kind) in INTEGRATED.iter().enumerate() {
        qd[N_CORE + i] = if reduction.dropped[i] {
            0.0
        } else {
            1.0 / integral_scale(weights, *kind).powi(2)
        };
    }
    let q = DMatrix::from_diagonal(&(qd * dt));
    let rd = DVector::from_iterator(
        N_INPUTS,
        weights.input_scales().iter().map(|s| dt / (s * s)),
    );
    (q, DMatrix::from_diagonal(&rd))
}

/// The gain from the Riccati solution `x`.
pub(super) fn finish(
    st: RiccatiStage,
    x: DMatrix<f64>,
    dt: f64,
    reduction: Reduction,
) -> Result<Design, DesignError> {
    let RiccatiStage {
        lin, ad, bd, q, r, ..
    } = st;
    let s = &r + bd.transpose() * &x * &bd;
    let k = s
        .lu()
        .solve(&(bd.transpose() * &x * &ad))
        .ok_or(DesignError::Singular)?;
    if !k.iter().all(|v| v.is_finite()) {
        return Err(DesignError::NonFinite);
    }
    let residual = dare_residual(&ad, &bd, &q, &r, &x);
    Ok(Design {
        lin,
        ad,
        bd,
        q,
        r,
        x,
        k,
        residual,
        dt,
        reduction,
    })
}

/// Regularisation of the gust feed-forward's least squares, relative to
/// the design's input weight.
const GUST_FF_REGULARISATION: f64 = 1e-2;

/// The gust feed-forward `F` (6 × [`N_GUST`]): `δu* = F g` is the input
/// shift at which a gust `g` (the air's body-axis velocity and rotation)
/// leaves the trim's forces and moments as they were, to first order:
/// `B_v δu* + E_v g ≈ 0` over the velocity and rate rows (`v`), by least
/// squares weighted as the design's state weight, regularised by a small
/// share of its input weight (an input the rows barely see stays put):
/// `F = −(B_vᵀ W B_v + ρ R)⁻¹ B_vᵀ W E_v`. The loop then regulates about the
/// shifted equilibrium, and the aircraft keeps its attitude to the mean
/// air while the stations see the gust (what gust alleviation from air
/// data does). `B`, `W` and `R` are the design `d`'s, `e` the air-motion
/// matrix ([`gust_model`]); `None` where the system is singular or the
/// result not finite.
pub fn gust_feedforward(d: &Design, e: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let (q, r) = (&d.q, &d.r);
    let rows = 6;
    let bv = d.lin.b.rows(0, rows).into_owned();
    let ev = e.rows(0, rows).into_owned();
    let w = DMatrix::from_diagonal(&q.diagonal().rows(0, rows).into_owned());
    let lhs = bv.transpose() * &w * &bv + r * GUST_FF_REGULARISATION;
    let rhs = -(bv.transpose() * &w * ev);
    lhs.lu()
        .solve(&rhs)
        .filter(|f| f.iter().all(|v| v.is_finite()))
}
