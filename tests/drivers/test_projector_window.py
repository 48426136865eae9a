"""The window projector as the lab runs it: ``--projector window:0`` (pygame) on an X display, a whole print on
the simulated printer. The X server is Xvfb, started here on a free display, under a window manager (openbox,
which frames ordinary windows) when one is installed; frames are grabbed from the X server itself.

Checked: every frame on the display equals what was shown (each mask, pixel for pixel, in every channel), the
window is undecorated at 0,0 and covers the output, and the output is black before the window closes on every
way a print stops: the normal end, a firmware error, a link fault, a board reset, Ctrl-C. One print runs at the
example profile's resolution (3840x2160); the stop paths run on a small output.

Needs pygame (the ``window`` extra), Xvfb and x11-utils (``xwininfo``, ``xprop``), and openbox for the window
manager test: each missing one skips with one line saying what to install. CI installs them (.ci/run) and sets
``FAB_REQUIRE_WINDOW_TESTS=1``, which turns a missing piece into a failure.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import select
import shutil
import subprocess

import numpy as np
import pytest
import yaml
from PIL import Image

REQUIRED = os.environ.get("FAB_REQUIRE_WINDOW_TESTS") == "1"  # CI: a missing piece fails instead of skipping


def _missing(reason: str):
    if REQUIRED:
        pytest.fail(f"{reason} (FAB_REQUIRE_WINDOW_TESTS=1)", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
try:
    import pygame  # noqa: F401
except ImportError:
    _missing("pygame is missing: pip install -e '.[window]' to test the window projector")
for tool, package in (("Xvfb", "xvfb"), ("xwininfo", "x11-utils"), ("xprop", "x11-utils")):
    if shutil.which(tool) is None:
        _missing(f"{tool} is missing: apt-get install {package} to test the window projector")
from PIL import ImageGrab, features  # noqa: E402

if not features.check("xcb"):
    _missing("this Pillow cannot grab X displays (built without XCB)")

import sim  # noqa: E402
from driver_jobs import edit_job, make_job  # noqa: E402
from drivers.errors import PrinterError  # noqa: E402
from drivers.journal_file import read_journal  # noqa: E402
from drivers.options import Connection, Operator, RunOptions  # noqa: E402
from drivers.projector import WindowProjector  # noqa: E402
from drivers.session import print_job  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROFILE = yaml.safe_load((ROOT / "examples" / "printer.yaml").read_text())
PROFILE_SIZE = (PROFILE["projector"]["width_px"], PROFILE["projector"]["height_px"])
SMALL = (320, 180)
STARTUP_S = 30.0  # the longest an X server or window manager may take to come up on a loaded machine


def _wait_line(stream, what: str) -> bytes:
    """One line from a child's pipe, or fail naming ``what`` after STARTUP_S."""
    ready, _, _ = select.select([stream], [], [], STARTUP_S)
    if not ready:
        pytest.fail(f"{what} did not come up within {STARTUP_S:.0f} s")
    return stream.readline()


class XServer:
    """Xvfb on a display number it picks itself (``-displayfd``), a white root (``-wr``: any pixel the projector
    window does not cover shows white), optionally openbox managing it."""

    def __init__(self, size, window_manager: bool):
        w, h = size
        read_fd, write_fd = os.pipe()
        self.xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", f"{w}x{h}x24",
                                      "-nolisten", "tcp", "-wr", "-noreset"],
                                     pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(write_fd)
        with os.fdopen(read_fd, "rb", buffering=0) as numbers:  # unbuffered: select() sees every byte
            self.display = ":" + _wait_line(numbers, "Xvfb").decode().strip()
        self.size = size
        self.wm = None
        if window_manager:
            env = {**os.environ, "DISPLAY": self.display}
            self.wm = subprocess.Popen(["openbox", "--sm-disable", "--startup", "echo managing"], env=env,
                                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, bufsize=0)
            while b"managing" not in _wait_line(self.wm.stdout, "openbox"):
                pass

    def grab(self) -> np.ndarray:
        """The whole screen as the X server holds it, ``(H, W, 3) uint8``."""
        return np.asarray(ImageGrab.grab(xdisplay=self.display))

    def x11(self, *argv) -> str:
        out = subprocess.run(list(argv), capture_output=True, text=True, env={**os.environ, "DISPLAY": self.display},
                             timeout=STARTUP_S)
        assert out.returncode == 0, out.stderr
        return out.stdout

    def stop(self):
        for proc in (self.wm, self.xvfb):
            if proc is not None:
                proc.terminate()
                proc.wait(timeout=STARTUP_S)


@pytest.fixture(scope="module")
def xserver():
    """``xserver(size) -> XServer``, one per size for the module, under openbox when it is installed."""
    servers = {}

    def get(size):
        if size not in servers:
            servers[size] = XServer(size, window_manager=shutil.which("openbox") is not None)
        return servers[size]
    yield get
    for server in servers.values():
        server.stop()


class Watch:
    """Grabs the X display after every frame the window projector presents, and once more before it closes.

    ``presents``: ``(kind, sha256 of the frame, pixels that differ on the display)`` per frame, in order;
    ``before_close``: the grab just before the window went away; ``window``: its X geometry and properties.
    """

    def __init__(self, server: XServer, monkeypatch, interrupt_on_frame: int | None = None):
        self.server = server
        self.presents: list[tuple[str, str, int]] = []
        self.before_close = None
        self.window: dict | None = None
        real_present, real_close = WindowProjector._present, WindowProjector.close
        watch = self

        def present(projector, frame):
            real_present(projector, frame)
            shown = server.grab()
            wrong = int(np.count_nonzero((shown != frame[:, :, None]).any(axis=2)))
            kind = "frame" if frame.any() else "black"
            watch.presents.append((kind, hashlib.sha256(frame.tobytes()).hexdigest(), wrong))
            if watch.window is None:
                watch.window = watch.describe(projector)
            if kind == "frame" and sum(k == "frame" for k, _, _ in watch.presents) == interrupt_on_frame:
                raise KeyboardInterrupt  # Ctrl-C the moment a mask is up

        def close(projector):
            if projector._open:
                watch.before_close = server.grab()
            real_close(projector)

        monkeypatch.setattr(WindowProjector, "_present", present)
        monkeypatch.setattr(WindowProjector, "close", close)
        monkeypatch.setenv("DISPLAY", server.display)
        monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)

    def describe(self, projector) -> dict:
        wid = str(projector.pygame.display.get_wm_info()["window"])
        info = {}
        for line in self.server.x11("xwininfo", "-id", wid).splitlines():
            key, _, value = line.strip().partition(":")
            info[key] = value.strip()
        props = self.server.x11("xprop", "-id", wid, "_NET_WM_STATE", "_NET_FRAME_EXTENTS", "_MOTIF_WM_HINTS")
        return {"x": int(info["Absolute upper-left X"]), "y": int(info["Absolute upper-left Y"]),
                "width": int(info["Width"]), "height": int(info["Height"]), "border": int(info["Border width"]),
                "props": props}


def noise_job(directory, size, layers):
    """A job whose masks are seeded noise over every gray level: any scaling, shift, mirror, transpose, channel
    or gamma error on the way to the display changes pixels."""
    job = make_job(directory, layers=layers, size=size, exposures=[3.0] * layers)
    rng = np.random.default_rng(7)
    shas = []
    for i in range(layers):
        path = pathlib.Path(directory) / "masks" / f"{i:04d}.png"
        Image.fromarray(rng.integers(0, 256, (size[1], size[0]), dtype=np.uint8), mode="L").save(path)
        shas.append(hashlib.sha256(path.read_bytes()).hexdigest())

    def hashes(doc):
        for layer, sha in zip(doc["layers"], shas):
            layer["mask_sha256"] = sha
    edit_job(job, hashes)
    return job


def mask_shas(job_dir) -> list[str]:
    return [hashlib.sha256(np.array(Image.open(p)).tobytes()).hexdigest()
            for p in sorted((pathlib.Path(job_dir) / "masks").glob("*.png"))]


def window_print(job_dir, run_dir, faults=""):
    """``fab print JOB --port sim://.. --projector window:0``, in process; returns (simulator, error or None)."""
    printer = sim.Simulator(faults=faults, seed=1)
    url = sim.open_url(printer)
    try:
        print_job(job_dir, RunOptions(printer.clock, Connection(url), "window:0", Operator(yes=True)), run_dir=run_dir)
        return printer, None
    except (PrinterError, KeyboardInterrupt) as exc:
        return printer, exc
    finally:
        sim.forget(url)


def check_display(watch: Watch, job_dir, size):
    """Every present equalled its frame on the display; the frames were the masks in order; black at the end."""
    assert watch.presents, "the window projector presented nothing"
    assert [wrong for _, _, wrong in watch.presents] == [0] * len(watch.presents)
    assert watch.presents[0][0] == "black"  # black before anything else
    lit = [sha for kind, sha, _ in watch.presents if kind == "frame"]
    assert lit == mask_shas(job_dir)[: len(lit)]
    assert watch.presents[-1][0] == "black"
    assert watch.before_close is not None and not watch.before_close.any()  # black on the display when it closed
    win = watch.window
    assert (win["x"], win["y"], win["width"], win["height"], win["border"]) == (0, 0, *size, 0)
    return lit


def light_pulses(printer):
    return len(printer.ledger.light_intervals())


@pytest.mark.parametrize("stop, faults", [
    ("a firmware error (the board halts)", "fatal@{line}"),
    ("a link fault (the cable goes)", "disconnect@{line}"),
    ("a board reset", "reset@{line}"),
    ("the normal end", ""),
])
def test_the_window_shows_each_mask_exactly_and_goes_black_on_every_stop(xserver, monkeypatch, tmp_path, stop,
                                                                         faults):
    server = xserver(SMALL)
    job = noise_job(tmp_path / "job", SMALL, layers=3)
    if faults:  # the fault hits the second layer's light-off: the board stops while its mask is up
        faults = faults.format(line=second_light_off_line(job))
    watch = Watch(server, monkeypatch)
    printer, error = window_print(job, tmp_path / "run", faults)
    lit = check_display(watch, job, SMALL)
    stopped = read_journal(tmp_path / "run" / "journal.jsonl")[-1]
    if faults:
        assert isinstance(error, PrinterError), error
        assert len(lit) == 2 and stopped["event"] == "stopped" and stopped["projector_black"]
    else:
        assert error is None and len(lit) == 3 and stopped["event"] == "completed"
    assert not printer.ledger.light_is_on()


def test_ctrl_c_while_a_mask_is_up_blanks_the_window(xserver, monkeypatch, tmp_path):
    server = xserver(SMALL)
    job = noise_job(tmp_path / "job", SMALL, layers=3)
    watch = Watch(server, monkeypatch, interrupt_on_frame=2)
    printer, error = window_print(job, tmp_path / "run")
    assert isinstance(error, KeyboardInterrupt)
    assert len(check_display(watch, job, SMALL)) == 2
    stopped = read_journal(tmp_path / "run" / "journal.jsonl")[-1]
    assert stopped["event"] == "stopped" and stopped["projector_black"]
    assert not printer.ledger.light_is_on()


def test_a_print_at_the_profiles_resolution(xserver, monkeypatch, tmp_path):
    server = xserver(PROFILE_SIZE)
    job = noise_job(tmp_path / "job", PROFILE_SIZE, layers=2)
    watch = Watch(server, monkeypatch)
    printer, error = window_print(job, tmp_path / "run")
    assert error is None, error
    assert len(check_display(watch, job, PROFILE_SIZE)) == 2
    assert light_pulses(printer) == 2


def test_the_window_manager_leaves_the_window_undecorated_and_full_screen(xserver, monkeypatch, tmp_path):
    if shutil.which("openbox") is None:
        if REQUIRED:
            pytest.fail("openbox is missing: apt-get install openbox (FAB_REQUIRE_WINDOW_TESTS=1)")
        pytest.skip("openbox is missing: apt-get install openbox to test under a window manager")
    server = xserver(SMALL)
    job = noise_job(tmp_path / "job", SMALL, layers=1)
    watch = Watch(server, monkeypatch)
    window_print(job, tmp_path / "run")
    props = watch.window["props"]
    # set by the window manager once it manages the window: full screen, and a frame of nothing on every side
    assert "_NET_WM_STATE(ATOM) = _NET_WM_STATE_FULLSCREEN" in props
    assert "_NET_FRAME_EXTENTS(CARDINAL) = 0, 0, 0, 0" in props
    check_display(watch, job, SMALL)


def second_light_off_line(job_dir) -> int:
    """The count of lines the board has read when the second layer's light-off arrives, from a dry run."""
    printer = sim.Simulator()
    url = sim.open_url(printer)
    try:
        print_job(job_dir, RunOptions(printer.clock, Connection(url), "record:@run", Operator(yes=True)),
                  run_dir=pathlib.Path(job_dir).parent / "dry")
    finally:
        sim.forget(url)
    off = yaml.safe_load((pathlib.Path(job_dir) / "job.yaml").read_text())["light"]["off_gcode"]
    host = [line for line in printer.host_lines() if line.strip()]
    offs = [i + 1 for i, line in enumerate(host) if f" {off}*" in line]
    return offs[1]
