"""A real full disk: a small tmpfs, filled during the run so that it leaves N bytes free, for a
range of N, so that the write that fails is a different file, or the same file at a different
byte (its first page, its data, its end).  ``adhesio run`` and ``adhesio test shear`` run as
child processes (a crash inside HDF5 would take the test with it): exit status 3, one line on
stderr naming the file and "no space", no traceback, and every checkpoint written before still
verifies; after space is freed, ``adhesio run --resume`` is still bitwise the uninterrupted run.

Mounting a tmpfs needs root (CI containers run as root); elsewhere the tests are skipped, saying
why.  The fault injection that needs no mount is ``test_damage::test_disk_full_while_checkpointing``.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from adhesio.dem import io

from .conftest import (SCENARIO, TOTAL, assert_same_outputs, assert_same_state, final_checkpoint,
                       outputs, run_cli)

#: the child process: ``adhesio run`` (or ``adhesio test``) with the disk filled at a moment of
#: the run, leaving ``leave`` bytes free.  ``run``: at step ``at`` (an operation run after the
#: outputs of that step); ``test``: after the first stage of the shear test is on disk.
DRIVER = r"""
import functools, os, sys

disk, at, leave, cmd = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]


def fill():
    st = os.statvfs(disk)
    free = st.f_bavail * st.f_frsize
    fd = os.open(os.path.join(disk, "filler"), os.O_WRONLY | os.O_CREAT, 0o600)
    if free > leave:
        os.posix_fallocate(fd, 0, free - leave)
    os.close(fd)


if cmd == "run":
    from adhesio.dem import runner

    class Fill:
        trigger, done = 1, False

        def __call__(self, sim):
            if not self.done and sim.state.step >= at:
                self.done = True
                fill()

        def close(self):
            pass

    runner.run_scenario = functools.partial(runner.run_scenario, operations=[Fill()])
    sys.exit(runner.main(sys.argv[5:]))
else:
    from adhesio.powder import cli, shear

    finish = shear.ShearTest._finish

    def _finish(self, *a, **kw):
        finish(self, *a, **kw)
        if not getattr(self, "_filled", False):
            self._filled = True
            fill()

    shear.ShearTest._finish = _finish
    sys.exit(cli.main(sys.argv[5:]))
"""


@pytest.fixture
def disk(tmp_path):
    """A 16 MiB tmpfs mounted for the test (root only), unmounted after it."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        pytest.skip("a real full disk needs a tmpfs mounted by the test: run as root")
    d = tmp_path / "disk"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(d)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"mounting a tmpfs is not permitted here: {r.stderr.strip() or r.returncode}")
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


def _child(disk, at, leave, cmd, *args):
    return subprocess.run([sys.executable, "-c", DRIVER, str(disk), str(at), str(leave), cmd,
                           *map(str, args)], capture_output=True, text=True, timeout=600)


def _failed_write_line(r, out: Path) -> str:
    assert r.returncode == 3, (r.returncode, r.stderr[-3000:])
    assert "Traceback" not in r.stderr and "Segmentation" not in r.stderr, r.stderr[-3000:]
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr[-3000:]
    line = lines[0]
    assert "no space" in line.lower(), line
    named = line.split("cannot write ", 1)[1].split(":", 1)[0]
    assert Path(named).is_relative_to(out), line       # the file (not a temp file of it)
    assert ".tmp" not in named, line
    return line


def _no_temp_files(out: Path):
    assert not [p for p in out.rglob("*") if ".tmp" in p.name], list(out.rglob("*.tmp*"))


#: bytes left free, as multiples of a checkpoint's size (the tmpfs counts whole pages): the
#: failing write is the next energy row, the checkpoint at its first page, in its data or at
#: its end, or the VTK and trajectory frames after it
FRACTIONS = (0.0, 0.05, 0.5, 0.95, 1.0, 1.6)


def test_a_full_disk_at_any_byte_of_adhesio_runs_writes(reference, disk, capsys):
    """The disk fills after step 140 (checkpoints at 0, 25, ..., 125 on disk): whatever write
    meets it, exit 3 and one line; the earlier checkpoints verify, no temp file is left, and
    after space is freed the resume is the uninterrupted run."""
    ck = io.list_checkpoints(reference / "out")[0].stat().st_size    # (all of one size)
    failed = set()
    for k, f in enumerate(FRACTIONS):
        out = disk / f"out{k}"
        (disk / "s.toml").write_text(SCENARIO)
        r = _child(disk, 140, int(f * ck), "run", disk / "s.toml", "--out", out, "--quiet")
        line = _failed_write_line(r, out)
        failed.add(Path(line.split("cannot write ", 1)[1].split(":", 1)[0]).name)
        _no_temp_files(out)
        kept = io.list_checkpoints(out)
        assert kept and io.checkpoint_step(kept[0]) >= 125, line
        for c in kept:
            io.verify_checkpoint(c)
        assert f"newest: {kept[0].name}" in line and "free space and resume" in line
        (disk / "filler").unlink()
        assert run_cli(disk / "s.toml", "--out", out, "--resume") == 0
        capsys.readouterr()
        assert_same_state(final_checkpoint(out, TOTAL), final_checkpoint(reference / "out", TOTAL))
        assert_same_outputs(outputs(out), outputs(reference / "out"))
        for p in list(out.rglob("*"))[::-1]:     # room for the next case
            p.unlink() if p.is_file() else p.rmdir()
        out.rmdir()
    # the range of N reached more than one file, the checkpoint among them
    assert any(n.startswith("checkpoint_") for n in failed) and len(failed) > 1, failed


SHEAR = ["shear", "--n", "120", "--model", "hertz-mindlin", "--set", "d=1mm", "--set", "E=1GPa",
         "--sigma-pre", "5kPa", "--fractions", "none", "--inertial-number", "1e-2",
         "--threads", "1", "--quiet"]


@pytest.mark.parametrize("leave", [0, 24 * 1024, 96 * 1024])
def test_a_full_disk_in_adhesio_test_shear(disk, leave):
    """The disk fills when the preparation stage is on disk: the pre-shear's checkpoint, its
    series, its VTK file or results.json meets it.  Exit 3, one line; the preparation's
    checkpoint still verifies and results.json still records it."""
    out = disk / "shear"
    r = _child(disk, 0, leave, "test", *SHEAR, "--out", out)
    _failed_write_line(r, out)
    _no_temp_files(out)
    io.verify_checkpoint(out / "checkpoints" / "prep.h5")
    assert "prep" in json.loads((out / "results.json").read_text())["stages"]
