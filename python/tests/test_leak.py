"""Nothing leaks: 10 000 calls of each binding hold the process's memory flat."""

import gc
import sys
from pathlib import Path

import numpy as np
import pytest

import abins

ROOT = Path(__file__).resolve().parents[2]


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def grows(call, n=10_000, warm=1_000):
    for _ in range(warm):
        call()
    gc.collect()
    before = rss_bytes()
    for _ in range(n):
        call()
    gc.collect()
    return rss_bytes() - before


@pytest.mark.skipif(not __import__("os").path.exists("/proc/self/statm"), reason="needs /proc")
def test_ten_thousand_calls_hold_memory_flat(triads_log, tmp_path):
    g = abins.Geometry.from_mcap(triads_log)
    data = abins.read_log(triads_log)
    readings = np.ascontiguousarray(data["readings_mps2"][:50])
    prior = data["gyro_b_rad_s"][0]
    bad = np.zeros((5, 23))
    imu = {"time": np.arange(20) * 0.01, **{c: np.zeros(20) for c in
                                              ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y"]},
           "accel_z": np.full(20, -9.8)}
    init = {"lat": 55.0, "lon": 37.0, "roll": 0.0, "pitch": 0.0, "heading": 0.0}
    # A 20-sample CSV log of the six radial accelerometers at rest.
    six = abins.Geometry.from_toml(ROOT / "fixtures" / "geometry" / "six_radial_rho0.1.toml")
    log = tmp_path / "tiny.csv"
    rows = [f"{k * 0.01}," + ",".join(f"{-9.8 * a[2]}" for a in six.axes) for k in range(20)]
    log.write_text("time," + ",".join(f"a{i}" for i in range(6)) + "\n" + "\n".join(rows) + "\n")

    def failing():
        try:
            abins.solve(g, bad, dt_s=0.01)
        except abins.ConfigError:
            pass

    calls = {
        "solve": lambda: abins.solve(g, readings, dt_s=0.005, solver="lsq", initial_rate=prior),
        "solve (smoothed recursive)": lambda: abins.solve(g, readings, dt_s=0.005, initial_rate=prior),
        "crb": lambda: abins.crb(g, readings[:2, :3], [0.01] * 24),
        "bounds": lambda: abins.bounds(0.1),
        "strapdown": lambda: abins.strapdown(imu, init),
        "geometry": lambda: abins.Geometry(g.positions_m, g.axes).positions_m,
        "read_log": lambda: abins.read_log(log, six.path),
        "replay": lambda: abins.replay(log, six, lat=50, lon=10, quiet=True, as_frame=False),
        "an error": failing,
    }
    held = [g, readings, prior, bad, six]
    refs = [sys.getrefcount(x) for x in held]
    for name, call in calls.items():
        growth = grows(call)
        # 10 000 calls: 256 KiB is 26 bytes a call, less than any array,
        # tuple or dict a call could leave behind.
        assert growth < 256 * 2**10, f"{name}: {growth / 2**10:.0f} KiB over 10 000 calls"
    # No reference to an argument left behind either.
    assert [sys.getrefcount(x) for x in held] == refs
