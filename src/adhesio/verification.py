"""Verification: every number Tomas (2007) quotes for its limestone example, computed by adhesio.

The targets are the numbers the paper quotes, numbered as in the list of quoted numbers of the
project's equation sheet (``docs/equations.md``), plus derived checks of the limestone data set
(Sect. 3.7 of the paper).  Each check computes
its value through the library (material properties, :func:`adhesio.contact.tomas.limits.limits_at`,
the equation functions, the lab), states the assumption it needs and passes or fails.

Rules (written into verification.md):

* **Quoted precision.** A quoted number stands for an interval of +-1 unit in its last digit
  (the paper rounds or truncates: its kappa = 0.224 is 0.2249).  A bound "< x" is read as
  "<= x + 1 unit".
* **Normal-force range of Figs. 6-9.** The paper does not give it; it quotes r_K = 6-14 nm
  (Fig. 7 caption).  The forces are those on the yield limit at r_K = 6 and 14 nm (Eq. 7 with
  r_K^2 = r_1,2 h_K, i.e. Eq. 23 inverted) -- 20.4 and 123.0 nN for limestone.  Since "6" and
  "14" are themselves rounded, a quoted end value passes when it lies within what adhesio gives
  for r_K in 6 +- 0.5 nm (lower end) or 14 +- 0.5 nm (upper end).  The nominal values at 6 and
  14 nm, and the r_K at which adhesio reproduces the quoted value exactly, are reported too.
* **Readings.** adhesio's limestone uses the printed G* in the tangential law (R6b).  Item 19
  (delta_C,H < 0.06 nm) is checked with G* and with G; the G* check fails, and this is reported
  as a *known* discrepancy of the paper, not hidden.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .contact.tomas.adhesion import adhesion_force_linear, contact_radius_yield_limit
from .contact.tomas.lab import ContactLab
from .contact.tomas.limits import limits_at, limits_table
from .contact.tomas.normal import hertz_force
from .contact.tomas.tangential import tangent_limit_displacement
from .contact.tomas.twisting import critical_twist_angle_closed
from .errors import ParameterError
from .figures import force_at_contact_radius, particle_diameter, write_text_atomic
from .material import TomasMaterial, limestone

RK_NOMINAL = (6e-9, 14e-9)
RK_HALF_WIDTH = 0.5e-9
STRESS_RANGE = (1e3, 50e3)

SPEC = ("J. Tomas, Chem. Eng. Sci. 62 (2007) 1997-2010; adhesio's equation sheet, docs/equations.md "
        "of the adhesio repository (the documentation site's 'Equation sheet')")
TOLERANCE_RULE = ("a quoted number stands for +-1 unit in its last digit (rounding or truncation); "
                  "a bound '< x' is read as '<= x + 1 unit'")
FORCE_RULE = ("F_N of Figs. 6-9 (not stated in the paper): forces on the yield limit at the quoted "
              "contact radius r_K = 6-14 nm (Eq. 7 with r_K^2 = r_1,2 h_K = Eq. 23 inverted); end values "
              "are compared over r_K = 6 +- 0.5 nm and 14 +- 0.5 nm (the quoted radii are rounded)")


@dataclass
class Check:
    id: str
    item: str
    quantity: str
    location: str
    quoted: str
    computed: str
    assumption: str
    passed: bool
    known: str = ""                # why an expected failure fails (a reading of the paper)
    values: dict = field(default_factory=dict)

    @property
    def status(self) -> str:
        return "pass" if self.passed else ("fail (known)" if self.known else "fail")


# ----------------------------------------------------------------------------- helpers
def _nm(x):
    return f"{x * 1e9:.4g} nm"


def _nN(x):
    return f"{x * 1e9:.4g} nN"


def _within(value, quoted, unit):
    return quoted - unit <= value <= quoted + unit


def forces_for_radius(material, r_K):
    """F_N on the yield limit at contact radius r_K [N] (Eq. 7 at h_K = r_K^2/r_1,2)."""
    return float(force_at_contact_radius(material, r_K))


def _band(material, key_fn, r_lo, r_hi, n=5):
    vals = [key_fn(limits_at(material, forces_for_radius(material, r)))
            for r in np.linspace(r_lo, r_hi, n)]
    return min(vals), max(vals)


def _solve_rK(material, key_fn, target, lo=1e-9, hi=60e-9):
    """The contact radius at which ``key_fn(limits)`` (increasing in r_K) equals ``target``."""
    f = lambda r: key_fn(limits_at(material, forces_for_radius(material, r))) - target
    if f(lo) > 0 or f(hi) < 0:
        return float("nan")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _range_check(id_, item, quantity, location, m, key_fn, lo_q, hi_q, unit, scale, unit_name,
                 extra_assumption="", rel_note=""):
    """A quoted range lo_q..hi_q (display units, +-unit) checked at both ends of r_K = 6-14 nm."""
    nom = [key_fn(limits_at(m, forces_for_radius(m, r))) / scale for r in RK_NOMINAL]
    bands = [tuple(v / scale for v in _band(m, key_fn, r - RK_HALF_WIDTH, r + RK_HALF_WIDTH))
             for r in RK_NOMINAL]
    units = unit if isinstance(unit, tuple) else (unit, unit)
    ok = []
    for (b_lo, b_hi), q, u in zip(bands, (lo_q, hi_q), units):
        ok.append(b_hi >= q - u and b_lo <= q + u)
    r_match = [_solve_rK(m, key_fn, q * scale) for q in (lo_q, hi_q)]
    computed = (f"{nom[0]:.4g}–{nom[1]:.4g} {unit_name} at r_K = 6–14 nm "
                f"(bands {bands[0][0]:.4g}–{bands[0][1]:.4g} and {bands[1][0]:.4g}–{bands[1][1]:.4g}); "
                f"quoted ends reproduced at r_K = {r_match[0] * 1e9:.3g} and {r_match[1] * 1e9:.3g} nm")
    return Check(id_, item, quantity, location, f"{lo_q:g}–{hi_q:g} {unit_name}", computed,
                 FORCE_RULE.split(";")[0] + (("; " + extra_assumption) if extra_assumption else ""),
                 all(ok), values={"nominal": nom, "bands": bands, "r_K_match": r_match,
                                  "quoted": [lo_q, hi_q], "tolerance": list(units), "unit": unit_name,
                                  "note": rel_note})


def _range_forces(m, n=12):
    return [forces_for_radius(m, r) for r in np.linspace(RK_NOMINAL[0], RK_NOMINAL[1], n)]


def _stress_forces(m, n=50):
    d = particle_diameter(m)
    return np.linspace(STRESS_RANGE[0], STRESS_RANGE[1], n) * d * d


# ----------------------------------------------------------------------------- the checks
def check_dataset(m):
    """Sect. 6 data set: the preset holds the paper's Sect. 3.7 values."""
    want = {"d": (2 * m.r1, 1.2e-6), "C_H": (m.C_H, 3.8e-20), "a0": (m.a0, 0.336e-9),
            "F_H0": (m.F_H0, 2.64e-9), "p_f": (m.p_f, 3.0e8), "kappa_A": (m.kappa_A, 5 / 6),
            "kappa_p": (m.kappa_p, 0.153), "E": (m.E1, 1.5e11), "nu": (m.nu1, 0.28),
            "mu_i": (m.mu_i, 0.76)}
    ok = all(math.isclose(a, b, rel_tol=1e-12) for a, b in want.values()) and m.r1 == m.r2
    return Check("6", "Sect. 6 / item 17", "limestone data set (d50, C_H, a_F=0, F_H0, p_f, κ_A, κ_p, E, ν, μ_i)",
                 "Sect. 3.7 (1)-(6)", "1.2 µm, 3.8e-20 J, 0.336 nm, 2.64 nN, 300 MPa, 5/6, 0.153, "
                 "150 GPa, 0.28, 0.76", "preset 'limestone' holds exactly these values",
                 "equal spheres r1 = r2 = d50/2", ok, values={k: v[0] for k, v in want.items()})


def check_2(m):
    rho = 2700.0                                           # calcite; the paper gives no density
    d = 2 * m.r1
    weight = rho * math.pi / 6 * d ** 3 * 9.81
    ratio = m.F_H0 / weight
    ok = 1e4 <= ratio <= 1e6
    return Check("2", "2", "van der Waals force vs. particle weight", "Sect. 2",
                 "≈ 10⁴–10⁶ times the gravitational force",
                 f"F_H0 / (m g) = {ratio:.3g} (weight {weight:.3g} N of a 1.2 µm sphere)",
                 "density 2700 kg/m³ (calcite; not given in the paper), g = 9.81 m/s²", ok,
                 values={"ratio": ratio, "weight": weight, "density": rho})


def check_3(m):
    hU = limits_at(m, forces_for_radius(m, RK_NOMINAL[1]))["h_U"]
    ratio = hU / (2 * m.r1)
    return Check("3", "3", "small contact displacement", "Sect. 3", "h_K/d ≪ 1",
                 f"h_K,U/d = {ratio:.2g} at the largest force of Figs. 6–9 (h_K,U = {_nm(hU)})",
                 "“≪ 1” read as < 10⁻²; r_K = 14 nm", ratio < 1e-2, values={"ratio": ratio})


def check_4_5(m):
    ok = 0.2e-20 <= m.C_H <= 40e-20 and 0.3e-9 <= m.a0 <= 0.4e-9
    return Check("4-5", "4, 5", "Hamaker constant and adhesion separation ranges", "Sect. 3.1",
                 "C_H,sls = (0.2…40)×10⁻²⁰ J; a_F=0 ≈ 0.3–0.4 nm",
                 f"limestone: C_H,sls = {m.C_H * 1e20:.3g}×10⁻²⁰ J, a_F=0 = {_nm(m.a0)}",
                 "the preset's data (Sect. 3.7)", ok, values={"C_H": m.C_H, "a0": m.a0})


def check_11(m):
    F1 = 1e3 * particle_diameter(m) ** 2
    ok = F1 >= 1e-9 * 0.9 and F1 > m.F_N_yield
    return Check("11", "11", "process stresses and forces exclude purely elastic contacts", "Sect. 3.1",
                 "σ ≳ 1 kPa ⇒ F_N ≳ 1 nN: no purely elastic contacts",
                 f"σ = 1 kPa gives F_N = σ d² = {_nN(F1)}, above the yield force F_N,Y = {_nN(m.F_N_yield)}",
                 "F_N = σ d², d = 1.2 µm; relation symbols read as “at least about” (±1 unit: 1 nN ≥ 0.9 nN)",
                 ok, values={"F_N_1kPa": F1, "F_N_yield": m.F_N_yield})


def check_7(m):
    lab = ContactLab(m)
    res = lab.drive(h=np.linspace(-3 * m.a0, 0.0, 61))
    F_jump = float(res.F_N[-1])
    ok = _within(-F_jump * 1e9, 2.64, 0.01) and m.F_H0_source == "given"
    return Check("7", "7", "rigid adhesion force F_H0 (jump-in F_N = −F_H0)", "Fig. 5 caption; Sect. 3.7 (2)",
                 "−2.64 nN (magnitude 2.64 nN)",
                 f"lab jump-in force at h_K = 0: {_nN(F_jump)}; F_H0 = {_nN(m.F_H0)} ({m.F_H0_source})",
                 "F_H0 given (back-calculated from shear tests), not Eq. 1", ok,
                 values={"F_jump_in": F_jump, "F_H0": m.F_H0})


def check_7b(m):
    ratio = m.F_H0_eq1 / m.F_H0
    return Check("7b", "data", "Eq. 1 with the stated C_H, a_F=0, r_1,2 = d/4 vs the stated F_H0",
                 "Sect. 3.7 data set", "more than six times 2.64 nN",
                 f"F_H0 (Eq. 1) = {_nN(m.F_H0_eq1)} = {ratio:.3g} × 2.64 nN", "r_1,2 = d/4 (Eq. 2)",
                 ratio > 6.0, values={"F_H0_eq1": m.F_H0_eq1, "ratio": ratio})


def _hertz_zero(m):
    lo, hi = 0.0, 1e-9
    while hertz_force(hi, m.E_star, m.r12, m.F_H0) < 0:
        hi *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if hertz_force(mid, m.E_star, m.r12, m.F_H0) < 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def check_8(m):
    h0 = _hertz_zero(m)
    ok = 0 < h0 < math.inf and h0 > m.h_yield
    return Check("8", "8", "Hertz curve (Eq. 3, R1) intersects the abscissa F_N = 0", "Sect. 3.1 after Eq. 4",
                 "intersects the abscissa",
                 f"F_N = 0 at h_K = {_nm(h0)}, beyond Y (h_K,f = {_nm(m.h_yield)}): on the continuation of Eq. 3",
                 "reading R1 (Eq. 3 offset by −F_H0)", ok, values={"h_zero": h0, "h_yield": m.h_yield})


def check_9(m):
    F_Y = m.F_N_yield
    F_Y_r12 = m.with_(d=2 * 2 * m.r1).F_N_yield          # r_1,2 = d/2 instead of d/4
    F_Y_noE2 = m.with_(E=m.E1 / 2).F_N_yield             # E* without its factor 2
    ok = F_Y < 0 and F_Y_r12 > 0 and F_Y_noE2 > 0
    return Check("9", "9", "yield point Y below the abscissa", "Sect. 3.1 after Eq. 5, Fig. 5",
                 "Y below the abscissa (F_N,Y < 0)",
                 f"F_N,Y = {_nN(F_Y)} at h_K,f = {_nm(m.h_yield)}; counter-checks: with r_1,2 = d/2 "
                 f"{_nN(F_Y_r12)}, with E* lacking its factor 2 {_nN(F_Y_noE2)} (both above)",
                 "r_1,2 = d/4 (Eq. 2), E* of Eq. 4 with its factor 2, R1", ok,
                 values={"F_N_yield": F_Y, "F_N_yield_r12_d2": F_Y_r12, "F_N_yield_no_factor2": F_Y_noE2})


def check_10(m):
    F = limits_at(m, 0.0)["F_H_linear"]
    target = (1 + m.kappa) * m.F_H0
    ok = math.isclose(F, target, rel_tol=1e-12)
    return Check("10", "10", "effective adhesion at F_N = 0", "Sect. 3.1", "(1+κ) F_H0",
                 f"F_H(0) = {_nN(F)} = (1+κ) F_H0 with κ = {m.kappa:.4f} ({_nN(target)})",
                 "linear Eq. 17 (the paper's closed forms)", ok, values={"F_H_0": F, "target": target})


def check_12(m):
    ok_in = all(_accepts(m, kappa_A=k) for k in (2 / 3 + 1e-9 * 0, 0.75, 1.0))
    ok_out = not _accepts(m, kappa_A=0.66) and not _accepts(m, kappa_A=1.01)
    return Check("12", "12", "area coefficient κ_A limits (Eq. 8)", "Sect. 3.1",
                 "κ_A = 2/3 (purely elastic) … 1 (fully plastic)",
                 "the material accepts κ_A = 2/3, 0.75, 1 and refuses 0.66 and 1.01",
                 "κ_A constant (particles < 10 µm)", ok_in and ok_out,
                 values={"accepts": ok_in, "refuses_outside": ok_out})


def _accepts(m, **kw):
    try:
        m.with_(**kw)
        return True
    except ParameterError:
        return False


def check_13(m):
    out = []
    for sigma in (0.25e-3, 50e-3):
        C_H = 24 * math.pi * m.a0 ** 2 * sigma       # chosen so that Eq. 9 gives sigma_sls = sigma
        mm = m.with_(C_H=C_H)
        assert math.isclose(mm.sigma_sls, sigma, rel_tol=1e-12)
        out.append(mm.p_vdw_eq9)
    ok = _within(out[0] / 1e6, 3, 1) and _within(out[1] / 1e6, 600, 100)
    return Check("13", "13", "surface tension → van der Waals pressure (Eq. 9)", "Sect. 3.1",
                 "σ_sls ≈ 0.25–50 mJ/m² ⇒ p_VdW ≈ 3–600 MPa",
                 f"p_VdW = 4σ_sls/a_F=0 = {out[0] / 1e6:.3g}–{out[1] / 1e6:.3g} MPa "
                 f"(limestone itself: σ_sls = {m.sigma_sls * 1e3:.3g} mJ/m², p_VdW = {m.p_vdw_eq9 / 1e6:.3g} MPa)",
                 "a_F=0 = 0.336 nm", ok, values={"p_vdw": out})


def check_14(m):
    base = m.with_(kappa_p=None)                          # derived, Eq. 10
    stiff = base.with_(p_f=1e13).kappa_p
    soft = base.with_(kappa_A=1.0, p_f=base.p_vdw_eq9 / 0.99).kappa_p
    pf = np.geomspace(base.p_vdw_eq9 / 0.5, 1e12, 8)
    mono = np.all(np.diff([base.with_(p_f=float(p)).kappa_p for p in pf]) < 0)
    ok = stiff < 1e-4 and soft > 0.98 and mono
    return Check("14", "14", "repulsion coefficient κ_p limits (Eq. 10)", "Sect. 3.1",
                 "κ_p ≈ 0 (stiff), κ_p → 1 (soft)",
                 f"Eq. 10: κ_p = {stiff:.2g} at p_f = 10 TPa, {soft:.3f} at p_f = p_VdW/0.99 "
                 f"(κ_A = 1, since κ_p < κ_A); decreasing in p_f",
                 "κ_p derived from Eq. 10 (C_H, a_F=0, p_f of limestone)", bool(ok),
                 values={"kappa_p_stiff": stiff, "kappa_p_soft": soft})


def check_16(m):
    c = _range_check("16", "16", "secant unloading stiffness U–A", "Sect. 3.1 after Eq. 15, Fig. 6", m,
                     lambda L: L["k_unload_secant"], 450, 820, 10, 1.0, "N/m",
                     "U on the yield limit at F_N")
    L = [limits_at(m, f) for f in _range_forces(m)]
    inc = bool(np.all(np.diff([x["k_unload_secant"] for x in L]) > 0)
               and np.all(np.diff([x["h_U"] for x in L]) > 0))
    c.quoted += ", increasing with h_K,U"
    c.computed += "; increasing with h_K,U" if inc else "; NOT increasing with h_K,U"
    c.passed = c.passed and inc
    return c


def check_18(m):
    F = [forces_for_radius(m, r) for r in RK_NOMINAL]
    r_lib = [limits_at(m, f)["r_K"] for f in F]
    r_23 = [float(contact_radius_yield_limit(f, m.F_H0, m.kappa_A, m.kappa_p, m.p_f)) for f in F]
    ok = all(math.isclose(a, b, rel_tol=1e-9) for a, b in zip(r_lib, RK_NOMINAL)) and \
        all(math.isclose(a, b, rel_tol=1e-9) for a, b in zip(r_23, RK_NOMINAL))
    return Check("18", "18", "contact radius range of Figs. 7–9", "Fig. 7 caption", "r_K = 6–14 nm",
                 f"F_N = {_nN(F[0])}–{_nN(F[1])} gives r_K = {_nm(r_lib[0])}–{_nm(r_lib[1])} "
                 f"(limits, Eq. 24 form) = {_nm(r_23[0])}–{_nm(r_23[1])} (Eq. 23)",
                 "this range defines the F_N of Figs. 6–9 (inferred: 20.4–123 nN)", ok,
                 values={"F_N": F, "r_K": r_lib})


def _delta_check(m, id_, label, known):
    nom = limits_at(m, forces_for_radius(m, RK_NOMINAL[1]))
    lo = _band(m, lambda L: L["delta_C"], RK_NOMINAL[1] - RK_HALF_WIDTH, RK_NOMINAL[1] + RK_HALF_WIDTH)
    d0 = float(tangent_limit_displacement(nom["F_T_C"], m.G_tangential, nom["r_K"]))
    ok = lo[0] * 1e9 <= 0.06 + 0.01
    return Check(id_, "19", f"tangential elastic range δ_C,H, {label}", "Fig. 7 caption",
                 "δ_C,H < 0.06 nm (for r_K up to 14 nm)",
                 f"δ_C,H = {_nm(nom['delta_C'])} at r_K = 14 nm (band {lo[0] * 1e9:.3g}–{lo[1] * 1e9:.3g} nm "
                 f"for 13.5–14.5 nm); δ_0,H (Eq. 27) = {_nm(d0)}",
                 f"tangential modulus {m.tangential_modulus} = {m.G_tangential / 1e9:.4g} GPa (reading R6b)",
                 ok, known="" if ok else known,
                 values={"delta_C_14nm": nom["delta_C"], "band": lo, "delta_0_14nm": d0,
                         "modulus": m.tangential_modulus})


def check_19_gstar(m):
    return _delta_check(m.with_(tangential_modulus="G_star"), "19", "printed G* (adhesio default)",
                        "reading R6b: with the printed G* = 34 GPa, δ_C,H = 3πμ_iκ_A p_f r_K/(8G*) "
                        "exceeds the caption's bound by about half at r_K = 14 nm; the caption fits G "
                        "(check 19G) or the tangent limit δ_0,H ≈ 0.06 nm (Eq. 27)")


def check_19_g(m):
    return _delta_check(m.with_(tangential_modulus="G"), "19G", "with G = E/(2(1+ν)) (R6b alternative)",
                        "unexpected")


def check_20(m):
    L = [limits_at(m, f) for f in _range_forces(m)]
    dC = np.array([x["delta_C"] for x in L])
    d0 = np.array([float(tangent_limit_displacement(x["F_T_C"], m.G_tangential, x["r_K"])) for x in L])
    ratio = dC / d0
    ok = bool(np.allclose(ratio, 1.5, rtol=1e-12) and np.all(np.diff(dC) > 0) and np.all(np.diff(d0) > 0))
    return Check("20", "20", "tangential limit ratio", "Sect. 3.3", "δ_C,H = 1.5 δ_0,H; both increase with F_N",
                 f"δ_C,H/δ_0,H = 1.5 (deviation ≤ {np.abs(ratio - 1.5).max():.1e}); δ_C,H {_nm(dC[0])}→{_nm(dC[-1])}, "
                 f"δ_0,H {_nm(d0[0])}→{_nm(d0[-1])} over F_N = 20.4–123 nN",
                 "Eqs. 26, 27 with the library's r_K", ok, values={"ratio": [ratio.min(), ratio.max()]})


def _mu_R(L):
    return L["F_R_C"] / (L["F_N"] + L["F_H_used"])        # Eq. 35: F_R,C,H = mu_R (F_N + F_H)


def check_21(m):
    return _range_check("21", "21", "rolling friction coefficient μ_R = r_K/r", "Fig. 8 caption", m,
                        _mu_R, 0.01, 0.024, 0.001, 1.0, "",
                        f"μ_R = F_R,C,H/(F_N+F_H) (Eq. 35), r = d/2 = {m.r * 1e9:.0f} nm (R5)")


def check_22(m):
    return _range_check("22", "22", "critical rolling angle γ_C,H", "Fig. 8 caption", m,
                        lambda L: L["gamma_C"], 8, 19, 1, 1e-5, "×10⁻⁵ rad",
                        "Eq. 34 with R5 (r) and R6a (G)")


def check_23(m):
    L = [limits_at(m, f) for f in _range_forces(m)]
    r = np.array([x["gamma_C"] / (3 * x["F_R_C"] / x["k_R0"]) for x in L])
    ok = bool(np.allclose(r, 1.0, rtol=1e-10))
    return Check("23", "23", "rolling limit ratio", "Sect. 3.4", "γ_C,H = 3γ_0,H = 3F_R,C,H/k_R,H0",
                 f"γ_C,H / (3F_R,C,H/k_R,H0) = 1 (deviation ≤ {np.abs(r - 1).max():.1e}) over F_N = 20.4–123 nN",
                 "Eqs. 33–35 with R5", ok, values={"ratio": [r.min(), r.max()]})


def check_24(m):
    F = np.array(_range_forces(m))
    FR = np.array([limits_at(m, f)["F_R_C"] for f in F])
    slope_shift = np.polyfit(np.log(F + m.F_H0), np.log(FR), 1)[0]
    apparent = np.polyfit(np.log(F), np.log(FR), 1)[0]
    ok = abs(slope_shift - 1.5) < 1e-6 and abs(apparent - 1.5) <= 0.15
    return Check("24", "24", "rolling limit scaling", "Sect. 3.4", "F_R,C,H “nearly” ∝ F_N^(3/2)",
                 f"F_R,C,H ∝ (F_N+F_H0)^{slope_shift:.6f} exactly; apparent exponent in F_N over "
                 f"20.4–123 nN: {apparent:.3f}",
                 "“nearly” read as: apparent exponent within 10 % of 3/2", bool(ok),
                 values={"exponent_shifted": slope_shift, "exponent_apparent": apparent})


def check_26(m):
    return _range_check("26", "26", "initial torsional stiffness k_to,H0", "Sect. 3.5 after Eq. 45", m,
                        lambda L: L["k_to0"], 35, 500, (1, 100), 1e-15, "×10⁻¹⁵ N m",
                        "Eq. 45 with R6a (G)", "the printed 500 is 1 significant digit (±100)")


def check_27(m):
    phis = np.array([limits_at(m, f)["phi_C"] for f in _range_forces(m)])
    closed = float(critical_twist_angle_closed(m.mu_i, m.kappa_A, m.p_f, m.G))
    with_gstar = float(critical_twist_angle_closed(m.mu_i, m.kappa_A, m.p_f, m.G_star))
    spread = (phis.max() - phis.min()) / phis.mean()
    ok = spread < 1e-9 and _within(phis.mean(), 0.0076, 0.0001) and math.isclose(closed, phis.mean(), rel_tol=1e-9)
    return Check("27", "27", "critical twist angle φ_C,H", "Sect. 3.5 after Eq. 52; Fig. 9 caption",
                 "φ_C,H ≈ 0.0076, independent of F_N",
                 f"φ_C,H = {phis.mean():.5f} (Eq. 50 along the range, relative spread {spread:.1e}; "
                 f"Eq. 51: {closed:.5f}); with G* it would be {with_gstar:.4f}",
                 "R6a (G = E/(2(1+ν)) in Eqs. 44–51)", bool(ok),
                 values={"phi_C": phis.mean(), "spread": spread, "phi_C_Gstar": with_gstar})


def check_28(m):
    L = [limits_at(m, f) for f in _range_forces(m)]
    r = np.array([x["phi_C"] / (3 * x["M_to_C"] / x["k_to0"]) for x in L])
    ok = bool(np.allclose(r, 1.0, rtol=1e-10))
    return Check("28", "28", "twist limit ratio", "Eq. 52", "φ_C,H = 3φ_0,H = 3M_to,C,H/k_to,H0",
                 f"φ_C,H / (3M_to,C,H/k_to,H0) = 1 (deviation ≤ {np.abs(r - 1).max():.1e})", "Eqs. 45, 46, 50",
                 ok, values={"ratio": [r.min(), r.max()]})


def check_30(m):
    F = _stress_forces(m)
    pts = limits_table(m, F)["points"]
    diff = np.array([p["F_T_C"] - p["F_H_linear"] for p in pts])
    at0 = limits_at(m, 0.0)
    ok = bool(np.all(diff > 0))
    return Check("30", "30", "sliding vs. pull-off", "Sect. 3.7, Fig. 10", "F_T,C,H > F_H (1–50 kPa)",
                 f"F_T,C,H − F_H = {_nN(diff.min())}…{_nN(diff.max())} > 0 over F_N = "
                 f"{_nN(F[0])}–{_nN(F[-1])}; at F_N = 0 it is {_nN(at0['F_T_C'] - at0['F_H_linear'])} (μ_i < 1)",
                 "F_N = σ d², d = 1.2 µm; Eq. 17 (Fig. 10)", ok, values={"min_margin": diff.min()})


def check_31(m):
    F = _stress_forces(m)
    pts = limits_table(m, F)["points"]
    ratio = np.array([p["M_R_C"] / p["M_to_C"] for p in pts])
    ok = bool(np.all(ratio > 1) and np.allclose(ratio, 1.5 / m.mu_i, rtol=1e-10))
    return Check("31", "31", "rolling vs. twisting", "Sect. 3.7, Fig. 10", "M_R,C,H > M_to,C,H (1–50 kPa)",
                 f"M_R,C,H/M_to,C,H = {ratio.min():.6g} … {ratio.max():.6g} = 3/(2μ_i) = {1.5 / m.mu_i:.6g} > 1",
                 "F_N = σ d²; Eqs. 37, 46", ok, values={"ratio": [ratio.min(), ratio.max()]})


def check_gstar(m):
    return Check("G*", "17 / Sect. 6 (5)", "averaged shear modulus G* (Eq. 20)", "Fig. 7 caption; Sect. 3.7 (5)",
                 "34 kN/mm²", f"{m.G_star / 1e9:.4g} kN/mm²", "E = 150 GPa, ν = 0.28, equal particles",
                 _within(m.G_star / 1e9, 34, 1), values={"G_star": m.G_star})


def check_kappa(m):
    return Check("κ", "17 / Sect. 6 (3)", "consolidation coefficient κ = κ_p/(κ_A−κ_p) (Eq. 18)",
                 "Fig. 7 caption; Sect. 3.7 (3)", "0.224", f"{m.kappa:.5f}",
                 "κ_p = 0.153, κ_A = 5/6 given (R9)", _within(m.kappa, 0.224, 0.001),
                 values={"kappa": m.kappa})


def check_kappa_p_eq10(m):
    d = m.with_(kappa_p=None)
    over = d.kappa_p / m.kappa_p - 1
    k_over = d.kappa / m.kappa - 1
    ok = _within(over * 100, 16, 1) and _within(k_over * 100, 20, 2)
    return Check("κ_p", "data", "κ_p from Eq. 10 (and κ from it) vs the stated values", "Sect. 3.7 data set",
                 "Eq. 10 about 16 % above 0.153; κ then about a fifth larger",
                 f"κ_p (Eq. 10) = {d.kappa_p:.4f} (+{over * 100:.1f} %), κ = {d.kappa:.4f} (+{k_over * 100:.1f} %)",
                 "C_H = 3.8e-20 J, a_F=0 = 0.336 nm, p_f = 300 MPa; 'a fifth' read as 20 ± 2 %", ok,
                 values={"kappa_p_eq10": d.kappa_p, "kappa_eq10": d.kappa})


CHECKS = {
    "2": check_2, "3": check_3, "4-5": check_4_5, "6": check_dataset, "7": check_7, "7b": check_7b, "8": check_8, "9": check_9, "10": check_10,
    "11": check_11, "12": check_12, "13": check_13, "14": check_14, "16": check_16, "18": check_18,
    "19": check_19_gstar, "19G": check_19_g, "20": check_20, "21": check_21, "22": check_22,
    "23": check_23, "24": check_24, "26": check_26, "27": check_27, "28": check_28,
    "30": check_30, "31": check_31, "G*": check_gstar, "κ": check_kappa, "κ_p": check_kappa_p_eq10,
}


def run_check(check_id: str, material: TomasMaterial | None = None) -> Check:
    """One check of :data:`CHECKS` on the paper's limestone (or on ``material``)."""
    return CHECKS[check_id](material or limestone())


def run_checks(material: TomasMaterial | None = None) -> list[Check]:
    """All checks, on the built-in limestone preset (the paper's data) unless ``material``."""
    m = material or limestone()
    return [fn(m) for fn in CHECKS.values()]


def all_pass_or_known(checks) -> bool:
    return all(c.passed or c.known for c in checks)


def summary(checks) -> str:
    n = len(checks)
    p = sum(c.passed for c in checks)
    known = [c.id for c in checks if not c.passed and c.known]
    bad = [c.id for c in checks if not c.passed and not c.known]
    s = f"{n} checks: {p} pass, {n - p} fail"
    if known:
        s += f" ({', '.join(known)}: known, reading-dependent)"
    if bad:
        s += f"; UNEXPLAINED failures: {', '.join(bad)}"
    return s


def to_markdown(checks) -> str:
    lines = ["# Verification: the numbers of Tomas (2007) for limestone, computed by adhesio", "",
             f"Source: {SPEC}.", "",
             "Material: the built-in preset `limestone` (Sect. 3.7 of the paper); tangential "
             "modulus G* as printed (reading R6b), linear adhesion Eq. 17 in the limits.", "",
             f"* Precision of quoted numbers: {TOLERANCE_RULE}.",
             f"* {FORCE_RULE}.",
             "* Fig. 10 and items 30-31: F_N = σ d² over σ = 1-50 kPa (1.44-72 nN).", "",
             f"**Result: {summary(checks)}.**", "",
             "| # | quantity | where | quoted | adhesio | assumption | result |",
             "|---|---|---|---|---|---|---|"]
    esc = lambda s: str(s).replace("|", "\\|")
    for c in checks:
        res = {"pass": "**pass**", "fail": "**FAIL**", "fail (known)": "**FAIL** (known)"}[c.status]
        lines.append(f"| {esc(c.id)} | {esc(c.quantity)} | {esc(c.location)} | {esc(c.quoted)} | "
                     f"{esc(c.computed)} | {esc(c.assumption)} | {res} |")
    known = [c for c in checks if c.known]
    if known:
        lines += ["", "## Known discrepancies", ""]
        for c in known:
            lines.append(f"* **{c.id}** – {c.known}.")
    lines.append("")
    return "\n".join(lines)


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def to_json(checks) -> str:
    doc = {"source": SPEC, "material": "limestone", "tolerance_rule": TOLERANCE_RULE,
           "force_rule": FORCE_RULE, "summary": summary(checks),
           "all_pass_or_known": all_pass_or_known(checks),
           "checks": [dict(asdict(c), status=c.status) for c in checks]}
    return json.dumps(_jsonable(doc), indent=2, ensure_ascii=False)


def write_verification(out_dir, checks=None):
    """Write verification.md and verification.json into ``out_dir`` (atomically)."""
    from pathlib import Path

    checks = run_checks() if checks is None else checks
    out = Path(out_dir)
    md = write_text_atomic(out / "verification.md", to_markdown(checks))
    js = write_text_atomic(out / "verification.json", to_json(checks) + "\n")
    return md, js


__all__ = ["Check", "CHECKS", "run_check", "run_checks", "summary", "to_markdown", "to_json",
           "write_verification", "all_pass_or_known", "forces_for_radius"]
