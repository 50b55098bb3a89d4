"""The report's figures."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from seds_casadi.app.plotting import figure_counterexample, plot_streamlines, plot_vdot_sign
from seds_casadi.core.exceptions import InputError
from seds_casadi.model.zoo import counterexample, random_certified
from seds_casadi.simulate.rollout import rollout


def test_plot_helpers_return_axes_and_figures():
    fig = Figure()
    ax = fig.subplots()
    model = counterexample()
    plot_vdot_sign(ax, model, np.zeros(2), (-2, 2, -2, 2), n_grid=41)
    assert "sign of Vdot" in ax.get_title()
    ax2 = Figure().subplots()
    plot_streamlines(ax2, model, (-2, 2, -2, 2), n_grid=20)
    assert ax2.get_xlim() == (-2.0, 2.0)
    with pytest.raises(InputError, match="extent"):
        plot_streamlines(ax2, model, (2, -2, -2, 2))
    assert isinstance(figure_counterexample(model), Figure)


@pytest.mark.slow
def test_3d_overview_shows_3d_axes_and_projections():
    from mpl_toolkits.mplot3d import Axes3D

    from seds_casadi.app.plotting import figure_overview
    from seds_casadi.app.rollout_figure import figure_rollouts
    from seds_casadi.verification.verify import verify

    m = random_certified(2, 3, seed=2)
    report = verify(m, n_vdot_samples=2000, n_random_starts=6)
    fig = figure_overview(m, report)
    kinds = [isinstance(ax, Axes3D) for ax in fig.axes]
    assert kinds.count(True) == 1 and len(fig.axes) >= 7  # 3-D + 3 projections + 3 Vdot slices
    labels = {(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes if not isinstance(ax, Axes3D)}
    assert {(r"$\xi_1$", r"$\xi_2$"), (r"$\xi_1$", r"$\xi_3$"), (r"$\xi_2$", r"$\xi_3$")} <= labels
    res = rollout(m, [[3.0, 1.0, -2.0]], attractor=np.zeros(3), pushes=[(0.5, [1.0, 0.0, 0.0])])
    fig = figure_rollouts(m, res, attractor=np.zeros(3))
    assert [isinstance(ax, Axes3D) for ax in fig.axes].count(True) == 1
