//! Issue 12 item 1: one pipeline, one design everywhere. For every example, the gains of
//! `robc::compile`, of the build.rs API (`robc::build::design_summary`) and of
//! `robc compile --emit json` are the same bits (the playground's are compared in
//! wasm/tests/results.rs).

use std::path::PathBuf;
use std::process::Command;

fn examples() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("examples")
        .expect("examples/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "rt"))
        .collect();
    v.sort();
    assert!(v.len() >= 8, "{v:?}");
    v
}

fn bits(g: &[f64]) -> Vec<u64> {
    g.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn cli_json_build_api_and_library_give_the_same_gains() {
    for path in examples() {
        let name = path.to_string_lossy().into_owned();
        let src = std::fs::read_to_string(&path).unwrap();
        let lib = robc::compile(&name, &src).unwrap_or_else(|d| panic!("{name}: {d:?}"));
        let spec = robc::check(&src).expect("checks");
        let build = robc::build::design_summary(&spec).expect("designs");
        assert_eq!(
            bits(&build.gains),
            bits(&lib.design.gains),
            "{name}: build.rs API"
        );
        let out = Command::new(env!("CARGO_BIN_EXE_robc"))
            .args(["compile", "--emit", "json", &name])
            .output()
            .expect("runs robc");
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
        let cli: Vec<f64> = json["gains"]
            .as_array()
            .unwrap_or_else(|| panic!("{name}: no gains in {json}"))
            .iter()
            .map(|g| g.as_f64().expect("number"))
            .collect();
        assert_eq!(bits(&cli), bits(&lib.design.gains), "{name}: CLI JSON");
    }
}
