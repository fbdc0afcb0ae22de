"""TOML scenario files: a DEM run described as data, with units at the boundary.

Every dimensional value is a string with a unit, parsed by pint (``"1.2 um"``, ``"150 GPa"``,
``"-9.81 m/s^2"``); a bare number is accepted only for dimensionless keys (and for 0).  Inside,
everything is SI.  :func:`load` reads and validates the whole file *before* anything runs:
unknown keys, missing materials, bad units, NaN, particles cutting a wall, walls that overlap
each other, stages naming unknown walls -- each raises :class:`adhesio.errors.ParameterError`
naming the key (as a dotted path such as ``walls[1].normal``), the value and the valid range.

Layout (see ``examples/settle_and_compress.toml`` for a complete file)::

    [simulation]   dt = "auto" | "<time>", dt_fraction (of the stable limit, default 0.5),
                   force_dt, gravity, periodic, seed, threads, shear_rate ("1/s":
                   Lees-Edwards images, x sheared along z; needs x and z periodic)
    [domain]       lo, hi                          box of the run (periodic axes wrap here)
    [materials.NAME]  law = "tomas2007" (default) | "hertz-mindlin" | "jkr" | "luding" (the
                   registry's laws with a scenario form), density, and the law's own keys
                   (ContactLaw.spec_keys, with units: E = "70 GPa", k1 = "1 kN/m"); a
                   tomas2007 section: preset = "limestone" and/or inline Tomas values (d, E,
                   nu, C_H, a0, p_f, mu_i, kappa_A, F_H0, kappa_p, ...), damping, and the keys
                   of its hertz-mindlin twin (restitution, rolling_friction, adhesion_work,
                   adhesion_range); docs/dem.md lists every law's keys
    [particles]    count + radius (+ radius_max, region, seed) for a random packing, or
                   file = "bed.xyz" (+ radius); material
    [contacts]     model = a law for every pair not in [[contacts.pair]] (default: each
                   material's own law; unlike materials of one law: its mixing rule), and
                   [[contacts.pair]] materials = ["a", "b"], model = ... per pair
    [[walls]]      name, point, normal, material, velocity, rigid (default false: a deformable
                   wall of its material; true: rigid, contact point R - delta)
    [[stages]]     kind = "settle" | "move_wall" | "servo" | "box_servo" | "box_rate"; steps;
                   wall, velocity, stress, max_speed, ...; box_servo: stress, max_rate ("1/s"),
                   gain ("1/(Pa*s)"); box_rate: strain_rate ("1/s"); any stage: shear_rate
    [output]       vtk_every, contacts_vtk, trajectory_every, contacts_every, energy_every, checkpoint_every,
                   checkpoint_keep, guard_every (0 only with unguarded = true), progress

Beyond each key's own range, :func:`loads` refuses what would fail or mean nothing once running:
derived contact quantities that overflow (the key whose value does it is named, with the range
where they stay finite), a run that needs more memory than the machine has
(:func:`memory_estimate`), particles of a file that overlap by more than
``particles.max_overlap`` (default :data:`MAX_INITIAL_OVERLAP` of the smaller radius, the largest
named), and a time step under which gravity moves a free particle more than
:data:`MAX_GRAVITY_STEP` of its radius per step each step (:func:`build_simulation`).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..units import parse_quantity
from . import laws as _laws
from .laws.base import NoMixingRule

#: the laws a scenario can name (registry laws with a scenario form, ContactLaw.from_spec)
MODELS = tuple(law.name for law in _laws.REGISTRY if law.in_scenarios)
#: the law of a material section without ``law`` (the paper's parameters)
DEFAULT_LAW = "tomas2007"
STAGE_KINDS = ("settle", "move_wall", "servo", "box_servo", "box_rate")
AXES = {"x": 0, "y": 1, "z": 2}

#: particles of a file may overlap by at most this fraction of the smaller radius (unless
#: particles.max_overlap says otherwise): deeper overlaps store energy that explodes the packing
MAX_INITIAL_OVERLAP = 0.05
#: with the run's time step, gravity may move a free particle at most this fraction of its
#: radius per step each step (|g| dt^2 / r_min): beyond it the step does not resolve the motion
MAX_GRAVITY_STEP = 0.01
#: memory a run needs per particle [bytes], measured at N = 32000 (state, contact list with its
#: double buffer, neighbour search; docs/guarantees.md) with a margin of 1.5, and the fixed part
#: the most steps of one stage: 10^9 steps are days of a few hundred particles (the refusal
#: gives the estimate of :func:`run_time_estimate`); checkpoint names keep 12 digits of steps
MAX_STEPS = 10 ** 9
#: the engine's cost per particle-step [s]: 1 / (1.76e6 particle-steps/s), the tomas2007 bed of
#: N = 32000 on one thread, the slowest law and size of docs/performance.md ("Today's figures",
#: measured 2026-12-17 on a 2-vCPU AMD EPYC guest, commit 7b20ff4; two threads: 3.19e6)
SECONDS_PER_PARTICLE_STEP = 1.0 / 1.76e6
BYTES_PER_PARTICLE = {"hertz-mindlin": 3800, "tomas2007": 6100}
BYTES_BASE = 400 * 2 ** 20


def available_memory() -> int | None:
    """Memory this process may still use [bytes]: MemAvailable, capped by a cgroup limit (a
    batch job's allocation); None where neither can be read."""
    avail = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    for lim, cur in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                     ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                      "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            a = Path(lim).read_text().strip()
            if a != "max" and int(a) < 2 ** 60:
                avail.append(int(a) - int(Path(cur).read_text().strip()))
        except (OSError, ValueError):
            continue
    return min(avail) if avail else None


def run_time_estimate(n: int, steps) -> str:
    """About how long ``steps`` steps of ``n`` particles take on one thread
    (:data:`SECONDS_PER_PARTICLE_STEP`), in words."""
    t = float(n) * float(steps) * SECONDS_PER_PARTICLE_STEP
    for unit, sec in (("years", 3.156e7), ("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if t >= sec:
            return f"{t / sec:.3g} {unit}"
    return f"{t:.3g} s"


def _steps(key, value, n) -> int:
    """A stage's ``steps``: an integer in [1, MAX_STEPS]; the refusal of a larger one says how
    long it would run."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 1 \
            or not math.isfinite(value) or value <= MAX_STEPS and not isinstance(value, int):
        return _int(key, value, 1, MAX_STEPS)
    if value > MAX_STEPS:
        raise ParameterError(key, value, f"an integer in [1, {MAX_STEPS:,}]",
                             f"{value:.3g} steps of {n:,} particles would take about "
                             f"{run_time_estimate(n, value)} on one thread "
                             f"({1 / SECONDS_PER_PARTICLE_STEP:.3g} particle-steps/s); split the run "
                             "or resume it stage by stage")
    return value


def memory_estimate(n: int, models) -> int:
    """Memory a run of ``n`` particles with contact ``models`` needs [bytes]."""
    per = max(BYTES_PER_PARTICLE.get(m, max(BYTES_PER_PARTICLE.values())) for m in models)
    return BYTES_BASE + n * per


def check_memory(key, n, models):
    """Refuse (naming ``key``) a run of ``n`` particles with contact ``models`` that needs more
    memory than this machine has available (:func:`memory_estimate`, :func:`available_memory`)."""
    need = memory_estimate(n, models)
    have = available_memory()
    if have is not None and need > have:
        raise ParameterError(key, n, f"at most {max(0, (have - BYTES_BASE)) // max(BYTES_PER_PARTICLE.get(m, 6100) for m in models):,} particles on this machine",
                             f"a run of {n:,} particles needs about {need / 2**30:.3g} GiB, "
                             f"{have / 2**30:.3g} GiB are available")


def _pairs_within(x, radius, periodic_len):
    """(i, j, overlap) of the pairs of spheres that overlap (numpy cell search)."""
    n = len(x)
    if n < 2:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    cs = 2.0 * float(radius.max())
    lo = x.min(0)
    c = np.floor((x - lo) / cs).astype(np.int64)
    nc = c.max(0) + 3
    key = (c[:, 0] * nc[1] + c[:, 1]) * nc[2] + c[:, 2]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    out_i, out_j, out_o = [], [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                nk = ((c[:, 0] + dx) * nc[1] + c[:, 1] + dy) * nc[2] + c[:, 2] + dz
                a = np.searchsorted(ks, nk, "left")
                b = np.searchsorted(ks, nk, "right")
                cnt = b - a
                if not cnt.any():
                    continue
                i = np.repeat(np.arange(n), cnt)
                start = np.repeat(a, cnt)
                off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
                j = order[start + off]
                keep = i < j
                i, j = i[keep], j[keep]
                d = x[j] - x[i]
                ov = radius[i] + radius[j] - np.sqrt(np.einsum("ij,ij->i", d, d))
                hit = ov > 0
                out_i.append(i[hit]); out_j.append(j[hit]); out_o.append(ov[hit])
    return np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_o)


def _check_overlaps(x, radius, limit, key):
    i, j, ov = _pairs_within(x, radius, None)
    if not ov.size:
        return
    rel = ov / np.minimum(radius[i], radius[j])
    k = int(np.argmax(rel))
    if rel[k] > limit:
        raise ParameterError(key, f"{int(np.count_nonzero(rel > limit))} pair(s) overlapping",
                             f"overlaps up to {limit:g} of the smaller radius (particles.max_overlap)",
                             f"the largest: particles {int(i[k])} and {int(j[k])} (lines {int(i[k]) + 1}, "
                             f"{int(j[k]) + 1}) by {rel[k]:.3g} of the radius; relax the packing or set "
                             f"particles.max_overlap")


# dimension of every dimensional key, as a unit it must be convertible to (SI result)
LENGTH, TIME, ACCEL, PRESSURE, DENSITY, VELOCITY, ENERGY, FORCE = (
    "m", "s", "m/s^2", "Pa", "kg/m^3", "m/s", "J", "N")


# ----------------------------------------------------------------------------- value parsing
def quantity(key: str, value, unit: str | None) -> float:
    """``value`` (a string with a unit, or zero) as a finite SI float in ``unit``'s dimension;
    ``unit=None`` means a pure number (:func:`adhesio.units.parse_quantity`, a unit required)."""
    return parse_quantity(key, value, unit, require_unit=True)


def vector(key, value, unit) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 3:
        raise ParameterError(key, value, f"a list of 3 quantities in {unit or 'pure numbers'}")
    return np.array([quantity(f"{key}[{k}]", v, unit) for k, v in enumerate(value)])


def _positive(key, value, unit=None) -> float:
    v = quantity(key, value, unit)
    if not v > 0:
        raise ParameterError(key, value, "(0, inf)")
    return v


def _int(key, value, lo=0, hi=None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(key, value, f"an integer in [{lo}, {hi if hi is not None else 'inf'})")
    if value < lo or (hi is not None and value > hi):
        raise ParameterError(key, value, f"an integer in [{lo}, {hi if hi is not None else 'inf'}]")
    return value


def _bool(key, value) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(key, value, "true or false")
    return value


def _str(key, value, choices=None) -> str:
    if not isinstance(value, str) or (choices is not None and value not in choices):
        raise ParameterError(key, value, " | ".join(choices) if choices else "a string")
    return value


def _table(key, value) -> dict:
    if not isinstance(value, dict):
        raise ParameterError(key, value, "a table")
    return value


def _check_keys(where: str, table: dict, allowed, required=()):
    for k in table:
        if k not in allowed:
            raise ParameterError(f"{where}.{k}" if where else k, table[k],
                                 "one of the keys " + ", ".join(sorted(allowed)), "unknown key")
    for k in required:
        if k not in table:
            raise ParameterError(f"{where}.{k}" if where else k, None, "required")


# ----------------------------------------------------------------------------- the SI model
@dataclass
class MaterialSpec:
    """One material section: the law it is declared for and the SI values of that law's keys
    (:attr:`adhesio.dem.laws.base.ContactLaw.spec_keys`; the defaults filled in, None for an
    optional key without one).  ``max_radius``: the largest radius of the particles the
    material meets (its own, or for a wall's material every particle's) [m]."""

    name: str
    law: str                       # the law whose keys the section gives
    density: float                 # [kg/m^3]
    values: dict = field(default_factory=dict)
    given: dict = field(default_factory=dict)   # the section as written (error messages)
    max_radius: float | None = None


@dataclass
class WallSpec:
    name: str
    point: np.ndarray              # [m]
    normal: np.ndarray             # unit, pointing into the particles' side
    material: str
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m/s]
    rigid: bool = False            # the wall's side is rigid (contact point R - delta)


@dataclass
class StageSpec:
    name: str
    kind: str
    steps: int
    wall: str | None = None
    velocity: np.ndarray | None = None   # [m/s] move_wall
    stress: float | None = None          # [Pa] servo target normal stress
    max_speed: float | None = None       # [m/s] servo speed limit
    gain: float | None = None            # [m/(N s)] servo gain (default: max_speed / target force)
    area: float | None = None            # [m^2] servo wall area (default: domain cross-section)
    shear_rate: float | None = None      # [1/s] Lees-Edwards rate of the stage (default: simulation's)
    max_rate: float | None = None        # [1/s] box_servo: largest |strain rate| of the period along z
    strain_rate: float | None = None     # [1/s] box_rate: prescribed strain rate of the period along z
    box_gain: float | None = None        # [1/(Pa s)] box_servo gain (None: the engine's default)


@dataclass
class OutputSpec:
    vtk_every: int = 0
    contacts_vtk: bool = False
    trajectory_every: int = 0
    contacts_every: int = 0
    energy_every: int = 100
    checkpoint_every: int = 0
    checkpoint_keep: int = 2
    guard_every: int = 100
    progress: bool = True
    unguarded: bool = False


@dataclass
class Scenario:
    """A validated scenario, SI throughout."""

    path: Path | None
    text: str
    dt: float | None                     # None = automatic
    dt_fraction: float
    force_dt: bool
    gravity: np.ndarray
    periodic: tuple[int, ...]
    seed: int
    threads: int                         # 0 = all cores
    lo: np.ndarray
    hi: np.ndarray
    materials: dict[str, MaterialSpec]
    x: np.ndarray                        # (N,3) initial positions [m]
    radius: np.ndarray                   # (N,) [m]
    material: np.ndarray                 # (N,) int32 index into material_names
    default_model: str | None            # [contacts] model (None: each material's own law)
    pair_models: dict[tuple[str, str], str]
    walls: list[WallSpec]
    stages: list[StageSpec]
    output: OutputSpec
    shear_rate: float = 0.0              # Lees-Edwards [1/s] (x along z)
    #: {(material, law): the law's engine material of it}, made and checked by :func:`loads`
    engine: dict = field(default_factory=dict)
    #: {material: the law of its engine material (its like pair's)}
    own: dict = field(default_factory=dict)

    @property
    def material_names(self) -> list[str]:
        return list(self.materials)

    def model_of(self, a: str, b: str) -> str | None:
        """The law of the pair of materials a and b: its [[contacts.pair]], else
        [contacts] model, else the materials' own law when they share it (None: they do not)."""
        return _model_of(self.materials, self.pair_models, self.default_model, a, b)

    @property
    def particle_material(self) -> str:
        return self.material_names[int(self.material[0])]

    def meeting(self) -> set:
        """The pairs of materials (sorted names) that touch: the particles' own, and the
        particles' with each wall's."""
        p = self.particle_material
        return {(p, p)} | {tuple(sorted((p, w.material))) for w in self.walls}

    @property
    def total_steps(self) -> int:
        return sum(s.steps for s in self.stages)


def _model_of(materials, pair_models, default_model, a, b):
    m = pair_models.get(tuple(sorted((a, b))))
    if m is not None:
        return m
    if default_model is not None:
        return default_model
    la, lb = materials[a].law, materials[b].law
    return la if la == lb else None


# ----------------------------------------------------------------------------- sections
def _law_keys():
    """{law name: {key: SpecKey}} of the laws with a scenario form."""
    return {law.name: {k.name: k for k in law.spec_keys} for law in _laws.REGISTRY if law.in_scenarios}


def _material(name, t) -> MaterialSpec:
    """Parse a ``[materials.NAME]`` section with the keys of its law: units, kinds, defaults and
    the keys' own ranges (the law's material is made, and checks its fields, once the
    particles it meets are known: :func:`_engine_material`)."""
    where = f"materials.{name}"
    t = _table(where, t)
    lname = _str(f"{where}.law", t.get("law", DEFAULT_LAW), MODELS)
    keys = _law_keys()[lname]
    allowed = set(keys) | {"law", "density"}
    for k in t:
        if k not in allowed:
            others = [n for n, ks in _law_keys().items() if k in ks and n != lname]
            hint = "unknown key"
            if others:
                hint = (f"not a key of a {lname} material; a key of "
                        + " and ".join(f'law = "{n}"' for n in others))
            raise ParameterError(f"{where}.{k}", t[k], f"one of the keys of a {lname} material: "
                                 + ", ".join(sorted(allowed)), hint)
    _check_keys(where, t, allowed, ["density"] + [k.name for k in keys.values() if k.required])
    values = {}
    for k, key in keys.items():
        if k not in t:
            values[k] = key.default
            continue
        if key.kind == "string":
            values[k] = _str(f"{where}.{k}", t[k], key.choices)
            continue
        v = quantity(f"{where}.{k}", t[k], key.unit)
        try:
            values[k] = key.check(v)
        except ParameterError as exc:
            raise ParameterError(f"{where}.{k}", t[k], exc.valid) from None
    return MaterialSpec(name=name, law=lname, density=_positive(f"{where}.density", t["density"], DENSITY),
                        values=values, given=dict(t))


def _engine_material(spec: MaterialSpec, law, key: str | None = None):
    """``law``'s material of the section ``spec``, its errors naming the section's key (and
    the value as written).  ``key``: where the pair law was chosen, named when the law does
    not take a material of ``spec.law``."""
    where = f"materials.{spec.name}"
    if not law.accepts(spec):
        takes = [n for n in MODELS if _laws.by_name(n).accepts(spec)]
        raise ParameterError(key or f"{where}.law", law.name if key else spec.law,
                             " | ".join(takes) if key else law.name,
                             f"{where} is a {spec.law} material; {law.name} takes "
                             + " and ".join([law.name] + list(law.spec_from)) + " materials")
    try:
        return law.from_spec(spec)
    except ParameterError as exc:
        name = f"{where}.{exc.name}" if exc.name else where
        value = spec.given.get(exc.name, exc.value)
        raise ParameterError(name, value, exc.valid, _hint(exc)) from None
    except (OverflowError, ZeroDivisionError, FloatingPointError) as exc:
        raise ParameterError(where, spec.name, "values whose derived contact quantities are finite",
                             f"{type(exc).__name__}: {exc}") from None


def _hint(exc: ParameterError) -> str:
    """The hint of a ParameterError's message (what follows the valid range)."""
    msg = str(exc)
    head = f"valid range is {exc.valid}"
    i = msg.find(head)
    rest = msg[i + len(head):].strip() if i >= 0 else ""
    return rest[1:-1] if rest.startswith("(") and rest.endswith(")") else rest


def random_packing(count, rmin, rmax, lo, hi, seed, periodic=(), max_tries=2000) -> tuple[np.ndarray, np.ndarray]:
    """Non-overlapping spheres by seeded random sequential addition in the box [lo, hi].

    Radii are uniform in [rmin, rmax]; sphere surfaces stay inside the box except along
    periodic axes, where the distance check wraps.  Raises ParameterError if the box is too
    full (random addition jams near a packing fraction of 0.38)."""
    rng = np.random.default_rng(seed)
    radius = np.sort(rng.uniform(rmin, rmax, count))[::-1].copy()  # big first: packs easier
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = hi - lo
    per = np.zeros(3, bool)
    per[list(periodic)] = True
    phi = float(np.sum(4 / 3 * np.pi * radius ** 3) / np.prod(box))
    if phi > 0.38:  # beyond the jamming limit of random sequential addition: do not even try
        raise ParameterError("particles.count", count, "fewer particles, or a larger region",
                             f"solid fraction {phi:.3f} of the region; random addition jams near 0.38")
    cell = 2.0 * rmax
    ncell = np.maximum(1, (box // cell).astype(int))
    csize = box / ncell
    grid: dict[tuple, list[int]] = {}
    x = np.empty((count, 3))
    for k in range(count):
        r = radius[k]
        a = np.where(per, lo, lo + r)
        b = np.where(per, hi, hi - r)
        if np.any(b <= a):
            raise ParameterError("particles.radius", float(r), "smaller than half the region")
        for _ in range(max_tries):
            p = a + rng.random(3) * (b - a)
            c = np.minimum((p - lo) // csize, ncell - 1).astype(int)
            ok = True
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        cc = c + (dx, dy, dz)
                        cc = np.where(per, cc % ncell, cc)
                        for q in grid.get(tuple(cc), ()):
                            d = p - x[q]
                            d = np.where(per, d - box * np.round(d / box), d)
                            if d @ d < (r + radius[q]) ** 2:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                x[k] = p
                grid.setdefault(tuple(c), []).append(k)
                break
        else:
            phi = float(np.sum(4 / 3 * np.pi * radius ** 3) / np.prod(box))
            raise ParameterError("particles.count", count,
                                 f"fewer particles: random addition jammed at particle {k}",
                                 f"solid fraction {phi:.3f} of the region; keep it below about 0.3")
    return x, radius


def _models_named(doc) -> set:
    """The contact models a raw scenario names (for the memory estimate, before validation)."""
    ct = doc.get("contacts", {}) if isinstance(doc.get("contacts", {}), dict) else {}
    mats = doc.get("materials", {}) if isinstance(doc.get("materials", {}), dict) else {}
    models = [ct["model"]] if "model" in ct else [
        t.get("law", DEFAULT_LAW) for t in mats.values() if isinstance(t, dict)] or [DEFAULT_LAW]
    for p in ct.get("pair", []) if isinstance(ct.get("pair", []), list) else []:
        if isinstance(p, dict):
            models.append(p.get("model"))
    # (a name of the wrong kind, e.g. a table, is refused naming its key later)
    return {m if isinstance(m, str) and m in MODELS else DEFAULT_LAW for m in models}


def _read_xyz(key, path: Path) -> np.ndarray:
    try:
        x = np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ParameterError(key, str(path), "a readable text file of 'x y z' lines in metres",
                             str(exc).splitlines()[0]) from None
    if x.shape[1] != 3 or len(x) == 0:
        raise ParameterError(key, str(path), "a file of 'x y z' lines (3 columns)")
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x).all(1))[0])
        raise ParameterError(key, str(path), "finite coordinates", f"line {bad + 1} is not")
    return x


# ----------------------------------------------------------------------------- load
_TOP = {"simulation", "domain", "materials", "particles", "contacts", "walls", "stages", "output",
        "title", "description"}


def loads(text: str, path: str | Path | None = None) -> Scenario:
    """Parse and validate a scenario from TOML text (``path`` resolves relative file names)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("scenario", str(path or "<text>"), "a well-formed TOML file",
                             f"TOML error: {exc}") from None
    base = Path(path).parent if path is not None else Path.cwd()
    _check_keys("", doc, _TOP, ["domain", "materials", "particles", "stages"])
    for k in ("title", "description"):
        if k in doc:
            _str(k, doc[k])

    # -- simulation
    sim = _table("simulation", doc.get("simulation", {}))
    _check_keys("simulation", sim, {"dt", "dt_fraction", "force_dt", "gravity", "periodic", "seed",
                                    "threads", "shear_rate"})
    dt = None
    if sim.get("dt", "auto") != "auto":
        dt = _positive("simulation.dt", sim["dt"], TIME)
    dt_fraction = quantity("simulation.dt_fraction", sim.get("dt_fraction", 0.5), None)
    if not 0 < dt_fraction <= 1:
        raise ParameterError("simulation.dt_fraction", dt_fraction, "(0, 1]")
    force_dt = _bool("simulation.force_dt", sim.get("force_dt", False))
    gravity = vector("simulation.gravity", sim.get("gravity", [0, 0, 0]), ACCEL)
    per = sim.get("periodic", [])
    if not isinstance(per, list) or any(a not in AXES for a in per) or len(set(per)) != len(per):
        raise ParameterError("simulation.periodic", per, "a list of distinct axes from x, y, z")
    periodic = tuple(sorted(AXES[a] for a in per))
    shear_rate = quantity("simulation.shear_rate", sim.get("shear_rate", 0), "1/s")
    if shear_rate != 0.0 and not {0, 2} <= set(periodic):
        raise ParameterError("simulation.shear_rate", sim["shear_rate"],
                             "0 unless x and z are periodic",
                             f"periodic = {per}: Lees-Edwards images shear x along z")
    seed = _int("simulation.seed", sim.get("seed", 0))
    threads = _int("simulation.threads", sim.get("threads", 0))

    # -- domain
    dom = _table("domain", doc["domain"])
    _check_keys("domain", dom, {"lo", "hi"}, ["lo", "hi"])
    lo, hi = vector("domain.lo", dom["lo"], LENGTH), vector("domain.hi", dom["hi"], LENGTH)
    if not np.all(hi > lo):
        raise ParameterError("domain.hi", dom["hi"], "greater than domain.lo on every axis")

    # -- materials
    mats_t = _table("materials", doc["materials"])
    if not mats_t:
        raise ParameterError("materials", mats_t, "at least one [materials.NAME] table")
    materials = {name: _material(name, t) for name, t in mats_t.items()}
    names = list(materials)

    def mat_ref(key, value):
        if not isinstance(value, str) or value not in materials:
            raise ParameterError(key, value, "one of the materials defined: " + ", ".join(names),
                                 "missing material")
        return value

    # -- particles
    pt = _table("particles", doc["particles"])
    _check_keys("particles", pt, {"count", "radius", "radius_max", "region", "seed", "file", "material",
                                  "max_overlap"},
                ["radius", "material"])
    if "max_overlap" in pt and "file" not in pt:
        raise ParameterError("particles.max_overlap", pt["max_overlap"],
                             "absent unless particles.file is given (random packings never overlap)")
    pmat = mat_ref("particles.material", pt["material"])
    r0 = _positive("particles.radius", pt["radius"], LENGTH)
    if "file" in pt:
        for k in ("count", "region", "radius_max", "seed"):
            if k in pt:
                raise ParameterError(f"particles.{k}", pt[k], "absent when particles.file is given")
        fpath = Path(_str("particles.file", pt["file"]))
        x = _read_xyz("particles.file", fpath if fpath.is_absolute() else base / fpath)
        radius = np.full(len(x), r0)
        check_memory("particles.file", len(x), _models_named(doc))
        lim = quantity("particles.max_overlap", pt.get("max_overlap", MAX_INITIAL_OVERLAP), None)
        if not 0 <= lim <= 1:
            raise ParameterError("particles.max_overlap", pt["max_overlap"], "[0, 1] (of the smaller radius)")
        _check_overlaps(x, radius, lim, f"particles.file ({fpath})")
    else:
        if "count" not in pt:
            raise ParameterError("particles.count", None, "required (or particles.file)")
        count = _int("particles.count", pt["count"], 1, 10_000_000)
        check_memory("particles.count", count, _models_named(doc))
        rmax = _positive("particles.radius_max", pt["radius_max"], LENGTH) if "radius_max" in pt else r0
        if rmax < r0:
            raise ParameterError("particles.radius_max", pt["radius_max"], f">= particles.radius = {r0:g} m")
        rlo, rhi = lo.copy(), hi.copy()
        if "region" in pt:
            reg = _table("particles.region", pt["region"])
            _check_keys("particles.region", reg, {"lo", "hi"}, ["lo", "hi"])
            rlo = vector("particles.region.lo", reg["lo"], LENGTH)
            rhi = vector("particles.region.hi", reg["hi"], LENGTH)
            if not np.all(rhi > rlo):
                raise ParameterError("particles.region.hi", reg["hi"], "greater than region.lo on every axis")
            if np.any(rlo < lo - 1e-12 * np.abs(lo)) or np.any(rhi > hi + 1e-12 * np.abs(hi)):
                raise ParameterError("particles.region", reg, "inside the domain")
        pseed = _int("particles.seed", pt.get("seed", seed))
        # a region spanning a periodic axis of the domain wraps; otherwise surfaces stay inside
        wrap = tuple(a for a in periodic if rlo[a] <= lo[a] and rhi[a] >= hi[a])
        x, radius = random_packing(count, r0, rmax, rlo, rhi, pseed, wrap)
    material = np.full(len(x), names.index(pmat), np.int32)
    for a in range(3):
        if a in periodic:
            continue
        out = (x[:, a] - radius < lo[a]) | (x[:, a] + radius > hi[a])
        if out.any():
            k = int(np.flatnonzero(out)[0])
            raise ParameterError("particles", f"particle {k} at {x[k].tolist()}",
                                 "inside the domain on non-periodic axes")

    # -- contacts
    ct = _table("contacts", doc.get("contacts", {}))
    _check_keys("contacts", ct, {"model", "pair"})
    default_model = _str("contacts.model", ct["model"], MODELS) if "model" in ct else None
    pair_models = {}
    pair_keys = {}
    pairs = ct.get("pair", [])
    if not isinstance(pairs, list):
        raise ParameterError("contacts.pair", pairs, "an array of tables [[contacts.pair]]")
    for k, p in enumerate(pairs):
        where = f"contacts.pair[{k}]"
        p = _table(where, p)
        _check_keys(where, p, {"materials", "model"}, ["materials", "model"])
        ms = p["materials"]
        if not isinstance(ms, list) or len(ms) != 2:
            raise ParameterError(f"{where}.materials", ms, "a list of two material names")
        a, b = (mat_ref(f"{where}.materials[{q}]", m) for q, m in enumerate(ms))
        pair_models[tuple(sorted((a, b)))] = _str(f"{where}.model", p["model"], MODELS)
        pair_keys[tuple(sorted((a, b)))] = f"{where}.model"

    # -- walls
    walls_t = doc.get("walls", [])
    if not isinstance(walls_t, list):
        raise ParameterError("walls", walls_t, "an array of tables [[walls]]")
    walls = []
    for k, w in enumerate(walls_t):
        where = f"walls[{k}]"
        w = _table(where, w)
        _check_keys(where, w, {"name", "point", "normal", "material", "velocity", "rigid"},
                    ["name", "point", "normal", "material"])
        name = _str(f"{where}.name", w["name"])
        if any(o.name == name for o in walls):
            raise ParameterError(f"{where}.name", name, "a name not used by another wall")
        n = vector(f"{where}.normal", w["normal"], None)
        if not np.linalg.norm(n) > 0:
            raise ParameterError(f"{where}.normal", w["normal"], "a non-zero vector")
        n = n / np.linalg.norm(n)
        for a in periodic:
            if abs(n[a]) > 1e-12:
                raise ParameterError(f"{where}.normal", w["normal"],
                                     "perpendicular to the periodic axes "
                                     + ", ".join("xyz"[q] for q in periodic))
        walls.append(WallSpec(name=name, point=vector(f"{where}.point", w["point"], LENGTH), normal=n,
                              material=mat_ref(f"{where}.material", w["material"]),
                              velocity=vector(f"{where}.velocity", w.get("velocity", [0, 0, 0]), VELOCITY),
                              rigid=_bool(f"{where}.rigid", w.get("rigid", False))))
    rmax_all = float(radius.max())
    for k, w in enumerate(walls):
        gap = np.einsum("ij,j->i", x - w.point, w.normal) - radius
        if np.any(gap < 0):
            q = int(np.argmin(gap))
            raise ParameterError(f"walls[{k}].point", w.point.tolist(),
                                 "a plane that leaves every particle on its normal side",
                                 f"wall {w.name!r} cuts particle {q} (overlap {-gap[q]:.3g} m)")
        for m in range(k):
            o = walls[m]
            # facing walls (anti-parallel normals) must leave room for a particle between them
            if np.dot(w.normal, o.normal) < -1 + 1e-9:
                room = (o.point - w.point) @ w.normal
                if room < 2 * rmax_all:
                    raise ParameterError(f"walls[{k}].point", w.point.tolist(),
                                         f"at least one particle diameter ({2 * rmax_all:.3g} m) "
                                         f"from facing wall {o.name!r}",
                                         f"walls {o.name!r} and {w.name!r} overlap (gap {room:.3g} m)")
            elif np.allclose(w.normal, o.normal) and abs((w.point - o.point) @ w.normal) < 1e-15:
                raise ParameterError(f"walls[{k}]", w.name, "a plane not identical to another wall",
                                     f"same plane as {o.name!r}")

    # every material in the law of each pair it is in, made and checked now
    for spec in materials.values():
        spec.max_radius = rmax_all      # one particle material: every material meets them all
    engine, own = _resolve_laws(materials, pair_models, pair_keys, default_model, pmat, walls)

    # -- stages
    st = doc["stages"]
    if not isinstance(st, list) or not st:
        raise ParameterError("stages", st, "a non-empty array of tables [[stages]]")
    stages = []
    wall_names = [w.name for w in walls]
    for k, s in enumerate(st):
        where = f"stages[{k}]"
        s = _table(where, s)
        kind = _str(f"{where}.kind", s.get("kind"), STAGE_KINDS)
        allowed = {"name", "kind", "steps", "shear_rate"} | {
            "settle": set(), "move_wall": {"wall", "velocity"},
            "servo": {"wall", "stress", "max_speed", "gain", "area"},
            "box_servo": {"stress", "max_rate", "gain"}, "box_rate": {"strain_rate"}}[kind]
        req = ["steps"] + {"settle": [], "move_wall": ["wall", "velocity"],
                           "servo": ["wall", "stress", "max_speed"],
                           "box_servo": ["stress", "max_rate"], "box_rate": ["strain_rate"]}[kind]
        _check_keys(where, s, allowed, req)
        spec = StageSpec(name=_str(f"{where}.name", s.get("name", f"{kind}{k}")), kind=kind,
                         steps=_steps(f"{where}.steps", s["steps"], len(x)))
        if "wall" in s:
            spec.wall = _str(f"{where}.wall", s["wall"], wall_names)
        if kind == "move_wall":
            spec.velocity = vector(f"{where}.velocity", s["velocity"], VELOCITY)
        if kind == "servo":
            spec.stress = _positive(f"{where}.stress", s["stress"], PRESSURE)
            spec.max_speed = _positive(f"{where}.max_speed", s["max_speed"], VELOCITY)
            if "gain" in s:
                spec.gain = _positive(f"{where}.gain", s["gain"], "m/(N*s)")
            if "area" in s:
                spec.area = _positive(f"{where}.area", s["area"], "m^2")
        if kind in ("box_servo", "box_rate"):
            # the period along z moves: z periodic (and for the stress of the whole cell, all)
            need = {0, 1, 2} if kind == "box_servo" else {2}
            if not need <= set(periodic):
                raise ParameterError(f"{where}.kind", kind,
                                     "a stage of a box periodic along " + ("x, y and z" if kind == "box_servo" else "z"),
                                     f"simulation.periodic = {per}")
        if kind == "box_servo":
            spec.stress = _positive(f"{where}.stress", s["stress"], PRESSURE)
            spec.max_rate = _positive(f"{where}.max_rate", s["max_rate"], "1/s")
            if "gain" in s:
                spec.box_gain = _positive(f"{where}.gain", s["gain"], "1/(Pa*s)")
        if kind == "box_rate":
            spec.strain_rate = quantity(f"{where}.strain_rate", s["strain_rate"], "1/s")
        if "shear_rate" in s:
            spec.shear_rate = quantity(f"{where}.shear_rate", s["shear_rate"], "1/s")
            if spec.shear_rate != 0.0 and not {0, 2} <= set(periodic):
                raise ParameterError(f"{where}.shear_rate", s["shear_rate"],
                                     "0 unless x and z are periodic",
                                     f"simulation.periodic = {per}: Lees-Edwards images shear x along z")
        stages.append(spec)

    # -- output
    ot = _table("output", doc.get("output", {}))
    out = OutputSpec()
    _check_keys("output", ot, set(vars(out)))
    for k, v in ot.items():
        default = getattr(out, k)
        setattr(out, k, _bool(f"output.{k}", v) if isinstance(default, bool) else _int(f"output.{k}", v))
    if out.checkpoint_keep < 1:
        raise ParameterError("output.checkpoint_keep", out.checkpoint_keep, "[1, inf)")
    if out.guard_every == 0 and not out.unguarded:
        raise ParameterError("output.guard_every", 0, "[1, inf) steps",
                             "0 switches the runaway guard and the energy watchdog off: add "
                             "output.unguarded = true to run without them")

    return Scenario(path=Path(path) if path else None, text=text, dt=dt, dt_fraction=dt_fraction,
                    force_dt=force_dt, gravity=gravity, periodic=periodic, seed=seed, threads=threads,
                    lo=lo, hi=hi, materials=materials, x=x, radius=radius, material=material,
                    default_model=default_model, pair_models=pair_models, walls=walls, stages=stages,
                    output=out, shear_rate=shear_rate, engine=engine, own=own)


def _resolve_laws(materials, pair_models, pair_keys, default_model, pmat, walls):
    """({(material, law name): engine material}, {material: law of its like pair}) of a
    scenario, refusing what cannot be built: a pair that meets without a law, a law that does
    not take a material, an unlike pair whose law has no mixing rule, bad values of a law's
    material (each named by its key)."""
    engine = {}

    def make(n, lname, key=None):
        if (n, lname) not in engine:
            engine[(n, lname)] = _engine_material(materials[n], _laws.by_name(lname), key)
        return engine[(n, lname)]

    def chosen(a, b):
        """The key that chose the law of pair (a, b)."""
        return pair_keys.get(tuple(sorted((a, b))), "contacts.model" if default_model else None)

    own = {}
    for n, spec in materials.items():
        m = _model_of(materials, pair_models, default_model, n, n)
        if _laws.by_name(m).accepts(spec) or n == pmat:
            make(n, m, chosen(n, n))  # the particles' own pair: refused if the law does not take it
            own[n] = m
        else:                         # a wall's material: its like pair never meets
            make(n, spec.law)
            own[n] = spec.law
    for k, w in enumerate(walls):
        n = w.material
        m = _model_of(materials, pair_models, default_model, pmat, n)
        if m is None:
            both = [x for x in MODELS if all(_laws.by_name(x).accepts(materials[q]) for q in (pmat, n))]
            raise ParameterError(f"walls[{k}].material", n,
                                 f"a material of the particles' law {materials[pmat].law}, or a "
                                 f"[[contacts.pair]] materials = [{pmat!r}, {n!r}] with model = "
                                 + (" | ".join(f'"{x}"' for x in both) or "a law that takes both"),
                                 f"{pmat!r} is a {materials[pmat].law} material and {n!r} a "
                                 f"{materials[n].law} one")
        a, b = make(pmat, m, chosen(pmat, n)), make(n, m, chosen(pmat, n))
        if n == pmat:
            continue
        law = _laws.by_name(m)
        try:
            law.pack(a, b, w.rigid)
        except NoMixingRule:
            alt = [x for x in MODELS if x != m and all(_laws.by_name(x).accepts(materials[q])
                                                       for q in (pmat, n))]
            raise ParameterError(f"walls[{k}].material", n,
                                 f"the particles' material {pmat!r}, or a [[contacts.pair]] "
                                 f"materials = [{pmat!r}, {n!r}] with model = "
                                 + (" | ".join(f'"{x}"' for x in alt) or "a law with a mixing rule"),
                                 f"{m} between unlike materials has no mixing rule") from None
        except ParameterError as exc:
            raise ParameterError(f"walls[{k}].material", n, exc.valid, str(exc)) from None
    return engine, own


# ----------------------------------------------------------------------------- build
def build_simulation(scn: Scenario, threads: int | None = None):
    """The :class:`adhesio.dem.Simulation` of a scenario at step 0 (walls as in ``[[walls]]``;
    the runner applies the stages).  ``threads`` overrides ``simulation.threads``."""
    from . import ParticleState, PlaneWall, Rigid, Simulation, estimate_timestep
    from .laws import by_name as law_by_name
    from .sim.models import NO_INTERACTION, ContactModel

    names = scn.material_names
    dens = np.array([scn.materials[n].density for n in names])[scn.material]
    state = ParticleState.spheres(scn.x, scn.radius, dens, material=scn.material)

    # each material in the law of its like pair; a rigid wall is a material of its own: its
    # material's law with the wall side rigid
    laws = [scn.engine[(n, scn.own[n])] for n in names]
    sides = list(names)                  # the scenario material of each engine material
    rigid = {}
    for w in scn.walls:
        if w.rigid and w.material not in rigid:
            rigid[w.material] = len(laws)
            laws.append(Rigid(laws[names.index(w.material)]))
            sides.append(w.material)
    ip = names.index(scn.particle_material)
    meets = {(ip, ip)} | {tuple(sorted((ip, rigid[w.material] if w.rigid else names.index(w.material))))
                          for w in scn.walls}
    # unlike pairs: the default (the shared law's mixing rule) where the pair's law is both
    # sides' own; the pair's law of both sides' data otherwise; no interaction for pairs that
    # never meet and have no law (two walls' materials of different laws)
    pairs = {}
    for i in range(len(laws)):
        for j in range(i + 1, len(laws)):
            if i >= len(names):
                break                    # two rigid walls never touch
            a, b = sides[i], sides[j]
            model = scn.model_of(a, b)
            given = tuple(sorted((a, b))) in scn.pair_models
            if (i, j) not in meets and not given:
                if not _default_builds(laws[i], laws[j]):
                    pairs[(i, j)] = NO_INTERACTION
                continue
            if model == scn.own[a] == scn.own[b]:
                continue
            L = law_by_name(model)
            ea, eb = (scn.engine.get((q, model)) or L.from_spec(scn.materials[q]) for q in (a, b))
            pairs[(i, j)] = (ea, eb)
    try:
        cm = ContactModel(laws, pairs)
    except ParameterError as exc:  # a pair that meets nothing but lacks a law
        raise ParameterError("contacts.pair", exc.value, exc.valid, str(exc)) from None
    except (OverflowError, ZeroDivisionError, FloatingPointError) as exc:
        raise ParameterError("materials", ", ".join(names), "values whose derived contact quantities are finite",
                             f"{type(exc).__name__}: {exc}") from None
    walls = [PlaneWall(w.point, w.normal, velocity=w.velocity,
                       material=rigid[w.material] if w.rigid else names.index(w.material),
                       name=w.name) for w in scn.walls]
    dt = scn.dt
    if dt is None:
        dt = scn.dt_fraction * estimate_timestep(state, cm, walls).limit
    g = float(np.linalg.norm(scn.gravity))
    rmin = float(scn.radius.min())
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError("simulation.dt", dt, "(0, inf) s",
                             "the automatic step from the materials' density and stiffness is not finite")
    if g * dt * dt > MAX_GRAVITY_STEP * rmin:
        gmax = MAX_GRAVITY_STEP * rmin / (dt * dt)
        raise ParameterError("simulation.gravity", float(-g if scn.gravity[2] < 0 else g),
                             f"|g| <= {gmax:.3g} m/s^2 with dt = {dt:.3g} s",
                             f"a free particle would gain {g * dt * dt / rmin:.2g} of its radius per "
                             f"step each step (limit {MAX_GRAVITY_STEP:g}); reduce simulation.dt, or "
                             f"the density that sets the automatic step")
    periodic = tuple(a in scn.periodic for a in range(3))
    nthreads = threads if threads is not None else (scn.threads or None)
    try:
        sim = Simulation(state, cm, walls=walls, box=(scn.lo, scn.hi), periodic=periodic, dt=dt,
                         gravity=scn.gravity, force=scn.force_dt, energy_every=0, threads=nthreads,
                         shear_rate=scn.shear_rate)
    except ParameterError as exc:
        if exc.name != "dt":
            raise
        raise ParameterError("simulation.dt", exc.value, exc.valid,
                             "above the stable limit; set simulation.force_dt = true to run anyway") from None
    _check_periodic_box(scn, sim)
    return sim


def _check_periodic_box(scn: Scenario, sim):
    """A periodic axis holds at least three interaction ranges 2 r_max + cutoff + skin (the
    cell list's minimum, :func:`adhesio.dem.engine.neighbors.make_grid`), refused naming the domain."""
    nb = sim.neighbours
    rc = 2.0 * float(scn.radius.max()) + float(nb.max_cutoff) + float(nb.skin)
    for ax in scn.periodic:
        L = float(scn.hi[ax] - scn.lo[ax])
        if math.floor(L / rc) < 3:
            name = "xyz"[ax]
            raise ParameterError("domain.hi", [f"{v:.6g} m" for v in scn.hi],
                                 f"domain.hi - domain.lo >= {3 * rc:.6g} m along {name}, "
                                 "three interaction ranges on a periodic axis",
                                 f"domain.lo = {[f'{v:.6g} m' for v in scn.lo]}: the box is {L:.6g} m "
                                 f"long along {name}; interaction range = 2 r_max + cutoff + skin "
                                 f"= {rc:.6g} m")


def _default_builds(ma, mb) -> bool:
    """Whether ContactModel's default builds the unlike pair of engine materials ma, mb (one
    law with a mixing rule for them; a Rigid side: that side rigid)."""
    from .laws import Rigid

    ra, rb = isinstance(ma, Rigid), isinstance(mb, Rigid)
    ea, eb = (m.material if isinstance(m, Rigid) else m for m in (ma, mb))
    La, Lb = _laws.law_of(ea), _laws.law_of(eb)
    if La is not Lb:
        return False
    try:
        La.pack(eb, ea, True) if ra else La.pack(ea, eb, rb)
    except NoMixingRule:
        return False
    return True


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError("scenario", str(path), "a readable TOML file", exc.strerror or str(exc)) from None
    except UnicodeDecodeError as exc:
        raise ParameterError("scenario", str(path), "a TOML file in UTF-8",
                             f"byte {exc.start} is not UTF-8: {exc.reason}") from None
    return loads(text, path)


__all__ = ["Scenario", "MaterialSpec", "WallSpec", "StageSpec", "OutputSpec", "load", "loads",
           "build_simulation",
           "quantity", "random_packing", "MODELS", "STAGE_KINDS"]
