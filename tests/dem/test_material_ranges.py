"""One declaration of each material field's range: the law's scenario keys (SpecKey).

The material dataclasses of hertz-mindlin, jkr and luding validate their fields through their
law's keys (base.check_fields), so a value just outside a key's range is refused by the
material, naming the field with the key's text, and one just inside is taken."""
import dataclasses
import math

import pytest

from adhesio.dem import laws
from adhesio.dem.laws import base
from adhesio.dem.laws.hertz_mindlin import HertzMindlin, HertzMindlinLaw
from adhesio.dem.laws.jkr import JKR, JKRLaw
from adhesio.dem.laws.luding import Luding, LudingLaw
from adhesio.dem.laws.tomas2007 import Tomas2007, Tomas2007Law
from adhesio.errors import ParameterError
from adhesio.material import preset

#: a valid material of each law, every optional field given (so that each is checked): the
#: law's own declaration (ContactLaw.example)
VALID = {law: law.example for law in laws.REGISTRY if law.example is not None}
#: the fields a value just inside a key's range needs changed with it (the dependent ranges
#: the materials check in their own code)
COMPANIONS = {
    (LudingLaw, "k2_max"): lambda v: {"k1": v},              # k2_max >= k1
    (JKRLaw, "rolling_stiffness"): lambda v: {"rolling_friction": 0.0} if v == 0 else {},
}
LAWS = tuple(VALID)


def _ranged(law):
    return [k for k in law.spec_keys if k.kind == "quantity" and (k.lo is not None or k.hi is not None)]


def _edges(key):
    """(values just outside, values just inside) the key's range."""
    out, ins = [], []
    if key.lo is not None:
        out.append(key.lo if key.lo_open else math.nextafter(key.lo, -math.inf))
        ins.append(math.nextafter(key.lo, math.inf) if key.lo_open else key.lo)
    if key.hi is not None:
        out.append(math.nextafter(key.hi, math.inf))
        ins.append(key.hi)
    return out, ins


CASES = [(law, key) for law in LAWS for key in _ranged(law)]


def test_every_law_with_a_material_of_its_keys_declares_an_example():
    """No law is silently left out: a law whose material's fields are its keys (validated by
    base.check_fields) declares a valid example to test them from."""
    for law in laws.REGISTRY:
        if not dataclasses.is_dataclass(law.material):
            continue
        fields = {f.name for f in dataclasses.fields(law.material)} - {"name"}
        if fields and fields <= {k.name for k in law.spec_keys}:
            assert law in VALID, law.name
    assert set(VALID) >= {laws.by_name(n) for n in ("hertz-mindlin", "jkr", "luding")}


def test_every_ranged_field_has_a_key_and_every_key_a_field():
    for law in LAWS:
        fields = {f.name for f in dataclasses.fields(law.material)} - {"name"}
        keys = {k.name for k in _ranged(law)}
        assert fields == keys, (law.name, fields ^ keys)
        assert all(k.valid for k in _ranged(law)), law.name
        law.material(**VALID[law])                # the reference material is valid


@pytest.mark.parametrize("law, key", CASES, ids=[f"{law.name}.{key.name}" for law, key in CASES])
def test_a_value_just_outside_a_key_is_refused_by_the_material_just_inside_taken(law, key):
    out, ins = _edges(key)
    assert out and ins
    for v in out:
        with pytest.raises(ParameterError) as exc:
            law.material(**dict(VALID[law], **{key.name: v}))
        assert exc.value.name == key.name and exc.value.value == v
        if (law, key.name) == (LudingLaw, "k2_max"):       # its range depends on k1
            assert exc.value.valid == "[k1, inf) N/m, k1 = 1000.0"
        else:
            assert exc.value.valid == key.valid
            assert str(exc.value) == f"parameter {key.name} = {float(v)!r} is invalid: valid range is {key.valid}"
    for v in ins:
        extra = COMPANIONS.get((law, key.name), lambda v: {})(v)
        m = law.material(**dict(VALID[law], **extra, **{key.name: v}))
        assert getattr(m, key.name) == v


@pytest.mark.parametrize("law", LAWS, ids=[law.name for law in LAWS])
def test_non_numbers_are_refused_naming_the_field(law):
    for key in _ranged(law):
        for bad in ("x", math.nan, math.inf, True):
            with pytest.raises(ParameterError) as exc:
                law.material(**dict(VALID[law], **{key.name: bad}))
            assert exc.value.name == key.name


def test_optional_fields_may_be_absent_required_ones_not():
    HertzMindlin(E=1e9, nu=0.3, mu=0.5, adhesion_range=None)
    Luding(k1=1e3, k2_max=2e3, kc=0.0, phi_f=0.1, mu=0.3, kt=None, E=None)
    JKR(E=1e9, nu=0.3, mu=0.5, max_radius=None)
    with pytest.raises(ParameterError, match="parameter E = None"):
        HertzMindlin(E=None, nu=0.3, mu=0.5)
    with pytest.raises(ParameterError, match="parameter nu = None"):
        Luding(k1=1e3, k2_max=2e3, kc=0.0, phi_f=0.1, mu=0.3, nu=None)
    with pytest.raises(ParameterError, match="max_radius"):       # required with adhesion
        JKR(E=1e9, nu=0.3, mu=0.5, adhesion_work=0.1)


def test_a_material_field_without_a_key_is_a_declaration_error():
    @dataclasses.dataclass(frozen=True)
    class Odd:
        a: float
        b: float
        name: str = "odd"

    keys = (base.SpecKey("a", lo=0.0, valid="[0, inf)"),)
    with pytest.raises(TypeError, match=r"fields without a key \['b'\]"):
        base.check_fields(Odd(1.0, 2.0), keys)
    base.check_fields(Odd(1.0, 2.0), keys, own=("name", "b"))
    with pytest.raises(ParameterError, match="parameter a = -1.0"):
        base.check_fields(Odd(-1.0, 2.0), keys, own=("name", "b"))
    with pytest.raises(TypeError, match=r"keys without a field \['c'\]"):
        base.check_fields(Odd(1.0, 2.0), keys + (base.SpecKey("c", lo=0.0),), own=("name", "b"))


def test_tomas2007_damping_takes_the_range_of_the_scenario_key():
    key = Tomas2007Law.spec_key("damping")
    lime = preset("limestone")
    for f in ("damping_normal", "damping_tangential"):
        Tomas2007(lime, **{f: key.hi})
        Tomas2007(lime, **{f: key.lo})
        for v in (math.nextafter(key.hi, 2.0), math.nextafter(key.lo, -1.0)):
            with pytest.raises(ParameterError) as exc:
                Tomas2007(lime, **{f: v})
            assert exc.value.name == f and exc.value.valid == key.valid == "[0, 1]"
    with pytest.raises(ParameterError, match="parameter cutoff = -1.0 is invalid: valid range is "
                                             r"\[0, inf\) m"):
        Tomas2007(lime, cutoff=-1.0)
