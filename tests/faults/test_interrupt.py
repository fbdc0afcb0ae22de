"""SIGINT/SIGTERM at any step: the checkpoint written holds exactly the step it is labelled
with, the outputs stop at that step, and resuming gives bitwise the uninterrupted run (the
checkpoint, energy.csv byte for byte, the trajectory frames and the VTK series)."""
from __future__ import annotations

import os
import shutil
import signal
import time

import pytest

from adhesio.dem import io
from adhesio.dem import scenario as sc
from adhesio.dem.runner import run_scenario

from .conftest import (LONG_TOTAL, SCENARIO, TOTAL, assert_same_outputs, assert_same_state,
                       final_checkpoint, one_line, outputs, run_cli, spawn)


class SignalAt:
    """An operation that sends ``signum`` to this process at step ``k`` (once)."""

    def __init__(self, k, signum=signal.SIGINT):
        self.trigger, self.k, self.signum = 1 if k % 5 else 5, k, signum
        self.sent = False

    def __call__(self, sim):
        if not self.sent and sim.state.step >= self.k:
            self.sent = True
            os.kill(os.getpid(), self.signum)

    def close(self):
        pass


def _interrupted_run(tmp_path, k, signum):
    (tmp_path / "s.toml").write_text(SCENARIO)
    scn = sc.load(tmp_path / "s.toml")
    out = tmp_path / "out"
    with pytest.raises(Exception) as exc:
        run_scenario(scn, out, progress=False, operations=[SignalAt(k, signum)])
    return scn, out, exc.value


# inside a stage, on a checkpoint step, at a stage boundary, one step after it, near the end
@pytest.mark.parametrize("k,signum", [(37, signal.SIGINT), (50, signal.SIGINT), (100, signal.SIGTERM),
                                      (201, signal.SIGINT), (255, signal.SIGTERM)])
def test_signal_checkpoint_is_of_its_step_and_resume_is_bitwise(reference, tmp_path, capsys, k, signum):
    scn, out, exc = _interrupted_run(tmp_path, k, signum)
    assert exc.code == (143 if signum == signal.SIGTERM else 130)
    assert f"stopped at step {k};" in str(exc)
    cp = out / f"checkpoint_{k:012d}.h5"
    values, meta = io.read_checkpoint(cp)
    assert meta["step"] == values["state/step"] == k        # the label is the content
    assert io.latest_checkpoint(out) == cp
    # the outputs stop at the step reached
    rows = (out / "energy.csv").read_text().splitlines()
    assert int(rows[-1].split(",")[0]) == k // 10 * 10
    assert io.read_trajectory(out / "trajectory.h5")["step"][-1] == k // 20 * 20
    # resume: bitwise the uninterrupted run, outputs included
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 0
    assert_same_state(final_checkpoint(out, TOTAL), final_checkpoint(reference / "out", TOTAL))
    assert_same_outputs(outputs(out), outputs(reference / "out"))


def test_interrupt_twice_in_a_row_still_resumes_exactly(reference, tmp_path):
    scn, out, exc = _interrupted_run(tmp_path, 60, signal.SIGINT)
    with pytest.raises(Exception) as exc:
        run_scenario(scn, out, resume=True, progress=False, operations=[SignalAt(140)])
    assert "stopped at step 140;" in str(exc.value)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 0
    assert_same_state(final_checkpoint(out, TOTAL), final_checkpoint(reference / "out", TOTAL))
    assert_same_outputs(outputs(out), outputs(reference / "out"))


def test_real_sigint_to_a_child_process(long_reference, tmp_path):
    """A real Ctrl-C (SIGINT to the process) while it runs: exit 130, one line, a checkpoint
    labelled with its content, and the resumed run equals the uninterrupted one."""
    from .conftest import LONG

    (tmp_path / "s.toml").write_text(LONG)
    out = tmp_path / "out"
    p = spawn([tmp_path / "s.toml", "--out", out])
    t0 = time.time()
    while not (out / "checkpoint_000000000400.h5").exists():  # running, past its first checkpoint
        assert p.poll() is None and time.time() - t0 < 120, p.communicate()
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("the run finished before the signal arrived")
    assert p.returncode == 130, err
    line = one_line(err)
    cp = io.latest_checkpoint(out)
    values, meta = io.read_checkpoint(cp)
    assert f"stopped at step {meta['step']};" in line
    assert values["state/step"] == meta["step"] == io.checkpoint_step(cp)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 0
    assert_same_state(final_checkpoint(out, LONG_TOTAL), final_checkpoint(long_reference / "out", LONG_TOTAL))
    assert_same_outputs(outputs(out), outputs(long_reference / "out"))


def test_kill_9_at_random_points_and_inside_a_checkpoint_write(long_reference, tmp_path):
    """kill -9 twice at seeded random moments, once inside a checkpoint write (the child waits
    between writing the temp file and renaming it): every resume starts from an intact
    checkpoint, the killed write's temp file is removed, and the end equals the reference."""
    import random

    from .conftest import LONG

    (tmp_path / "s.toml").write_text(LONG)
    out = tmp_path / "out"
    rng = random.Random(14)
    slow = tmp_path / "slow"
    slow.mkdir()
    # the child's checkpoint writes pause before the rename while $ADHESIO_TEST_SLOW_WRITE is set
    (slow / "sitecustomize.py").write_text(
        "import os, time\n"
        "if os.environ.get('ADHESIO_TEST_SLOW_WRITE'):\n"
        "    import adhesio.dem.io.atomic as io\n"
        "    _replace = os.replace\n"
        "    class _OS:\n"
        "        def __getattr__(self, k): return getattr(os, k)\n"
        "        @staticmethod\n"
        "        def replace(a, b):\n"
        "            if str(a).endswith('.tmp') and 'checkpoint_' in str(a) and '_000000000000.h5' not in str(a):\n"
        "                time.sleep(30)\n"
        "            return _replace(a, b)\n"
        "    io.os = _OS()\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(slow), os.environ.get("PYTHONPATH", "")]))
    # 1: kill inside the write of a checkpoint (its temp file exists, the rename has not happened)
    p = spawn([tmp_path / "s.toml", "--out", out], env=dict(env, ADHESIO_TEST_SLOW_WRITE="1"))
    t0 = time.time()
    while not list(out.glob("checkpoint_000000000400.h5.*.tmp")) if out.exists() else True:
        assert p.poll() is None and time.time() - t0 < 120, p.communicate()
        time.sleep(0.01)
    p.kill()
    p.communicate()
    assert list(out.glob("checkpoint_*.h5.*.tmp"))          # the killed write's leftover
    # 2, 3: kills at random moments of resumed runs
    for _ in range(2):
        before = {c.name for c in io.list_checkpoints(out)}
        p = spawn([tmp_path / "s.toml", "--out", out, "--resume"], env=env)
        t0 = time.time()
        while {c.name for c in io.list_checkpoints(out)} <= before:   # it has written one
            if p.poll() is not None:
                break
            assert time.time() - t0 < 120
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.3))
        p.kill()
        p.communicate()
        for c in io.list_checkpoints(out):   # never a checkpoint that cannot be read
            io.verify_checkpoint(c)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 0
    assert not list(out.rglob("*.tmp"))
    assert_same_state(final_checkpoint(out, LONG_TOTAL), final_checkpoint(long_reference / "out", LONG_TOTAL))
    assert_same_outputs(outputs(out), outputs(long_reference / "out"))


# --------------------------------------------------------------------------- adhesio test
#: the smallest shear test: 100 Hertz-Mindlin spheres, one level, two shear points
GLASS = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "studies", "glass.toml")
SHEAR = ["shear", "--model", "hertz-mindlin", "--material", GLASS, "--n", "100",
         "--sigma-pre", "5kPa", "--fractions", "0.3,0.6", "--max-strain", "0.15",
         "--inertial-number", "0.02", "--no-vtk", "--quiet"]
COMPRESSION = ["compression", "--model", "hertz-mindlin", "--material", GLASS, "--n", "100",
               "--path", "2kPa,5kPa,3kPa", "--no-vtk", "--quiet"]


class SignalAtRow:
    """Wraps ``record_row`` (one call per chunk of every stage): sends ``signum`` to this
    process at call ``k`` (once), and counts the calls."""

    def __init__(self, k=None, signum=signal.SIGTERM):
        from adhesio.powder import sample

        self.k, self.signum, self.calls, self.inner = k, signum, 0, sample.record_row

    def __call__(self, *a, **kw):
        self.calls += 1
        if self.calls == self.k:
            os.kill(os.getpid(), self.signum)
        return self.inner(*a, **kw)

    def install(self, monkeypatch):
        from adhesio.powder import sample, shear

        for mod in (sample, shear):
            monkeypatch.setattr(mod, "record_row", self)
        return self


def _powder(argv, out) -> int:
    from adhesio.powder.cli import main as powder_main

    return powder_main([*argv, "--out", str(out)])


def _no_wall_time(d):
    if isinstance(d, dict):
        return {k: _no_wall_time(v) for k, v in d.items() if "wall_time" not in k}
    if isinstance(d, list):
        return [_no_wall_time(v) for v in d]
    return d


def _assert_same_test(out, ref):
    """Every checkpoint (bitwise), series, table and result (but wall times) of two test folders."""
    import json

    names = sorted(p.relative_to(ref).as_posix() for p in ref.rglob("*") if p.is_file())
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == names
    for n in names:
        if n.endswith(".h5"):
            assert_same_state(io.read_checkpoint(out / n)[0], io.read_checkpoint(ref / n)[0])
        elif n.endswith((".csv", ".txt")):
            assert (out / n).read_bytes() == (ref / n).read_bytes(), n
    a, b = (json.loads((d / "results.json").read_text()) for d in (out, ref))
    assert _no_wall_time(a) == _no_wall_time(b)


@pytest.fixture(scope="module")
def shear_reference(tmp_path_factory):
    """The uninterrupted shear test (its folder) and its number of recorded chunks."""
    mp = pytest.MonkeyPatch()
    try:
        count = SignalAtRow().install(mp)
        out = tmp_path_factory.mktemp("shear_reference") / "out"
        assert _powder(SHEAR, out) == 0
    finally:
        mp.undo()
    return out, count.calls


# in the preparation (the stop comes at its end), in the pre-shear, in a shear point
@pytest.mark.parametrize("at,signum", [(0.05, signal.SIGTERM), (0.5, signal.SIGINT),
                                       (0.9, signal.SIGTERM)])
def test_test_shear_stops_with_a_checkpoint_of_its_step_and_resumes_bitwise(
        shear_reference, tmp_path, capsys, monkeypatch, at, signum):
    ref, rows = shear_reference
    out = tmp_path / "out"
    kill = SignalAtRow(max(1, int(at * rows)), signum).install(monkeypatch)
    code = _powder(SHEAR, out)
    monkeypatch.undo()
    assert kill.calls >= kill.k
    assert code == (143 if signum == signal.SIGTERM else 130)
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"adhesio: {signal.Signals(signum).name}: stopped at step "), line
    step = int(line.split("stopped at step ")[1].split()[0])
    cp = line.split("checkpoint ")[1].split(" holds")[0]
    values, _ = io.read_checkpoint(cp)
    assert values["state/step"] == step                       # the checkpoint is of its step
    assert _powder(SHEAR + ["--resume"], out) == 0
    assert not (out / "checkpoints" / "interrupted.h5").exists()
    _assert_same_test(out, ref)


def test_test_compression_stops_with_a_checkpoint_of_its_step_and_resumes_bitwise(
        tmp_path, capsys, monkeypatch):
    ref = tmp_path / "ref"
    count = SignalAtRow().install(monkeypatch)
    assert _powder(COMPRESSION, ref) == 0
    monkeypatch.undo()
    capsys.readouterr()
    out = tmp_path / "out"
    SignalAtRow(count.calls // 2).install(monkeypatch)
    assert _powder(COMPRESSION, out) == 143
    monkeypatch.undo()
    line = one_line(capsys.readouterr().err)
    step = int(line.split("stopped at step ")[1].split()[0])
    values, _ = io.read_checkpoint(line.split("checkpoint ")[1].split(" holds")[0])
    assert values["state/step"] == step
    assert _powder(COMPRESSION + ["--resume"], out) == 0
    _assert_same_test(out, ref)
