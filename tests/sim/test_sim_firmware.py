"""The Marlin model, talked to through the sim:// port: line checks, replies, timing, the planner, halts."""

import pytest

import sim
from sim.board_state import BoardState
from sim.lines import checksum, numbered

LAT = sim.FirmwareConfig().line_latency_s


def ok_times(printer, text="ok"):
    return [t for t, d, line in printer.transcript if d == "<" and line.startswith(text)]


def test_banner_on_first_open(make):
    printer, port, host = make()
    lines = [host.readline(0.1) for _ in range(6)]
    assert lines[0] == "start" and lines[1].startswith("echo:Marlin") and lines[-1] is None


@pytest.mark.parametrize("line, replies", [
    ("N2 M105*" + str(checksum("N2 M105")),
     ["Error:Line Number is not Last Line Number+1, Last Line: 0", "Resend: 1", "ok"]),
    ("N1 M105*39", ["Error:checksum mismatch, Last Line: 0", "Resend: 1", "ok"]),
    ("N1 M105", ["Error:No Checksum with line number, Last Line: 0", "Resend: 1", "ok"]),
    ("M105*38", ["Error:No Line Number with checksum, Last Line: 0", "Resend: 1", "ok"]),
    ("M105", ["ok T:21.2 /0.0 B:22.9 /0.0"]),
    ("N1 M105*38", ["ok T:21.2 /0.0 B:22.9 /0.0"]),
    ("N0 M110 N0*125", ["ok"]),
    ("N1 M110 N41*" + str(checksum("N1 M110 N41")), ["ok"]),
    ("G99", ['echo:Unknown command: "G99"', "ok"]),
    ("N1 G1 Z1*" + str(checksum("N1 G1 Z1")), ["echo:Home Z First", "ok"]),
])
def test_line_checks_after_handshake(make, line, replies):
    printer, port, host = make()
    while host.readline(0.1) is not None:
        pass
    assert host.handshake() == ["ok"]
    host.raw(line)
    got = [host.readline(1.0) for _ in range(len(replies) + 1)]
    assert got == replies + [None]


def test_line_counter_follows_numbered_lines_only(ready):
    printer, host = ready()
    assert printer.firmware.last_n == 1  # N0 M110, N1 G28
    host.raw("M105")  # unnumbered: accepted, counter untouched
    assert host.until_ok()[-1].startswith("ok T:")
    assert printer.firmware.last_n == 1
    assert host.send("M110 N100")[-1] == "ok"
    assert printer.firmware.last_n == 100
    assert host.send("M105")[-1].startswith("ok")  # N101


def test_comments_and_blank_lines_get_no_ok(make):
    printer, port, host = make()
    while host.readline(0.1) is not None:
        pass
    host.raw("; a comment")
    host.raw("")
    host.raw("   ")
    assert host.readline(1.0) is None
    host.raw("M105 ; why")
    assert host.readline(1.0).startswith("ok T:")


def test_move_ok_when_queued_and_m400_when_done(ready):
    printer, host = ready()
    t0 = printer.clock.monotonic()
    assert host.send("G1 Z10 F600") == ["ok"]
    assert printer.clock.monotonic() == pytest.approx(t0 + LAT)  # queued, not moved
    assert host.send("M400")[-1] == "ok"
    # 10 mm at 10 mm/s, 50 mm/s^2: T = d/v + v/a = 1.2 s, from the G1's execution
    assert printer.clock.monotonic() == pytest.approx(t0 + LAT + 1.2)
    z, t = printer.ledger.z_reached()[-1]
    assert (z, t) == (10000, pytest.approx(t0 + LAT + 1.2))


def test_short_move_triangle_timing(ready):
    printer, host = ready()
    host.send("G1 Z0.05 F600")
    t0 = printer.transcript[-1][0]  # the ok, at the G1's execution
    host.send("M400")
    # 0.05 mm < v^2/a = 2 mm: T = 2 sqrt(d/a) = 2 sqrt(0.001) s
    assert printer.ledger.z_reached()[-1] == (50, pytest.approx(t0 + 2 * 0.001 ** 0.5))


def test_feed_is_clamped_to_the_axis_maximum(ready):
    printer, host = ready()
    host.send("G1 Z10 F6000")  # 100 mm/s asked, 10 mm/s allowed
    t0 = printer.transcript[-1][0]
    host.send("M400")
    assert printer.ledger.z_reached()[-1][1] == pytest.approx(t0 + 1.2)


def test_homing_time_and_position(make):
    printer, port, host = make(config=sim.FirmwareConfig(start_z_mm=20.0))
    while host.readline(0.1) is not None:
        pass
    host.handshake()
    t0 = printer.clock.monotonic()
    replies = host.send("G28", timeout_s=10)
    # 20 mm at 5 mm/s homing feed, 50 mm/s^2: 4 + 0.1 s; a busy line every 2 s meanwhile
    assert replies == ["echo:busy: processing", "echo:busy: processing", "ok"]
    assert printer.clock.monotonic() == pytest.approx(t0 + LAT + 4.1)
    assert printer.ledger.homings() == [pytest.approx(t0 + LAT + 4.1)]
    assert host.send("M114") == ["X:0.00 Y:0.00 Z:0.00 E:0.00 Count X:0 Y:0 Z:0", "ok"]


def test_m114_waits_for_motion_and_reports_the_count(ready):
    printer, host = ready()
    host.send("G1 Z12.3 F600")
    replies = host.send("M114")
    assert replies == ["X:0.00 Y:0.00 Z:12.30 E:0.00 Count X:0 Y:0 Z:4920", "ok"]
    assert printer.firmware.phys_z_mm() == pytest.approx(12.3)


def test_planner_full_delays_the_ok(ready):
    printer, host = ready(config=sim.FirmwareConfig(start_z_mm=5.0, planner_slots=2))
    t0 = printer.clock.monotonic()
    host.send("G1 Z10 F600")
    host.send("G1 Z20 F600")
    assert printer.clock.monotonic() == pytest.approx(t0 + 2 * LAT)
    host.send("G1 Z30 F600")  # waits for the first move (1.2 s) to leave the planner
    assert printer.clock.monotonic() == pytest.approx(t0 + LAT + 1.2)
    host.send("M400", timeout_s=10)
    assert [z for z, _ in printer.ledger.z_reached()[-3:]] == [10000, 20000, 30000]
    assert printer.clock.monotonic() == pytest.approx(t0 + LAT + 3.6)


@pytest.mark.parametrize("command, seconds", [("G4 P1500", 1.5), ("G4 S3", 3.0), ("G4 P100 S2", 2.0), ("G4", 0.0)])
def test_dwell(ready, command, seconds):
    printer, host = ready()
    t0 = printer.clock.monotonic()
    host.send(command)
    assert printer.clock.monotonic() == pytest.approx(t0 + LAT + seconds)


def test_dwell_waits_for_motion_first(ready):
    printer, host = ready()
    host.send("G1 Z10 F600")
    t0 = printer.transcript[-1][0]
    host.send("G4 P500")
    assert printer.clock.monotonic() == pytest.approx(t0 + 1.2 + 0.5)


@pytest.mark.parametrize("interval, busy_lines", [(None, 3), (1, 7), (0, 0)])
def test_busy_keepalives_follow_m113(ready, interval, busy_lines):
    printer, host = ready()
    if interval is not None:
        host.send(f"M113 S{interval}")
    replies = host.send("G4 S7.5", timeout_s=10)
    assert replies == ["echo:busy: processing"] * busy_lines + ["ok"]


def test_m113_reports(ready):
    printer, host = ready()
    assert host.send("M113") == ["echo:M113 S2", "ok"]


def test_m115_capabilities(ready):
    printer, host = ready()
    replies = host.send("M115")
    assert replies[0].startswith("FIRMWARE_NAME:Marlin")
    assert "Cap:EMERGENCY_PARSER:1" in replies and "Cap:BUSY_PROTOCOL:1" in replies and replies[-1] == "ok"


def test_light_intervals_in_the_ledger(ready):
    printer, host = ready()
    host.send("G1 Z0.05 F600")
    host.send("M400")
    host.send("M106 S255")
    t_on = printer.transcript[-1][0]
    host.send("G4 P2500")
    host.send("M107")
    t_off = printer.transcript[-1][0]
    assert printer.ledger.exposures() == [(50, t_on, t_off)]
    assert t_off - t_on == pytest.approx(2.5 + 2 * LAT)
    assert not printer.ledger.light_intervals()[0].moved
    host.send("M106 S0")  # S0 is off: no new interval
    assert len(printer.ledger.exposures()) == 1


def test_light_without_barrier_exposes_during_the_move(ready):
    printer, host = ready()
    host.send("G1 Z10 F600")
    host.send("M106")  # Marlin switches the fan (our light) at once, not in planner order
    host.send("G4 S1")
    host.send("M107")
    (iv,) = printer.ledger.light_intervals()
    assert iv.moved and iv.z_on_um < 10000 and iv.z_off_um == 10000


def test_profile_light_commands(ready):
    printer, host = ready(config=sim.FirmwareConfig(start_z_mm=5.0, light_on=("M3",), light_off=("M5",)))
    host.send("M3 S200")
    host.send("M106")  # just the fan now
    host.send("M5")
    (iv,) = printer.ledger.light_intervals()
    assert iv.power == 200


def test_emergency_stop_during_a_dwell(ready):
    printer, host = ready()
    host.send("M106")
    host.n += 1
    host.raw(numbered(host.n, "G4 S100"))
    assert host.readline(2.5) == "echo:busy: processing"
    t_kill = printer.clock.monotonic()
    host.raw("M112")  # the emergency parser acts on arrival, mid-command
    assert host.readline(0.1) == "Error:Printer halted. kill() called!"
    assert host.readline(200) is None  # no ok for the dwell, nothing at all afterwards
    assert printer.ledger.emergency_stops() == [t_kill]
    assert printer.ledger.exposures()[-1].t_off == t_kill
    host.raw("M105")
    host.raw("N77 M105*0")  # not even a line error
    assert host.readline(2) is None
    host.raw("M999")
    assert host.until_ok() == [f"Resend: {host.n + 1}", "ok"]
    assert host.send("G1 Z5")[0] == "echo:Home Z First"  # position lost


def test_unnumbered_m112_inside_numbered_stream(ready):
    printer, host = ready()
    host.raw(numbered(3, "M112"))
    assert host.readline(0.1) == "Error:Printer halted. kill() called!"
    assert printer.firmware.state is BoardState.KILLED


def test_relative_moves_and_soft_endstops(ready):
    printer, host = ready()
    host.send("G91")
    host.send("G1 Z2 F600")
    host.send("G1 Z2 F600")
    host.send("G90")
    assert host.send("M114")[0].startswith("X:0.00 Y:0.00 Z:4.00")
    host.send("G1 Z500 F600")  # beyond z_max 150: clamped, as Marlin's software endstops do
    host.send("M400", timeout_s=30)
    assert printer.ledger.z_reached()[-1][0] == 150000


def test_unhomed_moves_move_relative_to_where_the_plate_is(make):
    cfg = sim.FirmwareConfig(start_z_mm=30.0, require_homing=False)
    printer, port, host = make(config=cfg)
    while host.readline(0.1) is not None:
        pass
    host.handshake()
    host.send("G1 Z5 F600")  # the board believes it is at 0
    host.send("M400")
    assert host.send("M114")[0].startswith("X:0.00 Y:0.00 Z:5.00")
    assert printer.ledger.z_reached()[-1][0] == 35000


def test_lines_queue_in_order_so_the_board_can_time_the_light(ready):
    """Sent together, light on / dwell / light off run in order on the board: the exposure ends on time even
    if the host dies right after sending them (the one deliberate exception to one line in flight)."""
    printer, host = ready()
    lines = [numbered(host.n + 1, "M106 S255"), numbered(host.n + 2, "G4 P3000"), numbered(host.n + 3, "M107")]
    t0 = printer.clock.monotonic()
    printer.write(("\n".join(lines) + "\n").encode())
    printer.hangup()  # the host is gone
    printer.clock.sleep(10)
    (exp,) = printer.ledger.exposures()
    assert exp.t_on == pytest.approx(t0 + LAT)
    assert exp.t_off - exp.t_on == pytest.approx(3.0 + 2 * LAT)
    assert printer.board_lines()[-4:] == ["ok", "echo:busy: processing", "ok", "ok"]  # said to nobody


def test_zero_latency_gives_exact_times(ready):
    printer, host = ready(config=sim.FirmwareConfig(start_z_mm=5.0, line_latency_s=0.0))
    host.send("G1 Z0.05 F600")
    host.send("M400")
    t_on = printer.clock.monotonic()
    host.raw("\n".join([numbered(host.n + 1, "M106"), numbered(host.n + 2, "G4 P2000"),
                        numbered(host.n + 3, "M107")]))
    host.raw("")
    printer.clock.sleep(5)
    assert printer.ledger.exposures() == [(50, t_on, t_on + 2.0)]
    (z0, t_home), (z1, t_move) = printer.ledger.z_reached()
    assert (z0, z1) == (0, 50) and t_move - t_home == pytest.approx(2 * 0.001 ** 0.5, abs=1e-12)


def test_temperature_auto_report_carries_no_ok(ready):
    printer, host = ready()
    assert host.send("M155 S1") == ["ok"]
    assert host.send("G4 P2500") == [" T:21.2 /0.0 B:22.9 /0.0", " T:21.2 /0.0 B:22.9 /0.0", "echo:busy: processing",
                                     "ok"]
    host.send("M155 S0")
    assert host.readline(5) is None
