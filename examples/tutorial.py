# ---
# jupyter:
#   jupytext:
#     formats: py:percent,ipynb
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tutorial: from demonstrations to a certified controller
#
# This notebook walks through seds_casadi from end to end: load demonstrations, fit a
# globally stable dynamical system `xidot = f(xi)`, look at the figures of its report, verify
# it independently, roll it out with a push, export it as C for a controller, and learn a
# second-order motion (a loop, which a first-order system cannot draw).
#
# It runs in about a minute on two cores, with the recommended settings throughout.
#
# The notebook `examples/tutorial.ipynb` is made from the script `examples/tutorial.py`
# (jupytext's percent format, the file to edit):
# `jupytext --to ipynb examples/tutorial.py && jupyter execute --inplace examples/tutorial.ipynb`
# rebuilds it with its outputs (`pip install ".[test]"` brings both tools).

# %%
import ctypes
import io
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from seds_casadi import SEDS, load_lasa, protocol_p1, verify


def show(fig):
    """Show a figure in the notebook (figures are made on the Agg canvas, never with pyplot)."""
    if "IPython" in sys.modules:
        from IPython.display import Image, display

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=72)
        display(Image(buf.getvalue()))


# a warning in one line, without the path of the code that issued it
warnings.formatwarning = lambda message, category, *args, **kwargs: f"{category.__name__}: {message}\n"


# %% [markdown]
# ## 1. Load demonstrations
#
# The LASA handwriting data set has 30 planar shapes with 7 demonstrations each. Protocol P1
# keeps every 10th sample and trims the slow ends; `Demos` holds the demos and their target
# (the attractor `xi*`, here the origin).

# %%
demos = protocol_p1(load_lasa("Angle"))
print(f"{len(demos.demos)} demos, {demos.n_samples} samples, {demos.n_dims} dimensions, "
      f"target {demos.target}")

# %% [markdown]
# ## 2. Fit
#
# `SEDS()` is the recommended configuration: SEDS-Likelihood with K = 6 Gaussians, the Lyapunov
# metric `P` of `V = (xi - xi*)^T P (xi - xi*)` (the identity, or learned with the model) chosen
# by how the model's rollouts reproduce demos left out of the fit, and that fit refined by its
# rollouts on all the demos. Every fit solves a constrained
# NLP with Ipopt; `fit` then verifies the result and raises `NotCertifiedError` if the
# verification refuses the model.

# %%
t0 = time.perf_counter()
seds = SEDS().fit(demos)
print(f"fitted in {time.perf_counter() - t0:.1f} s; K = {seds.n_components_}, solver status "
      f"{seds.solve_result_.status}")
print(seds.verification_.statement)

# %% [markdown]
# `predict` evaluates the learned velocity field at positions of shape `(n_samples, 2)`; the
# model itself is a `GMM` that saves as a JSON model file (`seds-casadi/model@2`).

# %%
model = seds.model_
print(seds.predict(demos.demos[0].positions[:3]))
work = Path(tempfile.mkdtemp(prefix="seds-tutorial-"))
model.save(work / "angle.json")

# %% [markdown]
# ## 3. The report's figures
#
# `seds-casadi solve PROBLEM.toml --out DIR` writes `report.html` with these figures. The first
# shows the streamlines of the field over the demos and the rollouts from their starts, the
# level sets of `V` and where `Vdot` is negative; the second the eigenvalues of each
# component's linear system.

# %%
from seds_casadi.app.plotting import figure_eigenvalues, figure_overview  # noqa: E402

show(figure_overview(model, seds.verification_, demos))

# %%
show(figure_eigenvalues(seds.verification_))

# %% [markdown]
# ## 4. Verify
#
# `verify` checks any model, or any velocity field, without looking at the solver: the
# Theorem 1 certificate per component (for the model's own `P`), `Vdot` sampled over a box three
# times the data and on far spheres, rollouts from the demos and from random starts, whether the
# model reproduces its demos, and its speed and stiffness for a fixed-step controller.

# %%
report = verify(model, demos)
print(report.summary())

# %% [markdown]
# A plain Hurwitz mixture is not enough: the counterexample of the paper's Fig. 5 has stable
# components and still diverges, and `verify` says so.

# %%
from seds_casadi.model.zoo import counterexample  # noqa: E402

print(verify(counterexample(), rollouts=False).statement)

# %% [markdown]
# ## 5. Simulate with a push
#
# `rollout` runs the field as a controller would: explicit Euler from given starts, here from
# each demo's start, with the state pushed away at t = 1 s. Global asymptotic stability means the
# field brings it back whatever the push. Convergence is judged after the push.

# %%
from seds_casadi.app.rollout_figure import figure_rollouts  # noqa: E402
from seds_casadi.simulate.rollout import rollout  # noqa: E402

starts = np.array([demo.positions[0] for demo in demos.demos])
result = rollout(model, starts, attractor=model.attractor, pushes=[(1.0, [15.0, -10.0])])
print(f"converged after the push: {int(result.converged.sum())} of {len(starts)}")
show(figure_rollouts(model, result, demos=demos, attractor=model.attractor))

# %% [markdown]
# ## 6. Export C for a controller
#
# `generate_c` writes `NAME.c` and `NAME.h`: CasADi's generated code for the field and its
# Jacobian, plus a plain `NAME_velocity(x, xdot)` wrapper that needs no allocation. The command
# line does the same with `seds-casadi export angle.json --format c --out DIR`.

# %%
from seds_casadi.io.codegen import c_compiler, compile_c, generate_c  # noqa: E402

files = generate_c(model, work / "c", name="angle")
header = files["h"].read_text()
print("\n".join(line for line in header.splitlines() if "angle_velocity" in line))

# %% [markdown]
# With a C compiler on the machine, the generated code compiles into a library; called through
# `ctypes` it gives the same velocities as the model in Python.

# %%
if c_compiler() is None:
    print("no C compiler found: skipping the compiled check")
else:
    lib = ctypes.CDLL(str(compile_c([files["c"]], work / "c" / "libangle.so", ("-O2", "-shared", "-fPIC"))))
    x = np.ascontiguousarray(demos.demos[0].positions[5], dtype=float)
    xdot = np.zeros(2)
    pointer = ctypes.POINTER(ctypes.c_double)
    status = lib.angle_velocity(x.ctypes.data_as(pointer), xdot.ctypes.data_as(pointer))
    print(f"status {status}: C {xdot}, Python {model.velocity(x[None])[0]}")

# %% [markdown]
# ## 7. A second-order motion
#
# A first-order field `xidot = f(xi)` can never draw a path that crosses itself: two rollouts
# through one point would have the same velocity there. `SEDS(order=2)` learns the acceleration
# instead, over the state `[x; v]` (paper Section V.C); its rollouts start at rest.
#
# Five synthetic loop demos, every 6th sample, K = 7, with the setup of
# `examples/fig14_second_order_loop.py`: SEDS-Likelihood, a learned P, the velocity block
# scaled by its RMS speed. Ipopt stops at its limit of 500 iterations here (status
# `user_limit`): the fit then returns its best feasible iterate, verified like any other model,
# with a `SolverWarning` (silenced below; the status is printed). `SEDS(order=2)` alone is the
# recommended configuration: SEDS-MSE fitted at several velocity scales, the candidate whose
# rollouts reproduce the demos best kept; on these demos it also makes 5 of 5 loops (4.2 mm DTW
# per point) in about 1.3 times the time.

# %%
from seds_casadi.core.exceptions import SolverWarning  # noqa: E402
from seds_casadi.data.preprocess import preprocess  # noqa: E402
from seds_casadi.data.states import positions  # noqa: E402
from seds_casadi.data.synthetic import synthetic_loop  # noqa: E402
from seds_casadi.simulate.states import rollout_states  # noqa: E402
from seds_casadi.verification.measures import reproduction_scores  # noqa: E402

loops = synthetic_loop()
t0 = time.perf_counter()
with warnings.catch_warnings():
    warnings.simplefilter("ignore", SolverWarning)
    second = SEDS(order=2, n_components=7, objective="likelihood", lyapunov="learned",
                  velocity_scales=(1.0,), solver_options={"max_iter": 500}).fit(
        preprocess(loops, subsample=6, motion_order=2))
print(f"fitted in {time.perf_counter() - t0:.1f} s; status {second.solve_result_.status}; "
      f"{second.verification_.statement}")

# %%
from matplotlib.figure import Figure  # noqa: E402

x0 = np.array([demo.positions[0] for demo in loops.demos])
paths = rollout_states(second.model_, x0, dt=0.005, max_time=15.0)
scores = reproduction_scores([positions(p) for p in paths.trajectories], paths.times, loops)
print(f"rollouts that make the loop: {scores['loops']} of {len(loops.demos)}; "
      f"DTW per point {1000 * scores['dtw_per_point']:.1f} mm")
fig = Figure(figsize=(4.5, 4), layout="constrained")
ax = fig.subplots()
for i, demo in enumerate(loops.demos):
    ax.plot(*demo.positions.T, color="0.6", lw=1, label="demos" if i == 0 else None)
for i, path in enumerate(paths.trajectories):
    ax.plot(*positions(path).T, color="tab:red", lw=1.2, label="rollouts" if i == 0 else None)
ax.plot(0.0, 0.0, "k*", ms=10)
ax.set_aspect("equal", adjustable="box")
ax.legend(fontsize=8)
ax.set_title("second-order SEDS on a loop", fontsize=9)
show(fig)

# %% [markdown]
# ## Where next
#
# - Problem files and the command line: `seds-casadi solve problems/lasa_angle_default.toml
#   --out runs/angle` writes the run folder with `report.html` (docs/problem_format.md).
# - Your own recordings: `.npz`, `.csv` or ROS bags (`[data] source = "rosbag"`, the same page).
# - Deployment: generated C, CasADi Functions and other formats (docs/deploy.md).
# - What the verification checks, and what its verdicts mean (docs/verification.md).
