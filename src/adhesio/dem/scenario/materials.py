"""``[materials.NAME]`` sections: each in the keys of its law, and the engine materials
of every pair's law (the mixing rule or the pair's own law)."""
from __future__ import annotations

from ...errors import ParameterError
from .. import laws as _laws
from ..laws.base import NoMixingRule
from .spec import DEFAULT_LAW, MaterialSpec, _model_of
from .spec import models as _models
from .values import DENSITY, _check_keys, _positive, _str, _table, quantity


def _law_keys():
    """{law name: {key: SpecKey}} of the laws with a scenario form."""
    return {law.name: {k.name: k for k in law.spec_keys} for law in _laws.REGISTRY if law.in_scenarios}


def _material(name, t) -> MaterialSpec:
    """Parse a ``[materials.NAME]`` section with the keys of its law: units, kinds, defaults and
    the keys' own ranges (the law's material is made, and checks its fields, once the
    particles it meets are known: :func:`_engine_material`)."""
    where = f"materials.{name}"
    t = _table(where, t)
    lname = _str(f"{where}.law", t.get("law", DEFAULT_LAW), _models())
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
        takes = [n for n in _models() if _laws.by_name(n).accepts(spec)]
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
    return {m if isinstance(m, str) and m in _models() else DEFAULT_LAW for m in models}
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
            both = [x for x in _models() if all(_laws.by_name(x).accepts(materials[q]) for q in (pmat, n))]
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
            alt = [x for x in _models() if x != m and all(_laws.by_name(x).accepts(materials[q])
                                                          for q in (pmat, n))]
            raise ParameterError(f"walls[{k}].material", n,
                                 f"the particles' material {pmat!r}, or a [[contacts.pair]] "
                                 f"materials = [{pmat!r}, {n!r}] with model = "
                                 + (" | ".join(f'"{x}"' for x in alt) or "a law with a mixing rule"),
                                 f"{m} between unlike materials has no mixing rule") from None
        except ParameterError as exc:
            raise ParameterError(f"walls[{k}].material", n, exc.valid, str(exc)) from None
    return engine, own
