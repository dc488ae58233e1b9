//! Truth states and exact increments of a built scenario.

use std::f64::consts::{PI, TAU};
use std::sync::LazyLock;

use abins_navigation::earth::{self, GravityModel, OMEGA_IE_RAD_S};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::TrajectoryError;
use crate::earth_jet;
use crate::jet::{JQuat, JVec3, Jet, cross};
use crate::scenario::{
    ConingParams, Scenario, SineVelocityParams, SpinningProjectileParams, StationaryParams, TumblingParams,
    TurningVehicleParams,
};

/// The exact kinematic state at one instant (SI, frames as in the crate
/// docs). All fields are mutually consistent with the NED mechanization
/// to rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthState {
    /// Time since the scenario start, s.
    pub time_s: f64,
    /// Geodetic latitude, rad.
    pub lat_rad: f64,
    /// Longitude, rad.
    pub lon_rad: f64,
    /// Ellipsoidal height, m.
    pub alt_m: f64,
    /// Velocity relative to the Earth in NED, m/s.
    pub v_n: Vector3<f64>,
    /// Its time derivative `dv_n/dt`, m/s².
    pub a_n: Vector3<f64>,
    /// Attitude: maps body (FRD) vectors to NED.
    pub q_nb: UnitQuaternion<f64>,
    /// Angular rate of the body relative to NED, in body axes, rad/s
    /// (`2 vec(q_nb* ⊗ dq_nb/dt)`).
    pub omega_nb_b: Vector3<f64>,
    /// Inertial angular rate of the body in body axes, rad/s (the paper's ω;
    /// what a gyro triad measures).
    pub omega_ib_b: Vector3<f64>,
    /// `d(omega_ib_b)/dt`, rad/s² (the paper's ε).
    pub epsilon_b: Vector3<f64>,
    /// Specific force at the body origin in body axes, m/s² (the paper's
    /// apparent acceleration `w_O`).
    pub f_b: Vector3<f64>,
}

impl TruthState {
    /// The position, velocity and attitude part, as the navigation stage holds it.
    pub fn nav_state(&self) -> abins_navigation::NavState {
        abins_navigation::NavState {
            time_s: self.time_s,
            lat_rad: self.lat_rad,
            lon_rad: self.lon_rad,
            alt_m: self.alt_m,
            v_n: self.v_n,
            q_nb: self.q_nb,
        }
    }
}

/// Ideal integrating-sensor output over `[time_s − dt_s, time_s]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Increment {
    /// End of the interval, s.
    pub time_s: f64,
    /// Interval length, s.
    pub dt_s: f64,
    /// `∫ omega_ib_b dt`, rad (plain integral, no coning correction).
    pub dtheta_b: Vector3<f64>,
    /// `∫ f_b dt`, m/s (plain integral, no sculling correction).
    pub dv_b: Vector3<f64>,
}

/// A built scenario: validated parameters in SI, ready to be evaluated at
/// any time. Evaluation takes `&self` and allocates nothing, so one
/// instance can serve many threads.
#[derive(Debug, Clone)]
pub struct Trajectory {
    scenario: Scenario,
    motion: Motion,
    origin: Origin,
    duration_s: f64,
    gravity: GravityModel,
    /// Upper bound on the angular frequencies present in the body-frame
    /// integrands, rad/s; sets the quadrature sub-interval.
    rate_scale_rad_s: f64,
    /// The same for the position and velocity, rad/s (used by tests to
    /// pick finite-difference steps).
    #[cfg_attr(not(test), allow(dead_code))]
    position_scale_rad_s: f64,
}

/// Start point of the local displacement and the frozen radii used to map
/// it to geodetic coordinates.
#[derive(Debug, Clone, Copy)]
struct Origin {
    lat0: f64,
    lon0: f64,
    h0: f64,
    /// `R_N(lat0) + h0`.
    north_radius: f64,
    /// `(R_E(lat0) + h0) cos lat0`.
    east_radius: f64,
}

#[derive(Debug, Clone)]
enum Motion {
    Stationary {
        q: UnitQuaternion<f64>,
    },
    SineVelocity {
        mean: [f64; 3],
        amp: [f64; 3],
        omega: f64,
        phase: [f64; 3],
    },
    Spinning {
        v_n: [f64; 3],
        spin: f64,
        pitch0: f64,
        pitch_amp: f64,
        pitch_omega: f64,
        heading0: f64,
        heading_rate: f64,
    },
    Coning {
        q0: UnitQuaternion<f64>,
        omega: f64,
        beta: f64,
    },
    Turning {
        sin_track: f64,
        cos_track: f64,
        v0: f64,
        v1: f64,
        tau: f64,
        amp: f64,
        wavenumber: f64,
        bank_gain: f64,
        hill_amp: f64,
        hill_omega: f64,
    },
    Tumbling {
        rates: [f64; 3],
        wobble_amp: f64,
        wobble_omega: f64,
    },
}

/// Reference scale of the bank-angle law, m/s² (a fixed number, not the
/// local gravity, so the attitude law does not depend on the gravity model).
const BANK_G_MPS2: f64 = 9.81;

/// Largest rotation (rate scale × sub-interval) per Gauss–Legendre panel,
/// rad. The 8-point rule's error on `e^{iνt}` over a panel with `ν h = φ` is
/// about `h φ¹⁶ (8!)⁴ / (17 (16!)³) ≈ 1e-23 h φ¹⁶`, i.e. below 1e-38
/// relative at 0.1 rad: rounding is all that is left, even when the true
/// bandwidth is a few times the scale.
const MAX_PANEL_ROTATION_RAD: f64 = 0.1;

/// Smallest horizontal speed allowed where the heading follows the
/// velocity, m/s (the heading rate is |a| / v_h).
const MIN_HORIZONTAL_SPEED_MPS: f64 = 0.1;

/// 8-point Gauss–Legendre nodes and weights on [−1, 1].
static GAUSS_LEGENDRE_8: LazyLock<([f64; 8], [f64; 8])> = LazyLock::new(gauss_legendre::<8>);

/// Nodes and weights of the `M`-point Gauss–Legendre rule by Newton's
/// method on the Legendre polynomial (converges to rounding from the
/// Chebyshev-like initial guess).
fn gauss_legendre<const M: usize>() -> ([f64; M], [f64; M]) {
    let mut x = [0.0; M];
    let mut w = [0.0; M];
    let m = M as f64;
    for i in 0..M {
        let mut z = (PI * (i as f64 + 0.75) / (m + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // P_M(z) and P_M'(z) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=M {
                let k = k as f64;
                let p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = m * (z * p1 - p0) / (z * z - 1.0);
            let step = p1 / dp;
            z -= step;
            if step.abs() < 1e-17 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

struct Check;

impl Check {
    fn finite(field: &'static str, value: f64) -> Result<f64, TrajectoryError> {
        if value.is_finite() { Ok(value) } else { Err(TrajectoryError::NonFinite { field, value }) }
    }

    fn range(field: &'static str, value: f64, ok: bool, allowed: &'static str) -> Result<f64, TrajectoryError> {
        Check::finite(field, value)?;
        if ok { Ok(value) } else { Err(TrajectoryError::OutOfRange { field, value, allowed }) }
    }

    fn positive(field: &'static str, value: f64) -> Result<f64, TrajectoryError> {
        Check::range(field, value, value > 0.0, "> 0")
    }

    fn non_negative(field: &'static str, value: f64) -> Result<f64, TrajectoryError> {
        Check::range(field, value, value >= 0.0, ">= 0")
    }

    fn site(lat_deg: f64, lon_deg: f64, alt_m: f64) -> Result<Origin, TrajectoryError> {
        let lat = Check::range("lat0_deg", lat_deg, lat_deg.abs() < 90.0, "strictly between -90 and 90")?;
        let lon = Check::finite("lon0_deg", lon_deg)?;
        let h = Check::range("alt0_m", alt_m, (-1.0e4..=1.0e6).contains(&alt_m), "between -10 km and 1000 km")?;
        let (lat, lon) = (lat.to_radians(), lon.to_radians());
        let r = earth::Radii::at(lat);
        Ok(Origin {
            lat0: lat,
            lon0: lon,
            h0: h,
            north_radius: r.meridian_m + h,
            east_radius: (r.prime_vertical_m + h) * lat.cos(),
        })
    }

    fn finite3(field: &'static str, v: [f64; 3]) -> Result<[f64; 3], TrajectoryError> {
        for x in v {
            Check::finite(field, x)?;
        }
        Ok(v)
    }
}

fn euler_deg(roll: f64, pitch: f64, heading: f64) -> Result<UnitQuaternion<f64>, TrajectoryError> {
    let r = Check::finite("roll_deg", roll)?.to_radians();
    let p = Check::finite("pitch_deg", pitch)?.to_radians();
    let h = Check::finite("heading_deg", heading)?.to_radians();
    // nalgebra's (roll, pitch, yaw) is Rz(yaw) Ry(pitch) Rx(roll), ours.
    Ok(UnitQuaternion::from_euler_angles(r, p, h))
}

impl Trajectory {
    /// Validates the scenario parameters and converts them to SI.
    ///
    /// Errors: non-finite parameters, `|lat0| ≥ 90°`, heights outside
    /// [−10 km, 1000 km], non-positive durations, periods, wavelengths,
    /// speeds or time constants, negative frequencies, cone angles outside
    /// [0°, 90°), and (sine-velocity) a horizontal speed below 0.1 m/s
    /// anywhere in `[0, duration]`, where the velocity-aligned heading
    /// is undefined.
    pub fn try_new(scenario: &Scenario) -> Result<Self, TrajectoryError> {
        match scenario {
            Scenario::Stationary(p) => Trajectory::stationary(p, scenario),
            Scenario::SineVelocity(p) => Trajectory::sine_velocity(p, scenario),
            Scenario::SpinningProjectile(p) => Trajectory::spinning(p, scenario),
            Scenario::Coning(p) => Trajectory::coning(p, scenario),
            Scenario::TurningVehicle(p) => Trajectory::turning(p, scenario),
            Scenario::Tumbling(p) => Trajectory::tumbling(p, scenario),
        }
    }

    /// The scenario this was built from.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    fn build(
        scenario: &Scenario,
        motion: Motion,
        origin: Origin,
        duration_s: f64,
        gravity: GravityModel,
        rate_scale_rad_s: f64,
        position_scale_rad_s: f64,
    ) -> Result<Self, TrajectoryError> {
        Ok(Trajectory {
            scenario: scenario.clone(),
            motion,
            origin,
            duration_s: Check::positive("duration_s", duration_s)?,
            gravity,
            rate_scale_rad_s: rate_scale_rad_s + OMEGA_IE_RAD_S,
            position_scale_rad_s,
        })
    }

    fn stationary(p: &StationaryParams, scenario: &Scenario) -> Result<Self, TrajectoryError> {
        let origin = Check::site(p.lat0_deg, p.lon0_deg, p.alt0_m)?;
        let q = euler_deg(p.roll_deg, p.pitch_deg, p.heading_deg)?;
        Trajectory::build(scenario, Motion::Stationary { q }, origin, p.duration_s, p.gravity_model, 0.0, 0.0)
    }

    fn sine_velocity(p: &SineVelocityParams, scenario: &Scenario) -> Result<Self, TrajectoryError> {
        let origin = Check::site(p.lat0_deg, p.lon0_deg, p.alt0_m)?;
        let mean = Check::finite3("velocity_mean_mps", p.velocity_mean_mps)?;
        let amp = Check::finite3("velocity_amplitude_mps", p.velocity_amplitude_mps)?;
        let phase_deg = Check::finite3("phase_offset_deg", p.phase_offset_deg)?;
        let period = Check::positive("period_s", p.period_s)?;
        let duration = Check::positive("duration_s", p.duration_s)?;
        let omega = TAU / period;
        let phase = phase_deg.map(f64::to_radians);

        // The heading is atan2(v_E, v_N): find the smallest horizontal
        // speed of the sine law on a grid fine against the period (the
        // frozen-radii velocity differs from it by < 1e-2 relative for any
        // excursion this crate is meant for).
        let samples = ((duration / period * 2000.0).ceil() as usize).clamp(2000, 2_000_000);
        let (mut min_speed, mut min_time) = (f64::INFINITY, 0.0);
        for i in 0..=samples {
            let t = duration * i as f64 / samples as f64;
            let vn = mean[0] + amp[0] * (omega * t + phase[0]).sin();
            let ve = mean[1] + amp[1] * (omega * t + phase[1]).sin();
            let vh = vn.hypot(ve);
            if vh < min_speed {
                (min_speed, min_time) = (vh, t);
            }
        }
        if min_speed < MIN_HORIZONTAL_SPEED_MPS {
            return Err(TrajectoryError::HorizontalSpeedTooLow {
                min_speed_mps: min_speed,
                time_s: min_time,
                required_mps: MIN_HORIZONTAL_SPEED_MPS,
            });
        }
        // Attitude bandwidth: heading/pitch rates are at most |a| / v.
        let amp_norm = Vector3::from(amp).norm();
        let rate_scale = omega * (1.0 + amp_norm / min_speed);
        Trajectory::build(
            scenario,
            Motion::SineVelocity { mean, amp, omega, phase },
            origin,
            duration,
            p.gravity_model,
            rate_scale,
            omega,
        )
    }

    fn spinning(p: &SpinningProjectileParams, scenario: &Scenario) -> Result<Self, TrajectoryError> {
        let origin = Check::site(p.lat0_deg, p.lon0_deg, p.alt0_m)?;
        let speed = Check::non_negative("speed_mps", p.speed_mps)?;
        let spin = TAU * Check::finite("spin_rate_hz", p.spin_rate_hz)?;
        let pitch0 = Check::finite("pitch0_deg", p.pitch0_deg)?.to_radians();
        let pitch_amp = Check::finite("pitch_amplitude_deg", p.pitch_amplitude_deg)?.to_radians();
        let pitch_omega = TAU * Check::non_negative("pitch_frequency_hz", p.pitch_frequency_hz)?;
        let heading0 = Check::finite("heading0_deg", p.heading0_deg)?.to_radians();
        let heading_rate = Check::finite("heading_rate_dps", p.heading_rate_dps)?.to_radians();
        let v_n = [speed * pitch0.cos() * heading0.cos(), speed * pitch0.cos() * heading0.sin(), -speed * pitch0.sin()];
        let rate_scale = spin.abs() + pitch_omega * (1.0 + pitch_amp.abs()) + heading_rate.abs();
        Trajectory::build(
            scenario,
            Motion::Spinning { v_n, spin, pitch0, pitch_amp, pitch_omega, heading0, heading_rate },
            origin,
            p.duration_s,
            p.gravity_model,
            rate_scale,
            0.0,
        )
    }

    fn coning(p: &ConingParams, scenario: &Scenario) -> Result<Self, TrajectoryError> {
        let origin = Check::site(p.lat0_deg, p.lon0_deg, p.alt0_m)?;
        let beta =
            Check::range("half_angle_deg", p.half_angle_deg, (0.0..90.0).contains(&p.half_angle_deg), "in [0, 90)")?
                .to_radians();
        let omega = TAU * Check::positive("frequency_hz", p.frequency_hz)?;
        let q0 = euler_deg(p.roll_deg, p.pitch_deg, p.heading_deg)?;
        Trajectory::build(
            scenario,
            Motion::Coning { q0, omega, beta },
            origin,
            p.duration_s,
            p.gravity_model,
            2.0 * omega,
            0.0,
        )
    }

    fn turning(p: &TurningVehicleParams, scenario: &Scenario) -> Result<Self, TrajectoryError> {
        let origin = Check::site(p.lat0_deg, p.lon0_deg, p.alt0_m)?;
        let track = Check::finite("track_heading_deg", p.track_heading_deg)?.to_radians();
        // Along-track speed stays between v0 and v1 on t ≥ 0, so positive
        // speeds keep the heading defined.
        let v0 = Check::range(
            "initial_speed_mps",
            p.initial_speed_mps,
            p.initial_speed_mps >= MIN_HORIZONTAL_SPEED_MPS,
            ">= 0.1",
        )?;
        let v1 = Check::range(
            "final_speed_mps",
            p.final_speed_mps,
            p.final_speed_mps >= MIN_HORIZONTAL_SPEED_MPS,
            ">= 0.1",
        )?;
        let tau = Check::positive("speed_time_constant_s", p.speed_time_constant_s)?;
        let amp = Check::finite("slalom_amplitude_m", p.slalom_amplitude_m)?;
        let wavenumber = TAU / Check::positive("slalom_wavelength_m", p.slalom_wavelength_m)?;
        let bank_gain = Check::finite("bank_gain", p.bank_gain)?;
        let hill_amp = Check::finite("hill_amplitude_m", p.hill_amplitude_m)?;
        let hill_omega = TAU / Check::positive("hill_period_s", p.hill_period_s)?;
        let v_max = v0.max(v1);
        // Heading oscillates at v k with rate up to v A k²; the ramp and
        // hills add their own time scales.
        let position_scale = v_max * wavenumber * (1.0 + amp.abs() * wavenumber) + 1.0 / tau + hill_omega;
        let (sin_track, cos_track) = track.sin_cos();
        Trajectory::build(
            scenario,
            Motion::Turning { sin_track, cos_track, v0, v1, tau, amp, wavenumber, bank_gain, hill_amp, hill_omega },
            origin,
            p.duration_s,
            p.gravity_model,
            2.0 * position_scale,
            position_scale,
        )
    }

    fn tumbling(p: &TumblingParams, scenario: &Scenario) -> Result<Self, TrajectoryError> {
        let origin = Check::site(p.lat0_deg, p.lon0_deg, p.alt0_m)?;
        let rates = [
            Check::finite("roll_rate_dps", p.roll_rate_dps)?.to_radians(),
            Check::finite("pitch_rate_dps", p.pitch_rate_dps)?.to_radians(),
            Check::finite("heading_rate_dps", p.heading_rate_dps)?.to_radians(),
        ];
        let wobble_amp = Check::finite("wobble_amplitude_deg", p.wobble_amplitude_deg)?.to_radians();
        let wobble_omega = TAU * Check::non_negative("wobble_frequency_hz", p.wobble_frequency_hz)?;
        let rate_scale = rates.iter().map(|r| r.abs()).sum::<f64>() + wobble_omega * (1.0 + 3.0 * wobble_amp.abs());
        Trajectory::build(
            scenario,
            Motion::Tumbling { rates, wobble_amp, wobble_omega },
            origin,
            p.duration_s,
            p.gravity_model,
            rate_scale,
            0.0,
        )
    }

    /// Scenario length, s. The motion is analytic and can be evaluated
    /// outside `[0, duration]`, but parameter checks (e.g. the minimum
    /// horizontal speed) only cover that span.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Gravity model the truth is consistent with; replay with the same one.
    pub fn gravity_model(&self) -> GravityModel {
        self.gravity
    }

    /// Upper bound on the angular frequencies in the body-frame rates, rad/s
    /// (sets the quadrature panel length; useful to pick sample rates).
    pub fn rate_scale_rad_s(&self) -> f64 {
        self.rate_scale_rad_s
    }

    /// Local NED displacement from the origin, or `None` if the position
    /// is fixed.
    #[inline]
    fn displacement(&self, t: Jet) -> Option<JVec3> {
        match self.motion {
            Motion::Stationary { .. } | Motion::Coning { .. } | Motion::Tumbling { .. } => None,
            Motion::SineVelocity { mean, amp, omega, phase } => Some(std::array::from_fn(|i| {
                // ∫₀ᵗ (m + A sin(ωs + φ)) ds = m t + A/ω (cos φ − cos(ωt + φ)).
                t * mean[i] + (Jet::constant(phase[i].cos()) - (t * omega + phase[i]).cos()) * (amp[i] / omega)
            })),
            Motion::Spinning { v_n, .. } => Some([t * v_n[0], t * v_n[1], t * v_n[2]]),
            Motion::Turning { sin_track, cos_track, v0, v1, tau, amp, wavenumber, hill_amp, hill_omega, .. } => {
                let ramp = Jet::constant(1.0) - (t * (-1.0 / tau)).exp();
                let x = t * v1 - ramp * ((v1 - v0) * tau);
                let y = (x * wavenumber).sin() * amp;
                Some([
                    x * cos_track - y * sin_track,
                    x * sin_track + y * cos_track,
                    -((t * hill_omega).sin() * hill_amp),
                ])
            }
        }
    }

    /// Attitude `q_nb` as a jet (valid to at least second order), given
    /// the exact velocity jets (valid to third order).
    #[inline]
    fn attitude(&self, t: Jet, v_n: &JVec3) -> JQuat {
        match self.motion {
            Motion::Stationary { q } => JQuat::constant(&q),
            Motion::SineVelocity { .. } => {
                let vh = v_n[0].hypot(v_n[1]);
                let heading = v_n[1].atan2(v_n[0]);
                // pyins' sign convention (see SineVelocityParams).
                let pitch = v_n[2].atan2(vh);
                JQuat::from_euler(Jet::constant(0.0), pitch, heading)
            }
            Motion::Spinning { spin, pitch0, pitch_amp, pitch_omega, heading0, heading_rate, .. } => {
                let roll = t * spin;
                let pitch = (t * pitch_omega).sin() * pitch_amp + pitch0;
                let heading = t * heading_rate + heading0;
                JQuat::from_euler(roll, pitch, heading)
            }
            Motion::Coning { q0, omega, beta } => {
                let phase = t * omega;
                JQuat::constant(&q0)
                    .mul(&JQuat::rot_x(phase))
                    .mul(&JQuat::rot_y(Jet::constant(beta)))
                    .mul(&JQuat::rot_x(-phase))
            }
            Motion::Turning { bank_gain, .. } => {
                let vh = v_n[0].hypot(v_n[1]);
                let heading = v_n[1].atan2(v_n[0]);
                let pitch = (-v_n[2]).atan2(vh);
                let heading_rate = heading.derivative();
                let roll = (vh * heading_rate * (bank_gain / BANK_G_MPS2)).atan();
                JQuat::from_euler(roll, pitch, heading)
            }
            Motion::Tumbling { rates, wobble_amp, wobble_omega } => {
                let w = t * wobble_omega;
                let angle = |i: usize| t * rates[i] + (w + i as f64 * TAU / 3.0).sin() * wobble_amp;
                JQuat::from_euler(angle(0), angle(1), angle(2))
            }
        }
    }

    /// Geodetic position jets `(lat, lon, h)`.
    #[inline]
    fn position(&self, t: Jet) -> (Jet, Jet, Jet) {
        let o = &self.origin;
        match self.displacement(t) {
            None => (Jet::constant(o.lat0), Jet::constant(o.lon0), Jet::constant(o.h0)),
            Some(s) => (s[0] / o.north_radius + o.lat0, s[1] / o.east_radius + o.lon0, Jet::constant(o.h0) - s[2]),
        }
    }

    /// The exact state at `t_s` (any finite time; NaN in, NaN out).
    ///
    /// Cost: a few thousand flops, no allocation.
    pub fn state_at(&self, t_s: f64) -> TruthState {
        self.state_and_raw_quaternion(t_s).0
    }

    #[inline]
    fn state_and_raw_quaternion(&self, t_s: f64) -> (TruthState, JQuat) {
        let t = Jet::variable(t_s);
        let (lat, lon, h) = self.position(t);
        let radii = earth_jet::radii(lat);
        let (rn, re) = radii;
        // Velocity from the position, so the two agree exactly (valid to
        // order 3 from position jets valid to order 4).
        let v_n: JVec3 = [(rn + h) * lat.derivative(), (re + h) * lat.cos() * lon.derivative(), -h.derivative()];
        let q = self.attitude(t, &v_n);
        let omega_nb_b = q.body_rate();

        let w_ie = earth_jet::earth_rate_n(lat);
        let w_en = earth_jet::transport_rate_n(lat, h, &v_n, radii);
        let w_in: JVec3 = std::array::from_fn(|i| w_ie[i] + w_en[i]);
        let w_in_b = q.rotate_inverse(&w_in);
        let omega_ib_b: JVec3 = std::array::from_fn(|i| w_in_b[i] + omega_nb_b[i]);

        // Specific force only needs values: f_n = dv/dt + (2ω_ie + ω_en) × v − g.
        let a_n: JVec3 = std::array::from_fn(|i| v_n[i].derivative());
        let coriolis = cross(&std::array::from_fn(|i| w_ie[i] * 2.0 + w_en[i]), &v_n);
        let g = earth_jet::gravity_n(self.gravity, lat, h);
        let f_n = Vector3::from_fn(|i, _| a_n[i].value() + coriolis[i].value() - g[i].value());

        let q_nb = UnitQuaternion::new_normalize(Quaternion::new(q.w.value(), q.x.value(), q.y.value(), q.z.value()));
        let value = |v: &JVec3| Vector3::new(v[0].value(), v[1].value(), v[2].value());
        let rate = |v: &JVec3| Vector3::new(v[0].deriv(1), v[1].deriv(1), v[2].deriv(1));
        (
            TruthState {
                time_s: t_s,
                lat_rad: lat.value(),
                lon_rad: lon.value(),
                alt_m: h.value(),
                v_n: value(&v_n),
                a_n: value(&a_n),
                q_nb,
                omega_nb_b: value(&omega_nb_b),
                omega_ib_b: value(&omega_ib_b),
                epsilon_b: rate(&omega_ib_b),
                f_b: q_nb.inverse_transform_vector(&f_n),
            },
            q,
        )
    }

    /// Exact increments `∫ omega_ib_b dt` and `∫ f_b dt` over `[t0_s, t1_s]`.
    ///
    /// 8-point Gauss–Legendre on panels short enough that the body turns
    /// at most 0.1 rad on each (see [`Trajectory::rate_scale_rad_s`]), so
    /// the result is exact to rounding (≈1e-15 relative) and additive over
    /// adjacent intervals. `t1_s < t0_s` gives the negated integral; the
    /// cost grows with `|t1 − t0|`, about 8 state evaluations per panel.
    /// Non-finite times give NaN.
    pub fn increment(&self, t0_s: f64, t1_s: f64) -> Increment {
        let dt = t1_s - t0_s;
        let panels = (dt.abs() * self.rate_scale_rad_s / MAX_PANEL_ROTATION_RAD).ceil();
        if !panels.is_finite() {
            let nan = Vector3::repeat(f64::NAN);
            return Increment { time_s: t1_s, dt_s: dt, dtheta_b: nan, dv_b: nan };
        }
        let panels = (panels as usize).max(1);
        let (nodes, weights) = &*GAUSS_LEGENDRE_8;
        let mut dtheta = Vector3::zeros();
        let mut dv = Vector3::zeros();
        for p in 0..panels {
            // Panel ends from the interval ends (no accumulated steps).
            let a = t0_s + dt * (p as f64 / panels as f64);
            let b = t0_s + dt * ((p + 1) as f64 / panels as f64);
            let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
            let mut pw = Vector3::zeros();
            let mut pf = Vector3::zeros();
            for (x, w) in nodes.iter().zip(weights) {
                let s = self.state_at(mid + half * x);
                pw += s.omega_ib_b * *w;
                pf += s.f_b * *w;
            }
            dtheta += pw * half;
            dv += pf * half;
        }
        Increment { time_s: t1_s, dt_s: dt, dtheta_b: dtheta, dv_b: dv }
    }

    /// Index of the last sample time `k / rate_hz` not after the duration.
    fn last_sample(&self, rate_hz: f64) -> Result<(f64, u64), TrajectoryError> {
        let rate = Check::positive("rate_hz", rate_hz)?;
        // The small relative slack keeps e.g. 0.29 s at 100 Hz at sample 29
        // although the product rounds to 28.999999999999996.
        let last = (self.duration_s * rate * (1.0 + 1e-12)).floor();
        if last > u32::MAX as f64 {
            return Err(TrajectoryError::OutOfRange {
                field: "rate_hz",
                value: rate_hz,
                allowed: "at most 2^32 samples over the duration",
            });
        }
        Ok((rate, last as u64))
    }

    /// Sample times `k / rate_hz` for `k = 0, 1, …` up to the duration
    /// (computed from `k`, so there is no drift).
    pub fn sample_times(&self, rate_hz: f64) -> Result<impl Iterator<Item = f64> + use<>, TrajectoryError> {
        let (rate, last) = self.last_sample(rate_hz)?;
        Ok((0..=last).map(move |k| k as f64 / rate))
    }

    /// Consecutive increments between the [`Trajectory::sample_times`]
    /// (the first ends at `1 / rate_hz`).
    pub fn increments(&self, rate_hz: f64) -> Result<impl Iterator<Item = Increment> + '_, TrajectoryError> {
        let (rate, last) = self.last_sample(rate_hz)?;
        Ok((1..=last).map(move |k| self.increment((k - 1) as f64 / rate, k as f64 / rate)))
    }
}

#[cfg(test)]
mod tests;
