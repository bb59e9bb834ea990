"""Trajectories and helpers shared by the controller-file tests (not collected by pytest).

Independent references: scipy's ``PPoly`` evaluation for the samples and for
joining random pieces of higher degree, ``numpy.savetxt``/``numpy.loadtxt`` for the text and a pure-Python CRC-32 for
the checksums.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
from hypothesis import strategies as st
from scipy.interpolate import PPoly

from scara_lab import (Scara, Trajectory, example_path, joint_path, natural_spline, trapezoidal,
                       virtual_point_spline)
from scara_lab import trapezoidal_path

ROBOT = Scara()
PATH = example_path()
Q = joint_path(PATH.t, PATH.poses, ROBOT)
TRAJECTORIES = {
    "natural": natural_spline(PATH.t, Q),
    "virtual": virtual_point_spline(PATH.t, Q),
    "trapezoidal": trapezoidal_path(PATH.t, Q, ROBOT),
    # Full-acceleration move: its duration is not a whole number of ticks.
    "point-to-point": trapezoidal(Q[0], Q[-1], ROBOT.velocity_limits, ROBOT.acceleration_limits),
}
KINDS = sorted(TRAJECTORIES)
REL = 5.0000001e-13          # documented: half a unit of the 13th significant digit


def as_cubic(c):
    """Coefficients as a file holds them: a piecewise quadratic (the trapezoid) gets a3 = 0."""
    c = np.asarray(c)
    return np.concatenate([np.zeros((4 - c.shape[0],) + c.shape[1:]), c]) if c.shape[0] < 4 else c


def exact(traj, t, nu=0):
    """scipy's own evaluation, not scara_lab's sampling."""
    return PPoly.__call__(traj, t, nu)


def tick_times(traj, dt=1e-3):
    n = int(np.ceil((traj.x[-1] - traj.x[0]) / dt - 1e-9)) + 1
    t = traj.x[0] + dt * np.arange(n)
    t[-1] = traj.x[-1]
    return t


def data_block(path: Path) -> bytes:
    raw = path.read_bytes()
    if not raw.startswith(b"#"):
        return raw
    return raw[raw.index(b"\n", raw.index(b"# header_crc32:")) + 1:]


def header_entries(path: Path) -> dict[str, str]:
    lines = [line for line in path.read_text().splitlines() if line.startswith("#")]
    return dict(line[2:].split(": ", 1) for line in lines)


def crc32_by_hand(data: bytes) -> int:
    """CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), bit by bit."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


def rewrite_header(raw: bytes, edits: dict[str, str]) -> bytes:
    """``raw`` with header values replaced (``None`` drops the key) and both CRCs recomputed.

    What an attacker who knows the format does: the CRCs then say nothing.
    """
    lines = raw.splitlines(keepends=True)
    head = [line for line in lines if line.startswith(b"#")]
    data = b"".join(lines[len(head):])
    out = []
    present = {line[2:].split(b":", 1)[0].decode() for line in head}
    for line in head[:-1]:
        key = line[2:].split(b":", 1)[0].decode()
        if key == "data_crc32":                   # keys the file lacks go in before the CRCs
            out += [f"# {k}: {v}\n".encode("utf-8") for k, v in edits.items()
                    if k not in present and v is not None]
        if key in edits:
            if edits[key] is None:
                continue
            line = f"# {key}: {edits[key]}\n".encode("utf-8")
        if key == "data_crc32" and "data_crc32" not in edits:
            line = f"# data_crc32: {zlib.crc32(data):08x}\n".encode()
        out.append(line)
    body = b"".join(out)
    return body + f"# header_crc32: {zlib.crc32(body):08x}\n".encode() + data


def leftovers(folder: Path, keep: tuple[str, ...] = ()) -> list[str]:
    """Hidden files a writer left behind (its temporaries)."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") and p.name not in keep)


def random_trajectory(draw_kind, n, spacing, scale, seed):
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(*spacing, n - 1))])
    q = np.cumsum(rng.normal(scale=scale, size=(n, 4)), axis=0)
    if draw_kind == "natural":
        return natural_spline(t, q)
    if draw_kind == "virtual":
        return virtual_point_spline(t, q)
    return trapezoidal_path(t, q, Scara(velocity_limits=[50.0] * 4,
                                        acceleration_limits=[500.0] * 4))


trajectory_args = st.tuples(st.sampled_from(["natural", "virtual", "trapezoidal"]),
                            st.integers(2, 6), st.sampled_from([(0.05, 0.3), (0.2, 1.0)]),
                            st.sampled_from([0.01, 0.3, 1.0]), st.integers(0, 2**32 - 1))


def polynomial_trajectory(degree: int, n: int = 5, seed: int = 0, spacing=(0.2, 0.6),
                          scale: float = 0.3) -> Trajectory:
    """A random C1 trajectory of ``degree`` (4 joints, ``n`` knots): random pieces, joined.

    Each segment's two lowest coefficients are the previous segment's end
    position and velocity, found by scipy's own evaluation of that segment.
    """
    rng = np.random.default_rng(seed)
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(*spacing, n - 1))])
    c = rng.normal(scale=scale, size=(degree + 1, n - 1, 4))
    c[degree, 0] = [0.2, 1.0, 0.1, 0.0]
    for i in range(1, n - 1):
        piece = PPoly(c[:, i - 1:i], x[i - 1:i + 1])
        c[degree, i], c[degree - 1, i] = piece(x[i]), piece(x[i], 1)
    return Trajectory.from_coefficients(c, x, f"degree-{degree}")


_MEASURED = r'''
import json, resource, sys, time, traceback
import numpy as np
import scara_lab
from scara_lab import controller_files
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
start = time.perf_counter()
result = None
try:
{code}
except Exception as exc:
    result = {{"error": type(exc).__name__, "message": str(exc)}}
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"extra_mb": (peak - base) / 1024, "peak_mb": peak / 1024,
                  "seconds": seconds, "result": result}}))
'''


def run_measured(code: str, timeout: float = 300.0, env: dict | None = None) -> dict:
    """Run ``code`` in a fresh Python: its peak memory above the imports (MB), time, ``result``.

    ``code`` may set ``result`` to anything JSON can hold; an exception becomes
    ``{"error": name, "message": text}``.
    """
    import json
    import os
    import subprocess
    import sys
    import textwrap
    script = _MEASURED.format(code=textwrap.indent(textwrap.dedent(code), "    "))
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])
