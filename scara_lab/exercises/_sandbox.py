"""The sandbox a submission's kernel runs in: Debian's bubblewrap (``bwrap``).

:func:`kernel_command` wraps the graded kernel's command line so that the
kernel, and everything it starts,

- has no network (its own network namespace: not even loopback to the host);
  it talks to the grader over Unix sockets in a folder of its own;
- sees the Python installation, the installed packages and ``scara_lab``
  itself read-only, its own working copy of the notebook and a fresh
  ``/tmp`` writable, and nothing else of the machine: not the course's
  ``instructor/`` folder, not the other submissions, not the grader's output,
  not the home folders, not the grader's environment variables;
- runs as an unprivileged user (one of :data:`UID_RANGE`, each sandbox its
  own, when the grader is root; else the grader's own user in a user
  namespace), in its own PID namespace, with no capabilities and no way to
  gain any, in a session of its own: when the notebook's grading ends, its first process ends and the
  kernel takes every process of the namespace with it (also one started with
  ``start_new_session=True``); ``--die-with-parent`` does the same if the
  grader itself dies;
- has at most :data:`DEFAULT_MEMORY` bytes of address space and
  :data:`DEFAULT_PROCESSES` processes (set inside the namespace by the graded
  kernel, :mod:`scara_lab.exercises._graded_kernel`, before any of the
  notebook's code runs).

:func:`check` tries bubblewrap once and says how to install it when it is
missing or cannot create its namespaces.
"""

from __future__ import annotations

import contextlib
import functools
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path
from typing import Iterator

__all__ = ["DEFAULT_MEMORY", "DEFAULT_PROCESSES", "SandboxUnavailable", "check", "kernel_command",
           "INSTALL_HINT", "sandbox_user", "hand_over"]

DEFAULT_MEMORY = 2 * 1024**3         # bytes of address space per kernel
DEFAULT_PROCESSES = 64               # processes and threads per sandbox
INSTALL_HINT = ("install Debian's bubblewrap (as root: `apt-get install bubblewrap`; `make test` "
                "does it), or grade with --unsafe to run submissions with your own rights")

# What Python needs of /etc (no passwords, keys or host configuration).
_ETC = ("ld.so.cache", "ld.so.conf", "ld.so.conf.d", "localtime", "nsswitch.conf", "passwd",
        "group", "fonts", "alternatives", "ssl/certs", "mime.types")


#: The users a root grader runs its sandboxes as, one per sandbox running at a time.  Root's own
#: processes are exempt from the process limit (Linux never counts them against RLIMIT_NPROC,
#: not even in a user namespace), and a user of its own per sandbox keeps one notebook's
#: processes from counting against another's.  These users own nothing: what the kernel may
#: write is handed over to it (:func:`hand_over`).
UID_RANGE = range(60100, 60200)
_free_uids = list(UID_RANGE)
_uid_lock = threading.Lock()


@contextlib.contextmanager
def sandbox_user() -> Iterator[int | None]:
    """A uid for one sandbox while it runs (None when the grader is not root: its own)."""
    if os.geteuid() != 0:
        yield None
        return
    with _uid_lock:
        if not _free_uids:
            raise SandboxUnavailable(f"more than {len(UID_RANGE)} sandboxes at once")
        uid = _free_uids.pop(0)
    try:
        yield uid
    finally:
        with _uid_lock:
            _free_uids.append(uid)


def hand_over(path: Path, uid: int | None) -> None:
    """Let the sandbox's user ``uid`` write ``path`` (None: it is us already)."""
    if uid is not None:
        os.chown(path, uid, uid)


class SandboxUnavailable(RuntimeError):
    """bubblewrap is missing or cannot create its namespaces here."""


def _bwrap() -> str | None:
    return shutil.which("bwrap")


def _base_args(bwrap: str, root: bool) -> list[str]:
    if root:
        # bwrap as root: namespaces without a user namespace (the user changes for real
        # inside, see _inner); mount points made traversable for that user.
        args = [bwrap, "--unshare-ipc", "--unshare-pid", "--unshare-net", "--unshare-uts",
                "--unshare-cgroup-try"]
    else:
        args = [bwrap, "--unshare-all", "--uid", "1000", "--gid", "1000", "--cap-drop", "ALL"]
    args += ["--die-with-parent", "--new-session", "--clearenv",
             "--proc", "/proc", "--dev", "/dev", "--perms", "1777", "--tmpfs", "/tmp"]
    for top in ("usr", "bin", "sbin", "lib", "lib32", "lib64", "libx32"):
        path = Path("/") / top
        if path.is_symlink():
            args += ["--symlink", os.readlink(path), str(path)]
        elif path.is_dir():
            args += ["--ro-bind", str(path), str(path)]
    for name in _ETC:
        args += ["--ro-bind-try", f"/etc/{name}", f"/etc/{name}"]
    return args


def _inner(command: list[str], uid: int | None) -> list[str]:
    """As root, become ``uid`` for real, with no way back (no capabilities, no new privileges)."""
    if uid is None:
        return command
    return ["/usr/bin/setpriv", f"--reuid={uid}", f"--regid={uid}", "--clear-groups",
            "--inh-caps=-all", "--bounding-set=-all", "--no-new-privs"] + command


def _mount_points(paths: list[Path]) -> list[str]:
    """``--dir`` for the parents of each bind target (mode 0755, so the sandbox's user can
    walk to it: bwrap would make them 0700)."""
    made: list[str] = []
    for path in paths:
        for parent in reversed(path.parents):
            if str(parent) != "/" and str(parent) not in made and str(parent) not in (
                    "/usr", "/etc", "/tmp", "/proc", "/dev"):
                made.append(str(parent))
    out: list[str] = []
    for d in made:
        out += ["--perms", "0755", "--dir", d]
    return out


@functools.lru_cache(maxsize=None)
def _probe(bwrap: str) -> str | None:
    """None when bwrap runs a command in its namespaces here, else what went wrong."""
    try:
        root = os.geteuid() == 0
        done = subprocess.run(_base_args(bwrap, root) + ["--"] +
                              _inner(["/bin/true"], UID_RANGE[-1] if root else None),
                              capture_output=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{bwrap} could not run: {exc}"
    if done.returncode != 0:
        err = done.stderr.decode(errors="replace").strip().splitlines()
        return f"{bwrap} failed: {err[-1] if err else f'exit status {done.returncode}'}"
    return None


def check() -> str:
    """The path of a working ``bwrap``.

    Raises
    ------
    SandboxUnavailable
        Missing, or unable to create its namespaces (the message says how to
        install it, or that ``--unsafe`` grades without it).
    """
    bwrap = _bwrap()
    if bwrap is None:
        raise SandboxUnavailable(f"bubblewrap (bwrap) is not installed: {INSTALL_HINT}")
    problem = _probe(bwrap)
    if problem is not None:
        raise SandboxUnavailable(f"bubblewrap cannot create its sandbox here ({problem}): "
                                 f"{INSTALL_HINT}")
    return bwrap


def _readable_roots() -> list[Path]:
    """The Python installation, the environment's packages and the scara_lab package."""
    import scara_lab

    roots = {Path(sys.base_prefix), Path(sys.prefix), Path(sys.exec_prefix),
             Path(scara_lab.__file__).resolve().parent}
    for entry in sys.path:           # e.g. packages installed with --user or on PYTHONPATH
        p = Path(entry or ".").resolve()
        if p.is_dir() and ("site-packages" in p.parts or "dist-packages" in p.parts):
            roots.add(p)
    real = {Path(os.path.realpath(sys.executable)).parent.parent}
    roots |= real
    # Drop any root inside another: one bind each.
    out = []
    for r in sorted(roots, key=lambda p: len(p.parts)):
        if not any(r != o and o in r.parents for o in out):
            out.append(r)
    return out


def kernel_command(inner: list[str], *, work: Path, ipc: Path, hidden: list[Path] = (),
                   uid: int | None = None, bwrap: str | None = None) -> list[str]:
    """``inner`` (the graded kernel's command) inside the sandbox.

    Parameters
    ----------
    inner : list of str
        The kernel's command line (its first item the Python executable).
    work : Path
        The notebook's working copy, writable and the kernel's working folder.
    ipc : Path
        The folder of the kernel's connection file and Unix sockets (writable).
    hidden : list of Path
        Folders that must not be visible even if they lie inside a readable
        root (the grader's output folder, the submissions, ``instructor/``).
    uid : int, optional
        The user to run as (a root grader's, from :func:`sandbox_user`).
    bwrap : str, optional
        The bwrap executable (default: :func:`check`).
    """
    bwrap = bwrap or check()
    args = _base_args(bwrap, uid is not None)
    roots = _readable_roots()
    args += _mount_points(roots + [Path(work), Path(ipc)])
    for root in roots:
        args += ["--ro-bind", str(root), str(root)]
    for path in hidden:
        path = Path(path).resolve()
        if any(r == path or r in path.parents for r in _readable_roots()) and path.is_dir():
            args += ["--tmpfs", str(path)]
    args += ["--bind", str(work), str(work), "--bind", str(ipc), str(ipc), "--chdir", str(work),
             "--setenv", "HOME", str(work), "--setenv", "PATH", "/usr/bin:/bin",
             "--setenv", "LANG", "C.UTF-8", "--setenv", "MPLBACKEND", "Agg",
             "--setenv", "SCARA_LAB_GRADING", "1", "--setenv", "PYTHONDONTWRITEBYTECODE", "1",
             "--setenv", "JUPYTER_PLATFORM_DIRS", "1", "--setenv", "TMPDIR", "/tmp"]
    return args + ["--"] + _inner(inner, uid)
