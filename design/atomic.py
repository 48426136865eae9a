"""Atomic output: a directory or a file appears whole or not at all, and never in place of something the user made."""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import secrets
import shutil
import tempfile
from typing import Callable, Iterable

from design.errors import DesignError


def check_replaceable(target, *, force: bool, is_own: Callable[[pathlib.Path], bool], what: str,
                      keep: Iterable = (), error: type[Exception] = DesignError) -> None:
    """Refuse to write an output directory at ``target`` where that would destroy a file the user has.

    ``target`` may be missing or an empty directory. An existing output of the same kind (``is_own(target)``:
    its marker file and no file of anyone else) is replaced only with ``force``. Anything else, a file or a
    folder holding other files, is never replaced; nor is a folder holding one of the paths in ``keep`` (the
    command's inputs, read before the output replaces the folder).

    Parameters
    ----------
    target : path-like
        The output directory.
    force : bool
        The command's ``--force``: an output of the same kind may go.
    is_own : callable
        ``is_own(directory) -> bool``: the directory is one this command wrote, holding nothing else.
    what : str
        The output's name in messages, e.g. "a design bundle".
    keep : iterable of path-like
        Inputs that must survive.
    error : exception type
        Raised with the one-line reason (the calling package's error type).

    Raises
    ------
    error
        If writing ``target`` would replace a file, a foreign folder, an input, or (without ``force``) an
        output of the same kind.
    """
    target = pathlib.Path(target)
    if not os.path.lexists(target):
        _check_creatable(target, error)
        return
    if not target.is_dir():
        raise error(f"{target} exists and is not a directory; choose another output folder")
    real = target.resolve()
    for path in keep:
        p = pathlib.Path(path).resolve()
        if p == real:
            raise error(f"{target} is an input of this command; choose another output folder")
        if real in p.parents:
            raise error(f"{target} holds {path}, an input of this command; choose another output folder")
    if not any(target.iterdir()):
        return
    if not is_own(target):
        raise error(f"{target} is not empty and is not {what}; it is never replaced: choose another output folder")
    if not force:
        raise error(f"{target} holds {what} already; pass --force to replace it")


def is_output_folder(path, marker: str, accepts: Callable[[set, object], bool]) -> bool:
    """Whether ``path`` is a folder a command wrote, as told by its JSON file ``marker``: ``accepts(names, doc)``
    with ``names`` the folder's entries and ``doc`` the marker as parsed (False when either cannot be read)."""
    path = pathlib.Path(path)
    try:
        names = {p.name for p in path.iterdir()}
        doc = json.loads((path / marker).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return bool(accepts(names, doc))


def _check_creatable(target: pathlib.Path, error: type[Exception]) -> None:
    """Refuse early (before minutes of work) a target whose nearest existing folder is a file or takes no new
    folder (read-only, or a special file system): a trial folder is made there and removed at once."""
    for parent in target.absolute().parents:
        if os.path.lexists(parent):
            if not parent.is_dir():
                raise error(f"cannot write {target}: {parent} is a file, not a folder")
            try:
                os.rmdir(tempfile.mkdtemp(prefix=".fab-write-check.", dir=parent))
            except OSError as exc:
                raise error(f"cannot write {target}: {parent} takes no new folder ({exc.strerror})") from None
            return


def unwritable_reason(target, exc: OSError) -> str:
    """Why ``target`` cannot be made, in words: a file in the place of one of its folders, or the OS's reason."""
    for parent in pathlib.Path(target).parents:
        if parent.exists():
            if not parent.is_dir():
                return f"{parent} is a file, not a folder"
            break
    return f"{exc.strerror or type(exc).__name__} ({exc.filename or target})"


@contextlib.contextmanager
def atomic_directory(target):
    """Yield a temporary directory beside ``target``; on success it replaces ``target`` in one rename.

    On any exception the temporary directory is removed and ``target`` is left as it was. Whether ``target``
    may be replaced is the caller's question (:func:`check_replaceable`).

    Raises
    ------
    DesignError
        If the temporary directory cannot be made there (a file in the way, a read-only place).
    """
    target = pathlib.Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    except OSError as exc:
        raise DesignError(f"cannot write {target}: {unwritable_reason(target, exc)}") from None
    try:
        yield tmp
        os.chmod(tmp, 0o755)  # mkdtemp makes it private (0700); the output is an ordinary directory
        for f in tmp.iterdir():
            if f.is_file():
                with open(f, "rb") as fh:
                    os.fsync(fh.fileno())
        old = None
        if target.exists():
            old = target.parent / f".{target.name}.old-{os.getpid()}"
            os.replace(target, old)
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def atomic_write(path, data: bytes | str, *, error: type[Exception] = DesignError) -> None:
    """Replace the file ``path`` with ``data`` in one rename: a reader sees the old content or the new one, never
    a torn mix, and a failure leaves the old file and no temporary one.

    The temporary file is made beside ``path`` (a rename is atomic within one file system), fsync'd before the
    rename, and the folder after it so that the rename survives a power cut. The file keeps the mode of the one
    it replaces; a new one gets what ``open`` would give it. Missing folders above ``path`` are made.

    Parameters
    ----------
    path : path-like
    data : bytes or str
        The whole new content (str is written as UTF-8).
    error : exception type
        Raised with the one-line reason when the folder cannot take the file (the calling package's type).

    Raises
    ------
    error
        ``cannot write PATH: why`` (a file in the place of a folder, a read-only place).
    OSError
        If the write itself fails (a full disk); ``path`` is then as it was.
    """
    path = pathlib.Path(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # 0o666 less the umask, as open() gives a new file; a replaced file keeps its own mode
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
    except OSError as exc:
        raise error(f"cannot write {path}: {unwritable_reason(path, exc)}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            if path.exists():
                os.chmod(tmp, path.stat().st_mode & 0o7777)
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_folder(path.parent)


def _fsync_folder(folder: pathlib.Path) -> None:
    """Make a rename in ``folder`` durable (where the platform can open a folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
