"""MAVProxy (non-interactive) and tlog + mavlogdump.py against the vehicle."""

from __future__ import annotations

import json
import os
import selectors
import subprocess
import sys
import time
from pathlib import Path

import morphwing_client as mc
from morphwing_client import mavlink

BIN = Path(sys.executable).parent


def test_mavproxy_shows_attitude_and_morph(sitl, tmp_path):
    v = sitl()
    mavproxy = BIN / "mavproxy.py"
    # Pinned in scripts/requirements-test.txt: a missing client is a failure.
    assert mavproxy.exists(), f"{mavproxy} not installed (scripts/test.sh installs it)"
    # MAVProxy 1.8.75: --daemon --non-interactive with --cmd works; `watch`
    # prints every matching message. Without the dialect the morph message
    # shows as UNKNOWN_25000; the NAMED_VALUE_FLOAT mirror decodes anyway.
    cmd = [sys.executable, str(mavproxy), f"--master=udpin:127.0.0.1:{v.gcs_port}",
           "--daemon", "--non-interactive", f"--state-basedir={tmp_path}",
           "--cmd=set shownoise false; watch ATTITUDE UNKNOWN_25000 NAMED_VALUE_FLOAT"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         stdin=subprocess.DEVNULL, cwd=tmp_path)
    seen = {"ATTITUDE": 0, "UNKNOWN_25000": 0, "NAMED_VALUE_FLOAT": 0,
            "online": 0}
    # MAVProxy 1.8.75 passes on only some frames of an id outside its dialect
    # to `watch` (2 of ~800 in one 40 s CI run, ≥ 3 in others, none in one
    # 40 s run): the morph message must be shown, once is enough, within
    # 120 s (the other counts come within seconds).
    need = {"ATTITUDE": 3, "UNKNOWN_25000": 1, "NAMED_VALUE_FLOAT": 3, "online": 3}
    done = lambda: all(seen[k] >= n for k, n in need.items())  # noqa: E731
    text = []
    try:
        sel = selectors.DefaultSelector()
        sel.register(p.stdout, selectors.EVENT_READ)
        buf = b""
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not done():
            if not sel.select(timeout=0.5):
                if p.poll() is not None:
                    break
                continue
            chunk = os.read(p.stdout.fileno(), 65536)
            if not chunk:
                break
            buf += chunk
            *lines, buf = buf.split(b"\n")
            for ln in lines:
                s = ln.decode(errors="replace")
                text.append(s)
                for k in ("ATTITUDE", "UNKNOWN_25000", "NAMED_VALUE_FLOAT"):
                    if s.startswith(f"< {k} "):
                        seen[k] += 1
                if "online system 1" in s or "Detected vehicle 1:1" in s:
                    seen["online"] += 3
    finally:
        mc.stop_process(p)
    assert done(), (seen, "\n".join(text[:40]))
    att = next(s for s in text if s.startswith("< ATTITUDE "))
    assert "pitch" in att and "nan" not in att.lower()
    assert any("alpha" in s for s in text if s.startswith("< NAMED_VALUE_FLOAT"))


def test_tlog_reads_back_with_mavlogdump(sitl, mav, tmp_path):
    tlog = tmp_path / "flight.tlog"
    v = sitl("--tlog", tlog)
    c = mav(v)
    # Some inbound traffic too (the tlog records both directions).
    for _ in range(3):
        mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    mc.recv(c, "MORPHWING_MORPH_STATE", 2)
    time.sleep(2.0)
    assert v.stop() == 0
    assert tlog.stat().st_size > 1000
    out = subprocess.run(
        [sys.executable, str(BIN / "mavlogdump.py"), "--format", "json", str(tlog)],
        capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    types = {}
    stamps = []
    for line in out.stdout.splitlines():
        if not line.startswith("{"):
            continue
        d = json.loads(line)
        t = d["meta"]["type"]
        types[t] = types.get(t, 0) + 1
        stamps.append(d["meta"]["timestamp"])
    print("tlog types:", types)
    for t in ("HEARTBEAT", "ATTITUDE", "COMMAND_LONG", "COMMAND_ACK"):
        assert types.get(t, 0) > 0, (t, types)
    assert types.get("UNKNOWN_25000", 0) + types.get("MORPHWING_MORPH_STATE", 0) > 10
    assert "BAD_DATA" not in types
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), "timestamps not monotonic"
    assert stamps[-1] - stamps[0] > 1.5
    # With the generated dialect the morph message decodes by name.
    mod_dir = Path(mc.generate_dialect(tmp_path / "d"))
    code = (
        "import morphwing_client as mc;"
        "mc.load_dialect(%r); from pymavlink import mavutil;"
        "m = mavutil.mavlink_connection(%r); n = 0\n"
        "while True:\n"
        "    x = m.recv_match(type='MORPHWING_MORPH_STATE')\n"
        "    if x is None: break\n"
        "    n += 1; assert x.target_airspeed == 25.0\n"
        "print(n)"
    ) % (str(mod_dir), str(tlog))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.strip()) > 10


def test_serve_banner_names_its_own_ports_and_follows_a_bind_error(binary):
    """`serve` prints how to connect only once its sockets are bound, with
    the ports its links really use (-i offsets the API port, --gcs moves
    the ground-station one); a bind error comes alone, before any of it."""
    import socket
    k = mc.pick_instance()
    gcs = mc.free_udp_port()
    p = subprocess.run([str(binary), "serve", "-i", str(k), "--gcs", f"127.0.0.1:{gcs}",
                        "--duration", "1"], capture_output=True, text=True, timeout=30)
    assert p.returncode == 0, p.stderr
    assert f"udpin://0.0.0.0:{14540 + k}" in p.stdout, p.stdout
    assert f"udpin:0.0.0.0:{gcs}" in p.stdout, p.stdout
    assert "14550" not in p.stdout and "0.0.0.0:14540\"" not in p.stdout, p.stdout
    # The GCS link's local port taken: the error, and no connection help.
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("0.0.0.0", 18570 + k))
    try:
        p = subprocess.run([str(binary), "serve", "-i", str(k), "--gcs", f"127.0.0.1:{gcs}",
                            "--duration", "1"], capture_output=True, text=True, timeout=30)
    finally:
        busy.close()
    assert p.returncode != 0
    assert "cannot bind UDP" in p.stderr and str(18570 + k) in p.stderr, p.stderr
    assert "connect:" not in p.stdout and "Ctrl-C" not in p.stdout, p.stdout
