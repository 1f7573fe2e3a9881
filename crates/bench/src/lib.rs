//! # qzs-bench
//!
//! The criterion benchmarks of qzs live in `benches/` of this crate, so that criterion
//! and its dependencies stay out of the test build (`cargo test --workspace --exclude
//! qzs-bench` never compiles them). Run them with `cargo bench -p qzs-bench`; the
//! figures and the machines they came from are in docs/benchmarks.md.
#![forbid(unsafe_code)]
#![deny(missing_docs)]
