"""Golden transcripts: a change in what the board says, or when, shows up in review.

Regenerate after an intended change with ``SIM_UPDATE_GOLDEN=1 pytest tests/sim/test_sim_golden.py``.
"""

import os
import pathlib

import pytest
import serial

import sim
from simhost import Host

GOLDEN = pathlib.Path(__file__).parent / "golden"

SCRIPT = ["M115", "G28", "G1 Z0.05 F300", "M400", "M114", "M106 S255", "G4 P2500", "M107",
          "G1 Z5.05 F120", "G1 Z0.10 F60", "M400", "M114", "M106", "G4 S2", "M107", "M105"]


def session(dialect, faults):
    printer = sim.Simulator(dialect=dialect, faults=faults, seed=4, config=sim.FirmwareConfig(start_z_mm=3.0))
    url = sim.open_url(printer)
    host = Host(serial.serial_for_url(url, timeout=1), printer.clock)
    host.handshake()
    for cmd in SCRIPT:
        replies = host.send(cmd, timeout_s=10)
        if any(r and r.startswith("Resend") for r in replies):
            host.n -= 1
            host.send(cmd, timeout_s=10)
    sim.forget(url)
    return printer.transcript_text() + "\n# ledger\n" + printer.ledger.to_json() + "\n"


@pytest.mark.parametrize("name, dialect, faults", [
    ("marlin_clean", "marlin", ""),
    ("marlin_faults", "marlin", "checksum@4,busy@7:3s,lost_ok@12"),
    ("repetier_clean", "repetier", ""),
    ("klipper_clean", "klipper", ""),
])
def test_golden_transcript(name, dialect, faults):
    text = session(dialect, faults)
    path = GOLDEN / f"{name}.txt"
    if os.environ.get("SIM_UPDATE_GOLDEN"):
        path.write_text(text)
    assert path.exists(), f"no golden file {path.name}: run with SIM_UPDATE_GOLDEN=1"
    assert text == path.read_text()
