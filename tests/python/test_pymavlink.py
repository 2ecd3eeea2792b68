"""pymavlink against `morphwing serve`: identity, parameters, commands,
stream rates, REQUEST_MESSAGE, offboard failsafe, airspeed, and an NPAS
multiaxis scroll flown with SET_ATTITUDE_TARGET."""

from __future__ import annotations

import math
import time

import pytest

import morphwing_client as mc
from morphwing_client import mavlink

MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED = 0, 2, 3


def test_heartbeat_px4_fixed_wing(sitl, mav):
    v = sitl()
    c = mav(v)
    beats = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < 3.6:
        m = mc.recv(c, "HEARTBEAT", 2.0)
        assert m is not None
        beats.append((time.monotonic(), m))
    hb = beats[-1][1]
    assert hb.get_srcComponent() == 1
    assert hb.type == 1  # MAV_TYPE_FIXED_WING
    assert hb.autopilot == 12  # MAV_AUTOPILOT_PX4
    assert hb.base_mode & 1  # CUSTOM_MODE_ENABLED
    assert hb.base_mode & 128  # SAFETY_ARMED: starts armed, flying
    assert hb.custom_mode == mc.MODE_HOLD == 50593792
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 frame
    # 1 Hz wall clock.
    gaps = [b[0] - a[0] for a, b in zip(beats, beats[1:])]
    assert len(beats) >= 3
    assert all(0.8 < g < 1.2 for g in gaps), gaps


def test_parameters(sitl, mav):
    v = sitl()
    c = mav(v)
    c.mav.param_request_list_send(c.target_system, 1)
    got = {}
    count = None
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and (count is None or len(got) < count):
        m = mc.recv(c, "PARAM_VALUE", 1.0)
        if m is None:
            continue
        count = m.param_count
        got[m.param_index] = (mc.param_name(m), m)
    assert count and len(got) == count, (count, sorted(got))
    names = {n for n, _ in got.values()}
    for n in ("MW_GAMMA", "MW_CONSTR_SIDE", "MW_MORPH_DOF", "MW_GUID_RATE",
              "MW_AIRSPEED", "COM_OF_LOSS_T"):
        assert n in names
    assert all(len(n) <= 16 for n in names)

    # Read by name (index -1).
    m = mc.read_param(c, "MW_AIRSPEED")
    assert m is not None and m.param_type == 9 and abs(m.param_value - 25.0) < 1e-6
    m = mc.read_param(c, "COM_OF_LOSS_T")
    assert m is not None and abs(m.param_value - 0.5) < 1e-6

    # Integers use PX4's bytewise encoding.
    m = mc.read_param(c, "MW_CONSTR_SIDE")
    assert m.param_type == 6 and mc.param_value(m) == 0
    m = mc.set_param(c, "MW_CONSTR_SIDE", 1, is_int=True)
    assert m is not None and m.param_type == 6, m
    assert mc.param_float_to_int(m.param_value) == 1
    assert mc.param_value(mc.read_param(c, "MW_CONSTR_SIDE")) == 1
    mc.set_param(c, "MW_CONSTR_SIDE", 0, is_int=True)

    # Refusals: out of range, non-finite: answered with the unchanged
    # value and a STATUSTEXT.
    for name, val, is_int, keep in [
        ("MW_CONSTR_SIDE", 7, True, 0),
        ("MW_AIRSPEED", 500.0, False, 25.0),
        ("MW_AIRSPEED", float("nan"), False, 25.0),
        ("MW_GAMMA", float("inf"), False, 0.0),
    ]:
        m = mc.set_param(c, name, val, is_int=is_int)
        assert m is not None, name
        assert mc.param_value(m) == pytest.approx(keep), (name, val, m)
        st = mc.recv_statustext(c, 1.0)
        assert st is not None, f"no STATUSTEXT for refused {name}={val}"
        # Whole, however long (MAVLink 2 chunks joined): it ends with the
        # parameter's allowed range or the reason, not mid-word.
        assert name in st, st

    # A float parameter is set.
    m = mc.set_param(c, "COM_OF_LOSS_T", 0.8)
    assert m.param_value == pytest.approx(0.8)
    mc.set_param(c, "COM_OF_LOSS_T", 0.5)

    # pymavlink's plain param_set_send (REAL32) on an integer parameter:
    # the number, as ArduPilot reads it (not the float's bits); a fraction
    # is refused; a float parameter sent as INT32 is refused (PX4: type
    # mismatch), each with the unchanged value and the reason.
    def raw_set(name: str, value: float, ptype: int):
        c.mav.param_set_send(c.target_system, 1, name.encode(), value, ptype)
        return mc.recv(c, "PARAM_VALUE", 2.0, cond=lambda m: mc.param_name(m) == name)

    m = raw_set("MW_CONSTR_SIDE", 1.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert m is not None and m.param_type == 6 and mc.param_value(m) == 1, m
    m = raw_set("MW_CONSTR_SIDE", 0.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert mc.param_value(m) == 0, m
    m = raw_set("MW_CONSTR_SIDE", 0.5, mavlink.MAV_PARAM_TYPE_REAL32)
    assert mc.param_value(m) == 0, m
    st = mc.recv_statustext(c, 1.0)
    assert st is not None and "MW_CONSTR_SIDE" in st and "not one" in st, st
    m = raw_set("COM_OF_LOSS_T", mc.int_to_param_float(1), mavlink.MAV_PARAM_TYPE_INT32)
    assert m.param_value == pytest.approx(0.5), m
    st = mc.recv_statustext(c, 1.0)
    assert st is not None and "COM_OF_LOSS_T is REAL32" in st and "INT32" in st, st
    # Unknown names: no PARAM_VALUE, but the vehicle keeps answering.
    assert mc.read_param(c, "NO_SUCH_PARAM", timeout=0.6) is None
    assert mc.read_param(c, "MW_GAMMA") is not None


def test_commands_all_acked(sitl, mav):
    v = sitl()
    c = mav(v)
    cases = [
        # (command, params, expected result)
        (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,), MAV_RESULT_ACCEPTED),            # arm (already armed)
        (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0,), MAV_RESULT_DENIED),              # disarm in flight: refused
        (mavlink.MAV_CMD_DO_SET_MODE, (mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_OFFBOARD, 0), MAV_RESULT_DENIED),       # OFFBOARD without setpoints
        (mavlink.MAV_CMD_DO_SET_MODE, (mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_AUTO, mc.PX4_SUB_LOITER), MAV_RESULT_ACCEPTED),     # HOLD
        (mavlink.MAV_CMD_DO_SET_MODE, (29, mc.PX4_MAIN_AUTO, mc.PX4_SUB_LOITER), MAV_RESULT_ACCEPTED),      # HOLD, other base flags
        (mavlink.MAV_CMD_DO_SET_MODE, (mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_MANUAL, 0), MAV_RESULT_DENIED),       # MANUAL: not available
        (mavlink.MAV_CMD_DO_SET_MODE, (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mc.PX4_MAIN_MANUAL, 0), MAV_RESULT_DENIED),         # idem
        (mavlink.MAV_CMD_DO_SET_MODE, (0, 0, 0), MAV_RESULT_UNSUPPORTED),    # non-custom mode
        (mavlink.MAV_CMD_DO_CHANGE_SPEED, (0, 28), MAV_RESULT_ACCEPTED),         # DO_CHANGE_SPEED
        (mavlink.MAV_CMD_DO_CHANGE_SPEED, (0, 300), MAV_RESULT_DENIED),
        (mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (mavlink.MAVLINK_MSG_ID_ATTITUDE, 1e6 / 25), MAV_RESULT_ACCEPTED),  # ATTITUDE at 25 Hz
        (mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (65000, 1e5), MAV_RESULT_UNSUPPORTED),  # nothing to stream
        (mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (float("nan"), 1e5), MAV_RESULT_DENIED),
        (510, (30,), MAV_RESULT_ACCEPTED),           # GET_MESSAGE_INTERVAL (deprecated)
        (510, (float("nan"),), MAV_RESULT_DENIED),
        (mavlink.MAV_CMD_REQUEST_MESSAGE, (mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE), MAV_RESULT_ACCEPTED),       # MESSAGE_INTERVAL of ATTITUDE
        (mavlink.MAV_CMD_REQUEST_MESSAGE, (mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION,), MAV_RESULT_ACCEPTED),          # AUTOPILOT_VERSION
        (mavlink.MAV_CMD_REQUEST_MESSAGE, (mavlink.MAVLINK_MSG_ID_HOME_POSITION,), MAV_RESULT_ACCEPTED),          # HOME_POSITION
        (mavlink.MAV_CMD_REQUEST_MESSAGE, (mc.MORPH_STATE_ID,), MAV_RESULT_ACCEPTED),        # MORPHWING_MORPH_STATE
        (mavlink.MAV_CMD_REQUEST_MESSAGE, (65000,), MAV_RESULT_UNSUPPORTED),
        (mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, (1,), MAV_RESULT_ACCEPTED),            # autopilot capabilities
        (mavlink.MAV_CMD_NAV_TAKEOFF, (), MAV_RESULT_DENIED),                 # NAV_TAKEOFF to 0 m AMSL: below home
        (mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, (1,), MAV_RESULT_UNSUPPORTED),         # reboot
        (mc.MAV_CMD_MORPHWING_STEP, (1.0,), MAV_RESULT_DENIED),          # STEP, not in lockstep
        (31999, (), MAV_RESULT_UNSUPPORTED),         # id unknown to any dialect
        (65535, (), MAV_RESULT_UNSUPPORTED),
        (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0, mc.FORCE_DISARM), MAV_RESULT_ACCEPTED),      # force disarm
        (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,), MAV_RESULT_ACCEPTED),            # re-arm
    ]
    for cmd, params, want in cases:
        ack = mc.command_long(c, cmd, *params, retries=1)
        assert ack is not None, f"no COMMAND_ACK for {cmd} {params}"
        assert ack.result == want, f"{cmd} {params}: {ack.result} != {want}"
        assert ack.target_system == 255 and ack.target_component == 190
    # target_component 0 (pymavlink's default) is accepted too.
    ack = mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, target_component=0)
    assert ack is not None and ack.result == MAV_RESULT_ACCEPTED
    # Addressed to another component: ignored.
    ack = mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, target_component=42, timeout=0.5, retries=1)
    assert ack is None
    # COMMAND_INT is answered as well.
    c.mav.command_int_send(c.target_system, 1, 0, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, 26, 0, 0, 0, 0, 0)
    ack = mc.recv(c, "COMMAND_ACK", 2, cond=lambda m: m.command == mavlink.MAV_CMD_DO_CHANGE_SPEED)
    assert ack is not None and ack.result == MAV_RESULT_ACCEPTED
    # Force-disarm shows in the HEARTBEAT, re-arm too.
    assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, mc.FORCE_DISARM).result == MAV_RESULT_ACCEPTED
    hb = mc.recv(c, "HEARTBEAT", 2.5)
    assert not hb.base_mode & 128
    assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAV_RESULT_ACCEPTED
    hb = mc.recv(c, "HEARTBEAT", 2.5)
    assert hb.base_mode & 128


def test_request_message(sitl, mav):
    v = sitl()
    c = mav(v)
    for msg_id, name in [(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, "AUTOPILOT_VERSION"),
                         (mavlink.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
                         (mc.MORPH_STATE_ID, "MORPHWING_MORPH_STATE")]:
        # Turn the periodic stream off first, so the one we get is the answer.
        mc.set_message_interval(c, msg_id, -1)
        c.mav.command_long_send(c.target_system, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, msg_id, 0, 0, 0, 0, 0, 0)
        seen = {}
        deadline = time.monotonic() + 2
        while time.monotonic() < deadline and len(seen) < 2:
            m = mc.recv(c, [name, "COMMAND_ACK"], 0.5)
            if m is not None and (m.get_type() == name or m.command == mavlink.MAV_CMD_REQUEST_MESSAGE):
                seen[m.get_type()] = m
        assert name in seen and "COMMAND_ACK" in seen, (name, seen)
        assert seen["COMMAND_ACK"].result == MAV_RESULT_ACCEPTED
    av = seen.get("MORPHWING_MORPH_STATE")
    assert av.target_airspeed == pytest.approx(25.0)


def test_default_streams_match_the_vehicle(sitl, mav):
    """morphwing_client.DEFAULT_STREAMS is the vehicle's table: every entry
    at its rate by MAV_CMD_GET_MESSAGE_INTERVAL, and nothing else streams."""
    v = sitl()
    c = mav(v)
    for msg_id, hz in mc.DEFAULT_STREAMS:
        assert mc.get_message_interval(c, msg_id) == round(1e6 / hz), msg_id
    assert mc.get_message_interval(c, mavlink.MAVLINK_MSG_ID_BATTERY_STATUS) == 0  # BATTERY_STATUS: not streamed
    mc.set_message_interval(c, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert mc.get_message_interval(c, mavlink.MAVLINK_MSG_ID_ATTITUDE) == -1
    mc.set_message_interval(c, mavlink.MAVLINK_MSG_ID_ATTITUDE, 0)
    assert mc.get_message_interval(c, mavlink.MAVLINK_MSG_ID_ATTITUDE) == 20000
    seen = set()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 3.0:
        m = c.recv_match(blocking=True, timeout=0.5)
        if m is not None and m.get_type() != "BAD_DATA":
            seen.add(m.get_msgId())
    # Besides the streams: heartbeats, and answers/notes (late ACKs or
    # MESSAGE_INTERVALs of retried commands, STATUSTEXT).
    allowed = {i for i, _ in mc.DEFAULT_STREAMS} | {
        mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_COMMAND_ACK,
        mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_STATUSTEXT}
    assert seen <= allowed, sorted(seen - allowed)
    assert {mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
            mc.MORPH_STATE_ID} <= seen


@pytest.mark.parametrize("rates", [(50, 100, 250)])
def test_message_interval_rates(sitl, mav, rates):
    v = sitl()
    c = mav(v)
    # Rates are in simulation time (as PX4's under a speed factor): at
    # --speedup K the wall-clock rate is K times the requested one
    # (12 500 ATTITUDE a second at 250 Hz and 50x).
    k = v.speedup
    measured = {}
    for hz in rates:
        ack = mc.set_message_interval(c, mavlink.MAVLINK_MSG_ID_ATTITUDE, hz)
        assert ack.result == MAV_RESULT_ACCEPTED
        time.sleep(0.3)
        c.recv_match(blocking=False)  # drain the socket buffer a bit
        while c.recv_match(blocking=False) is not None:
            pass
        t_wall, t_sim = [], []
        t0 = time.monotonic()
        while time.monotonic() - t0 < 4.0:
            m = c.recv_match(type="ATTITUDE", blocking=True, timeout=0.5)
            if m is not None:
                t_wall.append(time.monotonic())
                t_sim.append(m.time_boot_ms * 1e-3)
        n = len(t_wall)
        # Rates are least-squares slopes against arrival time: one scheduling
        # hiccup of this VM (tens of ms) at either end of the window then
        # cannot bias them by percents, as a first-to-last ratio would.
        tm = sum(t_wall) / n
        sxx = sum((t - tm) ** 2 for t in t_wall)
        km = (n - 1) / 2
        wall_rate = sum((t - tm) * (i - km) for i, t in enumerate(t_wall)) / sxx
        sm = sum(t_sim) / n
        achieved = sum((t - tm) * (s - sm) for t, s in zip(t_wall, t_sim)) / sxx
        sim_rate = (n - 1) / (t_sim[-1] - t_sim[0])
        measured[hz] = (wall_rate, sim_rate, achieved)
        print(f"ATTITUDE requested {hz} Hz: {wall_rate:.2f} Hz wall, "
              f"{sim_rate:.2f} Hz sim ({n} msgs), speed-up achieved {achieved:.2f}")
        # The rate is in simulation time, exactly.
        assert abs(sim_rate / hz - 1) < 0.02, measured
        # In wall-clock time it is the rate times the speed-up achieved over
        # the same window: nothing lost or bunched on the way.
        assert abs(wall_rate / (hz * achieved) - 1) < 0.02, measured
        # In real time the speed-up is 1 within 2 %. At speed-up K the
        # schedule slips rather than race when this VM stalls the vehicle
        # (server::MAX_CATCHUP_WALL) and catches up a little after a short
        # one, so how close it gets to K is the machine's (measured by
        # benches/sitl.rs, not here): it must never run far past K, and a
        # pacing that ignores K would stay near 1.
        if k == 1:
            assert abs(achieved - 1) < 0.02, measured
        else:
            assert 0.5 * k < achieved < 1.1 * k, measured
    # 0 restores the default (50 Hz); -1 stops the stream.
    assert mc.set_message_interval(c, mavlink.MAVLINK_MSG_ID_ATTITUDE, 0).result == MAV_RESULT_ACCEPTED
    assert mc.set_message_interval(c, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1).result == MAV_RESULT_ACCEPTED
    time.sleep(0.2)
    while c.recv_match(blocking=False) is not None:
        pass
    assert mc.recv(c, "ATTITUDE", 1.0) is None


def test_offboard_failsafe(sitl, mav):
    v = sitl()
    c = mav(v)
    q = mc.target_quaternion(0.05, 0.0)
    for _ in range(5):
        mc.send_attitude_target(c, q)
        time.sleep(0.05)
    ack = mc.set_mode(c, mc.PX4_MAIN_OFFBOARD)
    assert ack.result == MAV_RESULT_ACCEPTED
    t_end = time.monotonic() + 2.0
    offboard_seen = False
    while time.monotonic() < t_end:
        mc.send_attitude_target(c, q)
        t_last = time.monotonic()
        m = c.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
        if m is not None and m.custom_mode == mc.MODE_OFFBOARD:
            offboard_seen = True
    assert offboard_seen
    # Stop streaming: the failsafe comes after COM_OF_LOSS_T = 0.5 s.
    st = mc.recv(c, "STATUSTEXT", 3.0, cond=lambda m: "Failsafe" in m.text)
    dt = time.monotonic() - t_last
    assert st is not None
    print(f"failsafe {dt:.3f} s after the last setpoint")
    assert 0.45 < dt < 0.8, dt
    hb = mc.recv(c, "HEARTBEAT", 2.5)
    assert hb.custom_mode == mc.MODE_HOLD
    assert v.stop() == 0
    assert v.stats[0]["failsafes"] == 1


def test_do_change_speed(sitl, mav):
    v = sitl()
    c = mav(v)
    ack = mc.command_long(c, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 30.0, -1)
    assert ack.result == MAV_RESULT_ACCEPTED
    m = mc.read_param(c, "MW_AIRSPEED")
    assert m.param_value == pytest.approx(30.0)
    # The next morph states report it (frames already in flight may not).
    ms = mc.recv(c, "MORPHWING_MORPH_STATE", 2.0,
                 cond=lambda m: m.target_airspeed == pytest.approx(30.0))
    assert ms is not None
    # The guidance retrims: the airspeed heads for 30 m/s.
    t0 = time.monotonic()
    hud = None
    while time.monotonic() - t0 < 8:
        hud = mc.recv(c, "VFR_HUD", 1.0)
        if hud is not None and abs(hud.airspeed - 30.0) < 0.5:
            break
    print(f"airspeed {hud.airspeed:.2f} m/s after {time.monotonic() - t0:.1f} s")
    assert abs(hud.airspeed - 30.0) < 0.5
    assert mc.command_long(c, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 5.0).result == MAV_RESULT_DENIED
    assert mc.command_long(c, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, float("nan")).result == MAV_RESULT_DENIED


# NPAS multiaxis scroll: alpha = 0.1 sin(wt), beta = 0.2 cos(wt) with a 3 s
# ramp, T = 12 s, flown for 15 s at 20 Hz (simulation time, so the same
# flight at any speed-up).
SCROLL = dict(alpha_amp=0.1, beta_amp=0.2, period=12.0, ramp=3.0)
# Bounds on the target rates, ramp included: amp (pi/(2 ramp) + 2pi/T),
# 0.105 and 0.21 rad/s.
SCROLL_RATE = tuple(SCROLL[k] * (math.pi / (2 * SCROLL["ramp"]) + 2 * math.pi / SCROLL["period"])
                    for k in ("alpha_amp", "beta_amp"))
# Tolerances (rad), after the first 1 s: achieved vs the vehicle-reported
# requested target (max beyond the transient of any target jump; RMS over
# the samples no jump precedes); reported target vs the nearest of the
# newest setpoints sent (REQUEST_DEPTH_*; a client-latency and interpretation check: the path
# frame frozen at OFFBOARD entry accounts for up to ~0.01).
# Jumps: the client sends its setpoints from the simulation time its
# telemetry shows; when this VM deschedules it for g ms, the vehicle flies
# on and the next setpoint jumps. In real time g ms is g ms of flight (no
# jumps measured); at --speedup 50 g ms would be 50 g ms of flight, but
# the vehicle's stall guard holds it after 0.15 s and creeps on in real
# time, so the jumps stay a few hundredths of a radian.
# How far back the setpoint the vehicle reports may be, in setpoints sent
# (``tracking_errors``' depth): in real time the newest three. At
# --speedup K the vehicle runs a round of ticks (up to 25, 0.5 s of flight
# at 50x, after a late wake), reads its input only between rounds, and
# sends a round's telemetry at once; the client may read it in several
# pieces and answer each with a setpoint the vehicle reads only at its
# next round. Measured on 2026-12-20 over 8 runs at 50x (2 250 samples):
# the nearest was the 1st-4th newest (0-based index 0: 38 %, 1: 46 %,
# 2: 15 %, 3: 1.5 %, 4: one sample); with the newest three only, 2 of 6
# runs failed with a 0.017-0.041 rad request error that was this lag.
REQUEST_DEPTH_REALTIME = 3
REQUEST_DEPTH_SPEEDUP = 8
TOL_TRACK_MAX = 0.02     # ~1.1 deg
TOL_TRACK_RMS = 0.008
TOL_REQUEST = 0.015
# At least this fraction of the samples must be steady: no jumps of more
# than STEADY_JUMP in all precede them (a smaller one moves the error by
# less than the RMS tolerance's scale: the stall guard lets the vehicle fly
# up to 0.15 s past a late setpoint, 0.03 rad of the beta profile).
MIN_STEADY = 0.6
STEADY_JUMP = 0.005


def test_npas_scroll_tracking(sitl, mav):
    v = sitl()
    c = mav(v)
    # The scroll reads the morph state (20 Hz) and ATTITUDE (its clock, set
    # to 10 Hz); the other streams are turned off, as ArduPilot's autotest
    # sets its stream rates: at --speedup 50 the client then parses ~1 500
    # messages a wall second instead of ~10 000, and does not fall behind.
    acks = mc.only_streams(c, {mc.MORPH_STATE_ID: 20, mavlink.MAVLINK_MSG_ID_ATTITUDE: 10})
    assert all(a is not None and a.result == MAV_RESULT_ACCEPTED for a in acks)
    samples, ack = mc.fly_profile(c, lambda t: mc.scroll_target(t, **SCROLL), 15.0,
                                  speedup=v.speedup)
    assert ack is not None and ack.result == MAV_RESULT_ACCEPTED
    depth = REQUEST_DEPTH_REALTIME if v.speedup == 1 else REQUEST_DEPTH_SPEEDUP
    e = mc.tracking_errors(samples, skip=1.0, rate=SCROLL_RATE, steady_jump=STEADY_JUMP,
                           depth=depth)
    print("scroll tracking (rad):", {k: round(x, 5) for k, x in e.items()})
    assert e["n"] > 200
    assert not any(s.clamped for s in samples)
    assert e["req_alpha_max"] < TOL_REQUEST and e["req_beta_max"] < TOL_REQUEST, e
    assert e["alpha_excess_max"] < TOL_TRACK_MAX and e["beta_excess_max"] < TOL_TRACK_MAX, e
    if v.speedup == 1:
        assert e["jumps"] <= (1 - MIN_STEADY) * e["n"], e
    # At --speedup 50 how many samples follow a jump is the VM's scheduling
    # of this client, not the vehicle: on 2026-12-20 the same binary gave
    # 0, 40, 108, 134, 166, 195 and 266 of ~282 in successive runs. The
    # tracking beyond the jumps' transients is judged above either way; the
    # steady RMS where enough steady samples remain.
    if v.speedup == 1 or e["n"] - e["jumps"] >= 20:
        assert e["alpha_rms_steady"] < TOL_TRACK_RMS and e["beta_rms_steady"] < TOL_TRACK_RMS, e
    # The scroll really was flown (amplitudes reached).
    assert max(s.alpha for s in samples) > 0.08
    assert max(s.beta for s in samples) > 0.15 and min(s.beta for s in samples) < -0.15
    hb = mc.recv(c, "HEARTBEAT", 2.5)
    assert hb.custom_mode == mc.MODE_HOLD
    # A second scroll at once. The vehicle takes the targets relative to
    # the path it freezes at OFFBOARD entry, and fly_profile measures that
    # path, so the vehicle decodes the (alpha, beta) the client meant.
    # HOLD (with the feedback, the default) kept the heading and height it
    # was entered with after the first scroll, so the path is still within
    # 2° of north and level. In real time only: at --speedup 50 the client's
    # wall-clock waits above make the vehicle fly minutes of HOLD.
    if v.speedup != 1:
        assert v.stop() == 0
        assert v.stats[0]["failsafes"] == 0 and v.stats[0]["resets"] == 0
        return
    path = mc.flight_path(c)
    print(f"second scroll from path heading {path[0]:+.4f}, climb {path[1]:+.4f} rad")
    assert abs(path[0]) < math.radians(2.0) and abs(path[1]) < math.radians(2.0), path
    samples, ack = mc.fly_profile(c, lambda t: mc.scroll_target(t, **SCROLL), 10.0,
                                  speedup=v.speedup)
    assert ack is not None and ack.result == MAV_RESULT_ACCEPTED
    e = mc.tracking_errors(samples, skip=1.0)
    print("second scroll, requested vs sent (rad):", e["req_alpha_max"], e["req_beta_max"])
    assert e["n"] > 100
    assert e["req_alpha_max"] < TOL_REQUEST and e["req_beta_max"] < TOL_REQUEST, e
    assert v.stop() == 0
    assert v.stats[0]["failsafes"] == 0 and v.stats[0]["resets"] == 0
