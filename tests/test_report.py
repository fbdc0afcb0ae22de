"""The HTML report: self-contained, complete, and it opens in a real headless Chromium with every
figure decoded and no console error."""
import base64
import json
import math
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from adhesio import figures as FIG
from adhesio import limestone
from adhesio import report as REP
from adhesio.contact.tomas import normal as N
from adhesio.contact.tomas.limits import limits_at

M = limestone()


@pytest.fixture(scope="module")
def report_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("report") / "report.html"
    REP.write_report(M, path, forces=[20e-9, 50e-9])
    return path


def test_report_is_self_contained(report_file):
    text = report_file.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    assert not re.search(r"""(src|href)\s*=\s*['"](https?:|//)""", text)
    assert "<script" not in text and "<link" not in text and "@import" not in text
    imgs = re.findall(r"<img[^>]*src='data:image/png;base64,([^']+)'", text)
    assert len(imgs) == len(FIG.FIGURES)
    for b in imgs:
        raw = base64.b64decode(b, validate=True)
        assert raw[:8] == b"\x89PNG\r\n\x1a\n" and len(raw) > 10_000


def test_report_content(report_file):
    text = report_file.read_text(encoding="utf-8")
    # parameters, given and derived, with equation numbers
    for needle in ("Eq. 2", "Eq. 4", "Eq. 18", "Eq. 20", "Eq. 5", "derived", "given",
                   "Eq. 1 would give 16.83 nN", "Eq. 10 would give 0.1772"):
        assert needle in text, needle
    # the limits table at the chosen loads
    assert "F_N = 20 nN" in text and "F_N = 50 nN" in text
    assert f"{limits_at(M, 50e-9)['k_unload_secant']:.4g}" in text
    # every figure and the energy table
    for name, (_, _, stem, _) in FIG.FIGURES.items():
        assert f"id='{stem}'" in text
    for mode in ("normal", "tangential", "rolling", "twisting"):
        assert f"<td class='l'>{mode}</td>" in text


def test_report_marks_derived_values():
    html = REP.build_html(M.with_(F_H0=None), forces=[30e-9], figure_forces=[30e-9, 60e-9])
    row = re.search(r"<tr><td class='l'>F_H0</td>.*?</tr>", html).group(0)
    assert "derived (Eq. 1)" in row and "16.83" in row


def test_cycle_energies_closed_forms_match_the_lab():
    rows = REP.cycle_energies(M, 50e-9)
    assert [r["mode"] for r in rows] == ["normal"] + [m for m in ("tangential", "rolling", "twisting")
                                                      for _ in REP.CYCLE_AMPLITUDES]
    for r in rows:
        assert r["closed"] > 0 and r["lab"] > 0
        assert r["rel_diff"] < 1e-4, r
    # the normal closed form (F_U - F_A)(h_U - h_A)/5 is the area between Eqs. 14 and 12
    lim = limits_at(M, 50e-9)
    h = np.linspace(lim["h_A"], lim["h_U"], 20001)
    m = M
    up = N.reload_force(h, lim["h_U"], m.E_star, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0)
    down = N.unload_force(h, lim["h_A"], m.E_star, m.r12, m.kappa_p, m.p_f, m.F_H0)
    area = np.trapezoid(up - down, h) if hasattr(np, "trapezoid") else np.trapz(up - down, h)
    assert rows[0]["closed"] == pytest.approx(area, rel=1e-6)
    assert rows[0]["closed"] == pytest.approx(
        REP.normal_loop_energy(50e-9, lim["F_A"], lim["h_U"], lim["h_A"]))


def test_report_refuses_bad_output(tmp_path):
    from adhesio.errors import ParameterError

    with pytest.raises(ParameterError, match="existing folder"):
        REP.write_report(M, tmp_path / "nope" / "r.html")
    with pytest.raises(ParameterError, match="not a folder"):
        REP.write_report(M, tmp_path)


# ----------------------------------------------------------------------------- real browser
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian: apt-get install chromium)")

PROBE = """<script>
window.__errors = [];
window.addEventListener('error', function (e) {
  window.__errors.push('error: ' + (e.message || (e.target && (e.target.src || '').slice(0, 40))));
}, true);
(function () { var c = console.error; console.error = function () {
  window.__errors.push('console.error: ' + Array.prototype.join.call(arguments, ' ')); c.apply(console, arguments); }; })();
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var out = document.createElement('pre'); out.id = 'adhesio-probe';
  out.textContent = JSON.stringify({
    images: imgs.length,
    decoded: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
    widths: imgs.map(function (i) { return i.naturalWidth; }),
    errors: window.__errors, title: document.title });
  document.body.appendChild(out);
});
</script>"""


def _chromium(url, *extra):
    user = tempfile.mkdtemp(prefix="adhesio-chromium-")
    try:
        p = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                            "--no-first-run", "--disable-background-networking",
                            "--disable-component-update", "--disable-sync", f"--user-data-dir={user}",
                            "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000",
                            *extra, url], capture_output=True, text=True, timeout=120)
    finally:
        shutil.rmtree(user, ignore_errors=True)
    return p


def _probe(html_path: Path, tmp_path: Path):
    """Open a copy of the page with the probe script and read its findings from the DOM,
    and the browser's own log of console messages."""
    text = html_path.read_text(encoding="utf-8")
    probe = tmp_path / ("probe-" + html_path.name)
    probe.write_text(text.replace("<head>", "<head>" + PROBE, 1), encoding="utf-8")
    p = _chromium(probe.as_uri(), "--dump-dom")
    m = re.search(r'<pre id="adhesio-probe">(.*?)</pre>', p.stdout, re.S)
    assert m, f"probe result not found; chromium rc={p.returncode}, stderr tail: {p.stderr[-800:]}"
    found = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&")
                       .replace("&lt;", "<").replace("&gt;", ">"))
    console = [l for l in p.stderr.splitlines() if "CONSOLE" in l and "adhesio-probe" not in l]
    return found, console


@needs_chromium
def test_probe_detects_broken_images_and_console_errors(tmp_path):
    # negative control: the probe must see a broken image and a script error
    bad = tmp_path / "bad.html"
    bad.write_text("<!DOCTYPE html><html><head><title>bad</title></head><body>"
                   "<img src='data:image/png;base64,AAAA'><script>console.error('boom'); undefined_fn();"
                   "</script></body></html>")
    found, console = _probe(bad, tmp_path)
    assert found["images"] == 1 and found["decoded"] == 0
    assert any("boom" in e for e in found["errors"]) and any("undefined_fn" in e for e in found["errors"])
    assert any("boom" in l or "undefined_fn" in l for l in console), console


@needs_chromium
def test_report_opens_in_headless_chromium(report_file, tmp_path):
    found, console = _probe(report_file, tmp_path)
    assert found["title"].startswith("adhesio report")
    assert found["images"] == len(FIG.FIGURES)
    assert found["decoded"] == found["images"], found
    assert all(w > 300 for w in found["widths"])
    assert found["errors"] == [], found["errors"]
    assert console == [], console
    # and the unmodified file: no console message at all
    p = _chromium(report_file.as_uri(), "--dump-dom")
    assert "adhesio report" in p.stdout
    assert not [l for l in p.stderr.splitlines() if "CONSOLE" in l], p.stderr[-800:]
    assert math.isfinite(1.0)
