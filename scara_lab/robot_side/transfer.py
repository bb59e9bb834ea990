"""TFTP between the workstation and the robot's controller (section 4 of the paper).

In the paper the workstation (Matlab) runs the TFTP *server* and the robot's
control cabinet (XOberon) is the *client* that downloads the reference or
coefficient file before it runs it.  Here both ends use :mod:`tftpy`:

* :func:`serve` runs a read-only server over one folder in a background
  thread, as a context manager;
* :func:`fetch` is the controller's download.  It writes to a temporary
  file in the destination's folder and moves it into place only when the
  transfer is complete, so a failed download leaves no partial file.

Every failure of :func:`fetch` (no answer, missing file, refused request,
stopped server) raises one :class:`TransferError` that names the host, the
port, the file and the cause.

The server is deliberately strict: it serves regular files inside its
folder only (no ``..``, no absolute paths elsewhere, no symbolic link that
leads out of the folder, no directories) and refuses uploads.  The course
uses it on the loopback interface (``127.0.0.1``) only.

Examples
--------
>>> import pathlib, tempfile
>>> from scara_lab.robot_side.transfer import fetch, serve
>>> with tempfile.TemporaryDirectory() as tmp:
...     src = pathlib.Path(tmp, "srv"); src.mkdir()
...     _ = (src / "traj.ref").write_bytes(b"0 0 0 0 0 0 0 0\\n")
...     with serve(src) as server:
...         out = fetch("127.0.0.1", server.port, "traj.ref", pathlib.Path(tmp, "got.ref"))
...     out.read_bytes()
b'0 0 0 0 0 0 0 0\\n'
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import stat
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterator

import numpy as np
import tftpy

from .._validate import as_scalar

__all__ = ["TransferError", "TftpService", "serve", "fetch", "parse_address"]

# tftpy reports every refused request at ERROR level; without a handler of
# its own Python would print those on stderr in the middle of a lesson.
# An application that configures logging still sees them.
logging.getLogger("tftpy").addHandler(logging.NullHandler())

BLOCK_SIZE = 512          # RFC 1350's data block; tftpy's default
DEFAULT_PORT = 69         # RFC 1350's well-known port


class TransferError(OSError):
    """A TFTP transfer failed: names the host, the port, the file and the cause.

    Attributes
    ----------
    host : str
    port : int
    filename : str
    cause : str
        What went wrong, in words (``"timeout"``, ``"file not found"``…).
    """

    def __init__(self, host: str, port: int, filename: str, cause: str) -> None:
        self.message = f"TFTP download of {filename!r} from {host}:{port} failed: {cause}"
        super().__init__(self.message)
        self.host, self.port, self.filename, self.cause = host, int(port), filename, cause

    def __str__(self) -> str:       # OSError's own would print "[Errno None] ..." for a filename
        return self.message

    def __reduce__(self):           # keep the four fields through pickling
        return (type(self), (self.host, self.port, self.filename, self.cause))


@dataclass
class TftpService:
    """A running TFTP server (what :func:`serve` yields).

    Attributes
    ----------
    folder : Path
        The folder it serves (resolved).
    host : str
        The address it listens on.
    port : int
        The UDP port it listens on (the real one when ``port=0`` was asked).
    """

    folder: Path
    host: str
    port: int
    _server: tftpy.TftpServer = field(repr=False)
    _thread: threading.Thread = field(repr=False)

    def url(self, filename: str) -> str:
        """The file's address as the controller takes it, ``tftp://host:port/filename``."""
        return f"tftp://{self.host}:{self.port}/{filename}"

    @property
    def running(self) -> bool:
        """Whether the server thread is still answering."""
        return self._thread.is_alive()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop taking requests, let running transfers end, and join the thread.

        A transfer still running after ``timeout`` s is dropped.
        """
        if not self._thread.is_alive():
            return
        self._server.stop(now=False)
        _wake(self.host, self.port)
        self._thread.join(timeout)
        if self._thread.is_alive():
            self._server.stop(now=True)
            _wake(self.host, self.port)
            self._thread.join(timeout)


def _wake(host: str, port: int) -> None:
    """Send one stray datagram so the server's ``select`` returns now.

    A stopping tftpy server discards traffic on its main port, so this only
    shortens the wait for its next loop (otherwise up to its timeout).
    """
    with contextlib.suppress(OSError), socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(b"\0", (host, port))


def _check_common(host: object, port: object, lowest_port: int, timeout: object,
                  retries: object) -> tuple[str, int, float, int]:
    """The arguments :func:`serve` and :func:`fetch` share, checked and named."""
    if not isinstance(host, str) or not host:
        raise ValueError(f"`host` must be a non-empty string (an address such as "
                         f"'127.0.0.1' or a host name), got {host!r}")
    if isinstance(port, (bool, np.bool_)) or not isinstance(port, (int, np.integer)) \
            or not lowest_port <= port <= 65535:
        any_port = " (0: any free port)" if lowest_port == 0 else ""
        raise ValueError(f"`port` must be an integer in {lowest_port}..65535{any_port}, "
                         f"got {port!r}")
    timeout = as_scalar("timeout", timeout, positive=True, unit="s")
    if isinstance(retries, (bool, np.bool_)) or not isinstance(retries, (int, np.integer)) \
            or retries < 1:
        raise ValueError(f"`retries` must be a positive integer, got {retries!r}")
    return host, int(port), timeout, int(retries)


def _as_path(name: str, value: object) -> Path:
    if not isinstance(value, (str, os.PathLike)) or not str(value):
        raise ValueError(f"`{name}` must be a path (str or os.PathLike), got {value!r}")
    return Path(value)


def _resolve_inside(folder: Path, requested: str) -> Path | None:
    """The regular file ``requested`` names inside ``folder``, or None.

    TFTP names are relative to the server's root; a leading ``/`` is
    dropped as most servers do.  The name is resolved with symbolic links
    followed, and must still lie inside the (resolved) folder.
    """
    name = requested.replace("\\", "/").lstrip("/")
    if not name or "\0" in name:
        return None
    try:
        path = (folder / name).resolve(strict=True)
    except (OSError, RuntimeError):          # missing, loop of links, bad name
        return None
    if path != folder and folder not in path.parents:
        return None
    try:
        if not stat.S_ISREG(path.stat().st_mode):
            return None
    except OSError:
        return None
    return path


@contextlib.contextmanager
def serve(
    folder: str | os.PathLike,
    host: str = "127.0.0.1",
    port: int = 0,
    timeout: float = 1.0,
    retries: int = 3,
) -> Iterator[TftpService]:
    """Serve the files of ``folder`` over TFTP while the ``with`` block runs.

    Parameters
    ----------
    folder : path
        An existing folder; only regular files inside it are served.
    host : str
        Address to listen on (the course uses the loopback ``127.0.0.1``).
    port : int
        UDP port; 0 (default) lets the system pick a free one, which the
        yielded object's ``port`` then tells.
    timeout : float
        Seconds the server waits for a client's acknowledgement before it
        resends a block.
    retries : int
        Resends before the server gives a transfer up.

    Yields
    ------
    TftpService
        With ``port``, ``host``, ``folder``, ``url(name)`` and ``stop()``.

    Raises
    ------
    ValueError
        ``folder`` is not an existing folder, or a bad ``host``, ``port``,
        ``timeout`` or ``retries``.
    OSError
        The port cannot be bound (in use, not allowed).

    Notes
    -----
    tftpy is given an empty private root and a function that opens the
    requested file, so every request goes through :func:`_resolve_inside`
    (tftpy's own check stops ``..`` but follows symbolic links and would
    try to open a directory).  Uploads are refused with TFTP's "access
    violation".
    """
    root = _as_path("folder", folder)
    if not root.is_dir():
        raise ValueError(f"`folder` must be an existing folder to serve, got {str(folder)!r}")
    root = root.resolve()
    host, port, timeout, retries = _check_common(host, port, 0, timeout, retries)

    def open_requested(name: str, raddress: str | None = None, rport: int | None = None):
        path = _resolve_inside(root, name)
        if path is None:
            return None                       # tftpy answers "file not found"
        try:
            return open(path, "rb")
        except OSError:
            return None

    with tempfile.TemporaryDirectory(prefix="scara_tftp_root_") as private_root:
        server = tftpy.TftpServer(
            private_root, dyn_file_func=open_requested, upload_open=lambda path, context: None
        )
        failure: list[BaseException] = []

        def listen() -> None:
            try:
                server.listen(host, port, timeout=timeout, retries=retries)
            except BaseException as exc:      # reported to the caller below
                failure.append(exc)

        thread = threading.Thread(target=listen, name=f"tftp-server-{root.name}", daemon=True)
        thread.start()
        while not server.is_running.wait(0.01):
            if not thread.is_alive():
                break
        if failure or not server.is_running.is_set():
            thread.join(1.0)
            cause = failure[0] if failure else RuntimeError("the server thread ended at once")
            raise OSError(f"cannot start a TFTP server on {host}:{port}: {cause}") from cause
        service = TftpService(root, host, int(server.listenport), server, thread)
        try:
            yield service
        finally:
            service.stop()


def parse_address(address: str) -> tuple[str, int, str]:
    """Split ``tftp://host[:port]/filename`` into ``(host, port, filename)``.

    Raises
    ------
    ValueError
        Not a ``tftp://`` address, or no file name or a bad port in it.
    """
    prefix = "tftp://"
    if not isinstance(address, str) or not address.lower().startswith(prefix):
        raise ValueError(f"a TFTP address must look like tftp://host:port/filename, "
                         f"got {address!r}")
    rest = address[len(prefix):]
    netloc, slash, filename = rest.partition("/")
    if not slash or not filename:
        raise ValueError(f"the TFTP address {address!r} names no file (tftp://host:port/filename)")
    host, colon, port_text = netloc.rpartition(":") if ":" in netloc else (netloc, "", "")
    if not host:
        raise ValueError(f"the TFTP address {address!r} names no host")
    if colon:
        if not port_text.isdigit() or not 0 < int(port_text) <= 65535:
            raise ValueError(f"the TFTP address {address!r} has a bad port {port_text!r} "
                             f"(valid: 1..65535)")
        port = int(port_text)
    else:
        port = DEFAULT_PORT
    return host, port, filename


def fetch(
    host: str,
    port: int,
    filename: str,
    dest: str | os.PathLike,
    timeout: float = 1.0,
    retries: int = 3,
) -> Path:
    """Download ``filename`` from a TFTP server to ``dest`` (the controller's side).

    Parameters
    ----------
    host, port : str, int
        The server.
    filename : str
        The name the server knows the file by.
    dest : path
        The local file to write, or an existing folder (the file then keeps
        its base name).  Written atomically: a temporary file in the same
        folder, moved into place with :func:`os.replace` once complete.
    timeout : float
        Seconds to wait for each packet from the server.
    retries : int
        Resends of the last packet before giving up; the longest silent
        wait is about ``timeout * retries`` s.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    TransferError
        Naming host, port, file and the cause: no answer (timeout, also what
        a stopped server looks like over UDP), the server's "file not
        found" or another TFTP error, or a network error.
    ValueError
        Bad arguments, or ``dest``'s folder does not exist.
    """
    if not isinstance(filename, str) or not filename:
        raise ValueError(f"`filename` must be a non-empty string, got {filename!r}")
    host, port, timeout, retries = _check_common(host, port, 1, timeout, retries)
    if timeout > 3600:        # tftpy adds it to the clock; an absurd one overflows time_t
        raise ValueError(f"`timeout` must be at most 3600 s per packet, got {timeout:g} s")
    target = _as_path("dest", dest)
    if target.is_dir():
        target = target / Path(filename.replace("\\", "/")).name
    if not target.parent.is_dir():
        raise ValueError(f"`dest`'s folder {str(target.parent)!r} does not exist")

    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as out:
            _download(host, port, filename, out, timeout, retries)
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp_name)
        raise
    return target


def _download(host: str, port: int, filename: str, out: BinaryIO, timeout: float,
              retries: int) -> None:
    """One tftpy download into the open file ``out``, errors turned into TransferError."""
    errors: list[tftpy.TftpPacketTypes.TftpPacketERR] = []

    def keep_errors(pkt) -> None:
        if isinstance(pkt, tftpy.TftpPacketTypes.TftpPacketERR):
            errors.append(pkt)

    try:
        client = tftpy.TftpClient(host, port)
        client.download(filename, out, packethook=keep_errors, timeout=timeout, retries=retries)
    except tftpy.TftpShared.TftpFileNotFoundError:
        raise TransferError(host, port, filename,
                            "file not found on the server (or not inside the folder it serves)"
                            ) from None
    except tftpy.TftpShared.TftpTimeout:
        raise TransferError(
            host, port, filename,
            f"timeout: no answer within {timeout:g} s after {retries} tries "
            f"(is the server running and listening on this port?)") from None
    except tftpy.TftpShared.TftpException as exc:
        if errors:
            err = errors[-1]
            text = err.errmsg.decode("ascii", "replace") if isinstance(err.errmsg, bytes) \
                else str(err.errmsg)
            cause = f"refused by the server with TFTP error {err.errorcode} ({text})"
            if err.errorcode in (2, 4):
                cause += "; a name outside the served folder is refused this way"
        else:
            cause = f"TFTP protocol error: {exc}"
        raise TransferError(host, port, filename, cause) from None
    except ConnectionRefusedError:
        raise TransferError(host, port, filename, "connection refused: no TFTP server is "
                                                  "listening on this port") from None
    except OSError as exc:
        raise TransferError(host, port, filename, f"network error: {exc}") from exc
