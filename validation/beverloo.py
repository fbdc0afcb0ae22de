"""Validation: the discharge rate of a silo against Beverloo's law.

Beverloo, Leniger & van de Velde (Chem. Eng. Sci. 15 (1961) 260): the mass flow rate of a
cohesionless granular material through a circular orifice of diameter D in a flat-bottomed
silo is

    W = C rho_b sqrt(g) (D - k d)^(5/2),

independent of the bed height (once it exceeds about the silo diameter), with C about
0.55-0.65 and k about 1.3-1.6 for spheres (rho_b the bulk density, d the particle diameter).

From a hopper study (``studies/beverloo.toml``: one variant per orifice, several seeds): every
valid realisation's W (the slope of m(t) over the middle of its discharge) and the bulk
density of the settled bed (mean over the realisations).  Since W^(2/5) = (C rho_b
sqrt(g))^(2/5) (D - k d) is linear in D, the fit is the least-squares line of W^(2/5) against D
over the realisations: slope a and intercept b give C = a^(5/2)/(rho_b sqrt(g)) and
k = -b/(a d).  The 95 % intervals of C and k follow from the covariance of a and b (the fit's
residuals, Student's t of n - 2 degrees of freedom) by the delta method; C and k are strongly
correlated (``corr_C_k``).  The claim holds when the intervals overlap the published ranges.

    python validation/beverloo.py DIR [--exclude VARIANT] [--head DEEP SHALLOW] [--plot FILE.png]
        [--json FILE.json] [--csv FILE.csv]

``DIR``: the study's ``--out`` folder (its ``study.json`` and ``tasks/*/result.json``).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

G = 9.81
#: the published ranges for spheres
C_RANGE = (0.55, 0.65)
K_RANGE = (1.3, 1.6)


def load(folder: Path) -> list[dict]:
    """One row per finished realisation: variant, seed, D, d, W, W_se, valid, arched,
    bulk densities."""
    rows = []
    # a study's folder (tasks/<id>/result.json) or its results as committed (tasks/<id>.json)
    files = sorted((folder / "tasks").glob("*/result.json")) + sorted((folder / "tasks").glob("*.json"))
    for p in files:
        r = json.loads(p.read_text())
        h = r.get("hopper")
        if not h:
            continue
        rows.append({"variant": r["variant"], "seed": r["seed"], "D": h["d_orifice"], "d": h["d50"],
                     "W": h["W"], "W_se": h["W_se"], "valid": bool(h["valid"]),
                     "arched": bool(h["arched"]), "rho_bed": h["bulk_density_bed"],
                     "rho_outlet": h["bulk_density_outlet"], "status": h["status"],
                     "mass_flow": str(next((f for f in (p.parent / "mass_flow.csv",
                                                          p.parent / "test" / "mass_flow.csv")
                                            if f.is_file()), p.parent / "mass_flow.csv"))})
    return rows


def fit_line(D, W) -> tuple[float, float]:
    """(a, b) of the least-squares line W^(2/5) = a D + b."""
    y = np.asarray(W, float) ** 0.4
    a, b = np.polyfit(np.asarray(D, float), y, 1)
    return float(a), float(b)


def constants(a: float, b: float, rho_b: float, d: float) -> tuple[float, float]:
    """(C, k) of the line's slope and intercept."""
    return a ** 2.5 / (rho_b * math.sqrt(G)), -b / (a * d)


def fit(rows: list[dict]) -> dict:
    """C and k with their 95 % intervals from the valid realisations: the least-squares line
    W^(2/5) = a D + b, the covariance of (a, b) from its residuals, the intervals by the delta
    method with Student's t of n - 2 degrees of freedom."""
    from adhesio.powder.ensemble import t_quantile

    ok = [r for r in rows if r["valid"] and r["W"] and r["W"] > 0]
    if len({r["D"] for r in ok}) < 2 or len(ok) < 3:
        raise SystemExit("fewer than two orifices (or three realisations) with valid results: no fit")
    d = float(np.mean([r["d"] for r in ok]))
    rho = float(np.mean([r["rho_bed"] for r in ok]))
    D = np.array([r["D"] for r in ok])
    y = np.array([r["W"] for r in ok]) ** 0.4
    X = np.stack([D, np.ones_like(D)], axis=1)
    (a, b), res, *_ = np.linalg.lstsq(X, y, rcond=None)
    n = len(y)
    s2 = float(np.sum((y - X @ np.array([a, b])) ** 2)) / (n - 2) if n > 2 else math.nan
    cov = s2 * np.linalg.inv(X.T @ X)
    C, k = constants(float(a), float(b), rho, d)
    gC = np.array([2.5 * C / a, 0.0])
    gk = np.array([b / (a * a * d), -1.0 / (a * d)])
    tq = t_quantile(0.975, n - 2)
    hC, hk = tq * math.sqrt(gC @ cov @ gC), tq * math.sqrt(gk @ cov @ gk)
    out = {"C": C, "C_ci95": [C - hC, C + hC], "k": k, "k_ci95": [k - hk, k + hk],
           "corr_C_k": float((gC @ cov @ gk) / math.sqrt((gC @ cov @ gC) * (gk @ cov @ gk))),
           "rho_bed": rho, "d": d, "realisations": n,
           "orifices": sorted(float(x) for x in set(D)),
           "published": {"C": list(C_RANGE), "k": list(K_RANGE)}}
    out["C_agrees"] = out["C_ci95"][0] <= C_RANGE[1] and out["C_ci95"][1] >= C_RANGE[0]
    out["k_agrees"] = out["k_ci95"][0] <= K_RANGE[1] and out["k_ci95"][1] >= K_RANGE[0]
    return out


def head_check(rows: list[dict], deep: str, shallow: str) -> dict:
    """W of variant ``shallow`` (a lower fill) over W of ``deep`` (the same orifice), with the
    95 % interval of the ratio of the means (Student t on each mean, the delta method on the
    ratio: relative errors added in quadrature, Welch's degrees of freedom)."""
    from adhesio.powder.ensemble import t_quantile

    w = {}
    for name in (deep, shallow):
        x = np.array([r["W"] for r in rows if r["variant"] == name and r["valid"]], float)
        if len(x) < 2:
            raise SystemExit(f"beverloo: error: parameter --head = '{name}' is invalid: valid range "
                             "is a variant with two or more valid realisations")
        w[name] = x
    m1, m2 = w[deep].mean(), w[shallow].mean()
    v1, v2 = w[deep].var(ddof=1) / len(w[deep]), w[shallow].var(ddof=1) / len(w[shallow])
    rel = math.sqrt(v1 / m1 ** 2 + v2 / m2 ** 2)
    dof = (v1 + v2) ** 2 / (v1 ** 2 / (len(w[deep]) - 1) + v2 ** 2 / (len(w[shallow]) - 1)) if v1 + v2 > 0 else 1e9
    q = m2 / m1
    h = t_quantile(0.975, dof) * rel * q
    return {"deep": deep, "shallow": shallow, "W_deep": m1, "W_shallow": m2, "ratio": q,
            "ratio_ci95": [q - h, q + h], "n_deep": len(w[deep]), "n_shallow": len(w[shallow])}


def plot(rows: list[dict], res: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d, rho = res["d"], res["rho_bed"]
    series = {}
    for r in sorted(rows, key=lambda r: (r["D"], r["seed"])):
        f = Path(r.get("mass_flow", ""))
        if r["valid"] and r["D"] not in series and f.is_file():
            series[r["D"]] = (r, np.loadtxt(f, delimiter=",", skiprows=1, usecols=(0, 2), ndmin=2))
    if series:
        fig, (ax, axm) = plt.subplots(1, 2, figsize=(11, 4.2))
        for k, (D, (r, a)) in enumerate(sorted(series.items())):
            t, m = a[:, 0], a[:, 1]
            grew = np.flatnonzero(m > 0)
            t0 = t[grew[0]] if len(grew) else t[0]
            axm.plot((t - t0) * 1e3, m * 1e3, "-", color=f"C{k}", label=f"D/d = {D / r['d']:.3g} (seed {r['seed']})")
        axm.set_xlim(left=0)
        axm.set_xlabel("time from the first particle out [ms]")
        axm.set_ylabel("discharged mass [g]")
        axm.set_title("m(t), one realisation per orifice")
        axm.legend(fontsize=8)
    else:
        fig, ax = plt.subplots(figsize=(6, 4.2))
    ok = [r for r in rows if r["valid"]]
    ax.plot([r["D"] / d for r in ok], [r["W"] * 1e3 for r in ok], "o", ms=4, color="C0",
            alpha=0.6, label="realisations")
    for x in sorted({r["D"] for r in ok}):
        w = np.array([r["W"] for r in ok if r["D"] == x])
        h = 0 if len(w) < 2 else 1.96 * w.std(ddof=1) / math.sqrt(len(w))
        ax.errorbar([x / d], [w.mean() * 1e3], yerr=[h * 1e3], fmt="s", color="C0", capsize=3)
    xs = np.linspace(min(r["D"] for r in ok) * 0.9, max(r["D"] for r in ok) * 1.05, 100)
    W = res["C"] * rho * math.sqrt(G) * np.clip(xs - res["k"] * d, 0, None) ** 2.5
    ax.plot(xs / d, W * 1e3, "-", color="C1",
            label=f"fit: C = {res['C']:.3g}, k = {res['k']:.3g}")
    lo = C_RANGE[0] * rho * math.sqrt(G) * np.clip(xs - K_RANGE[1] * d, 0, None) ** 2.5
    hi = C_RANGE[1] * rho * math.sqrt(G) * np.clip(xs - K_RANGE[0] * d, 0, None) ** 2.5
    ax.fill_between(xs / d, lo * 1e3, hi * 1e3, color="0.8", alpha=0.6,
                    label="Beverloo, C 0.55-0.65, k 1.3-1.6")
    ax.set_xlabel("D / d")
    ax.set_ylabel("W [g/s]")
    ax.set_title(f"silo discharge: {res['realisations']} realisations")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--plot", default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--csv", default=None, help="the realisations' rows")
    ap.add_argument("--exclude", action="append", default=[], metavar="VARIANT",
                    help="a variant left out of the fit (repeatable), e.g. a check of the head")
    ap.add_argument("--head", nargs=2, action="append", default=[], metavar=("DEEP", "SHALLOW"),
                    help="compare W of two variants of one orifice and two fill heights")
    a = ap.parse_args(argv)
    all_rows = load(Path(a.folder))
    rows = [r for r in all_rows if r["variant"] not in set(a.exclude)]
    res = fit(rows)
    res["excluded"] = sorted(set(a.exclude))
    res["head"] = [head_check(all_rows, deep, shallow) for deep, shallow in a.head]
    for h in res["head"]:
        print(f"head: W({h['shallow']}) / W({h['deep']}) = {h['ratio']:.3g} (95 % interval "
              f"{h['ratio_ci95'][0]:.3g} to {h['ratio_ci95'][1]:.3g}; {h['n_deep']} and "
              f"{h['n_shallow']} realisations)")
    print(f"{res['realisations']} valid realisations, D/d = "
          + ", ".join(f"{x / res['d']:.3g}" for x in res["orifices"])
          + f", bulk density {res['rho_bed']:.4g} kg/m^3")
    for q, rng in (("C", C_RANGE), ("k", K_RANGE)):
        lo, hi = res[f"{q}_ci95"]
        print(f"{q} = {res[q]:.3g} (95 % interval {lo:.3g} to {hi:.3g}); published {rng[0]:g}-{rng[1]:g}: "
              + ("agrees" if res[f"{q}_agrees"] else "DISAGREES"))
    arched = [r for r in rows if r["arched"]]
    if arched:
        print(f"{len(arched)} realisation(s) arched: " + ", ".join(f"{r['variant']}-seed{r['seed']}" for r in arched))
    if a.plot:
        plot(rows, res, a.plot)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1) + "\n")
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
