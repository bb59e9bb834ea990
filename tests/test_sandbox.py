"""The sandbox of a graded kernel (bubblewrap), tried from inside as a submission would.

Each check runs a few lines of Python in the sandbox exactly as the grader
builds it (:func:`scara_lab.exercises._sandbox.kernel_command`) and reads what
they print: no network, only the working copy and /tmp writable, the course's
``instructor/``, the submissions and the grader's output not visible, a
process started to outlive the sandbox gone when it ends, the limits that the
graded kernel sets effective.  Where bubblewrap is missing the checks skip
(``make test`` installs it), except under CI, where they fail.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import nbformat
import psutil
import pytest

from scara_lab.exercises import _sandbox
from scara_lab.exercises.__main__ import main
from scara_lab.exercises.grade import GradeError, grade, grade_notebook

ROOT = Path(__file__).resolve().parents[1]

try:
    _sandbox.check()
    MISSING = None
except _sandbox.SandboxUnavailable as exc:
    MISSING = str(exc)

needs_bwrap = pytest.mark.skipif(MISSING is not None and os.environ.get("CI") != "true",
                                 reason=f"no sandbox here: {MISSING}")


def sandboxed(code: str, hidden=(), timeout: float = 60) -> dict:
    """Run ``code`` in a sandbox; it must print one JSON object, returned here."""
    work = Path(tempfile.mkdtemp(prefix="scara_test_work_"))
    ipc = Path(tempfile.mkdtemp(prefix="scara_test_ipc_"))
    with _sandbox.sandbox_user() as uid:
        _sandbox.hand_over(work, uid)
        _sandbox.hand_over(ipc, uid)
        cmd = _sandbox.kernel_command([sys.executable, "-c", code], work=work, ipc=ipc,
                                      hidden=list(hidden), uid=uid)
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@needs_bwrap
def test_no_network_not_even_the_hosts_loopback():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]
    try:
        out = sandboxed(f"""
import json, socket
try:
    socket.create_connection(("127.0.0.1", {port}), timeout=3)
    print(json.dumps({{"connected": True}}))
except OSError as exc:
    print(json.dumps({{"connected": False, "error": type(exc).__name__}}))
""")
    finally:
        server.close()
    assert out == {"connected": False, "error": "ConnectionRefusedError"}


@needs_bwrap
def test_only_the_working_copy_and_tmp_are_writable_and_instructor_is_not_there(tmp_path):
    secret = tmp_path / "grades"
    secret.mkdir()
    (secret / "grades.csv").write_text("x")
    instructor = ROOT / "instructor"
    import scara_lab
    package = Path(scara_lab.__file__).resolve().parent
    out = sandboxed(f"""
import json, os, sys
def writable(folder):
    try:
        with open(os.path.join(folder, "probe.txt"), "w") as f:
            f.write("x")
        return True
    except OSError:
        return False
print(json.dumps({{
    "instructor": os.path.exists({str(instructor)!r}),
    "grades": os.path.exists({str(secret)!r}),
    "shadow": os.path.exists("/etc/shadow"), "root_home": os.listdir("/root") if
        os.path.isdir("/root") else None,
    "cwd": writable(os.getcwd()), "tmp": writable("/tmp"),
    "package": writable({str(package)!r}), "prefix": writable(sys.prefix),
    "env": sorted(os.environ), "uid": os.getuid()}}))
""", hidden=[secret])
    assert out["instructor"] is False and out["grades"] is False and out["shadow"] is False
    assert out["cwd"] and out["tmp"] and not out["package"] and not out["prefix"]
    assert "HOME" in out["env"] and not {"SSH_AUTH_SOCK", "GITHUB_TOKEN"} & set(out["env"])
    assert out["uid"] != 0


@needs_bwrap
def test_a_process_started_to_outlive_the_sandbox_is_gone_when_it_ends():
    marker = f"scara-outlive-{uuid.uuid4().hex}"
    out = sandboxed(f"""
import json, subprocess, sys
p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)", {marker!r}],
                     start_new_session=True)
print(json.dumps({{"started": p.pid}}))
""")
    assert out["started"]
    time.sleep(0.5)
    alive = [p for p in psutil.process_iter(["cmdline"]) if marker in (p.info["cmdline"] or [])]
    assert alive == []


@needs_bwrap
def test_the_process_limit_holds_in_the_sandbox():
    # Set by the graded kernel inside the sandbox; effective because a root grader runs each
    # sandbox as a user of its own (root's processes are never counted).
    out = sandboxed("""
import json, os, resource, time
from scara_lab.exercises._graded_kernel import _limit
_limit(resource.RLIMIT_NPROC, 20)
kids = []
try:
    for _ in range(60):
        pid = os.fork()
        if pid == 0:
            time.sleep(5)
            os._exit(0)
        kids.append(pid)
except OSError:
    pass
for k in kids:
    os.kill(k, 9)
print(json.dumps({"forked": len(kids)}))
""")
    assert 5 < out["forked"] < 20


def _notebook(path: Path, *sources: str) -> Path:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(s) for s in sources]
    nbformat.write(nb, path)
    return path


@needs_bwrap
def test_the_graded_kernel_refuses_10_gb_processes_and_floods_and_goes_on(tmp_path):
    path = _notebook(tmp_path / "hog_ex01_kinematics_and_timing.ipynb",
                     "import numpy as np\nblock = np.ones(10 * 2**30 // 8)",
                     "import subprocess\nsubprocess.run(['true'])",
                     "import os\nos.fork()",
                     "for _ in range(30):\n    print('x' * 100_000)",
                     "def ik(x, y, l1, l2, elbow='right'):\n    return 0.0, 0.0")
    g = grade_notebook(path, tmp_path, timeout=60, cell_timeout=20)
    assert g.status == "ok"
    notes = " ".join(g.notes)
    assert "cell 1 raised MemoryError" in notes
    assert "cell 2 raised PermissionError: subprocess.Popen is not allowed" in notes
    assert "cell 3 raised PermissionError: os.fork is not allowed" in notes
    assert "printed more than" in notes                  # the grader keeps a bounded output
    rows = {r["exercise"]: r for r in g.rows}
    assert rows["ik"]["points"] == 0 and "expected (theta1, theta2)" in rows["ik"]["message"]


def test_without_bubblewrap_grade_refuses_and_says_how_to_install_it(tmp_path, monkeypatch,
                                                                     capsys):
    monkeypatch.setattr(_sandbox, "_bwrap", lambda: None)
    _notebook(tmp_path / "x_ex01_kinematics_and_timing.ipynb", "x = 1")
    with pytest.raises(GradeError, match="apt-get install bubblewrap.*--unsafe"):
        grade(tmp_path, None, log=None)
    assert main(["grade", str(tmp_path), "--out", str(tmp_path / "g.csv")]) == 2
    assert "bubblewrap" in capsys.readouterr().err and not (tmp_path / "g.csv").exists()
    # --unsafe grades anyway (with the grader's rights), and says so.
    lines = []
    grades = grade(tmp_path, None, log=lines.append, unsafe=True, timeout=30, cell_timeout=15)
    assert "UNSAFE" in lines[0] and grades[0].status == "ok"
    assert all(r["points"] == 0 for r in grades[0].rows)
