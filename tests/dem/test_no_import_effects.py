"""Importing the engine has no side effects: it touches no file and loads no entry point; the
law registry is built (plugins loaded, the cache guard run) when it is first used; the cache
steps are explicit (``adhesio cache info|clear``); the generated dispatch can be printed and
calls every law under its name."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import adhesio

PKG = Path(adhesio.__file__).resolve().parent

PROBE = textwrap.dedent("""
    import importlib.metadata as md, json, os, sys
    from pathlib import Path

    calls = []
    _ep = md.entry_points
    md.entry_points = lambda *a, **k: (calls.append(k.get("group")), _ep(*a, **k))[1]

    def listing():
        out = {}
        for root in map(Path, sys.argv[1:]):
            for f in root.rglob("*"):
                if f.is_file() and f.suffix != ".pyc":
                    out[str(f)] = f.stat().st_mtime_ns
        return out

    before = listing()
    import adhesio, adhesio.dem, adhesio.dem.laws, adhesio.dem.scenario, adhesio.powder.models
    mid = listing()
    built = adhesio.dem.laws._BUILT is not None
    USE
    after = listing()
    print(json.dumps({"import": [k for k in set(before) | set(mid) if before.get(k) != mid.get(k)],
                      "use": [k for k in set(mid) | set(after) if mid.get(k) != after.get(k)],
                      "built": built, "entry_points": calls}))
""")


def _probe(tmp_path, use: str = "pass") -> dict:
    cache = tmp_path / "nc"
    cache.mkdir(exist_ok=True)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    r = subprocess.run([sys.executable, "-B", "-c", PROBE.replace("USE", use), str(PKG), str(cache)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.splitlines()[-1])


def _stale_entry(tmp_path) -> Path:
    """A cache entry of dem/laws under the probe's NUMBA_CACHE_DIR, older than every source."""
    from numba.core.caching import UserProvidedCacheLocator

    sub = UserProvidedCacheLocator.get_suitable_cache_subpath(str(PKG / "dem" / "laws" / "__init__.py"))
    d = tmp_path / "nc" / sub
    d.mkdir(parents=True)
    f = d / "stale-1.py311.nbi"
    f.write_bytes(b"")
    os.utime(f, (time.time() - 10 * 365 * 86400,) * 2)
    return f


def test_importing_the_engine_touches_no_file_and_loads_no_entry_point(tmp_path):
    stale = _stale_entry(tmp_path)
    r = _probe(tmp_path)
    assert r["import"] == [] and r["use"] == []
    assert r["entry_points"] == [] and not r["built"]
    assert stale.exists()                          # the guard did not run on import


def test_the_registry_is_built_when_first_used(tmp_path):
    """The negative control of the test above: the first use loads the plugins and runs the
    cache guard (the stale entry goes, the registry's stamp is written), so the probe sees
    both."""
    stale = _stale_entry(tmp_path)
    r = _probe(tmp_path, "adhesio.dem.laws.names()")
    assert r["import"] == [] and r["entry_points"] == ["adhesio.contact_laws"]
    assert not stale.exists()
    assert any(p.endswith("laws.registry") for p in r["use"]) and str(stale) in r["use"]


def test_a_law_registered_after_the_registry_is_built_is_refused():
    import pytest

    from adhesio.dem import laws

    laws.names()

    class Late(laws.ContactLaw):
        name = "late"

    with pytest.raises(TypeError, match="'late': the registry is built"):
        laws.register(Late)


def test_cache_info_and_clear(tmp_path):
    """``adhesio cache info`` counts the entries under NUMBA_CACHE_DIR and the stale ones;
    ``clear`` removes the stale one only, ``clear --all`` every one."""
    stale = _stale_entry(tmp_path)
    fresh = stale.with_name("fresh-2.py311.nbi")
    fresh.write_bytes(b"")
    code = stale.with_name("stale-1.py311.1.nbc")
    code.write_bytes(b"x")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "nc")}
    cmd = [sys.executable, "-m", "adhesio.cli", "cache"]
    r = subprocess.run(cmd + ["info", "--json"], capture_output=True, text=True, env=env)
    d = json.loads(r.stdout)
    assert r.returncode == 0 and d["by_dir"][str(stale.parent)] == [2, 1]
    assert d["entries"] >= 2 and d["stale"] >= 1 and d["bytes"] >= 1
    assert d["numba_cache_dir"] == str(tmp_path / "nc") and str(stale.parent) in d["dirs"]
    r = subprocess.run(cmd + ["clear"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and not stale.exists() and not code.exists() and fresh.exists()
    assert "removed 1 stale cache entry" in r.stdout
    r = subprocess.run(cmd + ["clear", "--all"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and not fresh.exists()
    r = subprocess.run(cmd + ["clean"], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and "invalid choice: 'clean'" in r.stderr and "Traceback" not in r.stderr


def test_the_dispatch_printout_names_every_registered_law():
    from adhesio.dem import laws

    r = subprocess.run([sys.executable, "-m", "adhesio.dem.laws", "--show-dispatch"],
                       capture_output=True, text=True, check=True)
    out = r.stdout
    assert out.count("def law_") == 4
    for law in laws.REGISTRY:
        assert f"return {laws.callee(law)}_step(" in out, law.name
        assert f"#   {law.id} {law.name} (" in out
        if law.stored_energy is not None:
            assert f"return {laws.callee(law)}_stored_energy(" in out
    assert "_1(" not in out and "return _" not in out
    assert out.endswith(laws.LAW_RELEASE_SOURCE)
