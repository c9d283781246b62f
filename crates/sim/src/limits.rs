//! The largest sizes the simulator takes, checked before anything is
//! allocated.
//!
//! Every size that follows from input (samples from a duration and a rate,
//! elements from a shaft and an element length, the model's degrees of
//! freedom and its dense matrices, ensemble members, the runs of a study) is
//! bounded here, so that a typo (`fs_hz = 1e12`, a 0.1 um element) is a
//! message naming the key and what it would cost, not an allocation that
//! aborts the process after minutes. The bounds are far above every real
//! rig and drop test, and each says why.

/// The highest output sampling rate, Hz. Displacement sensors and their
/// acquisition run at 10-100 kHz; 1 MHz is ten times the fastest, and a
/// default drop (7 s) is then 7e6 samples.
pub const MAX_FS_HZ: f64 = 1e6;

/// The fastest spin speed a scenario or an analysis takes, rpm. Rotors on
/// magnetic bearings (turbomolecular pumps, flywheels, spindles) run at up
/// to about 100 000 rpm; ten times that is no rotor, and far beyond it the
/// eigenvalue solvers of the modal analysis stop converging.
pub const MAX_SPEED_RPM: f64 = 1e6;

/// The most samples one run (levitated part and drop) may have: 1e8 is
/// 10^4 s at 10 kHz, 100 s at 1 MHz, and a drop log of that many rows is
/// about 10 GB.
pub const MAX_RUN_SAMPLES: f64 = 1e8;

/// The most finite elements of a rotor model. The model's matrices are
/// dense, `n = 4 (elements + 1)` degrees of freedom square, and the modal
/// reduction solves an eigenproblem of that size: 500 elements are 2004
/// DOF, 32 MB per matrix and seconds of solving. A rotor needs tens (the
/// default rig has 38).
pub const MAX_ELEMENTS: usize = 500;

/// The most members of an ensemble (`simulate --ensemble N`): each member is
/// a whole drop, and 10^4 of them are hours on a workstation.
pub const MAX_ENSEMBLE: u64 = 10_000;

/// The most runs of a study (grid points times replicates). Every run is
/// prepared and checked before the first one starts (a rig and a scenario
/// each, a few kB); 10^5 runs are 10^5 drops, days of a cluster. A larger
/// sweep is several study files.
pub const MAX_STUDY_RUNS: usize = 100_000;

/// Refuses a run of `duration_s` at `fs_hz` with more than
/// [`MAX_RUN_SAMPLES`] samples, saying how many and how large its drop log
/// would be.
pub fn check_run_samples(
    duration_s: f64,
    fs_hz: f64,
    backup_bearings: usize,
) -> Result<(), String> {
    let samples = duration_s * fs_hz + 1.0;
    if samples > MAX_RUN_SAMPLES {
        return Err(format!(
            "{duration_s} s at {fs_hz} Hz would be {} samples ({} of drop log), more than the {MAX_RUN_SAMPLES:e} a run may have",
            count_text(samples),
            human_bytes(samples * drop_log_row_bytes(backup_bearings)),
        ));
    }
    Ok(())
}

/// Bytes of one row of a drop log, roughly: about 16 characters per number
/// (`t`, the speed, `amb_on`, and per backup bearing its position, race
/// speed, normal force and penetration).
pub fn drop_log_row_bytes(backup_bearings: usize) -> f64 {
    16.0 * (3 + 5 * backup_bearings) as f64
}

/// Degrees of freedom of a model of `elements` elements.
pub fn dof_of(elements: f64) -> f64 {
    4.0 * (elements + 1.0)
}

/// `bytes` for a message: `≈ 6.3 PB`, `≈ 512 MB`.
pub fn human_bytes(bytes: f64) -> String {
    const UNITS: [&str; 7] = ["bytes", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = bytes;
    let mut unit = 0;
    while v >= 1000.0 && unit + 1 < UNITS.len() {
        v /= 1000.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{} bytes", v.round())
    } else {
        format!("≈ {v:.1} {}", UNITS[unit])
    }
}

/// A count for a message: `7000000`, or `6e12` when it is large.
pub fn count_text(n: f64) -> String {
    if n < 1e9 {
        format!("{}", n.round())
    } else {
        format!("{n:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(human_bytes(512.0), "512 bytes");
        assert_eq!(human_bytes(32e6), "≈ 32.0 MB");
        assert_eq!(human_bytes(6.3e15), "≈ 6.3 PB");
        assert_eq!(human_bytes(1e30), "≈ 1000000000000.0 EB");
        assert_eq!(count_text(7e6), "7000000");
        assert_eq!(count_text(6e12), "6.0e12");
    }
}
