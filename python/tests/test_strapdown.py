"""abins.strapdown: pyins's own check (its sine-velocity trajectory, against
its reference, next to its own integrator), and `abins strapdown` on the
same data as CSV, to the last bit."""

import numpy as np
import pytest

import abins

pd = pytest.importorskip("pandas")
pyins = pytest.importorskip("pyins")
from pyins import sim, strapdown as pyins_strapdown, transform  # noqa: E402

RATE = ["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"]
INCREMENT = ["theta_x", "theta_y", "theta_z", "dv_x", "dv_y", "dv_z"]


@pytest.fixture(scope="module", params=["increment", "rate"])
def trajectory(request):
    """Ten minutes of pyins's sine-velocity motion at 100 Hz: its reference,
    and its IMU in our columns (pyins names increments gyro_*/accel_* too)."""
    ref, imu = sim.generate_sine_velocity_motion(0.01, 600, [55, 37, 1500], [5, -3, 0.2],
                                                 velocity_change_amplitude=1, sensor_type=request.param)
    ours = imu.copy()
    ours.columns = RATE if request.param == "rate" else INCREMENT
    ours.index.name = "time"
    return request.param, ref, imu, ours


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [[float(x) for x in line.split(",")] for line in f]
    return pd.DataFrame(rows, columns=header)


def test_strapdown_on_pyins_own_check(trajectory):
    sensor_type, ref, pyins_imu, imu = trajectory
    ours = abins.strapdown(imu, ref.iloc[0], gravity_model="linear-height")
    assert list(ours.columns) == abins.NAV_COLUMNS[1:]
    np.testing.assert_array_equal(ours.index.to_numpy(), imu.index.to_numpy())
    integrator = pyins_strapdown.Integrator(ref.iloc[0])
    theirs = integrator.integrate(pyins_strapdown.compute_increments_from_imu(pyins_imu, sensor_type))
    ours.index = ref.index
    err = {name: transform.compute_state_difference(t, ref).abs().max() for name, t in
           [("abins", ours), ("pyins", theirs)]}
    # At most pyins's own integrator's error on its own reference, in every
    # position and attitude component (the 1 h figures are in the README).
    for c in ["north", "east", "down", "roll", "pitch", "heading"]:
        assert err["abins"][c] <= err["pyins"][c], (c, err["abins"][c], err["pyins"][c])
    assert max(err["abins"][c] for c in ["north", "east", "down"]) < 0.05


def test_strapdown_equals_the_cli_bit_for_bit(cli, tmp_path, trajectory):
    _, ref, _, imu = trajectory
    p0 = ref.iloc[0]
    csv = tmp_path / "imu.csv"
    imu.to_csv(csv, float_format="%.17g")
    nav = tmp_path / "nav.csv"
    flags = []
    for flag, key in [("--lat", "lat"), ("--lon", "lon"), ("--alt", "alt"), ("--roll", "roll"),
                      ("--pitch", "pitch"), ("--heading", "heading"), ("--vn", "VN"), ("--ve", "VE"),
                      ("--vd", "VD")]:
        flags += [flag, repr(float(p0[key]))]
    cli("strapdown", csv, "-o", nav, "--quiet", *flags)
    theirs = read_csv(nav)
    # The same numbers the CSV held (Python's float() rounds correctly, as the CLI's parser does).
    back = read_csv(csv).set_index("time")
    ours = abins.strapdown(back, {k: float(p0[k]) for k in ["lat", "lon", "alt", "VN", "VE", "VD", "roll",
                                                            "pitch", "heading"]})
    np.testing.assert_array_equal(ours.index.to_numpy(), theirs["time"].to_numpy())
    np.testing.assert_array_equal(ours.to_numpy(), theirs[abins.NAV_COLUMNS[1:]].to_numpy())
    # A dict of arrays gives the same.
    d = {"time": back.index.to_numpy(), **{c: back[c].to_numpy() for c in back.columns}}
    as_dict = abins.strapdown(d, dict(p0))
    assert list(as_dict) == abins.NAV_COLUMNS
    np.testing.assert_array_equal(as_dict["time"], theirs["time"].to_numpy())
    np.testing.assert_array_equal(np.column_stack([as_dict[c] for c in abins.NAV_COLUMNS[1:]]),
                                  theirs[abins.NAV_COLUMNS[1:]].to_numpy())


def test_strapdown_rejects_bad_input(trajectory):
    _, ref, _, imu = trajectory
    with pytest.raises(abins.ConfigError, match="needs gyro_x"):
        abins.strapdown(imu.rename(columns={imu.columns[0]: "omega_x"}), ref.iloc[0])
    with pytest.raises(abins.ConfigError, match="missing"):
        abins.strapdown(imu, {"lat": 55.0, "lon": 37.0})
    with pytest.raises(abins.ConfigError, match="latitude"):
        abins.strapdown(imu, {"lat": 95.0, "lon": 37.0, "roll": 0, "pitch": 0, "heading": 0})
    with pytest.raises(abins.ConfigError, match="earth"):
        abins.strapdown(imu, ref.iloc[0], earth="moon")
    backwards = imu.iloc[::-1]
    with pytest.raises(abins.DataError, match="is not after the previous sample time"):
        abins.strapdown(backwards, ref.iloc[0])
