#!/usr/bin/env python3
"""The call sequence of MAVSDK-Python's ``examples/offboard_attitude.py``
(MAVSDK-Python 3.x, the gRPC API with the bundled mavsdk_server), run
against `morphwing serve` by tests/python/test_mavsdk3.py in its own venv
(.venv-mavsdk3, scripts/requirements-mavsdk3.txt).

Written here from the example's documented steps, in the same order and
with the same calls and values; the only change is the port (an argument,
default the example's 14540). The steps: wait for the connection and for a
global position and home, arm, an initial setpoint, offboard.start, then
Attitude(0, 0, 0, 0.7), (30, 0, 0, 0.6), (-30, 0, 0, 0.6), (0, 0, 0, 0.6)
for 2 s each, offboard.stop, action.land. Exit status 0 when every call
returned without error.

    .venv-mavsdk3/bin/python tests/python/mavsdk3/offboard_attitude_sequence.py [PORT]
"""

import asyncio
import sys

from mavsdk import System
from mavsdk.offboard import Attitude, OffboardError


async def run(port: int) -> int:
    drone = System()
    await drone.connect(system_address=f"udp://:{port}")

    print("Waiting for drone to connect...")
    async for state in drone.core.connection_state():
        if state.is_connected:
            print("-- Connected to drone!")
            break

    print("Waiting for drone to have a global position estimate...")
    async for health in drone.telemetry.health():
        if health.is_global_position_ok and health.is_home_position_ok:
            print("-- Global position estimate OK")
            break

    print("-- Arming")
    await drone.action.arm()

    print("-- Setting initial setpoint")
    await drone.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0))

    print("-- Starting offboard")
    try:
        await drone.offboard.start()
    except OffboardError as error:
        print(f"Starting offboard mode failed with error code: {error._result.result}")
        print("-- Disarming")
        await drone.action.disarm()
        return 1

    for text, att in (("Go up at 70% thrust", Attitude(0.0, 0.0, 0.0, 0.7)),
                      ("Roll 30 at 60% thrust", Attitude(30.0, 0.0, 0.0, 0.6)),
                      ("Roll -30 at 60% thrust", Attitude(-30.0, 0.0, 0.0, 0.6)),
                      ("Hover at 60% thrust", Attitude(0.0, 0.0, 0.0, 0.6))):
        print(f"-- {text}")
        await drone.offboard.set_attitude(att)
        await asyncio.sleep(2)

    print("-- Stopping offboard")
    try:
        await drone.offboard.stop()
    except OffboardError as error:
        print(f"Stopping offboard mode failed with error code: {error._result.result}")
        return 1

    await drone.action.land()
    print("-- Land accepted")
    return 0


if __name__ == "__main__":
    sys.exit(asyncio.run(run(int(sys.argv[1]) if len(sys.argv) > 1 else 14540)))
