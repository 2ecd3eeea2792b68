"""Roll targets fly coordinated turns, LAND lands: real clients against
`morphwing serve` at the default Γ = 0 with the feedback on (the default).

- pymavlink: SET_ATTITUDE_TARGET at roll +30° then -30° (pitch 3°, yaw 0:
  the yaw of a turn target is ignored), 30 s each of simulation time. Over
  the last 20 s of each leg the bank is within 2° of the target, the height
  within ±5 m (the issue's targets), and the heading turns at the
  coordinated rate g·tan φ / U (from the unwrapped ATTITUDE yaw, within
  3 %). Then MAV_CMD_NAV_LAND: EXTENDED_SYS_STATE goes LANDING, then
  ON_GROUND with the vehicle disarmed; the touchdown sink rate (the
  STATUSTEXT "Landed at X m/s sink", and GLOBAL_POSITION_INT vz just before)
  is below 1 m/s.
- MAVSDK-Python 4: ``action.land()`` from HOLD; ``landed_state`` goes
  LANDING then ON_GROUND, ``in_air`` false, ``armed`` false.

Time is simulation time (``time_boot_ms``). Both vehicles run at
``--speedup 10`` (their own pacing, in both passes of the suite): two
minutes of turns and a 55 s glide from 100 m take ~20 s of wall clock; the
real-time behaviour of the same clients is what test_hold.py and
test_mavsdk.py judge.
"""

from __future__ import annotations

import asyncio
import math
import re
import time

import mavsdk_support
import morphwing_client as mc
from morphwing_client import mavlink

from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync  # noqa: E402

G = 9.80665
SPEED = 25.0
LEGS = [(30.0, 30.0), (-30.0, 30.0)]  # (bank deg, duration s of sim time)
JUDGE = 20.0        # the last s of each leg judged
PITCH = 3.0
SETPOINT_HZ = 25.0
TOL_ROLL = 2.0      # deg
TOL_HEIGHT = 5.0    # m, ± over the judged window
TOL_RATE = 0.03     # relative
MAV_CMD_NAV_LAND = 21
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_LANDING = 1, 2, 4
PACING = ("--speedup", "10")


def unwrap(deg):
    out, off = [], 0.0
    for i, y in enumerate(deg):
        if i and y - deg[i - 1] > 180.0:
            off -= 360.0
        elif i and y - deg[i - 1] < -180.0:
            off += 360.0
        out.append(y + off)
    return out


def fly_legs(v, c):
    """Fly LEGS in OFFBOARD; return per leg a list of (t, roll, yaw, height)
    samples relative to the leg's start, and the texts received."""
    acks = mc.only_streams(c, {mavlink.MAVLINK_MSG_ID_ATTITUDE: 25.0, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0})
    assert all(a is not None and a.result == mavlink.MAV_RESULT_ACCEPTED for a in acks), acks
    types = ["ATTITUDE", "GLOBAL_POSITION_INT", "COMMAND_ACK", "STATUSTEXT"]
    total = sum(d for _, d in LEGS)
    legs = [[] for _ in LEGS]
    texts = []
    sim = entry = next_send = None
    height = None
    n_sent = 0
    w0 = time.monotonic()
    while time.monotonic() - w0 < (total + 5.0) / v.speedup + 30.0:
        for m in mc.recv_batch(c, types):
            kind = m.get_type()
            if kind == "COMMAND_ACK":
                if m.command == mavlink.MAV_CMD_DO_SET_MODE and entry is None:
                    assert m.result == mavlink.MAV_RESULT_ACCEPTED, f"OFFBOARD refused: {m}"
                    entry = sim
                continue
            if kind == "STATUSTEXT":
                texts.append(m.text)
                continue
            t = m.time_boot_ms * 1e-3
            sim = t if sim is None else max(sim, t)
            if kind == "GLOBAL_POSITION_INT":
                height = m.relative_alt * 1e-3
            elif entry is not None and height is not None:
                tl, k = t - entry, 0
                while k < len(LEGS) and tl >= LEGS[k][1]:
                    tl -= LEGS[k][1]
                    k += 1
                if k < len(LEGS):
                    legs[k].append((tl, math.degrees(m.roll), math.degrees(m.yaw), height))
        if sim is None:
            continue
        if entry is not None and sim - entry >= total:
            break
        if next_send is None or sim >= next_send:
            tl, k = (0.0 if entry is None else sim - entry), 0
            while k < len(LEGS) - 1 and tl >= LEGS[k][1]:
                tl -= LEGS[k][1]
                k += 1
            q = mc.quat_from_euler(math.radians(LEGS[k][0]), math.radians(PITCH), 0.0)
            mc.send_attitude_target(c, q)
            n_sent += 1
            next_send = max(sim, next_send or sim) + 1.0 / SETPOINT_HZ
            if n_sent == 5:
                mc.send_command(c, mavlink.MAV_CMD_DO_SET_MODE, mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_OFFBOARD)
    assert entry is not None, "no COMMAND_ACK for the OFFBOARD request"
    return legs, texts


def judge_leg(bank, samples, duration):
    win = [s for s in samples if s[0] >= duration - JUDGE]
    assert len(win) > 0.5 * JUDGE * 25.0, f"{len(win)} samples in the window"
    roll_err = max(abs(s[1] - bank) for s in win)
    heights = [s[3] for s in win]
    band = max(heights) - min(heights)
    yaw = unwrap([s[2] for s in win])
    rate = math.radians(yaw[-1] - yaw[0]) / (win[-1][0] - win[0][0])
    expected = G * math.tan(math.radians(bank)) / SPEED
    line = (f"bank {bank:+.0f} deg: |roll err| max {roll_err:.3f} deg, height band "
            f"{band:.2f} m, turn rate {rate:+.4f} rad/s (coordinated {expected:+.4f})")
    print(line)
    assert roll_err < TOL_ROLL, line
    assert band < 2 * TOL_HEIGHT and max(abs(h - heights[0]) for h in heights) < TOL_HEIGHT, line
    assert abs(rate - expected) < TOL_RATE * abs(expected), line


def test_pymavlink_roll_targets_are_turns_then_land(sitl, mav):
    v = sitl(*PACING)
    c = mav(v)
    legs, texts = fly_legs(v, c)
    for (bank, dur), samples in zip(LEGS, legs):
        judge_leg(bank, samples, dur)
    assert not [x for x in texts if "Depart" in x or "Crash" in x], texts
    # LAND: LANDING, then ON_GROUND and disarmed.
    ack = mc.command_long(c, MAV_CMD_NAV_LAND)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    seen, vz, landed_text = set(), [], None
    sim0 = sim = None
    w0 = time.monotonic()
    armed = True
    types = ["EXTENDED_SYS_STATE", "GLOBAL_POSITION_INT", "STATUSTEXT", "HEARTBEAT"]
    while time.monotonic() - w0 < 150.0 / v.speedup + 30.0:
        for m in mc.recv_batch(c, types):
            kind = m.get_type()
            if kind == "STATUSTEXT":
                if m.text.startswith("Landed"):
                    landed_text = m.text
                assert "Crash" not in m.text and "Depart" not in m.text, m.text
            elif kind == "HEARTBEAT":
                if m.get_srcComponent() == 1:
                    armed = bool(m.base_mode & 128)
            elif kind == "EXTENDED_SYS_STATE":
                seen.add(m.landed_state)
            else:
                t = m.time_boot_ms * 1e-3
                sim0 = t if sim0 is None else sim0
                sim = t
                if m.relative_alt > 0:
                    vz.append(m.vz * 1e-2)
        if LANDED_ON_GROUND in seen and landed_text and not armed:
            break
    assert LANDED_LANDING in seen, seen
    assert LANDED_ON_GROUND in seen, (seen, sim)
    assert not armed, "still armed after the landing"
    assert landed_text is not None, "no 'Landed' STATUSTEXT"
    sink = float(re.search(r"at ([0-9.]+) m/s sink", landed_text).group(1))
    print(f"{landed_text!r}; last airborne vz {vz[-1]:.2f} m/s; "
          f"landing took {sim - sim0:.1f} s of flight")
    assert sink < 1.0 and vz[-1] < 1.0, (landed_text, vz[-5:])


async def land_mavsdk(port: int, speedup: float):
    sdk, system = await mavsdk_support.connect(port)
    async with sdk:
        tel = TelemetryAsync(system)
        action = ActionAsync(system)

        async def first(gen, timeout, cond):
            async def go():
                async for x in gen:
                    if cond(x):
                        return x
            return await asyncio.wait_for(go(), timeout)

        assert await first(tel.subscribe_in_air(), 10, lambda x: True)
        await action.land()
        await first(tel.subscribe_landed_state(), 10, lambda s: s == LandedState.LANDING)
        await first(tel.subscribe_landed_state(), 120.0 / speedup + 20,
                    lambda s: s == LandedState.ON_GROUND)
        assert not await first(tel.subscribe_in_air(), 10, lambda x: not x)
        assert not await first(tel.subscribe_armed(), 10, lambda x: not x)


def test_mavsdk_action_land_lands(sitl):
    v = sitl(*PACING)
    asyncio.run(asyncio.wait_for(land_mavsdk(v.api_port, v.speedup), 180))
    assert v.stop() == 0
    s = v.stats[0]
    print(f"stats: landings {s['landings']}, crashes {s['crashes']}, resets {s['resets']}")
    assert (s["landings"], s["crashes"]) == (1, 0), s
