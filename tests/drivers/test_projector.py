"""Projector outputs: record (frames + times), framebuffer (formats, stride, sysfs), window (optional pygame)."""

import json
import os

import numpy as np
import pytest
from PIL import Image

from driver_fakes import FakeClock
from drivers.errors import ProjectorError
from drivers.projector import (FramebufferProjector, RecordProjector, gray_to_pixels, open_projector, read_record)


def frame(w=8, h=4, value=200):
    f = np.zeros((h, w), np.uint8)
    f[1:3, 2:6] = value
    return f


def test_record_writes_frames_with_start_and_end_times(tmp_path):
    clock = FakeClock(0.0)
    p = open_projector(f"record:{tmp_path / 'rec'}", clock=clock, size=(8, 4))
    clock.sleep(1.0)
    p.show(frame())
    clock.sleep(2.5)
    p.black()
    clock.sleep(1.0)
    p.show(frame())
    clock.sleep(0.5)
    p.close()
    rows = read_record(tmp_path / "rec")
    assert [r["kind"] for r in rows] == ["black", "frame", "black", "frame"]
    assert [(r["start_s"], r["end_s"]) for r in rows] == [(0, 1), (1, 3.5), (3.5, 4.5), (4.5, 5.0)]
    assert rows[1]["file"] == rows[3]["file"] and rows[1]["lit_px"] == 8
    saved = np.array(Image.open(tmp_path / "rec" / rows[1]["file"]))
    np.testing.assert_array_equal(saved, frame())
    assert len(json.loads((tmp_path / "rec" / "index.json").read_text())["frames"]) == 4


def test_record_refuses_a_frame_of_the_wrong_size_or_type(tmp_path):
    p = RecordProjector(tmp_path, FakeClock(), size=(8, 4))
    with pytest.raises(ProjectorError, match="9x4 px, the projector is 8x4"):
        p.show(np.zeros((4, 9), np.uint8))
    with pytest.raises(ProjectorError, match="uint8"):
        p.show(np.zeros((4, 8), np.float32))
    with pytest.raises(ProjectorError, match="2-D"):
        p.show(np.zeros((4, 8, 3), np.uint8))


def test_an_all_black_frame_is_recorded_as_black(tmp_path):
    p = RecordProjector(tmp_path, FakeClock())
    p.show(np.zeros((4, 8), np.uint8))
    assert not p.lit and p.entries[-1]["kind"] == "black"


@pytest.mark.parametrize("bpp, gray, pixel", [
    (8, 200, [200]),
    (16, 255, [0xFF, 0xFF]),
    (16, 0, [0, 0]),
    (16, 128, list((((128 >> 3) << 11) | ((128 >> 2) << 5) | (128 >> 3)).to_bytes(2, "little"))),
    (24, 77, [77, 77, 77]),
    (32, 77, [77, 77, 77, 0xFF]),
])
def test_gray_to_pixels(bpp, gray, pixel):
    out = gray_to_pixels(np.full((2, 3), gray, np.uint8), bpp)
    assert out.shape == (2, 3 * len(pixel))
    assert list(out[1, -len(pixel):]) == pixel


def fake_fb(tmp_path, w=6, h=3, bpp=16, stride=None):
    sysfs = tmp_path / "sys" / "fb7"
    sysfs.mkdir(parents=True)
    (sysfs / "virtual_size").write_text(f"{w},{h}\n")
    (sysfs / "bits_per_pixel").write_text(f"{bpp}\n")
    stride = stride or w * bpp // 8
    (sysfs / "stride").write_text(f"{stride}\n")
    dev = tmp_path / "fb7"
    dev.write_bytes(b"\xaa" * (stride * h))
    return dev, sysfs, stride


@pytest.mark.parametrize("bpp", [16, 32])
def test_framebuffer_honours_stride_and_format(tmp_path, bpp):
    w, h = 6, 3
    stride = w * bpp // 8 + 8  # padded rows, as many drivers have
    dev, sysfs, stride = fake_fb(tmp_path, w, h, bpp, stride)
    p = FramebufferProjector(dev, sysfs_dir=sysfs)
    assert p.size == (6, 3)
    p.black()
    assert dev.read_bytes()[: w * bpp // 8] == bytes(gray_to_pixels(np.zeros((1, w), np.uint8), bpp)[0])
    f = np.arange(18, dtype=np.uint8).reshape(3, 6) * 10
    p.show(f)
    data = np.frombuffer(dev.read_bytes(), np.uint8).reshape(h, stride)
    np.testing.assert_array_equal(data[:, : w * bpp // 8], gray_to_pixels(f, bpp))
    assert (data[:, w * bpp // 8:] == 0).all()
    p.close()


def test_framebuffer_errors(tmp_path):
    with pytest.raises(ProjectorError, match="geometry"):
        FramebufferProjector(tmp_path / "fb9", sysfs_dir=tmp_path / "nothing")
    dev, sysfs, _ = fake_fb(tmp_path, bpp=12)
    with pytest.raises(ProjectorError, match="12 bits per pixel"):
        FramebufferProjector(dev, sysfs_dir=sysfs)


def test_open_projector_checks_the_size(tmp_path, monkeypatch):
    dev, sysfs, _ = fake_fb(tmp_path, 6, 3, 16)
    import drivers.projector as proj
    real = proj.FramebufferProjector
    monkeypatch.setattr(proj, "FramebufferProjector", lambda d: real(d, sysfs_dir=sysfs))
    with pytest.raises(ProjectorError, match="6x3 px but the job's masks are 8x4 px"):
        open_projector(f"fb:{dev}", clock=FakeClock(), size=(8, 4))
    p = open_projector(f"fb:{dev}", clock=FakeClock(), size=(6, 3))
    assert set(dev.read_bytes()) == {0}  # black at start
    p.close()


@pytest.mark.parametrize("spec", ["laser:1", "record:", "window:left"])
def test_open_projector_rejects_bad_specs(spec):
    with pytest.raises(ProjectorError):
        open_projector(spec, clock=FakeClock())


def test_window_without_pygame_says_how_to_install(monkeypatch):
    import builtins
    real_import = builtins.__import__

    def no_pygame(name, *a, **kw):
        if name == "pygame":
            raise ImportError("no pygame")
        return real_import(name, *a, **kw)
    monkeypatch.setattr(builtins, "__import__", no_pygame)
    with pytest.raises(ProjectorError, match="needs pygame"):
        open_projector("window:1", clock=FakeClock())


def test_window_with_the_dummy_video_driver(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    clock = FakeClock()
    p = open_projector("window:0", clock=clock)
    w, h = p.size
    f = np.zeros((h, w), np.uint8)
    f[: h // 4, : w // 3] = 255  # top-left block: catches a transposed or mirrored blit
    f[h // 2, :] = 7
    p.show(f)
    assert p.lit and clock.sleeps  # waited for the refresh before returning
    import pygame
    shown = pygame.surfarray.array3d(p.screen)  # (w, h, 3)
    np.testing.assert_array_equal(shown[:, :, 0].T, f)
    np.testing.assert_array_equal(shown[:, :, 1].T, f)
    p.black()
    assert not pygame.surfarray.array3d(p.screen).any()
    p.close()


def test_drivers_do_not_import_pygame_unless_a_window_is_opened():
    import subprocess
    import sys
    code = "import drivers.projector, drivers.runner, drivers.session, sys; print('pygame' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": os.getcwd()})
    assert out.stdout.strip() == "False", out.stderr


def test_opening_a_window_writes_nothing_on_stdout():
    """``fab print`` writes its results on stdout: pygame's greeting at import must not land there."""
    pytest.importorskip("pygame")
    import subprocess
    import sys
    code = ("from drivers.projector import open_projector; from drivers.clock import RealClock; "
            "p = open_projector('window:0', clock=RealClock()); p.close()")
    env = {k: v for k, v in os.environ.items() if k != "PYGAME_HIDE_SUPPORT_PROMPT"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**env, "PYTHONPATH": os.getcwd(), "SDL_VIDEODRIVER": "dummy"})
    assert out.returncode == 0, out.stderr
    assert out.stdout == ""
