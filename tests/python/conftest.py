"""Fixtures for the real-client tests of `morphwing serve`.

- ``sitl``: a factory fixture; ``sitl(*args)`` starts `morphwing serve` with
  those extra arguments on a unique instance (free ports on loopback), quiet,
  with ``--stats-json`` into the test's tmp folder, and waits until a
  HEARTBEAT arrives on its API link. On teardown every vehicle started is
  stopped with SIGTERM; the test fails unless it exits 0 and wrote its stats
  JSON (available as ``vehicle.stats`` after ``vehicle.stop()``).
- ``dialect``: the pymavlink morphwing dialect, generated once per session
  with mavgen (MAVLink 2) from `morphwing dialect --write` into a tmp folder,
  and installed into pymavlink's mavutil.
- ``mav``: ``mav(vehicle)`` opens a pymavlink connection listening on the
  vehicle's API remote port and waits for its heartbeat.

The binary is $MORPHWING_BIN, else target/release/morphwing if it exists,
else target/debug/morphwing (CI runs the suite after `cargo test`).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

import morphwing_client as mc  # noqa: E402  (sets MAVLINK20=1 first)


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: longer real-time flights")


@pytest.fixture(scope="session")
def binary() -> Path:
    b = mc.find_binary()
    if not b.exists():
        pytest.fail(f"{b} not found: build it or set MORPHWING_BIN")
    return b


@pytest.fixture(scope="session")
def dialect(binary, tmp_path_factory):
    """The generated pymavlink dialect module (installed into mavutil)."""
    out = tmp_path_factory.mktemp("dialect")
    path = mc.generate_dialect(out, binary)
    return mc.load_dialect(path, install=True)


class _Vehicles:
    def __init__(self, binary: Path, tmp: Path):
        self.binary = binary
        self.tmp = tmp
        self.started: list[mc.Sitl] = []
        self.conns = []

    def __call__(self, *args, wait: bool = True, timeout: float = 10.0,
                 instance: int | None = None) -> mc.Sitl:
        k = mc.pick_instance() if instance is None else instance
        args = list(args)
        # MORPHWING_TEST_SPEEDUP=K runs every vehicle that does not choose
        # its own pacing at K× (to see which client tests hold at speed-up).
        speedup = os.environ.get("MORPHWING_TEST_SPEEDUP")
        if speedup and not {"--speedup", "--lockstep"} & set(args):
            args += ["--speedup", speedup]
        v = mc.Sitl(k, args=args, binary=self.binary,
                    stats_json=self.tmp / f"stats_{k}_{len(self.started)}.json")
        v.start()
        self.started.append(v)
        if wait:
            c = mc.connect(f"udpin:127.0.0.1:{v.api_port}")
            try:
                deadline = time.monotonic() + timeout
                while time.monotonic() < deadline:
                    if not v.alive():
                        out, err = v.output()
                        pytest.fail(f"morphwing serve exited: {v.proc.returncode}\n{err}")
                    m = c.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
                    if m is not None and m.get_srcComponent() == 1:
                        break
                else:
                    pytest.fail(f"no HEARTBEAT from {v.command_line()} in {timeout} s")
            finally:
                c.close()
        return v

    def teardown(self):
        errors = []
        for c in self.conns:
            try:
                c.close()
            except Exception:
                pass
        for v in self.started:
            if v.proc is None:
                continue
            was_alive = v.alive()
            try:
                rc = v.stop(timeout=10)
            except Exception as e:  # pragma: no cover
                errors.append(f"instance {v.instance}: did not stop: {e}")
                continue
            if rc != 0:
                _, err = v.output()
                errors.append(f"instance {v.instance}: exit code {rc} "
                              f"(alive before stop: {was_alive})\n{err[-2000:]}")
            elif v.stats is None:
                errors.append(f"instance {v.instance}: no stats JSON written")
        if errors:
            pytest.fail("\n".join(errors))


@pytest.fixture
def sitl(binary, tmp_path):
    vs = _Vehicles(binary, tmp_path)
    yield vs
    vs.teardown()


@pytest.fixture
def mav(sitl, dialect):
    """``mav(vehicle)``: a pymavlink connection on the vehicle's API link
    (listening on its API remote port), after its first heartbeat."""

    def open_(v: mc.Sitl, timeout: float = 10.0, port: int | None = None):
        c = mc.connect(f"udpin:127.0.0.1:{port or v.api_port}")
        sitl.conns.append(c)
        mc.wait_heartbeat(c, timeout)
        return c

    return open_
