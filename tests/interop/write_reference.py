#!/usr/bin/env python3
"""Write a reference MCAP with the official mcap + mcap-ros2-support writer.

    python write_reference.py OUT.mcap

Contents (ideal readings of the motion in reference_motion.py):
  * /imu_array/imu1 .. /imu_array/imu8: sensor_msgs/msg/Imu of the
    MIMU4444 geometry (fixtures/geometry/mimu4444.toml), sensor frame;
  * /accel_array: abins_msgs/msg/AccelerometerArray of the six radial
    accelerometers, rho = 0.1 m (fixtures/geometry/six_radial_rho0.1.toml);
  * metadata imu_array_geometry (MIMU4444-style JSON).
"""

import json
import sys

from mcap_ros2.writer import Writer

import reference_motion as rm

SEP = "=" * 80 + "\n"
TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
IMU_SCHEMA = (
    "std_msgs/Header header\n"
    "geometry_msgs/Quaternion orientation\n"
    "float64[9] orientation_covariance\n"
    "geometry_msgs/Vector3 angular_velocity\n"
    "float64[9] angular_velocity_covariance\n"
    "geometry_msgs/Vector3 linear_acceleration\n"
    "float64[9] linear_acceleration_covariance\n"
    + SEP + HEADER + SEP + TIME
    + SEP + "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    + SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
)
# As documented in crates/replay/README.md.
ARRAY_SCHEMA = (
    "std_msgs/Header header\n"
    "float64[] specific_force\n"
    "bool[] saturated\n"
    + SEP + HEADER + SEP + TIME
)


def stamp(ns):
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def vec(v):
    return {"x": v[0], "y": v[1], "z": v[2]}


def main(out):
    with open(out, "wb") as f:
        w = Writer(f)
        imu_schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_SCHEMA)
        array_schema = w.register_msgdef("abins_msgs/msg/AccelerometerArray", ARRAY_SCHEMA)
        geometry = {
            "description": "abins interop reference (MIMU4444 layout, ideal readings)",
            "imus": [
                {"topic": f"/imu_array/imu{k + 1}", "frame_id": f"imu{k + 1}", "position_m": list(p),
                 "array_from_sensor": [list(row) for row in r]}
                for k, (p, r) in enumerate(rm.MIMU_IMUS)
            ],
        }
        # mcap_ros2's Writer has no metadata call; its underlying mcap Writer does.
        w._writer.add_metadata("imu_array_geometry", {"json": json.dumps(geometry)})
        for n in range(rm.N_SAMPLES):
            t_ns = rm.T0_NS + n * rm.DT_NS
            t = n * rm.DT_NS * 1e-9
            om = rm.omega(t)
            for k, (p, r) in enumerate(rm.MIMU_IMUS):
                msg = {
                    "header": {"stamp": stamp(t_ns), "frame_id": f"imu{k + 1}"},
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                    "orientation_covariance": [-1.0] + [0.0] * 8,
                    "angular_velocity": vec(rm.transpose_times(r, om)),
                    "angular_velocity_covariance": [0.0] * 9,
                    "linear_acceleration": vec(rm.transpose_times(r, rm.specific_force(t, p))),
                    "linear_acceleration_covariance": [0.0] * 9,
                }
                w.write_message(f"/imu_array/imu{k + 1}", imu_schema, msg, log_time=t_ns, publish_time=t_ns)
            readings = []
            for e in rm.SIX_RADIAL_AXES:
                r_i = tuple(rm.RHO * x for x in e)
                readings.append(rm.dot(e, rm.specific_force(t, r_i)))
            msg = {
                "header": {"stamp": stamp(t_ns), "frame_id": "array"},
                "specific_force": readings,
                "saturated": [],
            }
            w.write_message("/accel_array", array_schema, msg, log_time=t_ns, publish_time=t_ns)
        w.finish()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
