"""Invariants of the simulated board under any seeded fault sequence (hypothesis), whatever the host does."""

import serial
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sim
from sim.lines import numbered

RATIO_KINDS = ("checksum", "lost_ok", "resend_no_ok", "busy")
AT_KINDS = ("reset", "fatal", "stall", "disconnect", "checksum", "lost_ok")


@st.composite
def fault_specs(draw):
    items = [f"{k}:{draw(st.sampled_from([0, 0.05, 0.2, 0.5]))}" for k in RATIO_KINDS if draw(st.booleans())]
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(AT_KINDS))
        at = draw(st.integers(1, 40))
        items.append(f"{kind}@{at}" + (":3s" if kind == "stall" else ""))
    if draw(st.booleans()):
        items.append(f"reset@{draw(st.integers(1, 60))}s")
    return ",".join(items)


def run(spec, seed, dialect):
    """A careless host: a fixed script, resends when asked, a reopen after a disconnect, never gives up early."""
    printer = sim.Simulator(dialect=dialect, faults=spec, seed=seed, config=sim.FirmwareConfig(start_z_mm=1.0))
    url = sim.open_url(printer)
    port = serial.serial_for_url(url, timeout=2.0)
    script = ["M110 N0", "G28"] + ["G1 Z0.5 F600", "G1 Z0.1 F300", "M400", "M106", "G4 P500", "M107"] * 3
    n, i, attempts = 0, 0, 0
    while i < len(script) and attempts < 80:
        attempts += 1
        cmd = script[i]
        n = 0 if cmd.startswith("M110") else n + 1
        try:
            port.write((numbered(n, cmd) + "\n").encode())
            resend = None
            deadline = printer.clock.monotonic() + 15.0  # keep-alives and Repetier's "wait" must not hold us
            while printer.clock.monotonic() < deadline:
                line = port.readline().decode().strip()
                if not line:
                    break
                if line.startswith(("Resend:", "Resend: ")):
                    resend = int(line.split(":")[1])
                if line.startswith("ok"):
                    break
            if resend is not None:
                n = resend - 1
                continue
            i += 1
        except serial.SerialException:
            port.close()
            port.open()
            n -= 1
    port.close()
    sim.forget(url)
    return printer


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=fault_specs(), seed=st.integers(0, 2**16),
       dialect=st.sampled_from(["marlin", "marlin-advanced-ok", "repetier", "reprap", "klipper"]))
def test_board_invariants_under_faults(spec, seed, dialect):
    printer = run(spec, seed, dialect)
    ledger = printer.ledger
    times = [e.t_s for e in ledger.events]
    assert times == sorted(times)
    assert all(0 <= e.z_um <= 150_000 for e in ledger.events if e.z_um is not None)
    intervals = ledger.light_intervals()
    for a, b in zip(intervals, intervals[1:]):
        assert a.t_off is not None and a.t_on <= a.t_off <= b.t_on
    # the light never survives a reset, a kill or a fatal error
    for t in ledger.resets() + ledger.emergency_stops() + [e.t_s for e in ledger.of_kind("fatal")]:
        assert not any(iv.t_on < t and (iv.t_off is None or iv.t_off > t) for iv in intervals)
    # never more acknowledgements than lines received: a spurious ok would desynchronise any host
    oks = sum(1 for line in printer.board_lines() if line.startswith("ok"))
    assert oks <= len(printer.host_lines())
    # and the same seed tells the same story
    assert run(spec, seed, dialect).transcript_text() == printer.transcript_text()
