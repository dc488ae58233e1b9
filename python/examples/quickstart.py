import abins
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from pyins import sim, strapdown, transform

# pyins and abins on the same trajectory (pyins's own sine-velocity motion).
ref, imu = sim.generate_sine_velocity_motion(0.01, 600, [55, 37, 1500], [5, -3, 0.2],
                                             velocity_change_amplitude=1, sensor_type="rate")
theirs = strapdown.Integrator(ref.iloc[0]).integrate(strapdown.compute_increments_from_imu(imu, "rate"))
ours = abins.strapdown(imu, ref.iloc[0], gravity_model="linear-height")  # same columns as pyins
for name, traj in [("pyins", theirs), ("abins", ours)]:
    err = transform.compute_state_difference(traj, ref).abs().max()
    print(f"{name}: max position error {max(err.north, err.east, err.down):.2g} m, "
          f"heading {err.heading:.2g} deg")

# An accelerometer-array replay: six radial accelerometers on a spinning projectile.
abins.simulate("log.mcap", "spinning-projectile", "fixtures/geometry/six_radial_rho0.1.toml")
ts, summary = abins.replay("log.mcap")
plt.semilogy(ts.time, ts.rate_err_vs_truth_dps, label="accelerometers alone")
plt.xlabel("time, s")
plt.ylabel("|ω − ω_true|, deg/s")
plt.legend()
plt.savefig("rate_error.png")
print("solver:", summary["solver"], "| rate error median:",
      f"{ts.rate_err_vs_truth_dps.median():.3g} deg/s")
