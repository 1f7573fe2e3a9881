//! How a grid is cut into chunks of whole designs. Depends on the grid and
//! the target runs per chunk only (recorded in the manifest), never on the
//! thread or machine count.

use serde::{Deserialize, Serialize};
use std::ops::Range;

/// The chunking of a grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChunkPlan {
    /// Number of designs (points of the non-f_p axes).
    pub design_count: u64,
    /// Number of pacing frequencies per design (runs per design).
    pub fp_count: u64,
    /// Designs per chunk (the last chunk may hold fewer).
    pub designs_per_chunk: u64,
    /// Number of chunks.
    pub chunk_count: u64,
}

impl ChunkPlan {
    /// Cuts `design_count` designs of `fp_count` runs each into chunks of about
    /// `target_runs` runs (at least one whole design per chunk).
    pub fn new(design_count: u64, fp_count: u64, target_runs: u64) -> ChunkPlan {
        let fp_count = fp_count.max(1);
        let designs_per_chunk = (target_runs / fp_count).max(1);
        let chunk_count = design_count.div_ceil(designs_per_chunk);
        ChunkPlan {
            design_count,
            fp_count,
            designs_per_chunk,
            chunk_count,
        }
    }

    /// Number of runs of the grid.
    pub fn run_count(&self) -> u64 {
        self.design_count * self.fp_count
    }

    /// The design ids of chunk `chunk`.
    pub fn designs(&self, chunk: u64) -> Range<u64> {
        let start = (chunk * self.designs_per_chunk).min(self.design_count);
        let end = (start + self.designs_per_chunk).min(self.design_count);
        start..end
    }

    /// Number of runs in the chunks of `shard` (computed, not counted).
    pub fn shard_runs(&self, shard: crate::shard::Shard) -> u64 {
        let n = shard.chunk_count_in(self.chunk_count);
        if n == 0 {
            return 0;
        }
        let last = self.chunk_count - 1;
        let short = if shard.owns(last) {
            self.designs_per_chunk - (self.designs(last).end - self.designs(last).start)
        } else {
            0
        };
        (n * self.designs_per_chunk - short).saturating_mul(self.fp_count)
    }

    /// Number of runs in chunk `chunk`.
    pub fn runs_in(&self, chunk: u64) -> u64 {
        let r = self.designs(chunk);
        (r.end - r.start) * self.fp_count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_every_design_once() {
        for (d, f, t) in [
            (10u64, 4u64, 8u64),
            (7, 3, 100),
            (5, 51, 10),
            (1, 1, 1),
            (0, 4, 8),
        ] {
            let p = ChunkPlan::new(d, f, t);
            let mut next = 0;
            for c in 0..p.chunk_count {
                let r = p.designs(c);
                assert_eq!(r.start, next);
                assert!(r.end > r.start);
                next = r.end;
            }
            assert_eq!(next, d);
            assert_eq!(
                (0..p.chunk_count).map(|c| p.runs_in(c)).sum::<u64>(),
                p.run_count()
            );
        }
        for (d, f, t) in [(10u64, 4u64, 8u64), (7, 3, 100), (11, 3, 8), (1, 1, 1)] {
            let p = ChunkPlan::new(d, f, t);
            for n in 1..5 {
                let total: u64 = (1..=n)
                    .map(|i| p.shard_runs(crate::shard::Shard::new(i, n).unwrap()))
                    .sum();
                assert_eq!(total, p.run_count());
                for i in 1..=n {
                    let s = crate::shard::Shard::new(i, n).unwrap();
                    assert_eq!(
                        p.shard_runs(s),
                        s.chunks(p.chunk_count).map(|c| p.runs_in(c)).sum::<u64>()
                    );
                }
            }
        }
        let p = ChunkPlan::new(10, 4, 8);
        assert_eq!((p.designs_per_chunk, p.chunk_count), (2, 5));
        let p = ChunkPlan::new(5, 51, 10);
        assert_eq!((p.designs_per_chunk, p.chunk_count), (1, 5));
    }
}
