//! The accelerometer-array message decoder on arbitrary CDR bytes: the
//! buffer-reusing `decode_readings` (the replay hot path, called with dirty
//! buffers as in replay) fails exactly where `decode` fails and returns the
//! same readings where both succeed; a decoded message round-trips.
#![no_main]

use abins_replay::RosMessage;
use abins_replay::ros2::AccelerometerArray;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut force = vec![1.0; 7];
    let mut saturated = vec![true; 3];
    match (AccelerometerArray::decode(data), AccelerometerArray::decode_readings(data, &mut force, &mut saturated)) {
        (Ok(m), Ok(stamp)) => {
            assert_eq!(m.header.stamp, stamp);
            assert_eq!(
                m.specific_force.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                force.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(m.saturated, saturated);
            let bytes = m.encode();
            let again = AccelerometerArray::decode(&bytes).expect("a re-encoded message decodes");
            assert_eq!(again.encode(), bytes);
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("decode and decode_readings disagree: {a:?} vs {b:?}"),
    }
});
