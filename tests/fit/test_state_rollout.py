"""Order 2: the rollout refinement of the state (fit.state_rollout) and its wiring in learn."""

import dataclasses

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.demos import Demo, Demos
from seds_casadi.data.states import state_demos
from seds_casadi.fit import learn as learn_module
from seds_casadi.fit.config import FitConfig, rollout_start
from seds_casadi.fit.second_order import fit_states
from seds_casadi.fit.state_rollout import GRID_STEPS, grid_subsample, refine_states, scaled_inputs
from seds_casadi.verification.certificate import is_certified
from tests.fit.test_second_order import _damped_oscillator_demos


def _demos_of_lengths(*lengths):
    demos = [Demo(np.linspace(1, 0, n)[:, None] * [1.0, 0.5], np.full((n, 2), -1.0),
                  np.linspace(0, 1, n)) for n in lengths]
    return Demos(tuple(demos), np.zeros(2), "lines")


def test_the_grid_keeps_about_grid_steps_steps_of_the_median_demo():
    assert grid_subsample(_demos_of_lengths(61, 61, 121)) == 3
    assert grid_subsample(_demos_of_lengths(2001)) == 100
    assert grid_subsample(_demos_of_lengths(5, 9)) == 1  # short demos: every sample
    assert grid_subsample(_demos_of_lengths(41), steps=10) == 4
    assert GRID_STEPS >= 10


def test_rollout_starts_from_mse_at_order_2_and_the_likelihood_at_order_1():
    assert rollout_start(2) == "mse" and rollout_start(1) == "likelihood"


def _start():
    demos = state_demos(_damped_oscillator_demos())
    config = FitConfig(n_components=1, order=2, objective="mse", solver_options={"max_iter": 60})
    out = fit_states(demos.X, demos.Xd, demos.target, config.with_margin_for(
        demos.X, demos.Xd, demos.target), velocity_scale=4.0)
    return demos, out.result


def test_the_refinement_runs_in_the_starts_block_scaling_and_maps_back():
    demos, start = _start()
    sc, scaled, rows = scaled_inputs(demos, start.model)
    np.testing.assert_allclose(sc.scale, start.model.meta["state_scale"])
    assert scaled.metric_is_identity  # P = I in the scaled state: the refinement's p_role
    first = demos.demos[0]
    np.testing.assert_allclose(rows[0][0] * sc.scale, first.positions, atol=1e-12)  # target 0
    np.testing.assert_allclose(rows[0][1] * sc.scale, first.velocities, atol=1e-12)
    assert sc.scale[0] != sc.scale[2]  # one scalar per block, not one for the state
    with pytest.raises(InputError, match="state_scale"):
        scaled_inputs(demos, dataclasses.replace(start.model, meta={}))
    with pytest.raises(InputError, match="state demos"):
        refine_states(_damped_oscillator_demos(), start.model)


def test_a_refined_second_order_model_is_certified_and_reproduces_no_worse():
    demos, start = _start()
    refined = refine_states(demos, start.model, margin=start.margin,
                            solver_options={"max_iter": 10})
    model = refined.model
    assert model.order == 2 and model.meta["state_scale"] == start.model.meta["state_scale"]
    assert is_certified(model, start.margin)
    r = refined.info["reproduction"]
    assert r["dtw"] <= r["dtw_start"] and r["reached"] >= r["reached_start"]
    assert refined.info["windows"] == len(demos.demos) and refined.info["horizon"] is None
    assert refined.info["subsample"] == grid_subsample(demos)  # single shooting on the grid
    # the returned field is the user-unit map of what was refined: the start's where the
    # gating was held (priors, means of the states)
    np.testing.assert_allclose(model.priors, start.model.priors, rtol=1e-9)
    np.testing.assert_allclose(model.means[:, :4], start.model.means[:, :4], rtol=1e-9, atol=1e-12)


def test_learn_at_order_2_refines_the_best_mse_candidate(monkeypatch):
    demos = state_demos(_damped_oscillator_demos())
    seen = []

    class StartModel:
        n_components = 1

    class Start:
        model, margin, status, objective_value, iterations = StartModel(), 0.1, "optimal", 1.0, 3
        info = {"start_selection": {"chosen": {"velocity_scale": 8.0}}}

    class Outcome:
        result = Start()

    def candidates(d, config, **kw):
        seen.append(("candidates", config.objective))
        return Outcome()

    class Refined:
        model, margin = "refined", 0.1
        info = {}

    def refine(d, model, **kw):
        seen.append(("refine", model, kw["margin"]))
        return Refined()

    monkeypatch.setattr(learn_module, "fit_state_demos", candidates)
    monkeypatch.setattr(learn_module, "refine_states", refine)
    monkeypatch.setattr(learn_module, "is_certified", lambda model, margin: model == "refined")
    config = FitConfig(n_components=1, order=2, objective="rollout")
    out = learn_module.learn(demos.X, demos.Xd, demos.target, config, demos=demos)
    assert seen == [("candidates", "mse"), ("refine", Start.model, 0.1)]
    assert out.result.model == "refined" and out.certified
    info = out.result.info["rollout_start"]
    assert info["objective"] == "mse" and info["start_selection"]["chosen"]["velocity_scale"] == 8.0
    with pytest.raises(InputError, match="objective 'rollout'"):
        learn_module.learn(demos.X, demos.Xd, demos.target, config)
