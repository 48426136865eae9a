"""Small job fixtures written per docs/job-format.md: masks drawn with PIL, job.yaml with their hashes."""

from __future__ import annotations

import hashlib
import pathlib

import yaml
from PIL import Image, ImageDraw


def write_mask(path: pathlib.Path, size, seed: int, mode="L") -> str:
    w, h = size
    img = Image.new(mode, (w, h), 0)
    d = ImageDraw.Draw(img)
    x = (seed * 7) % max(1, w - 4)
    d.rectangle([x, 1, min(w - 1, x + 3 + seed % 5), h - 2], fill=255 if mode == "L" else (255,) * len(mode))
    path.parent.mkdir(parents=True, exist_ok=True)
    img.save(path)
    return hashlib.sha256(path.read_bytes()).hexdigest()


def make_job(directory, *, layers=4, size=(32, 16), exposure_s=2.0, layer_um=50, light_mode="gcode",
             flip_at=None, max_exposure_s=120.0, feed_mm_min=60.0, max_um=150000, name="test_job",
             exposures=None, **overrides) -> pathlib.Path:
    """Write a job directory; ``flip_at`` is the index of a layer after an operator's film flip (homes again)."""
    directory = pathlib.Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    entries = []
    z = 0
    for i in range(layers):
        back = flip_at is not None and i >= flip_at
        z += layer_um  # after the flip the film rests on the layers printed before it: Z goes on rising
        mask = f"masks/{i:04d}.png"
        sha = write_mask(directory / mask, size, i)
        step = None
        if i == 0:
            step = "Place the film on the build plate, front side down."
        elif flip_at is not None and i == flip_at:
            step = "Flip the film: back side down."
        entries.append({
            "index": i, "name": f"layer_{i:03d}", "side": "back" if back else "front",
            "kind": "body" if i % 3 else "constraining", "z_um": z,
            "exposure_s": float(exposures[i] if exposures else exposure_s), "mask": mask, "mask_sha256": sha,
            "home_before": i == 0 or (flip_at is not None and i == flip_at), "operator_step": step})
    doc = {
        "schema_version": 1, "name": name, "created_utc": "2026-12-14T04:00:00Z", "software_version": "0.1.0",
        "projector": {"width_px": size[0], "height_px": size[1], "pitch_x_um": 50.0, "pitch_y_um": 50.0,
                      "mirror_x": False, "mirror_y": False},
        "z_stage": {"min_um": 0, "max_um": max_um, "feed_mm_min": feed_mm_min, "home_gcode": "G28 Z"},
        "light": ({"mode": "gcode", "on_gcode": "M106 S255", "off_gcode": "M107"} if light_mode == "gcode"
                  else {"mode": "projector"}),
        "serial": {"baud": 115200},
        "limits": {"max_exposure_s": max_exposure_s},
        "layers": entries,
        "hinges": [{"id": 0, "v0": 3, "v1": 7, "angle_rad": 0.61, "width_mm": 1.45, "realized_width_mm": 1.45,
                    "realized_angle_rad": 0.61, "fold": "valley"}],
    }
    for key, value in overrides.items():
        doc[key] = value
    (directory / "job.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return directory


def edit_job(directory, fn):
    path = pathlib.Path(directory) / "job.yaml"
    doc = yaml.safe_load(path.read_text())
    fn(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
