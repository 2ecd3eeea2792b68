"""MAVSDK-Python 3 (the gRPC API most scripts in the wild use) flies the
call sequence of its own ``examples/offboard_attitude.py``
(tests/python/mavsdk3/offboard_attitude_sequence.py) against
`morphwing serve` to its end: roll ±30° are flown as coordinated turns,
``offboard.stop()`` returns to HOLD, ``action.land()`` is accepted and the
vehicle lands (EXTENDED_SYS_STATE ON_GROUND, touchdown below 1 m/s sink,
disarmed), with no departure and no crash.

MAVSDK 3 and MAVSDK 4 cannot share a venv: scripts/test.sh builds
.venv-mavsdk3 from scripts/requirements-mavsdk3.txt and passes its
interpreter as MORPHWING_MAVSDK3_PYTHON; without that variable (pytest run
by hand) the test is skipped with that reason.

The vehicle runs at --speedup 10: the example's 2 s legs are 20 s of
flight each (a quarter of a turn circle at 30° of bank), and the glide from
100 m ~6 s of wall clock. Our own pymavlink monitor listens on the GCS
link meanwhile.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import time
from pathlib import Path

import pytest

import morphwing_client as mc

SCRIPT = Path(__file__).with_name("mavsdk3") / "offboard_attitude_sequence.py"


def test_mavsdk3_offboard_attitude_example_runs_to_its_end_and_lands(sitl):
    if os.environ.get("MORPHWING_TEST_SPEEDUP"):
        pytest.skip("chooses its own pacing (--speedup 10): flown in the real-time pass")
    py = os.environ.get("MORPHWING_MAVSDK3_PYTHON")
    if not py:
        pytest.skip("MORPHWING_MAVSDK3_PYTHON not set (scripts/test.sh sets it)")
    assert Path(py).exists(), f"MORPHWING_MAVSDK3_PYTHON={py} does not exist"
    v = sitl("--speedup", "10")
    mon = mc.connect(f"udpin:127.0.0.1:{v.gcs_port}")
    mc.wait_heartbeat(mon)
    proc = subprocess.Popen([py, str(SCRIPT), str(v.api_port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    att, texts, states = [], [], set()
    armed, out = True, None
    types = ["ATTITUDE", "STATUSTEXT", "EXTENDED_SYS_STATE", "HEARTBEAT"]
    w0 = time.monotonic()
    while time.monotonic() - w0 < 120.0:
        for m in mc.recv_batch(mon, types):
            kind = m.get_type()
            if kind == "ATTITUDE":
                att.append((m.time_boot_ms * 1e-3, math.degrees(m.roll), math.degrees(m.yaw)))
            elif kind == "STATUSTEXT":
                texts.append(m.text)
            elif kind == "EXTENDED_SYS_STATE":
                states.add(m.landed_state)
            elif m.get_srcComponent() == 1:
                armed = bool(m.base_mode & 128)
        if out is None and proc.poll() is not None:
            out = proc.stdout.read()
        if out is not None and 1 in states and not armed:
            break
    if out is None:
        proc.kill()
        out = proc.stdout.read()
        pytest.fail(f"the MAVSDK 3 sequence did not finish in 120 s:\n{out}")
    print(out)
    print("\n".join(texts))
    assert proc.returncode == 0 and "-- Land accepted" in out, out
    bad = [t for t in texts if "Depart" in t or "Crash" in t or "refused" in t]
    assert not bad, bad
    # The turns: banked within 2° of ±30° for a while, turning the way they bank.
    for bank in (30.0, -30.0):
        leg = [a for a in att if abs(a[1] - bank) < 2.0]
        assert len(leg) > 100, f"bank {bank}: {len(leg)} samples within 2°"
        # Unwrapped: 20 s at 0.23 rad/s is more than half a turn.
        turn = sum((b[2] - a[2] + 180.0) % 360.0 - 180.0 for a, b in zip(leg, leg[1:]))
        print(f"bank {bank:+.0f}: {leg[-1][0] - leg[0][0]:.1f} s within 2°, turned {turn:+.1f}°")
        assert turn * bank > 0, f"bank {bank} turned {turn:+.1f}°"
    # The reversal from +30° to -30° overshoots by ~2° (measured 2.06°).
    peak = max(abs(a[1]) for a in att)
    print(f"largest |roll| {peak:.2f}°")
    assert peak < 35.0
    landed = [t for t in texts if t.startswith("Landed at")]
    assert 1 in states and not armed and landed, (states, armed, texts)
    sink = float(re.search(r"at ([0-9.]+) m/s sink", landed[0]).group(1))
    assert sink < 1.0, landed
    assert v.stop() == 0
