//! Initial navigation state from flags or a TOML file (degrees at this edge).

pub use abins_pipeline::Initial;
use anyhow::{Context, bail};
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
        eprintln!(
            "levelled from the first {seconds} s: roll {:.4} deg, pitch {:.4} deg",
            roll.to_degrees(),
            pitch.to_degrees()
        );
    }
    Ok(())
}

impl InitArgs {
    /// Whether any initial-state flag or file is given.
    pub fn given(&self) -> bool {
        self.init.is_some()
            || [self.lat, self.lon, self.alt, self.roll, self.pitch, self.heading, self.vn, self.ve, self.vd]
                .iter()
                .any(Option::is_some)
    }

    /// Merge the file and the flags; position is required.
    pub fn resolve(&self) -> anyhow::Result<Initial> {
        Ok(self.resolve_lab_or_not(false)?.0)
    }

    /// [`Self::resolve`], but without a latitude and longitude (neither
    /// flag nor file) the start of a lab frame at 0, 0: `(initial, true)`.
    pub fn resolve_allowing_lab(&self) -> anyhow::Result<(Initial, bool)> {
        self.resolve_lab_or_not(true)
    }

    fn resolve_lab_or_not(&self, lab_allowed: bool) -> anyhow::Result<(Initial, bool)> {
        let file = match &self.init {
            Some(p) => {
                let text =
                    abins_replay::bounded::read_text(p, abins_replay::bounded::MAX_CONFIG_BYTES, "an init file")?;
                toml::from_str::<InitFile>(&text).with_context(|| format!("{}: not a valid init file", p.display()))?
            }
            None => InitFile::default(),
        };
        let need = |flag: Option<f64>, file: Option<f64>, name: &str| -> anyhow::Result<f64> {
            match flag.or(file) {
                Some(x) if x.is_finite() => Ok(x),
                Some(x) => bail!("initial {name} is not finite: {x}"),
                None => bail!("initial {name} is required (flag --{name} or `{name}_...` in --init FILE)"),
            }
        };
        let opt = |flag: Option<f64>, file: Option<f64>, name: &str| -> anyhow::Result<Option<f64>> {
            match flag.or(file) {
                Some(x) if !x.is_finite() => bail!("initial {name} is not finite: {x}"),
                v => Ok(v),
            }
        };
        let z = |x: Option<f64>| x.unwrap_or(0.0);
        let lab = lab_allowed && self.lat.or(file.lat_deg).is_none() && self.lon.or(file.lon_deg).is_none();
        let (lat_deg, lon_deg) = if lab {
            (0.0, 0.0)
        } else {
            let lat_deg = need(self.lat, file.lat_deg, "lat")?;
            if lat_deg.abs() >= 90.0 {
                bail!("initial latitude {lat_deg} deg is outside (-90, 90)");
            }
            (lat_deg, need(self.lon, file.lon_deg, "lon")?)
        };
        let initial = Initial {
            lat_deg,
            lon_deg,
            alt_m: z(opt(self.alt, file.alt_m, "alt")?),
            roll_deg: opt(self.roll, file.roll_deg, "roll")?,
            pitch_deg: opt(self.pitch, file.pitch_deg, "pitch")?,
            heading_deg: z(opt(self.heading, file.heading_deg, "heading")?),
            v_n: Vector3::new(
                z(opt(self.vn, file.vn_mps, "vn")?),
                z(opt(self.ve, file.ve_mps, "ve")?),
                z(opt(self.vd, file.vd_mps, "vd")?),
            ),
        };
        Ok((initial, lab))
    }
}
