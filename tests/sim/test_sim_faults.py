"""Each fault's grammar and what a host observes when it fires. Line counts: the handshake is line 1 and G28
line 2 in the ``ready`` fixture, so ``@3`` is the first line a test sends."""

import pytest
import serial

import sim
from sim.faults import FaultPlan, parse_faults
from sim.lines import numbered


# ------------------------------------------------------------------ grammar

def test_the_example_spec_parses():
    spec = parse_faults("checksum:0.05,lost_ok:0.02,resend_no_ok:0.01,busy:0.1,stall@40:30s,reset@120,"
                        "disconnect@200,fatal@300,checksum@5,7,9")
    assert spec.ratios == {"checksum": (0.05, None), "lost_ok": (0.02, None), "resend_no_ok": (0.01, None),
                           "busy": (0.1, 5.0)}
    assert spec.at_lines == {"stall": {40: 30.0}, "reset": {120: None}, "disconnect": {200: None},
                             "fatal": {300: None}, "checksum": {5: None, 7: None, 9: None}}
    assert parse_faults("reset@12.5s,stall@3s:250ms").at_times == ((3.0, "stall", 0.25), (12.5, "reset", None))
    assert parse_faults("") == parse_faults(None) == parse_faults("  ")


@pytest.mark.parametrize("spec, token", [
    ("checksun:0.1", "checksun:0.1"),
    ("checksum:1.5", "checksum:1.5"),
    ("checksum:abc", "checksum:abc"),
    ("reset@0", "reset@0"),
    ("reset@x", "reset@x"),
    ("5,7", "5"),
    ("checksum:0.1,,reset@3", ""),
    ("reset@3:5s", "reset@3:5s"),
    ("busy@3:5", "busy@3:5"),
    ("checksum@3s", "checksum@3s"),
    ("lost_ok", "lost_ok"),
])
def test_bad_specs_name_the_token(spec, token):
    with pytest.raises(sim.SimError) as e:
        parse_faults(spec)
    assert repr(token) in str(e.value)


def test_unknown_kind_gets_a_hint():
    with pytest.raises(sim.SimError, match="did you mean 'checksum'"):
        parse_faults("checksun:0.1")


def test_ratio_streams_are_seeded_and_independent():
    def hits(spec, seed, kind, n=2000):
        plan = FaultPlan(spec, seed)
        return [k for k in range(1, n + 1) if kind in plan.for_line(k)]
    a = hits("checksum:0.05", 1, "checksum")
    assert a == hits("checksum:0.05", 1, "checksum")
    assert a != hits("checksum:0.05", 2, "checksum")
    assert a == hits("checksum:0.05,lost_ok:0.5,busy:0.3", 1, "checksum")  # other faults don't shift it
    assert 60 < len(a) < 140


def test_triggers_fire_once():
    plan = FaultPlan("checksum@2", 0)
    assert [bool(plan.for_line(k)) for k in (1, 2, 2, 3)] == [False, True, False, False]


# ------------------------------------------------------------------ behaviour

def test_checksum_at_lines_asks_for_resends(ready):
    printer, host = ready(faults="checksum@3,4")
    host.raw(numbered(2, "M105"))
    assert host.until_ok() == ["Error:checksum mismatch, Last Line: 1", "Resend: 2", "ok"]
    host.raw(numbered(2, "M105"))  # line 4 fails too
    assert host.until_ok() == ["Error:checksum mismatch, Last Line: 1", "Resend: 2", "ok"]
    host.raw(numbered(2, "M105"))
    assert host.until_ok() == ["ok T:21.2 /0.0 B:22.9 /0.0"]


def test_resend_without_ok(ready):
    printer, host = ready(faults="resend_no_ok@3")
    host.raw(numbered(2, "M105"))
    assert host.until_ok(timeout_s=3) == ["Error:checksum mismatch, Last Line: 1", "Resend: 2", None]


def test_lost_ok_executes_but_says_nothing(ready):
    printer, host = ready(faults="lost_ok@3")
    assert host.send("M106", timeout_s=3) == [None]
    assert printer.ledger.light_is_on()
    assert host.send("M105")[-1].startswith("ok T:")


def test_busy_fault_adds_keepalives(ready):
    printer, host = ready(faults="busy@3:5s")
    t0 = printer.clock.monotonic()
    assert host.send("M105", timeout_s=10) == ["echo:busy: processing"] * 2 + ["ok T:21.2 /0.0 B:22.9 /0.0"]
    assert printer.clock.monotonic() == pytest.approx(t0 + 5 + sim.FirmwareConfig().line_latency_s)


def test_stall_is_silence_then_normal(ready):
    printer, host = ready(faults="stall@3:30s")
    t0 = printer.clock.monotonic()
    assert host.send("G4 S1", timeout_s=29) == [None]  # silent: no keep-alives either
    assert host.until_ok(5) == ["ok"]
    assert printer.clock.monotonic() == pytest.approx(t0 + 31 + sim.FirmwareConfig().line_latency_s)


def test_stall_at_a_time_holds_every_reply(ready):
    printer, host = ready(faults="stall@10s:5s")
    printer.clock.sleep(9 - printer.clock.monotonic())
    assert host.send("G4 S2", timeout_s=10) == ["ok"]  # done at 11, said at 15
    assert printer.clock.monotonic() == pytest.approx(15.0)
    assert host.send("M105")[-1].startswith("ok")


def test_reset_mid_job(ready):
    printer, host = ready(faults="reset@4")
    host.send("G1 Z10 F600")
    printer.clock.sleep(0.5)
    host.n += 1
    host.raw(numbered(host.n, "M106"))  # line 4: lost in the reset
    lines = host.until_ok(timeout_s=3)
    assert lines[0] == "start" and lines[1].startswith("echo:Marlin") and lines[-1] is None
    assert printer.ledger.resets() and printer.firmware.homed is False
    # the board forgot: line counter 0, position 0, not homed; the plate did not move back
    assert host.send("M114") == ["Error:Line Number is not Last Line Number+1, Last Line: 0", "Resend: 1", "ok"]
    host.n = 0
    assert host.send("M114")[0].startswith("X:0.00 Y:0.00 Z:0.00")
    z_abort = printer.ledger.of_kind("motion_aborted")[0].z_um
    assert 0 < z_abort < 10000 and printer.firmware.phys_z_mm() * 1000 == pytest.approx(z_abort)
    assert not printer.ledger.light_is_on()


def test_reset_switches_the_light_off(ready):
    printer, host = ready(faults="reset@20s")
    host.send("M106")
    printer.clock.sleep(30)
    (exp,) = printer.ledger.exposures()
    assert exp.t_off == pytest.approx(20.0)
    assert [line for line in host.log[-3:]]  # nothing read yet
    assert host.readline(0.1) == "start"


def test_bytes_sent_while_rebooting_are_lost(ready):
    printer, host = ready(faults="reset@3")
    host.send("M105", timeout_s=0.5)  # lost with the reset; boot takes 1 s
    host.raw("M105")
    lines = host.until_ok(timeout_s=2)
    assert lines[0] == "start" and lines[-1] is None


def test_disconnect_raises_serial_exception_and_reopen_reconnects(make):
    printer, port, host = make(faults="disconnect@2", config=sim.FirmwareConfig(start_z_mm=5.0))
    while host.readline(0.1) is not None:
        pass
    host.handshake()
    host.n += 1
    host.raw(numbered(host.n, "M106"))  # runs, but the reply is lost with the link
    with pytest.raises(serial.SerialException):
        port.read(1)
    with pytest.raises(serial.SerialException):
        port.write(b"M105\n")
    assert printer.ledger.light_is_on()  # the board carries on: the light stays on
    port.close()
    port.open()
    assert host.send("M107")[-1] == "ok"
    assert not printer.ledger.light_is_on()
    assert [e.kind for e in printer.ledger.events].count("connect") == 2


def test_disconnect_during_a_wait(make):
    printer, port, host = make(faults="disconnect@5s")
    with pytest.raises(serial.SerialException):
        while True:
            port.timeout = 1
            port.read(100)
    assert printer.clock.monotonic() == pytest.approx(5.0)


def test_fatal_stops_until_m999(ready):
    printer, host = ready(faults="fatal@4")
    host.send("M106")
    assert host.send("G1 Z3", timeout_s=2) == [
        "Error:MAXTEMP triggered, system stopped! Heater_ID: bed",
        "Error:Printer stopped due to errors. Fix the error and use M999 to restart.", None]
    assert not printer.ledger.light_is_on()
    host.n -= 1
    assert host.send("G1 Z3") == ["Error:Printer stopped due to errors. Fix the error and use M999 to restart.",
                                  "ok"]
    assert host.send("M105")[-1].startswith("ok T:")
    assert host.send("M999") == [f"Resend: {host.n + 1}", "ok"]
    assert host.send("G1 Z3")[0] == "echo:Home Z First"
    assert printer.ledger.of_kind("fatal") and printer.ledger.of_kind("restart")


def test_reset_on_open(make):
    printer, port, host = make(reset_on_open=True)
    port.close()
    port.open()
    assert printer.ledger.resets()
    assert host.readline(2) == "start"
