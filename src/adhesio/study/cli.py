"""``adhesio study``: run a parameter study of powder tests on Dask (docs/study.md).

    adhesio study STUDY.toml --out DIR [--workers N] [--threads-per-worker T]
                             [--scheduler tcp://HOST:PORT] [--retries R] [--dry-run] [--quiet]
    adhesio study STUDY.toml --out DIR --report     # the results so far, nothing run

Everything is checked before anything is written: a bad study file or option is one line
naming the key, its value and what is valid, exit code 2.  A rerun into the same DIR skips
finished tasks and resumes interrupted ones; a study file that differs from the one that
started DIR is refused, naming what changed.  Exit code 0 when every task finished, 1 when
some failed (the others' results are aggregated; rerun to retry), 130 when interrupted.
"""
from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

from .._argparse import EXIT_USAGE, Parser, UsageError
from ..errors import AdhesioError, ParameterError


def _parser():
    p = Parser(prog="adhesio study", see_help=True,
               description="Run a study (variants x seeds of a powder test) on Dask distributed: "
                           "an embedded LocalCluster, or an existing scheduler.  docs/study.md.")
    p.add_argument("study", help="the study file (TOML)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="results folder (a rerun into it resumes; DIR/study.json records the study)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster worker processes (default: cores / threads of the study)")
    p.add_argument("--threads-per-worker", type=int, default=1, metavar="T",
                   help="tasks one LocalCluster worker runs at a time (default 1; each task "
                        "uses the study's numba threads)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="join an existing Dask scheduler (workers from `dask worker`) instead of "
                        "starting a LocalCluster; DIR must be on a file system all workers see")
    p.add_argument("--retries", type=int, default=2,
                   help="retries of a task that raised an error (default 2; a lost worker's task "
                        "is rerun elsewhere regardless)")
    p.add_argument("--dry-run", action="store_true",
                   help="check the study and list its tasks; write nothing")
    p.add_argument("--report", action="store_true",
                   help="aggregate the tasks of DIR finished so far (summary files, plots, the "
                        "table) and run nothing; safe while the study runs")
    p.add_argument("--no-plots", action="store_true", help="write the tables only")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


SCHEDULER_RE = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[^\s:/]+(:\d+)?/?$|^[^\s:/]+:\d+$")


def _check_options(args):
    if args.workers is not None and args.workers < 1:
        raise ParameterError("--workers", args.workers, "an integer >= 1")
    if args.threads_per_worker < 1:
        raise ParameterError("--threads-per-worker", args.threads_per_worker, "an integer >= 1")
    if args.retries < 0:
        raise ParameterError("--retries", args.retries, "an integer >= 0")
    if args.report and args.dry_run:
        raise ParameterError("--report", "given with --dry-run", "one of the two")
    if args.scheduler is not None:
        if not SCHEDULER_RE.match(args.scheduler):
            raise ParameterError("--scheduler", args.scheduler, "an address such as tcp://10.0.0.5:8786")
        if args.workers is not None:
            raise ParameterError("--workers", args.workers, "no value with --scheduler",
                                 "the cluster's workers are started with `dask worker`")
        if args.threads_per_worker != 1:
            raise ParameterError("--threads-per-worker", args.threads_per_worker,
                                 "no value with --scheduler", "give `dask worker --nthreads`")


def check_out(out: Path, record: dict) -> bool | str:
    """True when DIR already holds this study, ``"extended"`` when it holds it with fewer
    seeds or variants (the new file appends seeds or variants and changes nothing else: the
    finished tasks stay valid); refuses another study or a foreign folder."""
    from .spec import differences, extends

    if out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "a folder (this is a file)")
    sj = out / "study.json"
    if sj.exists():
        try:
            old = json.loads(sj.read_text())
        except (OSError, ValueError) as exc:
            raise ParameterError("--out", str(out), "a study folder with a readable study.json",
                                 str(exc)) from None
        diffs = differences(old, record)
        if diffs and extends(old, record):
            return "extended"
        if diffs:
            more = f" and {len(diffs) - 3} more" if len(diffs) > 3 else ""
            raise ParameterError("--out", str(out), "the folder of this same study, or a new folder",
                                 "the study file changed since DIR was started: "
                                 + "; ".join(diffs[:3]) + more)
        return True
    if out.exists() and any(out.iterdir()):
        raise ParameterError("--out", str(out), "a new or empty folder, or the folder of this study",
                             "it holds files but no study.json")
    return False


def _lock(out: Path):
    """Hold DIR/.lock for the run: a second `adhesio study` on the same DIR is refused."""
    import fcntl

    f = open(out / ".lock", "a+")
    try:
        fcntl.lockf(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise ParameterError("--out", str(out), "a folder no other `adhesio study` is running in") from None
    f.seek(0)
    f.truncate()
    f.write(f"{os.getpid()}\n")
    f.flush()
    return f


def _plan(study, tasks, out: Path) -> str:
    from . import tasks as T

    lines = [f"study {study.name}: test {study.test}, cell {study.cell}, "
             f"{len(study.variants)} variants x {len(study.seeds)} seeds = {len(tasks)} tasks, "
             f"{study.threads} numba thread(s) per task"]
    for v in study.variants:
        lines.append(f"  variant {v.name}: {v.info.get('law')} {v.material}"
                     + (f" [{v.table}]" if v.table else "")
                     + (f" with {', '.join(v.overrides)}" if v.overrides else ""))
    for t in tasks:
        state = "finished" if T.finished(out, t.id) else (
            "interrupted (resumes)" if T.attempts_of(out, t.id) else "to run")
        lines.append(f"  task {t.id}: {state}")
    return "\n".join(lines)


def run(args) -> int:
    from . import aggregate as A
    from . import tasks as T
    from .runner import check_capacity, check_workers, connect, run_tasks
    from .spec import growth, load_study

    _check_options(args)
    study = load_study(args.study)
    record = json.loads(json.dumps(study.record(), default=float))
    out = Path(args.out)
    existing = check_out(out, record)
    tasks = T.expand(study)
    if args.report:
        return report(study, tasks, out, existing, plots=not args.no_plots)
    # what the machine (or the scheduler's workers) cannot run is refused before anything is
    # written: a task's threads and memory, the concurrent tasks, the scheduler's address
    todo = [t for t in tasks if not T.finished(out, t.id)]
    workers, client = args.workers, None
    if todo and args.scheduler is None:
        workers = check_capacity(todo, args.workers, args.threads_per_worker, study.threads)
    if args.dry_run:
        print(_plan(study, tasks, out))
        print("dry run: nothing written")
        return 0
    if todo and args.scheduler is not None:
        client = connect(args.scheduler)
        try:
            check_workers(client, todo, study.threads)
        except BaseException:
            client.close()
            raise
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = _lock(out)
    except BaseException:
        if client is not None:
            client.close()
        raise
    try:
        if existing is not True:  # new, or "extended": record the study as it is now
            if existing == "extended":
                old = json.loads((out / "study.json").read_text())
                print(f"study {study.name}: {growth(old, record)}; "
                      "the finished tasks are kept", file=sys.stderr)
            tmp = out / ".study.json.tmp"
            tmp.write_text(json.dumps(record, indent=1))
            os.replace(tmp, out / "study.json")
        summary = run_tasks(tasks, out, workers=workers,
                            threads_per_worker=args.threads_per_worker, scheduler=args.scheduler,
                            retries=args.retries, quiet=args.quiet, name=study.name,
                            numba_threads=study.threads, client=client)
        client = None                     # run_tasks closed it
        agg = A.aggregate(study, out, plots=not args.no_plots)
    finally:
        lock.close()
        if client is not None:
            client.close()
    print(A.format_summary(agg))
    ran = len(summary["done"])
    written = ", ".join(p.name for p in sorted(out.glob("*.csv")) + sorted(out.glob("*.json"))
                        + sorted(out.glob("*.png")) if p.name != "study.json")
    print(f"{ran} task(s) run, {summary['skipped']} finished before, {len(summary['failed'])} failed"
          f" ({summary['wall']:.0f} s); results in {out}/ ({written})")
    if summary["failed"]:
        for tid, err in summary["failed"].items():
            print(f"failed: {tid}: {err} (see {out}/tasks/{tid}.error.txt)", file=sys.stderr)
        print("rerun the same command to retry the failed tasks", file=sys.stderr)
        return 1
    return 0


def report(study, tasks, out: Path, existing, plots: bool = True) -> int:
    """``--report``: the aggregation of the tasks finished so far, written to DIR and printed;
    nothing is run and no lock is taken (the files are replaced atomically, so a study running
    into DIR is not disturbed: its own aggregation at the end replaces them again)."""
    from . import aggregate as A
    from . import tasks as T

    if existing is False:
        raise ParameterError("--out", str(out), "the folder of a started study (with study.json)")
    done = sum(1 for t in tasks if T.finished(out, t.id))
    running = sum(1 for t in tasks if not T.finished(out, t.id) and T.attempts_of(out, t.id))
    agg = A.aggregate(study, out, plots=plots)
    print(A.format_summary(agg))
    print(f"{done} of {len(tasks)} task(s) finished, {running} interrupted or running, "
          f"{len(tasks) - done - running} not started; results so far in {out}/")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if not argv or argv[0] in ("-h", "--help"):
            _parser().print_help()
            return 0 if argv else EXIT_USAGE
        return run(_parser().parse_args(argv))
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_USAGE
    except AdhesioError as exc:
        print(f"adhesio study: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"adhesio study: error: cannot write {exc.filename}: {exc.strerror}" if exc.filename
              else f"adhesio study: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("adhesio study: interrupted (run the same command again to resume)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
