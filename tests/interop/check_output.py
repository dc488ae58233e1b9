#!/usr/bin/env python3
"""Check an MCAP written by abins with the official reader and ROS 2 decoder.

    python check_output.py FILE.mcap [--topic NAME[=TYPE]]... [--min-messages N]

Checks: the header profile is ros2; every channel is cdr with a ros2msg
schema; every message decodes; every float in every message is finite;
header.stamp (when present) strictly increases per topic and log_time never
decreases; each --topic is present (with schema TYPE if given) and has at
least --min-messages messages (default 1); an abins_geometry metadata record,
if present, is TOML with format = "abins-geometry". Exits non-zero with a
message naming topic and 0-based message index on the first failure.

With --reference-motion, values are checked too: /accel_array
(AccelerometerArray, six radial accelerometers, rho = 0.1 m) and /gyro
(Imu angular_velocity, array frame) must match reference_motion.py at
t = header.stamp - T0 (T0 = 0 for files the Rust test writes), within 1e-9.
"""

import argparse
import math
import sys

try:
    import tomllib
except ImportError:  # Python < 3.11: skip the TOML check
    tomllib = None

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import reference_motion as rm


def floats(value, path=""):
    """Yield (path, float) for every float inside a decoded message."""
    if isinstance(value, float):
        yield path, value
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            yield from floats(v, f"{path}[{i}]")
    elif hasattr(value, "__slots__"):
        for name in value.__slots__:
            yield from floats(getattr(value, name), f"{path}.{name}")
    elif hasattr(value, "__dict__"):
        for name, v in vars(value).items():
            yield from floats(v, f"{path}.{name}")


def check_values(where, topic, decoded, t):
    # Both sides evaluate the same closed form in double precision.
    tol = 1e-9
    if topic == "/accel_array":
        for i, e in enumerate(rm.SIX_RADIAL_AXES):
            expected = rm.dot(e, rm.specific_force(t, tuple(rm.RHO * x for x in e)))
            if abs(decoded.specific_force[i] - expected) > tol:
                fail(f"{where}: specific_force[{i}] = {decoded.specific_force[i]}, expected {expected}")
    elif topic == "/gyro":
        got = decoded.angular_velocity
        for name, expected in zip("xyz", rm.omega(t)):
            if abs(getattr(got, name) - expected) > tol:
                fail(f"{where}: angular_velocity.{name} = {getattr(got, name)}, expected {expected}")


def fail(msg):
    sys.exit(f"check_output: {msg}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file")
    ap.add_argument("--topic", action="append", default=[], help="expected topic, optionally NAME=SCHEMA")
    ap.add_argument("--min-messages", type=int, default=1)
    ap.add_argument("--reference-motion", type=int, metavar="T0_NS", help="check values against reference_motion.py")
    args = ap.parse_args()

    with open(args.file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        if header.profile != "ros2":
            fail(f"{args.file}: profile {header.profile!r}, expected 'ros2'")
        counts, last_stamp, last_log, schemas = {}, {}, {}, {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            topic = channel.topic
            index = counts.get(topic, 0)
            counts[topic] = index + 1
            where = f"{args.file}: topic {topic}, message {index}"
            if channel.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
                fail(f"{where}: encoding {channel.message_encoding!r}/{schema and schema.encoding!r}")
            schemas[topic] = schema.name
            for path, v in floats(decoded):
                if not math.isfinite(v):
                    fail(f"{where}: {path} = {v} is not finite")
            if message.log_time < last_log.get(topic, -1):
                fail(f"{where}: log_time decreases")
            last_log[topic] = message.log_time
            h = getattr(decoded, "header", None)
            if h is not None:
                ns = h.stamp.sec * 1_000_000_000 + h.stamp.nanosec
                if topic in last_stamp and ns <= last_stamp[topic]:
                    fail(f"{where}: header.stamp {ns} ns does not increase (previous {last_stamp[topic]} ns)")
                last_stamp[topic] = ns
                if args.reference_motion is not None:
                    check_values(where, topic, decoded, (ns - args.reference_motion) * 1e-9)
        for meta in reader.iter_metadata():
            if meta.name == "abins_geometry" and tomllib is not None:
                g = tomllib.loads(meta.metadata["toml"])
                if g.get("format") != "abins-geometry":
                    fail(f"{args.file}: abins_geometry metadata has format {g.get('format')!r}")
    for spec in args.topic:
        name, _, ty = spec.partition("=")
        if counts.get(name, 0) < args.min_messages:
            fail(f"{args.file}: topic {name} has {counts.get(name, 0)} messages, expected >= {args.min_messages}")
        if ty and schemas[name] != ty:
            fail(f"{args.file}: topic {name} has schema {schemas[name]}, expected {ty}")
    for topic in sorted(counts):
        print(f"{topic}\t{schemas[topic]}\t{counts[topic]} messages")
    print(f"check_output: {args.file}: OK ({sum(counts.values())} messages)")


if __name__ == "__main__":
    main()
