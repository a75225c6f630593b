//! robc's own computer algebra: consumes exact numbers and expressions (no spans), produces
//! exact rationals, sparse polynomials over interned symbols and atoms, matrices over them,
//! and interval enclosures (method.md sections 2-4).
//!
//! - [`Rational`]: exact, small-integer fast path;
//! - [`Poly`] over [`Var`]s interned in a [`Context`] (symbols and atoms such as sin(q),
//!   sqrt(..), 1/(1+q)); the context does division, roots, functions, differentiation,
//!   substitution, evaluation and printing;
//! - [`matrix`]: characteristic polynomial (Berkowitz), determinant, adj(sI - M) b;
//! - [`roots`]: exact isolation of the real roots of a univariate polynomial;
//! - [`interval`]: outward-rounded interval arithmetic;
//! - [`from_ir`]: `ir::Expr` to `Poly`.
#![warn(missing_docs)]

pub mod compiled;
pub mod context;
pub mod from_ir;
pub(crate) mod gcd;
pub mod interval;
pub mod matrix;
pub(crate) mod packed;
pub mod poly;
pub mod rational;
pub(crate) mod reduce;
pub mod roots;

pub use compiled::{Compiled, UnboundSymbol};
pub use context::{Atom, CasError, Context, Style, VarKind};
pub use interval::{DomainError, Interval, IntervalBox};
pub use matrix::{
    Budget, Charpoly, Matrix, Measure, Ring, TooLarge, adj_b_with_charpoly,
    adj_b_with_charpoly_within, charpoly, charpoly_and_adj_b, charpoly_and_adj_b_of_block_within,
    charpoly_within, det, det_within, unlimited,
};
pub use poly::{Mono, Poly, Var};
pub use rational::Rational;
