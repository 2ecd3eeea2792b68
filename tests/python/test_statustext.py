"""STATUSTEXTs longer than 50 bytes arrive whole (MAVLink 2 chunks): the
refusal of OFFBOARD without setpoints is 59 characters. pymavlink shows
the chunks, which morphwing_client.recv_statustext joins by id/chunk_seq;
MAVSDK-Python 4 joins them itself (its status_text subscription). The
request goes over the GCS link, MAVSDK listens on the API link (every link
gets every STATUSTEXT)."""

from __future__ import annotations

import asyncio
import subprocess
import sys
import time
from pathlib import Path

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


# Every refusal a client can trigger while flying (armed, HOLD, real time or
# paced), in the order triggered below, as the vehicle words it: each longer
# than one 50-byte chunk.
REFUSALS = [
    REFUSAL,
    "Mode 5/0 not available: use OFFBOARD (6), HOLD (4/3), TAKEOFF (4/2) or LAND (4/6)",
    "Disarm refused: in flight (force with param2 21196)",
    "MORPHWING_STEP refused: not in lockstep (serve --lockstep)",
    "Body-rate targets refused: send an attitude (type_mask 7)",
    "Attitude target refused: |q| = 2.000 not a unit quaternion",
]


def trigger_refusals(c) -> None:
    """Send what the vehicle refuses, without waiting for the ACKs (a wait
    would read past the STATUSTEXTs this test wants)."""
    mc.send_command(c, mavlink.MAV_CMD_DO_SET_MODE, mc.BASE_MODE_CUSTOM, mc.PX4_MAIN_OFFBOARD)
    time.sleep(0.2)
    mc.send_command(c, mavlink.MAV_CMD_DO_SET_MODE, mc.BASE_MODE_CUSTOM, 5, 0)
    time.sleep(0.2)
    mc.send_command(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    time.sleep(0.2)
    mc.send_command(c, mc.MAV_CMD_MORPHWING_STEP, 1.0)
    time.sleep(0.2)
    mc.send_attitude_target(c, [1.0, 0.0, 0.0, 0.0],
                            type_mask=mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)
    # The vehicle words a refused setpoint at most once a second of flight.
    time.sleep(1.2)
    mc.send_attitude_target(c, [2.0, 0.0, 0.0, 0.0])


def test_every_refusal_arrives_whole_in_pymavlink_and_mavproxy(sitl, mav, tmp_path):
    assert all(len(t.encode()) > 50 for t in REFUSALS)
    v = sitl()
    mavproxy = Path(sys.executable).parent / "mavproxy.py"
    assert mavproxy.exists(), f"{mavproxy} not installed (scripts/test.sh installs it)"
    log = open(tmp_path / "mavproxy.out", "wb")
    p = subprocess.Popen([sys.executable, str(mavproxy), f"--master=udpin:127.0.0.1:{v.gcs_port}",
                          "--daemon", "--non-interactive", f"--state-basedir={tmp_path}",
                          "--cmd=set shownoise false"],
                         stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                         cwd=tmp_path)
    try:
        c = mav(v)
        # The streams off: this test reads nothing for seconds at a time,
        # which at --speedup 50 is minutes of telemetry in the socket.
        acks = mc.only_streams(c, {mavlink.MAVLINK_MSG_ID_ATTITUDE: 1})
        assert all(a is not None and a.result == mavlink.MAV_RESULT_ACCEPTED for a in acks)
        # MAVProxy sees the vehicle before the refusals start.
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            out = (tmp_path / "mavproxy.out").read_bytes().decode(errors="replace")
            if "online system 1" in out or "Detected vehicle 1:1" in out:
                break
            time.sleep(0.2)
        joiner, got = mc.StatusTexts(), []
        t0 = time.monotonic()
        trigger_refusals(c)
        while time.monotonic() - t0 < 15 and len(got) < len(REFUSALS):
            m = mc.recv(c, "STATUSTEXT", 0.5)
            text = joiner.feed(m) if m is not None else None
            if text is not None and ("refused" in text or "not available" in text):
                got.append(text)
        time.sleep(1.0)
    finally:
        mc.stop_process(p)
        log.close()
    assert got == REFUSALS, got
    out = (tmp_path / "mavproxy.out").read_bytes().decode(errors="replace")
    lines = out.splitlines()
    for t in REFUSALS:
        assert any(t in ln for ln in lines), f"MAVProxy did not show {t!r} whole:\n{out[-3000:]}"


def test_unsupported_requests_are_answered_and_worded_once(sitl, mav):
    """Every refused command is answered (UNSUPPORTED/DENIED) with a whole
    STATUSTEXT naming it; what clients probe for routinely is worded once
    (INFO), so a ground station's connect does not flood its log."""
    v = sitl()
    c = mav(v)
    acks = mc.only_streams(c, {mavlink.MAVLINK_MSG_ID_ATTITUDE: 1})
    assert all(a is not None and a.result == mavlink.MAV_RESULT_ACCEPTED for a in acks)
    cases = [
        ((mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1), mavlink.MAV_RESULT_UNSUPPORTED,
         "Command 246 (PREFLIGHT_REBOOT_SHUTDOWN) not supported by morphwing"),
        ((mavlink.MAV_CMD_REQUEST_MESSAGE, 65000), mavlink.MAV_RESULT_UNSUPPORTED,
         "REQUEST_MESSAGE: message 65000 is not sent by morphwing"),
        ((mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 65000, 1e5), mavlink.MAV_RESULT_UNSUPPORTED,
         "SET_MESSAGE_INTERVAL: message 65000 is not streamed by morphwing"),
        ((31999,), mavlink.MAV_RESULT_UNSUPPORTED,
         "Command 31999 not supported by morphwing (not in its dialect)"),
    ]
    for twice in (False, True):
        for (cmd, *params), result, text in cases:
            mc.send_command(c, cmd, *params)
            ack = mc.recv(c, "COMMAND_ACK", 3.0, cond=lambda m, cmd=cmd: m.command == cmd)
            assert ack is not None and ack.result == result, (cmd, ack)
            got = mc.recv_statustext(c, 1.0 if twice else 3.0, cond=lambda t: "morphwing" in t)
            if twice:
                assert got is None, f"worded again: {got!r}"
            else:
                assert got == text, (cmd, got)
