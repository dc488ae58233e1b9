//! Every ROS 2 message decoder on arbitrary CDR bytes. Properties: decoding
//! returns `Ok` or `Err`, never panics; whatever decodes re-encodes to bytes
//! that decode to the same message (compared as bytes, so NaN fields count);
//! and the allocation-free `Imu::decode_motion` fails exactly where
//! `Imu::decode` fails and agrees with it where both succeed.
#![no_main]

use abins_replay::RosMessage;
use abins_replay::ros2::{Imu, NavSatFix, PoseStamped, QuaternionStamped, TwistStamped, Vector3Stamped};
use libfuzzer_sys::fuzz_target;

fn round_trip<M: RosMessage>(data: &[u8]) {
    if let Ok(m) = M::decode(data) {
        let bytes = m.encode();
        let again = M::decode(&bytes).expect("a re-encoded message decodes");
        assert_eq!(again.encode(), bytes, "{} does not round-trip", M::TYPE_NAME);
    }
}

fuzz_target!(|data: &[u8]| {
    round_trip::<Imu>(data);
    round_trip::<NavSatFix>(data);
    round_trip::<Vector3Stamped>(data);
    round_trip::<QuaternionStamped>(data);
    round_trip::<TwistStamped>(data);
    round_trip::<PoseStamped>(data);
    match (Imu::decode(data), Imu::decode_motion(data)) {
        (Ok(full), Ok(motion)) => {
            assert_eq!(full.header.stamp, motion.stamp);
            assert_eq!(full.angular_velocity.map(f64::to_bits), motion.angular_velocity.map(f64::to_bits));
            assert_eq!(full.linear_acceleration.map(f64::to_bits), motion.linear_acceleration.map(f64::to_bits));
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("Imu::decode and decode_motion disagree: {a:?} vs {b:?}"),
    }
});
