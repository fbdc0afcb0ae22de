"""Validation of the rotating drum test (docs/validation.md, "Rotating drum").

Two questions, each a drum study (``adhesio study``, test = "drum"; results as committed in
validation/results/drum_froude/ and validation/results/drum_bond/):

(1) ``--froude DIR`` (``studies/drum_froude.toml``): the dynamic angle of a frictional
    cohesionless bed does not depend on the rotation rate in the rolling regime.  The trend
    is the least-squares slope of the angle against ln Fr over the valid realisations with its
    95 % Student-t interval, quoted as the change of the angle over the Froude range studied;
    the claim holds when that interval holds 0.
(2) ``--bond DIR`` (``studies/drum_bond.toml``): for a constant adhesion the dynamic angle and
    the cohesive index grow with the Bond number Bo = F_0/(m g).  Per Bond number the
    difference from the cohesionless variant, and per step to the next Bond number the change,
    each with its Welch 95 % interval: a step *rises* when its interval lies above 0, *falls*
    when below, and is *level* otherwise.  A quantity is above the cohesionless one when every
    Bond number's difference from it rises; it grows over the range when every step rises.  The
    least-squares slope against Bo with its interval is given too, and tells little where the
    growth stops.

Both angles of the drum test are reported: the mean of the snapshots' own fits (``angle``) and
the slope of the mean interface at the drum's centre (``angle_centre``, the GranuDrum's).  Each
variant's numbers are over its valid realisations only; the invalid ones are counted and their
flags listed.

    python validation/drum.py [--froude DIR] [--bond DIR] [--plot FILE.png] [--json FILE.json]
        [--csv FILE.csv]

``DIR``: a study's ``--out`` folder or its results as committed (``study.json``,
``tasks/<id>/result.json``; for the figure also ``profiles.csv`` beside it or in ``test/``, and
the particles from ``test/checkpoints/rotate.h5`` where the study's folder still has it).
Without options: the committed folders.
"""
from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
RESULTS = ROOT / "validation" / "results"
ANGLES = ("angle", "angle_centre")


from adhesio.powder.ensemble import stats  # noqa: E402  (the study summaries' statistics)


def _t975(dof: int) -> float:
    from adhesio.powder.ensemble import t_quantile

    return t_quantile(0.975, dof)


def load(folder: Path) -> list[dict]:
    """One row per finished realisation: variant, seed, the drum summary's numbers, valid, flags,
    and the task's folder."""
    folder = Path(folder)
    if not (folder / "study.json").exists():
        raise SystemExit(f"drum.py: {folder}: not a study folder (no study.json)")
    rows = []
    for p in sorted((folder / "tasks").glob("*/result.json")):
        r = json.loads(p.read_text())
        s = r.get("drum")
        if not s:
            continue
        rows.append({"variant": r["variant"], "seed": r["seed"], "froude": s.get("froude"),
                     "bond": s.get("bond") or 0.0, "angle": s.get("angle"),
                     "angle_std": s.get("angle_std"), "angle_centre": s.get("angle_centre"),
                     "cohesive_index": s.get("cohesive_index"),
                     "wall_speed_ratio": s.get("wall_speed_ratio"), "fill": s.get("fill"),
                     "regime": s.get("regime"), "valid": bool(s.get("valid")),
                     "flags": list(s.get("flags") or []), "folder": p.parent})
    if not rows:
        raise SystemExit(f"drum.py: {folder}: no finished drum task")
    return rows


def _finite(rows, key):
    return [r for r in rows if r["valid"] and r.get(key) is not None and math.isfinite(r[key])]


def slope(x, y) -> dict:
    """Least-squares slope of y on x with its 95 % Student-t interval (n - 2 degrees of freedom);
    None where fewer than three points or a single x."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    if n < 3 or np.ptp(x) == 0:
        return {"n": n, "slope": None, "ci95": None}
    b, a = np.polyfit(x, y, 1)
    res = y - (a + b * x)
    s2 = float(res @ res) / (n - 2)
    se = math.sqrt(s2 / float(((x - x.mean()) ** 2).sum()))
    h = _t975(n - 2) * se
    return {"n": n, "slope": float(b), "ci95": [float(b - h), float(b + h)]}


def welch(a, b) -> dict:
    """Mean of ``b`` minus mean of ``a`` with the Welch 95 % interval."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        return {"diff": None, "ci95": None}
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    d = float(b.mean() - a.mean())
    se = math.sqrt(va + vb)
    if se == 0:
        return {"diff": d, "ci95": [d, d]}
    dof = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    h = _t975(max(1, int(math.floor(dof)))) * se
    return {"diff": d, "ci95": [d - h, d + h]}


def variants(rows, by: str) -> list[dict]:
    """Per variant (ordered by ``by``: froude or bond): counts, the two angles and the cohesive
    index (mean and 95 % interval over the valid realisations), the regimes, the flags."""
    out = []
    for name in sorted({r["variant"] for r in rows}, key=lambda v: next(r[by] for r in rows if r["variant"] == v)):
        rs = [r for r in rows if r["variant"] == name]
        ok = [r for r in rs if r["valid"]]
        row = {"variant": name, by: rs[0][by], "n": len(rs), "n_valid": len(ok),
               "regimes": sorted({r["regime"] or "?" for r in rs}),
               "flags": [f"seed{r['seed']}: {'; '.join(r['flags'])}" for r in rs if not r["valid"]]}
        for k in (*ANGLES, "cohesive_index", "wall_speed_ratio", "angle_std"):
            m = stats([r[k] for r in ok])      # mean and Student-t 95 % half-width
            row[k] = m["mean"]
            row[k + "_ci95"] = m["ci95"]
        out.append(row)
    return out


def froude_check(rows) -> dict:
    table = variants(rows, "froude")
    fr = sorted({r["froude"] for r in rows})
    span = math.log(fr[-1] / fr[0]) if len(fr) > 1 else 0.0
    trend = {}
    for k in ANGLES:
        ok = _finite(rows, k)
        s = slope([math.log(r["froude"]) for r in ok], [r[k] for r in ok])
        change = None if s["slope"] is None else {"change": s["slope"] * span,
                                                  "ci95": [c * span for c in s["ci95"]]}
        trend[k] = {"slope_per_ln_fr": s, "over_range": change,
                    "independent": None if change is None else change["ci95"][0] <= 0.0 <= change["ci95"][1]}
    return {"variants": table, "froude_range": [fr[0], fr[-1]], "trend": trend}


def verdict(ci) -> str | None:
    """rises, falls or level: where the 95 % interval of a change lies against 0."""
    if not ci:
        return None
    return "rises" if ci[0] > 0 else "falls" if ci[1] < 0 else "level"


def bond_check(rows) -> dict:
    table = variants(rows, "bond")
    trend, diffs, steps = {}, {}, {}
    base_bo = min(r["bond"] for r in rows)
    for k in (*ANGLES, "cohesive_index"):
        ok = _finite(rows, k)
        every = {bo: [r[k] for r in ok if r["bond"] == bo] for bo in sorted({r["bond"] for r in rows})}
        # a Bond number with fewer than two valid realisations has no interval: left out
        at = {bo: v for bo, v in every.items() if len(v) >= 2}
        few = {f"{bo:g}": len(v) for bo, v in every.items() if len(v) < 2}
        diffs[k] = {f"{bo:g}": dict(w, verdict=verdict(w["ci95"]))
                    for bo in at if bo != base_bo for w in [welch(at.get(base_bo, []), at[bo])]}
        bos = list(at)
        steps[k] = [dict(w, step=[a, b], verdict=verdict(w["ci95"]))
                    for a, b in itertools.pairwise(bos) for w in [welch(at[a], at[b])]]
        s = slope([r["bond"] for r in ok], [r[k] for r in ok])
        trend[k] = dict(s, too_few=few, above_cohesionless=base_bo in at and bool(diffs[k]) and all(
                            d["verdict"] == "rises" for d in diffs[k].values()),
                        grows=bool(steps[k]) and all(st["verdict"] == "rises" for st in steps[k]))
    return {"variants": table, "trend": trend, "difference_from_bo0": diffs, "steps": steps}


def _pm(m, h, fmt=".1f"):
    if m is None:
        return "-"
    return f"{m:{fmt}}" + (f" ± {h:{fmt}}" if h is not None else "")


def _ci(c, fmt=".2f"):
    return "-" if not c else f"[{c[0]:{fmt}}, {c[1]:{fmt}}]"


def print_froude(res):
    print("(1) the angle against the rotation rate (cohesionless bed; mean ± 95 % CI over the valid realisations)")
    print(f"{'Fr':>8} {'valid':>6} {'angle [deg]':>14} {'centre angle':>14} {'cohesive index':>16} {'wall ratio':>10}")
    for v in res["variants"]:
        print(f"{v['froude']:8.3g} {v['n_valid']:>2} of {v['n']:<2} {_pm(v['angle'], v['angle_ci95']):>14} "
              f"{_pm(v['angle_centre'], v['angle_centre_ci95']):>14} "
              f"{_pm(v['cohesive_index'], v['cohesive_index_ci95'], '.3f'):>16} {_pm(v['wall_speed_ratio'], None, '.2f'):>10}")
        for f in v["flags"]:
            print(f"         invalid {f}")
    lo, hi = res["froude_range"]
    for k, t in res["trend"].items():
        c = t["over_range"]
        if c is None:
            print(f"  {k}: no trend (too few valid realisations)")
            continue
        word = "independent of Fr within its interval" if t["independent"] else "DEPENDS on Fr"
        print(f"  {k}: change over Fr = {lo:g}-{hi:g}: {c['change']:+.2f} deg, 95 % CI {_ci(c['ci95'])}: {word}")


def print_bond(res):
    print("(2) the angle and the cohesive index against the Bond number (mean ± 95 % CI over the valid realisations)")
    print(f"{'Bo':>6} {'valid':>6} {'angle [deg]':>14} {'centre angle':>14} {'cohesive index':>16} "
          f"{'snapshot std':>12} {'regimes':>10}")
    for v in res["variants"]:
        print(f"{v['bond']:6.3g} {v['n_valid']:>2} of {v['n']:<2} {_pm(v['angle'], v['angle_ci95']):>14} "
              f"{_pm(v['angle_centre'], v['angle_centre_ci95']):>14} "
              f"{_pm(v['cohesive_index'], v['cohesive_index_ci95'], '.3f'):>16} "
              f"{_pm(v['angle_std'], None):>12} {','.join(v['regimes']):>10}")
        for f in v["flags"]:
            print(f"       invalid {f}")
    for k, t in res["trend"].items():
        fmt = ".4f" if k == "cohesive_index" else ".2f"
        d = res["difference_from_bo0"][k]
        word = ("grows over the whole range" if t["grows"] else
                "above the cohesionless at every Bo, not growing over the whole range"
                if t["above_cohesionless"] else "NOT above the cohesionless at every Bo")
        if t["too_few"]:
            word += " (of the Bond numbers with an interval)"
        print(f"  {k}: {word}")
        print("    difference from Bo = 0: " + "; ".join(
            f"Bo {bo}: {x['diff']:+{fmt}} {_ci(x['ci95'], fmt)} {x['verdict']}" for bo, x in d.items()
            if x["diff"] is not None))
        print("    steps: " + "; ".join(
            f"Bo {a:g} -> {b:g}: {x['diff']:+{fmt}} {_ci(x['ci95'], fmt)} {x['verdict']}"
            for x in res["steps"][k] if x["diff"] is not None for a, b in [x["step"]]))
        if t["too_few"]:
            print("    left out (fewer than two valid realisations): " + ", ".join(
                f"Bo {bo} ({n} valid)" for bo, n in t["too_few"].items()))
        if t["slope"] is not None:
            print(f"    least-squares slope {t['slope']:{fmt}} per unit Bo, 95 % CI {_ci(t['ci95'], fmt)} "
                  f"({t['n']} realisations)")


# --------------------------------------------------------------------------- the figure
def _profiles(task: Path):
    for p in (task / "profiles.csv", task / "test" / "profiles.csv"):
        if p.exists():
            lines = p.read_text().splitlines()
            c = np.array([float(h.split("=", 1)[1]) for h in lines[0].split(",")[1:]])
            P = np.array([[float(v) if v else np.nan for v in ln.split(",")[1:]] for ln in lines[1:]])
            return c, P
    return None


def _particles(task: Path, slab: float):
    p = task / "test" / "checkpoints" / "rotate.h5"
    if not p.exists():
        return None
    import h5py

    with h5py.File(p, "r") as h:
        x, r = h["state/x"][()], h["state/radius"][()]
    sel = np.abs(x[:, 1]) <= slab
    return x[sel], r[sel]


def _surface_panel(ax, row, title):
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    from adhesio.powder.drum import CENTRE, mean_interface

    task = row["folder"]
    res = json.loads((task / "result.json").read_text())
    tr = task / "test_results.json"
    tr = tr if tr.exists() else task / "test" / "results.json"
    full = json.loads(tr.read_text()) if tr.exists() else {}
    D = full.get("drum", {}).get("diameter")
    d50 = full.get("spec", {}).get("d50")
    depth = full.get("drum", {}).get("depth")
    prof = _profiles(task)
    if D is None or prof is None:
        ax.text(0.5, 0.5, "no profiles", transform=ax.transAxes, ha="center")
        return
    R = 0.5 * D
    parts = _particles(task, min(0.5 * depth, 2 * d50)) if depth and d50 else None
    if parts is not None:
        x, r = parts
        ax.add_collection(PatchCollection([Circle((a / D, b / D), rr / D) for (a, _, b), rr in zip(x, r)],
                                          facecolor="0.8", edgecolor="0.5", linewidth=0.2))
    ax.add_patch(Circle((0, 0), R / D, fill=False, color="k"))
    c, P = prof
    import warnings

    with warnings.catch_warnings():          # a bin empty in every snapshot: NaN, as meant
        warnings.simplefilter("ignore", RuntimeWarning)
        m = mean_interface(P)
        sd = np.nanstd(P, axis=0)
    ok = np.isfinite(m)
    ax.fill_between(c[ok] / D, (m[ok] - sd[ok]) / D, (m[ok] + sd[ok]) / D, color="C0", alpha=0.3,
                    label="interface: mean ± std over snapshots")
    ax.plot(c[ok] / D, m[ok] / D, "-", color="C0", lw=1)
    sel = ok & (np.abs(c) <= CENTRE * D)
    a = res["drum"].get("angle_centre")
    if sel.sum() >= 3 and a is not None:
        b, i = np.polyfit(c[sel], m[sel], 1)
        xs = np.array([-0.35, 0.35]) * D
        ax.plot(xs / D, (i + b * xs) / D, "-", color="C3", lw=2, label=f"centre angle {a:.1f}°")
    ax.set_xlim(-0.55, 0.55)
    ax.set_ylim(-0.55, 0.55)
    ax.set_aspect("equal")
    ax.set_xlabel("x / D")
    ax.set_ylabel("z / D")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=6.5, loc="lower left")


def _trend_panel(ax, variants, by, keys, title, ylabel):
    marks = {"angle": ("o", "snapshots' fits"), "angle_centre": ("s", "centre of the mean interface"),
             "cohesive_index": ("D", "cohesive index")}
    for k in keys:
        fmt, lab = marks[k]
        ax.errorbar([v[by] for v in variants], [v[k] if v[k] is not None else np.nan for v in variants],
                    yerr=[v[k + "_ci95"] or 0 for v in variants], fmt=fmt, capsize=3, label=lab,
                    color="C2" if k == "cohesive_index" else None)
    ax.set_xlabel("Fr" if by == "froude" else "Bo = F_0 / (m g)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    if len(keys) > 1:
        ax.legend(fontsize=7)


def plot(froude, bond, frows, brows, path):
    """Top: the angles against Fr and Bo, the cohesive index against Bo (means and 95 %
    intervals over the valid realisations); bottom: the mean interface of one realisation at the
    smallest, a middle and the largest Bond number with a valid realisation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    top = (1 if froude else 0) + (2 if bond else 0)
    rows = 2 if bond else 1
    fig = plt.figure(figsize=(3.4 * max(top, 3 if bond else 1), 3.4 * rows))
    gs = fig.add_gridspec(rows, max(top, 3 if bond else 1))
    k = 0
    if froude:
        ax = fig.add_subplot(gs[0, k])
        k += 1
        _trend_panel(ax, froude["variants"], "froude", ANGLES, "cohesionless: angle against the rate",
                     "dynamic angle [deg]")
        ax.set_xscale("log")
        frs = [v["froude"] for v in froude["variants"]]
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set_xticks(frs, [f"{f:g}" for f in frs])
    if bond:
        v = bond["variants"]
        _trend_panel(fig.add_subplot(gs[0, k]), v, "bond", ANGLES, "constant adhesion: angle against Bo",
                     "dynamic angle [deg]")
        _trend_panel(fig.add_subplot(gs[0, k + 1]), v, "bond", ("cohesive_index",),
                     "interface fluctuations against Bo", "cohesive index [-]")
        bos = sorted({r["bond"] for r in brows if r["valid"]}) or sorted({r["bond"] for r in brows})
        picks = [bos[0], bos[len(bos) // 2], bos[-1]] if len(bos) >= 3 else bos
        for i, bo in enumerate(picks):
            cands = [r for r in brows if r["bond"] == bo and r["valid"]] or \
                [r for r in brows if r["bond"] == bo]
            r = min(cands, key=lambda r: r["seed"])
            _surface_panel(fig.add_subplot(gs[1, i]), r, f"Bo = {bo:g} ({r['variant']}-seed{r['seed']})")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _clean(x):
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items() if k != "folder"}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    return x


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--froude", type=Path, default=None, help="the Froude study's folder")
    p.add_argument("--bond", type=Path, default=None, help="the Bond-number study's folder")
    p.add_argument("--plot", type=Path, default=None)
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--csv", type=Path, default=None)
    args = p.parse_args(argv)
    if args.froude is None and args.bond is None:
        args.froude, args.bond = RESULTS / "drum_froude", RESULTS / "drum_bond"
    out, frows, brows, froude, bond = {}, [], [], None, None
    if args.froude is not None:
        frows = load(args.froude)
        froude = out["froude"] = froude_check(frows)
        print_froude(froude)
    if args.bond is not None:
        brows = load(args.bond)
        bond = out["bond"] = bond_check(brows)
        print_bond(bond)
    if args.json:
        args.json.write_text(json.dumps(_clean(out), indent=1))
    if args.csv:
        keys = ["study", "variant", "froude", "bond", "n", "n_valid", "angle", "angle_ci95", "angle_centre",
                "angle_centre_ci95", "cohesive_index", "cohesive_index_ci95", "wall_speed_ratio", "angle_std"]
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
            w.writeheader()
            for name, res in out.items():
                for v in res["variants"]:
                    w.writerow(dict(v, study=name))
    if args.plot:
        plot(froude, bond, frows, brows, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
