//! Writes sample orbit and Vval plots of a synthetic drop.
//!
//! `cargo run -p touchdown-plot --example samples -- OUT_DIR`

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;

use touchdown_plot::{orbit_plot, vval_plot, OrbitUnits};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&dir)?;
    let orbits = common::two_bearings();
    let vvals: Vec<_> = orbits
        .iter()
        .map(|o| common::vval_of(o, 1000, 10_000.0))
        .collect();
    for ext in ["png", "svg"] {
        orbit_plot(
            &dir.join(format!("orbit.{ext}")),
            "Synthetic drop: rotor-centre orbits",
            &orbits,
            OrbitUnits::Micrometres,
        )?;
        orbit_plot(
            &dir.join(format!("orbit-clearance.{ext}")),
            "Synthetic drop: orbits in clearance radii",
            &orbits,
            OrbitUnits::Clearance,
        )?;
        vval_plot(
            &dir.join(format!("vval.{ext}")),
            "Synthetic drop: Vval (n = 1000 at 10 kHz)",
            &vvals,
            Some(200.0),
        )?;
    }
    // A 20 s drop (200 000 samples per bearing) to check long traces.
    let long = vec![common::drop_orbit("DE", 250e-6, 200_000, 10_000.0, 60.0)];
    let long_vval = vec![common::vval_of(&long[0], 1000, 10_000.0)];
    orbit_plot(
        &dir.join("orbit-long.png"),
        "Synthetic 20 s drop (200 000 samples)",
        &long,
        OrbitUnits::Micrometres,
    )?;
    vval_plot(
        &dir.join("vval-long.png"),
        "Synthetic 20 s drop (200 000 samples)",
        &long_vval,
        Some(300.0),
    )?;
    println!("wrote samples to {}", dir.display());
    Ok(())
}
