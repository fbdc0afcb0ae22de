"""adhesio test wall: Jenike's wall friction test in DEM (adhesio.powder.wall).

One small run (150 cohesionless Hertz-Mindlin spheres of 1 mm sliding on a rigid flat wall of
friction coefficient 0.2, at 8 and 4 kPa; about 10 s) from the command line, checked against
what a flat wall must give: every particle-wall contact has its normal along z, so the wall's
shear force is at most mu_w times its normal force (tau_w / sigma_w <= mu_w), and it reaches it
when the whole contact area slides; cohesionless spheres have no adhesion to the wall (the
locus passes through the origin).  Then the design of a hopper reads the test's phi_x.  Two
runs of a cohesive Tomas material (about 9 s each): the adhesion to the wall is the locus's
intercept, mu_w times the same adhesive pull on both walls.  The cell's construction (the wall,
its material, the rows that meet nothing) is checked without a run."""
import json
import math

import pytest

from adhesio import dem
from adhesio.errors import ParameterError
from adhesio.powder import wall as W
from adhesio.powder.cli import main
from adhesio.powder.sample import CellSpec

MU_W = 0.2
ARGV = ["wall", "--model", "hertz-mindlin", "--set", "d=1mm", "--set", "E=1GPa", "--n", "150",
        "--sigma-ln", "0.1", "--seed", "3", "--sigma-w", "4kPa,8kPa", "--wall-friction", str(MU_W),
        "--inertial-number", "1e-2", "--threads", "1", "--no-vtk", "--quiet"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("wall") / "w"
    assert main(ARGV + ["--out", str(out)]) == 0
    return out, json.loads((out / "results.json").read_text())


def test_the_run_writes_its_folder_and_the_locus(run, capsys):
    out, res = run
    for f in ("results.json", "table.csv", "wall_yield_locus.png"):
        assert (out / f).stat().st_size > 0
    assert res["spec"]["cell"] == "wall" and res["spec"]["wall"] == {"material": "rigid", "friction": MU_W}
    assert res["protocol"]["sigma_w"] == [8e3, 4e3]          # run from the largest down
    assert set(res["stages"]) == {"prep", "w0", "w1"}
    assert (out / "table.csv").read_text().count("\n") == 1 + 2


def test_sliding_on_a_flat_wall_obeys_its_coulomb_bound(run):
    _, res = run
    loc = res["wall_locus"]
    assert loc["n_valid"] == 2
    for p in loc["points"]:
        assert p["valid"] and p["steady"], p["reasons"]
        # the servo holds sigma_w; the sample slides on the wall as a block: the contact points
        # on the wall move with the lid (measured 1.00, 0.98), the powder neither shears nor rolls
        assert p["sigma_w"] == pytest.approx(p["sigma_w_target"], rel=0.02)
        assert p["wall_slip"] > 0.9
        # tau_w / sigma_w <= mu_w: a bound of the flat wall, reached (within 5 %) when the
        # contacts slide (measured: 0.200 and 0.200)
        assert 0.95 * MU_W < p["tau_w"] / p["sigma_w"] <= 1.01 * MU_W
        assert p["phi_x"] == pytest.approx(math.degrees(math.atan2(p["tau_w"], p["sigma_w"])))
    fit = loc["fit"]
    # cohesionless: no adhesion to the wall, the locus through the origin (measured 0.4 Pa)
    assert abs(fit["tau_adhesion"]) < 0.02 * 8e3
    assert fit["phi_w"] == pytest.approx(math.degrees(math.atan(MU_W)), abs=0.6)
    best = max(loc["points"], key=lambda p: p["phi_x"])
    assert loc["phi_x_design"] == best["phi_x"] and loc["sigma_w_of_design"] == best["sigma_w"]


def test_a_finished_run_resumed_repeats_nothing(run):
    out, res = run
    steps = {k: v["steps_total"] for k, v in res["stages"].items()}
    assert main(ARGV + ["--out", str(out), "--resume"]) == 0
    again = json.loads((out / "results.json").read_text())
    assert {k: v["steps_total"] for k, v in again["stages"].items()} == steps
    assert again["wall_locus"] == json.loads(json.dumps(res["wall_locus"]))
    # another wall is another test: refused
    other = [a if a != str(MU_W) else "0.3" for a in ARGV]
    assert main(other + ["--out", str(out), "--resume"]) == 2


def test_hopper_design_takes_phi_x_from_the_wall_test(run, tmp_path, capsys):
    from adhesio.cli import main as adhesio_main

    out, res = run
    rows = []
    for s1, sc, pe in ((4e3, 1.6e3, 40.0), (9e3, 2.6e3, 38.0), (18e3, 4.4e3, 36.0)):
        r = {"sigma_pre": s1 / 2}
        for k, v in (("sigma_1", s1), ("sigma_c", sc), ("phi_e", pe), ("rho_bulk", 1500.0)):
            r.update({f"{k}_mean": v, f"{k}_std": 0.05 * v, f"{k}_n": 5})
        rows.append(r)
    study = tmp_path / "st"
    study.mkdir()
    (study / "summary.json").write_text(json.dumps({"variants": {"v": {"rows": rows}}}))
    phi = res["wall_locus"]["phi_x_design"]
    for source in (str(out), str(out / "results.json")):
        assert adhesio_main(["design", "hopper", str(study), "--wall-study", source,
                             "--samples", "0", "--json"]) == 0
        d = json.loads(capsys.readouterr().out)["designs"][0]
        assert d["phi_x"] == pytest.approx(phi, rel=1e-12)
        assert d["phi_x_source"]["wall_study"].endswith("results.json")
    # the same design as with the angle typed in
    assert adhesio_main(["design", "hopper", str(study), "--wall-friction-angle", f"{phi!r}deg",
                         "--samples", "0", "--json"]) == 0
    typed = json.loads(capsys.readouterr().out)["designs"][0]
    assert typed["B_c"] == pytest.approx(d["B_c"], rel=1e-9) and typed["theta"] == pytest.approx(d["theta"])


@pytest.mark.parametrize("extra, word", [
    (["--wall-material", "glass"], "--wall-material"),
    (["--wall-friction", "-0.1"], "--wall-friction"),
    (["--wall-friction", "x"], "--wall-friction"),
    (["--wall-adhesion", "some"], "--wall-adhesion"),
    (["--sigma-w", "5kPa"], "--sigma-w"),                  # one stress is no locus
    (["--sigma-w", "5,2"], "--sigma-w"),                   # no unit
    (["--sigma-w", "5kPa,5kPa"], "--sigma-w"),
    (["--cell", "periodic"], "unrecognized arguments"),   # the wall test has its own cell
])
def test_bad_input_is_one_line_exit_2(extra, word, tmp_path, capsys):
    argv = [a for a in ARGV]
    for opt, val in zip(extra[::2], extra[1::2]):
        if opt in argv:
            argv[argv.index(opt) + 1] = val
        else:
            argv += [opt, val]
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err
    assert not (tmp_path / "o").exists()


def test_the_cell_has_a_flat_wall_where_its_bottom_layer_was():
    hm = dem.HertzMindlin(E=1e9, nu=0.25, mu=0.5, restitution=0.5)
    spec = CellSpec(n=150, d50=1e-3, seed=3, sigma_ln=0.1)
    rigid = W.WallCell(hm, spec, threads=1, wall=W.WallSpec("rigid", 0.2))
    soft = W.WallCell(hm, spec, threads=1, wall=W.WallSpec("particle"))
    for c in (rigid, soft):
        blk, b, t = c.rows()
        st = c.sim.state
        # the wall: the plane at the top of the layer it replaces, below every bulk particle
        assert c.sim.wall_position(0)[2] == c.wall_z
        assert float((st.x[blk, 2] - st.radius[blk]).min()) > c.wall_z
        # the bottom layer's rows: on the wall plane, of a material that meets nothing, so
        # the height is the lid's distance from the wall
        assert set(st.material[b].tolist()) == {3}
        assert all(c.model.law(3, k) is None for k in range(4))
        assert c.height() == pytest.approx(float(st.x[t, 2].mean()) - c.wall_z, rel=1e-12)
        assert c.model.law(0, 2).name == "hertz-mindlin" and c.model.law(1, 2) is None
    # rigid: the particle takes the whole overlap; a wall of the particles' constants half
    assert rigid.model.arm[0, 2] == 1.0 and soft.model.arm[0, 2] == 0.5
    # the rigid wall's contacts are the stiffest: they set the time step
    assert rigid.sim.dt < soft.sim.dt


def test_wall_friction_replaces_the_laws_friction_coefficient():
    from adhesio.material import preset
    from adhesio.powder.sample import make_law

    hm = dem.HertzMindlin(E=1e9, nu=0.25, mu=0.5, restitution=0.5)
    assert W.with_friction(hm, 0.1).mu == 0.1 and W.with_friction(hm, None) is hm
    tomas = make_law(preset("limestone"), 0.1)
    assert W.with_friction(tomas, 0.3).material.mu_i == 0.3
    assert W.with_friction(tomas, 0.3).material.E1 == tomas.material.E1
    with pytest.raises(ParameterError, match="wall_friction"):
        W.WallSpec("rigid", -1.0)
    with pytest.raises(ParameterError, match="sigma_w"):
        W.WallProtocol(sigma_w=(5e3,))


def test_a_wall_without_adhesion_has_the_laws_other_constants():
    """``--wall-adhesion none``: the Tomas law's wall contact without F_H0 and kappa_p (so no
    load-dependent adhesion: kappa = 0), a work of adhesion of zero for Hertz-Mindlin; every
    other constant kept, and a bad value refused by name."""
    from adhesio.contact.tomas.adhesion import adhesion_force_linear
    from adhesio.material import preset
    from adhesio.powder.sample import make_law

    tomas = make_law(preset("limestone"), 0.1)
    bare = W.wall_law(tomas, 0.3, "none")
    assert bare.material.F_H0 == 0.0 and bare.material.kappa == 0.0
    assert tomas.material.F_H0 > 0 and tomas.material.kappa > 0
    assert bare.material.mu_i == 0.3 and bare.material.E1 == tomas.material.E1
    assert bare.material.p_f == tomas.material.p_f
    # no adhesion at any pre-consolidation (Eq. 17), where the particles' law has some
    for fn in (1e-8, 1e-7):
        m0, m1 = bare.material, tomas.material
        assert adhesion_force_linear(fn, m0.F_H0, m0.kappa) == 0.0 < adhesion_force_linear(fn, m1.F_H0, m1.kappa)
    assert W.wall_law(tomas) is tomas and W.wall_law(tomas, None, "same") is tomas
    hm = dem.HertzMindlin(E=1e9, nu=0.25, mu=0.5, restitution=0.5, adhesion_work=0.1)
    assert W.without_adhesion(hm).adhesion_work == 0.0 and W.without_adhesion(hm).mu == 0.5
    with pytest.raises(ParameterError, match="wall_adhesion"):
        W.WallSpec("rigid", 0.3, "zzz")
    # the record of a wall with the law's adhesion is that of a folder written before the option
    assert W.WallSpec("rigid", 0.3).as_dict() == {"material": "rigid", "friction": 0.3}
    assert W.WallSpec("rigid", 0.3, "none").as_dict()["adhesion"] == "none"


@pytest.fixture(scope="module")
def cohesive(tmp_path_factory):
    """A coarse, soft cohesive Tomas material (test_shear's: 1 mm, E = 1 GPa, F_H0 = 0.5 mN,
    kappa_p = 0.3) on two smooth rigid walls, mu_w = 0.05 and 0.1, at 8, 4, 2 kPa (about 9 s
    each)."""
    from adhesio.material import TomasMaterial

    m = TomasMaterial.equal_spheres(1e-3, 1e9, 0.25, C_H=1e-19, a0=0.4e-9, p_f=8e6, mu_i=0.5,
                                    kappa_A=5.0 / 6.0, F_H0_given=5e-4, kappa_p_given=0.3,
                                    name="cohesive-mm")
    spec = CellSpec(n=150, seed=3, sigma_ln=0.1)
    proto = W.WallProtocol(sigma_w=(8e3, 4e3, 2e3), inertial_number=1e-2)
    return {mu: W.WallTest(m, spec, proto, tmp_path_factory.mktemp(f"coh{mu}"),
                           wall=W.WallSpec("rigid", mu), threads=1, vtk=False).run()["wall_locus"]
            for mu in (0.05, 0.1)}


def test_adhesion_to_the_wall_is_the_intercept_of_the_locus(cohesive):
    """Sliding adhesive contacts on a flat wall: the friction acts on the normal load plus the
    adhesion, tau_w = mu_w (sigma_w + sigma_a), sigma_a the adhesive pull of the wall contacts
    per wall area (set by the load that flattened them, the largest sigma_w: the same at every
    point of the unloading).  So the locus's slope is mu_w and its intercept mu_w sigma_a, twice
    as large on the wall of twice the friction, with the same sigma_a (measured: slopes 0.0512
    and 0.1023, intercepts 0.67 and 1.30 kPa, sigma_a = 13.2 and 12.7 kPa).  The cohesionless
    spheres' locus passes through the origin (test above).

    sigma_a of one sample is set by the few wall contacts the largest load made, so the two
    walls' values scatter: over seeds 3-10 the ratio sigma_a(0.1)/sigma_a(0.05) was 0.96, 0.94,
    1.01, 1.05, 0.98, 1.02, 1.04, 1.27 (mean 1.03, standard deviation 0.10), and the same seed
    on another CPU gave 0.90.  The band [0.7, 1.4] holds that spread (three standard
    deviations) and still refuses the alternative that matters: an intercept that does not grow
    with mu_w (a ratio of 0.5)."""
    sa = {}
    for mu, loc in cohesive.items():
        assert loc["n_valid"] == 3, [p["reasons"] for p in loc["points"]]
        assert all(p["wall_slip"] > 0.9 for p in loc["points"])
        fit = loc["fit"]
        assert fit["slope"] == pytest.approx(mu, rel=0.06)
        assert fit["tau_adhesion"] > 0.05 * 8e3
        sa[mu] = fit["tau_adhesion"] / fit["slope"]
        # the largest angle is at the smallest sigma_w: the design's phi_x
        assert loc["sigma_w_of_design"] == min(p["sigma_w"] for p in loc["points"])
    assert 0.7 < sa[0.1] / sa[0.05] < 1.4, sa


def test_the_command_lines_wall_adhesion_choices_are_the_walls():
    """The parsers' literal (they import no engine module) is powder.wall's WALL_ADHESIONS, in
    every test that takes it."""
    import argparse

    from adhesio._cliargs import WALL_ADHESION_CHOICES
    from adhesio.powder import cli
    from adhesio.powder.wall import WALL_ADHESIONS

    assert tuple(WALL_ADHESION_CHOICES) == tuple(WALL_ADHESIONS)
    sub = next(a for a in cli._parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name in ("wall", "hopper", "drum"):
        (opt,) = [a for a in sub.choices[name]._actions if "--wall-adhesion" in a.option_strings]
        assert tuple(opt.choices) == tuple(WALL_ADHESIONS), name
