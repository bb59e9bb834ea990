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
stopped server, a malformed answer) raises one :class:`TransferError` that
names the host, the port, the file and the cause.

The server is deliberately strict: it serves regular files inside its
folder only (no ``..``, no absolute paths elsewhere, no symbolic link that
leads out of the folder, no directories, no trailing ``/``) and refuses
uploads.  It survives hostile traffic: every datagram on its port is checked
before tftpy parses it, a malformed one is answered with a TFTP error packet
(or dropped, for an error packet) and logged, never fatal; at most
``max_sessions`` transfers run at once, each given up after ``retries``
timeouts without progress, and each transfer's socket and file are closed
when it ends.  The course uses it on the loopback interface (``127.0.0.1``)
only.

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
import selectors
import socket
import stat
import struct
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterator

import tftpy
from tftpy.TftpContexts import TftpContextServer
from tftpy.TftpPacketTypes import TftpPacketRRQ
from tftpy.TftpShared import TftpException, TftpTimeoutExpectACK

from .._validate import as_folder, as_int, as_path, as_scalar, as_text

__all__ = ["TransferError", "TftpServerError", "TftpService", "serve", "fetch",
           "parse_address", "MAX_SESSIONS"]

# tftpy reports every refused request at ERROR level; without a handler of
# its own Python would print those on stderr in the middle of a lesson.
# An application that configures logging still sees them, and ours.
logging.getLogger("tftpy").addHandler(logging.NullHandler())
log = logging.getLogger(__name__)
log.addHandler(logging.NullHandler())

BLOCK_SIZE = 512          # RFC 1350's data block; tftpy's default
DEFAULT_PORT = 69         # RFC 1350's well-known port
#: Transfers a server runs at once by default; each holds a socket and an open file.
MAX_SESSIONS = 32
#: The largest ``max_sessions`` (two descriptors each: far below the usual 1024).
MAX_SESSIONS_LIMIT = 256
MAX_REQUEST = 512         # RFC 2347: a request packet is at most 512 bytes
MIN_BLKSIZE, MAX_BLKSIZE = 8, 65464   # RFC 2348 (65464 + 4 header bytes fit one datagram)
MAX_TIMEOUT = 3600.0      # s; tftpy adds a timeout to the clock, an absurd one overflows time_t
MAX_RETRIES = 100

# RFC 1350's error codes that the server sends.
_NOT_DEFINED, _NOT_FOUND, _ACCESS, _ILLEGAL, _UNKNOWN_TID, _OPTIONS = 0, 1, 2, 4, 5, 8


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


class TftpServerError(OSError):
    """The TFTP server stopped by itself while its ``with`` block ran (raised at its end)."""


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
    max_sessions : int
        How many transfers it runs at once; more requests are refused as busy.
    """

    folder: Path
    host: str
    port: int
    max_sessions: int
    _server: "_Server" = field(repr=False)
    _thread: threading.Thread = field(repr=False)

    def url(self, filename: str) -> str:
        """The file's address as the controller takes it, ``tftp://host:port/filename``."""
        return f"tftp://{self.host}:{self.port}/{filename}"

    @property
    def running(self) -> bool:
        """Whether the server answers requests (alive, not stopping, not failed)."""
        return (self._thread.is_alive() and not self._server.stopping
                and self._server.failure is None)

    @property
    def failure(self) -> BaseException | None:
        """What stopped the server by itself, or None (a stopped or running server)."""
        return self._server.failure

    @property
    def stats(self) -> dict[str, int]:
        """Counts so far: ``active`` transfers, ``served`` files, ``refused`` datagrams,
        transfers ``timed_out`` (the client went silent) and ``aborted`` (an error)."""
        return {"active": len(self._server.sessions), **self._server.counts}

    def stop(self, timeout: float = 5.0) -> None:
        """Stop taking requests, let running transfers end, and join the thread.

        A transfer still running after ``timeout`` s is dropped.
        """
        if not self._thread.is_alive():
            return
        self._server.stop(now=False)
        self._thread.join(timeout)
        if self._thread.is_alive():
            self._server.stop(now=True)
            self._thread.join(timeout)


def _check_common(host: object, port: object, lowest_port: int, timeout: object,
                  retries: object) -> tuple[str, int, float, int]:
    """The arguments :func:`serve` and :func:`fetch` share, checked and named."""
    host = as_text("host", host, "an address such as '127.0.0.1' or a host name")
    any_port = " (0: any free port)" if lowest_port == 0 else ""
    port = as_int("port", port, minimum=lowest_port, maximum=65535,
                  what=f"an integer in {lowest_port}..65535{any_port}")
    timeout = as_scalar("timeout", timeout, positive=True, unit="s", high=MAX_TIMEOUT)
    retries = as_int("retries", retries, minimum=1, maximum=MAX_RETRIES,
                     what=f"a positive integer (at most {MAX_RETRIES})")
    return host, port, timeout, retries


# ---------------------------------------------------------------------- the server's checks
class _Refusal(Exception):
    """A datagram the server does not serve: the TFTP error to answer (code None: drop it)."""

    def __init__(self, code: int | None, message: str) -> None:
        super().__init__(message)
        self.code, self.message = code, message


def _digits(value: str, lo: int, hi: int | None = None) -> int | None:
    """``value`` as a whole number within ``lo..hi`` (hi None: clamp nothing), or None."""
    if not (value.isascii() and value.isdigit()) or len(value) > 12:
        return None
    n = int(value)
    return n if n >= lo and (hi is None or n <= hi) else None


def _parse_request(data: bytes) -> tuple[str, dict[str, object]]:
    """The file name and the options for tftpy of a request on the server's port.

    Every check tftpy's own parser lacks is made here, so tftpy only ever
    sees a read request it can handle: ASCII, NUL-terminated strings, a known
    mode, option pairs without duplicates and with values in range.

    Raises
    ------
    _Refusal
        With the TFTP error code and message to answer.
    """
    if len(data) < 2:
        raise _Refusal(_ILLEGAL, f"a {len(data)}-byte datagram is not a TFTP packet")
    opcode = int.from_bytes(data[:2], "big")
    if opcode == 5:
        raise _Refusal(None, "an error packet on the server's port (not answered: RFC 1350)")
    if opcode == 2:
        raise _Refusal(_ACCESS, "this server is read-only: uploads are refused")
    if opcode != 1:
        raise _Refusal(_ILLEGAL, f"opcode {opcode} on the server's port: a transfer starts "
                                 f"with a read request (opcode 1)")
    if len(data) > MAX_REQUEST:
        raise _Refusal(_ILLEGAL, f"a request of {len(data)} bytes (at most {MAX_REQUEST}, "
                                 f"RFC 2347)")
    if not data.endswith(b"\0"):
        raise _Refusal(_ILLEGAL, "the request does not end with a NUL byte")
    try:
        name, mode, *opts = data[2:-1].decode("ascii").split("\0")
    except UnicodeDecodeError:
        raise _Refusal(_ILLEGAL, "the request holds bytes that are not ASCII "
                                 "(RFC 1350: netascii strings)") from None
    except ValueError:
        raise _Refusal(_ILLEGAL, "the request names no transfer mode") from None
    if not all(text.isprintable() for text in (name, mode, *opts)):
        raise _Refusal(_ILLEGAL, "the request holds control characters")
    if not name:
        raise _Refusal(_NOT_FOUND, "the request names no file")
    if mode.lower() not in ("octet", "netascii"):
        raise _Refusal(_ILLEGAL, f"transfer mode {mode!r}: this server sends octet (a "
                                 f"netascii request gets the same bytes)")
    if len(opts) % 2:
        raise _Refusal(_OPTIONS, f"option {opts[-1]!r} has no value")
    options: dict[str, object] = {}
    seen: set[str] = set()
    for key, value in zip(opts[::2], opts[1::2]):
        k = key.lower()                   # RFC 2347: option names are case-insensitive
        if not k or k in seen:
            raise _Refusal(_OPTIONS, f"option {key!r} is empty or appears twice")
        seen.add(k)
        if k == "blksize":
            n = _digits(value, MIN_BLKSIZE)
            if n is None:
                raise _Refusal(_OPTIONS, f"blksize {value!r}: a whole number of bytes from "
                                         f"{MIN_BLKSIZE} (RFC 2348)")
            options["blksize"] = min(n, MAX_BLKSIZE)    # a larger wish gets the largest block
        elif k == "tsize":
            if _digits(value, 0) is None:
                raise _Refusal(_OPTIONS, f"tsize {value!r}: a whole number (RFC 2349)")
            options["tsize"] = "0"        # tftpy answers with the file's size
        elif k == "timeout":
            if _digits(value, 1, 255) is None:
                raise _Refusal(_OPTIONS, f"timeout {value!r}: 1..255 s (RFC 2349)")
            # Not negotiated: the server keeps its own timeout (RFC 2347 lets it ignore one).
        # Any other option is ignored, as RFC 2347 asks.
    return name, options


def _open_inside(folder: Path, requested: str) -> BinaryIO | None:
    """The regular file ``requested`` names inside ``folder``, opened for reading, or None.

    TFTP names are relative to the server's root; a leading ``/`` is dropped
    as most servers do.  Empty, ``.`` and ``..`` components are refused (so is
    a trailing ``/``: ``small.txt/`` is not the file ``small.txt``); the name
    is resolved with symbolic links followed and must still lie inside the
    (resolved) folder; the file is opened without following a last link and
    without blocking (a FIFO would hang the server) and must be regular.
    """
    name = requested.replace("\\", "/").lstrip("/")
    parts = name.split("/")
    if not name or any(part in ("", ".", "..") for part in parts):
        return None
    try:
        path = folder.joinpath(*parts).resolve(strict=True)
    except (OSError, RuntimeError, ValueError):       # missing, loop of links, bad name
        return None
    if path != folder and folder not in path.parents:
        return None
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            return None
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _read_session_problem(data: bytes) -> str | None:
    """Why a datagram from the client of a download is not an ACK or ERROR tftpy can parse."""
    if len(data) < 4:
        return f"a {len(data)}-byte packet (an ACK has 4 bytes)"
    opcode = int.from_bytes(data[:2], "big")
    if opcode == 4:
        return None if len(data) == 4 else f"an ACK of {len(data)} bytes (RFC 1350: 4)"
    if opcode == 5:
        return None
    return f"opcode {opcode} during a download (the client sends ACKs, or an ERROR)"


def _error_packet(code: int, message: str) -> bytes:
    return struct.pack("!HH", 5, code) + message.encode("ascii", "replace")[:400] + b"\0"


# ---------------------------------------------------------------------- the server
@dataclass
class _Session:
    """One download: tftpy's context (its socket, file and state) and our clock on it."""

    ctx: TftpContextServer
    client: tuple[str, int]
    last: float                  # monotonic time of the last progress or resend
    tries: int = 0               # timeouts in a row without progress


class _Server:
    """The listen loop: tftpy's per-transfer state machine, driven by our checked loop.

    tftpy's own ``TftpServer.listen`` lets any exception of its packet parser
    (``ValueError``, ``UnicodeDecodeError``, ``struct.error``) or of a send end
    the loop, keeps every session until it times out and ``select()``\\ s on all
    of them (which fails beyond 1024 descriptors).  Here each datagram is
    checked before tftpy parses it and handled in its own ``try``; the number
    of sessions is bounded; and the loop waits on a :mod:`selectors` selector.
    """

    def __init__(self, folder: Path, host: str, port: int, timeout: float, retries: int,
                 max_sessions: int, private_root: str) -> None:
        self.folder, self.host, self.timeout, self.retries = folder, host, timeout, retries
        self.max_sessions, self.private_root = max_sessions, private_root
        self.sessions: dict[tuple[str, int], _Session] = {}
        self.counts = {"served": 0, "refused": 0, "timed_out": 0, "aborted": 0}
        self.failure: BaseException | None = None
        self.stopping = False
        self._now = False
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError as exc:
            self.sock.close()
            raise OSError(exc.errno, f"cannot start a TFTP server on {host}:{port}: "
                                     f"{exc.strerror or exc}") from exc
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self.selector = selectors.DefaultSelector()
        self.selector.register(self.sock, selectors.EVENT_READ, None)
        self.selector.register(self._wake_r, selectors.EVENT_READ, "wake")

    # -- the loop ------------------------------------------------------------
    def serve(self) -> None:
        """The server thread: run until stopped; any failure of the loop itself is kept."""
        try:
            while not self._now and not (self.stopping and not self.sessions):
                wait = min([s.last + self.timeout for s in self.sessions.values()],
                           default=time.monotonic() + 1.0) - time.monotonic()
                for key, _ in self.selector.select(min(max(wait, 0.0), 1.0)):
                    if key.data is None:
                        self._drain()
                    elif key.data == "wake":
                        with contextlib.suppress(OSError):
                            self._wake_r.recv(64)
                    else:
                        self._on_session(key.data)
                self._expire(time.monotonic())
        except BaseException as exc:          # kept for the with block, which raises it
            self.failure = exc
            log.error("TFTP server on %s:%d stopped: %r", self.host, self.port, exc)
        finally:
            self._close()

    def stop(self, now: bool) -> None:
        """Ask the loop to stop (``now``: drop running transfers) and wake it."""
        self.stopping = True
        self._now = self._now or now
        with contextlib.suppress(OSError):
            self._wake_w.send(b"\0")

    def _close(self) -> None:
        for session in list(self.sessions.values()):
            self._end(session, "the server stopped", count=None)
        for sock in (self.sock, self._wake_r, self._wake_w):
            with contextlib.suppress(Exception):
                self.selector.unregister(sock)
            sock.close()
        self.selector.close()

    # -- requests on the server's port ----------------------------------------
    def _drain(self) -> None:
        for _ in range(64):                   # a burst, then the sessions get their turn
            try:
                data, client = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:            # e.g. an ICMP error reported on the socket
                log.warning("TFTP %s:%d: receive failed: %s", self.host, self.port, exc)
                return
            try:
                self._on_request(data, client)
            except Exception as exc:          # never fatal: log it, tell the client
                log.exception("TFTP %s:%d: request from %s:%d failed", self.host, self.port,
                              *client)
                self._refuse(self.sock, client, _NOT_DEFINED, f"server error: {exc}")

    def _refuse(self, sock: socket.socket, client: tuple[str, int], code: int | None,
                message: str) -> None:
        self.counts["refused"] += 1
        log.warning("TFTP %s:%d: refused a datagram from %s:%d: %s", self.host, self.port,
                    client[0], client[1], message)
        if code is not None:
            with contextlib.suppress(OSError):
                sock.sendto(_error_packet(code, message), client)

    def _on_request(self, data: bytes, client: tuple[str, int]) -> None:
        try:
            name, options = _parse_request(data)
        except _Refusal as r:
            return self._refuse(self.sock, client, r.code, r.message)
        if client in self.sessions:           # a client's resent request: its transfer answers
            log.info("TFTP %s:%d: repeated request from %s:%d ignored", self.host, self.port,
                     *client)
            return None
        if self.stopping:
            return self._refuse(self.sock, client, _NOT_DEFINED, "the server is stopping")
        if len(self.sessions) >= self.max_sessions:
            return self._refuse(self.sock, client, _NOT_DEFINED,
                                f"server busy: {len(self.sessions)} transfers running "
                                f"(at most {self.max_sessions}); try again later")
        fileobj = _open_inside(self.folder, name)
        if fileobj is None:
            return self._refuse(self.sock, client, _NOT_FOUND,
                                f"file not found: {name!r} (or not a file inside the folder "
                                f"served)")
        ctx = None
        try:
            ctx = TftpContextServer(client[0], client[1], self.timeout, self.private_root,
                                    dyn_file_func=lambda *args, **kwargs: fileobj,
                                    upload_open=None, retries=self.retries)
            ctx.sock.bind((self.host, 0))     # the transfer's socket on our address only
            ctx.sock.setblocking(False)
            pkt = TftpPacketRRQ()
            pkt.filename, pkt.mode, pkt.options = "/".join(
                p for p in name.replace("\\", "/").split("/") if p), "octet", options
            ctx.metrics.start_time = ctx.last_update = time.time()
            ctx.state = ctx.state.handle(pkt, client[0], client[1])   # sends OACK or block 1
        except BaseException:
            if ctx is not None:
                ctx.end()                     # its socket and the file
            fileobj.close()
            raise
        session = _Session(ctx, client, time.monotonic())
        self.sessions[client] = session
        self.selector.register(ctx.sock, selectors.EVENT_READ, session)
        log.info("TFTP %s:%d: sending %r to %s:%d", self.host, self.port, name, *client)
        return None

    # -- a transfer's own socket ------------------------------------------------
    def _on_session(self, session: _Session) -> None:
        ctx = session.ctx
        try:
            data, peer = ctx.sock.recvfrom(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            return self._end(session, f"receive failed: {exc}")
        if peer != (ctx.address, ctx.tidport):
            # RFC 1350: a packet from another transfer ID gets an error; the transfer goes on.
            return self._refuse(ctx.sock, peer, _UNKNOWN_TID, "unknown transfer ID")
        problem = _read_session_problem(data)
        if problem is not None:
            self._refuse(ctx.sock, peer, _ILLEGAL, problem)
            return self._end(session, problem, count="aborted")
        block = ctx.next_block
        try:
            ctx.state = ctx.state.handle(ctx.factory.parse(data), *peer)
        except TftpTimeoutExpectACK:          # the client repeats an old ACK: resend now
            session.last = -float("inf")
            return None
        except TftpException as exc:          # the client's ERROR, too many duplicates...
            return self._end(session, str(exc), count="aborted")
        except Exception as exc:              # never fatal: a bug or an OS error on a send
            log.exception("TFTP %s:%d: transfer to %s:%d failed", self.host, self.port, *peer)
            self._refuse(ctx.sock, peer, _NOT_DEFINED, f"server error: {exc}")
            return self._end(session, repr(exc), count="aborted")
        if ctx.state is None:
            return self._end(session, "complete", count="served")
        if ctx.next_block != block:           # progress: the clock and the tries start again
            session.last, session.tries = time.monotonic(), 0
        return None

    def _expire(self, now: float) -> None:
        for session in list(self.sessions.values()):
            if now - session.last < self.timeout:
                continue
            session.tries += 1
            if session.tries >= self.retries:
                self._end(session, f"no answer after {session.tries} timeouts of "
                                   f"{self.timeout:g} s", count="timed_out")
                continue
            try:
                session.ctx.state.resendLast()
                session.last = now
            except Exception as exc:
                self._end(session, f"resend failed: {exc}", count="aborted")

    def _end(self, session: _Session, why: str, count: str | None = "aborted") -> None:
        """Close the transfer's socket and file (always), count it and log why."""
        self.sessions.pop(session.client, None)
        with contextlib.suppress(Exception):
            self.selector.unregister(session.ctx.sock)
        try:
            session.ctx.end()
        except Exception:
            session.ctx.sock.close()
            if session.ctx.fileobj is not None:
                session.ctx.fileobj.close()
        if count is not None:
            self.counts[count] += 1
        level = logging.INFO if count in ("served", None) else logging.WARNING
        log.log(level, "TFTP %s:%d: transfer to %s:%d ended: %s", self.host, self.port,
                *session.client, why)


@contextlib.contextmanager
def serve(
    folder: str | os.PathLike,
    host: str = "127.0.0.1",
    port: int = 0,
    timeout: float = 1.0,
    retries: int = 3,
    max_sessions: int = MAX_SESSIONS,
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
        resends a block (at most 3600).
    retries : int
        Timeouts in a row without progress after which the server gives a
        transfer up (1..100): a silent client holds its transfer for about
        ``timeout * retries`` s.
    max_sessions : int
        Transfers running at once (1..256, default :data:`MAX_SESSIONS`); a
        request beyond them is refused with "server busy".

    Yields
    ------
    TftpService
        With ``port``, ``host``, ``folder``, ``url(name)``, ``running``,
        ``stats`` and ``stop()``.

    Raises
    ------
    ValueError
        ``folder`` is not an existing folder, or a bad ``host``, ``port``,
        ``timeout``, ``retries`` or ``max_sessions``.
    OSError
        The port cannot be bound (in use, not allowed).
    TftpServerError
        At the end of the ``with`` block, if the server stopped by itself
        while it ran (its cause chained); a server stopped by ``stop()`` or
        by the block's end is no error.

    Notes
    -----
    Every datagram on the server's port is checked before tftpy sees it
    (opcode, NUL-terminated ASCII strings, the mode, the options and their
    values: see docs/controller.md); a malformed one is answered with a TFTP
    error packet and logged to the ``scara_lab.robot_side.transfer`` logger.
    Each download then runs on tftpy's state machine with its own socket,
    bound to ``host``.  Uploads are refused with TFTP's "access violation".
    """
    root = as_folder("folder", folder, "to serve").resolve()
    host, port, timeout, retries = _check_common(host, port, 0, timeout, retries)
    max_sessions = as_int("max_sessions", max_sessions, minimum=1, maximum=MAX_SESSIONS_LIMIT)

    with tempfile.TemporaryDirectory(prefix="scara_tftp_root_") as private_root:
        # tftpy is given an empty private root, so it never finds a file of its own; every
        # file it sends is the one _open_inside opened.
        server = _Server(root, host, port, timeout, retries, max_sessions, private_root)
        thread = threading.Thread(target=server.serve, name=f"tftp-server-{root.name}",
                                  daemon=True)
        thread.start()
        service = TftpService(root, host, server.port, max_sessions, server, thread)
        try:
            yield service
        except BaseException as exc:
            service.stop()
            if server.failure is not None:
                exc.add_note(f"(the TFTP server on {host}:{server.port} had stopped by itself: "
                             f"{server.failure!r})")
            raise
        service.stop()
        if server.failure is not None:
            raise TftpServerError(f"the TFTP server on {host}:{server.port} stopped by itself "
                                  f"while the with block ran: {server.failure!r}"
                                  ) from server.failure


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
        found" or another TFTP error, a malformed answer, or a network error.
    ValueError
        Bad arguments (``filename`` must be printable ASCII, as TFTP's
        netascii strings are), or ``dest``'s folder does not exist.
    """
    filename = as_text("filename", filename)
    if not (filename.isascii() and filename.isprintable()):
        raise ValueError(f"`filename` must be printable ASCII (a TFTP name is a netascii "
                         f"string), got {filename!r}")
    host, port, timeout, retries = _check_common(host, port, 1, timeout, retries)
    target = as_path("dest", dest)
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
    except (struct.error, UnicodeError, ValueError, TypeError) as exc:
        # tftpy's parser on a malformed packet from the server (or from whoever answered).
        raise TransferError(host, port, filename,
                            f"malformed packet from the server ({type(exc).__name__}: {exc})"
                            ) from None
