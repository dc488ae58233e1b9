//! Scenario descriptions: plain, serde-readable parameters of the built-in
//! analytic motions.
//!
//! This is the user-facing edge, so angles are in degrees (`_deg`, `_dps`)
//! and frequencies in hertz (`_hz`); everything else is SI. The
//! conversion to radians happens once in [`crate::Trajectory::try_new`].

use abins_navigation::earth::GravityModel;
use serde::{Deserialize, Serialize};

use crate::TrajectoryError;

/// One analytic motion and its parameters.
///
/// In TOML the variant is chosen by `kind` (kebab-case) and every other
/// key is optional (defaults below); unknown keys are an error so a typo
/// does not silently fall back to a default:
///
/// ```toml
/// kind = "coning"
/// half_angle_deg = 2.0
/// frequency_hz = 10.0
/// duration_s = 5.0
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Scenario {
    /// Fixed position and attitude: the body turns only with the Earth.
    Stationary(StationaryParams),
    /// NED velocity following a sine law (as pyins'
    /// `generate_sine_velocity_motion`), attitude along the velocity.
    SineVelocity(SineVelocityParams),
    /// Fast spin about body x with a nodding, slowly turning spin axis.
    SpinningProjectile(SpinningProjectileParams),
    /// Classical coning at a fixed position.
    Coning(ConingParams),
    /// A ground vehicle accelerating along a slalom track over hills.
    TurningVehicle(TurningVehicleParams),
    /// Large body rates about an axis that wanders through the body.
    Tumbling(TumblingParams),
}

const NAMES: &[&str] = &["stationary", "sine-velocity", "spinning-projectile", "coning", "turning-vehicle", "tumbling"];

impl Scenario {
    /// The built-in scenario `name` (one of [`Scenario::names`]) with
    /// default parameters.
    pub fn named(name: &str) -> Option<Scenario> {
        Some(match name {
            "stationary" => Scenario::Stationary(StationaryParams::default()),
            "sine-velocity" => Scenario::SineVelocity(SineVelocityParams::default()),
            "spinning-projectile" => Scenario::SpinningProjectile(SpinningProjectileParams::default()),
            "coning" => Scenario::Coning(ConingParams::default()),
            "turning-vehicle" => Scenario::TurningVehicle(TurningVehicleParams::default()),
            "tumbling" => Scenario::Tumbling(TumblingParams::default()),
            _ => return None,
        })
    }

    /// Like [`Scenario::named`], but an unknown name is an error listing
    /// the known ones (convenient for a CLI).
    pub fn try_named(name: &str) -> Result<Scenario, TrajectoryError> {
        Scenario::named(name)
            .ok_or_else(|| TrajectoryError::UnknownScenario { name: name.to_owned(), known: NAMES.join(", ") })
    }

    /// Names of the built-in scenarios, as used by `kind` in TOML.
    pub fn names() -> &'static [&'static str] {
        NAMES
    }

    /// This scenario's `kind` name.
    pub fn name(&self) -> &'static str {
        match self {
            Scenario::Stationary(_) => NAMES[0],
            Scenario::SineVelocity(_) => NAMES[1],
            Scenario::SpinningProjectile(_) => NAMES[2],
            Scenario::Coning(_) => NAMES[3],
            Scenario::TurningVehicle(_) => NAMES[4],
            Scenario::Tumbling(_) => NAMES[5],
        }
    }

    /// Parses a scenario from TOML text (syntax and unknown keys only;
    /// parameter ranges are checked by [`crate::Trajectory::try_new`]).
    pub fn from_toml_str(text: &str) -> Result<Scenario, TrajectoryError> {
        Ok(toml::from_str(text)?)
    }

    /// Writes the scenario as TOML (all parameters explicit).
    pub fn to_toml_string(&self) -> Result<String, TrajectoryError> {
        Ok(toml::to_string(self)?)
    }
}

/// Parameters of [`Scenario::Stationary`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StationaryParams {
    /// Geodetic latitude, deg (default 58).
    pub lat0_deg: f64,
    /// Longitude, deg (default 56).
    pub lon0_deg: f64,
    /// Ellipsoidal height, m (default 150).
    pub alt0_m: f64,
    /// Roll, deg (default 0).
    pub roll_deg: f64,
    /// Pitch, deg (default 0).
    pub pitch_deg: f64,
    /// Heading, deg (default 0).
    pub heading_deg: f64,
    /// Scenario length, s (default 3600).
    pub duration_s: f64,
    /// Gravity model the truth is consistent with (default `wgs84`).
    pub gravity_model: GravityModel,
}

impl Default for StationaryParams {
    fn default() -> Self {
        StationaryParams {
            lat0_deg: 58.0,
            lon0_deg: 56.0,
            alt0_m: 150.0,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            heading_deg: 0.0,
            duration_s: 3600.0,
            gravity_model: GravityModel::Wgs84,
        }
    }
}

/// Parameters of [`Scenario::SineVelocity`].
///
/// Intended NED velocity `v(t) = mean + amplitude ∘ sin(2πt/period +
/// phase)`. Exact consistency needs a closed-form position, so the NED
/// displacement `s(t) = ∫₀ᵗ v` is mapped to latitude, longitude and height
/// with the radii frozen at the start point:
/// `lat = lat0 + s_N / (R_N(lat0) + h0)`,
/// `lon = lon0 + s_E / ((R_E(lat0) + h0) cos lat0)`, `h = h0 − s_D`.
/// The truth `v_n` is the exact derivative of that position; it differs
/// from the sine law by the relative change of `R_N + h` (north) and of
/// `(R_E + h) cos lat` (east) since the start, about `|Δlat| tan lat +
/// |Δh| / R`: 1e-5 for excursions of tens of metres, 1e-3 after a few
/// kilometres at 58° (the defaults reach that at the end). The sine law
/// is a design target, not a truth to test against; the state is exact.
///
/// Attitude as pyins: roll 0, heading `atan2(v_E, v_N)`, pitch
/// `atan2(v_D, hypot(v_N, v_E))`, both from the exact `v_n`. Note pyins'
/// sign: positive pitch (nose up) while *descending*; keep the vertical
/// amplitude and mean at zero for a physically sensible attitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SineVelocityParams {
    /// Start latitude, deg (default 58).
    pub lat0_deg: f64,
    /// Start longitude, deg (default 56).
    pub lon0_deg: f64,
    /// Start height, m (default 100).
    pub alt0_m: f64,
    /// Mean NED velocity, m/s (default `[10, -5, 0]`).
    pub velocity_mean_mps: [f64; 3],
    /// Sine amplitude per NED axis, m/s (default `[5, 5, 0]`).
    pub velocity_amplitude_mps: [f64; 3],
    /// Period of the sine, s (default 60).
    pub period_s: f64,
    /// Phase offset per NED axis, deg (default `[0, 90, 0]`, pyins').
    pub phase_offset_deg: [f64; 3],
    /// Scenario length, s (default 300).
    pub duration_s: f64,
    /// Gravity model the truth is consistent with (default `wgs84`).
    pub gravity_model: GravityModel,
}

impl Default for SineVelocityParams {
    fn default() -> Self {
        SineVelocityParams {
            lat0_deg: 58.0,
            lon0_deg: 56.0,
            alt0_m: 100.0,
            velocity_mean_mps: [10.0, -5.0, 0.0],
            velocity_amplitude_mps: [5.0, 5.0, 0.0],
            period_s: 60.0,
            phase_offset_deg: [0.0, 90.0, 0.0],
            duration_s: 300.0,
            gravity_model: GravityModel::Wgs84,
        }
    }
}

/// Parameters of [`Scenario::SpinningProjectile`].
///
/// Attitude `C_b^n = Rz(ψ) Ry(θ) Rx(φ)` with spin `φ = 2π f_spin t`,
/// nodding pitch `θ = θ0 + A sin(2π f_p t)` and drifting heading
/// `ψ = ψ0 + ψ̇ t`. The velocity is constant in NED, `speed` along the
/// initial axis direction `(θ0, ψ0)`, mapped to latitude/longitude as in
/// [`SineVelocityParams`] (so the body axis stays within a few degrees of
/// the velocity: "forward-ish"; ballistics are not modelled).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpinningProjectileParams {
    /// Start latitude, deg (default 58).
    pub lat0_deg: f64,
    /// Start longitude, deg (default 56).
    pub lon0_deg: f64,
    /// Start height, m (default 1000).
    pub alt0_m: f64,
    /// Speed, m/s (default 300).
    pub speed_mps: f64,
    /// Spin rate about body x, rev/s (default 5, the paper's example;
    /// negative spins the other way).
    pub spin_rate_hz: f64,
    /// Mean pitch of the spin axis, deg (default 10).
    pub pitch0_deg: f64,
    /// Pitch nodding amplitude, deg (default 3).
    pub pitch_amplitude_deg: f64,
    /// Pitch nodding frequency, Hz (default 0.5).
    pub pitch_frequency_hz: f64,
    /// Initial heading, deg (default 45).
    pub heading0_deg: f64,
    /// Heading drift rate, deg/s (default 0.5).
    pub heading_rate_dps: f64,
    /// Scenario length, s (default 20).
    pub duration_s: f64,
    /// Gravity model the truth is consistent with (default `wgs84`).
    pub gravity_model: GravityModel,
}

impl Default for SpinningProjectileParams {
    fn default() -> Self {
        SpinningProjectileParams {
            lat0_deg: 58.0,
            lon0_deg: 56.0,
            alt0_m: 1000.0,
            speed_mps: 300.0,
            spin_rate_hz: 5.0,
            pitch0_deg: 10.0,
            pitch_amplitude_deg: 3.0,
            pitch_frequency_hz: 0.5,
            heading0_deg: 45.0,
            heading_rate_dps: 0.5,
            duration_s: 20.0,
            gravity_model: GravityModel::Wgs84,
        }
    }
}

/// Parameters of [`Scenario::Coning`].
///
/// Attitude `q_nb(t) = q0 ⊗ Rx(Ωt) ⊗ Ry(β) ⊗ Rx(−Ωt)` with `Ω = 2π f`,
/// cone half-angle `β` and `q0` from the roll/pitch/heading below, at a
/// fixed position. The body rate relative to NED is exactly
///
/// ```text
/// ω_nb^b(t) = ( −Ω (1 − cos β),  −Ω sin β sin Ωt,  Ω sin β cos Ωt )
/// ε_nb^b(t) = (  0,              −Ω² sin β cos Ωt, −Ω² sin β sin Ωt )
/// ```
///
/// (a transverse rate of magnitude `Ω sin β` rotating at `Ω`, and a
/// constant axial rate). The truth `omega_ib_b` adds the Earth rate seen in
/// the body, `C_bn ω_ie^n`, which is not constant in body axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConingParams {
    /// Latitude, deg (default 58).
    pub lat0_deg: f64,
    /// Longitude, deg (default 56).
    pub lon0_deg: f64,
    /// Height, m (default 150).
    pub alt0_m: f64,
    /// Cone half-angle β, deg, in [0, 90) (default 1).
    pub half_angle_deg: f64,
    /// Coning frequency `f = Ω / 2π`, Hz, positive (default 5).
    pub frequency_hz: f64,
    /// Roll of `q0`, deg (default 0).
    pub roll_deg: f64,
    /// Pitch of `q0`, deg (default 0).
    pub pitch_deg: f64,
    /// Heading of `q0`, deg (default 0).
    pub heading_deg: f64,
    /// Scenario length, s (default 10).
    pub duration_s: f64,
    /// Gravity model the truth is consistent with (default `wgs84`).
    pub gravity_model: GravityModel,
}

impl Default for ConingParams {
    fn default() -> Self {
        ConingParams {
            lat0_deg: 58.0,
            lon0_deg: 56.0,
            alt0_m: 150.0,
            half_angle_deg: 1.0,
            frequency_hz: 5.0,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            heading_deg: 0.0,
            duration_s: 10.0,
            gravity_model: GravityModel::Wgs84,
        }
    }
}

/// Parameters of [`Scenario::TurningVehicle`].
///
/// Along-track distance `x(t) = v1 t − (v1 − v0) τ (1 − e^{−t/τ})` (speed
/// ramps smoothly from `v0` to `v1` with time constant `τ`), lateral
/// offset `y = A sin(2π x / λ)` (a slalom, so the heading rate changes
/// sign smoothly), height `h = h0 + H sin(2π t / T_h)`. The track points
/// along `track_heading`; the displacement is mapped to latitude/longitude
/// as in [`SineVelocityParams`]. Heading and pitch follow the exact
/// velocity (`ψ = atan2(v_E, v_N)`, `θ = atan2(−v_D, v_h)`, nose along the
/// path); roll leans into the turn by a fraction of the coordinated-turn
/// bank: `φ = atan(k v_h ψ̇ / 9.81)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TurningVehicleParams {
    /// Start latitude, deg (default 58).
    pub lat0_deg: f64,
    /// Start longitude, deg (default 56).
    pub lon0_deg: f64,
    /// Mean height, m (default 120).
    pub alt0_m: f64,
    /// Direction of the track, deg from north (default 30).
    pub track_heading_deg: f64,
    /// Along-track speed at t = 0, m/s, positive (default 5).
    pub initial_speed_mps: f64,
    /// Along-track speed reached, m/s, positive (default 20).
    pub final_speed_mps: f64,
    /// Speed ramp time constant τ, s, positive (default 15).
    pub speed_time_constant_s: f64,
    /// Slalom lateral amplitude A, m (default 15).
    pub slalom_amplitude_m: f64,
    /// Slalom wavelength λ, m, positive (default 300).
    pub slalom_wavelength_m: f64,
    /// Fraction k of the coordinated-turn bank angle (default 0.1).
    pub bank_gain: f64,
    /// Hill amplitude H, m (default 2).
    pub hill_amplitude_m: f64,
    /// Hill period `T_h`, s, positive (default 60).
    pub hill_period_s: f64,
    /// Scenario length, s (default 120).
    pub duration_s: f64,
    /// Gravity model the truth is consistent with (default `wgs84`).
    pub gravity_model: GravityModel,
}

impl Default for TurningVehicleParams {
    fn default() -> Self {
        TurningVehicleParams {
            lat0_deg: 58.0,
            lon0_deg: 56.0,
            alt0_m: 120.0,
            track_heading_deg: 30.0,
            initial_speed_mps: 5.0,
            final_speed_mps: 20.0,
            speed_time_constant_s: 15.0,
            slalom_amplitude_m: 15.0,
            slalom_wavelength_m: 300.0,
            bank_gain: 0.1,
            hill_amplitude_m: 2.0,
            hill_period_s: 60.0,
            duration_s: 120.0,
            gravity_model: GravityModel::Wgs84,
        }
    }
}

/// Parameters of [`Scenario::Tumbling`].
///
/// `C_b^n = Rz(ψ) Ry(θ) Rx(φ)` with every Euler angle turning at a
/// constant rate plus a common wobble, `φ = φ̇ t + W sin(2π f_w t)`,
/// `θ = θ̇ t + W sin(2π f_w t + 2π/3)`, `ψ = ψ̇ t + W sin(2π f_w t + 4π/3)`,
/// at a fixed position. The attitude is built from quaternions, so passing
/// through pitch ±90° is harmless. With the defaults the body rate is a few
/// hundred deg/s and each body component changes sign (the heading rate
/// exceeds the roll rate, so `ω_x = φ̇ − ψ̇ sin θ + …` does too).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TumblingParams {
    /// Latitude, deg (default 58).
    pub lat0_deg: f64,
    /// Longitude, deg (default 56).
    pub lon0_deg: f64,
    /// Height, m (default 150).
    pub alt0_m: f64,
    /// Roll rate φ̇, deg/s (default 200).
    pub roll_rate_dps: f64,
    /// Pitch rate θ̇, deg/s (default 40; the slow axis change).
    pub pitch_rate_dps: f64,
    /// Heading rate ψ̇, deg/s (default −250).
    pub heading_rate_dps: f64,
    /// Wobble amplitude W, deg (default 10).
    pub wobble_amplitude_deg: f64,
    /// Wobble frequency, Hz, non-negative (default 0.5).
    pub wobble_frequency_hz: f64,
    /// Scenario length, s (default 60).
    pub duration_s: f64,
    /// Gravity model the truth is consistent with (default `wgs84`).
    pub gravity_model: GravityModel,
}

impl Default for TumblingParams {
    fn default() -> Self {
        TumblingParams {
            lat0_deg: 58.0,
            lon0_deg: 56.0,
            alt0_m: 150.0,
            roll_rate_dps: 200.0,
            pitch_rate_dps: 40.0,
            heading_rate_dps: -250.0,
            wobble_amplitude_deg: 10.0,
            wobble_frequency_hz: 0.5,
            duration_s: 60.0,
            gravity_model: GravityModel::Wgs84,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_every_name_round_trips_through_toml() {
        for &name in Scenario::names() {
            let s = Scenario::named(name).unwrap();
            assert_eq!(s.name(), name);
            let text = s.to_toml_string().unwrap();
            assert!(text.contains(&format!("kind = \"{name}\"")), "{text}");
            let back = Scenario::from_toml_str(&text).unwrap();
            assert_eq!(back, s, "{text}");
        }
        assert!(Scenario::named("no-such").is_none());
        let err = Scenario::try_named("no-such").unwrap_err();
        assert!(err.to_string().contains("coning"), "{err}");
    }

    #[test]
    fn val_toml_defaults_and_overrides() {
        let s = Scenario::from_toml_str("kind = \"coning\"\nhalf_angle_deg = 2.5\ngravity_model = \"linear-height\"\n")
            .unwrap();
        let Scenario::Coning(p) = s else { panic!("wrong kind") };
        assert_eq!(p.half_angle_deg, 2.5);
        assert_eq!(p.frequency_hz, ConingParams::default().frequency_hz);
        assert_eq!(p.gravity_model, GravityModel::LinearHeight);
    }

    #[test]
    fn toml_rejects_typos_and_unknown_kinds() {
        let err = Scenario::from_toml_str("kind = \"coning\"\nhalf_angel_deg = 2.0\n").unwrap_err();
        assert!(err.to_string().contains("half_angel_deg"), "{err}");
        let err = Scenario::from_toml_str("kind = \"looping\"\n").unwrap_err();
        assert!(err.to_string().contains("looping"), "{err}");
        let err = Scenario::from_toml_str("half_angle_deg = 2.0\n").unwrap_err();
        assert!(err.to_string().contains("kind"), "{err}");
        // serde's internally tagged enums buffer the table, so toml cannot
        // point at the key; the message still names the bad value.
        let err = Scenario::from_toml_str("kind = \"stationary\"\nlat0_deg = \"north\"\n").unwrap_err();
        assert!(err.to_string().contains("north"), "{err}");
    }
}
