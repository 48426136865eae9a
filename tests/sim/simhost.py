"""A deliberately small host for the tests: one line in flight, numbered lines, resends obeyed.

It is not the project's driver (sim must never depend on drivers); it exists so the tests can talk to the
simulator the way any host does, through a pyserial-like port with ``read``/``write``.
"""

from __future__ import annotations

from sim.lines import numbered


class Host:
    def __init__(self, port, clock):
        self.port, self.clock = port, clock
        self.n = 0
        self.log: list[str] = []

    def readline(self, timeout_s: float = 5.0) -> str | None:
        """One reply line, or None after ``timeout_s`` of clock time with no complete line."""
        deadline = self.clock.monotonic() + timeout_s
        buf = bytearray()
        while True:
            left = deadline - self.clock.monotonic()
            if left <= 0:
                return None
            self.port.timeout = left
            c = self.port.read(1)
            if not c:
                return None
            if c == b"\n":
                line = buf.decode()
                self.log.append(line)
                return line
            buf += c

    def raw(self, line: str) -> None:
        self.port.write((line + "\n").encode())

    def until_ok(self, timeout_s: float = 5.0) -> list[str]:
        """Lines up to and including the next ``ok...`` (a trailing ``None`` marks a timeout)."""
        out = []
        while True:
            line = self.readline(timeout_s)
            out.append(line)
            if line is None or line.startswith("ok"):
                return out

    def send(self, command: str, timeout_s: float = 5.0) -> list[str]:
        """Send ``command`` as the next numbered line, obey resends; the replies up to its ``ok``."""
        self.n += 1
        if command.startswith("M110"):
            self.n = int(command.split("N")[1]) if "N" in command else 0
        self.raw(numbered(self.n, command))
        return self.until_ok(timeout_s)

    def handshake(self) -> list[str]:
        return self.send("M110 N0")
