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
    files = sorted((SRC / "contact").glob("*.py"))
    assert files
    for f in files:
        for mod in imported_modules(f):
            assert not mod.startswith(FORBIDDEN), f"{f.name} imports {mod}"


def test_contact_imports_without_dem():
    import subprocess
    import sys
    code = ("import sys, adhesio.contact.tomas.lab, adhesio.contact.tomas.kernels; "
            "assert not any(m.startswith('adhesio.dem') for m in sys.modules), 'dem imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
