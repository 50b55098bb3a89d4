"""The robustness table: bad input never crashes, never exits 1, and never writes anything.

Each row builds one input in a fresh folder and runs the command line in-process.  Every row
checks the exit code, a pattern for the one stderr line, its style (:mod:`tests.app.refusals`)
and that the folder holds exactly what it held before.  The hostile inputs are the
table of ``tests/app/test_hostile_inputs.py``.
"""

import errno
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from seds_casadi.app.cli import main
from seds_casadi.model.zoo import counterexample
from tests.app.refusals import assert_refused
from tests.io.test_problem_file import GOOD

NPZ_PROBLEM = """
[data]
source = "npz"
path = "d.npz"
[model]
n_components = 2
[objective]
kind = "em"
"""
CSV_PROBLEM = NPZ_PROBLEM.replace('"npz"', '"csv"').replace("d.npz", "d.csv")


def _positions(n=30):
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack([1.0 - t, (1.0 - t) ** 2])


def _solve(tmp: Path, problem: str | bytes, *extra, encoding: str = "utf-8") -> list:
    (tmp / "p.toml").write_bytes(problem if isinstance(problem, bytes) else problem.encode(encoding))
    return ["solve", str(tmp / "p.toml"), "--out", str(tmp / "out"), *extra]


def _npz(tmp: Path, **arrays) -> list:
    np.savez(tmp / "d.npz", **arrays)
    return _solve(tmp, NPZ_PROBLEM)


def _npz_bytes(tmp: Path, data: bytes) -> list:
    (tmp / "d.npz").write_bytes(data)
    return _solve(tmp, NPZ_PROBLEM)


def _csv(tmp: Path, text: str | bytes) -> list:
    path = tmp / "d.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return _solve(tmp, CSV_PROBLEM)


def _model(tmp: Path, content: str | bytes | dict) -> list:
    path = tmp / "m.json"
    if isinstance(content, dict):
        content = json.dumps(content)
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return ["verify", str(path), "--out", str(tmp / "out")]


def _good_model() -> dict:
    return counterexample().to_dict()


def _model_with(**fields) -> dict:
    return dict(_good_model(), **fields)


def _verify_data(tmp: Path, data_name: str, data: bytes) -> list:
    (tmp / data_name).write_bytes(data)
    counterexample().save(tmp / "m.json")
    return ["verify", str(tmp / "m.json"), "--data", str(tmp / data_name), "--out", str(tmp / "out")]


def _existing_file_out(tmp: Path, command: str) -> list:
    (tmp / "taken").write_text("not a folder")
    counterexample().save(tmp / "m.json")
    (tmp / "p.toml").write_text(GOOD)
    first = [str(tmp / "p.toml")] if command == "solve" else [str(tmp / "m.json")]
    return [command, *first, "--out", str(tmp / "taken")]


def _folder_out(tmp: Path, *extra) -> list:
    (tmp / "mine").mkdir()
    (tmp / "mine" / "notes.txt").write_text("keep me")
    (tmp / "p.toml").write_text(GOOD)
    return ["solve", str(tmp / "p.toml"), "--out", str(tmp / "mine"), *extra]


XY = "demo,x1,x2\n" + "".join(f"0,{a},{b}\n" for a, b in _positions())

# (id, build(tmp) -> argv, exit code, pattern for the first stderr line)
ROWS = [
    # --- solve: demo files
    ("npz-empty", lambda t: _npz_bytes(t, b""), 3, r"d\.npz: expected an \.npz archive .*empty file"),
    ("npz-text", lambda t: _npz_bytes(t, b"pos_0 = 1, 2\n"), 3, r"d\.npz: expected an \.npz .*text file"),
    ("npz-object", lambda t: _npz(t, pos_0=np.array([1, "a", None], dtype=object)), 3,
     r"array 'pos_0': expected numbers, got Python objects"),
    ("npz-strings", lambda t: _npz(t, pos_0=np.array([["1", "2"], ["3", "4"]])), 3,
     r"array 'pos_0': expected numbers, got dtype <U1"),
    ("npz-attractor", lambda t: _npz(t, pos_0=_positions(), attractor=np.zeros(2)), 3,
     r"unknown array\(s\) 'attractor' \('attractor': did you mean 'target'\?\)"),
    ("npz-extra-key", lambda t: _npz(t, pos_0=_positions(), vel_3=_positions()), 3,
     r"unknown array\(s\) 'vel_3'.*expected pos_0..pos_0"),
    ("npz-truncated", lambda t: _npz_bytes(t, b"PK\x03\x04" + b"\x00" * 20), 3,
     r"d\.npz: cannot read npz archive"),
    ("csv-x1-x3", lambda t: _csv(t, "demo,x1,x3\n0,1,2\n0,2,3\n"), 3,
     r"expected the header demo\[,t\],x1..xd\[,dx1..dxd\], got 'demo,x1,x3' .*missing 'x2'"),
    ("csv-lone-dx1", lambda t: _csv(t, "demo,x1,x2,dx1\n0,1,2,3\n0,2,3,4\n"), 3,
     r"got 'demo,x1,x2,dx1' \(velocity columns must be all of dx1..dx2 or none"),
    ("csv-extra-column", lambda t: _csv(t, "demo,x1,x2,speed\n0,1,2,3\n0,2,3,4\n"), 3,
     r"unknown column\(s\) 'speed'"),
    ("csv-no-demo", lambda t: _csv(t, "x1,x2\n1,2\n2,3\n"), 3, r"no 'demo' column"),
    ("csv-repeated", lambda t: _csv(t, "demo,x1,x1\n0,1,2\n"), 3, r"repeated column\(s\) 'x1'"),
    ("csv-ragged", lambda t: _csv(t, XY + "0,1\n"), 3, r"line 32: expected 3 values like the header, got 2"),
    ("csv-latin1", lambda t: _csv(t, "demo,x1,x2\n0,1,2\n# caf\xe9\n".encode("latin-1")), 3,
     r"d\.csv: expected a csv file in UTF-8 text, got byte 0xe9"),
    ("csv-header-only", lambda t: _csv(t, "demo,x1,x2\n"), 3, r"expected data rows after the header"),
    # --- solve: problem files
    ("seed-negative", lambda t: _solve(t, GOOD.replace("[model]", "[model]\nseed = -1")), 3,
     r"\[model\] seed: expected an integer in 0..4294967295, got -1"),
    ("seed-2**40", lambda t: _solve(t, GOOD.replace("[model]", f"[model]\nseed = {2**40}")), 3,
     r"\[model\] seed: expected an integer in 0..4294967295"),
    ("seed-plus-starts", lambda t: _solve(t, GOOD.replace(
        "[model]", f"[model]\nseed = {2**32 - 1}\nn_starts = 2")), 3, r"seed \+ n_starts - 1"),
    ("problem-latin1", lambda t: _solve(t, GOOD.replace("Sine", "caf\xe9"), encoding="latin-1"), 3,
     r"p\.toml: expected a problem file in UTF-8 text, got byte 0xe9 at offset 36"),
    ("problem-pickle", lambda t: _solve(t, pickle.dumps({"a": 1})), 3,
     r"p\.toml: expected a problem file in UTF-8 text, got byte 0x80 at offset 0"),
    ("problem-deep", lambda t: _solve(t, "a = " + "[" * 5000 + "]" * 5000 + "\n"), 3,
     r"p\.toml: not valid TOML"),
    ("savgol-no-window", lambda t: _solve(t, GOOD.replace("subsample = 10", 'velocity = "savgol"')),
     3, r"\[data.preprocess\] window: expected an odd integer >= 3 for velocity = 'savgol'"),
    ("window-without-savgol", lambda t: _solve(t, GOOD.replace("subsample = 10", "window = 5")), 3,
     r"\[data.preprocess\] window and order: expected only with velocity = 'savgol'"),
    ("window-even", lambda t: _solve(t, GOOD.replace(
        "subsample = 10", 'velocity = "savgol"\nwindow = 4')), 3, r"window: expected an odd integer"),
    ("k-above-samples", lambda t: _solve(t, GOOD.replace("n_components = 3", "n_components = 5000")),
     3, r"\[model\] n_components: expected K at most the \d+ samples of the data, got 5000"),
    ("margin-inf", lambda t: _solve(t, GOOD.replace('kind = "em"', 'kind = "likelihood"')
                                    + "[constraints]\nmargin = inf\n"), 3,
     r"\[constraints\] margin: expected a finite number >= 0, got inf"),
    # --- solve: the output folder
    ("solve-out-file", lambda t: _existing_file_out(t, "solve"), 3,
     r"output folder .*taken: expected a folder, got an existing file"),
    ("solve-out-empty", lambda t: _solve(t, GOOD)[:-1] + [""], 3,
     r"output folder: expected a folder path, got ''"),
    ("solve-out-proc", lambda t: _solve(t, GOOD)[:-1] + ["/proc/x"], 3,
     r"output folder /proc/x: cannot create it"),
    ("solve-out-not-empty", lambda t: _folder_out(t), 3,
     r"output folder .*mine: exists and is not empty; --force replaces a run folder"),
    ("solve-out-force-foreign", lambda t: _folder_out(t, "--force"), 3,
     r"output folder .*mine: not a seds-casadi run folder .*so --force does not replace it"),
    ("solve-out-deep-new", lambda t: _solve(t, GOOD.replace("n_components = 3", "n_components = 0"))[:-1]
     + [str(t / "a" / "b" / "run")], 3, r"n_components: expected an integer >= 1"),
    # --- verify: model files
    ("model-pickle", lambda t: _model(t, pickle.dumps(_good_model())), 3,
     r"m\.json: expected a model file in UTF-8 text, got byte 0x80 at offset 0"),
    ("model-latin1", lambda t: _model(t, json.dumps(_model_with(meta={"by": "\xe9"}),
                                                    ensure_ascii=False).encode("latin-1")), 3,
     r"m\.json: expected a model file in UTF-8 text, got byte 0xe9"),
    ("model-deep", lambda t: _model(t, "[" * 100_000 + "]" * 100_000), 3,
     r"m\.json: not valid JSON for a model \(nested too deeply\)"),
    ("model-deep-field", lambda t: _model(t, _model_with(priors=[[[[[0.5]]]], 0.5])), 3,
     r"field 'priors': expected a \(nested\) list of JSON numbers, got \[\[0\.5\]\]"),
    ("model-string-numbers", lambda t: _model(t, _model_with(priors=["0.5", "0.5"])), 3,
     r"field 'priors': expected a \(nested\) list of JSON numbers, got \"0\.5\""),
    ("model-bool-number", lambda t: _model(t, _model_with(attractor=[True, 0.0])), 3,
     r"field 'attractor': expected a \(nested\) list of JSON numbers, got true"),
    ("model-string-dim", lambda t: _model(t, _model_with(dim="2")), 3,
     r"field 'dim': expected an integer >= 1, got '2'"),
    ("model-ragged", lambda t: _model(t, _model_with(means=[[0.0, 0.0, 0.0, 0.0], [0.0]])), 3,
     r"field 'means': expected a \(nested\) list of numbers of one shape"),
    ("model-huge-int", lambda t: _model(t, '{"format": "seds-casadi/model@1", "dim": 1, "attractor": '
                                        '[1' + "0" * 400 + '], "priors": [1], "means": [[0, 0]], '
                                        '"covariances": [[[1, 0], [0, 1]]]}'), 3,
     r"field 'attractor': expected a \(nested\) list of numbers"),
    ("model-not-object", lambda t: _model(t, "[1, 2]"), 3, r"m\.json: expected a JSON object, got list"),
    # --- verify: data and output folder
    ("verify-data-empty-npz", lambda t: _verify_data(t, "d.npz", b""), 3,
     r"d\.npz: expected an \.npz archive \(numpy\.savez\), got an empty file"),
    ("verify-data-npy", lambda t: _verify_data(t, "d.npz", b"\x93NUMPY\x01\x00"), 3,
     r"d\.npz: expected an \.npz archive \(numpy\.savez\), got a single \.npy array"),
    ("verify-data-kind", lambda t: _verify_data(t, "d.h5", b"x"), 3,
     r"--data: expected a problem \.toml, lasa:SHAPE \(protocol P1\), \.npz or \.csv"),
    ("verify-out-file", lambda t: _existing_file_out(t, "verify"), 3,
     r"output folder .*taken: expected a folder, got an existing file"),
    ("verify-out-proc", lambda t: _model(t, _good_model())[:-1] + ["/proc/x"], 3,
     r"output folder /proc/x: cannot create it"),
    # --- usage
    ("margin-negative", lambda t: _model(t, _good_model()) + ["--margin", "-1"], 3,
     r"argument --margin: expected a finite number >= 0, got '-1' \(see seds-casadi verify --help\)"),
    ("unknown-option", lambda t: _model(t, _good_model()) + ["--fast"], 3,
     r"unrecognized arguments: --fast"),
    ("batch-scheduler-refused", lambda t: ["batch", *_solve(t, GOOD)[1:2], "--out", str(t / "out"),
                                           "--scheduler", "tcp://127.0.0.1:1"], 3,
     r"--scheduler tcp://127.0.0.1:1: cannot connect to a Dask scheduler"),
    ("batch-scheduler-malformed", lambda t: ["batch", *_solve(t, GOOD)[1:2], "--out", str(t / "out"),
                                             "--scheduler", "nonsense"], 3, r"missing port number"),
    ("batch-jobs-zero", lambda t: ["batch", "p.toml", "--out", str(t / "out"), "--jobs", "0"], 3,
     r"argument --jobs: expected an integer >= 1, got '0'"),
]


@pytest.mark.parametrize("build, code, pattern", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_bad_input_exits_with_one_line_and_writes_nothing(tmp_path, capsys, build, code, pattern):
    assert_refused(build(tmp_path), code, pattern, capsys, tmp_path)


@pytest.mark.parametrize("command", ["solve", "verify"])
def test_read_only_filesystem_is_bad_input(tmp_path, capsys, monkeypatch, command):
    # As root, a chmod'ed folder stays writable; an EROFS from mkdir is what a read-only mount gives.
    def read_only(self, *args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))

    argv = _solve(tmp_path, GOOD) if command == "solve" else _model(tmp_path, _good_model())
    monkeypatch.setattr(Path, "mkdir", read_only)
    assert main(argv) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"seds-casadi: error: output folder {tmp_path / 'out'}: cannot create it "
                   "(Read-only file system)"]
    assert not (tmp_path / "out").exists()
