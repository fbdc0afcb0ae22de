"""Throughput of the full 6-DOF Tomas contact kernel (the one the DEM engine calls).

Evaluates `kernels.tomas_contacts` for 10^6 contacts (default) over a number of steps: each step
every contact gets a new centre approach (a random walk through loading, unloading, reloading
and occasional detachment) and random in-plane tangential, rolling and twist increments of the
order of their limit displacements, so every branch of every DOF is exercised.  Prints contact
evaluations per second per core, for 1 thread and for all threads, and the history memory.

    python benchmarks/bench_kernels.py [--contacts 1000000] [--steps 10]
"""
from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from adhesio import limestone
from adhesio.contact.tomas import history as H
from adhesio.contact.tomas import kernels as K
from adhesio.contact.tomas.params import contact_parameters


def make_inputs(C, steps, seed=0):
    rng = np.random.default_rng(seed)
    m = limestone()
    n = rng.normal(size=(C, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    h0 = rng.uniform(0.05e-9, 0.6e-9, C)
    walk = np.cumsum(rng.normal(scale=0.03e-9, size=(steps, C)), axis=0) + h0
    def inplane(scale):
        d = rng.normal(scale=scale, size=(steps, C, 3))
        return d - np.sum(d * n, axis=2)[..., None] * n
    return (contact_parameters(m), n, walk, inplane(2e-11), inplane(3e-5),
            rng.normal(scale=2e-3, size=(steps, C)))


def run(C, steps, threads):
    numba.set_num_threads(threads)
    p, n, walk, dt, dr, tw = make_inputs(C, steps)
    hist = H.new_history(C)
    out = np.zeros((C, K.NOUT))
    K.tomas_contacts(p, hist, walk[0], n, dt[0], dr[0], tw[0], out)   # compile + first loading
    t = time.perf_counter()
    for s in range(1, steps):
        K.tomas_contacts(p, hist, walk[s], n, dt[s], dr[s], tw[s], out)
    wall = time.perf_counter() - t
    branches = np.bincount(hist[:, H.N_BR].astype(int), minlength=6)
    return C * (steps - 1) / wall, wall, branches, hist.nbytes / C


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--contacts", type=int, default=1_000_000)
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args(argv)
    nmax = numba.config.NUMBA_NUM_THREADS
    print(f"full 6-DOF Tomas kernel, {a.contacts} contacts x {a.steps - 1} timed steps")
    base = None
    for th in sorted({1, nmax}):
        rate, wall, br, bpc = run(a.contacts, a.steps, th)
        base = base or rate
        names = ", ".join(f"{H.BRANCH_NAMES[k]} {v}" for k, v in enumerate(br) if v)
        print(f"threads={th}: {rate:.3e} contact evaluations/s ({rate / th:.3e} per core), "
              f"speed-up {rate / base:.2f}x, wall {wall:.2f} s")
    print(f"final branches: {names}")
    print(f"history: {H.NHIST} float64 = {bpc:.0f} bytes per contact")


if __name__ == "__main__":
    main()
