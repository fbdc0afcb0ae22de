"""Jenike's critical outlet against DEM arching (docs/validation.md, "Jenike's outlet against
DEM arching").

Reads the designs that ``adhesio design hopper ... --json`` wrote (Jenike's B_c with its 95 %
interval, per law) and the hopper studies of the same powders at several outlets (``adhesio
study``: one variant per outlet, several seeds), and reports per law and outlet the arching
fraction with its Wilson 95 % interval, and the measured critical outlet: the outlet D_50 at
which half the realisations arch, from a logistic model P(arch | D) = 1 / (1 + exp((D -
D_50)/s)) fitted by maximum likelihood over every realisation, with the profile-likelihood 95 %
interval of D_50 (2 (l_max - l(D_50)) <= 3.84, the scale s profiled out between 0.02 d50 and
20 d50: when the outcomes separate, all outlets below some D arching and all above flowing, the
fit is the step and the interval is set by the outlets next to the step).

    python validation/arching.py --law tomas DESIGN.json HOPPER_DIR [--law hm ...] \
        [--law dry none DRY_DIR] [--plot arching.png] [--json arching.json] [--csv arching.csv]

DESIGN_JSON "none": a control without a design (the cohesionless powder).

Only realisations whose fill settled count; a realisation that neither arched nor emptied
before the time limit (``still flowing``) counts as not arched and is listed.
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

from adhesio.powder.hopper import wilson  # noqa: E402  (the hopper summary's interval)

CHI2_95 = 3.841458820694124


def realisations(study: Path) -> list[dict]:
    """One row per finished task of a hopper study: variant, seed, D, d50, arched, status,
    discharged mass, valid, flags."""
    rows = []
    # a study's folder (tasks/<id>/result.json) or its results as committed (tasks/<id>.json)
    files = sorted((study / "tasks").glob("*/result.json")) + sorted((study / "tasks").glob("*.json"))
    for f in files:
        r = json.loads(f.read_text())
        h = r.get("hopper")
        if not h:
            continue
        rows.append({"variant": r.get("variant"), "seed": r.get("seed"), "D": h["d_orifice"],
                     "d50": h["d50"], "arched": bool(h["arched"]), "status": h["status"],
                     "discharged_mass": h.get("discharged_mass"), "stopped_at": h.get("stopped_at"),
                     "flags": h.get("flags", [])})
    if not rows:
        raise SystemExit(f"arching: error: parameter HOPPER_DIR = '{study}' is invalid: valid "
                         "range is a folder written by adhesio study with finished hopper tasks")
    return rows


def _loglik(D, y, d50, s):
    z = (np.asarray(D) - d50) / s
    # P(arch) = 1/(1+e^z): log p = -log(1+e^z), log(1-p) = z - log(1+e^z)
    l1p = np.logaddexp(0.0, z)
    return float(np.sum(np.where(y, -l1p, z - l1p)))


def logistic_critical(D, arched, d_ref) -> dict:
    """The outlet at which half the realisations arch and its profile-likelihood 95 % interval
    (see the module docstring); ``d_ref`` (d50) sets the range of the scale."""
    D = np.asarray(D, float)
    y = np.asarray(arched, bool)
    if y.all() or (~y).all():
        side = "every" if y.all() else "no"
        return {"D50": math.nan, "lo": math.nan, "hi": math.nan, "s": math.nan,
                "note": f"{side} realisation arched: the critical outlet is "
                        + ("above" if y.all() else "below") + " the outlets run"}
    s_grid = d_ref * np.geomspace(0.02, 20.0, 121)
    lo_D, hi_D = D.min() - 0.5 * np.ptp(D), D.max() + 0.5 * np.ptp(D)
    grid = np.linspace(lo_D, hi_D, 2001)
    prof = np.array([max(_loglik(D, y, c, s) for s in s_grid) for c in grid])
    k = int(np.argmax(prof))
    inside = grid[2 * (prof[k] - prof) <= CHI2_95]
    best_s = s_grid[int(np.argmax([_loglik(D, y, grid[k], s) for s in s_grid]))]
    # the maximum is flat across a separating gap: report its middle
    flat = grid[prof >= prof[k] - 1e-9]
    return {"D50": float(0.5 * (flat.min() + flat.max())), "lo": float(inside.min()),
            "hi": float(inside.max()), "s": float(best_s),
            "note": "separated: the likelihood's maximum is a step" if np.ptp(flat) > 0 else ""}


def analyse(law: str, design_file: Path | None, study: Path) -> dict:
    """One law's outlets, arching fractions and critical outlet against its design
    (``design_file`` None: a control without a design, e.g. the cohesionless powder)."""
    d = json.loads(design_file.read_text()) if design_file is not None else {"designs": [{}]}
    designs = d["designs"] if "designs" in d else [d]
    named = [x for x in designs if x.get("variant") == law]
    if not named and len(designs) > 1:
        raise SystemExit(f"arching: error: parameter NAME = '{law}' is invalid: valid range is a "
                         f"variant of {design_file}: " + " | ".join(str(x.get("variant")) for x in designs))
    des = named[0] if named else designs[0]
    B_c = des.get("B_c")
    iv = (des.get("interval") or {}).get("B_c")
    rows = realisations(study)
    d50 = rows[0]["d50"]
    by = {}
    for r in rows:
        by.setdefault(round(r["D"] / d50, 6), []).append(r)
    table = []
    for x in sorted(by):
        rs = by[x]
        k = sum(r["arched"] for r in rs)
        lo, hi = wilson(k, len(rs))
        table.append({"law": law, "D": rs[0]["D"], "D_over_d50": x,
                      "D_over_B_c": rs[0]["D"] / B_c if B_c and B_c > 0 and math.isfinite(B_c) else None,
                      "n": len(rs), "n_arched": k, "fraction": k / len(rs), "lo95": lo, "hi95": hi,
                      "still_flowing": sum(r["status"] == "max time" for r in rs),
                      "seeds": [r["seed"] for r in rs]})
    crit = logistic_critical([r["D"] for r in rows], [r["arched"] for r in rows], d50)
    return {"law": law, "design": {"B_c": B_c, "B_c_lo95": iv[0] if iv else None,
                                   "B_c_hi95": iv[2] if iv else None, "theta": des.get("theta"),
                                   "phi_x": des.get("phi_x"), "ff": des.get("ff"),
                                   "sigma_1_crit": des.get("sigma_1_crit"),
                                   "sigma_c_crit": des.get("sigma_c_crit"),
                                   "extrapolated": des.get("extrapolated")},
            "d50": d50, "outlets": table, "measured": crit, "realisations": rows}


def plot(results: list[dict], path: Path):
    """The arching fraction against D/d50 per law, with Jenike's B_c and its 95 % interval
    (a band) and the measured critical outlet where there is one (dotted, its interval
    shaded lighter)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 5.4), layout="constrained")
    for k, res in enumerate(results):
        c = f"C{k}"
        d50 = res["d50"]
        t = res["outlets"]
        x = np.array([r["D_over_d50"] for r in t]) * (1 + 0.015 * k)     # side by side
        f = np.array([r["fraction"] for r in t])
        err = np.array([[r["fraction"] - r["lo95"] for r in t], [r["hi95"] - r["fraction"] for r in t]])
        ax.errorbar(x, f, yerr=err, fmt="o-", color=c, capsize=3,
                    label=f"{res['law']}: DEM, {sum(r['n'] for r in t)} realisations")
        m = res["measured"]
        if math.isfinite(m["D50"]):
            ax.axvspan(m["lo"] / d50, m["hi"] / d50, color=c, alpha=0.08)
            ax.axvline(m["D50"] / d50, color=c, ls=":", lw=1)
        de = res["design"]
        if de["B_c"] is not None and math.isfinite(de["B_c"]):  # (a control has none)
            lo, hi = de["B_c_lo95"], de["B_c_hi95"]
            if lo is not None and hi is not None:
                ax.axvspan(lo / d50, hi / d50, ymin=0.93 - 0.05 * k, ymax=0.97 - 0.05 * k, color=c, alpha=0.5)
            ax.axvline(de["B_c"] / d50, color=c, lw=1.5, ls="--",
                       label=f"{res['law']}: Jenike's B_c = {de['B_c'] / d50:.2g} d50 (band: its 95 % interval)")
    ax.set_xlabel("outlet D / d50")
    ax.set_ylabel("fraction of realisations that arch")
    ax.set_xlim(left=0)
    ax.set_ylim(-0.05, 1.2)
    fig.legend(fontsize=7, loc="outside lower center", ncol=2)
    fig.savefig(path, dpi=130)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--law", nargs=3, action="append", metavar=("NAME", "DESIGN_JSON", "HOPPER_DIR"),
                    required=True, help="a law's name (its variant in the design JSON, when that "
                                        "has several), its design JSON and its hopper study")
    ap.add_argument("--plot", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--csv", type=Path)
    a = ap.parse_args(argv)
    results = []
    for name, dfile, sdir in a.law:
        dfile, sdir = (None if dfile == "none" else Path(dfile)), Path(sdir)
        for p, what in ((dfile, "DESIGN_JSON"), (sdir, "HOPPER_DIR")):
            if p is not None and not p.exists():
                print(f"arching: error: parameter {what} = '{p}' is invalid: valid range is an "
                      "existing path", file=sys.stderr)
                return 2
        results.append(analyse(name, dfile, sdir))
    for res in results:
        de, m = res["design"], res["measured"]
        d50 = res["d50"]
        iv = (f" [{de['B_c_lo95'] / d50:.3g}, {de['B_c_hi95'] / d50:.3g}]"
              if de["B_c_lo95"] is not None and de["B_c_hi95"] is not None else "")
        if de["B_c"] is None:
            print(f"{res['law']}: no design (a control)")
        else:
            print(f"{res['law']}: Jenike B_c = {de['B_c'] * 1e3:.3g} mm = {de['B_c'] / d50:.3g} d50{iv}"
                  f" (theta = {de['theta']:.3g} deg, ff = {de['ff']:.3g})")
        for r in res["outlets"]:
            rel = ("" if de["B_c"] is None else
                   f" ({r['D_over_B_c']:.2f} B_c)" if r["D_over_B_c"] is not None else " (B_c = 0)")
            print(f"  D = {r['D_over_d50']:.3g} d50{rel}: arched "
                  f"{r['n_arched']}/{r['n']} (95 % {r['lo95']:.2f}-{r['hi95']:.2f})"
                  + (f", {r['still_flowing']} still flowing at the time limit" if r["still_flowing"] else ""))
        if math.isfinite(m["D50"]):
            rel = f" = {m['D50'] / de['B_c']:.2f} B_c" if de["B_c"] and de["B_c"] > 0 else ""
            print(f"  measured critical outlet D_50 = {m['D50'] / d50:.3g} d50 "
                  f"[{m['lo'] / d50:.3g}, {m['hi'] / d50:.3g}]{rel}"
                  + (f" ({m['note']})" if m["note"] else ""))
        else:
            print(f"  measured critical outlet: {m['note']}")
    if a.json:
        a.json.write_text(json.dumps(results, indent=1))
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=["law", "D", "D_over_d50", "D_over_B_c", "n", "n_arched",
                                               "fraction", "lo95", "hi95", "still_flowing", "seeds"])
            w.writeheader()
            for res in results:
                for r in res["outlets"]:
                    w.writerow(dict(r, seeds=" ".join(map(str, r["seeds"]))))
    if a.plot:
        plot(results, a.plot)
        print(f"wrote {a.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
