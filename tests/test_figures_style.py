"""What a reader of the figures sees: one colour per force across Figs. 5-9 (and the lab points
of the adhesion figure), legends that list only what is drawn (and visible at the figure's
scale), and Fig. 5's note clear of every curve, marker and label.  The checks inspect the
matplotlib figures after they are laid out; each has a negative control."""
import copy
import math
import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.lines import Line2D

from adhesio import figures as FIG
from adhesio import limestone
from adhesio.powder import ensemble, plots

M = limestone()
_CACHE = {}


def drawn(name, forces=None):
    key = (name, None if forces is None else tuple(forces))
    if key not in _CACHE:
        fig = FIG.draw(name, FIG.figure_data(name, M, forces))
        FigureCanvasAgg(fig).draw()
        _CACHE[key] = fig
    return _CACHE[key]


# ----------------------------------------------------------------------------- legends
def _grey(rgb) -> bool:
    return max(rgb) - min(rgb) < 1e-6


def _style(line: Line2D):
    marker = line.get_marker()
    marker = "" if marker in (None, "None", "none", " ", "") else str(marker)
    ls = line.get_linestyle()
    ls = "" if ls in ("None", "none", " ", "") else ls
    return ls, marker


def _seen(ax, line: Line2D, min_px: float) -> bool:
    """Whether ``line`` shows in ``ax``: visible, and its points inside the axes span at least
    ``min_px`` pixels (a marker-only artist: at least one point inside)."""
    if not line.get_visible():
        return False
    xy = np.column_stack([np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)])
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if xy.size == 0:
        return False
    px = line.get_transform().transform(xy)
    box = ax.bbox
    inside = px[(px[:, 0] >= box.x0 - 1) & (px[:, 0] <= box.x1 + 1) &
                (px[:, 1] >= box.y0 - 1) & (px[:, 1] <= box.y1 + 1)]
    if len(inside) == 0:
        return False
    if _style(line)[0] == "":
        return True
    return float(np.max(np.ptp(inside, axis=0))) >= min_px


def legend_problems(fig, min_px: float = 6.0) -> list[str]:
    """The legend entries of ``fig`` (laid out) with no artist of their axes (or of an inset
    of them) that shows: the same line style and marker, the same colour unless the entry is
    a grey proxy, and data that span at least ``min_px`` pixels inside the axes.  An entry of
    a line with markers is also met by a line and markers drawn apart."""
    out = []
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        artists = [(a, ln) for a in [ax] + list(ax.child_axes) for ln in a.lines]
        for handle, text in zip(leg.legend_handles, leg.get_texts()):
            if not isinstance(handle, Line2D):
                continue
            rgb = to_rgb(handle.get_color())

            def shown(style):
                return any(_style(ln) == style and (_grey(rgb) or np.allclose(to_rgb(ln.get_color()), rgb))
                           and _seen(a, ln, min_px) for a, ln in artists)
            ls, marker = _style(handle)
            if not (shown((ls, marker)) or (ls and marker and shown((ls, "")) and shown(("", marker)))):
                out.append(text.get_text())
    return out


def test_legend_problems_sees_an_entry_for_a_curve_too_small_to_see_or_not_drawn():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.plot([0, 100], [0, 100], color="C0", label="drawn")
    ax.plot([0, 0.01], [0, 0.01], color="C1", label="a dot at this scale")   # Fig. 6's Hertz
    ax.plot([200, 300], [0, 100], color="C2", label="outside the axes")
    ax.set_xlim(0, 100)
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles + [Line2D([], [], color="0.2", marker="o", ls="")], labels + ["not drawn"])
    FigureCanvasAgg(fig).draw()
    assert legend_problems(fig) == ["a dot at this scale", "outside the axes", "not drawn"]


@pytest.mark.parametrize("forces", [None, (30e-9, 90e-9)], ids=["default", "two-forces"])
@pytest.mark.parametrize("name", list(FIG.FIGURES))
def test_figure_legends_list_only_what_is_drawn(name, forces):
    if forces is not None and name == "fig10":
        pytest.skip("Fig. 10 takes no forces")
    assert legend_problems(drawn(name, forces)) == []


# ----------------------------------------------------------------------------- colours
FORCE_LABEL = re.compile(r"F_\{?N(?:,U)?\}?\$? = (\d+) nN")


def legend_force_colours(fig) -> dict:
    """{force label in nN: colour} of the legend entries that name one force (F_N = .. nN)."""
    out = {}
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None:
            continue
        for handle, text in zip(leg.legend_handles, leg.get_texts()):
            m = FORCE_LABEL.search(text.get_text())
            if m:
                out.setdefault(int(m.group(1)), set()).add(to_rgb(handle.get_color()))
    return out


@pytest.mark.parametrize("forces", [None, (30e-9, 90e-9), tuple(np.linspace(20e-9, 160e-9, 8))],
                         ids=["default", "two", "eight"])
def test_one_colour_per_force_across_the_figures(forces):
    F = sorted(FIG.figure_data("fig6", M, forces)["loops"][i]["F_NU"] for i in
               range(len(FIG.figure_data("fig6", M, forces)["loops"])))
    want = {round(f / 1e-9): to_rgb(c) for f, c in FIG.force_colors(F).items()}
    assert len(set(want.values())) == len(F)                      # distinct forces, distinct colours
    for name in ("fig6", "fig7", "fig8", "fig9"):
        got = legend_force_colours(drawn(name, forces))
        assert got.keys() == want.keys(), (name, got)
        for f, cols in got.items():
            assert cols == {want[f]}, f"{name}: {f} nN drawn in {cols}, elsewhere {want[f]}"
    # Fig. 5's unloading from F_N,U (the largest force) and the lab points of Fig. 6b
    ax5 = drawn("fig5", forces).axes[0]
    unload = [ln for ln in ax5.lines if ln.get_label() == "unloading U–A, Eq. 12"]
    assert unload and to_rgb(unload[0].get_color()) == want[round(F[-1] / 1e-9)]
    pts = [ln for ln in drawn("adhesion", forces).axes[0].lines
           if ln.get_marker() == "o" and len(ln.get_xdata()) == 1]
    assert {round(float(p.get_xdata()[0])): to_rgb(p.get_color()) for p in pts} == want
    # no line of Fig. 10 (no single force) and no reference line wears a force's colour
    for name in ("fig10",):
        for ax in drawn(name).axes:
            for ln in ax.lines:
                assert to_rgb(ln.get_color()) not in {to_rgb(c) for c in FIG.FORCE_COLORS}, name


def test_legend_force_colours_sees_two_colours_for_one_force():
    f6, f7 = drawn("fig6"), drawn("fig7")
    c6, c7 = legend_force_colours(f6), legend_force_colours(f7)
    assert c6 == {k: v for k, v in c7.items()}
    fig = copy.deepcopy(f7)
    handle = fig.axes[0].get_legend().legend_handles[1]
    handle.set_color("#2ca02c")                                    # 46 nN green, as it was
    assert legend_force_colours(fig)[46] != c6[46]


# ----------------------------------------------------------------------------- Fig. 5's note
def _segments_hit(px, box) -> bool:
    """Whether the polyline ``px`` (display coordinates) enters ``box``."""
    for a, b in zip(px[:-1], px[1:]):
        t = np.linspace(0.0, 1.0, 40)[:, None]
        p = a + t * (b - a)
        if np.any((p[:, 0] > box.x0) & (p[:, 0] < box.x1) & (p[:, 1] > box.y0) & (p[:, 1] < box.y1)):
            return True
    return False


def note_overlaps(fig, note: str) -> list[str]:
    """What the text ``note`` of Fig. 5's main axes covers: curves, markers, annotations, the
    legend, the inset (all as drawn)."""
    ax = fig.axes[0]
    r = fig.canvas.get_renderer()
    (text,) = [t for t in ax.texts if t.get_text() == note]
    box = text.get_window_extent(r).expanded(1.0, 1.0)
    hits = []
    for ln in ax.lines:
        xy = np.column_stack([ln.get_xdata(), ln.get_ydata()]).astype(float)
        px = ln.get_transform().transform(xy)
        if _style(ln)[0] and len(px) > 1 and _segments_hit(px, box):
            hits.append(f"curve {ln.get_label()}")
        elif _style(ln)[1] and np.any((px[:, 0] > box.x0 - 4) & (px[:, 0] < box.x1 + 4) &
                                      (px[:, 1] > box.y0 - 4) & (px[:, 1] < box.y1 + 4)):
            hits.append("marker")
    for t in ax.texts:
        if t is not text and t.get_window_extent(r).overlaps(box):
            hits.append(f"text {t.get_text()!r}")
    if ax.get_legend() and ax.get_legend().get_window_extent(r).overlaps(box):
        hits.append("legend")
    for child in ax.child_axes:
        if child.get_window_extent(r).overlaps(box):
            hits.append("inset")
    return hits


@pytest.mark.parametrize("forces", [None, (30e-9, 90e-9)], ids=["default", "two-forces"])
def test_fig5_note_hides_nothing(forces):
    d = FIG.figure_data("fig5", M, forces)
    fig = FIG.draw("fig5", d)
    FigureCanvasAgg(fig).draw()
    assert note_overlaps(fig, d["F_NU_note"]) == []
    # the negative control: where it stood, it ran under the detachment curve and "A"
    (text,) = [t for t in fig.axes[0].texts if t.get_text() == d["F_NU_note"]]
    text.set_position((0.99, 0.02))
    text.set_horizontalalignment("right")
    fig.canvas.draw()
    hits = note_overlaps(fig, d["F_NU_note"])
    assert any("detachment" in h for h in hits) and "text 'A'" in hits, hits


# ----------------------------------------------------------------------------- the study's loci
#: five realisations of examples/studies/tiny.toml (variant smooth), as its tasks record them
TINY_LOCI = {
    "seed1": {"sigma_pre": 4998.4, "tau_pre": 823.67, "phi_i": 15.379, "tau_c": 146.08, "sigma_1": 8671.7,
              "sigma_2": 4813.7, "sigma_c": 383.38, "phi_e": 16.624, "ff_c": 22.619,
              "points": [[1501.9, 553.16], [2504.1, 847.07], [3473.5, 1095.2]], "valid": True, "reasons": [],
              "r2": 0.99848, "rho_bulk": 1510.9},
    "seed2": {"sigma_pre": 4946.1, "tau_pre": 1962.4, "phi_i": 20.713, "tau_c": 171.4, "sigma_1": 8716.1,
              "sigma_2": 3924.7, "sigma_c": 496.1, "phi_e": 22.275, "ff_c": 17.569,
              "points": [[1509.5, 750.51], [2513.0, 1105.0], [3517.8, 1509.9]], "valid": True, "reasons": [],
              "r2": 0.99856, "rho_bulk": 1525.8},
    "seed3": {"sigma_pre": 5011.8, "tau_pre": 2177.2, "phi_i": 20.378, "tau_c": 196.58, "sigma_1": math.nan,
              "sigma_2": math.nan, "sigma_c": 565.45, "phi_e": math.nan, "ff_c": math.nan,
              "points": [[1508.1, 739.41], [2511.9, 1164.5], [3508.7, 1482.5]], "valid": False,
              "reasons": ["pre-shear point above its locus: no consolidation circle"], "r2": 0.99344,
              "rho_bulk": 1497.4},
    "seed4": {"sigma_pre": 5030.4, "tau_pre": 1430.0, "phi_i": 14.731, "tau_c": 149.85, "sigma_1": 7395.5,
              "sigma_2": 4165.8, "sigma_c": 388.68, "phi_e": 16.221, "ff_c": 19.027,
              "points": [[1501.8, 538.7], [2493.2, 817.41], [3478.8, 1058.5]], "valid": True, "reasons": [],
              "r2": 0.99839, "rho_bulk": 1532.9},
    "seed5": {"sigma_pre": 5012.0, "tau_pre": 1091.5, "phi_i": 13.324, "tau_c": 253.59, "sigma_1": 8022.5,
              "sigma_2": 4616.2, "sigma_c": 641.33, "phi_e": 15.635, "ff_c": 12.509,
              "points": [[1498.9, 599.0], [2495.4, 863.62], [3508.1, 1075.0]], "valid": True, "reasons": [],
              "r2": 0.99523, "rho_bulk": 1546.4},
}


def _runs(too_fast=False):
    runs = {}
    for seed, d in TINY_LOCI.items():
        d = dict(d, sigma_pre_target=5000.0, steady=True, I_max=0.018 if too_fast else 0.0072)
        runs[seed] = [d]
    return runs


def _captured(monkeypatch):
    figs = []
    monkeypatch.setattr(plots, "_savefig", lambda fig, path, **kw: (fig.canvas.draw(), figs.append(fig)))
    return figs


@pytest.mark.parametrize("too_fast", [False, True], ids=["results", "every-seed-excluded"])
def test_study_yield_loci_legend_lists_only_what_is_drawn(monkeypatch, tmp_path, too_fast):
    figs = _captured(monkeypatch)
    runs = _runs(too_fast)
    rows = ensemble.summarize(runs)
    plots.plot_yield_loci_ensemble(runs, rows, tmp_path / "loci.png", title="tiny, smooth")
    (fig,) = figs
    assert legend_problems(fig) == []
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    if too_fast:                     # nothing but excluded loci and their pre-shear points
        assert len(labels) == 2 and labels[0].startswith("pre-shear point") and "excluded" in labels[1]
    else:
        assert any("mean σc" in l for l in labels) and any("mean σ1" in l for l in labels)


def test_single_test_yield_loci_legend_lists_only_what_is_drawn(monkeypatch, tmp_path):
    figs = _captured(monkeypatch)
    loci = [dict(d, sigma_pre_target=5000.0) for d in TINY_LOCI.values()]
    plots.plot_yield_loci(loci, tmp_path / "a.png")
    plots.plot_yield_loci([dict(loci[2])], tmp_path / "b.png")         # the invalid one alone
    assert legend_problems(figs[0]) == [] and legend_problems(figs[1]) == []
    labels = [t.get_text() for t in figs[1].axes[0].get_legend().get_texts()]
    assert not any("Mohr" in l or "shear-to-failure" in l for l in labels), labels
