"""The emulated board's end of the wire (:mod:`board`): a pseudo-terminal's master, or a UDP
socket on 127.0.0.1 that answers the peer it last heard from; non-blocking both ways, a
failed write dropped as a pulled cable drops it."""
from __future__ import annotations

import os
import socket
import tty


class Link:
    """The board's end of the wire: a pty master or a UDP socket."""

    def __init__(self, kind: str, port: int) -> None:
        self.kind = kind
        self.peer = None
        if kind == 'pty':
            self.fd, slave = os.openpty()
            tty.setraw(slave)
            self.path = os.ttyname(slave)
            self._slave = slave
            os.set_blocking(self.fd, False)
        else:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(('127.0.0.1', port))
            self.sock.setblocking(False)
            self.fd = self.sock.fileno()
            self.path = f'udp:127.0.0.1:{self.sock.getsockname()[1]}'

    def send(self, data: bytes) -> None:
        try:
            if self.kind == 'pty':
                os.write(self.fd, data)
            elif self.peer is not None:
                self.sock.sendto(data, self.peer)
        except (BlockingIOError, OSError):
            pass

    def recv(self) -> bytes:
        try:
            if self.kind == 'pty':
                return os.read(self.fd, 4096)
            data, self.peer = self.sock.recvfrom(2048)
            return data
        except (BlockingIOError, OSError):
            return b''
