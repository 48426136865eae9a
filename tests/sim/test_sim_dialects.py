"""Dialect variants from printer-notes.md: reply formats and how strictly lines are checked."""

import pytest

import sim
from sim.lines import checksum, numbered


def drain(host):
    while host.readline(0.1) is not None:
        pass


def test_marlin_advanced_ok(make):
    printer, port, host = make(advanced_ok=True)
    drain(host)
    assert host.handshake() == ["ok N0 P16 B3"]
    host.raw("M400")  # unnumbered: no N
    assert host.until_ok() == ["ok P16 B3"]
    assert host.send("M105") == ["ok T:21.2 /0.0 B:22.9 /0.0"]


def test_advanced_ok_counts_free_planner_slots(ready):
    printer, host = ready(dialect="marlin-advanced-ok")
    assert host.send("G1 Z10 F600") == [f"ok N{host.n} P15 B3"]
    assert host.send("G1 Z20 F600") == [f"ok N{host.n} P14 B3"]


def test_repetier(make):
    printer, port, host = make(dialect="repetier")
    assert host.readline(0.1) == "start"
    drain(host)
    assert host.handshake() == ["ok 0"]
    assert host.send("M105") == ["T:21.2 /0.0 B:22.9 /0.0", "ok 1"]
    host.raw(numbered(5, "M105"))
    assert host.until_ok() == ["Error:expected line 2 got 5", "Resend:2", "ok"]
    host.raw("N2 M105*1")
    assert host.until_ok() == ["Error:Wrong checksum", "Resend:2", "ok"]
    host.raw("M112")
    assert host.readline(0.1).startswith("fatal:")


def test_repetier_says_wait_when_idle(make):
    printer, port, host = make(dialect="repetier")
    drain(host)
    printer.clock.sleep(3.0)
    assert [host.readline(0.01) for _ in range(4)][:3] == ["wait"] * 3


def test_reprap_drops_bad_checksums_silently(make):
    printer, port, host = make(dialect="reprap")
    drain(host)
    host.raw("N1 M105*0")
    assert host.readline(3.0) is None  # only a timeout reveals it
    host.raw(numbered(1, "M105"))
    assert host.until_ok() == ["ok T:21.2 /0.0 B:22.9 /0.0"]
    host.raw(numbered(7, "M105"))  # line numbers are not enforced
    assert host.until_ok()[-1].startswith("ok")


def test_reprap_checksum_fault_is_a_silent_drop(make):
    printer, port, host = make(dialect="reprap", faults="checksum@1")
    drain(host)
    host.raw(numbered(1, "M105"))
    assert host.readline(2) is None


def test_klipper_ignores_numbers_and_checksums(make):
    printer, port, host = make(dialect="klipper")
    assert host.readline(0.1) == "// Klipper state: Ready"
    host.raw("N9 M105*0")
    assert host.until_ok() == ["ok B:22.9 /0.0 T0:21.2 /0.0"]
    host.raw("N3 FROB*1")
    assert host.until_ok() == ['!! Unknown command:"FROB"', "ok"]
    host.raw("G1 Z3")
    assert host.until_ok()[0].startswith("!! Must home axis first")
    host.raw("M112")
    assert host.readline(0.1) == "!! Shutdown due to M112 command"


def test_unknown_dialect():
    with pytest.raises(sim.SimError, match="did you mean 'marlin'"):
        sim.Simulator(dialect="marlinn")
    with pytest.raises(sim.SimError, match="Marlin option"):
        sim.Simulator(dialect="klipper", advanced_ok=True)
