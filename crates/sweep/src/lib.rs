//! The qzs sweep scheduler: chunks of designs, worker pool, checkpoints, resume, shards, locks and progress.
#![deny(missing_docs)]
