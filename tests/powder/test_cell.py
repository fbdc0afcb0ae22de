"""The cell: servo to a target stress, contact vs boundary stresses, sample statistics."""
import numpy as np
import pytest

from adhesio.errors import ParameterError
from adhesio.powder import sample as S


@pytest.fixture(scope="module")
def prepared(hm_glass, small_spec):
    cell, out = S.prepare(hm_glass, small_spec, 5e3, sigma_max=1e4, threads=1)
    return cell, out


def test_servo_reaches_and_holds_target(prepared):
    cell, out = prepared
    assert out["converged"]
    # hold: the mean boundary stress over the next intervals stays within 2 %
    vals = [cell.run(400, 5e3)["sigma"] for _ in range(5)]
    assert np.mean(vals) == pytest.approx(5e3, rel=0.02)
    assert max(abs(v / 5e3 - 1) for v in vals) < 0.05


def test_contact_stress_equals_boundary_stress(prepared):
    cell, _ = prepared
    cell.run(400, 5e3)
    s_b, _ = cell.boundary_stress()
    s = cell.contact_stress()
    assert s[2, 2] == pytest.approx(s_b, rel=0.03)
    assert np.allclose(s, s.T)


#: coordination of the bulk of this 150-sphere sample (mu = 0.5, 5 kPa on 1 GPa spheres: just
#: jammed), measured over seeds 3-8: all contacts 2.82-3.35 (mean 3.08, sd 0.19); without the
#: rattlers (fewer than two contacts), 3.94-4.31 (mean 4.17, sd 0.13), the frictional jamming
#: range between the isostatic limits 4 (mu -> inf) and 6 (mu = 0).  The bands are about five
#: standard deviations wide on either side: the last bits of a trajectory differ between CPUs,
#: so the seed's sample is one draw of that spread, while a loose (unjammed, Z < 2) or
#: over-compressed (Z -> 6) sample falls outside.
Z_BAND = (2.0, 4.5)
Z_MECHANICAL_BAND = (3.5, 5.0)


@pytest.mark.numerics
def test_sample_statistics_are_physical(prepared):
    from adhesio.powder.analysis import coordination_number

    cell, out = prepared
    assert 0.3 < out["porosity"] < 0.5        # frictional spheres: random loose to dense
    assert Z_BAND[0] < out["Z"] < Z_BAND[1]
    z_mech = coordination_number(cell.sim, exclude=cell.boundary_mask(), rattler_min=2)
    assert Z_MECHANICAL_BAND[0] < z_mech < Z_MECHANICAL_BAND[1]
    assert z_mech > coordination_number(cell.sim, exclude=cell.boundary_mask())  # rattlers
    # layers stay layers: no bulk particle above the top or below the bottom layer
    blk, b, t = cell.rows()
    z = cell.sim.state.x[:, 2]
    assert z[blk].min() > z[b].mean() and z[blk].max() < z[t].mean()


def test_same_seed_same_sample(hm_glass, small_spec):
    a = S.Cell(hm_glass, small_spec)
    b = S.Cell(hm_glass, small_spec)
    c = S.Cell(hm_glass, S.CellSpec(n=150, d50=1e-3, seed=4, sigma_ln=0.1))
    assert np.array_equal(a.sim.state.x, b.sim.state.x)
    assert not np.array_equal(a.sim.state.x, c.sim.state.x)


@pytest.mark.parametrize("kw, name", [({"n": 5}, "n"), ({"sigma_ln": 0.9}, "sigma_ln"),
                                      ({"layer_spacing": 2.0}, "layer_spacing"),
                                      ({"phi0": 0.7}, "phi0")])
def test_bad_spec_names_the_parameter(kw, name):
    with pytest.raises(ParameterError, match=name):
        S.CellSpec(**kw)


def test_api_and_cli_default_sizes_agree():
    from adhesio.powder.cli import _parser
    for test in ("shear", "compression"):
        assert _parser().parse_args([test]).n == S.CellSpec().n == 3000
