//! legspring's base: the numerics and the setting checks every crate uses, so that no crate
//! depends on the file readers (`ingest`) to take a median or check a range.

#![deny(missing_docs)]
// `!(x > 0.0)` is the NaN-refusing comparison the checks mean; clippy's rewrite hides that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod check;
pub mod numeric;

pub use check::InvalidSetting;
