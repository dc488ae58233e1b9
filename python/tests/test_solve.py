"""abins.solve against the replay (itself equal to the CLI's output), and
abins.crb against an independent Fisher information computed here."""

import numpy as np
import pytest

import abins


@pytest.mark.parametrize("log, solver", [
    ("six_radial_log", None),  # the closed form
    ("triads_log", None),      # the smoothed recursive estimator
    ("triads_log", "lsq"),
    ("triads_log", "ml"),
])
def test_solve_equals_the_replays_rate(request, log, solver):
    path = request.getfixturevalue(log)
    options = {} if solver is None else {"solver": solver}
    data = abins.read_log(path)
    geometry = abins.Geometry.from_mcap(path)
    s = abins.solve(geometry, data["readings_mps2"], stamp_ns=data["stamp_ns"],
                    initial_rate=data["gyro_b_rad_s"][0], **options)
    ts, summary = abins.replay(path, as_frame=False, quiet=True, **options)
    assert s["solver"] == summary["solver"]
    w = s["omega_ib_b_rad_s"]
    np.testing.assert_array_equal(w, np.column_stack([ts["wx_accel"], ts["wy_accel"], ts["wz_accel"]]))
    n = len(w)
    assert s["omega_cov_rad2_s2"].shape == (n, 3, 3) and s["f_o_b_mps2"].shape == (n, 3)


def test_solve_on_a_uniform_interval_and_its_flags(triads_log):
    # The log is at 200 Hz from t = 0: dt_s = 0.005 gives its stamps, and
    # least squares (which does not integrate) the CLI's rate exactly.
    data = abins.read_log(triads_log)
    assert np.all(np.diff(data["stamp_ns"]) == 5_000_000)
    geometry = abins.Geometry.from_mcap(triads_log)
    a = abins.solve(geometry, data["readings_mps2"], dt_s=0.005, solver="lsq", initial_rate=data["gyro_b_rad_s"][0])
    ts, _ = abins.replay(triads_log, as_frame=False, quiet=True, solver="lsq")
    np.testing.assert_array_equal(a["omega_ib_b_rad_s"], np.column_stack([ts["wx_accel"], ts["wy_accel"],
                                                                           ts["wz_accel"]]))
    # Without a prior the first sample's sign is arbitrary and says so.
    c = abins.solve(geometry, data["readings_mps2"][:50], dt_s=0.005, solver="lsq")
    assert c["sign_ambiguous"][0]
    # ε is observed by triads; the closed form's is NaN.
    assert np.isfinite(a["epsilon_b_rad_s2"]).all()
    with pytest.raises(abins.ConfigError, match="dt_s"):
        abins.solve(geometry, data["readings_mps2"][:5], dt_s=True)
    # A numpy scalar interval is an interval (float32 0.005 is 0.004999999888 s).
    np.testing.assert_array_equal(
        abins.solve(geometry, data["readings_mps2"][:5], dt_s=np.float32(0.005), solver="lsq")["omega_ib_b_rad_s"],
        abins.solve(geometry, data["readings_mps2"][:5], dt_s=float(np.float32(0.005)), solver="lsq")["omega_ib_b_rad_s"])


def test_closed_form_has_no_epsilon_and_no_gyro_runs_as_the_replay(six_radial_log, triads_log):
    data = abins.read_log(six_radial_log)
    g = abins.Geometry.from_mcap(six_radial_log)
    s = abins.solve(g, data["readings_mps2"], stamp_ns=data["stamp_ns"], initial_rate=data["gyro_b_rad_s"][0])
    assert s["solver"] == "closed-form" and np.isnan(s["epsilon_b_rad_s2"]).all()
    # no_gyro: the prior is ignored, as the replay ignores the gyros.
    for path in [six_radial_log, triads_log]:
        data = abins.read_log(path)
        g = abins.Geometry.from_mcap(path)
        s = abins.solve(g, data["readings_mps2"], stamp_ns=data["stamp_ns"], initial_rate=data["gyro_b_rad_s"][0],
                        no_gyro=True)
        ts, _ = abins.replay(path, as_frame=False, quiet=True, no_gyro=True)
        np.testing.assert_array_equal(s["omega_ib_b_rad_s"], np.column_stack([ts["wx_accel"], ts["wy_accel"],
                                                                             ts["wz_accel"]]))
    with pytest.raises(abins.ConfigError, match="needs the gyros"):
        abins.solve(g, data["readings_mps2"][:5], dt_s=0.005, solver="fused")


def test_solve_rejects_bad_input(triads_log):
    geometry = abins.Geometry.from_mcap(triads_log)
    readings = np.zeros((3, len(geometry)))
    with pytest.raises(abins.ConfigError, match="integer nanoseconds"):
        abins.solve(geometry, readings, stamp_ns=np.array([0.0, 1e6, 2e6]))
    with pytest.raises(abins.ConfigError, match="initial_rate: expected 3 values"):
        abins.solve(geometry, readings, dt_s=1e-3, initial_rate=[1.0, 2.0])
    with pytest.raises(abins.ConfigError, match=r"expected shape \(N, 24\)"):
        abins.solve(geometry, np.zeros((10, 23)), dt_s=0.01)
    # A replay option changes nothing in solve: refused, not ignored.
    for moot in [{"earth": "flat"}, {"max_gap_s": 1.0}, {"gyro_bias_walk_rad_s_sqrt_s": 0.0}, {"bogus": 1}]:
        with pytest.raises(abins.ConfigError, match=f"options {next(iter(moot))}: no effect on solve"):
            abins.solve(geometry, readings, dt_s=1e-3, **moot)
    with pytest.raises(abins.ConfigError, match="exactly one"):
        abins.solve(geometry, np.zeros((10, 24)))
    with pytest.raises(abins.ConfigError, match="not increasing"):
        abins.solve(geometry, np.zeros((3, 24)), stamp_ns=np.array([0, 2, 1]))
    with pytest.raises(abins.DataError, match="six radial"):
        abins.solve(geometry, np.zeros((3, 24)), dt_s=0.01, solver="closed-form")
    r = np.full((3, 24), 9.81)
    r[1, 5] = np.nan
    with pytest.raises(abins.DataError, match="t = 0.01"):
        abins.solve(geometry, r, dt_s=0.01, solver="lsq", initial_rate=[1.0, 2.0, 3.0])


def test_geometry_from_arrays_matches_the_file(triads_log):
    g = abins.Geometry.from_mcap(triads_log)
    same = abins.Geometry.from_triads(g.triad_positions_m, g.triad_rotations)
    np.testing.assert_array_equal(same.positions_m, g.positions_m)
    np.testing.assert_array_equal(same.axes, g.axes)
    single = abins.Geometry(g.positions_m, g.axes)
    assert len(single) == 24 and single.triad_positions_m.shape == (0, 3)
    with pytest.raises(abins.ConfigError):
        abins.Geometry(np.zeros((6, 3)), np.zeros((6, 3)))  # zero axes
    with pytest.raises(abins.InputError):
        abins.Geometry.from_toml("/nonexistent/geometry.toml")


def fisher_information(positions, axes, sigmas, omega):
    """Σ Jᵀ J / σ² for A_i = e_i·(w + ε × r_i + ω × (ω × r_i)) over θ = (ω, ε, w).

    The gradient, by hand: ∂A/∂w = e; ∂A/∂ε = r × e; and from
    e·(ω × (ω × r)) = (e·ω)(ω·r) − |ω|²(e·r), ∂A/∂ω = (ω·r) e + (e·ω) r − 2 (e·r) ω.
    """
    e, r = np.asarray(axes), np.asarray(positions)
    d_omega = ((r @ omega)[:, None] * e + (e @ omega)[:, None] * r
               - 2 * np.einsum("ij,ij->i", e, r)[:, None] * omega[None, :])
    jac = np.hstack([d_omega, np.cross(r, e), e]) / np.asarray(sigmas)[:, None]
    return jac.T @ jac


def test_crb_is_the_inverse_fisher_information(triads_log):
    g = abins.Geometry.from_mcap(triads_log)
    sigmas = np.linspace(0.01, 0.03, len(g))
    omegas = np.array([[3.0, -1.0, 2.0], [0.5, 8.0, -4.0]])
    bound = abins.crb(g, omegas, list(sigmas))
    assert bound.shape == (2, 9, 9)
    for k, omega in enumerate(omegas):
        expected = np.linalg.inv(fisher_information(g.positions_m, g.axes, sigmas, omega))
        np.testing.assert_allclose(bound[k], expected, rtol=1e-8, atol=1e-12 * np.abs(expected).max())
