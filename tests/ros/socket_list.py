"""Open internet sockets of a process, read from /proc (no psutil): for the loopback checks."""

from __future__ import annotations

import ipaddress
import os
import socket
import struct
from dataclasses import dataclass
from pathlib import Path

_TABLES = {"udp": socket.AF_INET, "udp6": socket.AF_INET6,
           "tcp": socket.AF_INET, "tcp6": socket.AF_INET6}
_TCP_LISTEN = "0A"


@dataclass(frozen=True)
class OpenSocket:
    """One socket: protocol, local address and port, TCP state (hex, '' for UDP)."""

    pid: int
    proto: str
    address: str
    port: int
    state: str

    @property
    def loopback(self) -> bool:
        ip = ipaddress.ip_address(self.address)
        if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
            ip = ip.ipv4_mapped
        return ip.is_loopback

    def __str__(self) -> str:
        host = f"[{self.address}]" if ":" in self.address else self.address
        return f"{self.proto} {host}:{self.port}"


def _address(hex_addr: str, family: int) -> str:
    raw = bytes.fromhex(hex_addr)
    if family == socket.AF_INET:
        return socket.inet_ntop(family, raw[::-1])
    # /proc prints IPv6 as four host-order 32-bit words
    words = struct.unpack("<4I", raw)
    return socket.inet_ntop(family, struct.pack(">4I", *words))


def socket_inodes(pid: int) -> set[int]:
    """Inodes of the sockets among ``pid``'s open file descriptors."""
    out: set[int] = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in os.listdir(fd_dir):
        try:
            target = os.readlink(fd_dir / fd)
        except OSError:  # closed meanwhile
            continue
        if target.startswith("socket:["):
            out.add(int(target[8:-1]))
    return out


def open_sockets(pid: int) -> list[OpenSocket]:
    """The UDP and TCP sockets (IPv4 and IPv6) process ``pid`` holds open, in its netns."""
    inodes = socket_inodes(pid)
    found: list[OpenSocket] = []
    for proto, family in _TABLES.items():
        table = Path(f"/proc/{pid}/net/{proto}")
        if not table.exists():
            continue
        for line in table.read_text().splitlines()[1:]:
            cols = line.split()
            if len(cols) < 10 or int(cols[9]) not in inodes:
                continue
            addr, port = cols[1].split(":")
            state = cols[3] if proto.startswith("tcp") else ""
            found.append(OpenSocket(pid, proto, _address(addr, family), int(port, 16), state))
    return sorted(found, key=lambda s: (s.proto, s.address, s.port))


def listening(sockets: list[OpenSocket]) -> list[OpenSocket]:
    """Sockets that receive from the network: every UDP socket, TCP in LISTEN state."""
    return [s for s in sockets if s.proto.startswith("udp") or s.state == _TCP_LISTEN]
