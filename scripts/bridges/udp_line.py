"""The UDP line protocol of `comzmp live --source udp:PORT` (docs/live.md), shared by the bridges.

One sample per line, ``t_s, x_m[, z_m[, zmp_m[, fz_n]]]``: a missing field ends the line (a later
field needs the earlier ones, so a missing middle field is sent as ``nan`` and the line is then
dropped by comzmp as non-finite: map every field you send).
"""

import math
import socket


def format_line(t_s, x_m, z_m=None, zmp_m=None, fz_n=None):
    """One line (with its newline), or None when the time or the COM is not a finite number."""
    if t_s is None or x_m is None or not (math.isfinite(t_s) and math.isfinite(x_m)):
        return None
    fields = [f"{t_s:.6f}", f"{x_m:.6f}"]
    rest = [(z_m, "{:.5f}"), (zmp_m, "{:.6f}"), (fz_n, "{:.2f}")]
    # Trailing fields that are not there are left off.
    while rest and rest[-1][0] is None:
        rest.pop()
    for v, fmt in rest:
        fields.append("nan" if v is None else fmt.format(v))
    return ", ".join(fields) + "\n"


def parse_address(text):
    """``HOST:PORT`` or ``PORT`` (loopback) as a (host, port) pair."""
    host, _, port = text.rpartition(":")
    return (host or "127.0.0.1", int(port))


class Sender:
    """Lines to comzmp over UDP, several per datagram up to a size (one per call by default)."""

    def __init__(self, address, max_lines=1):
        self.address = address
        self.max_lines = max(1, max_lines)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.pending = []
        self.sent = 0

    def send(self, line):
        if line is None:
            return
        self.pending.append(line)
        if len(self.pending) >= self.max_lines:
            self.flush()

    def flush(self):
        if self.pending:
            self.sock.sendto("".join(self.pending).encode("ascii"), self.address)
            self.sent += len(self.pending)
            self.pending = []
