"""MAVSDK-Python 4.x (native binding) against `morphwing serve`: connect,
telemetry, arm, offboard attitude, custom-message decoding with
MavlinkDirect.load_custom_xml, offboard stop → HOLD.

pytest-asyncio is not installed: each test runs its coroutine with
asyncio.run under an overall asyncio.wait_for timeout."""

from __future__ import annotations

import asyncio
import json
import math

import pytest

import morphwing_client as mc
from mavsdk_support import connect

import mavsdk  # noqa: E402  (pinned in scripts/requirements-client.txt: a missing client is a failure)
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync  # noqa: E402

# Tracking tolerance of the offboard attitude test, achieved (alpha, beta)
# from MORPHWING_MORPH_STATE 4.0-4.5 s (simulation time) after the vehicle
# reports the target: beta within 0.01 rad,
# alpha within 0.015 rad. The trim guidance is open loop (QNPAS): a step of
# the alpha target excites the airframe's long-period mode, and alpha sags
# below the target while the airspeed builds (measured: a 0.08 rad step
# gives 0.067 at 4 s and 0.055-0.059 for 10-40 s; the target trim itself is
# an exact equilibrium: a vehicle reset into it holds 0.0800).
TOL_ALPHA = 0.015
TOL_BETA = 0.01


def run(coro, timeout: float):
    return asyncio.run(asyncio.wait_for(coro, timeout))


async def first(gen, timeout: float = 5.0, cond=lambda x: True):
    async def go():
        async for x in gen:
            if cond(x):
                return x
    return await asyncio.wait_for(go(), timeout)


async def morph_messages(direct: MavlinkDirectAsync, n: int, timeout: float = 5.0):
    out = []

    async def go():
        async for m in direct.subscribe_message("MORPHWING_MORPH_STATE"):
            out.append(json.loads(m.fields_json))
            if len(out) >= n:
                return
    await asyncio.wait_for(go(), timeout)
    return out


async def offboard_flight(port: int, alpha: float, beta: float, xml: str):
    sdk, system = await connect(port)
    async with sdk:
        tel = TelemetryAsync(system)
        action = ActionAsync(system)
        offboard = OffboardAsync(system)
        direct = MavlinkDirectAsync(system)
        report = {}

        att = await first(tel.subscribe_attitude_euler())
        assert all(math.isfinite(x) for x in (att.roll_deg, att.pitch_deg, att.yaw_deg))
        pos = await first(tel.subscribe_position())
        assert abs(pos.latitude_deg - 47.397742) < 0.1
        assert pos.relative_altitude_m > 50
        mode = await first(tel.subscribe_flight_mode())
        assert mode == FlightMode.HOLD, mode
        assert await first(tel.subscribe_armed())
        assert await first(tel.subscribe_in_air())
        await action.arm()  # already armed: accepted

        # The dialect, then the custom message decoded by name.
        await direct.load_custom_xml(xml)
        ms = await morph_messages(direct, 3)
        assert ms[0]["target_airspeed"] == pytest.approx(25.0)
        assert "dihedral_left" in ms[0] and "guidance_health" in ms[0]

        # Offboard attitude: pitch = alpha, yaw = -beta relative to the
        # path frozen at entry (north, level at start), no roll.
        # The morph state is recorded from here on, and judged in
        # simulation time (time_boot_ms): 4.0-4.5 s after the vehicle
        # reports the new target, whatever the speed-up (at 50x the
        # flight-mode event alone, sent with the 1 Hz wall-clock
        # heartbeat, can come 50 s of flight later).
        log = []

        async def record():
            async for m in direct.subscribe_message("MORPHWING_MORPH_STATE"):
                log.append(json.loads(m.fields_json))
        recorder = asyncio.ensure_future(record())
        q = Attitude(0.0, math.degrees(alpha), math.degrees(-beta), 0.5)
        await offboard.set_attitude(q)
        await offboard.start()
        assert await first(tel.subscribe_flight_mode(), 5,
                           cond=lambda m: m == FlightMode.OFFBOARD)

        def entry():
            return next((m["time_boot_ms"] * 1e-3 for m in log
                         if abs(m["target_beta"] - beta) < 1e-4
                         and abs(m["target_alpha"] - alpha) < 1e-4), None)
        for _ in range(600):  # up to 30 s of wall clock
            t0 = entry()
            if t0 is not None and log[-1]["time_boot_ms"] * 1e-3 > t0 + 4.5:
                break
            await asyncio.sleep(0.05)
        recorder.cancel()
        t0 = entry()
        assert t0 is not None, "the vehicle never reported the offboard target"
        ms = [m for m in log if t0 + 4.0 <= m["time_boot_ms"] * 1e-3 <= t0 + 4.5]
        assert len(ms) >= 8, (t0, len(log))
        report["alpha"] = [m["alpha"] for m in ms]
        report["beta"] = [m["beta"] for m in ms]
        report["target"] = (ms[-1]["target_alpha"], ms[-1]["target_beta"])
        att = await first(tel.subscribe_attitude_euler())
        report["pitch_deg"] = att.pitch_deg
        assert await offboard.is_active()
        # Still OFFBOARD: MAVSDK keeps streaming at 20 Hz (no failsafe).
        assert await first(tel.subscribe_flight_mode()) == FlightMode.OFFBOARD

        await offboard.stop()
        assert await first(tel.subscribe_flight_mode(), 5,
                           cond=lambda m: m == FlightMode.HOLD)
        return report


def test_mavsdk_offboard_attitude(sitl, binary):
    v = sitl()
    xml = mc.standalone_dialect_xml(binary)
    alpha, beta = 0.05, 0.1
    r = run(offboard_flight(v.api_port, alpha, beta, xml), 60)
    print("MAVSDK offboard: target", r["target"], "alpha", r["alpha"][-1],
          "beta", r["beta"][-1], "pitch", r["pitch_deg"])
    assert r["target"][0] == pytest.approx(alpha, abs=1e-4)
    assert r["target"][1] == pytest.approx(beta, abs=1e-4)
    assert all(abs(a - alpha) < TOL_ALPHA for a in r["alpha"]), r["alpha"]
    assert all(abs(b - beta) < TOL_BETA for b in r["beta"]), r["beta"]
    assert math.isfinite(r["pitch_deg"]) and abs(r["pitch_deg"]) < 20
    assert v.stop() == 0
    s = v.stats[0]
    # MAVSDK streams at 20 Hz wall clock: ~90 setpoints in real time, a
    # few at 50x (the hold is 80 ms of wall time there).
    assert s["failsafes"] == 0 and s["resets"] == 0 and s["setpoints"] > 50 / v.speedup
