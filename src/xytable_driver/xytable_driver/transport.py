"""Byte transports to a board: a serial port (pyserial; also a pseudo-terminal) and UDP.

Port strings: ``/dev/ttyUSB0`` (or a pty path) for serial, ``udp:HOST:PORT`` for UDP.
"""
from __future__ import annotations

import select
import socket
from typing import Protocol


class Transport(Protocol):
    """What the driver needs of a link: write bytes, read what arrives within a timeout."""

    def write(self, data: bytes) -> None: ...

    def read(self, timeout_s: float) -> bytes: ...

    def close(self) -> None: ...


class SerialTransport(Transport):
    """A serial line through pyserial (a pseudo-terminal works the same)."""

    def __init__(self, port: str, baud: int = 921600) -> None:
        import serial
        self._ser = serial.Serial(port, baudrate=baud, timeout=0, write_timeout=0.1)

    def write(self, data: bytes) -> None:
        self._ser.write(data)

    def read(self, timeout_s: float) -> bytes:
        ready, _, _ = select.select([self._ser.fileno()], [], [], timeout_s)
        if not ready:
            return b''
        return self._ser.read(4096)

    def close(self) -> None:
        self._ser.close()


class UdpTransport(Transport):
    """UDP datagrams to a board at host:port (each frame one datagram)."""

    def __init__(self, host: str, port: int) -> None:
        self._addr = (host, port)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(('127.0.0.1' if host in ('127.0.0.1', 'localhost') else '', 0))
        self._sock.setblocking(False)

    def write(self, data: bytes) -> None:
        try:
            self._sock.sendto(data, self._addr)
        except OSError:
            pass    # board unreachable: the watchdogs see the silence

    def read(self, timeout_s: float) -> bytes:
        ready, _, _ = select.select([self._sock], [], [], timeout_s)
        if not ready:
            return b''
        chunks = []
        while True:
            try:
                chunks.append(self._sock.recv(2048))
            except (BlockingIOError, ConnectionRefusedError):
                break
        return b''.join(chunks)

    def close(self) -> None:
        self._sock.close()


def open_transport(port: str, baud: int = 921600) -> Transport:
    """Open a transport from a port string (ValueError with the accepted forms otherwise)."""
    if port.startswith('udp:'):
        try:
            _, host, p = port.split(':')
            return UdpTransport(host, int(p))
        except ValueError:
            raise ValueError(f'port {port!r}: expected udp:HOST:PORT') from None
    if port.startswith('/'):
        return SerialTransport(port, baud)
    raise ValueError(f'port {port!r}: expected a device path (/dev/ttyUSB0, a pty) or udp:HOST:PORT')
