"""Seed ensembles: the spread of shear-test results over independent samples.

One small sample's yield locus is uncertain (docs/powder.md, "The rerun is a new realisation"):
sigma_1 comes from a Mohr circle tangent to a locus fitted through a few points, so ff_c can move
by a factor of two between two seeds while sigma_c moves by 15 %.  The number to quote is a mean
over samples, with its spread.  :func:`summarize` takes the loci of several runs (one per seed,
or any set of comparable runs) and gives, per pre-shear stress, the count, mean, sample standard
deviation, minimum and maximum of each quantity, and ff_c of the means,
mean(sigma_1) / mean(sigma_c), which is steadier than the mean of the ratios.

A value that is not finite (ff_c of a sample without cohesion, sigma_c = 0: ff_c = inf) is not
averaged: the statistics are over the finite values, and ``<key>_n`` says how many there were.
The standard deviation needs two values; with fewer it is ``None`` (an empty CSV cell), never NaN.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

#: quantities summarised, as in the loci of :func:`adhesio.powder.shear.evaluate_results` [SI, deg]
KEYS = ("sigma_1", "sigma_1_tensor", "sigma_c", "tau_c", "ff_c", "ff_c_tensor", "phi_e", "phi_i",
        "phi_st")
STATS = ("n", "mean", "std", "min", "max")


def _stats(values) -> dict:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    if not v:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None}
    m = math.fsum(v) / len(v)
    std = math.sqrt(math.fsum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else None
    return {"n": len(v), "mean": m, "std": std, "min": min(v), "max": max(v)}


def summarize(runs: dict) -> list[dict]:
    """Rows of the ensemble, one per pre-shear stress target, in ascending order.

    runs : {label: loci}, loci the list of dicts of
        :func:`adhesio.powder.shear.evaluate_results` (each with ``sigma_pre_target``).
    Each row holds ``sigma_pre`` [Pa] (the target), ``runs`` (the labels that have it) and, for
    every key in :data:`KEYS`, ``<key>_n``, ``<key>_mean``, ``<key>_std``, ``<key>_min`` and
    ``<key>_max``, plus ``ff_c_of_means`` = sigma_1_mean / sigma_c_mean and its tensor form."""
    if not runs:
        raise ValueError("summarize: no runs")
    by_target: dict[float, list] = {}
    for label, loci in runs.items():
        for d in loci:
            by_target.setdefault(float(d["sigma_pre_target"]), []).append((label, d))
    rows = []
    for target in sorted(by_target):
        members = by_target[target]
        row = {"sigma_pre": target, "runs": [lab for lab, _ in members]}
        for key in KEYS:
            st = _stats([d.get(key) for _, d in members])
            for s in STATS:
                row[f"{key}_{s}"] = st[s]
        for name, s1 in (("ff_c_of_means", "sigma_1_mean"), ("ff_c_tensor_of_means", "sigma_1_tensor_mean")):
            sc = row["sigma_c_mean"]
            row[name] = row[s1] / sc if row[s1] is not None and sc is not None and sc > 0 else None
        rows.append(row)
    return rows


def write_csv(rows: list[dict], path) -> Path:
    """One line per pre-shear stress; SI units (Pa, degrees); empty cells where undefined."""
    path = Path(path)
    keys = ["sigma_pre", "n_runs"] + [f"{k}_{s}" for k in KEYS for s in STATS] + [
        "ff_c_of_means", "ff_c_tensor_of_means", "runs"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in rows:
            vals = dict(r, n_runs=len(r["runs"]), runs=" ".join(r["runs"]))
            w.writerow(["" if vals[k] is None else vals[k] for k in keys])
    return path


def write_json(rows: list[dict], path) -> Path:
    path = Path(path)
    path.write_text(json.dumps({"rows": rows}, indent=1))
    return path


def write_files(rows: list[dict], csv_path) -> Path:
    """:func:`write_csv` to ``csv_path`` and :func:`write_json` beside it (``.json``)."""
    csv_path = write_csv(rows, csv_path)
    write_json(rows, csv_path.with_suffix(".json"))
    return csv_path


def format_table(rows: list[dict]) -> str:
    """The ensemble as plain text for the terminal (kPa): mean +- std [min, max]."""
    def cell(r, key, scale=1e-3):
        m, s, n = r[f"{key}_mean"], r[f"{key}_std"], r[f"{key}_n"]
        if m is None:
            return "inf" if key.startswith("ff_c") and r["runs"] else "-"
        txt = f"{m * scale:.3g}" + (f" ± {s * scale:.2g}" if s is not None else "")
        return txt + (f" [{n} of {len(r['runs'])}]" if n < len(r["runs"]) else "")

    out = [f"{'sigma_pre':>10} {'runs':>4} {'sigma_1 [kPa]':>16} {'sigma_c [kPa]':>16} "
           f"{'ff_c':>18} {'ff_c(means)':>11} {'ff_c range':>14}"]
    for r in rows:
        rng = "-" if r["ff_c_min"] is None else f"{r['ff_c_min']:.3g}..{r['ff_c_max']:.3g}"
        fm = "inf" if r["ff_c_of_means"] is None else f"{r['ff_c_of_means']:.3g}"
        out.append(f"{r['sigma_pre'] / 1e3:8.3g}kPa {len(r['runs']):>4} {cell(r, 'sigma_1'):>16} "
                   f"{cell(r, 'sigma_c'):>16} {cell(r, 'ff_c', 1.0):>18} {fm:>11} {rng:>14}")
    return "\n".join(out)


__all__ = ["summarize", "write_csv", "write_json", "write_files", "format_table", "KEYS", "STATS"]
