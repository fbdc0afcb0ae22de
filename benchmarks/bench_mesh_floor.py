"""Cost of a meshed floor against a plane wall: one settled bed, the same steps on both.

A bed of spheres (R = 0.5 mm, Hertz-Mindlin, side walls planes) is settled on a plane floor,
then copied into two simulations: one with the plane floor, one with the floor as a triangle
mesh (a square of 2 n^2 triangles, jittered, larger than the box).  Both run the same steps,
alternating in blocks within one process, and the script prints the wall time per step of
each and their ratio (mesh / plane):

    python benchmarks/bench_mesh_floor.py [--n 2000] [--steps 2000] [--triangles-per-side 40]
        [--threads 1]
"""
from __future__ import annotations

import argparse
import time
import warnings

import numba
import numpy as np

R, RHO = 0.5e-3, 2700.0


def floor_mesh(lo, hi, n, seed=0):
    from adhesio.dem.geometry import GeometryWarning, TriangleMesh

    gx = np.linspace(lo, hi, n + 1)
    X, Y = np.meshgrid(gx, gx, indexing="ij")
    rng = np.random.default_rng(seed)
    d = 0.3 * (hi - lo) / n
    X[1:-1, 1:-1] += rng.uniform(-d, d, X[1:-1, 1:-1].shape)
    Y[1:-1, 1:-1] += rng.uniform(-d, d, Y[1:-1, 1:-1].shape)
    pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    tri = []
    for i in range(n):
        for j in range(n):
            a = i * (n + 1) + j
            tri += [(a, a + n + 1, a + n + 2), (a, a + n + 2, a + 1)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return TriangleMesh(pts, tri)


def settled_bed(n, seed=1):
    from adhesio.dem import ContactModel, HertzMindlin, ParticleState, Simulation, box_walls

    side = int(round((n / 6) ** 0.5))
    L = side * 2.2 * R
    layers = int(np.ceil(n / side ** 2))
    g = np.stack(np.meshgrid(np.arange(side), np.arange(side), np.arange(layers), indexing="ij"),
                 -1).reshape(-1, 3)[:n]
    rng = np.random.default_rng(seed)
    x = (g + 0.5) * 2.2 * R + rng.uniform(-0.05, 0.05, g.shape) * R
    model = ContactModel([HertzMindlin(E=1e7, nu=0.28, mu=0.5, restitution=0.3)])
    st = ParticleState.spheres(x, R, RHO)
    walls = box_walls((0, 0, 0), (L, L, 4 * L), faces=("x-", "x+", "y-", "y+", "z-"))
    sim = Simulation(st, model, walls=walls, dt=5e-6)
    sim.run(6000)
    return sim, model, L


def make(sim0, model, L, mesh, threads):
    from adhesio.dem import ParticleState, Simulation, box_walls
    from adhesio.dem.geometry import MeshWall

    s0 = sim0.state
    st = ParticleState.spheres(s0.x.copy(), s0.radius.copy(), RHO, v=s0.v.copy(), omega=s0.omega.copy())
    faces = ("x-", "x+", "y-", "y+") if mesh is not None else ("x-", "x+", "y-", "y+", "z-")
    walls = box_walls((0, 0, 0), (L, L, 4 * L), faces=faces)
    return Simulation(st, model, walls=walls, meshes=[MeshWall(mesh)] if mesh is not None else (),
                      dt=5e-6, threads=threads, energy_every=0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="particles (default 2000)")
    ap.add_argument("--steps", type=int, default=2000, help="timed steps per simulation")
    ap.add_argument("--triangles-per-side", type=int, default=40,
                    help="the floor is 2 k^2 triangles (default k = 40: 3200)")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    sim0, model, L = settled_bed(a.n)
    mesh = floor_mesh(-0.1 * L, 1.1 * L, a.triangles_per_side)
    plane = make(sim0, model, L, None, a.threads)
    meshed = make(sim0, model, L, mesh, a.threads)
    for s in (plane, meshed):
        s.run(200)                                        # compile, build the lists
    t = {"plane": 0.0, "mesh": 0.0}
    block = max(a.steps // 5, 1)
    for _ in range(5):
        for key, s in (("plane", plane), ("mesh", meshed)):
            t0 = time.perf_counter()
            s.run(block)
            t[key] += time.perf_counter() - t0
    steps = 5 * block
    on_floor = int((meshed.meshes.live == 1).sum())
    print(f"bed: {a.n} spheres, {on_floor} touching the floor; floor: {len(mesh.triangles)} "
          f"triangles; {steps} steps on {numba.get_num_threads() if a.threads is None else a.threads} thread(s)")
    print(f"plane floor: {t['plane'] / steps * 1e6:.1f} us/step")
    print(f"mesh floor:  {t['mesh'] / steps * 1e6:.1f} us/step")
    print(f"ratio mesh/plane: {t['mesh'] / t['plane']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
