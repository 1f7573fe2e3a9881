//! The on-disk contract of qzs: Parquet schema of chunks, runs and designs tables, metadata, and the reducer.
#![deny(missing_docs)]
