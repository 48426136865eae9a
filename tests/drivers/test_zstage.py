"""The Z stage: limits before bytes, integer micrometres on the wire, barrier deadlines, position checks."""

import pytest

from driver_fakes import FakeClock, FakePort, MiniMarlin
from drivers.client import GcodeClient
from drivers.errors import JobError, PrinterError
from drivers.zstage import ZStage


def stage(script=None, z_decimals=2, **kw):
    clock = FakeClock()
    fw = MiniMarlin(clock, script=script, z_decimals=z_decimals)
    port = FakePort(fw)
    client = GcodeClient(port, clock)
    client.connect()
    return ZStage(client, min_um=0, max_um=150000, feed_mm_min=60.0, **kw), fw, port, clock


def test_home_move_wait_verify():
    z, fw, port, clock = stage()
    z.prepare()
    assert z.home() == 0 and z.homed
    z.move_to(12345)
    assert port.writes[-1].startswith("N") and " G1 Z12.345 F60*" in port.writes[-1]
    t0 = clock.t
    z.wait()
    assert clock.t - t0 == pytest.approx(12.345, abs=0.2)  # the move's time at 1 mm/s
    assert z.verify(12345) in (12340, 12350)  # M114 prints two decimals (rounding tolerated)


def test_moves_refuse_outside_the_travel_and_before_homing():
    z, fw, port, clock = stage()
    with pytest.raises(PrinterError, match="not homed"):
        z.move_to(100)
    z.home()
    n = len(port.writes)
    for bad in (-1, 150001, 1.5, True):
        with pytest.raises(JobError):
            z.move_to(bad)
    assert len(port.writes) == n  # nothing was sent


def test_verify_detects_a_lost_move():
    z, fw, port, clock = stage()
    z.home()
    z.move_to(5000)
    z.wait()
    fw.z_mm = 4.9  # the stage lost steps
    with pytest.raises(PrinterError, match="reports Z = 4.9 mm, expected 5.000 mm"):
        z.verify(5000)


def test_micrometre_positions_do_not_drift_over_many_layers():
    z, fw, port, clock = stage(z_decimals=3)
    z.home()
    for layer in range(1, 301):
        z.move_to(layer * 25)
    z.wait()
    assert z.verify(7500) == 7500
    assert fw.z_mm == pytest.approx(7.5, abs=1e-9)


def test_homing_deadline_covers_the_full_travel_when_the_position_is_unknown():
    z, fw, port, clock = stage()
    assert z.travel_s(None, 0) == pytest.approx(150.0)
    assert z.travel_s(1000, 3000) == pytest.approx(2.0)
