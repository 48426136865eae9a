"""docs/printer-profile.schema.json: made from the profile's schema table, and in agreement with fab's checker.

The committed file must be what the table makes now (else `make schema`); a JSON Schema validator must accept
examples/printer.yaml and refuse what fab refuses: an unknown key at any level, a value out of range, a word an
enum does not allow, a missing required key.
"""

import json
import pathlib

import jsonschema
import pytest
import yaml

from fab.config_keys import Key, SameAs, Section, unit_of
from fab.errors import FabError
from fab.printer_profile import SCHEMA, json_schema_text, profile_from_dict

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE_PRINTER = ROOT / "examples" / "printer.yaml"
SCHEMA_FILE = ROOT / "docs" / "printer-profile.schema.json"


@pytest.fixture(scope="module")
def validator():
    schema = json.loads(SCHEMA_FILE.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def example() -> dict:
    return yaml.safe_load(EXAMPLE_PRINTER.read_text())


def leaves(table=SCHEMA, where=()):
    """Every (key path, Key) of the table."""
    for name, spec in table.items():
        if isinstance(spec, Section):
            yield from leaves(spec.keys, where + (name,))
        else:
            yield where + (name,), spec


def fab_accepts(doc) -> bool:
    try:
        profile_from_dict(doc, "p.yaml")
    except FabError:
        return False
    return True


def test_the_committed_schema_is_the_one_the_table_makes():
    assert SCHEMA_FILE.read_text() == json_schema_text(), "docs/printer-profile.schema.json is stale: run make schema"


def test_the_example_profile_is_valid(validator):
    assert list(validator.iter_errors(example())) == []


@pytest.mark.parametrize("path", [(), ("stack", "body_front"), ("z_stage",)])
def test_an_unknown_key_fails_at_every_level(validator, path):
    doc = example()
    node = doc
    for k in path:
        node = node[k]
    node["expsoure_s"] = 6.0
    errors = list(validator.iter_errors(doc))
    assert [e.validator for e in errors] == ["additionalProperties"]
    assert list(errors[0].absolute_path) == list(path) and "'expsoure_s'" in errors[0].message
    assert not fab_accepts(doc)


def _set(doc, path, value):
    node = doc
    for k in path[:-1]:
        node = node[k]
    if value is _DELETE:
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value


_DELETE = object()


def _outside(spec: Key):
    """Values the key must refuse: below and above its range, a word its enum lacks, the wrong type."""
    if isinstance(spec.type, tuple):
        return ["sideways"]
    if spec.type is bool:
        return ["yes please"]
    if spec.type is str:
        return [12]
    below = [spec.lo - (1 if spec.type is int else spec.lo * 0.5 + 0.01)]
    return below + [spec.hi * 2 + 1]


@pytest.mark.parametrize("path,spec", list(leaves()), ids=lambda x: ".".join(x) if isinstance(x, tuple) else "")
def test_schema_and_checker_refuse_the_same_values(validator, path, spec):
    for bad in _outside(spec):
        doc = example()
        _set(doc, path, bad)
        assert list(validator.iter_errors(doc)), (path, bad)
        assert not fab_accepts(doc), (path, bad)
    doc = example()
    _set(doc, path, _DELETE)
    required = spec.default is None
    assert bool(list(validator.iter_errors(doc))) == required and fab_accepts(doc) != required, path


def test_a_section_of_defaults_may_be_left_out_by_both(validator):
    optional = [name for name, spec in SCHEMA.items() if isinstance(spec, Section) and spec.optional]
    assert set(optional) == {"masks", "light", "serial", "limits", "sl1"}
    doc = example()
    for name in optional:
        del doc[name]
    assert list(validator.iter_errors(doc)) == [] and fab_accepts(doc)
    without_stack = {k: v for k, v in example().items() if k != "stack"}
    assert list(validator.iter_errors(without_stack)) and not fab_accepts(without_stack)


def test_every_number_says_its_unit_and_every_key_what_it_means():
    schema = json.loads(json_schema_text())

    def node(path):
        n = schema
        for k in path:
            n = n["properties"][k]
        return n

    for path, spec in leaves():
        n = node(path)
        assert len(spec.doc) > 8 and n["description"].startswith(spec.doc)
        unit = unit_of(path[-1])
        if spec.type in (int, float) and unit:
            assert f"in {unit}" in n["description"], path
        if isinstance(spec.default, SameAs):
            assert spec.default.key in n["description"] and "default" not in n
    assert node(("stack", "body_front", "exposure_s"))["description"].endswith("; in seconds")
    assert node(("z_stage", "feed_mm_min"))["description"].endswith("; in millimetres per minute")
    assert node(("projector", "width_px"))["minimum"] == 16 and node(("light", "mode"))["enum"] == ["gcode",
                                                                                                    "projector"]


def test_the_example_names_the_schema_for_editors():
    first = EXAMPLE_PRINTER.read_text().splitlines()[0]
    assert first == "# yaml-language-server: $schema=../docs/printer-profile.schema.json"
    assert (EXAMPLE_PRINTER.parent / first.split("=", 1)[1]).resolve() == SCHEMA_FILE.resolve()

