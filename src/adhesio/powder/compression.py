"""Confined uniaxial compression (periodic oedometer) with unloading steps.

The cell of :mod:`adhesio.powder.sample` without shear: periodic in x and y, so the lateral
strain is zero (the oedometer condition); the top layer is servo-controlled to each stress of
a load path, e.g. 1, 2, 5, 10 kPa, unload to 5 and 2 kPa, reload to 20 kPa.  At every step the
sample is held until the stress is within tolerance and calm; reported: axial strain (from the
first step's height), porosity and bulk density, the contact stress tensor, K0 = (sigma_xx + sigma_yy) / (2
sigma_zz) from the contacts (the periodic sides have no wall to measure on), the coordination
number and the inertial number of the compression.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ..dem import io
from ..errors import ParameterError
from .sample import CellSpec, StageRecord, consolidate, prepare, record_row

DEFAULT_PATH = (1e3, 2e3, 5e3, 10e3, 5e3, 2e3, 20e3)


#: the hold after each load step: HOLD_STEPS steps at the step's stress, the contact stress
#: sampled every HOLD_STEPS / HOLD_SAMPLES steps
HOLD_STEPS, HOLD_SAMPLES = 200, 10


def _hold(cell, sigma: float) -> dict:
    """The row of a load step: the cell held at ``sigma`` for HOLD_STEPS steps; the boundary
    stress averaged over the hold, the contact stress tensor (``sxx, syy, szz``) the mean of
    HOLD_SAMPLES snapshots, ``szz_sd`` their standard deviation (a sample of a hundred
    particles rings: one snapshot may lie 20 % from the mean), the rest of the hold's end."""
    import numpy as np

    per = HOLD_STEPS // HOLD_SAMPLES
    sig, tau, snaps = [], [], []
    for _ in range(HOLD_SAMPLES):
        a = cell.run(per, sigma, 0.0)
        sig.append(a["sigma"])
        tau.append(a["tau"])
        snaps.append(cell.contact_stress())
    a = dict(a, sigma=float(np.mean(sig)), tau=float(np.mean(tau)))
    row = record_row(cell, a, 0.0)
    mean = np.mean(snaps, axis=0)
    row.update(sxx=float(mean[0, 0]), syy=float(mean[1, 1]), szz=float(mean[2, 2]),
               szz_sd=float(np.std([t[2, 2] for t in snaps], ddof=1)))
    return row


def run_compression(material, spec: CellSpec, path=DEFAULT_PATH, out=None, threads=None,
                    resume: bool = False, vtk: bool = True, progress=None,
                    i_target: float = 5e-3, cell: str = "layers", stop=None) -> dict:
    """Run the load path; returns {'steps': [...], 'prep': {...}} (also written to out).
    ``cell``: "layers" (the bulk between rough boundary layers) or "periodic" (the bulk alone,
    the period along z servo-controlled: :mod:`periodic`).  ``stop()``: asked after every
    step's checkpoint (``DeferredSignals.check``); its StopRequested leaves with ``.step`` (the
    engine's), ``.checkpoint`` (that step's) and ``.stage``, and a resume continues exactly."""
    from .periodic import cell_class

    cell_type = cell_class(cell)
    path = [float(s) for s in path]
    if len(path) < 2 or any(not (s > 0) for s in path):
        raise ParameterError("path", path, "two or more positive stresses [Pa]")
    out = Path(out) if out is not None else None
    spec_record = spec.as_dict()
    if cell_type.kind != "layers":   # (folders of the layered cell keep their old record)
        spec_record["cell"] = cell_type.kind
    res = {"spec": spec_record, "path": path, "steps": [], "wall_time": 0.0}
    done = 0
    t0 = time.perf_counter()
    ck = (lambda k: out / "checkpoints" / f"step{k}.h5") if out else None
    if resume and out and (out / "results.json").exists():
        old = json.loads((out / "results.json").read_text())
        if old["spec"] != json.loads(json.dumps(spec_record)) or old["path"][:len(old["steps"])] != path[:len(old["steps"])]:
            raise ParameterError("--resume", str(out), "a results folder of the same test")
        res = old
        done = len(old["steps"])
    if done:
        cell = cell_type(material, spec, sigma_max=max(path), threads=threads)
        meta = io.restore_checkpoint(cell.sim, ck(done - 1))
        h0 = float(meta["h0"])
        # the cell's servo state (checkpoints of older versions lack it: the servo starts anew)
        cell.servo_gain, cell.servo_sigma = meta.get("servo_gain"), meta.get("servo_sigma")
        cell.servo_ierr = float(meta.get("servo_ierr", 0.0))
        cell.steps_total = int(meta.get("steps_total", 0))
    else:
        rec = StageRecord("step0")
        cell, prep = prepare(material, spec, path[0], sigma_max=max(path), threads=threads, record=rec,
                             cell_type=cell_type)
        res["prep"] = prep
        h0 = cell.height()
    for k in range(done, len(path)):
        s = path[k]
        rec = StageRecord(f"step{k}")
        if k > 0:
            avg = consolidate(cell, s, record=rec, i_target=i_target, max_steps=300000)
        else:
            avg = {"converged": res["prep"]["converged"]}
        row = _hold(cell, s)
        row.update(sigma_target=s, strain_axial=1 - cell.height() / h0,
                   K0=0.5 * (row["sxx"] + row["syy"]) / row["szz"], converged=bool(avg["converged"]),
                   unloading=bool(k > 0 and s < path[k - 1]), steps_total=cell.steps_total,
                   wall_time=time.perf_counter() - t0 + res.get("wall_time", 0.0))
        res["steps"].append(row)
        if progress:
            progress(k, row)
        if out:
            io.save_checkpoint(ck(k), cell.sim, {"h0": h0, "step": k, "servo_gain": cell.servo_gain,
                                                 "servo_sigma": cell.servo_sigma,
                                                 "servo_ierr": cell.servo_ierr,
                                                 "steps_total": cell.steps_total})
            if vtk:
                (out / "vtk").mkdir(parents=True, exist_ok=True)
                io.write_particles_vtk(str(out / "vtk" / f"step{k}"), cell.sim.state)
            io.atomic_write_text(out / "results.json", json.dumps(res, indent=1, default=float))
            if stop is not None and k < len(path) - 1:
                from ..dem.operations import StopRequested

                try:
                    stop()
                except StopRequested as exc:
                    exc.step, exc.checkpoint, exc.stage = int(cell.sim.state.step), ck(k), f"step{k}"
                    raise
    res["wall_time"] = res.get("wall_time", 0.0) + time.perf_counter() - t0
    if out:
        keys = ["sigma_target", "szz", "szz_sd", "sxx", "syy", "K0", "strain_axial", "porosity", "bulk_density", "Z", "I",
                "converged", "unloading", "steps_total"]
        io.atomic_write_text(out / "table.csv", "".join(
            [",".join(keys) + "\n"] + [",".join(str(r[k]) if isinstance(r[k], bool) else f"{r[k]:.6g}"
                                               for k in keys) + "\n" for r in res["steps"]]))
        io.atomic_write_text(out / "results.json", json.dumps(res, indent=1, default=float))
    return res


__all__ = ["run_compression", "DEFAULT_PATH"]
