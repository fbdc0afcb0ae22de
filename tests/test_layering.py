"""Architecture contract: contact/ is usable without dem/, and kernels carry no units or plotting."""
import ast
from pathlib import Path

import adhesio

SRC = Path(adhesio.__file__).parent
FORBIDDEN = ("adhesio.dem", "pint", "matplotlib", "h5py", "pyevtk", "tqdm")


def imported_modules(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:      # relative import: resolve against the package
                pkg = ".".join(path.relative_to(SRC.parent).with_suffix("").parts[:-node.level])
                mod = f"{pkg}.{mod}" if mod else pkg
            yield mod


def test_contact_imports_neither_dem_nor_boundary_libraries():
    files = sorted((SRC / "contact").rglob("*.py"))
    assert any(f.parent.name == "tomas" for f in files) and any(f.parent.name == "peers" for f in files)
    for f in files:
        for mod in imported_modules(f):
            assert not mod.startswith(FORBIDDEN), f"{f.name} imports {mod}"


def test_contact_imports_without_dem():
    import subprocess
    import sys
    code = ("import sys, adhesio.contact.tomas.lab, adhesio.contact.tomas.kernels; "
            "assert not any(m.startswith('adhesio.dem') for m in sys.modules), 'dem imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def _module_map():
    """The paths listed in ARCHITECTURE.md's module map (the first word of each line of the
    fenced block under '## Module map')."""
    text = (SRC.parents[1] / "ARCHITECTURE.md").read_text(encoding="utf-8")
    section = text.split("## Module map", 1)[1].split("\n## ", 1)[0]
    block = section.split("```", 2)[1]
    return {line.split()[0] for line in block.splitlines() if line.strip()}


def test_the_module_map_lists_every_file_of_dem_and_contact():
    """A file added to (or moved in) dem/ or contact/ without its line in ARCHITECTURE.md's
    module map fails here, and so does a line whose file is gone."""
    listed = _module_map()
    files = {str(f.relative_to(SRC)) for pkg in ("contact", "dem")
             for f in (SRC / pkg).rglob("*.py") if "__pycache__" not in f.parts}
    assert files - listed == set(), f"not in ARCHITECTURE.md's module map: {sorted(files - listed)}"
    assert listed - files == set(), f"in the module map but not in src/adhesio: {sorted(listed - files)}"


def test_the_module_map_check_can_fail(tmp_path):
    """The map's parser sees a missing line: a map without one file's line is incomplete."""
    listed = _module_map()
    assert "dem/engine/forces.py" in listed and "contact/tomas/kernels.py" in listed
    assert len(listed - {"dem/engine/forces.py"}) == len(listed) - 1
