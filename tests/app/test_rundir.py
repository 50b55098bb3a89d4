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
