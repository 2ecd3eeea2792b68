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
