//! Shards: `--shard i/N` (1-based) and `--shard auto` from Slurm or Kubernetes.
//!
//! Chunk `c` belongs to shard `(c mod N) + 1` (round robin, so neighbouring
//! designs of similar cost spread over all shards).

use crate::error::SweepError;
use std::fmt;

/// One share of the chunks: shard `index` of `total` (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shard {
    /// 1-based index, 1 ≤ index ≤ total.
    pub index: u64,
    /// Number of shards, ≥ 1.
    pub total: u64,
}

impl Shard {
    /// The whole sweep (shard 1/1).
    pub const ALL: Shard = Shard { index: 1, total: 1 };

    /// Builds a shard, checking 1 ≤ index ≤ total.
    pub fn new(index: u64, total: u64) -> Result<Shard, SweepError> {
        if total == 0 || index == 0 || index > total {
            return Err(SweepError::bad_input(format!(
                "--shard {index}/{total}: the shard index must be in 1..=N and N ≥ 1 (e.g. 1/4)"
            )));
        }
        Ok(Shard { index, total })
    }

    /// Parses `i/N`.
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = || {
            SweepError::bad_input(format!(
                "--shard {text:?}: expected i/N with 1 ≤ i ≤ N (e.g. 2/8), or auto"
            ))
        };
        let (a, b) = text.trim().split_once('/').ok_or_else(bad)?;
        let i: u64 = a.trim().parse().map_err(|_| bad())?;
        let n: u64 = b.trim().parse().map_err(|_| bad())?;
        Shard::new(i, n)
    }

    /// Parses `i/N` or `auto` (see [`Shard::from_env`]).
    pub fn parse_or_auto(
        text: &str,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Shard, SweepError> {
        if text.trim() == "auto" {
            Shard::from_env(env)
        } else {
            Shard::parse(text)
        }
    }

    /// The shard of this process from the environment: Slurm job arrays
    /// (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`, `SLURM_ARRAY_TASK_MIN`:
    /// index = ID − MIN + 1) or Kubernetes Indexed Jobs (`JOB_COMPLETION_INDEX`,
    /// 0-based, with the total in `QZS_SHARD_TOTAL`).
    pub fn from_env(env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, SweepError> {
        let num = |name: &str| -> Result<Option<u64>, SweepError> {
            match env(name) {
                None => Ok(None),
                Some(v) => v.trim().parse::<u64>().map(Some).map_err(|_| {
                    SweepError::bad_input(format!(
                        "--shard auto: {name}={v:?} is not a non-negative integer"
                    ))
                }),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                SweepError::bad_input(
                    "--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not",
                )
            })?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            if id < min {
                return Err(SweepError::bad_input(format!(
                    "--shard auto: SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}"
                )));
            }
            let index = id - min + 1;
            return Shard::new(index, count).map_err(|_| {
                SweepError::bad_input(format!(
                    "--shard auto: SLURM_ARRAY_TASK_ID={id}, SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_COUNT={count} \
                     give shard {index}/{count}; the array must be contiguous with step 1 (e.g. --array=0-{})",
                    count.saturating_sub(1)
                ))
            });
        }
        if let Some(idx) = num("JOB_COMPLETION_INDEX")? {
            let total = num("QZS_SHARD_TOTAL")?.ok_or_else(|| {
                SweepError::bad_input(
                    "--shard auto: JOB_COMPLETION_INDEX is set but QZS_SHARD_TOTAL is not; \
                     set QZS_SHARD_TOTAL to the Job's completions count",
                )
            })?;
            return Shard::new(idx + 1, total);
        }
        Err(SweepError::bad_input(
            "--shard auto: no shard in the environment; expected SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT \
             (a Slurm job array) or JOB_COMPLETION_INDEX and QZS_SHARD_TOTAL (a Kubernetes Indexed Job); \
             give --shard i/N otherwise",
        ))
    }

    /// Whether chunk `chunk` (0-based) belongs to this shard.
    pub fn owns(&self, chunk: u64) -> bool {
        chunk % self.total == self.index - 1
    }

    /// The chunks of this shard among `chunk_count`, in increasing order (lazy).
    pub fn chunks(&self, chunk_count: u64) -> impl Iterator<Item = u64> {
        (self.index - 1..chunk_count).step_by(self.total as usize)
    }

    /// Number of chunks of this shard among `chunk_count` (computed, not counted).
    pub fn chunk_count_in(&self, chunk_count: u64) -> u64 {
        let first = self.index - 1;
        if chunk_count > first {
            (chunk_count - first).div_ceil(self.total)
        } else {
            0
        }
    }

    /// The shard (1-based, of `total`) owning `chunk`.
    pub fn owner_of(chunk: u64, total: u64) -> u64 {
        chunk % total + 1
    }

    /// File-name tag, e.g. `shard-2-of-8`.
    pub fn tag(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.total)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env_of(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn parses_and_rejects() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, total: 3 });
        assert_eq!(Shard::parse(" 1/1 ").unwrap(), Shard::ALL);
        for bad in ["0/3", "4/3", "1/0", "x/3", "3", "", "1/2/3", "-1/3"] {
            assert!(
                matches!(Shard::parse(bad), Err(SweepError::BadInput { .. })),
                "{bad}"
            );
        }
    }

    #[test]
    fn round_robin_partition() {
        let n = 3;
        for c in 0..20u64 {
            let owners: Vec<u64> = (1..=n)
                .filter(|&i| Shard::new(i, n).unwrap().owns(c))
                .collect();
            assert_eq!(owners, vec![Shard::owner_of(c, n)]);
        }
        let s = Shard::new(2, 3).unwrap();
        assert_eq!(s.chunks(8).collect::<Vec<_>>(), vec![1, 4, 7]);
        assert_eq!(Shard::new(3, 3).unwrap().chunks(2).count(), 0);
        for (i, n, c) in [
            (1u64, 3u64, 0u64),
            (3, 3, 2),
            (2, 3, 8),
            (1, 1, 5),
            (4, 7, 100),
        ] {
            let s = Shard::new(i, n).unwrap();
            assert_eq!(s.chunk_count_in(c), s.chunks(c).count() as u64);
        }
    }

    #[test]
    fn from_slurm_and_k8s() {
        let e = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(Shard::from_env(&e).unwrap(), Shard { index: 1, total: 4 });
        let e = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
        ]);
        assert_eq!(Shard::from_env(&e).unwrap(), Shard { index: 3, total: 4 });
        let e = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "9"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(matches!(
            Shard::from_env(&e),
            Err(SweepError::BadInput { .. })
        ));
        let e = env_of(&[("JOB_COMPLETION_INDEX", "2"), ("QZS_SHARD_TOTAL", "5")]);
        assert_eq!(Shard::from_env(&e).unwrap(), Shard { index: 3, total: 5 });
        let e = env_of(&[("JOB_COMPLETION_INDEX", "2")]);
        let msg = Shard::from_env(&e).unwrap_err().to_string();
        assert!(msg.contains("QZS_SHARD_TOTAL"), "{msg}");
        let msg = Shard::from_env(&env_of(&[])).unwrap_err().to_string();
        assert!(msg.contains("SLURM_ARRAY_TASK_ID"), "{msg}");
        assert_eq!(
            Shard::parse_or_auto("1/2", &env_of(&[])).unwrap(),
            Shard { index: 1, total: 2 }
        );
    }
}
