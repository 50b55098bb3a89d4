"""The figure of a simulated run: streamlines, rollouts, pushes and the distance panel."""

import numpy as np

from seds_casadi.app.rollout_figure import figure_rollouts
from seds_casadi.model.zoo import random_certified
from seds_casadi.simulate.rollout import rollout


def test_a_pushed_2d_rollout_gets_its_arrow_and_the_distance_panel():
    model = random_certified(2, 2, seed=1)
    res = rollout(model, [[3.0, 1.0], [-2.0, 2.5]], attractor=np.zeros(2),
                  pushes=[(0.5, [1.0, 0.0])])
    fig = figure_rollouts(model, res, attractor=np.zeros(2))
    plane, distance = fig.axes
    assert distance.get_yscale() == "log" and distance.get_ylabel() == "|xi - xi*(t)|"
    assert len(distance.get_lines()) >= 3  # one curve per rollout, and the tolerance
    assert len(plane.texts) == 2  # one push arrow on each rollout
