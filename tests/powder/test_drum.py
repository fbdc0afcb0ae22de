"""The rotating drum test (adhesio.powder.drum): the surface analysis on constructed beds, and
small soft drums (150 particles of 1 cm, E = 1 MPa, Fr = 0.008): the angle of a frictional
cohesionless bed, the drum's rotation, the angle with a constant adhesion, resume, refusals."""
from __future__ import annotations

import math

import numpy as np
import pytest

from adhesio.powder.drum import (FILL_RISE, DrumProtocol, DrumSpec, DrumTest, cohesive_index,
                                 fit_surface, observed_regime, regime_by_froude, segment_fill,
                                 surface_profile, validity)


# --------------------------------------------------------------------------- analysis alone
def _tilted_bed(angle_deg, D=0.1, d=0.004, seed=0):
    """Spheres filling the part of a disc below the line z = -tan(angle) x (a bed at rest)."""
    rng = np.random.default_rng(seed)
    g = np.arange(-0.5 * D, 0.5 * D, d)
    X, Z = np.meshgrid(g, g, indexing="ij")
    t = math.tan(math.radians(angle_deg))
    ok = (X ** 2 + Z ** 2 < (0.5 * D - d) ** 2) & (Z + 0.5 * d <= -t * X)
    x = np.column_stack([X[ok], rng.uniform(-1e-4, 1e-4, ok.sum()), Z[ok]])
    return x, np.full(len(x), 0.5 * d)


def test_fit_recovers_the_angle_of_a_constructed_surface():
    for a in (20.0, 35.0):
        x, r = _tilted_bed(a)
        c, h = surface_profile(x, r, 0.1, 0.004, 1.0, 0.001)
        fit = fit_surface(c, h, 0.6, 0.1)
        assert abs(fit["angle"] - a) < 2.5, (a, fit)
        assert fit["points"] >= 5
    # a flat bed: zero; the sign follows the slope
    x, r = _tilted_bed(-25.0)
    c, h = surface_profile(x, r, 0.1, 0.004, 1.0, 0.001)
    assert fit_surface(c, h)["angle"] < -20


def test_cohesive_index_is_the_mean_std_over_the_diameter():
    c = np.linspace(-0.04, 0.04, 21)
    rng = np.random.default_rng(1)
    base = -0.3 * c
    P = base + rng.normal(0.0, 1e-3, (400, len(c)))
    ci = cohesive_index(P, c, 0.1, middle=0.6)
    assert abs(ci - 1e-3 / 0.1) < 0.1e-3 / 0.1
    assert cohesive_index(np.tile(base, (5, 1)), c, 0.1) < 1e-15     # a still surface


def test_fill_and_regimes():
    assert segment_fill(0.0, 1.0) == pytest.approx(0.5)
    assert segment_fill(-1.0, 1.0) == pytest.approx(0.0)
    assert segment_fill(1.0, 1.0) == pytest.approx(1.0)
    assert [regime_by_froude(f) for f in (1e-5, 1e-3, 0.05, 0.5, 2.0)] == \
        ["slumping", "rolling", "cascading", "cataracting", "centrifuging"]
    assert observed_regime([30, 30.5, 29.8], [0.0, 0.01, 0.0], 0.9) == "rolling"
    assert observed_regime([30, 36, 29, 37], [0.0] * 4, 0.9) == "slumping"
    assert observed_regime([30, 30], [0.0] * 2, 0.2) == "slipping"
    assert observed_regime([30, 30], [0.06, 0.05], 0.9) == "cascading"


# --------------------------------------------------------------------------- small drums
SPEC = dict(n=150, d50=0.01, fill=0.45, depth=3.0, seed=3)
PROTO = dict(froude=0.008, turns=0.3, warmup=0.2, snapshots_per_turn=40, settle_time=1.0,
             checkpoint_every=4)


def _law(bond=0.0):
    from adhesio.powder.drum import bond_adhesion_work
    from adhesio.powder.models import build_model

    law, _, info = build_model("limestone", ["E=1MPa"], "hertz-mindlin", mu=0.5, mu_roll=0.1)
    if bond:
        w = bond_adhesion_work(law, bond, SPEC["d50"], 2500.0)
        law, _, info = build_model("limestone", ["E=1MPa"], "hertz-mindlin", mu=0.5, mu_roll=0.1,
                                   adhesion_work=repr(w))
    return law, info


def _run(out, bond=0.0, stop=None, resume=False):
    law, info = _law(bond)
    t = DrumTest(law, DrumSpec(**SPEC), DrumProtocol(**PROTO), out, vtk=False, model=info, stop=stop)
    t.run(resume=resume)
    return t


@pytest.fixture(scope="module")
def dry(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("drum") / "dry")


def test_frictional_cohesionless_bed_rolls_at_a_plausible_angle(dry):
    s = dry.results["stages"]["rotate"]
    assert dry.results["stages"]["fill"]["settled"]
    assert s["regime_by_froude"] == "rolling"
    assert 15.0 < s["angle"] < 45.0, s
    assert s["snapshots"] == 12
    # the fill measured from the surface height: the poured bed is looser than the packing
    # fraction the particle count assumes (0.60 for seed 3 against the nominal 0.45), and the
    # surface of 150 coarse particles moves by about a diameter (0.06 of the fill)
    assert 0.3 < s["fill"] < 0.75
    assert (dry.out / "snapshots.csv").exists() and (dry.out / "profiles.csv").exists()


def test_the_drum_turns_at_its_froude_number_and_carries_the_bed(dry):
    d = dry.drum
    sim = d.sim
    omega = math.sqrt(PROTO["froude"] * 9.81 / d.R)
    assert d.omega == pytest.approx(omega, rel=1e-12)
    assert d.omega ** 2 * d.R / 9.81 == pytest.approx(PROTO["froude"], rel=1e-12)
    # every wall (shell and caps) turns about +y at omega (motions: v, omega, centre)
    np.testing.assert_allclose(sim.meshes.motions[:, 3:6], [[0.0, omega, 0.0]] * 3, rtol=1e-12)
    # the shell's vertices are its reference turned by omega t about +y
    from adhesio.dem.geometry.mesh import axis_angle_matrix

    t = sim.meshes.time[0]
    R = axis_angle_matrix(np.array([0.0, 1.0, 0.0]), omega * float(t))
    np.testing.assert_allclose(sim.meshes.vertices(0), d.shell.vertices @ R.T, atol=1e-12)
    # the particles at the wall move with it (no slip of the bed)
    assert dry.results["stages"]["rotate"]["wall_speed_ratio"] > 0.7


def test_a_cohesive_bed_fills_the_drum_and_turns_with_its_adhesion(dry, tmp_path):
    """Bo = 8: poured with its adhesion, the 150 particles stuck into a heap under the insert
    region and only 104 were placed; the fill is of the law without adhesion (every particle
    placed, the bed settled), the rotation of the law with it."""
    t = _run(tmp_path / "wet", bond=8.0)
    d = t.drum
    f = t.results["stages"]["fill"]
    assert f["settled"] and d.sim.state.n == SPEC["n"]
    assert d.law.adhesion_work > 0 and d.model.materials[0] is d.law
    assert [m.adhesion_work for m in (d.fill_model.materials[0], d.fill_model.materials[1].material)] == [0.0, 0.0]
    assert d.fill_model.materials[0].mu == d.law.mu and d.fill_model.materials[0].E == d.law.E
    assert d.sim.model is d.model          # the rotation: the law with its adhesion
    assert t.results["stages"]["rotate"]["snapshots"] == 12
    # a cohesionless law fills with the rotation's own model (its results unchanged)
    assert dry.drum.fill_model is dry.drum.model
    # on the particles' own (adhesive) shell the cohesive bed is carried over the top: the
    # interface measured is the shell's (fill 0.99 against 0.56 at rest, flagged); on a shell
    # without adhesion it is not (0.70)
    wet = t.results["stages"]["rotate"]["fill"]
    assert wet > f["fill"] + FILL_RISE and "not the bed's free surface" in " ".join(validity(t.results)[0])
    law, info = _law(8.0)
    bare = DrumTest(law, DrumSpec(**dict(SPEC, wall_adhesion="none")), DrumProtocol(**PROTO),
                    tmp_path / "bare", vtk=False, model=info)
    bare.run()
    assert bare.results["stages"]["fill"]["fill"] == f["fill"]      # the same fill, bit for bit
    assert bare.results["stages"]["rotate"]["fill"] < wet - FILL_RISE
    assert bare.results["stages"]["rotate"]["wall_speed_ratio"] > 0.7


def test_the_caps_are_frictionless_and_the_shell_is_the_particles_law_by_default(dry):
    """The pairs with the walls are the walls' own contacts, not the engine's mixing of them
    with the particles' law (which averages the friction coefficients: "frictionless" caps
    of mu = 0.25, mu_roll = 0.05)."""
    from adhesio.contact.peers.hertz_mindlin import HM_MU, HM_MUR

    d = dry.drum
    p = d.model.params
    law = d.law
    assert law.mu == 0.5 and law.rolling_friction == 0.1
    assert p[0, 1, HM_MU] == law.mu and p[0, 1, HM_MUR] == law.rolling_friction      # the shell
    assert p[0, 2, HM_MU] == 0.0 and p[0, 2, HM_MUR] == 0.0                          # the caps
    assert d.wall is law


def _drum(**spec):
    from adhesio.powder.drum import Drum

    law, _ = _law(bond=8.0)
    return Drum(law, DrumSpec(**dict(SPEC, **spec)), DrumProtocol(**PROTO))


def test_the_shell_takes_its_own_friction_and_no_adhesion():
    from adhesio.contact.peers.hertz_mindlin import HM_ADH, HM_MU, HM_MUR

    same = _drum()
    p = same.model.params
    assert p[0, 0, HM_ADH] > 0 and p[0, 1, HM_ADH] == p[0, 0, HM_ADH] == p[0, 2, HM_ADH]
    bare = _drum(wall_adhesion="none", wall_friction=0.8)
    q = bare.model.params
    assert q[0, 0, HM_ADH] == p[0, 0, HM_ADH] and q[0, 0, HM_MU] == 0.5          # the particles'
    assert q[0, 1, HM_ADH] == 0.0 and q[0, 1, HM_MU] == 0.8 and q[0, 1, HM_MUR] == 0.1
    assert q[0, 2, HM_ADH] == 0.0 and q[0, 2, HM_MU] == 0.0 and q[0, 2, HM_MUR] == 0.0
    caps = _drum(wall_adhesion="none", wall_friction=0.8, caps="same").model.params
    assert caps[0, 2, HM_MU] == 0.8 and caps[0, 2, HM_ADH] == 0.0
    # the fill: no adhesion anywhere, the shell's friction kept
    f = bare.fill_model.params
    assert f[0, 0, HM_ADH] == 0.0 and f[0, 1, HM_ADH] == 0.0 and f[0, 1, HM_MU] == 0.8
    from adhesio.errors import ParameterError

    with pytest.raises(ParameterError, match="wall_friction"):
        DrumSpec(**dict(SPEC, wall_friction=-0.1))
    with pytest.raises(ParameterError, match="wall_adhesion"):
        DrumSpec(**dict(SPEC, wall_adhesion="half"))


def test_the_centre_angle_is_the_slope_of_the_mean_interface_at_the_axis():
    from adhesio.powder.drum import centre_angle, mean_interface

    D = 0.1
    c = np.linspace(-0.045, 0.045, 19)
    line = -math.tan(math.radians(35.0)) * c
    rng = np.random.default_rng(2)
    P = line + rng.normal(0.0, 5e-4, (200, len(c)))
    assert centre_angle(P, c, D) == pytest.approx(35.0, abs=0.5)
    # snapshots with a step in the middle (an avalanche's front): their own fits scatter,
    # the mean interface's slope at the axis is the mean of the two surfaces' slopes
    a, b = -math.tan(math.radians(30.0)) * c, -math.tan(math.radians(40.0)) * c
    Q = np.vstack([np.tile(a, (50, 1)), np.tile(b, (50, 1))])
    assert centre_angle(Q, c, D) == pytest.approx(math.degrees(math.atan(
        0.5 * (math.tan(math.radians(30.0)) + math.tan(math.radians(40.0))))), abs=1e-9)
    # only the bins within D/4 of the axis count: a toe and a plateau do not move it
    R = P.copy()
    R[:, np.abs(c) > 0.03] = 0.0
    assert centre_angle(R, c, D) == pytest.approx(35.0, abs=0.5)
    # a bin present in fewer than 80 % of the snapshots is left out of the mean
    S = np.tile(line, (10, 1))
    S[:3, 9] = np.nan
    assert math.isnan(mean_interface(S)[9]) and mean_interface(S)[8] == pytest.approx(line[8], rel=1e-12)
    assert math.isnan(centre_angle(S[:, :3], c[:3], D))                      # no bin at the axis


def test_the_centre_angle_of_a_rolling_bed_is_near_its_snapshot_angle(dry):
    s = dry.results["stages"]["rotate"]
    assert abs(s["angle_centre"] - s["angle"]) < 3 * max(s["angle_std"], 1.0), s


def test_a_folder_written_before_the_wall_options_resumes(dry, tmp_path):
    import json
    import shutil

    out = tmp_path / "old"
    shutil.copytree(dry.out, out)
    res = json.loads((out / "results.json").read_text())
    for k in ("wall_friction", "wall_adhesion"):
        del res["spec"][k]
    (out / "results.json").write_text(json.dumps(res))
    t = _run(out, resume=True)
    assert np.array_equal(t.drum.sim.state.x, dry.drum.sim.state.x)
    res["spec"]["wall_friction"] = 0.9
    (out / "results.json").write_text(json.dumps(res))
    from adhesio.errors import ParameterError

    with pytest.raises(ParameterError, match="--resume"):
        _run(out, resume=True)


def test_resume_is_exact(dry, tmp_path):
    from adhesio.dem.operations import StopRequested

    calls = []

    def stop():
        calls.append(1)
        if len(calls) == 2:          # after the fill and the first block of snapshots
            raise StopRequested(15)

    out = tmp_path / "cut"
    with pytest.raises(StopRequested):
        _run(out, stop=stop)
    t = _run(out, resume=True)
    assert (out / "snapshots.csv").read_text() == (dry.out / "snapshots.csv").read_text()
    assert np.array_equal(t.drum.sim.state.x, dry.drum.sim.state.x)


@pytest.mark.parametrize("argv,option", [
    (["--froude", "-0.1"], "--froude"), (["--froude", "1.5"], "--froude"),
    (["--fill", "0.95"], "--fill"), (["--depth", "1"], "--depth"), (["--turns", "0"], "--turns"),
    (["--d50", "2"], "--d50"), (["--bond", "-1"], "--bond"), (["--n", "5"], "--n"),
    (["--model", "tomas2007", "--bond", "2"], "--bond"),
    (["--bond", "1", "--adhesion-work", "0.1J/m^2"], "--bond"),
    (["--wall-friction", "-0.5"], "--wall-friction"), (["--wall-friction", "20"], "--wall-friction"),
    (["--wall-adhesion", "half"], "--wall-adhesion")])
def test_bad_options_are_refused_in_one_line(argv, option, tmp_path, capsys):
    from adhesio.powder.cli import main

    assert main(["drum", *argv, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- the study kind
def test_the_drum_study_summary_counts_an_invalid_realisation_without_averaging_it():
    from adhesio.powder.drum import describe_summary, summarise, summary_of

    def run(angle, ratio=0.95, ci=0.01, snapshots=12, settled=True, fill=0.45):
        return {"drum": summary_of({
            "spec": {"d50": 0.01}, "protocol": {"froude": 0.008, "turns": 0.3, "snapshots_per_turn": 40},
            "drum": {"diameter": 0.1}, "model": {"bond": 0.0},
            "stages": {"fill": {"settled": settled, "v_max": 0.5, "fill": 0.47},
                       "rotate": {"snapshots": snapshots, "angle": angle, "angle_std": 1.0,
                                  "angle_sem": 0.5, "angle_centre": angle + 1.0,
                                  "cohesive_index": ci, "wall_speed_ratio": ratio,
                                  "fill": fill, "regime": "slipping" if ratio < 0.5 else "rolling",
                                  "regime_by_froude": "rolling"}}})}

    res = {"seed1": run(30.0), "seed2": run(32.0, ci=0.02), "seed3": run(10.0, ratio=0.2),
           "seed4": run(math.nan, snapshots=5, settled=False)}
    assert res["seed1"]["drum"]["valid"] and res["seed1"]["drum"]["D_over_d50"] == pytest.approx(10)
    assert res["seed4"]["drum"]["angle"] is None                   # NaN is never a JSON number
    # a cohesive bed carried over the top on an adhesive shell: the "surface" is the shell's
    stuck = run(0.3, fill=0.87)["drum"]
    assert not stuck["valid"] and "not the bed's free surface" in stuck["flags"][0]
    assert run(30.0, fill=0.47 + 0.14)["drum"]["valid"]
    s = summarise(res)
    assert s["n"] == 4 and s["n_valid"] == 2
    assert s["angle_mean"] == pytest.approx(31.0) and s["angle_min"] == 30.0 and s["angle_max"] == 32.0
    assert s["angle_std"] == pytest.approx(math.sqrt(2))
    assert s["angle_ci95"] == pytest.approx(12.706 * math.sqrt(2) / math.sqrt(2), rel=1e-3)
    assert s["cohesive_index_mean"] == pytest.approx(0.015) and s["angle_sem_mean"] == 0.5
    # the centre angle over the valid realisations only (the slipping seed3's 11 deg left out)
    assert s["angle_centre_mean"] == pytest.approx(32.0) and s["angle_centre_min"] == 31.0
    assert s["angle_centre_ci95"] == pytest.approx(s["angle_ci95"])
    assert s["regimes"] == ["rolling x3", "slipping x1"] and s["regime_by_froude"] == "rolling"
    (f3, f4) = s["flags"]
    assert f3.startswith("seed3: the bed slips on the wall") and "0.20" in f3
    assert f4.startswith("seed4: ") and "5 of 12 snapshots" in f4 and "no angle fitted" in f4
    assert s["notes"] == ["seed4: the fill did not settle (v_max 0.5 m/s)"]
    text = describe_summary(s)
    assert "31 ± 13 deg" in text and "2 of 4 valid" in text and "invalid seed3" in text
    assert "at the centre of the mean interface 32 ± 13 deg" in text
    json_ok = __import__("json").dumps(s, allow_nan=False)         # flat JSON values
    assert "NaN" not in json_ok
    assert summarise({})["n"] == 0 and describe_summary(summarise({})) == "  no realisation finished"


def test_the_study_sample_carries_a_froude_number_for_its_variant():
    from adhesio.errors import ParameterError
    from adhesio.powder.drum import DrumSample

    s = DrumSample(**SPEC, froude=0.004)
    assert s.spec() == DrumSpec(**SPEC) and type(s.spec()) is DrumSpec
    p = DrumProtocol(**PROTO)
    assert s.protocol(p) == DrumProtocol(**dict(PROTO, froude=0.004))
    assert DrumSample(**SPEC).protocol(p) is p                    # none: the protocol's own
    with pytest.raises(ParameterError, match="froude"):
        DrumSample(**SPEC, froude=1.2)
    with pytest.raises(ParameterError, match="fill"):
        DrumSample(**dict(SPEC, fill=0.9))


DRUM_STUDY = """[study]
name = "drums"
test = "drum"
model = "hertz-mindlin"
n = 150
seeds = [1, 2]
[sample]
d50 = "1cm"
fill = 0.45
depth = 3.0
[protocol]
turns = 0.3
warmup = 0.2
settle_time = 1.0
checkpoint_every = 4
[[variant]]
name = "Fr0.008"
material = "limestone"
set = { E = "1MPa" }
mu = 0.5
mu_roll = 0.1
sample = { froude = 0.008 }
"""


class _Deadline:
    """A bound on the wall time of a block (SIGALRM in the main thread: a stuck cluster fails
    the test instead of hanging the session)."""

    def __init__(self, seconds):
        self.seconds = seconds

    def __enter__(self):
        import signal

        def expire(*_):
            raise TimeoutError(f"the study ran longer than {self.seconds} s")

        self._old = signal.signal(signal.SIGALRM, expire)
        signal.alarm(self.seconds)

    def __exit__(self, *exc):
        import signal

        signal.alarm(0)
        signal.signal(signal.SIGALRM, self._old)
        return False


def test_the_drum_study_kind_on_a_local_cluster(tmp_path, capsys):
    import csv
    import json

    from adhesio.study import cli
    from adhesio.study import tasks as T

    study = tmp_path / "drums.toml"
    study.write_text(DRUM_STUDY)
    out = tmp_path / "out"
    with _Deadline(900):
        assert cli.main([str(study), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "2 task(s) run, 0 finished before, 0 failed" in text and "dynamic angle" in text
    for seed in (1, 2):
        r = T.read_result(out, f"Fr0.008-seed{seed}")["drum"]
        # the variant's froude replaced the protocol's (the default 0.01)
        assert r["froude"] == 0.008 and r["regime_by_froude"] == "rolling" and r["snapshots"] == 12
        assert r["D_over_d50"] > 5 and r["bond"] == 0.0
        assert (out / "tasks" / f"Fr0.008-seed{seed}" / "test" / "checkpoints" / "rotate.h5").exists()
    s = json.loads((out / "summary.json").read_text())["variants"]["Fr0.008"]["summary"]
    assert s["n"] == 2 and s["n_valid"] + len(s["flags"]) == 2
    assert s["n_valid"] == 2 and 15.0 < s["angle_mean"] < 45.0 and s["angle_ci95"] > 0, s
    rec = json.loads((out / "study.json").read_text())["variants"]["Fr0.008"]["sample"]
    assert rec["d50"] == pytest.approx(0.01) and rec["n"] == 150 and rec["froude"] == 0.008
    (line,) = list(csv.DictReader(open(out / "summary.csv")))
    assert line["variant"] == "Fr0.008" and line["n"] == "2" and float(line["angle_ci95"]) > 0


@pytest.mark.parametrize("old,new,key,words", [
    ("turns = 0.3", "turns = 0.3\nspin = 3", "[protocol] spin", "froude"),   # the fields named
    ("turns = 0.3", "turns = 0.3\nfroude = 1.5", "[protocol] froude", "(0, 1)"),  # the range
    ("n = 150", "n = 150\nsigma_pre = [\"5kPa\"]", "[study] sigma_pre", "not for test drum")])
def test_a_bad_drum_protocol_key_is_refused_naming_it(old, new, key, words, tmp_path, capsys):
    from adhesio.study import cli

    study = tmp_path / "bad.toml"
    study.write_text(DRUM_STUDY.replace(old, new))
    assert cli.main([str(study), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and words in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "o").exists()
