"""The errors of the drivers package.

Three kinds, each with the ``exit_code`` class attribute that :mod:`fab.exitcodes` maps:

- :class:`JobError` (exit 1): the job is wrong (a key, a mask, a limit); the operator fixes the file.
- :class:`RunFolderError` (exit 1): the run folder is in use by another print, or corrupt.
- :class:`PrinterError` (exit 3): the printer, the port or the projector misbehaved; the message says what was
  last sent and heard, and the job journal says where the run stopped.
"""

from __future__ import annotations


class JobError(ValueError):
    """A job that must not be printed; the message names the file and key and gives a hint."""

    exit_code = 1


class PrinterError(Exception):
    """A printer, serial-port or projector problem."""

    exit_code = 3


class PrinterTimeout(PrinterError):
    """No acknowledgement within a command's deadline, even after provoking one with ``M105``."""


class BoardReset(PrinterError):
    """The board printed ``start`` mid-job: it rebooted, its position and line counter are lost."""


class PrinterHalted(PrinterError):
    """The firmware reported a fatal error (``kill()``, ``Printer stopped``, ``fatal:``, ``!!``)."""


class ResendLoop(PrinterError):
    """The firmware kept asking for the same line: the link is too noisy to go on."""


class PortError(PrinterError):
    """The serial port could not be opened, or failed (unplugged cable, read or write error)."""


class ProjectorError(PrinterError):
    """The projector output could not be opened or could not show a frame."""


class RunAborted(Exception):
    """The operator stopped the run (Ctrl-C, the abort key, or no to a prompt); the safe stop ran."""

    exit_code = 130


class RunFolderError(Exception):
    """The run folder cannot be used as it is: another ``fab print`` holds it, or its ``run.json`` or journal is
    corrupt. The message names the file and what to do (exit 1)."""

    exit_code = 1


class ResumeRefused(PrinterError):
    """``--resume`` is not safe: the message says why (a reset, an interrupted exposure, a moved stage...)."""
