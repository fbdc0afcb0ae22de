"""Two-body case files, one per registered contact law (LAMMPS unittest/granular style).

Each file ``tests/dem/cases/<case>.toml`` holds the two materials, the two spheres and a scripted
sequence of stages driving ONE contact through the ENGINE with prescribed kinematics (a
:class:`~adhesio.dem.Simulation` of two particles whose positions, velocities and spins are set by
hand before every ``sim.compute_forces(dt)``; forces read with ``sim.contact_arrays()``): approach,
load, shear, slide past Coulomb, roll, twist, unload, pull-off and separation.  For each stage the
file holds the reference values at its end (F_N, |F_T|, |M_R|, M_to, the law's named history
fields, the energy ledger terms), compared at rel 1e-10, and the closed-form checks that apply
there (Hertz force with damping, the HM adhesive tail, Mindlin's spring, Coulomb's limit, JKR's
curve, pull-off and break, Luding's branches, Tomas' Eqs. 1, 3, 7, 12-13, 15, 16, 25, 28, 37, 46,
the rolling and twisting limits) with their own tolerance.  Every case is a closed loop
(apart -> contact -> apart): over every stage the work done on the contact, integrated here from
the forces the engine applied, equals the change of the dissipation plus the stored energy the
engine books, and the dissipation is >= 0.

Kinematics: i sits at the origin at rest; j lies along the case's unit normal n at the distance
r_i + r_j - overlap.  A stage moves the overlap linearly to its end value in ``steps`` steps
(v_j = the displacement / dt), shears j's contact point by ``shear`` (the tangential velocity
shear / (steps dt), components along the in-plane unit vectors t1, t2), rolls by ``roll`` (the
in-plane relative rotation omega_j - omega_i, spins set so that the contact point does not slip:
a_i omega_i + a_j omega_j = 0 in the plane) and twists by ``twist`` (omega_j - omega_i along n).
The normal never turns: the tangential displacement is the integral of the tangential velocity.

Regenerate the reference values after a deliberate physics change (review the diff):

    python -m tests.dem.test_two_body --generate [CASE ...]

which rewrites the block after the ``# ---- reference values`` line of each case file (the
LAMMPS ``-g`` idea); the materials, kinematics and checks above it are the file's author's.
"""
from __future__ import annotations

import argparse
import copy
import functools
import math
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

CASE_DIR = Path(__file__).resolve().parent / "cases"
MARKER = "# ---- reference values"
#: relative tolerance of the regression values (and, times each quantity's scale over the
#: case, the absolute one: a value that is zero to rounding compares against that scale)
REL = 1e-10
FORCE_KEYS = ("F_N", "F_T", "F_N_min", "F_T_vec")
MOMENT_KEYS = ("M_R", "M_to", "M_R_vec")
ENERGY_KEYS = ("W_in", "elastic", "dissipated", "dissipated_damping", "dissipated_friction",
               "dissipated_rolling", "dissipated_twisting", "dissipated_plasticity",
               "contact_work_normal", "contact_work_tangential", "contact_work_rolling",
               "contact_work_twisting")


def case_paths() -> list[Path]:
    """The case files: those of CASE_DIR and those of laws brought by :func:`register_checks`."""
    return sorted(CASE_DIR.glob("*.toml")) + [p for ps in _EXTRA_CASES.values() for p in ps]


def load_case(path: Path) -> dict:
    with open(path, "rb") as f:
        case = tomllib.load(f)
    case["_path"] = Path(path)
    return case


# ------------------------------------------------------------------------------------ building
def _material(spec: dict):
    from adhesio.dem import laws
    from adhesio.material import preset

    spec = dict(spec)
    law = laws.by_name(spec.pop("law"))
    if law.name == "tomas2007":
        pair = spec.pop("pair")
        name = pair.pop("preset")
        return law.material(preset(name, **pair), **spec)
    return law.material(**spec)


def build(case: dict):
    """(simulation, materials, unit normal, in-plane unit vectors t1 t2) of a case."""
    from adhesio.dem import ContactModel, ParticleState, Simulation

    mats = [_material(m) for m in case["material"]]
    sph = case["sphere"]
    n = np.asarray(case["kinematics"]["normal"], float)
    n /= np.linalg.norm(n)
    # t1: the in-plane direction closest to the axis least aligned with n; t2 = n x t1
    e = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = e - (e @ n) * n
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    r = np.array([s["radius"] for s in sph])
    h0 = case["kinematics"]["initial_overlap"]
    x = np.array([[0.0, 0.0, 0.0], (r[0] + r[1] - h0) * n])
    st = ParticleState.spheres(x, r, [s["density"] for s in sph],
                               material=[s["material"] for s in sph])
    sim = Simulation(st, ContactModel(mats), dt=case["kinematics"]["dt"], gravity=(0, 0, 0),
                     sort_every=0, energy_every=0, force=True, threads=1)
    return sim, mats, n, t1, t2


def _pair_values(sim) -> dict:
    """F_N, F_T, M_R, M_to and the history of the one particle-particle row (zeros if none)."""
    ca = sim.contact_arrays()
    if len(ca["i"]) == 0:
        return {"live": False, "F_N": 0.0, "F_T_vec": np.zeros(3), "M_R_vec": np.zeros(3),
                "M_to": 0.0, "state": 0, "history": {}}
    assert len(ca["i"]) == 1 and len(ca["wall_i"]) == 0
    hist = {}
    for key, v in ca["history"].items():
        if np.all(np.isnan(v[0])):
            continue  # another law's field
        name = key.split(".", 1)[1]
        hist[name] = v[0].tolist() if np.ndim(v[0]) else float(v[0])
    return {"live": True, "F_N": float(ca["force_normal"][0]),
            "F_T_vec": ca["force_tangential"][0].copy(), "M_R_vec": ca["moment_rolling"][0].copy(),
            "M_to": float(ca["moment_twisting"][0]), "state": int(ca["branch"][0]), "history": hist}


def _ledger(sim) -> dict:
    """The engine's energy ledger now: one sample of ``sim.energy``."""
    sim.sample_energy()
    e = {k: float(v[-1]) for k, v in sim.energy.items()
         if k in ENERGY_KEYS or k.startswith(("elastic", "dissipated", "contact_work"))}
    e["dissipated"] = (e["dissipated_damping"] + e["dissipated_friction"] + e["dissipated_rolling"]
                       + e["dissipated_twisting"] + e["dissipated_plasticity"])
    return e


def run_case(case: dict) -> dict:
    """Drive the case's contact through its stages.  Returns {"stages": [values at each stage's
    end], "sim", "materials", "normal", "t1", "t2"} (SI).  On one thread: ``compute_forces``
    runs the engine's parallel passes, whose thread wake-up would cost ~100 times the two-body
    pass itself."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _drive(case)
    finally:
        numba.set_num_threads(old)


def _drive(case: dict) -> dict:
    sim, mats, n, t1, t2 = build(case)
    st = sim.state
    kin = case["kinematics"]
    dt = float(kin["dt"])
    r = st.radius.copy()
    mi, mj = int(st.material[0]), int(st.material[1])
    arm_i, arm_j = sim.model.arm[mi, mj], sim.model.arm[mj, mi]
    h = float(kin["initial_overlap"])
    sim.compute_forces(dt)  # the initial state (the pair at rest)
    prev = _pair_values(sim)
    w_in = w_abs = 0.0
    stages = []
    for stage in case["stage"]:
        steps = int(stage["steps"])
        h_end = float(stage.get("overlap", h))
        shear = np.asarray(stage.get("shear", (0.0, 0.0)), float)
        roll = np.asarray(stage.get("roll", (0.0, 0.0)), float)
        twist = float(stage.get("twist", 0.0))
        vt = (shear[0] * t1 + shear[1] * t2) / (steps * dt)
        wr = (roll[0] * t1 + roll[1] * t2) / (steps * dt)
        wn = twist / (steps * dt)
        h_start = h
        fmin = math.inf
        for s in range(1, steps + 1):
            h_new = h_start + (h_end - h_start) * s / steps
            x_new = (r[0] + r[1] - h_new) * n
            st.v[0] = 0.0
            st.v[1] = -(h_new - h) / dt * n + vt
            st.x[1] = x_new
            ai, aj = r[0] - arm_i * h_new, r[1] - arm_j * h_new
            st.omega[0] = -aj / (ai + aj) * wr - 0.5 * wn * n
            st.omega[1] = ai / (ai + aj) * wr + 0.5 * wn * n
            sim.compute_forces(dt)
            cur = _pair_values(sim)
            # the work done on the contact over the step: the trapezoid of the applied forces;
            # none on the step a row starts to interact (the engine's convention: a fresh row
            # has no force before it, the force it gets acts from the next step on)
            dw = 0.0 if not prev["live"] else (0.5 * (prev["F_N"] + cur["F_N"]) * (h_new - h)
                     + 0.5 * (prev["F_T_vec"] + cur["F_T_vec"]) @ (vt * dt)
                     + 0.5 * (prev["M_R_vec"] + cur["M_R_vec"]) @ (wr * dt)
                     + 0.5 * (prev["M_to"] + cur["M_to"]) * wn * dt)
            w_in += dw
            w_abs += abs(dw)
            h = h_new
            prev = cur
            fmin = min(fmin, cur["F_N"])
        out = {"name": stage["name"], "overlap": h, "live": cur["live"], "state": cur["state"],
               "F_N": cur["F_N"], "F_N_min": fmin, "F_T": float(np.linalg.norm(cur["F_T_vec"])),
               "F_T_vec": cur["F_T_vec"].tolist(), "M_R": float(np.linalg.norm(cur["M_R_vec"])),
               "M_R_vec": cur["M_R_vec"].tolist(), "M_to": cur["M_to"], "W_in": w_in, "W_abs": w_abs,
               "history": cur["history"]}
        out.update(_ledger(sim))
        stages.append(out)
    return {"stages": stages, "sim": sim, "materials": mats, "normal": n, "t1": t1, "t2": t2}


@functools.lru_cache(maxsize=None)
def _run_path(path: str) -> dict:
    return run_case(load_case(Path(path)))


# ------------------------------------------------------------------------------------ references
def reference_of(stage_result: dict) -> dict:
    """What a case file stores for one stage end."""
    keys = ("live", "state", "F_N", "F_T", "M_R", "M_to", "F_N_min", "F_T_vec", "M_R_vec") + ENERGY_KEYS
    ref = {k: stage_result[k] for k in keys}
    ref["history"] = dict(stage_result["history"])
    return ref


def _scales(refs: list[dict]) -> dict:
    """Scale of each quantity over the case: the absolute part of its tolerance."""
    def mag(v):
        return float(np.max(np.abs(v))) if np.size(v) else 0.0

    sc = {}
    for group in (FORCE_KEYS, MOMENT_KEYS, ENERGY_KEYS):
        s = max(mag(r[k]) for r in refs for k in group)
        for k in group:
            sc[k] = s
    for r in refs:
        for name, v in r["history"].items():
            sc["history." + name] = max(sc.get("history." + name, 0.0), mag(v))
    return sc


#: history fields whose bookkeeping follows round-off: of these only the leading columns are
#: compared with the references, the rest (a Masing window's depth, axis and reversal stack)
#: is checked by the closed forms of each stage and shows in the forces and moments, which are
#: compared.  A tangential displacement of round-off size (1e-15 of the limit, in a stage of
#: pure normal loading) has a direction, and the window stores it as its axis: its sign is the
#: rounding's, another on another CPU; and at the sliding limit s = 1 a step of round-off
#: size back from the limit is a reversal on one CPU and none on another.
CONTINUOUS_COLUMNS = {"tomas2007": {"tangential": 2, "rolling": 2, "twisting": 2}}   # s, chi


def compare(results: list[dict], refs: list[dict], rel: float = REL,
            continuous: dict | None = None) -> list[str]:
    """Mismatches between a run's stage ends and the case file's reference values (empty: all
    agree to ``rel`` of the value plus ``rel`` of the quantity's scale over the case).
    ``continuous``: {history field: the number of its leading columns compared}
    (:data:`CONTINUOUS_COLUMNS`); the other fields are compared whole."""
    continuous = continuous or {}
    bad = []
    if len(results) != len(refs):
        return [f"{len(results)} stages run, {len(refs)} in the references"]
    sc = _scales(refs)
    for res, ref in zip(results, refs):
        name = res.get("name", res.get("stage"))
        for k in ("live", "state"):
            if res[k] != ref[k]:
                bad.append(f"{name}.{k}: {res[k]!r} != reference {ref[k]!r}")
        items = [(k, res[k], ref[k], sc[k]) for k in FORCE_KEYS + MOMENT_KEYS + ENERGY_KEYS]
        if set(res["history"]) != set(ref["history"]):
            bad.append(f"{name}.history fields {sorted(res['history'])} != {sorted(ref['history'])}")
        else:
            items += [("history." + f, np.asarray(res["history"][f], float).ravel()[:continuous.get(f)],
                       np.asarray(ref["history"][f], float).ravel()[:continuous.get(f)],
                       sc["history." + f]) for f in ref["history"]]
        for k, got, want, s in items:
            got, want = np.asarray(got, float), np.asarray(want, float)
            if got.shape != want.shape or not np.all(np.abs(got - want) <= rel * (np.abs(want) + s)):
                bad.append(f"{name}.{k}: {got.tolist()} != reference {want.tolist()}")
    return bad


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def reference_block(results: list[dict]) -> str:
    lines = [MARKER + " (written by `python -m tests.dem.test_two_body --generate`; "
             "do not edit by hand)", ""]
    for res in results:
        ref = reference_of(res)
        lines.append("[[reference]]")
        lines.append(f"stage = {_toml_value_str(res['name'])}")
        for k, v in ref.items():
            if k != "history":
                lines.append(f"{k} = {_toml_value(v)}")
        lines.append("[reference.history]")
        for k, v in ref["history"].items():
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def generate(path: Path) -> None:
    """Rewrite the reference block of one case file from a run of the engine."""
    text = path.read_text()
    head = text.split(MARKER, 1)[0].rstrip() + "\n\n"
    results = run_case(load_case(path))["stages"]
    new = head + reference_block(results)
    check = tomllib.loads(new)  # the file must read back to what was written
    assert compare(results, check["reference"], rel=0.0) == [], path
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text(new)
    tmp.replace(path)


# ------------------------------------------------------------------------------------ closed forms
def _hm_pair(case, res):
    """(E_eff, G_eff, R*, m*, material a, material b) of the HM/JKR pair of a case, from the
    two materials by the Hertz/Mindlin combination (independent of the law's packing)."""
    a, b = res["materials"]
    E = 1.0 / ((1 - a.nu ** 2) / a.E + (1 - b.nu ** 2) / b.E)
    G = 1.0 / ((2 - a.nu) / a.G + (2 - b.nu) / b.G)
    sim = res["sim"]
    r, m = sim.state.radius, sim.state.mass
    return E, G, r[0] * r[1] / (r[0] + r[1]), m[0] * m[1] / (m[0] + m[1]), a, b


def _overlap(s):
    """The overlap the engine computed from the positions (history), else the stage's."""
    return s["history"].get("overlap", s["overlap"])


def _beta(e):
    return 0.0 if e >= 1.0 else -math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2)


def _speed(case, k):
    """The approach speed of stage k's steps (> 0 closing)."""
    h = case["kinematics"]["initial_overlap"]
    for st in case["stage"][:k]:
        h = st.get("overlap", h)
    st = case["stage"][k]
    return (st.get("overlap", h) - h) / (st["steps"] * case["kinematics"]["dt"])


def _shear_since_contact(case, res, k):
    """The tangential displacement of the spring at stage k's end (in-plane t1, t2
    components): the prescribed shear summed since the pair last was apart (no sliding)."""
    s = np.zeros(2)
    for j, st in enumerate(case["stage"][:k + 1]):
        s += np.asarray(st.get("shear", (0.0, 0.0)), float)
        if not res["stages"][j]["live"] or res["stages"][j]["state"] == 0:
            s[:] = 0.0
    return s


def check_mindlin(case, res, k, p):
    """Mindlin no-slip spring (HM, JKR): F_T = 8 G_eff a s + eta_t v_t, a = sqrt(R* d) (HM)
    or the JKR radius, eta_t = eta_n sqrt(4 G_eff/E_eff) (LIGGGHTS); F_T along s."""
    E, G, R, m, a, b = _hm_pair(case, res)
    s = res["stages"][k]
    rad = s["history"].get("contact_radius", math.sqrt(R * _overlap(s)))
    sv = _shear_since_contact(case, res, k)
    e = 0.5 * (a.restitution + b.restitution)
    eta_t = 2.0 * math.sqrt(5.0 / 6.0) * _beta(e) * math.sqrt(2.0 * E * rad * m) * math.sqrt(4 * G / E)
    st = case["stage"][k]
    vt = np.asarray(st.get("shear", (0.0, 0.0)), float) / (st["steps"] * case["kinematics"]["dt"])
    want = (8 * G * rad * (sv[0] * res["t1"] + sv[1] * res["t2"])
            + eta_t * (vt[0] * res["t1"] + vt[1] * res["t2"]))
    return np.asarray(s["F_T_vec"]), want


def check_coulomb(case, res, k, p):
    """Coulomb's limit on the total tangential force: |F_T| = mu F_load (the law's load, its
    module's ``friction_load``; or the law's own closed form, its ``coulomb``)."""
    mod = law_checks(case)
    if hasattr(mod, "coulomb"):
        return mod.coulomb(case, res, k)
    a, b = res["materials"]
    mu = 0.5 * (a.mu + b.mu)
    return res["stages"][k]["F_T"], mu * mod.friction_load(case, res, k)


def check_rolling_limit(case, res, k, p):
    """Rolling limit: |M_R| = mu_r R* F_load (HM: constant directional torque; JKR: sds), or
    the law's own closed form (its module's ``rolling_limit``: Luding, Tomas Eq. 37)."""
    mod = law_checks(case)
    if hasattr(mod, "rolling_limit"):
        return mod.rolling_limit(case, res, k)
    E, G, R, m, a, b = _hm_pair(case, res)
    mur = 0.5 * (a.rolling_friction + b.rolling_friction)
    return res["stages"][k]["M_R"], mur * R * mod.friction_load(case, res, k)


def check_twisting_limit(case, res, k, p):
    """Twisting limit: |M_to| = mu_w (2/3) a F_load (Marshall, a the contact radius), or the
    law's own closed form (its module's ``twisting_limit``: Luding, Tomas Eq. 46)."""
    mod = law_checks(case)
    s = res["stages"][k]
    if hasattr(mod, "twisting_limit"):
        return mod.twisting_limit(case, res, k)
    E, G, R, m, a, b = _hm_pair(case, res)
    muw = 0.5 * (a.twisting_friction + b.twisting_friction)
    return abs(s["M_to"]), muw * 2.0 / 3.0 * s["history"]["contact_radius"] * mod.friction_load(case, res, k)


def check_zero(case, res, k, p):
    """The named quantity is zero (apart, or a DOF the law does not resist)."""
    return res["stages"][k][p["quantity"]], 0.0


#: the folder of the per-law check modules: ``<law name as an identifier>.py`` for each law
LAW_CHECK_DIR = Path(__file__).resolve().parent / "two_body_laws"
#: {law name: its check module}: the modules of LAW_CHECK_DIR and those of :func:`register_checks`
_LAW_CHECKS: dict = {}
#: {law name: [case files]} of laws registered with their own cases (:func:`register_checks`)
_EXTRA_CASES: dict = {}


def _load_checks(path: Path):
    """Run a law's check module with ``tb`` set to this module (its shared helpers)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"two_body_laws.{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    mod.tb = sys.modules[__name__]
    sys.modules[spec.name] = mod        # (a dataclass of the module looks itself up there)
    spec.loader.exec_module(mod)
    return mod


def register_checks(path, cases=()) -> None:
    """Add the check module ``path`` (a file declaring ``LAW`` and its checks, as those of
    LAW_CHECK_DIR) and the law's case files ``cases``: how a law of another package, or one
    registered by a test, brings its two-body checks."""
    mod = _load_checks(Path(path))
    _LAW_CHECKS[mod.LAW] = mod
    _EXTRA_CASES[mod.LAW] = [Path(c) for c in cases]
    checks.cache_clear()


def law_modules() -> dict:
    """{law name: check module}: one per file of LAW_CHECK_DIR, and the registered ones."""
    if not any(m.__file__.startswith(str(LAW_CHECK_DIR)) for m in _LAW_CHECKS.values()):
        for path in sorted(LAW_CHECK_DIR.glob("*.py")):
            mod = _load_checks(path)
            _LAW_CHECKS.setdefault(mod.LAW, mod)
    return _LAW_CHECKS


def law_checks(case: dict):
    """The check module of a case's law (KeyError naming the law and the folder if none)."""
    law = case["material"][0]["law"]
    try:
        return law_modules()[law]
    except KeyError:
        raise KeyError(f"no two-body checks for the law {law!r}: add {LAW_CHECK_DIR.name}/"
                       f"<name>.py (LAW = {law!r}) or register_checks()") from None


@functools.lru_cache(maxsize=None)
def checks() -> dict:
    """{kind: check} of the shared checks here and of every law's module (a kind is named by
    one module only)."""
    out = {f.__name__[len("check_"):]: f for f in list(globals().values())
           if callable(f) and getattr(f, "__name__", "").startswith("check_")}
    for mod in law_modules().values():
        for name, f in vars(mod).items():
            if name.startswith("check_") and callable(f) and getattr(f, "__module__", None) == mod.__name__:
                kind = name[len("check_"):]
                if kind in out and out[kind] is not f:
                    raise TypeError(f"two-body check {kind!r} declared twice ({mod.LAW})")
                out[kind] = f
    return out


def case_checks():
    out = []
    for path in case_paths():
        case = load_case(path)
        for k, st in enumerate(case["stage"]):
            for c in st.get("check", ()):
                marks = [pytest.mark.xfail(reason=c["xfail"], strict=True)] if "xfail" in c else []
                out.append(pytest.param(str(path), k, c, marks=marks,
                                        id=f"{path.stem}-{st['name']}-{c['kind']}-{c.get('quantity', '')}".rstrip("-")))
    return out


# ------------------------------------------------------------------------------------ tests
def test_every_registered_law_has_a_case_file():
    from adhesio.dem import laws

    laws_of_cases = {load_case(p)["material"][0]["law"] for p in case_paths()}
    assert set(laws.names()) <= laws_of_cases
    # and its checks: a module declaring the law's closed forms and what the shared friction
    # checks need (its friction load, or its own limits)
    mods = law_modules()
    assert set(laws.names()) <= set(mods), set(laws.names()) - set(mods)
    for name in laws.names():
        mod = mods[name]
        assert hasattr(mod, "friction_load") or all(
            hasattr(mod, f) for f in ("coulomb", "rolling_limit", "twisting_limit")), name
    for p in case_paths():
        case = load_case(p)
        assert case.get("reference"), f"{p.name}: no reference values (run --generate)"
        assert [r["stage"] for r in case["reference"]] == [s["name"] for s in case["stage"]], p.name
        kinds = {c["kind"] for s in case["stage"] for c in s.get("check", ())}
        assert kinds <= set(checks()), f"{p.name}: unknown checks {kinds - set(checks())}"
        # every case drives the contact through all the motions and back apart
        names = " ".join(s["name"] for s in case["stage"])
        for motion in ("approach", "load", "unload", "slide", "roll", "twist", "pull-off", "separat"):
            assert motion in names, f"{p.name}: no {motion} stage"
        assert not case["reference"][-1]["live"] or case["reference"][-1]["state"] == 0


def test_reference_comparison_can_fail():
    """compare() flags a change of a force or of a Masing window's s, not one of its axis."""
    import copy

    case = load_case(next(p for p in case_paths() if p.stem == "tomas2007"))
    refs = case["reference"]
    cont = CONTINUOUS_COLUMNS["tomas2007"]
    k = next(i for i, r in enumerate(refs) if abs(r["history"]["tangential"][0]) > 0.1)
    assert compare(copy.deepcopy(refs), refs, continuous=cont) == []
    for key, col, flagged in (("F_T_vec", 0, True), ("tangential", 0, True), ("tangential", 3, False)):
        res = copy.deepcopy(refs)
        v = res[k]["history"][key] if key == "tangential" else res[k][key]
        v[col] = v[col] * (1 + 1e-6) + 1e-6
        assert bool(compare(res, refs, continuous=cont)) == flagged, (key, col)


@pytest.mark.numerics
@pytest.mark.parametrize("path", [str(p) for p in case_paths()], ids=[p.stem for p in case_paths()])
def test_reference_values(path):
    res = _run_path(path)
    case = load_case(Path(path))
    bad = compare(res["stages"], case["reference"],
                  continuous=CONTINUOUS_COLUMNS.get(case["material"][0]["law"]))
    assert not bad, "\n".join(bad[:20])


@pytest.mark.parametrize("path,k,check", case_checks())
def test_closed_form(path, k, check):
    res = _run_path(path)
    got, want = checks()[check["kind"]](load_case(Path(path)), res, k, check)
    np.testing.assert_allclose(got, want, rtol=check.get("rtol", 1e-9), atol=check.get("atol", 0.0),
                               err_msg=checks()[check["kind"]].__doc__)


def _ledger_errors(case, res):
    """Per stage: (error of the ledger over the stage, its tolerance): the work done on the
    contact over the stage minus the change of the engine's dissipation plus stored energy,
    against ``ledger_rtol`` (the stage's, else the case's) of the work turned over in it (the
    sum of |work| of its steps), plus 1e-9 of the work turned over in the whole case (a stage
    of a few steps at a vanishing force, e.g. letting go at the edge of contact)."""
    out = []
    floor = 1e-9 * res["stages"][-1]["W_abs"]
    prev = {"W_in": 0.0, "W_abs": 0.0, "dissipated": 0.0, "elastic": 0.0}
    for st, s in zip(case["stage"], res["stages"]):
        err = (s["W_in"] - prev["W_in"]) - (s["dissipated"] + s["elastic"]
                                            - prev["dissipated"] - prev["elastic"])
        rtol = st.get("ledger_rtol", case["kinematics"]["ledger_rtol"])
        scale = max(abs(s["W_in"]), abs(s["elastic"]), abs(s["dissipated"]))
        out.append((err, rtol * (s["W_abs"] - prev["W_abs"]) + 1e-12 * scale + floor))
        prev = s
    return out


def ledger_params():
    out = []
    for path in case_paths():
        case = load_case(path)
        for k, st in enumerate(case["stage"]):
            marks = [pytest.mark.xfail(reason=st["ledger_xfail"], strict=True)] if "ledger_xfail" in st else []
            out.append(pytest.param(str(path), k, id=f"{path.stem}-{st['name']}", marks=marks))
    return out


@pytest.mark.parametrize("path,k", ledger_params())
def test_energy_ledger_closes_over_each_stage(path, k):
    """Over every stage the work done on the contact (integrated here, trapezoid, from the
    forces the engine applied and the prescribed motion) equals the change of the engine's
    dissipation plus stored energy; no mechanism's dissipation decreases.

    One exception is bounded, not waived: a law whose force is cut at its interaction range
    while not zero (tomas2007: Eq. 1 at the cut-off) gives back, over the step that leaves the
    range, the trapezoid of its last force to zero, not the potential it stored down to the
    cut-off: the normal dissipation of that stage may move by up to |F_N| |dh| of the step
    (the last force in range, at most the previous stage's end value, times the step)."""
    case = load_case(Path(path))
    res = _run_path(path)
    err, tol = _ledger_errors(case, res)[k]
    s = res["stages"][k]
    assert abs(err) <= tol, (s["name"], err, tol)
    before = res["stages"][k - 1] if k else {**{key: 0.0 for key in ENERGY_KEYS}, "live": False}
    release = 0.0
    if before["live"] and not s["live"]:
        st = case["stage"][k]
        release = abs(before["F_N"]) * abs(s["overlap"] - before["overlap"]) / int(st["steps"])
    for key in ("dissipated_damping", "dissipated_friction", "dissipated_rolling",
                "dissipated_twisting", "dissipated_plasticity"):
        slack = release if key == "dissipated_plasticity" else 0.0
        assert s[key] >= before[key] - tol - slack, (s["name"], key, s[key], before[key], slack)


@pytest.mark.parametrize("path", [str(p) for p in case_paths()], ids=[p.stem for p in case_paths()])
def test_closed_loop_dissipates(path):
    """The path ends apart with nothing stored; over the whole loop the work done on the
    contact equals the dissipation (the stages' tolerances summed; a stage with a known law
    defect, ``ledger_xfail``, counted with its error) and the dissipation is > 0."""
    case = load_case(Path(path))
    res = _run_path(path)
    end = res["stages"][-1]
    errs = _ledger_errors(case, res)
    known = sum(e for (e, _), st in zip(errs, case["stage"]) if "ledger_xfail" in st)
    assert end["elastic"] == pytest.approx(0.0, abs=1e-12 * end["W_abs"])
    assert end["dissipated"] > 0.0
    assert abs(end["W_in"] - known - end["dissipated"]) <= sum(t for _, t in errs)


def test_a_perturbed_reference_or_kinematics_fails():
    """The comparison can fail: a reference value off by 1e-8 relative, a history field off,
    a missing stage, or a load stage driven 1e-6 deeper are all caught."""
    path = case_paths()[0]
    case = load_case(path)
    res = _run_path(str(path))
    refs = case["reference"]
    assert compare(res["stages"], refs) == []
    k = next(i for i, r in enumerate(refs) if r["live"] and r["F_N"] != 0.0)
    for key in ("F_N", "W_in", "elastic"):
        bad = copy.deepcopy(refs)
        bad[k][key] *= 1 + 1e-8
        if bad[k][key] != refs[k][key]:
            assert any(f".{key}:" in m for m in compare(res["stages"], bad)), key
    bad = copy.deepcopy(refs)
    field = next(iter(bad[k]["history"]))
    v = bad[k]["history"][field]
    bad[k]["history"][field] = [x * (1 + 1e-8) + 1e-30 for x in v] if isinstance(v, list) else v * (1 + 1e-8) + 1e-30
    assert any(f"history.{field}" in m for m in compare(res["stages"], bad))
    assert compare(res["stages"], refs[:-1])
    moved = load_case(path)
    st = next(s for s in moved["stage"] if s["name"].startswith("load"))
    st["overlap"] *= 1 + 1e-6
    assert compare(run_case(moved)["stages"], refs)


def test_generate_rewrites_only_the_reference_block(tmp_path):
    """The generator mode: a case file without references gets them from a run of the engine,
    equal to the committed ones, and the hand-written part above the marker is kept as it is."""
    src = next(p for p in case_paths() if p.stem == "luding")
    head = src.read_text().split(MARKER, 1)[0]
    path = tmp_path / src.name
    path.write_text(head + MARKER + "\n")
    generate(path)
    text = path.read_text()
    assert text.startswith(head.rstrip() + "\n\n" + MARKER)
    assert compare(load_case(path)["reference"], load_case(src)["reference"]) == []
    assert main([str(path.stem), "--generate", "--dir", str(tmp_path)]) == 0
    assert path.read_text() == text  # regenerating an unchanged case changes nothing
    assert main(["no-such-case"]) == 2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.dem.test_two_body",
                                 description="Run the two-body case files and compare them with "
                                             "their reference values, or regenerate these (--generate).")
    ap.add_argument("cases", nargs="*", help="case names (default: all)")
    ap.add_argument("--generate", action="store_true", help="rewrite the reference values")
    ap.add_argument("--dir", default=str(CASE_DIR), help="folder of the case files (default: %(default)s)")
    a = ap.parse_args(argv)
    paths = sorted(Path(a.dir).glob("*.toml"))
    known = {p.stem for p in paths}
    unknown = [c for c in a.cases if c not in known]
    if unknown:
        print(f"cases: {unknown[0]!r} is not a case file; valid: {', '.join(sorted(known))}",
              file=sys.stderr)
        return 2
    failed = 0
    for p in paths:
        if a.cases and p.stem not in a.cases:
            continue
        if a.generate:
            generate(p)
            print(f"{p.name}: reference values written")
            continue
        case = load_case(p)
        bad = compare(run_case(case)["stages"], case.get("reference", []))
        failed += bool(bad)
        print(f"{p.name}: " + ("agrees with its reference values" if not bad else "\n  ".join(["MISMATCH"] + bad)))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
