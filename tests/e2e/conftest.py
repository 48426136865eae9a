"""Fixtures of the end-to-end tests: a small designed, planned and dry-run-printed cube; headless Chromium.

Chromium: Debian's ``chromium`` package. When it is not on PATH, the set-up installs it with apt-get (as root, once
per session: ``apt-get update`` then ``apt-get install -y chromium``); where that cannot be done the browser tests
skip, saying why. ``FAB_NO_APT=1`` turns the install off.
"""

import os
import pathlib
import shutil
import subprocess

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


def _install_chromium() -> str | None:
    """Why Chromium could not be installed, or None when it now is."""
    if os.environ.get("FAB_NO_APT"):
        return "chromium is not installed and FAB_NO_APT is set"
    if not shutil.which("apt-get"):
        return "chromium is not installed and there is no apt-get to install it"
    if os.geteuid() != 0:
        return "chromium is not installed (as root: apt-get install -y chromium)"
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "chromium"]):
        try:
            p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
        except subprocess.TimeoutExpired:
            return f"{' '.join(cmd)} timed out"
        if p.returncode:
            return f"{' '.join(cmd)} failed: {(p.stderr or p.stdout).strip().splitlines()[-1:]}"
    return None if shutil.which("chromium") else "apt-get installed chromium but it is not on PATH"


@pytest.fixture(scope="session")
def chromium():
    """The path of a headless-capable chromium, installing Debian's package if needed; skips when impossible."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        why = _install_chromium()
        if why:
            pytest.skip(why)
        exe = shutil.which("chromium")
    return exe


def chromium_argv(exe, profile_dir) -> list[str]:
    """Headless, no network of its own (no updates, sync, QUIC), a throw-away profile."""
    return [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--hide-scrollbars", f"--user-data-dir={profile_dir}"]
