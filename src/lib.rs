//! robc compiles uncertain-system specs (`.rt` files) into certified robust tracking
//! controllers, following Skarpetis, Koumboulis and Roussos (see `docs/method.md`).
//!
//! The pipeline runs one way, one module per stage:
//!
//! 1. `syntax`: source -> AST with byte spans (pest grammar in `grammar/robc.pest`);
//! 2. `sema`: AST -> [`ir::Spec`], the checked model;
//! 3. `cas`: robc's own computer algebra (exact rationals, polynomials, matrices, intervals);
//! 4. `derive`: checked model -> A**, the closed-loop coefficient matrix;
//! 5. `synth`: A** -> T, eps regions and gains;
//! 6. `verify`: gains -> certificate, independent of the synthesis;
//! 7. `sim`, `codegen`, `report`: simulation traces, Rust code, reports and plots.
//!
//! Errors at every stage are [`diag::Diagnostic`] values.

pub mod cas;
pub mod diag;
pub mod ir;
pub mod synth;
pub mod verify;

/// The version written into reports and generated files.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
