"""`fab report`: the page is self-contained, and a person opening it in a browser sees every picture and figure.

The browser test renders the page in headless Chromium twice: a screenshot of the page as written (its CSP
forbids scripts and any fetch), and ``--dump-dom`` of a copy with a small script (and no CSP) that writes, after
load, each image's decoded size and the page's visible text into the DOM.
"""

import json
import re
import subprocess

import numpy as np
import pytest
from PIL import Image

from fab.cli import main
from fab.cmd_report import write_report
from fab.report_html import read_journal_summary
from tests.e2e.conftest import chromium_argv

HEADINGS = ["Input and folded shape", "Error heat map", "Pattern: cuts and hinge angles", "Design figures by stage",
            "Hinges", "Masks", "Predicted as-printed error", "Print run"]

PROBE = """<script>
window.addEventListener('load', () => {
  const out = [];
  for (const im of document.images) out.push([im.alt, im.complete, im.naturalWidth, im.naturalHeight,
                                              im.getBoundingClientRect().width]);
  const pre = document.createElement('pre');
  pre.id = 'probe';
  pre.textContent = JSON.stringify({images: out, text: document.body.innerText});
  document.body.appendChild(pre);
});
</script></body>"""


@pytest.fixture(scope="module")
def page(cube_run, tmp_path_factory):
    d, j, r = cube_run
    out = tmp_path_factory.mktemp("report") / "report.html"
    summary = write_report(d, out, job_dir=j, run_dir=r)
    return out, summary, json.loads((d / "report.json").read_text()), json.loads((j / "report.json").read_text())


def test_page_is_self_contained(page):
    out, summary, _, _ = page
    text = out.read_text()
    # nothing to fetch: every src is a data URI, no script, no link, no url() in the style
    assert re.findall(r'src="(?!data:)', text) == []
    assert "<script" not in text and "<link" not in text and "url(" not in text
    assert "default-src 'none'" in text
    assert len(re.findall(r"<img ", text)) == len(summary["images"]) == 2 + 4  # pair, heat map, 4 masks
    assert "<svg" in text and summary["absent"] == []


def test_journal_summary_of_the_dry_run(cube_run):
    js = read_journal_summary(cube_run[2])
    assert js["outcome"] == "completed" and js["layers_done"] == js["layers_planned"] == 16
    assert js["simulated"] is True and js["unreadable_lines"] == 0


def test_absent_parts_are_said_absent(cube_run, tmp_path, capsys):
    d, _, _ = cube_run
    (tmp_path / "empty-run").mkdir()
    rc = main(["report", str(d), "--run", str(tmp_path / "empty-run"), "-o", str(tmp_path / "r.html"), "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s["absent"]) == {"masks", "predicted", "run"} and s["images"] == ["pair", "heat"]
    text = (tmp_path / "r.html").read_text()
    assert "no job given" in text and "no journal.jsonl in" in text


def test_torn_journal_line_is_counted(cube_run, tmp_path):
    import shutil

    r = tmp_path / "run"
    shutil.copytree(cube_run[2], r)
    lines = (r / "journal.jsonl").read_text().splitlines()
    (r / "journal.jsonl").write_text("\n".join(lines[:20]) + '\n{"event": "layer_be')
    js = read_journal_summary(r)
    assert js["unreadable_lines"] == 1 and js["outcome"].startswith("unfinished")


def test_missing_bundle_is_a_user_error(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nope"), "-o", str(tmp_path / "r.html")]) == 1
    assert "is not a directory" in capsys.readouterr().err


def test_page_in_headless_chromium(page, chromium, tmp_path):
    out, summary, drep, jrep = page
    # 1. what the page shows, as written
    shot = tmp_path / "shot.png"
    argv = chromium_argv(chromium, tmp_path / "profile")
    p = subprocess.run(argv + [f"--screenshot={shot}", "--window-size=1200,5000", out.resolve().as_uri()],
                       capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr[-2000:]
    px = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    colourful = (px.max(axis=2) - px.min(axis=2)) > 60  # the heat map's colours, the pattern's coloured hinges
    assert colourful.mean() > 0.005
    assert (px.sum(axis=2) < 600).mean() > 0.05  # shaded grey renders, masks, text

    # 2. the DOM after load: every image decoded and laid out, the headings and figures in the visible text
    probe = tmp_path / "probe.html"
    probe.write_text(re.sub(r'<meta http-equiv="Content-Security-Policy"[^>]*>', "", out.read_text())
                     .replace("</body>", PROBE))
    p = subprocess.run(argv + ["--virtual-time-budget=10000", "--window-size=1200,900", "--dump-dom",
                               probe.resolve().as_uri()], capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr[-2000:]
    m = re.search(r'<pre id="probe">(.*?)</pre>', p.stdout, re.S)
    assert m, "the probe did not run: " + p.stdout[:500]
    import html as _html

    seen = json.loads(_html.unescape(m.group(1)))
    assert len(seen["images"]) == 6
    for alt, complete, nw, nh, shown_w in seen["images"]:
        assert complete and nw > 100 and nh > 100 and shown_w > 50, (alt, nw, nh, shown_w)
    text = seen["text"]
    for h in HEADINGS:
        assert h in text
    unit = drep["units"]["model_unit_mm"]
    final = drep["metrics"]["final"]
    assert f"{final['hausdorff_max'] * unit:.4g} mm" in text
    assert f"{final['hausdorff_max']:.4g}" in text and f"{drep['metrics']['M1_weak']['hausdorff_max']:.4g}" in text
    assert f"{jrep['predicted']['hausdorff_max_mm']:.4g} mm" in text
    assert "completed" in text and "16 of 16" in text
    assert "first 40 of 56 rows" in text


def test_four_stages_from_report_stages(cube_run, tmp_path):
    """A bundle whose report.json has the paper's four stages shows them, in order, instead of the metrics."""
    import shutil

    d = tmp_path / "design"
    shutil.copytree(cube_run[0], d)
    rep = json.loads((d / "report.json").read_text())
    rep["stages"] = [{"name": n, "hausdorff_mean": 0.01 * (i + 1), "hausdorff_max": 0.1 * (i + 1),
                      "hausdorff_max_rel": 0.001 * (i + 1), "iso_rel_max": 1e-3 / (i + 1)}
                     for i, n in enumerate(["M(1) weak", "M(1) exact", "M(k)", "final"])]
    (d / "report.json").write_text(json.dumps(rep))
    s = write_report(d, tmp_path / "r.html")
    assert s["stages"] == ["M(1) weak", "M(1) exact", "M(k)", "final"]
    text = (tmp_path / "r.html").read_text()
    assert "from report.json stages" in text and "0.4</td>" in text and "0.400 %" in text
