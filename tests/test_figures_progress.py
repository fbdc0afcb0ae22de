"""`adhesio figures` progress: the ETA printed after the first figure is the time the rest
takes (it said "ETA 273 s" and finished 3 s later, the first figure having compiled the
kernels), or no ETA at all while the rest takes under a second."""
import re
import subprocess
import sys
import time

import pytest

from adhesio import figures as FIG
from adhesio import limestone

LINE = re.compile(r"^\[\s*([0-9.]+) s\] (.*)$")


def eta_error(stderr: str) -> str | None:
    """What is wrong with the ETA after the first figure in ``adhesio figures``' progress
    lines, or None.  The rest takes from the line of figure 2 to the first line after the
    last figure; the ETA must be within 1 s + 50 % of that, and may be left out only when the
    rest takes under ETA_MIN + 1 s."""
    lines = [(float(m.group(1)), m.group(2)) for m in map(LINE.match, stderr.splitlines()) if m]
    figs = [(t, msg) for t, msg in lines if msg.startswith("computing ")]
    if len(figs) < 2:
        return f"fewer than two figures in the progress lines: {stderr!r}"
    t2, msg2 = figs[1]
    after = [t for t, msg in lines if t >= figs[-1][0] and not msg.startswith("computing ")]
    if not after:
        return "no line after the last figure"
    actual = after[0] - t2
    m = re.search(r"ETA (\d+) s", msg2)
    if m is None:
        return None if actual < FIG.ETA_MIN + 1.0 else f"no ETA, and the rest took {actual:.1f} s"
    shown = float(m.group(1))
    if abs(shown - actual) > 1.0 + 0.5 * actual:
        return f"ETA {shown:.0f} s after the first figure, the rest took {actual:.1f} s"
    return None


def test_eta_error_sees_the_eta_of_a_first_figure_that_compiled_the_kernels():
    compiled = ("[  0.0 s] material limestone; figures (png) into out\n"
                "[  0.0 s] computing fig5 ... (figure 1/7)\n"
                "[ 45.5 s] computing fig6 ... (figure 2/7, ETA 273 s)\n"
                "[ 46.0 s] computing adhesion ... (figure 3/7, ETA 12 s)\n"
                "[ 48.1 s] computing fig10 ... (figure 7/7, ETA 1 s)\n"
                "[ 48.5 s] verification of the paper's limestone numbers ...\n")
    assert "ETA 273 s" in eta_error(compiled)
    assert eta_error(compiled.replace("ETA 273 s", "ETA 3 s")) is None
    quick = ("[  0.8 s] computing fig5 ... (figure 1/7)\n[  0.9 s] computing fig6 ... (figure 2/7)\n"
             "[  1.0 s] computing fig10 ... (figure 7/7)\n[  1.1 s] wrote out/fig05_normal.png\n")
    assert eta_error(quick) is None                     # 0.2 s left: no ETA is right
    slow = compiled.replace("[ 48.5 s]", "[ 90.0 s]").replace(", ETA 273 s", "")
    assert "no ETA" in eta_error(slow)


def test_eta_is_from_the_figures_done_and_none_below_a_second():
    assert FIG.eta(2.0, 1, 7) == pytest.approx(12.0)
    assert FIG.eta(3.0, 3, 7) == pytest.approx(4.0)
    assert FIG.eta(5.0, 0, 7) is None                    # nothing measured yet
    assert FIG.eta(0.02, 1, 7) is None                   # "ETA 0 s" says nothing
    assert FIG.eta(9.0, 7, 7) is None


def test_render_all_prints_an_eta_that_holds_after_the_first_figure(monkeypatch):
    """Figures of 0.4 s each after a warm-up of 1 s: the ETA after the first is the 2.4 s the
    six others take, not a ratio that counts the warm-up."""
    monkeypatch.setattr(FIG, "warm_up", lambda m: time.sleep(1.0))
    monkeypatch.setattr(FIG, "figure_data", lambda *a: time.sleep(0.4) or {})
    monkeypatch.setattr(FIG, "draw", lambda name, data: None)
    t0, lines = time.perf_counter(), []
    FIG.render_all(limestone(), progress=lambda msg: lines.append(f"[{time.perf_counter() - t0:5.1f} s] {msg}"))
    lines.append(f"[{time.perf_counter() - t0:5.1f} s] done")
    text = "\n".join(lines)
    assert re.search(r"figure 2/7, ETA [23] s\)", text), text
    assert eta_error(text) is None, text


def test_adhesio_figures_eta_after_the_first_figure_holds(tmp_path):
    """The real command in a fresh process (kernels from numba's cache or compiled)."""
    p = subprocess.run([sys.executable, "-m", "adhesio.cli", "figures", "--out", str(tmp_path / "f")],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    assert eta_error(p.stderr) is None, p.stderr
