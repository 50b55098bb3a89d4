"""The ``seds-casadi simulate`` command (argparse wiring is in cli.py): rollouts of a model file
as a controller sees them, written as CSV, JSON and a figure.

Everything is checked before anything is written; the output folder is staged and moved in
whole (:class:`~seds_casadi.app.rundir.RunFolder`), so bad input (exit 3) leaves nothing behind.
"""

from __future__ import annotations

import csv
import io

import numpy as np

from ..core.exceptions import InputError
from ..core.fileio import jsonable, write_json_atomic, write_text_atomic
from ..core.versions import library_versions
from .errors import EXIT_OK, stage

SIMULATE_MARKERS = ("simulate.json",)
"""The file that marks a folder written by ``seds-casadi simulate`` (for ``--force``)."""


def _starts(args, model, demos) -> np.ndarray:
    from ..simulate.rollout import start_problem

    d = model.n_dims
    rows = []
    for i, values in enumerate(args.start or []):
        if len(values) != d or not np.all(np.isfinite(values)):
            raise InputError(f"--start #{i + 1}: expected {d} finite numbers like the model's "
                             f"dimension, got {values}")
        rows.append(values)
    if demos is not None:
        rows += [demo.positions[0].tolist() for demo in demos.demos]
    if not rows:
        raise InputError("expected at least one start: --start X1 .. Xd (repeatable) or --data "
                         "(each demo's first point)")
    starts = np.array(rows, float)
    bad = start_problem(model.velocity, starts)
    if bad is not None:
        n = len(args.start or [])
        where = f"--start #{bad[0] + 1}" if bad[0] < n else f"--data {args.data}: demo {bad[0] - n}"
        raise InputError(f"{where}: {bad[1]}")
    return starts


def _inputs(args):
    """Model, starts, demos, target and pushes from the command line (all checked)."""
    from ..model.gmm import GMM
    from ..simulate.motion import load_target_path, parse_push
    from .inputs import load_demos

    model = GMM.load(args.model)
    demos = load_demos(args.data, model) if args.data else None
    starts = _starts(args, model, demos)
    pushes = [parse_push(text, model.n_dims) for text in args.push or []]
    target = (load_target_path(args.target_path, model.n_dims) if args.target_path
              else model.attractor)
    return model, starts, demos, target, pushes, _obstacles(args, model, starts)


def _obstacles(args, model, starts) -> list:
    """The ``--obstacles`` file's obstacles, none of them holding a start or the target."""
    from ..io.obstacle_file import load_obstacles
    from ..simulate.obstacles import check_outside

    obstacles_file = getattr(args, "obstacles", None)
    if not obstacles_file:
        return []
    if args.target_path:
        raise InputError(f"--obstacles {obstacles_file}: expected a fixed target with obstacles, "
                         f"got --target-path {args.target_path} too")
    obstacles = load_obstacles(obstacles_file, model.n_dims)
    try:
        check_outside(starts, obstacles)
        check_outside(model.attractor, obstacles, "the target")
    except InputError as exc:
        raise InputError(f"--obstacles {obstacles_file}: {exc}") from None
    return obstacles


def rollouts_csv(result) -> str:
    """One row per recorded state: ``rollout, t, x1..xd, target1..targetd``."""
    d = result.trajectories[0].shape[1]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["rollout", "t", *(f"x{i + 1}" for i in range(d)),
                     *(f"target{i + 1}" for i in range(d))])
    for i, (path, t, tg) in enumerate(zip(result.trajectories, result.times, result.targets,
                                          strict=True)):
        for row in zip(t, path, tg, strict=True):
            writer.writerow([i, repr(float(row[0])), *map(repr, row[1].tolist()),
                             *map(repr, np.asarray(row[2]).tolist())])
    return buf.getvalue()


def summary_record(args, starts, result, obstacles=()) -> dict:
    """What goes in ``simulate.json``: the settings used and one entry per rollout (with
    obstacles, also the obstacles, and per rollout its smallest ``Gamma`` and whether it
    reached the target).

    Parameters
    ----------
    args : argparse.Namespace
    starts : ndarray, shape (n_starts, d)
    result : RolloutResult
    obstacles : sequence of Obstacle
    """
    from ..simulate.obstacles import min_gamma
    from ..verification.measures import settling_time

    rows = []
    for i, (path, t, tg) in enumerate(zip(result.trajectories, result.times, result.targets,
                                          strict=True)):
        rows.append({"start": starts[i].tolist(), "end": path[-1].tolist(),
                     "final_target": np.asarray(tg[-1]).tolist(),
                     "converged": bool(result.converged[i]), "diverged": bool(result.diverged[i]),
                     "final_distance": float(result.final_distance[i]),
                     "settling_time": settling_time(t, path, tg, result.tol, result.settle_time)})
        if obstacles:
            rows[-1].update(min_gamma=min_gamma(path, obstacles, t),
                            reached_target=bool(result.converged[i]))
    settings = {"method": result.method, "dt": result.dt, "max_time": result.max_time,
                "tol": result.tol, "settle_time": result.settle_time,
                "divergence_radius": result.divergence_radius, "max_speed": result.max_speed,
                "feed_forward": bool(args.feed_forward), "target_path": args.target_path,
                "pushes": [{"time": p.time, "jump": p.jump.tolist()} for p in result.pushes]}
    extra = {"obstacles_file": getattr(args, "obstacles", None),
             "obstacles": [ob.as_dict() for ob in obstacles]} if obstacles else {}
    return jsonable({"model": str(args.model), "data": args.data, "settings": settings, **extra,
                     "rollouts": rows, "n_converged": int(result.converged.sum()),
                     "n_rollouts": len(rows), "versions": library_versions()})


def cmd_simulate(args, log) -> int:
    """``seds-casadi simulate MODEL.json --start X.. [--push T:DX,..] [--target-path FILE]
    [--obstacles FILE] --out DIR``."""
    from ..simulate.obstacles import modulated
    from ..simulate.rollout import rollout
    from .inputs import data_files
    from .rollout_figure import figure_rollouts
    from .rundir import RunFolder

    inputs = data_files(args.model, args.data) + [
        f for f in (args.target_path, getattr(args, "obstacles", None)) if f]
    with RunFolder(args.out, args.force, markers=SIMULATE_MARKERS, inputs=inputs) as run:
        with stage("input"):
            model, starts, demos, target, pushes, obstacles = _inputs(args)
            field = modulated(model, obstacles) if obstacles else model
            result = rollout(field, starts, attractor=target, pushes=pushes,
                             max_speed=args.max_speed, feed_forward=args.feed_forward,
                             max_time=args.time, method=args.method)
        with stage("report"):
            record = summary_record(args, starts, result, obstacles)
            write_text_atomic(run.path / "rollouts.csv", rollouts_csv(result))
            write_json_atomic(run.path / "simulate.json", record)
            fig = figure_rollouts(field, result, demos=demos, attractor=model.attractor,
                                  obstacles=obstacles)
            fig.savefig(run.path / "rollouts.png", dpi=90)
    for i, row in enumerate(record["rollouts"]):
        state = "converged" if row["converged"] else ("diverged" if row["diverged"] else
                                                      "out of time")
        settled = "never settled" if row["settling_time"] is None else \
            f"settled at t = {row['settling_time']:.4g}"
        distance = "inf" if row["final_distance"] is None else f"{row['final_distance']:.3g}"
        avoid = "" if "min_gamma" not in row else f", smallest Gamma {row['min_gamma']:.4g}"
        print(f"rollout {i}: {state}, final distance {distance} to the target's final position, "
              f"{settled}{avoid}")
    print(f"{record['n_converged']} of {record['n_rollouts']} rollouts converged (tol "
          f"{result.tol:.3g}, judged after t = {result.settle_time:.4g})")
    log(f"wrote {run.shown}/: rollouts.csv, simulate.json, rollouts.png")
    return EXIT_OK
