"""Nothing leaks: 10 000 calls of each binding hold the process's memory flat."""

import gc

import numpy as np
import pytest

import abins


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
def test_ten_thousand_calls_hold_memory_flat(triads_log):
    g = abins.Geometry.from_mcap(triads_log)
    data = abins.read_log(triads_log)
    readings = np.ascontiguousarray(data["readings_mps2"][:50])
    prior = data["gyro_b_rad_s"][0]
    bad = np.zeros((5, 23))
    imu = {"time": np.arange(20) * 0.01, **{c: np.zeros(20) for c in
                                              ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y"]},
           "accel_z": np.full(20, -9.8)}
    init = {"lat": 55.0, "lon": 37.0, "roll": 0.0, "pitch": 0.0, "heading": 0.0}

    def failing():
        try:
            abins.solve(g, bad, dt_s=0.01)
        except abins.ConfigError:
            pass

    calls = {
        "solve": lambda: abins.solve(g, readings, dt_s=0.005, solver="lsq", initial_rate=prior),
        "solve (smoothed recursive)": lambda: abins.solve(g, readings, dt_s=0.005, initial_rate=prior),
        "crb": lambda: abins.crb(g, readings[:2, :3], [0.01] * 24),
        "strapdown": lambda: abins.strapdown(imu, init),
        "geometry": lambda: abins.Geometry(g.positions_m, g.axes).positions_m,
        "an error": failing,
    }
    # One page of slack per 100 calls would be 40 KB/100 calls: far below
    # what a leaked array a call (≥ 1 KB here) would add over 10 000.
    for name, call in calls.items():
        growth = grows(call)
        assert growth < 2 * 2**20, f"{name}: {growth / 2**20:.1f} MiB over 10 000 calls"
