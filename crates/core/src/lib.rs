//! legspring's base: the numerics, the setting checks, the bounded, atomic file I/O and the
//! trial identity every crate uses, so that no crate depends on the file readers (`ingest`) to take a median, check
//! a range or write a file.

#![deny(missing_docs)]
// `!(x > 0.0)` is the NaN-refusing comparison the checks mean; clippy's rewrite hides that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod check;
pub mod fsio;
pub mod identity;
pub mod numeric;

pub use check::{InvalidSetting, Valid, Validate};
