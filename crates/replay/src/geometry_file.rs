//! The geometry file: which sensing elements and IMUs an array has, where
//! they sit, and which MCAP topics carry their readings.
//!
//! TOML, versioned (`format = "abins-geometry"`, `version = 1`). Element
//! order in the resulting [`ArrayGeometry`] is file order of the
//! `[[element]]` entries first, then each `[[imu]]` expanded into its x, y, z
//! elements. Angles are in degrees here (a file is an edge, like the CLI);
//! everything is SI once parsed.

use crate::error::ReplayError;
use abins_sensor_model::{
    ArrayGeometry, ArrayGeometryBuilder, ImuTriad, SensingElement, SensorError, axis_from_angles,
};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Value of the `format` key.
pub const GEOMETRY_FORMAT: &str = "abins-geometry";
/// The version this crate reads and writes.
pub const GEOMETRY_VERSION: u32 = 1;
/// Name of the MCAP metadata record abins writes (key `toml`).
pub const GEOMETRY_METADATA_NAME: &str = "abins_geometry";
/// Name of the MIMU4444-style JSON metadata record (key `json`).
pub const MIMU_METADATA_NAME: &str = "imu_array_geometry";

/// One triaxial IMU of the file and its topic.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuTopic {
    /// The `sensor_msgs/msg/Imu` topic.
    pub topic: String,
    /// Position and rotation (sensor → array frame).
    pub imu: ImuTriad,
}

impl ImuTopic {
    /// From the file forms: a position and the rotation's rows (validated later).
    fn new(topic: &str, position_m: [f64; 3], array_from_sensor: &[[f64; 3]; 3]) -> Self {
        ImuTopic {
            topic: topic.to_owned(),
            imu: ImuTriad {
                position_m: Vector3::from(position_m),
                array_from_sensor: Matrix3::from_fn(|r, c| array_from_sensor[r][c]),
            },
        }
    }
}

/// A parsed, validated geometry file.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryFile {
    geometry: ArrayGeometry,
    element_count: usize,
    imus: Vec<ImuTopic>,
    array_topic: Option<String>,
    reference_gyro_topic: Option<String>,
    stamp_tolerance_s: Option<f64>,
    gyro_range_rad_s: Option<f64>,
    description: Option<String>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileRepr {
    format: String,
    version: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    description: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    stamp_tolerance_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gyro_range_rad_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    array_message: Option<TopicRepr>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reference_gyro: Option<TopicRepr>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    element: Vec<ElementRepr>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    imu: Vec<ImuRepr>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TopicRepr {
    topic: String,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ElementRepr {
    position_m: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    axis: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    phi_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    theta_deg: Option<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImuRepr {
    topic: String,
    position_m: [f64; 3],
    array_from_sensor: [[f64; 3]; 3],
}

/// The MIMU4444 recordings' `imu_array_geometry` JSON (extra keys ignored).
#[derive(Debug, Deserialize)]
struct MimuJson {
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    gyro_range_dps: Option<f64>,
    imus: Vec<MimuImu>,
}

#[derive(Debug, Deserialize)]
struct MimuImu {
    topic: String,
    position_m: [f64; 3],
    array_from_sensor: [[f64; 3]; 3],
}

fn gerr(path: &Path, message: impl Into<String>) -> ReplayError {
    ReplayError::Geometry { path: path.to_owned(), message: message.into() }
}

impl GeometryFile {
    /// Read and parse a geometry file.
    pub fn load(path: &Path) -> Result<Self, ReplayError> {
        let text = crate::bounded::read_text(path, crate::bounded::MAX_CONFIG_BYTES, "a geometry file")?;
        Self::parse(&text, path)
    }

    /// Parse TOML text; `origin` names the source in errors.
    pub fn parse(text: &str, origin: &Path) -> Result<Self, ReplayError> {
        let repr: FileRepr = toml::from_str(text).map_err(|e| gerr(origin, e.to_string().trim_end().to_owned()))?;
        if repr.format != GEOMETRY_FORMAT {
            return Err(gerr(origin, format!("format = {:?}, expected {GEOMETRY_FORMAT:?}", repr.format)));
        }
        if repr.version != GEOMETRY_VERSION {
            return Err(gerr(
                origin,
                format!("unknown version {} (this abins reads version {GEOMETRY_VERSION})", repr.version),
            ));
        }
        let mut elements = Vec::with_capacity(repr.element.len());
        for (i, e) in repr.element.iter().enumerate() {
            let what = format!("[[element]] {} (1-based)", i + 1);
            let axis = match (e.axis, e.phi_deg, e.theta_deg) {
                (Some(a), None, None) => Vector3::from(a),
                (None, Some(phi), Some(theta)) => {
                    if !(phi.is_finite() && theta.is_finite()) {
                        return Err(gerr(origin, format!("{what}: phi_deg/theta_deg must be finite")));
                    }
                    axis_from_angles(phi.to_radians(), theta.to_radians())
                }
                _ => {
                    return Err(gerr(
                        origin,
                        format!("{what}: give either axis = [x, y, z] or both phi_deg and theta_deg"),
                    ));
                }
            };
            let el = SensingElement::try_new(Vector3::from(e.position_m), axis)
                .map_err(|err| gerr(origin, format!("{what}: {err}")))?;
            elements.push(el);
        }
        let imus = repr.imu.iter().map(|m| ImuTopic::new(&m.topic, m.position_m, &m.array_from_sensor)).collect();
        Self::build(
            origin,
            elements,
            imus,
            repr.array_message.map(|t| t.topic),
            repr.reference_gyro.map(|t| t.topic),
            repr.stamp_tolerance_s,
            repr.gyro_range_rad_s,
            repr.description,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        origin: &Path,
        elements: Vec<SensingElement>,
        imus: Vec<ImuTopic>,
        array_topic: Option<String>,
        reference_gyro_topic: Option<String>,
        stamp_tolerance_s: Option<f64>,
        gyro_range_rad_s: Option<f64>,
        description: Option<String>,
    ) -> Result<Self, ReplayError> {
        if elements.is_empty() && imus.is_empty() {
            return Err(gerr(origin, "no [[element]] and no [[imu]] entries"));
        }
        if !elements.is_empty() && array_topic.is_none() {
            return Err(gerr(
                origin,
                "[[element]] entries need an [array_message] topic carrying abins_msgs/msg/AccelerometerArray",
            ));
        }
        if let Some(t) = stamp_tolerance_s
            && !(t >= 0.0 && t.is_finite())
        {
            return Err(gerr(origin, format!("stamp_tolerance_s = {t} must be finite and >= 0")));
        }
        if let Some(g) = gyro_range_rad_s
            && !(g > 0.0 && g.is_finite())
        {
            return Err(gerr(origin, format!("gyro_range_rad_s = {g} must be finite and > 0")));
        }
        let mut topics = BTreeSet::new();
        let named = array_topic
            .iter()
            .map(|t| ("[array_message]".to_owned(), t))
            .chain(imus.iter().enumerate().map(|(k, m)| (format!("[[imu]] {} (1-based)", k + 1), &m.topic)))
            .chain(reference_gyro_topic.iter().map(|t| ("[reference_gyro]".to_owned(), t)));
        for (what, topic) in named {
            if topic.is_empty() {
                return Err(gerr(origin, format!("{what}: empty topic")));
            }
            if !topics.insert(topic.clone()) {
                return Err(gerr(origin, format!("{what}: duplicate topic {topic:?}")));
            }
        }
        let element_count = elements.len();
        let mut b = ArrayGeometryBuilder::new();
        for e in elements {
            b = b.element(e);
        }
        for m in &imus {
            b = b.triad(m.imu);
        }
        let geometry = b.build().map_err(|e| {
            // Name the file entry, not the builder's internal index.
            let entry = |index: usize| {
                if index < element_count {
                    format!("[[element]] {} (1-based)", index + 1)
                } else {
                    let k = (index - element_count) / 3;
                    format!("[[imu]] {} (1-based, topic {})", k + 1, imus[k].topic)
                }
            };
            let imu_entry = |k: usize| format!("[[imu]] {} (1-based, topic {})", k + 1, imus[k].topic);
            let message = match &e {
                SensorError::NotARotation { triad, .. } | SensorError::NonFiniteTriad { triad } => {
                    format!("{}: {e}", imu_entry(*triad))
                }
                SensorError::NonFinite { index } | SensorError::AxisNotUnit { index, .. } => {
                    format!("{}: {e}", entry(*index))
                }
                SensorError::DuplicateElement { first, second } => {
                    format!(
                        "{} and {} duplicate each other (same position, parallel axes)",
                        entry(*first),
                        entry(*second)
                    )
                }
                _ => e.to_string(),
            };
            gerr(origin, message)
        })?;
        Ok(GeometryFile {
            geometry,
            element_count,
            imus,
            array_topic,
            reference_gyro_topic,
            stamp_tolerance_s,
            gyro_range_rad_s,
            description,
        })
    }

    /// Build from an in-memory geometry (for `abins simulate`): its single
    /// elements go on `array_topic`, its triads on `imu_topics` (one per
    /// triad, in order). Triads must come after all single elements.
    pub fn from_geometry(
        geometry: &ArrayGeometry,
        array_topic: Option<&str>,
        imu_topics: &[&str],
        reference_gyro_topic: Option<&str>,
    ) -> Result<Self, ReplayError> {
        let origin = Path::new("<in-memory geometry>");
        let element_count = geometry.triads().first().map_or(geometry.len(), |t| t.first_element);
        if element_count + 3 * geometry.triads().len() != geometry.len() {
            return Err(gerr(origin, "triads must follow all single elements and own the rest of the array"));
        }
        if imu_topics.len() != geometry.triads().len() {
            return Err(gerr(
                origin,
                format!("{} IMU topics for {} triads", imu_topics.len(), geometry.triads().len()),
            ));
        }
        let imus = geometry
            .triads()
            .iter()
            .zip(imu_topics)
            .map(|(t, topic)| ImuTopic { topic: (*topic).to_owned(), imu: t.imu })
            .collect();
        Self::build(
            origin,
            geometry.elements()[..element_count].to_vec(),
            imus,
            array_topic.map(str::to_owned),
            reference_gyro_topic.map(str::to_owned),
            None,
            None,
            None,
        )
    }

    /// Parse the MIMU4444-style JSON record (`imu_array_geometry`, key
    /// `json`): `{"imus": [{"topic", "position_m", "array_from_sensor"}],
    /// "gyro_range_dps"?, "description"?}`.
    pub fn from_mimu_json(json: &str, origin: &Path) -> Result<Self, ReplayError> {
        let m: MimuJson =
            serde_json::from_str(json).map_err(|e| gerr(origin, format!("{MIMU_METADATA_NAME} JSON: {e}")))?;
        let imus = m.imus.iter().map(|i| ImuTopic::new(&i.topic, i.position_m, &i.array_from_sensor)).collect();
        Self::build(origin, Vec::new(), imus, None, None, None, m.gyro_range_dps.map(f64::to_radians), m.description)
    }

    /// Geometry from an MCAP metadata record, if the record is one of ours
    /// (`abins_geometry`/`toml`) or MIMU4444 style (`imu_array_geometry`/`json`).
    pub fn from_metadata(
        name: &str,
        metadata: &BTreeMap<String, String>,
        origin: &Path,
    ) -> Result<Option<Self>, ReplayError> {
        match name {
            GEOMETRY_METADATA_NAME => match metadata.get("toml") {
                Some(text) => Self::parse(text, origin).map(Some),
                None => Err(gerr(origin, format!("metadata {GEOMETRY_METADATA_NAME} has no key \"toml\""))),
            },
            MIMU_METADATA_NAME => match metadata.get("json") {
                Some(text) => Self::from_mimu_json(text, origin).map(Some),
                None => Err(gerr(origin, format!("metadata {MIMU_METADATA_NAME} has no key \"json\""))),
            },
            _ => Ok(None),
        }
    }

    /// The TOML text of this geometry (axes written as vectors; round-trips
    /// through [`GeometryFile::parse`] exactly).
    pub fn to_toml(&self) -> String {
        let repr = FileRepr {
            format: GEOMETRY_FORMAT.to_owned(),
            version: GEOMETRY_VERSION,
            description: self.description.clone(),
            stamp_tolerance_s: self.stamp_tolerance_s,
            gyro_range_rad_s: self.gyro_range_rad_s,
            array_message: self.array_topic.clone().map(|topic| TopicRepr { topic }),
            reference_gyro: self.reference_gyro_topic.clone().map(|topic| TopicRepr { topic }),
            element: self.geometry.elements()[..self.element_count]
                .iter()
                .map(|e| ElementRepr {
                    position_m: e.position_m.into(),
                    axis: Some(e.axis.into()),
                    phi_deg: None,
                    theta_deg: None,
                })
                .collect(),
            imu: self
                .imus
                .iter()
                .map(|m| ImuRepr {
                    topic: m.topic.clone(),
                    position_m: m.imu.position_m.into(),
                    array_from_sensor: std::array::from_fn(|r| {
                        std::array::from_fn(|c| m.imu.array_from_sensor[(r, c)])
                    }),
                })
                .collect(),
        };
        // Serializing plain numbers, strings and arrays cannot fail.
        toml::to_string(&repr).expect("geometry serializes to TOML")
    }

    /// The metadata record that embeds this geometry in an MCAP.
    pub fn to_metadata(&self) -> (String, BTreeMap<String, String>) {
        (GEOMETRY_METADATA_NAME.to_owned(), BTreeMap::from([("toml".to_owned(), self.to_toml())]))
    }

    /// The validated array (elements first, then the IMUs' triads).
    pub fn geometry(&self) -> &ArrayGeometry {
        &self.geometry
    }

    /// Number of `[[element]]` entries (they come first in the geometry and
    /// in the array message).
    pub fn element_count(&self) -> usize {
        self.element_count
    }

    /// The IMUs and their topics, in file order (triad `k` is `imus()[k]`).
    pub fn imus(&self) -> &[ImuTopic] {
        &self.imus
    }

    /// Topic of the `abins_msgs/msg/AccelerometerArray` messages, if any.
    pub fn array_topic(&self) -> Option<&str> {
        self.array_topic.as_deref()
    }

    /// Topic of the reference gyro (`sensor_msgs/msg/Imu`, array frame), if any.
    pub fn reference_gyro_topic(&self) -> Option<&str> {
        self.reference_gyro_topic.as_deref()
    }

    /// Stamp tolerance for grouping IMU messages, s, if the file sets one.
    pub fn stamp_tolerance_s(&self) -> Option<f64> {
        self.stamp_tolerance_s
    }

    /// Gyro range (per axis), rad/s: rates at or above it are saturated.
    pub fn gyro_range_rad_s(&self) -> Option<f64> {
        self.gyro_range_rad_s
    }

    /// Free-text description.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// A copy with another stamp tolerance (None clears it).
    pub fn with_stamp_tolerance_s(mut self, tolerance_s: Option<f64>) -> Result<Self, ReplayError> {
        if let Some(t) = tolerance_s
            && !(t >= 0.0 && t.is_finite())
        {
            return Err(gerr(Path::new("<options>"), format!("stamp_tolerance_s = {t} must be finite and >= 0")));
        }
        self.stamp_tolerance_s = tolerance_s;
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn fixture(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/geometry").join(name)
    }

    #[test]
    fn val_six_radial_fixture_matches_the_paper_array() {
        let g = GeometryFile::load(&fixture("six_radial_rho0.1.toml")).unwrap();
        assert_eq!(g.geometry(), &ArrayGeometry::six_radial(0.1).unwrap());
        assert_eq!(g.array_topic(), Some("/accel_array"));
        assert_eq!(g.element_count(), 6);
    }

    #[test]
    fn val_mimu4444_fixture_matches_the_board() {
        let g = GeometryFile::load(&fixture("mimu4444.toml")).unwrap();
        assert_eq!(g.geometry(), &ArrayGeometry::mimu4444().unwrap());
        let topics: Vec<_> = g.imus().iter().map(|m| m.topic.as_str()).collect();
        assert_eq!(topics, (1..=8).map(|k| format!("/imu_array/imu{k}")).collect::<Vec<_>>());
    }

    #[test]
    fn regress_toml_round_trip_and_angles() {
        let text = r#"
format = "abins-geometry"
version = 1
stamp_tolerance_s = 0.002
[array_message]
topic = "/a"
[reference_gyro]
topic = "/gyro"
[[element]]
position_m = [0.1, 0, 0]
phi_deg = 90
theta_deg = 90
[[element]]
position_m = [0, 0.1, 0]
axis = [0, 2, 0]
[[imu]]
topic = "/imu"
position_m = [0, 0, 0.05]
array_from_sensor = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
"#;
        let g = GeometryFile::parse(text, Path::new("t.toml")).unwrap();
        assert_eq!(g.geometry().len(), 5);
        let e0 = g.geometry().elements()[0].axis;
        assert!((e0 - Vector3::z()).norm() < 1e-15, "phi = theta = 90° is +Z (SPEC §1)");
        assert_eq!(g.geometry().elements()[1].axis, Vector3::y());
        // Triad x axis is column 0 of array_from_sensor.
        assert_eq!(g.geometry().elements()[2].axis, Vector3::new(0.0, 1.0, 0.0));
        assert_eq!(g.stamp_tolerance_s(), Some(0.002));
        let again = GeometryFile::parse(&g.to_toml(), Path::new("again")).unwrap();
        assert_eq!(again, GeometryFile { description: None, ..again.clone() });
        assert_eq!(again.geometry().elements(), g.geometry().elements());
        assert_eq!(again.imus(), g.imus());
        let (name, map) = g.to_metadata();
        assert_eq!(GeometryFile::from_metadata(&name, &map, Path::new("m.mcap")).unwrap().unwrap().imus(), g.imus());
    }

    #[test]
    fn regress_mimu_json_record() {
        let json = r#"{"description": "x", "gyro_range_dps": 2000, "sample_rate_hz": 62.5, "imus": [
            {"topic": "/imu_array/imu1", "frame_id": "imu1", "position_m": [-0.00945, 0.00945, 0.001], "array_from_sensor": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
            {"topic": "/imu_array/imu2", "frame_id": "imu2", "position_m": [-0.00945, 0.00945, -0.001], "array_from_sensor": [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]}]}"#;
        let map = BTreeMap::from([("json".to_owned(), json.to_owned())]);
        let g = GeometryFile::from_metadata(MIMU_METADATA_NAME, &map, Path::new("m.mcap")).unwrap().unwrap();
        assert_eq!(g.geometry().triads().len(), 2);
        assert!((g.gyro_range_rad_s().unwrap() - 2000f64.to_radians()).abs() < 1e-12);
        assert_eq!(g.geometry().triads()[1].imu, ArrayGeometry::mimu4444().unwrap().triads()[1].imu);
        assert!(GeometryFile::from_metadata("other", &map, Path::new("m")).unwrap().is_none());
    }

    #[test]
    fn regress_errors_name_file_and_entry() {
        let head = "format = \"abins-geometry\"\nversion = 1\n";
        let imu = |topic: &str, rot: &str| {
            format!("[[imu]]\ntopic = \"{topic}\"\nposition_m = [0, 0, 0]\narray_from_sensor = {rot}\n")
        };
        let id = "[[1, 0, 0], [0, 1, 0], [0, 0, 1]]";
        let cases = [
            ("format = \"abins-geometry\"\nversion = 2\n".to_owned(), "unknown version 2"),
            ("format = \"other\"\nversion = 1\n".to_owned(), "format"),
            (head.to_owned(), "no [[element]]"),
            (
                format!(
                    "{head}[array_message]\ntopic = \"/a\"\n[[element]]\nposition_m = [0, 0, 0]\naxis = [0, 0, 0]\n"
                ),
                "[[element]] 1",
            ),
            (format!("{head}[array_message]\ntopic = \"/a\"\n[[element]]\nposition_m = [0, 0, 0]\n"), "either axis"),
            (format!("{head}[[element]]\nposition_m = [0, 0, 0]\naxis = [1, 0, 0]\n"), "[array_message]"),
            (
                format!("{head}{}{}", imu("/i1", id), imu("/i2", "[[1, 0, 0], [0, 1, 0], [0, 0, -1]]")),
                "[[imu]] 2 (1-based, topic /i2): triad 1",
            ),
            (format!("{head}{}{}", imu("/i1", id), imu("/i1", id)), "duplicate topic \"/i1\""),
            (format!("{head}{}", imu("/i1", "[[1, 0], [0, 1, 0], [0, 0, 1]]")), "array_from_sensor"),
            (format!("{head}unknown_key = 3\n"), "unknown_key"),
            (format!("{head}stamp_tolerance_s = -1\n{}", imu("/i", id)), "stamp_tolerance_s"),
        ];
        for (text, what) in cases {
            let msg = GeometryFile::parse(&text, Path::new("geo.toml")).unwrap_err().to_string();
            assert!(msg.starts_with("geo.toml: ") && msg.contains(what), "{what}: {msg}");
        }
    }
}
