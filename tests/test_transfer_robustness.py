"""The TFTP server against hostile traffic on loopback (issue 12, item 1).

Each datagram below stopped the server for good before (tftpy's listen loop
let ``ValueError``, ``UnicodeDecodeError``, ``struct.error`` and a send's
``OSError`` end it), or was answered wrongly.  Now every one is answered
with a TFTP error packet (or dropped, for an error packet) and logged, and
the server goes on serving.  The independent reference is RFC 1350/2347/
2348/2349 itself: the packets are built by hand with :mod:`struct`.
"""

import contextlib
import logging
import os
import socket
import struct
import threading
import time

import pytest

from scara_lab.robot_side import transfer
from scara_lab.robot_side.transfer import (MAX_SESSIONS, TftpServerError, TransferError,
                                           fetch, serve)

HOST = "127.0.0.1"
FAST = {"timeout": 0.2, "retries": 2}
LOGGER = "scara_lab.robot_side.transfer"


@pytest.fixture
def folder(tmp_path):
    srv = tmp_path / "served"
    srv.mkdir()
    (srv / "a.txt").write_bytes(b"the a file\n")
    (srv / "small.txt").write_bytes(b"small\n")
    (srv / "big.bin").write_bytes(os.urandom(200_000))
    return srv


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def rrq(name: bytes, mode: bytes = b"octet", *options: bytes) -> bytes:
    return b"\0\1" + name + b"\0" + mode + b"\0" + b"".join(o + b"\0" for o in options)


def error_code(reply: bytes | None) -> int | None:
    """The code of a TFTP ERROR packet (None: no reply); fails on anything else."""
    if reply is None:
        return None
    opcode, code = struct.unpack("!HH", reply[:4])
    assert opcode == 5 and reply.endswith(b"\0"), reply
    return code


def exchange(port: int, data: bytes, wait: float = 1.0) -> bytes | None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(wait)
        s.bind((HOST, 0))
        s.sendto(data, (HOST, port))
        try:
            return s.recvfrom(70_000)[0]
        except socket.timeout:
            return None


def still_serves(server, tmp_path) -> None:
    assert server.running
    out = fetch(HOST, server.port, "a.txt", tmp_path / "check.txt", **FAST)
    assert out.read_bytes() == b"the a file\n"


# RFC error codes: 2 access violation, 4 illegal operation, 8 option negotiation failed.
DATAGRAMS = [
    # the kinds issue 12 names
    ("non-numeric option value", rrq(b"a.txt", b"octet", b"blksize", b"abc"), 8),
    ("non-ASCII file name", rrq(b"\xff.txt"), 4),
    ("non-ASCII mode", rrq(b"a.txt", b"oct\xe9t"), 4),
    ("3-byte ACK", b"\0\4\0", 4),
    ("options without the final NUL", rrq(b"a.txt") + b"blksize\x00512", 4),
    ("duplicate option", rrq(b"a.txt", b"octet", b"blksize", b"512", b"BLKSIZE", b"1024"), 8),
    # others found by reading tftpy's packet parsing
    ("3-byte DATA", b"\0\3\0", 4),
    ("non-ASCII option name", rrq(b"a.txt", b"octet", b"bl\xffksize", b"512"), 4),
    ("OACK with non-ASCII options", b"\0\6bl\xffk\0x\0", 4),
    ("upload of a non-ASCII name", b"\0\2\xff\0octet\0", 2),
    ("float blksize", rrq(b"a.txt", b"octet", b"blksize", b"1e3"), 8),
    ("blksize below 8", rrq(b"a.txt", b"octet", b"blksize", b"7"), 8),
    ("signed blksize", rrq(b"a.txt", b"octet", b"blksize", b"+512"), 8),
    ("non-numeric tsize", rrq(b"a.txt", b"octet", b"tsize", b"abc"), 8),
    ("timeout beyond 255 s", rrq(b"a.txt", b"octet", b"timeout", b"300"), 8),
    ("option without a value", rrq(b"a.txt", b"octet", b"blksize"), 8),
    ("empty option name", rrq(b"a.txt", b"octet", b"", b""), 8),
    ("no mode", b"\0\1a.txt\0", 4),
    ("mode mail", rrq(b"a.txt", b"mail"), 4),
    ("control character in the name", rrq(b"a\x01.txt"), 4),
    ("unknown opcode", b"\0\x09abc\0", 4),
    ("one byte", b"\0", 4),
    ("empty datagram", b"", 4),
    ("request over 512 bytes", rrq(b"a" * 600), 4),
    ("empty file name", rrq(b""), 1),
]


@pytest.mark.parametrize("label, datagram, code", DATAGRAMS, ids=[d[0] for d in DATAGRAMS])
def test_a_malformed_datagram_gets_an_error_and_the_server_keeps_serving(
        folder, tmp_path, caplog, label, datagram, code):
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        with serve(folder, **FAST) as server:
            assert error_code(exchange(server.port, datagram)) == code
            still_serves(server, tmp_path)
            assert server.stats["refused"] == 1
    assert any("refused" in r.getMessage() for r in caplog.records if r.name == LOGGER)


def test_an_error_packet_on_the_servers_port_is_dropped_and_logged(folder, tmp_path, caplog):
    # RFC 1350: an ERROR is never answered (two peers would answer each other forever).
    with caplog.at_level(logging.WARNING, logger=LOGGER):
        with serve(folder, **FAST) as server:
            assert exchange(server.port, b"\0\5\0\1oops\0", wait=0.3) is None
            still_serves(server, tmp_path)
    assert any("error packet" in r.getMessage() for r in caplog.records)


def test_options_are_negotiated_within_rfc_2348(folder, tmp_path):
    with serve(folder, **FAST) as server, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(1.0)
        # A larger wish than a UDP datagram holds gets RFC 2348's largest block; it used to
        # get 65536, whose first block failed to send (EMSGSIZE) and ended the server.
        s.sendto(rrq(b"big.bin", b"OCTET", b"BLKSIZE", b"65536", b"tsize", b"0",
                     b"timeout", b"3", b"windowsize", b"4"), (HOST, server.port))
        oack, peer = s.recvfrom(70_000)
        assert oack == b"\0\6" + b"blksize\x0065464\0tsize\x00200000\0"
        s.sendto(struct.pack("!HH", 4, 0), peer)
        block, _ = s.recvfrom(70_000)
        assert struct.unpack("!HH", block[:4]) == (3, 1) and len(block) == 4 + 65464
        still_serves(server, tmp_path)


@pytest.mark.parametrize("label, packet", [("3-byte ACK", b"\0\4\0"), ("3-byte DATA", b"\0\3\0"),
                                           ("5-byte ACK", b"\0\4\0\1\0"),
                                           ("a request", rrq(b"a.txt"))])
def test_a_malformed_packet_inside_a_transfer_ends_that_transfer_only(
        folder, tmp_path, label, packet):
    with serve(folder, **FAST) as server, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(1.0)
        s.sendto(rrq(b"big.bin"), (HOST, server.port))
        block, peer = s.recvfrom(70_000)
        assert block[:4] == b"\0\3\0\1"
        s.sendto(packet, peer)
        assert error_code(s.recvfrom(70_000)[0]) == 4
        still_serves(server, tmp_path)
        assert server.stats["aborted"] == 1 and server.stats["active"] == 0


def test_a_packet_from_another_port_gets_unknown_tid_and_the_transfer_goes_on(folder, tmp_path):
    # RFC 1350 section 4.  tftpy logged such packets as "discarded" and then used them.
    data = (folder / "big.bin").read_bytes()
    got = b""
    with serve(folder, **FAST) as server, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as intruder:
        s.settimeout(1.0)
        intruder.settimeout(1.0)
        s.sendto(rrq(b"big.bin"), (HOST, server.port))
        block, peer = s.recvfrom(70_000)
        intruder.sendto(struct.pack("!HH", 4, 1), peer)          # an ACK it has no right to
        assert error_code(intruder.recvfrom(1000)[0]) == 5
        while True:                                               # the real client goes on
            got += block[4:]
            s.sendto(struct.pack("!HH", 4, struct.unpack("!H", block[2:4])[0]), peer)
            if len(block) < 516:
                break
            block = s.recvfrom(70_000)[0]
        deadline = time.monotonic() + 2
        while server.stats["served"] == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert server.stats["served"] == 1
    assert got == data


def test_a_trailing_slash_names_no_file(folder, tmp_path):
    # Regression: `small.txt/` was served as `small.txt` (pathlib drops the slash; POSIX says
    # ENOTDIR).  Empty, "." and ".." components are refused the same way.
    (folder / "sub").mkdir()
    (folder / "sub" / "b.txt").write_bytes(b"b")
    with serve(folder, **FAST) as server:
        for name in ("small.txt/", "small.txt/.", "sub//b.txt", "sub/./b.txt", "sub/../a.txt"):
            with pytest.raises(TransferError, match="not found"):
                fetch(HOST, server.port, name, tmp_path / "out", **FAST)
        assert fetch(HOST, server.port, "sub/b.txt", tmp_path / "b").read_bytes() == b"b"
        assert fetch(HOST, server.port, "/small.txt", tmp_path / "s").read_bytes() == b"small\n"
    assert not (tmp_path / "out").exists()


def test_a_fifo_is_not_served_and_does_not_hang_the_server(folder, tmp_path):
    os.mkfifo(folder / "pipe.ref")
    with serve(folder, **FAST) as server:
        with pytest.raises(TransferError, match="not found"):
            fetch(HOST, server.port, "pipe.ref", tmp_path / "out", **FAST)
        still_serves(server, tmp_path)


def _mutated(rng, packet: bytes) -> bytes:
    b = bytearray(packet)
    for _ in range(rng.randint(1, 4)):
        op = rng.random()
        if op < 0.3 and b:
            b[rng.randrange(len(b))] = rng.randrange(256)           # a byte flipped
        elif op < 0.5:
            b.insert(rng.randrange(len(b) + 1), rng.randrange(256))  # a byte inserted
        elif op < 0.7 and b:
            del b[rng.randrange(len(b))]                             # a byte lost
        elif op < 0.85:
            b += rng.randbytes(rng.randint(1, 20))                   # junk appended
        else:
            b = b[:rng.randrange(len(b) + 1)]                        # cut short
    return bytes(b)


def test_random_and_mutated_datagrams_never_reach_an_internal_error(folder, tmp_path, caplog):
    # A seeded fuzz, on the server's port and inside live transfers: every datagram must be
    # refused by the checks (a warning), never by an exception from inside tftpy (an error).
    import random

    rng = random.Random(12)
    valid = [rrq(b"a.txt"), rrq(b"a.txt", b"octet", b"blksize", b"1024", b"tsize", b"0"),
             b"\0\4\0\1", b"\0\5\0\1x\0", b"\0\3\0\1data"]
    with caplog.at_level(logging.INFO, logger=LOGGER), serve(folder, **FAST) as server:
        for i in range(600):
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.settimeout(0.2)
                if i % 3 == 0:
                    s.sendto(_mutated(rng, rng.choice(valid)), (HOST, server.port))
                elif i % 3 == 1:
                    s.sendto(rng.randbytes(rng.randint(0, 40)), (HOST, server.port))
                else:
                    s.sendto(rng.choice(valid[:2]), (HOST, server.port))
                    with contextlib.suppress(socket.timeout):
                        _, peer = s.recvfrom(70_000)
                        s.sendto(_mutated(rng, rng.choice(valid[2:])), peer)
        still_serves(server, tmp_path)
        assert server.stats["refused"] > 300
    # (tftpy itself logs every ERROR packet a client sends at its ERROR level: not ours.)
    internal = [r.getMessage() for r in caplog.records
                if r.name == LOGGER and (r.levelno >= logging.ERROR or r.exc_info)]
    assert internal == []


# ---------------------------------------------------------------------- the flood
def flood(port: int, n: int = 512, pause: float = 0.002) -> list[socket.socket]:
    """``n`` read requests from ``n`` client ports, never acknowledged (the sockets stay open)."""
    clients = []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        clients.append(s)
        s.sendto(rrq(b"a.txt"), (HOST, port))
        time.sleep(pause)                   # about 1.2 s in all, within issue 12's 2 s
    return clients


def replies(clients: list[socket.socket]) -> tuple[int, int]:
    """How many clients got the file's first block, and how many an error "server busy"."""
    blocks = busy = 0
    for s in clients:
        s.setblocking(False)
        got = set()
        with contextlib.suppress(BlockingIOError):
            while True:
                got.add(s.recv(1000)[:2])
        if b"\0\3" in got:
            blocks += 1
        elif b"\0\5" in got:
            busy += 1
    return blocks, busy


def test_a_flood_of_unacknowledged_requests_is_bounded_and_leaks_nothing(folder, tmp_path):
    # Regression: 512 requests never acknowledged within 2 s pushed the process past 1024
    # descriptors (a socket and a file per transfer, kept until they timed out); select()
    # then failed, the server died and its descriptors leaked.  A long timeout: the transfers
    # outlive the flood, as they did there.
    base = open_fds()
    with serve(folder, timeout=30.0, retries=2) as server:
        clients = flood(server.port)
        try:
            time.sleep(0.3)
            assert server.running
            stats = server.stats
            assert stats["active"] == MAX_SESSIONS
            # The server's own descriptors: its socket, a wake-up pair, the selector, and a
            # socket and a file per transfer; the rest are the 512 clients.
            assert open_fds() - base - len(clients) <= 4 + 2 * MAX_SESSIONS
            # Every request that arrived got its transfer or was told why not.
            blocks, busy = replies(clients)
            assert blocks == MAX_SESSIONS and busy == stats["refused"] > 0
            with pytest.raises(TransferError, match="server busy"):
                fetch(HOST, server.port, "a.txt", tmp_path / "busy", **FAST)
        finally:
            for s in clients:
                s.close()
        server.stop(timeout=0.2)            # the silent transfers are dropped, not waited for
        assert not server.running
    assert open_fds() == base


def test_after_a_flood_the_silent_transfers_time_out_and_serving_resumes(folder, tmp_path):
    base = open_fds()
    with serve(folder, timeout=0.2, retries=2) as server:
        clients = flood(server.port, pause=0.001)
        try:
            deadline = time.monotonic() + 5
            while server.stats["active"] and time.monotonic() < deadline:
                time.sleep(0.05)
            stats = server.stats
            assert stats["active"] == 0 and stats["served"] == 0
            blocks, busy = replies(clients)
            # Each transfer was given up after its 2 timeouts; each refusal was answered.
            assert blocks == stats["timed_out"] > MAX_SESSIONS and busy == stats["refused"]
        finally:
            for s in clients:
                s.close()
        still_serves(server, tmp_path)
    assert open_fds() == base


# ---------------------------------------------------------------------- telling the truth
def test_a_server_that_dies_says_so_and_raises_when_the_block_exits(folder, monkeypatch):
    base = open_fds()
    died = threading.Event()

    def broken(self, now):
        died.set()
        raise RuntimeError("simulated failure of the loop")

    with pytest.raises(TftpServerError, match="stopped by itself.*simulated failure") as info:
        with serve(folder, **FAST) as server:
            monkeypatch.setattr(transfer._Server, "_expire", broken)
            assert died.wait(3)
            server._thread.join(3)
            assert not server.running
            assert isinstance(server.failure, RuntimeError)
    assert isinstance(info.value.__cause__, RuntimeError)
    assert open_fds() == base                         # its sockets are closed


def test_an_error_in_the_block_keeps_its_type_and_notes_a_dead_server(folder, monkeypatch):
    def broken(self, now):
        raise RuntimeError("simulated failure")

    with pytest.raises(KeyError) as info:
        with serve(folder, **FAST) as server:
            monkeypatch.setattr(transfer._Server, "_expire", broken)
            server._thread.join(3)
            raise KeyError("the block's own error")
    assert any("stopped by itself" in note for note in info.value.__notes__)


def test_a_stopped_server_is_not_running_and_no_error(folder):
    with serve(folder, **FAST) as server:
        assert server.running and server.failure is None
        server.stop()
        assert not server.running and server.failure is None


@pytest.mark.parametrize("kwargs, match", [
    ({"max_sessions": 0}, r"`max_sessions` must be a whole number from 1 to 256"),
    ({"max_sessions": 1000}, r"`max_sessions` must be a whole number from 1 to 256"),
    ({"retries": 1000}, r"`retries` must be a positive integer \(at most 100\)"),
    ({"timeout": 1e5}, r"`timeout` must be at most 3600 s"),
])
def test_bad_server_limits_are_named(folder, kwargs, match):
    with pytest.raises(ValueError, match=match):
        with serve(folder, **kwargs):
            pass


# ---------------------------------------------------------------------- the client side
def _answer_once_with(sock: socket.socket, packet: bytes) -> None:
    _, client = sock.recvfrom(1024)
    sock.sendto(packet, client)


@pytest.mark.parametrize("packet", [b"\0\3\0", b"\0\6bl\xffk\0x\0", b"\0\6blksize\0"])
def test_a_malformed_answer_is_a_transfer_error(tmp_path, packet):
    # Regression: tftpy's parser raised struct.error or UnicodeDecodeError out of fetch.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
        peer.bind((HOST, 0))
        thread = threading.Thread(target=_answer_once_with, args=(peer, packet))
        thread.start()
        try:
            with pytest.raises(TransferError) as info:
                fetch(HOST, peer.getsockname()[1], "x.ref", tmp_path / "x.ref", **FAST)
        finally:
            thread.join()
    assert "malformed" in info.value.cause or "protocol" in info.value.cause
    assert list(tmp_path.iterdir()) == []


def test_a_non_ascii_file_name_is_refused_before_any_packet(tmp_path):
    with pytest.raises(ValueError, match="`filename` must be printable ASCII"):
        fetch(HOST, 6969, "trajetória.ref", tmp_path / "x")
