//! Initial navigation state from flags or a TOML file (degrees at this edge).

pub use abins_pipeline::{Initial, InitialValues};
use anyhow::Context;
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::PathBuf;

/// Initial-state flags; each overrides the same field of `--init FILE`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct InitArgs {
    /// TOML file with any of: lat_deg, lon_deg, alt_m, roll_deg, pitch_deg,
    /// heading_deg, vn_mps, ve_mps, vd_mps.
    #[arg(long, value_name = "FILE.toml")]
    pub init: Option<PathBuf>,
    /// Initial geodetic latitude, deg.
    #[arg(long, allow_negative_numbers = true)]
    pub lat: Option<f64>,
    /// Initial longitude, deg.
    #[arg(long, allow_negative_numbers = true)]
    pub lon: Option<f64>,
    /// Initial height above the WGS-84 ellipsoid, m.
    #[arg(long, allow_negative_numbers = true)]
    pub alt: Option<f64>,
    /// Initial roll, deg.
    #[arg(long, allow_negative_numbers = true)]
    pub roll: Option<f64>,
    /// Initial pitch, deg.
    #[arg(long, allow_negative_numbers = true)]
    pub pitch: Option<f64>,
    /// Initial heading, deg.
    #[arg(long, allow_negative_numbers = true)]
    pub heading: Option<f64>,
    /// Initial north velocity, m/s.
    #[arg(long, allow_negative_numbers = true)]
    pub vn: Option<f64>,
    /// Initial east velocity, m/s.
    #[arg(long, allow_negative_numbers = true)]
    pub ve: Option<f64>,
    /// Initial down velocity, m/s.
    #[arg(long, allow_negative_numbers = true)]
    pub vd: Option<f64>,
}

/// The `--init` file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct InitFile {
    lat_deg: Option<f64>,
    lon_deg: Option<f64>,
    alt_m: Option<f64>,
    roll_deg: Option<f64>,
    pitch_deg: Option<f64>,
    heading_deg: Option<f64>,
    vn_mps: Option<f64>,
    ve_mps: Option<f64>,
    vd_mps: Option<f64>,
}

/// `--level SECONDS`: roll and pitch not given are levelled from the mean
/// specific force `mean_f_b` (body axes, m/s²) of the first `seconds` of
/// `input`, said once unless `quiet`.
pub fn level(
    initial: &mut Initial,
    seconds: Option<f64>,
    input: &std::path::Path,
    quiet: bool,
    mean_f_b: impl FnOnce(f64) -> Result<Vector3<f64>, abins_pipeline::PipelineError>,
) -> anyhow::Result<()> {
    let Some(seconds) = seconds.filter(|_| initial.roll_deg.is_none() || initial.pitch_deg.is_none()) else {
        return Ok(());
    };
    if let Some((roll, pitch)) = initial.level(&input.display().to_string(), &mean_f_b(seconds)?)?
        && !quiet
    {
        say_levelled(seconds, roll, pitch);
    }
    Ok(())
}

/// The note levelling prints (angles in rad).
pub fn say_levelled(seconds: f64, roll: f64, pitch: f64) {
    eprintln!("{}", abins_pipeline::levelled_note(seconds, roll, pitch));
}

impl InitArgs {
    /// Merge the file and the flags; position is required.
    pub fn resolve(&self) -> anyhow::Result<Initial> {
        Ok(self.values()?.resolve(false)?.0)
    }

    /// The flags over the `--init` file.
    pub fn values(&self) -> anyhow::Result<InitialValues> {
        let file = match &self.init {
            Some(p) => {
                let text =
                    abins_replay::bounded::read_text(p, abins_replay::bounded::MAX_CONFIG_BYTES, "an init file")?;
                toml::from_str::<InitFile>(&text).with_context(|| format!("{}: not a valid init file", p.display()))?
            }
            None => InitFile::default(),
        };
        Ok(InitialValues {
            lat_deg: self.lat.or(file.lat_deg),
            lon_deg: self.lon.or(file.lon_deg),
            alt_m: self.alt.or(file.alt_m),
            roll_deg: self.roll.or(file.roll_deg),
            pitch_deg: self.pitch.or(file.pitch_deg),
            heading_deg: self.heading.or(file.heading_deg),
            vn_mps: self.vn.or(file.vn_mps),
            ve_mps: self.ve.or(file.ve_mps),
            vd_mps: self.vd.or(file.vd_mps),
        })
    }
}
