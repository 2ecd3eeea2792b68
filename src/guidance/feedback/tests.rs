use super::*;
use crate::aircraft::Aircraft;
use crate::flight::{Command, Flight, FlightConfig, Frame};
use crate::guidance::{Guidance, GuidanceSettings};
use crate::integrate::DopriSettings;
use crate::trim::TrimTarget;

fn model() -> Model {
    Model::new(&Aircraft::default()).unwrap()
}

#[test]
fn diag_linear_vs_nonlinear() {
    let m = model();
    let t0 = TrimTarget {
        speed: 25.0,
        alpha: 0.0,
        beta: 0.15,
        roll: 0.0,
    };
    let g = Guidance::new(&m, GuidanceSettings::default(), &t0).unwrap();
    let c = *g.command();
    let point = TrimPoint {
        target: c.commanded,
        controls: c.controls,
        residual_norm: 0.0,
        iterations: 0,
        evaluations: 0,
    };
    let dt = 0.02;
    let lin = continuous_model(&m, &point, false);
    let (_ad, bd) = discretize_actuated(&lin, dt);
    for j in 0..N_INPUTS {
        let cfg = FlightConfig {
            dt,
            dopri: DopriSettings::default(),
            actuator: crate::guidance::ActuatorModel::Perfect,
            feedback: None,
        };
        let mut f = Flight::new(&m, g.clone(), cfg, 0.0);
        let mut cmd = c;
        let mut u = input_vector(&c.controls);
        let h = if j == 0 { 0.1 } else { 0.001 };
        u[j] += h;
        cmd.controls = with_inputs(&c.controls, &u);
        // two ticks: tick 1 commands the perturbation (ramp), tick 2 back to trim
        f.tick(Command::Feedforward(&cmd), &Frame::default(), &Reference::default(), true, &[], |_, _, _| {});
        let x1 = *f.state();
        let dx = local(&point.state(), &x1);
        let mut du = DVector::zeros(N_INPUTS);
        du[j] = h;
        let pred = &bd * &du;
        let mut s = String::new();
        for i in 0..9 {
            s += &format!("{:+.3e}/{:+.3e} ", dx[i], pred[i]);
        }
        println!("input {j}: {s}");
    }
    let d = Design::new(&m, &point, &FeedbackWeights::default(), dt, false).unwrap();
    println!("rho {} resid {:e}", d.spectral_radius, d.residual);
    println!("K = {:.3}", d.k);
}

#[test]
#[ignore]
fn diag_edge() {
    use crate::mission::spec::MissionSpec;
    let path = std::env::var("DIAG_SPEC").unwrap();
    let mut spec = MissionSpec::from_file(std::path::Path::new(&path)).unwrap();
    spec.run.feedback = Some(crate::mission::spec::FeedbackMode::Lqr);
    let m = model();
    let v = &spec.vehicle;
    let settings = GuidanceSettings {
        morph: crate::trim::MorphConfig { gamma: v.gamma, side: v.constraint, dof: v.morph },
        edge_margin: spec.run.edge_margin.unwrap_or(0.03),
        ..GuidanceSettings::default()
    };
    let tgt = |t: f64| { let (a, b) = spec.path.at(t); TrimTarget { speed: v.speed, alpha: a, beta: b, roll: 0.0 } };
    let g = Guidance::new(&m, settings, &tgt(0.0)).unwrap();
    let cfg = crate::mission::run::flight_config(&spec);
    let mut f = Flight::new(&m, g, cfg, 0.0);
    let dt = cfg.dt;
    let t_end: f64 = std::env::var("DIAG_T").map(|s| s.parse().unwrap()).unwrap_or(10.0);
    let every: usize = std::env::var("DIAG_EVERY").map(|s| s.parse().unwrap()).unwrap_or(5);
    for k in 0..((t_end / dt) as usize) {
        let tg = tgt(k as f64 * dt);
        let tick = f.tick(Command::Track(&tg), &Frame::default(), &Reference::default(), true, &[], |_, _, _| {});
        let s = FlightSnapshot::of(f.state());
        if k % every == 0 || tick.departure.is_some() {
            let fb = tick.feedback.unwrap();
            let c = tick.command;
            println!("{:6.2} cmd a {:+.4} b {:+.4} {} {:?} | resp a {:+.4} b {:+.4} r {:+.4} | du {:+.3} {:+.3} {:+.3} {:+.3} {:+.3} {:+.3} sat {} | trim T {:.1} el {:+.3} ru {:+.3} is {:+.3} ia {:+.3} m {:+.3} z {:?}",
                f.time(), c.commanded.alpha, c.commanded.beta, c.clamped as u8, c.limiting_control,
                s.alpha, s.beta, s.euler.0, fb.delta[0], fb.delta[1], fb.delta[2], fb.delta[3], fb.delta[4], fb.delta[5], fb.saturated as u8,
                c.controls.thrust, c.controls.elevator, c.controls.rudder, c.controls.incidence_sym, c.controls.incidence_asym, c.controls.morph,
                f.feedback().unwrap().integrator().map(|z| (z * 1000.0).round() / 1000.0));
        }
        if tick.departure.is_some() { println!("departed: {:?}", tick.departure); break; }
    }
}
