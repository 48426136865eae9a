"""The job loader checks everything before the first byte: keys, types, Z travel, masks (hash, size, format)."""

import hashlib

import numpy as np
import pytest
from PIL import Image

from drivers.errors import JobError
from drivers.job import load_job
from driver_jobs import edit_job, make_job


def test_a_good_job_loads(tmp_path):
    job = load_job(make_job(tmp_path / "j", layers=3))
    assert len(job.layers) == 3
    assert job.layers[0].home_before and job.layers[0].operator_step
    assert [layer.z_um for layer in job.layers] == [50, 100, 150]
    assert job.projector.width_px == 32 and job.light.mode == "gcode"
    assert job.total_exposure_s == 6.0
    assert len(job.sha256) == 64
    mask = job.load_mask(job.layers[1])
    assert mask.dtype == np.uint8 and mask.shape == (16, 32) and not mask.flags.writeable


def expect_problem(path, *fragments):
    with pytest.raises(JobError) as e:
        load_job(path)
    for fragment in fragments:
        assert fragment in str(e.value), str(e.value)
    return str(e.value)


def test_unknown_key_says_did_you_mean(tmp_path):
    d = make_job(tmp_path / "j")
    edit_job(d, lambda doc: doc["layers"][1].update(expsoure_s=doc["layers"][1].pop("exposure_s")))
    expect_problem(d, "layers[1].expsoure_s", "unknown key 'expsoure_s'", "did you mean 'exposure_s'?",
                   "layers[1].exposure_s: missing")


def test_unknown_top_level_key(tmp_path):
    d = make_job(tmp_path / "j")
    edit_job(d, lambda doc: doc.update(projektor={}))
    expect_problem(d, "unknown key 'projektor'", "did you mean 'projector'?")


def test_every_problem_is_reported_at_once(tmp_path):
    d = make_job(tmp_path / "j", layers=3)

    def break_it(doc):
        doc["layers"][0]["z_um"] = 200000
        doc["layers"][1]["exposure_s"] = 500.0
        doc["layers"][2]["z_um"] = 1.5
        doc["z_stage"]["feed_mm_min"] = -1
    edit_job(d, break_it)
    msg = expect_problem(d, "4 problems", "layers[0].z_um: 200000 um is outside the Z travel 0..150000 um",
                         "layers[1].exposure_s: 500.0 s exceeds limits.max_exposure_s",
                         "layers[2].z_um: must be an integer", "z_stage.feed_mm_min: must be within 0.1..10000 mm/min")
    assert msg.count("\n") == 4


@pytest.mark.parametrize("edit, fragment", [
    (lambda doc: doc.update(schema_version=2), "schema_version"),
    (lambda doc: doc["layers"][1].update(index=5), "layers[1].index: must be 1"),
    (lambda doc: doc["layers"][0].update(home_before=False), "first layer must home"),
    (lambda doc: doc["layers"][1].update(side="top"), "must be one of front, back"),
    (lambda doc: doc["layers"][1].update(kind="hinge"), "must be one of body, constraining"),
    (lambda doc: doc["layers"][1].update(mask="../escape.png"), "relative path inside the job directory"),
    (lambda doc: doc["layers"][1].update(mask_sha256="abc"), "64 hex digits"),
    (lambda doc: doc["layers"][1].update(exposure_s=0), "must be > 0"),
    (lambda doc: doc["layers"][1].update(home_before="yes"), "true or false"),
    (lambda doc: doc["projector"].update(width_px=True), "must be an integer"),
    (lambda doc: doc["light"].pop("off_gcode"), "light.off_gcode: missing"),
    (lambda doc: doc["light"].update(mode="laser"), "must be one of gcode, projector"),
    (lambda doc: doc["z_stage"].update(min_um=200000), "must be below max_um"),
    (lambda doc: doc.update(layers=[]), "non-empty list"),
    (lambda doc: doc.update(hinges={}), "hinges: must be a list"),
])
def test_bad_values(tmp_path, edit, fragment):
    d = make_job(tmp_path / "j", layers=3)
    edit_job(d, edit)
    expect_problem(d, fragment)


def test_missing_mask(tmp_path):
    d = make_job(tmp_path / "j", layers=3)
    (d / "masks/0001.png").unlink()
    expect_problem(d, "layers[1].mask", "mask file not found")


def test_mask_hash_mismatch(tmp_path):
    d = make_job(tmp_path / "j", layers=3)
    Image.new("L", (32, 16), 255).save(d / "masks/0002.png")
    expect_problem(d, "layers[2].mask", "sha256 mismatch")


def _replace_mask(d, index, img):
    path = d / f"masks/{index:04d}.png"
    img.save(path)
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    edit_job(d, lambda doc: doc["layers"][index].update(mask_sha256=sha))


@pytest.mark.parametrize("img, fragment", [
    (Image.new("L", (33, 16)), "is 33x16 px, the projector is 32x16 px"),
    (Image.new("RGB", (32, 16)), "8-bit grayscale"),
    (Image.new("I;16", (32, 16)), "8-bit grayscale"),
    (Image.new("LA", (32, 16)), "8-bit grayscale"),
    (Image.new("1", (32, 16)), "8-bit grayscale"),
])
def test_mask_must_be_the_projector_size_and_8_bit_gray(tmp_path, img, fragment):
    d = make_job(tmp_path / "j", layers=2)
    _replace_mask(d, 1, img)
    expect_problem(d, "layers[1].mask", fragment)


def test_mask_must_be_a_png(tmp_path):
    d = make_job(tmp_path / "j", layers=2)
    path = d / "masks/0001.png"
    Image.new("L", (32, 16)).save(path, format="BMP")
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    edit_job(d, lambda doc: doc["layers"][1].update(mask_sha256=sha))
    expect_problem(d, "must be a PNG")


def test_a_mask_changed_after_checking_is_caught_when_loaded(tmp_path):
    d = make_job(tmp_path / "j", layers=2)
    job = load_job(d)
    Image.new("L", (32, 16), 255).save(d / "masks/0001.png")
    with pytest.raises(JobError, match="sha256 mismatch"):
        job.load_mask(job.layers[1])


def test_no_job_file(tmp_path):
    expect_problem(tmp_path, "job.yaml: no such file")


def test_not_yaml(tmp_path):
    (tmp_path / "job.yaml").write_text("layers: [\n")
    expect_problem(tmp_path, "not valid YAML")


def test_job_error_exit_code():
    assert JobError.exit_code == 1 and issubclass(JobError, ValueError)
