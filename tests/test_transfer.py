"""TFTP serve/fetch: byte-identical round trips, a standard client, a strict folder, clear errors.

Everything runs on the loopback interface with short timeouts.  The
independent references are the bytes written to disk, curl's TFTP client,
and a hand-made UDP peer that speaks RFC 1350 badly on purpose.
"""

import os
import shutil
import socket
import struct
import subprocess
import threading

import numpy as np
import pytest
import tftpy

from scara_lab.robot_side.transfer import TransferError, fetch, parse_address, serve

HOST = "127.0.0.1"
FAST = {"timeout": 0.2, "retries": 2}


@pytest.fixture
def folder(tmp_path):
    srv = tmp_path / "served"
    srv.mkdir()
    return srv


def leftovers(path):
    """Temporary download files left in a folder."""
    return [p.name for p in path.iterdir() if p.name.endswith(".part")]


@pytest.mark.parametrize("size", [0, 1, 511, 512, 513, 1024, 5000, 2048 * 512, 1_200_001])
def test_round_trip_is_byte_identical(folder, tmp_path, size):
    # Sizes on and off the 512-byte block boundary (a multiple needs a final
    # empty block), the empty file, and files over 1 MB.
    data = os.urandom(size)
    (folder / "traj.ref").write_bytes(data)
    with serve(folder) as server:
        assert server.port > 0
        out = fetch(HOST, server.port, "traj.ref", tmp_path / "got.ref")
    assert out == tmp_path / "got.ref"
    assert out.read_bytes() == data
    assert leftovers(tmp_path) == []


def test_dest_may_be_a_folder_and_names_nest(folder, tmp_path):
    (folder / "sub").mkdir()
    (folder / "sub" / "a.coef").write_bytes(b"1 2 3\n")
    dest = tmp_path / "cabinet"
    dest.mkdir()
    with serve(folder) as server:
        out = fetch(HOST, server.port, "sub/a.coef", dest)
        again = fetch(HOST, server.port, "/sub/a.coef", dest / "b.coef")   # leading "/" ignored
    assert out == dest / "a.coef" and out.read_bytes() == b"1 2 3\n"
    assert again.read_bytes() == b"1 2 3\n"


def test_yielded_object_tells_the_bound_port_and_url(folder):
    with serve(folder) as server:
        assert server.running
        assert server.host == HOST and 0 < server.port < 65536
        assert server.url("x.ref") == f"tftp://{HOST}:{server.port}/x.ref"
        assert parse_address(server.url("x.ref")) == (HOST, server.port, "x.ref")
        # The port really is bound: a second bind on it fails.
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            with pytest.raises(OSError):
                s.bind((HOST, server.port))
    assert not server.running


def _curl_has_tftp() -> str | None:
    curl = shutil.which("curl")
    if curl is None:
        return "curl is not installed"
    out = subprocess.run([curl, "-V"], capture_output=True, text=True).stdout
    protocols = next((line for line in out.splitlines() if line.startswith("Protocols:")), "")
    return None if "tftp" in protocols.split() else "this curl is built without TFTP"


@pytest.mark.skipif(_curl_has_tftp() is not None, reason=str(_curl_has_tftp()))
@pytest.mark.parametrize("size, options", [(512, []), (70_001, []), (1_100_000, []),
                                           (0, ["--tftp-no-options"]),
                                           (70_001, ["--tftp-no-options"])])
def test_standard_client_curl_downloads_it(folder, tmp_path, size, options):
    # With options, curl asks for the size (RFC 2349 tsize) and curl 7.x
    # rejects the answer "tsize 0" itself ("invalid tsize"); the empty file
    # is therefore fetched as plain RFC 1350, without options.
    data = os.urandom(size)
    (folder / "traj.coef").write_bytes(data)
    out = tmp_path / "curl.out"
    with serve(folder) as server:
        run = subprocess.run(["curl", "--silent", "--show-error", "--max-time", "10", *options,
                              "--output", str(out), server.url("traj.coef")],
                             capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes() == data


@pytest.mark.skipif(_curl_has_tftp() is not None, reason=str(_curl_has_tftp()))
def test_standard_client_upload_is_refused(folder, tmp_path):
    src = tmp_path / "evil.ref"
    src.write_bytes(b"x" * 600)
    with serve(folder) as server:
        run = subprocess.run(["curl", "--silent", "--max-time", "10", "--upload-file", str(src),
                              server.url("evil.ref")], capture_output=True)
    assert run.returncode != 0
    assert list(folder.iterdir()) == []


def test_upload_is_refused_to_tftpy_client(folder, tmp_path):
    src = tmp_path / "evil.ref"
    src.write_bytes(b"x" * 600)
    with serve(folder) as server:
        with pytest.raises(tftpy.TftpShared.TftpException):
            tftpy.TftpClient(HOST, server.port).upload("evil.ref", str(src), timeout=0.5,
                                                       retries=2)
    assert list(folder.iterdir()) == []


def test_serves_nothing_outside_its_folder(folder, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("not for the robot")
    (folder / "link.txt").symlink_to(secret)               # a link that leads out
    (folder / "subdir").mkdir()
    names = ["../secret.txt", "subdir/../../secret.txt", str(secret), "/" + str(secret),
             "link.txt", "subdir", ".", "..", "nope.ref"]
    dest = tmp_path / "dest"
    dest.mkdir()
    with serve(folder) as server:
        for name in names:
            with pytest.raises(TransferError) as info:
                fetch(HOST, server.port, name, dest / "out", **FAST)
            assert info.value.filename == name
            assert "refused" in info.value.cause or "not found" in info.value.cause
        assert server.running                          # bad requests do not kill the server
        (folder / "ok.ref").write_bytes(b"ok")
        assert fetch(HOST, server.port, "ok.ref", dest / "ok").read_bytes() == b"ok"
    assert sorted(p.name for p in dest.iterdir()) == ["ok"]


def test_missing_file_is_a_clear_error_and_leaves_nothing(folder, tmp_path):
    dest = tmp_path / "got.ref"
    with serve(folder) as server:
        with pytest.raises(TransferError) as info:
            fetch(HOST, server.port, "missing.ref", dest, **FAST)
    err = info.value
    assert isinstance(err, OSError)
    assert (err.host, err.port, err.filename) == (HOST, server.port, "missing.ref")
    text = str(err)
    assert "missing.ref" in text and f"{HOST}:{server.port}" in text and "not found" in text
    assert not dest.exists() and leftovers(tmp_path) == []


def test_stopped_server_is_a_clear_error(folder, tmp_path):
    (folder / "a.ref").write_bytes(b"a" * 1000)
    with serve(folder) as server:
        port = server.port
    assert not server.running
    dest = tmp_path / "a.ref"
    with pytest.raises(TransferError) as info:
        fetch(HOST, port, "a.ref", dest, **FAST)
    text = str(info.value)
    assert "a.ref" in text and f"{HOST}:{port}" in text
    assert "timeout" in text or "refused" in text
    assert not dest.exists() and leftovers(tmp_path) == []


def test_silent_peer_times_out(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as silent:
        silent.bind((HOST, 0))
        port = silent.getsockname()[1]
        with pytest.raises(TransferError) as info:
            fetch(HOST, port, "x.ref", tmp_path / "x.ref", timeout=0.1, retries=2)
    assert "timeout" in info.value.cause and "0.1 s" in info.value.cause


def _one_block_then_silence(sock: socket.socket, done: threading.Event) -> None:
    """A peer that answers a read request with one full block and then goes quiet."""
    _, client = sock.recvfrom(1024)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as data_sock:
        data_sock.bind((HOST, 0))
        data_sock.sendto(struct.pack("!HH", 3, 1) + b"p" * 512, client)
        done.wait(5)


def test_interrupted_download_leaves_no_partial_file(tmp_path):
    dest = tmp_path / "traj.ref"
    dest.write_bytes(b"the previous file")
    done = threading.Event()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
        peer.bind((HOST, 0))
        thread = threading.Thread(target=_one_block_then_silence, args=(peer, done))
        thread.start()
        try:
            with pytest.raises(TransferError, match="timeout"):
                fetch(HOST, peer.getsockname()[1], "traj.ref", dest, timeout=0.2, retries=2)
        finally:
            done.set()
            thread.join()
    # The old file is untouched and no temporary file remains.
    assert dest.read_bytes() == b"the previous file"
    assert leftovers(tmp_path) == []


def test_bad_arguments(folder, tmp_path):
    with pytest.raises(ValueError, match="folder"):
        with serve(tmp_path / "nope"):
            pass
    with pytest.raises(ValueError, match="port"):
        with serve(folder, port=70000):
            pass
    with pytest.raises(ValueError, match="folder"):
        fetch(HOST, 6969, "a", tmp_path / "no" / "such" / "file")
    with pytest.raises(ValueError, match="filename"):
        fetch(HOST, 6969, "", tmp_path / "x")
    with pytest.raises(ValueError, match="timeout"):
        fetch(HOST, 6969, "a", tmp_path / "x", timeout=0)


def test_port_in_use_is_an_oserror(folder):
    with serve(folder) as server:
        with pytest.raises(OSError, match=str(server.port)):
            with serve(folder, port=server.port):
                pass


@pytest.mark.parametrize("address, expected", [
    ("tftp://127.0.0.1:6969/traj.ref", ("127.0.0.1", 6969, "traj.ref")),
    ("tftp://localhost/dir/a.coef", ("localhost", 69, "dir/a.coef")),
    ("TFTP://10.0.0.2:69/x", ("10.0.0.2", 69, "x")),
])
def test_parse_address(address, expected):
    assert parse_address(address) == expected


@pytest.mark.parametrize("address", ["http://h/x", "tftp://h:port/x", "tftp://h:1/", "tftp://:1/x",
                                     "tftp://h:0/x", 42])
def test_parse_address_refuses(address):
    with pytest.raises(ValueError, match="TFTP address"):
        parse_address(address)


@pytest.mark.parametrize("kwargs, match", [
    ({"timeout": "1"}, "`timeout` must be a number"),
    ({"timeout": float("inf")}, "`timeout` must be a finite number"),
    ({"timeout": 1e9}, "`timeout` must be at most 3600 s"),
    ({"retries": 0}, "`retries` must be a positive integer"),
    ({"host": None}, "`host` must be a non-empty string"),
    ({"host": ""}, "`host` must be a non-empty string"),
    ({"port": "69"}, r"`port` must be an integer in 1..65535"),
    ({"port": True}, r"`port` must be an integer in 1..65535"),
    ({"dest": None}, r"`dest` must be a path"),
])
def test_bad_fetch_arguments_are_named_before_any_packet(tmp_path, kwargs, match):
    # Regression: these raised TypeError or OverflowError from inside tftpy,
    # and an empty host waited for a timeout.
    args = {"host": HOST, "port": 6969, "filename": "a", "dest": tmp_path / "x"} | kwargs
    with pytest.raises(ValueError, match=match):
        fetch(**args)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("kwargs, match", [
    ({"timeout": "x"}, "`timeout` must be a number"),
    ({"host": 5}, "`host` must be a non-empty string"),
    ({"folder": None}, r"`folder` must be a path"),
    ({"retries": 1.5}, "`retries` must be a positive integer"),
])
def test_bad_serve_arguments_are_named(folder, kwargs, match):
    with pytest.raises(ValueError, match=match):
        with serve(**({"folder": folder} | kwargs)):
            pass


def test_numpy_integer_ports_are_ports(folder, tmp_path):
    (folder / "n.ref").write_bytes(b"1 2 3\n")
    with serve(folder, port=np.int64(0)) as server:
        out = fetch(HOST, np.int32(server.port), "n.ref", tmp_path / "n.ref")
    assert out.read_bytes() == b"1 2 3\n"
