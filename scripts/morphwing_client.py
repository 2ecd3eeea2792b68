"""Shared client code for the morphwing SITL vehicle (`morphwing serve`).

One copy of everything the example scripts in scripts/ and the Python test
suite in tests/python/ both need:

- finding the `morphwing` binary and starting/stopping `morphwing serve`
  (:class:`Sitl`);
- generating the pymavlink dialect from `morphwing dialect --write` with
  mavgen (MAVLink 2) and installing it into pymavlink (:func:`load_dialect`);
- small pymavlink helpers (commands with their COMMAND_ACK, PX4 modes,
  bytewise integer parameters, attitude setpoints);
- the NPAS target profiles (a multiaxis scroll) and the quaternion of an
  (alpha, beta, roll) target relative to the flight path.

Installed by `pip install -e scripts/` (scripts/test.sh --venv-only does it),
it imports from anywhere; a script in scripts/ finds it beside itself.
MAVLINK20=1 is set here before pymavlink is imported, so import this module
before importing pymavlink yourself.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Iterable, Optional, Sequence, Union

os.environ.setdefault("MAVLINK20", "1")

# The standard MAVLink names (commands, message ids, flags, results), from
# pymavlink's generated common dialect: ``mavlink.MAV_CMD_DO_SET_MODE``,
# ``mavlink.MAVLINK_MSG_ID_ATTITUDE``. The morphwing extensions are below
# (MORPH_STATE_ID, MAV_CMD_MORPHWING_*), checked against the dialect the
# vehicle prints when it is loaded (:func:`load_dialect`).
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

REPO = Path(__file__).resolve().parent.parent

# Type names of the hints: a pymavlink connection (``mavutil.mavfile``) and
# one of its decoded messages (``MAVLink_message``), which pymavlink types
# only at run time; a quaternion [w, x, y, z].
Conn = Any
Message = Any
Quat = list[float]

# PX4 custom modes (main_mode << 16 | sub_mode << 24), as the vehicle uses.
PX4_MAIN_MANUAL = 1
PX4_MAIN_AUTO = 4
PX4_SUB_LOITER = 3
PX4_MAIN_OFFBOARD = 6
PX4_SUB_LAND = 6
PX4_SUB_TAKEOFF = 2
MODE_HOLD = PX4_MAIN_AUTO << 16 | PX4_SUB_LOITER << 24  # 50593792, AUTO.LOITER
MODE_OFFBOARD = PX4_MAIN_OFFBOARD << 16  # 393216
# DO_SET_MODE's param1 as MAVSDK and QGroundControl send it: custom mode,
# armed (129).
BASE_MODE_CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED
# COMPONENT_ARM_DISARM param2 that forces a disarm in flight (PX4's).
FORCE_DISARM = 21196

# The morphwing dialect's own ids (morphwing.xml; load_dialect checks them).
MORPH_STATE_ID = 25000
MAV_CMD_MORPHWING_STEP = 44000
MAV_CMD_MORPHWING_RESET = 44001

# The vehicle's telemetry streams: (message id, default rate in Hz of
# simulation time), as `morphwing serve` documents them (the client suite
# checks this table against the vehicle's MESSAGE_INTERVAL answers).
DEFAULT_STREAMS = (
    (mavlink.MAVLINK_MSG_ID_ATTITUDE, 50.0),
    (mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 50.0),
    (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0),
    (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 10.0),
    (mavlink.MAVLINK_MSG_ID_VFR_HUD, 10.0),
    (mavlink.MAVLINK_MSG_ID_SYS_STATUS, 2.0),
    (mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 2.0),
    (mavlink.MAVLINK_MSG_ID_GPS_RAW_INT, 5.0),
    (mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0.5),
    (MORPH_STATE_ID, 20.0),
    (mavlink.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS, 10.0),
    (mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, 2.0),
    (mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET, 10.0),
    (mavlink.MAVLINK_MSG_ID_WIND_COV, 1.0),
)

# ACTUATOR_OUTPUT_STATUS channel order of the standard mirror.
ACTUATOR_CHANNELS = (
    "thrust/max", "elevator", "rudder",
    "sweep_L", "dihedral_L", "incidence_L",
    "sweep_R", "dihedral_R", "incidence_R",
)


# --------------------------------------------------------------------------
# The binary
# --------------------------------------------------------------------------

def find_binary() -> Path:
    """The `morphwing` binary: $MORPHWING_BIN, else target/release/morphwing
    if it exists, else target/debug/morphwing (relative to the repository)."""
    env = os.environ.get("MORPHWING_BIN")
    if env:
        p = Path(env)
        return p if p.is_absolute() else REPO / p
    rel = REPO / "target" / "release" / "morphwing"
    if rel.exists():
        return rel
    return REPO / "target" / "debug" / "morphwing"


def free_udp_port() -> int:
    """A UDP port that is free on loopback now (ask the OS)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def udp_ports_free(ports: Iterable[int]) -> bool:
    socks = []
    try:
        for p in ports:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks.append(s)
            s.bind(("0.0.0.0", p))
        return True
    except OSError:
        return False
    finally:
        for s in socks:
            s.close()


@dataclass
class Sitl:
    """A running `morphwing serve` process.

    The vehicle's links are the PX4 SITL ones shifted by ``instance``: the
    API link binds 14580+instance and sends to 127.0.0.1:14540+instance
    (:attr:`api_port`, where a client listens with ``udpin``); the GCS link
    binds 18570+instance and sends to ``gcs_port`` (a free port chosen here
    unless given, so tests never talk to a real ground station on 14550).
    """

    instance: int
    args: list = field(default_factory=list)
    binary: Path = field(default_factory=find_binary)
    stats_json: Optional[Path] = None
    gcs_port: Optional[int] = None
    quiet: bool = True
    proc: Optional[subprocess.Popen] = None
    stats: Optional[list] = None

    @property
    def api_port(self) -> int:
        """Where the vehicle sends its API-link frames (client udpin port)."""
        return 14540 + self.instance

    @property
    def api_local(self) -> int:
        """The vehicle's own API-link port."""
        return 14580 + self.instance

    @property
    def gcs_local(self) -> int:
        """The vehicle's own GCS-link port."""
        return 18570 + self.instance

    @property
    def speedup(self) -> float:
        """The ``--speedup`` factor among the arguments (1 without one, and
        in lockstep): simulation seconds per wall second, by which a client
        scales the waits it means in simulation time."""
        args = [str(a) for a in self.args]
        for i, a in enumerate(args):
            if a == "--speedup" and i + 1 < len(args):
                return float(args[i + 1])
            if a.startswith("--speedup="):
                return float(a.split("=", 1)[1])
        return 1.0

    def command_line(self) -> list:
        cmd = [str(self.binary), "serve", "--instance", str(self.instance)]
        if self.gcs_port is None:
            self.gcs_port = free_udp_port()
        cmd += ["--gcs", f"127.0.0.1:{self.gcs_port}"]
        if self.quiet:
            cmd.append("--quiet")
        if self.stats_json is not None:
            cmd += ["--stats-json", str(self.stats_json)]
        return cmd + [str(a) for a in self.args]

    def start(self) -> "Sitl":
        if not self.binary.exists():
            raise FileNotFoundError(
                f"{self.binary} not found: build it (cargo build --release) "
                "or set MORPHWING_BIN")
        self.proc = subprocess.Popen(
            self.command_line(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        return self

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout: float = 10.0) -> int:
        """SIGTERM, wait, read the stats JSON; returns the exit code."""
        if self.proc is None:
            return 0
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise
        if self.stats_json is not None and self.stats_json.exists():
            self.stats = json.loads(self.stats_json.read_text())
        return rc

    def output(self) -> tuple:
        out, err = self.proc.communicate() if self.proc else (b"", b"")
        return out.decode(errors="replace"), err.decode(errors="replace")


def stop_process(proc: subprocess.Popen, timeout: float = 5.0) -> Optional[int]:
    """SIGTERM a helper process (MAVProxy, a second vehicle), wait up to
    ``timeout`` s, then SIGKILL; returns its exit code (None if killed)."""
    proc.terminate()
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return None


def pick_instance(lo: int = 1000, hi: int = 3900, tries: int = 200) -> int:
    """An instance number whose default-link ports are all free (API remote
    14540+k, API local 14580+k, GCS local 18570+k)."""
    import random
    rng = random.Random(os.getpid() ^ time.time_ns())
    for _ in range(tries):
        k = rng.randrange(lo, hi)
        if udp_ports_free([14540 + k, 14580 + k, 18570 + k]):
            return k
    raise RuntimeError("no free instance ports")


# --------------------------------------------------------------------------
# The dialect
# --------------------------------------------------------------------------

def write_dialect_xml(dest: Path, binary: Optional[Path] = None) -> Path:
    """`morphwing dialect --write DEST`: morphwing.xml plus its includes."""
    binary = binary or find_binary()
    dest.mkdir(parents=True, exist_ok=True)
    subprocess.run([str(binary), "dialect", "--write", str(dest)],
                   check=True, capture_output=True, timeout=30)
    return dest / "morphwing.xml"


def standalone_dialect_xml(binary: Optional[Path] = None) -> str:
    """`morphwing dialect --standalone` (no <include>; for MAVSDK)."""
    binary = binary or find_binary()
    return subprocess.run([str(binary), "dialect", "--standalone"], check=True,
                          capture_output=True, timeout=30, text=True).stdout


def generate_dialect(dest: Path, binary: Optional[Path] = None) -> Path:
    """Generate the pymavlink module morphwing.py in DEST with mavgen
    (Python3, wire protocol 2.0) from the XML the binary writes."""
    xml = write_dialect_xml(dest, binary)
    out = dest / "morphwing.py"
    env = dict(os.environ, MAVLINK20="1")
    subprocess.run(
        [sys.executable, "-m", "pymavlink.tools.mavgen", "--lang=Python3",
         "--wire-protocol=2.0", f"--output={out}", str(xml)],
        check=True, capture_output=True, timeout=120, env=env)
    return out


def load_dialect(module_path: Optional[Path] = None, install: bool = True) -> ModuleType:
    """Import the generated dialect module (generating it into a temporary
    folder if no path is given) and, with ``install``, make pymavlink's
    mavutil use it for every connection created afterwards."""
    if module_path is None:
        module_path = generate_dialect(Path(tempfile.mkdtemp(prefix="mw_dialect_")))
    spec = importlib.util.spec_from_file_location("morphwing_dialect", module_path)
    if spec is None or spec.loader is None:
        raise RuntimeError(f"load_dialect: cannot import {module_path}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ours = {"MAVLINK_MSG_ID_MORPHWING_MORPH_STATE": MORPH_STATE_ID,
            "MAV_CMD_MORPHWING_STEP": MAV_CMD_MORPHWING_STEP,
            "MAV_CMD_MORPHWING_RESET": MAV_CMD_MORPHWING_RESET}
    for name, value in ours.items():
        if getattr(mod, name, None) != value:
            raise RuntimeError(f"load_dialect: the vehicle's dialect has {name} = "
                               f"{getattr(mod, name, None)}, this client {value}: "
                               "client and binary are from different versions")
    if install:
        from pymavlink import mavutil
        mavutil.mavlink = mod
        mavutil.current_dialect = "morphwing"
    return mod


# --------------------------------------------------------------------------
# pymavlink helpers
# --------------------------------------------------------------------------

def connect(url: str, source_system: int = 255, source_component: int = 190) -> Conn:
    """A pymavlink connection (e.g. ``udpin:0.0.0.0:14540``), MAVLink 2."""
    from pymavlink import mavutil
    conn = mavutil.mavlink_connection(url, source_system=source_system,
                                      source_component=source_component)
    grow_receive_buffer(conn)
    return conn


def grow_receive_buffer(conn: Conn, size: int = 8 << 20) -> int:
    """Enlarge a UDP connection's kernel receive buffer (SO_RCVBUFFORCE when
    permitted, else SO_RCVBUF up to net.core.rmem_max); returns the size
    granted. At --speedup 50 the default telemetry is ~10 000 messages a
    second: with the default ~200 kB buffer a client that stops reading for
    a fraction of a second (a sleep, a busy moment) loses datagrams, the
    COMMAND_ACK it waits for among them."""
    sock = getattr(conn, "port", None)
    if not isinstance(sock, socket.socket):
        return 0
    force = getattr(socket, "SO_RCVBUFFORCE", None)
    try:
        if force is not None:
            sock.setsockopt(socket.SOL_SOCKET, force, size)
        else:
            raise PermissionError
    except (PermissionError, OSError):
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, size)
        except OSError:
            pass
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)


def recv(conn: Conn, types: Union[str, Sequence[str], None] = None, timeout: float = 5.0,
         cond: Optional[Callable[[Message], bool]] = None) -> Optional[Message]:
    """The next message of one of ``types`` (name or list) satisfying
    ``cond``, or None after ``timeout`` wall seconds."""
    if isinstance(types, str):
        types = [types]
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        m = conn.recv_match(type=types, blocking=True, timeout=min(left, 0.2))
        if m is None:
            continue
        if m.get_type() == "BAD_DATA":
            continue
        if cond is None or cond(m):
            return m


def wait_heartbeat(conn: Conn, timeout: float = 10.0) -> Optional[Message]:
    """The first HEARTBEAT from an autopilot (component 1); sets the
    connection's target system/component."""
    m = recv(conn, "HEARTBEAT", timeout,
             cond=lambda m: m.get_srcComponent() == 1)
    if m is None:
        raise TimeoutError(f"no autopilot HEARTBEAT within {timeout} s")
    conn.target_system = m.get_srcSystem()
    conn.target_component = 1
    return m


def send_command(conn: Conn, command: int, *params: float, target_component: int = 1) -> None:
    """Send COMMAND_LONG (params after the given ones 0) without waiting."""
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(conn.target_system, target_component, command, 0, *p[:7])


def command_long(conn: Conn, command: int, *params: float, target_component: int = 1,
                 timeout: float = 2.0, retries: int = 3) -> Optional[Message]:
    """Send COMMAND_LONG and return its COMMAND_ACK (None if none came)."""
    for _ in range(retries):
        send_command(conn, command, *params, target_component=target_component)
        ack = recv(conn, "COMMAND_ACK", timeout, cond=lambda m: m.command == command)
        if ack is not None:
            return ack
    return None


def set_mode(conn: Conn, main: int, sub: int = 0) -> Optional[Message]:
    """PX4 custom mode via MAV_CMD_DO_SET_MODE, param1 BASE_MODE_CUSTOM as
    MAVSDK sends it."""
    return command_long(conn, mavlink.MAV_CMD_DO_SET_MODE, BASE_MODE_CUSTOM, main, sub)


def set_message_interval(conn: Conn, msg_id: int, rate_hz: float) -> Optional[Message]:
    """MAV_CMD_SET_MESSAGE_INTERVAL; rate 0 → default, <0 → off."""
    us = 0 if rate_hz == 0 else (-1 if rate_hz < 0 else 1e6 / rate_hz)
    return command_long(conn, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, us)


def get_message_interval(conn: Conn, msg_id: int, timeout: float = 2.0,
                         retries: int = 3) -> Optional[int]:
    """A stream's interval: MAV_CMD_REQUEST_MESSAGE for
    MESSAGE_INTERVAL, the current form of the deprecated
    MAV_CMD_GET_MESSAGE_INTERVAL (510; the vehicle answers both).
    ``interval_us`` of the answer (µs of simulation time; -1: stream off,
    0: not streamed), or None if no answer came or the command was refused."""
    for _ in range(retries):
        send_command(conn, mavlink.MAV_CMD_REQUEST_MESSAGE,
                     mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL, msg_id)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = recv(conn, ["MESSAGE_INTERVAL", "COMMAND_ACK"], deadline - time.monotonic())
            if m is None:
                break
            if m.get_type() == "MESSAGE_INTERVAL" and m.message_id == msg_id:
                return m.interval_us
            if (m.get_type() == "COMMAND_ACK" and m.command == mavlink.MAV_CMD_REQUEST_MESSAGE
                    and m.result != mavlink.MAV_RESULT_ACCEPTED):
                return None
    return None


def only_streams(conn: Conn, rates: dict[int, float]) -> list[Optional[Message]]:
    """Set the streams to ``rates`` ({message id: Hz of simulation time})
    and turn every other default stream off, as ArduPilot's autotest sets
    its stream rates: at ``--speedup 50`` the default telemetry is ~10 000
    messages a wall second, more than a pymavlink loop parses while it also
    streams setpoints. Stream rates are the vehicle's (every link). Returns
    the COMMAND_ACKs (None where none came)."""
    acks = [set_message_interval(conn, msg_id, -1)
            for msg_id, _ in DEFAULT_STREAMS if msg_id not in rates]
    acks += [set_message_interval(conn, msg_id, hz) for msg_id, hz in rates.items()]
    return acks


def request_message(conn: Conn, msg_id: int) -> Optional[Message]:
    """MAV_CMD_REQUEST_MESSAGE."""
    return command_long(conn, mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id)


def int_to_param_float(v: int) -> float:
    """PX4 bytewise encoding: the int32 bits in the float."""
    return struct.unpack("<f", struct.pack("<i", int(v)))[0]


def param_float_to_int(f: float) -> int:
    """The inverse of :func:`int_to_param_float`."""
    return struct.unpack("<i", struct.pack("<f", f))[0]


def param_value(msg: Message) -> float:
    """A PARAM_VALUE's value, decoding integers bytewise."""
    if msg.param_type in (mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_UINT32):
        return float(param_float_to_int(msg.param_value))
    return float(msg.param_value)


def param_name(msg: Message) -> str:
    n = msg.param_id
    if isinstance(n, bytes):
        n = n.decode(errors="replace")
    return n.rstrip("\x00")


def read_param(conn: Conn, name: str, timeout: float = 2.0) -> Optional[Message]:
    conn.mav.param_request_read_send(conn.target_system, 1, name.encode(), -1)
    return recv(conn, "PARAM_VALUE", timeout, cond=lambda m: param_name(m) == name)


def set_param(conn: Conn, name: str, value: float, is_int: bool = False,
              timeout: float = 2.0) -> Optional[Message]:
    """PARAM_SET; returns the PARAM_VALUE answer."""
    v = int_to_param_float(int(value)) if is_int else float(value)
    ptype = mavlink.MAV_PARAM_TYPE_INT32 if is_int else mavlink.MAV_PARAM_TYPE_REAL32
    conn.mav.param_set_send(conn.target_system, 1, name.encode(), v, ptype)
    return recv(conn, "PARAM_VALUE", timeout, cond=lambda m: param_name(m) == name)


def vehicle_speedup(conn: Conn, timeout: float = 2.0) -> float:
    """The vehicle's speed-up (read-only parameter SIM_SPEEDUP; 1 if it
    does not answer)."""
    m = read_param(conn, "SIM_SPEEDUP", timeout)
    if m is None or not math.isfinite(m.param_value) or m.param_value <= 0:
        return 1.0
    return float(m.param_value)


# --------------------------------------------------------------------------
# Attitude targets
# --------------------------------------------------------------------------

def quat_mul(a: Sequence[float], b: Sequence[float]) -> Quat:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw]


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """w, x, y, z of the 3-2-1 (yaw, pitch, roll) rotation body → NED."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy]


def target_quaternion(alpha: float, beta: float, roll: float = 0.0,
                      path_heading: float = 0.0, path_climb: float = 0.0) -> Quat:
    """The fuselage attitude that means the trim target (alpha, beta, roll)
    relative to a flight path of heading ``path_heading`` and climb angle
    ``path_climb`` (the path the vehicle froze at OFFBOARD entry; about north
    and level when it starts): the 3-2-1 angles (roll, alpha, -beta) in the
    path frame."""
    q_path = quat_from_euler(0.0, path_climb, path_heading)
    return quat_mul(q_path, quat_from_euler(roll, alpha, -beta))


def euler_from_quat(q: Sequence[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of the 3-2-1 rotation with quaternion w, x, y, z
    (the inverse of :func:`quat_from_euler`)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def path_of_velocity(vn: float, ve: float, vd: float) -> tuple[float, float]:
    """(heading, climb angle) in rad of a flight path along the NED
    velocity (vn, ve, vd); (0, 0) for a vehicle at rest."""
    h = math.hypot(vn, ve)
    if h + abs(vd) < 1e-6:
        return 0.0, 0.0
    return math.atan2(ve, vn), math.atan2(-vd, h)


def flight_path(conn: Conn, timeout: float = 2.0,
                retries: int = 3) -> Optional[tuple[float, float]]:
    """The vehicle's flight path now, (heading, climb angle) in rad, from a
    LOCAL_POSITION_NED asked for by MAV_CMD_REQUEST_MESSAGE (so it works
    with that stream off); None if none came. Outside OFFBOARD the vehicle
    takes its attitude targets relative to this path and freezes it at
    OFFBOARD entry: it is north and level only after start or a reset, and
    wherever the last maneuver left the vehicle otherwise."""
    for _ in range(retries):
        send_command(conn, mavlink.MAV_CMD_REQUEST_MESSAGE,
                     mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
        m = recv(conn, "LOCAL_POSITION_NED", timeout)
        if m is not None:
            return path_of_velocity(m.vx, m.vy, m.vz)
    return None


def recv_batch(conn: Conn, types: Union[str, Sequence[str]], timeout: float = 0.05,
               most: int = 1000) -> list[Message]:
    """Wait up to ``timeout`` s for one message of ``types``, then take every
    one already received behind it (at most ``most``): a loop that acts on
    the newest simulation time then sees it, not a backlog's. Empty on
    timeout."""
    m = conn.recv_match(type=types, blocking=True, timeout=timeout)
    if m is None:
        return []
    batch = [m]
    while len(batch) < most:
        m = conn.recv_match(type=types, blocking=False)
        if m is None:
            break
        batch.append(m)
    return batch


class StatusTexts:
    """Reassemble MAVLink 2 chunked STATUSTEXTs (pymavlink delivers the
    chunks as they come): ``feed(msg)`` returns the whole text once its
    last chunk arrived (or at once for an unchunked one, ``id`` 0), else
    None. A chunk whose text is shorter than 50 bytes ends its text."""

    def __init__(self) -> None:
        self.parts: dict[tuple[int, int, int], dict[int, str]] = {}

    def feed(self, m: Message) -> Optional[str]:
        text = m.text if isinstance(m.text, str) else m.text.decode(errors="replace")
        cid = getattr(m, "id", 0) or 0
        if cid == 0:
            return text
        key = (m.get_srcSystem(), m.get_srcComponent(), cid)
        self.parts.setdefault(key, {})[getattr(m, "chunk_seq", 0)] = text
        if len(text.encode()) >= 50:
            return None
        chunks = self.parts.pop(key)
        return "".join(chunks[k] for k in sorted(chunks))


def recv_statustext(conn: Conn, timeout: float = 5.0,
                    cond: Optional[Callable[[str], bool]] = None) -> Optional[str]:
    """The next whole STATUSTEXT (chunks joined) satisfying ``cond``, or
    None after ``timeout`` wall seconds."""
    joiner = StatusTexts()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = recv(conn, "STATUSTEXT", max(0.0, deadline - time.monotonic()))
        if m is None:
            return None
        text = joiner.feed(m)
        if text is not None and (cond is None or cond(text)):
            return text
    return None


def send_attitude_target(conn: Conn, q: Sequence[float], thrust: float = 0.5, type_mask: int = 7,
                         time_boot_ms: int = 0,
                         body_rates: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
    """SET_ATTITUDE_TARGET as MAVSDK's set_attitude sends it (type_mask 7:
    body rates ignored; thrust is ignored by the trim guidance)."""
    conn.mav.set_attitude_target_send(
        time_boot_ms, conn.target_system, 1, type_mask,
        [float(x) for x in q], *body_rates, thrust)


def smooth_ramp(t: float, ramp: float) -> float:
    """0 → 1 over ``ramp`` seconds (half cosine), 1 after."""
    if ramp <= 0 or t >= ramp:
        return 1.0
    if t <= 0:
        return 0.0
    return 0.5 * (1.0 - math.cos(math.pi * t / ramp))


def scroll_target(t: float, alpha_amp: float = 0.1, beta_amp: float = 0.2,
                  period: float = 15.0, ramp: float = 3.0,
                  alpha0: float = 0.0) -> tuple[float, float]:
    """A multiaxis NPAS scroll: alpha = alpha0 + r(t) alpha_amp sin(wt),
    beta = r(t) beta_amp cos(wt), r a smooth ramp-in (so the target starts
    at the level trim and its rate stays bounded)."""
    r = smooth_ramp(t, ramp)
    w = 2 * math.pi / period
    return alpha0 + r * alpha_amp * math.sin(w * t), r * beta_amp * math.cos(w * t)


@dataclass
class Sample:
    """One MORPHWING_MORPH_STATE sample of a flown profile."""
    wall: float            # wall seconds since the profile started
    sim: float             # simulation time (time_boot_ms), s
    t: float               # profile time: simulation seconds since the start
    target_alpha: float    # what the vehicle reports as requested, rad
    target_beta: float
    alpha: float           # achieved
    beta: float
    clamped: int
    # The setpoints sent before it, newest first, as (alpha, beta, t): the
    # profile time t each was sent at; the last REQUEST_HISTORY of them.
    recent: tuple = ()

    @property
    def sent_alpha(self) -> float:
        """What the client sent last before this sample, rad (0 if nothing)."""
        return self.recent[0][0] if self.recent else 0.0

    @property
    def sent_beta(self) -> float:
        return self.recent[0][1] if self.recent else 0.0


# How many of the setpoints sent a sample keeps (``Sample.recent``).
REQUEST_HISTORY = 8


def fly_profile(conn: Conn, profile: Callable[[float], tuple], duration: float,
                rate_hz: float = 20.0, on_sample: Optional[Callable[["Sample"], None]] = None,
                start_offboard: bool = True, stop_hold: bool = True,
                speedup: float = 1.0, path: Optional[tuple[float, float]] = None,
                ) -> tuple[list["Sample"], Optional[Message]]:
    """Stream SET_ATTITUDE_TARGET for ``profile(t) -> (alpha, beta)`` at
    ``rate_hz`` for ``duration`` seconds, entering OFFBOARD after the
    first setpoints (and back to HOLD at the end), and collect the
    MORPHWING_MORPH_STATE telemetry (the dialect must be loaded).

    ``t``, ``duration`` and ``rate_hz`` are in simulation time, read from
    the vehicle's telemetry (``time_boot_ms`` of the latest ATTITUDE or
    morph state, as ArduPilot's autotest keeps time): the same call flies
    the same profile in real time and at any ``--speedup``. ``speedup``
    only bounds the wall time the call may take (``duration / speedup``
    plus 10 s) should the telemetry stop.

    ``path`` is the (heading, climb) the (alpha, beta) targets are relative
    to. By default, with ``start_offboard``, it is read from the vehicle
    (:func:`flight_path`, then every LOCAL_POSITION_NED until the OFFBOARD
    request, one asked for two setpoints before it), so a second maneuver
    after the first, which turned the vehicle, flies relative to the path
    the vehicle freezes at entry; a
    caller already in OFFBOARD passes the path it entered on (default north
    and level).

    Returns (samples, offboard_ack)."""
    follow_path = path is None and start_offboard
    if path is None:
        path = (0.0, 0.0)
        if start_offboard:
            path = flight_path(conn)
            if path is None:
                raise RuntimeError("fly_profile: no LOCAL_POSITION_NED from the vehicle:"
                                   " cannot tell the flight path to fly relative to")
    samples = []
    w0 = time.monotonic()
    wall_limit = duration / max(speedup, 1e-9) + 10.0
    ack = None
    n_sent = 0
    t_start = None   # simulation time of the first telemetry, s
    next_send = 0.0  # profile time of the next setpoint
    types = ["ATTITUDE", "MORPHWING_MORPH_STATE", "COMMAND_ACK", "LOCAL_POSITION_NED"]
    t = 0.0
    recent: list[tuple[float, float, float]] = []  # the last REQUEST_HISTORY sent, newest first
    while time.monotonic() - w0 < wall_limit:
        # Everything already received first: the setpoint is then computed
        # for the newest simulation time, not for a backlog's.
        batch = recv_batch(conn, types)
        if not batch:
            continue
        for m in batch:
            if m.get_type() == "COMMAND_ACK":
                if m.command == mavlink.MAV_CMD_DO_SET_MODE and ack is None:
                    ack = m
                continue
            if m.get_type() == "LOCAL_POSITION_NED":
                if follow_path and n_sent < 5:  # the path until OFFBOARD
                    path = path_of_velocity(m.vx, m.vy, m.vz)
                continue
            sim = m.time_boot_ms * 1e-3
            if t_start is None:
                t_start = sim
            t = max(t, sim - t_start)
            if m.get_type() != "MORPHWING_MORPH_STATE":
                continue
            s = Sample(time.monotonic() - w0, sim, sim - t_start, m.target_alpha,
                       m.target_beta, m.alpha, m.beta, m.clamped, tuple(recent))
            samples.append(s)
            if on_sample:
                on_sample(s)
        if t_start is None:
            continue
        if t >= duration:
            break
        if t >= next_send:
            sent = profile(t)
            a_, b_, r_ = (tuple(sent) + (0.0,))[:3]  # (alpha, beta[, roll])
            send_attitude_target(conn, target_quaternion(a_, b_, r_, *path))
            recent = [(a_, b_, t)] + recent[:REQUEST_HISTORY - 1]
            n_sent += 1
            next_send += 1.0 / rate_hz
            if next_send <= t:  # fell behind (a telemetry gap): no burst
                next_send = t + 1.0 / rate_hz
            if follow_path and n_sent == 3:
                # The path again just before the OFFBOARD request (the
                # answer updates it in the loop above): it moves in HOLD.
                send_command(conn, mavlink.MAV_CMD_REQUEST_MESSAGE,
                             mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
            if start_offboard and n_sent == 5:
                send_command(conn, mavlink.MAV_CMD_DO_SET_MODE, BASE_MODE_CUSTOM,
                             PX4_MAIN_OFFBOARD)
    if stop_hold:
        set_mode(conn, PX4_MAIN_AUTO, PX4_SUB_LOITER)
    return samples, ack


def tracking_errors(samples: Sequence["Sample"], skip: float = 0.0,
                    rate: tuple[float, float] = (0.0, 0.0), window: float = 2.0,
                    steady_jump: float = 0.0, depth: int = 3) -> dict[str, float]:
    """Tracking of a flown profile, over the samples after ``skip`` seconds
    of profile (simulation) time: a dict of floats (rad).

    - ``alpha_max``/``beta_max``/``*_rms``: |achieved - reported target|.
    - ``req_*_max``: |reported target - setpoint sent|, against the nearest
      (in both axes at once) of the ``depth`` newest setpoints sent before
      the sample: the newest may still be in flight. ``req_depth_max``: how
      far back (0 = the newest) the nearest one was, at most.
    - ``*_excess_max``: with ``rate`` (bounds on the profile's alpha and
      beta rates, rad/s), how far each error exceeds the target *jumps* in
      the preceding ``window`` seconds. The reported target moving by more
      than twice ``rate`` x the sample spacing is a jump: the setpoint
      stream stopped for a while (a client descheduled for g seconds of
      wall clock is K g seconds of flight at --speedup K) and a jump J
      leaves a transient of up to J, in both axes (the guidance couples
      them). Without jumps the excess is the plain error.
      ``jumps``/``jump_max``: how many samples followed jumps of more than
      ``steady_jump`` in all, the largest allowance; ``*_rms_steady``: the
      RMS over the other samples (steady: no jump, or jumps too small to
      matter, precedes them).
    """
    sel = [s for s in samples if s.t >= skip]
    if not sel:
        return {}
    ea = [s.alpha - s.target_alpha for s in sel]
    eb = [s.beta - s.target_beta for s in sel]

    def req(s: Sample) -> tuple[float, float, int]:
        """(|d alpha|, |d beta|, index) of the nearest of the newest sent."""
        sent = s.recent[:depth] or [(0.0, 0.0)]
        d = [(abs(s.target_alpha - x[0]), abs(s.target_beta - x[1]), i)
             for i, x in enumerate(sent)]
        return min(d, key=lambda e: max(e[0], e[1]))

    matched = [req(s) for s in sel]
    ra = [m[0] for m in matched]
    rb = [m[1] for m in matched]
    allow: list[float] = []
    n_jump, jump_max = 0, 0.0
    jumps: list[tuple[float, float]] = []  # (t, size)
    prev = None
    for s in sel:
        if prev is not None:
            dt = max(s.t - prev.t, 0.0)
            ja = abs(s.target_alpha - prev.target_alpha) - 2 * rate[0] * dt - 1e-4
            jb = abs(s.target_beta - prev.target_beta) - 2 * rate[1] * dt - 1e-4
            j = max(ja, 0.0) + max(jb, 0.0)
            if any(r > 0 for r in rate) and j > 0:
                jumps.append((s.t, j))
        prev = s
        a = sum(j for t, j in jumps if s.t - window < t <= s.t)
        allow.append(a)
        if a > steady_jump:
            n_jump += 1
        jump_max = max(jump_max, a)
    steady = [i for i, a in enumerate(allow) if a <= steady_jump] or [0]
    rms = lambda xs: math.sqrt(sum(x * x for x in xs) / len(xs))
    return {
        "n": len(sel),
        "alpha_max": max(map(abs, ea)), "alpha_rms": rms(ea),
        "beta_max": max(map(abs, eb)), "beta_rms": rms(eb),
        "alpha_excess_max": max(abs(e) - a for e, a in zip(ea, allow)),
        "beta_excess_max": max(abs(e) - a for e, a in zip(eb, allow)),
        "req_alpha_max": max(ra), "req_beta_max": max(rb),
        "req_depth_max": max(m[2] for m in matched),
        "jumps": n_jump, "jump_max": jump_max,
        "alpha_rms_steady": rms([ea[i] for i in steady]),
        "beta_rms_steady": rms([eb[i] for i in steady]),
    }


def write_csv(path: Path, samples) -> None:
    import csv
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["wall_s", "sim_s", "t_s", "sent_alpha", "sent_beta", "target_alpha",
                    "target_beta", "alpha", "beta", "clamped"])
        for s in samples:
            w.writerow([f"{s.wall:.4f}", f"{s.sim:.4f}", f"{s.t:.4f}", s.sent_alpha, s.sent_beta,
                        s.target_alpha, s.target_beta, s.alpha, s.beta, s.clamped])


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """The example scripts' --help: the description as written, every
    option's default shown."""
