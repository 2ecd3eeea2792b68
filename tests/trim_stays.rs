use morphwing::aircraft::Aircraft;
use morphwing::dynamics::{Model, State};
use morphwing::trim::{trim_pitch_plane, NewtonSettings};
use nalgebra::{Matrix4, Vector3, Vector4};

#[test]
fn explore() {
    let m = Model::new(&Aircraft::default()).unwrap();
    for (sp, g) in [(20.0, 0.0), (25.0, 0.0), (30.0, 0.0), (25.0, 0.3)] { println!("U {sp} gamma {g}");
    for alpha in [-0.1, -0.05, -0.02, 0.0, 0.02, 0.04, 0.1, 0.15] {
        let Ok(tp) = trim_pitch_plane(&m, sp, alpha, g, None, &NewtonSettings { tol: 1e-13, max_iter: 100, ..NewtonSettings::default() }) else { println!("{alpha} no trim"); continue };
        let u = tp.controls.inputs();
        // longitudinal states (u, w, q, theta)
        let f = |y: &Vector4<f64>| {
            let mut s = State::from_vec(&tp.state());
            s.v_b = Vector3::new(y[0], 0.0, y[1]);
            s.w_b = Vector3::new(0.0, y[2], 0.0);
            s.quat = State::flight(sp, y[3], 0.0, 0.0, 0.0, Vector3::zeros()).quat;
            let d = m.rhs(&s.to_vec(), &u);
            Vector4::new(d[7], d[9], d[11], y[2])
        };
        let s0 = State::from_vec(&tp.state());
        let y0 = Vector4::new(s0.v_b.x, s0.v_b.z, 0.0, alpha);
        let mut j = Matrix4::zeros();
        for k in 0..4 { let h = 1e-6; let mut a = y0; a[k] += h; let mut b = y0; b[k] -= h; j.set_column(k, &((f(&a) - f(&b)) / (2.0 * h))); }
        let ev = j.complex_eigenvalues();
        let sm = m.static_margin(25.0);
        println!("alpha {alpha}: inc {:.3} el {:.3} ev {:?}", tp.controls.incidence_sym, tp.controls.elevator, ev.iter().map(|c| format!("{:.3}{:+.3}i", c.re, c.im)).collect::<Vec<_>>());
        let _ = sm;
    }}
}
