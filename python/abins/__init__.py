"""abins from Python: the accelerometric strapdown pipeline and its stages.

Thin wrappers over the Rust crates (the compiled `abins._abins`), never a
second implementation: every function calls what the `abins` CLI calls, so
its arrays equal the CLI's outputs bit for bit, and its errors carry the
CLI's messages.

Units: SI and radians inside (names end in `_m`, `_mps2`, `_rad_s`, ...);
degrees where pyins and the CLI use them (initial state, navigation
output: lat, lon, roll, pitch, heading).

- `Geometry`, `Calibration`: the array and a calibration file.
- `solve`: the angular-rate solvers over all samples at once.
- `crb`, `bounds`, `rate_error_bound`, `required_accuracy`: the Cramér–Rao
  bound and the paper's error model.
- `strapdown`: the gyro chain on pyins-style IMU data (DataFrame in and out).
- `replay`: `abins replay` on a log, the time series and the summary back.
- `read_log`: an array log's samples as numpy arrays; `simulate`: a
  simulated log (`abins simulate`).
"""

import json
import math
import numbers
import warnings
from typing import Any, Dict, NamedTuple, Optional

import numpy as np

from ._abins import (
    DEFAULT_DISPLAY_RATE_HZ,
    NAV_COLUMNS,
    TIMESERIES_COLUMNS,
    AbinsError,
    Calibration,
    ConfigError,
    DataError,
    Geometry,
    InputError,
    __version__,
    bounds,
    crb,
    rate_error_bound,
    read_log,
    required_accuracy,
    simulate,
)
from . import _abins

__all__ = [
    "AbinsError", "ConfigError", "InputError", "DataError",
    "Geometry", "Calibration", "solve", "crb", "bounds", "rate_error_bound",
    "required_accuracy", "strapdown", "replay", "ReplayResult", "read_log", "simulate",
    "TIMESERIES_COLUMNS", "NAV_COLUMNS", "__version__",
]

def _options_json(options: Dict[str, Any]) -> str:
    try:
        return json.dumps(options, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"options: {e}") from None


# The `ReplayConfig` fields that shape the solver; the others (the Earth,
# gaps, clocks, the fused solver's gyros) are the replay's.
_SOLVE_OPTIONS = ("solver", "reading_sigma_mps2", "smooth", "smooth_lag_samples", "tuning", "no_gyro")


def solve(geometry: Geometry, readings, dt_s: Optional[float] = None, *, stamp_ns=None,
          calibration: Optional[Calibration] = None, initial_rate=None, covariance: bool = True,
          **options) -> Dict[str, Any]:
    """Angular rate (and ε, w_O where observable) of every sample, at once.

    `readings`: (N, n) m/s², geometry order. Time: either a uniform `dt_s`
    (s) or `stamp_ns` (N,) int64 stamps (as `read_log` returns them; the
    first interval is then the replay's 1 ms). `initial_rate`: ω at the first
    sample, rad/s (fixes the sign, as the gyro does in a replay); without
    it the sign is arbitrary and flagged, or, with `no_gyro=True`, tested
    from the accelerometers (recursive solver).

    `options`: the replay's estimator settings by their `ReplayConfig`
    names: `solver` ("closed-form", "lsq", "recursive", "ml"; default as
    `abins replay`: closed form for six radial accelerometers, the smoothed
    recursive estimator for arrays of IMUs, least squares otherwise),
    `reading_sigma_mps2`, `smooth`, `smooth_lag_samples`, `tuning`
    (`{"angular_accel_noise": ..., "rate_noise": ..., "iterations": ...}`),
    `no_gyro` ("fused" needs the gyros: use `replay`); any other option is
    refused (ConfigError), as it would change nothing here. A `calibration`
    supplies what the replay's solver takes from it: its estimator
    settings, per-element noise and element positions; its reading
    corrections are not applied to `readings` and its clock model is not
    used (the replay does both).

    Returns a dict of numpy arrays: `omega_ib_b_rad_s` (N, 3),
    `epsilon_b_rad_s2` (N, 3, NaN where not observed), `f_o_b_mps2` (N, 3),
    `omega_cov_rad2_s2` (N, 3, 3; left out with `covariance=False`, which
    saves 72 bytes a sample of fresh memory), the flags `sign_ambiguous`,
    `below_effective_use`, `negative_square_clamped` (N,), and `solver`.
    The GIL is released while it runs.
    """
    moot = sorted(set(options) - set(_SOLVE_OPTIONS))
    if moot:
        raise ConfigError(f"options {', '.join(moot)}: no effect on solve (replay options, or unknown); "
                          f"it takes {', '.join(_SOLVE_OPTIONS)}")
    readings = np.ascontiguousarray(readings, dtype=np.float64)
    if readings.ndim != 2:
        raise ConfigError(f"readings: expected shape (N, {len(geometry)}), got {readings.shape}")
    n = readings.shape[0]
    if (dt_s is None) == (stamp_ns is None):
        raise ConfigError("give exactly one of dt_s (uniform interval, s) and stamp_ns (N stamps, ns)")
    if dt_s is not None:
        if isinstance(dt_s, bool) or not isinstance(dt_s, numbers.Real) or not (math.isfinite(dt_s) and dt_s > 0):
            raise ConfigError(f"dt_s must be a positive number of seconds, got {dt_s!r}")
        step = int(round(dt_s * 1e9))
        stamps = np.arange(n, dtype=np.int64) * step
        first = float(dt_s)
    else:
        stamp_ns = np.asarray(stamp_ns)
        if stamp_ns.dtype.kind not in "iu":
            raise ConfigError(f"stamp_ns: integer nanoseconds expected, got dtype {stamp_ns.dtype}")
        stamps = np.ascontiguousarray(stamp_ns, dtype=np.int64)
        first = None
    rate = None
    if initial_rate is not None:
        rate = np.asarray(initial_rate, dtype=np.float64)
        if rate.shape != (3,):
            raise ConfigError(f"initial_rate: expected 3 values (rad/s), got shape {rate.shape}")
        rate = [float(x) for x in rate]
    return _abins.solve(geometry, readings, stamps, first, rate, calibration, bool(covariance),
                        _options_json(options))


_RATE_COLUMNS = (["gyro_x", "gyro_y", "gyro_z"], ["accel_x", "accel_y", "accel_z"])
_INCREMENT_COLUMNS = (["theta_x", "theta_y", "theta_z"], ["dv_x", "dv_y", "dv_z"])
_INIT_KEYS = ["lat", "lon", "alt", "VN", "VE", "VD", "roll", "pitch", "heading"]


def _earth_json(earth: str, gravity_model: str, gravity_mps2: float) -> str:
    if earth == "wgs84":
        return json.dumps({"model": "wgs84", "gravity": gravity_model})
    if earth == "flat":
        return json.dumps({"model": "flat-local", "gravity_mps2": gravity_mps2})
    raise ConfigError(f'earth {earth!r}: one of "wgs84", "flat"')


def strapdown(imu, init, *, earth: str = "wgs84", gravity_model: str = "wgs84",
              gravity_mps2: float = 9.80665, rate_algorithm: str = "quadratic",
              increment_algorithm: str = "three-sample"):
    """The gyro-based strapdown chain (`abins strapdown`) on pyins-style data.

    `imu`: a pandas DataFrame indexed by time (s) with either gyro_x..z
    (rad/s) and accel_x..z (m/s²) or theta_x..z (rad) and dv_x..z (m/s)
    columns, body axes (FRD); or a dict of numpy arrays with a `time` key
    and the same column names. `init`: a mapping (a dict, or a row of a
    pyins trajectory) with lat, lon (deg), alt (m), VN, VE, VD (m/s), roll,
    pitch, heading (deg); alt and the velocities default to 0.

    `earth`, `gravity_model` ("wgs84" or pyins's "linear-height"),
    `gravity_mps2` (for "flat"), `rate_algorithm` ("linear", "quadratic"),
    `increment_algorithm` ("one-sample", "two-sample", "three-sample"): the
    CLI's flags and defaults.

    Returns pyins's columns lat, lon, alt, VN, VE, VD, roll, pitch, heading
    indexed by time: a DataFrame when `imu` is one, else a dict of arrays
    (with `time`). The values equal `abins strapdown IMU.csv -o NAV.csv`'s.
    """
    is_frame = hasattr(imu, "columns") and hasattr(imu, "index")
    columns = list(imu.columns) if is_frame else list(imu.keys())
    if all(c in columns for c in _RATE_COLUMNS[0] + _RATE_COLUMNS[1]):
        increments, (ca, cb) = False, _RATE_COLUMNS
    elif all(c in columns for c in _INCREMENT_COLUMNS[0] + _INCREMENT_COLUMNS[1]):
        increments, (ca, cb) = True, _INCREMENT_COLUMNS
    else:
        raise ConfigError("imu: needs gyro_x..z and accel_x..z (rates) or theta_x..z and dv_x..z (increments) "
                          f"columns; it has {columns}")
    if is_frame:
        time = np.ascontiguousarray(imu.index.to_numpy(), dtype=np.float64)
        a = np.ascontiguousarray(imu[ca].to_numpy(), dtype=np.float64)
        b = np.ascontiguousarray(imu[cb].to_numpy(), dtype=np.float64)
    else:
        if "time" not in imu:
            raise ConfigError("imu: a dict of arrays needs a 'time' key (s)")
        time = np.ascontiguousarray(imu["time"], dtype=np.float64)
        a = np.ascontiguousarray(np.column_stack([imu[c] for c in ca]), dtype=np.float64)
        b = np.ascontiguousarray(np.column_stack([imu[c] for c in cb]), dtype=np.float64)
    missing = [k for k in ("lat", "lon", "roll", "pitch", "heading") if k not in init]
    if missing:
        raise ConfigError(f"init: missing {missing} (lat, lon, roll, pitch, heading in deg; alt, VN, VE, VD optional)")
    initial = [float(init[k]) if k in init else 0.0 for k in _INIT_KEYS]
    rows = _abins.strapdown_arrays(time, a, b, increments, initial,
                                   _earth_json(earth, gravity_model, gravity_mps2),
                                   rate_algorithm, increment_algorithm)
    if is_frame:
        import pandas as pd
        out = pd.DataFrame(rows[:, 1:], columns=NAV_COLUMNS[1:], index=pd.Index(rows[:, 0], name="time"))
        return out
    return {name: rows[:, k].copy() for k, name in enumerate(NAV_COLUMNS)}


class ReplayResult(NamedTuple):
    """What `replay` returns."""

    #: The report's timeseries.csv columns (`TIMESERIES_COLUMNS`): a pandas
    #: DataFrame (when pandas is importable and `as_frame` is not False), else
    #: a dict of numpy arrays.
    timeseries: Any
    #: summary.json as a dict.
    summary: Dict[str, Any]


def _path_of(x, what):
    if x is None:
        return None
    if isinstance(x, (Geometry, Calibration)):
        if x.path is None:
            raise ConfigError(f"{what}: replay reads the log's topics from a geometry file; this one was not read "
                              "from one (give a geometry TOML, or none for an MCAP that embeds its own)")
        return str(x.path)
    return str(x)


def replay(path, geometry=None, calibration=None, *, out=None, report=None, lat=None, lon=None,
           alt=None, roll=None, pitch=None, heading=None, vn=None, ve=None, vd=None,
           level: Optional[float] = None, frame_convention: str = "enu", output_rate_hz: Optional[float] = None,
           display_rate_hz: float = DEFAULT_DISPLAY_RATE_HZ, as_frame: Optional[bool] = None, quiet: bool = False,
           **options) -> ReplayResult:
    """`abins replay` on the array log `path` (MCAP or CSV).

    `geometry`, `calibration`: paths (or a `Geometry`/`Calibration` read
    from a file); the geometry is optional for an MCAP that embeds one.
    `out` (MCAP) and `report` (directory): written exactly as the CLI's `-o`
    and `--report`, with its `--frame-convention`, `--output-rate` and
    `--display-rate` (0: every sample). The initial state as the CLI's flags (degrees, m, m/s;
    without lat/lon a flat-Earth lab frame, with a simulated log's truth
    when nothing is given); `level`: seconds at rest to level roll and pitch
    from. `options`: any `ReplayConfig` field (`solver`, `reading_sigma_mps2`,
    `smooth`, `smooth_lag_samples`, `tuning`, `clock_model`,
    `clock_tracking`, `rate_algorithm`, `earth`, `max_gap_s`,
    `gyro_sigma_rad_s`, `gyro_scale_sigma`, `gyro_bias_walk_rad_s_sqrt_s`,
    `gyro_range_rad_s`, `no_gyro`),
    SI units; unknown names are refused.

    Returns `ReplayResult(timeseries, summary)`; the summary's warnings
    (and the lab-frame note) are also issued as Python warnings unless
    `quiet`. Errors raise `AbinsError` subclasses with the CLI's message.
    """
    given = [lat, lon, alt, roll, pitch, heading, vn, ve, vd]
    initial = [None if v is None else float(v) for v in given]
    rows, summary_json, notes = _abins.replay_arrays(
        str(path), _path_of(geometry, "geometry"), _path_of(calibration, "calibration"),
        None if out is None else str(out), None if report is None else str(report),
        initial, None if level is None else float(level), frame_convention,
        None if output_rate_hz is None else float(output_rate_hz), float(display_rate_hz), _options_json(options))
    if not quiet:
        for note in notes:
            warnings.warn(note, stacklevel=2)
    summary = json.loads(summary_json)
    if as_frame is not False:
        try:
            import pandas as pd
        except ImportError:
            if as_frame:
                raise
        else:
            return ReplayResult(pd.DataFrame(rows, columns=TIMESERIES_COLUMNS), summary)
    return ReplayResult({name: rows[:, k].copy() for k, name in enumerate(TIMESERIES_COLUMNS)}, summary)
