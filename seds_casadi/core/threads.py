"""BLAS and OpenMP threads of a run: one.

The numerics of a fit are many small linear-algebra calls (EM's k-means and triangular solves,
the metric search's L-BFGS, 4x4 eigenproblems): on two cores shared with other work, BLAS and
OpenMP threads made them 5 to 10 times slower than one thread (docs/benchmarks.md, the wall
section), and a batch already runs one thread per worker.
"""

from __future__ import annotations

RUN_THREADS = 1
"""BLAS / OpenMP threads for one run (a batch task, a ``solve``, a ``verify``)."""


def run_threads(threads: int = RUN_THREADS):
    """A context in which the loaded BLAS and OpenMP libraries use ``threads`` threads
    (a library loaded inside it keeps its own setting: :func:`seds_casadi.fit.initial.fit_em`
    limits scikit-learn's OpenMP itself).

    Parameters
    ----------
    threads : int
        Threads per library (default :data:`RUN_THREADS`).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(threads)
