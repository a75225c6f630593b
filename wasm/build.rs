//! Embeds every `examples/*.rt` of the repository into the playground: lists the directory
//! at build time and writes `$OUT_DIR/examples.rs` with one `include_str!` per file, sorted by
//! file name, so a new example appears in the menu without touching this crate.

use std::fmt::Write as _;
use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let examples = manifest.join("..").join("examples");
    println!("cargo::rerun-if-changed={}", examples.display());

    let mut files: Vec<PathBuf> = match std::fs::read_dir(&examples) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "rt"))
            .collect(),
        // No examples directory: an empty menu, not a build failure.
        Err(_) => Vec::new(),
    };
    files.sort();

    let mut out =
        String::from("/// (name, file name, source) of every examples/*.rt, by file name.\n");
    out.push_str("pub static EXAMPLES: &[(&str, &str, &str)] = &[\n");
    for path in &files {
        println!("cargo::rerun-if-changed={}", path.display());
        let file = path
            .file_name()
            .and_then(|f| f.to_str())
            .expect("listed .rt files have UTF-8 names");
        let stem = path
            .file_stem()
            .and_then(|f| f.to_str())
            .expect("listed .rt files have UTF-8 names");
        let abs = path.canonicalize().expect("listed files exist");
        writeln!(
            out,
            "    ({stem:?}, {file:?}, include_str!({:?})),",
            abs.display().to_string()
        )
        .expect("writing to a String cannot fail");
    }
    out.push_str("];\n");
    let dest =
        PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo")).join("examples.rs");
    std::fs::write(dest, out).expect("OUT_DIR is writable");
}
