"""Write a file so that a reader sees either the old content or the new one, never a torn mix.

The temp file lives in the target's directory (os.replace is only atomic within one file system), is fsync'd
before the rename, and the directory is fsync'd after it so the rename itself survives a power cut.
"""

from __future__ import annotations

import os
import pathlib
import tempfile

from calibration.errors import CalibrationError

def atomic_write(path: str | os.PathLike, data: bytes | str) -> None:
    """Replace ``path`` with ``data`` atomically.

    Parameters
    ----------
    path : path-like
        The file to write; its directory must exist.
    data : bytes or str
        The whole new content (str is written as UTF-8).

    Raises
    ------
    CalibrationError
        If ``path`` is a folder or its directory cannot take a file (missing, a file, read-only).
    """
    path = pathlib.Path(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    if path.is_dir():
        raise CalibrationError(f"{path}: is a folder; give a file name")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise CalibrationError(f"{path}: cannot write ({e.strerror}: {path.parent})") from None
    try:
        os.fchmod(fd, _mode_for(path))
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_dir(path.parent)


def _mode_for(path: pathlib.Path) -> int:
    """Keep an existing file's mode; a new file gets 0o666 less the umask, as open() would give it."""
    try:
        return path.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _fsync_dir(directory: pathlib.Path) -> None:
    try:
        dfd = os.open(directory, os.O_RDONLY)
    except OSError:  # some platforms cannot open directories
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)
