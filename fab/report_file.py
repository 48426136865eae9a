"""The report page's file: an ``-o`` that is a folder or another kind of file is refused (nothing a user made is
replaced), and the page replaces an earlier one in one rename."""

from __future__ import annotations

import pathlib

from fab.errors import FabError


def check_page_target(out: pathlib.Path) -> None:
    """Refuse an -o that is a folder, or a file other than an HTML page (a bundle's report.json, a job.yaml...)."""
    if out.is_dir():
        raise FabError(f"-o {out} is a folder; give the page's file name, e.g. {out / 'report.html'}")
    if out.exists():
        try:
            with open(out, "rb") as fh:
                head = fh.read(64).lstrip().lower()
        except OSError as exc:
            raise FabError(f"cannot read {out}: {exc.strerror}") from None
        if not head.startswith((b"<!doctype html", b"<html")):
            raise FabError(f"-o {out} exists and is not an HTML page; it is never replaced: choose another name")


def write_page(out: pathlib.Path, text: str) -> None:
    """Replace ``out`` with ``text`` (UTF-8) in one rename (:func:`design.atomic.atomic_write`); on any failure
    nothing is left behind."""
    from design.atomic import atomic_write

    atomic_write(out, text, error=FabError)
