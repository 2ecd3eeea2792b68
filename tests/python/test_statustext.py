"""STATUSTEXTs longer than 50 bytes arrive whole (MAVLink 2 chunks): the
refusal of OFFBOARD without setpoints is 59 characters. pymavlink shows
the chunks, which morphwing_client.recv_statustext joins by id/chunk_seq;
MAVSDK-Python 4 joins them itself (its status_text subscription). The
request goes over the GCS link, MAVSDK listens on the API link (every link
gets every STATUSTEXT)."""

from __future__ import annotations

import asyncio

import mavsdk_support
import morphwing_client as mc
from morphwing_client import mavlink

from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402

REFUSAL = "Offboard refused: no attitude setpoints (stream them first)"


def test_pymavlink_joins_the_chunks_of_a_long_statustext(sitl, mav):
    v = sitl()
    c = mav(v)
    ack = mc.set_mode(c, mc.PX4_MAIN_OFFBOARD)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_DENIED, ack  # DENIED
    text = mc.recv_statustext(c, 3.0, cond=lambda t: t.startswith("Offboard"))
    assert text == REFUSAL, text


async def mavsdk_sees(port: int, gcs_port: int) -> str:
    sdk, system = await mavsdk_support.connect(port)
    async with sdk:
        tel = TelemetryAsync(system)
        got = asyncio.get_running_loop().create_future()

        async def watch():
            async for st in tel.subscribe_status_text():
                if st.text.startswith("Offboard") and not got.done():
                    got.set_result(st.text)
        task = asyncio.ensure_future(watch())
        await asyncio.sleep(0.5)
        c = mc.connect(f"udpin:127.0.0.1:{gcs_port}")
        mc.wait_heartbeat(c)
        mc.send_command(c, mavlink.MAV_CMD_DO_SET_MODE, mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_OFFBOARD)
        try:
            return await asyncio.wait_for(got, 10)
        finally:
            task.cancel()


def test_mavsdk_shows_a_long_statustext_whole(sitl):
    v = sitl()
    text = asyncio.run(asyncio.wait_for(mavsdk_sees(v.api_port, v.gcs_port), 30))
    assert text == REFUSAL, text
