"""Second-order SEDS (paper Section V.C): state demos, per-block scaling, model files, rollouts."""

import dataclasses
import json

import numpy as np
import pytest

from seds_casadi.app.cli import main
from seds_casadi.core.exceptions import InputError, ProblemFileError
from seds_casadi.data.demos import Demo, Demos
from seds_casadi.data.states import positions, state_demos
from seds_casadi.data.synthetic import synthetic_loop
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.estimator import SEDS
from seds_casadi.fit.second_order import VELOCITY_SCALE, BlockScaling
from seds_casadi.fit.state_candidates import fit_state_demos, rollout_score
from seds_casadi.io.problem_file import parse_problem
from seds_casadi.model.gmm import GMM, check_order
from seds_casadi.simulate.states import rollout_states
from seds_casadi.verification.certificate import is_certified
from seds_casadi.verification.measures import reproduction_scores
from seds_casadi.verification.verify import verify
from tests.io.test_problem_file import GOOD, write
from tests.model.test_gmm import _scaled_model
from tests.tolerances import TOL_EXACT


# ------------------------------------------------------------------ bad orders
@pytest.mark.parametrize("order", [0, 3, -1, True, 2.0, "2", None])
def test_bad_order_is_one_clear_value_error(order):
    with pytest.raises(ValueError, match=r"Expected order as 1 \(first-order motion\) or 2"):
        check_order(order)
    with pytest.raises(InputError, match=r"Expected order as 1 \(first-order motion\)"):
        SEDS(order=order).fit(synthetic_loop(n_demos=1, n_steps=31))


@pytest.mark.parametrize("value, expected", [("3", r"expected 1 \(first-order motion\) or 2 .*, got 3"),
                                             ("true", r"expected 1 \(first-order motion\) .*, got True"),
                                             ("2.0", r"expected 1 \(first-order motion\) .*, got 2.0")])
def test_bad_order_in_a_problem_file_exits_3(tmp_path, capsys, value, expected):
    path = write(tmp_path, GOOD.replace('shape = "Sine"', f'shape = "Sine"\norder = {value}'))
    with pytest.raises(ProblemFileError, match=r"\[data\] order: " + expected):
        parse_problem(path)
    out = tmp_path / "run"
    assert main(["solve", str(path), "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert "[data] order" in err[-1] and "Traceback" not in "\n".join(err)
    assert not out.exists()


def test_problem_file_order_2_loads_state_demos(tmp_path):
    path = write(tmp_path, GOOD.replace('shape = "Sine"', 'shape = "Sine"\norder = 2'))
    spec = parse_problem(path)
    assert spec["data"]["order"] == 2
    from seds_casadi.io.problem_file import load_problem_data

    demos = load_problem_data(spec)
    assert demos.n_dims == 4 and demos.meta["order"] == 2
    np.testing.assert_array_equal(demos.target, [0.0, 0.0, 0.0, 0.0])
    assert parse_problem(write(tmp_path, GOOD, "g.toml"))["data"]["order"] == 1


# ------------------------------------------------------------------ scaling
def test_block_scaling_maps_the_certificate_and_the_field_to_user_units():
    scaled = _scaled_model()
    sc = BlockScaling(np.array([2.0, 0.0]), np.array([0.05, 3.0]))  # x in m, v in m/s
    user = sc.model_to_user(scaled)
    S = np.diag(sc.scale)
    expected_P = np.linalg.inv(S) @ np.linalg.inv(S)
    np.testing.assert_allclose(user.metric, expected_P * 2 / np.trace(expected_P), rtol=TOL_EXACT)
    Z = np.random.default_rng(0).standard_normal((50, 2))
    X = Z * sc.scale + sc.center
    np.testing.assert_allclose(user.velocity(X), scaled.velocity(Z) * sc.scale, rtol=1e-8, atol=1e-12)
    assert is_certified(scaled, margin=0.1) and is_certified(user, margin=0.1)
    # the same field with P = I in user units is not certified: the metric is what maps over
    assert not is_certified(dataclasses.replace(user, metric=None), margin=0.0)
    back = sc.model_to_scaled(user)
    np.testing.assert_allclose(back.means, scaled.means, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(back.covariances, scaled.covariances, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(back.metric, np.eye(2), atol=TOL_EXACT)  # P = I, as it was fitted


def test_block_scaling_from_data_is_one_scalar_per_block():
    demos = state_demos(synthetic_loop(n_demos=2, n_steps=61))
    sc = BlockScaling.from_data(demos.X, demos.target)
    x, v = demos.X[:, :2], demos.X[:, 2:]
    rms_v = np.sqrt(np.mean(np.sum(v**2, axis=1)) / 2)
    assert np.allclose(sc.scale[:2], np.sqrt(np.mean(np.sum(x**2, axis=1)) / 2))
    assert np.allclose(sc.scale[2:], VELOCITY_SCALE * rms_v)
    Z, Zd = sc.data(demos.X, demos.Xd)
    assert np.allclose(np.sqrt(np.mean(np.sum(Z[:, :2]**2, axis=1)) / 2), 1.0)
    assert np.allclose(np.sqrt(np.mean(np.sum(Z[:, 2:]**2, axis=1)) / 2), 1.0 / VELOCITY_SCALE)
    # velocity_scale = 1: the velocity block at its RMS speed
    plain = BlockScaling.from_data(demos.X, demos.target, velocity_scale=1.0)
    assert np.allclose(plain.scale[2:], rms_v) and np.allclose(plain.scale[:2], sc.scale[:2])
    with pytest.raises(InputError, match="velocity_scale"):
        BlockScaling.from_data(demos.X, demos.target, velocity_scale=0.0)


def test_the_block_ratio_is_the_stiffness_p_eq_i_leaves_an_exact_xdot_eq_v():
    # xdot = v in z: A_xx = 0, A_xv = rho I; A + A^T <= 0 then forces A_vx = -rho I, and in
    # user units vdot = -rho^2 (x - x*) + A_vv v whatever the damping A_vv
    s_x, s_v, rho = 0.2, 1.5, 1.5 / 0.2
    sc = BlockScaling(np.zeros(2), np.array([s_x, s_v]))
    for damping in (-0.5, -3.0):
        Az = np.array([[0.0, rho], [-rho, damping]])
        assert np.max(np.linalg.eigvalsh(Az + Az.T)) <= 1e-12
        S = np.diag(sc.scale)
        A_user = S @ Az @ np.linalg.inv(S)
        np.testing.assert_allclose(A_user[0], [0.0, 1.0], atol=1e-12)  # xdot = v
        assert A_user[1, 0] == pytest.approx(-rho**2)
        # any other spring with xdot = v breaks condition (b) for P = I in z
        Az_other = np.array([[0.0, rho], [-1.2 * rho, damping]])
        assert np.max(np.linalg.eigvalsh(Az_other + Az_other.T)) > 0


def test_estimator_order_2_refuses_inconsistent_inputs():
    states = state_demos(synthetic_loop(n_demos=1, n_steps=31))
    with pytest.raises(InputError, match="use SEDS\\(order=2\\)"):
        SEDS().fit(states)
    with pytest.raises(InputError, match="odd number of columns"):
        SEDS(order=2).fit(np.zeros((10, 3)), np.zeros((10, 3)))
    with pytest.raises(InputError, match="zero velocity part"):
        SEDS(order=2).fit(states.X, states.Xd, attractor=[0.0, 0.0, 1.0, 0.0])


def _damped_oscillator_demos():
    """Position demos of ``a = -4 x - 1.5 v`` in the plane (a spiral into the origin, at rest)."""
    from scipy.linalg import expm

    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-4.0 * np.eye(2), -1.5 * np.eye(2)]])
    t = np.linspace(0.0, 6.0, 61)
    demos = []
    for x0 in ([1.0, 0.5], [-0.8, 1.0], [0.3, -1.0]):
        states = np.array([expm(A * ti) @ np.array([*x0, 0.0, 0.0]) for ti in t])
        demos.append(Demo(states[:, :2], states[:, 2:], t))
    return Demos(tuple(demos), np.zeros(2), "oscillator")


@pytest.mark.slow
def test_second_order_fit_is_verified_as_the_2d_field_in_user_units(tmp_path):
    demos = _damped_oscillator_demos()
    est = SEDS(order=2, n_components=1, lyapunov="identity", solver_options={"max_iter": 100}).fit(demos)
    model, report = est.model_, est.verification_
    assert model.order == 2 and model.n_dims == 4 and model.position_dims == 2
    assert report.certified and report.attractor.shape == (4,)
    np.testing.assert_array_equal(model.attractor, np.zeros(4))
    # P = I in the per-block scaled state is S^-2 in user units: verify checks that P
    scale = np.array(model.meta["state_scale"])
    P = np.diag(1 / scale**2)
    np.testing.assert_allclose(model.metric, P * 4 / np.trace(P), rtol=1e-9)
    assert est.predict(np.zeros((3, 4))).shape == (3, 4)
    model.save(tmp_path / "m.json")
    again = verify(GMM.load(tmp_path / "m.json"), state_demos(demos))
    assert again.certified and again.statement == report.statement
    # rollouts from (x0, v0 = 0) follow the demos' positions
    x0 = np.array([d.positions[0] for d in demos.demos])
    result = rollout_states(model, x0, dt=0.01, max_time=6.0)
    scores = reproduction_scores([positions(tr) for tr in result.trajectories],
                                    result.times, demos)
    assert scores["dtw_per_point"] < 0.05  # m per point, on paths about 1 m long


def test_a_warm_start_at_order_2_starts_from_the_model_in_the_fit_units():
    from seds_casadi.data.states import state_demos as states_of
    from seds_casadi.fit.second_order import fit_states

    s = states_of(_damped_oscillator_demos())
    options = {"solver_options": {"max_iter": 100}}
    first = fit_states(s.X, s.Xd, s.target, FitConfig(n_components=1, **options)).result
    again = fit_states(s.X, s.Xd, s.target, FitConfig(**options), init_model=first.model).result
    # mapped into the fit's units, the warm start begins within a few percent of the optimum
    gap = again.initial_objective_value - first.objective_value
    assert 0 <= gap < 0.1 * abs(first.objective_value)
    assert abs(again.objective_value - first.objective_value) <= 1e-8 * abs(first.objective_value)


@pytest.mark.slow
def test_problem_file_order_2_solves_through_the_cli(tmp_path):
    demos = _damped_oscillator_demos()
    arrays = {}
    for i, demo in enumerate(demos.demos):
        arrays[f"pos_{i}"], arrays[f"t_{i}"] = demo.positions, demo.times
    np.savez(tmp_path / "osc.npz", **arrays, target=np.zeros(2))
    problem = write(tmp_path, """
        [data]
        source = "npz"
        path = "osc.npz"
        order = 2
        [model]
        n_components = 1
        [objective]
        kind = "likelihood"
        [solver.ipopt]
        max_iter = 60
        """)
    out = tmp_path / "run"
    # 2: the 60-iteration limit may stop the solver; its best feasible model is still written
    assert main(["solve", str(problem), "--out", str(out), "--quiet"]) in (0, 2)
    model = json.loads((out / "model.json").read_text())
    verdict = json.loads((out / "verify.json").read_text())
    assert model["order"] == 2 and model["dim"] == 4 and model["meta"]["state_scaling"] == "blocks"
    assert verdict["certified"] and len(verdict["attractor"]) == 4


# ------------------------------------------------------------------ choosing by rollouts
def _linear_model(A: np.ndarray) -> GMM:
    """K = 1 on the 4-D state with ``xidot = A xi`` (target at the origin)."""
    Sx = np.eye(4)
    cov = np.block([[Sx, Sx @ A.T], [A @ Sx, A @ Sx @ A.T + 1e-3 * np.eye(4)]])
    return GMM([1.0], [np.zeros(8)], [cov], np.zeros(4), {}, None, order=2)


OSCILLATOR = np.block([[np.zeros((2, 2)), np.eye(2)], [-4.0 * np.eye(2), -1.5 * np.eye(2)]])


def test_rollout_score_tells_the_demos_own_system_from_a_crawling_one():
    demos = state_demos(_damped_oscillator_demos())
    exact = rollout_score(_linear_model(OSCILLATOR), demos)
    assert all(r["reached"] for r in exact["demos"])
    assert exact["score"] < 0.01  # DTW per point under 1% of the extent
    slow = rollout_score(_linear_model(0.02 * OSCILLATOR), demos)
    assert not any(r["reached"] for r in slow["demos"])
    assert slow["score"] >= 1.0
    with pytest.raises(InputError, match="state demos"):
        rollout_score(_linear_model(OSCILLATOR), _damped_oscillator_demos())


def test_rollout_score_counts_a_late_arrival_against_the_candidate():
    demos = state_demos(_damped_oscillator_demos())
    exact = rollout_score(_linear_model(OSCILLATOR), demos)
    late = rollout_score(_linear_model(0.6 * OSCILLATOR), demos)  # the same paths, 1/0.6 slower
    assert all(r["late"] == 0.0 for r in exact["demos"])
    assert all(r["reached"] for r in late["demos"]) and min(r["late"] for r in late["demos"]) > 0.1
    rows = late["demos"]
    expected = (np.mean([r["dtw_rel"] + r["missed_rel"] for r in rows])
                + np.mean([r["late"] for r in rows]))
    assert late["score"] == pytest.approx(expected, rel=1e-12) and late["score"] > exact["score"]


def test_fit_state_demos_keeps_the_candidate_with_the_best_rollouts(monkeypatch):
    import seds_casadi.fit.state_candidates as so

    @dataclasses.dataclass
    class Result:
        model: GMM
        status: str = "optimal"
        info: dict = dataclasses.field(default_factory=dict)

    calls = []

    def fake_fit_states(X, Xd, attractor, config, **kw):
        calls.append((config.seed, kw["velocity_scale"]))
        # the second candidate is the demos' own system; the others crawl
        good = len(calls) == 2
        return type("Outcome", (), {"result": Result(_linear_model(OSCILLATOR if good else
                                                                  0.02 * OSCILLATOR))})()

    monkeypatch.setattr(so, "fit_states", fake_fit_states)
    demos = state_demos(_damped_oscillator_demos())
    out = fit_state_demos(demos, FitConfig(n_components=1, n_starts=2, seed=5, order=2,
                                           velocity_scales=(8.0, 2.0)))
    assert calls == [(5, 8.0), (6, 8.0), (5, 2.0), (6, 2.0)]
    sel = out.result.info["start_selection"]
    assert sel["chosen"]["seed"] == 6 and sel["chosen"]["velocity_scale"] == 8.0
    assert len(sel["candidates"]) == 4
    assert min(c["score"] for c in sel["candidates"]) == sel["chosen"]["score"]
    with pytest.raises(InputError, match="state demos"):
        fit_state_demos(_damped_oscillator_demos(), FitConfig(n_components=1, order=2))


# ------------------------------------------------------------------ order-2 defaults
def test_order_2_defaults_are_its_own_recommended_configuration(tmp_path):
    from seds_casadi.fit.config import RECOMMENDED, RECOMMENDED_ORDER_2, VELOCITY_SCALES

    assert RECOMMENDED_ORDER_2["objective"] != RECOMMENDED["objective"]
    est = SEDS(order=2)
    config = est._check_params()
    assert (config.objective, config.lyapunov) == (RECOMMENDED_ORDER_2["objective"],
                                                   RECOMMENDED_ORDER_2["lyapunov"])
    assert config.velocity_scales == VELOCITY_SCALES
    first = SEDS()._check_params()
    assert (first.objective, first.lyapunov) == (RECOMMENDED["objective"], RECOMMENDED["lyapunov"])
    # what the user names wins over the recommendation
    assert SEDS(order=2, objective="likelihood")._check_params().objective == "likelihood"
    # a problem file that names only its data gets the same
    data_only = write(tmp_path, '[data]\nsource = "lasa"\nshape = "Sine"\norder = 2\n')
    filled = parse_problem(data_only).fit_config()
    assert (filled.objective, filled.lyapunov) == (
        RECOMMENDED_ORDER_2["objective"], RECOMMENDED_ORDER_2["lyapunov"])
    assert filled.velocity_scales == VELOCITY_SCALES
    with pytest.raises(InputError, match="velocity_scales"):
        SEDS(order=2, velocity_scales=(8.0, 0.0))._check_params()


def test_learn_at_order_2_scores_the_candidates_by_their_rollouts(monkeypatch):
    import seds_casadi.fit.learn as learn_module

    seen = []
    monkeypatch.setattr(learn_module, "fit_state_demos",
                        lambda demos, config, **kw: seen.append((demos, config)) or "chosen")
    demos = state_demos(_damped_oscillator_demos())
    config = FitConfig(n_components=1, order=2)
    assert learn_module.learn(demos.X, demos.Xd, demos.target, config, demos=demos) == "chosen"
    assert seen == [(demos, config)]
