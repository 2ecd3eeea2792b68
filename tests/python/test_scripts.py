"""The example scripts run against a vehicle (short runs)."""
import re
import subprocess
import sys

import morphwing_client as mc


def test_scripts_help():
    """Every example script's --help runs, and every option with a value
    has a help text and shows its default (issue 12: the MAVSDK and monitor
    scripts showed no defaults, the MAVSDK one no help for --alpha, --beta,
    --period)."""
    for s in ("npas_scroll_pymavlink", "npas_scroll_mavsdk", "morph_monitor", "load_dialect"):
        r = subprocess.run([sys.executable, str(mc.REPO / "scripts" / f"{s}.py"), "--help"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0 and "usage" in r.stdout, (s, r.stderr)
        options = r.stdout.split("options:", 1)[-1]
        # One entry per option: its flag line and the indented lines after it.
        entries = re.split(r"\n(?=  -)", options)
        for e in entries:
            flag = e.strip().split()[0] if e.strip() else ""
            if not flag.startswith("--") or flag in ("--help",):
                continue
            words = e.split()
            takes_value = len(words) > 1 and words[1].isupper()
            assert len(words) > 2, (s, flag, "no help text", e)
            if takes_value:
                assert "(default:" in e, (s, flag, "no default shown", e)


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


def test_the_client_is_an_installed_package(tmp_path):
    """`import morphwing_client` works from any directory with the venv's
    interpreter (scripts/test.sh installs scripts/ editable: issue 12's
    "pip install, then import from another directory"), and no file in
    tests/python or scripts edits sys.path."""
    r = subprocess.run([sys.executable, "-c",
                        "import morphwing_client as mc; print(mc.__file__); print(mc.REPO)"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=60,
                       env={k: v for k, v in __import__("os").environ.items() if k != "PYTHONPATH"})
    assert r.returncode == 0, r.stderr
    path, repo = r.stdout.split()
    assert path == str(mc.REPO / "scripts" / "morphwing_client.py"), path
    assert repo == str(mc.REPO)
    for f in list((mc.REPO / "tests" / "python").rglob("*.py")) + list((mc.REPO / "scripts").glob("*.py")):
        text = f.read_text()
        edits = ["sys.path." + verb for verb in ("insert", "append")]
        assert not any(e in text for e in edits), f
