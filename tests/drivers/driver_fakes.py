"""Test doubles for the drivers: a fake clock, and a scripted Marlin-like firmware behind a fake serial port.

The firmware here is deliberately small and scripted (it is not the simulator): each test says which replies to
distort, drop or add, so that one state-machine path is exercised at a time.
"""

from __future__ import annotations

import collections
import re

from drivers.gcode import checksum


class FakeClock:
    def __init__(self, t=1000.0):
        self.t = t
        self.sleeps = []

    def monotonic(self):
        return self.t

    def sleep(self, seconds):
        self.sleeps.append(seconds)
        if seconds > 0:
            self.t += seconds


class MiniMarlin:
    """Checks line numbers and checksums like Marlin, executes G28/G1 Z/G4/M400/M114/M105 in virtual time.

    ``script`` maps a received-line counter (1-based count of lines received) or a command word to a fault:
    "drop" (the line is never seen), "lose_ok", "corrupt" (checksum error + resend + ok), "resend_no_ok",
    "busy:<n>" (n keep-alives before the ok), "reset", "halt", "silence" (nothing ever again).

    Where an answer goes, ``order``: "before" its ok (Marlin: M114's position on a line of its own, M105's
    temperatures on the ok line), "ok_line" (one-line answers on the ok line: ``ok X:.. Z:..``, ``ok T:..``) or
    "after" (``ok`` first, then the answer). ``ok_style``: "plain", "advanced" (``ok N<n> P15 B3``) or "line"
    (Repetier's ``ok <n>``, with M105's temperatures on a line of their own). A lost ok takes a payload on the ok
    line with it; answers on lines of their own still come.
    """

    ORDERS = ("before", "ok_line", "after")
    OK_STYLES = ("plain", "advanced", "line")

    def __init__(self, clock, script=None, advanced_ok=False, boot=True, z_decimals=2, order="before",
                 ok_style=None):
        self.clock = clock
        self.script = dict(script or {})
        self.advanced_ok = advanced_ok
        self.ok_style = ok_style or ("advanced" if advanced_ok else "plain")
        self.order = order
        self.z_decimals = z_decimals
        self.expected = 1
        self.z_mm = 0.0
        self.homed = False
        self.light = False
        self.busy_until = 0.0
        self.outbox = collections.deque()  # (due_time, text)
        self.received = []  # commands executed, in order
        self.raw = []  # every line received
        self.light_log = []  # (t, on)
        self.silent = False
        self.count = 0
        if boot:
            self.say("start", "echo:Marlin 2.1.2", "echo: Last Updated: 2023")

    def say(self, *lines, delay=0.0):
        due = max(self.clock.monotonic() + delay, self.outbox[-1][0] if self.outbox else 0.0)
        for line in lines:
            self.outbox.append((due, line))

    def receive(self, raw):
        raw = raw.strip()
        self.raw.append(raw)
        if self.silent:
            return
        if raw == "M112":
            self.say("Error:Printer halted. kill() called!")
            self.silent = True
            self.light = False
            return
        self.count += 1
        m = re.match(r"^N(\d+) (.*)\*(\d+)$", raw)
        if not m:
            self.say("Error:No Line Number with checksum, Last Line: %d" % (self.expected - 1))
            return
        n, cmd, cs = int(m.group(1)), m.group(2), int(m.group(3))
        word = cmd.split()[0]
        fault = self.script.pop(self.count, None) or self.script.pop(word, None)
        if callable(fault):
            if fault(self, n, cmd):
                return
            fault = None
        if fault == "drop":
            return
        if fault == "silence":
            self.silent = True
            return
        if fault == "reset":
            self.expected = 1
            self.homed = False
            self.say("start", "echo:Marlin 2.1.2")
            return
        if fault == "halt":
            self.say("Error:Printer halted. kill() called!")
            self.silent = True
            return
        if fault in ("corrupt", "resend_no_ok") or checksum(f"N{n} {cmd}") != cs:
            self.say(f"Error:checksum mismatch, Last Line: {self.expected - 1}", f"Resend: {self.expected - 1 + 1}")
            if fault != "resend_no_ok":
                self.say("ok")
            return
        if word == "M110":
            self.expected = int(cmd.split()[1][1:]) + 1
            self.say(self.ok(n))
            return
        if n != self.expected:
            self.say(f"Error:Line Number is not Last Line Number+1, Last Line: {self.expected - 1}",
                     f"Resend: {self.expected}", "ok")
            return
        self.expected += 1
        self.received.append(cmd)
        replies, duration = self.execute(cmd)
        if fault and fault.startswith("busy:"):
            k = int(fault.split(":")[1])
            for i in range(k):
                self.say("echo:busy: processing", delay=2.0 * (i + 1))
            duration = 0.5
        self.say(*self.answer(n, cmd, replies, lost_ok=fault == "lose_ok"), delay=duration)

    def answer(self, n, cmd, replies, lost_ok=False):
        """The lines that answer line ``n``, its ok placed by ``order`` (without the ok when it is lost)."""
        ok = self.ok(n)
        if cmd.startswith("M105"):
            replies = ["T:21.0 /0.0 B:21.0 /0.0"]
        on_ok = len(replies) == 1 and (self.order == "ok_line" or (
            self.order == "before" and cmd.startswith("M105") and self.ok_style != "line"))
        if on_ok:
            return [] if lost_ok else [f"{ok} {replies[0]}"]
        if lost_ok:
            return replies
        return [ok, *replies] if self.order == "after" else [*replies, ok]

    def ok(self, n, cmd=""):
        if self.ok_style == "advanced":
            return f"ok N{n} P15 B3"
        return f"ok {n}" if self.ok_style == "line" else "ok"

    def execute(self, cmd):
        word, *args = cmd.split()
        params = {a[0]: float(a[1:]) for a in args if len(a) > 1 and a[0].isalpha()}
        now = self.clock.monotonic()
        start = max(now, self.busy_until)
        if word == "G28":
            duration = self.z_mm / 10.0 * 60.0 / 60.0 + 1.0
            self.z_mm, self.homed = 0.0, True
            self.busy_until = start + duration
            return [], self.busy_until - now
        if word in ("G1", "G0"):
            if "Z" in params:
                feed = params.get("F", 60.0)
                dz = abs(params["Z"] - self.z_mm)
                self.z_mm = params["Z"]
                self.busy_until = start + dz / feed * 60.0
            return [], 0.0
        if word == "M400":
            return [], max(0.0, self.busy_until - now)
        if word == "G4":
            d = params.get("P", 0.0) / 1000.0 + params.get("S", 0.0)
            return [], max(0.0, self.busy_until - now) + d
        if word == "M114":
            z = f"{self.z_mm:.{self.z_decimals}f}"
            return [f"X:0.00 Y:0.00 Z:{z} E:0.00 Count X:0 Y:0 Z:{round(self.z_mm * 400)}"], 0.0
        if word == "M115":
            return ["FIRMWARE_NAME:Marlin 2.1.2 (MiniMarlin) PROTOCOL_VERSION:1.0 MACHINE_TYPE:DLP",
                    "Cap:EMERGENCY_PARSER:1", "Cap:BUSY_PROTOCOL:1"], 0.0
        if word == "M106":
            self.light = True
            self.light_log.append((now, True))
        if word == "M107":
            self.light = False
            self.light_log.append((now, False))
        return [], 0.0

    def pop_due(self):
        if self.outbox and self.outbox[0][0] <= self.clock.monotonic():
            return self.outbox.popleft()[1]
        return None


class FakePort:
    """pyserial-like port in front of a MiniMarlin; an empty read returns b'' at once, as if the timeout passed."""

    def __init__(self, firmware, timeout=0.1, disconnect_after_writes=None):
        self.firmware = firmware
        self.timeout = timeout
        self.writes = []
        self.closed = False
        self.disconnect_after_writes = disconnect_after_writes

    def write(self, data):
        if self.disconnect_after_writes is not None and len(self.writes) >= self.disconnect_after_writes:
            raise OSError(5, "Input/output error")
        text = data.decode("ascii")
        self.writes.append(text.strip())
        self.firmware.receive(text)
        return len(data)

    def flush(self):
        pass

    def readline(self):
        if self.closed:
            raise OSError(9, "port closed")
        if self.disconnect_after_writes is not None and len(self.writes) >= self.disconnect_after_writes:
            raise OSError(5, "Input/output error")
        line = self.firmware.pop_due()
        return b"" if line is None else (line + "\n").encode("ascii")

    def close(self):
        self.closed = True
