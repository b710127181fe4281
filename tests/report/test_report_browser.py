"""The report in a real browser: headless Chromium loads every image; every claim has a verdict.

Skipped when no Chromium is installed (``apt-get install -y chromium``; .ci/run tries it).
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from flexarm.analysis.claims import VERDICTS

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium installed")

PROBE = """<script>
window.addEventListener("load", () => {
  const imgs = Array.from(document.images);
  const ok = imgs.filter(i => i.complete && i.naturalWidth > 0);
  const rows = Array.from(document.querySelectorAll("tr.claim"));
  const verdicts = rows.map(r => (r.querySelector("td.verdict") || {}).textContent || "");
  const b = document.body;
  b.dataset.images = imgs.length;
  b.dataset.imagesLoaded = ok.length;
  b.dataset.claims = rows.length;
  b.dataset.verdicts = verdicts.map(v => v.trim()).join("|");
  b.dataset.probe = "done";
});
</script>"""


def _chromium(*args, timeout=120):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-dev-shm-usage", "--hide-scrollbars", *args],
                          capture_output=True, text=True, timeout=timeout)


def test_every_image_loads_and_every_claim_has_a_verdict(quick_report, tmp_path):
    out, proc = quick_report
    assert proc.returncode == 0, proc.stderr
    html = (out / "report.html").read_text()
    probed = tmp_path / "probed.html"
    probed.write_text(html.replace("</body>", PROBE + "</body>"))
    dom = _chromium("--virtual-time-budget=10000", "--dump-dom", probed.as_uri()).stdout
    body = re.search(r"<body([^>]*)>", dom)
    assert body, dom[:500]
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body.group(1)))
    assert attrs.get("probe") == "done", attrs
    assert int(attrs["images"]) >= 8
    assert attrs["images-loaded"] == attrs["images"], attrs
    verdicts = attrs["verdicts"].split("|")
    assert int(attrs["claims"]) == len(verdicts) >= 20
    assert set(verdicts) <= set(VERDICTS), verdicts


def test_screenshot_renders(quick_report, tmp_path):
    out, _ = quick_report
    shot = tmp_path / "report.png"
    _chromium("--window-size=1200,3000", f"--screenshot={shot}", (out / "report.html").as_uri())
    assert shot.is_file() and shot.stat().st_size > 50_000  # a page with figures, not blank
