//! Plots of qzs outputs: frequency responses, natural frequencies, time histories and heat maps.
#![deny(missing_docs)]
