//! The design under review: robc's snapshot of what it derived and designed for ../f16.rt
//! (build.rs writes it with `Config::design_snapshot`; the format is docs/snapshot.md).
//! A change to the spec that changes A**, T, an eps region, a gain or the certificate
//! fails this test with the difference; review it, then accept it with `cargo insta
//! review` (or `INSTA_UPDATE=always cargo test` and read the diff) and commit the snapshot.

#[test]
fn the_f16_design_is_the_reviewed_one() {
    let design = include_str!(concat!(env!("OUT_DIR"), "/robc/f16.design.txt"));
    insta::assert_snapshot!("f16_design", design);
}
