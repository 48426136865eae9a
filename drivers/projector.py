"""Projector outputs behind one interface: ``show(frame)``, ``black()``, ``close()``.

- ``record:DIR`` writes every frame shown, with its start and end times on the injected clock, to ``DIR``
  (PNG files named by content hash, ``index.csv`` appended as each frame ends, ``index.json`` on close): what
  dry runs and CI compare with the job.
- ``fb:/dev/fbN`` writes to the Linux framebuffer; geometry, bits per pixel and stride come from
  ``/sys/class/graphics/fbN/`` (``virtual_size``, ``bits_per_pixel``, ``stride``); gray is converted to the
  device's format (8-bit gray, RGB565, 24-bit BGR, XRGB8888).
- ``window:N`` opens a full-screen window on display N with pygame (an optional dependency, imported only here).

``show`` returns only once the frame is on the output, so an exposure timed after it is the time it was lit.
Every projector starts black (``open_projector`` blanks it) and goes black on close.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
import pathlib

import numpy as np
from PIL import Image

from drivers.atomic import write_atomic
from drivers.errors import ProjectorError

log = logging.getLogger(__name__)


def _check_frame(frame, size):
    frame = np.asarray(frame)
    if frame.dtype != np.uint8 or frame.ndim != 2:
        raise ProjectorError(f"a frame must be a 2-D uint8 array (H x W), got {frame.dtype} with shape {frame.shape}")
    if size is not None and (frame.shape[1], frame.shape[0]) != tuple(size):
        raise ProjectorError(f"frame is {frame.shape[1]}x{frame.shape[0]} px, the projector is {size[0]}x{size[1]} px")
    return frame


class Projector:
    """The interface. ``size`` is ``(width_px, height_px)``, or None for an output that takes any size."""

    size: tuple[int, int] | None = None
    lit = False  # whether a non-black frame is on the output

    def show(self, frame: np.ndarray) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def black(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        self.black()
        return self

    def __exit__(self, *exc):
        try:
            self.black()
        finally:
            self.close()
        return False


class RecordProjector(Projector):
    """Records every frame shown, with start and end times, to a directory.

    Parameters
    ----------
    directory : path
        Created if missing. Holds ``<sha256[:16]>.png`` per distinct frame, ``index.csv`` (one row per frame as
        it ends: ``seq,kind,file,sha256,lit_px,start_s,end_s``) and ``index.json`` (the same, written on close).
    clock : Clock
        Whose ``monotonic()`` stamps the frames (the virtual clock in a dry run).
    size : (int, int) or None
        Required frame size, or None for any.
    """

    FIELDS = ["seq", "kind", "file", "sha256", "lit_px", "start_s", "end_s"]

    def __init__(self, directory, clock, size=None):
        self.directory = pathlib.Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.clock = clock
        self.size = tuple(size) if size else None
        self.entries: list[dict] = []
        self._current: dict | None = None
        self._csv_path = self.directory / "index.csv"
        new = not self._csv_path.exists()
        self._csv = open(self._csv_path, "a", newline="")
        self._writer = csv.DictWriter(self._csv, fieldnames=self.FIELDS)
        if new:
            self._writer.writeheader()
        self._closed = False

    def _end_current(self, now):
        if self._current is not None:
            self._current["end_s"] = now
            self._writer.writerow(self._current)
            self._csv.flush()
            self._current = None

    def _begin(self, kind, file, digest, lit_px):
        now = self.clock.monotonic()
        self._end_current(now)
        entry = {"seq": len(self.entries), "kind": kind, "file": file, "sha256": digest, "lit_px": lit_px,
                 "start_s": now, "end_s": None}
        self.entries.append(entry)
        self._current = entry

    def show(self, frame):
        if self._closed:
            raise ProjectorError("record projector is closed")
        frame = _check_frame(frame, self.size)
        lit_px = int(np.count_nonzero(frame))
        # An all-black mask is still a layer's mask (kind "frame", lit_px 0): its exposure is recorded as such,
        # and only black() means "no layer shown".
        digest = hashlib.sha256(np.ascontiguousarray(frame).tobytes()).hexdigest()
        name = f"{digest[:16]}.png"
        path = self.directory / name
        if not path.exists():
            Image.fromarray(frame, mode="L").save(path)
        self._begin("frame", name, digest, lit_px)
        self.lit = lit_px > 0

    def black(self):
        if self._closed:
            return
        if self._current is None or self._current["kind"] != "black":
            self._begin("black", "", "", 0)
        self.lit = False

    def close(self):
        if self._closed:
            return
        self._end_current(self.clock.monotonic())
        self._csv.close()
        write_atomic(self.directory / "index.json", json.dumps({"frames": self.entries}, indent=1))
        self._closed = True


def read_record(directory) -> list[dict]:
    """The frames a :class:`RecordProjector` wrote, from ``index.csv`` (times as floats, ``end_s`` None if open)."""
    rows = []
    with open(pathlib.Path(directory) / "index.csv", newline="") as f:
        for row in csv.DictReader(f):
            row["seq"] = int(row["seq"])
            row["lit_px"] = int(row["lit_px"])
            row["start_s"] = float(row["start_s"])
            row["end_s"] = float(row["end_s"]) if row["end_s"] else None
            rows.append(row)
    return rows


FBIO_WAITFORVSYNC = 0x40044620


def gray_to_pixels(frame: np.ndarray, bits_per_pixel: int) -> np.ndarray:
    """Gray ``(H, W) uint8`` as the framebuffer's pixels: ``(H, W * bytes_per_pixel) uint8``, little-endian.

    16 bpp is RGB565, 24 bpp is B, G, R bytes, 32 bpp is XRGB8888 (X = 0xff); 8 bpp is the gray itself.
    """
    g = frame.astype(np.uint32)
    h, w = frame.shape
    if bits_per_pixel == 8:
        return frame.copy()
    if bits_per_pixel == 16:
        v = ((g >> 3) << 11) | ((g >> 2) << 5) | (g >> 3)
        return v.astype("<u2").view(np.uint8).reshape(h, w * 2)
    if bits_per_pixel == 24:
        return np.repeat(frame[:, :, None], 3, axis=2).reshape(h, w * 3)
    if bits_per_pixel == 32:
        v = np.uint32(0xFF000000) | (g << 16) | (g << 8) | g
        return v.astype("<u4").view(np.uint8).reshape(h, w * 4)
    raise ProjectorError(f"unsupported framebuffer depth: {bits_per_pixel} bits per pixel")


class FramebufferProjector(Projector):
    """The Linux framebuffer device ``/dev/fbN``.

    Parameters
    ----------
    device : path
        The framebuffer device (or, in tests, a regular file standing in for it).
    sysfs_dir : path or None
        Its sysfs directory; ``/sys/class/graphics/<basename of device>`` when None.

    Raises
    ------
    ProjectorError
        If the geometry cannot be read or the device cannot be opened (hint: the video group).
    """

    def __init__(self, device="/dev/fb0", sysfs_dir=None):
        self.device = str(device)
        sysfs = pathlib.Path(sysfs_dir or f"/sys/class/graphics/{os.path.basename(self.device)}")
        try:
            w, h = (int(v) for v in (sysfs / "virtual_size").read_text().strip().split(","))
            self.bits_per_pixel = int((sysfs / "bits_per_pixel").read_text().strip())
            stride_file = sysfs / "stride"
            self.stride = int(stride_file.read_text().strip()) if stride_file.exists() \
                else w * self.bits_per_pixel // 8
        except (OSError, ValueError) as exc:
            raise ProjectorError(f"cannot read the framebuffer geometry from {sysfs}: {exc}") from None
        if self.stride < w * self.bits_per_pixel // 8:
            raise ProjectorError(f"{sysfs}: stride {self.stride} is less than a row of {w} px")
        self.size = (w, h)
        gray_to_pixels(np.zeros((1, 1), np.uint8), self.bits_per_pixel)  # unsupported depths fail here
        try:
            self.fd = os.open(self.device, os.O_RDWR)
        except OSError as exc:
            hint = " (add yourself to the video group: sudo usermod -aG video $USER)" if exc.errno == 13 else ""
            raise ProjectorError(f"cannot open framebuffer {self.device}: {exc.strerror}{hint}") from None
        self._buffer = np.zeros((h, self.stride), np.uint8)

    def _write(self, frame):
        h, w = frame.shape
        pixels = gray_to_pixels(frame, self.bits_per_pixel)
        self._buffer[:, : pixels.shape[1]] = pixels
        data = self._buffer.tobytes()
        try:
            written = os.pwrite(self.fd, data, 0)
        except OSError as exc:
            raise ProjectorError(f"writing to {self.device} failed: {exc.strerror}") from None
        if written != len(data):
            raise ProjectorError(f"short write to {self.device}: {written} of {len(data)} bytes")
        self._wait_vsync()

    def _wait_vsync(self):
        # Drivers that support it return after the next vertical blank: the frame is then on the wire.
        import fcntl
        import struct

        try:
            fcntl.ioctl(self.fd, FBIO_WAITFORVSYNC, struct.pack("I", 0))
        except OSError:
            pass

    def show(self, frame):
        frame = _check_frame(frame, self.size)
        self._write(frame)
        self.lit = bool(frame.any())

    def black(self):
        if self.fd is None:
            return
        self._write(np.zeros((self.size[1], self.size[0]), np.uint8))
        self.lit = False

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


class WindowProjector(Projector):
    """A borderless full-screen window on display ``display`` (pygame/SDL; ``pip install 'fab4d[window]'``).

    Raises
    ------
    ProjectorError
        If pygame is not installed, or the display does not exist.
    """

    def __init__(self, display: int = 0, clock=None, settle_s: float = 0.05):
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # pygame greets on stdout, where results go
        try:
            import pygame
        except ImportError:
            raise ProjectorError("the window projector needs pygame: pip install 'fab4d[window]' (or pygame), "
                                 "or use --projector fb:/dev/fb0 or record:DIR") from None
        self.pygame = pygame
        os.environ.setdefault("SDL_VIDEO_MINIMIZE_ON_FOCUS_LOSS", "0")  # stay up when another window has focus
        self.clock = clock
        self.settle_s = settle_s
        pygame.display.init()
        count = pygame.display.get_num_displays()
        if not 0 <= display < count:
            pygame.display.quit()
            raise ProjectorError(f"display {display} does not exist ({count} display(s): 0..{count - 1})")
        w, h = pygame.display.get_desktop_sizes()[display]
        self.screen = pygame.display.set_mode((w, h), pygame.FULLSCREEN | pygame.NOFRAME, display=display)
        pygame.mouse.set_visible(False)
        self.size = self.screen.get_size()
        self._open = True

    def _present(self, frame):
        pg = self.pygame
        rgb = np.ascontiguousarray(np.repeat(frame[:, :, None], 3, axis=2))
        surface = pg.image.frombuffer(rgb.tobytes(), (frame.shape[1], frame.shape[0]), "RGB")
        self.screen.blit(surface, (0, 0))
        pg.display.flip()
        pg.event.pump()
        if self.clock is not None and self.settle_s:
            self.clock.sleep(self.settle_s)  # a refresh or two: the projector's own latency

    def show(self, frame):
        frame = _check_frame(frame, self.size)
        self._present(frame)
        self.lit = bool(frame.any())

    def black(self):
        if self._open:
            self._present(np.zeros((self.size[1], self.size[0]), np.uint8))
            self.lit = False

    def close(self):
        if self._open:
            self.pygame.display.quit()
            self._open = False


def open_projector(spec: str, *, clock, size=None) -> Projector:
    """Open a projector from its spec and show black on it.

    Parameters
    ----------
    spec : str
        ``record:DIR``, ``fb:/dev/fbN`` (or a bare ``/dev/fbN``), ``window:N`` (display index; ``window`` is 0).
    clock : Clock
        For record time stamps and the window's settle time.
    size : (int, int) or None
        The size the job needs; a record projector adopts it, the others are checked against it.

    Raises
    ------
    ProjectorError
        For an unknown spec, a missing output, or a size mismatch.
    """
    kind, _, arg = spec.partition(":")
    if spec.startswith("/dev/fb"):
        kind, arg = "fb", spec
    if kind == "record" and arg:
        projector = RecordProjector(arg, clock, size)
    elif kind == "fb":
        projector = FramebufferProjector(arg or "/dev/fb0")
    elif kind == "window":
        try:
            display = int(arg or 0)
        except ValueError:
            raise ProjectorError(f"window:N takes a display index, got {arg!r}") from None
        projector = WindowProjector(display, clock=clock)
    else:
        raise ProjectorError(f"unknown projector {spec!r}: use record:DIR, fb:/dev/fbN or window:N")
    if size is not None and projector.size is not None and tuple(projector.size) != tuple(size):
        w, h = projector.size
        projector.close()
        raise ProjectorError(f"projector {spec} is {w}x{h} px but the job's masks are {size[0]}x{size[1]} px "
                             "(set the output to its native mode, or plan the job for this projector)")
    projector.black()
    return projector
