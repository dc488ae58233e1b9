#!/usr/bin/env python3
"""Cross-check `abins strapdown` against the peer pyins (python-ins on PyPI).

On pyins's own 1-hour sine-velocity trajectory, in rate and in increment form,
both integrators start from the reference state and are compared with the
reference; the maximum north/east/down position errors (m) and roll/pitch/
heading errors (deg) are printed side by side.

    python3 benchsuite/pyins_crosscheck.py            # sets up benchsuite/.venv on first use

Not part of CI (it takes a few minutes and needs PyPI). Gravity: pyins
simulates with its linear height correction, so abins runs with
`--gravity-model linear-height` (the same Somigliana surface formula); with the
WGS-84 free-air model the 1500 m reference would differ by ~1e-5 m/s², which
the free vertical channel turns into hundreds of metres in an hour.
"""
import json
import os
import subprocess
import sys
import time
import venv
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
VENV = HERE / ".venv"
OUT = HERE / "out" / "pyins"
PYINS_VERSION = "1.0.1"


def ensure_venv(script=__file__):
    """Re-run `script` in benchsuite/.venv (created with pyins on first use)."""
    py = VENV / "bin" / "python"
    if sys.prefix == str(VENV):
        return
    if not py.exists():
        venv.create(VENV, with_pip=True)
        subprocess.check_call([str(py), "-m", "pip", "install", "-q", f"python-ins=={PYINS_VERSION}"])
    os.execv(str(py), [str(py), script] + sys.argv[1:])


def main():
    ensure_venv()
    import numpy as np
    import pandas as pd
    from pyins import sim, strapdown, transform

    OUT.mkdir(parents=True, exist_ok=True)
    subprocess.check_call(["cargo", "build", "--release", "-q"], cwd=ROOT)
    abins = ROOT / "target" / "release" / "abins"
    results = {}
    for sensor_type in ["increment", "rate"]:
        t0 = time.time()
        ref, imu = sim.generate_sine_velocity_motion(
            0.01, 3600, [55, 37, 1500], [5, -3, 0.2], velocity_change_amplitude=1,
            sensor_type=sensor_type)
        print(f"[{sensor_type}] pyins generated {len(imu)} samples in {time.time() - t0:.1f} s")

        t0 = time.time()
        inc = strapdown.compute_increments_from_imu(imu, sensor_type)
        integrator = strapdown.Integrator(ref.iloc[0])
        pyins_traj = integrator.integrate(inc)
        pyins_s = time.time() - t0

        csv = OUT / f"imu_{sensor_type}.csv"
        cols = (["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"] if sensor_type == "rate"
                else ["theta_x", "theta_y", "theta_z", "dv_x", "dv_y", "dv_z"])
        data = imu.copy()
        data.columns = cols
        data.index.name = "time"
        data.to_csv(csv, float_format="%.17g")
        p0 = ref.iloc[0]
        nav = OUT / f"nav_{sensor_type}.csv"
        t0 = time.time()
        subprocess.check_call([
            str(abins), "strapdown", str(csv), "-o", str(nav), "--gravity-model", "linear-height",
            "--lat", repr(float(p0.lat)), "--lon", repr(float(p0.lon)), "--alt", repr(float(p0.alt)),
            "--roll", repr(float(p0.roll)), "--pitch", repr(float(p0.pitch)), "--heading", repr(float(p0.heading)),
            "--vn", repr(float(p0.VN)), "--ve", repr(float(p0.VE)), "--vd", repr(float(p0.VD))])
        abins_s = time.time() - t0
        ours = pd.read_csv(nav, index_col="time")
        ours.index = ref.index  # same sample times; avoid float re-parsing mismatches
        row = {}
        for name, traj in [("pyins", pyins_traj), ("abins", ours)]:
            d = transform.compute_state_difference(traj, ref)
            row[name] = {c: float(np.max(np.abs(d[c]))) for c in
                         ["north", "east", "down", "roll", "pitch", "heading"]}
        row["seconds"] = {"pyins_integration": pyins_s, "abins_end_to_end": abins_s}
        results[sensor_type] = row
        print(f"[{sensor_type}] max |error|     north m     east m     down m    roll deg   pitch deg  heading deg")
        for name in ["pyins", "abins"]:
            e = row[name]
            print(f"[{sensor_type}] {name:14s} {e['north']:10.3g} {e['east']:10.3g} {e['down']:10.3g}"
                  f" {e['roll']:11.3g} {e['pitch']:11.3g} {e['heading']:11.3g}")
        ratio = {c: row["abins"][c] / row["pyins"][c] for c in row["abins"]}
        print(f"[{sensor_type}] abins/pyins    " + " ".join(f"{ratio[c]:10.3g}" for c in
              ["north", "east", "down", "roll", "pitch", "heading"]))
    (OUT / "results.json").write_text(json.dumps(results, indent=2))
    print(f"results in {OUT / 'results.json'}")


if __name__ == "__main__":
    main()
