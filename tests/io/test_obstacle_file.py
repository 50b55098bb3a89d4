"""Obstacle files (io.obstacle_file): what they give, and one-line refusals naming the obstacle
and the key."""

import re
from pathlib import Path

import numpy as np
import pytest

from seds_casadi.io.obstacle_file import ObstacleFileError, load_obstacles
from seds_casadi.simulate.obstacles import rotation_2d, rotation_quaternion
from tests.tolerances import TOL_EXACT

GOOD = """
[[obstacle]]
center = [1.0, 2.0]
axes = [0.5, 0.25]
angle = 0.6
power = 2
safety = 1.2
reactivity = 2
velocity = [0.1, 0]

[[obstacle]]
center = [-1, 0]
axes = [1, 1]
"""


def write(tmp_path, text, name="obstacles.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_good_file_gives_its_obstacles_in_order(tmp_path):
    first, second = load_obstacles(write(tmp_path, GOOD), 2)
    np.testing.assert_array_equal(first.center, [1.0, 2.0])
    np.testing.assert_allclose(first.rotation, rotation_2d(0.6), atol=TOL_EXACT)
    assert first.power.tolist() == [2.0, 2.0] and first.safety == 1.2 and first.reactivity == 2.0
    assert first.velocity.tolist() == [0.1, 0.0] and first.moving
    assert second.power.tolist() == [1.0, 1.0] and second.safety == 1.0 and not second.moving
    np.testing.assert_array_equal(second.rotation, np.eye(2))


def test_a_3d_obstacle_takes_a_scalar_first_quaternion(tmp_path):
    (ob,) = load_obstacles(write(tmp_path, "[[obstacle]]\ncenter = [0, 0, 1]\naxes = [1, 2, 3]\n"
                                           "quaternion = [0.8, 0, 0.6, 0]\npower = [1, 1, 2]\n"), 3)
    np.testing.assert_allclose(ob.rotation, rotation_quaternion([0.8, 0, 0.6, 0]), atol=TOL_EXACT)
    assert ob.power.tolist() == [1.0, 1.0, 2.0]


@pytest.mark.parametrize("text, message", [
    ("[[obstacle]]\ncenter = [1, 2]\n", r"#1: axes: expected 2 numbers > 0, got nothing"),
    ("[[obstacle]]\ncenter = [1, 2, 3]\naxes = [1, 1]\n",
     r"#1: center: expected 2 finite numbers \(the model's dimension\), got \[1, 2, 3\]"),
    (GOOD + "[[obstacle]]\ncenter = [0, 5]\naxes = [1, -1]\n",
     r"#3: axes: expected 2 numbers > 0, got \[1, -1\]"),
    (GOOD.replace("power = 2", "power = 1.5"), r"#1: power: expected an integer >= 1"),
    (GOOD.replace("power = 2", "power = true"), r"#1: power: expected an integer >= 1"),
    (GOOD.replace("safety = 1.2", "safety = 0.8"), r"#1: safety: expected a finite number >= 1"),
    (GOOD.replace("reactivity = 2", "reactivity = 0"), r"#1: reactivity: expected a finite "
                                                         r"number > 0, got 0"),
    (GOOD.replace("angle = 0.6", "angel = 0.6"), r"#1: unknown key 'angel' \(did you mean "
                                                  r"'angle'\?\)"),
    (GOOD.replace("angle = 0.6", "quaternion = [1, 0, 0, 0]"), r"#1: quaternion: expected no "
                                                                 r"quaternion for d = 2"),
    (GOOD.replace("velocity = [0.1, 0]", "velocity = [0.1]"), r"#1: velocity: expected 2 finite"),
    (GOOD.replace('center = [1.0, 2.0]', 'center = "here"'), r"#1: center: expected 2 finite"),
    ("[obstacle]\ncenter = [1, 2]\naxes = [1, 1]\n", r"expected one or more \[\[obstacle\]\] "),
    ("", r"expected one or more \[\[obstacle\]\] tables, got none"),
    ("radius = 3\n", r"unknown top-level key 'radius'"),
    ("[[obstacle]\n", r"not valid TOML"),
])
def test_bad_files_are_refused_in_one_line_naming_obstacle_and_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ObstacleFileError, match=message) as info:
        load_obstacles(path, 2)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_quaternion_rules_in_3d(tmp_path):
    base = "[[obstacle]]\ncenter = [0, 0, 1]\naxes = [1, 2, 3]\n"
    with pytest.raises(ObstacleFileError, match=r"quaternion: expected a unit quaternion \[w, x, "
                                                r"y, z\] \(scalar first"):
        load_obstacles(write(tmp_path, base + "quaternion = [1, 0, 0, 1]\n"), 3)
    with pytest.raises(ObstacleFileError, match=r"angle: expected no angle for d = 3"):
        load_obstacles(write(tmp_path, base + "angle = 0.1\n"), 3)


def test_a_missing_file_is_bad_input(tmp_path):
    with pytest.raises(ObstacleFileError, match="obstacle file"):
        load_obstacles(tmp_path / "nothing.toml", 2)


def test_the_documented_example_loads(tmp_path):
    doc = (Path(__file__).resolve().parents[2] / "docs" / "problem_format.md").read_text()
    text = re.search(r"## Obstacle files.*?```toml\n(.*?)```", doc, re.S).group(1)
    first, second = load_obstacles(write(tmp_path, text), 2)
    assert first.moving and first.safety == 1.2 and not second.moving
