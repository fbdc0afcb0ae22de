"""Fuzzed command lines of every command: for each option of each parser (read from the parser
itself, so a new option is fuzzed without a change here), values drawn from its type, from what
it documents as refused, and from what it accepts.

The property: a value the option refuses exits 2 with ONE line on stderr that names the option
-- never a traceback, never exit 0, and nothing written (the working folder is unchanged).  A
value it may accept either passes validation or is refused in the same way.  Nothing runs: the
entry point of each command's work (the DEM run, a powder test, the figures, the report's
HTML, the study's lock) is patched to raise :class:`Validated`, which counts as "passed validation";
``limits``, ``verify`` and ``study --dry-run`` are cheap and run to the end."""
from __future__ import annotations

import argparse
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import pytest
from hypothesis import strategies as st

from adhesio import cli
from adhesio.dem import _cache as cache_cli
from adhesio.dem import runner
from adhesio.design import cli as design_cli
from adhesio.material import preset_names
from adhesio.powder import cli as powder_cli
from adhesio.study import cli as study_cli
from adhesio.units import ALIASES, MATERIAL_DIMENSIONS, MATERIAL_TEXT_KEYS

from .conftest import SCENARIO, Validated, fuzz, tree_state

STUDIES = Path(__file__).parents[2] / "examples" / "studies"

#: a study of one variant, one seed and 100 particles (validated, never run)
STUDY = """[study]
name = "fz"
test = "shear"
model = "hertz-mindlin"
n = 100
seeds = [1]
sigma_pre = ["5kPa"]
fractions = [0.3, 0.6]
[protocol]
min_strain = 0.02
max_strain = 0.04
window = 0.01
chunk_strain = 0.005
max_strain_sh = 0.03
[[variant]]
name = "a"
material = "glass.toml"
mu = 0.3
"""


def _sub(parser, name):
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            return a.choices[name]
    raise KeyError(name)


#: command -> (main, the arguments every example starts with, its parser)
COMMANDS = {
    "limits": (cli.main, ["limits"], lambda: _sub(cli.build_parser(), "limits")),
    "figures": (cli.main, ["figures", "--out", "o", "--quiet"], lambda: _sub(cli.build_parser(), "figures")),
    "verify": (cli.main, ["verify"], lambda: _sub(cli.build_parser(), "verify")),
    "report": (cli.main, ["report", "-o", "r.html", "--quiet"], lambda: _sub(cli.build_parser(), "report")),
    "run": (runner.main, ["s.toml", "--out", "o", "--quiet"], runner._parser),
    "test shear": (powder_cli.main, ["shear", "--out", "o", "--quiet", "--n", "20"],
                   lambda: _sub(powder_cli._parser(), "shear")),
    "test compression": (powder_cli.main, ["compression", "--out", "o", "--quiet", "--n", "20"],
                         lambda: _sub(powder_cli._parser(), "compression")),
    "test wall": (powder_cli.main, ["wall", "--out", "o", "--quiet", "--n", "20"],
                  lambda: _sub(powder_cli._parser(), "wall")),
    "test hopper": (powder_cli.main, ["hopper", "--out", "o", "--quiet", "--n", "20"],
                    lambda: _sub(powder_cli._parser(), "hopper")),
    "test drum": (powder_cli.main, ["drum", "--out", "o", "--quiet", "--n", "20"],
                  lambda: _sub(powder_cli._parser(), "drum")),
    "study": (study_cli.main, ["st.toml", "--out", "o", "--quiet"], study_cli._parser),
    "design hopper": (design_cli.main, ["hopper", "dst", "--wall-friction-angle", "20deg"],
                      lambda: _sub(design_cli._parser(), "hopper")),
    "cache info": (cache_cli.main, ["info"], lambda: _sub(cache_cli._parser(), "info")),
}

#: a study folder's summary.json for `design hopper`: two levels, phi_e 50 deg, variant "v"
DESIGN_SUMMARY = ('{"variants": {"v": {"rows": [' + ", ".join(
    '{"sigma_pre": %g, "sigma_1_mean": %g, "sigma_1_std": 50, "sigma_1_n": 5, "sigma_c_mean": %g, '
    '"sigma_c_std": 20, "sigma_c_n": 5, "phi_e_mean": 50, "phi_e_std": 1, "phi_e_n": 5, '
    '"rho_bulk_mean": 1400, "rho_bulk_std": 10, "rho_bulk_n": 5}' % (sp, 2 * sp, 0.2 * 2 * sp + 800)
    for sp in (1000, 2000)) + ']}}}')

#: options not fuzzed, and why (the coverage test holds this list to the parsers)
NOT_FUZZED = {("*", "--help"): "argparse's help: prints and exits 0",
              # (`adhesio cache clear` is not fuzzed: it would remove the run's own cache)
              ("*", "--version"): "argparse's version: prints and exits 0"}


#: a flag whose refusal names the option it depends on: (command, flag) -> that option
DEPENDS = {("study", "--report"): "--out",        # --report: DIR must hold a started study
           ("run", "--resume"): "--out", ("run", "--overwrite"): "--out",
           ("test shear", "--resume"): "--out", ("test compression", "--resume"): "--out",
           ("test wall", "--resume"): "--out", ("test hopper", "--resume"): "--out",
           ("test drum", "--resume"): "--out"}


def options(command) -> list[argparse.Action]:
    """The optional arguments of a command's parser (its own definition)."""
    return [a for a in COMMANDS[command][2]()._actions if a.option_strings
            and not any(("*", o) in NOT_FUZZED or (command, o) in NOT_FUZZED for o in a.option_strings)]


def canonical(action) -> str:
    return max(action.option_strings, key=len)


# ----------------------------------------------------------------------------- values
NUMBERS = ["0", "1", "-1", "20", "2.5", "1e-300", "1e300", "1e12", "nan", "inf", "-inf", "0.5"]
UNITS = ["", "nN", "N", "uN", "kPa", "Pa", "GPa", "MPa", "um", "mm", "m", "J", "J/m^2",
         "kg/m^3", "s", "1/s", "parsecs", " m/s", "%"]
QUANTITY = st.builds(lambda x, u: f"{x}{u}", st.sampled_from(NUMBERS), st.sampled_from(UNITS))
TEXT = st.text(alphabet="0123456789e.,:+ abcxyzkmnuNPaGJs/^=%_", max_size=12)
GARBAGE = st.sampled_from(["x", "", " ", "1,2", "1 m", "one", "1e", "--", "=", "0x10", "1e400"])


def generic(action):
    """(refused, may-be-accepted) strategies of an option from its parser entry, or None for
    a flag.  A value its type cannot read is refused; any other value may be accepted."""
    if action.nargs == 0:
        return None
    if action.choices:
        return (TEXT.filter(lambda v: v not in action.choices),
                st.sampled_from(sorted(action.choices)))
    if action.type is int:
        return (st.one_of(GARBAGE, st.sampled_from(["1.5", "1e3", "nan", "2**3"])),
                st.one_of(st.integers(-10 ** 6, 10 ** 6).map(str),
                          st.sampled_from(["0", "-1", "1", "99999", str(2 ** 63)])))
    if action.type is float:
        return (GARBAGE.filter(lambda v: v not in ("1e400",)),
                st.one_of(st.floats().map(repr), st.sampled_from(NUMBERS)))
    return st.nothing(), st.one_of(QUANTITY, TEXT)


MATERIAL_KEYS = sorted(MATERIAL_DIMENSIONS) + list(MATERIAL_TEXT_KEYS[:2]) + sorted(ALIASES)
SET_ANY = st.builds(lambda k, v: f"{k}={v}", st.sampled_from(MATERIAL_KEYS),
                    st.one_of(QUANTITY, TEXT, st.just("derived")))
#: values each option documents as refused (its range, its format), and values it may accept
#: beyond its type's: (command or "*" for all that have it, option) -> (refused, accepted)
FORCES_BAD = ["nan N", "inf N", "1e300N", "-1N", "20", "20 m", "x", "", "-1e300N", "1e-300 Pa"]
SPECIFIC = {
    ("*", "--material"): (["nothere", "missing.toml", "", "dir/", "o.toml"],
                          list(preset_names()) + ["m.toml"]),
    ("*", "--table"): (["zzz"], ["glass"]),
    ("*", "--set"): (["E", "E=", "=1", "zzz=1", "E=150", "E=nan GPa", "E=1e-300MPa", "E=-1GPa",
                      "nu=0.9", "kappa_A=0.5", "d=1 s", "F_H0=-1nN", "mu=-1", "E=1e400GPa",
                      "kappa_p=2", "d=0um", "adhesion_in_limits=1"],
                     ["E=150GPa", "d=1.2um", "kappa_p=0.1", "F_H0=derived", "mu=0.3"]),
    ("*", "--fn"): (FORCES_BAD, ["20nN", "1uN", "0N", "-1nN", "50 nN"]),
    ("*", "--fn-range"): (["20nN", "20nN:", "50nN:20nN", "1e300N:2e300N", "x:y", "-1N:1nN",
                           "20:50", "nan N:1nN"], ["20nN:125nN", "1nN:2nN"]),
    ("*", "--n-curves"): (["0", "13", "-1", "x", "100"], ["1", "4", "12"]),
    ("*", "--stress-range"): (["1kPa", "5kPa:1kPa", "nan Pa:1kPa", "1:2", "1kPa:1e400kPa",
                               "1 m:2 m"], ["1kPa:50kPa"]),
    ("figures", "--dpi"): (["-5", "0", "9", "1201", "20000", "x"], ["10", "150", "1200"]),
    ("figures", "--format"): (["gif", "PNG", ""], []),
    ("*", "--out"): (["s.toml"], ["o", "new"]),
    ("report", "--output"): (["dir/r.html", "s.toml/r.html"], ["r.html", "x.html"]),
    ("run", "--threads"): (["0", "-1", "99999", "1.5"], ["1"]),
    ("*", "--threads"): (["0", "-1", "99999", "1.5"], ["1"]),
    ("*", "--mu"): (["-1", "nan", "inf", "x"], ["0.3"]),
    ("*", "--mu-roll"): (["-1", "nan", "inf", "x"], ["0.1"]),
    # (a bare number is SI: accepted where the law has a work of adhesion, hertz-mindlin's drum)
    ("*", "--adhesion-work"): (["-1J/m^2", "nan J/m^2", "1 m", "x"],
                               ["auto", "0.35J/m^2", "0J/m^2", "0.35"]),
    ("*", "--n"): (["0", "19", "-1", "1000001", "10**12", "1e3"], ["20", "100"]),
    ("*", "--seed"): (["-1", "x", "1.5"], ["0", "7"]),
    ("*", "--seeds"): (["", "x", "1,1", "-1", "1,,x", "1.5"], ["1,2", "3"]),
    ("*", "--sigma-ln"): (["-0.1", "nan", "inf", "x"], ["0", "0.2"]),
    ("*", "--density"): (["2700", "-2700kg/m^3", "0kg/m^3", "nan kg/m^3", "2700 m", "x"],
                         ["2700kg/m^3", "1 g/cm^3"]),
    ("*", "--inertial-number"): (["0", "-1e-3", "0.2", "nan", "inf", "x"], ["1e-3", "0.1"]),
    ("*", "--sigma-pre"): (["", "2", "-2kPa", "0kPa", "nan kPa", "2 m", "x", "2kPa,,x"],
                           ["2kPa", "2kPa,5kPa"]),
    ("*", "--fractions"): (["0", "1", "-0.2", "1.2", "x", "nan", "0.2,,x"],
                           ["none", "0.2,0.4", "0.5"]),
    ("*", "--max-strain"): (["0", "-0.5", "nan", "inf", "x"], ["0.5", "0.1"]),
    ("*", "--path"): (["1kPa", "", "1kPa,-2kPa", "1,2", "1kPa,nan kPa", "x"], ["1kPa,2kPa"]),
    ("*", "--workers"): (["0", "-1", "1000", "x"], ["1"]),
    ("*", "--threads-per-worker"): (["0", "-1", "1000", "x"], ["1"]),
    ("*", "--retries"): (["-1", "x", "1.5"], ["0", "2"]),
    ("*", "--scheduler"): (["nonsense", "tcp://", "http://a b:1", "x:y", ""],
                           ["tcp://127.0.0.1:8786", "localhost:8786"]),
    ("*", "--sigma-w"): (["", "2", "-2kPa", "2kPa", "2kPa,2kPa", "2 m", "x"], ["2kPa,5kPa"]),
    ("*", "--wall-friction"): (["-0.1", "11", "nan", "inf", "x"], ["0", "0.3"]),
    ("design hopper", "--wall-study"): (["nothere", "dst", "dst/summary.json"], []),
    ("design hopper", "--wall-friction-angle"): (["20", "-5deg", "80deg", "nan deg", "20 m", "x",
                                                  "50deg"], ["10deg", "0.2rad"]),
    ("design hopper", "--half-angle"): (["0deg", "20", "89deg", "40deg", "nan deg", "x"],
                                        ["10deg", "0.2rad"]),
    ("design hopper", "--margin"): (["-1deg", "31deg", "3", "x"], ["2deg", "0deg"]),
    ("design hopper", "--samples"): (["-1", "x", "1.5", "1000001"], ["0", "100"]),
    ("design hopper", "--variant"): (["zzz", ""], ["v"]),
}


def values(command, action):
    """(refused, may-be-accepted) strategies of an option of a command."""
    name = canonical(action)
    gen = generic(action)
    if gen is None:
        return None
    bad, any_ = gen
    spec = SPECIFIC.get((command, name)) or SPECIFIC.get(("*", name))
    if spec is not None:
        bad = st.one_of(bad, st.sampled_from(spec[0])) if spec[0] else bad
        any_ = st.one_of(any_, st.sampled_from(spec[1])) if spec[1] else any_
    if name == "--set":
        any_ = st.one_of(any_, SET_ANY)
    return bad, any_


def draws(command):
    """One fuzzed option of a command: (option string, value or None for a flag, refused?,
    the option's name); each option once a command line (the last of a repeated one wins)."""
    cases = []
    for a in options(command):
        v = values(command, a)
        strings = st.sampled_from(a.option_strings)
        key = st.just(canonical(a))
        if v is None:
            cases.append(st.tuples(strings, st.none(), st.just(False), key))
        else:
            bad, any_ = v
            cases.append(st.tuples(strings, bad, st.just(True), key))
            cases.append(st.tuples(strings, any_, st.just(False), key))
    return st.one_of(cases)


# ----------------------------------------------------------------------------- running
@contextmanager
def workdir():
    """A fresh working folder with the files the commands' base arguments name."""
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as d:
        os.chdir(d)
        try:
            Path("s.toml").write_text(SCENARIO.replace("steps = 100", "steps = 2")
                                      .replace("steps = 60", "steps = 2"))
            shutil.copy(STUDIES / "glass.toml", "glass.toml")
            shutil.copy(STUDIES / "glass.toml", "m.toml")
            Path("st.toml").write_text(STUDY)
            Path("o.toml").mkdir()       # a folder named like a material file
            Path("dst").mkdir()
            Path("dst", "summary.json").write_text(DESIGN_SUMMARY)
            yield Path(d)
        finally:
            os.chdir(here)


@pytest.fixture
def stopped(monkeypatch):
    """Each command's work replaced by :class:`Validated` (validation is all that runs)."""
    import adhesio.design.hopper
    import adhesio.figures
    import adhesio.powder.compression
    import adhesio.powder.drum
    import adhesio.powder.hopper
    import adhesio.powder.shear
    import adhesio.powder.wall
    import adhesio.report
    import adhesio.study.runner
    from adhesio.dem import io

    def stop(*a, **k):
        raise Validated

    monkeypatch.setattr(io, "open_output_folder", stop)
    monkeypatch.setattr(adhesio.powder.shear.ShearTest, "run", stop)
    monkeypatch.setattr(adhesio.powder.wall.WallTest, "run", stop)
    monkeypatch.setattr(adhesio.powder.hopper.HopperTest, "run", stop)
    monkeypatch.setattr(adhesio.powder.drum.DrumTest, "run", stop)
    monkeypatch.setattr(adhesio.powder.compression, "run_compression", stop)
    monkeypatch.setattr(adhesio.figures, "render_all", stop)
    monkeypatch.setattr(adhesio.report, "build_html", stop)     # after the --output checks
    monkeypatch.setattr(study_cli, "_lock", stop)
    monkeypatch.setattr(adhesio.study.runner, "connect", stop)   # a scheduler: never dialled
    monkeypatch.setattr(adhesio.study.runner, "check_workers", stop)
    monkeypatch.setattr(adhesio.design.hopper, "design", stop)   # after every option's check


def names_option(line: str, strings, value) -> bool:
    """Whether a refusal's line names one of an option's strings (and where argparse read a
    value, the value)."""
    return any(re.search(rf"(^|[\s'\"(/]){re.escape(s)}($|[\s'\":=,)/])", line) for s in strings)


def check_command(command, drawn, capsys):
    main, base, _ = COMMANDS[command]
    argv = list(base)
    for opt, value, _, _ in drawn:
        argv += [opt] if value is None else [opt, value]
    with workdir() as d:
        before = tree_state(d)
        capsys.readouterr()
        try:
            rc = main(argv)
        except Validated:
            rc = "validated"
        out, err = capsys.readouterr()
        after = tree_state(d)
    refused = [x for x in drawn if x[2]]
    if rc == 2:
        assert "Traceback" not in err, (argv, err)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1, (argv, err)
        line = lines[0]
        named = [x for x in drawn if names_option(line, _strings(command, x[0]), x[1])
                 or (command, x[3]) in DEPENDS and names_option(
                     line, _strings(command, DEPENDS[command, x[3]]), None)]
        assert named, ("the refusal names none of the options fuzzed", argv, line)
        assert after == before, ("a refused command wrote", argv, line,
                                 set(after) ^ set(before))
        return
    assert not refused, ("a refused value was accepted", argv, rc, err[-2000:])
    assert rc in ("validated", 0), (argv, rc, err[-2000:])
    if rc == 0 and "--dry-run" in argv:
        assert after == before, ("a dry run wrote", argv, set(after) ^ set(before))
    if rc == 0 and command == "limits":
        assert "n/a" not in out and "nan" not in out.lower(), (argv, out)


def _strings(command, opt):
    for a in options(command):
        if opt in a.option_strings:
            return a.option_strings
    return [opt]


# ----------------------------------------------------------------------------- tests
def test_every_option_of_every_command_is_fuzzed():
    """Each option of each parser is drawn by its command's fuzzer (or listed, with a reason,
    in NOT_FUZZED); every entry of SPECIFIC and NOT_FUZZED names an option that exists."""
    seen = set()
    for command, (_, _, parser) in COMMANDS.items():
        every = {s for a in parser()._actions if a.option_strings for s in a.option_strings}
        fuzzed = {s for a in options(command) for s in a.option_strings}
        excused = {s for a in parser()._actions if any(
            (c, o) in NOT_FUZZED for o in a.option_strings for c in ("*", command))
            for s in a.option_strings}
        left = every - fuzzed - excused
        assert not left, (command, left)
        assert fuzzed, command
        seen |= {canonical(a) for a in options(command)}
        for a in options(command):                     # a value strategy for each
            assert a.nargs == 0 or values(command, a) is not None, (command, a)
    for cmd, opt in list(SPECIFIC) + list(DEPENDS):
        assert opt in seen and (cmd == "*" or cmd in COMMANDS), (cmd, opt)
    # every subcommand of `adhesio test` is fuzzed but `compare`, which reads the folders of
    # finished shear tests (not fuzzed here)
    tests = next(a for a in powder_cli._parser()._actions
                 if isinstance(a, argparse._SubParsersAction)).choices
    assert {f"test {k}" for k in tests} - {"test compare"} <= set(COMMANDS)
    # the lazy commands of `adhesio` are the ones fuzzed here through their own main
    assert set(cli.LAZY_COMMANDS) == {"run", "test", "study", "design", "cache"}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_fuzzed_options_are_refused_in_one_line_or_validated(command, budget, stopped, capsys):
    fuzz(f"cli {command}", budget, lambda drawn: check_command(command, drawn, capsys),
         drawn=st.lists(draws(command), min_size=1, max_size=3, unique_by=lambda x: x[3]))
