"""Fault-injection tests of ``adhesio run``: interrupts, kills, full disks, damaged files, used
folders, runaways and fuzzed input.  Tiny scenarios (40 spheres, a few hundred steps): the whole
folder runs in about a minute on two cores.  The uninterrupted reference run is made once."""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adhesio.dem import io
from adhesio.dem.runner import main

DATA = Path(__file__).parents[1] / "dem" / "data"

#: the shared small bed with a lid that comes down and a servo; outputs of every kind, and
#: checkpoints every 25 steps (the rotation keeps 3)
SCENARIO = (DATA / "small_bed.toml").read_text() + """[[stages]]
kind = "move_wall"
wall = "lid"
velocity = ["0 m/s", "0 m/s", "-0.3 m/s"]
steps = 100
[[stages]]
kind = "servo"
wall = "lid"
stress = "20 Pa"
max_speed = "0.1 m/s"
steps = 60
[output]
vtk_every = 20
contacts_vtk = true
energy_every = 10
trajectory_every = 20
checkpoint_every = 25
checkpoint_keep = 3
"""
TOTAL = 100 + 100 + 60

#: a longer variant for subprocess kills (tens of thousands of steps: still running when the
#: signal comes, a couple of seconds in all)
LONG = SCENARIO.replace("steps = 60", "steps = 6000").replace("checkpoint_every = 25",
                                                               "checkpoint_every = 400")
LONG_TOTAL = 100 + 100 + 6000


def final_checkpoint(out: Path, step: int) -> dict:
    return io.read_checkpoint(out / f"checkpoint_{step:012d}.h5")[0]


def assert_same_state(a: dict, b: dict):
    """Bitwise equality of every array and number two checkpoints hold, but the wall-clock
    time the runs took and the contact list's allocated capacity (rows it has room for: it grows
    on demand, and a resumed run allocates its spare buffer afresh; the rows in use are
    compared)."""
    assert set(a) == set(b)
    for k in set(a) - {"engine/wall_time", "contacts/capacity"}:
        va, vb = a[k], b[k]
        if isinstance(va, np.ndarray):
            np.testing.assert_array_equal(va, vb, err_msg=k)
        else:
            assert va == vb, k


def tree_digest(folder: Path) -> dict:
    """{relative path: sha256} of every file under ``folder`` (byte-identical checks)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def outputs(out: Path) -> dict:
    """What a run leaves besides checkpoints, in comparable form."""
    t = io.read_trajectory(out / "trajectory.h5")
    return {"energy": (out / "energy.csv").read_bytes(),
            "traj": {k: t[k] for k in ("step", "time", "x", "v")},
            "pvd": (out / "vtk" / "particles.pvd").read_text(),
            "cpvd": (out / "vtk" / "contacts.pvd").read_text()}


def assert_same_outputs(a: dict, b: dict):
    assert a["energy"] == b["energy"]
    for k in a["traj"]:
        np.testing.assert_array_equal(a["traj"][k], b["traj"][k], err_msg=k)
    assert a["pvd"] == b["pvd"] and a["cpvd"] == b["cpvd"]


def one_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


def run_cli(*args) -> int:
    return main([*map(str, args), "--quiet"])


def spawn(args, **kw) -> subprocess.Popen:
    """``adhesio run ARGS --quiet`` as a child process (its own session: a signal reaches it only)."""
    code = "import sys; from adhesio.dem.runner import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, *map(str, args), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **kw)


@pytest.fixture(scope="session")
def reference(tmp_path_factory):
    """The uninterrupted run of SCENARIO: its folder."""
    d = tmp_path_factory.mktemp("reference")
    (d / "s.toml").write_text(SCENARIO)
    assert run_cli(d / "s.toml", "--out", d / "out") == 0
    return d


@pytest.fixture(scope="session")
def long_reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("long_reference")
    (d / "s.toml").write_text(LONG)
    assert run_cli(d / "s.toml", "--out", d / "out") == 0
    return d


# ----------------------------------------------------------------------------- fuzz campaign
#: examples per fuzzer: the default suite's quick pass, and the campaign's (``pytest -m faults``)
QUICK_EXAMPLES, CAMPAIGN_EXAMPLES = 12, 400
#: {fuzzer (budget): examples run} of this session, printed at its end
FUZZ_COUNTS: dict[str, int] = {}


class Validated(BaseException):
    """Raised by a patched entry point of a command (the run, the figures, the report): the
    command line passed validation and the command would start its work now.  A BaseException,
    so that no ``except Exception`` of a command turns it into an exit status."""


@pytest.fixture(params=[pytest.param(QUICK_EXAMPLES, id="quick"),
                        pytest.param(CAMPAIGN_EXAMPLES, id="campaign", marks=pytest.mark.faults)])
def budget(request) -> int:
    """Examples per fuzzer: the same fuzzer at two budgets, the long one under ``-m faults``."""
    return request.param


def fuzz(name: str, examples: int, check, **strategies):
    """Run ``check(**drawn)`` on ``examples`` examples drawn from ``strategies`` (hypothesis),
    counting them in :data:`FUZZ_COUNTS` under ``name``."""
    from hypothesis import HealthCheck, given, settings

    count = [0]

    @settings(max_examples=examples, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(**strategies)
    def one(**drawn):
        count[0] += 1
        check(**drawn)

    try:
        one()
    finally:
        key = f"{name} ({examples})"
        FUZZ_COUNTS[key] = FUZZ_COUNTS.get(key, 0) + count[0]


def pytest_terminal_summary(terminalreporter):
    if FUZZ_COUNTS:
        terminalreporter.section("fuzz examples (fuzzer (budget): examples run)")
        for k, v in sorted(FUZZ_COUNTS.items()):
            terminalreporter.write_line(f"{k}: {v}")
        terminalreporter.write_line(f"total: {sum(FUZZ_COUNTS.values())}")


def tree_state(folder: Path) -> dict:
    """{relative path: (kind, size, mtime)} of everything under ``folder`` (nothing written?)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(folder))] = (p.is_dir(), st.st_size, st.st_mtime_ns)
    return out
