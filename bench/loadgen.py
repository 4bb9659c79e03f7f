"""A small keep-alive HTTP/1.1 load generator: stdlib sockets, one request in flight per
connection, responses read by ``Content-Length``.

httpx spends more CPU per request than the server does here (~0.7 ms on these cores),
so with two cores shared between client and server it would measure itself; this
client costs a few tens of microseconds a request and lets the server's rate show.
"""

from __future__ import annotations

import json
import selectors
import socket
import time
from collections.abc import Callable


def _request(path: str, body: dict) -> bytes:
    payload = json.dumps(body).encode()
    return (
        f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(payload)}\r\n\r\n"
    ).encode() + payload


def run(
    port: int,
    path: str,
    next_body: Callable[[int], dict],
    on_response: Callable[[int, int, bytes], None],
    requests: int,
    connections: int = 8,
) -> float:
    """Send ``requests`` POSTs over ``connections`` keep-alive sockets; returns seconds.

    ``next_body(i)`` gives the body of request ``i``; ``on_response(i, status, body)``
    sees each answer (requests on one connection are sequential, so a unit's next step
    can start where its last one ended).
    """
    sel = selectors.DefaultSelector()
    state: dict[socket.socket, list] = {}
    issued = 0
    done = 0
    began = time.perf_counter()

    def send(sock):
        nonlocal issued
        state[sock] = [issued, bytearray()]
        sock.sendall(_request(path, next_body(issued)))
        issued += 1

    for _ in range(min(connections, requests)):
        sock = socket.create_connection(("127.0.0.1", port))
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sel.register(sock, selectors.EVENT_READ)
        send(sock)
    try:
        while done < requests:
            for key, _ in sel.select(timeout=60):
                sock = key.fileobj
                index, buf = state[sock]
                chunk = sock.recv(1 << 20)
                if not chunk:
                    raise ConnectionError("the server closed a keep-alive connection")
                buf += chunk
                end = buf.find(b"\r\n\r\n")
                if end < 0:
                    continue
                head = bytes(buf[:end]).decode("latin-1").lower().split("\r\n")
                length = next(int(h.split(":")[1]) for h in head if h.startswith("content-length:"))
                if len(buf) < end + 4 + length:
                    continue
                on_response(index, int(head[0].split()[1]), bytes(buf[end + 4 : end + 4 + length]))
                done += 1
                if issued < requests:
                    send(sock)
    finally:
        for sock in state:
            sel.unregister(sock)
            sock.close()
    return time.perf_counter() - began
