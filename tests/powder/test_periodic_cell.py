"""The wall-free periodic cell: Lees-Edwards shear, the period along z servo-controlled."""
import json
import math

import numpy as np
import pytest

from adhesio.errors import ParameterError
from adhesio.powder import sample as S
from adhesio.powder import shear as H
from adhesio.powder.periodic import PeriodicCell, cell_class

# sigma_ln = 0.1: with the default 0.2 the largest particle sets a wider lattice and a periodic
# cell needs about 240 particles (its period along z >= 3 interaction ranges)
SPEC = S.CellSpec(n=160, d50=1e-3, seed=3, sigma_ln=0.1)
PROTO = H.ShearProtocol(sigma_pre=(5e3, 10e3), fractions=(0.3, 0.6), inertial_number=1e-2)


@pytest.fixture(scope="module")
def periodic(hm_glass, tmp_path_factory):
    out = tmp_path_factory.mktemp("periodic")
    res = H.ShearTest(hm_glass, SPEC, PROTO, out, threads=1, vtk=False, cell="periodic").run()
    return res, out


def test_cell_is_the_bulk_alone_in_a_periodic_box(hm_glass):
    cell = PeriodicCell(hm_glass, SPEC, sigma_max=5e3, threads=1)
    sim = cell.sim
    assert sim.periodic == (True, True, True)
    assert sim.state.n == SPEC.n and cell.boundary_mask().sum() == 0
    assert cell.height() == pytest.approx(sim.box_height)
    assert cell.volume() == pytest.approx(cell.width ** 2 * sim.box_height)
    # the start is the layered cell's bulk (same seeded diameters and lattice)
    layered = S.Cell(hm_glass, SPEC, sigma_max=5e3, threads=1)
    np.testing.assert_allclose(np.sort(sim.state.radius), np.sort(layered.state.radius[:SPEC.n]))
    assert cell.width == pytest.approx(layered.width)
    with pytest.raises(ParameterError, match="boundary layers"):
        cell.boundary_forces()


def test_too_few_particles_for_a_periodic_cell_are_refused(hm_glass):
    with pytest.raises(ParameterError) as exc:
        PeriodicCell(hm_glass, S.CellSpec(n=120, d50=1e-3, seed=3, sigma_ln=0.1))
    assert exc.value.name == "n" and "periodic" in str(exc.value)
    with pytest.raises(ParameterError, match="cell"):
        cell_class("walls")


@pytest.mark.numerics
def test_steady_friction_angle_of_frictional_spheres_without_walls(periodic):
    """mu = 0.5 spheres without rolling resistance: mu_macro ~ 0.35-0.4 (19-22 deg) in the
    literature (GDR MiDi 2004; Chialvo et al. 2012).  Measured here: 20-24 deg."""
    res, _ = periodic
    assert len(res["loci"]) == 2
    for d in res["loci"]:
        assert d["steady"]
        assert 15.0 < d["phi_st"] < 28.0
        assert abs(d["tau_c"]) < 0.15 * d["tau_pre"]
        # cohesionless: sigma_c ~ 0.  With tau_c ~ 0 the pre-shear point lies on its locus
        # within the scatter of two-point loci, and where it lies above (the last bits of a
        # trajectory differ between CPUs) the construction is flagged, with no circle
        if math.isfinite(d["sigma_1"]):
            assert d["sigma_c"] < 0.1 * d["sigma_1"]
        else:
            # (its two-point loci are flagged as such by design: PROTO has two fractions)
            assert not d["valid"] and any("above its locus" in r for r in d["reasons"]), d["reasons"]
            assert all("above its locus" in r or "from 2 points" in r for r in d["reasons"]), d["reasons"]


def test_box_servo_holds_the_normal_stress(periodic):
    res, out = periodic
    for name, st in res["stages"].items():
        if name == "prep":
            assert st["converged"]
            continue
        # measured: within 0.5 % (pre-shear) and 1 % (shear to failure)
        assert st["sigma"] == pytest.approx(st["sigma_target"], rel=0.03), name
        assert st["status"] in (("steady",) if name.startswith("pre") else ("peak", "plateau"))
    # the series' sigma_now is the instantaneous cell stress, szz the same tensor: equal
    import csv
    with open(out / "series" / "pre0.csv") as f:
        rows = list(csv.DictReader(f))
    assert all(float(r["szz"]) == pytest.approx(float(r["sigma_now"]), rel=1e-12) for r in rows)
    assert json.loads((out / "results.json").read_text())["spec"]["cell"] == "periodic"


@pytest.mark.numerics
def test_resume_refuses_a_folder_of_the_other_cell(periodic, hm_glass):
    _, out = periodic
    with pytest.raises(ParameterError, match="resume"):
        H.ShearTest(hm_glass, SPEC, PROTO, out, threads=1, vtk=False).run(resume=True)
    again = H.ShearTest(hm_glass, SPEC, PROTO, out, threads=1, vtk=False, cell="periodic").run(resume=True)
    np.testing.assert_array_equal([d["sigma_1"] for d in again["loci"]],    # (NaN: no circle)
                                  [d["sigma_1"] for d in periodic[0]["loci"]])


@pytest.mark.numerics
def test_confined_compression_on_the_periodic_cell(hm_glass, tmp_path):
    from adhesio.powder.compression import run_compression

    res = run_compression(hm_glass, SPEC, (2e3, 5e3, 2e3), out=tmp_path, threads=1, vtk=False,
                          i_target=1e-2, cell="periodic")
    steps = res["steps"]
    for r in steps:
        assert r["szz"] == pytest.approx(r["sigma_target"], rel=0.05)
        assert 0.2 < r["K0"] < 1.0                     # a frictional packing's lateral stress
    load = steps[1]["strain_axial"] - steps[0]["strain_axial"]
    assert load > 0                                                # loading compresses
    # unloading is stiffer than loading: the compaction is partly irreversible.  How much of it
    # springs back varies between realisations of this 160-particle cell (measured: 49, 23 and
    # 31 % for seeds 3, 4, 5; earlier builds of the same law saw seed 3 creep on by 1.8e-4
    # instead), so the sign is not asserted, only that most of the compaction stays
    assert abs(steps[2]["strain_axial"] - steps[1]["strain_axial"]) < 0.7 * load
    assert json.loads((tmp_path / "results.json").read_text())["spec"]["cell"] == "periodic"
    with pytest.raises(ParameterError, match="resume"):
        run_compression(hm_glass, SPEC, (2e3, 5e3, 2e3), out=tmp_path, threads=1, resume=True)
