"""Demos from ROS bags: the tests write their own bags (ROS 2 and ROS 1) with rosbags' writers."""

import sys
from pathlib import Path

import numpy as np
import pytest

from seds_casadi.app.cli import main
from seds_casadi.core.exceptions import InputError, ProblemFileError
from seds_casadi.data.rosbag import NS, check_stamps, load_rosbag, split_at_gaps
from seds_casadi.io.problem_file import load_problem_data, parse_problem
from tests.io.test_problem_file import write

pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

POSE, POINT, TRANSFORM = (f"geometry_msgs/msg/{t}" for t in ("PoseStamped", "PointStamped",
                                                              "TransformStamped"))
T0 = 1_700_000_000 * NS  # stamps of today's clocks: the times must stay exact relative to them


def _message(store, msgtype: str, stamp: int, p, frame: str = "world"):
    t = store.types
    header = t["std_msgs/msg/Header"]
    kwargs = {"seq": 0} if "seq" in header.__dataclass_fields__ else {}
    header = header(stamp=t["builtin_interfaces/msg/Time"](sec=stamp // NS, nanosec=stamp % NS),
                    frame_id=frame, **kwargs)
    x, y, z = map(float, p)
    if msgtype == POINT:
        return t[POINT](header=header, point=t["geometry_msgs/msg/Point"](x=x, y=y, z=z))
    if msgtype == TRANSFORM:
        return t[TRANSFORM](header=header, child_frame_id="tool", transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
            rotation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
    return t[POSE](header=header, pose=t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))


def write_bag(path: Path, stamps, positions, msgtype=POSE, topic="/pose", frames=None, raw=None,
              storage=StoragePlugin.SQLITE3) -> Path:
    """A ROS 2 bag (a folder) or, for a ``.bag`` path, a ROS 1 bag; ``raw`` replaces the data."""
    ros1 = path.suffix == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.LATEST)
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    frames = frames or ["world"] * len(stamps)
    with (Writer1(path) if ros1 else Writer2(path, version=9, storage_plugin=storage)) as writer:
        conn = writer.add_connection(topic, msgtype, typestore=store)
        for i, (stamp, p) in enumerate(zip(stamps, positions, strict=True)):
            data = raw if raw is not None else serialize(_message(store, msgtype, stamp, p, frames[i]),
                                                         msgtype)
            writer.write(conn, T0 + i, data)  # the bag's receive time: the order recorded
    return path


def _line(n, start, end):
    return np.linspace(start, end, n)


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_folder_of_ros2_bags_is_one_demo_per_bag_with_times_from_the_stamps(tmp_path, storage):
    times = [T0 + k * NS // 10 for k in range(20)]  # 0.1 s apart
    demo0 = _line(20, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0])
    demo1 = _line(20, [-1.0, 1.0, 0.5], [0.0, 0.0, 0.0])
    write_bag(tmp_path / "bags" / "b_second", [t + 5 * NS for t in times], demo1, storage=storage)
    write_bag(tmp_path / "bags" / "a_first", times, demo0, storage=storage)
    (tmp_path / "bags" / "notes.txt").write_text("not a bag")
    demos = load_rosbag(tmp_path / "bags", "/pose")
    assert len(demos.demos) == 2 and demos.n_dims == 3 and demos.name == "bags"
    np.testing.assert_array_equal(demos.demos[0].positions, demo0)  # sorted by name: a_first first
    np.testing.assert_array_equal(demos.demos[1].positions, demo1)
    for demo in demos.demos:  # relative to each demo's first message, exact to the nanosecond
        np.testing.assert_allclose(demo.times, np.arange(20) / 10, rtol=0, atol=1e-12)
    np.testing.assert_allclose(demos.target, 0.0, atol=1e-12)
    assert demos.meta["frame"] == "world" and demos.meta["topic"] == "/pose"


@pytest.mark.parametrize("msgtype", [POINT, TRANSFORM])
def test_a_ros1_bag_split_at_gaps_with_chosen_axes(tmp_path, msgtype):
    stamps = [T0 + k * NS // 100 for k in range(10)] + [T0 + 3 * NS + k * NS // 100 for k in range(15)]
    positions = np.vstack([_line(10, [1.0, 9.0, 2.0], [0.0, 9.0, 0.0]),
                           _line(15, [2.0, 9.0, -1.0], [0.0, 9.0, 0.0])])
    bag = write_bag(tmp_path / "rec.bag", stamps, positions, msgtype=msgtype)
    demos = load_rosbag(bag, "/pose", axes=["z", "x"], split_gap=0.5)
    assert [len(d.times) for d in demos.demos] == [10, 15]
    np.testing.assert_array_equal(demos.demos[1].positions, positions[10:][:, [2, 0]])
    np.testing.assert_allclose(demos.demos[1].times, np.arange(15) / 100, rtol=0, atol=1e-12)
    assert len(load_rosbag(bag, "/pose").demos) == 1  # no split_gap: the bag is one demo


def test_split_and_stamp_checks_are_pure():
    stamps = np.array([0, 1, 2, 9, 10]) * NS
    assert split_at_gaps(stamps, 3.0) == [slice(0, 3), slice(3, 5)]
    assert split_at_gaps(stamps, 7.0) == [slice(0, 5)]
    assert split_at_gaps(stamps, None) == [slice(0, 5)]
    with pytest.raises(InputError, match=r"^b: expected header stamps increasing in the order recorded, "
                                         r"got message 2 at 1 s after message 1 at 1 s"):
        check_stamps(np.array([0, 1, 1]) * NS, "b")
    with pytest.raises(InputError, match=r"^b: expected at least 2 messages, got 1$"):
        check_stamps(np.array([0]), "b")


def test_the_python_api_checks_its_arguments(tmp_path):
    bag = write_bag(tmp_path / "b", [T0, T0 + NS], [[1, 0, 0], [0, 0, 0]])
    with pytest.raises(InputError, match=r"^Expected axes as a non-empty list of distinct values from 'x', "
                                         r"'y', 'z', got \['w'\]$"):
        load_rosbag(bag, "/pose", axes=["w"])
    with pytest.raises(InputError, match=r"^Expected split_gap as None or a finite number > 0, got -1"):
        load_rosbag(bag, "/pose", split_gap=-1.0)


def _bad(tmp_path, name):
    stamps = [T0 + k * NS for k in range(5)]
    pos = _line(5, [1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    if name == "missing topic":
        return write_bag(tmp_path / "b", stamps, pos, topic="/poses"), "/pose"
    if name == "other type":
        store = get_typestore(Stores.LATEST)
        data = store.serialize_cdr(store.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String")
        return write_bag(tmp_path / "b", stamps, pos, msgtype="std_msgs/msg/String", raw=data), "/pose"
    if name == "unreadable":
        return write_bag(tmp_path / "b", stamps, pos, raw=b"\x00\x01\x00\x00abc"), "/pose"
    if name == "unordered":
        return write_bag(tmp_path / "b", [stamps[0], stamps[2], stamps[1], *stamps[3:]], pos), "/pose"
    if name == "two frames":
        return write_bag(tmp_path / "b", stamps, pos, frames=["world"] * 4 + ["base"]), "/pose"
    (tmp_path / "b").mkdir()
    if name == "no bags":
        (tmp_path / "b" / "x.csv").write_text("demo,x1\n")
        return tmp_path / "b", "/pose"
    (tmp_path / "b" / "x.bag").write_bytes(b"not a bag at all")
    return tmp_path / "b" / "x.bag", "/pose"


BAD = [
    ("missing topic", r"b: topic '/pose' is not in the bag \(did you mean '/poses'\?\); expected one of "
                      r"'/poses'$"),
    ("other type", r"b: topic '/pose': expected messages of type geometry_msgs/msg/PoseStamped, "
                   r"geometry_msgs/msg/PointStamped, geometry_msgs/msg/TransformStamped, got "
                   r"std_msgs/msg/String$"),
    ("unreadable", r"b: topic '/pose': cannot read the bag \(.*deserialize 'geometry_msgs/msg/PoseStamped'"),
    ("unordered", r"b: topic '/pose': expected header stamps increasing in the order recorded, got "
                  r"message 2 at 1 s after message 1 at 2 s"),
    ("two frames", r"b: topic '/pose': expected positions in one frame, got 'base' \(b\), 'world' \(b\)$"),
    ("no bags", r"b: expected a ROS bag \(a \.bag file or a rosbag2 folder with metadata\.yaml\) or a "
                r"folder of them, got a folder without bags$"),
    ("corrupt file", r"x\.bag: topic '/pose': cannot read the bag \(File magic is invalid\.\)$"),
]


@pytest.mark.parametrize("name, pattern", BAD, ids=[b[0] for b in BAD])
def test_bad_bags_name_the_bag_and_the_topic(tmp_path, name, pattern):
    bag, topic = _bad(tmp_path, name)
    with pytest.raises(InputError, match=pattern):
        load_rosbag(bag, topic)


PROBLEM = """
[data]
source = "rosbag"
path = "bags"
topic = "/pose"
axes = ["x", "y"]
[model]
n_components = 1
[objective]
kind = "em"
"""


def test_a_problem_file_reads_bags_and_solve_refuses_a_missing_topic_in_one_line(tmp_path, capsys):
    stamps = [T0 + k * NS // 20 for k in range(40)]
    write_bag(tmp_path / "bags" / "one", stamps, _line(40, [1.0, 1.0, 7.0], [0.0, 0.0, 7.0]))
    write_bag(tmp_path / "bags" / "two", stamps, _line(40, [1.0, 0.5, 7.0], [0.0, 0.0, 7.0]))
    demos = load_problem_data(parse_problem(write(tmp_path, PROBLEM)))
    assert len(demos.demos) == 2 and demos.n_dims == 2
    assert main(["solve", str(write(tmp_path, PROBLEM)), "--out", str(tmp_path / "run")]) in (0, 1)
    assert (tmp_path / "run" / "model.json").is_file()
    capsys.readouterr()
    problem = write(tmp_path, PROBLEM.replace('"/pose"', '"/tf"'), "missing.toml")
    assert main(["solve", str(problem), "--out", str(tmp_path / "out")]) == 3
    assert capsys.readouterr().err.strip().splitlines() == [
        f"seds-casadi: error: {problem}: [data]: {tmp_path / 'bags' / 'one'}: topic '/tf' is not in the "
        "bag; expected one of '/pose'"]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("change, pattern", [
    (("topic = \"/pose\"\n", ""), r"\[data\] topic: expected the topic of the positions for source "
                                  r"'rosbag', got nothing"),
    (('axes = ["x", "y"]', 'axes = ["x", "x"]'), r"\[data\] axes: expected a non-empty list of distinct "
                                                 r"values from 'x', 'y', 'z', got \['x', 'x'\]"),
    (('axes = ["x", "y"]', "split_gap = 0"), r"\[data\] split_gap: expected a finite number > 0, got 0"),
    (('"rosbag"', '"npz"'), r"\[data\] topic: expected only with source = 'rosbag', got source = 'npz'"),
])
def test_the_rosbag_keys_are_checked(tmp_path, change, pattern):
    with pytest.raises(ProblemFileError, match=pattern):
        parse_problem(write(tmp_path, PROBLEM.replace(*change)))


def test_without_the_rosbag_extra_the_message_names_it(tmp_path, monkeypatch):
    bag = write_bag(tmp_path / "b", [T0, T0 + NS], [[1, 0, 0], [0, 0, 0]])
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    expected = (r"^\[data\] source = \"rosbag\" \(ROS bag demos\) needs the optional dependency "
                r"'rosbags': pip install 'seds_casadi\[rosbag\]'$")
    with pytest.raises(InputError, match=expected):
        load_rosbag(bag, "/pose")
