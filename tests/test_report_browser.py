"""Every committed report and the catalogue, opened in headless Chromium at 1400 px as a reader would: no
horizontal overflow, no broken image, no table or grid of figures wider than the window (a scroll box counts by
its content), no text running out of its box. Skipped with a reason where no Chromium is installed (Debian: ``apt-get install chromium``),
except under PEAR_REQUIRE_EXTRAS=1 (CI), where a missing browser is a failure."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPORTS = Path(__file__).resolve().parent.parent / "results" / "reports"
PAGES = sorted([REPORTS / "index.html", *REPORTS.glob("*/index.html")]) if REPORTS.is_dir() else []
WIDTH = 1400

# Runs at the page's load event and appends what it measured as JSON: the page has no script of its own.
_PROBE = """<script>
window.addEventListener("load", () => {
  const width = document.documentElement.clientWidth;
  const hidden = (el) => el.closest("details:not([open])") !== null;
  const what = (el) => el.tagName.toLowerCase() + (el.className ? "." + el.className : "")
    + " near " + JSON.stringify((el.closest("[id]") || {}).id || "");
  const out = {width: width, scroll: document.documentElement.scrollWidth, broken: [], wide: []};
  for (const img of document.images) {
    if (!img.complete || img.naturalWidth === 0) out.broken.push(img.getAttribute("src"));
  }
  // every element past the window's edge that holds no other such element (the one to fix), and every scroll
  // box whose content is wider than the box (a grid that does not fit, even if it scrolls)
  const past = (el) => { const box = el.getBoundingClientRect(); return box.right > width + 1 || box.left < -1; };
  for (const el of document.querySelectorAll("body *")) {
    if (hidden(el) || el.id === "pear-probe") continue;
    if (past(el) && ![...el.children].some(past)) out.wide.push(what(el) + ": right edge at " + Math.round(el.getBoundingClientRect().right) + " px");
    if (el.classList.contains("scroll") && el.scrollWidth > el.clientWidth + 1)
      out.wide.push(what(el) + ": content " + el.scrollWidth + " px in " + el.clientWidth);
  }
  // and text that runs out of its box (a word too long to wrap), past the window or over its neighbour
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node; (node = walker.nextNode());) {
    if (hidden(node.parentElement) || !node.textContent.trim()) continue;
    let block = node.parentElement;
    while (getComputedStyle(block).display.startsWith("inline") && block.parentElement) block = block.parentElement;
    const range = document.createRange();
    range.selectNodeContents(node);
    const text = range.getBoundingClientRect(), box = block.getBoundingClientRect();
    if (text.right > Math.min(width, box.right) + 1)
      out.wide.push(what(block) + ": text to " + Math.round(text.right) + " px, its box to " + Math.round(box.right)
                    + ": " + node.textContent.trim().slice(0, 60));
  }
  const pre = document.createElement("pre");
  pre.id = "pear-probe";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def _browser() -> str | None:
    return next((path for name in ("chromium", "chromium-browser", "google-chrome")
                 if (path := shutil.which(name))), None)


def _require_browser() -> str:
    browser = _browser()
    if browser is None:
        if os.environ.get("PEAR_REQUIRE_EXTRAS") == "1":
            pytest.fail("headless Chromium is required (PEAR_REQUIRE_EXTRAS=1): apt-get install chromium")
        pytest.skip("no headless Chromium to open the reports in: apt-get install chromium (Debian)")
    return browser


def measure(page: Path, tmp_path: Path) -> dict:
    """What the probe measured on ``page`` at WIDTH px: a copy with the probe and a <base> at the page's folder
    (its images resolve there), loaded by Chromium, its DOM dumped after the load event."""
    html = page.read_text()
    probed = html.replace("<head>", f'<head><base href="{page.parent.as_uri()}/">', 1).replace("</body>", _PROBE + "</body>")
    copy = tmp_path / f"{page.parent.name}.html"
    copy.write_text(probed)
    proc = subprocess.run([_require_browser(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           f"--window-size={WIDTH},2000", "--virtual-time-budget=20000", "--allow-file-access-from-files",
                           f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", copy.as_uri()],
                          capture_output=True, text=True, timeout=180)
    found = re.search(r'<pre id="pear-probe">(.*?)</pre>', proc.stdout, re.S)
    assert found, f"{page}: Chromium ran no probe (exit {proc.returncode}): {proc.stderr[-500:]}"
    return json.loads(found[1].replace("&quot;", '"').replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">"))


@pytest.mark.skipif(not PAGES, reason="no committed reports (results/reports/) in this checkout")
@pytest.mark.parametrize("page", PAGES, ids=[p.parent.name if p.parent != REPORTS else "catalogue" for p in PAGES])
def test_a_committed_page_fits_1400_px_and_every_image_loads(page, tmp_path):
    _require_browser()
    seen = measure(page, tmp_path)
    assert seen["width"] <= WIDTH and seen["scroll"] <= seen["width"], f"{page}: {seen['scroll']} px wide at {seen['width']}"
    assert not seen["broken"], f"{page}: broken images {seen['broken']}"
    assert not seen["wide"], f"{page}: wider than the window: {seen['wide']}"


def test_the_probe_sees_overflow_and_broken_images(tmp_path):
    """The check itself: a table wider than the window, and an image that is not there, are both caught."""
    _require_browser()
    page = tmp_path / "wide" / "index.html"
    page.parent.mkdir()
    cell = "<td style='white-space: nowrap'>" + "a wide cell " * 200 + "</td>"
    page.write_text(f"<!doctype html><html><head><title>t</title></head><body><table><tr>{cell}</tr></table>"
                    "<img src='missing.png' alt='missing'></body></html>")
    seen = measure(page, tmp_path)
    assert seen["scroll"] > WIDTH and seen["broken"] == ["missing.png"] and seen["wide"]
