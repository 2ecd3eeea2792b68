"""The example scripts run against a vehicle (short runs)."""
import subprocess
import sys

import morphwing_client as mc


def test_scripts_help():
    for s in ("npas_scroll_pymavlink", "npas_scroll_mavsdk", "morph_monitor", "load_dialect"):
        r = subprocess.run([sys.executable, str(mc.REPO / "scripts" / f"{s}.py"), "--help"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0 and "usage" in r.stdout, (s, r.stderr)


def test_scroll_script_and_monitor(sitl, tmp_path):
    v = sitl()
    url = f"udpin:127.0.0.1:{v.api_port}"
    r = subprocess.run([sys.executable, str(mc.REPO / "scripts" / "npas_scroll_pymavlink.py"),
                        "--url", url, "--duration", "6", "--csv", str(tmp_path / "s.csv")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "tracking error" in r.stdout and (tmp_path / "s.csv").stat().st_size > 1000
    r = subprocess.run([sys.executable, str(mc.REPO / "scripts" / "morph_monitor.py"),
                        "--url", url, "--seconds", "2", "--png", str(tmp_path / "m.png")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "t=" in r.stdout
