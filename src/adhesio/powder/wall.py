"""The wall friction test (Jenike; ASTM D6128) in DEM: the powder sliding on a flat wall.

The cell (:class:`WallCell`) is the layered shear cell of :mod:`adhesio.powder.sample` with its
bottom boundary layer replaced by a flat wall: an engine plane wall (normal +z, at the top of
where the bottom layer was) of a chosen material, rigid (:class:`adhesio.dem.Rigid` of the
particles' law) or deformable with the particles' own elastic constants, and with the friction
coefficient of the particle-wall contact as an option (default the particles' own).  Periodic
in x and y; on top the rough boundary layer, servo-controlled to the wall normal stress sigma_w
and moving in x.  The relative motion is the one of Jenike's tester, whose shear ring (the
powder and its lid) is pushed over the fixed wall sample; whether the wall or the lid moves
makes no difference to a periodic cell.

The layered cell's driver (the servo, the lid's motion, the stage averages) reads the force
the bulk exerts on the bottom layer.  Here the bottom layer's rows are kept as rows that meet
nothing (a material without interactions, centred on the wall plane, at rest): before each of
its calls the driver finds the wall's force on them (:class:`WallDriver`), so the servo, the
boundary stresses and the height between the wall plane and the lid are the layered cell's,
unchanged.

Procedure (:class:`WallTest`, the shear test's machinery: stages, checkpoints, stop and resume,
progress): the sample is prepared at the largest sigma_w, then for every sigma_w in descending
order (the standard's order: consolidate at the largest load, then reduce it) it is servoed to
sigma_w without sliding and slid until steady state (the shear test's pre-shear stage:
:func:`adhesio.powder.shear.steady_state` on the stress ratio and the porosity over successive
windows of lid displacement / height).  Each point is the mean (sigma_w, tau_w) of its last
window.

The wall yield locus (:func:`wall_locus`): per point the wall friction angle phi_x =
arctan(tau_w / sigma_w) (the line through the origin and the point, as hopper design uses it),
and over the valid points the least-squares line tau_w = tan(phi_w) sigma_w + tau_a (its slope
angle and its intercept, the adhesion to the wall).  A point is valid when its stage was steady,
the sliding happened at the wall and its inertial number stayed within the validated range.
The sliding at the wall (``wall_slip``) is the mean x velocity of the contact points of the
particles touching the wall, v_x - r omega_y, over the lid's velocity, averaged over the
stage's last window: 1 when the sample slides on the wall as a block, 0 when it shears within
itself or its first layer rolls on the wall; below 1/2 the wall's friction is not known to be
mobilised, and the point is a lower bound of the wall's strength.  The
angle for design, ``phi_x_design``, is the largest phi_x of the valid points (the rougher wall
needs the steeper hopper: the conservative choice; a cohesive wall locus has its largest angle
at the smallest sigma_w).
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from .. import dem
from ..dem import io
from ..dem.laws import law_of
from ..errors import ParameterError
from . import quasistatic as qs
from .sample import BoundaryDriver, Cell, CellSpec, StageRecord, prepare
from .shear import ShearProtocol, ShearTest, _shear_stage

#: the wall's materials: a rigid wall of the particles' law, or a wall of their own constants
WALL_MATERIALS = ("rigid", "particle")

#: the adhesion of the particle-wall contact: the particles' law's own, or none
WALL_ADHESIONS = ("same", "none")

#: a point whose contact points on the wall slide slower than this fraction of the lid's
#: velocity sheared within the powder (or rolled on the wall), not at the wall
WALL_SLIP_MIN = 0.5


@dataclass(frozen=True)
class WallSpec:
    """The wall of a wall friction test.

    material : ``"rigid"`` (the particles' law against an infinitely stiff wall) or
        ``"particle"`` (a wall of the particles' own elastic constants);
    friction : the friction coefficient [-] of the particle-wall contact (None: the particles'
        own, the law's ``mu`` or, for the Tomas law, its ``mu_i``);
    adhesion : ``"same"`` (the particles' law's adhesion against the wall) or ``"none"`` (a
        wall the particles do not stick to: :func:`without_adhesion`).
    """

    material: str = "rigid"
    friction: float | None = None
    adhesion: str = "same"

    def __post_init__(self):
        if self.material not in WALL_MATERIALS:
            raise ParameterError("wall_material", self.material, " | ".join(WALL_MATERIALS))
        check_wall_contact(self.friction, self.adhesion)

    def as_dict(self) -> dict:
        d = asdict(self)
        if d["adhesion"] == "same":     # the record of a folder written before the option
            del d["adhesion"]
        return d


def check_wall_contact(friction, adhesion: str) -> None:
    """Refuse a particle-wall friction coefficient outside [0, 10] (None: the particles' own)
    or an adhesion other than :data:`WALL_ADHESIONS`, naming ``wall_friction`` or
    ``wall_adhesion`` (the fields of the wall, hopper and drum tests)."""
    f = friction
    if f is not None and not (isinstance(f, (int, float)) and not isinstance(f, bool)
                              and math.isfinite(f) and 0.0 <= f <= 10.0):
        raise ParameterError("wall_friction", f, "[0, 10] (a friction coefficient)")
    if adhesion not in WALL_ADHESIONS:
        raise ParameterError("wall_adhesion", adhesion, " | ".join(WALL_ADHESIONS))


def with_wall_defaults(spec: dict, cls) -> dict:
    """A results folder's recorded ``spec`` of the dataclass ``cls`` (a hopper's or a drum's)
    with the defaults of ``cls``'s fields ``wall_friction`` and ``wall_adhesion`` where the
    record predates them (the particles' own contact), so that such a folder resumes."""
    added = {f.name: f.default for f in dataclasses.fields(cls)
             if f.name in ("wall_friction", "wall_adhesion")}
    return dict(added, **spec)


def with_friction(law, mu: float | None):
    """The engine material ``law`` with the friction coefficient ``mu`` (None: unchanged): its
    field ``mu`` (Hertz-Mindlin, JKR, Luding, ...) or, for the Tomas law, its material's
    ``mu_i``; a ParameterError naming ``wall_friction`` for a law that has neither."""
    if mu is None:
        return law
    if dataclasses.is_dataclass(law):
        names = {f.name for f in dataclasses.fields(law)}
        if "mu" in names:
            return dataclasses.replace(law, mu=float(mu))
        inner = getattr(law, "material", None)
        if dataclasses.is_dataclass(inner) and "mu_i" in {f.name for f in dataclasses.fields(inner)}:
            return dataclasses.replace(law, material=dataclasses.replace(inner, mu_i=float(mu)))
    raise ParameterError("wall_friction", mu, "none (the particles' own friction) with the law "
                         f"{law_of(law).name}", "its material has no friction coefficient mu or mu_i")


def without_adhesion(law):
    """The engine material ``law`` without adhesion: for the Tomas law its material with
    F_H0 = 0 and kappa_p = 0 (no van der Waals pressure, so kappa = 0 and no load-dependent
    adhesion either: Eqs. 10, 17, 18), for a law with a work of adhesion (Hertz-Mindlin, JKR)
    that work set to 0; a ParameterError naming ``wall_adhesion`` for a law that has neither."""
    if dataclasses.is_dataclass(law):
        names = {f.name for f in dataclasses.fields(law)}
        if "adhesion_work" in names:
            return dataclasses.replace(law, adhesion_work=0.0)
        inner = getattr(law, "material", None)
        if dataclasses.is_dataclass(inner) and {"F_H0_given", "kappa_p_given"} <= \
                {f.name for f in dataclasses.fields(inner)}:
            return dataclasses.replace(law, material=dataclasses.replace(
                inner, F_H0_given=0.0, kappa_p_given=0.0))
    raise ParameterError("wall_adhesion", "none", "same with the law "
                         f"{law_of(law).name}", "its material has no adhesion to switch off")


def wall_law(law, friction: float | None = None, adhesion: str = "same"):
    """The particle-wall contact of the particles' law ``law``: its friction coefficient
    ``friction`` (:func:`with_friction`) and, for ``adhesion = "none"``, no adhesion
    (:func:`without_adhesion`); both checked by :func:`check_wall_contact`."""
    check_wall_contact(friction, adhesion)
    law = with_friction(law, friction)
    return without_adhesion(law) if adhesion == "none" else law


class WallCell(Cell):
    """The layered cell with a flat wall in place of its bottom boundary layer (module
    docstring).  ``wall`` (a :class:`WallSpec`): the wall's material and friction."""

    kind = "wall"

    def __init__(self, material, spec: CellSpec = CellSpec(), sigma_max: float = 1e4,
                 threads: int | None = None, wall: WallSpec = WallSpec()):
        if not isinstance(wall, WallSpec):
            raise ParameterError("wall", type(wall).__name__, "a WallSpec")
        self.wall = wall
        #: per chunk of lid motion: the mean sliding velocity at the wall over the lid's
        self.slip_log = []
        self._slips = []
        super().__init__(material, spec, sigma_max, threads)
        # the solid volume between the wall plane and the lid's mid-plane: the bulk and the
        # lower half of the lid's layer (the layered cell counts half of each layer)
        self.solid_volume -= 0.5 * len(self.bottom_ids) * math.pi / 6 * self.d50 ** 3

    def _build(self, state, model, law, rmin, sigma_max, box, threads):
        from ..dem.sim.models import NO_INTERACTION

        b = self.bottom_ids                     # a fresh state: rows are ids
        d50 = self.d50
        # the wall: where the bottom layer's particles had their tops
        z_w = float(state.x[b, 2].mean()) + 0.5 * d50
        self.wall_z = z_w
        # the bottom layer's rows: centred on the wall plane, tiny, of a material that meets
        # nothing; their mass stays the layer's (the driver holds them at rest)
        state.x[b, 2] = z_w
        state.radius[b] = 1e-3 * d50
        state.material[b] = 3
        contact = wall_law(law, self.wall.friction, self.wall.adhesion)
        wall_mat = dem.Rigid(contact) if self.wall.material == "rigid" else contact
        none = NO_INTERACTION
        model = dem.ContactModel([law, law, wall_mat, law],
                                 pairs={(0, 2): contact, (1, 2): none, (0, 3): none, (1, 3): none,
                                        (2, 3): none, (3, 3): none})
        self._plane = [dem.PlaneWall((0.0, 0.0, z_w), (0.0, 0.0, 1.0), material=2, name="wall")]
        super()._build(state, model, law, rmin, sigma_max, box, threads)
        # the layered cell's simulation has no plane walls: the same one with the wall
        self.sim = dem.Simulation(self.state, model, walls=self._plane, box=self._box,
                                  periodic=self.periodic, dt=self.sim.dt, gravity=(0.0, 0.0, 0.0),
                                  force=True, threads=self._threads, energy_every=0)

    def time_step(self, sigma: float) -> float:
        """The layered cell's step (:meth:`Cell.time_step`), also bounded by the contacts of the
        particles with the wall (stiffer than a particle pair on a rigid wall)."""
        dt = super().time_step(sigma)
        inputs = law_of(self._law).timestep_inputs(self._law, self._rmin / 2, 30.0 * sigma * self.d50 ** 2)
        est = dem.estimate_timestep(self.state, self.model, self._plane, **inputs)
        if est.contact < self.estimate.contact:
            self.estimate = est
            dt = qs.contact_time_step(est, self.spec.dt_fraction)
        return dt

    def boundary_forces(self):
        """(force on the lid's layer, force on the wall) [N] (3-vectors)."""
        _, _, t = self.rows()
        return self.sim.state.force[t].sum(axis=0), self.sim.wall_force(0)

    def load_wall_rows(self) -> None:
        """Put the wall's force on the bottom layer's rows (equal shares): what the layered
        cell's driver reads as the force on its bottom layer."""
        b = self.rows()[1]
        self.sim.state.force[b] = self.sim.wall_force(0) / len(b)

    def wall_slip_velocity(self) -> float | None:
        """The mean x velocity [m/s] of the contact points of the bulk particles on the wall
        (the wall at rest): v_x - r omega_y of every particle within 1 % of its radius of the
        wall plane (touching it; an adhesive law's contacts reach a little further, of no
        account here).  A particle that rolls on the wall has none, one that slides its
        sliding speed.  None when no particle touches the wall."""
        st = self.sim.state
        blk = self.rows()[0]
        r = st.radius[blk]
        on = st.x[blk, 2] - r - self.wall_z < 0.01 * r
        if not np.any(on):
            return None
        rows = blk[on]
        return float(np.mean(st.v[rows, 0] - st.radius[rows] * st.omega[rows, 1]))

    def run(self, nsteps: int, sigma: float, gamma_dot: float = 0.0, *args, **kwargs) -> dict:
        """:meth:`Cell.run`; while the lid moves, also the chunk's mean sliding velocity at the
        wall over the lid's (:meth:`wall_slip_velocity`, sampled at every call of the driver),
        appended to ``slip_log``."""
        self._slips = []
        out = super().run(nsteps, sigma, gamma_dot, *args, **kwargs)
        if gamma_dot > 0 and self._slips:
            self.slip_log.append(float(np.mean(self._slips)))
        return out

    def _driver(self, *args):
        return WallDriver(self, *args)


class WallDriver(BoundaryDriver):
    """The layered cell's :class:`~adhesio.powder.sample.BoundaryDriver` on a
    :class:`WallCell`: before each of its calls the wall's force goes onto the rows it reads
    for the bottom layer (:meth:`WallCell.load_wall_rows`); after each, while the lid moves,
    the sliding velocity at the wall over the lid's is sampled."""

    def __init__(self, cell: WallCell, *args):
        cell.load_wall_rows()
        super().__init__(cell, *args)

    def __call__(self, sim):
        self.cell.load_wall_rows()
        super().__call__(sim)
        c = self.cell
        if self.gamma_dot > 0:
            v = c.wall_slip_velocity()
            if v is not None:
                c._slips.append(v / (self.gamma_dot * c.height()))


class _WallCellOf:
    """The cell class of a wall test: builds :class:`WallCell` with the test's wall."""

    kind = WallCell.kind

    def __init__(self, wall: WallSpec):
        self.wall = wall

    def __call__(self, material, spec, sigma_max=1e4, threads=None):
        return WallCell(material, spec, sigma_max=sigma_max, threads=threads, wall=self.wall)


@dataclass(frozen=True)
class WallProtocol:
    """Parameters of the wall friction test (SI).

    sigma_w : the wall normal stresses [Pa], run in descending order (at least two: a locus);
    the others as in :class:`adhesio.powder.shear.ShearProtocol`'s pre-shear, strain being the
    lid's displacement over the cell height: slide until steady (``window``, ``steady_tol``,
    ``steady_tol_porosity``) after ``min_strain``, or up to ``max_strain``.
    """

    sigma_w: tuple = (10e3, 7e3, 5e3, 3e3)
    inertial_number: float = qs.I_TARGET
    min_strain: float = 0.15
    max_strain: float = 0.5
    window: float = 0.05
    steady_tol: float = 0.05
    chunk_strain: float = 0.005
    steady_tol_porosity: float = 0.005
    profile_bins: int = 0

    def __post_init__(self):
        sw = tuple(float(s) for s in self.sigma_w)
        if len(sw) < 2 or any(not (math.isfinite(s) and s > 0) for s in sw) or len(set(sw)) != len(sw):
            raise ParameterError("sigma_w", self.sigma_w, "two or more distinct positive stresses [Pa]")
        object.__setattr__(self, "sigma_w", tuple(sorted(sw, reverse=True)))
        self.stage_protocol()                  # the stages' own checks (names as here)

    def stage_protocol(self) -> ShearProtocol:
        """The shear test's protocol that runs each sliding stage (its pre-shear)."""
        return ShearProtocol(sigma_pre=self.sigma_w, fractions=(), inertial_number=self.inertial_number,
                             min_strain=self.min_strain, max_strain=self.max_strain,
                             window=self.window, steady_tol=self.steady_tol,
                             chunk_strain=self.chunk_strain, dt_per_level=False,
                             steady_tol_porosity=self.steady_tol_porosity,
                             profile_bins=self.profile_bins)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["sigma_w"] = list(self.sigma_w)
        return d


class WallTest(ShearTest):
    """The wall friction test with a results folder, checkpoints, stop and resume (those of
    :class:`adhesio.powder.shear.ShearTest`).

    out/ results.json (stages, wall_locus), table.csv, checkpoints/*.h5, vtk/*.vtu, series/*.csv
    """

    def __init__(self, material, spec: CellSpec, proto: WallProtocol, out, wall: WallSpec = WallSpec(),
                 threads=None, label: str = "", progress=None, vtk: bool = True,
                 model: dict | None = None, stop=None):
        if not isinstance(proto, WallProtocol):
            raise ParameterError("proto", type(proto).__name__, "a WallProtocol")
        self.wall = wall
        super().__init__(material, spec, proto, out, threads=threads, label=label,
                         progress=progress, vtk=vtk, model=model, stop=stop)
        self.cell_type = _WallCellOf(wall)
        self.results["spec"] = self._spec_record()
        del self.results["loci"]
        self.results["wall_locus"] = {}

    def _spec_record(self) -> dict:
        d = self.spec.as_dict()
        d["cell"] = WallCell.kind
        d["wall"] = self.wall.as_dict()
        return d

    @staticmethod
    def stage_names(proto: WallProtocol) -> list[str]:
        return [f"w{k}" for k in range(len(proto.sigma_w))]

    def run(self, resume: bool = False) -> dict:
        """Prepare the sample at the largest sigma_w, then slide it to steady state at every
        sigma_w, descending; ``resume``: skip the stages ``results.json`` records as finished.
        Returns the results (the content of ``results.json``)."""
        self._t0 = time.perf_counter()
        t_start = time.perf_counter()
        done = self._resumed() if resume else {}
        sw = list(self.proto.sigma_w)
        stage = self.proto.stage_protocol()
        if "prep" in done:
            self.cell = self.cell_type(self.material, self.spec, sigma_max=sw[0], threads=self.threads)
            last = "prep"
        else:
            rec = StageRecord("prep")
            self.cell, summ = prepare(self.material, self.spec, sw[0], sigma_max=sw[0],
                                      threads=self.threads, record=rec, cell_type=self.cell_type)
            summ["I_flag"] = ""
            self._finish("prep", summ, rec)
            last = None
            self._stop_point("prep")
        for name, s in zip(self.stage_names(self.proto), sw):
            if name in done:
                last = name
                continue
            part = self._partial(name) if resume else None
            if part is None and last is not None:
                self._load(last)
            rec, c, carry = self._stage_start(name, s, part, 200000)
            # the sliding at the wall per chunk (a stage resumed part-way: from where it resumed)
            self.cell.slip_log = []
            summ = _shear_stage(self.cell, s, stage, "pre", rec, self.progress, carry,
                                self._pause(name, rec, c))
            summ["mode"] = "wall"
            summ["consolidation_converged"] = c["converged"]
            summ["porosity_consolidated"] = c["porosity"]
            nwin = max(2, int(round(stage.window / stage.chunk_strain)))
            log = self.cell.slip_log[-nwin:]
            summ["wall_slip"] = float(np.mean(log)) if log else math.nan
            self._finish(name, summ, rec)
            self._stop_point(name)
            last = name
        self.results["wall_time"] = self.results.get("wall_time", 0.0) + time.perf_counter() - t_start
        self.evaluate()
        return self.results

    def evaluate(self) -> dict:
        return evaluate_wall(self.results, self.out)


def point_reasons(stage: dict) -> list[str]:
    """Why a sliding stage is no point of the wall yield locus ([] if it is one)."""
    out = []
    if stage.get("status") != "steady":
        out.append(stage.get("steady_flag") or "not steady")
    slip = stage.get("wall_slip", math.nan)
    if not (isinstance(slip, (int, float)) and slip >= WALL_SLIP_MIN):
        out.append(f"sheared within the powder, not at the wall (the contact points on the wall slid "
                   f"at {slip:.2g} of the lid's velocity, below {WALL_SLIP_MIN:g}): the point is a "
                   "lower bound of the wall's strength")
    why = qs.beyond_validated(stage.get("I_max"))
    if why:
        out.append(why)
    return out


def wall_locus(results: dict) -> dict:
    """The wall yield locus of a wall test's results (module docstring): the points (SI,
    angles in degrees) with their validity, the least-squares line through the valid ones and
    ``phi_x_design``."""
    st = results["stages"]
    sw = sorted((float(s) for s in results["protocol"]["sigma_w"]), reverse=True)
    points = []
    for k, s in enumerate(sw):
        g = st.get(f"w{k}")
        if g is None:
            continue
        sig, tau = float(g["sigma"]), float(g["tau"])
        reasons = point_reasons(g)
        points.append({"sigma_w_target": s, "sigma_w": sig, "tau_w": tau,
                       "phi_x": math.degrees(math.atan2(tau, sig)) if sig > 0 else math.nan,
                       "steady": g.get("status") == "steady", "wall_slip": g.get("wall_slip", math.nan),
                       "porosity": g.get("porosity", math.nan),
                       "bulk_density": g.get("bulk_density", math.nan),
                       "I_max": g.get("I_max"), "I_flag": g.get("I_flag", ""),
                       "valid": not reasons, "reasons": reasons})
    ok = [p for p in points if p["valid"]]
    out = {"points": points, "n_valid": len(ok), "units": {"sigma_w": "Pa", "tau_w": "Pa",
                                                           "phi_x": "deg", "phi_w": "deg",
                                                           "tau_adhesion": "Pa"}}
    if len(ok) >= 2:
        a, b = np.polyfit([p["sigma_w"] for p in ok], [p["tau_w"] for p in ok], 1)
        out["fit"] = {"slope": float(a), "phi_w": math.degrees(math.atan(a)), "tau_adhesion": float(b),
                      "points": len(ok)}
    else:
        out["fit"] = None
    if ok:
        best = max(ok, key=lambda p: p["phi_x"])
        out["phi_x_design"] = best["phi_x"]
        out["sigma_w_of_design"] = best["sigma_w"]
    else:
        out["phi_x_design"] = None
        out["sigma_w_of_design"] = None
    return out


def evaluate_wall(results: dict, out=None) -> dict:
    """The wall yield locus (:func:`wall_locus`) into ``results`` (and, with ``out``, into its
    results.json and table.csv)."""
    loc = wall_locus(results)
    results["wall_locus"] = loc
    if out is not None:
        from pathlib import Path

        out = Path(out)
        io.atomic_write_text(out / "results.json", json.dumps(results, indent=1, default=float))
        keys = ["sigma_w_target", "sigma_w", "tau_w", "phi_x", "steady", "wall_slip", "porosity",
                "bulk_density", "I_max", "valid"]
        lines = [",".join(keys) + "\n"]
        for p in loc["points"]:
            lines.append(",".join(str(p[k]) if isinstance(p[k], (bool, str)) or p[k] is None
                                  else f"{p[k]:.6g}" for k in keys) + "\n")
        io.atomic_write_text(out / "table.csv", "".join(lines))
    return loc


def format_locus(loc: dict) -> list[str]:
    """The lines ``adhesio test wall`` prints for a wall yield locus."""
    lines = [f"{'sigma_w':>9} {'tau_w':>9} {'phi_x':>6} {'slip':>5} {'I_max':>8}"]
    for p in loc["points"]:
        lines.append(f"{p['sigma_w'] / 1e3:7.3g}kPa {p['tau_w'] / 1e3:7.3g}kPa {p['phi_x']:6.1f} "
                     f"{p['wall_slip']:5.2f} {p['I_max']:8.2g}"
                     + ("" if p["valid"] else " INVALID: " + "; ".join(p["reasons"])))
    f = loc.get("fit")
    if f:
        lines.append(f"wall yield locus tau_w = tan(phi_w) sigma_w + tau_a ({f['points']} valid points): "
                     f"phi_w = {f['phi_w']:.1f} deg, tau_a = {f['tau_adhesion'] / 1e3:.3g} kPa")
    else:
        lines.append(f"no wall yield locus line: {loc['n_valid']} valid point(s), a line needs two")
    if loc.get("phi_x_design") is not None:
        lines.append(f"wall friction angle for design phi_x = {loc['phi_x_design']:.1f} deg (the "
                     f"largest of the valid points, at sigma_w = {loc['sigma_w_of_design'] / 1e3:.3g} kPa)")
    return lines


def plot_locus(loc: dict, path, title: str = "") -> None:
    """The wall yield locus: the points (invalid ones hollow), the fitted line and the line
    through the origin at phi_x_design."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    pts = loc["points"]
    smax = max([p["sigma_w"] for p in pts] + [1.0])
    for p in pts:
        ax.plot(p["sigma_w"] / 1e3, p["tau_w"] / 1e3, "o", color="C0",
                mfc="C0" if p["valid"] else "none")
    s = np.linspace(0.0, 1.1 * smax, 20)
    f = loc.get("fit")
    if f:
        ax.plot(s / 1e3, (f["slope"] * s + f["tau_adhesion"]) / 1e3, "-", color="C0",
                label=f"fit: phi_w = {f['phi_w']:.1f}°, tau_a = {f['tau_adhesion'] / 1e3:.2g} kPa")
    if loc.get("phi_x_design") is not None:
        ax.plot(s / 1e3, math.tan(math.radians(loc["phi_x_design"])) * s / 1e3, "--", color="C1",
                label=f"phi_x for design = {loc['phi_x_design']:.1f}°")
    ax.set_xlim(0, 1.1 * smax / 1e3)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("wall normal stress σ_w [kPa]")
    ax.set_ylabel("wall shear stress τ_w [kPa]")
    if title:
        ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


__all__ = ["WallSpec", "WallCell", "WallDriver", "WallProtocol", "WallTest", "WALL_MATERIALS",
           "WALL_SLIP_MIN", "WALL_ADHESIONS", "check_wall_contact", "with_wall_defaults", "with_friction",
           "without_adhesion", "wall_law", "wall_locus", "evaluate_wall", "point_reasons",
           "format_locus", "plot_locus"]
