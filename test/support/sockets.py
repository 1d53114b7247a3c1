"""The kernel's socket tables (``/proc/net/{udp,udp6,tcp,tcp6}``) for the sockets of given processes."""

from __future__ import annotations

import os
import socket
import struct
from dataclasses import dataclass
from pathlib import Path

TABLES = ("udp", "udp6", "tcp", "tcp6")


@dataclass(frozen=True)
class InetSocket:
    """One IP socket of a process: its table (udp, udp6, tcp, tcp6), local and remote address."""

    pid: int
    table: str
    local: str
    local_port: int
    remote: str

    def __str__(self) -> str:
        return f"pid {self.pid} {self.table} {self.local}:{self.local_port} -> {self.remote}"


def _address(hex_addr: str) -> str:
    """A /proc/net address (hex, host byte order per 32-bit word) as text."""
    raw = bytes.fromhex(hex_addr)
    words = struct.unpack(f"<{len(raw) // 4}I", raw)
    packed = struct.pack(f">{len(words)}I", *words)
    return socket.inet_ntop(socket.AF_INET if len(packed) == 4 else socket.AF_INET6, packed)


def socket_inodes(pid: int) -> set[str]:
    """Inodes of the sockets open in process ``pid`` (every thread shares its fd table)."""
    found: set[str] = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in os.listdir(fd_dir):
        try:
            target = os.readlink(fd_dir / fd)
        except OSError:  # closed meanwhile
            continue
        if target.startswith("socket:["):
            found.add(target[len("socket:["):-1])
    return found


def inet_sockets(pids: list[int]) -> list[InetSocket]:
    """Every IPv4 and IPv6 socket (UDP, TCP) of the processes ``pids``, from the kernel's tables."""
    owner: dict[str, int] = {}
    for p in pids:
        for inode in socket_inodes(p):
            owner[inode] = p
    out: list[InetSocket] = []
    for table in TABLES:
        for line in Path(f"/proc/{pids[0]}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            pid = owner.get(fields[9])
            if pid is None:
                continue
            local, port = fields[1].split(":")
            remote = fields[2].split(":")[0]
            out.append(InetSocket(pid, table, _address(local), int(port, 16), _address(remote)))
    return out


def off_loopback(sockets: list[InetSocket]) -> list[InetSocket]:
    """The sockets bound to, or connected to, anything but 127.0.0.1 (IPv6 sockets always count)."""
    return [s for s in sockets
            if s.table.endswith("6") or s.local != "127.0.0.1" or s.remote not in ("0.0.0.0", "127.0.0.1")]
