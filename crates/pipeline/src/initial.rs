//! The initial navigation state as users give it (degrees at this edge),
//! shared by the CLI's `replay` and `strapdown` and the Python bindings:
//! the values given ([`InitialValues`]), their rules ([`InitialValues::resolve`])
//! and where a replay starts ([`replay_start`]).

use crate::{PipelineError, ReplayFiles};
use abins_attitude::quat_from_euler;
use abins_navigation::{EarthModel, NavState};
use nalgebra::Vector3;

/// Initial-state values as given (CLI flags over an init file, or Python
/// keywords): degrees, m and m/s, each optional.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct InitialValues {
    /// Latitude, deg.
    pub lat_deg: Option<f64>,
    /// Longitude, deg.
    pub lon_deg: Option<f64>,
    /// Height, m (default 0).
    pub alt_m: Option<f64>,
    /// Roll, deg (default: levelled, else 0).
    pub roll_deg: Option<f64>,
    /// Pitch, deg (default: levelled, else 0).
    pub pitch_deg: Option<f64>,
    /// Heading, deg (default 0).
    pub heading_deg: Option<f64>,
    /// North velocity, m/s (default 0).
    pub vn_mps: Option<f64>,
    /// East velocity, m/s (default 0).
    pub ve_mps: Option<f64>,
    /// Down velocity, m/s (default 0).
    pub vd_mps: Option<f64>,
}

impl InitialValues {
    /// Whether any value is given.
    pub fn any(&self) -> bool {
        self.named().iter().any(|(v, _)| v.is_some())
    }

    fn named(&self) -> [(Option<f64>, &'static str); 9] {
        [
            (self.lat_deg, "lat"),
            (self.lon_deg, "lon"),
            (self.alt_m, "alt"),
            (self.roll_deg, "roll"),
            (self.pitch_deg, "pitch"),
            (self.heading_deg, "heading"),
            (self.vn_mps, "vn"),
            (self.ve_mps, "ve"),
            (self.vd_mps, "vd"),
        ]
    }

    /// The values checked and completed: every given value finite, the
    /// latitude inside (−90°, 90°), latitude and longitude required unless
    /// `lab_allowed` and neither is given (then a lab frame's start at
    /// 0, 0: `(initial, true)`).
    pub fn resolve(&self, lab_allowed: bool) -> Result<(Initial, bool), PipelineError> {
        let bad = |m: String| Err(PipelineError::Config(m));
        if let Some((Some(x), name)) = self.named().into_iter().find(|(v, _)| v.is_some_and(|x| !x.is_finite())) {
            return bad(format!("initial {name} is not finite: {x}"));
        }
        let lab = lab_allowed && self.lat_deg.is_none() && self.lon_deg.is_none();
        let (lat_deg, lon_deg) = if lab {
            (0.0, 0.0)
        } else {
            let (Some(lat), Some(lon)) = (self.lat_deg, self.lon_deg) else {
                let name = if self.lat_deg.is_none() { "lat" } else { "lon" };
                return bad(format!("initial {name} is required (flag --{name} or `{name}_...` in --init FILE)"));
            };
            if lat.abs() >= 90.0 {
                return bad(format!("initial latitude {lat} deg is outside (-90, 90)"));
            }
            (lat, lon)
        };
        let z = |x: Option<f64>| x.unwrap_or(0.0);
        let initial = Initial {
            lat_deg,
            lon_deg,
            alt_m: z(self.alt_m),
            roll_deg: self.roll_deg,
            pitch_deg: self.pitch_deg,
            heading_deg: z(self.heading_deg),
            v_n: Vector3::new(z(self.vn_mps), z(self.ve_mps), z(self.vd_mps)),
        };
        Ok((initial, lab))
    }
}

/// Where `abins replay` starts, from what it was given.
#[derive(Debug, Clone, Copy)]
pub struct ReplayStart {
    /// The initial state; `None`: the truth the log embeds, at its first sample.
    pub initial: Option<NavState>,
    /// No latitude and longitude given: a flat-Earth lab frame at the start
    /// ([`LAB_FRAME_NOTE`]; replay over [`ReplayStart::earth`]).
    pub lab: bool,
    /// Roll and pitch levelled from the first seconds at rest, rad.
    pub levelled: Option<(f64, f64)>,
}

impl ReplayStart {
    /// What the replay says once about where it starts (the CLI prints
    /// each on stderr, the bindings issue them as warnings); `level_s` as
    /// given to [`replay_start`].
    pub fn notes(&self, level_s: Option<f64>) -> Vec<String> {
        let mut notes = Vec::new();
        if let (Some((roll, pitch)), Some(s)) = (self.levelled, level_s) {
            notes.push(levelled_note(s, roll, pitch));
        }
        if self.initial.is_none() && level_s.is_some() {
            notes.push("note: --level ignored: the initial state is the log's truth (give one to level it)".into());
        }
        if self.lab {
            notes.push(format!("note: {LAB_FRAME_NOTE}"));
        }
        notes
    }

    /// The Earth to replay over: `earth`, or in a lab frame the flat,
    /// non-rotating one with gravity `lab_gravity_mps2`.
    pub fn earth(&self, earth: EarthModel, lab_gravity_mps2: f64) -> EarthModel {
        match self.lab {
            true => EarthModel::FlatLocal { gravity_mps2: lab_gravity_mps2 },
            false => earth,
        }
    }
}

/// What levelling says: over how many seconds, and the roll and pitch (rad).
pub fn levelled_note(seconds: f64, roll_rad: f64, pitch_rad: f64) -> String {
    format!(
        "levelled from the first {seconds} s: roll {:.4} deg, pitch {:.4} deg",
        roll_rad.to_degrees(),
        pitch_rad.to_degrees()
    )
}

/// What a replay in a lab frame says once.
pub const LAB_FRAME_NOTE: &str = "no --lat/--lon: navigating in a flat-Earth lab frame at the start point (positions \
                                  are metres from it; rate and attitude are unaffected)";

/// The replay's initial-state rules: nothing given and a truth embedded
/// (`has_truth`): the truth's; else `values` resolved (a lab frame without
/// a position), roll and pitch not given levelled from the first
/// `level_s` seconds of the log `files` names.
pub fn replay_start(
    values: &InitialValues,
    level_s: Option<f64>,
    files: &ReplayFiles,
    has_truth: bool,
) -> Result<ReplayStart, PipelineError> {
    // A bad --level is refused whether or not the truth makes it moot.
    level_s.map(check_level_seconds).transpose()?;
    if !values.any() && has_truth {
        return Ok(ReplayStart { initial: None, lab: false, levelled: None });
    }
    let (mut initial, lab) = values.resolve(true)?;
    let levelled = match level_s.filter(|_| initial.roll_deg.is_none() || initial.pitch_deg.is_none()) {
        Some(s) => {
            let f = crate::mean_array_specific_force(files, s)?;
            initial.level(&files.input.display().to_string(), &f)?
        }
        None => None,
    };
    Ok(ReplayStart { initial: Some(initial.state(0.0)), lab, levelled })
}

/// `Err` unless `seconds` (how much of a log at rest to level from) is
/// positive and finite.
pub(crate) fn check_level_seconds(seconds: f64) -> Result<(), PipelineError> {
    if !(seconds > 0.0 && seconds.is_finite()) {
        return Err(PipelineError::Config(format!(
            "levelling (--level) needs a positive number of seconds, got {seconds}"
        )));
    }
    Ok(())
}

/// Initial values before roll and pitch may come from levelling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Initial {
    /// Geodetic latitude, deg.
    pub lat_deg: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Height above the WGS-84 ellipsoid, m.
    pub alt_m: f64,
    /// Roll, deg (`None`: levelled, else 0).
    pub roll_deg: Option<f64>,
    /// Pitch, deg (`None`: levelled, else 0).
    pub pitch_deg: Option<f64>,
    /// Heading, deg.
    pub heading_deg: f64,
    /// Velocity, NED, m/s.
    pub v_n: Vector3<f64>,
}

impl Initial {
    /// Roll and pitch not given, from the mean specific force `mean_f_b`
    /// (body axes, m/s²) of the log `input` at rest: returns the levelled
    /// (roll, pitch), rad, or `None` when both were given.
    pub fn level(&mut self, input: &str, mean_f_b: &Vector3<f64>) -> Result<Option<(f64, f64)>, PipelineError> {
        if self.roll_deg.is_some() && self.pitch_deg.is_some() {
            return Ok(None);
        }
        let (roll, pitch) = abins_navigation::level(mean_f_b)
            .map_err(|e| PipelineError::Data(format!("{input}: cannot level: {e}")))?;
        self.roll_deg.get_or_insert(roll.to_degrees());
        self.pitch_deg.get_or_insert(pitch.to_degrees());
        Ok(Some((roll, pitch)))
    }

    /// The navigation state at `time_s`, roll and pitch defaulting to zero.
    pub fn state(&self, time_s: f64) -> NavState {
        NavState {
            time_s,
            lat_rad: self.lat_deg.to_radians(),
            lon_rad: self.lon_deg.to_radians(),
            alt_m: self.alt_m,
            v_n: self.v_n,
            q_nb: quat_from_euler(
                self.roll_deg.unwrap_or(0.0).to_radians(),
                self.pitch_deg.unwrap_or(0.0).to_radians(),
                self.heading_deg.to_radians(),
            ),
        }
    }
}
