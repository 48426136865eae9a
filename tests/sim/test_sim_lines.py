import pytest
from decimal import Decimal

from sim.lines import checksum, clean, numbered, parse_envelope, parse_words


@pytest.mark.parametrize("line", ["N0 M110 N0*125", "N1 M105*38", "N3 M105*36"])
def test_real_log_lines_have_the_checksum_marlin_computes(line):
    body, star = line.rsplit("*", 1)
    assert checksum(body) == int(star)
    n = int(body.split()[0][1:])
    assert numbered(n, body.split(" ", 1)[1]) == line


@pytest.mark.parametrize("line, number, given, ok, command, is_m110", [
    ("N0 M110 N0*125", 0, 125, True, "M110 N0", True),
    ("N1 M105*38", 1, 38, True, "M105", False),
    ("N3 M105*36", 3, 36, True, "M105", False),
    ("N3 M105*37", 3, 37, False, "M105", False),
    ("N7 M110 N42*" + str(checksum("N7 M110 N42")), 42, checksum("N7 M110 N42"), True, "M110 N42", True),
    ("N2 G1 Z1", 2, None, False, "G1 Z1", False),
    ("M105*38", None, 38, False, "M105", False),
    ("G28", None, None, False, "G28", False),
    ("N5 M105*x", 5, -1, False, "M105", False),
])
def test_envelope(line, number, given, ok, command, is_m110):
    env = parse_envelope(line)
    assert (env.number, env.given, env.checksum_ok, env.command, env.is_m110) == (number, given, ok, command, is_m110)


@pytest.mark.parametrize("raw, cleaned", [
    ("  G1 Z1 ; lift", "G1 Z1"), ("; only a comment", ""), ("\t", ""), ("M105", "M105"),
])
def test_clean(raw, cleaned):
    assert clean(raw) == cleaned


@pytest.mark.parametrize("command, code, words", [
    ("G1 Z12.345 F300", "G1", {"Z": Decimal("12.345"), "F": Decimal("300")}),
    ("G1Z0.05", "G1", {"Z": Decimal("0.05")}),
    ("g4 p500", "G4", {"P": Decimal("500")}),
    ("M106 S255", "M106", {"S": Decimal("255")}),
    ("M106", "M106", {}),
    ("G28 Z", "G28", {"Z": None}),
    ("M110 N-1", "M110", {"N": Decimal("-1")}),
    ("hello", "", {}),
    ("", "", {}),
])
def test_words(command, code, words):
    assert parse_words(command) == (code, words)
