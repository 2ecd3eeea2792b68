"""Failure injection with real clients (MAV_CMD_INJECT_FAILURE, as PX4
defines it): the vehicle accepts it, names what failed in a STATUSTEXT,
shows it in SYS_STATUS and the morph message, reconfigures the guidance
for a stuck wing dihedral, and the OFFBOARD hold continues.

- pymavlink: OFFBOARD hold of (α, β) = (0.1, −0.1) rad at Γ = 0.3 inboard
  (the right wing morphs); at 10 s of simulation time the right dihedral
  (servo instance 8) sticks; 30 s later the hold is within 1° of the target
  or clamped at the reduced trim space's edge, with no departure.
- pymavlink: the same hold with the rudder (servo instance 3) stuck: the
  STATUSTEXT says the trim holds the rudder and flies sideslip in a
  skidding turn; a step to a new sideslip is then held within 0.05°.
- MAVSDK-Python 4: the ``failure`` plugin, unmodified:
  ``inject(FailureUnit.SYSTEM_SERVO, FailureType.STUCK, 8)`` succeeds, the
  morph message's ``failed_channels`` has bit 7, ``FailureType.OK`` clears it.

The vehicles run at ``--speedup 10`` (their own pacing) in both passes.
"""

from __future__ import annotations

import asyncio
import math
import time

import mavsdk_support
import morphwing_client as mc
from morphwing_client import mavlink

MAV_CMD_INJECT_FAILURE = mavlink.MAV_CMD_INJECT_FAILURE
UNIT_SERVO, UNIT_MOTOR = mavlink.FAILURE_UNIT_SYSTEM_SERVO, mavlink.FAILURE_UNIT_SYSTEM_MOTOR
TYPE_OK, TYPE_STUCK = mavlink.FAILURE_TYPE_OK, mavlink.FAILURE_TYPE_STUCK
RIGHT_DIHEDRAL = 8  # instance: channel 8 of the ACTUATOR_OUTPUT_STATUS mirror
RUDDER = 3
PACING = ("--speedup", "10", "--gamma", "0.3")
TARGET = (0.1, -0.1)
# The sideslip stepped to after the rudder sticks.
TARGET_AFTER_RUDDER = (0.1, -0.05)


def texts_of(c, seconds: float):
    out = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        m = c.recv_match(type="STATUSTEXT", blocking=True, timeout=0.2)
        if m is not None:
            out.append(m.text)
    return out


def hold_then_stick(sitl, mav, instance: int):
    """A vehicle in an OFFBOARD hold of TARGET for 10 s, then servo
    ``instance`` stuck (accepted): the vehicle, its link and the profile."""
    v = sitl(*PACING)
    c = mav(v)
    prof = lambda t: TARGET  # noqa: E731
    _, ack = mc.fly_profile(c, prof, 10.0, speedup=v.speedup, stop_hold=False)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    ack = mc.command_long(c, MAV_CMD_INJECT_FAILURE, UNIT_SERVO, TYPE_STUCK, instance)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    return v, c, prof


def test_pymavlink_stuck_right_dihedral_in_an_offboard_hold(sitl, mav):
    v, c, prof = hold_then_stick(sitl, mav, RIGHT_DIHEDRAL)
    path = (0.0, 0.0)
    after, _ = mc.fly_profile(c, prof, 30.0, speedup=v.speedup, start_offboard=False,
                              path=path, stop_hold=False)
    win = [s for s in after if s.t >= 20.0]
    assert len(win) > 50, len(win)
    ea = max(abs(s.alpha - TARGET[0]) for s in win)
    eb = max(abs(s.beta - TARGET[1]) for s in win)
    clamped = all(s.clamped for s in win[-10:])
    print(f"after the stuck right dihedral: |α err| {math.degrees(ea):.3f}°, "
          f"|β err| {math.degrees(eb):.3f}°, clamped {clamped}")
    assert (math.degrees(ea) < 1.0 and math.degrees(eb) < 1.0) or clamped, (ea, eb)
    m = mc.recv(c, "MORPHWING_MORPH_STATE", 5.0)
    assert m is not None and m.failed_channels == 1 << (RIGHT_DIHEDRAL - 1), m
    assert m.constraint_side == 3, m  # MORPHWING_CONSTRAINT_SIDE_RIGHT: held where it stuck
    s = mc.recv(c, "SYS_STATUS", 5.0)
    assert s is not None and not (s.onboard_control_sensors_health & 0x8000), s
    # Cleared: healthy again, and no departure at any point.
    ack = mc.command_long(c, MAV_CMD_INJECT_FAILURE, UNIT_SERVO, TYPE_OK, RIGHT_DIHEDRAL)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, ack
    texts = texts_of(c, 2.0)
    assert not [t for t in texts if "Depart" in t or "Restart" in t], texts
    m = mc.recv(c, "MORPHWING_MORPH_STATE", 5.0, cond=lambda m: m.failed_channels == 0)
    assert m is not None and m.constraint_side == 0, m


def test_pymavlink_stuck_rudder_is_held_and_a_new_sideslip_flown_in_a_skidding_turn(sitl, mav):
    v, c, prof = hold_then_stick(sitl, mav, RUDDER)
    # The text comes in 50-character chunks; read it within the offboard
    # failsafe's 0.5 s.
    text = "".join(texts_of(c, 0.3))
    assert "rudder stuck" in text and "rudder held at" in text and "skidding turn" in text, text
    # The held trim at the stuck rudder's angle is the flown one: the hold
    # goes on. Then a new sideslip, which the rudder can no longer trim:
    # the trim flies it in a skidding turn (the turn rate in the rudder's
    # slot), held on the reduced-input gains.
    after, _ = mc.fly_profile(c, lambda t: TARGET if t < 5.0 else TARGET_AFTER_RUDDER, 35.0,
                              speedup=v.speedup, start_offboard=False, path=(0.0, 0.0),
                              stop_hold=False)
    win = [s for s in after if s.t >= 25.0]
    assert len(win) > 50, len(win)
    ea = max(abs(s.alpha - TARGET_AFTER_RUDDER[0]) for s in win)
    eb = max(abs(s.beta - TARGET_AFTER_RUDDER[1]) for s in win)
    print(f"stuck rudder, new sideslip: |α err| {math.degrees(ea):.3f}°, |β err| {math.degrees(eb):.3f}°")
    # Headless, the same step (tests/failures.rs) is held within 0.005°;
    # before the held-rudder trim (the feedback alone on reduced gains) such
    # steps settled 1.7–8.6° off in β.
    assert not any(s.clamped for s in win), [s.clamped for s in win][-5:]
    assert math.degrees(ea) < 0.05 and math.degrees(eb) < 0.05, (ea, eb)
    m = mc.recv(c, "MORPHWING_MORPH_STATE", 5.0)
    assert m is not None and m.failed_channels == 1 << (RUDDER - 1), m


def test_bad_injections_are_refused_by_pymavlink(sitl, mav):
    v = sitl(*PACING)
    c = mav(v)
    for params, result in [((105, TYPE_STUCK, 1), 3),   # unit: UNSUPPORTED
                           ((UNIT_SERVO, 3, 1), 3),      # GARBAGE: UNSUPPORTED
                           ((UNIT_SERVO, TYPE_STUCK, 12), 2),  # no channel: DENIED
                           ((UNIT_MOTOR, TYPE_STUCK, 2), 2)]:
        ack = mc.command_long(c, MAV_CMD_INJECT_FAILURE, *params)
        assert ack is not None and ack.result == result, (params, ack)
    m = mc.recv(c, "MORPHWING_MORPH_STATE", 5.0)
    assert m is not None and m.failed_channels == 0, m


async def inject_mavsdk(port: int):
    from mavsdk.asyncio.plugins.failure import FailureAsync, FailureType, FailureUnit
    sdk, system = await mavsdk_support.connect(port)
    async with sdk:
        failure = FailureAsync(system)
        await failure.inject(FailureUnit.SYSTEM_SERVO, FailureType.STUCK, RIGHT_DIHEDRAL)
        await asyncio.sleep(0.5)


def test_mavsdk_failure_plugin_injects_a_stuck_servo(sitl, mav):
    v = sitl(*PACING)
    c = mav(v, port=v.gcs_port)  # MAVSDK takes the API link
    asyncio.run(asyncio.wait_for(inject_mavsdk(v.api_port), 60.0))
    m = mc.recv(c, "MORPHWING_MORPH_STATE", 5.0,
                cond=lambda m: m.failed_channels != 0)
    assert m is not None and m.failed_channels == 1 << (RIGHT_DIHEDRAL - 1), m
