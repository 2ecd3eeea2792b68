//! Open-loop simulation runs: an initial state, a (constant or scheduled)
//! input history, an integrator, and samples at a fixed output rate with the
//! derived quantities a flight-dynamics engineer reads (α, β, airspeed,
//! Euler angles, tip effective angles of attack of every lifting surface).
//!
//! Pure: no files, no clock. The binary writes the CSV and plots.

pub mod schedule;

use std::fmt::Write as _;

pub use schedule::{Schedule, ScheduleError};

use crate::atmosphere::{Atmosphere, WindSettings};
use crate::dynamics::{normalize_quat, AirMotion, FlightSnapshot, Inputs, Model, State, StateVec};
use crate::integrate::{Dopri5, DopriSettings, IntegrateError, Rk4, Stats};

/// Which integrator to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Adaptive Dormand–Prince 5(4).
    Dopri {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// Fixed-step classic RK4.
    Rk4 {
        /// Step, s.
        dt: f64,
    },
}

/// The tolerances used for missions and by default for `sim`.
pub const MISSION_TOLERANCE: Integrator = Integrator::Dopri {
    rtol: 1e-6,
    atol: 1e-8,
};

/// Run settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Simulated duration, s.
    pub duration: f64,
    /// Output sample period, s.
    pub sample_dt: f64,
    /// Integrator.
    pub integrator: Integrator,
}

/// One output sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// State.
    pub x: StateVec,
    /// Inputs applied.
    pub u: Inputs,
    /// Derived flight quantities.
    pub snap: FlightSnapshot,
    /// Effective angle of attack (rad) and in-plane airspeed (m/s) at the
    /// tip station of each lifting surface (order of
    /// [`Model::surface_names`]).
    pub tips: Vec<(f64, f64)>,
    /// The stall-relevant angle at each tip station: the effective angle
    /// plus the control's stall shift ([`Model::stall_angle_shifts`]), rad
    /// (equal to the effective angle on the wings and plain surfaces).
    pub tip_stall: Vec<f64>,
}

/// A run's samples and how it ended.
#[derive(Debug, Clone)]
pub struct SimResult {
    /// Samples at the output rate (up to the failure, if any).
    pub samples: Vec<Sample>,
    /// Integrator work.
    pub stats: Stats,
    /// Set when the run stopped early (divergence): the samples before it
    /// are kept.
    pub error: Option<IntegrateError>,
}

/// Tip-station flow of every surface, still air.
pub fn tip_flow(model: &Model, x: &StateVec, u: &Inputs) -> Vec<(f64, f64)> {
    tip_flow_in(model, x, u, &AirMotion::STILL)
}

/// Tip-station flow of every surface in air `air`.
pub fn tip_flow_in(model: &Model, x: &StateVec, u: &Inputs, air: &AirMotion) -> Vec<(f64, f64)> {
    let counts = model.surface_station_counts();
    let mut tips = vec![(0.0, 0.0); counts.len()];
    let mut rec = Vec::with_capacity(64);
    model.rhs_in(x, u, air, &mut rec);
    for s in rec {
        if s.station + 1 == counts[s.surface] {
            tips[s.surface] = (s.alpha, s.speed);
        }
    }
    tips
}

/// `x` carried with the steady wind of `mean` (its air-relative velocity
/// becomes what its ground velocity was).
fn moved_with(mean: &AirMotion, x: &StateVec) -> StateVec {
    use crate::dynamics::{frames::dcm_from_quat, QUAT, VEL};
    let q = x.fixed_rows::<4>(QUAT).into_owned();
    let mut y = *x;
    let v = x.fixed_rows::<3>(VEL) + dcm_from_quat(&q).transpose() * mean.wind_n;
    y.fixed_rows_mut::<3>(VEL).copy_from(&v);
    y
}

fn sample(
    model: &Model,
    t: f64,
    x: &StateVec,
    schedule: &Schedule,
    air: Option<&AirMotion>,
) -> Sample {
    let u = schedule.inputs_at(t);
    let air = air.copied().unwrap_or(AirMotion::STILL);
    let tips = tip_flow_in(model, x, &u, &air);
    let tip_stall = tips
        .iter()
        .zip(model.stall_angle_shifts(&u))
        .map(|(t, d)| t.0 + d)
        .collect();
    Sample {
        t,
        x: *x,
        u,
        snap: FlightSnapshot::of(&air.air_relative(x)),
        tips,
        tip_stall,
    }
}

/// Simulate from `x0` under `schedule`, still air.
pub fn simulate(
    model: &Model,
    x0: &StateVec,
    schedule: &Schedule,
    settings: &SimSettings,
) -> SimResult {
    simulate_in_air(model, x0, schedule, settings, None)
}

/// How often `sim` draws the turbulence, s: the guidance tick of missions
/// and `serve` (50 Hz), whatever the sampling (`--sample-dt`), so that the
/// sampling does not change the flight.
pub const TURBULENCE_DT: f64 = 0.02;

/// Times closer than this are one, s.
const TICK_EPS: f64 = 1e-9;

/// The turbulence ticks `[k·dt, (k+1)·dt]` over `[0, duration]` (the last
/// one shorter).
fn turbulence_ticks(duration: f64) -> impl Iterator<Item = (f64, f64)> {
    let n = (duration / TURBULENCE_DT - TICK_EPS).ceil().max(0.0) as usize;
    (0..n).map(move |k| {
        (
            k as f64 * TURBULENCE_DT,
            ((k + 1) as f64 * TURBULENCE_DT).min(duration),
        )
    })
}

/// The turbulence tick that starts at or contains `t`.
fn turbulence_tick_at(t: f64, duration: f64) -> (f64, f64) {
    let k = ((t + TICK_EPS) / TURBULENCE_DT).floor();
    (k * TURBULENCE_DT, ((k + 1.0) * TURBULENCE_DT).min(duration))
}

/// The sample times of a run: every `sample_dt` from 0, and the last at
/// `duration` (a shorter final interval when `duration` is not a multiple
/// of `sample_dt`; a run shorter than one period has samples at 0 and at
/// its end).
pub fn sample_times(duration: f64, sample_dt: f64) -> Vec<f64> {
    let r = duration / sample_dt;
    // A multiple up to rounding is one.
    let n = if (r - r.round()).abs() <= 1e-9 * r.max(1.0) {
        r.round()
    } else {
        r.ceil()
    }
    .max(if duration > 0.0 { 1.0 } else { 0.0 }) as usize;
    (0..=n)
        .map(|k| (k as f64 * sample_dt).min(duration))
        .collect()
}

/// Simulate from `x0` under `schedule` in the air of `wind` (steady wind,
/// gust, turbulence; the turbulence is drawn every [`TURBULENCE_DT`], the
/// flight starts moving with the steady wind). `wind` must be valid.
pub fn simulate_in_air(
    model: &Model,
    x0: &StateVec,
    schedule: &Schedule,
    settings: &SimSettings,
    wind: Option<&WindSettings>,
) -> SimResult {
    let times = sample_times(settings.duration, settings.sample_dt);
    let n = times.len() - 1;
    let mut samples = Vec::with_capacity(n + 1);
    let mut atm = wind
        .filter(|w| !w.is_still())
        .map(|w| Atmosphere::new(w, model.aircraft().wingspan()));
    let mut project = normalize_quat;
    let mut x = *x0;
    if let Some(a) = &atm {
        x = moved_with(&a.mean(), &x);
    }
    let mut t = 0.0;
    let (stats, error) = match settings.integrator {
        Integrator::Dopri { rtol, atol } => {
            let mut dp = Dopri5::new(DopriSettings {
                rtol,
                atol,
                h_max: settings.sample_dt.max(0.05),
                blocks: Some(&crate::dynamics::FLIGHT_ERROR_BLOCKS),
                ..DopriSettings::default()
            });
            match atm.as_mut() {
                None => {
                    let mut f = |t: f64, x: &StateVec| model.rhs(x, &schedule.inputs_at(t));
                    let mut obs = |ts: f64, xs: &StateVec| {
                        samples.push(sample(model, ts, xs, schedule, None))
                    };
                    let r = dp.integrate_dense(
                        &mut f,
                        &mut t,
                        &mut x,
                        settings.duration,
                        times.iter().copied(),
                        &mut project,
                        &mut obs,
                    );
                    (dp.stats(), r.err())
                }
                Some(a) => {
                    // Tick by tick: the turbulence moves on every
                    // TURBULENCE_DT, whatever the sampling; samples inside
                    // a tick from the dense output, one at its end from
                    // the state.
                    samples.push(sample(model, 0.0, &x, schedule, Some(&a.at(0.0))));
                    let mut err = None;
                    let mut next = 1;
                    for (t0, t1) in turbulence_ticks(settings.duration) {
                        a.begin_tick(t0, t1 - t0, &x);
                        dp.invalidate_derivative();
                        let air = &*a;
                        let mut f = |t: f64, x: &StateVec| {
                            model.rhs_air(x, &schedule.inputs_at(t), &air.at(t))
                        };
                        let first = next;
                        while next < times.len() && times[next] < t1 - TICK_EPS {
                            next += 1;
                        }
                        let at_end = next < times.len() && times[next] <= t1 + TICK_EPS;
                        let r = dp.integrate_dense(
                            &mut f,
                            &mut t,
                            &mut x,
                            t1,
                            times[first..next].iter().copied(),
                            &mut project,
                            &mut |ts, xs| {
                                samples.push(sample(model, ts, xs, schedule, Some(&air.at(ts))))
                            },
                        );
                        if let Err(e) = r {
                            err = Some(e);
                            break;
                        }
                        if at_end {
                            let ts = times[next];
                            samples.push(sample(model, ts, &x, schedule, Some(&air.at(t1))));
                            next += 1;
                        }
                    }
                    (dp.stats(), err)
                }
            }
        }
        Integrator::Rk4 { dt } => {
            let mut rk = Rk4::new(dt);
            let mut stats = Stats::default();
            let mut err = None;
            // In moving air the turbulence moves on every TURBULENCE_DT:
            // the tick ends are integration stops as well as the samples.
            let mut stops: Vec<(f64, bool)> = times.iter().map(|&ts| (ts, true)).collect();
            if atm.is_some() {
                stops.extend(turbulence_ticks(settings.duration).map(|(_, t1)| (t1, false)));
                stops.sort_by(|p, q| p.0.total_cmp(&q.0).then(q.1.cmp(&p.1)));
            }
            let mut tick_end = 0.0;
            for (ts, is_sample) in stops {
                if ts > t + TICK_EPS {
                    if let Some(a) = atm.as_mut() {
                        if ts > tick_end + TICK_EPS {
                            let (t0, t1) = turbulence_tick_at(t, settings.duration);
                            a.begin_tick(t0, t1 - t0, &x);
                            tick_end = t1;
                        }
                    }
                    let air = atm.as_ref();
                    let mut f = |t: f64, x: &StateVec| match air {
                        None => model.rhs(x, &schedule.inputs_at(t)),
                        Some(a) => model.rhs_air(x, &schedule.inputs_at(t), &a.at(t)),
                    };
                    match rk.advance(&mut f, &mut t, &mut x, ts, &mut project) {
                        Ok(s) => stats += s,
                        Err(e) => {
                            err = Some(e);
                            break;
                        }
                    }
                }
                if is_sample {
                    let air = atm.as_ref().map(|a| a.at(ts));
                    samples.push(sample(model, ts, &x, schedule, air.as_ref()));
                }
            }
            (stats, err)
        }
    };
    SimResult {
        samples,
        stats,
        error,
    }
}

/// CSV header for [`csv_row`], given the surface names.
pub fn csv_header(surfaces: &[String]) -> String {
    let mut h = String::from(
        "t_s,x_n_m,y_e_m,z_d_m,altitude_m,roll_rad,pitch_rad,yaw_rad,alpha_rad,beta_rad,airspeed_mps,\
         u_mps,v_mps,w_mps,p_radps,q_radps,r_radps,thrust_n,elevator_rad,rudder_rad,\
         left_sweep_rad,left_dihedral_rad,left_incidence_rad,right_sweep_rad,right_dihedral_rad,right_incidence_rad",
    );
    for s in surfaces {
        let _ = write!(h, ",tip_alpha_{s}_rad");
    }
    for s in surfaces {
        let _ = write!(h, ",tip_speed_{s}_mps");
    }
    for s in surfaces {
        let _ = write!(h, ",tip_stall_alpha_{s}_rad");
    }
    h
}

/// One CSV row of a sample.
pub fn csv_row(s: &Sample) -> String {
    let st = State::from_vec(&s.x);
    let (roll, pitch, yaw) = s.snap.euler;
    let mut r = String::with_capacity(400);
    let vals = [
        s.t,
        st.pos_n.x,
        st.pos_n.y,
        st.pos_n.z,
        -st.pos_n.z,
        roll,
        pitch,
        yaw,
        s.snap.alpha,
        s.snap.beta,
        s.snap.airspeed,
        st.v_b.x,
        st.v_b.y,
        st.v_b.z,
        st.w_b.x,
        st.w_b.y,
        st.w_b.z,
        s.u.thrust,
        s.u.elevator,
        s.u.rudder,
        s.u.left.angles[0],
        s.u.left.angles[1],
        s.u.left.angles[2],
        s.u.right.angles[0],
        s.u.right.angles[1],
        s.u.right.angles[2],
    ];
    for (i, v) in vals
        .iter()
        .chain(s.tips.iter().map(|t| &t.0))
        .chain(s.tips.iter().map(|t| &t.1))
        .chain(s.tip_stall.iter())
        .enumerate()
    {
        if i > 0 {
            r.push(',');
        }
        let _ = write!(r, "{v:.9}");
    }
    r
}
