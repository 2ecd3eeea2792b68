"""Time: lockstep reproducibility and speed-up."""

from __future__ import annotations

import asyncio
import time

import pytest

import mavsdk_support
import morphwing_client as mc
from morphwing_client import mavlink

SKIP = {"HEARTBEAT", "BAD_DATA"}


def scripted_lockstep_run(c, steps: int = 60, dt: float = 0.04):
    """A scripted flight in lockstep: setpoints and steps; every message the
    vehicle sends (except HEARTBEAT, which keeps wall-clock pace) in order."""
    log = []

    def step(seconds):
        c.mav.command_long_send(c.target_system, 1, mc.MAV_CMD_MORPHWING_STEP, 0,
                                seconds, 0, 0, 0, 0, 0, 0)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            m = c.recv_match(blocking=True, timeout=0.5)
            if m is None or m.get_type() in SKIP:
                continue
            d = m.to_dict()
            log.append(d)
            if m.get_type() == "COMMAND_ACK" and m.command == mc.MAV_CMD_MORPHWING_STEP:
                assert m.result == mavlink.MAV_RESULT_ACCEPTED, m
                return
        raise TimeoutError("no STEP ack")

    step(0.2)
    for k in range(steps):
        t = 0.2 + k * dt
        a, b = mc.scroll_target(t, 0.1, 0.2, 3.0, 1.0)
        mc.send_attitude_target(c, mc.target_quaternion(a, b))
        if k == 3:
            c.mav.command_long_send(c.target_system, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_OFFBOARD, 0, 0, 0, 0, 0)
        step(dt)
    return log


def test_lockstep_reproducible(sitl, mav):
    logs = []
    for _ in range(2):
        v = sitl("--lockstep")
        c = mav(v)
        logs.append(scripted_lockstep_run(c))
        assert v.stop() == 0
        assert v.stats[0]["sim_time"] == pytest.approx(0.2 + 60 * 0.04, abs=1e-9)
    a, b = logs
    morph = [m for m in a if m["mavpackettype"] == "MORPHWING_MORPH_STATE"]
    print(f"lockstep: {len(a)} messages per run, {len(morph)} morph states")
    assert len(morph) == 53  # 0 .. 2.6 s at 20 Hz
    # The run really flew OFFBOARD and moved.
    assert max(m["target_beta"] for m in morph) > 0.1
    assert max(m["alpha"] for m in morph) > 0.02
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x == y
    # Without time passing, nothing moves: telemetry only inside steps.
    t = [m["time_boot_ms"] for m in a if m["mavpackettype"] == "ATTITUDE"]
    assert t == sorted(t) and t[-1] == 2600


def test_speedup_50(sitl, mav):
    v = sitl("--speedup", 50)
    c = mav(v)
    # Streams run at simulation rates (50x): keep the Python client's load
    # down. The commands are acknowledged at any speed-up.
    acks = mc.only_streams(c, {mc.MORPH_STATE_ID: 1})  # the morph state at 50/s wall
    assert all(a is not None and a.result == mavlink.MAV_RESULT_ACCEPTED for a in acks)
    # Heartbeats at 1 Hz wall clock.
    beats = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < 3.5:
        m = mc.recv(c, "HEARTBEAT", 2.0)
        assert m is not None
        beats.append(time.monotonic())
    gaps = [b - a for a, b in zip(beats, beats[1:])]
    assert all(0.8 < g < 1.2 for g in gaps), gaps
    # Simulation time runs ~50x wall.
    m1 = mc.recv(c, "MORPHWING_MORPH_STATE", 2)
    w1 = time.monotonic()
    time.sleep(1.0)
    while c.recv_match(blocking=False) is not None:
        pass
    m2 = mc.recv(c, "MORPHWING_MORPH_STATE", 2)
    w2 = time.monotonic()
    ratio = (m2.time_boot_ms - m1.time_boot_ms) * 1e-3 / (w2 - w1)
    print(f"speed-up measured: {ratio:.1f}")
    # Near the 50 asked for, never far past it; how close it gets is this
    # machine's (the schedule slips rather than race when the VM stalls).
    assert 25 < ratio < 55
    # Offboard streaming at 20 Hz wall for 3 s wall (150 s sim): no failsafe.
    q = mc.target_quaternion(0.02, 0.05)
    modes, failsafe_texts, acks = [], [], []
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < 4.0:
        mc.send_attitude_target(c, q)
        t_last = time.monotonic()
        n += 1
        if n == 5:
            c.mav.command_long_send(c.target_system, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_OFFBOARD, 0, 0, 0, 0, 0)
        end = t_last + 0.05
        while time.monotonic() < end:
            m = c.recv_match(type=["HEARTBEAT", "STATUSTEXT", "COMMAND_ACK"],
                             blocking=True, timeout=max(0, end - time.monotonic()))
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT":
                modes.append(m.custom_mode)
            elif m.get_type() == "STATUSTEXT" and "Failsafe" in m.text:
                failsafe_texts.append(m.text)
            elif m.get_type() == "COMMAND_ACK" and m.command == mavlink.MAV_CMD_DO_SET_MODE:
                acks.append(m.result)
    assert acks == [0]
    assert not failsafe_texts
    assert modes[-3:] == [mc.MODE_OFFBOARD] * 3, modes
    # Stop: the failsafe comes after 0.5 s wall (not 0.5 s sim).
    t_last = time.monotonic()
    st = mc.recv(c, "STATUSTEXT", 3.0, cond=lambda m: "Failsafe" in m.text)
    dt = time.monotonic() - t_last
    assert st is not None
    print(f"speed-up 50: failsafe {dt:.2f} s wall after the last setpoint")
    # Measured 0.45 s (the failsafe test at 1x: ~0.5 s).
    assert 0.35 < dt < 1.0
    assert v.stop() == 0
    s = v.stats[0]
    print("speed-up 50 stats: speedup", round(s["speedup"], 2), "max_lag", s["max_lag"])
    assert s["failsafes"] == 1 and s["resets"] == 0
    assert 25 < s["speedup"] < 55


def test_speedup_50_mavsdk(sitl):
    from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync
    from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

    v = sitl("--speedup", 50)

    async def go():
        sdk, system = await mavsdk_support.connect(v.api_port)
        async with sdk:
            tel, off = TelemetryAsync(system), OffboardAsync(system)

            async def mode_is(want, timeout=5):
                async def w():
                    async for m in tel.subscribe_flight_mode():
                        if m == want:
                            return True
                return await asyncio.wait_for(w(), timeout)

            assert await mode_is(FlightMode.HOLD)
            await off.set_attitude(Attitude(0.0, 1.0, -2.0, 0.5))
            await off.start()
            assert await mode_is(FlightMode.OFFBOARD)
            await asyncio.sleep(4.0)  # 200 s of simulated offboard flight
            assert await off.is_active()
            assert await mode_is(FlightMode.OFFBOARD, 2)
            await off.stop()
            assert await mode_is(FlightMode.HOLD)

    asyncio.run(asyncio.wait_for(go(), 60))
    assert v.stop() == 0
    assert v.stats[0]["failsafes"] == 0 and v.stats[0]["resets"] == 0
