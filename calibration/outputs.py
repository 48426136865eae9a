"""What a calibration command may write: never over one of its inputs, never over a run file.

A run file holds what was measured; only ``record`` and ``measure`` change it, and only by appending
(:mod:`calibration.run_file`). Every other output (a calibration, a plot, a camera file, annotated photos) is
checked here before anything is written.
"""

from __future__ import annotations

import os
import pathlib
import tempfile
from typing import Iterable, Mapping

from calibration.errors import CalibrationError
from calibration.run_file import KIND as RUN_KIND

_HEAD_BYTES = 1 << 16  # a run file names its kind in its first lines


def is_run_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a file whose first lines say ``kind: fab4d-calibration-run``."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(_HEAD_BYTES)
    except OSError:
        return False
    return any(line.strip() in (f"kind: {RUN_KIND}".encode(), f"kind: '{RUN_KIND}'".encode(),
                                f'kind: "{RUN_KIND}"'.encode()) for line in head.splitlines())


def _same(a: pathlib.Path, b: pathlib.Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one is missing: the same path, spelled two ways?
        return a.resolve() == b.resolve()


def _check_writable_folder(opt: str, out: pathlib.Path) -> None:
    """The output's folder exists and takes a new file (tried: access() says yes to root on a read-only place)."""
    folder = out.parent
    if not folder.is_dir():
        raise CalibrationError(f"{opt} {out}: {folder} is {'a file' if folder.exists() else 'missing'}; "
                               f"the output goes in an existing folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=folder)
    except OSError as e:
        raise CalibrationError(f"{opt} {out}: cannot write in {folder} ({e.strerror})") from None
    os.close(fd)
    os.unlink(tmp)


def check_outputs(outputs: Mapping[str, str | os.PathLike | None], inputs: Iterable[str | os.PathLike], *,
                  folders_made: bool = False) -> None:
    """Refuse outputs that would destroy something before any is written.

    Parameters
    ----------
    outputs : mapping
        Option (for the message, e.g. "-o") -> the path it writes; None entries are skipped.
    inputs : iterable of path-like
        Every file the command reads.
    folders_made : bool
        The command makes the outputs' folders (measure's annotated photos): they need not exist yet.

    Raises
    ------
    CalibrationError
        If an output is a folder, one of the inputs (the same file, by any path), the same file as another
        output, an existing run file, or in a folder that is missing or takes no new file.
    """
    ins = [pathlib.Path(p) for p in inputs]
    seen: list[tuple[str, pathlib.Path]] = []
    for opt, out in outputs.items():
        if out is None:
            continue
        out = pathlib.Path(out)
        if out.is_dir():
            raise CalibrationError(f"{opt} {out}: is a folder; give a file name")
        if not folders_made:
            _check_writable_folder(opt, out)
        for p in ins:
            if _same(out, p):
                raise CalibrationError(f"{opt} {out}: is also an input of this command ({p}); choose another name")
        for other_opt, other in seen:
            if _same(out, other):
                raise CalibrationError(f"{opt} {out}: is also the file of {other_opt}; choose another name")
        if is_run_file(out):
            raise CalibrationError(f"{opt} {out}: is a calibration run file; a run file is never overwritten "
                                   f"(choose another name)")
        seen.append((opt, out))
