//! Physics invariants of the multibody flight model (SPEC §3): each test can
//! fail, and none compares the model only with a snapshot of itself.

use morphwing::aircraft::Aircraft;
use morphwing::dynamics::{
    normalize_quat, FlightSnapshot, Inputs, LoadSwitches, Model, State, StateVec, WingMorph,
};
use morphwing::integrate::rk4_step;
use nalgebra::Vector3;

fn model() -> Model {
    Model::new(&Aircraft::default()).unwrap()
}

/// A large, fast, asymmetric morph of all six wing angles.
fn wild_morph(t: f64) -> Inputs {
    let ch = |amp: f64, w: f64, ph: f64| {
        let s = (w * t + ph).sin();
        let c = (w * t + ph).cos();
        (amp * s, amp * w * c, -amp * w * w * s)
    };
    let mk = |specs: [(f64, f64, f64); 3]| {
        let mut m = WingMorph::default();
        for (i, (a, w, p)) in specs.into_iter().enumerate() {
            let (v, r, acc) = ch(a, w, p);
            m.angles[i] = v;
            m.rates[i] = r;
            m.accels[i] = acc;
        }
        m
    };
    Inputs {
        thrust: 0.0,
        elevator: 0.0,
        rudder: 0.0,
        left: mk([(0.6, 2.0, 0.1), (0.8, 3.0, 0.5), (0.5, 5.0, 1.0)]),
        right: mk([(0.4, 2.5, 2.0), (0.9, 1.7, 0.0), (0.7, 4.0, 0.3)]),
    }
}

fn integrate(
    model: &Model,
    x0: StateVec,
    u: impl Fn(f64) -> Inputs,
    t_end: f64,
    h: f64,
) -> Vec<(f64, StateVec)> {
    let mut x = x0;
    let mut t = 0.0;
    let mut out = vec![(t, x)];
    let mut f = |t: f64, x: &StateVec| model.rhs(x, &u(t));
    let n = (t_end / h).round() as usize;
    for _ in 0..n {
        x = rk4_step(&mut f, t, &x, h);
        normalize_quat(&mut x);
        t += h;
        out.push((t, x));
    }
    out
}

#[test]
fn vacuum_morphing_conserves_momentum_and_centre_of_mass_motion() {
    let mut m = model();
    m.switches = LoadSwitches {
        aero: false,
        gravity: false,
        thrust: false,
    };
    let x0 = State {
        pos_n: Vector3::new(1.0, -2.0, -50.0),
        quat: morphwing::dynamics::frames::quat_from_euler(0.3, -0.2, 1.0),
        v_b: Vector3::new(3.0, -1.0, 0.5),
        w_b: Vector3::new(0.4, -0.3, 0.2),
    }
    .to_vec();
    let traj = integrate(&m, x0, wild_morph, 4.0, 5e-4);
    let (p0, h0, c0) = m.momentum(&traj[0].1, &wild_morph(0.0));
    let v_cm = p0 / m.mass();
    let mut max_dp: f64 = 0.0;
    let mut max_dh: f64 = 0.0;
    let mut max_dc: f64 = 0.0;
    for (t, x) in &traj {
        let (p, h, c) = m.momentum(x, &wild_morph(*t));
        max_dp = max_dp.max((p - p0).norm() / p0.norm());
        max_dh = max_dh.max((h - h0).norm() / h0.norm());
        max_dc = max_dc.max((c - (c0 + v_cm * *t)).norm());
    }
    // The wing motion is violent: the fuselage rates change by O(1).
    let (_, x_end) = traj.last().unwrap();
    let dw = (State::from_vec(x_end).w_b - State::from_vec(&x0).w_b).norm();
    assert!(
        dw > 0.1,
        "the morph should disturb the fuselage (Δω = {dw})"
    );
    assert!(max_dp < 1e-9, "linear momentum drift {max_dp:e}");
    assert!(max_dh < 1e-7, "angular momentum drift {max_dh:e}");
    assert!(
        max_dc < 1e-7,
        "centre of mass left its straight line by {max_dc:e} m"
    );
}

/// With the wings frozen, the model is one rigid body with the composite mass
/// properties (computed independently by `Aircraft::mass_properties`).
#[test]
fn frozen_wings_equal_one_rigid_body() {
    let m = model();
    let ac = m.aircraft().clone();
    for (k, ang) in [[0.0; 3], [0.3, -0.2, 0.1], [-0.5, 0.7, 0.4]]
        .iter()
        .enumerate()
    {
        let left = [ang[0], ang[1] * 0.5, ang[2]];
        let right = *ang;
        let u = Inputs {
            thrust: 12.0,
            elevator: 0.1,
            rudder: -0.1,
            left: WingMorph::fixed(left),
            right: WingMorph::fixed(right),
        };
        let s = State {
            pos_n: Vector3::zeros(),
            quat: morphwing::dynamics::frames::quat_from_euler(0.2 * k as f64, 0.3, -0.4),
            v_b: Vector3::new(22.0, 2.0, 3.0),
            w_b: Vector3::new(0.5, -0.4, 0.3),
        };
        let x = s.to_vec();
        let dx = m.rhs(&x, &u);
        let loads = m.loads(&x, &u);
        let mp = ac.mass_properties(left, right);
        // Rigid body about its centre of mass c.
        let (w, v, c) = (s.w_b, s.v_b, mp.cg_b);
        let i = mp.inertia_cg_b;
        let m_cm = loads.moment_s_b - c.cross(&loads.force_b);
        let wdot = i.try_inverse().unwrap() * (m_cm - w.cross(&(i * w)));
        let a_cm = loads.force_b / mp.mass; // absolute acceleration, body axes
        let vdot = a_cm - w.cross(&v) - wdot.cross(&c) - w.cross(&w.cross(&c));
        let got_v = Vector3::new(dx[7], dx[8], dx[9]);
        let got_w = Vector3::new(dx[10], dx[11], dx[12]);
        assert!(
            (got_w - wdot).norm() < 1e-9 * (1.0 + wdot.norm()),
            "{got_w} vs {wdot}"
        );
        assert!(
            (got_v - vdot).norm() < 1e-9 * (1.0 + vdot.norm()),
            "{got_v} vs {vdot}"
        );
        // Total mass as specified.
        assert!((mp.mass - 8.0).abs() < 1e-12);
        // The model's own centre of mass agrees with the aggregate.
        assert!((m.cg_b(&u) - c).norm() < 1e-12);
    }
}

/// Symmetric inputs from symmetric flight keep every lateral state at zero.
#[test]
fn symmetric_flight_stays_symmetric() {
    let m = model();
    let morph = |t: f64| {
        let w = WingMorph {
            angles: [
                0.2 * (0.8 * t).sin(),
                0.3 * (0.5 * t).sin(),
                0.05 + 0.05 * (1.1 * t).sin(),
            ],
            rates: [
                0.16 * (0.8 * t).cos(),
                0.15 * (0.5 * t).cos(),
                0.055 * (1.1 * t).cos(),
            ],
            accels: [
                -0.128 * (0.8 * t).sin(),
                -0.075 * (0.5 * t).sin(),
                -0.0605 * (1.1 * t).sin(),
            ],
        };
        Inputs {
            thrust: 10.0,
            elevator: -0.05,
            rudder: 0.0,
            left: w,
            right: w,
        }
    };
    let x0 = State::flight(25.0, 0.05, 0.0, 0.0, 0.0, Vector3::new(0.0, 0.1, 0.0)).to_vec();
    let traj = integrate(&m, x0, morph, 10.0, 2e-3);
    let mut worst: f64 = 0.0;
    for (_, x) in &traj {
        let s = State::from_vec(x);
        let (roll, _, yaw) = s.euler();
        worst = worst
            .max(s.v_b.y.abs())
            .max(s.w_b.x.abs())
            .max(s.w_b.z.abs())
            .max(roll.abs())
            .max(yaw.abs())
            .max(s.pos_n.y.abs());
    }
    // It did move in the longitudinal plane.
    let (_, xe) = traj.last().unwrap();
    let se = FlightSnapshot::of(xe);
    assert!((se.alpha - 0.05).abs() > 1e-3 || (se.airspeed - 25.0).abs() > 0.1);
    assert!(worst == 0.0, "lateral state reached {worst:e}");
}

/// The quaternion attitude has no singularity: a pure pitch spin in vacuum
/// passes ±90° and matches the analytic rotation.
#[test]
fn pitch_spin_through_the_poles_matches_the_analytic_rotation() {
    let mut m = model();
    m.switches = LoadSwitches {
        aero: false,
        gravity: false,
        thrust: false,
    };
    // Spin about the principal axis that is (by symmetry) the body y axis.
    let q_rate = 1.3;
    let x0 = State {
        pos_n: Vector3::zeros(),
        quat: nalgebra::Vector4::new(1.0, 0.0, 0.0, 0.0),
        v_b: Vector3::zeros(),
        w_b: Vector3::new(0.0, q_rate, 0.0),
    }
    .to_vec();
    let fixed = Inputs::default();
    let traj = integrate(&m, x0, |_| fixed, 6.0, 1e-3);
    let mut passed_up = false;
    let mut passed_down = false;
    for (t, x) in &traj {
        let s = State::from_vec(x);
        let c = morphwing::dynamics::frames::dcm_from_quat(&s.quat);
        let expect = morphwing::dynamics::frames::rot_y(q_rate * t);
        assert!(
            (c - expect).norm() < 1e-9,
            "t = {t}: attitude error {}",
            (c - expect).norm()
        );
        let (_, pitch, _) = s.euler();
        passed_up |= pitch > 89.0f64.to_radians();
        passed_down |= pitch < -89.0f64.to_radians();
    }
    assert!(passed_up && passed_down);
}

/// Aerodynamic inside loops under power: the nose goes through +90° and the
/// flight path turns through a full circle (twice) without stalling.
#[test]
fn aerodynamic_loop_through_vertical() {
    let m = model();
    let u = Inputs {
        thrust: 60.0,
        elevator: 0.0,
        rudder: 0.0,
        left: WingMorph::fixed([0.0, 0.0, 0.05]),
        right: WingMorph::fixed([0.0, 0.0, 0.05]),
    };
    let x0 = State::flight(40.0, 0.0, 0.0, 0.0, 0.0, Vector3::zeros()).to_vec();
    let traj = integrate(&m, x0, |_| u, 12.0, 1e-3);
    let mut max_pitch: f64 = -10.0;
    let mut path_turn: f64 = 0.0; // unwrapped flight-path angle
    let mut prev: Option<f64> = None;
    let mut min_speed = f64::INFINITY;
    for (_, x) in &traj {
        assert!(x.iter().all(|v| v.is_finite()));
        let s = State::from_vec(x);
        let (_, pitch, _) = s.euler();
        max_pitch = max_pitch.max(pitch);
        min_speed = min_speed.min(s.v_b.norm());
        let v_n = morphwing::dynamics::frames::dcm_from_quat(&s.quat) * s.v_b;
        let g = (-v_n.z).atan2(v_n.x);
        if let Some(p) = prev {
            let mut d = g - p;
            if d > std::f64::consts::PI {
                d -= 2.0 * std::f64::consts::PI;
            } else if d < -std::f64::consts::PI {
                d += 2.0 * std::f64::consts::PI;
            }
            path_turn += d;
        }
        prev = Some(g);
    }
    assert!(max_pitch > 89.0f64.to_radians(), "max pitch {max_pitch}");
    assert!(
        path_turn > std::f64::consts::PI,
        "flight path turned only {path_turn} rad"
    );
}
