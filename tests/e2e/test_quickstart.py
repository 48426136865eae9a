"""The README's quick start, followed from a clean clone of the committed tree, command by command.

Every line of the quick start's sh blocks is run in the clone: ``make demo`` through the Makefile (its install
step stamped as done, ``PY`` set to this interpreter, since the test must not download), ``.venv/bin/fab ARGS`` as
``python -m fab ARGS``. A line of any other kind fails the test, so the README stays something one can follow.
"""

import os
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def quick_start_commands(readme: str) -> list[str]:
    section = readme.split("\n## Quick start\n", 1)[1].split("\n## ", 1)[0]
    lines = []
    for block in re.findall(r"```sh\n(.*?)```", section, re.S):
        for line in block.splitlines():
            line = line.split(" #", 1)[0].strip()
            if line and not line.startswith("#"):
                lines.append(line)
    return lines


def test_readme_quick_start_parses():
    cmds = quick_start_commands((ROOT / "README.md").read_text())
    assert cmds[0] == "make demo"
    assert any(c.startswith(".venv/bin/fab make ") for c in cmds)
    assert "make test" in (ROOT / "README.md").read_text()


@pytest.mark.skipif(shutil.which("git") is None or shutil.which("make") is None, reason="needs git and make")
@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="not a git checkout: nothing to clone")
def test_quick_start_from_a_clean_clone(tmp_path):
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True, timeout=120)
    (clone / ".venv").mkdir()
    (clone / ".venv" / ".installed").touch()  # `make demo`'s install step, done: this interpreter has everything
    env = dict(os.environ, PYTHONPATH=str(clone))
    where = subprocess.run([sys.executable, "-c", "import fab; print(fab.__file__)"], cwd=clone, env=env,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(str(clone)), f"the clone's fab is not the one imported: {where}"
    for cmd in quick_start_commands((clone / "README.md").read_text()):
        if cmd == "make demo":
            argv = ["make", "-s", "demo", f"PY={sys.executable}"]
        elif cmd.startswith(".venv/bin/fab "):
            argv = [sys.executable, "-m", "fab"] + cmd.split()[1:]
        else:
            pytest.fail(f"the quick start has a line this test cannot follow: {cmd!r}")
        p = subprocess.run(argv, cwd=clone, env=env, capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, f"{cmd}\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}"
        if cmd == "make demo":
            assert "outputs:" in p.stdout and "demo-out" in p.stdout
        if cmd.startswith(".venv/bin/fab make "):
            assert "report:" in p.stdout
    assert (clone / "demo-out" / "design" / "report.json").is_file()
    assert (clone / "demo-out" / "job" / "job.yaml").is_file()
    # `make demo` again works too, and keeps the first run's record: each run has a directory of its own
    p = subprocess.run(["make", "-s", "demo", f"PY={sys.executable}"], cwd=clone, env=env, capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, f"second make demo\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}"
    runs = sorted((clone / "demo-out").glob("run-*/journal.jsonl"))
    assert len(runs) == 2
    face = clone / "out" / "face"
    assert (face / "report.html").is_file() and (face / "run" / "journal.jsonl").is_file()
    assert (face / "report.html").read_text().count("<img ") >= 6
    saddle = clone / "out" / "saddle"
    assert (saddle / "report.html").is_file() and (saddle / "inspect" / "inspect.json").is_file()
    assert (saddle / "inspect" / "heatmap.png").is_file()
