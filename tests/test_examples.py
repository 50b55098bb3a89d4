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


OLD_DEMOS_SLACK = 0.05
"""Retraining on old + new demos at the same K may trade accuracy on the old demos for the new
ones: eq. 23 on the old demos may rise by at most this (absolute; measured 0.036 on CShape)."""


@pytest.mark.slow
def test_fig7b_moving_target_example(tmp_path):
    lines = run_example("fig7b_moving_target.py", "Angle", tmp_path)
    for name in ("fixed target", "target displaced at t = 1.5 s", "moving target, no feed-forward",
                 "moving target, feed-forward"):
        assert lines[name].startswith("converged True")
    lag = {k: float(re.search(r"at t = 3.9 s ([0-9.e+-]+)", lines[k]).group(1))
           for k in ("moving target, no feed-forward", "moving target, feed-forward")}
    assert lag["moving target, feed-forward"] < lag["moving target, no feed-forward"]
    assert (tmp_path / "Angle_moving_target.png").stat().st_size > 10_000


@pytest.mark.slow
def test_fig8_retraining_example(tmp_path):
    lines = run_example("fig8_retraining.py", "CShape", tmp_path)
    before = [float(v) for _, v in re.findall(r"(old|new) demos = ([0-9.]+)",
                                              lines["previous (4 demos)"])]
    after = [float(v) for _, v in re.findall(r"(old|new) demos = ([0-9.]+)",
                                             lines["retrained (warm start, 7 demos)"])]
    assert lines["retrained (warm start, 7 demos)"].startswith("certified")
    assert after[1] < before[1]  # the new demos are fitted better after retraining
    assert after[0] <= before[0] + OLD_DEMOS_SLACK  # the old ones worsen by at most this
    assert (tmp_path / "CShape_retraining.png").stat().st_size > 10_000


@pytest.mark.slow
def test_push_recovery_example(tmp_path):
    lines = run_example("push_recovery.py", tmp_path)
    assert lines["model"].startswith("certified")
    assert lines["converged after the pushes"] == "4 of 4"
    assert (tmp_path / "push_recovery_3d.png").stat().st_size > 10_000


LOOP_DTW_BOUND = 0.01  # m per point: the second-order rollouts measured 1.5 mm, first order 30 mm


@pytest.mark.slow
def test_fig14_second_order_loop_example(tmp_path):
    """Synthetic Fig. 14: the second-order model reproduces the loop, a first-order one cannot."""
    lines = run_example("fig14_second_order_loop.py", tmp_path)

    def dtw(label):
        return float(re.search(r"DTW per point = ([0-9.]+) m", lines[label]).group(1))

    second, first = lines["second order"], lines["first order"]
    assert second.startswith("certified globally asymptotically stable") and "n_dims = 4" in second
    assert "loops = 5/5" in second and dtw("second order") < LOOP_DTW_BOUND
    assert first.startswith("certified") and "n_dims = 2" in first
    assert "loops = 0/5" in first and dtw("first order") > LOOP_DTW_BOUND


    assert (tmp_path / "fig14_second_order_loop.png").stat().st_size > 10_000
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


@pytest.mark.slow
def test_obstacles_lasa_example(tmp_path):
    lines = run_example("obstacles_lasa.py", "Angle", tmp_path)
    for name in ("one obstacle", "two obstacles", "moving obstacle"):
        assert lines[name].startswith("reached the target 7/7"), lines[name]
        gamma = float(re.search(r"smallest Gamma ([0-9.e+-]+)", lines[name]).group(1))
        assert gamma > 1.0  # no rollout entered an obstacle
    assert (tmp_path / "Angle_obstacles.png").stat().st_size > 10_000


@pytest.mark.slow
def test_obstacles_3d_example(tmp_path):
    lines = run_example("obstacles_3d.py", tmp_path)
    assert float(re.search(r"smallest Gamma ([0-9.e+-]+)", lines["without modulation"]).group(1)) < 1
    after = lines["with modulation"]
    assert after.startswith("reached the target 4/4")
    assert float(re.search(r"smallest Gamma ([0-9.e+-]+)", after).group(1)) > 1
    assert (tmp_path / "obstacles_3d.png").stat().st_size > 10_000
