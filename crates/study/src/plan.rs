//! The runs of a study, in a fixed order, and shards of them.

use crate::spec::{Combine, StudySpec};
use toml::Value;

/// One run: a grid point and a replicate.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Position in the whole study (the order of [`Plan::runs`]).
    pub index: usize,
    /// Grid point (or zip position).
    pub point: usize,
    pub replicate: usize,
    /// The value of every axis, in axis order.
    pub values: Vec<Value>,
    /// Seed of the run's perturbations: a function of the study seed, the
    /// point and the replicate only. Replicate 0 is the unperturbed run.
    pub seed: u64,
}

/// A share of a study: `I/N` takes the runs with `index % N == I - 1`
/// (interleaved, so every shard samples the whole parameter space).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N` with `1 <= I <= N`.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {text:?}: expected I/N with 1 <= I <= N");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// A shard from a batch system's 0-based array index (Slurm's
    /// `SLURM_ARRAY_TASK_ID`, Kubernetes' `JOB_COMPLETION_INDEX`).
    pub fn from_zero_based(index0: usize, count: usize) -> Result<Shard, String> {
        if count == 0 || index0 >= count {
            return Err(format!("shard index {index0} is not in 0..{count}"));
        }
        Ok(Shard {
            index: index0 + 1,
            count,
        })
    }

    pub fn contains(&self, run_index: usize) -> bool {
        run_index % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// All runs of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub runs: Vec<Run>,
    /// Axis paths, in order.
    pub axes: Vec<String>,
}

/// SplitMix64: a well-mixed seed from the study seed, point and replicate.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Plan {
    pub fn of(spec: &StudySpec) -> Plan {
        let lens: Vec<usize> = spec.axes.iter().map(|a| a.values.len()).collect();
        let points: Vec<Vec<usize>> = match spec.combine {
            Combine::Zip => (0..lens[0]).map(|i| vec![i; lens.len()]).collect(),
            Combine::Grid => {
                let total: usize = lens.iter().product();
                (0..total)
                    .map(|mut k| {
                        // The last axis varies fastest.
                        let mut idx = vec![0; lens.len()];
                        for (d, &n) in lens.iter().enumerate().rev() {
                            idx[d] = k % n;
                            k /= n;
                        }
                        idx
                    })
                    .collect()
            }
        };
        let mut runs = Vec::with_capacity(points.len() * spec.replicates);
        for (point, idx) in points.iter().enumerate() {
            for replicate in 0..spec.replicates {
                runs.push(Run {
                    index: runs.len(),
                    point,
                    replicate,
                    values: idx
                        .iter()
                        .zip(&spec.axes)
                        .map(|(&i, a)| a.values[i].clone())
                        .collect(),
                    seed: mix(spec.seed ^ mix(point as u64) ^ mix(mix(replicate as u64))),
                });
            }
        }
        Plan {
            runs,
            axes: spec.axes.iter().map(|a| a.path.clone()).collect(),
        }
    }

    /// The runs of one shard.
    pub fn shard(&self, shard: Shard) -> impl Iterator<Item = &Run> {
        self.runs.iter().filter(move |r| shard.contains(r.index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_runs() {
        for n in 1..7 {
            let mut seen = [0; 50];
            for i in 1..=n {
                let s = Shard::parse(&format!("{i}/{n}")).unwrap();
                for (k, count) in seen.iter_mut().enumerate() {
                    *count += usize::from(s.contains(k));
                }
            }
            assert!(seen.iter().all(|&c| c == 1));
        }
        assert!(Shard::parse("0/3").is_err());
        assert!(Shard::parse("4/3").is_err());
        assert!(Shard::parse("x").is_err());
        assert_eq!(
            Shard::from_zero_based(2, 3).unwrap(),
            Shard { index: 3, count: 3 }
        );
        assert!(Shard::from_zero_based(3, 3).is_err());
    }
}
