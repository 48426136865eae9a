"""No module of the five packages is longer than 400 lines unless its docstring says why (a paragraph that begins
"Over 400 lines:"), so a long module is a choice someone wrote down, not an accident."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("design", "calibration", "fab", "drivers", "sim")
LIMIT = 400
REASON = "Over 400 lines:"

# modules allowed past the limit without a reason in their docstring, each with why
ALLOWED: dict[str, str] = {}

MODULES = sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


def says_why(path: pathlib.Path) -> bool:
    """Whether the module's docstring has a paragraph that begins "Over 400 lines:"."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    return any(paragraph.strip().startswith(REASON) for paragraph in doc.split("\n\n"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_long_module_says_why(path):
    name = path.relative_to(ROOT).as_posix()
    lines = path.read_text().count("\n")
    if lines <= LIMIT or name in ALLOWED:
        return
    assert says_why(path), f"{name} has {lines} lines and its docstring says not why"


def test_the_allowed_modules_exist_and_are_long():
    # an entry that no longer applies (the module split, or gone) is removed, not kept
    for name in ALLOWED:
        path = ROOT / name
        assert path.is_file(), name
        assert path.read_text().count("\n") > LIMIT, f"{name} is within {LIMIT} lines now: drop it from ALLOWED"


def test_the_reason_is_a_paragraph_of_its_own(tmp_path):
    long_doc = tmp_path / "a.py"
    long_doc.write_text('"""Does a thing.\n\nOver 400 lines: one state machine, kept whole.\n"""\n')
    mention = tmp_path / "b.py"
    mention.write_text('"""Does a thing; see the note "Over 400 lines:" elsewhere."""\n')
    assert says_why(long_doc) and not says_why(mention)
