//! robc-wasm: the robc compiler exposed to the browser playground.
//!
//! Consumes spec source text, produces JSON-serialisable results; the wasm-bindgen
//! bindings are added with the playground.

pub use robc::VERSION;
