"""Safe defaults of `workcell serve`: loopback bind, --allow-remote for anything else, and no
share URL (a real websocket client asks for one and gets nothing)."""

from __future__ import annotations

import subprocess
import sys
import time

import msgspec
import pytest
import viser
import websockets.sync.client
from viser import _messages

from ui.app.exceptions import RemoteBindError
from ui.app.safety import SafeViserServer, check_bind, is_loopback
from workcell.cli import build_parser


def test_serve_binds_loopback_port_8080_by_default() -> None:
    args = build_parser().parse_args(["serve"])
    assert (args.host, args.port, args.allow_remote) == ("127.0.0.1", 8080, False)
    assert str(args.recordings) == "recordings"


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "::1", "127.0.0.5"])
def test_loopback_hosts_need_no_flag(host: str) -> None:
    assert is_loopback(host)
    assert check_bind(host, allow_remote=False) is None


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "::"])
def test_remote_host_is_refused_without_allow_remote(host: str) -> None:
    with pytest.raises(RemoteBindError, match="--allow-remote"):
        check_bind(host, allow_remote=False)
    warning = check_bind(host, allow_remote=True)
    assert warning is not None and "no authentication" in warning


def test_serve_command_refuses_remote_host_before_listening() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "workcell.cli", "serve", "--host", "0.0.0.0", "--port", "0"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 2
    assert "--allow-remote" in out.stderr
    assert "workcell UI at" not in out.stdout


def test_share_url_request_from_a_client_opens_no_tunnel() -> None:
    server = SafeViserServer("127.0.0.1", 0, verbose=False)
    try:
        handlers = server._websock_server._incoming_handlers[_messages.ShareUrlRequest]
        assert handlers == [server._refuse_share]  # viser's own tunnel handler is gone
        url = f"ws://127.0.0.1:{server.get_port()}"
        with websockets.sync.client.connect(
            url,
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        ) as ws:
            ws.send(msgspec.msgpack.encode({"type": "ShareUrlRequest"}))
            deadline = time.monotonic() + 5.0
            while server.share_requests_refused == 0 and time.monotonic() < deadline:
                time.sleep(0.02)
        assert server.share_requests_refused == 1
        assert server._share_tunnel is None
        assert server.request_share_url() is None  # the Python path is closed too
        assert server._share_tunnel is None
    finally:
        server.stop()


@pytest.mark.parametrize("remote", [False, True])
def test_serve_prints_its_url_serves_the_page_and_stops_on_sigterm(tmp_path, remote: bool) -> None:
    import signal
    import urllib.request

    cmd = [sys.executable, "-m", "workcell.cli", "serve", "--port", "0",
           "--recordings", str(tmp_path)]  # fmt: skip
    if remote:
        cmd += ["--host", "0.0.0.0", "--allow-remote"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = ""
        deadline = time.monotonic() + 60
        while "workcell UI at" not in line and time.monotonic() < deadline:
            line = proc.stdout.readline()
        assert "workcell UI at http://" in line, line
        url = line.split(" at ")[1].split()[0]
        port = url.rsplit(":", 1)[1]
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=10) as page:
            assert page.status == 200
            assert b"<html" in page.read().lower()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0
        assert ("no authentication" in err) == remote
        if not remote:
            assert url.startswith("http://127.0.0.1:")
    finally:
        if proc.poll() is None:
            proc.kill()
