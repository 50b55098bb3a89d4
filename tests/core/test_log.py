"""Progress lines go to stderr, results stay on stdout."""

from seds_casadi.core.log import progress, quiet


def test_progress_and_quiet(capsys):
    progress("fitting")
    assert quiet("nothing") is None
    out, err = capsys.readouterr()
    assert out == "" and err == "[seds-casadi] fitting\n"
