"""The .sl1 archives as UVtools, Prusa's firmware (slafw) and PrusaSlicer read them (tests/fab/sl1_readers.py),
field by field against the job; the job name and printer model rules; the Z offset the format cannot carry."""

import json

import numpy as np
import pytest
import yaml
from PIL import Image

from fab.cli import main
from sl1_readers import ReaderError, prusaslicer_import, slafw_read, uvtools_read
from synth import make_bundle, strip, strip_angles


@pytest.fixture
def bundle(tmp_path):
    P, F = strip(4, 10.0)
    make_bundle(tmp_path / "design", P, F, strip_angles(P), unit_mm=0.5)
    return tmp_path / "design"


def plan(bundle, printer, out, *extra):
    return main(["-q", "plan", str(bundle), "--printer", str(printer), "-o", str(out), *extra])


@pytest.fixture
def job(bundle, small_printer, tmp_path):
    out = tmp_path / "job"
    assert plan(bundle, small_printer[0], out) == 0
    return out


def side_layers(job, side):
    doc = yaml.safe_load((job / "job.yaml").read_text())
    return [lay for lay in doc["layers"] if lay["side"] == side]


def sl1_profile(small_printer, tmp_path, **sl1):
    """The small profile at the Prusa SL1's display: 1440 x 2560 px at 47.25 um, portrait."""
    d = small_printer[1]
    d["projector"].update(width_px=1440, height_px=2560, pitch_x_um=47.25, pitch_y_um=47.25, orientation="portrait")
    d["build_area"].update(width_mm=68.04, height_mm=120.96)
    d["sl1"] = {**d.get("sl1", {}), **sl1}
    p = tmp_path / "sl1.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


@pytest.mark.parametrize("side", ["front", "back"])
def test_uvtools_reads_the_jobs_exposures_heights_and_display(job, side):
    layers = side_layers(job, side)
    r = uvtools_read(job / f"{side}.sl1")
    # the job's first slice takes its first exposure (12 s), every later one 6 s: so does UVtools
    assert r["exposures_s"] == [lay["exposure_s"] for lay in layers]
    assert r["exposures_s"][0] == 12.0 and set(r["exposures_s"][1:]) == {6.0}
    assert r["heights_mm"] == [0.05] * len(layers)
    for img, lay in zip(r["layers"], layers):
        np.testing.assert_array_equal(img, np.asarray(Image.open(job / lay["mask"])))
    assert r["resolution"] == (1920, 1080) and r["layers"][0].shape == (1080, 1920)
    assert r["display_mm"] == pytest.approx((96.0, 54.0)) and r["mirror"] == (0, 0)
    # both readers of layerHeight agree (prusaslicer.ini's layer_height sets UVtools' LayerHeight too)
    assert r["configs"]["Print"]["LayerHeight"] == r["configs"]["OutputConfig"]["LayerHeight"]
    assert r["configs"]["Material"]["InitialLayerHeight"] == 0.05 and r["configs"]["Print"]["FadedLayers"] == 1
    # nothing UVtools reads is left unread but the firmware's own first-layer height
    assert r["missing_keys"] == {"layerHeightFirst"}


def test_slafw_parses_config_ini_and_an_sl1_refuses_a_4k_archive(job):
    for side in ("front", "back"):
        with pytest.raises(ReaderError, match="Wrong printer model 'mip-sl-4k', expected 'SL1'"):
            slafw_read(job / f"{side}.sl1", "SL1")
        # read as a printer of the profile's name, every key parses with its type and no line is ignored
        r = slafw_read(job / f"{side}.sl1", "mip-sl-4k")
        layers = side_layers(job, side)
        assert r["ignored_lines"] == [] and r["names"] == [f"design_{side}{i:05d}.png" for i in range(len(layers))]
        assert r["exposures_s"] == [lay["exposure_s"] for lay in layers]
        assert r["config"]["numFade"] == 2  # our 1, raised to the firmware's minimum: the same exposures
        assert set(r["modes"]) == {"L"} and r["created"] is not None


def test_slafw_prints_an_sl1_sized_job_with_the_jobs_exposures(bundle, small_printer, tmp_path):
    out = tmp_path / "job"
    assert plan(bundle, sl1_profile(small_printer, tmp_path), out) == 0
    for side in ("front", "back"):
        layers = side_layers(out, side)
        r = slafw_read(out / f"{side}.sl1", "SL1")
        assert r["config"]["printerModel"] == "SL1"
        assert r["exposures_s"] == [lay["exposure_s"] for lay in layers]
        assert r["heights_mm"] == [0.05] * len(layers)
        u = uvtools_read(out / f"{side}.sl1")
        assert u["exposures_s"] == r["exposures_s"]
        # portrait, the PrusaSlicer way: x along the long side, the images stored 1440 wide
        assert u["resolution"] == (2560, 1440) and u["layers"][0].shape == (2560, 1440)


def test_prusaslicer_imports_every_slice_at_the_jobs_heights(job):
    for side in ("front", "back"):
        layers = side_layers(job, side)
        r = prusaslicer_import(job / f"{side}.sl1")
        assert len(r["slices"]) == len(layers)
        for img, lay in zip(r["slices"], layers):
            np.testing.assert_array_equal(img, np.asarray(Image.open(job / lay["mask"])))
        assert sum(r["heights_mm"]) == pytest.approx(len(layers) * 0.05)
        assert r["profile"]["printer_technology"] == "SLA" and r["profile"]["printer_model"] == "mip-sl-4k"
        assert r["pixel_mm"][0] == pytest.approx(96.0 / 1919)  # its (n - 1) rule: within 1/1919 of our 50 um
        assert r["profile"]["faded_layers"] == 1 and r["profile"]["initial_exposure_time"] == 12.0


def test_readers_refuse_what_they_should(tmp_path):
    """The readers are not pushovers: an archive missing prusaslicer.ini, or with a repeated key, fails them."""
    import zipfile

    p = tmp_path / "bad.sl1"
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("config.ini", "jobDir = x\nexpTime = 6\nexpTime = 7\nnumFast = 1\n")
        z.writestr("x00000.png", b"")
    with pytest.raises(ReaderError, match="prusaslicer.ini is missing"):
        uvtools_read(p)
    with pytest.raises(ReaderError, match="Failed to decode"):
        slafw_read(p, "SL1")
    with pytest.raises(ReaderError, match="duplicate key name"):
        prusaslicer_import(p)


def test_numfade_zero_loses_the_first_exposure_in_uvtools(job, tmp_path):
    """What the archive used to say (numFade = 0): UVtools then cures layer 0 for 6 s, not the job's 12 s."""
    import zipfile

    src, dst = job / "front.sl1", tmp_path / "zero.sl1"
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w") as zo:
        for e in zi.infolist():
            data = zi.read(e)
            if e.filename == "config.ini":
                data = data.decode().replace("numFade = 1\n", "numFade = 0\n").encode()
            zo.writestr(e, data)
    assert uvtools_read(src)["exposures_s"][0] == 12.0
    assert uvtools_read(dst)["exposures_s"][0] == 6.0


def test_z_offset_is_said_in_the_report_and_on_stderr(bundle, small_printer, tmp_path, capsys):
    out = tmp_path / "job"
    assert main(["plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    warns = json.loads((out / "report.json").read_text())["sl1"]["warnings"]
    offsets = [w for w in warns if "no Z offset" in w]
    # front: the film (300 um) under the first slice; back: the film and the front's 400 um of resin
    assert len(offsets) == 2
    assert "Z 350 um" in offsets[0] and "Z zero 300 um above" in offsets[0]
    assert "Z 750 um" in offsets[1] and "Z zero 700 um above" in offsets[1]
    for w in offsets:
        assert w in err


@pytest.mark.parametrize("name, why", [("a/b", "path separator"), ("a\\b", "path separator"),
                                       ("a\nb", "line break"), ("a=b", "'='"), ('a"b', "double quote"),
                                       (" ab", "white space"), ("my_thumbnail", "thumbnail"), ("", "empty")])
def test_job_names_the_readers_cannot_map_back_are_refused(bundle, small_printer, tmp_path, capsys, name, why):
    out = tmp_path / "job"
    assert main(["plan", str(bundle), "--printer", str(small_printer[0]), "-o", str(out), "--name", name]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fab plan: error: --name") and why in err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".job")]


def test_a_design_dir_name_that_cannot_name_the_job_asks_for_name(small_printer, tmp_path, capsys):
    P, F = strip(4, 10.0)
    make_bundle(tmp_path / "x=1", P, F, strip_angles(P), unit_mm=0.5)
    assert plan(tmp_path / "x=1", small_printer[0], tmp_path / "job") == 1
    err = capsys.readouterr().err
    assert "design directory's name 'x=1'" in err and "--name" in err
    assert plan(tmp_path / "x=1", small_printer[0], tmp_path / "job", "--name", "x1") == 0
    assert uvtools_read(tmp_path / "job" / "front.sl1")["configs"]["OutputConfig"]["JobDir"] == "x1_front"


def test_printer_model_sl1_is_claimed_only_for_the_sl1s_display(bundle, small_printer, tmp_path, capsys):
    d = small_printer[1]
    d["sl1"] = {"printer_model": "SL1"}
    p = tmp_path / "claims.yaml"
    p.write_text(yaml.safe_dump(d))
    assert plan(bundle, p, tmp_path / "job") == 1
    err = capsys.readouterr().err
    assert "sl1.printer_model SL1" in err and "1440 x 2560" in err and "1920 x 1080" in err
    assert not (tmp_path / "job").exists()
    # a name of the lab's own is written as given
    d["sl1"] = {"printer_model": "lab-dlp-2"}
    p.write_text(yaml.safe_dump(d))
    assert plan(bundle, p, tmp_path / "job") == 0
    assert uvtools_read(tmp_path / "job" / "front.sl1")["configs"]["OutputConfig"]["PrinterModel"] == "lab-dlp-2"


def test_numfade_counts_the_leading_first_exposure_layers():
    from fab.sl1 import first_exposure_layers

    assert first_exposure_layers([12, 6, 6, 6]) == 1
    assert first_exposure_layers([12, 12, 6, 6]) == 2
    assert first_exposure_layers([6, 6, 6]) == 1       # no first exposure of its own: layer 0 alone
    assert first_exposure_layers([12]) == 1
