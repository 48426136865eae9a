import pytest
import yaml

from conftest import EXAMPLE_PRINTER
from fab.errors import FabError
from fab.printer_profile import load_profile, profile_from_dict


def test_example_profile_loads_with_the_five_layer_stack():
    p = load_profile(EXAMPLE_PRINTER)
    assert (p.width_px, p.height_px) == (3840, 2160)
    assert [lay.name for lay in p.layers] == ["body_front", "constraining_front", "body_back", "constraining_back"]
    assert p.film_thickness_um == 300
    assert p.layer("body_front").n_slices == 6
    assert p.layer("constraining_back").exposure_first_s == p.layer("constraining_back").exposure_s


def _example():
    return yaml.safe_load(EXAMPLE_PRINTER.read_text())


def test_unknown_key_names_file_and_key_with_did_you_mean():
    d = _example()
    d["stack"]["body_front"]["expsoure_s"] = d["stack"]["body_front"].pop("exposure_s")
    with pytest.raises(FabError) as e:
        profile_from_dict(d, "my.yaml")
    msg = str(e.value)
    assert "'expsoure_s'" in msg and "my.yaml" in msg and "stack.body_front" in msg and "did you mean 'exposure_s'" in msg
    assert FabError.exit_code == 1


@pytest.mark.parametrize("path,value,needle", [
    (("projector", "pitch_x_um"), 0.0, "out of range"),
    (("projector", "width_px"), 12.5, "integer"),
    (("projector", "orientation"), "sideways", "one of"),
    (("stack", "body_front", "exposure_s"), 500.0, "max_exposure_s"),
    (("stack", "body_front", "slice_um"), 400, "exceeds its thickness"),
    (("flip_axis",), "diagonal", "one of"),
])
def test_range_and_type_checks(path, value, needle):
    d = _example()
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    with pytest.raises(FabError, match=needle):
        profile_from_dict(d, "p.yaml")


def test_missing_required_key():
    d = _example()
    del d["projector"]["pitch_y_um"]
    with pytest.raises(FabError, match="missing key 'projector.pitch_y_um'"):
        profile_from_dict(d, "p.yaml")


def test_bad_yaml_is_a_user_error(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("projector: [unclosed\n")
    with pytest.raises(FabError, match="not valid YAML"):
        load_profile(f)
