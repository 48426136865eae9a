"""No module of the packages listed here is longer than 400 lines unless its docstring says why (a paragraph that
begins "Over 400 lines:"). The other packages join the list once their long modules are split."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("drivers", "sim")
LIMIT = 400

MODULES = sorted(p for package in PACKAGES for p in (ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_a_long_module_says_why(path):
    lines = path.read_text().count("\n")
    if lines <= LIMIT:
        return
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    assert "Over 400 lines:" in doc, f"{path.relative_to(ROOT)} has {lines} lines and its docstring says not why"
