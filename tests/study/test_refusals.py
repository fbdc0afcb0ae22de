"""What the machine or the scheduler cannot run is refused before anything is written: too many
workers, a scheduler that does not answer or does not resolve, a task's threads, memory or
contact law.  One line naming the key, exit code 2, no folder, in bounded time."""
import time

import pytest

from adhesio.study import cli, runner
from helpers import fake_study

SHEAR = """[study]
name = "lime"
n = 100
seeds = [1, 2]
sigma_pre = ["5kPa"]
fractions = [0.3, 0.5, 0.7]
[[variant]]
name = "limestone"
material = "limestone"
[[variant]]
name = "soft"
material = "limestone"
set = { kappa_p = 0.1, E = "1e-300MPa" }
"""


def _refused(argv, capsys, key, out, seconds):
    t0 = time.monotonic()
    assert cli.main(argv) == 2
    took = time.monotonic() - t0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert key in err, err
    assert not out.exists(), sorted(p.name for p in out.iterdir())
    assert took < seconds, f"refused after {took:.1f} s"
    return err


def test_more_workers_than_cores_are_refused_with_their_cost(write, tmp_path, capsys):
    out = tmp_path / "out"
    err = _refused([str(write(fake_study())), "--out", str(out), "--workers", "1000"], capsys,
                   "--workers = 1000", out, 30)
    assert f"[1, {runner.cores()}]" in err and "no faster" in err and "GiB of memory" in err
    # the same bound counts every task a worker runs at once
    _refused([str(write(fake_study())), "--out", str(out), "--threads-per-worker",
              str(runner.cores() + 1)], capsys, "--threads-per-worker", out, 30)


def test_an_unanswering_scheduler_is_refused_within_the_connect_timeout(write, tmp_path, capsys):
    out = tmp_path / "out"
    err = _refused([str(write(fake_study())), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1"],
                   capsys, "--scheduler", out, runner.CONNECT_TIMEOUT + 20)
    assert f"no answer within {runner.CONNECT_TIMEOUT:g} s" in err


def test_an_unresolvable_scheduler_host_is_refused_at_once(write, tmp_path, capsys):
    out = tmp_path / "out"
    err = _refused([str(write(fake_study())), "--out", str(out), "--scheduler",
                    "tcp://no-such-host.invalid:8786"], capsys, "--scheduler", out, 20)
    assert "does not resolve" in err


def test_threads_beyond_the_cores_are_refused(write, tmp_path, capsys):
    n = runner.cores() + 1
    if n > 1024:
        pytest.skip("more cores than a study's threads may name")
    out = tmp_path / "out"
    text = fake_study(extra=f"threads = {n}")
    err = _refused([str(write(text)), "--out", str(out)], capsys, f"[study] threads = {n}", out, 30)
    assert f"[1, {n - 1}]" in err
    # also in a dry run, which checks what a run would
    _refused([str(write(text)), "--out", str(out), "--dry-run"], capsys, "[study] threads", out, 30)


def test_a_sample_beyond_the_memory_is_refused(write, tmp_path, capsys):
    out = tmp_path / "out"
    text = fake_study().replace("n = 100", "n = 1000000000000")
    err = _refused([str(write(text)), "--out", str(out)], capsys, "[study] n = 1000000000000", out, 30)
    assert "GiB" in err and "available" in err


def test_a_variant_whose_contact_quantities_overflow_is_named(write, tmp_path, capsys):
    out = tmp_path / "out"
    for extra in ([], ["--dry-run"]):
        _refused([str(write(SHEAR)), "--out", str(out)] + extra, capsys,
                 "[[variant]] soft: set.E", out, 60)
