"""Bounded reading and atomic writing of controller files.

Reading: only regular files (a FIFO, a device or a socket is refused before a
byte is read, so nothing hangs and ``/dev/zero`` does not fill the memory),
the header line by line up to a bound, the data in blocks of whole lines,
each turned from CR LF into LF (a text-mode transfer) on the way.

Writing: the new file goes to a temporary file in the target's folder and is
renamed over the target once complete and flushed, so the target is always
the old file or the new one.  Where the filesystem supports it the temporary
file has no name until it is complete (Linux ``O_TMPFILE``, then ``linkat``),
so a writer killed even by SIGKILL leaves nothing behind; elsewhere it is
named ``.<name>.<pid>.<random>.scara-tmp``, SIGTERM removes it before the
process ends, and a later write to the same folder removes those of writers
that died (their process gone, the file untouched for a minute).  The
temporary name is shortened to fit the folder's name limit; an existing
target keeps its permission bits; a symbolic link is written through (its
target replaced, the link kept).  Several files can be put in place together
(:func:`commit`): if one rename fails, those already renamed are rolled back.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import signal
import stat
import threading
import time
from pathlib import Path
from typing import Iterator, Sequence

from .errors import ControllerFileError, Refusal

__all__ = ["FileReader", "AtomicFile", "commit", "terminate_cleanly", "remove_stale_temporaries"]

_BLOCK = 1 << 22                    # 4 MiB: the data are read and checked in blocks this size
_HEADER_BLOCK = 1 << 16
_TMP_SUFFIX = ".scara-tmp"
_TMP_NAME = re.compile(r"\..*\.([0-9]+)\.[0-9a-f]{8}" + re.escape(_TMP_SUFFIX))
_STALE_AFTER = 60.0                 # s without change before a dead writer's temporary goes
USE_O_TMPFILE = True                # (tests turn it off to exercise the named temporaries)


# ----------------------------------------------------------------------------- reading
class FileReader:
    """A controller file opened for reading: a regular file, read in bounded pieces.

    Raises
    ------
    ControllerFileError
        ``reason="unreadable"``: no such file, a folder, not a regular file, or
        an error of the operating system.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = path
        flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0)
        try:
            self._fd = os.open(path, flags)     # O_NONBLOCK: a FIFO opens without a writer
        except FileNotFoundError:
            raise ControllerFileError("no such file", path=path, reason="unreadable") from None
        except IsADirectoryError:
            raise self._unreadable("is a folder, not a file") from None
        except OSError as exc:
            raise self._unreadable(f"cannot be read: {exc.strerror or exc}") from None
        st = os.fstat(self._fd)
        if not stat.S_ISREG(st.st_mode):
            self.close()
            what = ("is a folder, not a file" if stat.S_ISDIR(st.st_mode) else
                    "is not a regular file (a FIFO, a device or a socket): a controller file "
                    "is read only from a regular file")
            raise self._unreadable(what)
        self.size = st.st_size
        self.consumed = 0                   # bytes read so far
        self._pending = bytearray()         # read but not yet handed out

    def _unreadable(self, what: str) -> ControllerFileError:
        return ControllerFileError(what, path=self.path, reason="unreadable")

    def __enter__(self) -> "FileReader":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    @property
    def pending(self) -> int:
        """Bytes read after the header but not yet handed out."""
        return len(self._pending)

    def first_data_line(self) -> bytes:
        """The start of the data up to its first LF (as far as already read)."""
        end = self._pending.find(b"\n")
        return bytes(self._pending if end < 0 else self._pending[:end])

    def read(self, n: int) -> bytes:
        """Up to ``n`` bytes (fewer only at the end of the file)."""
        parts, want = [], n
        while want > 0:
            try:
                part = os.read(self._fd, want)
            except OSError as exc:
                raise self._unreadable(f"cannot be read: {exc.strerror or exc}") from None
            if not part:
                break
            parts.append(part)
            want -= len(part)
        data = b"".join(parts)
        self.consumed += len(data)
        return data

    def header_lines(self, limit: int) -> Iterator[bytes]:
        """The leading ``#`` lines, one by one, LF-terminated (at most ``limit`` bytes in all).

        Raises :class:`Refusal` (row = the 0-based line) for a header cut
        inside a line, a carriage return inside a line, or a header longer
        than ``limit``.
        """
        buf, pos, row = bytearray(self.read(_HEADER_BLOCK)), 0, 0
        while True:
            if pos == len(buf):
                buf, pos = bytearray(self.read(_HEADER_BLOCK)), 0
                if not buf:
                    break
            if buf[pos] != 0x23:                                    # "#"
                break
            end = buf.find(b"\n", pos)
            while end < 0 and self.consumed <= limit:
                more = self.read(max(_HEADER_BLOCK, len(buf)))    # (doubling: linear in all)
                if not more:
                    raise Refusal("the header's last line is incomplete: the file was cut "
                                  "short", "truncated", row)
                del buf[:pos]
                pos = 0
                buf += more
                end = buf.find(b"\n")
            if end < 0 or self.consumed - len(buf) + end >= limit:
                raise Refusal(f"the header is longer than {limit // 2**20} MiB", "header", row)
            yield _lf(bytes(buf[pos:end + 1]), row)
            pos, row = end + 1, row + 1
        self._pending = buf[pos:]

    def data_blocks(self, limit: int, longest: int) -> Iterator[bytes | memoryview]:
        """The data after the header in blocks of whole lines, LF-terminated.

        A block is valid until the next one is asked for (it is a view of one
        reused buffer).  Raises :class:`Refusal` for a last line without its
        LF, a carriage return inside a line, or more than ``limit`` bytes of
        data; its row counts from the first line not yet handed out.  A line
        longer than ``longest`` bytes is handed out cut there, with an LF, for
        the caller to diagnose.
        """
        block = min(_BLOCK, max(self.size - self.consumed, 0) + len(self._pending) + 1)
        buf = bytearray(block + longest + 1)
        view = memoryview(buf)
        size = len(self._pending)
        buf[:size] = self._pending
        self._pending = bytearray()
        total = size
        while True:
            got = self._readinto(view[size:block + longest])
            total += got
            if total > limit:
                raise Refusal(f"more data than the file may hold ({limit} bytes)", "rows", None)
            size += got
            cut = buf.rfind(b"\n", 0, size) + 1
            if cut:
                yield _lf(view[:cut], 0) if buf.find(b"\r", 0, cut) >= 0 else view[:cut]
            rest = size - cut
            if not got:
                if rest:
                    raise Refusal(f"the last line is incomplete "
                                  f"({len(_lf(bytes(buf[cut:size]), 0, last=True))} characters "
                                  f"and no end of line): the file was cut short, e.g. by a "
                                  f"transfer that died", "truncated", 0)
                return
            if rest > longest:                  # no line is this long: stop reading on
                yield bytes(buf[cut:cut + longest]) + b"\n"
                raise Refusal(f"a line longer than {longest} characters", "format", 0)
            buf[:rest] = buf[cut:size]
            size = rest

    def _readinto(self, view: memoryview) -> int:
        """Fill ``view`` as far as the file goes; the bytes read."""
        done = 0
        while done < len(view):
            try:
                n = os.readv(self._fd, [view[done:]])
            except OSError as exc:
                raise self._unreadable(f"cannot be read: {exc.strerror or exc}") from None
            if not n:
                break
            done += n
        self.consumed += done
        return done


def _lf(data: bytes | memoryview, row: int, last: bool = False) -> bytes:
    """``data`` with CR LF turned into LF; a CR anywhere else is refused (row of that line)."""
    data = bytes(data)
    if b"\r" not in data:
        return data
    fixed = data.replace(b"\r\n", b"\n")
    at = fixed.find(b"\r")
    if at >= 0 and not (last and at == len(fixed) - 1):
        raise Refusal("a carriage return inside a line", "format", row + fixed.count(b"\n", 0, at))
    return fixed


# ----------------------------------------------------------------------------- writing
class _Terminated(BaseException):
    """SIGTERM arrived while a file was being written."""


@contextlib.contextmanager
def terminate_cleanly() -> Iterator[None]:
    """While writing: SIGTERM removes the temporary files, then ends the process as it would.

    Only in the main thread and only while SIGTERM has its default action (a
    program with its own handler keeps it).
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise _Terminated()
    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    except _Terminated:             # the writers' cleanup ran on the way out
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        raise                       # pragma: no cover - the process has ended
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


class AtomicFile:
    """A new version of ``path``, written to a temporary file and put in place by :func:`commit`."""

    def __init__(self, path: str | os.PathLike) -> None:
        path = Path(path)
        if path.is_symlink():                # write through the link, keep the link
            path = Path(os.path.realpath(path))
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", str(path))
        self.target = path
        folder = path.parent if str(path.parent) else Path(".")
        remove_stale_temporaries(folder)
        try:
            self._mode: int | None = stat.S_IMODE(os.stat(path).st_mode)
        except FileNotFoundError:
            self._mode = None
        self.temporary = _temporary_name(folder, path.name)
        self._named = False
        self._fd = None
        if USE_O_TMPFILE and hasattr(os, "O_TMPFILE") and os.path.isdir("/proc/self/fd"):
            try:
                self._fd = os.open(folder, os.O_TMPFILE | os.O_WRONLY | os.O_CLOEXEC, 0o666)
            except OSError as exc:
                if exc.errno not in (errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL):
                    raise
        if self._fd is None:
            self._fd = os.open(self.temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL
                               | getattr(os, "O_CLOEXEC", 0), 0o666)
            self._named = True
        try:
            if self._mode is not None:
                os.fchmod(self._fd, self._mode)
        except BaseException:
            self.discard()
            raise

    def write(self, data: bytes, offset: int | None = None) -> None:
        """Append ``data``, or write it at ``offset``."""
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view) if offset is None else os.pwrite(self._fd, view, offset)
            view = view[n:]
            offset = None if offset is None else offset + n

    def seek(self, offset: int) -> None:
        os.lseek(self._fd, offset, os.SEEK_SET)

    def _finish(self) -> None:
        """Flush to disk and give the temporary file its name."""
        os.fsync(self._fd)
        if not self._named:
            # linkat(AT_SYMLINK_FOLLOW) of the unnamed file (os.link passes the flag only
            # when given a folder descriptor).
            folder = os.open(self.temporary.parent, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            try:
                os.link(f"/proc/self/fd/{self._fd}", self.temporary.name, dst_dir_fd=folder,
                        follow_symlinks=True)
            finally:
                os.close(folder)
            self._named = True

    def _close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def discard(self) -> None:
        """Remove the temporary file (the target stays as it was)."""
        self._close()
        if self._named:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.temporary)
            self._named = False


def commit(files: Sequence[AtomicFile]) -> None:
    """Put every file in place, all or none: a failed rename rolls back those done before it.

    (A process killed between two renames leaves the first file new and the
    second old; the headers of a pair name each other's data CRC, so the
    mismatch shows when the pair is verified.)
    """
    backups: list[tuple[bool, Path | None]] = []     # (target existed, link to its old version)
    done: list[AtomicFile] = []
    try:
        for f in files:
            f._finish()
        for f in files[:-1]:
            existed, backup = f.target.exists(), _temporary_name(f.target.parent, f.target.name)
            try:
                os.link(f.target, backup)
            except OSError:
                backup = None
            backups.append((existed, backup))
        for f in files:
            os.replace(f.temporary, f.target)
            f._named = False
            done.append(f)
        _sync_folder(files[0].target.parent)
    except BaseException:
        for f, (existed, backup) in zip(done, backups):
            with contextlib.suppress(OSError):
                if backup is not None:
                    os.replace(backup, f.target)
                elif not existed:
                    os.unlink(f.target)
        raise
    finally:
        for _, backup in backups:
            if backup is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(backup)
        for f in files:
            f.discard()


def _sync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder if str(folder) else ".", os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _temporary_name(folder: Path, name: str) -> Path:
    """``.<name>.<pid>.<random>.scara-tmp``, the name shortened to fit the folder's limit."""
    tag = f".{os.getpid()}.{secrets.token_hex(4)}{_TMP_SUFFIX}"
    try:
        limit = os.pathconf(folder if str(folder) else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    stem = name
    while stem and len(os.fsencode(f".{stem}{tag}")) > limit:
        stem = stem[:-1]
    return folder / f".{stem}{tag}"


def remove_stale_temporaries(folder: Path, now: float | None = None) -> list[Path]:
    """Remove the temporary files of writers that died; returns what was removed.

    Stale: named ``.<name>.<pid>.<random>.scara-tmp``, its process no longer
    running on this machine and the file untouched for a minute.
    """
    now = time.time() if now is None else now
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder if str(folder) else "."))
    except OSError:
        return removed
    for entry in entries:
        mo = _TMP_NAME.fullmatch(entry.name)
        if mo is None or _running(int(mo.group(1))):
            continue
        with contextlib.suppress(OSError):
            if now - entry.stat(follow_symlinks=False).st_mtime >= _STALE_AFTER:
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True
