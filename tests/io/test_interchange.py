"""The SEDS library's layouts (.mat, text) and the YAML layout: round trips and refusals."""

import numpy as np
import pytest
import scipy.io

from seds_casadi.core.exceptions import InputError
from seds_casadi.io.interchange import (
    MAT_ATTRACTOR,
    from_library_arrays,
    import_model,
    read_mat,
    read_text,
    read_yaml,
    to_library_arrays,
    write_mat,
    write_text,
    write_yaml,
)
from seds_casadi.model.gmm import GMM
from seds_casadi.model.zoo import random_certified
from tests.tolerances import TOL_EXACT

P = np.array([[1.5, 0.2], [0.2, 0.5]])


def library_file(path, model, **extra):
    """A .mat as the library writes it: only Priors, Mu, Sigma (plus ``extra``)."""
    priors, mu, sigma = to_library_arrays(model)
    scipy.io.savemat(path, {"Priors": priors, "Mu": mu, "Sigma": sigma, **extra})
    return path


def assert_same_model(a, b, tol=0.0):
    for name in ("priors", "means", "covariances", "attractor"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape
        assert np.abs(x - y).max() <= tol * max(np.abs(x).max(), 1.0), name
    assert (a.metric_is_identity) == (b.metric_is_identity)
    if not a.metric_is_identity:
        np.testing.assert_array_equal(a.metric, b.metric)


def mse_like_arrays(seed=0):
    """Library arrays whose velocity block is indefinite (as SEDS-MSE leaves it), and a
    model with the same Sigma_x and A but a PD velocity block: the same f."""
    ref = random_certified(3, 2, seed=seed)
    priors, mu, sigma = to_library_arrays(ref)
    sigma = sigma.copy()
    sigma[2:, 2:, 1] = np.diag([-6.66e3, 1.0])
    return priors, mu, sigma, ref


def test_mat_to_model_to_mat_is_exact(tmp_path):
    src = library_file(tmp_path / "lib.mat", random_certified(4, 2, seed=1))
    model = read_mat(src)
    write_mat(model, tmp_path / "out.mat")
    a, b = scipy.io.loadmat(src), scipy.io.loadmat(tmp_path / "out.mat")
    for name in ("Priors", "Mu", "Sigma"):
        np.testing.assert_array_equal(a[name], b[name])
    np.testing.assert_array_equal(b[MAT_ATTRACTOR].ravel(), [0.0, 0.0])


def test_model_to_mat_to_model_keeps_attractor_and_metric(tmp_path):
    m = random_certified(3, 2, seed=2, attractor=[4.0, -1.0])
    m = GMM(m.priors, m.means, m.covariances, m.attractor, metric=P)
    write_mat(m, tmp_path / "m.mat")
    back = read_mat(tmp_path / "m.mat")
    assert_same_model(m, back, TOL_EXACT)


def test_text_and_yaml_round_trips(tmp_path):
    m = random_certified(3, 2, seed=3, attractor=[1.0, 2.0])
    write_text(m, tmp_path / "m.txt")
    back = read_text(tmp_path / "m.txt", target=[1.0, 2.0])
    assert_same_model(m, back, TOL_EXACT)
    write_text(back, tmp_path / "again.txt")
    assert (tmp_path / "again.txt").read_text() == (tmp_path / "m.txt").read_text()
    m = GMM(m.priors, m.means, m.covariances, m.attractor, meta={"name": "x", "n": 3}, metric=P)
    write_yaml(m, tmp_path / "m.yaml")
    y = read_yaml(tmp_path / "m.yaml")
    assert_same_model(m, y)
    assert y.meta == {"name": "x", "n": 3}


def test_target_places_the_library_frame_origin(tmp_path):
    lib = random_certified(3, 2, seed=4)
    target = np.array([0.3, -7.0])
    moved = read_mat(library_file(tmp_path / "lib.mat", lib), target=target)
    np.testing.assert_array_equal(moved.attractor, target)
    E = np.random.default_rng(0).standard_normal((50, 2))
    np.testing.assert_allclose(moved.velocity(target + E), lib.velocity(E), rtol=1e-9, atol=1e-12)
    assert moved.meta["import"]["frame_origin"] == target.tolist()


def test_mse_velocity_block_is_replaced_and_f_unchanged(tmp_path):
    priors, mu, sigma, ref = mse_like_arrays()
    model = from_library_arrays(priors, mu, sigma, "mse.mat")
    info = model.meta["import"]
    assert info["velocity_block_replaced"] == [1] and "f is unchanged" in info["note"]
    assert info["velocity_block_epsilon"] > 0
    X = np.random.default_rng(1).standard_normal((200, 2)) * 5
    ref_f = ref.velocity(X)
    assert np.abs(model.velocity(X) - ref_f).max() <= TOL_EXACT * np.abs(ref_f).max()
    np.testing.assert_array_equal(model.covariances[0], ref.covariances[0])  # PD pages untouched


def test_non_pd_position_block_is_refused():
    priors, mu, sigma, _ = mse_like_arrays()
    sigma[:2, :2, 2] = np.diag([1.0, -1.0])
    sigma[2:, :2, 2] = sigma[:2, 2:, 2] = 0.0
    with pytest.raises(InputError, match=r"mse.mat: variable 'Sigma': expected a positive definite "
                                         r"position block Sigma\(1:2,1:2,3\), got smallest eigenvalue -1"):
        from_library_arrays(priors, mu, sigma, "mse.mat")


@pytest.mark.parametrize("change,match", [
    (lambda v: v.update(Mu=v["Mu"][:3]), r"variable 'Mu': expected shape \(2d, K\)"),
    (lambda v: v.update(Sigma=v["Sigma"][:, :, :2]), r"variable 'Sigma': expected shape \(4, 4, 3\)"),
    (lambda v: v.pop("Sigma"), r"missing 'Sigma'; the file holds 'Mu', 'Priors'"),
    (lambda v: v["Mu"].__setitem__((0, 0), np.nan), r"variable 'Mu': expected finite numbers, got 1"),
    (lambda v: v.update(Priors=np.array(["a", "b", "c"])), r"variable 'Priors': expected real numbers"),
])
def test_bad_mat_files_are_refused_naming_the_variable(tmp_path, change, match):
    priors, mu, sigma = to_library_arrays(random_certified(3, 2, seed=5))
    values = {"Priors": priors, "Mu": mu.copy(), "Sigma": sigma}
    change(values)
    scipy.io.savemat(tmp_path / "bad.mat", values)
    with pytest.raises(InputError, match=match):
        import_model(tmp_path / "bad.mat")


def test_mat_with_other_variables_and_unreadable_files(tmp_path):
    scipy.io.savemat(tmp_path / "other.mat", {"demos": np.zeros((2, 3)), "dt": 0.1})
    with pytest.raises(InputError, match=r"expected variables 'Priors', 'Mu', 'Sigma'.*holds 'demos', 'dt'"):
        import_model(tmp_path / "other.mat")
    (tmp_path / "junk.mat").write_text("not a mat file")
    with pytest.raises(InputError, match="junk.mat: expected a MATLAB .mat file"):
        import_model(tmp_path / "junk.mat")
    with pytest.raises(InputError, match=r"expected a \.mat, \.txt, \.yaml or \.yml file, "
                                         r"got suffix '\.json'"):
        import_model(tmp_path / "m.json")


def test_bad_text_and_yaml_are_refused(tmp_path):
    write_text(random_certified(2, 2, seed=6), tmp_path / "m.txt")
    tokens = (tmp_path / "m.txt").read_text().split()
    (tmp_path / "short.txt").write_text(" ".join(tokens[:-1]))
    with pytest.raises(InputError, match=r"expected 44 numbers for 2d = 4, K = 2 .* got 43"):
        import_model(tmp_path / "short.txt")
    (tmp_path / "nan.txt").write_text(" ".join(tokens[:2] + ["nan"] + tokens[3:]))
    with pytest.raises(InputError, match="variable 'Priors': expected finite numbers"):
        import_model(tmp_path / "nan.txt")
    write_yaml(random_certified(2, 2, seed=6), tmp_path / "m.yaml")
    text = (tmp_path / "m.yaml").read_text()
    (tmp_path / "k.yaml").write_text(text.replace("K: 2", "K: 3"))
    with pytest.raises(InputError, match=r"field 'priors': expected shape \(3,\) from K and d, got \(2,\)"):
        import_model(tmp_path / "k.yaml")
    (tmp_path / "s.yaml").write_text(text.replace("d: 2", "d: 2\nextra: 1"))
    with pytest.raises(InputError, match="unknown field"):
        import_model(tmp_path / "s.yaml")
    (tmp_path / "e.yaml").write_text("K: 1\nd: 1\nattractor: [0.0]\npriors: [1.0]\nmeans: [[0.0, 0.0]]\n"
                                     "covariances: [[[1.0, -1.0], [-1.0, 1e-3]]]\n")
    with pytest.raises(InputError, match=r"covariances\[0\]\[1\]\[1\]: expected a number, got '1e-3'"):
        import_model(tmp_path / "e.yaml")
    with pytest.raises(InputError, match="--target: expected no --target for a YAML model"):
        import_model(tmp_path / "m.yaml", target=[0.0, 0.0])


def test_yaml_models_have_no_aliases_and_a_node_budget(tmp_path, monkeypatch):
    from seds_casadi.io import interchange

    model = random_certified(1, 1)
    path = interchange.write_yaml(model, tmp_path / "m.yaml")
    assert interchange.read_yaml(path).n_components == 1  # a model file needs neither
    monkeypatch.setattr(interchange, "YAML_MAX_NODES", 10)
    with pytest.raises(InputError, match=r"m\.yaml: line \d+: expected at most 10 YAML values in a "
                                         r"model file, got more"):
        interchange.read_yaml(path)
    (tmp_path / "a.yaml").write_text("a: &x [1, 2]\nb: *x\n")
    with pytest.raises(InputError, match=r"a\.yaml: line 2: expected plain YAML values, got the alias \*x"):
        interchange.read_yaml(tmp_path / "a.yaml")


def test_the_npz_reader_refuses_arrays_that_unpack_past_its_limit(tmp_path, monkeypatch):
    from seds_casadi.core import fileio
    from seds_casadi.data.files import load_npz

    t = np.linspace(0, 1, 2000)[:, None]
    np.savez_compressed(tmp_path / "d.npz", pos_0=np.hstack([t, t]) * 0)  # compresses to ~100 bytes
    monkeypatch.setitem(fileio.READ_LIMITS, "npz file", 20_000)
    size = (tmp_path / "d.npz").stat().st_size
    assert size < 20_000
    with pytest.raises(InputError, match=r"d\.npz: expected arrays of at most 0 MiB unpacked"):
        load_npz(tmp_path / "d.npz")
