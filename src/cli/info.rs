//! `abins info FILE.mcap`: what a log holds.

use abins_replay::mcap_info;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The MCAP file.
    pub file: PathBuf,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let s = mcap_info(&a.file)?;
    println!("{}", s.path.display());
    println!("  profile {:?}, written by {:?}", s.profile, s.library);
    match (s.start_time_s, s.end_time_s) {
        (Some(t0), Some(t1)) => println!("  {} messages, {t0:.6} s .. {t1:.6} s ({:.3} s)", s.message_count, t1 - t0),
        _ => println!("  {} messages", s.message_count),
    }
    println!("  {:<32} {:<40} {:>10} {:>10}", "topic", "schema (encoding)", "messages", "rate Hz");
    for t in &s.topics {
        let schema = format!("{} ({}/{})", t.schema_name, t.schema_encoding, t.message_encoding);
        let rate = t.mean_rate_hz.map_or("-".to_owned(), |r| format!("{r:.3}"));
        println!("  {:<32} {:<40} {:>10} {:>10}", t.topic, schema, t.message_count, rate);
    }
    if !s.metadata_names.is_empty() {
        println!("  metadata: {}", s.metadata_names.join(", "));
    }
    match &s.geometry {
        Some(g) => {
            println!(
                "  geometry (from `{}`): {} sensing elements, {} IMU topics{}",
                s.geometry_record.as_deref().unwrap_or("?"),
                g.geometry().len(),
                g.imus().len(),
                g.array_topic().map_or(String::new(), |t| format!(", array message on {t}"))
            );
            for (i, e) in g.geometry().elements().iter().enumerate() {
                println!(
                    "    {i:>3}: r = [{:+.5}, {:+.5}, {:+.5}] m, e = [{:+.4}, {:+.4}, {:+.4}]",
                    e.position_m.x, e.position_m.y, e.position_m.z, e.axis.x, e.axis.y, e.axis.z
                );
            }
        }
        None => println!("  no embedded geometry"),
    }
    Ok(())
}
