"""The hopper discharge test: a silo filled by pouring, settled, then opened.

The vessel is a flat-bottomed cylinder of diameter ``d_silo`` on a plate with a central
circular orifice of diameter ``d_orifice`` (meshes: :func:`~adhesio.dem.geometry.primitives.cylinder`
and :func:`~adhesio.dem.geometry.primitives.orifice_plate`), or a cylinder on a conical hopper
of half-angle ``theta`` to the axis (:func:`~adhesio.dem.geometry.primitives.silo`), or a
user's mesh (``mesh``, ``mesh_unit``: the outlet at its lowest z, about the vertical axis through
the centre of its bounding box).  The orifice lies in z = 0.

1. **fill**: a plane wall (the gate) closes z = 0; an :class:`~adhesio.dem.flux.Insert` pours
   ``n`` particles (log-normal diameters about d50) into a cylinder above the expected bed;
   the bed settles until the mean kinetic energy per particle is below ``settle_ke`` m g d50
   (m the mean particle mass), or ``max_fill_time``;
2. **discharge**: the gate moves down at ``gate_speed`` and stops below the outlet region; an
   :class:`~adhesio.dem.flux.Outlet` (the half-space ``outlet_depth`` d50 below the orifice)
   removes what leaves and records the discharged mass m(t).  The discharge ends when the
   silo is empty, when the flow stopped (no mass through the outlet for ``stop_time``), or
   at ``max_time``; or, with ``max_discharged`` < 1, once that fraction of the poured mass has
   left (status ``measured``: a rate under a head that fell by no more).  A flow that stopped
   with particles over the orifice (centres in the column of radius D/2 above it, at any
   height: an arch can span the cone some diameters above a small outlet) and those at rest
   (mean kinetic energy of the particles left below ``stop_ke`` m g d50) **arched**; a flow that stopped with
   nothing over the orifice **emptied**, whether or not what is left still moves (a flat
   bottom keeps its dead zones, where spheres without rolling friction may roll on).

Measured: m(t) (``mass_flow.csv``); the steady mass flow rate W, the slope of a least-squares
line through m(t) over the middle part of the discharge (from ``fit_from`` to ``fit_to`` of the
discharged mass), with the slope's standard error (of the fit: the samples of a cumulative
series are correlated, so the spread over realisations, ``adhesio study``, is the honest
interval); the bulk density near the outlet (the particles' volume with centres in the
cylinder of radius D/2 and height D above the orifice over its volume, averaged over the fit
window) and of the settled bed (the cylinder of radius d_silo/4 between 25 % and 75 % of the
bed height); arching and the time the flow stopped.

Every ``checkpoint_every`` decision intervals (``chunk_time``) the state is checkpointed
(the engine's checkpoint, which holds the insert's and the outlet's state), so a resumed
test continues bitwise.  Results: ``results.json``, ``mass_flow.csv``; docs/powder.md,
"Hopper discharge".
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError

G = 9.81


@dataclass(frozen=True)
class HopperSample:
    """The vessel and the particles (SI; angles in degrees)."""

    #: particles poured (0: as many as fill the bed to ``fill_height``)
    n: int = 300
    d50: float | None = None
    sigma_ln: float = 0.1
    rho: float = 2700.0
    seed: int = 1
    #: silo diameter [m] (default 10 d50; with ``mesh``: the smaller width of its box)
    d_silo: float | None = None
    #: orifice diameter [m] (default 5 d50; required with ``mesh``)
    d_orifice: float | None = None
    #: hopper half-angle to the axis [deg]; 0: a flat bottom
    theta: float = 0.0
    #: bed height to fill to [m] (with n = 0)
    fill_height: float | None = None
    #: height of the cylindrical part [m] (default: room for the pour above the bed)
    silo_height: float | None = None
    #: a mesh file (STL/OBJ) of the vessel, with its length unit
    mesh: str | None = None
    mesh_unit: str | None = None
    damping: float = 0.1
    dt_fraction: float = 0.5
    segments: int = 32
    #: friction coefficient [-] of the particle-wall contacts (the vessel and the gate); None:
    #: the particles' own (the law's ``mu``, the Tomas law's ``mu_i``); every other constant of
    #: the wall contact, the adhesion included, is the particles' law against a rigid wall
    wall_friction: float | None = None
    #: the adhesion of the particle-wall contacts: "same" (the particles' law's) or "none"
    wall_adhesion: str = "same"

    def __post_init__(self):
        if not (isinstance(self.n, (int, np.integer)) and not isinstance(self.n, bool)
                and (self.n == 0 or 20 <= self.n <= 10 ** 6)):
            raise ParameterError("n", self.n, "an integer in [20, 1e6], or 0 with fill_height")
        if (self.n == 0) == (self.fill_height is None):
            raise ParameterError("fill_height" if self.n == 0 else "n", self.fill_height if self.n == 0 else self.n,
                                 "one of n > 0 or fill_height (with n = 0)")
        for k in ("d50", "d_silo", "d_orifice", "fill_height", "silo_height"):
            v = getattr(self, k)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(k, v, "(0, inf) m")
        if not (0 <= self.sigma_ln <= 0.5):
            raise ParameterError("sigma_ln", self.sigma_ln, "[0, 0.5]")
        if not (math.isfinite(self.rho) and self.rho > 0):
            raise ParameterError("rho", self.rho, "(0, inf) kg/m^3")
        if not (isinstance(self.theta, (int, float)) and (self.theta == 0 or 1 <= self.theta < 80)):
            raise ParameterError("theta", self.theta, "0 (a flat bottom) or [1, 80) deg (a cone; "
                                 "below 1 deg it is hundreds of orifices tall)")
        if self.mesh is not None and not self.mesh_unit:
            raise ParameterError("mesh_unit", self.mesh_unit, "a length unit such as mm (a mesh file has none)")
        if self.mesh is not None and self.d_orifice is None:
            raise ParameterError("d_orifice", None, "(0, inf) m, required with a mesh")
        if self.mesh is not None and self.theta:
            raise ParameterError("theta", self.theta, "0 with a mesh (the mesh is the vessel)")
        if self.d_silo is not None and self.d_orifice is not None and not self.d_orifice < self.d_silo:
            raise ParameterError("d_orifice", self.d_orifice, f"(0, d_silo = {self.d_silo:g}) m")
        if not (0 <= self.damping <= 1):
            raise ParameterError("damping", self.damping, "[0, 1]")
        if not (0 < self.dt_fraction <= 1):
            raise ParameterError("dt_fraction", self.dt_fraction, "(0, 1]")
        if not (isinstance(self.segments, (int, np.integer)) and self.segments >= 8 and self.segments % 8 == 0):
            raise ParameterError("segments", self.segments, "a multiple of 8, >= 8")
        from .wall import check_wall_contact

        check_wall_contact(self.wall_friction, self.wall_adhesion)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class HopperProtocol:
    """The fill, settle and discharge procedure (SI)."""

    #: settled: mean kinetic energy per particle below settle_ke m g d50
    settle_ke: float = 1e-3
    max_fill_time: float = 2.0
    #: discharge time limit [s]
    max_time: float = 5.0
    #: the flow stopped: no mass out for stop_time [s] (default 20 sqrt(D/g)) ...
    stop_time: float | None = None
    #: ... while the mean kinetic energy per particle is below stop_ke m g d50
    stop_ke: float = 1e-3
    #: the steady part of m(t): from fit_from to fit_to of the discharged mass
    fit_from: float = 0.2
    fit_to: float = 0.8
    #: decision interval [s]: the stop tests, the density samples and the progress
    chunk_time: float = 0.01
    #: steps between the outlet's samples of m(t)
    sample_every: int = 100
    gate_speed: float = 1.0
    #: depth of the outlet plane below the orifice [d50]
    outlet_depth: float = 3.0
    #: decision intervals between checkpoints
    checkpoint_every: int = 20
    #: the discharge ends once this fraction of the poured mass has left (status "measured":
    #: W from the flow under a head that fell by no more than that; 1: discharge it all)
    max_discharged: float = 1.0

    def __post_init__(self):
        f = self.max_discharged
        if not (isinstance(f, (int, float)) and not isinstance(f, bool) and 0.0 < f <= 1.0):
            raise ParameterError("max_discharged", f, "(0, 1] (a fraction of the poured mass)")
        for k in ("settle_ke", "stop_ke", "max_fill_time", "max_time", "chunk_time", "gate_speed",
                  "outlet_depth"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(k, v, "(0, inf)")
        if self.stop_time is not None and not (math.isfinite(self.stop_time) and self.stop_time > 0):
            raise ParameterError("stop_time", self.stop_time, "(0, inf) s")
        if not (0 <= self.fit_from < self.fit_to <= 1):
            raise ParameterError("fit_to" if 0 <= self.fit_from < 1 else "fit_from",
                                 self.fit_to if 0 <= self.fit_from < 1 else self.fit_from,
                                 f"0 <= fit_from < fit_to <= 1 (fit_from = {self.fit_from:g})")
        for k in ("sample_every", "checkpoint_every"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ParameterError(k, v, "an integer >= 1")
        if self.chunk_time > self.max_time:
            raise ParameterError("chunk_time", self.chunk_time, f"(0, max_time = {self.max_time:g}] s")

    def as_dict(self) -> dict:
        return asdict(self)


# --------------------------------------------------------------------------- analysis
def steady_rate(t, m, fit_from: float = 0.2, fit_to: float = 0.8) -> dict:
    """The steady mass flow rate of a discharge m(t) [kg/s]: the least-squares slope of m(t)
    over the samples with m between ``fit_from`` and ``fit_to`` of the final mass, with its
    standard error (NaN with fewer than five samples)."""
    t, m = np.asarray(t, float), np.asarray(m, float)
    out = {"W": math.nan, "W_se": math.nan, "points": 0, "t0": math.nan, "t1": math.nan}
    if len(m) < 2 or not m[-1] > 0:
        return out
    sel = (m >= fit_from * m[-1]) & (m <= fit_to * m[-1])
    k = np.flatnonzero(sel)
    out["points"] = int(len(k))
    if len(k) < 5 or t[k[-1]] <= t[k[0]]:
        return out
    x, y = t[k], m[k]
    xm, ym = x.mean(), y.mean()
    sxx = float(np.sum((x - xm) ** 2))
    b = float(np.sum((x - xm) * (y - ym)) / sxx)
    a = ym - b * xm
    res = y - a - b * x
    se = math.sqrt(float(np.sum(res ** 2)) / (len(k) - 2) / sxx)
    out.update(W=b, W_se=se, t0=float(x[0]), t1=float(x[-1]))
    return out


def beverloo(D, d, rho_b, C: float = 0.58, k: float = 1.5, g: float = G) -> float:
    """Beverloo's mass flow rate W = C rho_b sqrt(g) (D - k d)^(5/2) [kg/s] (Beverloo,
    Leniger and van de Velde, Chem. Eng. Sci. 15 (1961) 260); 0 for D <= k d."""
    D = np.asarray(D, float)
    return C * rho_b * math.sqrt(g) * np.clip(D - k * d, 0.0, None) ** 2.5


# --------------------------------------------------------------------------- geometry
class _Vessel:
    """The resolved geometry: meshes, the orifice, the pour region, the bed."""

    def __init__(self, spec: HopperSample, d50: float):
        from ..dem.geometry import TriangleMesh, primitives

        self.d50 = d50
        rmax = 0.5 * d50 * math.exp(2 * spec.sigma_ln)
        v_mean = math.pi / 6 * d50 ** 3 * math.exp(4.5 * spec.sigma_ln ** 2)
        if spec.mesh is not None:
            mesh = TriangleMesh.from_file(spec.mesh, unit=spec.mesh_unit)
            lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
            centre = 0.5 * (lo[:2] + hi[:2])
            # the outlet in z = 0 on the axis
            shift = np.array([-centre[0], -centre[1], -lo[2]])
            mesh = TriangleMesh(mesh.vertices + shift, mesh.triangles, source=spec.mesh)
            width = float(min(hi[0] - lo[0], hi[1] - lo[1]))
            self.D = float(spec.d_orifice)
            self.d_silo = float(spec.d_silo or width)
            self.meshes = [("vessel", mesh)]
            self.top = float(hi[2] - lo[2])
            self.pour = (0.4 * width - rmax, 0.6 * self.top, self.top)
            self.bed_height = math.nan
            self.n = spec.n if spec.n else self._n_of(spec.fill_height, v_mean, spec)
            self.kind = "mesh"
            return
        self.d_silo = float(spec.d_silo if spec.d_silo is not None else 10 * d50)
        self.D = float(spec.d_orifice if spec.d_orifice is not None else 5 * d50)
        if not self.D < self.d_silo:
            if spec.d_orifice is None:      # the silo given, narrower than the default orifice
                raise ParameterError("d_silo", spec.d_silo, f"({self.D:g}, inf) m: wider than the "
                                     "orifice (by default 5 d50)")
            raise ParameterError("d_orifice", self.D, f"(0, d_silo = {self.d_silo:g}) m")
        R, ro = 0.5 * self.d_silo, 0.5 * self.D
        th = math.radians(spec.theta)
        self.h_cone = (R - ro) / math.tan(th) if th > 0 else 0.0
        self.theta = spec.theta
        self.n = spec.n if spec.n else self._n_of(spec.fill_height, v_mean, spec)
        self.bed_height = self._height_of(self.n * v_mean / 0.6)
        z0 = 1.15 * self.bed_height + d50
        if z0 < self.h_cone:
            # a bed within the cone: the pour (a cylinder of the silo's radius) above the cone's
            # top, never where the cone is narrower than it
            z0 = self.h_cone + d50
        z1 = z0 + max(self.bed_height - self.h_cone, 4 * d50)
        H = (spec.silo_height if spec.silo_height is not None else z1 + d50 - self.h_cone)
        self.top = self.h_cone + H
        if self.top < z1:
            raise ParameterError("silo_height", H, f"[{z1 - self.h_cone:.4g}, inf) m",
                                 "room for the pour above the expected bed")
        self.pour = (R - 1.05 * rmax, z0, z1)
        seg = int(spec.segments)
        import warnings

        from ..dem.geometry import GeometryWarning

        with warnings.catch_warnings():      # a tube, a plate and a hopper are open surfaces
            warnings.simplefilter("ignore", GeometryWarning)
            if th > 0:
                self.meshes = [("silo", primitives.silo(self.d_silo, H, th, self.D, segments=seg, rings=3))]
            else:
                self.meshes = [("tube", primitives.cylinder(R, H, segments=seg, rings=2)),
                               ("plate", primitives.orifice_plate(self.d_silo, self.D, segments=seg,
                                                                  rings=2))]
        self.kind = "conical" if th > 0 else "flat"

    def _volume_below(self, h: float) -> float:
        R, ro = 0.5 * self.d_silo, 0.5 * self.D
        if self.h_cone <= 0:
            return math.pi * R * R * h
        hc = min(h, self.h_cone)
        r = ro + (R - ro) * hc / self.h_cone
        v = math.pi * hc / 3 * (ro * ro + ro * r + r * r)
        return v + math.pi * R * R * max(h - self.h_cone, 0.0)

    def _height_of(self, volume: float) -> float:
        lo, hi = 0.0, 1.0
        while self._volume_below(hi) < volume:
            hi *= 2
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self._volume_below(mid) < volume else (lo, mid)
        return hi

    def _n_of(self, h, v_mean, spec) -> int:
        if spec.mesh is not None:
            raise ParameterError("fill_height", h, "not with a mesh: give n")
        n = int(round(0.6 * self._volume_below(h) / v_mean))
        if not 20 <= n <= 10 ** 6:
            raise ParameterError("fill_height", h, "a height that holds 20 to 1e6 particles",
                                 f"{n} particles")
        return n

    def record(self) -> dict:
        return {"kind": self.kind, "d_silo": self.d_silo, "d_orifice": self.D,
                "d_orifice_over_d50": self.D / self.d50, "top": self.top, "n": self.n,
                "bed_height_expected": self.bed_height, "pour_region": list(self.pour),
                "theta": getattr(self, "theta", 0.0)}


# --------------------------------------------------------------------------- the test
class HopperTest:
    """The fill, settle and discharge of one silo with a results folder and resume.

    out/ results.json, mass_flow.csv, checkpoints/*.h5, vtk/*.vtu"""

    def __init__(self, material, spec: HopperSample, proto: HopperProtocol, out, threads=None,
                 label: str = "", progress=None, vtk: bool = True, model: dict | None = None,
                 stop=None):
        from .shear import _model_info

        self.material, self.spec, self.proto = material, spec, proto
        self.out = Path(out)
        self.threads = threads
        self.progress = progress
        self.vtk = vtk
        self.stop = stop
        self.results = {"label": label, "spec": spec.as_dict(), "protocol": proto.as_dict(),
                        "model": _model_info(material) if model is None else dict(model),
                        "threads": threads, "stages": {}, "wall_time": 0.0}
        self._build()

    # ------------------------------------------------------------------ set-up
    def _build(self):
        from .. import dem
        from ..dem.geometry import MeshWall
        from ..dem.laws import law_of
        from ..dem.sim.models import engine_material
        from .sample import make_law
        from .wall import wall_law

        spec = self.spec
        d = law_of(engine_material(self.material, spec.damping)).reference_diameter(
            engine_material(self.material, spec.damping))
        d50 = spec.d50 if spec.d50 is not None else d
        if d50 is None:
            raise ParameterError("d50", None, "a particle diameter (the material has none)")
        self.d50 = float(d50)
        rmin = 0.5 * self.d50 * math.exp(-2 * spec.sigma_ln)
        rmax = 0.5 * self.d50 * math.exp(2 * spec.sigma_ln)
        law = make_law(self.material, spec.damping, rmax)
        contact = wall_law(law, spec.wall_friction, spec.wall_adhesion)
        # a wall contact other than the particles' own law has no mixing rule: it is given
        model = (dem.ContactModel([law, dem.Rigid(law)]) if contact is law else
                 dem.ContactModel([law, dem.Rigid(contact)], pairs={(0, 1): contact}))
        self.vessel = v = _Vessel(spec, self.d50)
        self.n = v.n
        meshes = [MeshWall(m, material=1, name=name) for name, m in v.meshes]
        gate = dem.PlaneWall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=1, name="gate")
        R = 0.5 * v.d_silo
        lo = np.array([-R - 3 * self.d50, -R - 3 * self.d50, -(self.proto.outlet_depth + 4) * self.d50])
        hi = np.array([R + 3 * self.d50, R + 3 * self.d50, v.top + 2 * self.d50])
        rp = np.array([rmin, rmax])
        probe = dem.ParticleState.spheres(np.zeros((2, 3)), rp, np.full(2, spec.rho),
                                          material=np.zeros(2, np.int32))
        dt = spec.dt_fraction * dem.estimate_timestep(probe, model, [gate, *meshes]).limit
        empty = dem.ParticleState.spheres(np.zeros((0, 3)), np.zeros(0), np.zeros(0),
                                          material=np.zeros(0, np.int32))
        self.sim = dem.Simulation(empty, model, walls=[gate], box=(lo, hi), dt=dt,
                                  gravity=(0.0, 0.0, -G), energy_every=0, threads=self.threads,
                                  meshes=meshes, skin=0.2 * self.d50, force=True)
        self.m_mean = spec.rho * math.pi / 6 * self.d50 ** 3 * math.exp(4.5 * spec.sigma_ln ** 2)
        rad = dem.LogNormal(0.5 * self.d50, spec.sigma_ln) if spec.sigma_ln > 0 else 0.5 * self.d50
        pr, z0, z1 = v.pour
        self.chunk = max(1, int(round(self.proto.chunk_time / dt / self.proto.sample_every))) \
            * self.proto.sample_every
        self.insert = dem.Insert(dem.Cylinder((0.0, 0.0), pr, z0, z1), rad, spec.rho, material=0,
                                 count=self.n, seed=spec.seed, every=self.chunk, name="pour")
        self.outlet = dem.Outlet(dem.HalfSpace((0.0, 0.0, -self.proto.outlet_depth * self.d50),
                                               (0.0, 0.0, -1.0)), every=self.proto.sample_every,
                                 name="drain")
        self.insert.bind(self.sim)
        self.outlet.bind(self.sim)
        self.results["geometry"] = v.record()
        self.results["d50"] = self.d50
        self.results["dt"] = dt

    # ------------------------------------------------------------------ measures
    def _ke_ratio(self) -> float:
        st = self.sim.state
        if not st.n:
            return 0.0
        kt, kr = st.kinetic_energy()
        return (kt + kr) / st.n / (self.m_mean * G * self.d50)

    def _over_orifice(self, shrink: float = 0.0) -> tuple[int, float]:
        """(particles with centres in the cylinder of radius D/2 - shrink and height D above
        the orifice, their volume fraction of it)."""
        st = self.sim.state
        D = self.vessel.D
        r = 0.5 * D - shrink
        x = st.x
        inside = (x[:, 0] ** 2 + x[:, 1] ** 2 <= r * r) & (x[:, 2] >= 0.0) & (x[:, 2] <= D)
        vol = float(np.sum(4.0 / 3.0 * math.pi * st.radius[inside] ** 3))
        return int(inside.sum()), vol / (math.pi * r * r * D)

    def _held_over_orifice(self) -> int:
        """Particles with centres in the column of radius D/2 above the orifice (any height):
        held over the hole when the flow has stopped (an emptied silo keeps its dead zones
        outside it)."""
        x = self.sim.state.x
        r = 0.5 * self.vessel.D
        return int(np.count_nonzero((x[:, 0] ** 2 + x[:, 1] ** 2 <= r * r) & (x[:, 2] >= 0.0)))

    def _bed_density(self) -> float:
        st = self.sim.state
        if not st.n:
            return math.nan
        top = float(np.percentile(st.x[:, 2], 95)) + 0.5 * self.d50
        zb = self.vessel.h_cone if self.vessel.kind == "conical" else 0.0
        z0, z1 = zb + 0.25 * (top - zb), zb + 0.75 * (top - zb)
        r = 0.25 * self.vessel.d_silo
        x = st.x
        inside = (x[:, 0] ** 2 + x[:, 1] ** 2 <= r * r) & (x[:, 2] >= z0) & (x[:, 2] <= z1)
        if not z1 > z0:
            return math.nan
        vol = float(np.sum(4.0 / 3.0 * math.pi * st.radius[inside] ** 3))
        return self.spec.rho * vol / (math.pi * r * r * (z1 - z0))

    # ------------------------------------------------------------------ files
    def _ckpt(self, name):
        return self.out / "checkpoints" / f"{name}.h5"

    def _save_results(self):
        from ..dem import io

        self.out.mkdir(parents=True, exist_ok=True)
        io.atomic_write_text(self.out / "results.json", json.dumps(_clean(self.results), indent=1))

    def _save(self, name, meta):
        from ..dem import io

        io.save_checkpoint(self._ckpt(name), self.sim, dict(meta, step=int(self.sim.state.step)))

    def _resumed(self) -> dict | None:
        """The meta of the latest checkpoint of a resumed folder (restored into the simulation),
        or None; refused when the folder holds another test."""
        from ..dem import io

        p = self.out / "results.json"
        if not p.exists():
            return None
        old = json.loads(p.read_text())
        now = json.loads(json.dumps(_clean(self.results)))
        # a folder written before the sample had the wall's friction and adhesion: their
        # defaults (the particles' own)
        old_spec = old.get("spec")
        if isinstance(old_spec, dict):
            from .wall import with_wall_defaults

            old_spec = with_wall_defaults(old_spec, HopperSample)
        if old_spec != now["spec"] or old.get("protocol") != now["protocol"] or \
                old.get("model") != now["model"]:
            raise ParameterError("--resume", str(self.out), "a results folder of the same test",
                                 "its sample, protocol or contact law differ")
        self.results["stages"] = old.get("stages", {})
        self.results["wall_time"] = old.get("wall_time", 0.0)
        if "summary" in old:
            self.results["summary"] = old["summary"]
        # the most advanced checkpoint: the end of the discharge or of the fill, or the latest
        # periodic (or interrupted) one
        best = None
        for name in ("discharge", "fill", "latest"):
            if self._ckpt(name).exists():
                meta = io.read_checkpoint(self._ckpt(name))[1]
                if best is None or int(meta.get("step", -1)) > best[1]:
                    best = (name, int(meta.get("step", -1)))
        if best is None:
            return None
        return io.restore_checkpoint(self.sim, self._ckpt(best[0]))

    def _stop_point(self, meta):
        if self.stop is None:
            return
        from ..dem.operations import StopRequested

        try:
            self.stop()
        except StopRequested as exc:
            exc.step, exc.stage = int(self.sim.state.step), meta["stage"]
            exc.checkpoint = self._ckpt("latest")
            self._save("latest", meta)
            raise

    def _report(self, stage, t, detail):
        if self.progress is not None:
            self.progress(stage, t, detail)

    # ------------------------------------------------------------------ procedure
    def run(self, resume: bool = False) -> dict:
        """Fill, settle, discharge (or continue from the latest checkpoint: ``resume``);
        returns the results (the content of results.json)."""
        t_start = time.perf_counter()
        meta = self._resumed() if resume else None
        self._save_results()
        if meta is None:
            meta = {"stage": "fill", "k": 0, "settled": False}
        if meta["stage"] == "fill":
            meta = self._fill(meta)
        if meta["stage"] == "discharge":
            self._discharge(meta)
        self.results["wall_time"] = self.results.get("wall_time", 0.0) + time.perf_counter() - t_start
        self._save_results()
        return self.results

    def _fill(self, meta) -> dict:
        sim, p = self.sim, self.proto
        k = int(meta["k"])
        t_fill0 = float(meta.get("t0", sim.state.time))
        status = "max fill time"
        while True:
            ke = self._ke_ratio()
            full = self.insert.inserted >= self.n
            if full and ke < p.settle_ke and sim.state.n:
                status = "settled"
                break
            if sim.state.time - t_fill0 >= p.max_fill_time:
                break
            sim.run(self.chunk, operations=[self.insert] if not full else [])
            k += 1
            self._report("fill", sim.state.time - t_fill0,
                         f"{self.insert.inserted}/{self.n} poured, KE/(m g d) = {self._ke_ratio():.2g}")
            m = {"stage": "fill", "k": k, "t0": t_fill0}
            if k % p.checkpoint_every == 0:
                self._save("latest", m)
            self._stop_point(m)
        st = sim.state
        over = self._over_orifice()
        summ = {"status": status, "settled": status == "settled", "time": st.time - t_fill0,
                "steps": int(st.step), "particles": int(st.n), "inserted": self.insert.inserted,
                "inserted_mass": self.insert.inserted_mass, "owed": self.insert.owed,
                "ke_ratio": self._ke_ratio(),
                "bed_height": float(st.x[:, 2].max() + 0.5 * self.d50) if st.n else 0.0,
                "bulk_density_bed": self._bed_density(), "solid_fraction_outlet": over[1],
                "report": self.insert.report()}
        meta = {"stage": "discharge", "k": 0, "t_open": float(st.time), "rho": [], "rho_t": []}
        self.results["stages"]["fill"] = summ
        self._save_results()
        self._save("fill", meta)
        if self.vtk:
            self._vtk("fill")
        self._stop_point(meta)
        return meta

    def _discharge(self, meta):
        sim, p, out = self.sim, self.proto, self.outlet
        D = self.vessel.D
        t_open = float(meta["t_open"])
        stop_time = p.stop_time if p.stop_time is not None else 20 * math.sqrt(D / G)
        gate = sim.wall_index("gate")
        z_park = -(p.outlet_depth + 2.0) * self.d50
        k = int(meta["k"])
        rho, rho_t = list(meta["rho"]), list(meta["rho_t"])
        status = "max time"
        while True:
            st = sim.state
            t = st.time - t_open
            # the gate: down at gate_speed until it is parked below the outlet region
            zg = float(sim.wall_position(gate)[2])
            sim.set_wall_velocity(gate, (0.0, 0.0, -p.gate_speed) if zg > z_park else (0.0, 0.0, 0.0))
            if k > 0 and st.n == 0:
                status = "emptied"
                break
            if p.max_discharged < 1.0 and out.mass >= p.max_discharged * self.insert.inserted_mass:
                status = "measured"
                break
            a = out.arrays()
            last = _last_change(a["time"], a["mass"])
            if k > 0 and st.time - max(last, t_open) >= stop_time:
                # no mass out for stop_time: emptied when nothing is left over the orifice
                # (what stays lies in the dead zones, and may still roll there: spheres
                # without rolling friction do), arched when what is over it is at rest
                if self._held_over_orifice() == 0:
                    status = "emptied"
                    break
                if self._ke_ratio() < p.stop_ke:
                    status = "arched"
                    break
            if t >= p.max_time:
                break
            sim.run(self.chunk, operations=[out])
            k += 1
            rho.append(self._over_orifice()[1] * self.spec.rho)
            rho_t.append(float(sim.state.time))
            self._report("discharge", sim.state.time - t_open,
                         f"{out.mass * 1e3:.4g} g out, {sim.state.n} left")
            m = {"stage": "discharge", "k": k, "t_open": t_open, "rho": rho, "rho_t": rho_t}
            if k % p.checkpoint_every == 0:
                self._save("latest", m)
            self._stop_point(m)
        a = out.arrays()
        tt = a["time"] - t_open
        fit = steady_rate(tt, a["mass"], p.fit_from, p.fit_to)
        rt = np.array(rho_t) - t_open
        win = (rt >= fit["t0"]) & (rt <= fit["t1"]) if math.isfinite(fit["t0"]) else np.zeros(len(rt), bool)
        rho_out = float(np.mean(np.array(rho)[win])) if win.any() else math.nan
        st = sim.state
        remaining = float(np.sum(st.mass)) if st.n else 0.0
        ins = self.insert.inserted_mass
        last = _last_change(a["time"], a["mass"]) - t_open
        arched = status == "arched"
        flags = []
        if arched:
            flags.append(f"arched at t = {last:.4g} s after {out.mass * 1e3:.4g} g")
        if status == "max time":
            flags.append(f"still flowing at max_time = {p.max_time:g} s")
        if not math.isfinite(fit["W"]):
            flags.append(f"{fit['points']} samples between {p.fit_from:g} and {p.fit_to:g} of the "
                         "discharged mass (5 needed)")
        fill = self.results["stages"].get("fill", {})
        if not fill.get("settled", True):
            flags.append("the bed never settled")
        stopped = status in ("arched", "emptied")
        summ = {"status": status, "arched": arched, "stopped_at": last if stopped else None,
                "W": fit["W"], "W_se": fit["W_se"], "fit_points": fit["points"],
                "fit_t0": fit["t0"], "fit_t1": fit["t1"], "bulk_density_outlet": rho_out,
                "discharged_mass": out.mass, "discharged_count": out.count,
                "remaining_mass": remaining, "remaining_count": int(st.n), "inserted_mass": ins,
                "mass_balance_error": (ins - out.mass - remaining) / ins if ins > 0 else math.nan,
                "time": float(st.time - t_open), "steps": int(st.step),
                "valid": bool(math.isfinite(fit["W"]) and not arched and status != "max time"
                              and fill.get("settled", True)),
                "flags": flags}
        out.write_csv(self.out / "mass_flow.csv")
        self.results["stages"]["discharge"] = summ
        self.results["summary"] = summary_of(self.results)
        self._save_results()           # the results first: a stage counts once its end is on disk
        self._save("discharge", {"stage": "done", "k": k, "t_open": t_open, "rho": rho, "rho_t": rho_t})
        if self.vtk:
            self._vtk("discharge")

    def _vtk(self, name):
        from ..dem import io

        d = self.out / "vtk"
        d.mkdir(parents=True, exist_ok=True)
        io.write_particles_vtk(str(d / name), self.sim.state)
        for k, w in enumerate(self.sim.meshes):
            self.sim.meshes.write_vtk(k, d / f"wall_{w.name}")     # (the writer adds .vtu)


def _last_change(t, m) -> float:
    """The time of the last sample at which m grew (the first sample's time without any)."""
    if len(m) == 0:
        return -math.inf
    grew = np.flatnonzero(np.diff(m) > 0)
    return float(t[grew[-1] + 1]) if len(grew) else float(t[0])


def summary_of(results: dict) -> dict:
    """The few numbers of a hopper test (a study task's result): W, its standard error, the
    bulk densities, arching, validity, D/d50."""
    f, d = results["stages"].get("fill", {}), results["stages"].get("discharge", {})
    g = results.get("geometry", {})
    return {"W": d.get("W"), "W_se": d.get("W_se"), "arched": d.get("arched"),
            "status": d.get("status"), "stopped_at": d.get("stopped_at"),
            "bulk_density_outlet": d.get("bulk_density_outlet"),
            "bulk_density_bed": f.get("bulk_density_bed"), "valid": d.get("valid"),
            "flags": d.get("flags", []), "d_orifice": g.get("d_orifice"), "d50": results.get("d50"),
            "d_orifice_over_d50": g.get("d_orifice_over_d50"),
            "mass_balance_error": d.get("mass_balance_error"),
            "discharged_mass": d.get("discharged_mass")}


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple:
    """The Wilson score 95 % interval of a binomial proportion k/n ((None, None) for n = 0)."""
    if n <= 0:
        return None, None
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (0.0 if k == 0 else max(0.0, c - h)), (1.0 if k == n else min(1.0, c + h))


#: the statistics of a variant of a hopper study, in the order of summary.csv
SUMMARY_KEYS = ("n", "n_valid", "W_mean", "W_std", "W_ci95", "W_min", "W_max", "W_se_fit_mean",
                "n_arched", "arching_fraction", "arching_lo95", "arching_hi95",
                "bulk_density_outlet_mean", "bulk_density_outlet_ci95", "bulk_density_bed_mean",
                "bulk_density_bed_ci95", "d_orifice", "d50", "d_orifice_over_d50", "flags")


def summarise(results: dict) -> dict:
    """The statistics of one variant of a hopper study from its tasks' results
    (``{"seed<K>": result}``, each with ``"hopper"``: :func:`summary_of`): W over the valid
    realisations (mean, sample standard deviation, 95 % interval of the mean by Student t,
    range, the mean of the fits' standard errors), the arching fraction over all of them with
    its Wilson 95 % interval, the bulk densities, and each invalid realisation's flags."""
    from .ensemble import invalid_flags, stats

    runs = {k: r["hopper"] for k, r in sorted(results.items()) if r.get("hopper")}
    valid = {k: h for k, h in runs.items() if h.get("valid")}
    w = stats([h["W"] for h in valid.values()])
    se = stats([h.get("W_se") for h in valid.values()])
    arched = sum(1 for h in runs.values() if h.get("arched"))
    lo, hi = wilson(arched, len(runs))
    ro = stats([h.get("bulk_density_outlet") for h in valid.values()])
    rb = stats([h.get("bulk_density_bed") for h in runs.values()])
    first = next(iter(runs.values()), {})
    return {"n": len(runs), "n_valid": len(valid), "W_mean": w["mean"], "W_std": w["std"],
            "W_ci95": w["ci95"], "W_min": w["min"], "W_max": w["max"], "W_se_fit_mean": se["mean"],
            "n_arched": arched, "arching_fraction": arched / len(runs) if runs else None,
            "arching_lo95": lo, "arching_hi95": hi,
            "bulk_density_outlet_mean": ro["mean"], "bulk_density_outlet_ci95": ro["ci95"],
            "bulk_density_bed_mean": rb["mean"], "bulk_density_bed_ci95": rb["ci95"],
            "d_orifice": first.get("d_orifice"), "d50": first.get("d50"),
            "d_orifice_over_d50": first.get("d_orifice_over_d50"),
            "flags": invalid_flags(runs)}


def describe_summary(s: dict) -> str:
    """A variant's hopper statistics as terminal lines."""
    from .ensemble import mean_pm

    if not s.get("n"):
        return "  no realisation finished"
    lines = [f"  D/d50 = {s['d_orifice_over_d50']:.3g}: W = {mean_pm(s['W_mean'], s['W_ci95'], 1e3, '.4g')} g/s "
             f"(mean ± 95 % CI, {s['n_valid']} of {s['n']} valid); arching "
             f"{s['n_arched']}/{s['n']} (95 % interval {s['arching_lo95']:.2f} to {s['arching_hi95']:.2f})"]
    if s.get("bulk_density_bed_mean") is not None:
        lines.append(f"  bulk density: bed {mean_pm(s['bulk_density_bed_mean'], s['bulk_density_bed_ci95'], 1, '.4g')}"
                     f" kg/m^3, outlet {mean_pm(s['bulk_density_outlet_mean'], s['bulk_density_outlet_ci95'], 1, '.4g')} kg/m^3")
    lines += [f"  {f}" for f in s.get("flags", [])]
    return "\n".join(lines)


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.generic):
        return _clean(v.item())
    return v


# --------------------------------------------------------------------------- the command
#: the options of ``adhesio test hopper`` and the field each one sets (refusals name the option)
OPTION_OF = {"n": "--n", "fill_height": "--fill-height", "sigma_ln": "--sigma-ln", "seed": "--seed",
             "rho": "--density", "d_silo": "--silo-diameter", "d_orifice": "--orifice",
             "theta": "--theta", "silo_height": "--silo-height", "mesh": "--mesh",
             "mesh_unit": "--unit", "dt_fraction": "--dt-fraction", "max_time": "--max-time",
             "max_fill_time": "--max-fill-time", "stop_time": "--stop-time", "d50": "--d50",
             "wall_friction": "--wall-friction", "wall_adhesion": "--wall-adhesion",
             "max_discharged": "--max-discharged"}


def add_parser(sub, formatter=None, model_choices=None):
    """The ``hopper`` subcommand of ``adhesio test`` (``sub``: its subparsers; ``model_choices``:
    the ``--model`` choices of the command line, given by it)."""
    s = sub.add_parser("hopper", prog="adhesio test hopper", formatter_class=formatter,
                       help="discharge of a silo through an orifice: mass flow rate, arching",
                       epilog="Fills the silo by pouring onto a closed gate, lets the bed settle, "
                              "opens the gate and measures the discharged mass m(t), the steady "
                              "mass flow rate W (with its standard error), the bulk density near "
                              "the outlet and arching (docs/powder.md, 'Hopper discharge').  "
                              "Lengths take a unit (5mm) or a multiple of d50 (6d).  The run time "
                              "grows about linearly with --n and with the simulated time.  "
                              "Progress, with the stage, the total and an ETA, goes to stderr.")
    s.add_argument("--material", default="limestone", help="preset or TOML file")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="material override with units, e.g. E=10MPa (repeatable)")
    s.add_argument("--model", choices=model_choices, default="tomas2007",
                   help="contact law: the Tomas law of the material, or its hertz-mindlin or jkr twin")
    s.add_argument("--mu", type=float, default=None, help="friction coefficient [-] (hertz-mindlin, jkr)")
    s.add_argument("--mu-roll", type=float, default=None, help="rolling friction coefficient [-]")
    s.add_argument("--adhesion-work", default=None,
                   help="work of adhesion (e.g. 0.35J/m^2) or 'auto' (hertz-mindlin, jkr)")
    s.add_argument("--n", type=int, default=None,
                   help="particles poured (default 300; not with --fill-height)")
    s.add_argument("--fill-height", default=None, metavar="LENGTH",
                   help="pour until the bed is this high (the count from it)")
    s.add_argument("--seed", type=int, default=1, help="seed of the pour")
    s.add_argument("--sigma-ln", type=float, default=0.1, metavar="S",
                   help="standard deviation of ln d [-] (log-normal sizes)")
    s.add_argument("--density", default="2700kg/m^3", help="particle density with unit")
    s.add_argument("--silo-diameter", default=None, metavar="LENGTH", help="silo diameter (default 10d)")
    s.add_argument("--orifice", default=None, metavar="LENGTH", help="orifice diameter (default 5d)")
    s.add_argument("--theta", type=float, default=0.0, metavar="DEG",
                   help="hopper half-angle to the axis [deg]; 0: a flat bottom")
    s.add_argument("--silo-height", default=None, metavar="LENGTH",
                   help="height of the cylindrical part (default: room for the pour)")
    s.add_argument("--mesh", default=None, metavar="FILE",
                   help="the vessel as a mesh (STL/OBJ): outlet at its lowest z (needs --unit, --orifice)")
    s.add_argument("--unit", default=None, help="length unit of --mesh, e.g. mm")
    from .._cliargs import add_wall_contact_options

    add_wall_contact_options(s, "the walls", "the vessel and the gate")
    s.add_argument("--max-time", default="5s", metavar="TIME", help="discharge time limit")
    s.add_argument("--max-discharged", type=float, default=1.0, metavar="FRACTION",
                   help="end the discharge once this fraction of the poured mass has left (W "
                        "under a head that fell by no more than that) [-]")
    s.add_argument("--dt-fraction", type=float, default=0.5, help="time step / stable limit [-]")
    s.add_argument("--threads", type=int, default=None, help="engine threads (default: the engine's choice)")
    s.add_argument("--out", default=None, help="results folder (default: hopper_YYYYmmdd_HHMMSS)")
    s.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    s.add_argument("--no-vtk", action="store_true", help="write no VTK files")
    s.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return s


def _length(text, option: str, d50: float):
    """A length with unit ("5mm") or a multiple of d50 ("6d") [m]; None stays None."""
    if text is None:
        return None
    from ..units import parse_quantity

    t = str(text).strip()
    if t.endswith("d"):
        try:
            v = float(t[:-1]) * d50
        except ValueError:
            v = None
        if v is not None:
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(option, text, "(0, inf): a length such as 5mm or 6d (6 d50)")
            return v
    try:
        v = parse_quantity(option, t, "length", require_unit=True)
    except ParameterError:
        raise ParameterError(option, text, "a length such as 5mm or 6d (6 d50)") from None
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(option, text, "(0, inf): a length such as 5mm or 6d (6 d50)")
    return v


class _Bar:
    """The progress line of a hopper test (stages measured in simulated time)."""

    def __init__(self, proto, quiet, name, progress):
        class P(progress):
            def line(self_):
                now = time.perf_counter()
                stage, budget = self_.stages[self_.k]
                head = (f"[{now - self_.t0:6.0f} s] {name}: stage {self_.k + 1}/{len(self_.stages)} "
                        f"{stage} (t = {self_.x:.3f} s of at most {budget:g} s)")
                if self_.detail:
                    head += f"  {self_.detail}"
                done = self_.done()
                if self_.t1 is not None and done > self_.done1 and now > self_.t1:
                    rate = (done - self_.done1) / (now - self_.t1)
                    head += f"  ETA {_hms((self_.total - done) / rate)} at most"
                return head

        self.bar = P([("fill and settle", proto.max_fill_time), ("discharge", proto.max_time)],
                     quiet=quiet)

    def __call__(self, stage, t, detail):
        self.bar.at(0 if stage == "fill" else 1, t, detail)


def _hms(seconds: float) -> str:
    s = int(round(max(0.0, seconds)))
    return f"{s // 3600:d}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60:d}:{s % 60:02d}"


def run_command(args, C) -> int:
    """``adhesio test hopper``: one discharge into ``--out``; prints W and arching (``C``: the
    command line's module, :mod:`adhesio.powder.cli`, whose option helpers it uses: the command
    line calls down into this module, never the reverse)."""
    from .. import units
    from ..dem import io as dem_io
    from ..dem.operations import DeferredSignals

    if args.n is not None and args.fill_height is not None:
        raise ParameterError("--fill-height", args.fill_height, "not with --n: give one of them")
    if args.n is not None and not 20 <= args.n <= 10 ** 6:
        raise ParameterError("--n", args.n, "an integer in [20, 1e6] particles")
    if args.seed < 0:
        raise ParameterError("--seed", args.seed, "an integer >= 0")
    if (args.mesh is None) != (args.unit is None):
        raise ParameterError("--unit" if args.mesh else "--mesh", args.unit if args.mesh else None,
                             "--mesh FILE with --unit UNIT (a mesh file has no unit)")
    if args.mesh is not None and not Path(args.mesh).is_file():
        raise ParameterError("--mesh", args.mesh, "an existing STL or OBJ file")
    C._threads(args)
    rho = C._density(args.density)
    max_time = units.parse_quantity("--max-time", args.max_time, "s", require_unit=True)
    mat, d50, info = C._material(args)
    try:
        if d50 is None:
            from ..dem.laws import law_of
            from ..dem.sim.models import engine_material

            m = engine_material(mat, 0.1)
            d50 = law_of(m).reference_diameter(m)
        lengths = {k: _length(getattr(args, a), OPTION_OF[k], d50 or math.nan)
                   for k, a in (("d_silo", "silo_diameter"), ("d_orifice", "orifice"),
                                ("fill_height", "fill_height"), ("silo_height", "silo_height"))}
        spec = HopperSample(n=0 if args.fill_height is not None else (args.n or 300), d50=d50,
                            sigma_ln=args.sigma_ln, rho=rho, seed=args.seed, theta=args.theta,
                            mesh=args.mesh, mesh_unit=args.unit, dt_fraction=args.dt_fraction,
                            wall_friction=args.wall_friction, wall_adhesion=args.wall_adhesion,
                            **lengths)
        proto = HopperProtocol(max_time=max_time, max_discharged=args.max_discharged)
    except ParameterError as exc:
        raise _as_option(exc, args) from None
    out = Path(args.out or f"hopper_{time.strftime('%Y%m%d_%H%M%S')}")
    dem_io.check_results_folder(out, args.resume)
    C._OUT = out
    bar = _Bar(proto, args.quiet, out.name, C.Progress)
    with DeferredSignals() as signals, bar.bar:
        try:
            test = HopperTest(mat, spec, proto, out, threads=C._threads(args), label=args.material,
                              progress=bar, vtk=not args.no_vtk, model=info, stop=signals.check)
        except ParameterError as exc:
            raise _as_option(exc, args) from None
        res = test.run(resume=args.resume)
    C._print_written(out)
    for line in format_result(res):
        print(line)
    return 0


def _as_option(exc, args):
    opt = OPTION_OF.get(exc.name)
    if opt is None:
        return exc
    attr = opt[2:].replace("-", "_")
    value = getattr(args, {"--density": "density", "--unit": "unit"}.get(opt, attr), exc.value)
    return ParameterError(opt, value, exc.valid)


def format_result(res: dict) -> list[str]:
    """The lines a hopper test prints: W with its standard error, densities, arching."""
    d, f, g = res["stages"].get("discharge", {}), res["stages"].get("fill", {}), res["geometry"]
    w = d.get("W")
    lines = [f"orifice D = {g['d_orifice'] * 1e3:.4g} mm (D/d50 = {g['d_orifice_over_d50']:.3g}), "
             f"silo {g['d_silo'] * 1e3:.4g} mm, {g['n']} particles, {d.get('status')}"]
    if w is not None and math.isfinite(w):
        lines.append(f"W = {w * 1e3:.4g} ± {d['W_se'] * 1e3:.2g} g/s (fit of m(t) over "
                     f"{d['fit_points']} samples, its standard error)")
    lines.append(f"bulk density: bed {f.get('bulk_density_bed') or math.nan:.4g} kg/m^3, outlet "
                 f"{d.get('bulk_density_outlet') or math.nan:.4g} kg/m^3")
    lines.append(f"discharged {d.get('discharged_mass', 0) * 1e3:.4g} g, left "
                 f"{d.get('remaining_mass', 0) * 1e3:.4g} g of {d.get('inserted_mass', 0) * 1e3:.4g} g poured")
    lines += [f"flag: {x}" for x in d.get("flags", [])]
    return lines


__all__ = ["HopperSample", "HopperProtocol", "HopperTest", "steady_rate", "beverloo", "summary_of",
           "summarise", "describe_summary", "wilson", "SUMMARY_KEYS"]
