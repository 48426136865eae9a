"""Line formatting and reply parsing, table-tested against lines from real firmware logs."""

import pytest

from drivers.gcode import (Kind, checksum, format_line, parse_capabilities, parse_position, parse_reply,
                           parse_temperatures)


@pytest.mark.parametrize("number, command, line", [
    (0, "M110 N0", "N0 M110 N0*125"),
    (1, "M105", "N1 M105*38"),
    (3, "M105", "N3 M105*36"),
    (2, "  M105  ; poll", "N2 M105*37"),
    (10, "G1 Z0.050 F60", f"N10 G1 Z0.050 F60*{checksum('N10 G1 Z0.050 F60')}"),
])
def test_format_line(number, command, line):
    assert format_line(number, command) == line


def test_checksum_is_xor_of_the_bytes_before_the_star():
    assert checksum("N1 M105") == 38
    assert checksum("") == 0
    assert checksum("A") == ord("A")


@pytest.mark.parametrize("bad", ["", "  ; only a comment", "M105*12", "M105\nM105"])
def test_format_line_rejects_what_would_break_the_framing(bad):
    with pytest.raises(ValueError):
        format_line(1, bad)


@pytest.mark.parametrize("text, kind, line, data", [
    ("ok", Kind.OK, None, ""),
    ("ok\r\n", Kind.OK, None, ""),
    ("ok N12 P15 B3", Kind.OK, 12, "N12 P15 B3"),
    ("ok 137", Kind.OK, 137, "137"),
    ("ok T:21.2 /0.0 B:22.9 /0.0", Kind.OK, None, "T:21.2 /0.0 B:22.9 /0.0"),
    ("Resend: 5", Kind.RESEND, 5, None),
    ("Resend:105", Kind.RESEND, 105, None),
    ("rs N2 Expected checksum 67", Kind.RESEND, 2, None),
    ("rs 7", Kind.RESEND, 7, None),
    ("Error:checksum mismatch, Last Line: 4", Kind.LINE_ERROR, 5, None),
    ("Error:Line Number is not Last Line Number+1, Last Line: 4", Kind.LINE_ERROR, 5, None),
    ("Error:No Checksum with line number, Last Line: 9", Kind.LINE_ERROR, 10, None),
    ("Error:No Line Number with checksum, Last Line: 11", Kind.ERROR_AS_OK, None, None),
    ("Error:expected line 103257 got 103256", Kind.LINE_ERROR, 103257, None),
    ("echo:busy: processing", Kind.BUSY, None, "processing"),
    ("echo:busy: paused for user", Kind.BUSY, None, "paused for user"),
    ("busy: processing", Kind.BUSY, None, "processing"),
    ("wait", Kind.WAIT, None, ""),
    ('echo:Unknown command: "M9"', Kind.INFO, None, 'Unknown command: "M9"'),
    ("// action:pause", Kind.INFO, None, "action:pause"),
    ("echo:SD card ok", Kind.INFO, None, "SD card ok"),
    (" T:203.47 /200.00 B:60.1 /60.0 @:0 B@:0", Kind.TEMPERATURE, None, None),
    ("T:21.00 /0.00", Kind.TEMPERATURE, None, None),
    ("start", Kind.START, None, ""),
    ("Error:Printer halted. kill() called!", Kind.FATAL, None, None),
    ("Printer stopped due to errors. Fix the error and use M999 to restart.", Kind.FATAL, None, None),
    ("fatal: heater decoupled", Kind.FATAL, None, None),
    ("Error: Heater fault on bed, printer stopped. Use M999 to restart.", Kind.FATAL, None, None),
    ("Error: Printer is halted. Use M999 to restart.", Kind.FATAL, None, None),
    ("!! Timer too close", Kind.FATAL, None, None),
    ("Error:MINTEMP triggered", Kind.ERROR, None, "MINTEMP triggered"),
    ("X:0.00 Y:0.00 Z:0.05 E:0.00 Count X:0 Y:0 Z:20", Kind.DATA, None, None),
    ("FIRMWARE_NAME:Marlin 2.1.2 PROTOCOL_VERSION:1.0", Kind.DATA, None, None),
    ("", Kind.EMPTY, None, ""),
    (b"ok N3\n", Kind.OK, 3, "N3"),
])
def test_parse_reply(text, kind, line, data):
    reply = parse_reply(text)
    assert reply.kind is kind
    assert reply.line == line
    if data is not None:
        assert reply.data == data


def test_an_ok_is_never_an_info_line():
    assert parse_reply("echo:ok").kind is Kind.INFO
    assert parse_reply("okay then").kind is Kind.DATA


@pytest.mark.parametrize("text, z_um, decimals", [
    ("X:0.00 Y:0.00 Z:0.05 E:0.00 Count X:0 Y:0 Z:20", 50, 2),
    ("X:10.00 Y:0.00 Z:12.345 E:0.00 Count X:0 Y:0 Z:4938", 12345, 3),
    ("ok X:0.00 Y:0.00 Z:150.00 E:0.00", 150000, 2),
    ("Z:-0.01", -10, 2),
])
def test_parse_position(text, z_um, decimals):
    pos = parse_position(text)
    assert pos.z_um == z_um and pos.z_decimals == decimals


def test_position_ignores_stepper_counts_and_rejects_other_lines():
    assert parse_position("X:0.00 Y:0.00 Z:1.00 E:0.00 Count X:0 Y:0 Z:400").z_mm == 1.0
    assert parse_position("ok T:21.0 /0.0") is None
    assert parse_position("Count X:0 Y:0 Z:400") is None


def test_position_resolution_follows_the_printed_decimals():
    assert parse_position("Z:0.05").resolution_um == pytest.approx(5.0)
    assert parse_position("Z:0.050").resolution_um == pytest.approx(0.5)


def test_parse_capabilities():
    caps = parse_capabilities(["FIRMWARE_NAME:Marlin 2.1.2 (Github) SOURCE_CODE_URL:github.com PROTOCOL_VERSION:1.0",
                               "Cap:EMERGENCY_PARSER:1", "Cap:BUSY_PROTOCOL:1", "ok"])
    assert caps["FIRMWARE_NAME"] == "Marlin 2.1.2 (Github)"
    assert caps["EMERGENCY_PARSER"] == "1" and caps["BUSY_PROTOCOL"] == "1"


@pytest.mark.parametrize("text, line, payload", [
    ("ok", None, ""),
    ("ok N12 P15 B3", 12, ""),  # ADVANCED_OK: flow control only
    ("ok P15 B3", None, ""),  # ADVANCED_OK of an unnumbered line
    ("ok 137", 137, ""),  # Repetier's line number
    ("ok T:21.3 /0.0 B:21.3 /0.0", None, "T:21.3 /0.0 B:21.3 /0.0"),  # Marlin's M105
    ("ok T:21.3 /0.0 @0 B:21.3 /0.0 @0", None, "T:21.3 /0.0 @0 B:21.3 /0.0 @0"),  # Smoothieware's M105
    ("ok B:22.9 /0.0 T0:21.2 /0.0", None, "B:22.9 /0.0 T0:21.2 /0.0"),  # Klipper's M105
    ("ok C: X:0.0000 Y:0.0000 Z:1.2500 E:0.0000", None, "C: X:0.0000 Y:0.0000 Z:1.2500 E:0.0000"),  # Smoothieware
    ("ok X:0.0 Y:0.0 Z:0 E:0.0 Count: X:0 Y:0 Z:0", None, "X:0.0 Y:0.0 Z:0 E:0.0 Count: X:0 Y:0 Z:0"),
    ("ok N7 T:21.0 /0.0", 7, "T:21.0 /0.0"),
    ("Resend: 5", 5, ""),  # only an ok carries a payload
])
def test_the_payload_of_an_ok_line_is_what_it_carries_besides_flow_control(text, line, payload):
    reply = parse_reply(text)
    assert reply.line == line and reply.payload == payload


@pytest.mark.parametrize("text, z_um, decimals", [
    ("C: X:0.0000 Y:0.0000 Z:1.2500 E:0.0000", 1250, 4),  # Smoothieware's M114 payload
    ("X:0.0 Y:0.0 Z:0 E:0.0 Count: X:0 Y:0 Z:0", 0, 0),  # on the ok line, Count with a colon
    ("X:0.0 Y:0.0 Z:3 E:0.0 Count: X:0 Y:0 Z:1200", 3000, 0),
])
def test_position_from_an_ok_payload(text, z_um, decimals):
    pos = parse_position(parse_reply("ok " + text).payload)
    assert pos.z_um == z_um and pos.z_decimals == decimals


@pytest.mark.parametrize("text, temperatures", [
    ("ok T:21.3 /0.0 B:21.3 /0.0", {"T": 21.3, "B": 21.3}),
    ("T:21.2 /0.0 B:22.9 /0.0", {"T": 21.2, "B": 22.9}),  # Repetier, a line of its own
    ("B:22.9 /0.0 T0:21.2 /0.0", {"B": 22.9, "T0": 21.2}),  # Klipper
    (" T:203.47 /200.00 B:60.1 /60.0 @:0 B@:0", {"T": 203.47, "B": 60.1}),  # Marlin's auto-report
    ("ok T:21.3 /0.0 @0 B:21.3 /0.0 @0", {"T": 21.3, "B": 21.3}),  # Smoothieware
    ("T0:-12.5 /0.0", {"T0": -12.5}),
    ("ok", {}),
    ("ok C: X:0.0000 Y:0.0000 Z:1.2500", {}),  # a position is no temperature report
    ("X:0.00 Y:0.00 Z:0.05 E:0.00 Count X:0 Y:0 Z:20", {}),
    ("FIRMWARE_NAME:Marlin 2.1.2 PROTOCOL_VERSION:1.0", {}),
    ("T:21.0", {}),  # no target: not an M105 answer
])
def test_parse_temperatures(text, temperatures):
    assert parse_temperatures(text) == temperatures


@pytest.mark.parametrize("line, expected", [
    ("FIRMWARE_NAME:Smoothieware, FIRMWARE_URL:http%3A//smoothieware.org, X-FIRMWARE_VERSION:edge-1a2b, X-AXES:3",
     {"FIRMWARE_NAME": "Smoothieware", "FIRMWARE_URL": "http%3A//smoothieware.org", "X-FIRMWARE_VERSION": "edge-1a2b",
      "X-AXES": "3"}),
    ("FIRMWARE_NAME: RepRapFirmware for Duet 3 FIRMWARE_VERSION: 3.4.6 ELECTRONICS: Duet 3",
     {"FIRMWARE_NAME": "RepRapFirmware for Duet 3", "FIRMWARE_VERSION": "3.4.6", "ELECTRONICS": "Duet 3"}),
    ("ok FIRMWARE_NAME:Klipper FIRMWARE_VERSION:v0.12.0", {"FIRMWARE_NAME": "Klipper", "FIRMWARE_VERSION": "v0.12.0"}),
    ("FIRMWARE_NAME:Marlin 2.1.2 (Github) SOURCE_CODE_URL:https://github.com/MarlinFirmware/Marlin",
     {"FIRMWARE_NAME": "Marlin 2.1.2 (Github)", "SOURCE_CODE_URL": "https://github.com/MarlinFirmware/Marlin"}),
])
def test_parse_capabilities_of_other_firmwares(line, expected):
    assert parse_capabilities([line]) == expected
