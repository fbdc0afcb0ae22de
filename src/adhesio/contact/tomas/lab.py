"""The single-contact lab: drive one Tomas contact along any path and read back what it did.

Paths are sequences sampled at the same instants: the normal path as centre approach ``h`` [m]
*or* as normal force ``F_N`` [N] (force control), and optionally the tangential displacement
``delta`` [m], rolling angle ``gamma`` [rad] and twist angle ``phi`` [rad] — each a 1D sequence
(one axis) or an (n, 2) array (two in-plane components).  The lab calls exactly the kernel that
the DEM engine calls (:func:`adhesio.contact.tomas.kernels.tomas_contact`) with the normal along z.

The work done on the contact per DOF is integrated with the trapezoidal rule on the sampled
path; the dissipated work is that work minus the change of the stored elastic energy
(:func:`kernels.contact_stored_energy`), so on a closed cycle it is the loop area.

Examples
--------
>>> from adhesio import limestone
>>> from adhesio.contact.tomas.lab import ContactLab, cycle
>>> lab = ContactLab(limestone())
>>> res = lab.drive(h=cycle(0.0, 0.4e-9, 0.2e-9, 0.4e-9, n=400))   # load, unload, reload
>>> bool(res.F_N.max() > 0)
True
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ...errors import ParameterError
from . import history as H
from . import kernels as K
from . import masing
from .normal import frozen_displacement, normal_update
from .params import contact_parameters

DOFS = ("normal", "tangential", "rolling", "twisting")


@dataclass
class LabResult:
    """Arrays along the path (length n, or up to a pull-off under force control).

    Forces [N], moments [N m], energies [J].  ``F_T`` and ``M_R`` are (n,) for 1D input paths
    and (n, 2) for 2D ones.  ``branch`` holds the normal branch names; ``slip`` the
    virgin/sliding/hysteresis state of each hysteretic DOF.  ``work[dof]`` is the cumulative
    work done on the contact, ``stored[dof]`` the stored elastic energy, and ``dissipated[dof]``
    = work - (stored - stored[0])."""

    h: np.ndarray
    F_N: np.ndarray
    F_T: np.ndarray
    M_R: np.ndarray
    M_to: np.ndarray
    delta: np.ndarray
    gamma: np.ndarray
    phi: np.ndarray
    branch: np.ndarray
    slip: dict
    limits: np.ndarray
    work: dict
    stored: dict
    dissipated: dict
    pull_off_index: int | None = None
    history: np.ndarray = field(default=None, repr=False)

    @property
    def n(self) -> int:
        """Number of samples along the path."""
        return len(self.h)

    def total_dissipated(self) -> np.ndarray:
        """Energy dissipated by all degrees of freedom together along the path [J]."""
        return sum(self.dissipated[d] for d in DOFS)

    def limit(self, name: str) -> np.ndarray:
        """One column of the limits along the path: F_H, r_K, F_TC, delta_C, M_RC, gamma_C,
        M_toC or phi_C."""
        idx = {"F_H": K.L_FH, "r_K": K.L_RK, "F_TC": K.L_FTC, "delta_C": K.L_DELTAC,
               "M_RC": K.L_MRC, "gamma_C": K.L_GAMMAC, "M_toC": K.L_MTOC, "phi_C": K.L_PHIC}[name]
        return self.limits[:, idx]


@njit(cache=True, error_model="numpy")
def _drive(p, hist, h, tan, roll, twist, tan0, roll0, twist0, out, lim, branch, slip, stored):
    normal = np.array([0.0, 0.0, 1.0])
    dtan = np.zeros(3)
    droll = np.zeros(3)
    e = np.zeros(4)
    for k in range(h.shape[0]):
        for c in range(3):
            dtan[c] = tan[k, c] - (tan[k - 1, c] if k > 0 else tan0[c])
            droll[c] = roll[k, c] - (roll[k - 1, c] if k > 0 else roll0[c])
        dtw = twist[k] - (twist[k - 1] if k > 0 else twist0)
        K.tomas_contact(p, hist, h[k], normal, dtan, droll, dtw, out[k])
        branch[k] = int(hist[H.NORMAL + H.N_BR])
        slip[k, 0] = masing.slip_state(hist, H.TANGENTIAL)
        slip[k, 1] = masing.slip_state(hist, H.ROLLING)
        slip[k, 2] = masing.slip_state(hist, H.TWISTING)
        r = K.friction_limits(p, out[k, 0], K.limit_adhesion(p, hist))
        for c in range(K.NLIMITS):
            lim[k, c] = r[c]
        K.contact_stored_energy(p, hist, e)
        for c in range(4):
            stored[k, c] = e[c]


def _as_path(name, x, n, vector, hold):
    if x is None:       # not driven: held where the previous path left it
        return (np.tile(hold, (n, 1)) if vector else np.full(n, hold)), False
    a = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(a)):
        bad = a[~np.isfinite(a)].flat[0]
        raise ParameterError(name, bad, "finite values (NaN and infinity are refused)")
    if a.shape[0] != n:
        raise ParameterError(f"len({name})", a.shape[0], f"{n} (the length of the normal path)")
    if not vector:
        if a.ndim != 1:
            raise ParameterError(f"{name}.shape", a.shape, f"({n},)")
        return a, False
    if a.ndim == 1:
        v = np.zeros((n, 3))
        v[:, 0] = a
        return v, False
    if a.ndim == 2 and a.shape[1] == 2:
        v = np.zeros((n, 3))
        v[:, :2] = a
        return v, True
    raise ParameterError(f"{name}.shape", a.shape, f"({n},) or ({n}, 2)")


class ContactLab:
    """One contact of a :class:`adhesio.material.TomasMaterial` pair, with its history.

    Successive :meth:`drive` calls continue from the history left by the previous one unless
    ``reset=True``; :meth:`reset` starts a fresh contact.

    Parameters
    ----------
    material : TomasMaterial
        The contact pair (SI).

    Examples
    --------
    >>> from adhesio import ContactLab, cycle, limestone
    >>> lab = ContactLab(limestone())
    >>> res = lab.drive(h=cycle(0.0, 0.4e-9, 0.3e-9, n=100))    # load to 0.4 nm, unload [m]
    >>> str(res.branch[99]), str(res.branch[-1])
    ('plastic', 'unload')
    """

    def __init__(self, material):
        self.material = material
        self.p = contact_parameters(material)
        self.hist = H.new_history(1)[0]
        self._reset_positions()

    def _reset_positions(self):
        # where the previous path ended: paths are absolute, successive drives continue
        self.last_tan = np.zeros(3)
        self.last_roll = np.zeros(3)
        self.last_twist = 0.0

    def reset(self):
        """A fresh contact at zero tangential displacement, rolling and twist angle."""
        self.hist[:] = 0.0
        self._reset_positions()

    # --------------------------------------------------------------- force control
    def _h_for_force(self, F_target):
        """Approach h that brings the contact from its current state to F_target along a
        monotone path; None if F_target is below the pull-off force (the contact breaks)."""
        p, base = self.p, self.hist
        h0 = base[H.N_H]

        def force_at(h):
            trial = base.copy()
            return normal_update(p, trial, H.NORMAL, h)

        F0 = force_at(h0)   # a fresh contact sits at the jump-in point h = 0, F = -F_H0
        if F_target == F0:
            return h0
        scale = max(self.material.h_yield, abs(h0), 1e-12)
        if F_target > F0:
            lo, hi = h0, h0 + scale
            while force_at(hi) < F_target:
                lo, hi = hi, hi + 2 * (hi - h0)
                if hi - h0 > 1e6 * self.material.r12:
                    raise ParameterError("F_N", F_target, "a force the contact can reach")
        else:
            yielded = base[H.N_HU] > self.material.h_yield
            lo = frozen_displacement(p, base.copy(), H.NORMAL) if yielded else 0.0
            hi = h0
            if lo > hi:
                lo = hi
            if force_at(lo) > F_target:
                return None
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if force_at(mid) < F_target:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-15 * max(abs(hi), 1e-18):
                break
        return 0.5 * (lo + hi)

    # --------------------------------------------------------------- driving
    def drive(self, h=None, F_N=None, delta=None, gamma=None, phi=None, reset=False) -> LabResult:
        """Drive the contact along a path and return what it did.

        The paths are sampled at the same instants and are absolute: a second call continues
        from the state (and the displacements) where the first one ended.

        Parameters
        ----------
        h : array_like, optional
            Centre approach h_K [m] at each sample (displacement control).  Exactly one of
            ``h`` and ``F_N`` is given.
        F_N : array_like, optional
            Normal force [N] at each sample (force control, compression positive).  A tension
            beyond the pull-off force breaks the contact: the path ends there
            (``LabResult.pull_off_index``).
        delta : array_like, optional
            Tangential displacement [m], shape (n,) along one axis or (n, 2); default 0.
        gamma : array_like, optional
            Rolling angle [rad], shape (n,) or (n, 2); default 0.
        phi : array_like, optional
            Twist angle [rad], shape (n,); default 0.
        reset : bool
            Start from a fresh contact instead of the current history (default False).

        Returns
        -------
        LabResult
            Forces [N], moments [N m], branches, limits and the work, stored and dissipated
            energy per degree of freedom [J] along the path.
        """
        if (h is None) == (F_N is None):
            raise ParameterError("h/F_N", None, "exactly one of h (displacement control) or F_N (force control)")
        if reset:
            self.reset()
        pull_off = None
        if F_N is not None:
            F = np.asarray(F_N, dtype=float)
            if F.ndim != 1 or not np.all(np.isfinite(F)):
                raise ParameterError("F_N", F_N, "a 1D sequence of finite forces [N]")
            hist_before = self.hist.copy()
            hs = []
            for k, f in enumerate(F):
                hk = self._h_for_force(float(f))
                if hk is None:          # tension beyond the pull-off force: the contact breaks
                    pull_off = k
                    break
                normal_update(self.p, self.hist, H.NORMAL, hk)
                hs.append(hk)
            h_path = np.array(hs)
            n = len(h_path)
            # replay with the full 6-DOF kernel from the state before the path
            self.hist[:] = hist_before
            F_full = len(F)
        else:
            h_path = np.asarray(h, dtype=float)
            if h_path.ndim != 1 or not np.all(np.isfinite(h_path)):
                raise ParameterError("h", h, "a 1D sequence of finite approaches [m]")
            n = len(h_path)
            F_full = n
        return self._run(h_path, n, F_full, delta, gamma, phi, pull_off)

    def _run(self, h_path, n, n_full, delta, gamma, phi, pull_off):
        tan, tan2d = _as_path("delta", delta, n_full, True, self.last_tan)
        roll, roll2d = _as_path("gamma", gamma, n_full, True, self.last_roll)
        tw, _ = _as_path("phi", phi, n_full, False, self.last_twist)
        tan, roll, tw = tan[:n], roll[:n], tw[:n]
        out = np.zeros((n, K.NOUT))
        lim = np.zeros((n, K.NLIMITS))
        branch = np.zeros(n, dtype=np.int64)
        slip = np.zeros((n, 3), dtype=np.int64)
        stored = np.zeros((n, 4))
        e0 = np.zeros(4)
        K.contact_stored_energy(self.p, self.hist, e0)
        fresh = not self.hist.any()
        h_prev = self.hist[H.N_H]
        prev_out = np.zeros(K.NOUT)
        prev_out[K.OUT_FN] = self.hist[H.N_F]
        tan0, roll0, tw0 = self.last_tan.copy(), self.last_roll.copy(), self.last_twist
        _drive(self.p, self.hist, h_path, tan, roll, tw, tan0, roll0, tw0, out, lim, branch, slip, stored)
        if n:
            self.last_tan, self.last_roll, self.last_twist = tan[-1].copy(), roll[-1].copy(), float(tw[-1])
        if fresh and n:
            # a fresh contact is placed at the first normal sample: no normal work before it
            h_prev = h_path[0]
            prev_out[K.OUT_FN] = out[0, K.OUT_FN]
            e0[0] = stored[0, 0]
        # trapezoidal work per DOF, starting from the state before the path
        full = np.vstack([prev_out, out])
        work = {}
        dh = np.diff(np.concatenate([[h_prev], h_path]))
        work["normal"] = np.cumsum(0.5 * (full[:-1, 0] + full[1:, 0]) * dh)
        dtan = np.diff(np.vstack([tan0, tan]), axis=0)
        ft = full[:, K.OUT_FT:K.OUT_FT + 3]
        work["tangential"] = np.cumsum(np.sum(0.5 * (ft[:-1] + ft[1:]) * dtan, axis=1))
        droll = np.diff(np.vstack([roll0, roll]), axis=0)
        mr = full[:, K.OUT_MR:K.OUT_MR + 3]
        work["rolling"] = np.cumsum(np.sum(0.5 * (mr[:-1] + mr[1:]) * droll, axis=1))
        dtw = np.diff(np.concatenate([[tw0], tw]))
        work["twisting"] = np.cumsum(0.5 * (full[:-1, K.OUT_MTO] + full[1:, K.OUT_MTO]) * dtw)
        st = {d: stored[:, k] for k, d in enumerate(DOFS)}
        diss = {d: work[d] - (st[d] - e0[k]) for k, d in enumerate(DOFS)}
        F_T = out[:, K.OUT_FT:K.OUT_FT + 2] if tan2d else out[:, K.OUT_FT]
        M_R = out[:, K.OUT_MR:K.OUT_MR + 2] if roll2d else out[:, K.OUT_MR]
        return LabResult(
            h=h_path, F_N=out[:, K.OUT_FN].copy(), F_T=F_T.copy(), M_R=M_R.copy(),
            M_to=out[:, K.OUT_MTO].copy(),
            delta=tan[:, :2] if tan2d else tan[:, 0], gamma=roll[:, :2] if roll2d else roll[:, 0],
            phi=tw, branch=np.array([H.BRANCH_NAMES[b] for b in branch]),
            slip={"tangential": np.array([H.SLIP_NAMES[s] for s in slip[:, 0]]),
                  "rolling": np.array([H.SLIP_NAMES[s] for s in slip[:, 1]]),
                  "twisting": np.array([H.SLIP_NAMES[s] for s in slip[:, 2]])},
            limits=lim, work=work, stored=st, dissipated=diss, pull_off_index=pull_off,
            history=self.hist.copy())


def cycle(*turning_points, n=200):
    """A piecewise-linear path through the turning points, ``n`` samples per segment.

    The first turning point itself is left out: the path starts one step after it (so that a
    path continues another one without repeating its last sample).  ``cycle(0.0, 0.4e-9, n=200)``
    starts at h = 2 pm, not at 0, and ends at 0.4 nm exactly; prepend the start if you need it,
    ``np.r_[0.0, cycle(0.0, 0.4e-9)]``.

    Parameters
    ----------
    *turning_points : float
        At least two values (any unit: the path has the unit of its points, e.g. h_K [m]).
    n : int
        Samples per segment, >= 1 (default 200).

    Returns
    -------
    numpy.ndarray
        ``n * (len(turning_points) - 1)`` samples; the turning points after the first are
        samples ``n - 1``, ``2 n - 1``, ...

    Examples
    --------
    >>> cycle(0.0, 1.0, 0.0, n=2)
    array([0.5, 1. , 0.5, 0. ])
    """
    pts = [float(x) for x in turning_points]
    if len(pts) < 2:
        raise ParameterError("turning_points", pts, "at least two points")
    if n < 1:
        raise ParameterError("n", n, "n >= 1")
    segs = [np.linspace(a, b, n + 1)[1:] for a, b in zip(pts[:-1], pts[1:])]
    return np.concatenate(segs)


__all__ = ["ContactLab", "LabResult", "cycle", "DOFS"]
