"""Running a study's tasks on Dask distributed, with progress.

:func:`run_tasks` submits one Dask task per unfinished study task to a client -- an embedded
:class:`distributed.LocalCluster` (worker processes, one Dask thread each unless told) or an
existing scheduler (``tcp://HOST:PORT``) -- and follows them: one tqdm bar for the study (tasks
done of total, ETA from the measured task times and the number of worker threads) with each
running task's current stage, which the tasks publish on a Dask event topic
(``Worker.log_event`` -> ``Client.subscribe_topic``).

Failures: an exception inside a task is retried ``retries`` times (Dask ``retries``); a worker
that dies mid-task makes the scheduler run the task on another worker (up to
``distributed.scheduler.allowed-failures`` deaths).  Either way the retry resumes from the
checkpoints of the earlier attempt (:mod:`adhesio.study.tasks`).  A task that still fails is
reported, its error kept in ``DIR/tasks/<id>.error.txt``; the others go on.
"""
from __future__ import annotations

import hashlib
import math
import os
import sys
import threading
import time
import traceback
from pathlib import Path

from . import tasks as T


def _fmt_time(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    h, r = divmod(s, 3600)
    m, s = divmod(r, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


#: seconds between two plain progress lines when stderr is not a terminal
PLAIN_EVERY = 30.0


class Progress:
    """The study's bar: done/total, ETA from measured task times, running tasks' stages.

    On a terminal one live tqdm bar; piped (a batch job's log) plain lines instead, one at every
    finished task and every :data:`PLAIN_EVERY` seconds."""

    def __init__(self, total: int, done: int, name: str, quiet: bool = False, stream=None):
        from tqdm import tqdm

        self.lock = threading.Lock()
        self.stages: dict[str, str] = {}
        self.times: list[float] = []
        self.slots = 1
        self.started: dict[str, float] = {}
        self.t0 = time.monotonic()
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.plain = not quiet and not (hasattr(self.stream, "isatty") and self.stream.isatty())
        self.last_line = -math.inf
        self.name = name
        self.n, self.total = done, total
        self._status = ""
        self.bar = tqdm(total=total, initial=done, desc=name, unit="task", file=self.stream,
                        disable=quiet or self.plain, dynamic_ncols=True,
                        bar_format="{desc}: {n_fmt}/{total_fmt} tasks |{bar}| [{elapsed}{postfix}]",
                        mininterval=0.5)
        self.set_status("starting")

    def set_status(self, text: str):
        with self.lock:
            changed = text != self._status
            self._status = text
        self.refresh(force=changed)

    def event(self, event):
        """A task's report (Dask event handler: (timestamp, msg))."""
        msg = event[1] if isinstance(event, tuple) else event
        if not isinstance(msg, dict) or "id" not in msg:
            return
        with self.lock:
            self.stages[msg["id"]] = msg.get("text") or msg.get("stage") or ""
            self.started.setdefault(msg["id"], time.monotonic())

    def task_done(self, tid: str, seconds: float | None):
        with self.lock:
            self.stages.pop(tid, None)
            self.started.pop(tid, None)
            if seconds is not None and seconds > 0:
                self.times.append(float(seconds))
            self.n += 1
        self.bar.update(1)
        self.refresh(force=True)

    def write(self, text: str):
        if self.quiet:
            return
        if self.plain:
            print(text, file=self.stream, flush=True)
        else:
            self.bar.write(text, file=self.bar.fp)

    def eta(self) -> float:
        with self.lock:
            if not self.times:
                return math.inf
            mean = sum(self.times) / len(self.times)
            left = self.total - self.n
            running = list(self.started.values())
        now = time.monotonic()
        # the running tasks' remaining time, then the rest spread over the worker threads
        rem_running = sum(max(0.0, mean - (now - t)) for t in running)
        queued = max(0, left - len(running))
        return (rem_running + queued * mean) / max(1, self.slots)

    def refresh(self, force: bool = False):
        if self.quiet:
            return
        now = time.monotonic()
        if self.plain and not force and now - self.last_line < PLAIN_EVERY:
            return
        with self.lock:
            stages = dict(self.stages)
            status = self._status
        parts = [f"ETA {_fmt_time(self.eta())}"]
        if status:
            parts.append(status)
        if stages:
            parts.append(" | ".join(f"{k}: {v}" for k, v in sorted(stages.items())))
        if self.plain:
            self.last_line = now
            print(f"[{_fmt_time(now - self.t0)}] {self.name}: {self.n}/{self.total} tasks; "
                  + "; ".join(parts), file=self.stream, flush=True)
        else:
            self.bar.set_postfix_str("; ".join(parts), refresh=True)

    def close(self):
        self.bar.close()


def _topic(out: Path) -> str:
    return "adhesio-study-" + hashlib.sha1(str(out.resolve()).encode()).hexdigest()[:12]


#: seconds ``--scheduler`` has to answer, before anything is written (Dask's default is 60 s)
CONNECT_TIMEOUT = 5.0


def cores() -> int:
    """The cores this process may run on (its CPU affinity: a batch job's allocation)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _capacity() -> tuple[int, int | None]:
    """(cores, available memory in bytes or None) of the process that runs it (a worker)."""
    from ..dem.scenario import available_memory

    return cores(), available_memory()


def task_memory(tasks) -> tuple[int, object]:
    """The largest memory one task needs [bytes] (:func:`adhesio.dem.scenario.memory_estimate`
    of its particles, ``sample.n``, and its contact law) and that task; (0, None) for a kind
    whose sample has no ``n``."""
    from ..dem import laws
    from ..dem.sim.models import engine_material
    from ..dem.scenario import memory_estimate

    best, which = 0, None
    for t in tasks:
        n = getattr(t.sample, "n", None)
        if not isinstance(n, int):
            continue
        need = memory_estimate(n, [laws.law_of(engine_material(t.law)).name])
        if need > best:
            best, which = need, t
    return best, which


def _gib(b: float) -> str:
    return f"{b / 2 ** 30:.3g} GiB"


def check_capacity(tasks, workers: int | None, threads_per_worker: int, numba_threads: int,
                   capacity: tuple[int, int | None] | None = None, where: str = "this machine",
                   tasks_only: bool = False) -> int:
    """The number of LocalCluster workers to start (``workers``, or as many as the cores and
    the memory hold), after refusing what the machine cannot run: a task's numba threads
    beyond its cores (``[study] threads``), a task that needs more memory than is available
    (``[study] n``), and more concurrent tasks than cores or than the memory holds
    (``--threads-per-worker``, ``--workers``).  Each concurrent task runs ``numba_threads``
    threads, so workers x threads-per-worker x threads may not exceed the cores: more would
    only share them (no faster), each worker process holding its own memory."""
    from ..errors import ParameterError

    ncores, have = capacity if capacity is not None else _capacity()
    if numba_threads > ncores:
        raise ParameterError("[study] threads", numba_threads, f"[1, {ncores}] (the cores of {where})")
    need, big = task_memory(tasks)
    if have is not None and need > have:
        raise ParameterError("[study] n", big.sample.n, f"a sample that fits in {where}'s memory",
                             f"a task of {big.variant} needs about {_gib(need)}, {_gib(have)} are "
                             "available")
    if tasks_only:
        return 1
    slots = max(1, ncores // numba_threads)           # tasks that can run at once on the cores
    per_worker = threads_per_worker * need
    if threads_per_worker > slots or (have is not None and per_worker > have):
        raise ParameterError("--threads-per-worker", threads_per_worker,
                             f"[1, {slots}] ({ncores} cores / {numba_threads} numba threads per task)"
                             if threads_per_worker > slots else "tasks that fit in the memory together",
                             f"{threads_per_worker} tasks at once need about {_gib(per_worker)}"
                             + (f", {_gib(have)} are available" if have is not None else ""))
    fit = slots // threads_per_worker
    if have is not None and per_worker > 0:
        fit = min(fit, max(1, have // per_worker))
    if workers is None:
        return fit
    if workers > fit:
        what = (f"{workers} workers x {threads_per_worker} task(s) x {numba_threads} numba "
                f"thread(s) on {ncores} cores run no faster than {fit} worker(s)")
        if per_worker:
            what += (f" and need about {_gib(workers * per_worker)} of memory ({_gib(per_worker)} "
                     f"each" + (f", {_gib(have)} available)" if have is not None else ")"))
        raise ParameterError("--workers", workers, f"[1, {fit}] on {where}", what)
    return workers


def connect(scheduler: str, timeout: float = CONNECT_TIMEOUT):
    """A Client of the Dask scheduler at ``scheduler``, reached within ``timeout`` seconds; a
    host that does not resolve is refused at once.  ParameterError (``--scheduler``) else."""
    from ..errors import ParameterError

    proto, _, rest = scheduler.rpartition("://")
    host, _, port = rest.rstrip("/").rpartition(":") if ":" in rest else (rest.rstrip("/"), "", "")
    if proto in ("", "tcp", "tls", "ws", "wss") and host:
        import socket

        try:
            socket.getaddrinfo(host, int(port) if port else None)
        except (socket.gaierror, UnicodeError, ValueError) as exc:
            raise ParameterError("--scheduler", scheduler, "the address of a running Dask scheduler",
                                 f"the host {host} does not resolve: {exc}") from None
    from distributed import Client

    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError("--scheduler", scheduler, "the address of a running Dask scheduler",
                             f"no answer within {timeout:g} s: "
                             + (str(exc).splitlines()[0] if str(exc) else type(exc).__name__)) from None


def check_workers(client, tasks, numba_threads: int) -> None:
    """Refuse a study that the workers of ``client`` cannot run (:func:`check_capacity` of one
    task on each: the task's numba threads on its cores, its memory); how many tasks a worker
    runs at once is the worker's own ``--nthreads``.  Nothing to check while none has joined."""
    try:
        caps = client.run(_capacity)
    except Exception:                 # pragma: no cover - a worker that does not answer
        return
    for w, cap in sorted(caps.items()):
        check_capacity(tasks, 1, 1, numba_threads, tuple(cap), where=f"worker {w}", tasks_only=True)


def make_client(workers: int | None, threads_per_worker: int, scheduler: str | None,
                numba_threads: int, timeout: float = 60.0):
    """(client, cluster or None): a LocalCluster of worker processes, or a connection."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        client = connect(scheduler)
        return client, None
    n = workers or max(1, cores() // max(1, numba_threads * threads_per_worker))
    try:
        import bokeh  # noqa: F401  (the dashboard needs it)
        dash = "127.0.0.1:0"
    except ImportError:
        dash = None
    cluster = LocalCluster(n_workers=n, threads_per_worker=threads_per_worker, processes=True,
                           dashboard_address=dash, silence_logs=logging.CRITICAL,
                           host="127.0.0.1")
    return Client(cluster, timeout=timeout), cluster


def check_shared_folder(client, out: Path) -> None:
    """Every worker must see DIR (a shared file system): refuse early if one does not."""
    from ..errors import ParameterError

    seen = client.run(os.path.isdir, str(out.resolve() / "tasks"))
    blind = [w for w, ok in seen.items() if not ok]
    if blind:
        raise ParameterError("--out", str(out), "a folder every worker sees (a shared file system)",
                             f"{len(blind)} of {len(seen)} workers do not see it, e.g. {blind[0]}")


def run_tasks(tasks: list, out: Path, *, workers=None, threads_per_worker=1, scheduler=None,
              retries: int = 2, quiet: bool = False, name: str = "study", numba_threads: int = 1,
              stream=None, client=None) -> dict:
    """Run the unfinished ``tasks`` into ``out``; returns {"done": [...], "failed": {id: error},
    "skipped": n already finished before, "wall": s, "dashboard": link or None}.  ``client``:
    a Client already connected to ``scheduler`` (:func:`connect`), used and closed."""
    out = Path(out)
    todo = [t for t in tasks if not T.finished(out, t.id)]
    progress = Progress(len(tasks), len(tasks) - len(todo), name, quiet=quiet, stream=stream)
    summary = {"done": [], "failed": {}, "skipped": len(tasks) - len(todo), "wall": 0.0,
               "dashboard": None, "workers": 0}
    for t in tasks:                       # the finished tasks' times feed the ETA
        r = T.read_result(out, t.id)
        if r and r.get("wall_time"):
            progress.times.append(float(r["wall_time"]))
    if not todo:
        progress.set_status("all tasks finished before")
        progress.close()
        if client is not None:
            client.close()
        return summary
    t0 = time.perf_counter()
    progress.set_status("starting the cluster" if not scheduler else f"connecting to {scheduler}")
    cluster = None
    try:
        if client is None:
            client, cluster = make_client(workers, threads_per_worker, scheduler, numba_threads)
        T.tasks_dir(out).mkdir(parents=True, exist_ok=True)
        check_shared_folder(client, out)
        try:
            link = client.dashboard_link if (cluster is None or cluster.dashboard_server) else None
        except Exception:           # no dashboard (bokeh not installed)
            link = None
        summary["dashboard"] = link
        if link:
            progress.write(f"dashboard: {link}")
        nthreads = client.nthreads()
        summary["workers"] = len(nthreads)
        progress.slots = max(1, sum(nthreads.values()))
        topic = _topic(out)
        client.subscribe_topic(topic, progress.event)
        root = str(out.resolve())
        key = hashlib.sha1(root.encode()).hexdigest()[:8]
        futures = {client.submit(T.execute, t, root, topic, key=f"adhesio-{key}-{t.id}",
                                 retries=retries, pure=False): t for t in todo}
        progress.set_status(f"{len(nthreads)} workers")
        pending = dict(futures)
        while pending:
            time.sleep(0.25)
            for fut in [f for f in pending if f.done()]:
                t = pending.pop(fut)
                if fut.status == "finished":
                    r = fut.result()
                    summary["done"].append(t.id)
                    progress.task_done(t.id, None if r.get("skipped") else r.get("wall_time"))
                else:
                    exc = fut.exception()
                    text = f"{type(exc).__name__}: {exc}".splitlines()[0]
                    summary["failed"][t.id] = text
                    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
                    (T.tasks_dir(out) / f"{t.id}.error.txt").write_text(tb)
                    progress.write(f"task {t.id} failed: {text}")
                    progress.task_done(t.id, None)
            progress.refresh()
        try:
            client.unsubscribe_topic(topic)
        except Exception:  # pragma: no cover - best effort
            pass
    finally:
        summary["wall"] = time.perf_counter() - t0
        progress.set_status("done" if not summary["failed"] else f"{len(summary['failed'])} failed")
        progress.close()
        if client is not None:
            for f in list(locals().get("pending", {})):
                f.cancel()
            client.close()
        if cluster is not None:
            cluster.close()
    return summary


__all__ = ["run_tasks", "make_client", "Progress", "check_shared_folder", "connect", "check_capacity",
           "check_workers", "task_memory", "cores", "CONNECT_TIMEOUT"]
