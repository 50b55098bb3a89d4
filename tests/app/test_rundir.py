"""Output paths: refused up front, staged, moved in whole."""

from pathlib import Path

from tests.app.test_cli import _first_error_line, _verify_ce


def test_force_replaces_a_run_folder_whole(tmp_path, capsys):
    assert _verify_ce(tmp_path) == 1
    (tmp_path / "v" / "stale.txt").write_text("from an older run")
    assert _verify_ce(tmp_path) == 3
    assert "exists and is not empty" in capsys.readouterr().err
    assert (tmp_path / "v" / "stale.txt").exists()
    assert _verify_ce(tmp_path, "--force") == 1
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == ["report.html", "report.md",
                                                                  "verify.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ce.json", "v"]  # no staging left


def test_crash_before_the_run_folder_is_logged_in_a_temporary_folder(tmp_path, capsys, monkeypatch):
    from seds_casadi.app import rundir

    def broken(*args, **kwargs):
        raise KeyError("a bug")

    monkeypatch.setattr(rundir, "check_out", broken)
    assert _verify_ce(tmp_path) == 4
    line = _first_error_line(capsys)
    log = Path(line.rsplit("traceback written to ", 1)[1])
    assert log.name == "error.log" and "KeyError: 'a bug'" in log.read_text()


def test_force_never_replaces_a_folder_that_holds_the_input(tmp_path, capsys):
    from seds_casadi.app.cli import main

    assert _verify_ce(tmp_path) == 1
    model = tmp_path / "v" / "ce.json"
    (tmp_path / "ce.json").replace(model)  # the model now sits in the run folder
    before = sorted(p.name for p in (tmp_path / "v").iterdir())
    assert main(["verify", str(model), "--out", str(tmp_path / "v"), "--force"]) == 3
    assert "holds the input" in _first_error_line(capsys)
    assert sorted(p.name for p in (tmp_path / "v").iterdir()) == before


def test_an_output_file_may_not_be_its_input(tmp_path):
    import pytest

    from seds_casadi.app.rundir import OutputFile, check_out
    from seds_casadi.core.exceptions import InputError

    source = tmp_path / "model.yaml"
    source.write_text("x")
    with pytest.raises(InputError, match="is an input of this command"):
        OutputFile(source, force=True, inputs=[source])
    with pytest.raises(InputError, match="holds the input"):
        check_out(tmp_path, force=True, inputs=[source])
    assert check_out(tmp_path / "elsewhere", inputs=[source]) == tmp_path / "elsewhere"
