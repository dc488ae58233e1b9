"""Speed of the bindings, timed from Python (medians of 5), with the peers in
the same run:

1. `abins.solve` least squares on 1 M samples of 24 readings (the 8-triad
   cube of the Rust benchmark `least_squares_24`, its same per-sample
   work), against that criterion benchmark's median, which is read from
   target/criterion when it has been run:
       cargo bench -p abins-angular-rate --bench solvers -- least_squares_24/batch
2. `abins.strapdown` on pyins's 1 h sine-velocity trajectory (360 000 rate
   samples) against pyins's own integrator on the same data, in this
   process.

    python python/bench/speed.py        # in a venv with abins, pandas and python-ins
"""

import json
import statistics
import time
from pathlib import Path

import numpy as np

import abins

ROOT = Path(__file__).resolve().parents[2]


def median_time(f, runs=5):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cube_corner_triads(half_side_m):
    """The Rust `ArrayGeometry::cube_corner_triads`: eight aligned triads on the cube's corners."""
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return abins.Geometry.from_triads(corners * half_side_m, np.repeat(np.eye(3)[None], 8, axis=0))


def solve_speed():
    g = cube_corner_triads(0.03)
    n = 1_000_000
    rng = np.random.default_rng(1)
    t = np.arange(n) * 1e-3
    omega = np.column_stack([30 + 0.5 * np.sin(t), 5 * np.cos(0.7 * t), -4 + np.sin(1.3 * t)])
    eps = np.column_stack([0.5 * np.cos(t), -3.5 * np.sin(0.7 * t), 1.3 * np.cos(1.3 * t)])
    f = np.array([0.0, 0.0, -9.81])
    r, e = g.positions_m, g.axes
    acc = (f[None, None, :] + np.cross(eps[:, None, :], r[None]) +
           np.cross(omega[:, None, :], np.cross(omega[:, None, :], r[None])))
    readings = np.einsum("nij,ij->ni", acc, e) + rng.normal(0, 1e-3, (n, len(g)))
    readings = np.ascontiguousarray(readings)
    secs = median_time(lambda: abins.solve(g, readings, dt_s=1e-3, solver="lsq", initial_rate=omega[0]))
    lean = median_time(lambda: abins.solve(g, readings, dt_s=1e-3, solver="lsq", initial_rate=omega[0],
                                           covariance=False))
    out = {"samples": n, "python_s": secs, "python_ns_per_sample": secs / n * 1e9,
           "python_without_covariance_ns_per_sample": lean / n * 1e9}
    est = ROOT / "target" / "criterion" / "least_squares_24" / "batch" / "new" / "estimates.json"
    bench = ROOT / "target" / "criterion" / "least_squares_24" / "batch" / "new" / "benchmark.json"
    if est.exists() and bench.exists():
        median_ns = json.loads(est.read_text())["median"]["point_estimate"]
        batch = json.loads(bench.read_text())["throughput"]["Elements"]
        out["rust_ns_per_sample"] = median_ns / batch
        out["ratio"] = out["python_ns_per_sample"] / out["rust_ns_per_sample"]
        out["ratio_without_covariance"] = out["python_without_covariance_ns_per_sample"] / out["rust_ns_per_sample"]
    return out


def strapdown_speed():
    from pyins import sim, strapdown
    ref, imu = sim.generate_sine_velocity_motion(0.01, 3600, [55, 37, 1500], [5, -3, 0.2],
                                                 velocity_change_amplitude=1, sensor_type="rate")
    ours = imu.copy()
    ours.index.name = "time"

    def pyins_run():
        strapdown.Integrator(ref.iloc[0]).integrate(strapdown.compute_increments_from_imu(imu, "rate"))

    pyins_run()  # numba's compilation is not timed
    py_s = median_time(pyins_run)
    ab_s = median_time(lambda: abins.strapdown(ours, ref.iloc[0], gravity_model="linear-height"))
    return {"rows": len(imu), "pyins_s": py_s, "abins_s": ab_s, "abins_over_pyins": ab_s / py_s}


if __name__ == "__main__":
    print(json.dumps({"solve_lsq_24": solve_speed(), "strapdown_1h": strapdown_speed()}, indent=2))
