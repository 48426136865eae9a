"""The clock contract of docs/sim.md: what advances virtual time, by how much, and determinism."""

import pytest
import serial

import sim
from sim.clock import RealClock, VirtualClock


def test_events_run_in_time_order_ties_in_scheduling_order():
    clock, seen = VirtualClock(), []
    clock.call_at(2.0, lambda: seen.append(("b", clock.monotonic())))
    clock.call_at(1.0, lambda: seen.append(("a", clock.monotonic())))
    clock.call_at(2.0, lambda: seen.append(("c", clock.monotonic())))
    clock.call_at(5.0, lambda: seen.append(("late", clock.monotonic())))
    clock.sleep(3.0)
    assert seen == [("a", 1.0), ("b", 2.0), ("c", 2.0)]
    assert clock.monotonic() == 3.0 and clock.time() == clock._epoch + 3.0


def test_events_scheduled_by_events_and_cancel():
    clock, seen = VirtualClock(), []

    def tick():
        seen.append(clock.monotonic())
        if len(seen) < 3:
            clock.call_later(1.0, tick)
    clock.call_later(1.0, tick)
    h = clock.call_at(2.5, lambda: seen.append("never"))
    clock.cancel(h)
    clock.advance_to(10)
    assert seen == [1.0, 2.0, 3.0]
    with pytest.raises(ValueError):
        clock.sleep(-1)


def test_read_timeout_advances_exactly_the_timeout_when_nothing_comes(make):
    printer, port, host = make()
    port.timeout = 0
    assert port.read(1000).startswith(b"start\n")  # the banner is there at once, no time passes
    assert printer.clock.monotonic() == 0.0
    port.timeout = 2.5
    assert port.read(1) == b""
    assert printer.clock.monotonic() == 2.5


def test_read_returns_at_the_event_that_fills_it(make):
    printer, port, host = make()
    port.reset_input_buffer()
    port.write(b"G4 P750\n")
    port.timeout = 10
    assert port.read(3) == b"ok\n"
    assert printer.clock.monotonic() == pytest.approx(0.75 + sim.FirmwareConfig().line_latency_s)


def test_in_waiting_never_advances_time(make):
    printer, port, host = make()
    port.reset_input_buffer()
    port.write(b"G4 S1\n")
    assert port.in_waiting == 0 and printer.clock.monotonic() == 0.0
    printer.clock.sleep(1.1)  # the host's own sleep runs the firmware's events
    assert port.in_waiting == 3


def test_blocking_read_with_nothing_scheduled_is_an_error(make):
    printer, port, host = make()
    port.reset_input_buffer()
    port.timeout = None
    with pytest.raises(sim.SimError, match="block forever"):
        port.read(1)


def test_blocking_read_waits_as_long_as_needed(make):
    printer, port, host = make()
    port.reset_input_buffer()
    port.write(b"G4 S100\n")
    port.timeout = None
    assert port.read(3) == b"ech"  # the first keep-alive, 2 s in
    assert printer.clock.monotonic() == pytest.approx(2.0005)


def run_script(seed, faults="checksum:0.2,lost_ok:0.05,busy:0.1:3s,resend_no_ok:0.05"):
    printer = sim.Simulator(faults=faults, seed=seed, config=sim.FirmwareConfig(start_z_mm=3.0))
    url = sim.open_url(printer)
    port = serial.serial_for_url(url, timeout=1.0)
    from simhost import Host
    host = Host(port, printer.clock)
    host.handshake()
    host.send("G28", timeout_s=20)
    for layer in range(1, 11):
        for cmd in (f"G1 Z{layer * 0.05 + 1:.2f} F300", f"G1 Z{layer * 0.05:.2f} F150", "M400", "M106",
                    "G4 P800", "M107"):
            for _ in range(5):  # resend a few times, then go on: this host is only a test prop
                r = host.send(cmd, timeout_s=8)
                if r[-1] is not None and r[-1].startswith("ok") and not any(x and x.startswith("Resend") for x in r):
                    break
                host.n -= 1
    port.close()
    sim.forget(url)
    return printer


def test_same_seed_same_transcript_and_ledger():
    a, b = run_script(7), run_script(7)
    assert a.transcript_text() == b.transcript_text()
    assert a.ledger.to_json() == b.ledger.to_json()
    c = run_script(8)
    assert c.transcript_text() != a.transcript_text()


def test_real_clock_scale_and_queue():
    clock, seen = RealClock(scale=1000.0), []
    clock.call_at(clock.monotonic() + 50.0, lambda: seen.append(clock.event_time()))
    assert clock.wait_until(lambda: bool(seen), clock.monotonic() + 5000.0)  # ~50 ms of wall time
    assert seen[0] == pytest.approx(clock.monotonic(), abs=60.0)
    with pytest.raises(sim.SimError):
        RealClock(scale=0)
