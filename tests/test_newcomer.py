"""What a newcomer runs first gives results: the headline study example prints a table with
numbers and 95 % confidence intervals for every variant, and the output that docs/study.md
shows for it is what it prints (about 30 s on one core once numba's kernels are cached)."""
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "examples" / "studies" / "tiny.toml"
COLUMNS = ("sigma_1", "sigma_c", "ff_c", "phi_e", "rho_b")
NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?"
ROW = re.compile(rf"^\s+(\S+Pa)\s+(\d+) of (\d+)\s+(.*)$")
CELL = re.compile(rf"({NUM}|inf|nan|-)(?: ± ({NUM}))?")


def study_tables(text: str) -> dict:
    """{variant: {"finished": line, "rows": {sigma_pre: (n_valid, n, [(mean, ci or None), ...])}}}
    of the terminal output of ``adhesio study``."""
    out, current = {}, None
    for line in text.splitlines():
        m = re.match(r"^(\S+): (\d+ of \d+ realisations finished)$", line)
        if m:
            current = out.setdefault(m.group(1), {"finished": m.group(2), "rows": {}})
            continue
        m = ROW.match(line)
        if m and current is not None:
            cells = [(c.group(1), c.group(2)) for c in CELL.finditer(m.group(4))]
            current["rows"][m.group(1)] = (int(m.group(2)), int(m.group(3)), cells)
    return out


def test_study_tables_reads_a_table_and_sees_missing_intervals():
    good = ("smooth: 3 of 3 realisations finished\n"
            "   sigma_pre    valid    sigma_1 [kPa]   sigma_c [kPa]          ff_c  phi_e [deg]  rho_b [kg/m3]   (mean ± 95 % CI)\n"
            "        5kPa   2 of 3       8.77 ± 6.6    0.0318 ± 0.4    98.1 ± 6.1e+02     17.5 ± 8      1516 ± 74\n")
    bad = ("rough: 3 of 3 realisations finished\n"
           "   sigma_pre    valid    sigma_1 [kPa]   sigma_c [kPa]          ff_c  phi_e [deg]  rho_b [kg/m3]   (mean ± 95 % CI)\n"
           "        5kPa   0 of 3             -               -             -            -              -\n")
    (n_valid, n, cells), = study_tables(good)["smooth"]["rows"].values()
    assert (n_valid, n) == (2, 3) and all(ci is not None for _, ci in cells) and len(cells) == 5
    assert cells[2] == ("98.1", "6.1e+02")
    (n_valid, n, cells), = study_tables(bad)["rough"]["rows"].values()
    assert n_valid == 0 and all(ci is None for _, ci in cells)


def test_tiny_study_prints_numbers_with_intervals_for_every_variant(tmp_path):
    p = subprocess.run([sys.executable, "-m", "adhesio.cli", "study", str(TINY), "--out",
                        str(tmp_path / "tiny"), "--workers", "1", "--quiet"],
                       capture_output=True, text=True, timeout=1200)
    assert p.returncode == 0, p.stderr[-3000:]
    run = study_tables(p.stdout)
    assert set(run) == {"smooth", "rough"}, p.stdout
    for variant, table in run.items():
        assert table["finished"] == "5 of 5 realisations finished", p.stdout
        (n_valid, n, cells), = table["rows"].values()
        assert n_valid >= 2, f"{variant}: {n_valid} of {n} valid\n{p.stdout}"
        assert len(cells) == len(COLUMNS), p.stdout
        for name, (mean, ci) in zip(COLUMNS, cells):
            assert ci is not None and float(ci) > 0, f"{variant} {name}: no interval\n{p.stdout}"
            assert 0 < float(mean) < float("inf"), f"{variant} {name} = {mean}\n{p.stdout}"
    for png in ("flow_function.png", "yield_loci_smooth.png", "yield_loci_rough.png"):
        assert (tmp_path / "tiny" / png).stat().st_size > 0

    # docs/study.md shows this output: the same variants, counts and levels, and means that
    # agree with the run's within their confidence intervals (a run on another CPU may differ
    # in its last digits and its realisations, not beyond its statistics)
    page = (ROOT / "docs" / "study.md").read_text()
    m = re.search(r"```console\n\$ adhesio study examples/studies/tiny\.toml[^\n]*\n(.*?)```", page, re.S)
    assert m, "docs/study.md lost the output of examples/studies/tiny.toml"
    docs = study_tables(m.group(1))
    assert {v: t["finished"] for v, t in docs.items()} == {v: t["finished"] for v, t in run.items()}
    for variant in run:
        assert docs[variant]["rows"].keys() == run[variant]["rows"].keys()
        for level, (n_valid, n, cells) in run[variant]["rows"].items():
            d_valid, d_n, d_cells = docs[variant]["rows"][level]
            assert d_n == n and d_valid >= 2
            for name, (mean, ci), (d_mean, d_ci) in zip(COLUMNS, cells, d_cells):
                assert abs(float(mean) - float(d_mean)) <= max(float(ci), float(d_ci)), \
                    f"docs/study.md: {variant} {name} = {d_mean} ± {d_ci}, the run: {mean} ± {ci}"
