import pytest
import serial

import sim
from simhost import Host


@pytest.fixture
def make():
    """``make(**Simulator kwargs) -> (simulator, port, host)`` over the sim:// URL; forgets them afterwards."""
    urls = []

    def _make(**kwargs):
        printer = sim.Simulator(**kwargs)
        url = sim.open_url(printer)
        urls.append(url)
        port = serial.serial_for_url(url, timeout=1.0)
        host = Host(port, printer.clock)
        return printer, port, host
    yield _make
    for url in urls:
        sim.forget(url)


@pytest.fixture
def ready(make):
    """A homed Marlin board after the handshake, banner read: ``(simulator, host)``."""
    def _ready(**kwargs):
        kwargs.setdefault("config", sim.FirmwareConfig(start_z_mm=5.0))
        printer, port, host = make(**kwargs)
        while host.readline(0.1) is not None:
            pass
        assert host.handshake()[-1].startswith("ok")
        assert host.send("G28", timeout_s=30)[-1].startswith("ok")
        return printer, host
    return _ready
