"""adhesio asks numba for OpenMP before TBB (docs/performance.md), unless the user chose."""
import os
import subprocess
import sys

PROBE = "import adhesio, numba; print(' '.join(numba.config.THREADING_LAYER_PRIORITY))"


def _priority(**env):
    base = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")}
    base.update(env)
    out = subprocess.run([sys.executable, "-c", PROBE], env=base, capture_output=True, text=True,
                         check=True)
    return out.stdout.split()


def test_openmp_is_tried_first():
    assert _priority() == ["omp", "tbb", "workqueue"]


def test_the_users_choice_wins():
    assert _priority(NUMBA_THREADING_LAYER_PRIORITY="workqueue tbb omp") == ["workqueue", "tbb", "omp"]
    assert _priority(NUMBA_THREADING_LAYER="tbb") == ["tbb", "omp", "workqueue"]
