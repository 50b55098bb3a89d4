"""The examples and README's Python snippet run as documented (slow: each fits LASA models)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_example(script: str, *args) -> dict:
    """Run ``examples/<script>``; returns its ``label: text`` output lines as a dict."""
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), *map(str, args)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return dict(line.split(": ", 1) for line in proc.stdout.splitlines() if ": " in line)


@pytest.mark.slow
def test_fig5_example_refuses_the_counterexample(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "fig5_counterexample.py"),
                           str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "fig5_counterexample.png").stat().st_size > 10_000
    assert "not certified" in proc.stdout


@pytest.mark.slow
def test_gmr_vs_seds_example(tmp_path):
    lines = run_example("lasa_gmr_vs_seds.py", "Sine", tmp_path)
    assert lines["SEDS-Likelihood"].startswith("certified globally asymptotically stable")
    assert lines["GMR (EM only)"].startswith("not certified")
    assert (tmp_path / "Sine_gmr_vs_seds.png").is_file()


@pytest.mark.slow
def test_readme_python_snippet_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    code = re.search(r"## Five lines of Python\s+```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "angle.json").is_file()


@pytest.mark.slow
def test_learned_metric_example(tmp_path):
    lines = run_example("learned_metric.py", "Angle", tmp_path)
    assert lines["identity"].startswith("certified globally asymptotically stable (Theorem 1)")
    assert lines["learned"].startswith("certified globally asymptotically stable (Theorem 1 with")
    e = {k: float(re.search(r"eq\. 23 = ([0-9.]+)", v).group(1)) for k, v in lines.items()
         if k in ("identity", "learned")}
    assert e["learned"] < e["identity"]
    assert (tmp_path / "Angle_learned_metric.png").stat().st_size > 10_000


@pytest.mark.slow
def test_fig3_gmr_gpr_seds_example(tmp_path):
    lines = run_example("fig3_gmr_gpr_seds.py", "Angle", tmp_path)
    assert lines["SEDS-Likelihood"].startswith("certified globally asymptotically stable (Theorem 1)")
    assert lines["GMR (EM only)"].startswith("not certified: Theorem 1 fails")
    assert lines["GPR"].startswith("not certified (a plain vector field has no Theorem 1 certificate)")
    assert (tmp_path / "fig3_Angle_gmr_gpr_seds.png").stat().st_size > 10_000


@pytest.mark.slow
def test_fig6_likelihood_vs_mse_example(tmp_path):
    lines = run_example("fig6_likelihood_vs_mse.py", "--k", "3", "--out", tmp_path, "Sine")
    for label in ("Sine SEDS-Likelihood", "Sine SEDS-MSE"):
        assert lines[label].startswith("certified globally asymptotically stable (Theorem 1)")
    assert (tmp_path / "fig6_likelihood_vs_mse.png").stat().st_size > 10_000


@pytest.mark.slow
def test_fig15_multi_models_example(tmp_path):
    lines = run_example("fig15_multi_models.py", "--out", tmp_path, "Multi_Models_2")
    assert lines["Multi_Models_2"].startswith("certified globally asymptotically stable (Theorem 1)")
    assert "2 routes" in lines["Multi_Models_2"]
    assert "demo starts reaching the target 7/7" in lines["Multi_Models_2"]
    assert (tmp_path / "fig15_multi_models.png").stat().st_size > 10_000
