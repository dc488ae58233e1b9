//! `abins bounds`: the paper's error analysis (SPEC §4–5) for a given block
//! size: Table 1, the curve of eq. 5, the requirement of eq. 7 and the
//! installation budget of eq. 10, as text, CSV, or PNG figures like the
//! paper's Figs. 3–5.

use abins_angular_rate::error_model::{
    PAPER_TABLE1, min_min_rate, min_rate_curve, optimal_allowed_error, required_accuracy,
};
use abins_report::{Chart, Mark, Series};
use abins_sensor_model::InstallationEnvelope;
use anyhow::{Context, bail};
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Distance ρ of each accelerometer from the block centre, m.
    #[arg(long)]
    rho: f64,
    /// Accelerometer error bounds Δ_A^max, m/s² (comma-separated; default: the paper's Table 1).
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    delta_a: Vec<f64>,
    /// Least rate ω* the object always turns at, deg/s (comma-separated), for eqs. 7 and 10.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_values_t = [30.0, 100.0, 300.0, 1000.0, 1833.5])]
    omega_star: Vec<f64>,
    /// |w_O|, the specific force at the block centre, for the installation budget, m/s².
    #[arg(long, default_value_t = 9.81)]
    specific_force: f64,
    /// |ε|, the angular acceleration, for the installation budget, rad/s².
    #[arg(long, default_value_t = 0.0)]
    angular_acceleration: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// Which table `--format csv` writes.
    #[arg(long, value_enum, default_value_t = Section::Table1)]
    section: Section,
    /// Also write PNG figures (fig3_effective_use.png, fig4_omega_min_min.png,
    /// fig5_requirement.png) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    Text,
    Csv,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Section {
    /// Table 1: ω_min,min (eq. 6) per Δ_A.
    Table1,
    /// Eq. 5: ω_min as a function of the allowed error, per Δ_A.
    Curve,
    /// Eq. 7: the accelerometer accuracy an object turning at ω* needs.
    Requirement,
    /// Eq. 10: installation tolerances from that accuracy.
    Installation,
}

struct Tables {
    table1: Vec<[f64; 2]>,
    curve: Vec<[f64; 3]>,
    requirement: Vec<[f64; 3]>,
    installation: Vec<[f64; 6]>,
}

const DPS: f64 = std::f64::consts::PI / 180.0;

fn compute(a: &Args, deltas: &[f64]) -> anyhow::Result<Tables> {
    let rho = a.rho;
    let mut t = Tables { table1: vec![], curve: vec![], requirement: vec![], installation: vec![] };
    for &d in deltas {
        t.table1.push([d, min_min_rate(d, rho)? / DPS]);
        // The curve of eq. 5 over two decades either side of its minimiser.
        let best = optimal_allowed_error(d, rho)?;
        for k in 0..=40 {
            let allowed = best * 10f64.powf(-2.0 + k as f64 * 0.1);
            t.curve.push([d, allowed / DPS, min_rate_curve(d, rho, allowed)? / DPS]);
        }
    }
    for &w_dps in &a.omega_star {
        let w = w_dps * DPS;
        // Allowed errors from ω*/20 to the largest eq. 7 admits, ω*/2.
        for frac in [0.05, 0.1, 0.2, 0.3, 0.4, 0.5] {
            let allowed = w * frac;
            t.requirement.push([w_dps, allowed / DPS, required_accuracy(rho, w, allowed)?]);
        }
        let budget = required_accuracy(rho, w, w / 2.0)?;
        let env = InstallationEnvelope::try_new(a.specific_force, w, a.angular_acceleration, rho)?;
        let c = env.coefficients();
        t.installation.push([
            w_dps,
            budget,
            c.axis_mps2_per_rad,
            c.position_mps2_per_m,
            c.allowed_axis_error_rad(budget)?.to_degrees(),
            c.allowed_position_error_m(budget)?,
        ]);
    }
    Ok(t)
}

fn csv_rows<const N: usize>(out: &mut impl Write, header: &str, rows: &[[f64; N]]) -> std::io::Result<()> {
    writeln!(out, "{header}")?;
    for r in rows {
        let line: Vec<String> = r.iter().map(|x| format!("{x}")).collect();
        writeln!(out, "{}", line.join(","))?;
    }
    Ok(())
}

const TABLE1_HEADER: &str = "delta_a_mps2,omega_min_min_dps";
const CURVE_HEADER: &str = "delta_a_mps2,allowed_error_dps,omega_min_dps";
const REQUIREMENT_HEADER: &str = "omega_star_dps,allowed_error_dps,delta_a_max_mps2";
const INSTALLATION_HEADER: &str = "omega_star_dps,delta_a_budget_mps2,axis_coefficient_mps2_per_rad,position_coefficient_mps2_per_m,max_axis_error_deg,max_position_error_m";

pub fn run(a: Args) -> anyhow::Result<()> {
    if !(a.rho > 0.0 && a.rho.is_finite()) {
        bail!("--rho must be a positive distance in metres, got {}", a.rho);
    }
    let deltas: Vec<f64> =
        if a.delta_a.is_empty() { PAPER_TABLE1.iter().map(|r| r.0).collect() } else { a.delta_a.clone() };
    if let Some(d) = deltas.iter().find(|d| !(**d > 0.0 && d.is_finite())) {
        bail!("--delta-a values must be positive (m/s²), got {d}");
    }
    if let Some(w) = a.omega_star.iter().find(|w| !(**w > 0.0 && w.is_finite())) {
        bail!("--omega-star values must be positive (deg/s), got {w}");
    }
    let t = compute(&a, &deltas)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let written = match a.format {
        Format::Csv => match a.section {
            Section::Table1 => csv_rows(&mut out, TABLE1_HEADER, &t.table1),
            Section::Curve => csv_rows(&mut out, CURVE_HEADER, &t.curve),
            Section::Requirement => csv_rows(&mut out, REQUIREMENT_HEADER, &t.requirement),
            Section::Installation => csv_rows(&mut out, INSTALLATION_HEADER, &t.installation),
        },
        Format::Text => print_text(&mut out, &a, &t),
    };
    written.context("writing to standard output")?;
    if let Some(dir) = &a.plot {
        plot(dir, &a, &deltas, &t)?;
        eprintln!("figures written to {}", dir.display());
    }
    Ok(())
}

fn print_text(out: &mut impl Write, a: &Args, t: &Tables) -> std::io::Result<()> {
    writeln!(out, "Accelerometric angular rate: the paper's error analysis (SPEC §4-5), rho = {} m\n", a.rho)?;
    writeln!(out, "Table 1 - least useful rate omega_min,min = sqrt(3 dA / rho) (eq. 6):")?;
    writeln!(out, "  {:>14} {:>18}", "dA_max, m/s2", "omega_min,min, deg/s")?;
    for r in &t.table1 {
        writeln!(out, "  {:>14} {:>18.2}", r[0], r[1])?;
    }
    writeln!(
        out,
        "\nEq. 5 - omega_min(d_omega*) = max(3 dA / (2 rho d_omega*), 2 d_omega*), least at d_omega** = sqrt(3 dA / (4 rho)):"
    )?;
    writeln!(out, "  {:>14} {:>18} {:>24}", "dA_max, m/s2", "d_omega**, deg/s", "omega_min(d_omega**), deg/s")?;
    for r in &t.table1 {
        // At the minimiser both branches meet: omega_min = 2 d_omega** = omega_min,min.
        writeln!(out, "  {:>14} {:>18.3} {:>24.2}", r[0], r[1] / 2.0, r[1])?;
    }
    writeln!(out, "  (full curve: --format csv --section curve; figure: --plot DIR)")?;
    writeln!(
        out,
        "\nEq. 7 - accelerometer accuracy needed when the object always turns at omega* (allowed error <= omega*/2):"
    )?;
    writeln!(out, "  {:>16} {:>20} {:>20}", "omega*, deg/s", "allowed error, deg/s", "dA_max,max, m/s2")?;
    for r in &t.requirement {
        writeln!(out, "  {:>16} {:>20.3} {:>20.6}", r[0], r[1], r[2])?;
    }
    writeln!(
        out,
        "\nEq. 10 - installation budget at |w_O| = {} m/s2, |eps| = {} rad/s2 (allowed error omega*/2; each tolerance alone uses the whole budget):",
        a.specific_force, a.angular_acceleration
    )?;
    writeln!(
        out,
        "  {:>14} {:>14} {:>22} {:>22} {:>18} {:>18}",
        "omega*, deg/s",
        "budget, m/s2",
        "axis coeff, m/s2/rad",
        "position coeff, 1/s2",
        "max tilt, deg",
        "max offset, m"
    )?;
    for r in &t.installation {
        writeln!(out, "  {:>14} {:>14.6} {:>22.1} {:>22.1} {:>18.4} {:>18.3e}", r[0], r[1], r[2], r[3], r[4], r[5])?;
    }
    Ok(())
}

fn plot(dir: &std::path::Path, a: &Args, deltas: &[f64], t: &Tables) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let fig3 = Chart {
        title: format!("Fig. 3 - region of effective use (above each curve), rho = {} m", a.rho),
        x_label: "allowed rate error, deg/s".into(),
        y_label: "angular rate, deg/s".into(),
        log_x: true,
        log_y: true,
        series: deltas
            .iter()
            .map(|&d| Series {
                name: format!("dA = {d} m/s2"),
                points: t.curve.iter().filter(|r| r[0] == d).map(|r| (r[1], r[2])).collect(),
                mark: Mark::Line,
            })
            .collect(),
    };
    fig3.write_png(&dir.join("fig3_effective_use.png"), 1000, 650)?;
    let fig4 = Chart {
        title: format!("Fig. 4 - omega_min,min = sqrt(3 dA / rho), rho = {} m", a.rho),
        x_label: "accelerometer error bound dA, m/s2".into(),
        y_label: "omega_min,min, deg/s".into(),
        log_x: true,
        log_y: true,
        series: vec![Series {
            name: "eq. 6".into(),
            points: (0..=60)
                .map(|k| 1e-4 * 10f64.powf(k as f64 * 0.05))
                .map(|d| (d, (3.0 * d / a.rho).sqrt() / DPS))
                .collect(),
            mark: Mark::Line,
        }],
    };
    fig4.write_png(&dir.join("fig4_omega_min_min.png"), 1000, 650)?;
    let fig5 = Chart {
        title: format!("Fig. 5 - allowed rate error vs accelerometer accuracy (eq. 7), rho = {} m", a.rho),
        x_label: "dA_max,max, m/s2".into(),
        y_label: "allowed rate error, deg/s".into(),
        log_x: true,
        log_y: true,
        series: a
            .omega_star
            .iter()
            .map(|&w| Series {
                name: format!("omega* = {w} deg/s"),
                points: (0..=40)
                    .map(|k| w * DPS / 2.0 * 10f64.powf(-2.0 + k as f64 * 0.05))
                    .map(|allowed| (2.0 / 3.0 * a.rho * w * DPS * allowed, allowed / DPS))
                    .collect(),
                mark: Mark::Line,
            })
            .collect(),
    };
    fig5.write_png(&dir.join("fig5_requirement.png"), 1000, 650)?;
    Ok(())
}
