"""Verification reports: ``verify.json``, ``report.md`` and a self-contained ``report.html``.

Every file is written atomically (temporary name, then rename), so a crash never
leaves a half-written report.  The HTML embeds its figures as base64 PNG and
loads nothing from outside.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import json
from pathlib import Path

import numpy as np

from ..core.fileio import jsonable, write_json_atomic, write_text_atomic
from ..core.versions import library_versions
from ..verification.tolerances import TOLERANCES
from ..verification.verdict import VerificationReport


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _eig_text(eig) -> str:
    return ", ".join(f"{re:.3g}{im:+.3g}i" if abs(im) > 0 else f"{re:.3g}" for re, im in eig)


def _tables(v: VerificationReport) -> tuple[list, list, list]:
    """(check rows, component rows, equilibrium rows) as lists of string cells."""
    checks = [[c.name, c.kind, _fmt(c.value), _fmt(c.threshold), "PASS" if c.passed else "FAIL",
               c.detail] for c in v.checks]
    comps = [[str(c["k"]), _fmt(c["prior"]), _fmt(c["offset_residual"]), _fmt(c["sym_eig_max"]),
              _fmt(c["sym_eig_threshold"]), _eig_text(c["eig_A"]),
              ", ".join(f"{z:.3g}" for z in c["damping"]), _fmt(c["hurwitz"])] for c in v.components]
    eqs = [[", ".join(f"{x:.4g}" for x in e["location"]), _fmt(e["distance_to_attractor"]),
            e["type"], _eig_text(e["jacobian_eigenvalues"])] for e in v.spurious_equilibria]
    return checks, comps, eqs


CHECK_HEAD = ["check", "kind", "value", "threshold", "result", "detail"]
COMP_HEAD = ["k", "prior", "|b+A xi*|", "lmax(PA+A^TP, P)", "threshold", "eig(A)", "damping",
             "Hurwitz"]
EQ_HEAD = ["location", "distance to xi*", "type", "Jacobian eigenvalues"]


def _md_table(head, rows) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _html_table(head, rows) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in head)
    body = []
    for row in rows:
        cls = ' class="fail"' if "FAIL" in row else ""
        body.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>")
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _tolerance_text() -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in TOLERANCES.items())


TRAIN_HEAD = ["item", "value"]


def _lyapunov_rows(v: VerificationReport) -> list:
    """The Lyapunov function used: ``V``, ``P``, its condition number, samples moving away."""
    info = v.lyapunov_summary
    rows = [["V", info["description"]]]
    if info["P"] is not None:
        rows += [["P", "; ".join(" ".join(f"{x:.4g}" for x in row) for row in info["P"])],
                 ["cond P", _fmt(info["condition_number"])]]
    if "fraction_away" in info:
        rows += [["training samples with e^T P xidot > 0", f"{100 * info['fraction_away']:.1f}%"],
                 ["the same with P = I", f"{100 * info['fraction_away_identity']:.1f}%"]]
    if info["search"] is not None:
        rows.append(["metric search", info["search"]["message"]])
    return rows


def _training_tables(training: dict | None) -> tuple[list, list]:
    """Rows of the training summary and of the BIC curve from a solve.json record."""
    if not training:
        return [], []
    sel = training.get("selection") or {}
    rows = [[k, _fmt(training.get(key))] for k, key in (
        ("objective", "objective"), ("K", "n_components"), ("solver status", "status"),
        ("solver's own status", "raw_status"), ("iterations", "iterations"),
        ("objective value", "objective_value"), ("initial objective", "initial_objective_value"),
        ("returned best feasible iterate", "returned_best_feasible"),
        ("training time [s]", "train_time_s")) if training.get(key) is not None]
    if sel.get("n_components") is not None and training.get("n_components") is None:
        rows.insert(1, ["K", _fmt(sel["n_components"])])
    bic = sel.get("bic") or training.get("bic") or {}
    bic_rows = [[k, _fmt(v)] for k, v in bic.items()]
    if bic_rows and (sel.get("k_at_range_edge") or training.get("k_at_range_edge")):
        bic_rows.append(["note", "the chosen K is the top of the range: a larger K may fit better"])
    if sel.get("bic_note"):
        bic_rows.append(["note", sel["bic_note"]])
    return rows, bic_rows


VALIDATION_HEAD = ["K", "P", "score", "per fold"]
CANDIDATE_HEAD = ["EM seed", "velocity scale", "rollout score", "status", "kept"]


def selection_tables(training: dict | None) -> list[tuple[str, list, list]]:
    """``(caption, head, rows)`` of the choices the fit made by rollouts: the validation curve
    (``K`` and ``P`` by left-out demos) and the order-2 candidates (by the demos' rollouts)."""
    if not training:
        return []
    tables = []
    curve = (training.get("selection") or {}).get("validation")
    if curve:
        rows = [[_fmt(r["K"]), _fmt(r["lyapunov"]), _fmt(r["score"]),
                 ", ".join("failed" if f is None else _fmt(f) for f in r["fold_scores"])]
                + (["yes"] if i == curve["chosen"] else [""])
                for i, r in enumerate(curve["candidates"])]
        tables.append((f"Selection by validation ({curve['score']}; {len(curve['folds'])} folds):",
                       [*VALIDATION_HEAD, "kept"], rows))
    chosen = ((training.get("info") or {}).get("start_selection") or {})
    if chosen.get("candidates"):
        rows = [[_fmt(c["seed"]), _fmt(c["velocity_scale"]), _fmt(c["score"]), c["status"],
                 "yes" if c == chosen["chosen"] else ""] for c in chosen["candidates"]]
        tables.append(("Order-2 candidates, kept by their rollouts from the demos' starts (DTW "
                       "and farthest miss per extent, + the share that does not reach):",
                       CANDIDATE_HEAD, rows))
    return tables


def _training_markdown(training: dict | None) -> list:
    rows, bic_rows = _training_tables(training)
    parts = ["## Training", "", _md_table(TRAIN_HEAD, rows), ""] if rows else []
    if bic_rows:
        source = (training.get("selection") or {}).get("bic_source") or "em"
        parts += [f"BIC (eq. 22) over K ({source}):", "", _md_table(["K", "BIC"], bic_rows), ""]
    for caption, head, table_rows in selection_tables(training):
        parts += [caption, "", _md_table(head, table_rows), ""]
    return parts


ACC_HEAD = ["demo", "samples", "eq. 23", "velocity RMSE", "DTW", "swept area", "final distance"]
ACC_NOTE = ("Against the training demos: eq. 23 (0 is perfect) and the velocity RMSE of f at the demo "
            "positions; DTW, swept area (d = 2 only) and final distance to xi* of a rollout from each "
            "demo's start, read at the demo's time stamps, run for {time_factor:g} times the longest "
            "demo's duration.")


def _accuracy_rows(accuracy: dict) -> list:
    """One row of string cells per demo, then the pooled row."""
    keys = ("demo", "n_samples", "eq23", "velocity_rmse", "dtw", "swept_area", "final_distance")
    return [[_fmt(row[k]) for k in keys] for row in [*accuracy["rows"], accuracy["all"]]]


def accuracy_text(accuracy: dict) -> str:
    """The accuracy table as aligned plain text, for the console."""
    table = [ACC_HEAD, *_accuracy_rows(accuracy)]
    widths = [max(len(row[j]) for row in table) for j in range(len(ACC_HEAD))]
    lines = ["  ".join(cell.rjust(w) for cell, w in zip(row, widths, strict=True)) for row in table]
    return "Accuracy on the training demos:\n" + "\n".join(lines)


def _accuracy_markdown(accuracy: dict | None) -> list:
    if not accuracy:
        return []
    return ["## Accuracy", "", ACC_NOTE.format(**accuracy["settings"]), "",
            _md_table(ACC_HEAD, _accuracy_rows(accuracy)), ""]


def _accuracy_html(accuracy: dict | None) -> list:
    if not accuracy:
        return []
    return ["<h2>Accuracy</h2>", f"<p>{html.escape(ACC_NOTE.format(**accuracy['settings']))}</p>",
            _html_table(ACC_HEAD, _accuracy_rows(accuracy))]


REPRO_HEAD = ["demo", "duration", "reaches the target at", "reached by the limit", "DTW / point / L",
              "nearby starts reaching", "verdict"]
REPRO_NOTE = ("Each demo's rollout from its own start, and {n_perturbed} starts {perturbation:.3g} away, "
              "must reach within {reach:.3g} of the target by {time_factor:g}x the demo's duration; "
              "DTW per point (rollout at the demo's times against the demo) at most {dtw_rel_max:g} L, "
              "L the data extent.")


def _reproduction_rows(v: VerificationReport) -> list:
    if v.reproduction is None:
        return []
    return [[str(r["demo"]), f"{r['duration']:.3g}", f"{r['arrival_time']:.3g}",
             "yes" if r["reached"] else "no",
             f"{r['dtw_rel']:.3g}", f"{r['perturbed_reached']}/{r['n_perturbed']}",
             "good" if not r["poor"] else "poor: " + "; ".join(r["poor"])]
            for r in v.reproduction["demos"]]


def _reproduction_markdown(v: VerificationReport) -> list:
    rows = _reproduction_rows(v)
    if not rows:
        return []
    return ["## Reproduction of the demos", "", REPRO_NOTE.format(**v.reproduction["settings"]), "",
            _md_table(REPRO_HEAD, rows), ""]


def render_markdown(v: VerificationReport, title: str, training: dict | None = None,
                    accuracy: dict | None = None) -> str:
    """The ``report.md`` text; ``training`` is the run's solve.json record and ``accuracy``
    the :func:`seds_casadi.verification.accuracy.accuracy` table, if any.

    Parameters
    ----------
    v : VerificationReport
    title : str
    training : dict, optional
        The run's solve.json record: adds the training summary and the BIC curve.
    accuracy : dict, optional
        The per-demo accuracy table.
    """
    checks, comps, eqs = _tables(v)
    parts = [f"# {title}", "", f"**Verdict: {v.statement}**", "", "```", v.summary(), "```", "",
             *_reproduction_markdown(v), *_accuracy_markdown(accuracy), *_training_markdown(training),
             "## Lyapunov function", "", _md_table(TRAIN_HEAD, _lyapunov_rows(v)), "",
             "A positive Vdot sample means *not certified by this V*, not *unstable*;",
             "diverging rollouts and spurious equilibria are direct evidence of failure.", "",
             "## Checks", "", _md_table(CHECK_HEAD, checks), ""]
    if comps:
        parts += ["## Components (Theorem 1, eq. 13)", "", _md_table(COMP_HEAD, comps), ""]
    parts += ["## Spurious equilibria", "",
              _md_table(EQ_HEAD, eqs) if eqs else "None found.", "",
              "## Settings and tolerances", "",
              f"Settings: {json.dumps(v.to_dict()['settings'])}", "",
              f"Tolerances: {_tolerance_text()}", "",
              f"Versions: {json.dumps(library_versions())}", ""]
    return "\n".join(parts)


HTML_STYLE = """body{font-family:sans-serif;max-width:1150px;margin:2em auto;color:#222}
table{border-collapse:collapse;font-size:13px;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 6px}
th{background:#eee}tr.fail td{background:#fde0dc}.verdict{font-size:1.2em;padding:.6em;border-radius:4px}
.ok{background:#e0f2e0}.no{background:#fde0dc}img{max-width:100%}pre{background:#f6f6f6;padding:.6em}"""


def _reproduction_html(v: VerificationReport) -> list:
    rows = _reproduction_rows(v)
    if not rows:
        return []
    return ["<h2>Reproduction of the demos</h2>",
            f"<p>{html.escape(REPRO_NOTE.format(**v.reproduction['settings']))}</p>",
            _html_table(REPRO_HEAD, rows)]


def render_html(v: VerificationReport, title: str, figures: dict,
                training: dict | None = None, accuracy: dict | None = None) -> str:
    """The ``report.html`` text; ``figures`` maps captions to base64 PNG strings.

    Parameters
    ----------
    v : VerificationReport
    title : str
    figures : dict of str to str
        Caption -> base64 PNG.
    training : dict, optional
        The run's solve.json record.
    accuracy : dict, optional
        The per-demo accuracy table.
    """
    checks, comps, eqs = _tables(v)
    cls = "ok" if v.certified else "no"
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             f"<style>{HTML_STYLE}</style></head><body><h1>{html.escape(title)}</h1>",
             f"<p class='verdict {cls}'><b>Verdict:</b> {html.escape(v.statement)}</p>",
             f"<pre>{html.escape(v.summary())}</pre>",
             "<h2>Lyapunov function</h2>", _html_table(TRAIN_HEAD, _lyapunov_rows(v)),
             "<p>A positive Vdot sample means <i>not certified by this V</i>, "
             "not <i>unstable</i>; diverging rollouts and spurious equilibria are direct evidence."
             "</p>", *_reproduction_html(v), *_accuracy_html(accuracy)]
    rows, bic_rows = _training_tables(training)
    if rows:
        parts += ["<h2>Training</h2>", _html_table(TRAIN_HEAD, rows)]
    if bic_rows:
        parts += ["<p>BIC (eq. 22) over K:</p>", _html_table(["K", "BIC"], bic_rows)]
    for caption, head, table_rows in selection_tables(training):
        parts += [f"<p>{html.escape(caption)}</p>", _html_table(head, table_rows)]
    for caption, data in figures.items():
        parts.append(f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,{data}'>"
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts += ["<h2>Checks</h2>", _html_table(CHECK_HEAD, checks)]
    if comps:
        parts += ["<h2>Components (Theorem 1, eq. 13)</h2>", _html_table(COMP_HEAD, comps)]
    parts += ["<h2>Spurious equilibria</h2>", _html_table(EQ_HEAD, eqs) if eqs else "<p>None found.</p>",
              "<h2>Tolerances</h2>", f"<p>{html.escape(_tolerance_text())}</p>",
              f"<p>Versions: {html.escape(json.dumps(library_versions()))}</p></body></html>"]
    return "\n".join(parts)


OVERVIEW_CAPTIONS = {
    2: "Streamlines with demos and rollouts; sign of Vdot on the sample box",
    3: ("Demos and rollouts on 3-D axes and in the three pairwise projections (over the "
        "streamlines of the slice through xi* in that pair of coordinates); below, the sign of "
        "Vdot on those three slices"),
    0: ("Streamlines with demos and rollouts; sign of Vdot on the sample box (slice through xi* "
        "in the first two coordinates)"),
}
"""The overview figure's caption by ``d`` (``0``: any other ``d``)."""


def write_report(out_dir, model_or_field, verification: VerificationReport, demos=None,
                 title: str | None = None, training: dict | None = None,
                 accuracy: dict | None = None, error: dict | None = None) -> dict[str, Path]:
    """Write ``verify.json``, ``report.md`` and ``report.html`` into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Created if missing.
    model_or_field : GMM or callable
        What was verified (for the figures).
    verification : VerificationReport
        From :func:`seds_casadi.verification.verify.verify`.
    demos : Demos, optional
        Drawn on the streamline figure.
    title : str, optional
    training : dict, optional
        The run's solve.json record: adds a training summary and the BIC curve.
    accuracy : dict, optional
        :func:`seds_casadi.verification.accuracy.accuracy` on the demos: adds the per-demo accuracy table
        (and ``"accuracy"`` in verify.json).
    error : dict, optional
        The run's machine-readable ``error`` object (:func:`seds_casadi.app.errors.error_record`),
        stored in verify.json; ``None`` when the run had none.

    Returns
    -------
    dict of str to Path
        Keys ``"json"``, ``"markdown"``, ``"html"``.
    """
    if not isinstance(verification, VerificationReport):  # a caller's bug, not bad input
        raise TypeError(f"Expected a VerificationReport, got {type(verification).__name__}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    title = title or "Stability verification"
    data = verification.to_dict()
    data["title"] = title
    data["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    data["versions"] = library_versions()
    data["accuracy"] = jsonable(accuracy)
    data["error"] = error
    paths = {"json": out / "verify.json", "markdown": out / "report.md", "html": out / "report.html"}
    write_json_atomic(paths["json"], data)
    write_text_atomic(paths["markdown"], render_markdown(verification, title, training, accuracy).encode())
    figures = {}
    d = int(np.asarray(verification.attractor).shape[0])
    if d >= 2:
        from .plotting import figure_eigenvalues, figure_overview

        figures[OVERVIEW_CAPTIONS.get(d, OVERVIEW_CAPTIONS[0])] = \
            _png(figure_overview(model_or_field, verification, demos))
        if verification.components:
            figures["Per-component eigenvalues of A_k and lambda_max(A_k + A_k^T)"] = \
                _png(figure_eigenvalues(verification))
    write_text_atomic(paths["html"], render_html(verification, title, figures, training,
                                                       accuracy).encode())
    return paths
