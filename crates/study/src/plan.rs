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
    /// Replicate of the point, from 0.
    pub replicate: usize,
    /// The value of every axis, in axis order.
    pub values: Vec<Value>,
    /// Seed of the run's perturbations: a function of the study seed, the
    /// point and the replicate only. A runner whose runs derive their own
    /// seeds (the drops of `touchdown study run`: `DropSpec::replicate`)
    /// replaces it with them, so that the results table holds the seed each
    /// run used.
    pub seed: u64,
}

/// A share of a study: `I/N` takes the runs with `index % N == I - 1`
/// (interleaved, so every shard samples the whole parameter space).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based.
    pub index: usize,
    /// Shards the study is split into.
    pub count: usize,
}

impl Shard {
    /// The whole study: `1/1`.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N` with `1 <= I <= N`.
    pub fn parse(text: &str) -> Result<Shard, ShardError> {
        let bad = || ShardError::NotIOfN {
            text: text.to_string(),
        };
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

    /// Whether the run at position `run_index` of the study is in this shard.
    pub fn contains(&self, run_index: usize) -> bool {
        run_index % self.count == self.index - 1
    }
}

/// The batch systems' array-index variables [`Shard::resolve`] reads:
/// Slurm's job-array task index and Kubernetes' Indexed Job completion
/// index, both 0-based.
pub const SLURM_INDEX: &str = "SLURM_ARRAY_TASK_ID";
/// Kubernetes' Indexed Job completion index variable.
pub const K8S_INDEX: &str = "JOB_COMPLETION_INDEX";

/// A shard that cannot be told: its text (`I/N`, `auto/N`) or the batch
/// system's array index.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not `I/N` with `1 <= I <= N`.
    #[error("shard {text:?}: expected I/N with 1 <= I <= N")]
    NotIOfN {
        /// The shard as given.
        text: String,
    },
    /// `auto/` with no count >= 1 after it.
    #[error("shard {text:?}: expected auto/N with N >= 1")]
    NotAutoN {
        /// The shard as given.
        text: String,
    },
    /// No shard given inside a task of a job array (running the whole
    /// study in every task is surely a mistake).
    #[error("{variable}={value} is set (a task of a job array): give the shard as auto/N with N the number of shards (the array's size), or as 1/1 to run the whole study in this task")]
    InArrayTask {
        /// The array-index variable set ([`SLURM_INDEX`] or [`K8S_INDEX`]).
        variable: &'static str,
        /// Its value.
        value: String,
    },
    /// `auto/N` with both array-index variables set.
    #[error("shard {text}: both {SLURM_INDEX} and {K8S_INDEX} are set; give the shard as I/N")]
    BothIndices {
        /// The shard as given.
        text: String,
    },
    /// `auto/N` with neither array-index variable set.
    #[error("shard {text} takes the shard index from {SLURM_INDEX} (Slurm job array) or {K8S_INDEX} (Kubernetes Indexed Job), and neither is set")]
    NoIndex {
        /// The shard as given.
        text: String,
    },
    /// An array index that is not a whole number >= 0.
    #[error("{variable}={value:?} is not a whole number >= 0")]
    IndexNotANumber {
        /// The array-index variable.
        variable: &'static str,
        /// Its value.
        value: String,
    },
    /// An array index `>= N` for `auto/N`.
    #[error("shard {text}: {variable}={value}: shard index {index} is not in 0..{count} (the array's indices are 0..N-1)")]
    IndexOutOfRange {
        /// The shard as given.
        text: String,
        /// The array-index variable.
        variable: &'static str,
        /// Its value.
        value: String,
        /// The 0-based index it holds.
        index: usize,
        /// The shards, N.
        count: usize,
    },
}

/// Where a shard came from (for the message a run prints).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ShardSource {
    /// No `--shard`, not in an array task: the whole study.
    Whole,
    /// `--shard I/N`.
    Given,
    /// `--shard auto/N`: the index from this environment variable (name
    /// and value).
    Env {
        /// The variable's name.
        variable: &'static str,
        /// Its value as read.
        value: String,
    },
}

impl Shard {
    /// The shard of a `study run`, from `--shard` (`arg`) and the batch
    /// system's environment (`env`, e.g. `|k| std::env::var(k).ok()`):
    ///
    /// * `--shard I/N`: that shard (1-based); the environment is ignored.
    /// * `--shard auto/N`: one of N shards, shard `K + 1` for the 0-based
    ///   index `K` in `SLURM_ARRAY_TASK_ID` (a job array
    ///   `--array=0-(N-1)`, or a resubmission of some of its tasks,
    ///   `--array=3,17`) or `JOB_COMPLETION_INDEX` (an Indexed Job of N
    ///   completions). `K >= N` is refused, and so are both variables set
    ///   or neither.
    /// * no `--shard`: the whole study, except inside an array task (either
    ///   variable set), where running the whole study in every task is
    ///   surely a mistake: refused, asking for `--shard auto/N`. N is never
    ///   taken from the environment: a resubmitted part of an array has
    ///   another task count than the study's shards.
    pub fn resolve(
        arg: Option<&str>,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<(Shard, ShardSource), ShardError> {
        let var = |k: &'static str| {
            env(k)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        let (slurm, k8s) = (var(SLURM_INDEX), var(K8S_INDEX));
        let Some(text) = arg else {
            let task = match (&slurm, &k8s) {
                (Some(v), _) => Some((SLURM_INDEX, v)),
                (None, Some(v)) => Some((K8S_INDEX, v)),
                (None, None) => None,
            };
            return match task {
                None => Ok((Shard::WHOLE, ShardSource::Whole)),
                Some((variable, v)) => Err(ShardError::InArrayTask {
                    variable,
                    value: v.clone(),
                }),
            };
        };
        let Some(count) = text.strip_prefix("auto/") else {
            return Ok((Shard::parse(text)?, ShardSource::Given));
        };
        let count: usize = count
            .trim()
            .parse()
            .ok()
            .filter(|&c| c > 0)
            .ok_or_else(|| ShardError::NotAutoN {
                text: text.to_string(),
            })?;
        let (variable, value) = match (slurm, k8s) {
            (Some(_), Some(_)) => {
                return Err(ShardError::BothIndices {
                    text: text.to_string(),
                })
            }
            (Some(v), None) => (SLURM_INDEX, v),
            (None, Some(v)) => (K8S_INDEX, v),
            (None, None) => {
                return Err(ShardError::NoIndex {
                    text: text.to_string(),
                })
            }
        };
        let Ok(index0) = value.parse::<usize>() else {
            return Err(ShardError::IndexNotANumber { variable, value });
        };
        let Ok(shard) = Shard::from_zero_based(index0, count) else {
            return Err(ShardError::IndexOutOfRange {
                text: text.to_string(),
                variable,
                value,
                index: index0,
                count,
            });
        };
        Ok((shard, ShardSource::Env { variable, value }))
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
    /// Every run, in study order: the first axis slowest, the last fastest,
    /// replicates innermost.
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
    /// The runs of `spec`, each with its seed.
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

    fn env_of(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k: &str| pairs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone())
    }

    fn resolve(arg: Option<&str>, pairs: &[(&str, &str)]) -> Result<Shard, String> {
        Shard::resolve(arg, &env_of(pairs))
            .map(|(s, _)| s)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn shards_from_the_batch_systems_environment() {
        let s = |index, count| Shard { index, count };
        // Explicit wins over the environment.
        assert_eq!(resolve(Some("2/5"), &[(SLURM_INDEX, "0")]), Ok(s(2, 5)));
        assert_eq!(resolve(None, &[]), Ok(Shard::WHOLE));
        // Slurm: task K of --array=0-(N-1) is shard K+1.
        assert_eq!(resolve(Some("auto/4"), &[(SLURM_INDEX, "0")]), Ok(s(1, 4)));
        assert_eq!(resolve(Some("auto/4"), &[(SLURM_INDEX, "3")]), Ok(s(4, 4)));
        assert!(resolve(Some("auto/4"), &[(SLURM_INDEX, "4")])
            .unwrap_err()
            .contains("0..N-1"));
        // Kubernetes.
        assert_eq!(resolve(Some("auto/3"), &[(K8S_INDEX, "2")]), Ok(s(3, 3)));
        assert_eq!(
            Shard::resolve(Some("auto/3"), &env_of(&[(K8S_INDEX, " 1 ")])),
            Ok((
                s(2, 3),
                ShardSource::Env {
                    variable: K8S_INDEX,
                    value: "1".into()
                }
            ))
        );
        assert!(resolve(Some("auto/3"), &[(K8S_INDEX, "3")]).is_err());
        // An array task without --shard is refused, naming the variable.
        for var in [SLURM_INDEX, K8S_INDEX] {
            let e = resolve(None, &[(var, "0")]).unwrap_err();
            assert!(e.contains(var) && e.contains("auto/N"), "{e}");
        }
        // Neither, both, nonsense.
        assert!(resolve(Some("auto/3"), &[])
            .unwrap_err()
            .contains("neither"));
        assert!(resolve(Some("auto/3"), &[(K8S_INDEX, "0"), (SLURM_INDEX, "0")]).is_err());
        assert!(resolve(Some("auto/0"), &[(K8S_INDEX, "0")]).is_err());
        assert!(resolve(Some("auto/x"), &[(K8S_INDEX, "0")]).is_err());
        assert!(resolve(Some("auto/3"), &[(K8S_INDEX, "x")]).is_err());
        assert!(resolve(Some("auto/3"), &[(K8S_INDEX, "-1")]).is_err());
        assert!(resolve(Some("3/2"), &[]).is_err());
    }
}
