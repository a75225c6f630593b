//! The JSON document of `robc compile --emit json`, field for field, as reviewed snapshots
//! (issue 15 item 4: the view layer must keep it the same). One spec without a controller
//! rate or limits (the paper's F-16), one with a rate, a delay, a command range and
//! actuator limits (the example crate's), so that every section has content.

fn document(path: &str) -> String {
    let src = std::fs::read_to_string(path).unwrap();
    let c = robc::compile(path, &src).unwrap_or_else(|d| panic!("{path}: {d:?}"));
    serde_json::to_string_pretty(&robc::report::json(&c)).unwrap()
}

#[test]
fn the_papers_f16() {
    insta::assert_snapshot!(document("examples/f16.rt"));
}

#[test]
fn the_example_crates_f16_at_its_rate_with_limits() {
    insta::assert_snapshot!(document("examples/f16-controller/f16.rt"));
}
