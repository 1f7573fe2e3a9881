//! The qzs design search: differential evolution then bounded Nelder-Mead, seeded, checkpointed every generation.
#![deny(missing_docs)]
