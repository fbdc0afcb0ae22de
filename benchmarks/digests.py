"""Digests of engine trajectories: a check that a refactoring of the kernels changes no bit.

Runs a small jittered bed of each of the laws hertz-mindlin and tomas2007 (216 spheres of
R = 0.5 mm, overlapping at the start, random velocities and spins, walls, gravity, energy
sampled every 10 steps) for 300 steps, and every two-body case of ``tests/dem/cases``, and
prints the sha256 of the final x, v, omega, the energy samples and the contact arrays (beds),
and of every stage's values (two-body cases):

    python benchmarks/digests.py > before.json          # on the code before the change
    python benchmarks/digests.py --compare before.json  # after it: exit 1 on any difference

Digests are bitwise: compare only runs on the same machine (numba compiles for the host, the
contact pass uses fastmath), each from a fresh numba cache (``NUMBA_CACHE_DIR`` set to an empty
folder), so that a cached kernel compiled from other sources cannot answer.  Run from the
repository root (the two-body cases are read through ``tests.dem.test_two_body``).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

R, RHO, E, NU, MU, REST = 0.5e-3, 2700.0, 1e7, 0.28, 0.5, 0.5
DT, STEPS = 5e-6, 300


def _sha(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        if a.dtype.hasobject:       # (its bytes would be pointers, another digest every run)
            raise TypeError(f"cannot digest an object array of shape {a.shape}")
        h.update(str((a.dtype, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:20]


def bed(model: str) -> dict:
    from adhesio.dem import ContactModel, HertzMindlin, ParticleState, Simulation, Tomas2007, box_walls
    from adhesio.material import TomasMaterial

    rng = np.random.default_rng(26)
    k = 6
    g = (np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5)
    x = g * 1.96 * R + rng.uniform(-0.02, 0.02, g.shape) * R
    v = rng.normal(0, 0.05, x.shape)
    w = rng.normal(0, 50.0, x.shape)
    st = ParticleState.spheres(x, R, RHO, v=v, omega=w)
    if model == "hertz-mindlin":
        cm = ContactModel([HertzMindlin(E=E, nu=NU, mu=MU, restitution=REST)])
    else:
        m = TomasMaterial.equal_spheres(2 * R, E, NU, C_H=1e-19, a0=0.4e-9, p_f=3e5, mu_i=MU,
                                        kappa_A=5.0 / 6.0, F_H0_given=6.3e-5, kappa_p_given=0.1,
                                        name="cohesive-mm")
        cm = ContactModel([Tomas2007(m)])
    L = k * 1.96 * R
    walls = box_walls((0, 0, 0), (L, L, 2 * L), faces=("x-", "x+", "y-", "y+", "z-"))
    sim = Simulation(st, cm, walls=walls, dt=DT, gravity=(0, 0, -9.81), energy_every=10, threads=1)
    sim.run(STEPS)
    ca = sim.contact_arrays()
    out = {"x": _sha(sim.state.x), "v": _sha(sim.state.v), "omega": _sha(sim.state.omega),
           "energy": _sha(*[np.asarray(sim.energy[key]) for key in sorted(sim.energy)]),
           "contacts": _sha(*[np.asarray(ca[key]) for key in sorted(ca) if not key.endswith("history")]),
           # the history columns, of particle pairs and of wall contacts (dicts: name -> array)
           "history": _sha(*[np.asarray(ca[h][key]) for h in sorted(ca) if h.endswith("history")
                             for key in sorted(ca[h])])}
    return out


def two_body() -> dict:
    from tests.dem import test_two_body as tb

    out = {}
    for path in tb.case_paths():
        res = tb.run_case(tb.load_case(path))
        vals = []
        for s in res["stages"]:
            for key in sorted(s):
                if key == "history":
                    for hk in sorted(s["history"]):
                        vals.append(np.asarray(s["history"][hk], float).ravel())
                elif key != "name":
                    vals.append(np.asarray(s[key], float).ravel())
        out[path.stem] = _sha(np.concatenate(vals))
    return out


def digests() -> dict:
    import numba

    numba.set_num_threads(1)
    return {"hertz-mindlin": bed("hertz-mindlin"), "tomas2007": bed("tomas2007"), "two-body": two_body()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", metavar="JSON", help="digests of an earlier run: exit 1 on a difference")
    a = ap.parse_args(argv)
    d = digests()
    if not a.compare:
        print(json.dumps(d, indent=1))
        return 0
    with open(a.compare, encoding="utf-8") as f:
        ref = json.load(f)
    bad = [f"{grp}.{key}" for grp in sorted(set(ref) | set(d))
           for key in sorted(set(ref.get(grp, {})) | set(d.get(grp, {})))
           if ref.get(grp, {}).get(key) != d.get(grp, {}).get(key)]
    print("identical" if not bad else "differ: " + ", ".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
