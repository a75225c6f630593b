//! Compiles f16.rt (the F-16 of ../f16.rt with a design certified at the 50 Hz rate the
//! controller runs at) with robc's build API into `$OUT_DIR/robc/f16.rs` (rewritten only when
//! it changes; cargo reruns this script when the spec changes), and writes the design
//! snapshot `$OUT_DIR/robc/f16.design.txt` that tests/design.rs keeps under review.

fn main() -> Result<(), robc::Error> {
    robc::Config::new()
        .design_snapshot(true)
        .compile(&["f16.rt"])
}
