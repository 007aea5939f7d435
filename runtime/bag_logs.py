"""ROS 1 and ROS 2 bags as logs for identification, read with ``rosbags`` (no ROS needed).

By default the pose and velocities come from the bag's ``nav_msgs/Odometry`` topic and the
force from its ``geometry_msgs/Wrench`` (or ``WrenchStamped``) topic; a small TOML maps other
topics (``docs/identify.md``)::

    odometry = "/auv/odom"          # nav_msgs/Odometry: pose in the world frame, twist in the body frame
    wrench = "/auv/thrust_wrench"   # geometry_msgs/Wrench or WrenchStamped, body frame
    frames = "enu"                  # "enu" (ROS REP 103/105: ENU world, FLU body) or "ned" (NED, FRD)

ROS frames (ENU world, FLU body) are turned into the NED world and FRD body frames the model
uses (Fossen 2021 sec. 2.1): position (y, x, -z), body vectors (x, -y, -z), and the
orientation R_nb = T_ne R_eb(q) T_bf. The force is interpolated linearly onto the odometry's
stamps, which must be uniform.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from auvrac.core.errors import BadInputError

from .log_types import Log, check_time

__all__ = ["read_bag", "euler_zyx", "FRAMES"]

#: World (ENU -> NED) and body (FLU -> FRD) changes of frame.
_T_NE = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_T_BF = np.diag([1.0, -1.0, -1.0])
FRAMES = ("enu", "ned")
_ODOMETRY = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry")
_WRENCH = ("geometry_msgs/msg/Wrench", "geometry_msgs/msg/WrenchStamped", "geometry_msgs/Wrench",
           "geometry_msgs/WrenchStamped")


def _rotation(q) -> np.ndarray:
    """The rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(c) for c in q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def euler_zyx(R: np.ndarray) -> np.ndarray:
    """(phi, theta, psi), rad, of R = Rz(psi) Ry(theta) Rx(phi) (Fossen 2021 eq. 2.18).

    Parameters
    ----------
    R : ndarray (3, 3)
    """
    return np.array([np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(np.clip(R[2, 0], -1.0, 1.0)),
                     np.arctan2(R[1, 0], R[0, 0])])


def _mapping(path: Path, topics: dict | None, reader) -> tuple[str, str, str]:
    topics = dict(topics or {})
    unknown = sorted(set(topics) - {"odometry", "wrench", "frames"})
    if unknown:
        raise BadInputError(f"bag topic map: unknown key {unknown[0]!r}", "use odometry, wrench and frames")
    frames = topics.get("frames", "enu")
    if frames not in FRAMES:
        raise BadInputError(f"bag topic map: frames = {frames!r}", f"give one of {', '.join(FRAMES)}")
    types = {c.topic: c.msgtype for c in reader.connections}

    def pick(key: str, kinds: tuple) -> str:
        if key in topics:
            if topics[key] not in types:
                raise BadInputError(f"{path}: no topic {topics[key]!r}", f"the bag has {', '.join(sorted(types))}")
            return topics[key]
        found = [t for t, m in types.items() if m in kinds]
        if not found:
            raise BadInputError(f"{path}: no {kinds[0]} topic", f"name the {key} topic in the topic map "
                                f"(the bag has {', '.join(f'{t} ({m})' for t, m in sorted(types.items()))})")
        return sorted(found)[0]

    return pick("odometry", _ODOMETRY), pick("wrench", _WRENCH), frames


def _stamp(msg, bag_ns: int) -> float:
    header = getattr(msg, "header", None)
    if header is not None and (header.stamp.sec or header.stamp.nanosec):
        return header.stamp.sec + 1e-9 * header.stamp.nanosec
    return 1e-9 * bag_ns


def _odometry(msg, frames: str) -> tuple[np.ndarray, np.ndarray]:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    position, linear, angular = np.array([p.x, p.y, p.z]), np.array([v.x, v.y, v.z]), np.array([w.x, w.y, w.z])
    R = _rotation((q.x, q.y, q.z, q.w))
    if frames == "enu":
        position, R = _T_NE @ position, _T_NE @ R @ _T_BF
        linear, angular = _T_BF @ linear, _T_BF @ angular
    return np.r_[position, euler_zyx(R)], np.r_[linear, angular]


def read_bag(path: str | os.PathLike, topics: dict | None = None) -> Log:
    """A ROS 1 (``.bag``) or ROS 2 (a folder with ``metadata.yaml``) bag as a :class:`~auvrac.runtime.logs.Log`.

    Parameters
    ----------
    path : path
    topics : dict, optional
        ``odometry``, ``wrench`` (topic names) and ``frames`` (``enu`` or ``ned``).

    Returns
    -------
    Log

    Raises
    ------
    BadInputError
        When rosbags is missing, the bag cannot be read, a topic is missing, or the odometry's stamps
        are not uniform.
    """
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:
        raise BadInputError("reading a bag needs rosbags, which is not installed",
                            "pip install 'auvrac[logs]' (or pip install rosbags)") from exc
    path = Path(path)
    try:
        reader = AnyReader([path])
        reader.open()
    except Exception as exc:                     # rosbags raises its own errors for every kind of bad bag
        raise BadInputError(f"{path} cannot be read as a bag ({type(exc).__name__}: {exc})",
                            "give a ROS 1 .bag file or a ROS 2 bag folder") from None
    try:
        odometry, wrench, frames = _mapping(path, topics, reader)
        samples: dict[str, list] = {odometry: [], wrench: []}
        chosen = [c for c in reader.connections if c.topic in samples]
        for connection, bag_ns, raw in reader.messages(connections=chosen):
            msg = reader.deserialize(raw, connection.msgtype)
            samples[connection.topic].append((_stamp(msg, bag_ns), msg))
    finally:
        reader.close()
    if not samples[odometry] or not samples[wrench]:
        raise BadInputError(f"{path}: {odometry if not samples[odometry] else wrench} has no messages",
                            "give a bag with both the odometry and the wrench recorded")
    t = np.array([s for s, _ in samples[odometry]])
    eta, nu = (np.stack(x, axis=1) for x in zip(*(_odometry(m, frames) for _, m in samples[odometry]), strict=True))
    check_time(path, t)
    t_w = np.array([s for s, _ in samples[wrench]])
    raw = [getattr(m, "wrench", m) for _, m in samples[wrench]]
    forces = np.array([[w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z] for w in raw]).T
    if frames == "enu":
        forces = np.vstack([_T_BF @ forces[:3], _T_BF @ forces[3:]])
    tau = np.stack([np.interp(t, t_w, row) for row in forces])
    eta[5] = np.unwrap(eta[5])                             # the heading continuous across +-180 deg
    digest = hashlib.sha256()
    for f in sorted(p for p in ([path] if path.is_file() else path.rglob("*")) if p.is_file()):
        digest.update(f.read_bytes())
    return Log(t - t[0], eta, nu, tau, str(path), digest.hexdigest())
