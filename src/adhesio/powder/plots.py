"""Plots as a shear tester's software shows them (matplotlib, Agg; units kPa at the boundary).

* :func:`plot_yield_loci` -- tau over sigma: shear-to-failure points, pre-shear point, fitted
  yield locus, the Mohr circles of sigma_1 and sigma_c, the effective yield locus (phi_e); a
  legend entry for every mark drawn, and none for a mark that is not; invalid constructions
  grey and crossed, with their reasons;
* :func:`plot_yield_loci_ensemble` -- the loci of many realisations and the circles of the means
  (its legend, too, lists only what is drawn);
* :func:`plot_flow_function` -- sigma_c over sigma_1 with the ff_c = 1, 2, 4, 10 lines and
  Jenike's regimes named between them (ff_c < 1 not flowing, 1-2 very cohesive, 2-4 cohesive,
  4-10 easy-flowing, > 10 free flowing);
* :func:`plot_flow_function_ensemble` -- the same for a seed ensemble: each run faint, the
  means with one standard deviation (or the 95 % CI) in both directions;
  :func:`plot_flow_functions` -- several variants' means with 95 % CIs;
* :func:`plot_shear_curves` -- tau(gamma) of every stage, labelled by its stress, smoothed over raw;
* :func:`plot_compression` -- stress-strain, porosity-stress and K0.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

KPA = 1e-3


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _savefig(fig, path, **kw):
    """``fig`` rendered in memory (format from the suffix of ``path``), then written
    atomically (:func:`adhesio.dem.io.atomic_write_bytes`: a full disk is an OSError naming
    the file, and no half image is left)."""
    import io as _pyio

    from ..dem.io import atomic_write_bytes

    buf = _pyio.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", **kw)
    atomic_write_bytes(path, buf.getbuffer())


def _circle(ax, c, r, **kw):
    t = np.linspace(0, np.pi, 200)
    ax.plot((c + r * np.cos(t)) * KPA, r * np.sin(t) * KPA, **kw)


def _finite(x) -> bool:
    return x is not None and np.isfinite(x)


def _square_axes(ax, smax):
    """Equal scales on sigma and tau (Mohr circles are circles), sigma from 0 to 1.05 smax."""
    xm = 1.05 * smax * KPA if smax > 0 else 1.0
    ax.set_xlim(0, xm)
    ax.set_ylim(0, 0.62 * xm)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("normal stress σ [kPa]")
    ax.set_ylabel("shear stress τ [kPa]")


#: the marks of a yield-loci plot and their legend entries (proxies in dark grey), in order
_MARKS = {"points": (dict(ls="", marker="o"), "shear-to-failure points"),
          "pre": (dict(ls="", marker="s", mfc="none"), "pre-shear point (steady state)"),
          "locus": (dict(ls="-"), "yield locus (least squares)"),
          "circle_1": (dict(ls="-", lw=0.8), "Mohr circle of σ1 (consolidation)"),
          "circle_c": (dict(ls="--", lw=0.8), "Mohr circle of σc (unconfined)"),
          "phi_e": (dict(ls=":", lw=0.8), "effective yield locus (φe)")}


def _marks_legend(drawn, extra=()):
    """Legend entries explaining the marks of a yield-loci plot that are drawn (``drawn``: keys
    of :data:`_MARKS`), in their order; none for a mark that is not in the plot."""
    from matplotlib.lines import Line2D

    return [Line2D([], [], color="0.2", label=label, **style)
            for key, (style, label) in _MARKS.items() if key in drawn] + list(extra)


def _invalid_handle(label="invalid construction (not a result)"):
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="-", lw=0.8, color="0.6", marker="x", label=label)


def plot_yield_loci(loci, path, title=""):
    """tau over sigma of one test; invalid constructions (``valid`` False) grey, crossed and
    without circles, their reasons in the legend."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.6, 4.4))
    cols = plt.cm.viridis(np.linspace(0.1, 0.85, max(1, len(loci))))
    smax = 0.0
    handles = []
    any_bad = False
    drawn = set()
    for d, col in zip(loci, cols):
        pts = np.array(d["points"])
        m = np.tan(np.radians(d["phi_i"]))
        c = d["tau_c"]
        s1 = d["sigma_1"]
        ok = d.get("valid", True)
        if not ok:
            any_bad = True
            x = np.linspace(0, 1.05 * max(d["sigma_pre"], float(pts[:, 0].max())), 50)
            ax.plot(pts[:, 0] * KPA, pts[:, 1] * KPA, "x", color="0.55")
            ax.plot(d["sigma_pre"] * KPA, d["tau_pre"] * KPA, "s", color="0.55", mfc="none")
            h, = ax.plot(x * KPA, (m * x + c) * KPA, "-", lw=0.8, color="0.6",
                         label=f"σ_pre={d['sigma_pre'] * KPA:.3g} kPa INVALID: "
                               + "; ".join(d.get("reasons", [])))
            handles.append(h)
            drawn.add("pre")
            smax = max(smax, float(x[-1]))
            continue
        drawn |= {"points", "pre", "locus", "circle_1", "phi_e"}
        ax.plot(pts[:, 0] * KPA, pts[:, 1] * KPA, "o", color=col)
        ax.plot(d["sigma_pre"] * KPA, d["tau_pre"] * KPA, "s", color=col, mfc="none")
        x = np.linspace(0, s1 if _finite(s1) else d["sigma_pre"], 50)
        h, = ax.plot(x * KPA, (m * x + c) * KPA, "-", color=col,
                     label=f"σ_pre={d['sigma_pre'] * KPA:.3g} kPa: σ1={s1 * KPA:.3g}, "
                           f"σc={d['sigma_c'] * KPA:.3g} kPa, ff_c={d['ff_c']:.3g}")
        handles.append(h)
        _circle(ax, 0.5 * (d["sigma_1"] + d["sigma_2"]), 0.5 * (d["sigma_1"] - d["sigma_2"]), color=col, lw=0.8)
        if d["sigma_c"] > 0:
            drawn.add("circle_c")
            _circle(ax, 0.5 * d["sigma_c"], 0.5 * d["sigma_c"], color=col, lw=0.8, ls="--")
        te = np.tan(np.radians(d["phi_e"]))
        ax.plot([0, s1 * KPA], [0, te * s1 * KPA], ":", color=col, lw=0.8)
        smax = max(smax, s1)
    _square_axes(ax, smax)
    ax.set_title(title or "yield loci")
    ax.legend(handles=handles + _marks_legend(drawn, [_invalid_handle()] if any_bad else []),
              fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    _savefig(fig, path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_yield_loci_ensemble(runs, rows, path, title=""):
    """The yield loci of several realisations: every valid realisation's locus and points faint
    in the colour of its sigma_pre, the invalid ones grey and crossed; per sigma_pre the Mohr
    circles of the mean sigma_1 and mean sigma_c (solid, dashed) with the 95 % confidence
    interval of sigma_1 and sigma_c as bars on the sigma axis.

    runs : {label: loci}; rows : :func:`adhesio.powder.ensemble.summarize` of the same runs."""
    from .ensemble import exclusion_reasons

    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.6, 4.4))
    targets = sorted({float(d["sigma_pre_target"]) for loci in runs.values() for d in loci})
    cols = dict(zip(targets, plt.cm.viridis(np.linspace(0.1, 0.85, max(1, len(targets))))))
    smax = 0.0
    any_bad = False
    drawn = set()                     # what is in the plot, for a legend of only that
    for loci in runs.values():
        for d in loci:
            pts = np.array(d["points"])
            m, c = np.tan(np.radians(d["phi_i"])), d["tau_c"]
            bad = bool(exclusion_reasons(d))
            any_bad |= bad
            drawn |= {"pre"} if bad else {"points", "pre", "loci"}
            col = "0.6" if bad else cols[float(d["sigma_pre_target"])]
            xe = d["sigma_1"] if (not bad and _finite(d["sigma_1"])) else d["sigma_pre"]
            x = np.linspace(0, xe, 30)
            ax.plot(x * KPA, (m * x + c) * KPA, "-", color=col, lw=0.6, alpha=0.6)
            ax.plot(pts[:, 0] * KPA, pts[:, 1] * KPA, "x" if bad else "o", color=col, ms=3, alpha=0.7)
            ax.plot(d["sigma_pre"] * KPA, d["tau_pre"] * KPA, "s", color=col, mfc="none", ms=4, alpha=0.7)
            smax = max(smax, xe)
    handles = []
    for r in rows:
        s1, sc = r["sigma_1_mean"], r["sigma_c_mean"]
        if s1 is None:
            continue
        col = cols[float(r["sigma_pre"])]
        pe = r["phi_e_mean"]
        if pe is not None:
            # the mean consolidation circle: sigma_1 and phi_e give centre and radius
            R = s1 * np.sin(np.radians(pe)) / (1 + np.sin(np.radians(pe)))
            _circle(ax, s1 - R, R, color=col, lw=1.4)
            drawn.add("mean_circle_1")
        if sc is not None and sc > 0:
            _circle(ax, 0.5 * sc, 0.5 * sc, color=col, lw=1.4, ls="--")
            drawn.add("mean_circle_c")
        for v, e in ((s1, r["sigma_1_ci95"]), (sc, r["sigma_c_ci95"])):
            if v is not None and e is not None:
                drawn.add("ci")
                ax.errorbar([v * KPA], [0], xerr=[e * KPA], fmt="|", color=col, capsize=3, lw=1.2,
                            clip_on=False)
        h, = ax.plot([], [], "-", color=col, lw=1.4,
                     label=f"σ_pre={r['sigma_pre'] * KPA:.3g} kPa: σ1={s1 * KPA:.3g}"
                           + (f"±{r['sigma_1_ci95'] * KPA:.2g}" if r["sigma_1_ci95"] is not None else "")
                           + f" kPa ({r['n_valid']} of {len(r['runs'])} valid)")
        handles.append(h)
        smax = max(smax, s1 + (r["sigma_1_ci95"] or 0.0))
    from matplotlib.lines import Line2D

    entries = {"ci": dict(ls="", marker="|", ms=8, label="95 % CI of the mean σ1, σc"),
               "mean_circle_1": dict(ls="-", lw=1.4, label="Mohr circle of the mean σ1 (consolidation)"),
               "mean_circle_c": dict(ls="--", lw=1.4, label="Mohr circle of the mean σc (unconfined)"),
               "loci": dict(ls="-", lw=0.6, alpha=0.6, label="realisations' loci")}
    extra = [Line2D([], [], color="0.2", **kw) for key, kw in entries.items() if key in drawn]
    if any_bad:
        extra.append(_invalid_handle("excluded: invalid construction or pre-shear not steady"))
    _square_axes(ax, smax)
    ax.set_title(title or f"yield loci of {len(runs)} realisations")
    ax.legend(handles=handles + _marks_legend(drawn & {"points", "pre"}) + extra, fontsize=6.5,
              loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    _savefig(fig, path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_flow_function(series, path, title=""):
    """series: {label: (sigma_1 list, sigma_c list)} [Pa] (pairs that are not finite are left out)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    top = 0.0
    for lab, (s1, sc) in series.items():
        s1, sc = np.asarray(s1, float), np.asarray(sc, float)
        keep = np.isfinite(s1) & np.isfinite(sc)       # no point without a consolidation circle
        s1, sc = s1[keep], sc[keep]
        o = np.argsort(s1)
        ax.plot(s1[o] * KPA, sc[o] * KPA, "o-", label=lab)
        if len(s1):
            top = max(top, float(np.max(s1)))
    return _finish_flow_function(plt, fig, ax, top, path, title or "flow function",
                                 "consolidation stress σ1 [kPa]")


#: Jenike's classification of the flow function ff_c = sigma_1/sigma_c: (lower bound, name)
FLOW_REGIMES = ((0, "not flowing"), (1, "very cohesive"), (2, "cohesive"), (4, "easy-flowing"),
                (10, "free flowing"))


def _finish_flow_function(plt, fig, ax, top, path, title, xlabel):
    """The ff_c = 1, 2, 4, 10 lines up to 1.1 ``top`` [Pa], Jenike's regime names between them,
    axes, legend; save and close.

    The height is the data's (error bars included) plus 15 %, but at least 0.4 of the width, so
    that the very cohesive and cohesive sectors (ff_c = 1-4) always show beside the data without
    flattening a powder whose sigma_c is a small fraction of sigma_1.  The legend stands outside,
    to the right, where it hides neither data nor regime names."""
    xm = 1.1 * top * KPA if top > 0 else 1.0
    x = np.array([0, xm])
    ymax = max(1.15 * ax.get_ylim()[1], 0.4 * xm)
    for ff in (1, 2, 4, 10):
        ax.plot(x, x / ff, color="0.75", lw=0.8, ls="--")
        xl, yl = (xm, xm / ff) if xm / ff <= ymax else (ymax * ff, ymax)
        ax.text(xl, yl, f" ff_c={ff}", fontsize=7, color="0.4", va="center" if xl == xm else "top")
    bounds = [b for b, _ in FLOW_REGIMES] + [math.inf]
    for (lo, name), hi in zip(FLOW_REGIMES, bounds[1:]):
        # the regime's name on the bisector of its sector (ff_c between lo and hi), in the axes
        ff_mid = 0.6 if lo == 0 else math.sqrt(lo * hi) if math.isfinite(hi) else 22.0
        xt = 0.93 * xm
        yt = xt / ff_mid
        if yt > 0.9 * ymax:
            xt, yt = 0.9 * ymax * ff_mid, 0.9 * ymax
        ax.text(xt, yt, name, fontsize=6.5, color="0.4", ha="right", va="center", style="italic")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("unconfined yield strength σc [kPa]")
    ax.set_xlim(0, xm * 1.12)
    ax.set_ylim(0, ymax)
    ax.set_title(title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    else:
        ax.text(0.5, 0.5, "no valid construction: nothing to plot", transform=ax.transAxes,
                ha="center", va="center", color="C3")
    _savefig(fig, path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_flow_function_ensemble(rows, series, path, title="", key="sigma_1", bars="std"):
    """rows: :func:`adhesio.powder.ensemble.summarize`; series: {label: (sigma_1, sigma_c)} of
    the single runs' *valid* loci [Pa]; ``key``: "sigma_1" (Mohr) or "sigma_1_tensor";
    ``bars``: "std" (one standard deviation) or "ci95" (95 % confidence interval of the mean)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    top = 0.0
    for k, (lab, (s1, sc)) in enumerate(series.items()):
        s1, sc = np.asarray(s1, float), np.asarray(sc, float)
        o = np.argsort(s1)
        ax.plot(s1[o] * KPA, sc[o] * KPA, ".-", color="0.7", lw=0.7,
                label="single realisations" if k == 0 else None)
        if len(s1) and np.any(np.isfinite(s1)):
            top = max(top, float(np.nanmax(s1)))
    ok = [r for r in rows if r[f"{key}_mean"] is not None and r["sigma_c_mean"] is not None]
    if ok:
        x = np.array([r[f"{key}_mean"] for r in ok])
        y = np.array([r["sigma_c_mean"] for r in ok])
        xe = np.array([r[f"{key}_{bars}"] or 0.0 for r in ok])
        ye = np.array([r[f"sigma_c_{bars}"] or 0.0 for r in ok])
        what = "± std" if bars == "std" else "with 95 % CI"
        nv = sorted({r["n_valid"] for r in ok})
        ntxt = f"{nv[0]}" if len(nv) == 1 else f"{nv[0]}-{nv[-1]}"
        ax.errorbar(x * KPA, y * KPA, xerr=xe * KPA, yerr=ye * KPA, fmt="o-", color="C0",
                    capsize=3, label=f"mean {what} ({ntxt} valid realisations)")
        top = max(top, float(np.max(x + xe)))
    return _finish_flow_function(plt, fig, ax, top, path, title or "flow function, seed ensemble",
                                 "consolidation stress σ1 [kPa]" + (" (tensor)" if key != "sigma_1" else ""))


def plot_flow_functions(variants, path, title="", key="sigma_1"):
    """Flow functions of several variants of a study, means with 95 % confidence intervals.

    variants : {name: rows of :func:`adhesio.powder.ensemble.summarize`}."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    top = 0.0
    for k, (name, rows) in enumerate(variants.items()):
        ok = [r for r in rows if r[f"{key}_mean"] is not None and r["sigma_c_mean"] is not None]
        if not ok:
            continue
        x = np.array([r[f"{key}_mean"] for r in ok])
        y = np.array([r["sigma_c_mean"] for r in ok])
        xe = np.array([r[f"{key}_ci95"] or 0.0 for r in ok])
        ye = np.array([r["sigma_c_ci95"] or 0.0 for r in ok])
        nv = [r["n_valid"] for r in ok]
        ax.errorbar(x * KPA, y * KPA, xerr=xe * KPA, yerr=ye * KPA, fmt="o-", color=f"C{k % 10}",
                    capsize=3, label=f"{name} (n = {min(nv)}-{max(nv)} valid)" if min(nv) != max(nv)
                    else f"{name} (n = {nv[0]} valid)")
        top = max(top, float(np.max(x + xe)))
    return _finish_flow_function(plt, fig, ax, top, path,
                                 title or "flow functions: means with 95 % confidence intervals",
                                 "consolidation stress σ1 [kPa]" + (" (tensor)" if key != "sigma_1" else ""))


def _read_csv(p):
    with open(p) as f:
        r = list(csv.DictReader(f))
    return {k: np.array([float(x[k]) for x in r]) for k in r[0]} if r else {}


def _stage_stress(folder: Path, stage: str, d) -> float:
    """The target normal stress of a stage [Pa]: from results.json, else the measured mean."""
    p = folder / "results.json"
    if p.exists():
        try:
            st = json.loads(p.read_text()).get("stages", {}).get(stage, {})
            if st.get("sigma_target"):
                return float(st["sigma_target"])
        except (OSError, ValueError):
            pass
    return float(np.mean(d["sigma"]))


def _running_mean(y, n):
    """Centred running mean over ``n`` samples (shorter at the ends)."""
    if len(y) < 3:
        return y
    n = max(1, min(n, len(y)))
    k = np.ones(n)
    return np.convolve(y, k, "same") / np.convolve(np.ones_like(y), k, "same")


def plot_shear_curves(folder, path, title="", smooth=5):
    """tau(gamma) of every stage, labelled by its normal stress ("pre-shear 5 kPa", "shear 1.5
    kPa"): the raw chunk averages thin and faint, their running mean over ``smooth`` chunks
    (the one whose maximum is the yield point) bold in the same colour."""
    plt = _plt()
    folder = Path(folder)
    fig, ax = plt.subplots(figsize=(7.2, 4.2))
    stages = sorted(folder.glob("series/pre*.csv")) + sorted(folder.glob("series/sh*.csv"))
    for k, p in enumerate(stages):
        d = _read_csv(p)
        if not d or np.ptp(d["strain"]) == 0:
            continue
        g = d["strain"] - d["strain"][0]
        sh = g > 0
        pre = p.stem.startswith("pre")
        s = _stage_stress(folder, p.stem, d)
        col = f"C{k % 10}"
        lab = f"{'pre-shear' if pre else 'shear'} {s * KPA:.3g} kPa"
        t = d["tau"][sh] * KPA
        ax.plot(g[sh], t, lw=0.6, color=col, alpha=0.35)
        ax.plot(g[sh], _running_mean(t, smooth), lw=1.6 if pre else 1.1, ls="-" if pre else "--",
                color=col, label=lab)
    ax.set_xlabel("shear strain γ [-] (from the start of each stage)")
    ax.set_ylabel("shear stress τ [kPa]")
    ax.set_title(title or "pre-shear (—) and shear to failure (--): running mean over raw (faint)")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    _savefig(fig, path, dpi=120)
    plt.close(fig)
    return path


def plot_compression(res, path, title=""):
    plt = _plt()
    st = res["steps"]
    s = np.array([r["szz"] for r in st]) * KPA
    e = np.array([r["strain_axial"] for r in st])
    n = np.array([r["porosity"] for r in st])
    k0 = np.array([r["K0"] for r in st])
    fig, axs = plt.subplots(1, 3, figsize=(10, 3.4))
    axs[0].plot(e, s, "o-")
    axs[0].set_xlabel("axial strain [-]")
    axs[0].set_ylabel("σ_zz [kPa]")
    axs[1].semilogx(s, n, "o-")
    axs[1].set_xlabel("σ_zz [kPa]")
    axs[1].set_ylabel("porosity [-]")
    axs[2].plot(s, k0, "o-")
    axs[2].set_xlabel("σ_zz [kPa]")
    axs[2].set_ylabel("K0 = σ_lat/σ_zz [-]")
    fig.suptitle(title or "confined uniaxial compression")
    fig.tight_layout()
    _savefig(fig, path, dpi=120)
    plt.close(fig)
    return path


__all__ = ["plot_yield_loci", "plot_yield_loci_ensemble", "plot_flow_function",
           "plot_flow_function_ensemble", "plot_flow_functions", "plot_shear_curves",
           "plot_compression", "FLOW_REGIMES"]
