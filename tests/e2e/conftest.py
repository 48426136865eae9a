"""Fixtures of the end-to-end tests: a small designed, planned and dry-run-printed cube; headless Chromium.

The browser is driven by Playwright (the ``test`` extra) through ``executable_path``: Debian's ``chromium``
package (``apt-get install -y chromium``, which .ci/run does), or ``FAB_CHROMIUM``. Nothing is installed from
here; without Playwright or a Chromium the browser test skips with one line saying which is missing.
"""

import os
import pathlib
import shutil

import pytest

from fab.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
CUBE = ROOT / "tests" / "data" / "cube_no_bottom.obj"
PRINTER = ROOT / "examples" / "printer.yaml"


@pytest.fixture(scope="session")
def cube_run(tmp_path_factory):
    """(design_dir, job_dir, run_dir) of the 40-face open cube: design, plan (rigid policy), print --sim."""
    base = tmp_path_factory.mktemp("cube")
    d, j, r = base / "design", base / "job", base / "run"
    assert main(["-q", "design", str(CUBE), "-o", str(d), "--samples", "2000", "--unit-mm", "20"]) == 0
    assert main(["-q", "plan", str(d), "--printer", str(PRINTER), "--policy", "rigid", "-o", str(j)]) == 0
    assert main(["-q", "print", str(j), "--sim", "--yes", "--run-dir", str(r)]) == 0
    return d, j, r


def chromium_path() -> tuple[str | None, str]:
    """A Chromium to drive and where it came from: ``FAB_CHROMIUM``, then Chromium on PATH (Debian's ``chromium``),
    then a browser Playwright installed itself; (None, why not) when there is none."""
    env = os.environ.get("FAB_CHROMIUM")
    if env:
        return (env, "FAB_CHROMIUM") if os.access(env, os.X_OK) else (None, f"FAB_CHROMIUM={env} is not an executable")
    for name in ("chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe, "PATH"
    try:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            own = p.chromium.executable_path
        if own and os.access(own, os.X_OK):
            return own, "playwright"
    except Exception:  # noqa: BLE001  no driver, no browser of its own: the message below says what to do
        pass
    return None, "no Chromium: apt-get install -y chromium (Debian), or set FAB_CHROMIUM to a Chromium binary"


@pytest.fixture(scope="session")
def browser():
    """Headless Chromium driven by Playwright (a declared test dependency), with no network of its own; skips with
    one line when Playwright or a Chromium is missing (.ci/run installs Debian's chromium)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("browser test: playwright is not installed (pip install -e '.[test]')")
    exe, why = chromium_path()
    if exe is None:
        pytest.skip(f"browser test: {why}")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--hide-scrollbars"]
