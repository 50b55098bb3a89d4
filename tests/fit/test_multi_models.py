"""Several ways of doing one task (paper Fig. 15): a LASA Multi_Models shape as one model."""

import numpy as np
import pytest

from seds_casadi import SEDS, load_lasa, protocol_p1
from seds_casadi.verification.verify import verify


@pytest.mark.slow
def test_multi_models_shape_gives_one_certified_model_reaching_the_target_from_every_demo():
    demos = protocol_p1(load_lasa("Multi_Models_3"))
    starts = np.array([d.positions[0] for d in demos.demos])
    extent = float(np.max(np.ptp(demos.X, axis=0)))
    # the demos really take different routes: their starts lie far apart
    assert np.max(np.linalg.norm(starts[:, None] - starts[None], axis=2)) > 0.5 * extent
    est = SEDS(n_components=7).fit(demos)
    report = verify(est.model_, demos)
    assert report.certified, report.statement
    assert report.rollouts["n_demo"] == 7
    assert report.rollouts["demo_converged"] == 7
    assert not report.spurious_equilibria
