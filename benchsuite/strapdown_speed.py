#!/usr/bin/env python3
"""Speed of `abins strapdown` against the peer pyins, in the same run.

On pyins's own 1-hour sine-velocity trajectory (rates at 100 Hz, 360 000
rows), each case RUNS times (default 5), median wall time:

  pyins integrate          pyins's integrator in-process on the DataFrame it
                           generated (numba-compiled; one warm-up run first)
  pyins CSV -> CSV         the same, reading the log with pandas.read_csv and
                           writing the trajectory with DataFrame.to_csv (what
                           a user replaying a file does)
  abins CSV -> CSV         `abins strapdown IMU.csv -o NAV.csv`, end to end in
                           a subprocess (process start, parse, integrate,
                           format, fsync, rename)
                           (each run writes a new file: the last one's is
                           removed first, untimed)
  abins CSV -> MCAP        `abins strapdown IMU.csv -o NAV.mcap`

    python3 benchsuite/strapdown_speed.py     # sets up benchsuite/.venv (pyins) on first use

Env: RUNS=n. Not part of CI: timings depend on the machine and its load;
compare figures from one run. The CSV parser and writer alone: `cargo bench
-p abins-replay --bench csv`.
"""
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from pyins_crosscheck import ensure_venv  # noqa: E402  (the same venv, with pyins)


def median_seconds(runs, f, before=lambda: None):
    """Median wall time of `f` over `runs` calls, `before` run untimed ahead of each."""
    times = []
    for _ in range(runs):
        before()
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ensure_venv(__file__)
    import pandas as pd
    from pyins import sim, strapdown

    runs = int(os.environ.get("RUNS", "5"))
    subprocess.check_call(["cargo", "build", "--release", "-q"], cwd=ROOT)
    abins = str(ROOT / "target" / "release" / "abins")
    ref, imu = sim.generate_sine_velocity_motion(
        0.01, 3600, [55, 37, 1500], [5, -3, 0.2], velocity_change_amplitude=1, sensor_type="rate")
    rows = len(imu)
    p0 = ref.iloc[0]
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        csv = work / "imu.csv"
        data = imu.copy()
        data.columns = ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]
        data.index.name = "time"
        data.to_csv(csv, float_format="%.17g")

        def pyins_integrate(frame):
            inc = strapdown.compute_increments_from_imu(frame, "rate")
            return strapdown.Integrator(p0).integrate(inc)

        pyins_integrate(imu)  # numba compiles here

        def pyins_files():
            frame = pd.read_csv(csv, index_col="time")
            frame.columns = list(imu.columns)
            pyins_integrate(frame).to_csv(work / "pyins_nav.csv")

        init = ["--gravity-model", "linear-height",
                "--lat", repr(float(p0.lat)), "--lon", repr(float(p0.lon)), "--alt", repr(float(p0.alt)),
                "--roll", repr(float(p0.roll)), "--pitch", repr(float(p0.pitch)),
                "--heading", repr(float(p0.heading)),
                "--vn", repr(float(p0.VN)), "--ve", repr(float(p0.VE)), "--vd", repr(float(p0.VD)), "--quiet"]

        def abins_to(out):
            return lambda: subprocess.run([abins, "strapdown", str(csv), "-o", str(work / out)] + init,
                                          check=True, stdout=subprocess.DEVNULL)

        def fresh():
            # Every run writes a new file: the previous run's outputs are
            # removed and the disk synced, untimed.
            for name in ("pyins_nav.csv", "nav.csv", "nav.mcap"):
                (work / name).unlink(missing_ok=True)
            os.sync()

        cases = [
            ("pyins integrate (in-process)", median_seconds(runs, lambda: pyins_integrate(imu))),
            ("pyins CSV -> CSV (pandas)", median_seconds(runs, pyins_files, fresh)),
            ("abins CSV -> CSV", median_seconds(runs, abins_to("nav.csv"), fresh)),
            ("abins CSV -> MCAP", median_seconds(runs, abins_to("nav.mcap"), fresh)),
        ]
    base = dict(cases)["pyins integrate (in-process)"]
    print(f"strapdown on pyins's 1 h trajectory: {rows} rows, {runs} runs each, median wall time")
    print(f"{'case':32s} {'s':>8s} {'M rows/s':>9s} {'vs pyins integrate':>19s}")
    for name, s in cases:
        print(f"{name:32s} {s:8.3f} {rows / s / 1e6:9.2f} {s / base:18.2f}x")


if __name__ == "__main__":
    main()
