"""Atomic file writes in a run folder: a reader (a resume, a report) sees the old file or the new one, never a mix."""

from __future__ import annotations

import os
import pathlib


def write_atomic(path, data: str | bytes) -> None:
    """Replace ``path`` with ``data``: a temporary file beside it (the run folder is locked, so one writer), fsync'd,
    renamed over it, and the folder fsync'd so that the rename survives a power cut.

    Parameters
    ----------
    path : path-like
        A file in an existing folder.
    data : str or bytes
        The whole new content (str is written as UTF-8).

    Raises
    ------
    OSError
        If it cannot be written; ``path`` is then as it was, and no temporary file is left.
    """
    path = pathlib.Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    try:
        folder = os.open(path.parent, os.O_RDONLY)
    except OSError:  # a platform that cannot open a folder
        return
    try:
        os.fsync(folder)
    except OSError:
        pass
    finally:
        os.close(folder)
