//! The front end never panics and every rejection carries a registered code: random bytes
//! and random mutations of the examples and cases (deleted, duplicated and swapped lines and
//! tokens, truncations), more than 100,000 inputs from a fixed seed; and the compiler, under
//! a watchdog, on generated specs with overflowing entries and over-long durations.

#[path = "support/watchdog.rs"]
mod watchdog;
use watchdog::within;

use std::path::Path;

/// xorshift64*: small, seeded, deterministic.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

fn corpus() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut stack = vec![
        Path::new("examples").to_path_buf(),
        Path::new("tests/cases").to_path_buf(),
    ];
    while let Some(d) = stack.pop() {
        let mut entries: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rt") {
                out.push(std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Splits into tokens: runs of word characters, single punctuation, whitespace runs.
fn tokens(src: &[u8]) -> Vec<&[u8]> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < src.len() {
        let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_' || b == b'.';
        let j = if word(src[i]) {
            let mut j = i;
            while j < src.len() && word(src[j]) {
                j += 1;
            }
            j
        } else if src[i].is_ascii_whitespace() {
            let mut j = i;
            while j < src.len() && src[j].is_ascii_whitespace() {
                j += 1;
            }
            j
        } else {
            i + 1
        };
        out.push(&src[i..j]);
        i = j;
    }
    out
}

fn mutate(rng: &mut Rng, src: &[u8], pool: &[&[u8]]) -> Vec<u8> {
    match rng.below(8) {
        // Line edits.
        0..=2 => {
            let mut lines: Vec<&[u8]> = src.split(|&b| b == b'\n').collect();
            let n = lines.len();
            let (a, b) = (rng.below(n), rng.below(n));
            match rng.below(3) {
                0 => {
                    lines.remove(a);
                }
                1 => lines.insert(a, lines[b]),
                _ => lines.swap(a, b),
            }
            lines.join(&b'\n')
        }
        // Token edits (also inserting a token from elsewhere in the corpus).
        3..=6 => {
            let mut t = tokens(src);
            let n = t.len();
            let (a, b) = (rng.below(n), rng.below(n));
            match rng.below(4) {
                0 => {
                    if n > 0 {
                        t.remove(a);
                    }
                }
                1 => {
                    if n > 0 {
                        t.insert(a, t[b]);
                    }
                }
                2 => {
                    if n > 0 {
                        t.swap(a, b);
                    }
                }
                _ => t.insert(a.min(n), pool[rng.below(pool.len())]),
            }
            t.concat()
        }
        // Truncation at any byte (may cut a UTF-8 sequence).
        _ => src[..rng.below(src.len() + 1)].to_vec(),
    }
}

fn random_bytes(rng: &mut Rng) -> Vec<u8> {
    let len = rng.below(200);
    let alphabet = b"model state input output der let const uncertain in [](){}=,+-*/^ 0.5e3 deg design track order 1 scenario \"x\" // \n";
    (0..len)
        .map(|_| {
            if rng.below(4) == 0 {
                rng.next() as u8
            } else {
                alphabet[rng.below(alphabet.len())]
            }
        })
        .collect()
}

/// Checks one input; returns whether it was rejected.
fn check_one(input: &[u8]) -> bool {
    let (source, result) = robc::check_bytes(input);
    if let Err(diags) = result {
        assert!(!diags.is_empty(), "rejected without a diagnostic");
        for d in &diags {
            assert!(
                robc::diag::codes::lookup(d.code).is_some(),
                "unregistered code {}",
                d.code
            );
            let span = d
                .primary_span()
                .unwrap_or_else(|| panic!("{} has no primary label", d.code));
            assert!(
                span.start <= span.end && span.end as usize <= source.len() + 1,
                "{} span {span:?} out of range",
                d.code
            );
        }
        return true;
    }
    false
}

#[test]
fn no_panic_and_coded_rejections_on_100k_inputs() {
    let corpus = corpus();
    assert!(corpus.len() > 10);
    let all_tokens: Vec<Vec<u8>> = corpus
        .iter()
        .flat_map(|c| tokens(c))
        .map(<[u8]>::to_vec)
        .collect();
    let pool: Vec<&[u8]> = all_tokens.iter().map(Vec::as_slice).collect();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut rejected = 0usize;
    let total = 100_000;
    for i in 0..total {
        let input = if i % 5 == 0 {
            random_bytes(&mut rng)
        } else {
            let base = &corpus[rng.below(corpus.len())];
            // Sometimes stack two mutations.
            let once = mutate(&mut rng, base, &pool);
            if rng.below(3) == 0 {
                mutate(&mut rng, &once, &pool)
            } else {
                once
            }
        };
        match std::panic::catch_unwind(|| check_one(&input)) {
            Ok(true) => rejected += 1,
            Ok(false) => {}
            Err(_) => panic!("input {i} failed:\n{}", String::from_utf8_lossy(&input)),
        }
    }
    // The mutations must actually exercise rejections and acceptances both.
    assert!(
        rejected > total / 2 && rejected < total,
        "rejected {rejected} of {total}"
    );
}

/// Issue 14 items 1, 2 and 3, as generators: specs that `check` accepts but whose entries
/// overflow f64 somewhere in Q (powers, exponentials, products of large entries, in A, in b,
/// or only in A**), scenarios whose duration needs more samples than the limit with the
/// default step, and grids whose runs together do. Every one finishes under a watchdog, and every rejection carries a
/// registered code: E0306 for a plant entry that is not finite at a point of Q, E0006 for
/// the samples.
#[test]
fn overflowing_entries_and_long_durations_are_coded_errors_not_hangs() {
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let overflowing = [
        ("-q^{k} * x1", "[1, 1e{e}]"),
        ("-exp({k} * q) * x1", "[1, {e}0]"),
        ("-q^{k} * exp(q) * x1", "[1, {e}00]"),
        ("-(q^{k} + 1) * x1 + q^{k} * x2", "[1, 1e{e}]"),
    ];
    for i in 0..24 {
        let (entry, interval) = overflowing[i % overflowing.len()];
        let k = 30 + rng.below(35);
        let e = 5 + rng.below(5);
        let entry = entry.replace("{k}", &k.to_string());
        let interval = interval.replace("{e}", &e.to_string());
        // The overflowing expression in the first state's equation, or in the input gain.
        let (d1, d2) = if rng.below(3) == 0 {
            (
                "x2".to_string(),
                format!("-x2 + ({}) * u", entry.replace("x1", "1")),
            )
        } else {
            (format!("{entry} + x2"), "-x2 + u".to_string())
        };
        let src = format!(
            "model m {{\n  uncertain q in {interval} nominal 2\n  state x1\n  state x2\n  \
             input u\n  output x1\n  der x1 = {d1}\n  der x2 = {d2}\n  \
             operating point {{ x1 = 0, x2 = 0, u = 0 }}\n}}\ndesign {{ track x1 order 1 }}\n"
        );
        let s = src.clone();
        let result = within(&src, 120, move || {
            robc::compile("overflow.rt", &s).map(|_| ())
        });
        let diags = match result {
            Ok(()) => continue, // no overflow at these values: a design is fine too
            Err(d) => d,
        };
        for d in &diags {
            assert!(
                robc::diag::codes::lookup(d.code).is_some(),
                "{}: {src}",
                d.code
            );
        }
        let huge = (k as f64)
            * (if interval.contains("1e") {
                e as f64
            } else {
                0.0
            })
            > 308.0;
        if huge {
            assert!(
                diags.iter().any(|d| d.code == "E0306"),
                "{src}\n{:?}",
                diags.iter().map(|d| d.code).collect::<Vec<_>>()
            );
        }
    }
    // Big grids: the runs of a scenario together are within the sample limit.
    for _ in 0..40 {
        let grid = 1 + rng.below(50);
        let params = 1 + rng.below(3);
        let secs = 1 + rng.below(200);
        let decls: String = (0..params)
            .map(|k| format!("  uncertain q{k} in [1, 2]\n"))
            .collect();
        let src = format!(
            "model m {{\n{decls}  state x\n  state v\n  input u\n  output x\n  \
             A = [[0, 1], [-q0, -1]]\n  b = [0, 1]\n}}\ndesign {{ track x order 1 }}\n\
             scenario s {{ duration {secs} s  reference x = step(1)  run grid {grid} }}\n"
        );
        let s = src.clone();
        let result = within(&src, 60, move || robc::check(&s).map(|_| ()));
        let runs = robc::numeric::math::powi(grid as f64, params as i32);
        let total = runs * (secs as f64 / 1e-3 + 1.0);
        match result {
            Ok(()) => assert!(runs == 1.0 || total <= 1e7, "{src}"),
            Err(d) => {
                assert!(total > 1e7, "{src}: {d:?}");
                assert_eq!(d[0].code, "E0006", "{src}");
            }
        }
    }
    for _ in 0..40 {
        let secs = robc::numeric::math::powf(10.0, 2.0 + 6.0 * (rng.below(1000) as f64 / 1000.0));
        let src = format!(
            "model m {{\n  uncertain q in [1, 2]\n  state x\n  state v\n  input u\n  output x\n  \
             A = [[0, 1], [-q, -1]]\n  b = [0, 1]\n}}\ndesign {{ track x order 1 }}\n\
             scenario s {{ duration {secs:.3} s  reference x = step(1) }}\n"
        );
        let s = src.clone();
        let result = within(&src, 60, move || robc::check(&s).map(|_| ()));
        let samples = secs / 1e-3;
        match result {
            Ok(()) => assert!(samples <= 1e7 * (1.0 + 1e-9), "{src}"),
            Err(d) => {
                assert!(samples > 1e7, "{src}: {d:?}");
                assert_eq!(d[0].code, "E0006", "{src}");
            }
        }
    }
}

/// One let of [`nested_lets_derive_in_time_and_linearise_right`]: `op(a_j, a_k) + x / 2`.
#[derive(Clone, Copy, Debug)]
struct Let {
    op: usize,
    j: usize,
    k: usize,
}

impl Let {
    fn source(&self, i: usize) -> String {
        let (j, k) = (self.j, self.k);
        let body = match self.op {
            0 => format!("sin(a{j}) * a{k}"),
            1 => format!("cos(a{j}) + a{k} * q"),
            2 => format!("(a{j} + q)^2 - q^2"),
            3 => format!("a{j} * a{k}"),
            4 => format!("a{j} / (1 + a{k}^2)"),
            _ => format!("exp(-a{j}^2) * a{k}"),
        };
        format!("  let a{i} = {body} + x / 2\n")
    }

    /// Value and d/dx of this let from those of the earlier ones (forward mode in f64).
    fn eval(&self, v: &[(f64, f64)], q: f64) -> (f64, f64) {
        use robc::numeric::math::{cos, exp, sin};
        let ((a, da), (b, db)) = (v[self.j], v[self.k]);
        let (value, d) = match self.op {
            0 => (sin(a) * b, cos(a) * da * b + sin(a) * db),
            1 => (cos(a) + b * q, -sin(a) * da + db * q),
            2 => ((a + q) * (a + q) - q * q, 2.0 * (a + q) * da),
            3 => (a * b, da * b + a * db),
            4 => {
                let den = 1.0 + b * b;
                (a / den, da / den - a * 2.0 * b * db / (den * den))
            }
            _ => {
                let g = exp(-a * a);
                (g * b, -2.0 * a * da * g * b + g * db)
            }
        };
        (value + 0.5 * x_at_op(), d + 0.5)
    }
}

/// The operating point's x in [`nested_lets_derive_in_time_and_linearise_right`].
fn x_at_op() -> f64 {
    0.1
}

/// Issue 18 item 5, as a generator: chains of 12 to 40 lets, each built from one or two of
/// the previous ones (sin, cos, products, squares, quotients, exponentials), so that the
/// expanded expressions grow exponentially with the chain. Each derivation ends under a
/// watchdog, every rejection carries a registered code, and the exact linearisation
/// d(der v)/dx = -q + 0.001 d a_N/dx at the operating point agrees, at three points of Q,
/// with the same chain differentiated in f64 by forward mode.
#[test]
fn nested_lets_derive_in_time_and_linearise_right() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for _ in 0..16 {
        let count = 12 + rng.below(29);
        let lets: Vec<Let> = (1..=count)
            .map(|i| Let {
                op: rng.below(6),
                j: i - 1,
                k: i - 1 - rng.below(i.min(3)),
            })
            .collect();
        let body: String = lets
            .iter()
            .enumerate()
            .map(|(i, l)| l.source(i + 1))
            .collect();
        let src = format!(
            "model m {{\n  uncertain q in [0.5, 1]\n  state x\n  state v\n  input u\n  \
             output x\n  let a0 = x\n{body}  der x = v\n  der v = -q * x - v + u + 0.001 * a{count}\n  \
             operating point {{ x = {}, v = 0, u = 0 }}\n}}\ndesign {{ track x order 1 }}\n",
            x_at_op()
        );
        let spec = robc::check(&src).unwrap_or_else(|d| panic!("{src}\n{d:?}"));
        let derived = within(&src, 60, move || robc::derive::derive(&spec));
        let d = match derived {
            Ok(d) => d,
            Err(diags) => {
                for e in &diags {
                    assert!(
                        robc::diag::codes::lookup(e.code).is_some(),
                        "{}: {src}",
                        e.code
                    );
                }
                continue;
            }
        };
        for q in [0.5, 0.75, 1.0] {
            let mut values = vec![(x_at_op(), 1.0)];
            for l in &lets {
                let next = l.eval(&values, q);
                values.push(next);
            }
            let want = -q + 0.001 * values[count].1;
            let entry = &d.numeric.a_row(1)[0];
            let got = d.ctx.eval_f64(entry, &|v| (v == d.params[0]).then_some(q));
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "q = {q}: exact {got}, forward mode {want}\n{src}"
            );
        }
    }
}

/// Where a plant zero at s = 0 (an uncontrollable integrator mode, so no fixed gain can
/// work) occurs only between the points of the sample grid, the failed design's note names
/// that q (issue 14 item 10): random irrational roots, simple or double, steep or flat,
/// polynomial in q (found exactly) or through sin(q) (found inside interval enclosures).
#[test]
fn critical_parameter_values_between_grid_points_are_named() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for i in 0..16 {
        let power = 1 + rng.below(3);
        let scale = 10u64.pow(rng.below(8) as u32);
        let transcendental = i % 4 == 3;
        // g(q) = 0 only at the root, inside [lo, hi] and off the grid's five points.
        let (g, lo, hi, on_root): (String, f64, f64, Box<dyn Fn(f64) -> f64>) = if transcendental {
            let s0 = (10 + rng.below(80)) as f64 / 100.0;
            (
                format!("sin(q) - {s0}"),
                0.0,
                1.5,
                Box::new(move |q| robc::numeric::math::sin(q) - s0),
            )
        } else {
            let k = loop {
                let k = 2 + rng.below(60);
                if (k as f64).sqrt().fract() != 0.0 {
                    break k;
                }
            };
            let root = (k as f64).sqrt();
            (
                format!("q^2 - {k}"),
                (root - 0.3).floor(),
                (root + 0.3).ceil(),
                Box::new(move |q| (q * q - k as f64) / (2.0 * root)),
            )
        };
        let src = format!(
            "model m {{\n  uncertain q in [{lo}, {hi}] nominal {hi}\n  state x1\n  state x2\n  \
             input u\n  output x1\n  A = [[0, 1], [-1, -1]]\n  b = [0, 1]\n  \
             c = [{scale} * ({g})^{power}, 1]\n}}\ndesign {{ track x1 order 1 }}\n"
        );
        let s = src.clone();
        let result = within(&src, 60, move || robc::compile("zero.rt", &s).map(|_| ()));
        let diags = result.expect_err(&src);
        let note = diags
            .iter()
            .flat_map(|d| &d.notes)
            .find(|n| n.starts_with("at q = "))
            .unwrap_or_else(|| panic!("no note names the critical q: {diags:?}\n{src}"));
        let q: f64 = note["at q = ".len()..]
            .split(',')
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{note}"));
        // Six significant digits: within 1e-5 of the root.
        assert!(
            on_root(q).abs() <= 1e-5,
            "q = {q} is not the root: {note}\n{src}"
        );
        assert!(note.contains("s = 0"), "{note}");
    }
}
