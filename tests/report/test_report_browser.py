"""The HTML report laid out by a real browser (headless Chromium) at 1280 px: nothing overflows, no word breaks.

The report itself has no scripts; the test renders a copy with a small measuring script appended (every
``<details>`` opened first, so the collapsed tables are measured too) and reads the script's findings from
Chromium's ``--dump-dom`` output. Skips when no Chromium is installed (Debian: ``apt-get install chromium``;
``.ci/run`` installs it).
"""
from __future__ import annotations

import html as html_lib
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from mot_bench.run import RunRequest, execute_run
from mot_bench.report import build_report

WIDTH = 1280
BROWSER = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
pytestmark = pytest.mark.skipif(BROWSER is None, reason="no Chromium on PATH (apt-get install chromium)")

MEASURE = """
<script>
document.querySelectorAll('details').forEach(d => { d.open = true; });
const out = {width: window.innerWidth, page: document.documentElement.scrollWidth, tables: 0, overflow: [], broken: []};
document.querySelectorAll('.table-wrap').forEach(w => {
  out.tables += 1;
  if (w.scrollWidth > w.clientWidth + 1) {
    out.overflow.push({head: w.querySelector('thead').innerText.replace(/\\s+/g, ' ').slice(0, 90),
                       scroll: w.scrollWidth, client: w.clientWidth});
  }
});
const walker = document.createTreeWalker(document.querySelector('main'), NodeFilter.SHOW_TEXT);
for (let node = walker.nextNode(); node; node = walker.nextNode()) {
  const words = /[^\\s\\/,]+/g;  // a word may wrap after '/', ',' or a space, never inside
  for (let m = words.exec(node.data); m; m = words.exec(node.data)) {
    const range = document.createRange();
    range.setStart(node, m.index);
    range.setEnd(node, m.index + m[0].length);
    const lines = new Set([...range.getClientRects()].filter(r => r.width > 0).map(r => Math.round(r.top)));
    if (lines.size > 1) out.broken.push(m[0]);
  }
}
const pre = document.createElement('pre');
pre.id = 'layout-check';
pre.textContent = JSON.stringify(out);
document.body.appendChild(pre);
</script>
"""


def measure(page: Path, tmp: Path) -> dict:
    """Render ``page`` (a copy with the measuring script) in headless Chromium at WIDTH px; the script's result."""
    probe = tmp / "probe.html"
    probe.write_text(page.read_text(encoding="utf-8").replace("</body>", MEASURE + "</body>"), encoding="utf-8")
    done = subprocess.run(
        [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
         f"--user-data-dir={tmp / 'profile'}", f"--window-size={WIDTH},1000", "--virtual-time-budget=10000",
         "--dump-dom", probe.as_uri()],
        capture_output=True, text=True, timeout=180)
    found = re.search(r'<pre id="layout-check">(.*?)</pre>', done.stdout, re.S)
    assert found, f"Chromium printed no layout result (exit {done.returncode}): {done.stderr[-800:]}"
    return json.loads(html_lib.unescape(found.group(1)))


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory, cache) -> Path:
    """Three real runs, as in the README: all folds for two trackers, fold 0 for a third (a banner, no ranking)."""
    root = tmp_path_factory.mktemp("browser")
    for tracker, fold in (("iou", "all"), ("sort", 0), ("bytetrack", "all")):
        execute_run(RunRequest(tracker=tracker, dataset="synthetic:tiny", fold=fold, output=str(root / tracker)),
                    progress=False)
    return build_report([root / "iou", root / "sort", root / "bytetrack"], out=root / "report", gif=False).path


def test_report_fits_1280_px_without_broken_words(report: Path, tmp_path: Path) -> None:
    found = measure(report, tmp_path)
    assert found["width"] == WIDTH
    assert found["page"] <= WIDTH, f"the page is {found['page']} px wide"
    assert found["overflow"] == [], f"tables wider than the page: {found['overflow']}"
    assert found["broken"] == [], f"words broken across lines: {found['broken'][:10]}"
    assert found["tables"] >= 6  # runs, parameters, ratios, counts, per fold, per sequence: all measured


def test_the_check_sees_an_overflowing_table(report: Path, tmp_path: Path) -> None:
    """The measurement is real: a table made too wide for the page is reported (so a pass above means something)."""
    wide = tmp_path / "wide.html"
    cells = "".join(f"<th>metric number {k}</th>" for k in range(30))
    wide.write_text(report.read_text(encoding="utf-8").replace(
        "<h2>Runs</h2>", f'<h2>Runs</h2><div class="table-wrap"><table><thead><tr>{cells}</tr></thead></table></div>'),
        encoding="utf-8")
    found = measure(wide, tmp_path)
    assert any(o["head"].startswith("metric number 0") and o["scroll"] > 2 * WIDTH for o in found["overflow"]), found
