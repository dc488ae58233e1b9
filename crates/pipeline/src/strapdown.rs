//! The gyro-based chain on an IMU log (`abins strapdown`): the log as CSV
//! (rates or increments) or as a ROS 2 MCAP with a `sensor_msgs/Imu` topic,
//! the solution as CSV (pyins's columns) or MCAP (the replay's gyro-chain
//! topics), by extension.

use crate::read_ahead::{ReadAhead, ReadAheadError};
use crate::{NavMcapWriter, OutputOptions, PipelineError, WriteBehind};
use abins_navigation::{EarthModel, ImuInput, NavState, Strapdown};
use abins_replay::{
    ArrayLogReader, GeometryFile, ImuCsvReader, ImuForm, ImuRecord, NavCsvWriter, ReaderOptions, mcap_info,
};
use abins_sensor_model::{ArrayGeometry, ArraySample, ImuTriad};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

fn is_mcap(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// An IMU log opened for the strapdown.
// One per run: the size difference does not matter.
#[allow(clippy::large_enum_variant)]
pub enum ImuLog {
    /// CSV: `time` and gyro_*/accel_* (rates) or theta_*/dv_* (increments).
    Csv(ImuCsvReader),
    /// MCAP: one `sensor_msgs/Imu` topic, its axes the body's.
    Mcap {
        /// The reader (a one-IMU array at the origin).
        reader: ArrayLogReader,
        /// Its sample buffer.
        sample: ArraySample,
    },
}

impl ImuLog {
    /// Open `path`: MCAP by extension (the IMU topic `topic`, or the file's
    /// only `sensor_msgs/msg/Imu` topic), CSV otherwise.
    pub fn open(path: &Path, topic: Option<&str>) -> Result<Self, PipelineError> {
        if !is_mcap(path) {
            if let Some(t) = topic {
                return Err(PipelineError::Config(format!(
                    "{}: --topic {t} is for MCAP logs; a CSV log has no topics",
                    path.display()
                )));
            }
            return Ok(ImuLog::Csv(ImuCsvReader::open(path)?));
        }
        let summary = mcap_info(path)?;
        let imu_topics: Vec<&str> = summary
            .topics
            .iter()
            .filter(|t| t.schema_name == "sensor_msgs/msg/Imu" || t.schema_name == "sensor_msgs/Imu")
            .map(|t| t.topic.as_str())
            .collect();
        let topic = match (topic, imu_topics.as_slice()) {
            (Some(t), _) if imu_topics.contains(&t) => t.to_owned(),
            (None, [only]) => (*only).to_owned(),
            (given, _) => {
                let what = given.map_or("a sensor_msgs/Imu topic (--topic)".to_owned(), |t| format!("topic {t}"));
                return Err(PipelineError::Config(format!(
                    "{}: no {what}; its sensor_msgs/Imu topics: {}",
                    path.display(),
                    if imu_topics.is_empty() { "none".to_owned() } else { imu_topics.join(", ") }
                )));
            }
        };
        // A one-IMU "array" at the origin, aligned with the body: the array
        // reader's grouping and checks, readings = the accelerometer, the
        // gyro reference = the IMU's gyro.
        let one = ArrayGeometry::try_from_triads(vec![ImuTriad::aligned(Vector3::zeros())])
            .map_err(PipelineError::sensor(|| "a one-IMU geometry"))?;
        let geometry = GeometryFile::from_geometry(&one, None, &[&topic], None)?;
        let reader = ArrayLogReader::open(path, &geometry, ReaderOptions::for_geometry(&geometry))?;
        Ok(ImuLog::Mcap { reader, sample: ArraySample::default() })
    }

    /// Rates or increments.
    pub fn form(&self) -> ImuForm {
        match self {
            ImuLog::Csv(r) => r.form(),
            ImuLog::Mcap { .. } => ImuForm::Rates,
        }
    }

    /// The next record and its stamp, ns; `None` at the end.
    pub fn next_record(&mut self) -> Result<Option<(ImuRecord, i64)>, PipelineError> {
        match self {
            ImuLog::Csv(r) => Ok(r.next_record()?.map(|rec| {
                let ns = (rec.time_s() * 1e9).round() as i64;
                (rec, ns)
            })),
            ImuLog::Mcap { reader, sample } => {
                if !reader.next_sample_into(sample)? {
                    return Ok(None);
                }
                let omega_ib_b = sample.gyro_b_rad_s.unwrap_or_else(Vector3::zeros);
                let f_b = Vector3::from_column_slice(&sample.readings_mps2[..3]);
                let time_s = seconds_of(sample.stamp_ns);
                Ok(Some((ImuRecord::Rate(abins_attitude::RateSample { time_s, omega_ib_b, f_b }), sample.stamp_ns)))
            }
        }
    }
}

/// An [`ImuLog`] read on its own thread ([`ReadAhead`]): parsing the
/// input and integrating and formatting the output each keep one core busy.
type RecordsAhead = ReadAhead<ImuLog, Option<(ImuRecord, i64)>, PipelineError>;

fn records_ahead(log: ImuLog) -> Result<RecordsAhead, PipelineError> {
    ReadAhead::start("imu-reader", log, |log: &mut ImuLog, out: &mut Option<(ImuRecord, i64)>| {
        *out = log.next_record()?;
        Ok(out.is_some())
    })
    .map_err(|e| PipelineError::Data(format!("starting the IMU reading thread: {e}")))
}

/// The next record, `None` at the end of the log.
fn next_record(log: &mut RecordsAhead) -> Result<Option<(ImuRecord, i64)>, PipelineError> {
    let mut record = None;
    match log.next_into(&mut record) {
        Ok(true) => Ok(record),
        Ok(false) => Ok(None),
        Err(ReadAheadError::Source(e)) => Err(e),
        Err(e @ ReadAheadError::Stopped(_)) => Err(PipelineError::Data(e.to_string())),
    }
}

/// `ns` in seconds as the nearest f64 to the exact decimal value: what a
/// CSV with the same time printed to the nanosecond parses to, so an MCAP
/// log and its CSV twin integrate to the same bits.
fn seconds_of(ns: i64) -> f64 {
    const EXACT: i64 = 1 << 53;
    if ns.abs() < EXACT {
        // Both operands exact: the quotient is correctly rounded.
        ns as f64 / 1e9
    } else {
        let (sign, abs) = (if ns < 0 { "-" } else { "" }, ns.unsigned_abs());
        format!("{sign}{}.{:09}", abs / 1_000_000_000, abs % 1_000_000_000).parse().unwrap_or(ns as f64 * 1e-9)
    }
}

/// Where the solution goes: CSV (pyins's columns) or MCAP, by extension.
pub enum NavOutput {
    /// time,lat,lon,alt,VN,VE,VD,roll,pitch,heading (degrees at this edge),
    /// formatted and written on its own thread.
    Csv(WriteBehind<NavCsvWriter, NavState>),
    /// The gyro chain's topics of a replay, and `/tf`.
    Mcap(Box<NavMcapWriter>),
}

impl NavOutput {
    /// Stage `path` (it appears on [`Self::finish`]).
    pub fn create(path: &Path, options: OutputOptions) -> Result<Self, PipelineError> {
        Ok(if is_mcap(path) {
            NavOutput::Mcap(Box::new(NavMcapWriter::create(path, "gyro", options)?))
        } else {
            NavOutput::Csv(WriteBehind::start("nav-writer", NavCsvWriter::create(path)?, NavCsvWriter::write)?)
        })
    }

    fn write(&mut self, stamp_ns: i64, s: &NavState, omega_b: Vector3<f64>) -> Result<(), PipelineError> {
        match self {
            NavOutput::Csv(w) => w.push(*s),
            NavOutput::Mcap(w) => w.write(stamp_ns, s, omega_b),
        }
    }

    /// Complete and commit the output.
    pub fn finish(self) -> Result<(), PipelineError> {
        match self {
            NavOutput::Csv(w) => Ok(w.finish()?.finish()?),
            NavOutput::Mcap(w) => w.finish(),
        }
    }
}

/// What a strapdown run is told.
#[derive(Debug, Clone)]
pub struct StrapdownRun {
    /// The IMU log.
    pub input: PathBuf,
    /// Its IMU topic (MCAP).
    pub topic: Option<String>,
    /// The solution's file.
    pub out: PathBuf,
    /// The Earth.
    pub earth: EarthModel,
    /// How rates or increments are integrated (the one matching the log's
    /// form is used).
    pub rates: ImuInput,
    /// See `rates`.
    pub increments: ImuInput,
    /// Initial state (its time replaced by the first record's).
    pub initial: NavState,
    /// How an MCAP output is written.
    pub output: OutputOptions,
}

/// The gyro-based chain over IMU records, one at a time: what
/// [`strapdown_log`] integrates (and the Python bindings' `strapdown`).
pub struct ImuChain {
    ins: Strapdown,
    previous_s: Option<f64>,
}

impl ImuChain {
    /// Start at `initial` (its time replaced by `start_s`, the first
    /// record's), integrating with `input`.
    pub fn try_new(initial: NavState, start_s: f64, earth: EarthModel, input: ImuInput) -> Result<Self, PipelineError> {
        let start = NavState { time_s: start_s, ..initial };
        let ins = Strapdown::try_new(start, earth, input).map_err(|source| PipelineError::Strapdown {
            chain: "gyro",
            time_s: start.time_s,
            source,
        })?;
        Ok(ImuChain { ins, previous_s: None })
    }

    /// The state after `r`, and the body rate over its interval, rad/s (for
    /// increments the mean rate; the first increment's interval is unknown:
    /// zero).
    pub fn push(&mut self, r: &ImuRecord) -> Result<(&NavState, Vector3<f64>), PipelineError> {
        let time_s = r.time_s();
        let (s, omega_b) = match r {
            ImuRecord::Rate(s) => (self.ins.push_rate(s), s.omega_ib_b),
            ImuRecord::Increment(s) => {
                (self.ins.push_increment(s), self.previous_s.map_or(Vector3::zeros(), |p| s.dtheta_b / (time_s - p)))
            }
        };
        self.previous_s = Some(time_s);
        Ok((s.map_err(|source| PipelineError::Strapdown { chain: "gyro", time_s, source })?, omega_b))
    }
}

/// Integrate the whole log; returns the number of states written.
pub fn strapdown_log(run: &StrapdownRun, mut progress: impl FnMut(u64)) -> Result<u64, PipelineError> {
    let name = run.input.display().to_string();
    let log = ImuLog::open(&run.input, run.topic.as_deref())?;
    let input = match log.form() {
        ImuForm::Rates => run.rates,
        ImuForm::Increments => run.increments,
    };
    let mut log = records_ahead(log)?;
    let Some(mut record) = next_record(&mut log)? else {
        return Err(PipelineError::Data(format!("{name}: no data rows")));
    };
    let mut chain = ImuChain::try_new(run.initial, record.0.time_s(), run.earth, input)?;
    let mut out = NavOutput::create(&run.out, run.output)?;
    let mut rows = 0u64;
    loop {
        let (r, ns) = &record;
        let (s, omega_b) = chain.push(r)?;
        out.write(*ns, s, omega_b)?;
        rows += 1;
        if rows.is_multiple_of(4096) {
            progress(rows);
        }
        match next_record(&mut log)? {
            Some(next) => record = next,
            None => break,
        }
    }
    progress(rows);
    out.finish()?;
    Ok(rows)
}

/// Mean specific force over the first `seconds` of an IMU log, m/s² (body
/// axes): what levelling at rest needs. Increments are divided by the time
/// they cover; the first increment (unknown interval) is skipped.
pub fn mean_specific_force(path: &Path, topic: Option<&str>, seconds: f64) -> Result<Vector3<f64>, PipelineError> {
    crate::initial::check_level_seconds(seconds)?;
    let mut log = ImuLog::open(path, topic)?;
    let mut sum = Vector3::zeros();
    let mut weight = 0.0;
    let mut t0 = None;
    let mut previous: Option<f64> = None;
    while let Some((r, _)) = log.next_record()? {
        let t = r.time_s();
        let start = *t0.get_or_insert(t);
        if t - start > seconds {
            break;
        }
        match r {
            ImuRecord::Rate(s) => {
                sum += s.f_b;
                weight += 1.0;
            }
            // The first increment covers an unknown interval: skip it.
            ImuRecord::Increment(s) => {
                if let Some(p) = previous {
                    sum += s.dv_b;
                    weight += t - p;
                }
            }
        }
        previous = Some(t);
    }
    if weight <= 0.0 {
        return Err(PipelineError::Data(format!(
            "{}: no samples in the first {seconds} s to level from",
            path.display()
        )));
    }
    Ok(sum / weight)
}

#[cfg(test)]
mod tests {
    #[test]
    fn seconds_are_the_nearest_double_to_the_decimal() {
        for (ns, text) in [
            (10_000_000i64, "0.01"),
            (1_000_000_001, "1.000000001"),
            (3_600_000_000_000, "3600"),
            (1_781_234_567_123_456_789, "1781234567.123456789"),
            (-1_500_000_000, "-1.5"),
            (-9_100_000_000_000_000_001, "-9100000000.000000001"),
        ] {
            assert_eq!(super::seconds_of(ns), text.parse::<f64>().unwrap(), "{ns} ns");
        }
    }
}
