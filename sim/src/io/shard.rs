//! Which part of a dataset one render process draws (`--shard`): shard `K`
//! of `N` renders the sequences whose index `i` has `i % N == K`. Every
//! sequence derives its own seed from (scenario seed, index), so shards
//! rendered anywhere, in any order, into one folder give the unsharded
//! dataset.
//!
//! `--shard` takes `K/N`, or `auto/N` and `auto` for batch engines that give
//! each task its index in the environment:
//!
//! | engine | index | count |
//! |---|---|---|
//! | Kubernetes Indexed Job | `JOB_COMPLETION_INDEX` (0-based) | given as `auto/N` (the Job's `completions`) |
//! | Slurm job array | (`SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN`) / `SLURM_ARRAY_TASK_STEP` | `SLURM_ARRAY_TASK_COUNT`, or `auto/N` |

use std::fmt;

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole dataset: shard 0 of 1.
    pub const ALL: Self = Self { index: 0, count: 1 };

    /// Shard `index` of `count`; an error unless `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Self, String> {
        if count == 0 || index >= count {
            return Err(format!(
                "shard {index}/{count}: expected K/N with 0 <= K < N"
            ));
        }
        Ok(Self { index, count })
    }

    /// Whether sequence `i` belongs to this shard.
    pub fn holds(&self, i: usize) -> bool {
        i % self.count == self.index
    }

    /// Reads `--shard`'s value: `K/N`, `auto/N` or `auto`, where `auto`
    /// takes the index (and, for Slurm, the count) from the environment
    /// through `env` (`|k| std::env::var(k).ok()` in the command line).
    pub fn parse(spec: &str, env: impl Fn(&str) -> Option<String>) -> Result<Self, String> {
        let spec = spec.trim();
        let (index, count) = match spec.split_once('/') {
            Some((k, n)) => (k.trim(), Some(n.trim())),
            None if spec == "auto" => (spec, None),
            None => return Err(format!("expected K/N, auto/N or auto, got {spec:?}")),
        };
        let count = count
            .map(|n| {
                n.parse::<usize>()
                    .map_err(|_| format!("expected K/N with integers, got {spec:?}"))
            })
            .transpose()?;
        if index != "auto" {
            let k = index
                .parse::<usize>()
                .map_err(|_| format!("expected K/N with integers, got {spec:?}"))?;
            let n = count.ok_or_else(|| format!("expected K/N, got {spec:?}"))?;
            return Self::new(k, n);
        }
        let from_env = EngineIndex::read(&env)?;
        let count = match (count, from_env.count) {
            (Some(n), Some(m)) if n != m => {
                return Err(format!(
                    "--shard {spec}: {} says the array has {m} tasks, not {n}",
                    from_env.source
                ));
            }
            (Some(n), _) => n,
            (None, Some(m)) => m,
            (None, None) => {
                return Err(format!(
                    "--shard auto: {} gives the index but not the count; \
                     give it as --shard auto/N",
                    from_env.source
                ));
            }
        };
        Self::new(from_env.index, count).map_err(|e| format!("{} ({})", e, from_env.source))
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A task index read from a batch engine's environment.
struct EngineIndex {
    index: usize,
    count: Option<usize>,
    /// What it was read from, for messages.
    source: String,
}

impl EngineIndex {
    fn read(env: &impl Fn(&str) -> Option<String>) -> Result<Self, String> {
        let number = |key: &str| -> Result<Option<usize>, String> {
            env(key)
                .map(|v| {
                    v.trim()
                        .parse::<usize>()
                        .map_err(|_| format!("{key}={v:?}: expected a non-negative integer"))
                })
                .transpose()
        };
        if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            return Ok(Self {
                index,
                count: None,
                source: format!("JOB_COMPLETION_INDEX={index}"),
            });
        }
        if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            if id < min || (id - min) % step != 0 {
                return Err(format!(
                    "SLURM_ARRAY_TASK_ID={id} is not on the array's range \
                     (SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_STEP={step})"
                ));
            }
            return Ok(Self {
                index: (id - min) / step,
                count: number("SLURM_ARRAY_TASK_COUNT")?,
                source: format!("SLURM_ARRAY_TASK_ID={id}"),
            });
        }
        Err(
            "--shard auto: neither JOB_COMPLETION_INDEX (Kubernetes Indexed Job) \
             nor SLURM_ARRAY_TASK_ID (Slurm array) is set"
                .to_string(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(name, _)| *name == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn explicit_shards() {
        assert_eq!(Shard::parse("1/3", env(&[])), Ok(Shard::new(1, 3).unwrap()));
        assert_eq!(Shard::parse(" 0 / 1 ", env(&[])), Ok(Shard::ALL));
        for bad in ["3/3", "0/0", "1", "a/2", "1/b", "-1/2", ""] {
            assert!(Shard::parse(bad, env(&[])).is_err(), "{bad}");
        }
        // The environment never overrides an explicit index.
        let k8s = [("JOB_COMPLETION_INDEX", "2")];
        assert_eq!(Shard::parse("0/4", env(&k8s)).unwrap().index, 0);
    }

    #[test]
    fn kubernetes_indexed_job() {
        let k8s = [("JOB_COMPLETION_INDEX", "2")];
        assert_eq!(
            Shard::parse("auto/4", env(&k8s)),
            Ok(Shard::new(2, 4).unwrap())
        );
        let e = Shard::parse("auto", env(&k8s)).unwrap_err();
        assert!(e.contains("auto/N"), "{e}");
        let e = Shard::parse("auto/2", env(&k8s)).unwrap_err();
        assert!(e.contains("JOB_COMPLETION_INDEX=2"), "{e}");
        let e = Shard::parse("auto/2", env(&[("JOB_COMPLETION_INDEX", "x")])).unwrap_err();
        assert!(e.contains("JOB_COMPLETION_INDEX"), "{e}");
    }

    #[test]
    fn slurm_array_from_any_base_and_step() {
        let one_based = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(
            Shard::parse("auto", env(&one_based)),
            Ok(Shard::new(2, 4).unwrap())
        );
        assert_eq!(
            Shard::parse("auto/4", env(&one_based)),
            Ok(Shard::new(2, 4).unwrap())
        );
        let e = Shard::parse("auto/5", env(&one_based)).unwrap_err();
        assert!(e.contains("4 tasks"), "{e}");
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "20"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "10"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(
            Shard::parse("auto", env(&stepped)),
            Ok(Shard::new(2, 3).unwrap())
        );
        let off = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_STEP", "10"),
        ];
        assert!(Shard::parse("auto/3", env(&off)).is_err());
    }

    #[test]
    fn auto_without_an_engine_says_what_it_looked_for() {
        let e = Shard::parse("auto/4", env(&[])).unwrap_err();
        assert!(
            e.contains("JOB_COMPLETION_INDEX") && e.contains("SLURM_ARRAY_TASK_ID"),
            "{e}"
        );
    }

    #[test]
    fn shards_partition_the_sequences() {
        for count in 1..6 {
            for i in 0..40 {
                let owners = (0..count)
                    .filter(|&k| Shard::new(k, count).unwrap().holds(i))
                    .count();
                assert_eq!(owners, 1);
            }
        }
    }
}
