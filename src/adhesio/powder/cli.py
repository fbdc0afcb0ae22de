"""``adhesio test shear | compression | wall``: the powder tests from the command line.

    adhesio test shear --material limestone --sigma-pre 2kPa,5kPa,10kPa [--n 3000] [--out DIR] [--resume]
    adhesio test shear --seeds 1,2,3 [...]       # one sample per seed, and their spread
    adhesio test compression --material limestone --path 1kPa,2kPa,5kPa,10kPa,5kPa,20kPa [--out DIR]
    adhesio test wall --material limestone --sigma-w 10kPa,5kPa,2kPa [--wall-material rigid|particle]
                      [--wall-friction 0.3] [--out DIR] [--resume]     # Jenike's wall friction test

Units only here (pint through :mod:`adhesio.units`); errors are one line, exit code 2.
``--model hertz-mindlin`` runs the Hertz-Mindlin twin (E, nu of the material, ``--mu``,
``--mu-roll``) instead of the Tomas law: cohesionless, or with a constant DMT-type adhesion
(``--adhesion-work``; ``auto`` matches the material's F_H0).  ``--model jkr`` runs the JKR twin
(E, nu and mu_i of the material, ``--mu`` and ``--mu-roll`` overriding; the work of adhesion
matches F_H0 to the JKR pull-off force unless ``--adhesion-work`` is given).
"""
from __future__ import annotations

import argparse
import math
import sys
import threading
import time
import warnings
from pathlib import Path

from .._argparse import EXIT_USAGE, Parser, UsageError
from .._cliargs import add_wall_contact_options, join_negative_values
from ..errors import AdhesioError, ParameterError


class Progress:
    """What a long powder test is doing, from its first second, with a total and an ETA.

    ``stages`` are (name, strain budget) pairs in run order (budget 0: a stage measured by
    time only, e.g. the sample preparation).  :meth:`at` reports the current stage and its
    strain; a background thread prints the state every ``every`` seconds: one updating line on
    a terminal, plain lines when the output is piped.  The ETA extrapolates the strain rate
    since the first strain step (stages stop early at steady state or at the peak, so it is an
    upper estimate); before that it says so."""

    def __init__(self, stages, stream=None, quiet=False, every=None, what="stage"):
        self.stages = list(stages)
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = every if every is not None else (1.0 if self.tty else 10.0)
        self.what = what
        self.k, self.x, self.detail = 0, 0.0, ""
        self.total = sum(b for _, b in self.stages)
        self.t0 = time.perf_counter()
        self.t1 = self.done1 = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        self._width = 0

    def done(self) -> float:
        return sum(b for _, b in self.stages[:self.k]) + min(self.x, self.stages[self.k][1])

    def at(self, k: int, x: float = 0.0, detail: str = ""):
        with self._lock:
            new = k != self.k
            self.k, self.x, self.detail = max(0, min(k, len(self.stages) - 1)), float(x), detail
            if self.stages[self.k][1] > 0 and self.t1 is None:
                self.t1, self.done1 = time.perf_counter(), self.done()
        if new and not self.tty:
            self._print()

    def line(self) -> str:
        now = time.perf_counter()
        name, budget = self.stages[self.k]
        head = f"[{now - self.t0:6.0f} s] {self.what} {self.k + 1}/{len(self.stages)} {name}"
        if budget > 0:
            head += f" (strain {self.x:.3f} of at most {budget:g})"
        if self.detail:
            head += f"  {self.detail}"
        done = self.done()
        if self.t1 is not None and done > self.done1 and now > self.t1:
            rate = (done - self.done1) / (now - self.t1)
            eta = (self.total - done) / rate
            head += f"  {100 * done / self.total:5.1f} %  ETA {_hms(eta)}"
        elif self.total > 0:
            head += "  ETA: once the first strain steps are done"
        return head

    def _print(self, final=False):
        if self.quiet:
            return
        text = self.line()
        if self.tty:
            pad = max(0, self._width - len(text))
            self._width = len(text)
            self.stream.write("\r" + text + " " * pad + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def _loop(self):
        wait = min(1.0, self.every)     # the first line after a second: a refusal comes first
        while not self._stop.wait(wait):
            with self._lock:
                self._print()
            wait = self.every

    def __enter__(self):
        if not self.quiet:
            self._thread = threading.Thread(target=self._loop, name="adhesio-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.tty and not self.quiet and self._width:
            self.stream.write("\n")
            self.stream.flush()
        return False


def _hms(seconds: float) -> str:
    s = int(round(max(0.0, seconds)))
    return f"{s // 3600:d}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60:d}:{s % 60:02d}"


def _shear_stages(sigma_pre, fractions, proto):
    """(name, strain budget) of the stages of a shear test, in run order."""
    out = [("preparation and first consolidation", 0.0)]
    for s in sorted(sigma_pre):
        out.append((f"pre-shear at {s / 1e3:g} kPa", proto.max_strain))
        for f in fractions:
            out.append((f"shear to failure at {f * s / 1e3:.3g} kPa", proto.max_strain_sh))
    return out


#: output folder of the running test (for the message of an interrupt)
_OUT = None


def _stresses(text: str, name: str) -> list[float]:
    from ..units import parse_quantity

    out = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        out.append(parse_quantity(name, part, "pressure", require_unit=True))
    if not out or any(v <= 0 for v in out):
        raise ParameterError(name, text, "a comma-separated list of positive (compressive) stresses "
                                         "such as 2kPa,5kPa; a negative stress is a tension")
    return out


def _floats(text: str, name: str, lo: float, hi: float) -> list[float]:
    try:
        v = [float(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        raise ParameterError(name, text, f"comma-separated numbers in ({lo}, {hi})") from None
    if not v or any(not (lo < x < hi) for x in v):
        raise ParameterError(name, text, f"comma-separated numbers in ({lo}, {hi})")
    return v


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """--help with every default: appended unless the text gives it or there is none."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if "default" in text or d is None or d is False or d is argparse.SUPPRESS or d == [] \
                or not action.option_strings:
            return text
        return super()._get_help_string(action)


class _ModelChoices:
    """The ``--model`` choices: the registered laws with a powder form
    (:func:`adhesio.powder.models.models`), read from the law registry when a value is checked
    or the choices are printed (the parser itself stays light)."""

    def _names(self) -> tuple[str, ...]:
        from .models import models

        return models()

    def __contains__(self, name) -> bool:
        return name in self._names()

    def __iter__(self):
        return iter(self._names())


def _parser():
    p = Parser(prog="adhesio test", description="powder tests in DEM (docs/powder.md)")
    sub = p.add_subparsers(dest="test")
    runtime = {"shear": "The default test (n = 3000, 3 levels, each a pre-shear and 4 shear points) "
                        "takes roughly half an hour on 2 cores (17-19 min measured with 2 shear "
                        "points per level); the time grows about linearly with --n and with the "
                        "number of stages.  Progress, with the stage, the total and an ETA, goes "
                        "to stderr.",
               "compression": "The run time grows about linearly with --n and with the number of "
                              "stresses of --path.  Progress, with the step, the total and an "
                              "ETA, goes to stderr.",
               "wall": "The run time grows about linearly with --n and with the number of "
                       "stresses of --sigma-w (each a sliding stage to steady state).  Progress, "
                       "with the stage, the total and an ETA, goes to stderr."}
    for name in ("shear", "compression", "wall"):
        s = sub.add_parser(name, prog=f"adhesio test {name}", epilog=runtime[name],
                           formatter_class=_Help)
        s.add_argument("--material", default="limestone", help="preset or TOML file")
        s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="material override with units, e.g. kappa_p=0.076 or E=10MPa (repeatable)")
        s.add_argument("--model", choices=_ModelChoices(), default="tomas2007",
                       help="contact law: the Tomas law of the material, or its hertz-mindlin or "
                            "jkr twin (docs/powder.md)")
        s.add_argument("--mu", type=float, default=None,
                       help="friction coefficient [-] (hertz-mindlin: default 0.5; jkr: default "
                            "the material's mu_i)")
        s.add_argument("--mu-roll", type=float, default=None,
                       help="rolling friction coefficient [-] (hertz-mindlin, jkr; default 0)")
        s.add_argument("--adhesion-work", default=None,
                       help="work of adhesion w (e.g. 0.35J/m^2), or 'auto': the w whose pull-off "
                            "force matches the material's F_H0 (hertz-mindlin: constant 2 pi w R*, "
                            "default 0; jkr: (3/2) pi w R* at R* = d/4, default auto)")
        # = CellSpec.n (not imported here: the parser stays light; a test checks they agree)
        s.add_argument("--n", type=int, default=3000,
                       help="bulk particles (run time grows about linearly with n)")
        s.add_argument("--seed", type=int, default=1, help="seed of the sample's random packing")
        if name == "shear":
            s.add_argument("--seeds", default=None, metavar="K,K,...",
                           help="run one sample per seed (DIR/seed<K>/) and write their mean and "
                                "spread (DIR/ensemble.csv, .json, flow_function_ensemble.png); "
                                "default: one sample, of --seed")
        # = CellSpec.sigma_ln (test_cell.py checks they agree)
        s.add_argument("--sigma-ln", type=float, metavar="S", default=0.2, help="standard deviation of ln d [-] (log-normal sizes)")
        s.add_argument("--preparation", choices=("dense", "loose"), default="dense",
                       help="dense: affine compaction of a jittered lattice; loose: the particles "
                            "settle onto each other under their adhesion, then the deposit is "
                            "compacted (docs/powder.md)")
        s.add_argument("--density", default="2700kg/m^3", help="particle density with unit")
        s.add_argument("--inertial-number", type=float, default=1e-3,
                       help="target inertial number of the shear stages [-] (quasi-static: <= 1e-3)")
        s.add_argument("--threads", type=int, default=None,
                       help="engine threads (default: the engine's choice, one thread below 2000 particles)")
        s.add_argument("--out", default=None,
                       help=f"results folder (default: {name}_YYYYmmdd_HHMMSS)")
        s.add_argument("--resume", action="store_true", help="continue from the last checkpoint")
        s.add_argument("--no-vtk", action="store_true", help="write no VTK files")
        s.add_argument("--quiet", action="store_true", help="no progress on stderr")
        if name != "wall":
            s.add_argument("--cell", choices=("layers", "periodic"), default="layers",
                           help="layers: the bulk between rough boundary layers (default); periodic: "
                                "the bulk alone in a periodic box, its height servo-controlled (and "
                                "sheared by Lees-Edwards images) (docs/powder.md)")
        if name == "wall":
            s.add_argument("--sigma-w", default="10kPa,7kPa,5kPa,3kPa",
                           help="wall normal stresses with units, comma-separated (run from the "
                                "largest down; two or more: a wall yield locus)")
            s.add_argument("--wall-material", choices=("rigid", "particle"), default="rigid",
                           help="rigid: the particles' law against a rigid flat wall; particle: a "
                                "flat wall of the particles' own elastic constants")
            add_wall_contact_options(s, "the wall", "the wall")
            s.add_argument("--max-strain", type=float, default=0.5,
                           help="strain limit of each sliding stage (lid displacement / height) [-]")
        elif name == "shear":
            s.add_argument("--sigma-pre", default="2kPa,5kPa,10kPa",
                           help="pre-shear normal stresses with units, comma-separated (one yield "
                                "locus each)")
            s.add_argument("--fractions", default="0.2,0.4,0.6,0.8",
                           help="sigma_sh / sigma_pre of the shear-to-failure points [-]; 'none': "
                                "no shear points, the steady state of each level alone")
            s.add_argument("--max-strain", type=float, default=0.5, help="pre-shear strain limit [-]")

        else:
            s.add_argument("--path", default="1kPa,2kPa,5kPa,10kPa,5kPa,2kPa,20kPa",
                           help="vertical stresses with units, comma-separated, in order")
    from .hopper import add_parser as _hopper_parser

    _hopper_parser(sub, _Help, _ModelChoices())
    from .drum import add_parser as _drum_parser   # (a light import: the parser only)

    _drum_parser(sub, _Help, _ModelChoices())
    c = sub.add_parser("compare", prog="adhesio test compare",
                       help="flow functions of several shear results folders in one figure")
    c.add_argument("folders", nargs="+")
    c.add_argument("--labels", default=None, help="comma-separated, one per folder")
    c.add_argument("--out", required=True, help="PNG file")
    c.add_argument("--table", default=None, help="also write a Markdown table here")
    c.add_argument("--loci", default=None, help="also plot the yield loci of the first folder (PNG)")
    c.add_argument("--curves", default=None, help="also plot tau(gamma) of the first folder (PNG)")
    c.add_argument("--sigma1", choices=("mohr", "tensor"), default="mohr",
                   help="sigma_1 of the flow function: Mohr construction or the measured tensor")
    c.add_argument("--ensemble", default=None, metavar="CSV",
                   help="also treat the folders as one ensemble: write mean, std, min, max per "
                        "sigma_pre to this CSV (and a .json beside it) and print them")
    return p


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        raise ParameterError("--seeds", text, "comma-separated integers >= 0, e.g. 1,2,3") from None
    if not seeds or any(k < 0 for k in seeds) or len(set(seeds)) != len(seeds):
        raise ParameterError("--seeds", text, "distinct comma-separated integers >= 0, e.g. 1,2,3")
    return seeds


def _computed_steps(st: dict) -> int:
    """Steps computed by a shear run: each stage's steps_total minus that of the checkpoint it
    started from (prep -> pre0 -> pre1 ...; sh{k}_m from pre{k})."""
    tot = st.get("prep", {}).get("steps_total", 0)
    prev = tot
    k = 0
    while f"pre{k}" in st:
        p = st[f"pre{k}"]["steps_total"]
        tot += p - prev
        tot += sum(v["steps_total"] - p for n, v in st.items() if n.startswith(f"sh{k}_"))
        prev = p
        k += 1
    return int(tot)


def _run_compare(args) -> int:
    import json

    from . import plots

    labels = args.labels.split(",") if args.labels else [Path(f).name for f in args.folders]
    if len(labels) != len(args.folders):
        raise ParameterError("--labels", args.labels, f"{len(args.folders)} comma-separated labels")
    series, lines, all_loci = {}, [], {}
    for lab, f in zip(labels, args.folders):
        p = Path(f) / "results.json"
        if not p.exists():
            raise ParameterError("folders", str(f), "shear results folders (with results.json)")
        r = json.loads(p.read_text())
        from .shear import evaluate_results
        loci = evaluate_results(r, f)  # re-evaluated from the stored series
        key = "sigma_1_tensor" if args.sigma1 == "tensor" else "sigma_1"
        series[lab] = ([d[key] for d in loci], [d["sigma_c"] for d in loci])
        all_loci[lab] = loci
        st = r["stages"]
        steps = _computed_steps(st)
        for d in loci:
            lines.append(f"| {lab} | {d['sigma_pre'] / 1e3:.3g} | {d['sigma_1'] / 1e3:.3g} | "
                         f"{d['sigma_1_tensor'] / 1e3:.3g} | "
                         f"{d['sigma_c'] / 1e3:.3g} | {d['tau_c'] / 1e3:.3g} | {d['ff_c']:.3g} | "
                         f"{d['phi_i']:.1f} | {d['phi_e']:.1f} | "
                         f"{d['phi_st']:.1f} | {d['I_max']:.2g} | {'yes' if d['steady'] else 'no'} |")
        lines.append(f"| {lab}: n = {r['spec']['n']}, {steps} steps, "
                     f"{r.get('wall_time', 0):.0f} s wall | | | | | | | | | | | |")
    plots.plot_flow_function(series, args.out)
    if args.loci or args.curves:
        r0 = json.loads((Path(args.folders[0]) / "results.json").read_text())
        from .shear import evaluate_results
        if args.loci:
            plots.plot_yield_loci(evaluate_results(r0, args.folders[0]), args.loci,
                                  title=f"{labels[0]}: yield loci")
        if args.curves:
            plots.plot_shear_curves(args.folders[0], args.curves, title=f"{labels[0]}: τ(γ)")
    if args.table:
        head = ("| run | σ_pre [kPa] | σ1 [kPa] | σ1 tensor [kPa] | σc [kPa] | τc [kPa] | ff_c | "
                "φi [°] | φe [°] | φst [°] | I max | steady |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        Path(args.table).write_text(head + "\n".join(lines) + "\n")
    if args.ensemble:
        from . import ensemble

        if len(labels) != len(set(labels)):
            raise ParameterError("--labels", ",".join(labels), "distinct labels for --ensemble")
        rows = ensemble.summarize(all_loci)
        ensemble.write_files(rows, args.ensemble)
        print(ensemble.format_table(rows))
        print(f"wrote {args.ensemble}")
    print(f"wrote {args.out}")
    return 0


def _material(args):
    """(law, d50, info) of --material, --set, --model, --mu, --mu-roll, --adhesion-work
    (:func:`adhesio.powder.models.build_model`, which ``adhesio study`` uses too)."""
    from .._cliargs import material_of
    from .models import build_model

    material_of(args.material, args.set)      # a refused --set names the option and the text
    return build_model(args.material, args.set, args.model, args.mu, args.mu_roll,
                       args.adhesion_work)


def _adhesion_work(text, m) -> float:
    from .models import adhesion_work_of

    return adhesion_work_of(text, m)


def _density(text) -> float:
    """--density with its unit (a bare number is refused: --help says "with unit")."""
    from .models import density_of

    try:
        bare = float(str(text).strip())
    except ValueError:
        bare = None
    if bare is not None:
        raise ParameterError("--density", text, "a density with unit, e.g. 2700kg/m^3",
                             "a bare number has no unit")
    return density_of(text, "--density")


def _spec(args, d50):
    from .sample import CellSpec

    return CellSpec(n=args.n, seed=args.seed, sigma_ln=args.sigma_ln, rho=_density(args.density),
                    d50=d50, preparation=args.preparation)


def _threads(args) -> int | None:
    """--threads; default None: the engine's choice (one thread below SERIAL_BELOW = 2000
    particles, all cores above).  The default 3000-particle run took 16.7 min on the quiet 2-core
    machine with two threads (OpenMP; docs/powder.md, "Where the steps go")."""
    if args.threads is not None:
        import numba

        nmax = numba.config.NUMBA_NUM_THREADS
        if not 1 <= args.threads <= nmax:
            raise ParameterError("--threads", args.threads, f"[1, {nmax}] (this machine)")
    return args.threads


#: the range of --n [particles]: CellSpec's (powder.sample; a test checks they agree)
N_RANGE = (20, 10 ** 6)


def _check_options(args):
    """Every option of a shear or compression test that needs no material, refused before
    anything is computed or written: --n (its range, and the memory of this machine, as a
    scenario's particles.count), --seed, --threads, --density, --inertial-number."""
    lo, hi = N_RANGE
    if not lo <= args.n <= hi:
        raise ParameterError("--n", args.n, f"an integer in [{lo}, {hi:.0e}] particles".replace("e+0", "e"))
    from ..dem.scenario import check_memory

    check_memory("--n", args.n, {args.model})
    if args.seed < 0:
        raise ParameterError("--seed", args.seed, "an integer >= 0")
    _threads(args)
    _density(args.density)
    if not (0 < args.inertial_number <= 0.1):
        raise ParameterError("--inertial-number", args.inertial_number, "(0, 0.1]")


def _run_shear(args) -> int:
    from .shear import ShearProtocol

    mat, d50, info = _material(args)
    sp = _stresses(args.sigma_pre, "--sigma-pre")
    fr = [] if str(args.fractions).strip().lower() == "none" else \
        _floats(args.fractions, "--fractions", 0.0, 1.0)
    proto = ShearProtocol(sigma_pre=tuple(sp), fractions=tuple(fr),
                          inertial_number=args.inertial_number, max_strain=args.max_strain)
    seeds = _seeds(args.seeds) if args.seeds is not None else None
    out = Path(args.out or f"shear_{time.strftime('%Y%m%d_%H%M%S')}")
    from ..dem import io as dem_io  # the runs' folder guard (docs/guarantees.md)

    dem_io.check_results_folder(out, args.resume)
    global _OUT
    _OUT = out
    if seeds is None:
        _shear_one(args, mat, info, _spec(args, d50), proto, out)
        return 0
    import dataclasses

    from . import ensemble, plots

    runs, steady = {}, {}
    for k in seeds:
        print(f"# seed {k} -> {out / f'seed{k}'}/", flush=True)
        spec = dataclasses.replace(_spec(args, d50), seed=k)
        runs[f"seed{k}"], steady[f"seed{k}"] = _shear_one(args, mat, info, spec, proto,
                                                          out / f"seed{k}")
    if not proto.fractions:                  # the steady states alone: no loci to summarise
        rows = ensemble.summarize_steady(steady)
        ensemble.write_steady_csv({args.material: rows}, out / "ensemble_steady.csv", "material")
        print(f"steady states of {len(seeds)} seeds in {out}/ (ensemble_steady.csv)")
        print(ensemble.format_steady_table(rows))
        return 0
    rows = ensemble.summarize(runs)
    ensemble.write_files(rows, out / "ensemble.csv")
    series = {lab: ([d["sigma_1"] for d in loci if not ensemble.exclusion_reasons(d)],
                    [d["sigma_c"] for d in loci if not ensemble.exclusion_reasons(d)])
              for lab, loci in runs.items()}
    plots.plot_flow_function_ensemble(rows, series, out / "flow_function_ensemble.png",
                                      title=f"{args.material}: flow function, seeds {args.seeds}")
    print(f"ensemble of {len(seeds)} seeds in {out}/ (ensemble.csv, ensemble.json, "
          "flow_function_ensemble.png)")
    print(ensemble.format_table(rows))
    return 0


def _shear_one(args, mat, info, spec, proto, out) -> tuple[list, list]:
    """One shear test into ``out``: results, plots and the printed table; returns its loci and
    its steady states."""
    from . import plots
    from .shear import ShearTest

    stages = _shear_stages(proto.sigma_pre, proto.fractions, proto)
    kinds = [("prep", 0.0)] + [(("pre" if "pre-shear" in n else "sh"), 0.0) for n, _ in stages[1:]]
    sp = sorted(proto.sigma_pre)
    sig_of = [None] + [x for s in sp for x in [s] + [f * s for f in proto.fractions]]

    bar = Progress(stages, quiet=args.quiet, what=f"{out.name}: stage")

    def progress(mode, s, g, tau, sig):
        k = bar.k
        # the next stage of this kind and stress at or after the current one (a resume skips some)
        for j in range(bar.k, len(stages)):
            if kinds[j][0] == mode and sig_of[j] is not None and math.isclose(sig_of[j], s, rel_tol=1e-9):
                k = j
                break
        bar.at(k, g, f"tau = {tau / 1e3:.3g} kPa, sigma = {sig / 1e3:.3g} kPa")

    from ..dem.operations import DeferredSignals

    # SIGINT and SIGTERM stop the test at its next consistent state, with a checkpoint of it
    # (the mechanism of `adhesio run`: docs/guarantees.md); a second Ctrl-C stops at once
    with DeferredSignals() as signals, bar:
        test = ShearTest(mat, spec, proto, out, threads=_threads(args), label=args.material,
                         progress=progress, vtk=not args.no_vtk, model=info, cell=args.cell,
                         stop=signals.check)
        res = test.run(resume=args.resume)
    loci = res["loci"]
    with warnings.catch_warnings():         # matplotlib's layout notes are not the user's business
        warnings.simplefilter("ignore", UserWarning)
        if loci:
            plots.plot_yield_loci(loci, out / "yield_loci.png", title=f"{args.material}: yield loci")
            ok = [d for d in loci if d.get("valid", True)]   # invalid constructions are no results
            plots.plot_flow_function({args.material: ([d["sigma_1"] for d in ok],
                                                      [d["sigma_c"] for d in ok])},
                                     out / "flow_function.png")
        plots.plot_shear_curves(out, out / "shear_curves.png")
    _print_written(out)
    from .ensemble import add_bulk_density, format_steady_table, summarize_steady
    from .shear import steady_states

    add_bulk_density(res)
    steady = steady_states(res)
    if not proto.fractions:
        print(format_steady_table(summarize_steady({"run": steady})))
        return loci, steady
    print(f"{'sigma_pre':>10} {'sigma_1':>9} {'sigma_c':>9} {'ff_c':>7} {'phi_e':>6} {'phi_st':>6} {'I_max':>8}")
    for d in loci:
        print(f"{d['sigma_pre'] / 1e3:8.3g}kPa {d['sigma_1'] / 1e3:7.3g}kPa {d['sigma_c'] / 1e3:7.3g}kPa "
              f"{d['ff_c']:7.3g} {d['phi_e']:6.1f} {d['phi_st']:6.1f} {d['I_max']:8.2g} {d['I_flag']}"
              + ("" if d["steady"] else " (pre-shear not steady)")
              + ("" if d.get("valid", True) else " INVALID: " + "; ".join(d.get("reasons", []))))
    bad = [d for d in loci if d.get("valid") is False]
    if bad:
        print(f"{len(bad)} of {len(loci)} yield loci are invalid constructions (not results; "
              "drawn grey and crossed in yield_loci.png)")
    for line in _fit_lines(loci):
        print(line)
    return loci, steady


def _fit_lines(loci) -> list[str]:
    """For a run of several pre-shear levels: the lines through its valid loci, the flow
    function sigma_c = a sigma_1 + b (the tensor's sigma_1) and the loci's consolidation
    coefficient sigma_t = kappa sigma_pre + sigma_t0 (:mod:`adhesio.powder.ensemble`), or why
    there is none.  One realisation: no interval (a study gives one)."""
    if len(loci) < 2:
        return []
    from .ensemble import consolidation_fit, flow_function_fit

    ff, cons = flow_function_fit({"run": loci}), consolidation_fit({"run": loci})
    if "run" in ff["left_out"]:
        return [f"no flow-function line: {ff['left_out']['run']}"]
    f, c = ff["fits"]["run"], cons["fits"].get("run")
    out = [f"flow function sigma_c = a sigma_1 + b (sigma_1 of the stress tensor, {f['levels']} "
           f"valid loci): a = {f['a']:.3g}, b = {f['b'] / 1e3:.3g} kPa"]
    if c:
        out.append(f"loci's consolidation coefficient sigma_t = kappa sigma_pre + sigma_t0: "
                   f"kappa = {c['kappa']:.3g}, sigma_t0 = {c['sigma_t0'] / 1e3:.3g} kPa")
    out.append("(one realisation, no interval: `adhesio study` gives one over seeds)")
    return out


def _run_wall(args) -> int:
    """``adhesio test wall``: Jenike's wall friction test (:mod:`adhesio.powder.wall`)."""
    from .wall import WallProtocol, WallSpec, WallTest, format_locus, plot_locus

    mat, d50, info = _material(args)
    sw = _stresses(args.sigma_w, "--sigma-w")
    proto = WallProtocol(sigma_w=tuple(sw), inertial_number=args.inertial_number,
                         max_strain=args.max_strain)
    wall = WallSpec(args.wall_material, args.wall_friction, args.wall_adhesion)
    spec = _spec(args, d50)
    out = Path(args.out or f"wall_{time.strftime('%Y%m%d_%H%M%S')}")
    from ..dem import io as dem_io  # the runs' folder guard (docs/guarantees.md)

    dem_io.check_results_folder(out, args.resume)
    global _OUT
    _OUT = out
    stages = [("preparation and first consolidation", 0.0)] + \
        [(f"sliding at {s / 1e3:g} kPa", proto.max_strain) for s in proto.sigma_w]
    bar = Progress(stages, quiet=args.quiet, what=f"{out.name}: stage")

    def progress(mode, s, g, tau, sig):
        k = next((j + 1 for j, x in enumerate(proto.sigma_w) if math.isclose(x, s, rel_tol=1e-9)), bar.k)
        bar.at(k, g, f"tau_w = {tau / 1e3:.3g} kPa, sigma_w = {sig / 1e3:.3g} kPa")

    from ..dem.operations import DeferredSignals

    with DeferredSignals() as signals, bar:   # as the shear test: a checkpoint of the step reached
        test = WallTest(mat, spec, proto, out, wall=wall, threads=_threads(args), label=args.material,
                        progress=progress, vtk=not args.no_vtk, model=info, stop=signals.check)
        res = test.run(resume=args.resume)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        plot_locus(res["wall_locus"], out / "wall_yield_locus.png",
                   title=f"{args.material}: wall yield locus ({args.wall_material} wall)")
    _print_written(out)
    for line in format_locus(res["wall_locus"]):
        print(line)
    return 0


def _run_compression(args) -> int:
    from . import plots
    from .compression import run_compression

    mat, d50, _ = _material(args)
    spec = _spec(args, d50)
    path = _stresses(args.path, "--path")
    out = Path(args.out or f"compression_{time.strftime('%Y%m%d_%H%M%S')}")
    from ..dem import io as dem_io  # the runs' folder guard (docs/guarantees.md)

    dem_io.check_results_folder(out, args.resume)
    if len(path) < 2:
        raise ParameterError("--path", args.path, "two or more stresses, e.g. 1kPa,5kPa")
    global _OUT
    _OUT = out
    out.mkdir(parents=True, exist_ok=True)
    # one unit of work per stress of the path (the preparation counts as none)
    bar = Progress([("preparation", 0.0)] + [(f"to {s / 1e3:g} kPa", 1.0) for s in path],
                   quiet=args.quiet, what=f"{out.name}: step")

    def progress(k, row):
        bar.at(min(k + 1, len(path)), 1.0,
               f"sigma_zz = {row['szz'] / 1e3:.3g} kPa, porosity {row['porosity']:.3f}, "
               f"K0 {row['K0']:.2f}, Z {row['Z']:.2f}")

    from ..dem.operations import DeferredSignals

    with DeferredSignals() as signals, bar:   # as the shear test: a checkpoint of the step reached
        res = run_compression(mat, spec, path, out=out, threads=_threads(args), resume=args.resume,
                              vtk=not args.no_vtk, progress=progress,
                              i_target=max(args.inertial_number, 1e-4), cell=args.cell,
                              stop=signals.check)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        plots.plot_compression(res, out / "compression.png", title=f"{args.material}: confined compression")
    _print_written(out)
    return 0


def _print_written(out: Path) -> None:
    """The closing lines: every file and folder the run wrote into ``out``."""
    files = sorted(p.name for p in out.iterdir() if p.is_file() and not p.name.startswith("."))
    dirs = sorted(f"{p.name}/ ({sum(1 for q in p.rglob('*') if q.is_file())} files)"
                  for p in out.iterdir() if p.is_dir())
    print(f"wrote {out}/: " + ", ".join(files + dirs))


#: options whose value may start with "-" (a negative number: parsed, then refused or used)
_VALUE_OPTIONS = ("--sigma-pre", "--path", "--fractions", "--mu", "--mu-roll", "--n", "--seed",
                  "--sigma-ln", "--inertial-number", "--max-strain", "--threads", "--density",
                  "--adhesion-work", "--set", "--sigma-w", "--wall-friction",
                  "--froude", "--fill", "--depth", "--turns", "--warmup", "--d50", "--bond",
                  "--snapshots-per-turn", "--bin-width")   # (the last two lines: test drum)


def _write_failed(exc: OSError) -> int:
    """A write that failed: one line naming the file and the reason.  Exit status 3 once the
    run has written into its folder (a full disk always), with what is kept and what to do;
    2 for a folder that cannot be written at all (nothing was)."""
    from ..dem import io as dem_io

    what = f"cannot write {exc.filename}: {exc.strerror}" if exc.filename else str(exc)
    started = _OUT is not None and _OUT.is_dir() and any(_OUT.iterdir())
    if exc.errno not in dem_io.NO_SPACE and not started:
        print(f"adhesio: error: {what}", file=sys.stderr)
        return EXIT_USAGE
    kept = "the results and checkpoints written before are kept" if started and any(
        _OUT.rglob("*.h5")) else "no checkpoint was written"
    fix = "free space" if exc.errno in dem_io.NO_SPACE else "make it writable"
    then = f"{kept}: {fix} and run again with --resume --out {_OUT}"
    print(f"adhesio: error: {what}; {then}", file=sys.stderr)
    return 3


def _stopped(exc) -> int:
    """The line of a test stopped by SIGINT (exit 130) or SIGTERM (exit 143): the step reached
    and the checkpoint that holds it."""
    import signal

    name = signal.Signals(exc.signum).name
    cp = getattr(exc, "checkpoint", None)
    if cp is None:  # pragma: no cover - every stop point of the tests names its checkpoint
        print(f"adhesio: {name}: stopped; resume with --resume --out {_OUT}", file=sys.stderr)
    else:
        print(f"adhesio: {name}: stopped at step {exc.step} ({exc.stage}); checkpoint {cp} holds "
              f"it: resume with --resume --out {_OUT}", file=sys.stderr)
    return 143 if exc.signum == signal.SIGTERM else 130


def _as_option(exc, args):
    """A refusal by a field of the sample or the protocol (``sigma_ln``, ``fractions``) named
    by the option that gave it (``--sigma-ln``, ``--fractions``) and the value as typed."""
    import dataclasses

    from .sample import CellSpec
    from .shear import ShearProtocol
    from .wall import WallProtocol

    fields = {f.name for c in (CellSpec, ShearProtocol, WallProtocol) for f in dataclasses.fields(c)}
    fields |= {"wall_material", "wall_friction", "wall_adhesion"}   # WallSpec's refusals name them
    name = getattr(exc, "name", None)
    if not isinstance(exc, ParameterError) or args is None or name not in fields \
            or not hasattr(args, name):
        return exc
    option = "--" + name.replace("_", "-")
    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    if option not in sub.choices[args.test]._option_string_actions:
        return exc
    return ParameterError(option, getattr(args, name), exc.valid, _hint_of(exc))


def _hint_of(exc) -> str:
    from .._cliargs import _hint_of as hint

    return hint(exc)


def main(argv=None) -> int:
    global _OUT
    _OUT = None
    args = None
    argv = join_negative_values(list(sys.argv[1:] if argv is None else argv), _VALUE_OPTIONS)
    try:
        args = _parser().parse_args(argv)
        if args.test is None:
            _parser().print_help()
            return EXIT_USAGE
        if args.test == "compare":
            return _run_compare(args)
        if args.test == "drum":
            from .drum import run_cli

            return run_cli(args, sys.modules[__name__])
        if args.test == "hopper":
            from .hopper import run_command

            return run_command(args, sys.modules[__name__])
        _check_options(args)
        if args.test == "wall":
            return _run_wall(args)
        return _run_shear(args) if args.test == "shear" else _run_compression(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_USAGE
    except AdhesioError as exc:
        print(f"adhesio: error: {str(_as_option(exc, args)).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # unwritable folder, disk full ...
        return _write_failed(exc)
    except KeyboardInterrupt as exc:
        if getattr(exc, "signum", None) is not None:   # StopRequested: at a consistent state
            return _stopped(exc)
        if _OUT is not None and _OUT.is_dir() and any(_OUT.rglob("*.h5")):
            print(f"adhesio: interrupted (run again with --resume --out {_OUT} to continue)",
                  file=sys.stderr)
        else:
            print("adhesio: interrupted before any result was written (nothing to resume)",
                  file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

