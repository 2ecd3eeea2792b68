"""What the MAVSDK-Python 4 client tests share: connecting to a vehicle."""

from __future__ import annotations

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk


async def connect(port: int):
    """A ground-station MAVSDK listening on ``port`` (the vehicle's API
    remote port) and the autopilot it finds: ``(sdk, system)``; use
    ``async with sdk:`` for its lifetime."""
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(f"udpin://0.0.0.0:{port}")
    system = await sdk.first_autopilot(timeout_s=10)
    assert system is not None, "MAVSDK found no autopilot"
    return sdk, system
