"""``tomas2007``: the Tomas (2007) 6-DOF adhesive elastic-plastic law.

The physics is :func:`adhesio.contact.kernels.tomas_step` (Eqs. 1-54); this file declares it to
the engine: the pair's parameter row (:func:`adhesio.contact.params.contact_parameters` plus
four engine entries), its rescaling to the size of each contact, the optional relaxation
damping, the work terms of the energy ledger and the stored energy.

A :class:`adhesio.material.TomasMaterial` describes a *pair* (its r1/E1/nu1 and r2/E2/nu2 are
the two sides), so there is no mixing rule: an unlike pair of Tomas materials is given in the
model's ``pairs``.  Sizes: the pair's r_1,2 is taken from the two particles at every contact
(particle-wall: r_1,2 = r_particle) and the size-dependent entries are rescaled from the
material's reference r_1,2 (:func:`scale`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ...contact import history as H
from ...contact import params as P
from ...contact.kernels import contact_stored_energy_at, limit_adhesion_at, tomas_step
from ...contact.tangential import coulomb_limit
from ...errors import ParameterError
from ...material import TomasMaterial
from .base import ContactLaw, HistoryField, NoMixingRule, real

# ---- engine-side entries of the parameter row, after the kernel's NPARAM
T_R12REF = P.NPARAM        # r_1,2 the material's size-dependent entries refer to [m]
T_CUTOFF = P.NPARAM + 1    # interaction range: separation -h_K beyond which the row is reset [m]
T_ZETA_N = P.NPARAM + 2    # normal viscous damping, fraction of critical [-]
T_ZETA_T = P.NPARAM + 3    # tangential viscous damping, fraction of critical [-]
T_NPARAM = P.NPARAM + 4



@dataclass(frozen=True)
class Tomas2007:
    """A Tomas (2007) material for the engine.

    material : TomasMaterial -- the contact pair (its r1, r2 set the reference r_1,2).
    cutoff : interaction range beyond the equilibrium separation a_F=0 [m]; a pair separated by
        more (h_K < -cutoff) is out of interaction and its history row is reset.  Default
        10 a0 (where Eq. 1 has fallen to < 1 % of F_H0).
    damping_normal, damping_tangential : optional viscous damping for quasi-static relaxation,
        as a fraction of critical of the current Hertz stiffness, [0, 1] (default 0).
    """

    material: TomasMaterial
    cutoff: float | None = None
    damping_normal: float = 0.0
    damping_tangential: float = 0.0
    name: str = "tomas2007"

    def __post_init__(self):
        if not isinstance(self.material, TomasMaterial):
            raise ParameterError("material", type(self.material).__name__, "a TomasMaterial")
        if self.cutoff is not None:
            real("cutoff", self.cutoff, 0.0, valid="[0, inf) m")
        real("damping_normal", self.damping_normal, 0.0, 1.0, valid="[0, 1]")
        real("damping_tangential", self.damping_tangential, 0.0, 1.0, valid="[0, 1]")

    @property
    def range(self) -> float:
        return 10.0 * self.material.a0 if self.cutoff is None else float(self.cutoff)


@njit(cache=True, error_model="numpy", inline="always")
def scale(ptab, q, r12, out):
    """Tomas parameters of pair row q for a contact of radius r12 into ``out`` (NPARAM).

    The size-dependent entries scale from the reference r_1,2: F_H0, h_K,f, r ~ r12 (Eqs. 1, 5),
    F_Y + F_H0 ~ r12^2 (Eq. 7 at h_K,f) and gamma_C,H / r_K ~ 1/r (Eq. 34)."""
    for k in range(P.NPARAM):
        out[k] = ptab[q, k]
    s = r12 / ptab[q, T_R12REF]
    if s != 1.0:
        out[P.R12] = r12
        out[P.R_LEVER] = ptab[q, P.R_LEVER] * s
        out[P.F_H0] = ptab[q, P.F_H0] * s
        out[P.H_F] = ptab[q, P.H_F] * s
        out[P.F_Y] = (ptab[q, P.F_Y] + ptab[q, P.F_H0]) * s * s - out[P.F_H0]
        out[P.GAMMA_RK] = ptab[q, P.GAMMA_RK] / s
        out[P.INV_GAMMA_RK] = ptab[q, P.INV_GAMMA_RK] * s


@njit(cache=True, error_model="numpy", inline="always")
def step(tab, q, sc, hist, row, live, h, reff, meff, nx, ny, nz, vn, vtx, vty, vtz,
         wrx, wry, wrz, wrn, dt):
    """The law's step (:mod:`adhesio.dem.laws.base`): :func:`tomas_step`, with the parameters
    the engine's ``prepare`` (:func:`scale`) left in ``sc``, on the increments
    v dt, the work done on the contact per DOF (trapezoidal in the normal force), and the
    optional relaxation damping (a fraction of critical of the Hertz tangent stiffness,
    E* sqrt(r12 h)); Coulomb's limit F_T,C,H = mu_i (F_N + F_H) (Eq. 25) bounds the total
    tangential force, the law's plus its damping (the law's own force never exceeds it, so
    only the damping part is cut)."""
    r12 = reff
    p = sc  # the parameters rescaled to this contact's r_1,2 (prepare = scale)
    dtx, dty, dtz = vtx * dt, vty * dt, vtz * dt
    drx, dry, drz = wrx * dt, wry * dt, wrz * dt
    dtw = wrn * dt
    h_old = hist[row + H.N_H]
    f_old = hist[row + H.N_F]
    Fn, Ftx, Fty, Ftz, Mrx, Mry, Mrz, Mto = tomas_step(
        p, hist, row, h, nx, ny, nz, dtx, dty, dtz, drx, dry, drz, dtw)
    w_n = 0.0
    if live:
        w_n = 0.5 * (Fn + f_old) * (h - h_old)
    w_t = Ftx * dtx + Fty * dty + Ftz * dtz
    w_r = Mrx * drx + Mry * dry + Mrz * drz
    w_w = Mto * dtw
    e_damp = 0.0
    if h > 0.0 and (tab[q, T_ZETA_N] > 0.0 or tab[q, T_ZETA_T] > 0.0):
        vnr = -vn
        cc = 2.0 * math.sqrt(meff * p[P.E_STAR] * math.sqrt(r12 * h))
        gn = tab[q, T_ZETA_N] * cc
        gt = tab[q, T_ZETA_T] * cc
        e_damp = gn * vnr * vnr * dt
        if gt > 0.0:
            fdx, fdy, fdz = gt * vtx, gt * vty, gt * vtz
            Tx, Ty, Tz = Ftx + fdx, Fty + fdy, Ftz + fdz
            T2 = Tx * Tx + Ty * Ty + Tz * Tz
            fh = limit_adhesion_at(p, hist, row)
            cap = max(coulomb_limit(Fn, fh, p[P.MU]), 0.0)
            if T2 > cap * cap:
                f = cap / math.sqrt(T2)
                fdx = f * Tx - Ftx
                fdy = f * Ty - Fty
                fdz = f * Tz - Ftz
            Ftx += fdx
            Fty += fdy
            Ftz += fdz
            e_damp += (fdx * vtx + fdy * vty + fdz * vtz) * dt
        Fn -= gn * vnr
    return (Fn, Ftx, Fty, Ftz, Mrx, Mry, Mrz, Mto, e_damp, 0.0, 0.0, 0.0, w_n, w_t, w_r, w_w)


@njit(cache=True, error_model="numpy", inline="always")
def stored_energy(tab, q, sc, hist, row, reff):
    """Elastic energy stored per DOF (normal, tangential, rolling, twisting) [J]
    (:func:`adhesio.contact.kernels.contact_stored_energy`, with the parameters ``prepare``
    left in ``sc``)."""
    return contact_stored_energy_at(sc, hist, row)


def _window(name, offset, size, what):
    return HistoryField(name, offset, size, "-", what)


class Tomas2007Law(ContactLaw):
    name = "tomas2007"
    material = Tomas2007
    history = (
        HistoryField("overlap", H.NORMAL + H.N_H, 1, "m", "centre approach h_K of the last update"),
        HistoryField("normal_force", H.NORMAL + H.N_F, 1, "N", "normal force F_N of the last update"),
        HistoryField("state", H.NORMAL + H.N_BR, 1, "-",
                     "normal branch: " + ", ".join(f"{k} {n}" for k, n in enumerate(H.BRANCH_NAMES))),
        HistoryField("unload_overlap", H.NORMAL + H.N_HU, 1, "m",
                     "largest approach reached, h_K,U (the unloading point once yielded)"),
        HistoryField("unload_force", H.NORMAL + H.N_FU, 1, "N", "F_N,U at U on the yield limit (Eq. 7)"),
        HistoryField("plastic_overlap", H.NORMAL + H.N_HA, 1, "m", "frozen plastic displacement h_K,A (Eq. 13)"),
        HistoryField("reversal_overlap", H.NORMAL + H.N_HR, 1, "m", "last elastic reversal point h"),
        HistoryField("reversal_force", H.NORMAL + H.N_FR, 1, "N", "force at that reversal point"),
        _window("tangential", H.TANGENTIAL, H.VECTOR_SIZE,
                "Masing window of the tangential DOF: s, chi, n, axis (3), reversal stack"),
        _window("rolling", H.ROLLING, H.VECTOR_SIZE,
                "Masing window of the rolling DOF: s, chi, n, axis (3), reversal stack"),
        _window("twisting", H.TWISTING, H.SCALAR_SIZE,
                "Masing window of the twisting DOF: s, chi, n, reversal stack"),
    )
    states = H.BRANCH_NAMES
    nparam = T_NPARAM
    prepare = scale
    step = step
    inline = True  # the peer yardstick and adhesio's own law: inlined into the pass
    stored_energy = stored_energy
    layout = H.LAYOUT

    @classmethod
    def pack(cls, a, b, rigid_b=False):
        """The pair row (:func:`adhesio.contact.params.contact_parameters` and the engine
        entries) of a like pair; a TomasMaterial is itself a pair, so an unlike pair has no
        rule (give it in ``pairs``).  A rigid wall side: the TomasMaterial's E2 is the wall's,
        so it is the user's to set (the contact point moves to R - delta)."""
        if a is not b:
            raise NoMixingRule
        row = np.zeros(T_NPARAM)
        row[:P.NPARAM] = P.contact_parameters(a.material)
        row[T_R12REF] = a.material.r12
        row[T_CUTOFF] = a.range
        row[T_ZETA_N] = a.damping_normal
        row[T_ZETA_T] = a.damping_tangential
        return row, a.range

    @classmethod
    def stiffness(cls, row, reff, meff, max_overlap, max_normal_force):
        """The Hertz unloading stiffness E* sqrt(r12 (h_U - h_A)) at F_max (default 1000 F_H0),
        h_U - h_A = (3 (F_max + F_H0) / (2 E* sqrt(r12)))^(2/3) (Eqs. 3, 12)."""
        s = reff / row[P.R12]
        E = row[P.E_STAR]
        fh0 = row[P.F_H0] * s
        fmax = 1000.0 * fh0 if max_normal_force is None else float(max_normal_force)
        dh = (3.0 * (fmax + fh0) / (2.0 * E * math.sqrt(reff))) ** (2.0 / 3.0)
        return E * math.sqrt(reff * dh)

    @classmethod
    def elastic(cls, m):
        return m.material.E1, m.material.nu1

    in_scenarios = True

    @classmethod
    def from_spec(cls, spec):
        return Tomas2007(spec.tomas, damping_normal=spec.damping, damping_tangential=spec.damping,
                         name=spec.name)

    @classmethod
    def migrate(cls, hist, layout):
        if layout == 1:
            from ...contact.masing import upgrade_layout_1

            return upgrade_layout_1(hist)
        return super().migrate(hist, layout)
