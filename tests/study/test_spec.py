"""The study file: every mistake is one line naming the key, exit code 2, nothing written."""
import json

import pytest

from adhesio.study import cli
from adhesio.study.spec import differences, extends, load_study
from helpers import fake_study

BASE = """[study]
name = "lime"
n = 100
seeds = [1, 2]
sigma_pre = ["2kPa", "5kPa"]
fractions = [0.3, 0.5, 0.7]
[protocol]
max_strain = 0.4
[[variant]]
name = "limestone"
material = "limestone"
set = { kappa_p = 0.1, E = "150GPa" }
"""


def test_a_good_file_is_read_in_si(write):
    s = load_study(write(BASE))
    assert s.protocol.sigma_pre == (2e3, 5e3) and s.protocol.fractions == (0.3, 0.5, 0.7)
    assert s.protocol.max_strain == 0.4 and s.seeds == (1, 2)
    (v,) = s.variants
    assert v.law.kappa_p == pytest.approx(0.1) and v.law.E1 == pytest.approx(150e9)
    assert s.sample_for("limestone", 2).seed == 2 and s.sample_for("limestone", 2).n == 100
    rec = s.record()
    assert rec["variants"]["limestone"]["law"]["kappa_p"] == pytest.approx(0.1)
    json.dumps(rec)                           # JSON-able


BAD = [
    (BASE.replace("seeds = [1, 2]", "seeds = []"), "[study] seeds"),
    (BASE.replace('name = "lime"', 'name = "lime"\ncolour = 3'), "[study] colour"),
    (BASE.replace('"2kPa"', '"2kg"'), "sigma_pre"),
    (BASE.replace("max_strain = 0.4", "max_strian = 0.4"), "[protocol] max_strian"),
    (BASE.replace("max_strain = 0.4", "max_strain = -1.0"), "[protocol] max_strain"),
    (BASE.replace("[protocol]", "[sample]\nrho = \"3 m\"\n[protocol]"), "[sample] rho"),
    (BASE.replace("[protocol]", "[sample]\nseed = 4\n[protocol]"), "[sample] seed"),
    (BASE.replace('E = "150GPa"', "E = 150"), "E"),
    (BASE.replace('kappa_p = 0.1', "kappa_q = 0.1"), "kappa_q"),
    (BASE.replace('material = "limestone"', 'material = "nothere.toml"'), "material"),
    (BASE.replace("[[variant]]", "[[variant]]\nmu = 0.3"), "mu"),
    (BASE.replace('n = 100', 'n = 5'), "[study] n"),
    (BASE.replace('fractions = [0.3, 0.5, 0.7]', 'fractions = [0.3, 1.5]'), "fractions"),
    (BASE.replace('n = 100\n', ''), "[study] n"),
    (BASE + '[[variant]]\nname = "limestone"\nmaterial = "limestone"\n', "[[variant]] name"),
    (BASE.replace('name = "lime"', 'name = "lime"\ntest = "compression"'), "[study] test"),
    (BASE.replace('name = "lime"', 'name = "lime"\ncell = "round"'), "[study] cell"),
    (BASE + "[extra]\nx = 1\n", "extra"),
    ("[study\nname=", "STUDY"),
]


@pytest.mark.parametrize("text, key", BAD)
def test_bad_study_files_are_one_line_and_write_nothing(write, tmp_path, capsys, text, key):
    out = tmp_path / "out"
    assert cli.main([str(write(text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert key in err, err
    assert not out.exists()


def test_bad_options_and_dry_run_write_nothing(write, tmp_path, capsys):
    p = write(BASE)
    out = tmp_path / "out"
    for argv, key in ((["--workers", "0"], "--workers"), (["--scheduler", "nowhere"], "--scheduler"),
                      (["--retries", "-1"], "--retries"),
                      (["--scheduler", "tcp://127.0.0.1:1", "--threads-per-worker", "2"], "--threads-per-worker")):
        assert cli.main([str(p), "--out", str(out)] + argv) == 2
        assert key in capsys.readouterr().err
    assert cli.main([str(p), "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert "2 tasks" in text and "limestone-seed1: to run" in text and not out.exists()
    # a folder that is not a study's is refused
    out.mkdir()
    (out / "x.txt").write_text("mine")
    assert cli.main([str(p), "--out", str(out)]) == 2
    assert "no study.json" in capsys.readouterr().err
    assert sorted(x.name for x in out.iterdir()) == ["x.txt"]


def test_a_changed_study_is_refused_naming_what_changed(write, tmp_path, capsys):
    p = write(fake_study(protocol="stage_time = 0.0"))
    out = tmp_path / "out"
    out.mkdir()
    rec = json.loads(json.dumps(load_study(p).record()))
    (out / "study.json").write_text(json.dumps(rec))
    p2 = write(fake_study(seeds=(1, 2, 4), protocol="stage_time = 0.0\ncohesion = 0.2"), "s2.toml")
    assert cli.main([str(p2), "--out", str(out), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "protocol.cohesion: 0.1 -> 0.2" in err and "seeds" in err
    assert (out / "study.json").read_text() == json.dumps(rec)
    diffs = differences(rec, json.loads(json.dumps(load_study(p2).record())))
    assert diffs == ["protocol.cohesion: 0.1 -> 0.2", "seeds: [1, 2, 3] -> [1, 2, 4]"]


def test_a_study_extended_by_seeds_runs_only_the_new_tasks(write, tmp_path, capsys):
    """A study file that only adds seeds continues its folder: the finished tasks are kept
    (not rerun, not rewritten), the new ones run, study.json records the new seeds; dropping
    or reordering seeds is still a changed study."""
    from adhesio.study import tasks as T

    out = tmp_path / "out"
    p = write(fake_study(seeds=(1, 2), protocol="stage_time = 0.0"))
    assert cli.main([str(p), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 0
    first = {s: (out / "tasks" / f"a-seed{s}" / "result.json").read_bytes() for s in (1, 2)}
    capsys.readouterr()
    p3 = write(fake_study(seeds=(1, 2, 3), protocol="stage_time = 0.0"), "s3.toml")
    assert extends(json.loads(json.dumps(load_study(p).record())),
                   json.loads(json.dumps(load_study(p3).record())))
    assert cli.main([str(p3), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 0
    cap = capsys.readouterr()
    assert "seeds [1, 2] -> [1, 2, 3]" in cap.err
    assert "1 task(s) run, 2 finished before" in cap.out
    for s in (1, 2):
        assert (out / "tasks" / f"a-seed{s}" / "result.json").read_bytes() == first[s]
    assert T.read_result(out, "a-seed3")["seed"] == 3
    assert json.loads((out / "study.json").read_text())["seeds"] == [1, 2, 3]
    for seeds in ((1, 3), (2, 1, 3), (1, 2)):     # fewer, reordered, or the old study again
        q = write(fake_study(seeds=seeds, protocol="stage_time = 0.0"), "q.toml")
        assert cli.main([str(q), "--out", str(out), "--dry-run"]) == 2
        assert "seeds" in capsys.readouterr().err


def test_a_study_extended_by_variants_runs_only_the_new_variants_tasks(write, tmp_path, capsys):
    """Adding variants (with or without seeds) continues a folder like appending seeds: the
    old variants' finished tasks are kept byte for byte and only the new tasks run; a variant
    removed or changed is a changed study, refused before anything is written.  Tasks are
    named by variant, so the same variants in another order are the same study."""
    from adhesio.study import tasks as T

    out = tmp_path / "out"
    p = write(fake_study(seeds=(1, 2), variants=("a",), protocol="stage_time = 0.0"))
    assert cli.main([str(p), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 0
    first = {s: (out / "tasks" / f"a-seed{s}" / "result.json").read_bytes() for s in (1, 2)}
    capsys.readouterr()
    p2 = write(fake_study(seeds=(1, 2, 3), variants=("a", "b"), protocol="stage_time = 0.0"),
               "s2.toml")
    assert cli.main([str(p2), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 0
    cap = capsys.readouterr()
    assert "seeds [1, 2] -> [1, 2, 3]; variants added: b; the finished tasks are kept" in cap.err
    assert "4 task(s) run, 2 finished before" in cap.out
    for s in (1, 2):
        assert (out / "tasks" / f"a-seed{s}" / "result.json").read_bytes() == first[s]
    assert {T.read_result(out, f"b-seed{s}")["seed"] for s in (1, 2, 3)} == {1, 2, 3}
    assert list(json.loads((out / "study.json").read_text())["variants"]) == ["a", "b"]
    before = (out / "study.json").read_bytes()
    changed = fake_study(seeds=(1, 2, 3), variants=("a", "b", "c"),
                         protocol="stage_time = 0.0").replace(
        'name = "a"\nmaterial = "limestone"\n', 'name = "a"\nmaterial = "limestone"\n'
        'set = { kappa_p = 0.1 }\n')
    same = write(fake_study(seeds=(1, 2, 3), variants=("b", "a"), protocol="stage_time = 0.0"),
                 "same.toml")
    assert cli.main([str(same), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 0
    assert "0 task(s) run, 6 finished before" in capsys.readouterr().out
    for text, key in ((fake_study(seeds=(1, 2, 3), variants=("a",),
                                  protocol="stage_time = 0.0"), "variants.b"),
                      (changed, "variants.a")):
        q = write(text, "q.toml")
        assert cli.main([str(q), "--out", str(out), "--workers", "1", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and key in err, err
    assert (out / "study.json").read_bytes() == before
    assert sorted(d.name for d in (out / "tasks").iterdir()) == sorted(
        f"{v}-seed{s}" for v in "ab" for s in (1, 2, 3))


def test_report_aggregates_what_is_finished_and_runs_nothing(write, tmp_path, capsys):
    """--report on a started study: the finished tasks' statistics, the others counted as
    interrupted or not started, the summary files written; no task is run, no task folder
    touched.  On a folder that holds no study it is refused in one line, nothing written."""
    from adhesio.study import tasks as T

    out = tmp_path / "out"
    p = write(fake_study(seeds=(1, 2), protocol="stage_time = 0.0"))
    assert cli.main([str(p), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 0
    capsys.readouterr()
    (out / "summary.json").unlink()
    grown = write(fake_study(seeds=(1, 2, 3, 4), protocol="stage_time = 0.0"), "g.toml")
    (out / "tasks" / "a-seed3.run-x").mkdir()       # an interrupted attempt
    listing = sorted(p.name for p in (out / "tasks").iterdir())
    record = (out / "study.json").read_bytes()
    assert cli.main([str(grown), "--out", str(out), "--report", "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "a: 2 of 4 realisations finished (missing: a-seed3, a-seed4)" in text
    assert "2 of 4 task(s) finished, 1 interrupted or running, 1 not started" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variants"]["a"]["finished"] == 2
    assert summary["variants"]["a"]["missing"] == ["a-seed3", "a-seed4"]
    assert sorted(p.name for p in (out / "tasks").iterdir()) == listing
    assert (out / "study.json").read_bytes() == record        # the folder's study is unchanged
    assert T.read_result(out, "a-seed3") is None
    for where in (tmp_path / "nothing", tmp_path / "empty"):
        if where.name == "empty":
            where.mkdir()
        assert cli.main([str(p), "--out", str(where), "--report"]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "--out" in err and "study.json" in err
        assert not where.exists() or not any(where.iterdir())
    assert cli.main([str(p), "--out", str(out), "--report", "--dry-run"]) == 2
    assert "--report" in capsys.readouterr().err
