"""Unit tests of the morphwing_client package itself: no vehicle, no network.

The attitude helpers are checked against the aerodynamic angles' own
definitions (alpha = atan2(w, u), beta = asin(v / V) of the air velocity in
body axes), not against each other; the parameter encoding against PX4's
bytewise rule; the STATUSTEXT joiner and the tracking metrics on made-up
messages and samples with known answers; the type hints by mypy.
"""

from __future__ import annotations

import math
import random
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

import morphwing_client as mc
from morphwing_client import mavlink


def dcm(q):
    """Body-to-NED rotation matrix of the quaternion (w, x, y, z)."""
    w, x, y, z = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]


def body_angles(q, heading, climb):
    """(alpha, beta) of a flight along the path (heading, climb) for the
    attitude q: the path velocity rotated into body axes."""
    v_ned = [math.cos(climb) * math.cos(heading), math.cos(climb) * math.sin(heading),
             -math.sin(climb)]
    r = dcm(q)
    u, v, w = (sum(r[i][j] * v_ned[i] for i in range(3)) for j in range(3))
    return math.atan2(w, u), math.asin(v / math.sqrt(u * u + v * v + w * w))


def test_target_quaternion_means_the_aerodynamic_angles_on_any_path():
    rng = random.Random(1)
    for _ in range(200):
        alpha, beta = rng.uniform(-0.5, 0.5), rng.uniform(-0.6, 0.6)
        heading, climb = rng.uniform(-math.pi, math.pi), rng.uniform(-0.5, 0.5)
        q = mc.target_quaternion(alpha, beta, 0.0, heading, climb)
        assert abs(math.fsum(c * c for c in q) - 1.0) < 1e-12
        a, b = body_angles(q, heading, climb)
        assert abs(a - alpha) < 1e-9 and abs(b - beta) < 1e-9, (alpha, beta, a, b)


def test_euler_and_quaternion_are_inverse():
    rng = random.Random(2)
    for _ in range(200):
        e = (rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1))
        back = mc.euler_from_quat(mc.quat_from_euler(*e))
        assert all(abs(x - y) < 1e-9 for x, y in zip(e, back)), (e, back)
    # The product composes rotations: yaw then pitch is one 3-2-1 rotation.
    q = mc.quat_mul(mc.quat_from_euler(0, 0, 0.7), mc.quat_from_euler(0, 0.3, 0))
    assert all(abs(x - y) < 1e-12 for x, y in zip(q, mc.quat_from_euler(0, 0.3, 0.7)))


def test_path_of_velocity():
    assert mc.path_of_velocity(25, 0, 0) == (0.0, 0.0)
    h, g = mc.path_of_velocity(0, 10, -10)
    assert abs(h - math.pi / 2) < 1e-12 and abs(g - math.pi / 4) < 1e-12
    assert mc.path_of_velocity(0, 0, 0) == (0.0, 0.0)


@pytest.mark.parametrize("v", [0, 1, -1, 7, 21196, 2**31 - 1, -(2**31)])
def test_integer_parameters_are_bytewise(v):
    f = mc.int_to_param_float(v)
    assert mc.param_float_to_int(f) == v
    msg = SimpleNamespace(param_type=mavlink.MAV_PARAM_TYPE_INT32, param_value=f)
    assert mc.param_value(msg) == v
    real = SimpleNamespace(param_type=mavlink.MAV_PARAM_TYPE_REAL32, param_value=2.5)
    assert mc.param_value(real) == 2.5


def test_named_modes_and_commands():
    assert mc.MODE_HOLD == 50593792 and mc.MODE_OFFBOARD == 393216  # PX4's values
    assert mc.BASE_MODE_CUSTOM == 129
    assert mavlink.MAV_CMD_DO_SET_MODE == 176
    ids = [i for i, _ in mc.DEFAULT_STREAMS]
    assert len(ids) == len(set(ids)) and mc.MORPH_STATE_ID in ids


def test_profiles():
    assert mc.smooth_ramp(-1, 3) == 0.0 and mc.smooth_ramp(3, 3) == 1.0
    assert abs(mc.smooth_ramp(1.5, 3) - 0.5) < 1e-12
    xs = [mc.smooth_ramp(t / 10, 3) for t in range(31)]
    assert all(b >= a for a, b in zip(xs, xs[1:]))
    assert mc.scroll_target(0.0, alpha0=0.05) == (0.05, 0.0)
    a, b = mc.scroll_target(15.0 / 4 + 15.0, alpha_amp=0.1, beta_amp=0.2, period=15.0)
    assert abs(a - 0.1) < 1e-12 and abs(b) < 1e-12


def statustext(text, cid=0, seq=0, src=(1, 1)):
    return SimpleNamespace(text=text, id=cid, chunk_seq=seq,
                           get_srcSystem=lambda: src[0], get_srcComponent=lambda: src[1])


def test_statustext_chunks_are_joined():
    j = mc.StatusTexts()
    assert j.feed(statustext("short")) == "short"
    whole = "Offboard refused: no attitude setpoints (stream them first), then OFFBOARD"
    parts = [whole[:50], whole[50:]]
    assert j.feed(statustext(parts[0], cid=7, seq=0)) is None
    # Another sender's chunk with the same id does not mix in.
    assert j.feed(statustext("x" * 50, cid=7, seq=0, src=(2, 1))) is None
    assert j.feed(statustext(parts[1], cid=7, seq=1)) == whole


def sample(t, target, achieved, recent):
    return mc.Sample(wall=t, sim=t, t=t, target_alpha=target[0], target_beta=target[1],
                     alpha=achieved[0], beta=achieved[1], clamped=0, recent=tuple(recent))


def test_tracking_errors_on_known_samples():
    # Constant offset 0.01 in alpha, the vehicle a setpoint behind.
    sent = [(0.1 + 0.001 * k, -0.05, 0.05 * k) for k in range(40)]
    samples = []
    for k in range(2, 40):
        recent = list(reversed(sent[:k + 1]))[:mc.REQUEST_HISTORY]
        target = sent[k - 1][:2]
        samples.append(sample(0.05 * k, target, (target[0] + 0.01, target[1]), recent))
    e = mc.tracking_errors(samples)
    assert abs(e["alpha_max"] - 0.01) < 1e-12 and abs(e["alpha_rms"] - 0.01) < 1e-12
    assert e["beta_max"] == 0.0
    assert e["req_alpha_max"] < 1e-12 and e["req_depth_max"] == 1
    # Only the newest counted: the one-setpoint lag shows as a request error.
    e1 = mc.tracking_errors(samples, depth=1)
    assert abs(e1["req_alpha_max"] - 0.001) < 1e-12 and e1["req_depth_max"] == 0
    # A jump: the excess beyond it stays the plain offset.
    jumped = samples[:10] + [sample(s.t, (s.target_alpha + 0.05, s.target_beta),
                                    (s.alpha + 0.05, s.beta), s.recent) for s in samples[10:]]
    e2 = mc.tracking_errors(jumped, rate=(0.01, 0.01))
    assert e2["jumps"] > 0 and e2["jump_max"] > 0.04
    assert abs(e2["alpha_excess_max"] - 0.01) < 1e-9


def test_load_dialect_refuses_a_dialect_of_other_ids(tmp_path):
    fake = tmp_path / "fake_dialect.py"
    fake.write_text("MAVLINK_MSG_ID_MORPHWING_MORPH_STATE = 25001\n"
                    "MAV_CMD_MORPHWING_STEP = 44000\nMAV_CMD_MORPHWING_RESET = 44001\n")
    with pytest.raises(RuntimeError, match="MORPHWING_MORPH_STATE = 25001"):
        mc.load_dialect(fake, install=False)


def test_type_hints_check():
    src = Path(mc.__file__)
    r = subprocess.run([sys.executable, "-m", "mypy", "--ignore-missing-imports",
                        "--no-error-summary", str(src)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
