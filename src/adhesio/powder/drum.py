"""The rotating drum test: the dynamic angle of repose, the fluctuations of the free surface
(the GranuDrum cohesive index) and the flow regime of a powder in a horizontal rotating drum.

Geometry (docs/powder.md, "Rotating drum"): a *thin drum*, fully 3D: a cylinder of inner
diameter D whose axis is horizontal along y through the origin, ``depth`` particle diameters
deep, closed by two end caps.  The cylinder (the *shell*) is a rigid wall whose contact with
the particles is their own law (their friction and adhesion) unless the spec sets its friction
coefficient (``wall_friction``) or takes its adhesion away (``wall_adhesion = "none"``:
:func:`adhesio.powder.wall.wall_law`, as for the hopper's walls).  A cohesive bed needs the
latter: on a shell as adhesive as the powder it sticks to the shell and is carried round, and
the "surface" measured is the shell's (:data:`FILL_RISE`); the drums of the GranuDrum are of
a material the powder does not stick to, roughened so that it does not slip.  The end caps are
rigid and *frictionless* by default (``caps = "frictionless"``: the shell's contact with zero
sliding and rolling friction, its adhesion kept), so they confine the bed without holding it
up: the surface is that of the middle of a long drum, not the steeper one that friction on
near end walls builds (``caps = "same"``: end caps of the shell's contact, for comparison).
Gravity is -z; the drum turns about +y at the angular speed omega of the Froude number
Fr = omega^2 R / g (R = D/2), so the bed rises on the -x side and its surface falls towards +x.

Filling: the particles (log-normal diameters about d50) are poured into the drum's upper
middle (:meth:`Drum.pour`), ``n`` of them, D chosen so that they fill the fraction ``fill`` of
the drum's volume at a solid fraction of :data:`SOLID_FRACTION`; they settle in the resting
drum (stage ``fill``) until their largest speed is below 1 % of sqrt(g d50).  The fill is of
the particles' law without its adhesion (``Drum.fill_model``; the law itself when it has
none), so that a cohesive powder fills the drum as a cohesionless one does instead of sticking
into a heap under the pour.  Then the drum
turns (stage ``rotate``, a new simulation from the settled state, the contacts' history
reset): ``warmup`` turns, then ``turns`` turns with ``snapshots_per_turn`` snapshots per
turn.

Each snapshot (:func:`surface_profile`, :func:`fit_surface`): the particles of the drum's
mid-plane slab (|y| <= min(depth/2, 2 d50)) in bins of ``bin_width`` d50 along x; the
interface height of a bin is the top (z + r) of its highest particle.  A line z = a + b x is
fitted through the middle ``middle`` of the surface's extent along x; the dynamic angle is
atan(-b) (positive for the drum's sense of rotation).  Over the snapshots: the mean angle and
its standard deviation, and the *cohesive index* of Lumay et al. (Powder Technol. 224 (2012)
19-27): the standard deviation over the snapshots of the interface height of each bin of the
middle part, averaged along the interface, divided by D (:func:`cohesive_index`).

Flow regime: by Fr (:func:`regime_by_froude`, Mellmann's ranges, Powder Technol. 118 (2001)
251-270) and from what the drum shows (:func:`observed_regime`): *slipping* when the particles
next to the wall move with less than half its speed, *slumping* when the angle jumps
(standard deviation over the snapshots above :data:`SLUMP_STD` degrees), *cascading* when the
surface bends into an S (its cubic fit departs from the line by more than
:data:`CASCADE_BEND` D), *rolling* otherwise.

Results folder: ``results.json`` (spec, protocol, model, the stages' summaries), per-snapshot
``snapshots.csv`` (time, angle, fit, wall speed ratio, ...) and ``profiles.csv`` (the
interface height of every bin per snapshot), ``checkpoints/*.h5`` (the settled bed and the
rotation every ``checkpoint_every`` snapshots: ``resume`` continues from the last one, bitwise
as if not stopped), ``vtk/`` (the bed and the drum at each checkpoint).

In a study (``test = "drum"``, :mod:`adhesio.study.kinds`): the sample is a
:class:`DrumSample` (a DrumSpec whose ``froude`` replaces the protocol's for a variant), each
task's result :func:`summary_of` (valid by :func:`validity`), a variant's statistics
:func:`summarise` and their lines :func:`describe_summary`.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import ParameterError

G = 9.81
#: solid fraction of the settled bed assumed when the drum is sized for ``fill``
SOLID_FRACTION = 0.58
#: an angle series with a larger standard deviation [deg] is slumping
SLUMP_STD = 2.0
#: a surface whose cubic fit departs from its line by more than this fraction of D is S-shaped
CASCADE_BEND = 0.03
#: particles next to the wall slower than this fraction of its speed: the bed slips
SLIP_RATIO = 0.5
#: the interface is not a sloping free surface when the fill measured from it (its height at
#: the axis) while the drum turns exceeds the fill at rest by more than this.  Either particles
#: stuck to the shell and carried over the top count as the surface (the middle bins' highest
#: particles) and the fitted "angle" is the shell's (a cohesive bed on an adhesive shell:
#: Bo = 5 and 20 at 600 particles gave 0.87 against 0.55 at rest, angles swinging by +-20 deg
#: about 0), or the bed turns as a rounded lump whose dome rises above the axis (Bo = 8 on a
#: shell without adhesion at D = 23 d: 0.68-0.69 against 0.53); neither has a dynamic angle
FILL_RISE = 0.15
CAPS = ("frictionless", "same")
#: half-width, in D, of the window about the drum's axis in which the mean interface's slope
#: is the GranuDrum's angle (:func:`centre_angle`)
CENTRE = 0.25


def _number(name, v, lo, hi, lo_open=True, hi_open=False, unit=""):
    ok = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) \
        and math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ParameterError(name, v, rng + (f" {unit}" if unit else ""))
    return float(v)


@dataclass(frozen=True)
class DrumSpec:
    """The drum and its filling (SI).

    n : particles; d50 [m]: median diameter; sigma_ln : standard deviation of ln d
    (log-normal, clipped at +-2 sigma; a little spread keeps a bed from crystallising);
    rho [kg/m^3]; seed : of the sizes and the lattice jitter; fill : the fraction of the
    drum's volume the bed fills (at :data:`SOLID_FRACTION`); depth : the drum's depth along
    its axis in d50; caps : ``"frictionless"`` or ``"same"`` (module docstring);
    wall_friction : the friction coefficient [-] of the particle-shell contact (None: the
    particles' own); wall_adhesion : ``"same"`` (the particles' adhesion against the drum's
    walls) or ``"none"`` (walls the particles do not stick to).
    """

    n: int = 1000
    d50: float = 2e-3
    sigma_ln: float = 0.1
    rho: float = 2500.0
    seed: int = 1
    fill: float = 0.4
    depth: float = 4.0
    caps: str = "frictionless"
    wall_friction: float | None = None
    wall_adhesion: str = "same"

    def __post_init__(self):
        if not (isinstance(self.n, (int, np.integer)) and not isinstance(self.n, bool)
                and 20 <= self.n <= 10 ** 6):
            raise ParameterError("n", self.n, "an integer in [20, 1e6]")
        _number("d50", self.d50, 0.0, math.inf, hi_open=True, unit="m")
        _number("sigma_ln", self.sigma_ln, 0.0, 0.5, lo_open=False)
        _number("rho", self.rho, 0.0, math.inf, hi_open=True, unit="kg/m^3")
        if not (isinstance(self.seed, (int, np.integer)) and self.seed >= 0):
            raise ParameterError("seed", self.seed, "an integer >= 0")
        _number("fill", self.fill, 0.05, 0.7, lo_open=False)
        _number("depth", self.depth, 1.5, 1000.0, lo_open=False)
        if self.caps not in CAPS:
            raise ParameterError("caps", self.caps, " | ".join(CAPS))
        from .wall import check_wall_contact

        check_wall_contact(self.wall_friction, self.wall_adhesion)

    def diameter(self) -> float:
        """The drum's inner diameter D [m] that ``n`` particles of the expected mean volume
        fill to ``fill`` at :data:`SOLID_FRACTION`."""
        s = self.sigma_ln
        # mean of d^3 of the clipped log-normal, near enough: exp(9 s^2 / 2) (s <= 0.5)
        v = self.n * math.pi / 6 * self.d50 ** 3 * math.exp(4.5 * s * s)
        W = self.depth * self.d50
        return math.sqrt(4 * v / (math.pi * self.fill * W * SOLID_FRACTION))

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class DrumSample(DrumSpec):
    """The sample of the study kind ``"drum"``: a :class:`DrumSpec` and optionally the
    rotation's Froude number ``froude``, which replaces the protocol's for this sample (a
    study's protocol is one for all its variants, a variant's own table is of the sample: so
    the variants of a Froude series each set ``sample = { froude = ... }``)."""

    froude: float | None = None

    def __post_init__(self):
        super().__post_init__()
        if self.froude is not None:
            _number("froude", self.froude, 0.0, 1.0, hi_open=True)

    def spec(self) -> DrumSpec:
        """The :class:`DrumSpec` of the drum and its filling (``froude`` left out)."""
        d = asdict(self)
        d.pop("froude")
        return DrumSpec(**d)

    def protocol(self, proto: DrumProtocol) -> DrumProtocol:
        """``proto`` with this sample's ``froude`` (``proto`` itself without one)."""
        return proto if self.froude is None else replace(proto, froude=self.froude)


@dataclass(frozen=True)
class DrumProtocol:
    """The rotation and what is measured (SI).

    froude : Fr = omega^2 R / g; turns : turns measured after ``warmup`` turns;
    snapshots_per_turn; bin_width : of the surface bins along x, in d50; middle : the
    fraction of the surface's extent along x the line is fitted through; settle_time : the
    longest settling of the fill [s] (it stops earlier once the bed is at rest);
    checkpoint_every : snapshots between checkpoints.
    """

    froude: float = 0.01
    turns: float = 1.0
    warmup: float = 0.5
    snapshots_per_turn: int = 40
    bin_width: float = 1.0
    middle: float = 0.6
    settle_time: float = 1.0
    checkpoint_every: int = 20

    def __post_init__(self):
        _number("froude", self.froude, 0.0, 1.0, hi_open=True)
        _number("turns", self.turns, 0.0, 1000.0)
        _number("warmup", self.warmup, 0.0, 1000.0, lo_open=False)
        if not (isinstance(self.snapshots_per_turn, (int, np.integer)) and 4 <= self.snapshots_per_turn <= 10000):
            raise ParameterError("snapshots_per_turn", self.snapshots_per_turn, "an integer in [4, 10000]")
        _number("bin_width", self.bin_width, 0.25, 10.0, lo_open=False)
        _number("middle", self.middle, 0.1, 1.0)
        _number("settle_time", self.settle_time, 0.0, 100.0, unit="s")
        if not (isinstance(self.checkpoint_every, (int, np.integer)) and self.checkpoint_every >= 1):
            raise ParameterError("checkpoint_every", self.checkpoint_every, "an integer >= 1")
        if self.snapshots() < 3:
            raise ParameterError("turns", self.turns, f">= {3 / self.snapshots_per_turn:g} "
                                 f"(three snapshots at {self.snapshots_per_turn} per turn)")

    def snapshots(self) -> int:
        return int(round(self.turns * self.snapshots_per_turn))

    def as_dict(self) -> dict:
        return asdict(self)


# --------------------------------------------------------------------------- analysis
def surface_profile(x, radius, D: float, d50: float, bin_width: float, slab: float):
    """(bin centres [m], interface height per bin [m], NaN where empty) of one snapshot:
    the particles with |y| <= ``slab`` in bins of ``bin_width`` d50 across the drum's
    diameter ``D``; a bin's height is the top z + r of its highest particle."""
    x = np.asarray(x, float)
    r = np.asarray(radius, float)
    nb = max(3, int(math.floor(D / (bin_width * d50))))
    edges = np.linspace(-0.5 * D, 0.5 * D, nb + 1)
    c = 0.5 * (edges[1:] + edges[:-1])
    sel = np.abs(x[:, 1]) <= slab
    k = np.clip(np.searchsorted(edges, x[sel, 0], side="right") - 1, 0, nb - 1)
    top = x[sel, 2] + r[sel]
    h = np.full(nb, -np.inf)
    np.maximum.at(h, k, top)
    h[~np.isfinite(h)] = np.nan
    return c, h


def _middle(c, h, middle):
    ok = np.isfinite(h)
    if ok.sum() < 3:
        return np.zeros(len(c), bool)
    lo, hi = c[ok].min(), c[ok].max()
    mid, half = 0.5 * (lo + hi), 0.5 * middle * (hi - lo)
    return ok & (np.abs(c - mid) <= half + 1e-12 * (hi - lo))


def fit_surface(c, h, middle: float = 0.6, D: float | None = None) -> dict:
    """The line z = a + b x through the middle ``middle`` of the surface's extent: ``angle``
    atan(-b) [deg], ``intercept`` a [m], ``residual`` (rms of the points about it [m]),
    ``bend`` (the largest departure of a cubic fit of the whole surface from its own line,
    over D: an S-shaped surface), ``points`` used; NaN with fewer than three points."""
    c, h = np.asarray(c, float), np.asarray(h, float)
    m = _middle(c, h, middle)
    if m.sum() < 3:
        return {"angle": math.nan, "intercept": math.nan, "residual": math.nan, "bend": math.nan,
                "points": int(m.sum())}
    b, a = np.polyfit(c[m], h[m], 1)
    res = float(np.sqrt(np.mean((h[m] - (a + b * c[m])) ** 2)))
    ok = np.isfinite(h)
    bend = math.nan
    if ok.sum() >= 5:
        cc, hh = c[ok], h[ok]
        p3 = np.polyval(np.polyfit(cc, hh, 3), cc)
        p1 = np.polyval(np.polyfit(cc, hh, 1), cc)
        scale = D if D else float(cc.max() - cc.min())
        bend = float(np.max(np.abs(p3 - p1)) / scale)
    return {"angle": math.degrees(math.atan(-b)), "intercept": float(a), "residual": res,
            "bend": bend, "points": int(m.sum())}


def cohesive_index(profiles, c, D: float, middle: float = 0.6, min_presence: float = 0.8) -> float:
    """The cohesive index of Lumay et al. (2012): the standard deviation over the snapshots of
    the interface height of each bin (rows of ``profiles``: one snapshot each), averaged over
    the bins of the middle part of the mean surface that hold a particle in at least
    ``min_presence`` of the snapshots, divided by the drum diameter ``D``."""
    P = np.asarray(profiles, float)
    if P.ndim != 2 or len(P) < 2:
        return math.nan
    mean = mean_interface(P, min_presence)
    m = _middle(np.asarray(c, float), mean, middle)
    if not m.any():
        return math.nan
    sd = np.nanstd(P[:, m], axis=0)
    return float(np.mean(sd) / D)


def mean_interface(profiles, min_presence: float = 0.8):
    """The mean over the snapshots (rows of ``profiles``) of the interface height of each bin,
    NaN where a bin holds a particle in fewer than ``min_presence`` of the snapshots."""
    P = np.asarray(profiles, float)
    if P.ndim != 2 or len(P) < 1:
        return np.full(P.shape[-1] if P.ndim == 2 else 0, np.nan)
    present = np.isfinite(P).mean(axis=0) >= min_presence
    out = np.full(P.shape[1], np.nan)
    for k in np.flatnonzero(present):
        col = P[:, k]
        out[k] = float(np.mean(col[np.isfinite(col)]))
    return out


def centre_angle(profiles, c, D: float, half_width: float = CENTRE,
                 min_presence: float = 0.8) -> float:
    """The dynamic angle as the GranuDrum measures it (Lumay et al. 2012: the flowing angle at
    the centre of the averaged interface): the slope, atan(-b) [deg], of the line fitted to the
    mean interface (:func:`mean_interface`) over the bins within ``half_width`` D of the axis;
    NaN with fewer than three such bins.  Unlike the mean of the snapshots' own angles it is
    not pulled by snapshots whose middle part is a step or a lump (a cohesive bed's
    avalanches)."""
    m = mean_interface(profiles, min_presence)
    c = np.asarray(c, float)
    if len(m) != len(c):
        return math.nan
    sel = np.isfinite(m) & (np.abs(c) <= half_width * D + 1e-12 * D)
    if sel.sum() < 3:
        return math.nan
    b, _ = np.polyfit(c[sel], m[sel], 1)
    return math.degrees(math.atan(-b))


def regime_by_froude(fr: float) -> str:
    """The regime a drum of smooth particles shows at the Froude number ``fr`` (Mellmann,
    Powder Technol. 118 (2001) 251: slumping 1e-5 .. 1e-3, rolling 1e-4 .. 1e-2, cascading
    1e-3 .. 0.1, cataracting 0.1 .. 1, centrifuging >= 1; the ranges overlap, here cut at
    1e-4, 1e-2, 0.1 and 1)."""
    if fr < 1e-4:
        return "slumping"
    if fr < 1e-2:
        return "rolling"
    if fr < 0.1:
        return "cascading"
    return "cataracting" if fr < 1.0 else "centrifuging"


def observed_regime(angles, bends, wall_ratio) -> str:
    """The regime the snapshots show (module docstring): slipping, slumping, cascading or
    rolling."""
    a = np.asarray(angles, float)
    a = a[np.isfinite(a)]
    if np.isfinite(wall_ratio) and wall_ratio < SLIP_RATIO:
        return "slipping"
    if len(a) > 2 and float(np.std(a)) > SLUMP_STD:
        return "slumping"
    b = np.asarray(bends, float)
    b = b[np.isfinite(b)]
    if len(b) and float(np.median(b)) > CASCADE_BEND:
        return "cascading"
    return "rolling"


def segment_fill(h0: float, R: float) -> float:
    """Fraction of a circle of radius R below the horizontal line at height h0 above its
    centre (the fill of a drum whose surface crosses the axis' vertical at h0)."""
    h = max(-R, min(R, h0))
    return (R * R * math.acos(-h / R) + h * math.sqrt(R * R - h * h)) / (math.pi * R * R)


def bond_adhesion_work(law, bond: float, d50: float, rho: float) -> float:
    """The work of adhesion [J/m^2] whose pull-off force of a pair of median particles
    (R* = d50/4, the law's ``pull_off_force``) is ``bond`` times their weight m g."""
    import dataclasses

    if not (dataclasses.is_dataclass(law) and hasattr(law, "adhesion_work")
            and hasattr(law, "pull_off_force")):
        name = getattr(law, "name", type(law).__name__)
        raise ParameterError("--bond", bond, f"0 with the law {name}",
                             "its adhesion is not a work of adhesion (use --model hertz-mindlin or jkr)")
    unit = dataclasses.replace(law, adhesion_work=1.0)
    f1 = float(unit.pull_off_force(0.25 * d50))
    w = bond * rho * math.pi / 6 * d50 ** 3 * G / f1
    return w


# --------------------------------------------------------------------------- the drum
def _disc_mesh(radius, y, segments, outward):
    """A fan disc in the plane y (normal +y when ``outward`` is +1)."""
    from ..dem.geometry import TriangleMesh

    phi = 2 * np.pi * np.arange(segments) / segments
    v = np.vstack([np.column_stack([radius * np.cos(phi), np.full(segments, y), radius * np.sin(phi)]),
                   [[0.0, y, 0.0]]])
    tri = [(segments, (k + 1) % segments, k) if outward > 0 else (segments, k, (k + 1) % segments)
           for k in range(segments)]
    return TriangleMesh(v, np.array(tri, dtype=np.int64), source=f"cap(y={y:g})")


def _meshes(D, W, d50):
    """(shell, caps) of the drum: an open tube of diameter D along y from -W/2 to W/2 and its
    two end discs (polygons whose facets are about d50/2 wide)."""
    import warnings

    from ..dem.geometry import GeometryWarning, RigidTransform, primitives

    seg = max(48, int(math.ceil(math.pi * D / (0.5 * d50))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)     # a tube and discs: open edges
        tube = primitives.cylinder(0.5 * D, W, segments=seg, rings=1, closed=False)
        # the tube's axis z -> y, centred on the origin
        shell = tube.transformed(RigidTransform.from_axis_angle((1, 0, 0), -math.pi / 2,
                                                                 translation=(0.0, -0.5 * W, 0.0)))
        caps = [_disc_mesh(0.5 * D, -0.5 * W, seg, -1), _disc_mesh(0.5 * D, 0.5 * W, seg, +1)]
    return shell, caps


def _frictionless(law):
    """The law ``law`` with zero sliding and rolling friction (its adhesion kept)."""
    import dataclasses

    from .wall import with_friction

    m = with_friction(law, 0.0)
    if dataclasses.is_dataclass(m):
        names = {f.name for f in dataclasses.fields(m)}
        for key in ("rolling_friction", "mu_roll"):
            if key in names:
                m = dataclasses.replace(m, **{key: 0.0})
    return m


def _without_adhesion(law):
    """``law`` without its adhesion (:func:`adhesio.powder.wall.without_adhesion`), or ``law``
    itself when it has none to take away (a cohesionless Hertz-Mindlin law; a law without an
    adhesion parameter): then the fill is the rotation's model, bit for bit."""
    from .wall import without_adhesion

    try:
        bare = without_adhesion(law)
    except ParameterError:
        return law
    return law if bare == law else bare


class Drum:
    """The drum's particles, walls and simulations (module docstring).

    ``law``: the particles' engine material (:func:`adhesio.powder.sample.make_law`)."""

    def __init__(self, law, spec: DrumSpec, proto: DrumProtocol, threads=None):
        from .. import dem
        from .sample import make_law

        self.spec, self.proto, self.threads = spec, proto, threads
        d50 = spec.d50
        self.D = spec.diameter()
        self.R = 0.5 * self.D
        self.W = spec.depth * d50
        self.omega = math.sqrt(proto.froude * G / self.R)
        from ..dem.flux import LogNormal

        self.radii = LogNormal(0.5 * d50, spec.sigma_ln)
        rmax = self.radii.max
        if self.W < 2.2 * rmax:
            raise ParameterError("depth", spec.depth, f">= {2.2 * rmax / d50:.3g} d50 (the largest "
                                 "particle, with room to pour it)")
        self.law = make_law(law, 0.1, rmax)
        from .wall import wall_law

        #: the particle-shell contact (the particles' law itself by default)
        self.wall = wall_law(self.law, spec.wall_friction, spec.wall_adhesion)
        self.model = self._model(self.law, self.wall)
        # the pour and the settling: the law without its adhesion (a cohesive powder would
        # stick into a heap under the insert region and never fill the drum); the rotation
        # starts from the settled bed with the full law and fresh contact histories
        bare = _without_adhesion(self.law)
        if bare is self.law and _without_adhesion(self.wall) is self.wall:
            self.fill_model = self.model
        else:
            self.fill_model = self._model(bare, _without_adhesion(self.wall))
        self.shell, self.caps = _meshes(self.D, self.W, d50)
        # the time step of the sizes poured (a probe of the smallest and the largest)
        probe = dem.ParticleState.spheres([[0.0, 0.0, 0.0], [0.0, 0.0, 10 * self.D]],
                                          [self.radii.min, rmax], spec.rho)
        self.dt = float(dem.estimate_timestep(probe, self.model, self._walls(0.0)).recommended)
        empty = dem.ParticleState.spheres(np.zeros((0, 3)), np.zeros(0), spec.rho)
        self.sim = self._simulation(empty, 0.0, self.fill_model)

    def _model(self, law, wall):
        """The contact model of particles of ``law`` in a shell whose contact is ``wall`` and
        caps whose contact is ``wall`` or ``wall`` without friction.  Both are the pairs' own
        laws, not mixed with the particles' (the engine's mixing rule averages the friction
        coefficients: frictionless caps would have half the particles' friction)."""
        from .. import dem

        caps = wall if self.spec.caps == "same" else _frictionless(wall)
        return dem.ContactModel([law, dem.Rigid(wall), dem.Rigid(caps)],
                                pairs={(0, 1): wall, (0, 2): caps})

    def pour(self):
        """The fill's :class:`adhesio.dem.flux.Insert`: ``n`` particles into the box of the
        drum's upper middle (|x| <= 0.5 R, 0 <= z <= 0.6 R, the drum's depth), every 0.01 s
        all that fit without overlap."""
        from ..dem.flux import Box, Insert

        R, W, rmax = self.R, self.W, self.radii.max
        region = Box((-0.5 * R, -0.5 * W + 1.05 * rmax, 0.0), (0.5 * R, 0.5 * W - 1.05 * rmax, 0.6 * R))
        every = max(1, int(round(0.01 / self.dt)))
        return Insert(region, self.radii, self.spec.rho, material=0, count=self.spec.n,
                      seed=self.spec.seed, every=every, max_tries=200, name="fill")

    def _walls(self, omega):
        from ..dem.geometry import MeshMotion
        from ..dem.geometry.walls import MeshWall

        motion = MeshMotion.rotation((0.0, 1.0, 0.0), omega) if omega else None
        return [MeshWall(self.shell, motion, material=1, name="drum"),
                MeshWall(self.caps[0], motion, material=2, name="cap-"),
                MeshWall(self.caps[1], motion, material=2, name="cap+")]

    def _simulation(self, state, omega, model=None):
        from .. import dem

        return dem.Simulation(state, self.model if model is None else model,
                              meshes=self._walls(omega), gravity=(0.0, 0.0, -G), threads=self.threads, energy_every=0, dt=self.dt,
                              skin=0.2 * self.spec.d50)

    def rotating(self):
        """A new simulation of the drum turning, from the current (settled) state."""
        st = self.sim.state.copy()
        st.v[:] = 0.0
        st.omega[:] = 0.0
        self.sim = self._simulation(st, self.omega)
        return self.sim

    def period(self) -> float:
        return 2 * math.pi / self.omega

    # ------------------------------------------------------------------ measurements
    def slab(self) -> float:
        return min(0.5 * self.W, 2.0 * self.spec.d50)

    def profile(self):
        st = self.sim.state
        return surface_profile(st.x, st.radius, self.D, self.spec.d50, self.proto.bin_width, self.slab())

    def wall_speed_ratio(self) -> float:
        """Mean tangential velocity of the particles within 1.5 d50 of the wall in the lower
        half of the drum, over the wall's speed there (1: they move with it)."""
        st = self.sim.state
        x, v = st.x, st.v
        rho = np.hypot(x[:, 0], x[:, 2])
        near = (rho > self.R - 1.5 * self.spec.d50) & (x[:, 2] < 0)
        if not near.any():
            return math.nan
        # tangential direction of omega e_y x r: (z, 0, -x) / rho
        t = np.column_stack([x[near, 2], np.zeros(near.sum()), -x[near, 0]]) / rho[near, None]
        vt = np.einsum("ij,ij->i", v[near], t)
        return float(np.mean(vt / (self.omega * rho[near])))

    def surface_speed(self, c, h) -> float:
        """Mean speed of the particles within 1.5 d50 below the interface, over omega R."""
        st = self.sim.state
        x = st.x
        k = np.clip(np.searchsorted(c, x[:, 0]), 0, len(c) - 1)
        hk = h[k]
        top = np.isfinite(hk) & (x[:, 2] + st.radius > hk - 1.5 * self.spec.d50) & \
            (np.abs(x[:, 1]) <= self.slab())
        if not top.any():
            return math.nan
        return float(np.mean(np.linalg.norm(st.v[top], axis=1)) / (self.omega * self.R))


# --------------------------------------------------------------------------- the test
ROW_KEYS = ("snapshot", "step", "time", "turns", "angle", "intercept", "residual", "bend",
            "points", "wall_speed_ratio", "surface_speed")


class DrumTest:
    """The rotating drum test with a results folder, checkpoints, stop and resume.

    ``material``: the powder test's law (:func:`adhesio.powder.models.build_model`'s first
    item); ``progress(stage, fraction, detail)``; ``stop()``: raises
    :class:`adhesio.dem.operations.StopRequested` to stop at the next checkpoint."""

    def __init__(self, material, spec: DrumSpec, proto: DrumProtocol, out, threads=None,
                 label: str = "", progress=None, vtk: bool = True, model: dict | None = None,
                 stop=None):
        if not isinstance(spec, DrumSpec):
            raise ParameterError("spec", type(spec).__name__, "a DrumSpec")
        if not isinstance(proto, DrumProtocol):
            raise ParameterError("proto", type(proto).__name__, "a DrumProtocol")
        self.material, self.spec, self.proto = material, spec, proto
        self.out = Path(out)
        self.threads, self.progress, self.vtk, self.stop = threads, progress, vtk, stop
        self.drum = Drum(material, spec, proto, threads)
        d = self.drum
        self.results = {"test": "drum", "label": label, "spec": spec.as_dict(),
                        "protocol": proto.as_dict(), "model": model or {},
                        "drum": {"diameter": d.D, "depth": d.W, "omega": d.omega,
                                 "period": d.period(), "dt": d.dt,
                                 "regime_by_froude": regime_by_froude(proto.froude)},
                        "stages": {}, "wall_time": 0.0}
        self.rows: list[dict] = []
        self.profiles: list[list[float]] = []

    # ------------------------------------------------------------------ files
    def _ckpt(self, name) -> Path:
        return self.out / "checkpoints" / f"{name}.h5"

    def _save_results(self):
        from ..dem import io

        io.atomic_write_text(self.out / "results.json", json.dumps(self.results, indent=1, default=float))

    def _write_series(self):
        from ..dem import io

        lines = [",".join(ROW_KEYS) + "\n"]
        for r in self.rows:
            lines.append(",".join(repr(float(r[k])) if isinstance(r[k], float) else str(r[k])
                                  for k in ROW_KEYS) + "\n")
        io.atomic_write_text(self.out / "snapshots.csv", "".join(lines))
        c = self.centres
        head = "snapshot," + ",".join(f"x={v:.6g}" for v in c) + "\n"
        body = "".join(f"{k}," + ",".join("" if not math.isfinite(v) else repr(float(v)) for v in p) + "\n"
                       for k, p in enumerate(self.profiles))
        io.atomic_write_text(self.out / "profiles.csv", head + body)

    def _read_series(self, count):
        import csv

        with open(self.out / "snapshots.csv") as f:
            rows = list(csv.DictReader(f))[:count]
        self.rows = [{k: (int(r[k]) if k in ("snapshot", "step", "points") else float(r[k]))
                      for k in ROW_KEYS} for r in rows]
        with open(self.out / "profiles.csv") as f:
            lines = f.read().splitlines()[1:count + 1]
        self.profiles = [[float(v) if v else math.nan for v in ln.split(",")[1:]] for ln in lines]

    def _write_vtk(self, name):
        if not self.vtk:
            return
        from ..dem import io

        d = self.out / "vtk"
        d.mkdir(parents=True, exist_ok=True)
        sim = self.drum.sim
        io.write_particles_vtk(str(d / name), sim.state)
        sim.meshes.write_vtk(0, str(d / f"{name}_drum"))

    def _checkpoint(self, name, meta):
        from ..dem import io

        self._ckpt(name).parent.mkdir(parents=True, exist_ok=True)
        io.save_checkpoint(self._ckpt(name), self.drum.sim, meta)

    def _stop_point(self, stage):
        if self.stop is None:
            return
        from ..dem.operations import StopRequested

        try:
            self.stop()
        except StopRequested as exc:
            exc.step, exc.stage = int(self.drum.sim.state.step), stage
            exc.checkpoint = self._ckpt(stage)
            raise

    def _resumed(self) -> dict:
        if not (self.out / "results.json").exists():
            return {}
        old = json.loads((self.out / "results.json").read_text())
        # a folder written before the spec had the walls' friction and adhesion: their
        # defaults (the particles' own)
        if isinstance(old.get("spec"), dict):
            from .wall import with_wall_defaults

            old["spec"] = with_wall_defaults(old["spec"], DrumSpec)
        same = all(old.get(k) == json.loads(json.dumps(self.results[k], default=float))
                   for k in ("spec", "protocol", "model"))
        if not same or old.get("test") != "drum":
            raise ParameterError("--resume", str(self.out), "a results folder of the same drum test",
                                 "its drum, protocol or contact law differ")
        self.results["stages"] = old.get("stages", {})
        self.results["wall_time"] = old.get("wall_time", 0.0)
        return self.results["stages"]

    def _report(self, stage, fraction, detail=""):
        if self.progress is not None:
            self.progress(stage, fraction, detail)

    # ------------------------------------------------------------------ procedure
    def run(self, resume: bool = False) -> dict:
        """Fill and settle the drum, then turn it and take the snapshots; ``resume``: continue
        from the last checkpoint of the folder.  Returns the results (results.json)."""
        from ..dem import io

        t0 = time.perf_counter()
        self.out.mkdir(parents=True, exist_ok=True)
        done = self._resumed() if resume else {}
        d, p = self.drum, self.proto
        self.centres = d.profile()[0]
        wall0 = self.results["wall_time"]
        if "fill" in done:
            io.restore_checkpoint(d.sim, self._ckpt("fill"))
        else:
            self._report("fill", 0.0)
            summary = self._settle()
            summary["wall_time"] = time.perf_counter() - t0
            self.results["stages"]["fill"] = summary
            self._checkpoint("fill", {"stage": "fill"})
            self._write_vtk("fill")
            self.results["wall_time"] = wall0 + time.perf_counter() - t0
            self._save_results()
            self._stop_point("fill")
        sim = d.rotating()
        total = p.snapshots()
        every = max(1, int(round(d.period() / p.snapshots_per_turn / d.dt)))
        warm = int(round(p.warmup * d.period() / d.dt))
        count = 0
        if resume and self._ckpt("rotate").exists():
            meta = io.restore_checkpoint(sim, self._ckpt("rotate"))
            count = int(meta.get("snapshots", 0))
            self._read_series(count)
        elif warm:
            self._report("rotate", 0.0, "warm-up")
            sim.run(warm)
        start = sim.state.step - count * every if count else sim.state.step
        while count < total:
            sim.run(every)
            count += 1
            c, h = d.profile()
            fit = fit_surface(c, h, p.middle, d.D)
            row = {"snapshot": count - 1, "step": int(sim.state.step), "time": float(sim.state.time),
                   "turns": (sim.state.step - start) * d.dt / d.period() + p.warmup,
                   "angle": fit["angle"], "intercept": fit["intercept"], "residual": fit["residual"],
                   "bend": fit["bend"], "points": fit["points"],
                   "wall_speed_ratio": d.wall_speed_ratio(), "surface_speed": d.surface_speed(c, h)}
            self.rows.append(row)
            self.profiles.append([float(v) for v in h])
            self._report("rotate", count / total, f"angle {fit['angle']:.1f} deg")
            if count % p.checkpoint_every == 0 or count == total:
                self._write_series()
                self._checkpoint("rotate", {"stage": "rotate", "snapshots": count})
                self.results["wall_time"] = wall0 + time.perf_counter() - t0
                self._save_results()
                if count < total:
                    self._stop_point("rotate")
        self._write_vtk("rotate")
        self.results["stages"]["rotate"] = self.summary()
        self.results["wall_time"] = wall0 + time.perf_counter() - t0
        self._save_results()
        return self.results

    def _settle(self) -> dict:
        d = self.drum
        sim = d.sim
        vstop = 0.01 * math.sqrt(G * self.spec.d50)
        chunk = max(100, int(round(0.02 / d.dt)))
        steps_max = int(round(self.proto.settle_time / d.dt))
        vmax = math.inf
        ins = d.pour()
        pour_max = int(round(max(1.0, 0.2 * self.spec.n / 100) / d.dt))
        while ins.inserted < self.spec.n and sim.state.step < pour_max:
            sim.run(ins.trigger, operations=[ins])
            self._report("fill", 0.5 * ins.inserted / self.spec.n, f"{ins.inserted} poured")
        if ins.inserted < self.spec.n:
            raise ParameterError("fill", self.spec.fill, f"a fill the pour reaches ({ins.inserted} "
                                 f"of {self.spec.n} particles placed)")
        s0 = sim.state.step
        while sim.state.step - s0 < steps_max:
            sim.run(min(chunk, steps_max - (sim.state.step - s0)))
            vmax = float(np.max(np.linalg.norm(sim.state.v, axis=1)))
            self._report("fill", 0.5 + 0.5 * (sim.state.step - s0) / max(steps_max, 1),
                         f"v_max {vmax:.2g} m/s")
            if vmax < vstop:
                break
        c, h = d.profile()
        fit = fit_surface(c, h, self.proto.middle, d.D)
        h0 = fit["intercept"]
        return {"steps": int(sim.state.step), "pour_steps": int(s0), "time": float(sim.state.time), "v_max": vmax,
                "settled": bool(vmax < vstop), "angle": fit["angle"],
                "fill": segment_fill(h0, d.R) if math.isfinite(h0) else math.nan}

    def summary(self) -> dict:
        """The rotation's results from the snapshots: the angle (mean, standard deviation,
        standard error of blocks), the cohesive index, the wall speed ratio, the regimes."""
        d, p = self.drum, self.proto
        a = np.array([r["angle"] for r in self.rows], float)
        ok = np.isfinite(a)
        bends = [r["bend"] for r in self.rows]
        ws = np.array([r["wall_speed_ratio"] for r in self.rows], float)
        ratio = float(np.nanmean(ws)) if np.isfinite(ws).any() else math.nan
        # the spread of the mean: means of four blocks of the series (snapshots are correlated)
        blocks = [b.mean() for b in np.array_split(a[ok], 4) if len(b)] if ok.sum() >= 4 else []
        sem = float(np.std(blocks, ddof=1) / math.sqrt(len(blocks))) if len(blocks) > 1 else math.nan
        ci = cohesive_index(self.profiles, self.centres, d.D, p.middle)
        h0 = float(np.nanmean([r["intercept"] for r in self.rows]))
        return {"snapshots": len(self.rows), "angle": float(np.mean(a[ok])) if ok.any() else math.nan,
                "angle_std": float(np.std(a[ok])) if ok.any() else math.nan, "angle_sem": sem,
                "angle_centre": centre_angle(self.profiles, self.centres, d.D),
                "cohesive_index": ci, "wall_speed_ratio": ratio,
                "surface_speed": float(np.nanmean([r["surface_speed"] for r in self.rows])),
                "bend": float(np.nanmedian(bends)),
                "fill": segment_fill(h0, d.R) if math.isfinite(h0) else math.nan,
                "regime_by_froude": regime_by_froude(p.froude),
                "regime": observed_regime(a, bends, ratio),
                "steps": int(d.sim.state.step)}


# --------------------------------------------------------------------------- a study's statistics
def bond_number(law, d50: float, rho: float):
    """The Bond number F_0/(m g) of a pair of median particles (R* = d50/4) of a law with a
    work of adhesion (hertz-mindlin, jkr: the inverse of :func:`bond_adhesion_work`); None for a
    law whose pull-off force is not a function of R* alone (the Tomas law's depends on the
    contact's history)."""
    import dataclasses

    if not (dataclasses.is_dataclass(law) and hasattr(law, "adhesion_work")
            and hasattr(law, "pull_off_force")):
        return None
    try:
        f0 = float(law.pull_off_force(0.25 * d50))
    except TypeError:
        return None
    return f0 / (rho * math.pi / 6 * d50 ** 3 * G) if math.isfinite(f0) else None


def _finite(v):
    if v is None or isinstance(v, bool):
        return v
    x = float(v)
    return x if math.isfinite(x) else None


def validity(results: dict) -> tuple[list[str], list[str]]:
    """(reasons, notes) of a drum test's results: a realisation is *valid* when ``reasons`` is
    empty -- the rotation finished its snapshots, an angle was fitted in at least three of
    them, the bed turns with the drum (wall speed ratio at least :data:`SLIP_RATIO`: a
    slipping bed's angle is the wall's friction, not the powder's angle of repose), and the
    interface is the bed's free surface (the fill measured from it while turning at most
    :data:`FILL_RISE` above the fill at rest).  ``notes``
    do not invalidate: a fill that did not settle within ``settle_time`` (the warm-up turns
    stir it anyway) and an observed regime other than the one by Fr."""
    st = results.get("stages", {})
    rot, fill = st.get("rotate"), st.get("fill", {})
    reasons, notes = [], []
    if not rot:
        return ["the rotation did not finish"], notes
    want = int(round(results.get("protocol", {}).get("turns", 0) *
                     results.get("protocol", {}).get("snapshots_per_turn", 0)))
    if rot.get("snapshots", 0) < want:
        reasons.append(f"{rot.get('snapshots', 0)} of {want} snapshots")
    if _finite(rot.get("angle")) is None:
        reasons.append("no angle fitted")
    ratio = _finite(rot.get("wall_speed_ratio"))
    if ratio is not None and ratio < SLIP_RATIO:
        reasons.append(f"the bed slips on the wall (wall speed ratio {ratio:.2f} < {SLIP_RATIO:g})")
    f_rest, f_turn = _finite(fill.get("fill")) if fill else None, _finite(rot.get("fill"))
    if f_rest is not None and f_turn is not None and f_turn > f_rest + FILL_RISE:
        reasons.append(f"the interface is not the bed's free surface: the fill measured from it "
                       f"while turning is {f_turn:.2f} against {f_rest:.2f} at rest (particles "
                       "carried round on the shell, or a bed turning as a rounded lump)")
    if fill and not fill.get("settled", True):
        notes.append(f"the fill did not settle (v_max {fill.get('v_max', math.nan):.2g} m/s)")
    if rot.get("regime") != rot.get("regime_by_froude") and rot.get("regime") != "slipping":
        notes.append(f"observed {rot.get('regime')}, by Fr {rot.get('regime_by_froude')}")
    return reasons, notes


def summary_of(results: dict) -> dict:
    """The few numbers of one drum test (a study task's result, flat JSON values): the dynamic
    angle [deg] with its spread over the snapshots and its standard error (blocks), the
    cohesive index, the regimes observed and by Fr, Fr and the Bond number, the drum's D/d50,
    ``valid`` and the ``flags`` that make it invalid, ``notes`` that do not (:func:`validity`)."""
    rot = results.get("stages", {}).get("rotate", {})
    spec, proto, drum = results.get("spec", {}), results.get("protocol", {}), results.get("drum", {})
    reasons, notes = validity(results)
    d50, D = spec.get("d50"), drum.get("diameter")
    return {"angle": _finite(rot.get("angle")), "angle_std": _finite(rot.get("angle_std")),
            "angle_sem": _finite(rot.get("angle_sem")),
            "angle_centre": _finite(rot.get("angle_centre")),
            "cohesive_index": _finite(rot.get("cohesive_index")),
            "wall_speed_ratio": _finite(rot.get("wall_speed_ratio")),
            "fill": _finite(rot.get("fill")), "snapshots": rot.get("snapshots", 0),
            "regime": rot.get("regime"), "regime_by_froude": regime_by_froude(proto["froude"])
            if "froude" in proto else rot.get("regime_by_froude"),
            "froude": proto.get("froude"), "bond": _finite(results.get("model", {}).get("bond")),
            "d50": d50, "D_over_d50": D / d50 if D and d50 else None,
            "valid": not reasons, "flags": reasons, "notes": notes}


def summarise(results: dict) -> dict:
    """The statistics of one variant of a drum study from its tasks' results
    (``{"seed<K>": result}``, each with ``"drum"``: :func:`summary_of`): the dynamic angle over
    the *valid* realisations (mean, sample standard deviation, 95 % interval of the mean by
    Student t, range, the mean of the runs' own standard errors), the same for the cohesive
    index, the regimes observed (over all realisations, with their counts), and each invalid
    realisation's flags; an invalid realisation is counted in ``n``, never in a mean."""
    from .ensemble import invalid_flags, stats

    runs = {k: r["drum"] for k, r in sorted(results.items()) if r.get("drum")}
    valid = {k: s for k, s in runs.items() if s.get("valid")}
    a = stats([s.get("angle") for s in valid.values()])
    se = stats([s.get("angle_sem") for s in valid.values()])
    ac = stats([s.get("angle_centre") for s in valid.values()])
    ci = stats([s.get("cohesive_index") for s in valid.values()])
    seen: dict = {}
    for s in runs.values():
        seen[s.get("regime") or "?"] = seen.get(s.get("regime") or "?", 0) + 1
    first = next(iter(runs.values()), {})
    bonds = stats([s.get("bond") for s in runs.values()])
    return {"n": len(runs), "n_valid": len(valid), "angle_mean": a["mean"], "angle_std": a["std"],
            "angle_ci95": a["ci95"], "angle_min": a["min"], "angle_max": a["max"],
            "angle_sem_mean": se["mean"], "angle_centre_mean": ac["mean"],
            "angle_centre_std": ac["std"], "angle_centre_ci95": ac["ci95"],
            "angle_centre_min": ac["min"], "angle_centre_max": ac["max"],
            "cohesive_index_mean": ci["mean"],
            "cohesive_index_std": ci["std"], "cohesive_index_ci95": ci["ci95"],
            "regimes": [f"{r} x{c}" for r, c in sorted(seen.items())],
            "regime_by_froude": first.get("regime_by_froude"), "froude": first.get("froude"),
            "bond": bonds["mean"], "D_over_d50": first.get("D_over_d50"),
            "flags": invalid_flags(runs),
            "notes": [f"{k}: {'; '.join(s['notes'])}" for k, s in runs.items() if s.get("notes")]}


def describe_summary(s: dict) -> str:
    """A variant's drum statistics as terminal lines."""
    from .ensemble import mean_pm

    if not s.get("n"):
        return "  no realisation finished"
    fr = s.get("froude")
    head = f"  Fr = {fr:.3g}" if fr is not None else "  Fr = ?"
    if s.get("bond") is not None:
        head += f", Bo = {s['bond']:.3g}"
    lines = [f"{head} ({s.get('regime_by_froude')} by Fr): dynamic angle "
             f"{mean_pm(s['angle_mean'], s['angle_ci95'], 1, '.3g')} deg (mean ± 95 % CI, "
             f"{s['n_valid']} of {s['n']} valid), at the centre of the mean interface "
             f"{mean_pm(s.get('angle_centre_mean'), s.get('angle_centre_ci95'), 1, '.3g')} deg; cohesive index "
             f"{mean_pm(s['cohesive_index_mean'], s['cohesive_index_ci95'], 1, '.3g')}; "
             f"regimes seen: {', '.join(s.get('regimes') or ['-'])}"]
    lines += [f"  invalid {f}" for f in s.get("flags", [])]
    lines += [f"  note {f}" for f in s.get("notes", [])]
    return "\n".join(lines)


__all__ = ["DrumSpec", "DrumSample", "DrumProtocol", "DrumTest", "Drum", "surface_profile", "fit_surface",
           "cohesive_index", "mean_interface", "centre_angle", "regime_by_froude", "observed_regime", "segment_fill",
           "bond_adhesion_work", "bond_number", "validity", "summary_of", "summarise",
           "describe_summary", "SOLID_FRACTION"]


# --------------------------------------------------------------------------- command line
#: the options of `adhesio test drum` whose value may start with "-" (parsed, then refused)
VALUE_OPTIONS = ("--froude", "--fill", "--depth", "--turns", "--warmup", "--d50", "--bond",
                 "--snapshots-per-turn", "--bin-width", "--wall-friction")

RUNTIME = ("The run time grows about linearly with --n and with --turns + --warmup, and as "
           "1/sqrt(--froude) (slower drums take more steps per turn).  Progress, with the stage, "
           "the total and an ETA, goes to stderr.")


def add_parser(sub, formatter, model_choices):
    """The parser of ``adhesio test drum`` in the subparsers ``sub`` of ``adhesio test``."""
    s = sub.add_parser("drum", prog="adhesio test drum", epilog=RUNTIME, formatter_class=formatter,
                       help="rotating drum: dynamic angle of repose, cohesive index, flow regime")
    s.add_argument("--material", default="limestone", help="preset or TOML file")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="material override with units, e.g. E=10MPa (repeatable)")
    s.add_argument("--model", choices=model_choices, default="hertz-mindlin",
                   help="contact law: the Tomas law of the material, or its hertz-mindlin or jkr twin")
    s.add_argument("--mu", type=float, default=None, help="friction coefficient [-] (hertz-mindlin: "
                   "default 0.5; jkr: default the material's mu_i)")
    s.add_argument("--mu-roll", type=float, default=None, help="rolling friction coefficient [-] "
                   "(hertz-mindlin, jkr; default 0)")
    s.add_argument("--adhesion-work", default=None, help="work of adhesion w (e.g. 0.35J/m^2) or "
                   "'auto' (as adhesio test shear)")
    s.add_argument("--bond", type=float, default=None, metavar="BO",
                   help="constant adhesion as a Bond number F_0/(m g) of a pair of median "
                        "particles: sets the work of adhesion (hertz-mindlin, jkr)")
    s.add_argument("--d50", default="2mm", help="median particle diameter with unit (the drum's "
                   "particles are coarse: the material's own d is far too fine to turn a drum in DEM)")
    s.add_argument("--sigma-ln", type=float, default=0.1, help="standard deviation of ln d [-]")
    s.add_argument("--density", default="2500kg/m^3", help="particle density with unit")
    s.add_argument("--n", type=int, default=1000, help="particles (run time grows about linearly with n)")
    s.add_argument("--seed", type=int, default=1, help="seed of the pour (sizes and positions)")
    s.add_argument("--fill", type=float, default=0.4, help="fraction of the drum's volume filled [-]")
    s.add_argument("--depth", type=float, default=4.0, help="drum depth along its axis [d50]")
    s.add_argument("--caps", choices=CAPS, default="frictionless",
                   help="end caps: frictionless (the middle of a long drum) or of the shell's contact")
    from .._cliargs import add_wall_contact_options

    add_wall_contact_options(s, "the drum's walls", "the shell", note="; a cohesive bed needs none")
    s.add_argument("--froude", type=float, default=0.01, help="Froude number omega^2 R / g [-]")
    s.add_argument("--turns", type=float, default=1.0, help="turns measured [-]")
    s.add_argument("--warmup", type=float, default=0.5, help="turns before the measurement [-]")
    s.add_argument("--snapshots-per-turn", type=int, default=40, help="snapshots per turn")
    s.add_argument("--bin-width", type=float, default=1.0, help="surface bins along x [d50]")
    s.add_argument("--threads", type=int, default=None, help="engine threads (default: the engine's choice)")
    s.add_argument("--out", default=None, help="results folder (default: drum_YYYYmmdd_HHMMSS)")
    s.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
    s.add_argument("--no-vtk", action="store_true", help="write no VTK files")
    s.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return s


def _as_option(exc: ParameterError):
    """A refusal of a DrumSpec or DrumProtocol field named by its option and value."""
    from dataclasses import fields

    names = {f.name for c in (DrumSpec, DrumProtocol) for f in fields(c)}
    if exc.name in names:
        return ParameterError("--" + exc.name.replace("_", "-"), exc.value, exc.valid)
    return exc


def run_cli(args, cli) -> int:
    """``adhesio test drum`` (the parsed ``args``); refusals are ParameterErrors naming the option
    (``cli``: the command line's module, :mod:`adhesio.powder.cli`, whose option helpers it uses:
    the command line calls down into this module, never the reverse)."""
    import warnings

    from .models import build_model

    lo, hi = cli.N_RANGE
    if not lo <= args.n <= hi:
        raise ParameterError("--n", args.n, f"an integer in [{lo}, {hi:.0e}] particles".replace("e+0", "e"))
    if args.seed < 0:
        raise ParameterError("--seed", args.seed, "an integer >= 0")
    threads = cli._threads(args)
    rho = cli._density(args.density)
    from ..units import parse_quantity

    d50 = parse_quantity("--d50", args.d50, "m", require_unit=True)
    if not (math.isfinite(d50) and d50 > 0):
        raise ParameterError("--d50", args.d50, "a diameter > 0 with unit, e.g. 2mm")
    if args.bond is not None:
        _number("--bond", args.bond, 0.0, 1e6, lo_open=False)
        if args.adhesion_work is not None:
            raise ParameterError("--bond", args.bond, "not with --adhesion-work (both set the adhesion)")
    try:
        spec = DrumSpec(n=args.n, d50=d50, sigma_ln=args.sigma_ln, rho=rho, seed=args.seed,
                        fill=args.fill, depth=args.depth, caps=args.caps,
                        wall_friction=args.wall_friction, wall_adhesion=args.wall_adhesion)
        proto = DrumProtocol(froude=args.froude, turns=args.turns, warmup=args.warmup,
                             snapshots_per_turn=args.snapshots_per_turn, bin_width=args.bin_width)
    except ParameterError as exc:
        raise _as_option(exc) from None
    from .._cliargs import material_of

    material_of(args.material, args.set)
    law, _, info = build_model(args.material, args.set, args.model, args.mu, args.mu_roll,
                               args.adhesion_work)
    if args.bond is not None:
        w = bond_adhesion_work(law, args.bond, d50, rho) if args.bond > 0 else 0.0
        law, _, info = build_model(args.material, args.set, args.model, args.mu, args.mu_roll, repr(w))
        info["bond"] = args.bond
    info["d50"] = d50
    from .wall import wall_law

    try:        # the wall contact of this law (a law without a friction coefficient or adhesion)
        wall_law(law, spec.wall_friction, spec.wall_adhesion)
    except ParameterError as exc:
        raise _as_option(exc) from None
    out = Path(args.out or f"drum_{time.strftime('%Y%m%d_%H%M%S')}")
    from ..dem import io as dem_io

    dem_io.check_results_folder(out, args.resume)
    cli._OUT = out
    stages = [("fill and settle", 0.0), ("rotation", 1.0)]
    bar = cli.Progress(stages, quiet=args.quiet, what=f"{out.name}: stage")

    def progress(stage, fraction, detail):
        bar.at(0 if stage == "fill" else 1, fraction if stage != "fill" else 0.0, detail)

    from ..dem.operations import DeferredSignals

    with DeferredSignals() as signals, bar:
        test = DrumTest(law, spec, proto, out, threads=threads, label=args.material,
                        progress=progress, vtk=not args.no_vtk, model=info, stop=signals.check)
        res = test.run(resume=args.resume)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        plot_surface(test, out / "surface.png", title=f"{args.material}: Fr = {args.froude:g}")
    cli._print_written(out)
    for line in format_summary(res):
        print(line)
    return 0


def format_summary(res: dict) -> list[str]:
    s = res["stages"].get("rotate", {})
    d = res["drum"]
    return [f"drum D = {d['diameter'] * 1e3:.4g} mm, omega = {d['omega']:.4g} rad/s, "
            f"{s.get('snapshots', 0)} snapshots, fill {s.get('fill', math.nan):.3f}",
            f"dynamic angle of repose {s.get('angle', math.nan):.2f} deg (std over snapshots "
            f"{s.get('angle_std', math.nan):.2f}, standard error {s.get('angle_sem', math.nan):.2f}); "
            f"at the centre of the mean interface {s.get('angle_centre', math.nan):.2f} deg",
            f"cohesive index {s.get('cohesive_index', math.nan):.4g}; particles at the wall move "
            f"at {s.get('wall_speed_ratio', math.nan):.2f} of its speed",
            f"regime: {s.get('regime', '?')} (by Fr: {s.get('regime_by_froude', '?')})"]


def plot_surface(test: "DrumTest", path, title: str = "") -> None:
    """The bed's particles (mid-plane slab) at the last snapshot, the drum, the interface of
    the last snapshot, its fitted line and the mean interface over the snapshots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    d = test.drum
    st = d.sim.state
    sel = np.abs(st.x[:, 1]) <= d.slab()
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    ax.add_collection(PatchCollection([Circle((x, z), r) for (x, _, z), r in
                                       zip(st.x[sel] * 1e3, st.radius[sel] * 1e3)],
                                      facecolor="0.75", edgecolor="0.4", linewidth=0.3))
    ax.add_patch(Circle((0, 0), d.R * 1e3, fill=False, color="k"))
    c, h = d.profile()
    ax.plot(c * 1e3, h * 1e3, "o", ms=3, color="C0", label="interface (last snapshot)")
    if test.profiles:
        P = np.array(test.profiles, float)
        with warnings_ignored():
            ax.plot(test.centres * 1e3, np.nanmean(P, axis=0) * 1e3, "-", color="C2", lw=1,
                    label="mean interface")
    fit = fit_surface(c, h, test.proto.middle, d.D)
    m = _middle(c, h, test.proto.middle)
    if m.any() and math.isfinite(fit["angle"]):
        xs = c[m]
        ax.plot(xs * 1e3, (fit["intercept"] - math.tan(math.radians(fit["angle"])) * xs) * 1e3, "-",
                color="C3", lw=2, label=f"fit: {fit['angle']:.1f} deg")
    s = test.results["stages"].get("rotate", {})
    if s:
        ax.set_title(f"{title}\nangle {s['angle']:.1f} ± {s['angle_std']:.1f} deg, "
                     f"cohesive index {s['cohesive_index']:.3g}, {s['regime']}", fontsize=9)
    ax.set_xlim(-d.R * 1.05e3, d.R * 1.05e3)
    ax.set_ylim(-d.R * 1.05e3, d.R * 1.05e3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


class warnings_ignored:
    """Numpy's warnings of all-NaN columns, ignored."""

    def __enter__(self):
        self._e = np.seterr(all="ignore")
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)
        np.seterr(**self._e)
        return False
