"""One full report page rendered in headless Chromium: every image of the page loads (the
figures are embedded, the page needs no network).

The browser is Debian's ``chromium-headless-shell`` (or any Chromium on the PATH). Where none is
installed, the set-up installs it with apt-get when it runs as root (set
``TT_NO_BROWSER_INSTALL=1`` to forbid that); otherwise, or when the install fails, the test is
skipped with the reason.
"""
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BROWSERS = ("chromium-headless-shell", "chromium", "chromium-browser", "google-chrome",
            "headless_shell")
# the page rendered: Figure 6, with its trajectory figure and the animation's frames
PAGE = ROOT / "reports" / "fig06_aka.html"

PROBE = """<script>window.addEventListener("load", function () {
  var r = [];
  document.querySelectorAll("img").forEach(function (i) {
    r.push([i.complete ? 1 : 0, i.naturalWidth, i.naturalHeight]);
  });
  var d = document.createElement("pre");
  d.id = "tt-probe";
  d.textContent = JSON.stringify({images: r});
  document.body.appendChild(d);
});</script>"""


def _find_browser():
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def _install_browser():
    """apt-get install chromium-headless-shell; the reason it could not, or None."""
    if os.environ.get("TT_NO_BROWSER_INSTALL"):
        return "no Chromium on the PATH and TT_NO_BROWSER_INSTALL is set"
    if not hasattr(os, "geteuid") or os.geteuid() != 0 or not shutil.which("apt-get"):
        return "no Chromium on the PATH, and apt-get cannot install one here (not root)"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    try:
        subprocess.run(["apt-get", "update", "-qq"], env=env, capture_output=True, timeout=300)
        r = subprocess.run(["apt-get", "install", "-y", "-qq", "chromium-headless-shell"],
                           env=env, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"installing chromium-headless-shell failed: {exc}"
    if r.returncode != 0:
        return "installing chromium-headless-shell failed: " + (r.stderr or r.stdout)[-300:]
    return None


@pytest.fixture(scope="session")
def browser():
    path = _find_browser()
    if path is None:
        reason = _install_browser()
        path = _find_browser()
        if path is None:
            pytest.skip(reason or "no Chromium after installing chromium-headless-shell")
    return path


def test_a_full_page_renders_with_all_its_images(browser, tmp_path):
    if not PAGE.is_file():
        pytest.skip(f"{PAGE.relative_to(ROOT)} has not been built (make report)")
    html = PAGE.read_text(encoding="utf-8")
    assert "</body>" in html
    probe = tmp_path / PAGE.name
    probe.write_text(html.replace("</body>", PROBE + "</body>", 1), encoding="utf-8")
    r = subprocess.run([browser, "--no-sandbox", "--disable-gpu", "--window-size=1400,1000",
                        "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
                       capture_output=True, text=True, timeout=180)
    m = re.search(r'<pre id="tt-probe">([^<]*)</pre>', r.stdout)
    assert m, f"the page did not finish loading: {r.stderr[-500:]}"
    images = json.loads(m.group(1).replace("&quot;", '"'))["images"]
    assert len(images) >= 2, "the page shows fewer than two images"
    broken = [k for k, (complete, w, h) in enumerate(images) if not (complete and w > 0 and h > 0)]
    assert not broken, f"images that did not load: {broken} of {len(images)}"
