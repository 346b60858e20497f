"""Safe defaults for the viser server: loopback unless asked otherwise, and no share URL.

viser has no authentication and accepts websockets from any origin, so a server on a
non-loopback address lets anyone who reaches it operate the workcell: that needs an explicit
--allow-remote and gets a printed warning. viser's "share URL" (a public tunnel through a third
party) is answered for any client that asks, even with the share button hidden; `SafeViserServer`
replaces those handlers so a request only tells the page that sharing is off.
"""

from __future__ import annotations

import ipaddress
import socket
import threading

import viser
from viser import _messages

from ui.app.exceptions import RemoteBindError

DEFAULT_HOST = "127.0.0.1"
SHARE_REFUSED = "Sharing is disabled: this server only serves its own address (no public tunnel)."


def is_loopback(host: str) -> bool:
    """True if `host` (an address or a name) resolves only to loopback addresses."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError:
        return False
    return bool(infos) and all(ipaddress.ip_address(i[4][0]).is_loopback for i in infos)


def check_bind(host: str, *, allow_remote: bool) -> str | None:
    """Refuse a non-loopback `host` without `allow_remote`; returns the warning to print.

    Raises:
        RemoteBindError: `host` is not loopback and `allow_remote` is False.
    """
    if is_loopback(host):
        return None
    if not allow_remote:
        raise RemoteBindError(
            f"--host {host} is not a loopback address; viser has no authentication, so anyone "
            "who can reach it could operate the workcell. Pass --allow-remote to do it anyway."
        )
    return (
        f"WARNING: serving on {host}, reachable from other machines. viser has no "
        "authentication and accepts any websocket origin: anyone who reaches this port can "
        "watch and operate the workcell and write recordings."
    )


class SafeViserServer(viser.ViserServer):
    """A `viser.ViserServer` whose share-URL requests are refused and counted."""

    def __init__(self, host: str, port: int, **kwargs: object) -> None:
        self.share_requests_refused = 0
        self._refused_lock = threading.Lock()
        super().__init__(host=host, port=port, **kwargs)  # type: ignore[arg-type]
        ws = self._websock_server
        for message in (_messages.ShareUrlRequest, _messages.ShareUrlDisconnect):
            ws.unregister_handler(message)
        ws.register_handler(_messages.ShareUrlRequest, self._refuse_share)
        ws.register_handler(_messages.ShareUrlDisconnect, lambda client_id, msg: None)
        self.gui.configure_theme(show_share_button=False)

    def _refuse_share(self, client_id: int, message: object) -> None:
        with self._refused_lock:
            self.share_requests_refused += 1
        client = self.get_clients().get(client_id)
        if client is not None:
            client.add_notification("Share URL refused", SHARE_REFUSED, color="red")
        self._websock_server.queue_message(_messages.ShareUrlUpdated(None))

    def request_share_url(self, verbose: bool = True) -> str | None:
        """Never opens a tunnel (kept off by design)."""
        with self._refused_lock:
            self.share_requests_refused += 1
        return None

    def disconnect_share_url(self) -> None:
        """Nothing to disconnect: no tunnel is ever opened."""
