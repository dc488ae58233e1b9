//! Prints the rank and condition number of every built-in geometry
//! (`cargo run -p abins-sensor-model --example observability`).

use abins_sensor_model::{ArrayGeometry, SensorError, observability};

fn main() -> Result<(), SensorError> {
    let arrays = [
        ("six radial, rho 1 cm", ArrayGeometry::six_radial(0.01)?),
        ("six face-diagonal, rho 1 cm", ArrayGeometry::six_face_diagonal(0.01)?),
        ("tetrahedron triads, R 1 cm", ArrayGeometry::tetrahedron_triads(0.01)?),
        ("cube corner triads, +-1 cm", ArrayGeometry::cube_corner_triads(0.01)?),
        ("MIMU4444 8 corners", ArrayGeometry::mimu4444()?),
    ];
    println!("{:<30} {:>4} {:>12} {:>4} {:>12}", "array", "rank", "cond(12)", "rank", "cond(w,eps)");
    for (name, g) in arrays {
        let o = observability(&g)?;
        println!(
            "{:<30} {:>4} {:>12.4} {:>4} {:>12.4}",
            name, o.full.rank, o.full.condition_number, o.f_and_epsilon.rank, o.f_and_epsilon.condition_number
        );
    }
    Ok(())
}
