"""The contact model of a simulation: materials, and the law and parameter row of every pair.

A :class:`ContactModel` holds a table of materials (index = ``state.material`` value, and the
``material`` of a wall) and, for every ordered pair, the law's registry id and its packed
parameter row (:meth:`adhesio.dem.laws.base.ContactLaw.pack`).  The compiled contact loop
calls the pair's law through the registry's dispatch; kernels are stateless.

Materials are those of the registered laws (:mod:`adhesio.dem.laws`): :class:`HertzMindlin`,
:class:`Tomas2007`, and every law added to the registry.  A like pair uses its material's law;
an unlike pair of the same law uses the law's mixing rule; any other pair must be given in
``pairs``.  A :class:`Rigid` material is for walls: the pair law of its material with a rigid
wall side.

Contact point (the torque arms a_i, a_j): each side takes the share of the overlap of its
compliance c (:meth:`adhesio.dem.laws.base.ContactLaw.compliance`: (1 - nu^2)/E for the elastic
laws, 1/k1 for luding's springs): a_i = r_i - h c_i/(c_i + c_j).  Between particles of equal
constants that is r - h/2; on a rigid wall r - h; on a deformable wall of the particles' own
material r - h/2 (the large-radius limit of the particle pair).

Interaction ranges: a pair's range is what its law's ``pack`` gives; a law that sizes it for
a largest particle (jkr) is checked against the particles by :meth:`ContactModel.check_ranges`
(the time-step estimate calls it when a Simulation is built).
"""
from __future__ import annotations

import numpy as np

from ...errors import ParameterError
from .. import laws as _laws
from ..laws import HertzMindlin, NoMixingRule, Rigid, Tomas2007
from ..laws.base import RANGE_TOLERANCE
from ..laws.hertz_mindlin import DEFAULT_ADHESION_RANGE

MODEL_NONE = 0


def __getattr__(name: str):
    # read from the law registry when first asked (importing this module builds nothing):
    # NP_TABLE, the width of the parameter table (the longest row of the registered laws);
    # MODEL_NAMES, {id: law name} (0: none)
    if name == "NP_TABLE":
        return max(law.nparam for law in _laws.REGISTRY)
    if name == "MODEL_NAMES":
        return dict(_laws.NAMES)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _NoInteraction:
    """The value of a ``pairs`` entry whose materials never meet (say two walls' materials of
    different laws): no law, no parameters, no range."""

    def __repr__(self):
        return "NO_INTERACTION"


NO_INTERACTION = _NoInteraction()


def engine_material(obj, damping: float = 0.0):
    """The engine material of ``obj``: a material of a registered law, or what a law takes in
    its place (a TomasMaterial: tomas2007), with a powder cell's relaxation ``damping`` where
    the law has one (:meth:`adhesio.dem.laws.base.ContactLaw.from_object`)."""
    for law in _laws.REGISTRY:
        m = law.from_object(obj, damping)
        if m is not None:
            return m
    raise ParameterError("material", type(obj).__name__,
                         "a TomasMaterial or a material of a registered law: "
                         + " | ".join(c.__name__ for c in _laws.material_classes()))


def _template(cls) -> str:
    """``Name(f1=..., f2=...)`` of a material dataclass's required fields."""
    import dataclasses

    req = [f.name for f in dataclasses.fields(cls)
           if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    return f"{cls.__name__}({', '.join(f'{n}=...' for n in req)})"


def _no_mixing_rule(a: int, b: int, materials) -> ParameterError:
    """The error for an unlike pair without a rule, saying how to give one."""
    ma, mb = materials[a], materials[b]
    choices = " or ".join(f"pairs={{({a}, {b}): {_template(law.material)}}}" for law in _laws.REGISTRY)
    hints = []                       # the laws' own advice (tomas2007: give the pair's data)
    for m in (ma, mb):
        h = _laws.law_of(m).no_mixing_hint.format(a=a, b=b)
        if h and h not in hints:
            hints.append(h)
    hint = "".join(f" ({h})" for h in hints)
    return ParameterError(
        f"pairs[({a}, {b})]", None, f"a law for this pair, {choices}",
        f"materials {a} ({getattr(ma, 'name', '')!r}, {type(ma).__name__}) and {b} "
        f"({getattr(mb, 'name', '')!r}, {type(mb).__name__}) have no mixing rule{hint}")


class ContactModel:
    """Materials and pair laws of a simulation.

    Parameters
    ----------
    materials : list of materials of registered laws (HertzMindlin, Tomas2007, ...), or
        :class:`Rigid` (walls only).  Material ``k`` is used by particles and walls with
        ``material == k``.
    pairs : dict {(a, b): material of a registered law, or a tuple of two}, optional
        Explicit laws of pairs (symmetric: (a, b) also sets (b, a)).  One material: that law
        and its data for the pair (with a :class:`Rigid` side, that side rigid); two materials
        (m_a, m_b) of one law: the law's mixing rule of the two.
    """

    def __init__(self, materials, pairs=None):
        materials = list(materials)
        kinds = " | ".join(c.__name__ for c in _laws.material_classes())
        if not materials:
            raise ParameterError("materials", materials, f"a non-empty list of {kinds}")
        for k, m in enumerate(materials):
            try:
                _laws.law_of(m)
            except ParameterError:
                raise ParameterError(f"materials[{k}]", type(m).__name__, kinds + " | Rigid") from None
        self.materials = tuple(materials)
        nm = len(materials)
        self.model_id = np.zeros((nm, nm), np.int32)
        self.params = np.zeros((nm, nm, max(law.nparam for law in _laws.REGISTRY)))
        self.cutoff = np.zeros((nm, nm))
        #: share of the overlap taken by side a of pair (a, b): a_a = r_a - arm[a, b] h
        self.arm = np.full((nm, nm), 0.5)
        given = {}
        for key, law in dict(pairs or {}).items():
            try:
                a, b = (int(key[0]), int(key[1]))
            except (TypeError, ValueError, IndexError):
                raise ParameterError("pairs", key, "keys (a, b) of material indices") from None
            if not (0 <= a < nm and 0 <= b < nm):
                raise ParameterError(f"pairs[{key}]", key, f"material indices in [0, {nm})")
            if law is NO_INTERACTION:
                given[(a, b)] = given[(b, a)] = law
                continue
            sides = law if isinstance(law, tuple) and len(law) == 2 else (law,)
            for m in sides:
                if isinstance(m, Rigid):
                    raise ParameterError(f"pairs[{key}]", "Rigid", "a pair law (Rigid is a wall material)")
                try:
                    _laws.law_of(m)
                except ParameterError:
                    raise ParameterError(f"pairs[{key}]", type(m).__name__, kinds) from None
            if len(sides) == 2 and _laws.law_of(sides[0]) is not _laws.law_of(sides[1]):
                raise ParameterError(f"pairs[{key}]", f"({type(sides[0]).__name__}, "
                                     f"{type(sides[1]).__name__})", "two materials of one law")
            if len(sides) == 2 and (b, a) != (a, b):
                given[(b, a)] = sides[::-1]
                given[(a, b)] = sides
                continue
            given[(a, b)] = given[(b, a)] = law
        for a in range(nm):
            for b in range(nm):
                self._pair(a, b, given.get((a, b)))

    def _pair(self, a, b, law):
        ma, mb = self.materials[a], self.materials[b]
        ra, rb = isinstance(ma, Rigid), isinstance(mb, Rigid)
        if ra and rb:
            return  # two walls never touch
        if law is NO_INTERACTION:
            return
        ea, eb = _unwrap(ma), _unwrap(mb)
        if isinstance(law, tuple):  # two materials of one law: its mixing rule
            L = _laws.law_of(law[0])
            try:            # a pair with a rigid wall material: that side rigid
                row, cut = L.pack(law[1], law[0], True) if ra else L.pack(law[0], law[1], rb)
            except NoMixingRule:
                raise _no_mixing_rule(min(a, b), max(a, b), self.materials) from None
            ca = 0.0 if ra else L.compliance(law[0])
            cb = 0.0 if rb else L.compliance(law[1])
        elif law is not None:
            L = _laws.law_of(law)
            row, cut = L.pack(law, law, ra or rb)
            ca = 0.0 if ra else L.compliance(law)
            cb = 0.0 if rb else L.compliance(law)
        else:
            La, Lb = _laws.law_of(ea), _laws.law_of(eb)
            if La is not Lb:
                raise _no_mixing_rule(min(a, b), max(a, b), self.materials)
            L = La
            try:
                if rb:
                    row, cut = L.pack(ea, eb, True)
                elif ra:
                    row, cut = L.pack(eb, ea, True)
                else:
                    row, cut = L.pack(ea, ea if a == b else eb)
            except NoMixingRule:
                raise _no_mixing_rule(min(a, b), max(a, b), self.materials) from None
            ca = 0.0 if ra else L.compliance(ea)
            cb = 0.0 if rb else L.compliance(eb)
        self.model_id[a, b] = L.id
        self.params[a, b, :len(row)] = row
        self.cutoff[a, b] = cut
        # equal compliances: exactly 1/2 (the particle pair's r - h/2, bit for bit)
        self.arm[a, b] = 0.5 if ca == cb else (1.0 if cb == 0.0 else ca / (ca + cb))

    @property
    def n_materials(self) -> int:
        return len(self.materials)

    def laws(self) -> tuple:
        """The registered laws used by at least one pair, in registry order."""
        ids = set(np.unique(self.model_id).tolist()) - {MODEL_NONE}
        return tuple(_laws.LAWS[k] for k in sorted(ids))

    def law(self, a: int, b: int):
        """The law of pair (a, b) (None: no interaction)."""
        return _laws.LAWS.get(int(self.model_id[a, b]))

    @property
    def nhist(self) -> int:
        """History columns per contact: the widest row of the laws in use."""
        return max([law.nhist() for law in self.laws()] or [3])

    @property
    def samples_energy(self) -> bool:
        """Whether a law in use has its stored energy sampled (not reported per step)."""
        return any(law.stored_energy is not None for law in self.laws())

    @property
    def max_cutoff(self) -> float:
        """Largest interaction range beyond contact over all pairs [m] (Tomas cutoff,
        Hertz-Mindlin adhesion range, ...): the neighbour search reaches this far."""
        return float(self.cutoff.max())

    def check_ranges(self, state, walls=()) -> None:
        """Refuse particles whose contacts need more interaction range than their pair has
        (:meth:`adhesio.dem.laws.base.ContactLaw.range_needed`; jkr sizes its range for a
        largest radius): a ParameterError naming the particle, its radius and the largest
        effective radius R* the pair's range covers.  The largest R* of a pair is that of the
        two largest particles of its materials, or of the largest particle at a wall."""
        radius = np.asarray(state.radius)
        mats = np.asarray(state.material)
        big = {}
        for a in np.unique(mats).tolist():
            rows = np.flatnonzero(mats == a)
            k = int(rows[np.argmax(radius[rows])])
            big[int(a)] = (k, float(radius[k]))
        pairs = []
        ms = sorted(big)
        for ia, a in enumerate(ms):
            for b in ms[ia:]:
                (ka, ra), (kb, rb) = big[a], big[b]
                pairs.append((a, b, ra * rb / (ra + rb), ka if ra >= rb else kb))  # no wall
        for w in walls:
            for a in ms:
                pairs.append((a, int(w.material), big[a][1], big[a][0], w))
        for a, b, reff, k, *wall in pairs:
            law = self.law(a, b)
            if law is None:
                continue
            row = self.params[a, b, :law.nparam]
            need, have = law.range_needed(row, reff), float(self.cutoff[a, b])
            if need <= have * (1.0 + RANGE_TOLERANCE):
                continue
            lo, hi = 0.0, reff               # the largest R* the range covers: bisection
            for _ in range(100):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if law.range_needed(row, mid) <= have else (lo, mid)
            other = f"particles of material {b}"
            if wall:
                other = (f"wall {wall[0].name!r}" if wall[0].name else "a wall") + f" (material {b})"
            raise ParameterError(
                f"particle {int(state.id[k])} radius", float(radius[k]),
                f"contacts with R* <= {lo:.4g} m for pair ({a}, {b}) ({law.name})",
                f"its contacts with {other} (R* = {reff:.4g} m) need an interaction range of "
                f"{need:.4g} m, the pair's is {have:.4g} m; {law.range_hint}".rstrip("; "))

    def is_rigid(self, k: int) -> bool:
        """Whether material ``k`` is a :class:`Rigid` (wall) material."""
        return isinstance(self.materials[k], Rigid)

    def names(self) -> dict:
        """{(a, b): model name} of all pairs."""
        nm = self.n_materials
        return {(a, b): _laws.NAMES[int(self.model_id[a, b])] for a in range(nm) for b in range(nm)}


def _unwrap(m):
    return m.material if isinstance(m, Rigid) else m


__all__ = ["ContactModel", "HertzMindlin", "Tomas2007", "Rigid", "MODEL_NONE", "MODEL_NAMES",
           "DEFAULT_ADHESION_RANGE", "NP_TABLE", "NO_INTERACTION", "engine_material"]
