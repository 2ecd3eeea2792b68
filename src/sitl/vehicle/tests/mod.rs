use super::*;
use crate::dynamics::frames::quat_from_euler;

mod flight;
mod ground;
mod protocol;
mod texts_wind_faults;

fn model() -> (Arc<Model>, Aircraft) {
    let ac = Aircraft::default();
    let m = Arc::new(Model::new(&ac).expect("model"));
    (m, ac)
}

fn vehicle(cfg: VehicleConfig) -> Vehicle {
    let (m, ac) = model();
    Vehicle::new(m, &ac, cfg).expect("vehicle")
}

fn gcs() -> MavHeader {
    MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    }
}

fn cmd(v: &mut Vehicle, command: MavCmd, p: [f32; 7]) -> MavResult {
    let mut out = Vec::new();
    v.handle(
        gcs(),
        &crate::sitl::client::command_long(1, 0, command, p),
        &mut out,
    );
    out.iter()
        .find_map(|m| match m {
            MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
            _ => None,
        })
        .expect("every command is acknowledged")
}

fn setpoint(v: &mut Vehicle, q: [f32; 4]) {
    let mut out = Vec::new();
    v.handle(
        gcs(),
        &MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
            time_boot_ms: 0,
            q,
            type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
            thrust: 0.5,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }),
        &mut out,
    );
}

/// One setpoint, then the OFFBOARD request (PX4 main mode 6); its answer.
fn offboard_at(v: &mut Vehicle, q: [f32; 4]) -> MavResult {
    setpoint(v, q);
    cmd(
        v,
        MavCmd::MAV_CMD_DO_SET_MODE,
        [129.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

/// An attitude target (3-2-1 Euler angles, rad) as SET_ATTITUDE_TARGET's
/// f32 quaternion.
fn q_euler(roll: f64, pitch: f64, yaw: f64) -> [f32; 4] {
    let q = quat_from_euler(roll, pitch, yaw);
    [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]
}

fn q_of(alpha: f64, beta: f64) -> [f32; 4] {
    q_euler(0.0, alpha, -beta)
}

/// Request HOLD (PX4 AUTO.LOITER); its answer.
fn enter_hold(v: &mut Vehicle) -> MavResult {
    cmd(
        v,
        MavCmd::MAV_CMD_DO_SET_MODE,
        [129.0, 4.0, 3.0, 0.0, 0.0, 0.0, 0.0],
    )
}

fn run(v: &mut Vehicle, seconds: f64, q: Option<[f32; 4]>) {
    let n = (seconds / v.dt()).round() as usize;
    let mut out = Vec::new();
    for k in 0..n {
        if let Some(q) = q {
            if k % 2 == 0 {
                setpoint(v, q);
            }
        }
        v.tick(&mut out);
        out.clear();
    }
}

fn euler_of(v: &Vehicle) -> (f64, f64, f64) {
    euler_321(&dcm_from_quat(&v.state().fixed_rows::<4>(3).into_owned()))
}

fn angle_diff(a: f64, b: f64) -> f64 {
    angle_wrap(a - b).abs()
}
