"""Plots as a shear tester's software shows them (matplotlib, Agg; units kPa at the boundary).

* :func:`plot_yield_loci` -- tau over sigma: shear-to-failure points, pre-shear point, fitted
  yield locus, the Mohr circles of sigma_1 and sigma_c, the effective yield locus (phi_e);
* :func:`plot_flow_function` -- sigma_c over sigma_1 with the ff_c = 1, 2, 4, 10 lines
  (very cohesive / cohesive / easy-flowing / free-flowing, Jenike's classification);
* :func:`plot_flow_function_ensemble` -- the same for a seed ensemble: each run faint, the
  means with +- one standard deviation in both directions;
* :func:`plot_shear_curves` -- tau(gamma) of every stage;
* :func:`plot_compression` -- stress-strain, porosity-stress and K0.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

KPA = 1e-3


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _circle(ax, c, r, **kw):
    t = np.linspace(0, np.pi, 200)
    ax.plot((c + r * np.cos(t)) * KPA, r * np.sin(t) * KPA, **kw)


def plot_yield_loci(loci, path, title=""):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    cols = plt.cm.viridis(np.linspace(0.1, 0.85, max(1, len(loci))))
    smax = 0.0
    for d, col in zip(loci, cols):
        pts = np.array(d["points"])
        m = np.tan(np.radians(d["phi_i"]))
        c = d["tau_c"]
        ax.plot(pts[:, 0] * KPA, pts[:, 1] * KPA, "o", color=col)
        ax.plot(d["sigma_pre"] * KPA, d["tau_pre"] * KPA, "s", color=col, mfc="none")
        s1 = d["sigma_1"]
        x = np.linspace(0, s1 if np.isfinite(s1) else d["sigma_pre"], 50)
        ax.plot(x * KPA, (m * x + c) * KPA, "-", color=col,
                label=f"σ_pre={d['sigma_pre'] * KPA:.3g} kPa: σ1={s1 * KPA:.3g}, σc={d['sigma_c'] * KPA:.3g} kPa")
        _circle(ax, 0.5 * (d["sigma_1"] + d["sigma_2"]), 0.5 * (d["sigma_1"] - d["sigma_2"]), color=col, lw=0.8)
        if d["sigma_c"] > 0:
            _circle(ax, 0.5 * d["sigma_c"], 0.5 * d["sigma_c"], color=col, lw=0.8, ls="--")
        te = np.tan(np.radians(d["phi_e"]))
        ax.plot([0, s1 * KPA], [0, te * s1 * KPA], ":", color=col, lw=0.8)
        smax = max(smax, s1)
    ax.set_xlim(0, 1.05 * smax * KPA if smax > 0 else None)
    ax.set_ylim(0, None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("normal stress σ [kPa]")
    ax.set_ylabel("shear stress τ [kPa]")
    ax.set_title(title or "yield loci (o shear to failure, □ pre-shear; — locus, ○ Mohr circles)")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_flow_function(series, path, title=""):
    """series: {label: (sigma_1 list, sigma_c list)} [Pa]."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    top = 0.0
    for lab, (s1, sc) in series.items():
        s1, sc = np.asarray(s1), np.asarray(sc)
        o = np.argsort(s1)
        ax.plot(s1[o] * KPA, sc[o] * KPA, "o-", label=lab)
        if len(s1):
            top = max(top, float(np.max(s1)))
    return _finish_flow_function(plt, fig, ax, top, path, title or "flow function",
                                 "consolidation stress σ1 [kPa]")


def _finish_flow_function(plt, fig, ax, top, path, title, xlabel):
    """The ff_c = 1, 2, 4, 10 lines up to 1.1 ``top`` [Pa], axes, legend; save and close."""
    x = np.array([0, 1.1 * top]) * KPA
    for ff in (1, 2, 4, 10):
        ax.plot(x, x / ff, color="0.75", lw=0.8, ls="--")
        ax.text(x[1], x[1] / ff, f" ff_c={ff}", fontsize=7, color="0.4", va="center")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("unconfined yield strength σc [kPa]")
    ax.set_xlim(0, x[1] * 1.12)
    ax.set_ylim(0, None)
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_flow_function_ensemble(rows, series, path, title="", key="sigma_1"):
    """rows: :func:`adhesio.powder.ensemble.summarize`; series: {label: (sigma_1, sigma_c)} of
    the single runs [Pa]; ``key``: "sigma_1" (Mohr) or "sigma_1_tensor"."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    top = 0.0
    for k, (lab, (s1, sc)) in enumerate(series.items()):
        s1, sc = np.asarray(s1, float), np.asarray(sc, float)
        o = np.argsort(s1)
        ax.plot(s1[o] * KPA, sc[o] * KPA, ".-", color="0.7", lw=0.7,
                label="single runs" if k == 0 else None)
        if len(s1):
            top = max(top, float(np.max(s1)))
    ok = [r for r in rows if r[f"{key}_mean"] is not None and r["sigma_c_mean"] is not None]
    if ok:
        x = np.array([r[f"{key}_mean"] for r in ok])
        y = np.array([r["sigma_c_mean"] for r in ok])
        xe = np.array([r[f"{key}_std"] or 0.0 for r in ok])
        ye = np.array([r["sigma_c_std"] or 0.0 for r in ok])
        ax.errorbar(x * KPA, y * KPA, xerr=xe * KPA, yerr=ye * KPA, fmt="o-", color="C0",
                    capsize=3, label=f"mean ± std ({max(len(r['runs']) for r in ok)} runs)")
        top = max(top, float(np.max(x + xe)))
    return _finish_flow_function(plt, fig, ax, top, path, title or "flow function, seed ensemble",
                                 "consolidation stress σ1 [kPa]" + (" (tensor)" if key != "sigma_1" else ""))


def _read_csv(p):
    with open(p) as f:
        r = list(csv.DictReader(f))
    return {k: np.array([float(x[k]) for x in r]) for k in r[0]} if r else {}


def plot_shear_curves(folder, path, title=""):
    plt = _plt()
    folder = Path(folder)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for p in sorted(folder.glob("series/pre*.csv")) + sorted(folder.glob("series/sh*.csv")):
        d = _read_csv(p)
        if not d or np.ptp(d["strain"]) == 0:
            continue
        g = d["strain"] - d["strain"][0]
        sh = g > 0
        ax.plot(g[sh], d["tau"][sh] * KPA, lw=1.0 if p.stem.startswith("pre") else 0.8,
                ls="-" if p.stem.startswith("pre") else "--", label=p.stem)
    ax.set_xlabel("shear strain γ [-]")
    ax.set_ylabel("shear stress τ [kPa]")
    ax.set_title(title or "pre-shear (—) and shear to failure (--)")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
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
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


__all__ = ["plot_yield_loci", "plot_flow_function", "plot_shear_curves", "plot_compression"]
