//! The NED strapdown mechanization: one compensated body interval in, the
//! next position, velocity and attitude out.
//!
//! # Velocity update
//!
//! Let `n(k−1)` be the navigation frame frozen at the start of the interval
//! (an inertially fixed frame for the duration of the step). The velocity
//! resolved in it, `u(t) = C_{n(t)}^{n(k−1)} v^n(t)`, obeys
//! `u̇ = C_{b(t)}^{n(k−1)} f^b + C_{n(t)}^{n(k−1)} (g^n − ω_ie^n × v^n)`
//! exactly (the frame-rotation part `ω_in × v` of the usual Coriolis term
//! cancels against the rotation of the frame). Hence
//!
//! ```text
//! v(k) = exp(−ζ) [ v(k−1) + C_b^n(k−1) Δv_sf^b + K(ζ) (g^n − ω_ie^n × v^n)_mid Δt ]
//! ```
//!
//! with `ζ = ω_in^n Δt` the navigation-frame rotation over the step,
//! `K(ζ) = ∫₀¹ exp(u ζ×) du` ([`abins_attitude::rotation::rotation_mean`])
//! and `Δv_sf^b = K(Δθ) Δv + sculling` from [`abins_attitude::compensation`].
//! Both integrals use the same kernel `K`, so a body at rest on the
//! rotating Earth (where `C_b^n K(Δθ) C_n^b = K(ζ)` and `f^n = −g^n`) stays
//! at rest to rounding.
//! Gravity and Earth rate are evaluated at the interval midpoint (position
//! and velocity extrapolated with the previous step's rates).
//!
//! # Position update
//!
//! Trapezoidal velocity with the radii of curvature at the midpoint:
//! `lat += v̄_N Δt / (R_N + h)`, `lon += v̄_E Δt / ((R_E + h) cos L)`,
//! `h −= v̄_D Δt`.
//!
//! # Attitude update
//!
//! `q_nb(k) = exp(−ζ) ⊗ q_nb(k−1) ⊗ exp(φ)` by
//! [`abins_attitude::AttitudeIntegrator`], with the same `ζ`.

use crate::earth::{self, GravityModel, Radii};
use crate::error::NavError;
use crate::state::NavState;
use abins_attitude::rotation::{quat_from_rotation_vector, rotation_mean};
use abins_attitude::{AttitudeIntegrator, BodyIncrement};
use nalgebra::Vector3;

/// Which Earth the mechanization navigates over (serde: `{ model =
/// "wgs84", gravity = "wgs84" }` or `{ model = "flat-local", gravity_mps2 =
/// 9.80665 }`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum EarthModel {
    /// WGS-84 ellipsoid, rotating at `ω_ie`, with the chosen normal-gravity model.
    Wgs84 {
        /// Normal gravity's variation with height.
        gravity: GravityModel,
    },
    /// Flat, non-rotating Earth for lab data: constant gravity along +down,
    /// no Earth rate, no transport rate; latitude and longitude advance
    /// with the radii of curvature of the initial point held fixed (a local
    /// tangent-plane map), so output stays in the same columns.
    FlatLocal {
        /// Gravity magnitude, m/s² (for example 9.80665).
        gravity_mps2: f64,
    },
}

/// Standard gravity, m/s² (the flat Earth's default).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

impl Default for EarthModel {
    fn default() -> Self {
        EarthModel::Wgs84 { gravity: GravityModel::Wgs84 }
    }
}

/// Earth quantities at one point, cached between steps.
#[derive(Debug, Clone, Copy)]
struct Local {
    omega_ie_n: Vector3<f64>,
    omega_en_n: Vector3<f64>,
    g_n: Vector3<f64>,
    /// 1 / (R_N + h), 1/m.
    inv_rn_h: f64,
    /// 1 / ((R_E + h) cos L), 1/m.
    inv_re_h_cos: f64,
}

/// Strapdown mechanization over one [`EarthModel`].
#[derive(Debug, Clone)]
pub struct Mechanization {
    state: NavState,
    earth: EarthModel,
    attitude: AttitudeIntegrator,
    /// `(R_N + h, (R_E + h) cos L)` fixed at the initial point, for `FlatLocal`, m.
    flat_radii_m: (f64, f64),
    /// Earth quantities at the previous step's midpoint (predictor input).
    last: Local,
    /// Velocity one step before the state's, m/s (for the midpoint extrapolation).
    v_previous: Vector3<f64>,
}

impl Mechanization {
    /// Start from `initial` (validated) over `earth`.
    pub fn try_new(initial: NavState, earth: EarthModel) -> Result<Self, NavError> {
        initial.validate()?;
        if let EarthModel::FlatLocal { gravity_mps2 } = earth
            && !(gravity_mps2.is_finite() && gravity_mps2 >= 0.0)
        {
            return Err(NavError::InvalidParameter { what: "flat-Earth gravity, m/s²", value: gravity_mps2 });
        }
        let r = Radii::at(initial.lat_rad);
        let mut m = Mechanization {
            state: initial,
            earth,
            attitude: AttitudeIntegrator::new(initial.q_nb),
            flat_radii_m: (r.meridian_m + initial.alt_m, (r.prime_vertical_m + initial.alt_m) * initial.lat_rad.cos()),
            v_previous: initial.v_n,
            last: Local {
                omega_ie_n: Vector3::zeros(),
                omega_en_n: Vector3::zeros(),
                g_n: Vector3::zeros(),
                inv_rn_h: 0.0,
                inv_re_h_cos: 0.0,
            },
        };
        let (lat, alt, v) = (initial.lat_rad, initial.alt_m, initial.v_n);
        m.last = m.local(lat, alt, &v);
        Ok(m)
    }

    /// The current state.
    pub fn state(&self) -> &NavState {
        &self.state
    }

    /// The Earth model in use.
    pub fn earth(&self) -> EarthModel {
        self.earth
    }

    /// The Earth's rate `ω_ie` at the current latitude and attitude, in
    /// body axes, rad/s: what gyros read on a body at rest on the Earth
    /// (zero on the flat, non-rotating Earth). The state's velocity does
    /// not enter: at rest it is zero, whatever the solution says.
    pub fn earth_rate_b(&self) -> Vector3<f64> {
        let s = &self.state;
        let local = self.local(s.lat_rad, s.alt_m, &Vector3::zeros());
        s.q_nb.inverse_transform_vector(&local.omega_ie_n)
    }

    /// Replace the state (for example after an external fix); the Earth model stays.
    pub fn set_state(&mut self, state: NavState) -> Result<(), NavError> {
        state.validate()?;
        self.state = state;
        self.attitude.set_q_nb(state.q_nb);
        self.v_previous = state.v_n;
        self.last = self.local(state.lat_rad, state.alt_m, &state.v_n);
        Ok(())
    }

    /// Earth quantities at a point (one `sin_cos`, one `sqrt`, three divisions).
    #[inline]
    fn local(&self, lat_rad: f64, alt_m: f64, v_n: &Vector3<f64>) -> Local {
        match self.earth {
            EarthModel::Wgs84 { gravity } => {
                let (sin_lat, cos_lat) = lat_rad.sin_cos();
                let sin2 = sin_lat * sin_lat;
                let inv_sqrt_x = 1.0 / (1.0 - earth::E2 * sin2).sqrt();
                let re = earth::A_M * inv_sqrt_x;
                let rn = re * (1.0 - earth::E2) * inv_sqrt_x * inv_sqrt_x;
                let inv_rn_h = 1.0 / (rn + alt_m);
                let inv_re_h = 1.0 / (re + alt_m);
                let inv_cos = 1.0 / cos_lat;
                Local {
                    omega_ie_n: Vector3::new(earth::OMEGA_IE_RAD_S * cos_lat, 0.0, -earth::OMEGA_IE_RAD_S * sin_lat),
                    omega_en_n: Vector3::new(
                        v_n.y * inv_re_h,
                        -v_n.x * inv_rn_h,
                        -v_n.y * sin_lat * inv_cos * inv_re_h,
                    ),
                    g_n: Vector3::new(0.0, 0.0, gravity.gravity_from_sin2(sin2, inv_sqrt_x, alt_m)),
                    inv_rn_h,
                    inv_re_h_cos: inv_re_h * inv_cos,
                }
            }
            EarthModel::FlatLocal { gravity_mps2 } => Local {
                omega_ie_n: Vector3::zeros(),
                omega_en_n: Vector3::zeros(),
                g_n: Vector3::new(0.0, 0.0, gravity_mps2),
                inv_rn_h: 1.0 / self.flat_radii_m.0,
                inv_re_h_cos: 1.0 / self.flat_radii_m.1,
            },
        }
    }

    /// Advance by one compensated interval, which must start at the state's time.
    pub fn step(&mut self, inc: &BodyIncrement) -> Result<&NavState, NavError> {
        let s = self.state;
        let h = inc.dt_s;
        if !(h > 0.0 && h.is_finite()) {
            return Err(NavError::InvalidParameter { what: "interval length dt, s", value: h });
        }
        // Tolerate rounding in accumulated times (1e-9 relative).
        if (inc.t_start_s - s.time_s).abs() > 1e-9 * s.time_s.abs().max(1.0) {
            return Err(NavError::TimeMismatch { state_s: s.time_s, start_s: inc.t_start_s });
        }
        let c_nb = s.q_nb;
        let dv_sf_n = c_nb.transform_vector(&inc.dv_sf_b);

        // Midpoint velocity extrapolated from the previous step's change
        // (second order; exactly v at rest, so a body at rest sees no
        // spurious Coriolis or transport term).
        let p = &self.last;
        let v_mid = s.v_n + (s.v_n - self.v_previous) * 0.5;
        let lat_mid = s.lat_rad + 0.5 * h * v_mid.x * p.inv_rn_h;
        let alt_mid = s.alt_m - 0.5 * h * v_mid.z;

        let mid = self.local(lat_mid, alt_mid, &v_mid);
        let zeta = (mid.omega_ie_n + mid.omega_en_n) * h;
        let gravity_coriolis = mid.g_n - mid.omega_ie_n.cross(&v_mid);
        let u = s.v_n + dv_sf_n + rotation_mean(&zeta, &gravity_coriolis) * h;
        let q_nn = quat_from_rotation_vector(&(-zeta));
        let v_new = q_nn.transform_vector(&u);

        let v_avg = (s.v_n + v_new) * 0.5;
        let mut attitude = self.attitude;
        let q_new = attitude.update_with(&inc.phi_b, &q_nn);
        let next = NavState {
            time_s: inc.t_start_s + h,
            lat_rad: s.lat_rad + h * v_avg.x * mid.inv_rn_h,
            lon_rad: s.lon_rad + h * v_avg.y * mid.inv_re_h_cos,
            alt_m: s.alt_m - h * v_avg.z,
            v_n: v_new,
            q_nb: q_new,
        };
        // One cheap test on the hot path; the full check names the culprit.
        // A state that fails is not taken: the mechanization keeps the last
        // good one (and the caller gets the error), so a NaN never becomes
        // the navigation solution.
        let sum = next.lon_rad + next.alt_m + v_new.x + v_new.y + v_new.z + q_new.coords.sum();
        if !(next.lat_rad.abs() <= crate::state::MAX_ABS_LAT_RAD && sum.is_finite()) {
            next.validate()?;
        }
        self.state = next;
        self.attitude = attitude;
        self.last = mid;
        self.v_previous = s.v_n;
        Ok(&self.state)
    }
}
