"""The client's state machine against a scripted firmware: handshake, lost oks, resends, storms, resets, drops."""

import pytest

from driver_fakes import FakeClock, FakePort, MiniMarlin
from drivers.client import GcodeClient, State
from drivers.errors import BoardReset, PortError, PrinterError, PrinterHalted, PrinterTimeout, ResendLoop
from drivers.gcode import format_line
from drivers.options import ClientOptions, ConnectOptions


def connected(script=None, **kw):
    clock = FakeClock()
    fw = MiniMarlin(clock, script=script, **{k: kw.pop(k) for k in ("advanced_ok", "order", "ok_style") if k in kw})
    port = FakePort(fw, disconnect_after_writes=kw.pop("disconnect_after_writes", None))
    client = GcodeClient(port, clock, ClientOptions(**kw))
    client.connect()
    return client, fw, port, clock


def test_handshake_resets_the_line_counter_and_reads_capabilities():
    client, fw, port, clock = connected()
    assert port.writes[:2] == ["N0 M110 N0*125", "N1 M115*39"]
    assert client.booted and client.state is State.IDLE
    assert client.capabilities["EMERGENCY_PARSER"] == "1"
    r = client.command("M105")
    assert port.writes[-1] == "N2 M105*37" and r.ok.startswith("ok T:")


def test_connect_without_a_banner_waits_for_silence_then_handshakes():
    clock = FakeClock()
    fw = MiniMarlin(clock, boot=False)
    client = GcodeClient(FakePort(fw), clock)
    client.connect(ConnectOptions(boot_wait_s=1.0))
    assert not client.booted and fw.raw[0] == "N0 M110 N0*125"


def test_a_command_waits_its_expected_duration_without_probing():
    client, fw, port, clock = connected()
    client.command("G28 Z", duration_s=5)
    client.command("G1 Z30.000 F60", duration_s=30)
    t0 = clock.t
    client.command("M400", duration_s=30)
    assert clock.t - t0 == pytest.approx(30, abs=0.2)
    assert client.stats.probes == 0 and "M105" not in fw.received


def test_lost_ok_is_recovered_with_m105():
    client, fw, port, clock = connected({"M400": "lose_ok"})
    client.command("G28 Z", duration_s=5)
    client.command("M400", duration_s=1)
    assert client.stats.probes == 1 and client.stats.lost_oks_recovered == 1
    assert fw.received.count("M400") == 1
    client.command("M114", expect="Z:")  # the link is in step again


def test_a_dropped_line_is_resent_after_the_probe_asks_for_it():
    client, fw, port, clock = connected({"G1": "drop"})
    client.command("G28 Z", duration_s=5)
    client.command("G1 Z1.000 F60", duration_s=1)
    assert fw.received.count("G1 Z1.000 F60") == 1
    assert client.stats.resends == 1
    client.command("M400", duration_s=1)
    r = client.command("M114", expect="Z:")
    assert "Z:1.00" in r.lines[0]


def test_checksum_error_resends_once_and_the_command_runs_once():
    client, fw, port, clock = connected({"G1": "corrupt"})
    client.command("G28 Z", duration_s=5)
    client.command("G1 Z2.000 F60", duration_s=2)
    assert fw.received.count("G1 Z2.000 F60") == 1
    assert port.writes.count(port.writes[-1]) == 2  # sent, resent
    assert client.stats.resends == 1


def test_resend_without_the_trailing_ok_is_served_after_a_grace():
    client, fw, port, clock = connected({"G1": "resend_no_ok"})
    client.command("G28 Z", duration_s=5)
    t0 = clock.t
    client.command("G1 Z2.000 F60", duration_s=2)
    assert fw.received.count("G1 Z2.000 F60") == 1
    assert 1.0 <= clock.t - t0 < 3.0


def test_a_resend_storm_stops_with_resend_loop():
    client, fw, port, clock = connected(resend_limit=10)
    fw.script.update({k: "corrupt" for k in range(fw.count + 1, fw.count + 50)})
    with pytest.raises(ResendLoop, match="11 times"):
        client.command("G1 Z2.000 F60", duration_s=2)
    assert client.state is State.FAILED
    with pytest.raises(PrinterError, match="failed earlier"):
        client.command("M105")


def test_busy_keepalives_extend_the_deadline():
    client, fw, port, clock = connected({"G4": "busy:10"}, margin_s=2, keepalive_s=5)
    client.command("G4 P1000", duration_s=1)  # 1 s planned, ~21 s taken, kept alive every 2 s
    assert client.stats.busy == 10 and client.stats.probes == 0


def test_silence_fails_with_a_timeout_that_says_what_and_when():
    client, fw, port, clock = connected({"G1": "silence"}, margin_s=2, probe_timeout_s=3, probes=2)
    with pytest.raises(PrinterTimeout) as e:
        client.command("G1 Z2.000 F60", duration_s=2)
    msg = str(e.value)
    assert "G1 Z2.000 F60" in msg and "2 M105 probe(s) unanswered" in msg and "last heard" in msg
    assert [w for w in port.writes if "M105" in w].__len__() == 2


def test_start_mid_job_is_a_board_reset():
    client, fw, port, clock = connected({"M400": "reset"})
    with pytest.raises(BoardReset, match="position"):
        client.command("M400", duration_s=1)


def test_fatal_error_halts():
    client, fw, port, clock = connected({"G28": "halt"})
    with pytest.raises(PrinterHalted, match="kill"):
        client.command("G28 Z", duration_s=5)


def test_klipper_style_error_is_fatal():
    def klipper(fw, n, cmd):
        fw.say("!! Move out of range: 0.000 0.000 999.000 [0.000]", "ok")
        return True
    client, fw, port, clock = connected({"G1": klipper})
    with pytest.raises(PrinterHalted, match="Move out of range"):
        client.command("G1 Z999 F60")


def test_a_disconnect_is_a_port_error_with_context():
    client, fw, port, clock = connected()
    port.disconnect_after_writes = len(port.writes)
    with pytest.raises(PortError, match="serial write failed"):
        client.command("M105")


def test_read_error_is_a_port_error():
    client, fw, port, clock = connected()

    def boom():
        raise OSError(5, "Input/output error")
    port.readline = boom
    with pytest.raises(PortError, match="serial read failed"):
        client.command("M105")


def test_no_line_number_error_is_taken_as_ok():
    def garble(fw, n, cmd):
        fw.received.append(cmd)
        fw.expected += 1
        fw.say("Error:No Line Number with checksum, Last Line: 11")
        return True
    client, fw, port, clock = connected({"G90": garble})
    client.command("G90")
    assert client.stats.probes == 0
    client.command("M105")


def test_expected_line_error_without_resend_is_served_on_the_ok():
    def other_dialect(fw, n, cmd):
        fw.say(f"Error:expected line {fw.expected} got {n + 1}", "ok")  # no Resend: follows
        return True
    client, fw, port, clock = connected({"G90": other_dialect})
    client.command("G90")
    assert fw.received.count("G90") == 1 and client.stats.probes == 0


def test_a_stale_ok_before_the_expected_data_is_skipped():
    def double_ok(fw, n, cmd):
        fw.expected += 1
        fw.received.append(cmd)
        fw.say("ok", "ok")  # a duplicated acknowledgement: the second would ack the next line early
        return True
    client, fw, port, clock = connected({"M400": double_ok})
    client.command("M400")
    r = client.command("M114", expect=r"Z:")
    assert r.lines and "Z:" in r.lines[0] and client.stats.stale_oks == 1


def test_advanced_ok_names_the_line():
    client, fw, port, clock = connected(advanced_ok=True)
    r = client.command("G90")
    assert r.ok.startswith(f"ok N{r.line_number} ")


def test_temperature_reports_and_info_are_not_acknowledgements():
    def chatty(fw, n, cmd):
        fw.expected += 1
        fw.say(" T:21.0 /0.0 B:21.0 /0.0 @:0", "echo:busy: processing", "// action:notification hi", "wait",
               delay=0.5)
        fw.say("ok", delay=1.0)
        return True
    client, fw, port, clock = connected({"G90": chatty})
    t0 = clock.t
    client.command("G90")
    assert clock.t - t0 >= 1.0 and "T:21.0" in client.temperature


def test_emergency_stop_is_written_out_of_band():
    client, fw, port, clock = connected()
    client.emergency_stop()
    assert port.writes[-1] == "M112" and client.state is State.FAILED


def test_one_line_in_flight():
    client, fw, port, clock = connected()
    client.state = State.AWAITING_OK
    with pytest.raises(PrinterError, match="one line in flight"):
        client.command("M105")


def test_open_port_reports_a_missing_device():
    from drivers.port import open_port
    with pytest.raises(PortError, match="cannot open serial port"):
        open_port("/dev/does-not-exist-ttyACM9", 115200)


def test_open_port_opens_a_real_pty():
    import os
    from drivers.port import open_port
    master, slave = os.openpty()
    try:
        port = open_port(os.ttyname(slave), 115200, timeout_s=0.01)
        port.write(b"M105\n")
        assert os.read(master, 100) == b"M105\n"
        port.close()
    finally:
        os.close(master)
        os.close(slave)


def test_a_corrupted_handshake_is_resent_even_though_the_firmware_counts_old_lines():
    clock = FakeClock()
    fw = MiniMarlin(clock, script={"M110": "corrupt"}, boot=False)
    fw.expected = 22  # a firmware still counting the lines of an earlier session (a host restart)
    client = GcodeClient(FakePort(fw), clock)
    client.connect(ConnectOptions(boot_wait_s=0.5))
    assert [w for w in fw.raw if "M110" in w] == ["N0 M110 N0*125"] * 2
    assert fw.expected == 2  # M110 N0, then M115 as N1: next is 2
    client.command("G90")


# ---------------------------------------------------------------- answers wherever the firmware puts them

ORDERS_AND_STYLES = [(order, style) for order in MiniMarlin.ORDERS for style in MiniMarlin.OK_STYLES]


def position_of(response):
    from drivers.gcode import parse_position
    found = [p for p in map(parse_position, response.lines) if p is not None]
    assert len(found) == 1, response.lines  # the answer once, never a leftover of another command
    return found[0]


@pytest.mark.parametrize("order, ok_style", ORDERS_AND_STYLES)
def test_the_handshake_reads_the_capabilities_with_one_m115_in_every_order(order, ok_style):
    client, fw, port, clock = connected(order=order, ok_style=ok_style)
    assert fw.received.count("M115") == 1
    assert client.capabilities["FIRMWARE_NAME"].startswith("Marlin 2.1.2")
    assert client.capabilities["EMERGENCY_PARSER"] == "1" and client.capabilities["BUSY_PROTOCOL"] == "1"
    assert client.stats.probes == 0 and client.state is State.IDLE


@pytest.mark.parametrize("order, ok_style", ORDERS_AND_STYLES)
def test_m114_gives_its_position_in_every_order_without_a_probe(order, ok_style):
    client, fw, port, clock = connected(order=order, ok_style=ok_style)
    client.command("G28 Z", duration_s=5)
    for z in ("1.000", "0.250"):
        client.command(f"G1 Z{z} F60", duration_s=1)
        client.command("M400", duration_s=1)
        r = client.command("M114", expect=r"\bZ:\s*-?\d")
        assert position_of(r).z_um == round(float(z) * 1000)
    assert client.command("G90").lines == []  # the next command gets its own ok, and nothing left over
    assert client.stats.probes == 0 and client.stats.stale_oks == 0 and fw.received.count("M114") == 2


def test_a_position_on_the_ok_line_is_read_from_the_ok():
    client, fw, port, clock = connected(order="ok_line")
    client.command("G28 Z", duration_s=5)
    client.command("G1 Z1.250 F60", duration_s=2)
    client.command("M400", duration_s=2)
    r = client.command("M114", expect=r"\bZ:")
    assert r.ok == "ok X:0.00 Y:0.00 Z:1.25 E:0.00 Count X:0 Y:0 Z:500"
    assert r.lines == ["X:0.00 Y:0.00 Z:1.25 E:0.00 Count X:0 Y:0 Z:500"]


def test_data_after_the_ok_joins_its_command_not_the_next():
    client, fw, port, clock = connected(order="after")
    r = client.command("M114", expect=r"\bZ:")
    assert r.ok == "ok" and r.lines == ["X:0.00 Y:0.00 Z:0.00 E:0.00 Count X:0 Y:0 Z:0"]
    r = client.command("G90")
    assert r.lines == []  # nothing of M114's answer left over


def test_an_ok_behind_an_answer_that_followed_an_ok_is_the_commands_own():
    """A stale ok, then the answer, then the command's own ok: the firmware put its answer before its ok, and
    the first ok was late. The second must not acknowledge the next command before it ran."""
    def stale_then_answer(fw, n, cmd):
        fw.expected += 1
        fw.received.append(cmd)
        fw.say("ok", f"X:0.00 Y:0.00 Z:{fw.z_mm:.2f} E:0.00", "ok")
        return True
    client, fw, port, clock = connected({"M114": stale_then_answer})
    r = client.command("M114", expect=r"\bZ:")
    assert position_of(r).z_um == 0 and client.stats.stale_oks == 1
    client.command("G28 Z", duration_s=5)  # it waits for G28's own ok: the stale one was consumed
    assert clock.t >= fw.busy_until


def test_an_answer_that_never_comes_ends_at_the_deadline_without_a_probe():
    def ok_only(fw, n, cmd):
        fw.expected += 1
        fw.say("ok")
        return True
    client, fw, port, clock = connected({"M114": ok_only})
    t0 = clock.t
    r = client.command("M114", expect=r"\bZ:", timeout_s=2.0)
    assert r.ok == "ok" and r.lines == [] and client.stats.probes == 0
    assert 2.0 <= clock.t - t0 < 2.5 and client.state is State.IDLE


@pytest.mark.parametrize("order, ok_style", ORDERS_AND_STYLES)
def test_a_lost_ok_is_recovered_in_every_order_and_ok_style(order, ok_style):
    client, fw, port, clock = connected({"M400": "lose_ok"}, order=order, ok_style=ok_style)
    client.command("G28 Z", duration_s=5)
    client.command("G1 Z2.000 F60", duration_s=2)
    client.command("M400", duration_s=2)
    assert client.stats.probes == 1 and client.stats.lost_oks_recovered == 1
    assert fw.received.count("M400") == 1
    r = client.command("M114", expect=r"\bZ:")  # in step again: its own answer, no stale ok, no probe
    assert position_of(r).z_um == 2000 and client.stats.probes == 1


@pytest.mark.parametrize("order, ok_style", ORDERS_AND_STYLES)
def test_a_lost_ok_of_m114_still_gives_the_position_when_it_came_on_a_line_of_its_own(order, ok_style):
    client, fw, port, clock = connected({"M114": "lose_ok"}, order=order, ok_style=ok_style)
    client.command("G28 Z", duration_s=5)
    r = client.command("M114", expect=r"\bZ:")
    if order == "ok_line":  # the position was on the lost ok: the response says so by having none
        assert r.lines == []
    else:
        assert position_of(r).z_um == 0
    assert client.state is State.IDLE and fw.received.count("M114") == 1
    client.command("G1 Z1.000 F60", duration_s=1)
    client.command("M400", duration_s=1)
    assert position_of(client.command("M114", expect=r"\bZ:")).z_um == 1000


@pytest.mark.parametrize("order", MiniMarlin.ORDERS)
def test_a_late_ok_and_the_probe_answer_are_told_apart_in_every_order(order):
    """The ok comes after the deadline and the probe: both oks arrive, and neither may be left over."""
    client, fw, port, clock = connected(order=order, margin_s=1.0, probe_timeout_s=3.0)
    r = client.command("G4 P4000", duration_s=0.5)  # takes 4 s, expected 1.5 s: a probe goes out, then both oks
    assert client.stats.probes == 1 and client.stats.lost_oks_recovered == 0
    client.command("G28 Z", duration_s=5)
    assert clock.t >= fw.busy_until  # G28's own ok, not a leftover
    assert r.ok.startswith("ok")


def test_idle_wait_lines_count_as_silence_while_connecting():
    clock = FakeClock()
    fw = MiniMarlin(clock, boot=False)
    fw.outbox.extend([(clock.t + 0.9, "wait"), (clock.t + 1.8, "wait")])  # an idle board's keep-alives
    t0 = clock.t
    client = GcodeClient(FakePort(fw), clock)
    client.connect(ConnectOptions(boot_wait_s=2.0, max_wait_s=10.0))
    assert fw.raw[0] == "N0 M110 N0*125" and client.banner == []
    assert client.capabilities["FIRMWARE_NAME"].startswith("Marlin")
    assert fw.raw and clock.t - t0 < 2.5  # 2 s of silence from the start: the waits did not restart it


def test_a_resend_of_a_line_acknowledged_long_ago_is_a_board_reset_not_a_replay():
    def silent_reset(fw, n, cmd):
        fw.expected = 1  # the board rebooted without a word: its line counter is back at 0
        return True
    client, fw, port, clock = connected({"G4": silent_reset})
    for command in ("G90", "G28 Z", "M400"):
        client.command(command, duration_s=5)
    executed = list(fw.received)
    with pytest.raises(BoardReset, match="asked for line 1 again .* lost its line count"):
        client.command("G4 P100", duration_s=1)
    assert fw.received == executed  # nothing of the job ran again
    assert port.writes[-2:] == [format_line(5, "G4 P100"), format_line(6, "M105")]  # the line, the probe; no replay


def test_ctrl_c_while_an_answer_is_still_coming_settles_at_once():
    client, fw, port, clock = connected(order="after")
    readline = port.readline
    heard = []

    def interrupted():
        line = readline()
        if heard == ["ok"]:
            raise KeyboardInterrupt  # Ctrl-C between M114's ok and its position
        if line:
            heard.append(line.decode().strip())
        return line
    port.readline = interrupted
    with pytest.raises(KeyboardInterrupt):
        client.command("M114", expect=r"\bZ:")
    assert client.state is State.AWAITING_DATA
    port.readline = readline
    t0 = clock.t
    assert client.settle() and client.state is State.IDLE and clock.t == t0
    assert client.command("G90").ok == "ok"  # the position left over is a data line, never an acknowledgement
