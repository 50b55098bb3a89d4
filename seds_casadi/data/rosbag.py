"""Demos recorded as ROS bags (ROS 1 ``.bag`` files and rosbag2 folders), read with the
``rosbags`` library: no ROS installation is needed (the ``rosbag`` extra,
``pip install 'seds_casadi[rosbag]'``).

One topic of ``geometry_msgs/msg/PoseStamped``, ``PointStamped`` or ``TransformStamped``
messages gives the positions; each message's header stamp gives its time, relative to the
first message of its demo.  A bag is one demo, or several when ``split_gap`` is given (a new
demo starts after a gap in the stamps longer than ``split_gap`` seconds).  Velocities are
finite differences of the positions (:meth:`~seds_casadi.data.demos.Demo.from_positions`), as
for a csv file without ``dx`` columns.  Layout and keys: docs/problem_format.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.exceptions import InputError
from ..core.extras import require
from ..core.fileio import check_path_text
from ..core.params import Nothing, Real, Subset, Text, check
from ..core.types import ArrayLike, PathLike
from .demos import Demo, Demos, resolve_target, warn_far_endpoints

POSITION_FIELDS = {
    "geometry_msgs/msg/PoseStamped": ("pose", "position"),
    "geometry_msgs/msg/PointStamped": ("point",),
    "geometry_msgs/msg/TransformStamped": ("transform", "translation"),
}
"""Message type -> the attributes that lead from a message to its ``x, y, z``."""
AXES = ("x", "y", "z")
ROS1_SUFFIX = ".bag"
ROS2_METADATA = "metadata.yaml"
NS = 1_000_000_000


# ------------------------------------------------------------------ finding the bags
def is_bag(path: Path) -> bool:
    """A ROS 1 bag file, or a rosbag2 folder (one holding ``metadata.yaml``)."""
    return (path.is_file() and path.suffix == ROS1_SUFFIX) or (path / ROS2_METADATA).is_file()


def bag_paths(path: PathLike) -> list[Path]:
    """The bags ``path`` names: itself if it is a bag, else the bags in it, sorted by name.

    Raises
    ------
    InputError
        ``path`` does not exist, or is neither a bag nor a folder holding bags.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: expected a ROS bag or a folder of bags, got no such file or folder")
    if is_bag(path):
        return [path]
    bags = sorted(p for p in path.iterdir() if is_bag(p)) if path.is_dir() else []
    if not bags:
        raise InputError(f"{path}: expected a ROS bag (a .bag file or a rosbag2 folder with "
                         f"{ROS2_METADATA}) or a folder of them, got "
                         f"{'a folder without bags' if path.is_dir() else 'another kind of file'}")
    return bags


# ------------------------------------------------------------------ reading one topic
def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _connections(reader, bag: Path, topic: str) -> list:
    """The bag's connections on ``topic``, all of one readable message type."""
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        topics = sorted({c.topic for c in reader.connections})
        import difflib

        close = difflib.get_close_matches(topic, topics, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise InputError(f"{bag}: topic {topic!r} is not in the bag{hint}; expected one of "
                         f"{', '.join(map(repr, topics)) or 'its topics, got none'}")
    types = sorted({c.msgtype for c in conns})
    if len(types) > 1 or types[0] not in POSITION_FIELDS:
        raise InputError(f"{bag}: topic {topic!r}: expected messages of type "
                         f"{', '.join(POSITION_FIELDS)}, got {', '.join(types)}")
    return conns


def _position(msg, msgtype: str) -> tuple[float, float, float]:
    for name in POSITION_FIELDS[msgtype]:
        msg = getattr(msg, name)
    return msg.x, msg.y, msg.z


def _frame(msg) -> str:
    child = getattr(msg, "child_frame_id", None)
    return msg.header.frame_id + (f" -> {child}" if child is not None else "")


def read_topic(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray, set]:
    """The messages of one topic in a bag, in the order recorded.

    Returns
    -------
    stamps : ndarray of int64, shape (n_messages,)
        Header stamps in nanoseconds.
    positions : ndarray, shape (n_messages, 3)
        ``x, y, z`` of each message.
    frames : set of str
        The header frames (``frame -> child`` for transforms).

    Raises
    ------
    InputError
        The bag cannot be read, the topic is missing, or its messages cannot be read.
    """
    highlevel = require("rosbag", "rosbags.highlevel")
    typesys = require("rosbag", "rosbags.typesys")
    stamps, positions, frames = [], [], set()
    try:
        # bags without message definitions (older rosbag2) are read with the standard types
        with highlevel.AnyReader([bag], default_typestore=typesys.get_typestore(typesys.Stores.LATEST)
                                 ) as reader:
            conns = _connections(reader, bag, topic)
            for conn, _, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                stamps.append(msg.header.stamp.sec * NS + msg.header.stamp.nanosec)
                positions.append(_position(msg, conn.msgtype))
                frames.add(_frame(msg))
    except highlevel.AnyReaderError as exc:
        raise InputError(f"{bag}: topic {topic!r}: cannot read the bag ({_first_line(exc)})") from None
    return np.array(stamps, dtype=np.int64), np.array(positions, dtype=float).reshape(-1, 3), frames


# ------------------------------------------------------------------ demos from stamps
def check_stamps(stamps: np.ndarray, where: str) -> None:
    """Refuse header stamps that do not strictly increase in the order recorded.

    Parameters
    ----------
    stamps : ndarray of int64, shape (n_messages,)
    where : str
        ``"BAG: topic 'T'"``, for the message.
    """
    if len(stamps) < 2:
        raise InputError(f"{where}: expected at least 2 messages, got {len(stamps)}")
    steps = np.diff(stamps)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0)) + 1
        raise InputError(f"{where}: expected header stamps increasing in the order recorded, got "
                         f"message {i} at {(stamps[i] - stamps[0]) / NS:.9g} s after message {i - 1} "
                         f"at {(stamps[i - 1] - stamps[0]) / NS:.9g} s (from the first stamp)")


def split_at_gaps(stamps: np.ndarray, split_gap: float | None) -> list[slice]:
    """The demos of one bag: slices of its messages, cut where consecutive stamps are more
    than ``split_gap`` seconds apart (one slice for all when ``split_gap`` is None).

    >>> split_at_gaps(np.array([0, 1, 2, 10, 11]) * NS, 5.0)
    [slice(0, 3, None), slice(3, 5, None)]
    """
    if split_gap is None:
        return [slice(0, len(stamps))]
    cuts = (np.flatnonzero(np.diff(stamps) > split_gap * NS) + 1).tolist()
    edges = [0, *cuts, len(stamps)]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def bag_demos(stamps: np.ndarray, positions: np.ndarray, columns: list[int], split_gap: float | None,
              where: str) -> list[Demo]:
    """The demos of one bag's messages (stamps checked, split, times from each demo's start).

    Parameters
    ----------
    stamps : ndarray of int64, shape (n_messages,)
    positions : ndarray, shape (n_messages, 3)
    columns : list of int
        The axes kept (0, 1, 2 for x, y, z).
    split_gap : float or None
        Seconds.
    where : str
        ``"BAG: topic 'T'"``, for the messages.
    """
    check_stamps(stamps, where)
    demos = []
    for j, part in enumerate(split_at_gaps(stamps, split_gap)):
        times = (stamps[part] - stamps[part][0]) / NS
        if len(times) < 2:
            raise InputError(f"{where}: split_gap {split_gap:g} s leaves demo {j} with 1 message "
                             f"(at {(stamps[part][0] - stamps[0]) / NS:.9g} s); expected at least 2")
        demos.append(Demo.from_positions(positions[part][:, columns], times))
    return demos


def load_rosbag(path: PathLike, topic: str, axes: list[str] | tuple[str, ...] = AXES,
                split_gap: float | None = None, target: ArrayLike | None = None) -> Demos:
    """Load demos from a ROS bag or a folder of bags (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
        A ROS 1 ``.bag`` file, a rosbag2 folder, or a folder holding such bags (one demo per bag
        unless ``split_gap`` splits them).
    topic : str
        The topic of the positions.
    axes : sequence of str
        The position fields kept, from ``"x"``, ``"y"``, ``"z"`` (default all three).
    split_gap : float, optional
        Seconds: a gap in a bag's stamps longer than this starts a new demo.
    target : array_like, shape (n_dims,), optional
        The attractor (default: the mean of the demos' last points).

    Returns
    -------
    Demos

    Raises
    ------
    InputError
        Naming the bag and the topic: a missing topic, messages of another type or that
        cannot be read, stamps out of order, more than one frame.
    """
    check_path_text(path, "ROS bag")  # a bag may be large and a folder: no size limit here
    path = Path(path)
    check("topic", topic, Text())
    check("axes", axes, Subset(AXES))
    check("split_gap", split_gap, (Nothing(), Real(0, strict=True)))
    columns = [AXES.index(a) for a in axes]
    demos, frames = [], {}
    for bag in bag_paths(path):
        stamps, positions, bag_frames = read_topic(bag, topic)
        demos += bag_demos(stamps, positions, columns, split_gap, f"{bag}: topic {topic!r}")
        frames.update(dict.fromkeys(sorted(bag_frames), bag))
    if len(frames) > 1:
        raise InputError(f"{path}: topic {topic!r}: expected positions in one frame, got "
                         + ", ".join(f"{f!r} ({b.name})" for f, b in frames.items()))
    meta = {"source": str(path), "topic": topic, "axes": list(axes), "frame": next(iter(frames))}
    try:
        out = Demos(tuple(demos), resolve_target(target, demos), path.stem, meta)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    warn_far_endpoints(out, given=target is not None, source=str(path))
    return out
