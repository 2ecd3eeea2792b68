"""Faults: garbage, truncation, bad CRC, unknown ids, MAVLink 1, wrong
targets, absurd setpoints, a command flood, a vanishing client, signing.
The vehicle must keep flying, answer what it should, count what it drops,
and never crash."""

from __future__ import annotations

import hashlib
import math
import random
import socket
import time

import pytest

import morphwing_client as mc
from morphwing_client import mavlink


def still_flying(c, seconds: float = 2.5):
    """Heartbeats keep coming and the attitude stays finite."""
    t0 = time.monotonic()
    hb = att = 0
    while time.monotonic() - t0 < seconds:
        m = mc.recv(c, ["HEARTBEAT", "ATTITUDE"], 1.5)
        assert m is not None, "vehicle went silent"
        if m.get_type() == "HEARTBEAT":
            hb += 1
        else:
            att += 1
            assert all(math.isfinite(x) for x in (m.roll, m.pitch, m.yaw))
            assert abs(m.roll) <= math.pi and abs(m.pitch) <= math.pi / 2
    assert hb >= 2 and att > 10


def raw_frame(mav, msg) -> bytes:
    return msg.pack(mav)


class PacedSocket:
    """A UDP socket that pauses 2 ms after every 50 datagrams (still
    ~25 000 a second): the tests count every malformed datagram the vehicle
    parses, so none may be lost to the kernel's receive buffer in a
    back-to-back burst (seen in CI at --speedup 50 with the kernel's default
    208 kB buffer: the last ~30 of ~800 datagrams dropped before the vehicle
    read them; the vehicle now asks for 4 MiB and counts kernel drops, and
    the pacing stays as a margin for machines that grant less)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.n = 0

    def sendto(self, data: bytes, dest) -> None:
        self.sock.sendto(data, dest)
        self.n += 1
        if self.n % 50 == 0:
            time.sleep(0.002)


def test_garbage_and_malformed(sitl, mav):
    v = sitl()
    c = mav(v)
    s = PacedSocket()
    dest = ("127.0.0.1", v.api_local)
    rng = random.Random(1)
    good = raw_frame(c.mav, c.mav.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    n_sent = 0
    for _ in range(300):  # random datagrams, some starting with a magic byte
        d = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
        if rng.random() < 0.5:
            d = bytes([0xFD]) + d
        s.sendto(d, dest)
        n_sent += 1
    for cut in range(1, len(good)):  # truncated
        s.sendto(good[:cut], dest)
    bad = bytearray(good)
    bad[-1] ^= 0xFF  # bad CRC
    for _ in range(20):
        s.sendto(bytes(bad), dest)
    # Unknown message id 24999 (v2 header, plausible payload, any CRC).
    unk = bytes([0xFD, 4, 0, 0, 7, 255, 190, 0xA7, 0x61, 0x00, 1, 2, 3, 4, 0, 0])
    for _ in range(10):
        s.sendto(unk, dest)
    # Wrong target system / component: ignored, counted.
    for _ in range(10):
        s.sendto(raw_frame(c.mav, c.mav.command_long_encode(
            99, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)), dest)
    # A good frame glued behind garbage in one datagram.
    s.sendto(b"\x00\x01garbage" + good, dest)
    still_flying(c)
    # It still answers.
    assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    st = mc.recv(c, "SYS_STATUS", 2)
    assert st.errors_comm > 0
    assert v.stop() == 0
    d = v.stats[0]["dropped"]
    print("dropped:", d, "wrong_target", v.stats[0]["wrong_target"])
    assert d["bad_crc"] >= 20
    assert d["truncated"] > 0 or d["garbage"] > 0
    assert d["unknown_id"] >= 10
    assert v.stats[0]["wrong_target"] >= 10
    assert v.stats[0]["resets"] == 0


def test_unpaced_burst_is_accounted_for(sitl, mav):
    """5000 datagrams back to back (~1 MB): the vehicle's 4 MiB receive
    buffer holds them, and whatever is lost anyway is counted: every
    datagram is either parsed, dropped by the vehicle's queue or dropped by
    the kernel (kernel_dropped, from /proc/net/udp), and all of it shows in
    SYS_STATUS.errors_comm."""
    v = sitl()
    c = mav(v)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dest = ("127.0.0.1", v.api_local)
    rng = random.Random(2)
    n = 5000
    junk = [bytes(rng.randrange(256) for _ in range(200)) for _ in range(50)]
    for i in range(n):
        s.sendto(b"\x00" + junk[i % 50], dest)  # never a magic byte first
    still_flying(c)
    assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    assert v.stop() == 0
    st = v.stats[0]
    print("burst: datagrams", st["datagrams"], "flood_dropped", st["flood_dropped"],
          "kernel_dropped", st["kernel_dropped"], "receive_buffer", st["receive_buffer"],
          "garbage", st["dropped"]["garbage"])
    assert st["receive_buffer"] > 212992  # beyond Linux's default rmem
    assert st["datagrams"] + st["flood_dropped"] + st["kernel_dropped"] >= n
    assert st["resets"] == 0


def test_mavlink1_frames_accepted(sitl, mav, dialect):
    v = sitl()
    c = mav(v)
    # A MAVLink 1 encoder (pymavlink without MAVLINK20 framing).
    m1 = dialect.MAVLink(None, srcSystem=255, srcComponent=190)
    m1.WIRE_PROTOCOL_VERSION = "1.0"
    f = m1.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(m1, force_mavlink1=True)
    assert f[0] == 0xFE
    c.port.sendto(f, ("127.0.0.1", v.api_local))
    ack = mc.recv(c, "COMMAND_ACK", 2, cond=lambda m: m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert v.stop() == 0
    assert v.stats[0]["v1_frames"] >= 1


def test_absurd_setpoints(sitl, mav):
    v = sitl()
    c = mav(v)
    bad_qs = [
        [float("nan"), 0, 0, 0], [float("inf"), 0, 0, 0], [0, 0, 0, 0],
        [1e30, 0, 0, 0], [2, 0, 0, 0], [-float("inf"), 1, 1, 1],
    ]
    for q in bad_qs * 5:
        mc.send_attitude_target(c, q)
    # Body-rate setpoints (MAVSDK set_attitude_rate: all-zero quaternion).
    for _ in range(5):
        mc.send_attitude_target(c, [0, 0, 0, 0], type_mask=128, body_rates=(0.1, 0, 0))
    # Absurd but unit attitude (upside down, 170 deg yaw) in OFFBOARD: the
    # guidance clamps to the trim space and reports it.
    q = mc.quat_from_euler(3.0, 1.4, 3.0)
    for _ in range(5):
        mc.send_attitude_target(c, q)
        time.sleep(0.05)
    assert mc.set_mode(c, mc.PX4_MAIN_OFFBOARD).result == mavlink.MAV_RESULT_ACCEPTED
    t0 = time.monotonic()
    clamped = False
    while time.monotonic() - t0 < 3 / v.speedup:  # 3 s of flight
        mc.send_attitude_target(c, q)
        m = mc.recv(c, "MORPHWING_MORPH_STATE", 0.1)
        if m is not None:
            assert all(math.isfinite(x) for x in (m.alpha, m.beta, m.airspeed))
            clamped |= bool(m.clamped)
    mc.set_mode(c, mc.PX4_MAIN_AUTO, mc.PX4_SUB_LOITER)
    # Absurd speeds.
    for u in (float("nan"), float("inf"), -1e9, 1e9, 0.0):
        assert mc.command_long(c, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, u).result == mavlink.MAV_RESULT_DENIED
    assert mc.set_param(c, "MW_AIRSPEED", float("nan")).param_value == pytest.approx(25.0)
    still_flying(c)
    assert v.stop() == 0
    s = v.stats[0]
    print("absurd setpoints: rejected", s["rejected_setpoints"], "clamped seen", clamped,
          "resets", s["resets"])
    assert s["rejected_setpoints"] >= len(bad_qs) * 5 + 5


def test_command_flood(sitl, mav):
    v = sitl()
    c = mav(v)
    n = 5000
    # A big receive buffer, or the kernel drops most ACKs at our end.
    mc.grow_receive_buffer(c, 16 << 20)
    for i in range(n):
        c.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM if i % 2 else 31999, 0, 1, 0, 0, 0, 0, 0, 0)
    acks = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < 5:
        m = c.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if m is None:
            break
        acks += 1
    print(f"flood: {n} commands, {acks} acks received")
    # UDP may drop in the kernel at either end (uncounted); the vehicle
    # must survive, answer again at once, and account for what it got.
    assert acks > 100
    still_flying(c)
    assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    assert v.stop() == 0
    s = v.stats[0]
    print("flood stats: commands", s["commands"], "flood_dropped", s["flood_dropped"])
    assert s["commands"] > 100 and s["resets"] == 0
    assert s["datagrams"] >= s["frames_received"] >= s["commands"]


def test_client_vanishes_and_returns(sitl, mav):
    v = sitl()
    # A client on the vehicle's own local port (no configured remote path):
    # it speaks from port A, vanishes, comes back from port B.
    for _ in range(2):
        c = mc.connect(f"udpout:127.0.0.1:{v.api_local}")
        c.mav.heartbeat_send(6, 8, 0, 0, 0)
        mc.wait_heartbeat(c, 5)
        assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
        c.close()
        time.sleep(0.5)
    assert v.stop() == 0
    assert len([p for p in v.stats[0]["peers"] if p.startswith("api:")]) >= 2


KEY = hashlib.sha256(b"morphwing-test").digest()


def test_signing(sitl, mav):
    v = sitl("--signing-passphrase", "morphwing-test")
    c = mav(v)
    # Unsigned: rejected (no ACK).
    assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=0.5, retries=2) is None
    # Wrong key: rejected.
    c.setup_signing(hashlib.sha256(b"wrong").digest(), sign_outgoing=True)
    assert mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=0.5, retries=2) is None
    # Right key: accepted, and the answers are signed.
    c.setup_signing(KEY, sign_outgoing=True)
    ack = mc.command_long(c, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert ack.get_signed()
    still_flying(c)
    assert v.stop() == 0
    d = v.stats[0]["dropped"]
    print("signing drops:", d)
    assert d["unsigned"] >= 2 and d["bad_signature"] >= 2
