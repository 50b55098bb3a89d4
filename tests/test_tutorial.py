"""The tutorial notebook is its script's, stored executed without errors (CI's slow step runs it
again with nbmake: ``pytest --nbmake examples/tutorial.ipynb``)."""

import json
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
jupytext = pytest.importorskip("jupytext")


def _cells(notebook) -> list[tuple[str, str]]:
    return [(c["cell_type"], "".join(c["source"]).strip()) for c in notebook["cells"]]


def test_the_notebook_is_made_from_the_script():
    script = jupytext.read(EXAMPLES / "tutorial.py")
    stored = json.loads((EXAMPLES / "tutorial.ipynb").read_text())
    assert _cells(stored) == _cells(script), ("examples/tutorial.ipynb differs from examples/tutorial.py: "
                                              "jupytext --to ipynb --update examples/tutorial.py")


def test_the_notebook_is_stored_executed_without_errors():
    stored = json.loads((EXAMPLES / "tutorial.ipynb").read_text())
    code = [c for c in stored["cells"] if c["cell_type"] == "code"]
    assert all(c["execution_count"] is not None for c in code), "run: jupyter execute --inplace"
    outputs = [o for c in code for o in c["outputs"]]
    assert not [o for o in outputs if o["output_type"] == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 4  # the figures the site shows
