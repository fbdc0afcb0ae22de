"""The documentation site and the public API's docstrings.

* the site builds with ``mkdocs build --strict`` (warnings are errors), its gallery executed;
* every docstring of the public API (``adhesio.__all__``) documents exactly the parameters of
  its signature (a checker with a negative control, so it can fail);
* the equation sheet and the contact-model page open in headless Chromium with every formula
  typeset by MathJax, which the site serves itself (skipped without Chromium).
"""
from __future__ import annotations

import importlib.util
import inspect
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import adhesio

ROOT = Path(__file__).resolve().parents[1]
HAS_MKDOCS = all(importlib.util.find_spec(m) for m in ("mkdocs", "material", "mkdocstrings"))
needs_mkdocs = pytest.mark.skipif(not HAS_MKDOCS, reason="mkdocs-material / mkdocstrings not "
                                  "installed (pip install -e '.[docs]')")
CHROMIUM = next((c for c in ("/usr/bin/chromium", shutil.which("chromium") or "",
                             shutil.which("chromium-browser") or "") if c and os.path.exists(c)), None)


# ----------------------------------------------------------------------------- the site
@pytest.fixture(scope="module")
def site(tmp_path_factory):
    if not HAS_MKDOCS:
        pytest.skip("mkdocs-material / mkdocstrings not installed (pip install -e '.[docs]')")
    out = tmp_path_factory.mktemp("site")
    env = {k: v for k, v in os.environ.items() if "MKDOCS_2_WARNING" not in k}
    p = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                        "-f", str(ROOT / "mkdocs.yml"), "-d", str(out)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=1500)
    assert p.returncode == 0, f"mkdocs build --strict failed:\n{p.stdout[-3000:]}\n{p.stderr[-6000:]}"
    # a clean build: nothing but mkdocs' own progress lines (no banner, no hint to interpret)
    out.joinpath(".build.log").write_text(p.stdout + p.stderr, encoding="utf-8")
    return out


#: the only lines a clean build prints: mkdocs' progress and the gallery hook's
_CLEAN_LINE = re.compile(r"^INFO    -  (Cleaning site directory|Building documentation to directory"
                         r"|Documentation built in|gallery: )")


def build_noise(log: str) -> list[str]:
    """The lines of a ``mkdocs build`` log that are not the progress of a clean build."""
    return [line for line in log.splitlines() if line.strip() and not _CLEAN_LINE.match(line)]


def test_build_noise_detects_banners_and_hints():
    clean = ("INFO    -  Cleaning site directory\nINFO    -  Building documentation to directory: x\n"
             "INFO    -  gallery: running 4 examples ...\nINFO    -  Documentation built in 3.1 seconds\n")
    assert build_noise(clean) == []
    banner = " │  Material for MkDocs reaches end of life on May 5, 2027.\n"
    hint = "INFO    -  mkdocstrings_handlers: Formatting signatures requires either Black or Ruff\n"
    assert build_noise(clean + banner) == [banner.rstrip("\n")]
    assert build_noise(hint + clean) == [hint.rstrip("\n")]
    omitted = ("INFO    -  The following pages exist in the docs directory, but are not included in "
               "the \"nav\" configuration:\n  - geometry.md\n")
    assert build_noise(clean + omitted) == omitted.rstrip("\n").splitlines()


@needs_mkdocs
def test_site_builds_without_banners_or_hints(site):
    noise = build_noise((site / ".build.log").read_text(encoding="utf-8"))
    assert not noise, "mkdocs build printed more than its progress:\n" + "\n".join(noise[:20])


def _public_modules():
    import pkgutil

    names = ["adhesio"]
    for info in pkgutil.walk_packages(adhesio.__path__, "adhesio."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


@needs_mkdocs
def test_every_public_module_has_an_api_section(site):
    directives = set()
    for page in (ROOT / "docs" / "api").glob("*.md"):
        directives |= set(re.findall(r"^::: (\S+)", page.read_text(encoding="utf-8"), re.M))
    # a module is documented by its own section or by sections of its members; a package
    # also by the sections of its modules
    missing = [m for m in _public_modules() if m != "adhesio"
               and not any(d == m or d.startswith(m + ".") for d in directives)]
    assert not missing, f"public modules without an API section: {missing}"
    assert "adhesio.study" in directives
    study = (site / "api" / "study" / "index.html").read_text(encoding="utf-8")
    for name in ("load_study", "Study", "adhesio.study.aggregate"):
        assert f'id="{name}' in study or f'id="adhesio.study.spec.{name}' in study, name


@needs_mkdocs
def test_pages_with_formulas_load_mathjax_from_the_site(site):
    """MathJax is part of the built site (offline), and every page with a formula loads it."""
    mj = site / "javascripts" / "vendor" / "mathjax" / "tex-svg-full.js"
    assert mj.is_file() and mj.stat().st_size > 1_000_000
    for rel in ("equations/index.html", "contact-model/index.html"):
        html = (site / rel).read_text(encoding="utf-8")
        assert html.count('class="arithmatex"') >= 3, rel
        assert "javascripts/vendor/mathjax/tex-svg-full.js" in html, rel
        assert not re.search(r'<script[^>]+src="https?://', html), f"{rel} loads a remote script"


@needs_mkdocs
def test_site_has_the_guide_the_equation_sheet_and_the_api(site):
    for page in ("index.html", "guide/install/index.html", "guide/calculator/index.html",
                 "equations/index.html", "decisions/index.html", "performance/index.html"):
        assert (site / page).is_file(), page
    eq = (site / "equations" / "index.html").read_text(encoding="utf-8")
    for tag in ["R1", "R2", "R3", "R4", "R5", "R6a", "R6b", "R7", "R8", "R9"]:
        assert f"<strong>{tag}</strong>" in eq, tag
    api = (site / "api" / "lab" / "index.html").read_text(encoding="utf-8")
    for name in ("limits_at", "range_warnings", "ContactLab", "cycle"):
        assert f'id="adhesio.contact.' in api and name in api, name
    # the numpy sections were parsed: a parameter table, not raw "Parameters\n----------"
    assert "----------" not in api


@needs_mkdocs
def test_gallery_pages_show_the_run_output_and_figures(site):
    scripts = sorted((ROOT / "examples" / "gallery").glob("*.py"))
    assert len(scripts) >= 4
    for script in scripts:
        page = site / "gallery" / script.stem / "index.html"
        html = page.read_text(encoding="utf-8")
        assert "What it printed" in html, script.name
        imgs = re.findall(r'<img[^>]+src="([^"]+\.png)"', html)
        assert imgs, f"{script.name}: no figure on its page"
        for src in imgs:
            assert (page.parent / src).resolve().is_file(), src
    lab = (site / "gallery" / "contact_lab" / "index.html").read_text(encoding="utf-8")
    m = re.search(r"normal loop U-A-U: ([0-9.e+-]+) J dissipated \(closed form ([0-9.e+-]+) J\)", lab)
    assert m and float(m.group(1)) == pytest.approx(float(m.group(2)), rel=1e-3)


def test_gallery_failure_fails_the_build(tmp_path):
    """The hook raises on a failing script (so a broken example cannot be published)."""
    pytest.importorskip("mkdocs")
    sys.path.insert(0, str(ROOT / "docs" / "hooks"))
    try:
        import gallery
    finally:
        sys.path.pop(0)
    from mkdocs.exceptions import PluginError

    bad = tmp_path / "bad.py"
    bad.write_text('"""Bad\n\nfails"""\nraise SystemExit(3)\n')
    with pytest.raises(PluginError, match="failed"):
        gallery._run_all([bad], ROOT)


# ----------------------------------------------------------------------------- docstrings
_SECTION = re.compile(r"^(\s*)Parameters\n\1-{5,}\n", re.M)
_NEXT = re.compile(r"^\s*(Returns|Yields|Raises|Attributes|Examples|Notes|See Also|Warns|"
                   r"References|Other Parameters)\n\s*-{3,}\n", re.M)


def documented_parameters(doc: str) -> list[str] | None:
    """Names in the numpy ``Parameters`` section of ``doc`` (None if it has none).

    A parameter line is ``name : type`` or ``a, b : type`` at the section's indentation."""
    if not doc:
        return None
    doc = inspect.cleandoc(doc)
    m = _SECTION.search(doc)
    if not m:
        return None
    body = doc[m.end():]
    n = _NEXT.search(body)
    body = body[:n.start()] if n else body
    indent = m.group(1)
    names = []
    for line in body.splitlines():
        mm = re.match(rf"^{indent}(\*{{0,2}}[A-Za-z_][\w]*(?:\s*,\s*\*{{0,2}}[A-Za-z_]\w*)*)\s*:(\s|$)",
                      line)
        if mm:
            names += [x.strip().lstrip("*") for x in mm.group(1).split(",")]
    return names


def signature_parameters(obj) -> list[str]:
    target = obj.__init__ if inspect.isclass(obj) else obj
    sig = inspect.signature(target)
    return [p.name for p in sig.parameters.values()
            if p.name not in ("self", "cls") and p.kind is not p.VAR_KEYWORD]


def mismatch(obj) -> str | None:
    """Why the docstring of ``obj`` does not match its signature (None if it does)."""
    doc = obj.__doc__ or ""
    if not doc.strip():
        return "no docstring"
    names = documented_parameters(doc)
    if names is None:
        return None
    sig = signature_parameters(obj)
    extra = [n for n in names if n not in sig]
    missing = [n for n in sig if n not in names]
    if extra or missing:
        return f"documented but not in the signature: {extra}; in the signature, undocumented: {missing}"
    return None


#: public API whose docstring is known to be incomplete, in files being reworked elsewhere in
#: the project; the test fails when one of them is fixed (remove it here) or a new one appears
KNOWN_INCOMPLETE: dict = {}


def _public():
    out = []
    for name in adhesio.__all__:
        obj = getattr(adhesio, name)
        if callable(obj):
            out.append((name, obj))
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if not attr.startswith("_") and inspect.isfunction(member):
                        out.append((f"{name}.{attr}", member))
    return out


def test_docstring_checker_can_fail():
    def good(a, b, *, c=1):
        """One line.

        Parameters
        ----------
        a, b : float
            Two lengths [m].
        c : int
            A count.
        """

    def renamed(a, b_given):
        """One line.

        Parameters
        ----------
        a : float
            A length [m].
        b : float
            Another [m].
        """

    def undocumented(a, b):
        """One line.

        Parameters
        ----------
        a : float
            A length [m].

        Returns
        -------
        b : float
            Not a parameter.
        """

    assert mismatch(good) is None
    assert "['b']" in mismatch(renamed) and "['b_given']" in mismatch(renamed)
    assert "undocumented: ['b']" in mismatch(undocumented)
    assert mismatch(lambda x: x) == "no docstring"


def test_public_api_is_exported_and_documented():
    assert len(adhesio.__all__) == len(set(adhesio.__all__))
    for name in adhesio.__all__:
        assert hasattr(adhesio, name), name
    assert set(adhesio.__all__) <= set(dir(adhesio))
    for name in ("ContactLab", "limits_at", "Simulation", "HertzMindlin", "Tomas2007",
                 "ShearTest", "run_compression", "TomasMaterial"):
        assert name in adhesio.__all__, name
    problems = {name: why for name, obj in _public() if (why := mismatch(obj))}
    new = {k: v for k, v in problems.items() if k not in KNOWN_INCOMPLETE}
    assert not new, new
    fixed = sorted(set(KNOWN_INCOMPLETE) - set(problems))
    assert not fixed, f"fixed (remove from KNOWN_INCOMPLETE): {fixed}"


@pytest.mark.parametrize("name", ["TomasMaterial", "ContactLab", "ContactLab.drive", "cycle",
                                  "limits_at", "limits_table", "range_warnings"])
def test_entry_points_have_numpy_parameters_with_units(name):
    obj = adhesio
    for part in name.split("."):
        obj = getattr(obj, part)
    names = documented_parameters(obj.__doc__)
    assert names, f"{name}: no numpy Parameters section"
    assert mismatch(obj) is None, mismatch(obj)


def test_help_adhesio_lists_the_entry_points():
    import pydoc

    text = pydoc.render_doc(adhesio, renderer=pydoc.plaintext)
    for name in ("ContactLab", "limits_at", "Simulation", "ShearTest"):
        assert name in text, name


# ----------------------------------------------------------------------------- a real browser
_CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                   "--disable-background-networking", "--disable-component-update",
                   "--disable-sync", "--host-resolver-rules=MAP * ~NOTFOUND",
                   "--virtual-time-budget=15000", "--window-size=1280,1000"]


def _chromium(page: Path, tmp_path: Path, shot: Path | None = None) -> str:
    """The DOM of ``page`` after its scripts ran (and a screenshot, if ``shot``), offline."""
    user = tempfile.mkdtemp(prefix="adhesio-chromium-")
    try:
        common = [CHROMIUM, *_CHROMIUM_FLAGS, f"--user-data-dir={user}"]
        if shot is not None:
            p = subprocess.run(common + [f"--screenshot={shot}", page.as_uri()],
                               capture_output=True, text=True, timeout=180)
            assert shot.is_file(), f"no screenshot; chromium rc={p.returncode}: {p.stderr[-800:]}"
        dom = subprocess.run(common + ["--dump-dom", page.as_uri()], capture_output=True,
                             text=True, timeout=180)
    finally:
        shutil.rmtree(user, ignore_errors=True)
    assert "<html" in dom.stdout, f"no DOM; chromium rc={dom.returncode}: {dom.stderr[-800:]}"
    return dom.stdout


def untypeset(dom: str, n_formulas: int) -> list[str]:
    """Why the formulas of a rendered page are not typeset (empty list: all are).

    Every formula of the page (``n_formulas`` arithmatex elements in the built HTML) must have
    become a MathJax container, and no TeX delimiter may be left in the page's text (code
    blocks and scripts aside)."""
    problems = []
    n = dom.count("<mjx-container")
    if n < n_formulas:
        problems.append(f"{n} typeset formulas of {n_formulas}")
    text = re.sub(r"<(script|code|pre|style)\b.*?</\1>", "", dom, flags=re.S)
    text = re.sub(r"<[^>]+>", "", text)
    left = re.findall(r"\\[(\[].{0,40}", text)
    if left:
        problems.append(f"{len(left)} raw TeX delimiters left, e.g. {left[0]!r}")
    return problems


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian: apt-get install chromium)")
@needs_mkdocs
@pytest.mark.parametrize("rel, title", [("equations/index.html", "Equation sheet"),
                                        ("contact-model/index.html", "The contact model in code")])
def test_formulas_are_typeset_in_headless_chromium(site, tmp_path, rel, title):
    import matplotlib.image as mpimg
    import numpy as np

    page = site / rel
    n_formulas = page.read_text(encoding="utf-8").count('class="arithmatex"')
    assert n_formulas >= 3
    shot = tmp_path / "page.png"
    dom = _chromium(page, tmp_path, shot)
    assert f"<title>{title}" in dom
    assert not untypeset(dom, n_formulas), untypeset(dom, n_formulas)
    img = mpimg.imread(str(shot))
    assert img.shape[0] >= 900 and img.shape[1] >= 1200
    rgb = img[..., :3].reshape(-1, 3)
    # a rendered page: text and a header bar, not a blank or single-colour error page
    assert rgb.std() > 0.05
    assert len(np.unique((rgb * 31).astype(int), axis=0)) > 20


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian: apt-get install chromium)")
@needs_mkdocs
def test_the_typesetting_check_fails_without_mathjax(site, tmp_path):
    """Negative control: the equation sheet without MathJax shows raw TeX, and the check says so."""
    html = (site / "equations" / "index.html").read_text(encoding="utf-8")
    n_formulas = html.count('class="arithmatex"')
    stripped = re.sub(r'<script[^>]+tex-svg-full\.js[^>]*></script>', "", html)
    assert stripped != html
    page = site / "equations" / "no-mathjax.html"
    page.write_text(stripped, encoding="utf-8")
    try:
        problems = untypeset(_chromium(page, tmp_path), n_formulas)
    finally:
        page.unlink()
    assert len(problems) == 2 and "raw TeX" in problems[1], problems


# ----------------------------------------------------------------------------- what the pages say
def test_readme_lab_snippet_prints_the_numbers_it_says():
    import contextlib
    import io

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    m = re.search(r"```python\n(.*?ContactLab\(limestone\(\)\).*?)```\n\s*prints `([^`]+)` and\s+`([^`]+)`",
                  text, re.S)
    assert m, "README: the lab snippet and what it prints"
    code = "\n".join(line[2:] if line.startswith("  ") else line for line in m.group(1).splitlines())
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(code, "README.md", "exec"), {})
    printed = buf.getvalue().splitlines()
    assert printed == [m.group(2), re.sub(r"\s+", " ", m.group(3))], printed


def test_pull_off_table_of_the_contact_model_page_is_the_library():
    from adhesio import limestone, limits_at

    text = (ROOT / "docs" / "contact-model.md").read_text(encoding="utf-8")
    assert "## Which force is the pull-off force?" in text
    rows = re.findall(r"^\| ([\d.]+) nN \| ([\d.]+) nN \| ([\d.]+) nN \| ([\d.]+) nN \|$", text, re.M)
    assert len(rows) == 3, rows
    m = limestone()
    for F_NU, pull_off, eq16, eq17 in rows:
        lim = limits_at(m, float(F_NU) * 1e-9)
        for shown, value in ((pull_off, -lim["F_A"]), (eq16, lim["F_H_nonlinear"]),
                             (eq17, lim["F_H_linear"])):
            assert float(shown) == pytest.approx(value * 1e9, rel=6e-4), (F_NU, shown, value)


# ----------------------------------------------------------------------------- reference, not diary
#: wording of a work log: what changed and when belongs in CHANGELOG.md, not in a reference page
DIARY = [re.compile(p, re.I) for p in (
    r"\b20\d\d-[01]\d(?:-[0-3]\d)?\b",                         # a date
    r"\b(?:\d{1,2}:\d\d)[–-]\d{1,2}:\d\d UTC\b",              # a timed run's clock
    r"\bno longer\b",
    r"\b(?:the|an?|its|adhesio's) (?:earlier|previous|former|old) (?:version|rule|estimate|default|"
    r"code|study|layout|kernel|single time step)\b",
    r"(?:^|[.;:-]\s+)the new one\b",                         # "The new one is ...", not "the new file"
    r"\bsince (?:then|20\d\d)\b",
    r"\b(?:is|are) now\b",
    r"\bnow (?:is|are|takes|gives|brings|holds)\b",
    r"\bsuperseded\b",
    r"\bwhat was changed\b",
    r"\bwe\b",
)]


def diary_wording(text: str) -> list[str]:
    """The diary phrases of a Markdown page, code blocks and inline code left out (file names
    and output may carry dates)."""
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"`[^`\n]*`", " ", text)
    return [m.group(0) for p in DIARY for m in p.finditer(text)]


def test_diary_wording_is_seen():
    assert diary_wording("Since then the engine no longer goes through BLAS.") == ["no longer", "Since then"]
    assert diary_wording("The earlier version flipped; the new one is robust; measured on 2026-12-12, "
                         "17:12–17:40 UTC, and the default is now 3000.") == [
        "2026-12-12", "17:12–17:40 UTC", "The earlier version", "; the new one", "is now"]
    assert diary_wording("`results/run_2026-12-17.jsonl` since the last build, we see") == ["we"]
    assert diary_wording("```console\n$ date\n2026-12-12\n```\nthe rebuild since the build") == []
    assert diary_wording("the old file stays until the new one is complete") == []


def test_reference_pages_have_no_diary_wording():
    pages = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
    found = {str(p.relative_to(ROOT)): diary_wording(p.read_text()) for p in pages}
    assert {p: w for p, w in found.items() if w} == {}
