#!/usr/bin/env python3
"""Fly an NPAS multiaxis scroll with MAVSDK-Python 4.x (offboard.set_attitude).

    cargo run --release -- serve        # in another terminal
    .venv/bin/python scripts/npas_scroll_mavsdk.py

The targets are relative to the flight path the vehicle freezes at
OFFBOARD entry (north and level only at start: HOLD is an open-loop level
trim that drifts into a slow spiral after a maneuver), read from MAVSDK's
velocity_ned just before; on a north, level path with zero roll they are
pitch = alpha, yaw = -beta. MAVSDK streams the last set_attitude
at 20 Hz; we update it at 20 Hz. The achieved (alpha, beta) are decoded from
MORPHWING_MORPH_STATE via MavlinkDirect.load_custom_xml (standalone XML).
Thrust is ignored by the vehicle's trim guidance.
"""
import argparse
import asyncio
import json
import math
import sys
import time
from pathlib import Path

import morphwing_client as mc  # noqa: E402

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402


def attitude(alpha, beta, path):
    """MAVSDK's Attitude (deg) for the trim target (alpha, beta), zero roll,
    relative to the flight path (heading, climb)."""
    r, p, y = mc.euler_from_quat(mc.target_quaternion(alpha, beta, 0.0, *path))
    return Attitude(math.degrees(r), math.degrees(p), math.degrees(y), 0.5)


def quiet_mavsdk_log(level: str) -> None:
    """Route MAVSDK's own log (its C++ core prints coloured lines on this
    process's stdout, which cut into the script's output) through Python:
    uncoloured, on stderr, at ``level`` and above."""
    from mavsdk.logging import LogLevel, log_subscribe
    least = LogLevel[level.upper()]

    def handler(lvl, message, file, line):
        if lvl >= least:
            print(f"mavsdk {lvl.name.lower()}: {message}", file=sys.stderr, flush=True)
        return True  # no default (coloured stdout) line

    log_subscribe(handler)


async def fly(a):
    quiet_mavsdk_log(a.mavsdk_log)
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(a.url)
    system = await sdk.first_autopilot(timeout_s=15)
    if system is None:
        sys.exit("no autopilot found")
    async with sdk:
        off, direct = OffboardAsync(system), MavlinkDirectAsync(system)
        await direct.load_custom_xml(mc.standalone_dialect_xml(a.binary))
        latest = {}

        async def morph():
            async for m in direct.subscribe_message("MORPHWING_MORPH_STATE"):
                latest.update(json.loads(m.fields_json))
        task = asyncio.create_task(morph())
        async for vel in TelemetryAsync(system).subscribe_velocity_ned():
            break
        path = mc.path_of_velocity(vel.north_m_s, vel.east_m_s, vel.down_m_s)
        print(f"flight path: heading {path[0]:+.3f} rad, climb {path[1]:+.3f} rad")
        await off.set_attitude(attitude(0.0, 0.0, path))
        await off.start()
        t0, last, errs = time.monotonic(), -1.0, []
        while (t := time.monotonic() - t0) < a.duration:
            al, be = mc.scroll_target(t, a.alpha, a.beta, a.period, a.ramp)
            await off.set_attitude(attitude(al, be, path))
            if latest and t > 1.0:
                errs.append((latest["alpha"] - latest["target_alpha"],
                             latest["beta"] - latest["target_beta"]))
            if latest and t - last >= 1.0:
                last = t
                print(f"t={t:5.1f}s target a={latest['target_alpha']:+.3f} b={latest['target_beta']:+.3f}"
                      f" achieved a={latest['alpha']:+.3f} b={latest['beta']:+.3f}")
            await asyncio.sleep(0.05)
        await off.stop()
        task.cancel()
        if errs:
            print(f"tracking error max (rad): alpha {max(abs(e[0]) for e in errs):.4f},"
                  f" beta {max(abs(e[1]) for e in errs):.4f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=mc.HelpFormatter)
    ap.add_argument("--url", default="udpin://0.0.0.0:14540", help="MAVSDK connection URL")
    ap.add_argument("--binary", type=Path, help="morphwing binary (for the dialect XML)")
    ap.add_argument("--alpha", type=float, default=0.1, help="alpha amplitude, rad")
    ap.add_argument("--beta", type=float, default=0.2, help="beta amplitude, rad")
    ap.add_argument("--period", type=float, default=15.0, help="scroll period, s")
    ap.add_argument("--ramp", type=float, default=3.0, help="ramp-in time, s")
    ap.add_argument("--duration", type=float, default=20.0, help="flight time (simulation), s")
    ap.add_argument("--mavsdk-log", choices=["debug", "info", "warn", "error"], default="warn",
                    help="least level of MAVSDK's own log to show (on stderr)")
    asyncio.run(fly(ap.parse_args()))


if __name__ == "__main__":
    main()
