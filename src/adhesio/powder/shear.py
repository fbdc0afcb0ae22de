"""The shear-cell test (Jenike/Schulze procedure) in the stress-controlled simple-shear cell.

For every pre-shear normal stress sigma_pre (ascending):

1. **consolidate** the sample at sigma_pre (servo, no shear);
2. **pre-shear** at sigma_pre with gamma_dot(sigma_pre) until steady state: the mean stress
   ratio tau/sigma over the last ``window`` of strain differs by less than ``steady_tol`` from
   the window before (after ``min_strain``), or ``max_strain``; the steady-state point
   (sigma_pre, tau_pre) is the mean over the last window.  The state is checkpointed.
3. for every shear normal stress sigma_sh = f sigma_pre (f in ``fractions``): restart **from the
   checkpoint of the pre-sheared state** (a DEM cell can be cloned, so the re-pre-shear that a
   real tester needs between points is exact here), stop the shear, servo to sigma_sh
   (**unload**), then **shear to failure** at gamma_dot(sigma_sh) until the shear stress has
   peaked (fallen ``peak_drop`` below its maximum) or stopped rising (plateau) or
   ``max_strain_sh``.  The yield point is the largest chunk-averaged tau.

The next sigma_pre starts from the pre-sheared state of the previous one.  Each stage's result
goes to ``results.json`` and its end state to a checkpoint, so ``resume`` skips finished stages.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..dem import io
from ..errors import ParameterError
from . import quasistatic as qs
from .analysis import evaluate_locus
from .sample import Cell, CellSpec, StageRecord, consolidate, prepare, record_row


@dataclass(frozen=True)
class ShearProtocol:
    """Parameters of the shear test (SI)."""

    sigma_pre: tuple = (2e3, 5e3, 10e3)
    fractions: tuple = (0.3, 0.6)
    inertial_number: float = qs.I_TARGET
    min_strain: float = 0.15
    max_strain: float = 0.5
    window: float = 0.05
    steady_tol: float = 0.05
    max_strain_sh: float = 0.2
    peak_drop: float = 0.05
    chunk_strain: float = 0.005
    #: time step of each consolidation level from its own sigma_pre (else from the largest)
    dt_per_level: bool = True

    def __post_init__(self):
        sp = tuple(float(s) for s in self.sigma_pre)
        if not sp or any(not (math.isfinite(s) and s > 0) for s in sp):
            raise ParameterError("sigma_pre", self.sigma_pre, "positive stresses [Pa]")
        if any(not (0 < f < 1) for f in self.fractions) or not self.fractions:
            raise ParameterError("fractions", self.fractions, "values in (0, 1)")
        if len(self.fractions) < 2:
            raise ParameterError("fractions", self.fractions, "at least two (a yield locus is a line)")
        if not (0 < self.inertial_number <= 0.1):
            raise ParameterError("inertial_number", self.inertial_number, "(0, 0.1]")
        if not (0 < self.min_strain <= self.max_strain):
            raise ParameterError("max_strain", self.max_strain, f"[min_strain = {self.min_strain}, inf)")

    def as_dict(self):
        d = asdict(self)
        d["sigma_pre"] = list(self.sigma_pre)
        d["fractions"] = list(self.fractions)
        return d


def _model_info(material) -> dict:
    """What results.json records of the contact law (the CLI passes a fuller record)."""
    from dataclasses import fields, is_dataclass

    if is_dataclass(material):
        d = {f.name: getattr(material, f.name) for f in fields(material)}
        d = {k: v for k, v in d.items() if isinstance(v, (int, float, str, bool)) or v is None}
    else:  # pragma: no cover
        d = {}
    d["law"] = "tomas2007" if type(material).__name__ == "TomasMaterial" else "hertz-mindlin"
    return d


def _chunk(cell: Cell, gamma_dot: float, strain: float) -> int:
    return max(100, int(round(strain / (gamma_dot * cell.sim.dt))))


def _shear_stage(cell: Cell, sigma: float, proto: ShearProtocol, mode: str, rec: StageRecord,
                 progress=None) -> dict:
    """Shear at sigma until steady ('pre') or failure ('sh'); returns the stage summary."""
    # 10 % below the target: the stress (and so I) fluctuates about its set value
    gd = qs.shear_rate(0.9 * proto.inertial_number, cell.d50, cell.spec.rho, sigma)
    chunk = _chunk(cell, gd, proto.chunk_strain)
    g0 = cell.strain
    # servo speed limit: above the dilatancy rate (~ gamma_dot H tan(psi), psi < 45 deg)
    rate = max(3 * gd, qs.shear_rate(1e-2, cell.d50, cell.spec.rho, sigma))
    taus, sigs, gams, Is = [], [], [], []
    status = "max strain"
    nwin = max(2, int(round(proto.window / proto.chunk_strain)))
    max_strain = proto.max_strain if mode == "pre" else proto.max_strain_sh
    steps = 0
    while True:
        avg = cell.run(chunk, sigma, gd, max_strain_rate=rate)
        steps += chunk
        row = record_row(cell, avg, gd)
        rec.add(**row)
        taus.append(avg["tau"])
        sigs.append(avg["sigma"])
        gams.append(cell.strain - g0)
        Is.append(row["I"])
        if progress:
            progress(mode, sigma, gams[-1], avg["tau"], avg["sigma"])
        g = gams[-1]
        if mode == "pre":
            if g >= proto.min_strain and len(taus) >= 2 * nwin:
                r = np.array(taus) / np.maximum(np.array(sigs), 1e-30)
                a, b = r[-nwin:].mean(), r[-2 * nwin:-nwin].mean()
                if abs(a - b) <= proto.steady_tol * abs(a):
                    status = "steady"
                    break
        else:
            t = np.convolve(taus, np.ones(3) / 3, mode="valid") if len(taus) >= 3 else np.array(taus)
            k = int(np.argmax(t))
            if g >= 0.02 and t[-1] < (1 - proto.peak_drop) * t[k]:
                status = "peak"
                break
            if g >= 0.05 and len(t) > nwin and t[-1] <= t[-nwin] * 1.005 and k < len(t) - 1:
                status = "plateau"
                break
        if g >= max_strain:
            break
    taus, sigs, Is = np.array(taus), np.array(sigs), np.array(Is)
    if mode == "pre":
        w = slice(-nwin, None)
        tau, sig = float(taus[w].mean()), float(sigs[w].mean())
    else:
        w = np.ones(SMOOTH) / SMOOTH
        t = np.convolve(taus, w, mode="valid") if len(taus) >= SMOOTH else taus
        s = np.convolve(sigs, w, mode="valid") if len(sigs) >= SMOOTH else sigs
        k = int(np.argmax(t))
        tau, sig = float(t[k]), float(s[k])
    # contact (Love-Weber) stresses: mean of the samples over the last window of the stage
    lw = rec.rows[-min(nwin, len(gams)):]
    s_lw = dict(rec.rows[-1])
    s_lw["sxz"] = float(np.mean([r["sxz"] for r in lw]))
    s_lw["szz"] = float(np.mean([r["szz"] for r in lw]))
    # boundary stresses at the same instants (the identity of the two holds at every instant
    # of a quasi-static state, up to the particles' inertia)
    tb = float(np.mean([r["tau_now"] for r in lw]))
    sb = float(np.mean([r["sigma_now"] for r in lw]))
    return {"mode": mode, "sigma_target": sigma, "sigma": sig, "tau": tau, "status": status,
            "strain": float(gams[-1]), "steps": steps, "gamma_dot": gd,
            "I_mean": float(np.mean(Is)), "I_max": float(np.max(Is)),
            "I_flag": qs.flag(float(np.mean(Is)), proto.inertial_number),
            "tau_contacts": -s_lw["sxz"], "sigma_contacts": s_lw["szz"],
            "tau_boundary_window": tb, "sigma_boundary_window": sb,
            "porosity": s_lw["porosity"], "Z": s_lw.get("Z", float("nan"))}


class ShearTest:
    """The whole procedure with a results folder and resume.

    out/ results.json (stages, loci), table.csv, checkpoints/*.h5, vtk/*.vtu, series/*.csv
    """

    def __init__(self, material, spec: CellSpec, proto: ShearProtocol, out, threads=None,
                 label: str = "", progress=None, vtk: bool = True, model: dict | None = None,
                 cell: str = "layers"):
        from .periodic import cell_class

        self.material, self.spec, self.proto = material, spec, proto
        self.cell_type = cell_class(cell)   # "layers" (rough boundary layers) or "periodic"
        self.out = Path(out)
        self.threads = threads
        self.label = label
        self.progress = progress
        self.vtk = vtk
        self.cell: Cell | None = None
        self.results = {"label": label, "spec": self._spec_record(), "protocol": proto.as_dict(),
                        "model": _model_info(material) if model is None else dict(model),
                        "threads": threads, "stages": {}, "loci": [], "wall_time": 0.0}

    def _spec_record(self) -> dict:
        """The sample's record in results.json (the cell kind only when not the default, so
        folders of the layered cell written before the periodic one existed still resume)."""
        d = self.spec.as_dict()
        if self.cell_type.kind != "layers":
            d["cell"] = self.cell_type.kind
        return d

    # ------------------------------------------------------------------ files
    def _ckpt(self, name):
        return self.out / "checkpoints" / f"{name}.h5"

    def _save_results(self):
        self.out.mkdir(parents=True, exist_ok=True)
        tmp = self.out / "results.json.tmp"
        tmp.write_text(json.dumps(self.results, indent=1, default=float))
        os.replace(tmp, self.out / "results.json")

    def _finish(self, name, summary, rec: StageRecord | None):
        """Checkpoint + series + result of a finished stage (checkpoint first: a stage counts as
        done only when its end state is on disk)."""
        io.save_checkpoint(self._ckpt(name), self.cell.sim,
                           {"stage": name, "strain": self.cell.strain, "servo_gain": self.cell.servo_gain,
                            "servo_sigma": self.cell.servo_sigma, "servo_ierr": self.cell.servo_ierr,
                            "steps_total": self.cell.steps_total})
        if rec is not None and rec.rows:
            d = self.out / "series"
            d.mkdir(parents=True, exist_ok=True)
            keys = list(rec.rows[0])
            with open(d / f"{name}.csv", "w") as f:
                f.write(",".join(keys) + "\n")
                for r in rec.rows:
                    f.write(",".join(f"{r.get(k, float('nan')):.8g}" for k in keys) + "\n")
        if self.vtk:
            d = self.out / "vtk"
            d.mkdir(parents=True, exist_ok=True)
            st = self.cell.sim.state
            io.write_particles_vtk(str(d / name), st, extra={"boundary": (st.id >= self.spec.n).astype(np.int32)})
        summary["steps_total"] = self.cell.steps_total
        summary["dt"] = self.cell.sim.dt
        summary["wall_time"] = time.perf_counter() - self._t0
        self.results["stages"][name] = summary
        self._save_results()

    def _load(self, name):
        meta = io.restore_checkpoint(self.cell.sim, self._ckpt(name))
        self.cell.strain = float(meta.get("strain", 0.0))
        self.cell.servo_gain = meta.get("servo_gain")   # the servo's adapted gain
        self.cell.servo_sigma = meta.get("servo_sigma")
        self.cell.servo_ierr = float(meta.get("servo_ierr", 0.0))
        self.cell.steps_total = int(meta.get("steps_total", 0))

    # ------------------------------------------------------------------ procedure
    def run(self, resume: bool = False) -> dict:
        self._t0 = time.perf_counter()
        t_start = time.perf_counter()
        done = {}
        if resume and (self.out / "results.json").exists():
            old = json.loads((self.out / "results.json").read_text())
            same_model = "model" not in old or \
                old["model"] == json.loads(json.dumps(self.results["model"], default=float))
            if old.get("spec") != json.loads(json.dumps(self._spec_record())) or \
                    old.get("protocol") != json.loads(json.dumps(self.proto.as_dict())) or not same_model:
                raise ParameterError("--resume", str(self.out), "a results folder of the same test",
                                     "its sample or protocol differ")
            done = old["stages"]
            self.results["stages"] = done
            self.results["wall_time"] = old.get("wall_time", 0.0)
        sp = sorted(float(s) for s in self.proto.sigma_pre)
        smax = max(sp)
        last = None
        if "prep" in done:
            self.cell = self.cell_type(self.material, self.spec, sigma_max=smax, threads=self.threads)
            last = "prep"
        else:
            rec = StageRecord("prep")
            self.cell, summ = prepare(self.material, self.spec, sp[0],
                                      sigma_max=sp[0] if self.proto.dt_per_level else smax,
                                      threads=self.threads, record=rec, cell_type=self.cell_type)
            summ["I_flag"] = ""
            self._finish("prep", summ, rec)
            last = None
        for k, s in enumerate(sp):
            pre = f"pre{k}"
            if pre not in done:
                if last is not None:
                    self._load(last)
                if self.proto.dt_per_level:
                    # forces of level k stay below those of sigma_pre[k]; the shear points of
                    # the level restart from its checkpoint, which carries this step
                    self.cell.set_stress_level(s)
                rec = StageRecord(pre)
                c = consolidate(self.cell, s, record=rec, i_target=5e-3, max_steps=200000)
                summ = _shear_stage(self.cell, s, self.proto, "pre", rec, self.progress)
                summ["consolidation_converged"] = c["converged"]
                self._finish(pre, summ, rec)
            last = pre
            for m, f in enumerate(self.proto.fractions):
                name = f"sh{k}_{m}"
                if name in done:
                    continue
                self._load(pre)
                rec = StageRecord(name)
                ssh = f * s
                c = consolidate(self.cell, ssh, record=rec, i_target=5e-3, max_steps=100000)
                summ = _shear_stage(self.cell, ssh, self.proto, "sh", rec, self.progress)
                summ["unload_converged"] = c["converged"]
                self._finish(name, summ, rec)
        self.results["wall_time"] = self.results.get("wall_time", 0.0) + time.perf_counter() - t_start
        self.evaluate()
        return self.results

    def evaluate(self) -> list:
        """Yield loci from the stage results (also usable on a loaded results.json)."""
        return evaluate_results(self.results, self.out)


SMOOTH = 5  # chunks (0.025 strain) of the running mean whose maximum is the yield point


def _read_series(path):
    import csv

    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]} if rows else {}


def _yield_point(path, smooth=SMOOTH):
    """(sigma, tau) at the maximum of the running mean of tau over the shear part of a stage
    (the maximum of a noisy signal is biased high; averaging over ``smooth`` chunks limits it)."""
    d = _read_series(path)
    g = d["strain"]
    sh = g > g[0] + 1e-12
    t, sg = d["tau"][sh], d["sigma"][sh]
    if len(t) < smooth:
        return float(sg.mean()), float(t.max())
    w = np.ones(smooth) / smooth
    tm, sm = np.convolve(t, w, "valid"), np.convolve(sg, w, "valid")
    k = int(np.argmax(tm))
    return float(sm[k]), float(tm[k])


def _principal(path, window):
    """Major and minor principal stress of the mean contact stress tensor (x-z plane) over the
    last ``window`` chunks of a pre-shear: the consolidation stress measured directly."""
    d = _read_series(path)
    n = min(window, len(d["szz"]))
    sxx, szz, sxz = (float(d[k][-n:].mean()) for k in ("sxx", "szz", "sxz"))
    c, r = 0.5 * (sxx + szz), math.hypot(0.5 * (sxx - szz), sxz)
    return c + r, c - r


def evaluate_results(results: dict, out=None) -> list:
    st = results["stages"]
    sp = sorted(float(s) for s in results["protocol"]["sigma_pre"])
    pr = results["protocol"]
    nwin = max(2, int(round(pr["window"] / pr["chunk_strain"])))
    ser = Path(out) / "series" if out is not None else None
    loci = []
    for k, s in enumerate(sp):
        pre = st.get(f"pre{k}")
        names = [n for n in sorted(st) if n.startswith(f"sh{k}_")]
        shs = [st[n] for n in names]
        if pre is None or len(shs) < 2:
            continue
        pts = [(x["sigma"], x["tau"]) for x in shs]
        s1t = s2t = float("nan")
        if ser is not None and all((ser / f"{n}.csv").exists() for n in names):
            pts = [_yield_point(ser / f"{n}.csv") for n in names]
        if ser is not None and (ser / f"pre{k}.csv").exists():
            s1t, s2t = _principal(ser / f"pre{k}.csv", nwin)
        yl = evaluate_locus(pre["sigma"], pre["tau"], [p[0] for p in pts], [p[1] for p in pts])
        d = yl.as_dict()
        d["sigma_1_tensor"], d["sigma_2_tensor"] = s1t, s2t
        d["ff_c_tensor"] = s1t / yl.sigma_c if yl.sigma_c > 0 else math.inf
        d["sigma_pre_target"] = s
        d["steady"] = pre["status"] == "steady"
        d["I_max"] = max([pre["I_mean"]] + [x["I_mean"] for x in shs])
        d["I_flag"] = qs.flag(d["I_max"], results["protocol"]["inertial_number"])
        loci.append(d)
    results["loci"] = loci
    if out is not None:
        out = Path(out)
        tmp = out / "results.json.tmp"
        tmp.write_text(json.dumps(results, indent=1, default=float))
        os.replace(tmp, out / "results.json")
        write_table(results, out / "table.csv")
    return loci


def write_table(results: dict, path) -> None:
    """One row per yield locus: the quantities a shear tester reports."""
    keys = ["sigma_pre", "tau_pre", "sigma_1", "sigma_2", "sigma_c", "ff_c", "phi_e", "phi_i",
            "phi_st", "tau_c", "sigma_1_tensor", "ff_c_tensor", "steady", "I_max", "I_flag"]
    with open(path, "w") as f:
        f.write(",".join(keys) + "\n")
        for d in results["loci"]:
            f.write(",".join(str(d[k]) if isinstance(d[k], (str, bool)) else f"{d[k]:.6g}" for k in keys) + "\n")


__all__ = ["ShearProtocol", "ShearTest", "evaluate_results", "write_table"]
