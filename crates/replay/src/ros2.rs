//! The ROS 2 messages abins reads and writes, with their CDR encoding and
//! their `ros2msg` schema text (the definition followed by one
//! `MSG: pkg/Type` block per dependency, as `mcap-ros2-support` and Foxglove
//! expect).
//!
//! Vectors and quaternions keep the frame the message carries: the reader
//! rotates IMU vectors into the array frame, not these types.

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::ReplayError;
use nalgebra::{Quaternion, Vector3};
use std::borrow::Cow;

/// The separator line between message definitions in a `ros2msg` schema.
pub const SCHEMA_SEPARATOR: &str = "================================================================================";

/// A message type with a CDR encoding and a `ros2msg` schema.
pub trait RosMessage: Sized {
    /// Full type name, e.g. `sensor_msgs/msg/Imu` (the MCAP schema name).
    const TYPE_NAME: &'static str;
    /// The `ros2msg` schema text, dependencies included.
    const SCHEMA: &'static str;
    /// Append the fields (no encapsulation header).
    fn write_fields(&self, w: &mut CdrWriter);
    /// Read the fields (after the encapsulation header).
    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError>;

    /// Serialize as a complete CDR message.
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write_fields(&mut w);
        w.into_bytes()
    }

    /// Parse a complete CDR message. Trailing bytes (serializers may pad the
    /// message to 4 or 8 bytes) are ignored.
    fn decode(data: &[u8]) -> Result<Self, ReplayError> {
        let mut r = CdrReader::new(data)?;
        Self::read_fields(&mut r)
    }
}

macro_rules! sep {
    () => {
        "================================================================================\n"
    };
}
macro_rules! def_time {
    () => {
        concat!(sep!(), "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
    };
}
macro_rules! def_header {
    () => {
        concat!(sep!(), "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n", def_time!())
    };
}
macro_rules! def_vector3 {
    () => {
        concat!(sep!(), "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n")
    };
}
macro_rules! def_point {
    () => {
        concat!(sep!(), "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n")
    };
}
macro_rules! def_quaternion {
    () => {
        concat!(sep!(), "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n")
    };
}
macro_rules! def_pose {
    () => {
        concat!(
            sep!(),
            "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
            def_point!(),
            def_quaternion!()
        )
    };
}
macro_rules! def_twist {
    () => {
        concat!(
            sep!(),
            "MSG: geometry_msgs/Twist\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
            def_vector3!()
        )
    };
}

/// `builtin_interfaces/Time`: seconds and nanoseconds since an epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub struct Time {
    /// Whole seconds (may be negative).
    pub sec: i32,
    /// Nanoseconds, `0..1_000_000_000`.
    pub nanosec: u32,
}

impl Time {
    /// Nearest time to `t_s` seconds; `None` if non-finite or outside the
    /// `int32` seconds range.
    pub fn from_secs_f64(t_s: f64) -> Option<Time> {
        if !t_s.is_finite() {
            return None;
        }
        Time::from_nanos((t_s * 1e9).round() as i64).filter(|_| t_s.abs() < 2.2e9)
    }

    /// Time from integer nanoseconds; `None` outside the `int32` seconds range.
    #[inline]
    pub fn from_nanos(ns: i64) -> Option<Time> {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        Some(Time { sec: i32::try_from(sec).ok()?, nanosec })
    }

    /// Seconds as `f64` (about 0.2 µs resolution at Unix-epoch magnitudes;
    /// use [`Time::as_nanos`] where that matters).
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// Integer nanoseconds.
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    #[inline]
    fn write(&self, w: &mut CdrWriter) {
        w.write_i32(self.sec);
        w.write_u32(self.nanosec);
    }

    #[inline]
    fn read(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        let offset = r.offset();
        let t = Time { sec: r.read_i32()?, nanosec: r.read_u32()? };
        if t.nanosec >= 1_000_000_000 {
            return Err(ReplayError::Cdr { offset, message: format!("nanosec = {} is not below 1e9", t.nanosec) });
        }
        Ok(t)
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// Acquisition time of the data.
    pub stamp: Time,
    /// Frame of the data.
    pub frame_id: Cow<'static, str>,
}

impl Header {
    /// Header at `time_s` (clamped to the representable range; non-finite
    /// becomes 0: writers check times before they get here).
    pub fn at(time_s: f64, frame_id: &str) -> Header {
        Header { stamp: Time::from_secs_f64(time_s).unwrap_or_default(), frame_id: Cow::Owned(frame_id.to_owned()) }
    }

    #[inline]
    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.write_string(&self.frame_id);
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(Header { stamp: Time::read(r)?, frame_id: r.read_string()?.into() })
    }
}

#[inline]
fn write_vec3(w: &mut CdrWriter, v: &Vector3<f64>) {
    w.write_f64_array(v.as_slice());
}

fn read_vec3(r: &mut CdrReader<'_>) -> Result<Vector3<f64>, ReplayError> {
    Ok(Vector3::from(r.read_f64_array::<3>()?))
}

#[inline]
fn write_quat(w: &mut CdrWriter, q: &Quaternion<f64>) {
    // geometry_msgs order is x, y, z, w, which is nalgebra's storage order.
    w.write_f64_array(q.coords.as_slice());
}

fn read_quat(r: &mut CdrReader<'_>) -> Result<Quaternion<f64>, ReplayError> {
    let [x, y, z, w] = r.read_f64_array::<4>()?;
    Ok(Quaternion::new(w, x, y, z))
}

/// `sensor_msgs/msg/Imu`. `orientation_covariance[0] = -1` means "no
/// orientation", and likewise for the other covariances.
#[derive(Debug, Clone, PartialEq)]
pub struct Imu {
    /// Stamp and sensor frame.
    pub header: Header,
    /// Orientation (x, y, z, w).
    pub orientation: Quaternion<f64>,
    /// Row-major 3×3 covariance.
    pub orientation_covariance: [f64; 9],
    /// Angular rate in the sensor frame, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Row-major 3×3 covariance.
    pub angular_velocity_covariance: [f64; 9],
    /// Specific force in the sensor frame, m/s².
    pub linear_acceleration: Vector3<f64>,
    /// Row-major 3×3 covariance.
    pub linear_acceleration_covariance: [f64; 9],
}

impl Default for Imu {
    fn default() -> Self {
        let mut unknown = [0.0; 9];
        unknown[0] = -1.0;
        Imu {
            header: Header::default(),
            orientation: Quaternion::identity(),
            orientation_covariance: unknown,
            angular_velocity: Vector3::zeros(),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3::zeros(),
            linear_acceleration_covariance: [0.0; 9],
        }
    }
}

impl RosMessage for Imu {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/Imu";
    const SCHEMA: &'static str = concat!(
        "std_msgs/Header header\n",
        "geometry_msgs/Quaternion orientation\n",
        "float64[9] orientation_covariance\n",
        "geometry_msgs/Vector3 angular_velocity\n",
        "float64[9] angular_velocity_covariance\n",
        "geometry_msgs/Vector3 linear_acceleration\n",
        "float64[9] linear_acceleration_covariance\n",
        def_header!(),
        def_quaternion!(),
        def_vector3!()
    );

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_quat(w, &self.orientation);
        w.write_f64_array(&self.orientation_covariance);
        write_vec3(w, &self.angular_velocity);
        w.write_f64_array(&self.angular_velocity_covariance);
        write_vec3(w, &self.linear_acceleration);
        w.write_f64_array(&self.linear_acceleration_covariance);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(Imu {
            header: Header::read(r)?,
            orientation: read_quat(r)?,
            orientation_covariance: r.read_f64_array()?,
            angular_velocity: read_vec3(r)?,
            angular_velocity_covariance: r.read_f64_array()?,
            linear_acceleration: read_vec3(r)?,
            linear_acceleration_covariance: r.read_f64_array()?,
        })
    }
}

/// The fields of a `sensor_msgs/msg/Imu` that the array reader uses; see
/// [`Imu::decode_motion`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuMotion {
    /// `header.stamp`.
    pub stamp: Time,
    /// Angular rate in the sensor frame, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Specific force in the sensor frame, m/s².
    pub linear_acceleration: Vector3<f64>,
}

impl Imu {
    /// Decode only the stamp and the two vectors, without allocating the
    /// frame id or materialising the orientation and covariances. The
    /// skipped fields are still bounds-checked (and the frame id still
    /// checked for NUL and UTF-8), so this fails exactly where
    /// [`RosMessage::decode`] fails, with the same error.
    pub fn decode_motion(data: &[u8]) -> Result<ImuMotion, ReplayError> {
        let mut r = CdrReader::new(data)?;
        let stamp = Time::read(&mut r)?;
        r.read_str()?;
        // After the header every field is float64: orientation (4),
        // covariance (9), angular velocity (3), covariance (9), linear
        // acceleration (3), covariance (9). One contiguous block, read with
        // one bounds check (a short message fails at the same element).
        let v = r.read_f64_run(37)?;
        Ok(ImuMotion {
            stamp,
            angular_velocity: Vector3::new(v.get(13), v.get(14), v.get(15)),
            linear_acceleration: Vector3::new(v.get(25), v.get(26), v.get(27)),
        })
    }
}

/// `abins_msgs/msg/AccelerometerArray`: one reading per single-axis sensing
/// element, in the order of the geometry file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AccelerometerArray {
    /// Stamp (all elements are sampled together) and array frame.
    pub header: Header,
    /// Specific force along each element's axis, m/s².
    pub specific_force: Vec<f64>,
    /// Per-element saturation flags; empty when the source has none.
    pub saturated: Vec<bool>,
}

impl RosMessage for AccelerometerArray {
    const TYPE_NAME: &'static str = "abins_msgs/msg/AccelerometerArray";
    const SCHEMA: &'static str = concat!(
        "# Single-axis accelerometers of an array, sampled together.\n",
        "# specific_force[i] is the reading of sensing element i (geometry order), m/s^2.\n",
        "# saturated is empty or has one flag per element.\n",
        "std_msgs/Header header\n",
        "float64[] specific_force\n",
        "bool[] saturated\n",
        def_header!()
    );

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.write_f64_seq(&self.specific_force);
        w.write_bool_seq(&self.saturated);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        let header = Header::read(r)?;
        let mut specific_force = Vec::new();
        r.read_f64_seq(&mut specific_force)?;
        let mut saturated = Vec::new();
        r.read_bool_seq(&mut saturated)?;
        Ok(AccelerometerArray { header, specific_force, saturated })
    }
}

impl AccelerometerArray {
    /// Decode into caller-owned buffers (cleared first, capacity reused),
    /// returning `header.stamp`; the frame id is checked but not kept. Fails
    /// exactly where [`RosMessage::decode`] fails, with the same error.
    pub fn decode_readings(
        data: &[u8],
        specific_force: &mut Vec<f64>,
        saturated: &mut Vec<bool>,
    ) -> Result<Time, ReplayError> {
        let mut r = CdrReader::new(data)?;
        let stamp = Time::read(&mut r)?;
        r.read_str()?;
        r.read_f64_seq(specific_force)?;
        r.read_bool_seq(saturated)?;
        Ok(stamp)
    }
}

/// `geometry_msgs/msg/Vector3Stamped` (rates, specific force, errors).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Vector3Stamped {
    /// Stamp and frame of the vector.
    pub header: Header,
    /// The vector.
    pub vector: Vector3<f64>,
}

impl RosMessage for Vector3Stamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/Vector3Stamped";
    const SCHEMA: &'static str =
        concat!("std_msgs/Header header\n", "geometry_msgs/Vector3 vector\n", def_header!(), def_vector3!());

    #[inline]
    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_vec3(w, &self.vector);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(Vector3Stamped { header: Header::read(r)?, vector: read_vec3(r)? })
    }
}

/// `geometry_msgs/msg/QuaternionStamped` (attitude `q_nb`).
#[derive(Debug, Clone, PartialEq)]
pub struct QuaternionStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The quaternion (x, y, z, w).
    pub quaternion: Quaternion<f64>,
}

impl RosMessage for QuaternionStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/QuaternionStamped";
    const SCHEMA: &'static str =
        concat!("std_msgs/Header header\n", "geometry_msgs/Quaternion quaternion\n", def_header!(), def_quaternion!());

    #[inline]
    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_quat(w, &self.quaternion);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(QuaternionStamped { header: Header::read(r)?, quaternion: read_quat(r)? })
    }
}

/// `sensor_msgs/NavSatStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NavSatStatus {
    /// `STATUS_*` (−1 no fix, 0 fix, ...).
    pub status: i8,
    /// `SERVICE_*` bit mask.
    pub service: u16,
}

impl NavSatStatus {
    /// No satellite fix stands behind the position (abins' dead-reckoned
    /// solutions).
    pub const STATUS_NO_FIX: i8 = -1;
    /// An unaugmented fix.
    pub const STATUS_FIX: i8 = 0;
}

/// `sensor_msgs/msg/NavSatFix` (position, degrees and metres as ROS has it).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NavSatFix {
    /// Stamp and frame.
    pub header: Header,
    /// Fix status.
    pub status: NavSatStatus,
    /// Latitude, degrees (ROS convention; the one place degrees are stored).
    pub latitude: f64,
    /// Longitude, degrees.
    pub longitude: f64,
    /// Altitude above the WGS-84 ellipsoid, m.
    pub altitude: f64,
    /// Row-major ENU covariance, m².
    pub position_covariance: [f64; 9],
    /// `COVARIANCE_TYPE_*` (0 unknown).
    pub position_covariance_type: u8,
}

impl RosMessage for NavSatFix {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/NavSatFix";
    const SCHEMA: &'static str = concat!(
        "std_msgs/Header header\n",
        "sensor_msgs/NavSatStatus status\n",
        "float64 latitude\n",
        "float64 longitude\n",
        "float64 altitude\n",
        "float64[9] position_covariance\n",
        "uint8 COVARIANCE_TYPE_UNKNOWN=0\n",
        "uint8 COVARIANCE_TYPE_APPROXIMATED=1\n",
        "uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN=2\n",
        "uint8 COVARIANCE_TYPE_KNOWN=3\n",
        "uint8 position_covariance_type\n",
        def_header!(),
        sep!(),
        "MSG: sensor_msgs/NavSatStatus\n",
        "int8 STATUS_NO_FIX=-1\n",
        "int8 STATUS_FIX=0\n",
        "int8 STATUS_SBAS_FIX=1\n",
        "int8 STATUS_GBAS_FIX=2\n",
        "int8 status\n",
        "uint16 SERVICE_GPS=1\n",
        "uint16 SERVICE_GLONASS=2\n",
        "uint16 SERVICE_COMPASS=4\n",
        "uint16 SERVICE_GALILEO=8\n",
        "uint16 service\n"
    );

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.write_i8(self.status.status);
        w.write_u16(self.status.service);
        w.write_f64(self.latitude);
        w.write_f64(self.longitude);
        w.write_f64(self.altitude);
        w.write_f64_array(&self.position_covariance);
        w.write_u8(self.position_covariance_type);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(NavSatFix {
            header: Header::read(r)?,
            status: NavSatStatus { status: r.read_i8()?, service: r.read_u16()? },
            latitude: r.read_f64()?,
            longitude: r.read_f64()?,
            altitude: r.read_f64()?,
            position_covariance: r.read_f64_array()?,
            position_covariance_type: r.read_u8()?,
        })
    }
}

/// `geometry_msgs/msg/TwistStamped` (abins puts the NED velocity in `linear`
/// and the body rate in `angular`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwistStamped {
    /// Stamp and frame.
    pub header: Header,
    /// Linear velocity, m/s.
    pub linear: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular: Vector3<f64>,
}

impl RosMessage for TwistStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/TwistStamped";
    const SCHEMA: &'static str =
        concat!("std_msgs/Header header\n", "geometry_msgs/Twist twist\n", def_header!(), def_twist!());

    #[inline]
    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_vec3(w, &self.linear);
        write_vec3(w, &self.angular);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(TwistStamped { header: Header::read(r)?, linear: read_vec3(r)?, angular: read_vec3(r)? })
    }
}

/// `geometry_msgs/msg/PoseStamped` (pose truth).
#[derive(Debug, Clone, PartialEq)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// Position, m.
    pub position: Vector3<f64>,
    /// Orientation (x, y, z, w).
    pub orientation: Quaternion<f64>,
}

impl RosMessage for PoseStamped {
    const TYPE_NAME: &'static str = "geometry_msgs/msg/PoseStamped";
    const SCHEMA: &'static str =
        concat!("std_msgs/Header header\n", "geometry_msgs/Pose pose\n", def_header!(), def_pose!());

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        write_vec3(w, &self.position);
        write_quat(w, &self.orientation);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(PoseStamped { header: Header::read(r)?, position: read_vec3(r)?, orientation: read_quat(r)? })
    }
}

/// `nav_msgs/msg/Odometry`: a pose in `header.frame_id` and a twist in
/// `child_frame_id`, each with a row-major 6×6 covariance (x, y, z, then
/// rotation about x, y, z).
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    /// Stamp and the pose's frame.
    pub header: Header,
    /// The frame of the twist (the body).
    pub child_frame_id: Cow<'static, str>,
    /// Position, m.
    pub position: Vector3<f64>,
    /// Orientation (x, y, z, w).
    pub orientation: Quaternion<f64>,
    /// Pose covariance, m² and rad²; `[0] = -1`: not estimated.
    pub pose_covariance: [f64; 36],
    /// Linear velocity in the child frame, m/s.
    pub linear: Vector3<f64>,
    /// Angular velocity in the child frame, rad/s.
    pub angular: Vector3<f64>,
    /// Twist covariance, (m/s)² and (rad/s)²; `[0] = -1` where the linear
    /// part is not estimated.
    pub twist_covariance: [f64; 36],
}

impl RosMessage for Odometry {
    const TYPE_NAME: &'static str = "nav_msgs/msg/Odometry";
    const SCHEMA: &'static str = concat!(
        "std_msgs/Header header\n",
        "string child_frame_id\n",
        "geometry_msgs/PoseWithCovariance pose\n",
        "geometry_msgs/TwistWithCovariance twist\n",
        def_header!(),
        sep!(),
        "MSG: geometry_msgs/PoseWithCovariance\n",
        "geometry_msgs/Pose pose\n",
        "float64[36] covariance\n",
        def_pose!(),
        sep!(),
        "MSG: geometry_msgs/TwistWithCovariance\n",
        "geometry_msgs/Twist twist\n",
        "float64[36] covariance\n",
        def_twist!()
    );

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.write_string(&self.child_frame_id);
        write_vec3(w, &self.position);
        write_quat(w, &self.orientation);
        w.write_f64_array(&self.pose_covariance);
        write_vec3(w, &self.linear);
        write_vec3(w, &self.angular);
        w.write_f64_array(&self.twist_covariance);
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        Ok(Odometry {
            header: Header::read(r)?,
            child_frame_id: r.read_string()?.into(),
            position: read_vec3(r)?,
            orientation: read_quat(r)?,
            pose_covariance: r.read_f64_array()?,
            linear: read_vec3(r)?,
            angular: read_vec3(r)?,
            twist_covariance: r.read_f64_array()?,
        })
    }
}

/// `geometry_msgs/msg/TransformStamped`: `child_frame_id` expressed in
/// `header.frame_id` (translation, m, and rotation).
#[derive(Debug, Clone, PartialEq)]
pub struct TransformStamped {
    /// Stamp and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: Cow<'static, str>,
    /// Translation of the child's origin in the parent frame, m.
    pub translation: Vector3<f64>,
    /// Rotation from the child frame to the parent frame (x, y, z, w).
    pub rotation: Quaternion<f64>,
}

/// `tf2_msgs/msg/TFMessage`: the `/tf` topic's message.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl RosMessage for TfMessage {
    const TYPE_NAME: &'static str = "tf2_msgs/msg/TFMessage";
    const SCHEMA: &'static str = concat!(
        "geometry_msgs/TransformStamped[] transforms\n",
        sep!(),
        "MSG: geometry_msgs/TransformStamped\n",
        "std_msgs/Header header\n",
        "string child_frame_id\n",
        "geometry_msgs/Transform transform\n",
        def_header!(),
        sep!(),
        "MSG: geometry_msgs/Transform\n",
        "geometry_msgs/Vector3 translation\n",
        "geometry_msgs/Quaternion rotation\n",
        def_vector3!(),
        def_quaternion!()
    );

    fn write_fields(&self, w: &mut CdrWriter) {
        w.write_sequence_len(self.transforms.len());
        for t in &self.transforms {
            t.header.write(w);
            w.write_string(&t.child_frame_id);
            write_vec3(w, &t.translation);
            write_quat(w, &t.rotation);
        }
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, ReplayError> {
        // A transform takes at least 4 + 4 + 4 + 4 + 56 bytes on the wire.
        let n = r.read_sequence_len(72)?;
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            transforms.push(TransformStamped {
                header: Header::read(r)?,
                child_frame_id: r.read_string()?.into(),
                translation: read_vec3(r)?,
                rotation: read_quat(r)?,
            });
        }
        Ok(TfMessage { transforms })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_imu_byte_layout_by_hand() {
        // Worked out by hand from the CDR rules: header 00 01 00 00; stamp
        // sec, nanosec (4 + 4); frame_id "imu1" = len 5 + 5 bytes → body
        // offset 17, padded to 24 for the first float64; then 4 + 9 + 3 + 9
        // + 3 + 9 float64s = 37 × 8 = 296 bytes: 4 + 24 + 296 = 324.
        let msg = Imu {
            header: Header { stamp: Time { sec: 1_600_000_000, nanosec: 5 }, frame_id: "imu1".into() },
            angular_velocity: Vector3::new(0.5, -1.0, 2.0),
            linear_acceleration: Vector3::new(0.0, 0.0, 9.80665),
            ..Imu::default()
        };
        let b = msg.encode();
        assert_eq!(b.len(), 324);
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(&b[4..8], &1_600_000_000i32.to_le_bytes());
        assert_eq!(&b[8..12], &5u32.to_le_bytes());
        assert_eq!(&b[12..16], &5u32.to_le_bytes());
        assert_eq!(&b[16..21], b"imu1\0");
        assert_eq!(&b[21..28], &[0; 7]);
        // orientation x, y, z, w = 0, 0, 0, 1
        assert_eq!(&b[28 + 24..28 + 32], &1.0f64.to_le_bytes());
        // orientation_covariance[0] = -1
        assert_eq!(&b[60..68], &(-1.0f64).to_le_bytes());
        // angular_velocity after 4 + 9 float64s
        let av = 28 + 13 * 8;
        assert_eq!(&b[av..av + 8], &0.5f64.to_le_bytes());
        assert_eq!(&b[av + 16..av + 24], &2.0f64.to_le_bytes());
        let la = av + 12 * 8;
        assert_eq!(&b[la + 16..la + 24], &9.80665f64.to_le_bytes());
        assert_eq!(Imu::decode(&b).unwrap(), msg);
        // Every truncation is an error.
        for n in 0..b.len() {
            assert!(Imu::decode(&b[..n]).is_err(), "{n}");
        }
    }

    /// Big-endian copy of an encoded message (header `00 00`, every
    /// multi-byte field byte-swapped in place; alignment is unchanged).
    fn to_big_endian(le: &[u8], fields: &[(usize, usize)]) -> Vec<u8> {
        let mut b = le.to_vec();
        b[1] = 0;
        for &(at, size) in fields {
            b[at..at + size].reverse();
        }
        b
    }

    #[test]
    fn regress_decode_motion_matches_full_decode() {
        let msg = Imu {
            header: Header { stamp: Time { sec: 12, nanosec: 345 }, frame_id: "gyro_frame".into() },
            orientation: Quaternion::new(0.5, 0.5, -0.5, 0.5),
            orientation_covariance: [f64::NAN; 9],
            angular_velocity: Vector3::new(0.5, -1.0, 2.0),
            angular_velocity_covariance: [1.0; 9],
            linear_acceleration: Vector3::new(0.1, 0.2, 9.80665),
            linear_acceleration_covariance: [2.0; 9],
        };
        let b = msg.encode();
        let m = Imu::decode_motion(&b).unwrap();
        assert_eq!(m.stamp, msg.header.stamp);
        assert_eq!(m.angular_velocity, msg.angular_velocity);
        assert_eq!(m.linear_acceleration, msg.linear_acceleration);
        // Every truncation fails with the full decoder's error.
        for n in 0..b.len() {
            let full = Imu::decode(&b[..n]).unwrap_err().to_string();
            assert_eq!(Imu::decode_motion(&b[..n]).unwrap_err().to_string(), full, "{n}");
        }
        // A frame id that is not UTF-8 or not NUL-terminated is still an error.
        for (at, byte) in [(16, 0xff), (16 + 10, b'x')] {
            let mut bad = b.clone();
            bad[at] = byte;
            let full = Imu::decode(&bad).unwrap_err().to_string();
            assert_eq!(Imu::decode_motion(&bad).unwrap_err().to_string(), full);
        }
        // Big endian: swap the stamp, the string length and the 37 float64s
        // that end the message.
        let first_f64 = b.len() - 37 * 8;
        let mut fields = vec![(4, 4), (8, 4), (12, 4)];
        fields.extend((0..37).map(|k| (first_f64 + 8 * k, 8)));
        let be = to_big_endian(&b, &fields);
        assert_eq!(Imu::decode(&be).unwrap().angular_velocity, msg.angular_velocity);
        let m = Imu::decode_motion(&be).unwrap();
        assert_eq!(
            (m.stamp, m.angular_velocity, m.linear_acceleration),
            (msg.header.stamp, msg.angular_velocity, msg.linear_acceleration)
        );
    }

    #[test]
    fn regress_decode_readings_matches_full_decode() {
        let a = AccelerometerArray {
            header: Header::at(3.5, "array"),
            specific_force: vec![1.0, -2.0, 9.8, 0.0, 5.5, -7.25],
            saturated: vec![false, true, false, false, true, false],
        };
        let b = a.encode();
        // Buffers with stale contents are cleared and reused.
        let (mut f, mut s) = (vec![42.0; 9], vec![true; 2]);
        let stamp = AccelerometerArray::decode_readings(&b, &mut f, &mut s).unwrap();
        assert_eq!((stamp, &f, &s), (a.header.stamp, &a.specific_force, &a.saturated));
        for n in 0..b.len() {
            let full = AccelerometerArray::decode(&b[..n]).unwrap_err().to_string();
            let fast = AccelerometerArray::decode_readings(&b[..n], &mut f, &mut s).unwrap_err().to_string();
            assert_eq!(fast, full, "{n}");
        }
        // A bool byte other than 0 or 1 names its offset, as before.
        let mut bad = b.clone();
        *bad.last_mut().unwrap() = 2;
        let full = AccelerometerArray::decode(&bad).unwrap_err().to_string();
        assert_eq!(AccelerometerArray::decode_readings(&bad, &mut f, &mut s).unwrap_err().to_string(), full);
        assert!(full.contains("bool byte is 2"), "{full}");
        // Empty sequences.
        let e = AccelerometerArray { header: Header::at(0.0, ""), specific_force: vec![], saturated: vec![] };
        AccelerometerArray::decode_readings(&e.encode(), &mut f, &mut s).unwrap();
        assert!(f.is_empty() && s.is_empty());
    }

    #[test]
    fn regress_round_trips() {
        let h = Header::at(12.25, "array");
        let a = AccelerometerArray {
            header: h.clone(),
            specific_force: vec![1.0, -2.0, 9.8],
            saturated: vec![false, true, false],
        };
        assert_eq!(AccelerometerArray::decode(&a.encode()).unwrap(), a);
        let v = Vector3Stamped { header: h.clone(), vector: Vector3::new(1.0, 2.0, 3.0) };
        assert_eq!(Vector3Stamped::decode(&v.encode()).unwrap(), v);
        let q = QuaternionStamped { header: h.clone(), quaternion: Quaternion::new(0.5, 0.5, -0.5, 0.5) };
        assert_eq!(QuaternionStamped::decode(&q.encode()).unwrap(), q);
        let n = NavSatFix {
            header: h.clone(),
            status: NavSatStatus { status: 0, service: 1 },
            latitude: 55.0,
            longitude: 37.0,
            altitude: 150.0,
            position_covariance: [1.0; 9],
            position_covariance_type: 2,
        };
        assert_eq!(NavSatFix::decode(&n.encode()).unwrap(), n);
        let t = TwistStamped { header: h.clone(), linear: Vector3::x(), angular: Vector3::y() };
        assert_eq!(TwistStamped::decode(&t.encode()).unwrap(), t);
        let p = PoseStamped { header: h, position: Vector3::z(), orientation: Quaternion::identity() };
        assert_eq!(PoseStamped::decode(&p.encode()).unwrap(), p);
    }

    #[test]
    fn regress_time_conversions() {
        assert_eq!(Time::from_secs_f64(1.5), Some(Time { sec: 1, nanosec: 500_000_000 }));
        assert_eq!(Time::from_secs_f64(-0.25), Some(Time { sec: -1, nanosec: 750_000_000 }));
        assert_eq!(Time::from_secs_f64(0.9999999999), Some(Time { sec: 1, nanosec: 0 }));
        assert_eq!(Time::from_secs_f64(f64::NAN), None);
        assert_eq!(Time::from_secs_f64(1e10), None);
        let t = Time { sec: 1_600_000_000, nanosec: 7 };
        assert_eq!(Time::from_nanos(t.as_nanos()), Some(t));
        assert!((t.as_secs_f64() - 1.6e9).abs() < 1e-6);
    }

    #[test]
    fn regress_schemas_have_one_block_per_dependency() {
        for (name, text) in [
            (Imu::TYPE_NAME, Imu::SCHEMA),
            (AccelerometerArray::TYPE_NAME, AccelerometerArray::SCHEMA),
            (Vector3Stamped::TYPE_NAME, Vector3Stamped::SCHEMA),
            (QuaternionStamped::TYPE_NAME, QuaternionStamped::SCHEMA),
            (NavSatFix::TYPE_NAME, NavSatFix::SCHEMA),
            (TwistStamped::TYPE_NAME, TwistStamped::SCHEMA),
            (PoseStamped::TYPE_NAME, PoseStamped::SCHEMA),
            (Odometry::TYPE_NAME, Odometry::SCHEMA),
            (TfMessage::TYPE_NAME, TfMessage::SCHEMA),
        ] {
            let blocks: Vec<&str> = text.split(SCHEMA_SEPARATOR).collect();
            assert!(blocks[0].contains("std_msgs/Header header") || name == TfMessage::TYPE_NAME, "{name}");
            let mut seen = std::collections::BTreeSet::new();
            for b in &blocks[1..] {
                let first = b.trim_start_matches('\n').lines().next().unwrap();
                let dep = first.strip_prefix("MSG: ").unwrap_or_else(|| panic!("{name}: {first}"));
                assert!(seen.insert(dep.to_owned()), "{name}: {dep} twice");
            }
            assert!(seen.contains("std_msgs/Header") && seen.contains("builtin_interfaces/Time"), "{name}");
            // Every referenced type has its block.
            for line in text.lines().filter(|l| !l.starts_with('#') && !l.starts_with("MSG") && !l.starts_with('=')) {
                // `pkg/Type[]` and `pkg/Type[N]` refer to `pkg/Type`.
                let ty = line.split_whitespace().next().unwrap_or("").split('[').next().unwrap_or("");
                if ty.contains('/') {
                    assert!(seen.contains(ty), "{name}: {ty} has no MSG block");
                }
            }
        }
        assert!(Imu::SCHEMA.starts_with("std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"));
    }

    proptest::proptest! {
        #[test]
        fn regress_arbitrary_bytes_never_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400)) {
            // Errors are fine; panics and huge allocations are not.
            let _ = Imu::decode(&bytes);
            let _ = AccelerometerArray::decode(&bytes);
            let _ = NavSatFix::decode(&bytes);
            let _ = PoseStamped::decode(&bytes);
            let _ = Odometry::decode(&bytes);
            let _ = TfMessage::decode(&bytes);
        }

        #[test]
        fn regress_array_and_imu_round_trip(
            sec in proptest::prelude::any::<i32>(), nanosec in 0u32..1_000_000_000, frame in "[a-z0-9_]{0,12}",
            f in proptest::collection::vec(-1e3f64..1e3, 0..40), w in proptest::array::uniform3(-50f64..50.0),
        ) {
            let header = Header { stamp: Time { sec, nanosec }, frame_id: frame.into() };
            let sat = f.iter().map(|x| *x > 0.0).collect();
            let a = AccelerometerArray { header: header.clone(), specific_force: f, saturated: sat };
            proptest::prop_assert_eq!(AccelerometerArray::decode(&a.encode()).unwrap(), a);
            let m = Imu { header, angular_velocity: Vector3::from(w), linear_acceleration: Vector3::from(w) * 2.0, ..Imu::default() };
            proptest::prop_assert_eq!(Imu::decode(&m.encode()).unwrap(), m);
        }
    }
}
