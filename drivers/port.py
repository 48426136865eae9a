"""Open a printer's serial port from a URL (a device path, ``spy://...``, ``sim://...``) with pyserial."""

from __future__ import annotations

import os

from drivers.errors import PortError


def open_port(url: str, baud: int, *, timeout_s: float = 0.1):
    """Open ``url`` with :func:`serial.serial_for_url`, exclusively and without asserting DTR where the platform
    allows.

    Raises
    ------
    PortError
        If the port cannot be opened; the message says what to check (permissions, device path).
    """
    import serial  # pyserial; imported here so that the pure parts of drivers need no serial stack

    # exclusive: a second host on the same port would reset the first one's line numbers mid-print (M110);
    # pyserial takes an flock on POSIX, the only platform where it can.
    exclusive = {"exclusive": True} if os.name == "posix" else {}
    try:
        port = serial.serial_for_url(url, baudrate=baud, timeout=timeout_s, write_timeout=5.0, do_not_open=True,
                                     **exclusive)
        try:
            port.dtr = False  # many boards reset on DTR; resume depends on not resetting (see docs/printing.md)
        except (AttributeError, ValueError, serial.SerialException):
            pass
        port.open()
    except serial.SerialException as exc:
        hint = ""
        text = str(exc)
        if "Permission denied" in text or "Errno 13" in text:
            hint = " (add yourself to the dialout group: sudo usermod -aG dialout $USER, then log in again)"
        elif "No such file" in text or "Errno 2" in text:
            hint = " (is the printer plugged in and powered? ls /dev/ttyACM* /dev/ttyUSB*)"
        elif "exclusively lock" in text:
            hint = (" (another program has the port open: another fab print, OctoPrint, Pronterface, a serial "
                    "monitor)")
        raise PortError(f"cannot open serial port {url}: {exc}{hint}") from None
    except ValueError as exc:
        raise PortError(f"cannot open serial port {url}: {exc}") from None
    return port
