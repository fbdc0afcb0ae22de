"""Full disks, damaged checkpoints and torn or damaged output files: one line naming the file,
the checkpoints written before are kept, a damaged newest checkpoint falls back to the one
before (named), and what is resumed is still bitwise the uninterrupted run."""
from __future__ import annotations

import errno
import os
import shutil

import h5py
import numpy as np
import pytest

from adhesio.dem import io
from adhesio.dem.operations import read_energy_csv
from adhesio.errors import ParameterError

from .conftest import (SCENARIO, TOTAL, assert_same_outputs, assert_same_state, final_checkpoint,
                       one_line, outputs, run_cli, tree_digest)


def _copy(reference, tmp_path, upto):
    """The reference folder as a run killed just after step ``upto``'s checkpoint left it."""
    out = tmp_path / "out"
    shutil.copytree(reference / "out", out)
    for c in io.list_checkpoints(out):
        if io.checkpoint_step(c) > upto:
            c.unlink()
    (tmp_path / "s.toml").write_text(SCENARIO)
    return out


def _flip_byte_in(path, dataset):
    with h5py.File(path, "r") as f:
        off = f[dataset].id.get_offset()
    with open(path, "r+b") as fh:
        fh.seek(off + 3)
        b = fh.read(1)
        fh.seek(off + 3)
        fh.write(bytes([b[0] ^ 0x10]))


def test_disk_full_while_checkpointing(reference, tmp_path, capsys, monkeypatch):
    """ENOSPC half-way through the bytes of the checkpoint of step 150: exit 3, one line naming
    the file and the reason, the earlier checkpoints intact, no temp file left; after space is
    freed the resume is exact.  (A real full file system: test_full_disk.py.)"""
    (tmp_path / "s.toml").write_text(SCENARIO)
    out = tmp_path / "out"
    real = io.write_all

    def full(fd, data, path=None):
        try:
            target = "checkpoint_000000000150" in os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            target = False
        if target:
            os.write(fd, bytes(memoryview(data)[: len(data) // 2]))
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data, path)

    if not os.path.isdir("/proc/self/fd"):
        pytest.skip("needs /proc/self/fd to recognise the file written")
    monkeypatch.setattr(io.atomic, "write_all", full)
    assert run_cli(tmp_path / "s.toml", "--out", out) == 3
    line = one_line(capsys.readouterr().err)
    assert "No space left on device" in line and f"cannot write {out / 'checkpoint_000000000150.h5'}:" in line
    assert "checkpoints written before are kept (newest: checkpoint_000000000125.h5)" in line
    assert "free space and resume with --resume" in line
    monkeypatch.setattr(io.atomic, "write_all", real)
    for c in io.list_checkpoints(out):
        io.verify_checkpoint(c)
    assert not list(out.glob("*.tmp"))
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 0
    assert_same_state(final_checkpoint(out, TOTAL), final_checkpoint(reference / "out", TOTAL))
    assert_same_outputs(outputs(out), outputs(reference / "out"))


@pytest.mark.parametrize("dataset", ["state/x", "contacts/hist", "ledger/tally"])
def test_damaged_newest_checkpoint_falls_back_to_the_one_before(reference, tmp_path, capsys, dataset):
    out = _copy(reference, tmp_path, 250)
    _flip_byte_in(out / "checkpoint_000000000250.h5", dataset)
    with pytest.raises(ParameterError, match=f"dataset '{dataset}' fails its checksum"):
        io.read_checkpoint(out / "checkpoint_000000000250.h5")
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 0
    err = capsys.readouterr().err
    assert "checkpoint_000000000250.h5 is damaged" in err and "resuming from checkpoint_000000000225.h5" in err
    assert_same_state(final_checkpoint(out, TOTAL), final_checkpoint(reference / "out", TOTAL))
    assert_same_outputs(outputs(out), outputs(reference / "out"))


def test_damaged_attributes_and_truncated_files_are_refused(reference, tmp_path):
    out = _copy(reference, tmp_path, 250)
    cp = out / "checkpoint_000000000250.h5"
    with h5py.File(cp, "r+") as f:          # an RNG state or the meta edited behind our back
        f.attrs["meta"] = f.attrs["meta"].replace('"step": 250', '"step": 251')
    with pytest.raises(ParameterError, match="attributes .* fail their checksum"):
        io.read_checkpoint(cp)
    data = (out / "checkpoint_000000000225.h5").read_bytes()
    (out / "checkpoint_000000000225.h5").write_bytes(data[: len(data) // 2])
    with pytest.raises(ParameterError, match="checkpoint_000000000225.h5"):
        io.read_checkpoint(out / "checkpoint_000000000225.h5")


def test_no_intact_checkpoint_refuses_resume_and_changes_nothing(reference, tmp_path, capsys):
    out = _copy(reference, tmp_path, 250)
    for c in io.list_checkpoints(out):
        c.write_bytes(c.read_bytes()[:1000])
    before = tree_digest(out)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 2
    line = one_line(capsys.readouterr().err)
    assert "--resume" in line and "damaged" in line
    assert tree_digest(out) == before


def test_torn_energy_row_and_killed_temp_files(reference, tmp_path, capsys):
    """A run killed while writing energy.csv (a torn last row) and while writing a checkpoint
    (its temp file): the CSV still reads, the resume drops the torn row and the temp file, and
    the series is the reference's."""
    out = _copy(reference, tmp_path, 225)
    e = out / "energy.csv"
    lines = e.read_text().splitlines()
    keep = [ln for ln in lines[1:] if int(ln.split(",")[0]) <= 230]
    e.write_text("\n".join([lines[0], *keep]) + "\n" + "240,0.000")   # torn
    assert read_energy_csv(e)["step"][-1] == 230
    row = next(ln for ln in lines if ln.startswith("240,"))
    e.write_text("\n".join([lines[0], *keep]) + "\n" + row[:-2])   # cut in its last number
    assert read_energy_csv(e)["step"][-1] == 230                     # (which still parses)
    (out / "checkpoint_000000000250.h5.abc123.tmp").write_bytes(b"partial")
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 0
    assert not list(out.glob("*.tmp"))
    assert_same_outputs(outputs(out), outputs(reference / "out"))


def test_malformed_energy_row_names_file_and_line(tmp_path):
    e = tmp_path / "energy.csv"
    e.write_text("step,time,kinetic\n0,0.0,1.0\n10,x,2.0\n20,2.0,3.0\n")
    with pytest.raises(ParameterError, match=r"energy.csv.*line 3"):
        read_energy_csv(e)


def test_damaged_trajectory_refuses_resume_naming_it(reference, tmp_path, capsys):
    out = _copy(reference, tmp_path, 225)
    t = out / "trajectory.h5"
    t.write_bytes(t.read_bytes()[:2048])
    before = tree_digest(out)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 2
    line = one_line(capsys.readouterr().err)
    assert "trajectory" in line and str(t) in line
    assert tree_digest(out) == before
    with pytest.raises(ParameterError, match="trajectory.h5"):
        io.read_trajectory(t)
    assert np.isfinite(1.0)


@pytest.mark.parametrize("gone", ["vtk/particles_0000000100.vtu", "vtk/contacts_0000000000.vtu",
                                  "vtk/contacts.pvd", "energy.csv", "trajectory.h5"])
def test_resume_refuses_a_missing_file_it_extends(reference, tmp_path, capsys, gone):
    """A frame of the VTK series up to the checkpoint, a series or an output that the run
    had written by then: refused before anything is written, naming the file."""
    out = _copy(reference, tmp_path, 225)
    (out / gone).unlink()
    (out / "vtk" / "particles_0000000240.vtu").unlink()   # after the checkpoint: rewritten, fine
    before = tree_digest(out)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 2
    line = one_line(capsys.readouterr().err)
    assert str(out / gone) in line and "missing" in line
    assert tree_digest(out) == before


def test_resume_refuses_a_truncated_contact_file(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SCENARIO + "contacts_every = 20\n")
    out = tmp_path / "out"
    assert run_cli(tmp_path / "s.toml", "--out", out) == 0
    for c in io.list_checkpoints(out):
        if io.checkpoint_step(c) > 225:
            c.unlink()
    data = (out / "contacts.h5").read_bytes()
    (out / "contacts.h5").write_bytes(data[: len(data) * 2 // 3])
    before = tree_digest(out)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 2
    line = one_line(capsys.readouterr().err)
    assert str(out / "contacts.h5") in line and "truncated" in line
    assert tree_digest(out) == before


def test_resume_refuses_a_folder_named_like_a_checkpoint(reference, tmp_path, capsys):
    out = _copy(reference, tmp_path, 225)
    (out / "checkpoint_000000000250.h5").mkdir()
    before = tree_digest(out)
    assert run_cli(tmp_path / "s.toml", "--out", out, "--resume") == 2
    line = one_line(capsys.readouterr().err)
    assert str(out / "checkpoint_000000000250.h5") in line and "not a file" in line
    assert tree_digest(out) == before and (out / "checkpoint_000000000250.h5").is_dir()
