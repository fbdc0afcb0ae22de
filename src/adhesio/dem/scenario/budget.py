"""What a run costs before it starts: the memory per particle and the machine's
(:func:`check_memory`), the steps of a stage and the run time they take."""
from __future__ import annotations

import math
from pathlib import Path


from ...errors import ParameterError
from .values import _int


#: memory a run needs per particle [bytes], measured at N = 32000 (state, contact list with its
#: double buffer, neighbour search; docs/guarantees.md) with a margin of 1.5, and the fixed part
#: the most steps of one stage: 10^9 steps are days of a few hundred particles (the refusal
#: gives the estimate of :func:`run_time_estimate`); checkpoint names keep 12 digits of steps
MAX_STEPS = 10 ** 9
#: the engine's cost per particle-step [s]: 1 / (1.76e6 particle-steps/s), the tomas2007 bed of
#: N = 32000 on one thread, the slowest law and size of docs/performance.md ("Today's figures",
#: measured 2026-12-17 on a 2-vCPU AMD EPYC guest, commit 7b20ff4; two threads: 3.19e6)
SECONDS_PER_PARTICLE_STEP = 1.0 / 1.76e6
BYTES_PER_PARTICLE = {"hertz-mindlin": 3800, "tomas2007": 6100}
BYTES_BASE = 400 * 2 ** 20


def available_memory() -> int | None:
    """Memory this process may still use [bytes]: MemAvailable, capped by a cgroup limit (a
    batch job's allocation); None where neither can be read."""
    avail = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    for lim, cur in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                     ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                      "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            a = Path(lim).read_text().strip()
            if a != "max" and int(a) < 2 ** 60:
                avail.append(int(a) - int(Path(cur).read_text().strip()))
        except (OSError, ValueError):
            continue
    return min(avail) if avail else None


def run_time_estimate(n: int, steps) -> str:
    """About how long ``steps`` steps of ``n`` particles take on one thread
    (:data:`SECONDS_PER_PARTICLE_STEP`), in words."""
    t = float(n) * float(steps) * SECONDS_PER_PARTICLE_STEP
    for unit, sec in (("years", 3.156e7), ("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if t >= sec:
            return f"{t / sec:.3g} {unit}"
    return f"{t:.3g} s"


def _steps(key, value, n) -> int:
    """A stage's ``steps``: an integer in [1, MAX_STEPS]; the refusal of a larger one says how
    long it would run."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 1 \
            or not math.isfinite(value) or value <= MAX_STEPS and not isinstance(value, int):
        return _int(key, value, 1, MAX_STEPS)
    if value > MAX_STEPS:
        raise ParameterError(key, value, f"an integer in [1, {MAX_STEPS:,}]",
                             f"{value:.3g} steps of {n:,} particles would take about "
                             f"{run_time_estimate(n, value)} on one thread "
                             f"({1 / SECONDS_PER_PARTICLE_STEP:.3g} particle-steps/s); split the run "
                             "or resume it stage by stage")
    return value


def memory_estimate(n: int, models) -> int:
    """Memory a run of ``n`` particles with contact ``models`` needs [bytes]."""
    per = max(BYTES_PER_PARTICLE.get(m, max(BYTES_PER_PARTICLE.values())) for m in models)
    return BYTES_BASE + n * per


def check_memory(key, n, models):
    """Refuse (naming ``key``) a run of ``n`` particles with contact ``models`` that needs more
    memory than this machine has available (:func:`memory_estimate`, :func:`available_memory`)."""
    need = memory_estimate(n, models)
    have = available_memory()
    if have is not None and need > have:
        raise ParameterError(key, n, f"at most {max(0, (have - BYTES_BASE)) // max(BYTES_PER_PARTICLE.get(m, 6100) for m in models):,} particles on this machine",
                             f"a run of {n:,} particles needs about {need / 2**30:.3g} GiB, "
                             f"{have / 2**30:.3g} GiB are available")
