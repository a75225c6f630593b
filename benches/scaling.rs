//! How the default design grows (issue 12 item 2, docs/performance.md "Scaling"): the whole
//! `robc compile` work (`pipeline::run` with the default options, T and eps left to robc)
//! on a generated family of plants, against the number of states n (2 to 8) and of
//! uncertain parameters p (1 to 4), with the time of each stage.
//!
//! The family: a chain of n integrators whose last state is driven through a sine of the
//! output and a nonlinearity in the input gain,
//!     der x_i = x_(i+1)  (i < n),
//!     der x_n = -(C(n,0) q_1 sin(x_1) + sum_(i>0) C(n,i) q_(i mod p + 1)^(1 + i mod 2) x_(i+1))
//!               + (1 + 0.1 q_p^2) u,
//! every q_j in [0.8, 1.2]: at q = 1 the open loop is (s + 1)^n, and the parameters enter A
//! linearly and quadratically and b quadratically, so every added parameter is a real
//! dimension of Q.
//!
//! A bench binary rather than criterion: one cell takes up to seconds, and what matters is
//! the shape of the table. Run with `cargo bench --bench scaling` (optionally `-- N P` for
//! one cell); it prints the markdown rows of docs/performance.md, the median of three
//! runs per cell. Given `.rt` files instead (`cargo bench --bench scaling --
//! examples/*.rt`), it prints the same per-stage split for each of them.

use robc::pipeline::{self, Options, Stage};
use std::cell::RefCell;
use std::time::Instant;

/// The `.rt` source of the family member with `n` states and `p` parameters.
fn spec(n: usize, p: usize) -> String {
    let mut s = format!("// generated: chain of {n} integrators, {p} uncertain parameters\n");
    s += &format!("model chain{n}p{p} {{\n");
    for j in 1..=p {
        s += &format!("    uncertain q{j} in [0.8, 1.2] nominal 1\n");
    }
    for i in 1..=n {
        s += &format!("    state x{i}\n");
    }
    s += "    input u\n    output x1\n";
    for i in 1..n {
        s += &format!("    der x{i} = x{}\n", i + 1);
    }
    let mut binom = 1u64;
    let mut terms = Vec::new();
    for i in 0..n {
        let q = format!("q{}", i % p + 1);
        terms.push(if i == 0 {
            format!("{binom} * {q} * sin(x1)")
        } else {
            format!("{binom} * {q}^{} * x{}", 1 + i % 2, i + 1)
        });
        binom = binom * (n - i) as u64 / (i + 1) as u64;
    }
    s += &format!(
        "    der x{n} = -({}) + (1 + 0.1 * q{p}^2) * u\n",
        terms.join(" + ")
    );
    let point: Vec<String> = (1..=n)
        .map(|i| format!("x{i} = 0"))
        .chain(["u = 0".to_string()])
        .collect();
    s += &format!("    operating point {{ {} }}\n}}\n\n", point.join(", "));
    s += "design {\n    track x1 order 1\n}\n";
    s
}

/// One compile's total seconds, seconds per stage and whether it was certified.
type Run = (f64, Vec<(Stage, f64)>, bool);

/// One compile: total seconds, seconds per stage (in pipeline order), and whether it ended
/// with a certificate.
fn compile_once(src: &str) -> Run {
    let marks: RefCell<Vec<(Stage, Instant)>> = RefCell::new(Vec::new());
    let on_stage = |s: Stage| marks.borrow_mut().push((s, Instant::now()));
    let start = Instant::now();
    let outcome = pipeline::run(
        "family.rt",
        src,
        &Options {
            on_stage: Some(&on_stage),
            ..Options::default()
        },
    );
    let end = Instant::now();
    let marks = marks.into_inner();
    let stages = marks
        .iter()
        .enumerate()
        .map(|(k, &(s, t))| {
            let next = marks.get(k + 1).map_or(end, |m| m.1);
            (s, (next - t).as_secs_f64())
        })
        .collect();
    let certified = outcome.certificate.as_ref().is_some_and(|c| c.certified);
    (
        (end - start).as_secs_f64(),
        stages,
        certified && outcome.is_ok(),
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ms(s: f64) -> String {
    format!("{:.1}", s * 1e3)
}

/// The per-stage split of each named `.rt` file, the median of three compiles.
fn files(paths: &[String]) {
    println!(
        "| spec | total (ms) | {} |",
        Stage::ALL.map(Stage::name).join(" | ")
    );
    println!("|---|---|{}", "---|".repeat(Stage::ALL.len()));
    for path in paths {
        let src = match std::fs::read_to_string(path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{path}: {e}");
                std::process::exit(2);
            }
        };
        let runs: Vec<_> = (0..3).map(|_| compile_once(&src)).collect();
        let total = median(runs.iter().map(|r| r.0).collect());
        let stages: Vec<String> = Stage::ALL
            .iter()
            .map(|&want| ms(stage_median(&runs, want)))
            .collect();
        println!("| {path} | {} | {} |", ms(total), stages.join(" | "));
    }
}

/// The median time of one stage over `runs` (0 where it did not run).
fn stage_median(runs: &[Run], want: Stage) -> f64 {
    median(
        runs.iter()
            .map(|r| {
                r.1.iter()
                    .filter(|(s, _)| *s == want)
                    .fold(0.0, |sum, (_, t)| sum + t)
            })
            .collect(),
    )
}

fn main() {
    let paths: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a.ends_with(".rt"))
        .collect();
    if !paths.is_empty() {
        files(&paths);
        return;
    }
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let cells: Vec<(usize, usize)> = match args[..] {
        [n, p] => vec![(n, p)],
        _ => (2..=8).flat_map(|n| (1..=4).map(move |p| (n, p))).collect(),
    };
    println!("| n | p | total (ms) | derive | design | certificate | sampled | certified |");
    println!("|---|---|---|---|---|---|---|---|");
    for (n, p) in cells {
        let src = spec(n, p);
        let runs: Vec<_> = (0..3).map(|_| compile_once(&src)).collect();
        let total = median(runs.iter().map(|r| r.0).collect());
        let stage = |want: Stage| stage_median(&runs, want);
        println!(
            "| {n} | {p} | {} | {} | {} | {} | {} | {} |",
            ms(total),
            ms(stage(Stage::Derive)),
            ms(stage(Stage::Design)),
            ms(stage(Stage::Verify)),
            ms(stage(Stage::Sampled)),
            if runs.iter().all(|r| r.2) {
                "yes"
            } else {
                "no"
            }
        );
    }
}
