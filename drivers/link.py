"""The G-code link's vocabulary: the client's states, what one command gives back, and what the link counts."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field


class State(enum.Enum):
    DISCONNECTED = "disconnected"
    CONNECTING = "connecting"
    IDLE = "idle"  # handshake done, nothing in flight
    AWAITING_OK = "awaiting_ok"  # one line in flight
    RESEND_PENDING = "resend_pending"  # a resend was asked for; waiting for the trailing ok before sending it
    PROBING = "probing"  # the deadline passed; an M105 is out to provoke a reply
    AWAITING_DATA = "awaiting_data"  # acknowledged; the answer that follows its ok is still coming
    FAILED = "failed"  # halted, reset, disconnected or unresponsive: only emergency_stop and close are allowed



@dataclass
class Response:
    """What came back for one command: its ``ok`` line and its data (``M114``'s position, ``M115``'s report).

    ``lines`` holds the command's data wherever the firmware put it: the lines before its ``ok``, the payload of
    the ``ok`` line itself (``T:21.3 /0.0``, ``C: X:0.0000 ...``), and the lines after it.
    """

    command: str
    line_number: int
    ok: str = ""
    lines: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    sent_s: float = 0.0  # clock time of the line's last transmission: when the firmware (last) received it
    errors: list[str] = field(default_factory=list)  # non-fatal Error: lines the firmware sent meanwhile
    retransmitted: bool = False  # sent again after a timeout (firmware that drops bad lines silently)


@dataclass
class Stats:
    sent: int = 0
    resends: int = 0
    lost_oks_recovered: int = 0
    busy: int = 0
    probes: int = 0
    stale_oks: int = 0
