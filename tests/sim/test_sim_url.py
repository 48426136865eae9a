"""The sim:// pyserial scheme: serial_for_url, the registry, options, errors."""

import pytest
import serial

import sim
from sim.registry import simulator_for_url


@pytest.fixture(autouse=True)
def scheme():
    sim.register()
    yield


def test_url_with_options_makes_and_registers_a_simulator():
    port = serial.serial_for_url("sim://urlt1?dialect=repetier&seed=3&faults=checksum@2,reset@50s", timeout=0.5)
    try:
        printer = sim.lookup("sim://urlt1")
        assert port.simulator is printer and port.clock is printer.clock
        assert printer.dialect.name == "repetier" and printer.seed == 3
        assert printer.fault_spec.at_lines == {"checksum": {2: None}}
        assert port.readline() == b"start\n"
        port.write(b"M105\n")
        port.reset_input_buffer()
        assert port.in_waiting == 0
        port.close()
        port.open()  # the same board again
        assert port.simulator is printer
        with pytest.raises(serial.SerialException, match="already exists with other options"):
            serial.serial_for_url("sim://urlt1?seed=4")
    finally:
        port.close()
        sim.forget("urlt1")


def test_open_url_hands_over_an_existing_simulator():
    clock = sim.VirtualClock()
    printer = sim.Simulator(seed=5, clock=clock)
    url = sim.open_url(printer)
    assert url.startswith("sim://")
    port = serial.serial_for_url(url, timeout=1)
    assert port.clock is clock
    port.write(b"M105\n")
    lines = [port.readline() for _ in range(6)]
    assert lines[-1] == b"ok T:21.2 /0.0 B:22.9 /0.0\n"
    assert simulator_for_url(url) is printer
    port.close()
    sim.forget(url)
    with pytest.raises(sim.SimError):
        sim.lookup(url)


def test_named_open_url_and_clash():
    a, b = sim.Simulator(), sim.Simulator()
    assert sim.open_url(a, "bench-a") == "sim://bench-a"
    assert sim.open_url(a, "bench-a") == "sim://bench-a"
    with pytest.raises(sim.SimError):
        sim.open_url(b, "bench-a")
    sim.forget("bench-a")


@pytest.mark.parametrize("url, message", [
    ("sim://u2?dialekt=marlin", "did you mean 'dialect'"),
    ("sim://u3?faults=checksun:0.1", "checksun"),
    ("sim://u4?seed=x", "seed"),
    ("sim://u5?dialect=prusa", "unknown dialect"),
    ("sim://u6?clock=fast", "clock"),
    ("sim://u7?advanced_ok=maybe", "advanced_ok"),
    ("sim://u8?seed=1&seed=2", "twice"),
    ("sim://u9?z_max_m=100", "did you mean 'z_max_mm'"),
    ("sim://u10?z_max_mm=high", "z_max_mm='high' is not a float"),
    ("sim://u11?require_homing=maybe", "require_homing"),
    ("sim://u12?z_max_mm=-5", "range"),
])
def test_bad_urls_fail_on_open_with_the_reason(url, message):
    with pytest.raises(serial.SerialException, match=message):
        serial.serial_for_url(url)


def test_real_clock_url_honours_timeouts_in_wall_time():
    port = serial.serial_for_url("sim://urlreal?clock=real", timeout=0.05)
    try:
        assert isinstance(port.clock, sim.RealClock)
        port.reset_input_buffer()
        port.write(b"G4 P20\n")
        assert port.readline() == b"ok\n"
        assert port.read(1) == b""
    finally:
        port.close()
        sim.forget("urlreal")


def test_closed_port_refuses_io():
    printer = sim.Simulator()
    port = serial.serial_for_url(sim.open_url(printer, "closed-one"), do_not_open=True)
    with pytest.raises(serial.PortNotOpenError):
        port.read(1)
    port.open()
    port.close()
    with pytest.raises(serial.PortNotOpenError):
        port.write(b"x")
    sim.forget("closed-one")


def test_firmware_settings_in_the_url():
    port = serial.serial_for_url("sim://urlcfg?light_on=M3&light_off=M5&z_max_mm=120&planner_slots=4"
                                 "&require_homing=0", timeout=1)
    try:
        cfg = port.simulator.config
        assert (cfg.light_on, cfg.light_off, cfg.z_max_mm, cfg.planner_slots, cfg.require_homing) == \
            (("M3",), ("M5",), 120.0, 4, False)
    finally:
        port.close()
        sim.forget("urlcfg")
