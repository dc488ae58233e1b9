#!/usr/bin/env python3
"""Gyros and accelerometers in one estimator on the MIMU4444 recordings
(issue 15, part 2), against the unclipped gyros.

For each pair (calibrated on one experiment, replayed on the other) it runs
`abins replay` three times with default settings otherwise:

  accel-only      the default solver (the accelerometers alone; the gyros
                  only score it)
  fused           --solver fused (the four IMUs' gyros and the
                  accelerometers in the recursive filter)
  fused, 1000     --solver fused --gyro-range 1000: every gyro clipped at
                  1000 deg/s, as a smaller gyro would have read; a clipped
                  axis drops out of its sample

and scores each run's estimate (timeseries.csv, `w*_accel`) against the
unclipped gyro mean of the plain run (`w*_gyro`, absent where the real
2000 deg/s gyros saturate), per band of that rate: the median and 90th
percentile of |w - w_gyro| / |w_gyro|, and the sample count. Then, per
static pose (summary.json `static_poses`; every run levelled from its first
5 s, `--level 5`), the tilt error of the gyro chain and of each run's
accelerometric (or fused) chain, deg. And below 1000 deg/s, how close each
single IMU's gyro comes to the mean of all eight (both rotated into the
array frame, each less its calibrated bias; exported with `abins export`),
next to the fused rate's distance from the same mean.

    python3 benchsuite/mimu4444_fused.py      # MIMU4444_DIR (default ../shared/data/mimu4444)

Needs only python3; the calibration files come from benchsuite/mimu4444_eval.sh
(run it first). Writes under benchsuite/out/mimu4444/fused/.

Last, `--no-gyro` (issue 15, part 1): when the first sign decision came
after the gyros first read 30 deg/s, how many decisions (and flips) there
were, and in how many samples above 300 deg/s the accelerometric rate
points against the gyros' (a negative dot product), with and without the
gyro anchoring the sign at the first sample.
"""
import csv
import json
import math
import tomllib
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("MIMU4444_DIR", ROOT.parent / "shared" / "data" / "mimu4444"))
OUT = ROOT / "benchsuite" / "out" / "mimu4444"
BANDS = [(300, 1000), (1000, 1500), (1500, 2000)]
RUNS = [("accel-only", []), ("fused", ["--solver", "fused"]),
        ("fused, 1000", ["--solver", "fused", "--gyro-range", "1000"])]
# Not a column of the tilt table: --no-gyro has its own section.
NO_GYRO = ("no-gyro", ["--no-gyro"])


def series(report):
    """time -> (w_accel, w_gyro or None), rad/s."""
    out = {}
    with open(report / "timeseries.csv", newline="") as f:
        for row in csv.DictReader(f):
            wa = tuple(float(row[f"w{c}_accel"]) for c in "xyz")
            g = [row[f"w{c}_gyro"] for c in "xyz"]
            wg = tuple(float(x) for x in g) if all(x not in ("", "nan", "NaN") for x in g) else None
            if wg is not None and any(math.isnan(x) for x in wg):
                wg = None
            out[row["time"]] = (wa, wg)
    return out


def single_gyros(abins, exp, calib, work):
    """time -> list of the eight bias-corrected gyro rates, array axes, rad/s."""
    geometry = tomllib.loads((ROOT / "fixtures" / "geometry" / "mimu4444.toml").read_text())
    cal = tomllib.loads(calib.read_text())
    out = {}
    for k, imu in enumerate(geometry["imu"]):
        path = work / f"{exp}_imu{k + 1}.csv"
        subprocess.check_call([abins, "export", "--quiet", str(DATA / f"{exp}.mcap"), "--topic", imu["topic"],
                               "-o", str(path)], stdout=subprocess.DEVNULL)
        r = imu["array_from_sensor"]
        b = cal["triads"][k].get("gyro_bias_rad_s", [0.0, 0.0, 0.0])
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                w = [float(row[f"angular_velocity.{c}"]) - b[j] for j, c in enumerate("xyz")]
                t = int(row["log_time_ns"])
                out.setdefault(t, []).append([sum(r[i][j] * w[j] for j in range(3)) for i in range(3)])
    return {t: v for t, v in out.items() if len(v) == 8}


def quantile(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")


def main():
    if not (DATA / "exp1.mcap").exists():
        print(f"no {DATA / 'exp1.mcap'}: nothing to evaluate")
        return
    subprocess.check_call(["cargo", "build", "-q", "--release"], cwd=ROOT)
    abins = str(ROOT / "target" / "release" / "abins")
    work = OUT / "fused"
    work.mkdir(parents=True, exist_ok=True)
    poses = {}
    decisions = {}
    runs_by_pair = {}
    print("| calibrated on | evaluated on | estimator | band deg/s (unclipped gyro) | samples | median | p90 |")
    print("|---|---|---|---|---|---|---|")
    for cal, exp in [("exp2", "exp1"), ("exp1", "exp2")]:
        calib = OUT / f"calib_{cal}.toml"
        if not calib.exists():
            sys.exit(f"{calib} missing: run benchsuite/mimu4444_eval.sh first")
        runs = {}
        for name, flags in RUNS + [NO_GYRO]:
            report = work / f"{cal}_{exp}_{name.replace(', ', '_')}"
            subprocess.check_call([abins, "replay", "--quiet", str(DATA / f"{exp}.mcap"), "--calibration",
                                   str(calib), "--level", "5", "--report", str(report)] + flags,
                                  stdout=subprocess.DEVNULL)
            runs[name] = series(report)
            summary = json.loads((report / "summary.json").read_text())
            poses[(cal, exp, name)] = summary["static_poses"]
            if name == NO_GYRO[0]:
                decisions[(cal, exp)] = summary["sign_decisions"]
        runs_by_pair[(cal, exp)] = runs
        reference = {t: wg for t, (_, wg) in runs["accel-only"].items() if wg is not None}
        for name, _ in RUNS:
            for lo, hi in BANDS:
                rel = []
                for t, wg in reference.items():
                    n = math.sqrt(sum(x * x for x in wg))
                    if not (math.radians(lo) <= n < math.radians(hi)) or t not in runs[name]:
                        continue
                    w = runs[name][t][0]
                    rel.append(math.sqrt(sum((a - b) ** 2 for a, b in zip(w, wg))) / n)
                print(f"| {cal} | {exp} | {name} | {lo}-{hi} | {len(rel)} | {quantile(rel, 0.5):.4f} |"
                      f" {quantile(rel, 0.9):.4f} |")
    print()
    print("| calibrated on | evaluated on | below 1000 deg/s: distance from the 8-gyro mean | samples | median | p90 |")
    print("|---|---|---|---|---|---|")
    for cal, exp in [("exp2", "exp1"), ("exp1", "exp2")]:
        gyros = single_gyros(abins, exp, OUT / f"calib_{cal}.toml", work)
        # The report's times are seconds as text: match to 0.1 ms (samples are 16 ms apart).
        fused = {round(float(t) * 1e4): v for t, v in runs_by_pair[(cal, exp)]["fused"].items()}
        per_imu = [[] for _ in range(8)]
        fused_rel = []
        for t_ns, ws in gyros.items():
            mean = [sum(w[i] for w in ws) / 8 for i in range(3)]
            n = math.sqrt(sum(x * x for x in mean))
            if not (math.radians(300) <= n < math.radians(1000)) or any(abs(x) >= 0.995 * math.radians(2000) for w in ws for x in w):
                continue
            for k, w in enumerate(ws):
                per_imu[k].append(math.sqrt(sum((a - b) ** 2 for a, b in zip(w, mean))) / n)
            key = round(t_ns / 1e5)
            if key in fused:
                fused_rel.append(math.sqrt(sum((a - b) ** 2 for a, b in zip(fused[key][0], mean))) / n)
        best = min(range(8), key=lambda k: quantile(per_imu[k], 0.5))
        print(f"| {cal} | {exp} | best single gyro (IMU {best + 1}) | {len(per_imu[best])} |"
              f" {quantile(per_imu[best], 0.5):.4f} | {quantile(per_imu[best], 0.9):.4f} |")
        print(f"| {cal} | {exp} | fused | {len(fused_rel)} | {quantile(fused_rel, 0.5):.4f} |"
              f" {quantile(fused_rel, 0.9):.4f} |")
    print()
    print("| calibrated on | evaluated on | pose | start s | gyro chain | " + " | ".join(n for n, _ in RUNS) + " |")
    print("|---|---|---|---|---|" + "---|" * len(RUNS))
    for cal, exp in [("exp2", "exp1"), ("exp1", "exp2")]:
        base = poses[(cal, exp, "accel-only")]
        t0 = base[0]["start_s"] if base else 0.0
        for k, p in enumerate(base):
            cells = [f"{poses[(cal, exp, n)][k]['accel_deg']:.2f}" for n, _ in RUNS]
            print(f"| {cal} | {exp} | {k + 1} | {p['start_s'] - t0:.0f} | {p['gyro_deg']:.2f} | " + " | ".join(cells) + " |")
    print()
    print("| calibrated on | evaluated on | first decision after 30 deg/s, s | decisions | flipped |"
          " samples > 300 deg/s | against the gyro, no-gyro | against the gyro, anchored |")
    print("|---|---|---|---|---|---|---|---|")
    for cal, exp in [("exp2", "exp1"), ("exp1", "exp2")]:
        runs = runs_by_pair[(cal, exp)]
        moving = sorted(float(t) for t, (_, wg) in runs["accel-only"].items()
                        if wg is not None and math.sqrt(sum(x * x for x in wg)) >= math.radians(30))
        ds = decisions[(cal, exp)]
        first = (ds[0]["time_s"] - moving[0]) if ds and moving else float("nan")
        against = {name: 0 for name in ("no-gyro", "accel-only")}
        fast = 0
        for t, (_, wg) in runs["accel-only"].items():
            if wg is None or math.sqrt(sum(x * x for x in wg)) < math.radians(300):
                continue
            fast += 1
            for name in against:
                w = runs[name][t][0]
                against[name] += sum(a * b for a, b in zip(w, wg)) < 0
        print(f"| {cal} | {exp} | {first:.3f} | {len(ds)} | {sum(d['flipped'] for d in ds)} | {fast} |"
              f" {against['no-gyro']} | {against['accel-only']} |")


if __name__ == "__main__":
    main()
