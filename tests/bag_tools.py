"""A log written as a ROS 2 bag with rosbags, in ROS's frames (ENU world, FLU body), for the tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

_T_NE = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_T_BF = np.diag([1.0, -1.0, -1.0])


def _R_nb(phi: float, theta: float, psi: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()


def write_bag(folder: Path, t: np.ndarray, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray,
              odometry: str = "/auv/odom", wrench: str = "/auv/wrench") -> Path:
    """t (s), eta, nu, tau (NED, FRD) as nav_msgs/Odometry and geometry_msgs/WrenchStamped in ENU/FLU."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    from scipy.spatial.transform import Rotation

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Vector3, Point, Quaternion = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Point"], \
        T["geometry_msgs/msg/Quaternion"]
    Odometry, WrenchStamped = T["nav_msgs/msg/Odometry"], T["geometry_msgs/msg/WrenchStamped"]
    with Writer(folder, version=8) as writer:
        c_odom = writer.add_connection(odometry, Odometry.__msgtype__, typestore=ts)
        c_wrench = writer.add_connection(wrench, WrenchStamped.__msgtype__, typestore=ts)
        for k in range(t.size):
            ns = int(round((100.0 + t[k]) * 1e9))
            header = Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="odom")
            p = _T_NE @ eta[:3, k]
            q = Rotation.from_matrix(_T_NE @ _R_nb(*eta[3:, k]) @ _T_BF).as_quat()
            v, w = _T_BF @ nu[:3, k], _T_BF @ nu[3:, k]
            odom = Odometry(
                header=header, child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](position=Point(x=p[0], y=p[1], z=p[2]),
                                                     orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])),
                    covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=Vector3(x=v[0], y=v[1], z=v[2]),
                                                       angular=Vector3(x=w[0], y=w[1], z=w[2])),
                    covariance=np.zeros(36)))
            f, m = _T_BF @ tau[:3, k], _T_BF @ tau[3:, k]
            wr = WrenchStamped(header=header, wrench=T["geometry_msgs/msg/Wrench"](
                force=Vector3(x=f[0], y=f[1], z=f[2]), torque=Vector3(x=m[0], y=m[1], z=m[2])))
            writer.write(c_odom, ns, ts.serialize_cdr(odom, Odometry.__msgtype__))
            writer.write(c_wrench, ns, ts.serialize_cdr(wr, WrenchStamped.__msgtype__))
    return folder
