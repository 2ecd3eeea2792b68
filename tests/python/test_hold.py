"""Closed-loop attitude holds at the default Γ = 0 with real clients: the
vehicle (LQR feedback around the trim feed-forward, MW_FB_ENABLE = 1 by
default) must hold an OFFBOARD attitude target within 1° in pitch and
heading and 2° in roll, for 20 s of flight after 10 s to settle.

Each target is flown by a fresh vehicle, which starts in level trim heading
north at 25 m/s in HOLD: the targets are absolute (heading relative to that
initial north heading), as SET_ATTITUDE_TARGET's quaternion and MAVSDK's
``Attitude(roll_deg, pitch_deg, yaw_deg, thrust)`` mean them; the vehicle
takes them relative to the flight path it freezes at OFFBOARD entry, north
and level here, so that the trim target is α = pitch, β = -heading.

Time is simulation time (``time_boot_ms`` of the telemetry, as
morphwing_client.fly_profile and the MAVSDK offboard test keep it), so the
same tests judge the same flight in real time and under
MORPHWING_TEST_SPEEDUP=50. In real time the three targets fly at once on
three vehicles (~35 s of wall clock per client instead of ~100 s); at
speed-up one after the other (each is then under a second of wall clock,
and three clients parsing 50× telemetry at once on this 2-core machine
would only fall behind the vehicles).

pytest-asyncio is not installed: the MAVSDK test runs its coroutine with
asyncio.run under an overall asyncio.wait_for timeout, as test_mavsdk.py.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import mavsdk_support
import morphwing_client as mc
from morphwing_client import mavlink

from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync  # noqa: E402

# (pitch, heading) in degrees, roll 0.
TARGETS = [(12.0, -8.0), (8.0, 6.0), (-5.0, 10.0)]
SETTLE = 10.0   # s of simulation time after OFFBOARD entry
WINDOW = 20.0   # s of simulation time judged after the settling
TOL_PITCH = 1.0  # deg
TOL_YAW = 1.0
TOL_ROLL = 2.0
SETPOINT_HZ = 25.0  # pymavlink's setpoint stream, Hz of simulation time
ATTITUDE_HZ = 50.0  # ATTITUDE stream (its default rate), simulation time
MORPH_HZ = 10.0     # morph state (pymavlink), for the time-series summary
# The factor conftest gives every vehicle (1: real time).
SPEEDUP = float(os.environ.get("MORPHWING_TEST_SPEEDUP") or 1)


def wrap_deg(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0


def is_departure(text: str) -> bool:
    """A STATUSTEXT announcing a departure, a diverged integration or the
    restart in level trim that follows (README "Flying it")."""
    return any(w in text for w in ("Depart", "iverge", "Restart"))


def expected_trim_target(h: "Hold"):
    """(alpha, beta) in rad that the vehicle must decode from the absolute
    target: its 3-2-1 angles (roll, alpha, -beta) relative to the flight
    path measured just before OFFBOARD (README "Flying it")."""
    heading, climb = (math.radians(x) for x in h.path)
    qp = mc.quat_from_euler(0.0, climb, heading)
    qp_inv = [qp[0], -qp[1], -qp[2], -qp[3]]
    q = mc.quat_from_euler(*(math.radians(x) for x in (h.roll, h.pitch, h.yaw)))
    _, alpha, mbeta = mc.euler_from_quat(mc.quat_mul(qp_inv, q))
    return alpha, -mbeta


def _fmt(x):
    if x is None:
        return "None"
    if isinstance(x, tuple):
        return "(" + ", ".join(f"{v:+.4f}" for v in x) + ")"
    return f"{x:.3f}"


@dataclass
class Hold:
    """One attitude hold: what was asked, what the vehicle did."""
    pitch: float   # target, deg
    yaw: float
    roll: float = 0.0
    client: str = ""
    stats: dict | None = None
    entry: float | None = None   # simulation time of OFFBOARD entry, s
    initial: tuple | None = None  # (roll, pitch, yaw) deg before entry
    path: tuple | None = None     # flight path (heading, climb) deg before entry
    # (t since entry in s of simulation time, roll, pitch, yaw in deg)
    att: list = field(default_factory=list)
    # (t since entry, alpha, beta, target_alpha, target_beta, clamped,
    #  feedback state) from MORPHWING_MORPH_STATE
    morph: list = field(default_factory=list)
    wall: float = 0.0
    notes: list = field(default_factory=list)
    # (t since entry, text) of the STATUSTEXTs announcing a departure
    departures: list = field(default_factory=list)

    def window(self):
        return [s for s in self.att if SETTLE <= s[0] <= SETTLE + WINDOW]

    def errors(self, samples=None):
        """(|pitch err| max, |yaw err| max, |roll| max, n) over the
        samples (default: the judged window), deg."""
        sel = self.window() if samples is None else samples
        if not sel:
            return (math.inf, math.inf, math.inf, 0)
        return (max(abs(s[2] - self.pitch) for s in sel),
                max(abs(wrap_deg(s[3] - self.yaw)) for s in sel),
                max(abs(s[1] - self.roll) for s in sel),
                len(sel))

    def worst(self) -> str:
        ep, ey, er, n = self.errors()
        return (f"{self.client} target pitch {self.pitch:+.1f} yaw {self.yaw:+.1f} roll "
                f"{self.roll:+.1f} deg: worst |pitch err| {ep:.2e}, |yaw err| {ey:.2e}, "
                f"|roll| {er:.2e} deg over {n} samples, {SETTLE:g}-{SETTLE + WINDOW:g} s "
                f"after entry (wall {self.wall:.1f} s)")

    def summary(self, step: float = 2.0) -> str:
        """The time series in bins of ``step`` s of simulation time: mean
        and worst errors, and the morph state's achieved/target α, β."""
        lines = [self.worst(),
                 f"  initial attitude (roll, pitch, yaw) {self.initial} deg, flight path "
                 f"(heading, climb) {_fmt(self.path)} deg before entry, entry at "
                 f"{_fmt(self.entry)} s of simulation time"]
        lines += [f"  note: {n}" for n in self.notes]
        lines += [f"  departure {t:+.2f} s after entry: {x}" for t, x in self.departures]
        lines.append("   t[s]     n  pitch_err mean/max   yaw_err mean/max   roll mean/max"
                     "   | alpha  beta (target) deg  clamped fb")
        t_end = max((s[0] for s in self.att), default=0.0)
        t = math.floor(min((s[0] for s in self.att), default=0.0) / step) * step
        while t <= t_end:
            b = [s for s in self.att if t <= s[0] < t + step]
            m = [x for x in self.morph if t <= x[0] < t + step]
            if b:
                ep = [s[2] - self.pitch for s in b]
                ey = [wrap_deg(s[3] - self.yaw) for s in b]
                er = [s[1] - self.roll for s in b]
                mx = lambda xs: max(xs, key=abs)
                line = (f"  {t:5.1f} {len(b):5d}  {sum(ep)/len(ep):+7.3f}/{mx(ep):+7.3f}"
                        f"    {sum(ey)/len(ey):+7.3f}/{mx(ey):+7.3f}"
                        f"   {sum(er)/len(er):+6.2f}/{mx(er):+6.2f}")
                if m:
                    x = m[-1]
                    line += (f"   | {math.degrees(x[1]):+6.2f} {math.degrees(x[2]):+6.2f} "
                             f"({math.degrees(x[3]):+6.2f} {math.degrees(x[4]):+6.2f})"
                             f"  {x[5]} {x[6]}")
                lines.append(line)
            t += step
        return "\n".join(lines)


def fly_all(sitl, fly):
    """``fly(vehicle, hold)`` for every target on a fresh vehicle: in real
    time all at once (threads), at speed-up one after the other, each
    vehicle started just before its flight (an idle vehicle at 50x costs a
    quarter of a core); then the vehicles are stopped, their stats noted
    and every hold's time series printed."""
    holds = [Hold(p, y) for p, y in TARGETS]
    if SPEEDUP == 1:
        vs = [sitl() for _ in TARGETS]
        with ThreadPoolExecutor(max_workers=len(TARGETS)) as ex:
            for f in [ex.submit(fly, v, h) for v, h in zip(vs, holds)]:
                f.result()
    else:
        vs = []
        for h in holds:
            vs.append(sitl())
            fly(vs[-1], h)
            assert vs[-1].stop() == 0
    for h, v in zip(holds, vs):
        assert v.stop() == 0
        s = h.stats = v.stats[0]
        h.notes.append(f"stats: failsafes {s['failsafes']}, resets {s['resets']}, "
                       f"setpoints {s['setpoints']}, speedup {s['speedup']:.1f}")
    for h in holds:
        print(h.summary())
    return holds


def check_decoded(h: "Hold"):
    """The vehicle flew the target the client meant all along the hold:
    every morph state after the entry reports the trim target decoded from
    the absolute attitude, so it neither failed safe into HOLD nor departed
    and restarted in level trim (HOLD) before the end of the window; no
    departure was announced then either, and the vehicle never failed safe.
    (Its reset count is not judged: the vehicle flies on in HOLD after the
    window until it is stopped, which at 50x is up to ~50 s of flight while
    MAVSDK waits for the HOLD heartbeat, and what HOLD does after a
    maneuver is not this test's subject; it is printed with the stats.)"""
    alpha, beta = expected_trim_target(h)
    # (From 0.1 s on: the entry's own tick may report the old target.)
    sel = [x for x in h.morph if x[0] >= 0.1]
    assert len(sel) >= 0.5 * (SETTLE + WINDOW) * MORPH_HZ, h.summary()
    for x in sel:
        assert abs(x[3] - alpha) < 2e-3 and abs(x[4] - beta) < 2e-3, \
            (x, (alpha, beta), h.summary())
    early = [d for d in h.departures if d[0] <= SETTLE + WINDOW]
    assert not early, (early, h.summary())
    assert h.stats["failsafes"] == 0, (h.worst(), h.stats)


def check(holds):
    """Print every hold's worst errors, then assert them all (the
    message carries the time series of each failed hold)."""
    for h in holds:
        print(h.worst())
    bad = []
    for h in holds:
        ep, ey, er, n = h.errors()
        # 20 s of a 50 Hz stream (MAVSDK at 25 Hz): 1 000 / 500 samples;
        # a stream much thinner than that is a broken measurement.
        if n < 0.5 * WINDOW * min(ATTITUDE_HZ, 25.0) or ep >= TOL_PITCH or ey >= TOL_YAW \
                or er >= TOL_ROLL:
            bad.append(h.summary())
    assert not bad, "\n\n".join(bad)


def hold_pymavlink(v, c, h: Hold) -> Hold:
    """Stream the target at SETPOINT_HZ of simulation time, enter OFFBOARD
    after 5 setpoints, record ATTITUDE and the morph state for SETTLE +
    WINDOW s of simulation time after the entry (the simulation time of the
    telemetry received before its COMMAND_ACK), then back to HOLD."""
    h.client = "pymavlink"
    w0 = time.monotonic()
    acks = mc.only_streams(c, {mavlink.MAVLINK_MSG_ID_ATTITUDE: ATTITUDE_HZ, mc.MORPH_STATE_ID: MORPH_HZ})
    assert all(a is not None and a.result == mavlink.MAV_RESULT_ACCEPTED for a in acks), acks
    path = mc.flight_path(c)
    assert path is not None, "no LOCAL_POSITION_NED"
    h.path = tuple(math.degrees(x) for x in path)
    q = mc.quat_from_euler(*(math.radians(x) for x in (h.roll, h.pitch, h.yaw)))
    types = ["ATTITUDE", "MORPHWING_MORPH_STATE", "COMMAND_ACK", "STATUSTEXT"]
    total = SETTLE + WINDOW
    wall_limit = (total + 2.0) / v.speedup + 20.0
    sim = None           # newest simulation time, s
    next_send = None
    n_sent = 0
    ack = None
    while time.monotonic() - w0 < wall_limit:
        # Everything already received first (as fly_profile): the clock is
        # then the newest simulation time, not a backlog's.
        batch = mc.recv_batch(c, types)
        if not batch:
            continue
        for m in batch:
            kind = m.get_type()
            if kind == "COMMAND_ACK":
                if m.command == mavlink.MAV_CMD_DO_SET_MODE and ack is None:
                    ack = m
                    assert m.result == mavlink.MAV_RESULT_ACCEPTED, f"OFFBOARD refused: {m}"
                    h.entry = sim
                continue
            if kind == "STATUSTEXT":
                if is_departure(m.text) and sim is not None:
                    h.departures.append((sim - (h.entry if h.entry is not None else sim),
                                         m.text))
                continue
            t = m.time_boot_ms * 1e-3
            sim = t if sim is None else max(sim, t)
            if kind == "ATTITUDE":
                r, p, y = (math.degrees(x) for x in (m.roll, m.pitch, m.yaw))
                if h.entry is None:
                    h.initial = (round(r, 4), round(p, 4), round(y, 4))
                else:
                    h.att.append((t - h.entry, r, p, y))
            elif h.entry is not None and t >= h.entry:
                h.morph.append((t - h.entry, m.alpha, m.beta, m.target_alpha,
                                m.target_beta, m.clamped, getattr(m, "feedback", None)))
        if sim is None:
            continue
        if h.entry is not None and sim - h.entry >= total:
            break
        if next_send is None or sim >= next_send:
            mc.send_attitude_target(c, q)
            n_sent += 1
            next_send = (sim if next_send is None else next_send) + 1.0 / SETPOINT_HZ
            if next_send <= sim:  # fell behind (a telemetry gap): no burst
                next_send = sim + 1.0 / SETPOINT_HZ
            if n_sent == 5:
                mc.send_command(c, mavlink.MAV_CMD_DO_SET_MODE, mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_OFFBOARD)
    h.wall = time.monotonic() - w0
    assert ack is not None, "no COMMAND_ACK for the OFFBOARD request"
    h.notes.append(f"{n_sent} setpoints sent")
    back = mc.set_mode(c, mc.PX4_MAIN_AUTO, mc.PX4_SUB_LOITER)
    assert back is not None and back.result == mavlink.MAV_RESULT_ACCEPTED, back
    return h


def test_pymavlink_attitude_holds(sitl, mav):
    holds = fly_all(sitl, lambda v, h: hold_pymavlink(v, mav(v), h))
    check(holds)
    for h in holds:
        check_decoded(h)


# --------------------------------------------------------------------------
# MAVSDK
# --------------------------------------------------------------------------

def run(coro, timeout: float):
    return asyncio.run(asyncio.wait_for(coro, timeout))


async def hold_mavsdk(port: int, h: Hold, speedup: float, xml: str) -> Hold:
    """offboard.set_attitude (MAVSDK streams it at 20 Hz of wall clock),
    offboard.start, then telemetry.attitude_euler (its ``timestamp_us`` is
    the vehicle's ``time_boot_ms``) for SETTLE + WINDOW s of simulation time
    after the entry, then offboard.stop. The entry is the first morph state
    (MavlinkDirect, as test_mavsdk.py) that reports the new target: the
    telemetry MAVSDK queues for Python can lag the vehicle by seconds of
    flight at 50x, so the newest sample when offboard.start returns is not
    the vehicle's time of the switch."""
    h.client = "mavsdk"
    w0 = time.monotonic()
    sdk, system = await mavsdk_support.connect(port)
    async with sdk:
        tel = TelemetryAsync(system)
        offboard = OffboardAsync(system)
        direct = MavlinkDirectAsync(system)
        await direct.load_custom_xml(xml)
        await tel.set_rate_attitude_euler(25.0)

        async def first(gen, timeout=5.0, cond=lambda x: True):
            async def go():
                async for x in gen:
                    if cond(x):
                        return x
            return await asyncio.wait_for(go(), timeout)

        assert await first(tel.subscribe_flight_mode()) == FlightMode.HOLD
        vel = await first(tel.subscribe_velocity_ned())
        h.path = tuple(math.degrees(x) for x in
                       mc.path_of_velocity(vel.north_m_s, vel.east_m_s, vel.down_m_s))
        att = []    # (timestamp s, roll, pitch, yaw) deg
        morph = []  # (time s, alpha, beta, target_alpha, target_beta, clamped, feedback)

        async def record_att():
            async for a in tel.subscribe_attitude_euler():
                att.append((a.timestamp_us * 1e-6, a.roll_deg, a.pitch_deg, a.yaw_deg))

        async def record_morph():
            async for m in direct.subscribe_message("MORPHWING_MORPH_STATE"):
                f = json.loads(m.fields_json)
                morph.append((f["time_boot_ms"] * 1e-3, f["alpha"], f["beta"],
                              f["target_alpha"], f["target_beta"], f["clamped"],
                              f.get("feedback")))
        departures = []  # (simulation time of the newest attitude, text)

        async def record_text():
            async for st in tel.subscribe_status_text():
                if is_departure(st.text):
                    departures.append((att[-1][0] if att else 0.0, st.text))
        recorders = [asyncio.ensure_future(record_att()),
                     asyncio.ensure_future(record_morph()),
                     asyncio.ensure_future(record_text())]

        def entry():
            # The first morph state whose target differs from HOLD's (every
            # target here is >= 5 deg from it in alpha or beta).
            if not morph:
                return None
            a0, b0 = morph[0][3], morph[0][4]
            return next((x[0] for x in morph
                         if abs(x[3] - a0) > 0.02 or abs(x[4] - b0) > 0.02), None)
        try:
            while not att or not morph:
                await asyncio.sleep(0.01)
            await offboard.set_attitude(Attitude(h.roll, h.pitch, h.yaw, 0.5))
            await offboard.start()
            h.initial = tuple(round(x, 4) for x in att[-1][1:])
            # The mode shows with the next (1 Hz wall-clock) heartbeat: at
            # 50x that can be 50 s of flight later, which the log records.
            assert await first(tel.subscribe_flight_mode(), 5,
                               cond=lambda m: m == FlightMode.OFFBOARD)
            total = SETTLE + WINDOW
            deadline = time.monotonic() + (total + 2.0) / speedup + 20.0
            while time.monotonic() < deadline:
                t0 = entry()
                if t0 is not None and att and att[-1][0] - t0 >= total \
                        and morph[-1][0] - t0 >= total:
                    break
                await asyncio.sleep(0.05 if speedup == 1 else 0.005)
            assert await offboard.is_active()
        finally:
            for r in recorders:
                r.cancel()
        h.entry = entry()
        assert h.entry is not None, "the vehicle never reported the offboard target"
        h.att = [(t - h.entry, r, p, y) for t, r, p, y in att if t >= h.entry]
        h.morph = [(x[0] - h.entry,) + x[1:] for x in morph if x[0] >= h.entry]
        h.departures = [(t - h.entry, x) for t, x in departures]
        await offboard.stop()
        assert await first(tel.subscribe_flight_mode(), 5,
                           cond=lambda m: m == FlightMode.HOLD)
    h.wall = time.monotonic() - w0
    return h


def test_mavsdk_attitude_holds(sitl, binary):
    xml = mc.standalone_dialect_xml(binary)
    holds = fly_all(sitl, lambda v, h: run(hold_mavsdk(v.api_port, h, v.speedup, xml), 90))
    check(holds)
    for h in holds:
        check_decoded(h)
