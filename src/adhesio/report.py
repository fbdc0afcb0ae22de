"""A self-contained HTML report of one material: parameters, limits, figures, energy per cycle.

``adhesio report --material limestone -o report.html`` writes one HTML file that needs nothing
else to open (no network, no scripts): figures are embedded as base64 PNG, the style is inline.

Dissipated energy per closed cycle, each computed two ways:

* normal: the loop U -> A -> U of a contact pre-consolidated to F_N,U.  Closed form
  (F_U - F_A)(h_U - h_A)/5, from Eqs. 12 and 14 (each a 3/2-power curve between A and U: the
  unloading curve encloses 2/5 of the chord rectangle below the chord's top, the reloading 3/5);
  numerically, the work the lab integrates around that loop;
* tangential, rolling, twisting: a symmetric cycle of amplitude x_U at fixed F_N.  Closed form
  :func:`adhesio.contact.tomas.masing.symmetric_loop_energy`; numerically, the lab's integral.
"""
from __future__ import annotations

import base64
import html
import io
import math
import os
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from . import __version__
from . import figures as FIG
from .contact.tomas import masing
from .contact.tomas.lab import ContactLab, cycle
from .contact.tomas.limits import limits_table
from .errors import ParameterError
from .units import LIMIT_ROWS, MATERIAL_ROWS, fmt_number

#: amplitudes of the symmetric tangential/rolling/twisting cycles, in units of x_C
CYCLE_AMPLITUDES = (0.5, 1.0)
N_CYCLE = 400

_MODES = (  # mode, lab keyword, limit key, limit displacement key, law, display unit of x
    ("tangential", "delta", "F_T_C", "delta_C", masing.TANGENTIAL_LAW),
    ("rolling", "gamma", "M_R_C", "gamma_C", masing.ROLLING_LAW),
    ("twisting", "phi", "M_to_C", "phi_C", masing.TWISTING_LAW),
)


# ----------------------------------------------------------------------------- energies
def normal_loop_energy(F_U, F_A, h_U, h_A):
    """Closed form of the energy dissipated by the normal loop U -> A -> U [J]."""
    return (F_U - F_A) * (h_U - h_A) / 5.0


def cycle_energies(material, F_N, amplitudes=CYCLE_AMPLITUDES, n=N_CYCLE) -> list[dict]:
    """Dissipated energy per closed cycle of each mode at pre-consolidation F_N [J].

    Returns one dict per (mode, amplitude) with ``closed`` (closed form), ``lab`` (the lab's
    numerical integral over exactly that cycle) and ``rel_diff``."""
    m = material
    lim = limits_table(m, [F_N])["points"][0]
    rows = []
    # normal: 0 -> U (virgin) -> A -> U
    lab = ContactLab(m)
    res = lab.drive(h=cycle(0.0, lim["h_U"], lim["h_A"], lim["h_U"], n=n))
    W_lab = float(res.dissipated["normal"][-1] - res.dissipated["normal"][n - 1])
    W = normal_loop_energy(F_N, lim["F_A"], lim["h_U"], lim["h_A"])
    rows.append({"mode": "normal", "F_N": F_N, "amplitude_rel": None,
                 "amplitude": lim["h_U"] - lim["h_A"], "cycle": "U → A → U",
                 "closed": W, "lab": W_lab, "rel_diff": abs(W_lab - W) / abs(W)})
    for mode, key, Xk, xk, law in _MODES:
        for a in amplitudes:
            amp = a * lim[xk]
            lab = ContactLab(m)
            lab.drive(h=np.linspace(lim["h_U"] / 60, lim["h_U"], 60))
            x = cycle(0.0, amp, -amp, amp, n=n)
            res = lab.drive(h=np.full(x.size, lim["h_U"]), **{key: x})
            W_lab = float(res.dissipated[mode][-1] - res.dissipated[mode][n - 1])
            W = float(masing.symmetric_loop_energy(law, lim[Xk], lim[xk], amp))
            rows.append({"mode": mode, "F_N": F_N, "amplitude_rel": a, "amplitude": amp,
                         "cycle": f"±{a:g} x_C", "closed": W, "lab": W_lab,
                         "rel_diff": abs(W_lab - W) / abs(W) if W else float("nan")})
    return rows


# ----------------------------------------------------------------------------- parameters
def parameter_rows(material) -> list[tuple]:
    """(symbol, value, unit, status, equation/source) rows of the material, given and derived."""
    m = material
    given = [
        ("r₁", m.r1 * 1e9, "nm", "given", "particle radius"),
        ("r₂", m.r2 * 1e9, "nm", "given", "particle radius"),
        ("C_H,sls", m.C_H, "J", "given", "Hamaker constant (Eqs. 1, 9)"),
        ("a_F=0", m.a0 * 1e9, "nm", "given", "separation at the potential minimum"),
        ("p_f", m.p_f / 1e6, "MPa", "given", "micro-yield strength"),
        ("E₁ / E₂", f"{m.E1 / 1e9:.4g} / {m.E2 / 1e9:.4g}", "GPa", "given", "Young's moduli"),
        ("ν₁ / ν₂", f"{m.nu1:.4g} / {m.nu2:.4g}", "–", "given", "Poisson ratios"),
        ("μ_i", m.mu_i, "–", "given", "Coulomb friction coefficient"),
        ("κ_A", m.kappa_A, "–", "given", "area coefficient (Eq. 8), 2/3 … 1"),
        ("F_H0", m.F_H0 * 1e9, "nN", m.F_H0_source,
         f"Eq. 1 would give {m.F_H0_eq1 * 1e9:.4g} nN" if m.F_H0_source == "given" else "Eq. 1"),
        ("κ_p", m.kappa_p, "–", m.kappa_p_source,
         f"Eq. 10 would give {m.p_vdw_eq9 / m.p_f:.4g}" if m.kappa_p_source == "given" else "Eq. 10"),
    ]
    derived = [
        ("r₁,₂", m.r12 * 1e9, "nm", "derived", "Eq. 2"),
        ("r (lever arm)", m.r * 1e9, "nm", "derived", "Eqs. 35–37 (R5)"),
        ("E*", m.E_star / 1e9, "GPa", "derived", "Eq. 4 (with its factor 2)"),
        ("G", m.G / 1e9, "GPa", "derived", "E/(2(1+ν)); rolling, twisting (R6a)"),
        ("G*", m.G_star / 1e9, "GPa", "derived", "Eq. 20"),
        ("tangential modulus", m.G_tangential / 1e9, "GPa", m.tangential_modulus,
         "Eqs. 19–27, reading R6b"),
        ("p_VdW (Eq. 9)", m.p_vdw_eq9 / 1e6, "MPa", "derived", "Eq. 9, C_H/(6π a³)"),
        ("σ_sls", m.sigma_sls * 1e3, "mJ/m²", "derived", "Eq. 9, p_VdW a/4"),
        ("p_VdW used", m.p_vdw / 1e6, "MPa", "derived", "κ_p p_f (Eqs. 11–15, R2)"),
        ("κ", m.kappa, "–", "derived", "Eq. 18"),
        ("h_K,f", m.h_yield * 1e9, "nm", "derived", "Eq. 5 (yield point Y)"),
        ("F_N,Y", m.F_N_yield * 1e9, "nN", "derived", "Eq. 7 at Y"),
        ("adhesion in the limits", m.adhesion_in_limits, "", "option", "open point O2"),
    ]
    return given + derived


# ----------------------------------------------------------------------------- HTML
_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:.2em}h2{margin-top:1.8em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f2f2f2}td.l,th.l{text-align:left}
figure{margin:1.2em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.9em;color:#444}.small{font-size:.85em;color:#555}
.pass{color:#1a7f37;font-weight:600}.fail{color:#b42318;font-weight:600}
.warn{color:#9a3412}
"""


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _fig_png(fig, dpi=110) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return base64.b64encode(buf.getvalue()).decode("ascii")


def build_html(material, forces=None, figure_forces=None, stress_range=FIG.DEFAULT_STRESS_RANGE,
               progress=None) -> str:
    """The report as an HTML string."""
    m = material
    say = progress or (lambda msg: None)
    table_forces = list(FIG.default_forces(m) if forces is None else forces)
    if not table_forces:
        raise ParameterError("--fn", table_forces, "at least one normal force")
    doc = limits_table(m, table_forces)
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>adhesio report – {_e(m.name)}</title><style>{_CSS}</style></head><body>",
             f"<h1>adhesio report: {_e(m.name)}</h1>",
             f"<p class='small'>Tomas (2007) adhesive elastic–plastic contact model "
             f"(J. Tomas, Chem. Eng. Sci. 62 (2007) 1997–2010), computed by adhesio {_e(__version__)} "
             f"on {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC}. "
             + (f"<br>{_e(m.description)}." if m.description else "")
             + (f" Source: {_e(m.source)}." if m.source else "") + "</p>"]
    # parameters
    parts.append("<h2 id='parameters'>Material parameters</h2>"
                 "<p>SI values shown in the paper's units. <em>given</em>: an input; <em>derived</em>: "
                 "computed with the equation named. F_H0 and κ_p are either given or derived "
                 "(Eqs. 1, 10); the limestone of the paper gives both.</p>"
                 "<table><tr><th class='l'>quantity</th><th>value</th><th class='l'>unit</th>"
                 "<th class='l'>given / derived</th><th class='l'>equation, remark</th></tr>")
    for sym, val, unit, status, eq in parameter_rows(m):
        v = fmt_number(val) if isinstance(val, (int, float)) else val
        parts.append(f"<tr><td class='l'>{_e(sym)}</td><td>{_e(v)}</td><td class='l'>{_e(unit)}</td>"
                     f"<td class='l'>{_e(status)}</td><td class='l'>{_e(eq)}</td></tr>")
    parts.append("</table>")
    # limits
    parts.append("<h2 id='limits'>Limits at chosen normal forces</h2>"
                 "<p>A contact pre-consolidated to F_N on the yield limit (unloading point U, Eq. 7), "
                 "its adhesion and unloading to A, and the friction limits at that F_N "
                 "(<code>adhesio limits</code>).</p><table><tr><th class='l'>quantity</th>"
                 "<th class='l'>unit</th><th class='l'>equation</th>"
                 + "".join(f"<th>F_N = {fmt_number(p['F_N'] / 1e-9)} nN</th>" for p in doc["points"])
                 + "</tr>")
    for key, label, unit, scale, eq in LIMIT_ROWS:
        parts.append(f"<tr><td class='l'>{_e(label)}</td><td class='l'>{_e(unit)}</td>"
                     f"<td class='l'>{_e(eq)}</td>"
                     + "".join(f"<td>{_e(fmt_number(p[key] / scale))}</td>" for p in doc["points"])
                     + "</tr>")
    parts.append("</table>")
    warned = [(p, w) for p in doc["points"] for w in p["warnings"]]
    if warned:
        parts.append("<p class='warn'><strong>Outside the model's range</strong> (computed, but "
                     "not a physical contact):</p><ul class='warn'>" + "".join(
                         f"<li>F_N = {_e(fmt_number(p['F_N'] / 1e-9))} nN: {_e(w['message'])}</li>"
                         for p, w in warned) + "</ul>")
    mat = doc["material"]
    parts.append("<p class='small'>" + "; ".join(
        f"{_e(label)} = {_e(fmt_number(mat[key] / scale))} {_e(unit)}"
        for key, label, unit, scale, eq in MATERIAL_ROWS) + "</p>")
    # figures
    parts.append("<h2 id='figures'>Figures 5–10</h2><p>Paper units and sign convention "
                 "(nm, nN, 10<sup>−17</sup> N m; compression positive). Default forces of "
                 "Figs. 6–9: the yield-limit forces at contact radius r_K = 6–14 nm (Eq. 23), "
                 "the range the paper quotes for limestone; Fig. 10: F_N = σ d² over "
                 f"{stress_range[0] / 1e3:g}–{stress_range[1] / 1e3:g} kPa.</p>")
    rendered = FIG.render_all(m, figure_forces, stress_range, progress=say)
    for name, (_, fig) in rendered.items():
        stem, caption = FIG.FIGURES[name][2], FIG.FIGURES[name][3]
        parts.append(f"<figure id='{_e(stem)}'><img class='figure' alt='{_e(caption)}' "
                     f"src='data:image/png;base64,{_fig_png(fig)}'>"
                     f"<figcaption>{_e(stem)}: {_e(caption)}.</figcaption></figure>")
    # energies
    say("dissipated energy per cycle ...")
    parts.append("<h2 id='energy'>Dissipated energy per closed cycle</h2>"
                 "<p>Normal: the loop U → A → U, closed form (F_U − F_A)(h_U − h_A)/5 (Eqs. 12, 14). "
                 "Tangential, rolling, twisting: symmetric cycles ±x_U at fixed F_N, closed form of the "
                 "Masing loop (<code>masing.symmetric_loop_energy</code>). Both checked against the "
                 "numerical work integral of the single-contact lab. Energies in 10<sup>−18</sup> J (aJ).</p>"
                 "<table><tr><th>F_N (nN)</th><th class='l'>mode</th><th class='l'>cycle</th>"
                 "<th>closed form (aJ)</th><th>lab (aJ)</th><th>rel. difference</th></tr>")
    for F in table_forces:
        for r in cycle_energies(m, float(F)):
            parts.append(f"<tr><td>{fmt_number(r['F_N'] / 1e-9)}</td><td class='l'>{_e(r['mode'])}</td>"
                         f"<td class='l'>{_e(r['cycle'])}</td><td>{fmt_number(r['closed'] / 1e-18)}</td>"
                         f"<td>{fmt_number(r['lab'] / 1e-18)}</td><td>{r['rel_diff']:.1e}</td></tr>")
    parts.append("</table>")
    parts.append("<p class='small'>Regenerate: <code>adhesio report --material "
                 f"{_e(m.name)} -o report.html</code>. Verification of the paper's limestone numbers: "
                 "<code>adhesio verify</code>.</p></body></html>")
    return "\n".join(parts)


def write_report(material, path, forces=None, figure_forces=None,
                 stress_range=FIG.DEFAULT_STRESS_RANGE, progress=None) -> Path:
    """Write the report to ``path`` atomically (its folder must exist and be writable)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ParameterError("--output", str(path), "a file name, not a folder")
    if not parent.is_dir():
        raise ParameterError("--output", str(path), "a file in an existing folder",
                             f"{parent} does not exist")
    if not FIG.writable(parent):
        raise ParameterError("--output", str(path), "a file in a writable folder")
    text = build_html(material, forces, figure_forces, stress_range, progress)
    return FIG.write_text_atomic(path, text)


__all__ = ["build_html", "write_report", "cycle_energies", "normal_loop_energy", "parameter_rows"]
_ = math
