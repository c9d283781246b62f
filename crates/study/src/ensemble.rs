//! Ensembles of a drop: the same drop run `n` times with tiny seeded
//! perturbations ([`DropSpec::replicate`]), for drops that are multistable
//! (a switch-off a microsecond earlier lands in another regime), and the
//! spread of their figures.
//!
//! Members run in parallel on the current rayon pool (`ThreadPool::install`
//! picks the pool); a member's result depends only on the spec and its index,
//! never on the threads.

use rayon::prelude::*;
use touchdown_severity::Regime;
use touchdown_sim::wrap_pi;
use touchdown_sim::BearingFigures;
use touchdown_sim::{count_text, MAX_ENSEMBLE};
use touchdown_sim::{run_drop, DropError, DropSpec, DropSummary, Rig};

/// Checks an ensemble size: at least 1 member, at most [`MAX_ENSEMBLE`]; the
/// message says why.
pub fn check_ensemble_size(spec: &DropSpec, n: u64) -> Result<(), String> {
    if n == 0 {
        return Err("an ensemble needs at least 1 member, got 0".into());
    }
    if n > MAX_ENSEMBLE {
        return Err(format!(
            "{n}: more than the {MAX_ENSEMBLE} members an ensemble may have: each is a whole drop, {} s simulated in all",
            count_text(n as f64 * (spec.delevitation_s + spec.duration_s))
        ));
    }
    Ok(())
}

/// Runs members `0..n` of the ensemble of `spec` in parallel, each through
/// `member(k, &spec.replicate(k))`, and returns their results in member
/// order.
pub fn run_ensemble_with<T, F>(spec: &DropSpec, n: u64, member: F) -> Vec<T>
where
    T: Send,
    F: Fn(u64, &DropSpec) -> T + Sync,
{
    (0..n)
        .into_par_iter()
        .map(|k| member(k, &spec.replicate(k)))
        .collect()
}

/// Runs the ensemble of `spec` on `rig` ([`run_drop`] per member), results
/// in member order; `done(k)` is called as member `k` finishes (from the
/// thread that ran it).
pub fn run_ensemble(
    rig: &Rig,
    spec: &DropSpec,
    n: u64,
    done: impl Fn(u64) + Sync,
) -> Vec<Result<DropSummary, DropError>> {
    run_ensemble_with(spec, n, |k, member| {
        let r = run_drop(rig, member, |_| {});
        done(k);
        r
    })
}

/// Mean, sample standard deviation, minimum and maximum of the finite
/// values of a figure over an ensemble's members.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation, `sqrt(sum (x - mean)^2 / (n - 1))` (0 for
    /// one value).
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Finite values counted.
    pub n: usize,
}

impl Stats {
    /// The statistics of the finite values of `v` (`None`: none is finite).
    pub fn of(v: &[f64]) -> Option<Stats> {
        let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = if v.len() > 1 {
            v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        let min = v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Stats {
            mean,
            std: var.sqrt(),
            min,
            max,
            n: v.len(),
        })
    }
}

/// The spread of one backup bearing's figures over an ensemble.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingSpread {
    /// The bearing's name in the rig.
    pub name: String,
    /// Vval of the whole drop, 1/s.
    pub vval: Option<Stats>,
    /// Vvala, 1/s.
    pub vvala: Option<Stats>,
    /// Largest sliding-window Vval, 1/s.
    pub vval_sliding_max: Option<Stats>,
    /// Deepest penetration into the inner race, m.
    pub max_penetration_m: Option<Stats>,
    /// Largest normal contact force, N.
    pub max_normal_force_n: Option<Stats>,
    /// Time of first contact after delevitation, s.
    pub first_contact_s: Option<Stats>,
    /// The regimes that were a member's dominant one (most time), with how
    /// many members, in the order of [`Regime::ALL`]; regimes no member had
    /// are left out.
    pub dominant_regimes: Vec<(Regime, usize)>,
}

/// The spread of an ensemble's figures over the members that ran.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleSpread {
    /// Per backup bearing, in the rig's order.
    pub bearings: Vec<BearingSpread>,
    /// Rotor speed at the end of the drop, rpm.
    pub final_speed_rpm: Option<Stats>,
    /// The centre of mass's angle at the switch-off, deg, unwrapped about
    /// the angle asked for (so that a spread across 0 deg does not average
    /// to 180).
    pub switch_off_centre_of_mass_angle_deg: Option<Stats>,
}

/// The regime with the most time in a bearing's drop (free for a drop
/// without time).
fn dominant(r: &touchdown_sim::Regimes) -> Regime {
    r.dominant().unwrap_or(Regime::Free)
}

impl EnsembleSpread {
    /// The spread of the members `ok` (those that ran) of an ensemble of
    /// `spec`. `ok` must not be empty; its first member names the bearings.
    pub fn of(spec: &DropSpec, ok: &[&DropSummary]) -> EnsembleSpread {
        let nb = ok.first().map_or(0, |s| s.bearings.len());
        let mut bearings = Vec::new();
        for b in 0..nb {
            let col = |f: &dyn Fn(&BearingFigures) -> f64| -> Option<Stats> {
                Stats::of(&ok.iter().map(|s| f(&s.bearings[b])).collect::<Vec<_>>())
            };
            let dominant_regimes = Regime::ALL
                .iter()
                .map(|&r| {
                    let count = ok
                        .iter()
                        .filter(|s| dominant(&s.bearings[b].regimes) == r)
                        .count();
                    (r, count)
                })
                .filter(|&(_, count)| count > 0)
                .collect();
            bearings.push(BearingSpread {
                name: ok[0].bearings[b].name.clone(),
                vval: col(&|f| f.vval.unwrap_or(f64::NAN)),
                vvala: col(&|f| f.vvala.unwrap_or(f64::NAN)),
                vval_sliding_max: col(&|f| f.vval_sliding_max),
                max_penetration_m: col(&|f| f.max_penetration_m),
                max_normal_force_n: col(&|f| f.max_normal_force_n),
                first_contact_s: col(&|f| f.first_contact_s.unwrap_or(f64::NAN)),
                dominant_regimes,
            });
        }
        let finals: Vec<f64> = ok.iter().map(|s| s.final_speed_rpm).collect();
        let asked = spec.angle_deg.unwrap_or(0.0);
        let switch_angles: Vec<f64> = ok
            .iter()
            .filter_map(|s| s.switch_off.as_ref()?.centre_of_mass_angle_deg)
            .map(|a| asked + wrap_pi((a - asked).to_radians()).to_degrees())
            .collect();
        EnsembleSpread {
            bearings,
            final_speed_rpm: Stats::of(&finals),
            switch_off_centre_of_mass_angle_deg: Stats::of(&switch_angles),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn members_are_replicates_in_order() {
        let spec = DropSpec::at_speed(1000.0);
        let seeds = run_ensemble_with(&spec, 5, |k, s| (k, s.seed, s.delevitation_jitter_s));
        for (k, (i, seed, j)) in seeds.iter().enumerate() {
            assert_eq!(*i, k as u64);
            assert_eq!(*seed, spec.replicate(k as u64).seed);
            assert!(*j > 0.0);
        }
        assert!(check_ensemble_size(&spec, 0).is_err());
        assert!(check_ensemble_size(&spec, MAX_ENSEMBLE + 1).is_err());
        assert!(check_ensemble_size(&spec, 3).is_ok());
    }

    #[test]
    fn stats_of_finite_values() {
        assert_eq!(Stats::of(&[f64::NAN]), None);
        let s = Stats::of(&[1.0, f64::NAN, 3.0]).expect("two finite values");
        assert_eq!((s.mean, s.min, s.max, s.n), (2.0, 1.0, 3.0, 2));
        assert_eq!(s.std, 2f64.sqrt());
        assert_eq!(Stats::of(&[5.0]).map(|s| s.std), Some(0.0));
    }
}
