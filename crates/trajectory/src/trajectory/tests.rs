//! Validation of the truth states against independent checks: finite
//! differences of the analytic motion, the f64 earth model of
//! `abins_navigation`, closed-form rates and a fine Simpson rule.
//!
//! Finite-difference tolerances use the standard bounds of the 4th-order
//! central difference `(f₋₂ − 8f₋₁ + 8f₁ − f₂) / 12h`: truncation
//! `h⁴ |f⁽⁵⁾| / 30` and rounding `1.5 δ / h` for a per-value error `δ`. The
//! fifth derivative is bounded by `|f| s⁵`, with `s` the trajectory's
//! frequency scale (an upper bound on the angular frequencies present, by
//! construction), and the tolerance is 10× the sum of the two bounds.

use super::*;
use crate::scenario::*;
use approx::assert_relative_eq;

const EPS: f64 = f64::EPSILON;

/// Defaults of every built-in plus variants exercising other branches
/// (gravity model, southern latitude, tilted start attitude, climbs).
fn cases() -> Vec<(String, Trajectory)> {
    let mut v: Vec<(String, Scenario)> =
        Scenario::names().iter().map(|n| (n.to_string(), Scenario::named(n).unwrap())).collect();
    v.push((
        "stationary-tilted-south".into(),
        Scenario::Stationary(StationaryParams {
            lat0_deg: -33.0,
            lon0_deg: 151.0,
            alt0_m: 2000.0,
            roll_deg: 30.0,
            pitch_deg: -70.0,
            heading_deg: 200.0,
            gravity_model: GravityModel::LinearHeight,
            ..Default::default()
        }),
    ));
    v.push((
        "sine-velocity-climbing-linear-gravity".into(),
        Scenario::SineVelocity(SineVelocityParams {
            lat0_deg: -45.0,
            velocity_mean_mps: [3.0, 4.0, -1.0],
            velocity_amplitude_mps: [2.0, 2.0, 1.0],
            period_s: 20.0,
            gravity_model: GravityModel::LinearHeight,
            ..Default::default()
        }),
    ));
    v.push((
        "coning-tilted".into(),
        Scenario::Coning(ConingParams {
            lat0_deg: 10.0,
            half_angle_deg: 5.0,
            frequency_hz: 2.0,
            roll_deg: 20.0,
            pitch_deg: 45.0,
            heading_deg: -120.0,
            ..Default::default()
        }),
    ));
    v.push((
        "turning-vehicle-decelerating".into(),
        Scenario::TurningVehicle(TurningVehicleParams {
            initial_speed_mps: 30.0,
            final_speed_mps: 8.0,
            slalom_amplitude_m: 40.0,
            slalom_wavelength_m: 250.0,
            bank_gain: 0.5,
            hill_amplitude_m: 10.0,
            ..Default::default()
        }),
    ));
    v.into_iter()
        .map(|(n, s)| {
            let t = Trajectory::try_new(&s).unwrap_or_else(|e| panic!("{n}: {e}"));
            (n, t)
        })
        .collect()
}

/// Test instants inside the scenario, away from t = 0.
fn times(t: &Trajectory) -> [f64; 4] {
    let d = t.duration_s();
    [0.137 * d, 0.5 * d + 0.0123, 0.71 * d, 0.93 * d]
}

fn fd4<const K: usize>(f: impl Fn(f64) -> [f64; K], t: f64, h: f64) -> [f64; K] {
    let (a, b, c, d) = (f(t - 2.0 * h), f(t - h), f(t + h), f(t + 2.0 * h));
    std::array::from_fn(|i| (a[i] - 8.0 * b[i] + 8.0 * c[i] - d[i]) / (12.0 * h))
}

/// 10× (truncation + rounding) bound of `fd4`.
fn fd_tol(h: f64, scale: f64, magnitude: f64, delta: f64) -> f64 {
    10.0 * (h.powi(4) * magnitude * scale.powi(5) / 30.0 + 1.5 * delta / h)
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

#[test]
fn val_velocity_is_rate_of_position() {
    for (name, traj) in cases() {
        let ps = traj.position_scale_rad_s;
        let h = 0.01;
        for t in times(&traj) {
            let s = traj.state_at(t);
            let d = fd4(
                |t| {
                    let s = traj.state_at(t);
                    [s.lat_rad, s.lon_rad, s.alt_m]
                },
                t,
                h,
            );
            let r = earth::Radii::at(s.lat_rad);
            let rn_h = r.meridian_m + s.alt_m;
            let re_h = r.prime_vertical_m + s.alt_m;
            let v_fd = Vector3::new(rn_h * d[0], re_h * s.lat_rad.cos() * d[1], -d[2]);
            // δ: one ulp of the angle, scaled to metres by the radius.
            let speed = s.v_n.norm();
            let tol_n = fd_tol(h, ps, speed, EPS * s.lat_rad.abs() * rn_h);
            let tol_e = fd_tol(h, ps, speed, EPS * s.lon_rad.abs() * re_h);
            let tol_d = fd_tol(h, ps, speed, EPS * s.alt_m.abs());
            for (i, tol) in [tol_n, tol_e, tol_d].into_iter().enumerate() {
                assert!(
                    (s.v_n[i] - v_fd[i]).abs() <= tol,
                    "{name} t={t} axis {i}: v {} fd {} tol {tol}",
                    s.v_n[i],
                    v_fd[i]
                );
            }
        }
    }
}

#[test]
fn val_quaternion_is_unit_to_all_orders() {
    for (name, traj) in cases() {
        for t in times(&traj) {
            let (_, q) = traj.state_and_raw_quaternion(t);
            let n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
            assert!((n2.value() - 1.0).abs() < 8.0 * EPS, "{name}: |q|² = {}", n2.value());
            let s = traj.rate_scale_rad_s;
            for k in 1..=2 {
                assert!(n2.deriv(k).abs() < 64.0 * EPS * s.powi(k as i32), "{name}: d^{k}|q|² = {}", n2.deriv(k));
            }
        }
    }
}

#[test]
fn val_body_rate_is_rate_of_attitude() {
    for (name, traj) in cases() {
        let s_rate = traj.rate_scale_rad_s;
        let h = 0.004 / s_rate;
        for t in times(&traj) {
            let s = traj.state_at(t);
            let dq = fd4(
                |t| {
                    let q = traj.state_at(t).q_nb;
                    [q.w, q.i, q.j, q.k]
                },
                t,
                h,
            );
            let qdot = Quaternion::new(dq[0], dq[1], dq[2], dq[3]);
            let p = s.q_nb.quaternion().conjugate() * qdot;
            let w_nb_fd = Vector3::new(p.i, p.j, p.k) * 2.0;
            // |q⁽⁵⁾| ≤ s⁵, δ ≈ 2 ulp; ω = 2 vec(q* q̇) doubles the error.
            let tol = 2.0 * 2.0 * fd_tol(h, s_rate, 1.0, 2.0 * EPS);
            assert!(
                (s.omega_nb_b - w_nb_fd).amax() <= tol,
                "{name} t={t}: ω_nb {:?} fd {:?} tol {tol}",
                s.omega_nb_b,
                w_nb_fd
            );
            // omega_ib_b from the navigation crate's own f64 earth model.
            let w_in_n = earth::earth_rate_n(s.lat_rad) + earth::transport_rate_n(s.lat_rad, s.alt_m, &s.v_n);
            let w_ib_expected = s.q_nb.inverse_transform_vector(&w_in_n) + w_nb_fd;
            assert!(
                (s.omega_ib_b - w_ib_expected).amax() <= tol + 1e-15 * w_in_n.norm(),
                "{name} t={t}: ω_ib {:?} expected {:?}",
                s.omega_ib_b,
                w_ib_expected
            );
        }
    }
}

#[test]
fn val_angular_acceleration_is_rate_of_body_rate() {
    for (name, traj) in cases() {
        let s_rate = traj.rate_scale_rad_s;
        let h = 0.002 / s_rate;
        for t in times(&traj) {
            let s = traj.state_at(t);
            let d = fd4(|t| traj.state_at(t).omega_ib_b.into(), t, h);
            // |ω⁽⁵⁾| ≤ |ω| s⁵ with |ω| ≤ s; δ ≈ 4 ulp of |ω|.
            let tol = fd_tol(h, s_rate, s_rate, 4.0 * EPS * s_rate);
            assert!((s.epsilon_b - v3(d)).amax() <= tol, "{name} t={t}: ε {:?} fd {:?} tol {tol}", s.epsilon_b, d);
        }
    }
}

#[test]
fn val_specific_force_matches_mechanization() {
    for (name, traj) in cases() {
        let ps = traj.position_scale_rad_s;
        let h = if ps > 0.0 { (0.004 / ps).min(0.01) } else { 0.01 };
        for t in times(&traj) {
            let s = traj.state_at(t);
            let a_fd = v3(fd4(|t| traj.state_at(t).v_n.into(), t, h));
            let speed = s.v_n.norm();
            let tol_a = fd_tol(h, ps, speed, 4.0 * EPS * speed);
            assert!((s.a_n - a_fd).amax() <= tol_a, "{name} t={t}: a {:?} fd {:?}", s.a_n, a_fd);
            // f_b from the navigation crate's f64 functions.
            let w_ie = earth::earth_rate_n(s.lat_rad);
            let w_en = earth::transport_rate_n(s.lat_rad, s.alt_m, &s.v_n);
            let g = traj.gravity_model().gravity_n(s.lat_rad, s.alt_m);
            let f_n = a_fd + (2.0 * w_ie + w_en).cross(&s.v_n) - g;
            let f_expected = s.q_nb.inverse_transform_vector(&f_n);
            let tol = tol_a + 1e-14 * g.norm();
            assert!(
                (s.f_b - f_expected).amax() <= tol,
                "{name} t={t}: f {:?} expected {:?} tol {tol}",
                s.f_b,
                f_expected
            );
        }
    }
}

/// Composite Simpson with Kahan-compensated sums (rounding ~ eps, not
/// ~ M eps).
fn simpson(traj: &Trajectory, t0: f64, t1: f64, m: usize) -> (Vector3<f64>, Vector3<f64>) {
    let h = (t1 - t0) / m as f64;
    let mut sum = [0.0f64; 6];
    let mut comp = [0.0f64; 6];
    for k in 0..=m {
        let w = if k == 0 || k == m {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let s = traj.state_at(t0 + h * k as f64);
        let vals = [s.omega_ib_b.x, s.omega_ib_b.y, s.omega_ib_b.z, s.f_b.x, s.f_b.y, s.f_b.z];
        for i in 0..6 {
            let y = w * vals[i] - comp[i];
            let t = sum[i] + y;
            comp[i] = (t - sum[i]) - y;
            sum[i] = t;
        }
    }
    let f = h / 3.0;
    (Vector3::new(sum[0], sum[1], sum[2]) * f, Vector3::new(sum[3], sum[4], sum[5]) * f)
}

#[test]
fn val_increment_matches_fine_simpson() {
    let m = 4000;
    for (name, traj) in cases() {
        let s_rate = traj.rate_scale_rad_s;
        for (t0, dt) in [(0.3 * traj.duration_s(), 0.01), (0.61 * traj.duration_s(), 0.1)] {
            let inc = traj.increment(t0, t0 + dt);
            assert_eq!(inc.time_s, t0 + dt);
            assert_relative_eq!(inc.dt_s, dt, max_relative = 1e-12);
            let (w_ref, f_ref) = simpson(&traj, t0, t0 + dt, m);
            let s = traj.state_at(t0);
            let w_mag = s.omega_ib_b.norm() + s_rate;
            let f_mag = s.f_b.norm() + 1.0;
            // Simpson truncation (h⁴ (b−a) |f⁗| / 180 with |f⁗| ≤ |f| s⁴)
            // ×10, plus 1e-14 relative rounding.
            let trunc = |mag: f64| 10.0 * (dt / m as f64).powi(4) * dt * mag * s_rate.powi(4) / 180.0;
            let tol_w = trunc(w_mag) + 1e-14 * w_mag * dt;
            let tol_f = trunc(f_mag) + 1e-14 * f_mag * dt;
            assert!(
                (inc.dtheta_b - w_ref).amax() <= tol_w,
                "{name} [{t0}, +{dt}]: dθ {:?} simpson {:?} diff {:e} tol {tol_w:e}",
                inc.dtheta_b,
                w_ref,
                (inc.dtheta_b - w_ref).amax()
            );
            assert!(
                (inc.dv_b - f_ref).amax() <= tol_f,
                "{name} [{t0}, +{dt}]: dv {:?} simpson {:?} diff {:e} tol {tol_f:e}",
                inc.dv_b,
                f_ref,
                (inc.dv_b - f_ref).amax()
            );
        }
    }
}

#[test]
fn val_increments_are_additive_and_antisymmetric() {
    for (name, traj) in cases() {
        let d = traj.duration_s();
        let s_rate = traj.rate_scale_rad_s;
        for (t0, t1, t2) in [(0.1 * d, 0.1 * d + 0.0037, 0.1 * d + 0.01), (0.4 * d, 0.45 * d, 0.47 * d)] {
            let a = traj.increment(t0, t1);
            let b = traj.increment(t1, t2);
            let whole = traj.increment(t0, t2);
            let dt = t2 - t0;
            let w_mag = traj.state_at(t0).omega_ib_b.norm() + s_rate;
            let f_mag = traj.state_at(t0).f_b.norm() + 1.0;
            let tol_w = 1e-14 * w_mag * dt;
            let tol_f = 1e-14 * f_mag * dt;
            assert!((whole.dtheta_b - a.dtheta_b - b.dtheta_b).amax() <= tol_w, "{name}: dθ not additive");
            assert!((whole.dv_b - a.dv_b - b.dv_b).amax() <= tol_f, "{name}: dv not additive");
            let back = traj.increment(t2, t0);
            assert!((whole.dtheta_b + back.dtheta_b).amax() <= tol_w, "{name}: dθ not antisymmetric");
            assert!((whole.dv_b + back.dv_b).amax() <= tol_f, "{name}: dv not antisymmetric");
            assert_eq!(back.dt_s, -whole.dt_s);
        }
    }
}

#[test]
fn val_stationary_matches_earth_model_exactly() {
    let p = StationaryParams { roll_deg: 10.0, pitch_deg: -5.0, heading_deg: 77.0, ..Default::default() };
    let traj = Trajectory::try_new(&Scenario::Stationary(p.clone())).unwrap();
    let lat = p.lat0_deg.to_radians();
    let q = UnitQuaternion::from_euler_angles(10f64.to_radians(), -5f64.to_radians(), 77f64.to_radians());
    let w = q.inverse_transform_vector(&earth::earth_rate_n(lat));
    let f = -q.inverse_transform_vector(&GravityModel::Wgs84.gravity_n(lat, p.alt0_m));
    for t in [0.0, 17.0, 3599.0] {
        let s = traj.state_at(t);
        assert_eq!(s.v_n, Vector3::zeros());
        assert_eq!(s.a_n, Vector3::zeros());
        assert_relative_eq!(s.lat_rad, lat);
        assert_relative_eq!(s.omega_ib_b, w, epsilon = 1e-15 * OMEGA_IE_RAD_S);
        assert_relative_eq!(s.f_b, f, epsilon = 1e-14);
        assert_relative_eq!(s.epsilon_b, Vector3::zeros(), epsilon = 1e-25);
        let inc = traj.increment(t, t + 1.5);
        assert_relative_eq!(inc.dtheta_b, w * 1.5, epsilon = 1e-15 * OMEGA_IE_RAD_S);
        assert_relative_eq!(inc.dv_b, f * 1.5, epsilon = 1e-13);
    }
}

#[test]
fn val_coning_body_rate_is_the_documented_formula() {
    for p in [
        ConingParams::default(),
        ConingParams {
            half_angle_deg: 30.0,
            frequency_hz: 0.7,
            roll_deg: 15.0,
            pitch_deg: 60.0,
            heading_deg: 90.0,
            ..Default::default()
        },
    ] {
        let traj = Trajectory::try_new(&Scenario::Coning(p.clone())).unwrap();
        let om = TAU * p.frequency_hz;
        let beta = p.half_angle_deg.to_radians();
        for t in [0.0, 0.0311, 0.5, 3.3, 9.99] {
            let s = traj.state_at(t);
            let (sn, cs) = (om * t).sin_cos();
            let w_nb = Vector3::new(-om * (1.0 - beta.cos()), -om * beta.sin() * sn, om * beta.sin() * cs);
            let e_nb = Vector3::new(0.0, -om * om * beta.sin() * cs, -om * om * beta.sin() * sn);
            assert_relative_eq!(s.omega_nb_b, w_nb, epsilon = 1e-13 * om);
            // ω_ib = C_bn ω_ie + ω_nb, and d/dt (C_bn ω_ie) = −ω_nb × C_bn ω_ie.
            let w_ie_b = s.q_nb.inverse_transform_vector(&earth::earth_rate_n(s.lat_rad));
            assert_relative_eq!(s.omega_ib_b, w_ie_b + w_nb, epsilon = 1e-13 * om);
            assert_relative_eq!(s.epsilon_b, e_nb - w_nb.cross(&w_ie_b), epsilon = 1e-13 * om * om);
        }
    }
}

#[test]
fn val_tumbling_rates_are_large_and_change_sign() {
    let traj = Trajectory::try_new(&Scenario::named("tumbling").unwrap()).unwrap();
    let (mut lo, mut hi, mut max_norm) = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY), 0.0f64);
    for t in traj.sample_times(50.0).unwrap() {
        let w = traj.state_at(t).omega_ib_b;
        lo = lo.inf(&w);
        hi = hi.sup(&w);
        max_norm = max_norm.max(w.norm());
    }
    for i in 0..3 {
        assert!(lo[i] < -1.0 && hi[i] > 1.0, "axis {i}: [{}, {}]", lo[i], hi[i]);
    }
    // A few hundred deg/s.
    assert!(max_norm > 200f64.to_radians() && max_norm < 1000f64.to_radians(), "{max_norm}");
}

#[test]
fn val_spinning_projectile_spins_at_the_set_rate() {
    let p = SpinningProjectileParams::default();
    let traj = Trajectory::try_new(&Scenario::SpinningProjectile(p.clone())).unwrap();
    for t in [0.0, 3.1, 12.0] {
        let s = traj.state_at(t);
        // ω_x = φ̇ − ψ̇ sin θ (ZYX kinematics) plus the Earth/transport part.
        let (_, pitch, _) = s.q_nb.euler_angles();
        let expected = TAU * p.spin_rate_hz - p.heading_rate_dps.to_radians() * pitch.sin();
        assert_relative_eq!(s.omega_nb_b.x, expected, epsilon = 1e-12);
        // Frozen radii: |Δlat| tan lat + |Δh| / R ≈ 1.2e-3 after 20 s.
        assert_relative_eq!(s.v_n.norm(), p.speed_mps, max_relative = 2e-3);
    }
}

#[test]
fn val_sine_velocity_is_the_sine_law_with_frozen_radii() {
    let p = SineVelocityParams::default();
    let traj = Trajectory::try_new(&Scenario::SineVelocity(p.clone())).unwrap();
    let lat0 = p.lat0_deg.to_radians();
    let r0 = earth::Radii::at(lat0);
    let om = TAU / p.period_s;
    for t in [0.0, 13.0, 150.0, 299.0] {
        let s = traj.state_at(t);
        let r = earth::Radii::at(s.lat_rad);
        let sine: [f64; 3] = std::array::from_fn(|i| {
            p.velocity_mean_mps[i] + p.velocity_amplitude_mps[i] * (om * t + p.phase_offset_deg[i].to_radians()).sin()
        });
        let k_n = (r.meridian_m + s.alt_m) / (r0.meridian_m + p.alt0_m);
        let k_e = (r.prime_vertical_m + s.alt_m) * s.lat_rad.cos() / ((r0.prime_vertical_m + p.alt0_m) * lat0.cos());
        assert_relative_eq!(s.v_n.x, sine[0] * k_n, max_relative = 1e-12);
        assert_relative_eq!(s.v_n.y, sine[1] * k_e, max_relative = 1e-12);
        assert_relative_eq!(s.v_n.z, sine[2], epsilon = 1e-12);
        // pyins attitude: roll 0, heading along the horizontal velocity.
        let (roll, pitch, heading) = s.q_nb.euler_angles();
        assert_relative_eq!(roll, 0.0, epsilon = 1e-14);
        assert_relative_eq!(heading, s.v_n.y.atan2(s.v_n.x), epsilon = 1e-14);
        assert_relative_eq!(pitch, s.v_n.z.atan2(s.v_n.x.hypot(s.v_n.y)), epsilon = 1e-14);
    }
}

#[test]
fn val_turning_vehicle_ramps_speed_and_banks_into_turns() {
    let p = TurningVehicleParams::default();
    let traj = Trajectory::try_new(&Scenario::TurningVehicle(p.clone())).unwrap();
    let s0 = traj.state_at(0.0);
    assert!(s0.v_n.xy().norm() >= p.initial_speed_mps);
    let s1 = traj.state_at(traj.duration_s());
    assert!(s1.v_n.xy().norm() >= 0.99 * p.final_speed_mps);
    let (mut left, mut right) = (false, false);
    for t in traj.sample_times(2.0).unwrap() {
        let s = traj.state_at(t);
        let (roll, pitch, _) = s.q_nb.euler_angles();
        assert!(roll.abs() < 5f64.to_radians() && pitch.abs() < 5f64.to_radians());
        // Heading rate in NED is ≈ the body-z rate for small roll/pitch.
        let turn = s.omega_nb_b.z;
        if turn.abs() > 0.05 {
            assert_eq!(roll.signum(), turn.signum(), "t={t}: roll {roll} turn {turn}");
            left |= turn < 0.0;
            right |= turn > 0.0;
        }
    }
    assert!(left && right);
}

#[test]
fn val_gauss_legendre_rule_is_exact_to_degree_15() {
    let (x, w) = &*GAUSS_LEGENDRE_8;
    for k in 0..16 {
        let q: f64 = x.iter().zip(w).map(|(x, w)| w * x.powi(k)).sum();
        let exact = if k % 2 == 0 { 2.0 / (k as f64 + 1.0) } else { 0.0 };
        assert!((q - exact).abs() < 4.0 * EPS, "x^{k}: {q} vs {exact}");
    }
    // Tabulated (Abramowitz & Stegun table 25.4) largest node and weight.
    let i = x.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
    assert_relative_eq!(x[i], 0.960_289_856_497_536_3, epsilon = 1e-15);
    assert_relative_eq!(w[i], 0.101_228_536_290_376_3, epsilon = 1e-15);
}

#[test]
fn bad_parameters_are_errors() {
    fn field_of(s: Scenario) -> &'static str {
        match Trajectory::try_new(&s) {
            Err(TrajectoryError::NonFinite { field, .. }) | Err(TrajectoryError::OutOfRange { field, .. }) => field,
            other => panic!("expected a parameter error, got {other:?}"),
        }
    }
    let st = |f: fn(&mut StationaryParams)| {
        let mut p = StationaryParams::default();
        f(&mut p);
        Scenario::Stationary(p)
    };
    assert_eq!(field_of(st(|p| p.lat0_deg = f64::NAN)), "lat0_deg");
    assert_eq!(field_of(st(|p| p.lat0_deg = 90.0)), "lat0_deg");
    assert_eq!(field_of(st(|p| p.lon0_deg = f64::INFINITY)), "lon0_deg");
    assert_eq!(field_of(st(|p| p.alt0_m = -1e5)), "alt0_m");
    assert_eq!(field_of(st(|p| p.duration_s = 0.0)), "duration_s");
    assert_eq!(field_of(st(|p| p.roll_deg = f64::NAN)), "roll_deg");
    assert_eq!(
        field_of(Scenario::SineVelocity(SineVelocityParams { period_s: -1.0, ..Default::default() })),
        "period_s"
    );
    assert_eq!(
        field_of(Scenario::Coning(ConingParams { half_angle_deg: 90.0, ..Default::default() })),
        "half_angle_deg"
    );
    assert_eq!(field_of(Scenario::Coning(ConingParams { frequency_hz: 0.0, ..Default::default() })), "frequency_hz");
    assert_eq!(
        field_of(Scenario::TurningVehicle(TurningVehicleParams { initial_speed_mps: 0.0, ..Default::default() })),
        "initial_speed_mps"
    );
    assert_eq!(
        field_of(Scenario::Tumbling(TumblingParams { wobble_frequency_hz: -1.0, ..Default::default() })),
        "wobble_frequency_hz"
    );
    assert_eq!(
        field_of(Scenario::SpinningProjectile(SpinningProjectileParams {
            spin_rate_hz: f64::NAN,
            ..Default::default()
        })),
        "spin_rate_hz"
    );
    // pyins' own default (zero velocity) has no heading: refused, with where.
    let still = Scenario::SineVelocity(SineVelocityParams {
        velocity_mean_mps: [0.0; 3],
        velocity_amplitude_mps: [1.0, 0.0, 0.0],
        ..Default::default()
    });
    match Trajectory::try_new(&still) {
        Err(e @ TrajectoryError::HorizontalSpeedTooLow { .. }) => {
            assert!(e.to_string().contains("horizontal speed"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    let err = Trajectory::try_new(&st(|p| p.lat0_deg = 91.0)).unwrap_err();
    assert!(err.to_string().contains("lat0_deg") && err.to_string().contains("91"), "{err}");
}

#[test]
fn val_sample_times_and_increment_stream() {
    let traj = Trajectory::try_new(&Scenario::Coning(ConingParams { duration_s: 1.0, ..Default::default() })).unwrap();
    let t: Vec<f64> = traj.sample_times(10.0).unwrap().collect();
    assert_eq!(t.len(), 11);
    assert_eq!(t[10], 1.0);
    let incs: Vec<Increment> = traj.increments(10.0).unwrap().collect();
    assert_eq!(incs.len(), 10);
    assert_eq!(incs[0].time_s, 0.1);
    let total = incs.iter().fold(Vector3::zeros(), |a, i| a + i.dtheta_b);
    assert_relative_eq!(total, traj.increment(0.0, 1.0).dtheta_b, epsilon = 1e-14);
    assert_eq!(traj.scenario().name(), "coning");
    // 0.29 s at 100 Hz has 30 samples although 0.29 * 100 rounds to
    // 28.999999999999996.
    let short =
        Trajectory::try_new(&Scenario::Coning(ConingParams { duration_s: 0.29, ..Default::default() })).unwrap();
    assert_eq!(short.sample_times(100.0).unwrap().count(), 30);
    assert_eq!(short.increments(100.0).unwrap().count(), 29);
    assert!(traj.sample_times(1e300).is_err());
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Trajectory>();
    assert!(traj.sample_times(0.0).is_err());
    assert!(traj.sample_times(f64::NAN).is_err());
    assert!(traj.increments(-5.0).is_err());
    // NaN time: NaN out, no panic.
    assert!(traj.increment(0.0, f64::NAN).dtheta_b.x.is_nan());
    assert!(traj.state_at(f64::NAN).f_b.x.is_nan());
}
