"""The paper's Figs. 5-10, computed by the library and drawn in the paper's units.

Every curve comes from the contact-law library: the normal, tangential, rolling and twisting
paths from the single-contact lab (:class:`adhesio.contact.tomas.lab.ContactLab`, i.e. the very kernel
the DEM engine calls), the limit lines from the equation functions of :mod:`adhesio.contact`, and
the limits of Fig. 10 from :func:`adhesio.contact.tomas.limits.limits_table`.  Nothing here evaluates a
contact law of its own.

:func:`figure_data` returns the data of one figure as a dict of SI arrays (so tests can check the
plotted curves against the library at sample points); :func:`draw` turns it into a matplotlib
figure in the paper's units and sign convention (nm, nN, 10^-17 N m; compression positive);
:func:`write_figures` writes them all atomically.

Normal forces of Figs. 6-9.  The paper does not state them; it quotes the contact radius
r_K = 6-14 nm (Fig. 7 caption).  By default the pre-consolidation forces F_N,U are the forces on
the yield limit (Eq. 7 with r_K^2 = r_1,2 h_K, i.e. Eq. 23 inverted) at r_K = 6, 8.67, 11.33 and
14 nm -- for limestone 20.4, 37.2, 59.9 and 123 nN (see :func:`default_forces`).  Fig. 10 uses the
macroscopic stress range 1-50 kPa with F_N = sigma d^2 (Sect. 3.7).
"""
from __future__ import annotations

import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from .contact.tomas import masing
from .contact.tomas.adhesion import adhesion_force_linear, adhesion_force_nonlinear
from .contact.tomas.lab import ContactLab, cycle
from .contact.tomas.limits import limits_at, limits_table
from .contact.tomas.normal import adhesion_limit_force, hertz_force, yield_limit_force
from .errors import ParameterError

#: contact radii that set the default F_N,U of Figs. 6-9 (Fig. 7 caption: r_K = 6-14 nm)
DEFAULT_RK_RANGE = (6e-9, 14e-9)
#: macroscopic stress range of Fig. 10 (Sect. 3.7) [Pa]
DEFAULT_STRESS_RANGE = (1e3, 50e3)
N_SEG = 240                         # lab samples per path segment

# paper units: value_in_unit = SI / scale
NM, NN, M17, E4, E3 = 1e-9, 1e-9, 1e-17, 1e-4, 1e-3

FORMATS = ("png", "svg", "pdf")
#: resolutions of PNG files [dots per inch]: print quality is 300-600; 1200 keeps the largest
#: figure about 63 Mpx (a quarter GiB of RGBA), a 20000-dpi one would need 70 GiB
DPI_RANGE = (10, 1200)
#: the largest figure size [inch] of the draw_* functions (Fig. 10's)
LARGEST_FIGURE = (6.8, 6.4)


def max_pixels(dpi) -> float:
    """Pixels of the largest figure at ``dpi``."""
    return LARGEST_FIGURE[0] * LARGEST_FIGURE[1] * float(dpi) ** 2


# ----------------------------------------------------------------------------- load choice
def force_at_contact_radius(material, r_K):
    """F_N on the yield limit at contact radius r_K [N]: Eq. 7 at h_K = r_K^2 / r_1,2 (Eq. 23)."""
    m = material
    r_K = np.asarray(r_K, dtype=float)
    return yield_limit_force(r_K * r_K / m.r12, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0)


def default_forces(material, n: int = 4):
    """The default pre-consolidation forces F_N,U of Figs. 6-9 [N].

    ``n`` forces whose contact radii are evenly spaced over r_K = 6-14 nm (the range the paper
    quotes for limestone, Fig. 7 caption; 20.4-123 nN for limestone).  For a material whose
    yield force lies above the force at 6 nm, the range starts just above the yield force
    (by 5 % of |F_N,Y| + F_H0) and spans the same ratio of (F_N + F_H0) as for r_K = 6-14 nm
    (i.e. of r_K^2), so that every contact is elastic-plastic and the curves stay distinct."""
    m = material
    r = np.linspace(DEFAULT_RK_RANGE[0], DEFAULT_RK_RANGE[1], n)
    F = np.asarray(force_at_contact_radius(m, r), dtype=float)
    floor = m.F_N_yield + 0.05 * (abs(m.F_N_yield) + m.F_H0)
    if F[0] >= floor:
        return F
    # same radii ratio, shifted to start at the floor: F + F_H0 ~ r_K^2 (Eq. 23)
    x = (floor + m.F_H0) * (r / r[0]) ** 2
    return x - m.F_H0


def _forces(material, forces):
    if forces is None:
        return default_forces(material)
    F = np.sort(np.atleast_1d(np.asarray(forces, dtype=float)))
    if F.size == 0:
        raise ParameterError("F_N", list(F), "at least one normal force")
    if not np.all(np.isfinite(F)):
        raise ParameterError("F_N", list(F), "finite forces")
    if F[0] <= material.F_N_yield:
        raise ParameterError("F_N", float(F[0]), f"(F_N,Y, inf) = ({material.F_N_yield:.4g} N, inf)",
                             "Figs. 6-9 need contacts loaded beyond the yield point Y")
    return F


def _preloaded_lab(material, F_NU, n=60):
    """A lab contact loaded along Eq. 3 and the yield limit to U at F_N,U, and its h_U."""
    lim = limits_at(material, F_NU)
    lab = ContactLab(material)
    lab.drive(h=np.linspace(lim["h_U"] / n, lim["h_U"], n))
    return lab, lim


# ----------------------------------------------------------------------------- data
def data_fig5(material, forces=None, **_):
    """Fig. 5: the complete normal path of one contact (approach, jump-in, Hertz, Y, Y-U,
    unload to A, reload to U, unload to A, detachment)."""
    m = material
    F_NU = float(_forces(m, forces)[-1])
    lim = limits_at(m, F_NU)
    h_U, h_A = lim["h_U"], lim["h_A"]
    h_start = -1.5 * m.a0
    h_end = h_A - 1.5 * m.a0
    h_zoom = max(3.0 * m.h_yield, 0.01e-9)       # dense sampling near the jump-in and Y (inset)
    if h_zoom < h_U:
        path = cycle(h_start, 0.0, 2.5 * h_zoom, h_U, h_A, h_U, h_A, h_end, n=N_SEG) \
            if 2.5 * h_zoom < h_U else cycle(h_start, 0.0, h_U, h_A, h_U, h_A, h_end, n=N_SEG)
    else:
        path = cycle(h_start, h_U, h_A, h_U, h_A, h_end, n=N_SEG)
    res = ContactLab(m).drive(h=path)
    if forces is None:
        r_K = math.sqrt(m.r12 * h_U)
        note = (f"U: the largest default force,\non the yield limit at $r_K$ = {r_K / NM:.0f} nm (the paper\n"
                f"gives no $F_{{N,U}}$; it quotes $r_K$ = 6–14 nm)")
    else:
        note = "U: the largest of the forces\nasked for (--fn / --fn-range)"
    return {"h": res.h, "F_N": res.F_N, "branch": res.branch,
            "Y": (m.h_yield, m.F_N_yield), "U": (h_U, F_NU), "A": (h_A, lim["F_A"]),
            "jump_in": (0.0, -m.F_H0), "F_NU": F_NU, "F_NU_note": note, "material": m.name,
            "forces": [float(f) for f in _forces(m, forces)]}


def data_fig6(material, forces=None, **_):
    """Fig. 6: unload/reload loops for several F_N,U with their secant stiffness, the yield
    limit (Eq. 7), the adhesion limit (Eq. 11) and the Hertz branch (Eq. 3)."""
    m = material
    F = _forces(m, forces)
    loops = []
    for F_NU in F:
        lim = limits_at(m, float(F_NU))
        h_U, h_A = lim["h_U"], lim["h_A"]
        lab = ContactLab(m)
        res = lab.drive(h=cycle(0.0, h_U, h_A, h_U, n=N_SEG))
        sl = slice(N_SEG - 1, None)          # from U: unload to A, reload to U
        # detachment beyond A (Eq. 15): a second contact unloaded past A to 1.5 a0 of separation
        det = ContactLab(m).drive(h=cycle(0.0, h_U, h_A, h_A - 1.5 * m.a0, n=N_SEG))
        ds = slice(2 * N_SEG - 1, None)
        loops.append({"F_NU": float(F_NU), "h": res.h[sl], "F_N": res.F_N[sl],
                      "branch": res.branch[sl], "h_U": h_U, "h_A": h_A, "F_A": lim["F_A"],
                      "k_secant": lim["k_unload_secant"],
                      "h_detach": det.h[ds], "F_detach": det.F_N[ds]})
    h_max = 1.08 * loops[-1]["h_U"]
    h_yl = np.linspace(m.h_yield, h_max, 100)
    h_hz = np.linspace(0.0, m.h_yield, 50)
    h_al = np.linspace(0.0, 1.15 * loops[-1]["h_A"], 100)
    return {"loops": loops,
            "yield_limit": (h_yl, yield_limit_force(h_yl, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0)),
            "adhesion_limit": (h_al, adhesion_limit_force(h_al, m.r12, m.p_vdw, m.F_H0)),
            "hertz": (h_hz, hertz_force(h_hz, m.E_star, m.r12, m.F_H0)),
            "Y": (m.h_yield, m.F_N_yield), "material": m.name}


def data_adhesion(material, forces=None, **_):
    """F_H(F_N,U): linear Eq. 17 against non-linear Eq. 16, and the pull-off force the lab
    measures at A after unloading from each F_N,U of Fig. 6."""
    m = material
    F = _forces(m, forces)
    F_N = np.linspace(max(m.F_N_yield, 0.0), 1.2 * F[-1], 200)
    lab_pts = []
    for F_NU in F:
        lim = limits_at(m, float(F_NU))
        res = ContactLab(m).drive(h=cycle(0.0, lim["h_U"], lim["h_A"], n=N_SEG))
        lab_pts.append(-float(res.F_N[-1]))
    return {"F_N": F_N, "F_H_linear": adhesion_force_linear(F_N, m.F_H0, m.kappa),
            "F_H_nonlinear": adhesion_force_nonlinear(F_N, m), "F_NU_lab": F,
            "F_H_lab": np.array(lab_pts), "F_H0": m.F_H0, "kappa": m.kappa, "material": m.name}


_DOF = {  # name -> (lab keyword, output attribute, limit key, limit-displacement key, law)
    "fig7": ("delta", "F_T", "F_T_C", "delta_C", masing.TANGENTIAL_LAW),
    "fig8": ("gamma", "M_R", "M_R_C", "gamma_C", masing.ROLLING_LAW),
    "fig9": ("phi", "M_to", "M_to_C", "phi_C", masing.TWISTING_LAW),
}

#: the loop of Figs. 7-9 is a symmetric cycle of this amplitude (in units of x_C) at the largest F_N
LOOP_AMPLITUDE = 1.2
#: first-loading curves run to this multiple of the largest x_C
CURVE_EXTENT = 1.3


def _data_hysteretic(name, material, forces=None, **_):
    key, attr, lim_key, x_key, law = _DOF[name]
    m = material
    F = _forces(m, forces)
    curves = []
    lims = [limits_at(m, float(f)) for f in F]
    x_end = CURVE_EXTENT * max(l[x_key] for l in lims)
    for F_N, lim in zip(F, lims):
        lab, _ = _preloaded_lab(m, float(F_N))
        x = np.linspace(0.0, x_end, 2 * N_SEG)
        res = lab.drive(h=np.full(x.size, lim["h_U"]), **{key: x})
        curves.append({"F_N": float(F_N), "x": x, "X": getattr(res, attr),
                       "X_C": lim[lim_key], "x_C": lim[x_key], "slip": res.slip[
                           {"fig7": "tangential", "fig8": "rolling", "fig9": "twisting"}[name]]})
    # one full load / unload / reload loop at the largest normal force
    lim = lims[-1]
    amp = LOOP_AMPLITUDE * lim[x_key]
    lab, _ = _preloaded_lab(m, float(F[-1]))
    xl = cycle(0.0, amp, -amp, amp, n=N_SEG)
    res = lab.drive(h=np.full(xl.size, lim["h_U"]), **{key: xl})
    dof = {"fig7": "tangential", "fig8": "rolling", "fig9": "twisting"}[name]
    loop = {"F_N": float(F[-1]), "x": xl, "X": getattr(res, attr), "X_C": lim[lim_key],
            "x_C": lim[x_key], "amplitude": amp,
            "dissipated": float(res.dissipated[dof][-1] - res.dissipated[dof][N_SEG - 1]),
            "closed_form": float(masing.symmetric_loop_energy(law, lim[lim_key], lim[x_key], amp))}
    out = {"curves": curves, "loop": loop, "law": law, "material": m.name, "r": m.r}
    if name == "fig7":
        out["delta_0"] = [l["delta_C"] / 1.5 for l in lims]       # Eq. 27 (Sect. 3.3)
    return out


def data_fig7(material, forces=None, **kw):
    """Fig. 7: tangential force-displacement F_T(delta) for several F_N (Eqs. 28-30)."""
    return _data_hysteretic("fig7", material, forces, **kw)


def data_fig8(material, forces=None, **kw):
    """Fig. 8: rolling moment-rolling angle M_R(gamma) for several F_N (Eqs. 38-43)."""
    return _data_hysteretic("fig8", material, forces, **kw)


def data_fig9(material, forces=None, **kw):
    """Fig. 9: twisting moment-twist angle M_to(phi) for several F_N (Eqs. 49, 53, 54)."""
    return _data_hysteretic("fig9", material, forces, **kw)


def particle_diameter(material):
    """d of the macroscopic relation sigma = F_N / d^2: 2 r (= d for equal spheres)."""
    return 2.0 * material.r


def data_fig10(material, stress_range=DEFAULT_STRESS_RANGE, n=80, **_):
    """Fig. 10: F_H (Eq. 17), F_T,C,H (25), M_R,C,H (37), M_to,C,H (46) against F_N = sigma d^2."""
    m = material
    lo, hi = stress_range
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ParameterError("stress range", f"{lo}:{hi}", "0 < min < max")
    d = particle_diameter(m)
    sigma = np.geomspace(lo, hi, n) if hi / lo > 20 else np.linspace(lo, hi, n)
    F_N = sigma * d * d
    table = limits_table(m, F_N)["points"]
    col = {k: np.array([p[k] for p in table]) for k in ("F_H_linear", "F_T_C", "M_R_C", "M_to_C")}
    return {"sigma": sigma, "F_N": F_N, "d": d, **col, "F_N_yield": m.F_N_yield, "material": m.name}


# ----------------------------------------------------------------------------- drawing
def _style(ax, xlabel, ylabel):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, color="0.88", linewidth=0.6)
    ax.axhline(0.0, color="0.3", linewidth=0.7)
    ax.axvline(0.0, color="0.3", linewidth=0.7)


def _new_figure(size=(6.8, 4.8)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.add_subplot()


#: the colours of the forces F_N (F_N,U) of Figs. 5-9, by rank among the figure's forces (the
#: same list in every figure of a run, so one force has one colour throughout); no reference
#: line or branch of the figures uses one of them
FORCE_COLORS = ("#1f77b4", "#ff7f0e", "#d62728", "#9467bd", "#17becf", "#bcbd22")
#: colours of what is not a force: the Hertz branch, the quantities of Figs. 6b and 10
_HERTZ_COLOR, _BROWN = "#2ca02c", "#8c564b"


def force_colors(forces) -> dict:
    """{F_N: colour} of the forces of a run of the figures (sorted, as :func:`figure_data`
    uses them): the colours of :data:`FORCE_COLORS` by rank, or, for more forces than those,
    as many distinct colours of the viridis map."""
    F = sorted(float(f) for f in np.atleast_1d(forces))
    if len(F) <= len(FORCE_COLORS):
        cols = FORCE_COLORS[:len(F)]
    else:
        from matplotlib import colormaps
        from matplotlib.colors import to_hex

        cols = [to_hex(c) for c in colormaps["viridis"](np.linspace(0.0, 0.92, len(F)))]
    return dict(zip(F, cols))


#: the branches of the normal path (Fig. 5): colour (None: the colour of its force), line style
_BRANCH_STYLE = {"approach": ("0.45", "-", "approach, Eq. 1"),
                 "elastic": (_HERTZ_COLOR, "-", "Hertz, Eq. 3 (R1)"),
                 "plastic": ("k", "-", "yield limit Y–U, Eq. 7"),
                 "unload": (None, "-", "unloading U–A, Eq. 12"),
                 "reload": (None, "--", "reloading A–U, Eq. 14"),
                 "detached": (None, ":", "detachment, Eq. 15 (R3)")}


def _plot_branches(ax, h, F, br, force_color, lw=1.8, labels=True):
    seen = set()
    start = 0
    for k in range(1, len(h) + 1):
        if k == len(h) or br[k] != br[start]:
            b = br[start]
            s = slice(max(start - 1, 0), k)
            color, ls, label = _BRANCH_STYLE[b]
            ax.plot(h[s], F[s], color=color or force_color, lw=lw, ls=ls,
                    label=None if (b in seen or not labels) else label)
            seen.add(b)
            start = k


def draw_fig5(d):
    fig, ax = _new_figure()
    h, F = d["h"] / NM, d["F_N"] / NN
    fc = force_colors(d["forces"])[d["F_NU"]]
    _plot_branches(ax, h, F, d["branch"], fc)
    for key, off in (("U", (-14, 2)), ("A", (6, -6)), ("Y", (6, -12))):
        x, y = d[key]
        ax.plot(x / NM, y / NN, "o", color="k", ms=5, zorder=5)
        ax.annotate(key, (x / NM, y / NN), textcoords="offset points", xytext=off, fontsize=11,
                    fontweight="bold")
    _style(ax, r"centre approach $h_K$ (nm)", r"normal force $F_N$ (nN)"
           "\n(compression +, tension −)")
    ax.set_title(f"Fig. 5 – normal force–displacement ($F_{{N,U}}$ = {d['F_NU'] / NN:.0f} nN)\n"
                 f"{d['material']}", fontsize=10)
    # the note stands in the empty lower left: under the legend, left of h_K = 0 and the detachment
    ax.text(0.01, 0.02, d.get("F_NU_note", ""), transform=ax.transAxes, ha="left", va="bottom",
            fontsize=7, color="0.3")
    ax.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 0.2))
    # inset: the neighbourhood of the jump-in and of Y
    hy, Fy = d["Y"]
    span = max(3 * hy, 0.01 * NM)
    ins = ax.inset_axes([0.08, 0.6, 0.36, 0.33])
    _plot_branches(ins, h, F, d["branch"], fc, lw=1.3, labels=False)
    ins.plot(hy / NM, Fy / NN, "ko", ms=4, zorder=5)
    ins.annotate("Y", (hy / NM, Fy / NN), textcoords="offset points", xytext=(5, -9), fontsize=9,
                 fontweight="bold")
    ins.plot(0, d["jump_in"][1] / NN, "ks", ms=3, zorder=5)
    ins.annotate(r"jump-in $-F_{H0}$", (0, d["jump_in"][1] / NN), textcoords="offset points",
                 xytext=(5, -11), fontsize=7)
    ins.axhline(0, color="0.3", lw=0.6)
    ins.axvline(0, color="0.3", lw=0.6)
    x0, x1 = -span, 2.5 * span
    ins.set_xlim(x0 / NM, x1 / NM)
    sel = (d["h"] >= x0) & (d["h"] <= x1) & np.isin(d["branch"], ["approach", "elastic", "plastic"])
    F_H0 = -d["jump_in"][1] / NN
    lo = 1.5 * F[sel].min() if np.any(sel) else -2.2 * F_H0
    ins.set_ylim(min(lo, -2.2 * F_H0), max(3.0 * F_H0, 2.0 * abs(Fy / NN)))
    ins.set_title("zoom: jump-in, Hertz branch and yield point Y", fontsize=7)
    ins.tick_params(labelsize=7)
    return fig


def draw_fig6(d):
    from matplotlib.lines import Line2D

    fig, ax = _new_figure(size=(7.2, 5.2))
    colors = force_colors([L["F_NU"] for L in d["loops"]])
    for L in d["loops"]:
        c = colors[L["F_NU"]]
        h, F, br = L["h"] / NM, L["F_N"] / NN, np.asarray(L["branch"])
        k_A = int(np.argmin(F))                       # the loop turns at A
        ax.plot(h[:k_A + 1], F[:k_A + 1], color=c, lw=1.7, ls="-")            # unload U-A
        ax.plot(h[k_A:], F[k_A:], color=c, lw=1.4, ls="--")                   # reload A-U
        ax.plot(L["h_detach"] / NM, L["F_detach"] / NN, color=c, lw=1.1, ls=":")  # detachment
        ax.plot([L["h_A"] / NM, L["h_U"] / NM], [L["F_A"] / NN, L["F_NU"] / NN], ls=(0, (1, 3)),
                color="0.35", lw=0.9)
        xm = 0.5 * (L["h_A"] + L["h_U"]) / NM
        ym = 0.5 * (L["F_A"] + L["F_NU"]) / NN
        ax.annotate(f"{L['k_secant']:.0f} N/m", (xm, ym), textcoords="offset points",
                    xytext=(8, -12), fontsize=8, color=c,
                    bbox=dict(fc="white", ec="none", alpha=0.85, pad=0.5))
    h, F = d["yield_limit"]
    ax.plot(h / NM, F / NN, color="k", lw=1.3, ls="--", label="yield limit, Eq. 7")
    h, F = d["adhesion_limit"]
    ax.plot(h / NM, F / NN, color="0.45", lw=1.3, ls="-.", label="adhesion limit, Eq. 11")
    # the Hertz branch (d["hertz"], up to h_K,Y of a few pm) is not drawn: at this scale it is
    # a dot at the origin; Fig. 5's inset shows it
    handles, labels = ax.get_legend_handles_labels()
    handles = [Line2D([], [], color=colors[L["F_NU"]], lw=2.5) for L in d["loops"]] + [
        Line2D([], [], color="0.2", lw=1.7, ls="-"), Line2D([], [], color="0.2", lw=1.4, ls="--"),
        Line2D([], [], color="0.2", lw=1.1, ls=":"),
        Line2D([], [], color="0.35", lw=0.9, ls=(0, (1, 3)))] + handles
    labels = [rf"$F_{{N,U}}$ = {L['F_NU'] / NN:.0f} nN" for L in d["loops"]] + [
        "unloading U→A, Eq. 12", "reloading A→U, Eq. 14", "detachment beyond A, Eq. 15 (R3)",
        "secant U–A, labelled with its stiffness"] + labels
    _style(ax, r"centre approach $h_K$ (nm)", r"normal force $F_N$ (nN)")
    ax.set_title(f"Fig. 6 – unloading/reloading loops and detachment\n{d['material']}", fontsize=10)
    ax.legend(handles, labels, fontsize=7.5, loc="upper left", ncol=2)
    return fig


def draw_adhesion(d):
    fig, ax = _new_figure()
    ax.plot(d["F_N"] / NN, d["F_H_linear"] / NN, lw=1.8, color="k",
            label=r"linear, Eq. 17: $(1+\kappa)F_{H0}+\kappa F_N$")
    ax.plot(d["F_N"] / NN, d["F_H_nonlinear"] / NN, lw=1.8, ls="--", color=_BROWN,
            label="non-linear, Eq. 16 (R8)")
    colors = force_colors(d["F_NU_lab"])
    for F_NU, F_H in zip(d["F_NU_lab"], d["F_H_lab"]):       # each force in its colour
        ax.plot(F_NU / NN, F_H / NN, "o", ms=6, color=colors[float(F_NU)], mec="k", zorder=5)
    ax.plot([], [], "o", ms=6, color="0.5", mec="k", label=r"lab: $-F_N(A)$ after unloading from $F_{N,U}$")
    ax.axhline(d["F_H0"] / NN, color="0.5", lw=0.9, ls=":", label=r"$F_{H0}$")
    _style(ax, r"pre-consolidation force $F_{N,U}$ (nN)", r"adhesion force $F_H$ (nN)")
    ax.set_title(f"Load-dependent adhesion force (κ = {d['kappa']:.3f})\n{d['material']}", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    return fig


_HYST_AXES = {
    "fig7": (NM, NN, r"tangential displacement $\delta$ (nm)", r"tangential force $F_T$ (nN)",
             "Fig. 7 – tangential force, Eqs. 28–30", r"$F_{T,C,H}$", r"$\delta_{C,H}$"),
    "fig8": (E4, M17, r"rolling angle $\gamma$ ($10^{-4}$ rad)",
             r"rolling moment $M_R$ ($10^{-17}$ N m)", "Fig. 8 – rolling resistance, Eqs. 38–43",
             r"$M_{R,C,H}$", r"$\gamma_{C,H}$"),
    "fig9": (E3, M17, r"twist angle $\varphi$ ($10^{-3}$ rad)",
             r"twisting moment $M_{to}$ ($10^{-17}$ N m)", "Fig. 9 – twisting moment, Eqs. 49, 53, 54",
             r"$M_{to,C,H}$", r"$\varphi_{C,H}$"),
}


def _draw_hysteretic(name, d):
    xs, ys, xl, yl, title, Xname, xname = _HYST_AXES[name]
    fig, ax = _new_figure()
    colors = force_colors([c["F_N"] for c in d["curves"]])
    for c in d["curves"]:
        col = colors[c["F_N"]]
        ax.plot(c["x"] / xs, c["X"] / ys, color=col, lw=1.7, label=rf"$F_N$ = {c['F_N'] / NN:.0f} nN")
        ax.plot(c["x_C"] / xs, c["X_C"] / ys, "o", color="0.55", ms=6, zorder=5)
    ax.plot([], [], "o", color="0.55", label=f"limit ({xname}, {Xname})")
    L = d["loop"]
    ax.plot(L["x"] / xs, L["X"] / ys, color=colors[L["F_N"]], lw=1.0, ls="--",
            label=rf"load/unload/reload, $F_N$ = {L['F_N'] / NN:.0f} nN")
    for sgn in (1, -1):
        ax.axhline(sgn * L["X_C"] / ys, color="0.6", lw=0.8, ls=":")
    if name == "fig9":
        # Sect. 3.5: the elastic part "can be approached as linear relation", M_to = k_to,H0 phi
        for c in d["curves"]:
            k0 = 3.0 * c["X_C"] / c["x_C"]                     # Eq. 52: phi_C,H = 3 M_to,C,H / k_to,H0
            x = np.linspace(0.0, c["X_C"] / k0, 20)
            ax.plot(x / xs, k0 * x / ys, color=colors[c["F_N"]], lw=1.0, ls=":")
        ax.plot([], [], color="0.3", lw=1.0, ls=":",
                label=r"linear approximation $k_{to,H0}\varphi$ (Sect. 3.5)")
    if name == "fig8":
        r = d["r"]
        sec = ax.secondary_yaxis("right", functions=(lambda M: M * M17 / r / NN,
                                                      lambda Fr: Fr * NN * r / M17))
        sec.set_ylabel(r"rolling resistance $F_R = M_R/r$ (nN)")
    _style(ax, xl, yl)
    ax.set_title(f"{title}\n{d['material']}", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    return fig


def draw_fig7(d):
    return _draw_hysteretic("fig7", d)


def draw_fig8(d):
    return _draw_hysteretic("fig8", d)


def draw_fig9(d):
    return _draw_hysteretic("fig9", d)


def draw_fig10(d):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.8, 6.4), layout="constrained")
    top, bot = fig.subplots(2, 1, sharex=True)
    F = d["F_N"] / NN
    below = d["F_N"][0] < d["F_N_yield"]
    # none of these is a force of Figs. 5-9: no colour of FORCE_COLORS
    top.plot(F, d["F_H_linear"] / NN, lw=1.8, color="k",
             label=r"adhesion $F_H$, Eq. 17" + (r" ($F_{H0}$ below yield, R7)" if below else ""))
    top.plot(F, d["F_T_C"] / NN, lw=1.8, ls="--", color=_BROWN, label=r"sliding limit $F_{T,C,H}$, Eq. 25")
    bot.plot(F, d["M_R_C"] / M17, lw=1.8, color=_HERTZ_COLOR, label=r"rolling limit $M_{R,C,H}$, Eq. 37")
    bot.plot(F, d["M_to_C"] / M17, lw=1.8, ls="-.", color="0.35",
             label=r"twisting limit $M_{to,C,H}$, Eq. 46")
    for ax in (top, bot):
        if below and d["F_N_yield"] < d["F_N"][-1]:
            ax.axvline(d["F_N_yield"] / NN, color="0.5", lw=0.8, ls=":")
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=8, loc="upper left")
    _style(top, "", r"force (nN)")
    _style(bot, r"normal force $F_N$ (nN)", r"moment ($10^{-17}$ N m)")
    dd = d["d"]
    sec = top.secondary_xaxis("top", functions=(lambda f: f * NN / dd ** 2 / 1e3,
                                                lambda s: s * 1e3 * dd ** 2 / NN))
    sec.set_xlabel(r"macroscopic stress $\sigma \approx F_N/d^2$ (kPa)")
    bot.set_xlim(F[0], F[-1])
    top.set_title(f"Fig. 10 – adhesion and friction limits (d = {dd * 1e6:.3g} µm)\n"
                  f"{d['material']}", fontsize=10)
    return fig


# ----------------------------------------------------------------------------- registry
FIGURES = {
    # name: (data function, draw function, file stem, caption)
    "fig5": (data_fig5, draw_fig5, "fig05_normal",
             "Normal force–displacement: approach, jump-in, Hertz, Y, yield limit to U, "
             "unloading to A, reloading, detachment"),
    "fig6": (data_fig6, draw_fig6, "fig06_unload_reload",
             "Unloading/reloading loops for several pre-consolidation forces with secant "
             "stiffness, adhesion limit (Eq. 11) and yield limit (Eq. 7)"),
    "adhesion": (data_adhesion, draw_adhesion, "fig06b_adhesion_force",
                 "Adhesion force F_H(F_N,U): linear Eq. 17 against non-linear Eq. 16"),
    "fig7": (data_fig7, draw_fig7, "fig07_tangential",
             "Tangential force–displacement with Coulomb limits and one load/unload/reload loop"),
    "fig8": (data_fig8, draw_fig8, "fig08_rolling",
             "Rolling moment–rolling angle with limits and one load/unload/reload loop"),
    "fig9": (data_fig9, draw_fig9, "fig09_twisting",
             "Twisting moment–twist angle with limits and one load/unload/reload loop"),
    "fig10": (data_fig10, draw_fig10, "fig10_friction_limits",
              "F_H, F_T,C,H, M_R,C,H and M_to,C,H against F_N over 1–50 kPa"),
}


def figure_data(name: str, material, forces=None, stress_range=DEFAULT_STRESS_RANGE) -> dict:
    """The data of figure ``name`` (a key of :data:`FIGURES`) as a dict of SI arrays."""
    if name not in FIGURES:
        raise ParameterError("figure", name, "one of " + ", ".join(FIGURES))
    return FIGURES[name][0](material, forces=forces, stress_range=stress_range)


def draw(name: str, data: dict):
    """The matplotlib Figure of ``name`` from its :func:`figure_data`."""
    return FIGURES[name][1](data)


def writable(folder) -> bool:
    """True if a file can be created in ``folder`` (tried for real: root ignores permissions
    but not read-only file systems; the probe file is removed at once)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".adhesio-probe-", dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(tmp)
    return True


def _check_out_dir(out, create=False):
    """The output folder: an existing writable folder, or (``create``) a new folder whose parent
    exists and is writable -- it is created by :func:`make_out_dir` only once everything has
    been computed, so a failure leaves nothing behind."""
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            raise ParameterError("--out", str(out), "a folder", "it is a file")
        if not writable(out):
            raise ParameterError("--out", str(out), "a writable folder")
        return out
    parent = out.parent if str(out.parent) else Path(".")
    if not create:
        raise ParameterError("--out", str(out), "an existing folder")
    if not parent.is_dir():
        raise ParameterError("--out", str(out), "a new folder in an existing one",
                             f"{parent} does not exist")
    if not writable(parent):
        raise ParameterError("--out", str(out), "a folder that can be created",
                             f"{parent} is not writable")
    return out


def make_out_dir(out):
    """Create the (checked) output folder if needed (one level, like mkdir)."""
    out = Path(out)
    out.mkdir(exist_ok=True)
    return out


def _umask_mode():
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _write_atomic(path, mode, write):
    """Call ``write(fh)`` on a temporary file in the same folder as ``path``, then rename it
    over ``path``: readers never see a half-written file, and a failure leaves nothing behind."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **({"encoding": "utf-8"} if "b" not in mode else {})) as fh:
            write(fh)
        os.chmod(tmp, _umask_mode())          # mkstemp makes 0600; an output is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def save_atomic(fig, path, fmt, dpi=150):
    """Write ``fig`` to ``path`` through a temporary file in the same folder, then rename."""
    return _write_atomic(path, "wb", lambda fh: fig.savefig(
        fh, format=fmt, dpi=dpi, metadata={"Software": None} if fmt == "png" else None))


def write_text_atomic(path, text):
    """Write a text file through a temporary file in the same folder, then rename."""
    return _write_atomic(path, "w", lambda fh: fh.write(text))


def warm_up(material):
    """Pay the one-time costs of a run before the first figure: compile (or load from numba's
    cache) the kernels the figures call, with the argument types they call them with, and load
    matplotlib's fonts and mathtext by laying out a small figure.  Afterwards every figure costs
    about the same, so an ETA taken after the first one holds."""
    m = material
    lim = limits_at(m, 2.0 * max(m.F_N_yield, 0.0) + m.F_H0)
    h = cycle(0.0, lim["h_U"], lim["h_A"], n=2)
    ContactLab(m).drive(h=h, delta=np.zeros(h.size), gamma=np.zeros(h.size), phi=np.zeros(h.size))
    x = np.linspace(m.h_yield, 2.0 * m.h_yield, 3)
    yield_limit_force(x, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0)
    adhesion_limit_force(x, m.r12, m.p_vdw, m.F_H0)
    hertz_force(x, m.E_star, m.r12, m.F_H0)
    F = np.linspace(max(m.F_N_yield, 0.0), 2.0 * max(m.F_N_yield, 0.0) + m.F_H0, 3)
    adhesion_force_linear(F, m.F_H0, m.kappa)
    adhesion_force_nonlinear(F, m)
    masing.symmetric_loop_energy(masing.TANGENTIAL_LAW, lim["F_T_C"], lim["delta_C"],
                                 lim["delta_C"])
    fig, ax = _new_figure()
    ax.plot([0.0, 1.0], [0.0, 1.0], label=r"$F_{N,U}$ = 1 nN")
    ax.inset_axes([0.1, 0.6, 0.3, 0.3]).set_title("zoom", fontsize=7)
    _style(ax, r"centre approach $h_K$ (nm)", r"moment ($10^{-17}$ N m)")
    ax.set_title("warm-up – κ µ\nmaterial", fontsize=10)
    ax.legend(fontsize=8)
    fig.draw_without_rendering()


#: an ETA shorter than this [s] is not printed: it would only say "now"
ETA_MIN = 1.0


def eta(elapsed: float, done: int, total: int) -> float | None:
    """Seconds left after ``done`` of ``total`` figures took ``elapsed`` seconds, or None when
    nothing is known yet (no figure done) or it is below :data:`ETA_MIN`.

    After :func:`warm_up` every figure costs about the same (tens of milliseconds: the same
    lab paths, one figure each), so the figures done measure the ones left; the one-time
    costs that made a first figure seem a hundred times dearer are paid before it."""
    if done <= 0 or done >= total:
        return None
    left = elapsed / done * (total - done)
    return left if left >= ETA_MIN else None


def render_all(material, forces=None, stress_range=DEFAULT_STRESS_RANGE, names=None, progress=None):
    """Compute and draw every figure; returns {name: (data, Figure)} (nothing written).

    With ``progress``, the one-time costs (kernels, fonts) are paid first (:func:`warm_up`),
    and the progress lines from the second figure on carry an ETA from the figures so far
    (:func:`eta`; none while it is under a second)."""
    out = {}
    todo = list(names or FIGURES)
    if progress:
        progress("compiling the kernels and loading matplotlib ...")
        warm_up(material)
    t0 = time.perf_counter()
    for k, name in enumerate(todo):
        if progress:
            left = eta(time.perf_counter() - t0, k, len(todo))
            progress(f"computing {name} ... (figure {k + 1}/{len(todo)}"
                     + (f", ETA {left:.0f} s)" if left is not None else ")"))
        data = figure_data(name, material, forces, stress_range)
        out[name] = (data, draw(name, data))
    return out


def write_rendered(rendered, out_dir, fmt="png", progress=None, dpi=150):
    """Write figures from :func:`render_all` into ``out_dir`` (each atomically)."""
    out = make_out_dir(out_dir)
    paths = []
    for name, (_, fig) in rendered.items():
        path = out / f"{FIGURES[name][2]}.{fmt}"
        save_atomic(fig, path, fmt, dpi=dpi)
        if progress:
            progress(f"wrote {path}")
        paths.append(path)
    return paths


def write_figures(material, out_dir, fmt="png", forces=None, stress_range=DEFAULT_STRESS_RANGE,
                  names=None, progress=None, dpi=150, create=True):
    """Write the figures into ``out_dir``; returns the paths.

    ``out_dir`` must be a writable folder, or (``create``) a new one inside an existing writable
    folder.  All figures are computed and drawn before the folder is created and the first file
    is written, and each file goes to a temporary name and is renamed, so a failure leaves no
    half-written file."""
    if fmt not in FORMATS:
        raise ParameterError("--format", fmt, " | ".join(FORMATS))
    _check_out_dir(out_dir, create=create)
    rendered = render_all(material, forces, stress_range, names, progress)
    return write_rendered(rendered, out_dir, fmt, progress, dpi)


__all__ = ["FIGURES", "figure_data", "draw", "write_figures", "write_rendered", "render_all", "warm_up",
           "default_forces", "force_colors", "FORCE_COLORS", "eta", "ETA_MIN",
           "force_at_contact_radius", "save_atomic", "write_text_atomic", "DEFAULT_RK_RANGE",
           "DEFAULT_STRESS_RANGE", "particle_diameter"]
