"""Independent tasks (starts, the ``K`` of a sweep) on worker processes, or serially."""

from __future__ import annotations

import os

from ..core.checks import check_positive_int


def run_tasks(function, tasks: list, n_jobs: int, bar: bool = False, what: str = "tasks") -> list:
    """``[function(t) for t in tasks]``, in ``n_jobs`` worker processes when ``n_jobs > 1``.

    Nesting policy: worker processes x threads never exceed the cores.  Workers run with one
    BLAS thread each (joblib's ``inner_max_num_threads``), ``n_jobs`` is capped at the number
    of cores, and a worker runs whatever it was given serially.  ``bar`` shows a progress bar
    (tqdm) on an interactive stderr when there is more than one task.

    Parameters
    ----------
    function : callable
        Picklable, for the worker processes.
    tasks : list
    n_jobs : int
    bar : bool
        Show a progress bar on an interactive stderr.
    what : str
        The bar's label.
    """
    import sys

    from tqdm import tqdm

    n_jobs = min(check_positive_int("n_jobs", n_jobs), os.cpu_count() or 1, max(len(tasks), 1))
    show = bar and len(tasks) > 1 and sys.stderr.isatty()
    with tqdm(total=len(tasks), desc=what, disable=not show, file=sys.stderr, leave=False) as progress_bar:
        if n_jobs == 1:
            out = []
            for t in tasks:
                out.append(function(t))
                progress_bar.update()
            return out
        from joblib import Parallel, delayed, parallel_config

        with parallel_config(backend="loky", inner_max_num_threads=1):
            out = []
            for item in Parallel(n_jobs=n_jobs, return_as="generator")(delayed(function)(t)
                                                                       for t in tasks):
                out.append(item)
                progress_bar.update()
            return out
