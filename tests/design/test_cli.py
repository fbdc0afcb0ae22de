"""adhesio design hopper: a design from a study folder's summary.json (built here, no DEM), its
JSON, its interval, and its refusals (one line naming the option, exit code 2)."""
import json
import math

import pytest

from adhesio.cli import main as adhesio_main
from adhesio.design import hopper as Hp


def _row(sigma_pre, s1, sc, phi_e, rho, n=5, rel=0.05):
    r = {"sigma_pre": sigma_pre, "n_valid": n}
    for k, v in (("sigma_1", s1), ("sigma_c", sc), ("phi_e", phi_e), ("rho_bulk", rho)):
        r.update({f"{k}_mean": v, f"{k}_std": abs(v) * rel, f"{k}_n": n})
    return r


def _study(folder, rows, name="v"):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps({"study": "s", "test": "shear",
                                                     "variants": {name: {"rows": rows}}}))
    return folder


#: a cohesive flow function sigma_c = 0.2 sigma_1 + 800 Pa at three levels, phi_e 52..48 deg
ROWS = [_row(2e3, 4e3, 1.6e3, 52, 1400), _row(5e3, 9e3, 2.6e3, 50, 1450),
        _row(1e4, 18e3, 4.4e3, 48, 1500)]


def test_design_hopper_json(tmp_path, capsys):
    d = _study(tmp_path / "st", ROWS)
    rc = adhesio_main(["design", "hopper", str(d), "--wall-friction-angle", "20deg",
                       "--samples", "200", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    r = out["designs"][0]
    assert out["units"]["B_c"] == "m" and out["units"]["theta"] == "deg"
    assert r["variant"] == "v" and r["geometry"] == "conical"
    assert r["flow_function"]["a"] == pytest.approx(0.2) and r["flow_function"]["b"] == pytest.approx(800.0)
    assert r["theta"] == pytest.approx(r["mass_flow_limit"] - 3.0)
    # the critical point is on the flow function and on the ff line; B_c = H sigma_c,crit / (rho_b g)
    assert r["sigma_c_crit"] == pytest.approx(0.2 * r["sigma_1_crit"] + 800.0)
    assert r["sigma_c_crit"] == pytest.approx(r["sigma_1_crit"] / r["ff"])
    assert r["B_c"] == pytest.approx(r["H"] * r["sigma_c_crit"] / (r["rho_b"] * 9.80665))
    assert 1.2 < r["ff"] < 1.45 and 0.1 < r["B_c"] < 0.3
    lo, mid, hi = r["interval"]["B_c"]
    assert lo < r["B_c"] < hi and lo < mid < hi
    assert r["interval"]["used"] == 200


def test_interval_narrows_with_the_spread(tmp_path):
    lv = lambda rel: Hp.levels_of_rows([_row(2e3, 4e3, 1.6e3, 52, 1400, rel=rel),  # noqa: E731
                                        _row(1e4, 18e3, 4.4e3, 48, 1500, rel=rel)])
    w = []
    for rel in (0.02, 0.1):
        iv = Hp.design(lv(rel), math.radians(20), samples=150, seed=1)["interval"]["B_c"]
        w.append(iv[2] - iv[0])
    assert w[0] < 0.5 * w[1]


def test_plane_flow_text(tmp_path, capsys):
    d = _study(tmp_path / "st", ROWS)
    rc = adhesio_main(["design", "hopper", str(d), "--wall-friction-angle", "20deg",
                       "--geometry", "plane", "--half-angle", "25deg", "--samples", "0"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "none from the radial stress field" in out and "25.00 deg (given)" in out
    assert "slot width" in out
    # the conical limit bounds the wedge's (conservatively): 25 deg lies within it, 40 deg not
    assert "conservative bound 26." in out and "beyond the conservative bound" not in out
    rc = adhesio_main(["design", "hopper", str(d), "--wall-friction-angle", "20deg",
                       "--geometry", "plane", "--half-angle", "40deg", "--samples", "0", "--json"])
    r = json.loads(capsys.readouterr().out)["designs"][0]
    assert rc == 0 and r["beyond_bound"] and 26.0 < r["mass_flow_bound"] < 26.5
    assert r["mass_flow_limit"] is None                     # NaN: the radial field sets none


def _wall_study(folder, phi_x_design, n_valid=2):
    folder.mkdir(parents=True, exist_ok=True)
    loc = {"points": [{"sigma_w": 4e3, "tau_w": 1e3, "phi_x": 14.0, "valid": n_valid > 0}] * 2,
           "n_valid": n_valid, "fit": None, "phi_x_design": phi_x_design,
           "sigma_w_of_design": 4e3 if phi_x_design is not None else None}
    (folder / "results.json").write_text(json.dumps({"stages": {}, "wall_locus": loc}))
    return folder


def test_wall_study_gives_phi_x(tmp_path, capsys):
    d = _study(tmp_path / "st", ROWS)
    w = _wall_study(tmp_path / "wall", 20.0)
    rc = adhesio_main(["design", "hopper", str(d), "--wall-study", str(w), "--samples", "0"])
    out = capsys.readouterr().out
    assert rc == 0 and "phi_x = 20 deg" in out and "phi_x from the wall test" in out
    assert "at sigma_w = 4 kPa" in out


@pytest.mark.parametrize("argv,needle", [
    ([], "one of the arguments"),                                        # neither
    (["--wall-friction-angle", "20deg", "--wall-study", "W"], "not allowed with"),
    (["--wall-study", "NONE"], "--wall-study"),                          # no such folder
    (["--wall-study", "INVALID"], "at least one valid point"),
    (["--wall-study", "ROUGH"], "--wall-study"),                         # phi_x above phi_e
])
def test_bad_wall_options_are_one_line_exit_2(tmp_path, capsys, argv, needle):
    d = _study(tmp_path / "st", ROWS)
    places = {"W": _wall_study(tmp_path / "w", 20.0), "NONE": tmp_path / "none",
              "INVALID": _wall_study(tmp_path / "inv", None, 0),
              "ROUGH": _wall_study(tmp_path / "rough", 60.0)}
    argv = [str(places.get(a, a)) for a in argv]
    rc = adhesio_main(["design", "hopper", str(d)] + argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err


@pytest.mark.parametrize("argv,needle", [
    (["--wall-friction-angle", "20"], "--wall-friction-angle = '20'"),            # no unit
    (["--wall-friction-angle", "95deg"], "--wall-friction-angle = '95deg'"),
    (["--wall-friction-angle", "55deg"], "phi_e = 50deg"),                         # rougher than phi_e
    (["--wall-friction-angle", "20deg", "--half-angle", "40deg"], "--half-angle = '40deg'"),
    (["--wall-friction-angle", "20deg", "--samples", "-3"], "--samples = '-3'"),
    (["--wall-friction-angle", "20deg", "--variant", "nope"], "--variant = 'nope'"),
    (["--wall-friction-angle", "20deg", "--geometry", "pyramid"], "--geometry"),
    # a wall so rough that even a cone has no field: no bound, a wedge needs its half-angle
    (["--wall-friction-angle", "45deg", "--geometry", "plane"], "--half-angle"),
    # the same wall for a cone: named by the option, in degrees (not the field's phi_x in rad)
    (["--wall-friction-angle", "45deg"], "--wall-friction-angle = '45deg'"),
])
def test_bad_options_are_one_line_exit_2(tmp_path, capsys, argv, needle):
    d = _study(tmp_path / "st", ROWS)
    rc = adhesio_main(["design", "hopper", str(d)] + argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err


def test_a_folder_without_a_usable_summary_is_refused(tmp_path, capsys):
    rc = adhesio_main(["design", "hopper", str(tmp_path / "none"), "--wall-friction-angle", "20deg"])
    assert rc == 2 and "STUDY_DIR" in capsys.readouterr().err
    # one pre-shear level (as examples/studies/tiny.toml gives): no flow function over sigma_1
    d = _study(tmp_path / "one", [_row(5e3, 8.2e3, 477.0, 30.0, 1529)])
    rc = adhesio_main(["design", "hopper", str(d), "--wall-friction-angle", "10deg"])
    err = capsys.readouterr().err
    assert rc == 2 and "two or more consolidation levels" in err and len(err.strip().splitlines()) == 1
