"""The ``seds-casadi import | export | repair`` commands (argparse wiring is in cli.py).

Each command checks its output path and validates everything before it writes anything, and
writes through a staging path moved in whole (:mod:`seds_casadi.app.rundir`), so bad input
(exit 3) leaves nothing behind.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from ..core.fileio import write_json_atomic
from ..core.versions import library_versions
from ..model.gmm import GMM
from .errors import EXIT_NOT_CERTIFIED, EXIT_OK, stage
from .inputs import data_files, load_demos
from .rundir import OutputFile, RunFolder

EXPORT_FORMATS = ("matlab", "text", "yaml", "c", "casadi")
EXPORT_MARKERS = ("export.json",)
"""The file that marks a folder written by ``seds-casadi export`` (for ``--force``)."""
REPAIR_MARKERS = ("repair.json",)
"""The file that marks a folder written by ``seds-casadi repair`` (for ``--force``)."""


def default_name(path) -> str:
    """A C identifier from a file name: other characters become ``_``; a name that does not start
    with a letter, or is a keyword or library name (:mod:`seds_casadi.io.cnames`), gets ``m_``."""
    from ..io.cnames import name_problem

    name = re.sub(r"[^A-Za-z0-9_]", "_", Path(path).stem)[:60] or "model"
    return name if name_problem(name) is None else f"m_{name}"


def cmd_import(args, log) -> int:
    """``seds-casadi import FILE --out MODEL.json [--target X ...] [--force]``."""
    from ..io.interchange import import_model
    from ..verification.certificate import is_certified

    with OutputFile(args.out, args.force, inputs=[args.file]) as target:
        with stage("input"):
            model = import_model(args.file, target=args.target)
        model.save(target.path)
    info = model.meta.get("import", {})  # library layouts only; a YAML model has its own meta
    log(f"imported {args.file}: K={model.n_components}, d={model.n_dims}, "
        f"attractor {model.attractor.tolist()}; wrote {target.shown}")
    if info.get("velocity_block_replaced"):
        log(f"velocity block replaced in components {info['velocity_block_replaced']} "
            f"(eps = {info['velocity_block_epsilon']:.3g}): {info['note']}")
    certified = is_certified(model)
    print(f"Theorem 1 certificate (margin 0): {'certified' if certified else 'not certified'}"
          + ("" if certified else f"; `seds-casadi repair {target.shown} --out DIR` finds the "
                                  "nearest model that is"))
    return EXIT_OK


def cmd_export(args, log) -> int:
    """``seds-casadi export MODEL.json --format F --out DIR [--name NAME] [--force]``."""
    from ..io.cnames import check_name

    if args.name is not None:
        check_name(args.name, "--name")  # before the output folder or the model is touched
    with RunFolder(args.out, args.force, markers=EXPORT_MARKERS, inputs=[args.model]) as run:
        with stage("input"):
            model = GMM.load(args.model)
            name = args.name if args.name else default_name(args.model)
        paths = _export_files(model, args.format, run.path, name)
        write_json_atomic(run.path / "export.json", {
            "format": "seds-casadi/export@1", "model": str(args.model), "export_format": args.format,
            "name": name, "files": sorted(p.name for p in paths.values()),
            "versions": library_versions()})
    if args.format == "text" and (not model.metric_is_identity or model.attractor.any()):
        log(f"the text layout has no attractor or P: the model is written in the frame "
            f"of its attractor {model.attractor.tolist()} (import it with --target)")
    for path in paths.values():
        log(f"wrote {run.shown / path.name}")
    return EXIT_OK


def _export_files(model: GMM, fmt: str, folder: Path, name: str) -> dict:
    """Write ``model`` in format ``fmt`` into ``folder`` as ``name.<ext>``; the paths by role."""
    if fmt == "c":
        from ..io.codegen import generate_c
        from ..io.codegen_avoid import generate_avoid_c

        return {**generate_c(model, folder, name), **generate_avoid_c(model, folder, name)}
    if fmt == "casadi":
        from ..io.functions import save_casadi

        return save_casadi(model, folder, name)
    from ..io import interchange

    writer, suffix = {"matlab": (interchange.write_mat, ".mat"),
                      "text": (interchange.write_text, ".txt"),
                      "yaml": (interchange.write_yaml, ".yaml")}[fmt]
    return {fmt: writer(model, folder / f"{name}{suffix}")}


def cmd_repair(args, log) -> int:
    """``seds-casadi repair MODEL.json --margin M --out DIR [--data SPEC] [--max-change R]``."""
    from ..verification.repair import DEFAULT_MAX_CHANGE, repair

    certified = False
    with RunFolder(args.out, args.force, markers=REPAIR_MARKERS,
                   inputs=data_files(args.model, args.data)) as run:
        with stage("input"):
            model = GMM.load(args.model)
            demos = load_demos(args.data, model) if args.data else None
        max_change = DEFAULT_MAX_CHANGE if args.max_change is None else args.max_change
        result = repair(model, args.margin, max_change, demos)
        print(result.summary())
        record = dict(result.to_dict(), model=str(args.model), data=dict(result.data, spec=args.data),
                      versions=library_versions())
        if result.within_bound:
            log(f"verifying the repaired model (margin {args.margin:g})")
            certified, record["verification"] = _verify_repaired(result.model, demos, args, run.path)
        else:
            print(f"Not repairable within the bound: largest relative change {result.largest_change:.3g} "
                  f"> --max-change {result.max_change:g}; no model written")
        write_json_atomic(run.path / "repair.json", record)
        names = sorted(p.name for p in run.path.iterdir())
    log(f"wrote {run.shown}/: " + ", ".join(names))
    return EXIT_OK if certified else EXIT_NOT_CERTIFIED


def _verify_repaired(model: GMM, demos, args, folder: Path) -> tuple[bool, str]:
    """Verify the repaired model, write it and its reports into ``folder``; ``(certified, statement)``."""
    from ..verification.verify import verify
    from .report import write_report

    report = verify(model, demos, margin=args.margin)
    repaired = dataclasses.replace(model, meta=dict(model.meta, verification=report.statement))
    repaired.save(folder / "model.json")
    write_report(folder, repaired, report, demos=demos, title=f"{Path(args.model).stem} repaired")
    print(report.summary())
    return report.certified, report.statement
