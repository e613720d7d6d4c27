"""Writes a robot's drive as a rosbag2 recording in MCAP, the way ROS 2 tools do, for
`crates/cli/tests/real_files.rs`; and the same drive as terrawatt's telemetry CSV.

Usage: python scripts/write_bag.py OUT_DIR

With the official `mcap` and `mcap-ros2-support` writers (ROS 2 message definitions as rosbag2
stores them, CDR, zstd-compressed chunks): `sensor_msgs/msg/BatteryState` on /battery (current
negative while discharging, float32 as in the message), `nav_msgs/msg/Odometry` on /odom,
`tf2_msgs/msg/TFMessage` on /tf (map -> base_link, plus an unrelated odom -> base_link),
`geometry_msgs/msg/PoseStamped` on /pose, and
`std_msgs/msg/Float32` voltage and current on /voltage and /current, all stamped at the same
instants (100 ms apart, with a 3 s gap in the middle). Beside it, `drive.csv`: the same samples
as t_s,x_m,y_m,voltage_v,current_a in the ROS world frame (the float32 values as the bag holds
them), for `terrawatt measure --telemetry ... --ros-frame`. And `rosbags_run/`: the same
BatteryState and Odometry written by `rosbags` as a rosbag2 directory with MCAP storage
(`metadata.yaml` beside the `.mcap`, the layout `ros2 bag record` makes), its message
definitions and CDR from rosbags' ROS 2 Humble type store. And `empty.mcap`: the /battery and
/odom topics with no message. Dev and test tool only.
"""

import math
import sys
from pathlib import Path

import numpy as np
from mcap_ros2.writer import Writer

HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
TIME = "int32 sec\nuint32 nanosec\n"
SEP = "=" * 80 + "\n"


def msgdef(main: str, deps: dict) -> str:
    return main + "".join(f"{SEP}MSG: {name}\n{text}" for name, text in deps.items())


POSE_DEPS = {
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
}
BATTERY = msgdef(
    "std_msgs/Header header\nfloat32 voltage\nfloat32 temperature\nfloat32 current\nfloat32 charge\n"
    "float32 capacity\nfloat32 design_capacity\nfloat32 percentage\nuint8 power_supply_status\n"
    "uint8 power_supply_health\nuint8 power_supply_technology\nbool present\nfloat32[] cell_voltage\n"
    "float32[] cell_temperature\nstring location\nstring serial_number\n",
    {"std_msgs/Header": HEADER, "builtin_interfaces/Time": TIME},
)
ODOM = msgdef(
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist\n",
    {
        "std_msgs/Header": HEADER,
        "builtin_interfaces/Time": TIME,
        "geometry_msgs/PoseWithCovariance": "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
        **POSE_DEPS,
        "geometry_msgs/TwistWithCovariance": "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
        "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
        "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    },
)
TF = msgdef(
    "geometry_msgs/TransformStamped[] transforms\n",
    {
        "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        "std_msgs/Header": HEADER,
        "builtin_interfaces/Time": TIME,
        "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
        "geometry_msgs/Quaternion": POSE_DEPS["geometry_msgs/Quaternion"],
    },
)
FLOAT32 = "float32 data\n"


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(3)
    rows = []
    with open(out / "run.mcap", "wb") as f:
        w = Writer(f)
        battery = w.register_msgdef("sensor_msgs/msg/BatteryState", BATTERY)
        odom = w.register_msgdef("nav_msgs/msg/Odometry", ODOM)
        tf = w.register_msgdef("tf2_msgs/msg/TFMessage", TF)
        f32 = w.register_msgdef("std_msgs/msg/Float32", FLOAT32)
        pose_stamped = w.register_msgdef(
            "geometry_msgs/msg/PoseStamped",
            msgdef("std_msgs/Header header\ngeometry_msgs/Pose pose\n",
                   {"std_msgs/Header": HEADER, "builtin_interfaces/Time": TIME, **POSE_DEPS}),
        )
        k = 0
        for i in range(260):
            if 130 <= i < 160:
                continue  # a 3 s gap: no messages at all
            ns = 1_000_000_000 + i * 100_000_000
            t = ns / 1e9
            # A drive across the 20 m x 10 m map (origin 3, -2): along x, drifting in y.
            x = 3.0 + 0.5 + 0.07 * i
            y = -2.0 + 2.0 + 0.02 * i + 0.3 * math.sin(i / 15.0)
            yaw = math.atan2(0.02, 0.07)
            voltage = float(np.float32(24.0 - 0.002 * i))
            current = float(np.float32(6.0 + 2.0 * math.sin(i / 9.0) + rng.normal(0, 0.2)))
            stamp = {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}
            header = {"stamp": stamp, "frame_id": "map"}
            quat = {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}
            w.write_message(
                "/battery", battery,
                {"header": {"stamp": stamp, "frame_id": "battery"}, "voltage": voltage, "current": -current,
                 "temperature": 25.0, "charge": 10.0, "capacity": 20.0, "design_capacity": 20.0, "percentage": 0.5,
                 "power_supply_status": 2, "power_supply_health": 1, "power_supply_technology": 2, "present": True,
                 "cell_voltage": [voltage / 6] * 6, "cell_temperature": [], "location": "slot0", "serial_number": "X1"},
                log_time=ns + 5_000_000, publish_time=ns, sequence=k,
            )
            w.write_message(
                "/odom", odom,
                {"header": header, "child_frame_id": "base_link",
                 "pose": {"pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": quat}, "covariance": [0.0] * 36},
                 "twist": {"twist": {"linear": {"x": 0.7, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
                           "covariance": [0.0] * 36}},
                log_time=ns + 7_000_000, publish_time=ns, sequence=k,
            )
            w.write_message(
                "/tf", tf,
                {"transforms": [
                    {"header": {"stamp": stamp, "frame_id": "odom"}, "child_frame_id": "base_link",
                     "transform": {"translation": {"x": 99.0, "y": 99.0, "z": 0.0}, "rotation": quat}},
                    {"header": header, "child_frame_id": "base_link",
                     "transform": {"translation": {"x": x, "y": y, "z": 0.0}, "rotation": quat}},
                ]},
                log_time=ns + 6_000_000, publish_time=ns, sequence=k,
            )
            w.write_message(
                "/pose", pose_stamped,
                {"header": header, "pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": quat}},
                log_time=ns + 8_000_000, publish_time=ns, sequence=k,
            )
            # Float topics have no header: their log time is the sample time.
            w.write_message("/voltage", f32, {"data": voltage}, log_time=ns, publish_time=ns, sequence=k)
            w.write_message("/current", f32, {"data": -current}, log_time=ns, publish_time=ns, sequence=k)
            rows.append((t, x, y, voltage, current))
            k += 1
        w.finish()
    write_rosbags(out / "rosbags_run", rows)
    write_empty(out / "empty.mcap")
    with open(out / "drive.csv", "w") as f:
        f.write("t_s,x_m,y_m,voltage_v,current_a\n")
        for r in rows:
            f.write(",".join(repr(v) for v in r) + "\n")


def write_empty(path: Path) -> None:
    """A recording whose /battery and /odom topics exist but carry no message."""
    from mcap.writer import Writer as McapWriter

    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start(profile="ros2", library="terrawatt test")
        for topic, name, text in (("/battery", "sensor_msgs/msg/BatteryState", BATTERY), ("/odom", "nav_msgs/msg/Odometry", ODOM)):
            schema = w.register_schema(name=name, encoding="ros2msg", data=text.encode())
            w.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
        w.finish()


def write_rosbags(path: Path, rows) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer as BagWriter
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Battery, Odometry = T["sensor_msgs/msg/BatteryState"], T["nav_msgs/msg/Odometry"]
    Pose, Point, Quat = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
    PoseCov, TwistCov = T["geometry_msgs/msg/PoseWithCovariance"], T["geometry_msgs/msg/TwistWithCovariance"]
    Twist, Vec3 = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/Vector3"]
    with BagWriter(path, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        battery = w.add_connection("/battery", Battery.__msgtype__, typestore=ts)
        odom = w.add_connection("/odom", Odometry.__msgtype__, typestore=ts)
        for t, x, y, voltage, current in rows:
            ns = round(t * 1e9)
            stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            b = Battery(
                header=Header(stamp=stamp, frame_id="battery"), voltage=voltage, temperature=25.0, current=-current,
                charge=10.0, capacity=20.0, design_capacity=20.0, percentage=0.5, power_supply_status=2,
                power_supply_health=1, power_supply_technology=2, present=True,
                cell_voltage=np.full(6, voltage / 6, dtype=np.float32), cell_temperature=np.zeros(0, dtype=np.float32),
                location="slot0", serial_number="X1",
            )
            w.write(battery, ns + 5_000_000, ts.serialize_cdr(b, Battery.__msgtype__))
            o = Odometry(
                header=Header(stamp=stamp, frame_id="map"), child_frame_id="base_link",
                pose=PoseCov(pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)),
                             covariance=np.zeros(36)),
                twist=TwistCov(twist=Twist(linear=Vec3(x=0.7, y=0.0, z=0.0), angular=Vec3(x=0.0, y=0.0, z=0.0)),
                               covariance=np.zeros(36)),
            )
            w.write(odom, ns + 7_000_000, ts.serialize_cdr(o, Odometry.__msgtype__))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
