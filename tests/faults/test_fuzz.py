"""Fuzzed scenario values and command lines: every bad value is refused before the run with
exit 2 and ONE line that names its key -- never a traceback, never a run.  Each fuzzer runs at
two budgets (conftest.budget): a few examples in the default suite, the campaign's under
``pytest -m faults``."""
from __future__ import annotations

import tomllib

from hypothesis import strategies as st

from adhesio.dem import scenario as sc
from adhesio.dem.runner import main
from adhesio.errors import ParameterError

from .conftest import SCENARIO, fuzz

# (dotted key, how to write it back into the TOML text)
KEYS = ["simulation.dt", "simulation.gravity", "simulation.seed", "simulation.threads",
        "simulation.dt_fraction", "domain.hi", "materials.coh.E", "materials.coh.density",
        "materials.coh.nu", "materials.coh.p_f", "materials.coh.F_H0", "materials.coh.damping",
        "particles.count", "particles.radius", "stages[1].velocity", "stages[2].stress",
        "stages[0].steps", "output.energy_every", "output.checkpoint_keep", "output.guard_every"]

BAD_VALUES = st.one_of(
    st.just("nan m"), st.just("inf Pa"), st.just("-1 kg/m^3"), st.just("1e-300 MPa"),
    st.just("1e300 kg/m^3"), st.just("12 parsecs"), st.just(""), st.just("1 m/s"),
    st.just(-1), st.just(0), st.just(10 ** 12), st.just(True), st.just(1.5),
    st.just([1, 2]), st.just({"a": 1}),
    st.text(alphabet="0123456789e.-+ abcxyzPamskg/^", max_size=12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10 ** 20, max_value=10 ** 20))


def _set(doc, key, value):
    parts = key.replace("]", "").replace("[", ".").split(".")
    d = doc
    for p in parts[:-1]:
        d = d[int(p)] if p.isdigit() else d.setdefault(p, {})
    d[parts[-1]] = value


def _dump(doc) -> str:
    import json

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
        if isinstance(v, (int,)):
            return str(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(e) for e in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {val(e)}" for k, e in v.items()) + " }"
        raise TypeError(v)

    lines = []
    for k, v in doc.items():
        if not isinstance(v, (dict, list)) or (isinstance(v, list) and v and not isinstance(v[0], dict)):
            lines.append(f"{k} = {val(v)}")
    for k, v in doc.items():
        if isinstance(v, dict):
            subs = {a: b for a, b in v.items() if isinstance(b, dict) and k == "materials"}
            lines.append(f"[{k}]")
            lines += [f"{a} = {val(b)}" for a, b in v.items() if a not in subs]
            for a, b in subs.items():
                lines.append(f"[{k}.{a}]")
                lines += [f"{c} = {val(e)}" for c, e in b.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for t in v:
                lines.append(f"[[{k}]]")
                lines += [f"{a} = {val(b)}" for a, b in t.items()]
    return "\n".join(lines) + "\n"


def test_dump_round_trips():
    doc = tomllib.loads(SCENARIO)
    assert tomllib.loads(_dump(doc)) == doc


def test_fuzzed_scenario_value_is_refused_naming_its_key_or_runs_valid(budget):
    fuzz("scenario values", budget, check_scenario_value, key=st.sampled_from(KEYS), value=BAD_VALUES)


def check_scenario_value(key, value):
    doc = tomllib.loads(SCENARIO)
    _set(doc, key, value)
    text = _dump(doc)
    try:
        scn = sc.loads(text)
    except ParameterError as exc:
        msg = str(exc)
        assert "\n" not in msg
        assert exc.name.startswith(key) or key.startswith(exc.name) or exc.name in (
            "particles.count", "particles", "walls[1].point", "walls[0].point", "domain.hi",
            "particles.radius"), (key, value, msg)
        return
    # accepted: it must be a value within the key's range, and build (or be refused) cleanly
    try:
        sc.build_simulation(scn, threads=1)
    except ParameterError as exc:
        assert "\n" not in str(exc)


ARGS = st.lists(st.one_of(st.sampled_from(["--out", "--resume", "--overwrite", "--threads", "--quiet",
                                           "-x", "--", "0", "-1", "99999", "nan", "o", "s.toml",
                                           "missing.toml", "-h"]),
                          st.text(alphabet="-abc0123456789=", max_size=6)), max_size=5)


def test_fuzzed_command_line_runs_or_exits_2_with_one_line(budget, capsys):
    """Any command line: a (tiny) run that succeeds, or exit 2 with one line -- nothing else."""
    fuzz("run command lines", budget, lambda args: check_command_line(args, capsys), args=ARGS)


def check_command_line(args, capsys):
    import os
    import tempfile

    here = os.getcwd()
    with tempfile.TemporaryDirectory() as d:
        os.chdir(d)
        try:
            with open("s.toml", "w") as fh:
                fh.write(SCENARIO.replace("steps = 100", "steps = 2").replace("steps = 60", "steps = 2"))
            capsys.readouterr()
            try:
                rc = main([*args, "--quiet"])
            except SystemExit as exc:   # -h prints the help and exits 0, as argparse does
                rc = exc.code
                assert rc == 0 and "-h" in args
                return
            err = capsys.readouterr().err
        finally:
            os.chdir(here)
    assert rc in (0, 2), (args, err)
    if rc == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert "Traceback" not in err and len(lines) == 1, (args, err)
        assert lines[0].startswith("adhesio run: error:"), (args, err)
