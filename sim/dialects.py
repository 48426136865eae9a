"""What each firmware family says, and how strictly it checks lines (../shared/docs/printer-notes.md).

A dialect is data, not code: the firmware model reads these fields and never asks "am I Klipper?".
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from sim.errors import SimError

__all__ = ["Dialect", "DIALECTS", "dialect_named", "ANSWER_PLACES"]

ANSWER_PLACES = ("before", "ok_line", "after")


@dataclass(frozen=True)
class Dialect:
    """Reply formats and checking rules of one firmware family.

    ``line_check``: "marlin" (line numbers and checksums, errors answered with a resend and ``ok``),
    "checksum_drop" (a line with a bad checksum is dropped silently; line numbers not enforced), "none"
    (``N`` and ``*`` are stripped and ignored).

    Where a query's answer goes, for ``M105`` (``temps_at``), ``M114`` (``position_at``) and ``M115``
    (``info_at``): "before" the ``ok`` on lines of its own, on the "ok_line" (``ok T:21.3 /0.0``; an answer of
    several lines still goes before it), or "after" the ``ok``. An empty error template sends the resend
    request alone.
    """

    name: str
    line_check: str
    ok_style: str  # "plain", "advanced" (ok N.. P.. B..) or "line" (ok <n>)
    err_checksum: str
    err_line: str
    err_no_checksum: str
    err_no_line: str
    resend: str  # format with {n}
    resend_ok: bool  # an ``ok`` follows the resend request
    killed: tuple[str, ...]
    fatal: tuple[str, ...]
    stopped: str  # the answer to a command while stopped
    unknown: str  # format with {cmd}
    home_first: str
    busy: str | None  # keep-alive line during long commands, None if the firmware is silent
    idle_wait_s: float | None  # "wait" sent every this many seconds when idle (Repetier)
    banner: tuple[str, ...]
    m115: tuple[str, ...]
    temps: str
    m114: str  # format with {z} (mm) and {count}
    temps_at: str = "ok_line"
    position_at: str = "before"
    info_at: str = "before"

    def __post_init__(self):
        for name in ("temps_at", "position_at", "info_at"):
            if getattr(self, name) not in ANSWER_PLACES:
                raise SimError(f"Dialect.{name} must be one of {', '.join(ANSWER_PLACES)}, got {getattr(self, name)!r}")


_MARLIN_BANNER = ("start", "echo:Marlin 2.1.2.1 (sim4d)", "echo: Last Updated: 2026-12-01 | Author: (fab4d sim)",
                  "echo:Compiled: Dec 14 2026", "echo: Free Memory: 4120  PlannerBufferBytes: 1408")
_MARLIN_M115 = ("FIRMWARE_NAME:Marlin 2.1.2.1 (sim4d) SOURCE_CODE_URL:github.com/MarlinFirmware/Marlin "
                "PROTOCOL_VERSION:1.0 MACHINE_TYPE:fab4d-sim EXTRUDER_COUNT:0 "
                "UUID:00000000-0000-4000-8000-000000000000",
                "Cap:SERIAL_XON_XOFF:0", "Cap:EEPROM:0", "Cap:AUTOREPORT_TEMP:1", "Cap:EMERGENCY_PARSER:1",
                "Cap:BUSY_PROTOCOL:1", "Cap:HOST_ACTION_COMMANDS:0")

MARLIN = Dialect(
    name="marlin", line_check="marlin", ok_style="plain",
    err_checksum="Error:checksum mismatch, Last Line: {last}",
    err_line="Error:Line Number is not Last Line Number+1, Last Line: {last}",
    err_no_checksum="Error:No Checksum with line number, Last Line: {last}",
    err_no_line="Error:No Line Number with checksum, Last Line: {last}",
    resend="Resend: {n}", resend_ok=True,
    killed=("Error:Printer halted. kill() called!",),
    fatal=("Error:MAXTEMP triggered, system stopped! Heater_ID: bed",
           "Error:Printer stopped due to errors. Fix the error and use M999 to restart."),
    stopped="Error:Printer stopped due to errors. Fix the error and use M999 to restart.",
    unknown='echo:Unknown command: "{cmd}"', home_first="echo:Home Z First",
    busy="echo:busy: processing", idle_wait_s=None,
    banner=_MARLIN_BANNER, m115=_MARLIN_M115,
    temps="T:21.2 /0.0 B:22.9 /0.0",
    m114="X:0.00 Y:0.00 Z:{z:.2f} E:0.00 Count X:0 Y:0 Z:{count}",
)

MARLIN_ADVANCED_OK = MARLIN.__class__(**{**MARLIN.__dict__, "name": "marlin-advanced-ok", "ok_style": "advanced"})

REPETIER = Dialect(
    name="repetier", line_check="marlin", ok_style="line",
    err_checksum="Error:Wrong checksum", err_line="Error:expected line {expected} got {got}",
    err_no_checksum="Error:Missing checksum", err_no_line="Error:Missing linenumber",
    resend="Resend:{n}", resend_ok=True,
    killed=("fatal:Emergency stop - printer halted. Reset to continue.",),
    fatal=("fatal:Heater/sensor failure. Printer stopped and heaters disabled due to this error. Fix error and "
           "restart with M999.",),
    stopped="fatal:Printer stopped. Fix error and restart with M999.",
    unknown="Unknown command:{cmd}", home_first="warning: Home Z first",
    busy="busy:processing", idle_wait_s=1.0,
    banner=("start", "Info:Repetier-Firmware 1.0.4 (sim4d)", "Info:FIRMWARE_NAME:Repetier_1.0.4"),
    m115=("FIRMWARE_NAME:Repetier_1.0.4 (sim4d) FIRMWARE_URL:github.com/repetier/Repetier-Firmware/ "
          "PROTOCOL_VERSION:1.0 MACHINE_TYPE:fab4d-sim EXTRUDER_COUNT:0 REPETIER_PROTOCOL:3",
          "Cap:EMERGENCY_PARSER:1", "Cap:BUSY_PROTOCOL:1"),
    temps="T:21.2 /0.0 B:22.9 /0.0",
    m114="X:0.00 Y:0.00 Z:{z:.3f} E:0.0000",
    temps_at="before",
)

REPRAP = Dialect(
    name="reprap", line_check="checksum_drop", ok_style="plain",
    err_checksum="", err_line="", err_no_checksum="", err_no_line="",
    resend="", resend_ok=True,
    killed=("Error: Emergency stop, attempting to reset",),
    fatal=("Error: Heater fault on bed, printer stopped. Use M999 to restart.",),
    stopped="Error: Printer is halted. Use M999 to restart.",
    unknown='Error: Unknown command: "{cmd}"', home_first="Error: G0/G1: insufficient axes homed",
    busy=None, idle_wait_s=None,
    banner=("start", "RepRapFirmware for fab4d-sim version 3.4.6 (sim4d) running"),
    m115=("FIRMWARE_NAME: RepRapFirmware for fab4d-sim FIRMWARE_VERSION: 3.4.6 ELECTRONICS: simulated "
          "FIRMWARE_DATE: 2026-12-01",),
    temps="T:21.2 /0.0 B:22.9 /0.0",
    m114="X:0.000 Y:0.000 Z:{z:.3f} E:0.000 Count 0 0 {count}",
)

KLIPPER = Dialect(
    name="klipper", line_check="none", ok_style="plain",
    err_checksum="", err_line="", err_no_checksum="", err_no_line="",
    resend="", resend_ok=True,
    killed=("!! Shutdown due to M112 command",),
    fatal=("!! MCU 'mcu' shutdown: ADC out of range",),
    stopped="!! Printer is shutdown",
    unknown='!! Unknown command:"{cmd}"', home_first="!! Must home axis first: 0.000 0.000 10.000 [0.000]",
    busy=None, idle_wait_s=None,
    banner=("// Klipper state: Ready",),
    m115=("FIRMWARE_NAME:Klipper FIRMWARE_VERSION:v0.12.0-sim4d",),
    temps="B:22.9 /0.0 T0:21.2 /0.0",
    m114="X:0.000 Y:0.000 Z:{z:.3f} E:0.000",
)

# Smoothieware's answers on the ok line (ok T:.. for M105, ok C: X:.. for M114), its bare "rs N<n>" resend
# request with no error line and no ok, "!!" while halted; "wait" when idle.
SMOOTHIE = Dialect(
    name="smoothie", line_check="marlin", ok_style="plain",
    err_checksum="", err_line="", err_no_checksum="", err_no_line="",
    resend="rs N{n}", resend_ok=False,
    killed=("!! Emergency Stop Requested - reset or M999 required to exit HALT state",),
    fatal=("!! Heater fault: bed, HALTED - reset or M999 required to exit HALT state",),
    stopped="!!", unknown="error:Unsupported command - {cmd}", home_first="!! Must home Z first",
    busy=None, idle_wait_s=1.0,
    banner=("Smoothie",),
    m115=("FIRMWARE_NAME:Smoothieware, FIRMWARE_URL:http%3A//smoothieware.org, X-FIRMWARE_VERSION:edge-sim4d, "
          "X-SYSTEM_CLOCK:120MHz, X-AXES:3",),
    temps="T:21.3 /0.0 @0 B:21.3 /0.0 @0",
    m114="C: X:0.0000 Y:0.0000 Z:{z:.4f} E:0.0000",
    temps_at="ok_line", position_at="ok_line", info_at="before",
)

# A Marlin-like board that acknowledges first and answers after its ok (as Repetier answers M115): every
# query's answer comes behind its ok.
OK_FIRST = MARLIN.__class__(**{
    **MARLIN.__dict__, "name": "ok-first",
    "banner": ("start", "echo:ok-first 1.0 (sim4d)"),
    "m115": ("FIRMWARE_NAME:ok-first 1.0 (sim4d) PROTOCOL_VERSION:1.0 MACHINE_TYPE:fab4d-sim EXTRUDER_COUNT:0",
             "Cap:EMERGENCY_PARSER:1", "Cap:BUSY_PROTOCOL:1", "Cap:AUTOREPORT_TEMP:1"),
    "temps_at": "after", "position_at": "after", "info_at": "after"})

DIALECTS = {d.name: d for d in (MARLIN, MARLIN_ADVANCED_OK, REPETIER, REPRAP, KLIPPER, SMOOTHIE, OK_FIRST)}


def dialect_named(name: str, advanced_ok: bool = False) -> Dialect:
    """The dialect called ``name`` (``marlin`` with ``advanced_ok`` gives ``marlin-advanced-ok``).

    Raises
    ------
    SimError
        For an unknown name, with the closest known one as a hint.
    """
    key = (name or "marlin").lower()
    if key in ("marlin_advanced_ok", "advanced_ok", "advanced-ok"):
        key = "marlin-advanced-ok"
    if key == "marlin" and advanced_ok:
        key = "marlin-advanced-ok"
    if key not in DIALECTS:
        near = difflib.get_close_matches(key, DIALECTS, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise SimError(f"unknown dialect {name!r} (known: {', '.join(DIALECTS)}){hint}")
    if advanced_ok and not DIALECTS[key].name.startswith("marlin"):
        raise SimError(f"advanced_ok is a Marlin option; dialect {name!r} has its own ok format")
    return DIALECTS[key]
