//! robc's own computer algebra: consumes exact numbers and expressions (no spans), produces
//! exact rationals, sparse polynomials over interned symbols and atoms, matrices over them,
//! and interval enclosures (method.md sections 2-4).

pub mod interval;

pub use interval::{DomainError, Interval, IntervalBox};
