#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

pub mod bounded;
pub mod cdr;
mod csv_array;
mod csv_imu;
mod csv_nav;
mod csv_rows;
mod error;
mod export;
mod geometry_file;
mod mcap_chunks;
mod mcap_guard;
mod mcap_in;
mod mcap_info;
mod mcap_out;
pub mod names;
pub mod output;
pub mod ros2;
mod schema_check;

pub use csv_array::CsvArrayReader;
pub use csv_imu::{ImuCsvReader, ImuForm, ImuRecord};
pub use csv_nav::{FloatCsv, ImuCsvWriter, NAV_HEADER, NavCsvWriter, WriteBack, nav_row};
pub use error::ReplayError;
pub use export::{TopicExport, export_schemas};
pub use geometry_file::{
    GEOMETRY_FORMAT, GEOMETRY_METADATA_NAME, GEOMETRY_VERSION, GeometryFile, ImuTopic, MIMU_METADATA_NAME,
};
pub use mcap_in::{
    ArrayLogReader, ArraySample, GYRO_SATURATION_FRACTION, ReaderOptions, ReplayStats, SKIP_INCOMPLETE_GROUP,
    SKIP_LATE_MESSAGE, SKIP_NON_FINITE, SKIP_REPEATED_STAMP,
};
pub use mcap_info::ChunkSummary;
pub use mcap_info::{McapSummary, TopicSummary, geometry_from_mcap, mcap_info};
pub use mcap_out::{ChannelId, McapOut, OFFERED_QOS_PROFILES, ZSTD_LEVEL, error_chain};
pub use output::{AtomicFile, Staged, StagedDir, commit_all, refuse_clobbering, start_write_back};
pub use ros2::RosMessage;

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn temp(name: &str, content: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("abins-replay-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::File::create(&p).unwrap().write_all(content.as_bytes()).unwrap();
        p
    }

    #[test]
    fn regress_reads_rates_and_increments_in_any_column_order() {
        let p = temp("rates.csv", "accel_x,accel_y,accel_z,time,gyro_x,gyro_y,gyro_z\n1,2,3,0.5,0.1,0.2,0.3\n");
        let mut r = ImuCsvReader::open(&p).unwrap();
        assert_eq!(r.form(), ImuForm::Rates);
        let ImuRecord::Rate(s) = r.next_record().unwrap().unwrap() else { panic!("rate expected") };
        assert_eq!((s.time_s, s.omega_ib_b.z, s.f_b.x), (0.5, 0.3, 1.0));
        assert!(r.next_record().unwrap().is_none());
        let p = temp("inc.csv", "time,theta_x,theta_y,theta_z,dv_x,dv_y,dv_z\n0,0,0,0,0,0,0\n0.1,1e-3,0,0,0,0,-0.98\n");
        let recs: Vec<_> = ImuCsvReader::open(&p).unwrap().collect::<Result<_, _>>().unwrap();
        assert_eq!(recs.len(), 2);
        assert!(matches!(recs[1], ImuRecord::Increment(s) if s.dv_b.z == -0.98));
    }

    #[test]
    fn regress_bad_rows_name_the_line() {
        let cases = [
            (
                "t1.csv",
                "time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n0,0,0,0,0,0,0\n1,0,x,0,0,0,0\n",
                "line 3",
                "gyro_y",
            ),
            (
                "t2.csv",
                "time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n",
                "line 3",
                "does not increase",
            ),
            ("t3.csv", "time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n0,0,0,0,0,0,NaN\n", "line 2", "not finite"),
            ("t4.csv", "time,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z\n0,0,0,0,0,0\n", "line 2", ""),
        ];
        for (name, content, line, what) in cases {
            let p = temp(name, content);
            let err = ImuCsvReader::open(&p).unwrap().find_map(|r| r.err()).expect("an error");
            let msg = err.to_string();
            assert!(msg.contains(name) && msg.contains(line) && msg.contains(what), "{msg}");
        }
        let p = temp("t5.csv", "time,a,b\n");
        let msg = ImuCsvReader::open(&p).unwrap_err().to_string();
        assert!(msg.contains("line 1") && msg.contains("gyro_x"), "{msg}");
    }

    #[test]
    fn regress_unfinished_output_leaves_no_file() {
        let dir = std::env::temp_dir().join(format!("abins-replay-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("nav.csv");
        {
            let mut w = NavCsvWriter::create(&path).unwrap();
            let s = abins_navigation::NavState {
                time_s: 0.0,
                lat_rad: 0.1,
                lon_rad: 0.2,
                alt_m: 3.0,
                v_n: nalgebra::Vector3::zeros(),
                q_nb: nalgebra::UnitQuaternion::identity(),
            };
            w.write(&s).unwrap();
            // Dropped without finish().
        }
        assert!(!path.exists());
        assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "partial file left behind");
    }
}
