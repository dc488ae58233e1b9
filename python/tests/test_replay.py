"""abins.replay and abins.read_log against `abins replay` on the same logs."""

import csv
import json
import math

from pathlib import Path

import numpy as np
import pytest

import abins

ROOT = Path(__file__).resolve().parents[2]


def read_timeseries(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == abins.TIMESERIES_COLUMNS
    return np.array([[float(x) if x else math.nan for x in r] for r in rows[1:]])


@pytest.mark.parametrize("log, flags", [
    ("six_radial_log", []),
    ("triads_log", []),
    ("triads_log", ["--solver", "lsq"]),
    ("triads_log", ["--no-gyro"]),
])
def test_replay_equals_the_cli_bit_for_bit(request, cli, tmp_path, log, flags):
    path = request.getfixturevalue(log)
    cli("replay", path, "--report", tmp_path / "cli", "--quiet", *flags)
    options = {}
    if "--solver" in flags:
        options["solver"] = flags[flags.index("--solver") + 1]
    if "--no-gyro" in flags:
        options["no_gyro"] = True
    result = abins.replay(path, as_frame=False, quiet=True, **options)
    ours = np.column_stack([result.timeseries[c] for c in abins.TIMESERIES_COLUMNS])
    theirs = read_timeseries(tmp_path / "cli" / "timeseries.csv")
    assert ours.shape == theirs.shape and ours.shape[0] > 1000
    np.testing.assert_array_equal(ours, theirs)  # NaN where the CLI left a cell empty
    assert result.summary == json.loads((tmp_path / "cli" / "summary.json").read_text())


@pytest.mark.parametrize("flags, kwargs", [
    ([], {}),
    (["--display-rate", "0", "--output-rate", "50", "--frame-convention", "ned"],
     {"display_rate_hz": 0, "output_rate_hz": 50, "frame_convention": "ned"}),
])
def test_replay_writes_the_clis_outputs(cli, tmp_path, six_radial_log, flags, kwargs):
    cli("replay", six_radial_log, "-o", tmp_path / "cli.mcap", "--report", tmp_path / "cli", "--quiet", *flags)
    abins.replay(six_radial_log, out=tmp_path / "py.mcap", report=tmp_path / "py", quiet=True, **kwargs)
    assert (tmp_path / "py.mcap").read_bytes() == (tmp_path / "cli.mcap").read_bytes()
    for name in ["timeseries.csv", "summary.json"]:
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()


def test_replay_as_a_dataframe(six_radial_log):
    pd = pytest.importorskip("pandas")
    ts, summary = abins.replay(six_radial_log, quiet=True)
    assert isinstance(ts, pd.DataFrame) and list(ts.columns) == abins.TIMESERIES_COLUMNS
    assert summary["samples_read"] == len(ts)


def test_read_log_gives_what_the_replay_reads(six_radial_log):
    log = abins.read_log(six_radial_log)
    n = len(log["stamp_ns"])
    assert log["readings_mps2"].shape == (n, 6) and log["gyro_b_rad_s"].shape == (n, 3)
    assert log["stamp_ns"].dtype == np.int64 and np.all(np.diff(log["stamp_ns"]) > 0)
    ts, _ = abins.replay(six_radial_log, as_frame=False, quiet=True)
    np.testing.assert_array_equal(ts["time"], log["time_s"])
    np.testing.assert_array_equal(ts["wx_gyro"], log["gyro_b_rad_s"][:, 0])


def cli_message(cli, *args):
    p = cli(*args, check=False)
    assert p.returncode != 0
    line = [l for l in p.stderr.splitlines() if l.startswith("abins: error: ")]
    assert line, p.stderr
    return line[-1][len("abins: error: "):]


def test_bad_files_raise_with_the_clis_message(cli, tmp_path, six_radial_log):
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(six_radial_log.read_bytes()[:100_000])
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("time,a1,a2,a3,a4,a5,a6\n0,1,2,3,4,5,6\n0.001,1,2,x,4,5,6\n")
    geometry = abins.Geometry.from_toml(ROOT / "fixtures" / "geometry" / "six_radial_rho0.1.toml")
    for path, extra, kind in [
        (tmp_path / "missing.mcap", [], abins.InputError),
        (truncated, [], abins.InputError),
        (bad_csv, ["--geometry", geometry.path, "--lat", "50", "--lon", "10"], abins.InputError),
    ]:
        expected = cli_message(cli, "replay", path, "--quiet", *extra)
        kwargs = {"geometry": geometry, "lat": 50, "lon": 10} if extra else {}
        with pytest.raises(kind) as e:
            abins.replay(path, quiet=True, **kwargs)
        assert str(e.value) == expected


def test_bad_options_raise_config_errors(six_radial_log):
    with pytest.raises(abins.ConfigError, match="unknown field `bogus`"):
        abins.replay(six_radial_log, bogus=1)
    with pytest.raises(abins.ConfigError, match="max-gap"):
        abins.replay(six_radial_log, max_gap_s=-1.0)
    with pytest.raises(abins.ConfigError, match="lon"):
        abins.replay(six_radial_log, lat=10.0)
    with pytest.raises(abins.ConfigError, match="frame_convention"):
        abins.replay(six_radial_log, frame_convention="xyz")


def test_replay_with_a_position_and_levelling_equals_the_cli(cli, tmp_path, triads_log):
    # (Levelling averages the triads; the tumbling body is not at rest, which
    # does not matter for the comparison.)
    cli("replay", triads_log, "--report", tmp_path / "cli", "--quiet", "--lat", "50", "--lon", "10",
        "--heading", "30", "--level", "0.5")
    result = abins.replay(triads_log, as_frame=False, quiet=True, lat=50, lon=10, heading=30, level=0.5)
    ours = np.column_stack([result.timeseries[c] for c in abins.TIMESERIES_COLUMNS])
    np.testing.assert_array_equal(ours, read_timeseries(tmp_path / "cli" / "timeseries.csv"))
    assert result.summary == json.loads((tmp_path / "cli" / "summary.json").read_text())


def test_simulate_equals_the_cli_and_never_overwrites_its_input(cli, tmp_path):
    geometry = ROOT / "fixtures" / "geometry" / "six_radial_rho0.1.toml"
    cli("simulate", "--scenario", "coning", "--geometry", geometry, "--rate", "200", "--seed", "7",
        "-o", tmp_path / "cli.mcap", "--quiet")
    n = abins.simulate(tmp_path / "py.mcap", "coning", geometry, rate_hz=200, seed=7)
    assert n > 0
    assert (tmp_path / "py.mcap").read_bytes() == (tmp_path / "cli.mcap").read_bytes()
    copy = tmp_path / "g.toml"
    copy.write_bytes(geometry.read_bytes())
    expected = cli_message(cli, "simulate", "--scenario", "coning", "--geometry", copy, "-o", copy, "--quiet")
    with pytest.raises(abins.InputError) as e:
        abins.simulate(copy, "coning", copy)
    assert str(e.value) == expected and copy.read_bytes() == geometry.read_bytes()
    with pytest.raises(abins.ConfigError, match="unknown scenario"):
        abins.simulate(tmp_path / "x.mcap", "nope", geometry)
