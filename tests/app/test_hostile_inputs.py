"""Hostile inputs: nothing of the user's is overwritten, no crash, no hang, and every
refusal is one line that names its place.

One row per case, run through the command line in-process (:func:`tests.app.refusals.assert_refused`):
exit 3, one line in the one style, nothing left behind.  Groups: output paths for every command,
bounded reading, degenerate data, names and numbers, messages.  ``docs/robustness.md`` is the
table of these classes.
"""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from seds_casadi.app.cli import main
from seds_casadi.model.zoo import random_certified
from tests.app.refusals import assert_refused, style_problems
from tests.io.test_problem_file import GOOD

NPZ_PROBLEM = """[data]
source = "npz"
path = "d.npz"
[model]
n_components = 2
[objective]
kind = "likelihood"
"""
LIKELIHOOD = GOOD.replace('kind = "em"', 'kind = "likelihood"')
COMMANDS = ("solve", "verify", "simulate", "batch", "export", "repair")


# ------------------------------------------------------------------------ builders
def _model(tmp: Path, name: str = "m.json") -> Path:
    random_certified(2, 2).save(tmp / name)
    return tmp / name


def _argv(tmp: Path, command: str, out) -> list:
    """A valid call of ``command`` whose only fault may be its ``--out``."""
    (tmp / "p.toml").write_text(GOOD)
    model = _model(tmp)
    head = {"solve": ["solve", str(tmp / "p.toml")], "batch": ["batch", str(tmp / "p.toml")],
            "verify": ["verify", str(model)], "repair": ["repair", str(model)],
            "export": ["export", str(model), "--format", "yaml"],
            "simulate": ["simulate", str(model), "--start", "1", "1"]}[command]
    return [*head, "--out", str(out)]


def _out_file(tmp, command):
    (tmp / "taken").write_text("a file of the user's")
    return _argv(tmp, command, tmp / "taken")


def _out_foreign(tmp, command, *extra):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "notes.txt").write_text("keep me")
    return _argv(tmp, command, tmp / "mine") + list(extra)


def _out_holds_input(tmp, command):
    argv = _argv(tmp, command, tmp)
    return argv + ["--force"]


def _out_control(tmp, command):
    return _argv(tmp, command, str(tmp / "bad\nname"))


def _out_proc(tmp, command):
    return _argv(tmp, command, "/proc/seds-casadi-out")


def _import(tmp: Path, out, *extra) -> list:
    from seds_casadi.io.interchange import write_yaml

    write_yaml(random_certified(2, 2), tmp / "m.yaml")
    return ["import", str(tmp / "m.yaml"), "--out", str(out), *extra]


def _library_text(tmp: Path, *extra) -> list:
    from seds_casadi.io.interchange import write_text

    write_text(random_certified(2, 2), tmp / "m.txt")
    return ["import", str(tmp / "m.txt"), "--out", str(tmp / "o.json"), *extra]


def _import_into_foreign_file(tmp, *extra):
    (tmp / "notes.json").write_text('{"mine": 1}')
    return _import(tmp, tmp / "notes.json", *extra)


def _problem(tmp: Path, text: str, *extra) -> list:
    (tmp / "p.toml").write_text(text)
    return ["solve", str(tmp / "p.toml"), "--out", str(tmp / "out"), *extra]


def _yaml(tmp: Path, text: str) -> list:
    (tmp / "m.yaml").write_text(text)
    return ["import", str(tmp / "m.yaml"), "--out", str(tmp / "o.json")]


def _yaml_model_text() -> str:
    import tempfile

    from seds_casadi.io.interchange import write_yaml
    with tempfile.TemporaryDirectory() as folder:
        return write_yaml(random_certified(1, 1), Path(folder) / "m.yaml").read_text()


def _billion_laughs(field: str) -> str:
    """About 1 KB whose aliases expand to 10^9 numbers."""
    lines = ["l0: &l0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]" for i in range(1, 9)]
    anchors = "_anchors:\n" + "".join(f"  {line}\n" for line in lines)
    text = _yaml_model_text()
    if field == "meta":
        return text.replace("meta: {}", "meta: {bomb: *l8}").replace("meta:", anchors + "meta:", 1)
    return anchors + re.sub(r"means: .*", "means: *l8", text)


def _npz(tmp: Path, problem: str = NPZ_PROBLEM, **arrays) -> list:
    np.savez(tmp / "d.npz", **arrays)
    return _problem(tmp, problem)


def _line(n=30, scale=1.0):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return scale * np.hstack([1.0 - t, (1.0 - t) ** 2])


def _csv(tmp: Path, text: str) -> list:
    (tmp / "d.csv").write_text(text)
    return _problem(tmp, NPZ_PROBLEM.replace('"npz"', '"csv"').replace("d.npz", "d.csv"))


def _model3(tmp: Path) -> Path:
    random_certified(2, 3).save(tmp / "m3.json")
    return tmp / "m3.json"


def _simulate(tmp: Path, *args) -> list:
    return ["simulate", str(_model(tmp)), *args, "--out", str(tmp / "out")]


def _export_name(tmp: Path, name: str) -> list:
    return ["export", str(_model(tmp)), "--format", "c", "--name", name, "--out", str(tmp / "out")]


def _dev_zero_link(tmp: Path, name: str) -> Path:
    os.symlink("/dev/zero", tmp / name)
    return tmp / name


def _demo_data(tmp: Path, name: str, content: bytes) -> list:
    (tmp / name).write_bytes(content)
    return ["verify", str(_model(tmp)), "--data", str(tmp / name), "--out", str(tmp / "out")]


OUT_ROWS = []
for _cmd in COMMANDS:
    OUT_ROWS += [
        (f"{_cmd}-out-existing-file", lambda t, c=_cmd: _out_file(t, c),
         r"output folder .*taken: expected a folder, got an existing file"),
        (f"{_cmd}-out-foreign-folder", lambda t, c=_cmd: _out_foreign(t, c),
         r"output folder .*mine: exists and is not empty"),
        (f"{_cmd}-out-foreign-force", lambda t, c=_cmd: _out_foreign(t, c, "--force"),
         r"output folder .*mine: not a seds-casadi run folder .*--force does not replace it"),
        (f"{_cmd}-out-holds-input", lambda t, c=_cmd: _out_holds_input(t, c),
         r"output .*: holds the input .*write the output elsewhere"),
        (f"{_cmd}-out-control-char", lambda t, c=_cmd: _out_control(t, c),
         r"output folder '.*bad\\nname': expected a path without control characters, got a "
         r"control character '\\n'"),
        (f"{_cmd}-out-unwritable", lambda t, c=_cmd: _out_proc(t, c),
         r"output folder /proc/seds-casadi-out: cannot create it"),
    ]
OUT_ROWS += [
    ("import-out-existing-folder", lambda t: (os.mkdir(t / "dir"), _import(t, t / "dir"))[1],
     r"output file .*dir: expected a file, got an existing folder"),
    ("import-out-foreign-file", lambda t: _import_into_foreign_file(t),
     r"output file .*notes\.json: exists; --force replaces a model file"),
    ("import-out-foreign-file-force", lambda t: _import_into_foreign_file(t, "--force"),
     r"output file .*notes\.json: not a seds-casadi model file, so --force does not replace it"),
    ("import-out-is-input", lambda t: _import(t, t / "m.yaml", "--force"),
     r"output .*m\.yaml: is an input of this command, which writing it would replace"),
    ("import-out-unwritable", lambda t: _import(t, "/proc/seds-casadi.json"),
     r"output file /proc/seds-casadi\.json: cannot write there"),
    ("import-out-under-unwritable", lambda t: _import(t, "/proc/none/m.json"),
     r"output file /proc/none/m\.json: cannot create its folder"),
    ("import-out-control-char", lambda t: _import(t, str(t / "a\x00.json")),
     r"output file '.*a\\x00\.json': expected a path without control characters"),
]

READ_ROWS = [
    ("toml-key-50000-parts", lambda t: _problem(t, GOOD + "x" + ".x" * 50_000
                                                + " = 1\n"),
     r"p\.toml: line \d+: expected a key of at most 8 dotted parts, got more"),
    ("toml-inline-deep-key", lambda t: _problem(t, GOOD + "[objective.x]\ny = {" + "a." * 40 + "b = 1}\n"),
     r"p\.toml: line \d+: expected a key of at most 8 dotted parts"),
    ("toml-key-300-chars", lambda t: _problem(t, GOOD.replace("[model]", "[model]\n" + "k" * 300 + " = 1")),
     r"p\.toml: line \d+: expected a key of at most 200 characters, got 300"),
    ("toml-over-size-limit", lambda t: _problem(t, GOOD + "#" * (1 << 20) + "\n"),
     r"p\.toml: expected a problem file of at most 1 MiB, got 1 MiB"),
    ("data-path-nul", lambda t: _problem(t, NPZ_PROBLEM.replace('"d.npz"', '"a\\u0000b.npz"')),
     r"p\.toml: \[data\] path 'a\\x00b\.npz': expected a path without control characters"),
    ("data-path-newline", lambda t: _problem(t, NPZ_PROBLEM.replace('"d.npz"', '"a\\nb.npz"')),
     r"\[data\] path 'a\\nb\.npz': expected a path without control characters"),
    ("init-path-tab", lambda t: _problem(t, LIKELIHOOD.replace("n_components = 3", 'init = "a\\tb.json"')),
     r"\[model\] init 'a\\tb\.json': expected a path without control characters"),
    ("data-path-dev-zero", lambda t: _problem(t, NPZ_PROBLEM.replace('"npz"', '"csv"').replace(
        '"d.npz"', '"/dev/zero"')), r"/dev/zero: expected a csv file \(a regular file\), got a "
     r"character device"),
    ("data-path-folder", lambda t: _problem(t, NPZ_PROBLEM.replace('"d.npz"', '"."')),
     r"expected an npz file \(a regular file\), got a folder"),
    ("verify-data-dev-zero", lambda t: ["verify", str(_model(t)), "--data",
                                        str(_dev_zero_link(t, "z.csv")), "--out", str(t / "out")],
     r"z\.csv: expected a csv file \(a regular file\), got a character device"),
    ("verify-model-dev-zero", lambda t: ["verify", str(_dev_zero_link(t, "m.json")), "--out",
                                         str(t / "out")],
     r"m\.json: expected a model file \(a regular file\), got a character device"),
    ("verify-model-fifo", lambda t: (os.mkfifo(t / "m.json"), ["verify", str(t / "m.json"), "--out",
                                                               str(t / "out")])[1],
     r"m\.json: expected a model file \(a regular file\), got a named pipe"),
    ("verify-model-path-control", lambda t: ["verify", str(t / "m\x1b.json"), "--out", str(t / "o")],
     r"model file '.*m\\x1b\.json': expected a path without control characters"),
    ("import-mat-dev-zero", lambda t: ["import", str(_dev_zero_link(t, "m.mat")), "--out",
                                       str(t / "o.json")],
     r"m\.mat: expected a \.mat model \(a regular file\), got a character device"),
    ("import-text-dev-zero", lambda t: ["import", str(_dev_zero_link(t, "m.txt")), "--out",
                                        str(t / "o.json")],
     r"m\.txt: expected a text model \(a regular file\), got a character device"),
    ("simulate-target-path-dev-zero", lambda t: _simulate(t, "--start", "1", "1", "--target-path",
                                                          str(_dev_zero_link(t, "tp.csv"))),
     r"tp\.csv: expected a target path CSV \(a regular file\), got a character device"),
    ("obstacles-key-50000-parts", lambda t: (Path(t / "ob.toml").write_text("[[obstacle]]\nx" + ".x" * 50_000
                                                                         + " = 1\n"),
                                             _simulate(t, "--start", "1", "1", "--obstacles",
                                                       str(t / "ob.toml")))[1],
     r"ob\.toml: line 2: expected a key of at most 8 dotted parts, got more"),
    ("obstacles-dev-zero", lambda t: _simulate(t, "--start", "1", "1", "--obstacles",
                                               str(_dev_zero_link(t, "ob.toml"))),
     r"ob\.toml: expected an obstacle file \(a regular file\), got a character device"),
    ("yaml-alias-bomb-means", lambda t: _yaml(t, _billion_laughs("means")),
     r"m\.yaml: line \d+: expected plain YAML values, got the alias \*l\d"),
    ("yaml-alias-bomb-meta", lambda t: _yaml(t, _billion_laughs("meta")),
     r"m\.yaml: line \d+: expected plain YAML values, got the alias \*l\d"),
    ("yaml-merge-key", lambda t: _yaml(t, "a: &a {x: 1}\nb:\n  <<: *a\n"),
     r"m\.yaml: line 3: expected plain YAML values, got the alias \*a"),
    ("yaml-deep", lambda t: _yaml(t, "a: " + "[" * 5000 + "]" * 5000 + "\n"),
     r"m\.yaml: expected a YAML model, got values nested too deeply"),
    ("yaml-python-tag", lambda t: _yaml(t, "a: !!python/object/apply:os.system ['true']\n"),
     r"m\.yaml: expected YAML, got a syntax error \(could not determine a constructor"),
]

DEGENERATE_ROWS = [
    ("zero-velocities", lambda t: _npz(t, pos_0=_line(), vel_0=np.zeros((30, 2)),
                                       pos_1=_line() * 0.9, vel_1=np.zeros((30, 2))),
     r"p\.toml: \[data\] path 'd\.npz': velocities: expected velocities that are not all zero, "
     r"got all zero"),
    ("constant-positions", lambda t: _npz(t, pos_0=np.ones((30, 2)), pos_1=np.ones((30, 2))),
     r"\[data\] path 'd\.npz': velocities: expected velocities that are not all zero"),
    ("constant-velocities", lambda t: _npz(t, pos_0=_line(), vel_0=np.tile([1.0, 2.0], (30, 1)),
                                           pos_1=_line() * 0.9, vel_1=np.tile([1.0, 2.0], (30, 1))),
     r"velocities: expected velocities that vary .*got \[1\. 2\.\] at every sample"),
    ("positions-1e300", lambda t: _npz(t, pos_0=_line(scale=1e300), pos_1=_line(scale=0.9e300)),
     r"positions: expected values whose squares are finite doubles .*got values up to 1e\+300; "
     r"rescale the data"),
    ("velocities-1e200", lambda t: _npz(t, pos_0=_line(), vel_0=_line(scale=1e200), pos_1=_line()),
     r"velocities: expected values whose squares are finite doubles"),
    ("fewer-distinct-than-k", lambda t: _npz(t, NPZ_PROBLEM.replace("n_components = 2", "n_components = 5"),
                                             pos_0=np.tile(_line(3), (4, 1)),
                                             vel_0=np.tile(-_line(3), (4, 1)), t_0=np.arange(12.0)),
     r"\[data\] path 'd\.npz': samples: expected at least K = 5 distinct samples for 5 components, "
     r"got 3; use a smaller K or more data"),
    ("duplicate-time-stamps", lambda t: _csv(t, "demo,t,x1,x2\n" + "".join(
        f"0,{min(i, 5) if i != 6 else 5},{1 - i / 9},{(1 - i / 9) ** 2}\n" for i in range(10))),
     r"d\.csv: demo 0: expected strictly increasing times in a demo, got t\[5\] = 5 and t\[6\] = 5 "
     r"\(a repeated time stamp\)"),
]

NAME_ROWS = [
    ("export-name-int", lambda t: _export_name(t, "int"), r"--name: expected a C identifier .*got 'int' "
     r"\(a C keyword\)"),
    ("export-name-class", lambda t: _export_name(t, "class"), r"got 'class' \(a C\+\+ keyword"),
    ("export-name-exp", lambda t: _export_name(t, "exp"), r"got 'exp' \(a name of the C standard library\)"),
    ("export-name-casadi", lambda t: _export_name(t, "casadi_f0"), r"got 'casadi_f0' \(CasADi's own prefix"),
    ("export-name-digit", lambda t: _export_name(t, "9lives"), r"--name: expected a C identifier .*'9lives'"),
    ("export-name-underscore", lambda t: _export_name(t, "_Bool"), r"--name: .*got '_Bool'"),
    ("simulate-start-1e300", lambda t: _simulate(t, "--start", "1e300", "1e300"),
     r"--start #1: expected a start whose squared norm is a finite double, got \[1\.e\+300 1\.e\+300\]"),
    ("simulate-start-inf", lambda t: _simulate(t, "--start", "-inf", "0"),
     r"--start #1: expected 2 finite numbers like the model's dimension"),
    ("simulate-start-1e1-wrong-dim", lambda t: _simulate(t, "--start", "-1e1"),
     r"--start #1: expected 2 finite numbers like the model's dimension, got \[-10\.0\]"),
    ("simulate-time-negative-exponent", lambda t: _simulate(t, "--start", "1", "1", "--time", "-1e1"),
     r"argument --time: expected a finite number > 0, got '-1e1'"),
    ("verify-margin-negative-exponent", lambda t: ["verify", str(_model(t)), "--margin", "-2.5E-3",
                                                   "--out", str(t / "out")],
     r"argument --margin: expected a finite number >= 0, got '-2\.5E-3'"),
    ("import-yaml-target", lambda t: _import(t, t / "o.json", "--target", "-1e1", "2"),
     r"m\.yaml: --target: expected no --target for a YAML model"),
    ("import-target-wrong-dim", lambda t: _library_text(t, "--target", "-1e1"),
     r"m\.txt: --target: expected 2 finite numbers for a model with d = 2, got \[-10\.0\]"),
    ("ipopt-max-iter-negative", lambda t: _problem(t, LIKELIHOOD + "[solver.ipopt]\nmax_iter = -5\n"),
     r"p\.toml: \[solver\.ipopt\] max_iter: expected an integer >= 0 \(Ipopt's default 3000\), got -5"),
    ("ipopt-unknown-option", lambda t: _problem(t, LIKELIHOOD + "[solver.ipopt]\nmax_itr = 5\n"),
     r"\[solver\.ipopt\] max_itr: expected an Ipopt option \(did you mean 'max_iter'\?\), got an "
     r"unknown key"),
    ("ipopt-wrong-type", lambda t: _problem(t, LIKELIHOOD + '[solver.ipopt]\nmax_iter = "many"\n'),
     r"\[solver\.ipopt\] max_iter: expected an integer, got 'many'"),
    ("ipopt-bad-setting", lambda t: _problem(t, LIKELIHOOD + '[solver.ipopt]\nmu_strategy = "fast"\n'),
     r"\[solver\.ipopt\] mu_strategy: expected one of 'monotone', 'adaptive', got 'fast'"),
    ("ipopt-range", lambda t: _problem(t, LIKELIHOOD + "[solver.ipopt]\nprint_level = 99\n"),
     r"\[solver\.ipopt\] print_level: expected an integer with 0 <= print_level <= 12"),
    ("ipopt-number-type", lambda t: _problem(t, LIKELIHOOD + '[solver.ipopt]\ntol = "1e-3"\n'),
     r"\[solver\.ipopt\] tol: expected a number, got '1e-3'"),
    ("sqp-unknown-option", lambda t: _problem(t, LIKELIHOOD + '[solver]\nname = "sqp"\n[solver.sqp]\n'
                                              "max_itr = 3\n"),
     r"\[solver\.sqp\] max_itr: expected an option of sqpmethod \(did you mean 'max_iter'\?\)"),
    ("sqp-wrong-type", lambda t: _problem(t, LIKELIHOOD + '[solver]\nname = "sqp"\n[solver.sqp]\n'
                                          'tol_pr = "small"\n'),
     r"\[solver\.sqp\] tol_pr: expected a number, got 'small'"),
]

MESSAGE_ROWS = [
    ("lyapunov-shape", lambda t: _problem(t, LIKELIHOOD + "[constraints]\nlyapunov = [[1, 0, 0], [0, 1, 0], "
                                          "[0, 0, 1]]\n"),
     r"p\.toml: \[constraints\] lyapunov: expected a 2 x 2 matrix like the data's 2 dimensions, "
     r"got \(3, 3\)"),
    ("lyapunov-ragged", lambda t: _problem(t, LIKELIHOOD + "[constraints]\nlyapunov = [[1, 0], [0]]\n"),
     r"\[constraints\] lyapunov: expected"),
    ("subsample-5000", lambda t: _problem(t, GOOD.replace("subsample = 10", "subsample = 5000")),
     r"p\.toml: \[data\]: demo 0 of 'Sine': subsample = 5000: expected a step that keeps at least 2 "
     r"of its 1000 samples, got 1 kept"),
    ("trim-speed-1e9", lambda t: _problem(t, GOOD.replace("trim_speed = 1.0", "trim_speed = 1e9")),
     r"demo 0 of 'Sine': trim_speed = 1e\+09: expected at least 2 samples at least this fast, got 0 "
     r"\(the fastest moves at"),
    ("repair-max-change-negative", lambda t: ["repair", str(_model(t)), "--max-change", "-1e-1",
                                              "--out", str(t / "out")],
     r"argument --max-change: expected a finite number >= 0, got '-1e-1'"),
    ("npz-object-once", lambda t: _npz(t, pos_0=np.array([1, "a", None], dtype=object)),
     r"p\.toml: \[data\]: .*d\.npz: array 'pos_0': expected numbers, got Python objects"),
    ("npz-short-demo", lambda t: _npz(t, pos_0=np.zeros((1, 2))),
     r"d\.npz: demo 0: expected a demo with at least 2 samples, got 1"),
    ("verify-data-dims", lambda t: ["verify", str(_model(t)), "--data", "lasa:Angle", "--margin", "1e1",
                                    "--out", str(t / "out"), "--lyapunov", "nope"],
     r"argument --lyapunov: invalid choice: 'nope'"),
]

COMMAND_ROWS = [  # the other refusals of each command's arguments
    ("simulate-no-start", lambda t: _simulate(t), r"expected at least one start: --start X1 \.\. Xd"),
    ("simulate-push-malformed", lambda t: _simulate(t, "--start", "1", "1", "--push", "soon"),
     r"--push: expected T:DX,DY,\.\.\. \(a time, a colon, 2 comma-separated numbers\), got 'soon'"),
    ("simulate-push-dims", lambda t: _simulate(t, "--start", "1", "1", "--push", "1:1"),
     r"--push '1:1': expected a time >= 0 and 2 finite numbers"),
    ("simulate-target-path-header", lambda t: (Path(t / "tp.csv").write_text("t,y1,y2\n0,1,1\n"),
                                               _simulate(t, "--start", "1", "1", "--target-path",
                                                         str(t / "tp.csv")))[1],
     r"tp\.csv: expected the header t,x1,x2"),
    ("simulate-max-speed-zero", lambda t: _simulate(t, "--start", "1", "1", "--max-speed", "0"),
     r"argument --max-speed: expected a finite number > 0, got '0'"),
    ("simulate-method", lambda t: _simulate(t, "--start", "1", "1", "--method", "rk4"),
     r"argument --method: invalid choice: 'rk4'"),
    ("simulate-data-dims", lambda t: ["simulate", str(_model3(t)), "--data", "lasa:Angle", "--out",
                                      str(t / "out")],
     r"--data: expected demos with 3 dimensions like the model, got 2"),
    ("verify-data-lasa-unknown", lambda t: ["verify", str(_model(t)), "--data", "lasa:Angel", "--out",
                                            str(t / "out")],
     r"--data lasa:Angel: expected a LASA shape, got 'Angel' \(did you mean 'Angle'\?\)"),
    ("verify-control-period-zero", lambda t: ["verify", str(_model(t)), "--control-period", "0",
                                              "--out", str(t / "out")],
     r"argument --control-period: expected a finite number > 0, got '0'"),
    ("verify-model-missing", lambda t: ["verify", str(t / "none.json"), "--out", str(t / "out")],
     r"none\.json: cannot read model file \(No such file or directory\)"),
    ("repair-data-dims", lambda t: ["repair", str(_model3(t)), "--data", "lasa:Angle", "--out",
                                    str(t / "out")],
     r"--data: expected demos with 3 dimensions like the model, got 2"),
    ("export-format", lambda t: ["export", str(_model(t)), "--format", "onnx", "--out", str(t / "o")],
     r"argument --format: invalid choice: 'onnx'"),
    ("import-suffix", lambda t: (Path(t / "m.h5").write_text("x"),
                                 ["import", str(t / "m.h5"), "--out", str(t / "o.json")])[1],
     r"m\.h5: expected a \.mat, \.txt, \.yaml or \.yml file, got suffix '\.h5'"),
    ("import-missing", lambda t: ["import", str(t / "none.mat"), "--out", str(t / "o.json")],
     r"none\.mat: cannot read \.mat model \(No such file or directory\)"),
    ("import-text-garbage", lambda t: (Path(t / "m.txt").write_text("4 1 x y"),
                                       ["import", str(t / "m.txt"), "--out", str(t / "o.json")])[1],
     r"m\.txt: expected \d+ numbers for 2d = 4, K = 1"),
    ("solve-no-out", lambda t: ["solve", str(t / "p.toml")], r"the following arguments are required: --out"),
    ("no-command", lambda t: [], r"the following arguments are required: command"),
]

ROWS = OUT_ROWS + READ_ROWS + DEGENERATE_ROWS + NAME_ROWS + MESSAGE_ROWS + COMMAND_ROWS


@pytest.mark.parametrize("build, pattern", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_hostile_input_is_refused_in_one_line_and_leaves_nothing(tmp_path, capsys, build, pattern):
    assert_refused(build(tmp_path), 3, pattern, capsys, tmp_path)


def test_repair_out_dot_in_the_model_folder_never_overwrites_it(tmp_path, capsys, monkeypatch):
    """The worst case of the issue: ``repair --out .`` next to ``model.json``."""
    random_certified(2, 2).save(tmp_path / "model.json")
    monkeypatch.chdir(tmp_path)
    for extra in ([], ["--force"]):
        line = assert_refused(["repair", "model.json", "--out", ".", *extra], 3,
                              r"output \.: holds the input model\.json, which replacing it would delete",
                              capsys, tmp_path)
        assert "model.json" in line


def test_solve_out_dot_beside_its_inputs_is_refused(tmp_path, capsys, monkeypatch):
    (tmp_path / "p.toml").write_text(GOOD)
    monkeypatch.chdir(tmp_path)
    assert_refused(["solve", "p.toml", "--out", ".", "--force"], 3, r"output \.: holds the input p\.toml",
                   capsys, tmp_path)


def test_force_never_replaces_a_run_folder_that_holds_the_problem_data(tmp_path, capsys):
    """The data file a problem names is an input too, though only the problem file names it."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "solve.json").write_text("{}")  # a run folder of the tool: --force may replace it ...
    np.savez(run / "d.npz", pos_0=_line(), pos_1=_line() * 0.9)  # ... but it holds the data
    (tmp_path / "p.toml").write_text(NPZ_PROBLEM.replace('"d.npz"', '"run/d.npz"'))
    assert_refused(["solve", str(tmp_path / "p.toml"), "--out", str(run), "--force"], 3,
                   r"output .*run: holds the input .*d\.npz, which replacing it would delete",
                   capsys, tmp_path)


def test_negative_numbers_in_exponent_form_are_numbers(tmp_path, capsys):
    """``-1e1`` is a number wherever one is due (argparse alone reads it as an option)."""
    out = tmp_path / "out"
    assert main(["simulate", str(_model(tmp_path)), "--start", "-1e1", "5", "--start", "-.5E1", "-2",
                 "--out", str(out), "--quiet"]) == 0
    starts = [r["start"] for r in json.loads((out / "simulate.json").read_text())["rollouts"]]
    assert starts == [[-10.0, 5.0], [-5.0, -2.0]]


def test_a_c_keyword_file_name_gets_a_valid_default_name(tmp_path, capsys):
    import shutil
    import subprocess

    random_certified(1, 2).save(tmp_path / "int.json")
    assert main(["export", str(tmp_path / "int.json"), "--format", "c", "--out", str(tmp_path / "c"),
                 "--quiet"]) == 0
    written = sorted(p.name for p in (tmp_path / "c").iterdir())
    assert {"export.json", "m_int.c", "m_int.h"} <= set(written)
    assert all(name.startswith(("m_int", "export")) for name in written)
    if shutil.which("cc"):
        for source in (tmp_path / "c").glob("*.c"):
            done = subprocess.run(["cc", "-c", "-o", str(tmp_path / "m.o"), str(source)],
                                  capture_output=True, text=True)
            assert done.returncode == 0, done.stderr


def test_the_style_check_finds_what_the_issue_found():
    """The refusals the issue quoted fail the style check; their new form passes."""
    old = ["seds-casadi: error: Expected lyapunov with shape (2, 2), got (3, 3)",
           "seds-casadi: error: .../casadi/interfaces/ipopt/ipopt_interface.cpp:320: No such IPOPT "
           "option: not_an_option",
           "seds-casadi: error: /a/p.toml: [data]: /a/b/d.npz: demo 0: /a/b/d.npz: array 'pos_0': x"]
    assert all(style_problems(line) for line in old)
    assert style_problems("seds-casadi: error: /a/p.toml: [constraints] lyapunov: expected a 2 x 2 "
                          "matrix like the data's 2 dimensions, got (3, 3)") == []


def test_every_command_is_in_the_output_table():
    commands = {row[0].split("-out-")[0] for row in OUT_ROWS}
    assert commands == {*COMMANDS, "import"}
