"""Figs. 5-10: the plotted data are checked against the library (and the paper's closed forms)
at sample points, not only that the files exist."""
import math
import os
import stat

import numpy as np
import pytest

from adhesio import figures as FIG
from adhesio import limestone
from adhesio.contact.tomas import normal as N
from adhesio.contact.tomas import rolling as R
from adhesio.contact.tomas import tangential as T
from adhesio.contact.tomas import twisting as W
from adhesio.contact.tomas.limits import limits_at
from adhesio.errors import ParameterError

M = limestone()
_CACHE = {}


def data(name):
    if name not in _CACHE:
        _CACHE[name] = FIG.figure_data(name, M)
    return _CACHE[name]


def test_default_forces_come_from_the_quoted_contact_radius():
    F = FIG.default_forces(M)
    assert len(F) == 4 and np.all(np.diff(F) > 0)
    r = [limits_at(M, f)["r_K"] for f in F]
    assert r[0] == pytest.approx(6e-9, rel=1e-9) and r[-1] == pytest.approx(14e-9, rel=1e-9)
    assert F[0] == pytest.approx(20.44e-9, rel=1e-3) and F[-1] == pytest.approx(123.0e-9, rel=1e-3)


def test_forces_below_yield_are_refused():
    with pytest.raises(ParameterError, match="yield"):
        FIG.figure_data("fig6", M, forces=[-1e-9])


# ----------------------------------------------------------------------------- Fig. 5
def test_fig5_every_branch_follows_its_equation():
    d = data("fig5")
    h, F, br = d["h"], d["F_N"], d["branch"]
    h_U, F_U = d["U"]
    h_A, F_A = d["A"]
    m = M
    for b in ("approach", "elastic", "plastic", "unload", "reload", "detached"):
        assert np.any(br == b), b
    s = br == "approach"
    assert np.allclose(F[s], N.approach_force(h[s], m.F_H0, m.a0), rtol=1e-12)
    s = br == "elastic"
    assert np.allclose(F[s], N.hertz_force(h[s], m.E_star, m.r12, m.F_H0), rtol=1e-12, atol=1e-20)
    s = br == "plastic"
    assert np.allclose(F[s], N.yield_limit_force(h[s], m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0),
                       rtol=1e-12)
    first_unload = np.flatnonzero(br == "unload")
    first_unload = first_unload[first_unload < np.flatnonzero(br == "reload")[0]]
    s = first_unload
    assert np.allclose(F[s], N.unload_force(h[s], h_A, m.E_star, m.r12, m.kappa_p, m.p_f, m.F_H0),
                       rtol=1e-6, atol=1e-14)                                         # Eq. 12
    s = br == "reload"
    assert np.allclose(F[s], N.reload_force(h[s], h_U, m.E_star, m.r12, m.p_f, m.kappa_A, m.kappa_p,
                                            m.F_H0), rtol=1e-6, atol=1e-14)          # Eq. 14
    s = br == "detached"
    assert np.allclose(F[s], N.detachment_force(h[s], h_A, m.F_H0, m.a0, m.r12, m.kappa_p, m.p_f),
                       rtol=1e-12)                                                    # Eq. 15
    # marked points: U is the maximum, A the most tensile point, Y on Eq. 3 and Eq. 7
    assert F.max() == pytest.approx(F_U, rel=1e-9) and F.min() == pytest.approx(F_A, rel=1e-9)
    assert F_A == pytest.approx(-limits_at(m, F_U)["F_H_nonlinear"], rel=1e-9)
    h_Y, F_Y = d["Y"]
    assert N.hertz_force(h_Y, m.E_star, m.r12, m.F_H0) == pytest.approx(F_Y, rel=1e-9)
    assert N.yield_limit_force(h_Y, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0) == pytest.approx(F_Y, rel=1e-9)
    assert F_Y < 0                                   # "below the abscissa"
    assert d["jump_in"] == (0.0, -m.F_H0)


# ----------------------------------------------------------------------------- Fig. 6
def test_fig6_loops_follow_eqs_12_and_14_and_the_limits():
    d = data("fig6")
    m = M
    loops = d["loops"]
    assert len(loops) == 4
    ks = []
    for L in loops:
        h, F, br = L["h"], L["F_N"], L["branch"]
        lim = limits_at(m, L["F_NU"])
        assert L["h_U"] == pytest.approx(lim["h_U"]) and L["h_A"] == pytest.approx(lim["h_A"])
        assert F[0] == pytest.approx(L["F_NU"], rel=1e-9) and F[-1] == pytest.approx(L["F_NU"], rel=1e-6)
        assert F.min() == pytest.approx(L["F_A"], rel=1e-9)
        s = br == "unload"
        assert np.allclose(F[s], N.unload_force(h[s], L["h_A"], m.E_star, m.r12, m.kappa_p, m.p_f, m.F_H0),
                           rtol=1e-6, atol=1e-14)
        s = br == "reload"
        assert np.allclose(F[s], N.reload_force(h[s], L["h_U"], m.E_star, m.r12, m.p_f, m.kappa_A,
                                                m.kappa_p, m.F_H0), rtol=1e-6, atol=1e-14)
        # the reload curve lies above the unload curve: hysteresis
        k_sec = (L["F_NU"] - L["F_A"]) / (L["h_U"] - L["h_A"])
        assert L["k_secant"] == pytest.approx(k_sec, rel=1e-12)
        ks.append(k_sec)
        # A lies on the adhesion limit (Eq. 11), U on the yield limit (Eq. 7)
        assert L["F_A"] == pytest.approx(-math.pi * m.r12 * m.kappa_p * m.p_f * L["h_A"] - m.F_H0, rel=1e-12)
        assert L["F_NU"] == pytest.approx(math.pi * m.r12 * m.p_f * (m.kappa_A - m.kappa_p) * L["h_U"] - m.F_H0,
                                          rel=1e-9)
    assert np.all(np.diff(ks) > 0)                    # steeper with increasing F_N,U
    assert ks[0] == pytest.approx(450, abs=5) and 780 < ks[-1] < 825
    h, F = d["yield_limit"]
    assert np.allclose(F, math.pi * m.r12 * m.p_f * (m.kappa_A - m.kappa_p) * h - m.F_H0, rtol=1e-12)
    h, F = d["adhesion_limit"]
    assert np.allclose(F, -math.pi * m.r12 * m.kappa_p * m.p_f * h - m.F_H0, rtol=1e-12)


def test_adhesion_figure_linear_nonlinear_and_lab():
    d = data("adhesion")
    m = M
    F = d["F_N"]
    assert np.allclose(d["F_H_linear"], (1 + m.kappa) * m.F_H0 + m.kappa * F, rtol=1e-12)   # Eq. 17
    # Eq. 16 equals pi r12 kappa_p p_f h_A + F_H0 with h_A from Eq. 13
    for k in (10, 100, 199):
        if F[k] <= m.F_N_yield:
            continue
        h_U = (F[k] + m.F_H0) / (math.pi * m.r12 * m.p_f * (m.kappa_A - m.kappa_p))
        h_A, _ = N.frozen_plastic_displacement(h_U, m.h_yield, m.kappa, 0.0)
        assert d["F_H_nonlinear"][k] == pytest.approx(math.pi * m.r12 * m.kappa_p * m.p_f * h_A + m.F_H0,
                                                     rel=1e-9)
    assert np.all(d["F_H_nonlinear"] <= d["F_H_linear"] + 1e-20)
    for f, fh in zip(d["F_NU_lab"], d["F_H_lab"]):
        assert fh == pytest.approx(limits_at(m, f)["F_H_nonlinear"], rel=1e-9)


# ----------------------------------------------------------------------------- Figs. 7-9
_LAWS = {
    "fig7": (T.first_loading_force, T.unloading_force, T.reloading_force),
    "fig8": (R.first_loading_moment, R.unloading_moment, R.reloading_moment),
    "fig9": (W.first_loading_moment, W.unloading_moment, W.reloading_moment),
}


def _closed_form_limits(name, F_N):
    """The paper's closed forms (Eqs. 23-26, 33-37, 45-51, linear adhesion Eq. 17)."""
    m = M
    x = (1 + m.kappa) * (m.F_H0 + F_N)
    r_K = math.sqrt(x / (math.pi * m.kappa_A * m.p_f))                       # Eq. 23/24
    if name == "fig7":
        return m.mu_i * x, 3 * m.mu_i * x / (8 * m.G_tangential * r_K)       # Eqs. 25, 26
    if name == "fig8":
        M_RC = math.sqrt(x ** 3 / (math.pi * m.p_f * m.kappa_A))              # Eq. 37
        g = 3 * (4 - 3 * m.nu) / (16 * m.G * m.r) * math.sqrt(math.pi * m.kappa_A * m.p_f * x)  # Eq. 34, R5
        return M_RC, g
    return 2 * m.mu_i / 3 * x * r_K, 3 * math.pi * m.mu_i * m.kappa_A * m.p_f / (4 * m.G)  # Eqs. 46, 51


@pytest.mark.parametrize("name", ["fig7", "fig8", "fig9"])
def test_hysteretic_figures_follow_the_laws(name):
    d = data(name)
    first, unload, reload = _LAWS[name]
    assert len(d["curves"]) == 4
    for c in d["curves"]:
        X_C, x_C = _closed_form_limits(name, c["F_N"])
        assert c["X_C"] == pytest.approx(X_C, rel=1e-9) and c["x_C"] == pytest.approx(x_C, rel=1e-9)
        x, X = c["x"], c["X"]
        assert np.allclose(X, first(x, X_C, x_C), rtol=1e-9, atol=1e-12 * X_C)   # Eqs. 28/41/49
        assert np.allclose(X[x >= x_C], X_C, rtol=1e-12)                         # sliding at the limit
        assert np.all(np.diff(X) >= -1e-12 * X_C)
    L = d["loop"]
    n = FIG.N_SEG
    x, X, amp, X_C, x_C = L["x"], L["X"], L["amplitude"], L["X_C"], L["x_C"]
    assert amp == pytest.approx(FIG.LOOP_AMPLITUDE * x_C)
    # unloading from the reversal point (amp, X_C): Eqs. 29/42/53, reverse sliding beyond 2 x_C
    s = slice(n, 2 * n)
    xs, Xs = x[s], X[s]
    inside = amp - xs <= 2 * x_C
    assert np.allclose(Xs[inside], unload(xs[inside], amp, X_C, X_C, x_C), rtol=1e-9, atol=1e-12 * X_C)
    assert np.allclose(Xs[~inside], -X_C, rtol=1e-12)
    # reloading from (-amp, -X_C): Eqs. 30/43/54 with R4 (magnitudes)
    s = slice(2 * n, 3 * n)
    xs, Xs = x[s], X[s]
    inside = xs + amp <= 2 * x_C
    assert np.allclose(Xs[inside], reload(xs[inside], amp, X_C, X_C, x_C), rtol=1e-9, atol=1e-12 * X_C)
    assert X[-1] == pytest.approx(X[n - 1], rel=1e-12)                             # the loop closes
    # its dissipated energy: lab integral = closed form of the Masing loop
    assert L["dissipated"] == pytest.approx(L["closed_form"], rel=1e-4)
    assert L["dissipated"] > 0


def test_fig9_critical_angle_is_independent_of_the_load():
    phis = [c["x_C"] for c in data("fig9")["curves"]]
    assert np.ptp(phis) < 1e-12 * phis[0]
    assert phis[0] == pytest.approx(0.0076, abs=1e-4)


def test_fig7_tangent_limit_is_two_thirds_of_the_limit_displacement():
    d = data("fig7")
    for c, d0 in zip(d["curves"], d["delta_0"]):
        assert c["x_C"] == pytest.approx(1.5 * d0, rel=1e-12)


# ----------------------------------------------------------------------------- Fig. 10
def test_fig10_limits_over_1_to_50_kPa():
    d = data("fig10")
    m = M
    assert d["sigma"][0] == pytest.approx(1e3) and d["sigma"][-1] == pytest.approx(50e3)
    assert np.allclose(d["F_N"], d["sigma"] * (1.2e-6) ** 2, rtol=1e-12)
    F = d["F_N"]
    x = (1 + m.kappa) * (m.F_H0 + F)
    assert np.allclose(d["F_H_linear"], (1 + m.kappa) * m.F_H0 + m.kappa * F, rtol=1e-12)   # Eq. 17
    assert np.allclose(d["F_T_C"], m.mu_i * x, rtol=1e-12)                                   # Eq. 25
    MR = np.sqrt(x ** 3 / (math.pi * m.p_f * m.kappa_A))
    assert np.allclose(d["M_R_C"], MR, rtol=1e-12)                                           # Eq. 37
    assert np.allclose(d["M_to_C"], 2 * m.mu_i / 3 * MR, rtol=1e-12)                        # Eq. 46
    assert np.all(d["F_T_C"] > d["F_H_linear"]) and np.all(d["M_R_C"] > d["M_to_C"])


# ----------------------------------------------------------------------------- files
def test_write_figures_all_formats_and_no_leftovers(tmp_path):
    paths = FIG.write_figures(M, tmp_path / "png", names=["fig10"], dpi=60)
    assert [p.name for p in paths] == ["fig10_friction_limits.png"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(paths[0].stat().st_mode) == 0o666 & ~umask      # not mkstemp's 0600
    p = FIG.write_figures(M, tmp_path / "svg", fmt="svg", names=["fig10"])[0]
    assert p.read_text().lstrip().startswith("<?xml") and "<svg" in p.read_text()
    p = FIG.write_figures(M, tmp_path / "pdf", fmt="pdf", names=["fig10"])[0]
    assert p.read_bytes()[:5] == b"%PDF-"
    for sub in ("png", "svg", "pdf"):
        assert not [q for q in (tmp_path / sub).iterdir() if q.name.startswith(".")]
    with pytest.raises(ParameterError, match="format"):
        FIG.write_figures(M, tmp_path, fmt="gif", names=["fig10"])


def test_failure_leaves_nothing_behind(tmp_path, monkeypatch):
    out = tmp_path / "figs"

    def boom(d):
        raise RuntimeError("drawing failed")
    monkeypatch.setitem(FIG.FIGURES, "fig9", FIG.FIGURES["fig9"][:1] + (boom,) + FIG.FIGURES["fig9"][2:])
    with pytest.raises(RuntimeError):
        FIG.write_figures(M, out)
    assert not out.exists()                  # nothing computed was written, no folder created
    # a failure while writing one file removes its temporary file
    out.mkdir()
    fig = FIG.draw("fig10", data("fig10"))
    monkeypatch.setattr(type(fig), "savefig", lambda self, fh, **kw: (fh.write(b"half"), 1 / 0))
    with pytest.raises(ZeroDivisionError):
        FIG.save_atomic(fig, out / "x.png", "png")
    assert list(out.iterdir()) == []


def test_missing_output_parent_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="--out"):
        FIG.write_figures(M, tmp_path / "a" / "b", names=["fig10"])


def test_default_forces_for_a_material_that_yields_late():
    m = limestone().with_(d=5e-6, E=70e9)            # F_N,Y ~ 158 nN, above F_N(r_K = 6 nm)
    F = FIG.default_forces(m)
    assert np.all(F > m.F_N_yield) and np.all(np.diff(F) > 0.1 * F[0])
    # same ratio of (F_N + F_H0) as r_K^2 over 6-14 nm
    assert (F[-1] + m.F_H0) / (F[0] + m.F_H0) == pytest.approx((14 / 6) ** 2)
    d = FIG.figure_data("fig6", m)
    assert len({round(L["F_NU"] * 1e12) for L in d["loops"]}) == 4


# ----------------------------------------------------------------------------- what a reviewer reads
def test_fig6_draws_unload_reload_and_detachment_apart():
    from adhesio.contact.tomas.normal import detachment_force

    m = limestone()
    d = data("fig6")
    fig = FIG.draw("fig6", d)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for want in ("unloading U→A, Eq. 12", "reloading A→U, Eq. 14", "detachment beyond A, Eq. 15 (R3)",
                 "secant U–A, labelled with its stiffness"):
        assert want in labels, labels
    assert not any("Hertz" in l for l in labels)           # a dot at this scale: Fig. 5's inset
    first = FIG.force_colors([L["F_NU"] for L in d["loops"]])[d["loops"][0]["F_NU"]]
    styles = {ln.get_linestyle() for ln in ax.lines if ln.get_color() == first}
    assert {"-", "--", ":"} <= styles                      # unload, reload, detachment differ
    # no reference line wears a force's colour (tests/test_figures_style.py: one per force)
    refs = [ln for ln in ax.lines if ln.get_label() in ("yield limit, Eq. 7", "adhesion limit, Eq. 11")]
    assert len(refs) == 2 and not {ln.get_color() for ln in refs} & set(FIG.FORCE_COLORS)
    for L in d["loops"]:                                   # the detachment branch is Eq. 15
        h = L["h_detach"]
        assert h.max() <= L["h_A"] + 1e-18 and h.min() < L["h_A"] - m.a0
        ref = [detachment_force(x, L["h_A"], m.F_H0, m.a0, m.r12, m.kappa_p, m.p_f) for x in h[5:]]
        assert np.allclose(L["F_detach"][5:], ref, rtol=1e-9)


def test_fig10_forces_and_moments_on_separate_axes():
    fig = FIG.draw("fig10", data("fig10"))
    top, bot = [a for a in fig.axes if a.get_ylabel()][:2]
    assert "nN" in top.get_ylabel() and "N m" not in top.get_ylabel()
    assert "N m" in bot.get_ylabel() and "nN" not in bot.get_ylabel()
    assert len(top.get_lines()) >= 2 and len(bot.get_lines()) >= 2


def test_fig9_shows_the_linear_approximation_and_fig5_says_why_its_force():
    fig = FIG.draw("fig9", data("fig9"))
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("linear approximation" in l for l in labels)
    d5 = data("fig5")
    assert "r_K" in d5["F_NU_note"] and "14 nm" in d5["F_NU_note"]
    fig5 = FIG.draw("fig5", d5)
    assert any(d5["F_NU_note"] == t.get_text() for t in fig5.axes[0].texts)
