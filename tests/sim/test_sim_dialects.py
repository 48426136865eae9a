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


def rest(host):
    """The lines that follow, until the board goes quiet (an idle ``wait`` is not an answer)."""
    out = []
    while (line := host.readline(0.1)) is not None:
        if line != "wait":
            out.append(line)
    return out


def test_smoothie_answers_on_the_ok_line(make):
    printer, port, host = make(dialect="smoothie", config=sim.FirmwareConfig(start_z_mm=5.0))
    assert host.readline(0.1) == "Smoothie"
    drain(host)
    assert host.handshake() == ["ok"]
    assert host.send("M105") == ["ok T:21.3 /0.0 @0 B:21.3 /0.0 @0"]
    assert host.send("M114") == ["ok C: X:0.0000 Y:0.0000 Z:0.0000 E:0.0000"]  # unhomed: it believes Z 0
    assert host.send("G28", timeout_s=30) == ["ok"]
    host.send("G1 Z1.25 F600")
    assert host.send("M114") == ["ok C: X:0.0000 Y:0.0000 Z:1.2500 E:0.0000"]
    reply = host.send("M115")
    assert reply[0].startswith("FIRMWARE_NAME:Smoothieware,") and reply[1:] == ["ok"]  # several words: before


def test_smoothie_asks_for_a_bad_line_with_rs_alone(make):
    printer, port, host = make(dialect="smoothie")
    drain(host)
    host.handshake()
    host.raw("N1 M105*0")
    assert rest(host) == ["rs N1"]  # no error line, no ok
    host.raw(numbered(5, "M105"))
    assert rest(host) == ["rs N1"]
    host.raw(numbered(1, "M105"))
    assert rest(host) == ["ok T:21.3 /0.0 @0 B:21.3 /0.0 @0"]
    host.raw("M112")
    assert host.readline(0.1).startswith("!!")


def test_smoothie_says_wait_when_idle(make):
    printer, port, host = make(dialect="smoothie")
    drain(host)
    printer.clock.sleep(2.5)
    assert [host.readline(0.01) for _ in range(3)][:2] == ["wait"] * 2


def test_ok_first_answers_behind_its_ok(make):
    printer, port, host = make(dialect="ok-first", config=sim.FirmwareConfig(start_z_mm=5.0))
    assert host.readline(0.1) == "start"
    drain(host)
    assert host.handshake() == ["ok"]
    assert host.send("M105") == ["ok"] and rest(host) == ["T:21.2 /0.0 B:22.9 /0.0"]
    assert host.send("M115") == ["ok"]
    info = rest(host)
    assert info[0].startswith("FIRMWARE_NAME:ok-first") and "Cap:EMERGENCY_PARSER:1" in info[1:]
    assert host.send("G28", timeout_s=30) == ["ok"] and rest(host) == []  # a command without an answer
    host.send("G1 Z2.5 F600")
    assert host.send("M114") == ["ok"] and rest(host) == ["X:0.00 Y:0.00 Z:2.50 E:0.00 Count X:0 Y:0 Z:1000"]


@pytest.mark.parametrize("dialect, answer", [
    ("ok-first", ["X:0.00 Y:0.00 Z:0.00 E:0.00 Count X:0 Y:0 Z:0"]),  # the answer still comes behind
    ("smoothie", []),  # the answer was on the ok line: lost with it
    ("marlin", ["X:0.00 Y:0.00 Z:0.00 E:0.00 Count X:0 Y:0 Z:0"]),  # before it
])
def test_a_lost_ok_takes_only_an_answer_on_the_ok_line_with_it(make, dialect, answer):
    printer, port, host = make(dialect=dialect, faults="lost_ok@2")
    drain(host)
    host.handshake()
    host.raw(numbered(1, "M114"))
    assert rest(host) == answer


def test_a_dialect_refuses_an_unknown_answer_place():
    with pytest.raises(sim.SimError, match="position_at must be one of before, ok_line, after"):
        sim.dialects.Dialect(**{**sim.dialects.MARLIN.__dict__, "position_at": "beside"})
