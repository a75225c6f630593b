use super::*;
use proptest::prelude::*;

fn fmt(src: &str) -> String {
    format(src).unwrap_or_else(|d| panic!("{d:?}\n{src}"))
}

/// The checked model of a source, positions aside, or the codes of its errors.
fn checked_shape(src: &str) -> String {
    match crate::check(src) {
        Ok(spec) => erase_spans(&format!("{spec:?}")),
        Err(d) => format!("{:?}", d.iter().map(|d| d.code).collect::<Vec<_>>()),
    }
}

fn examples() -> Vec<(String, String)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");
    let mut out: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "rt"))
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    assert!(out.len() >= 5);
    out
}

/// Every `.rt` under tests/cases that parses (error cases included: formatting needs only
/// the syntax).
fn cases() -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut dirs = vec![std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/cases"
    ))];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|e| e == "rt")
                && let Ok(src) = std::fs::read_to_string(&p)
                && syntax::parse(&src).is_ok()
            {
                out.push((p.display().to_string(), src));
            }
        }
    }
    out.sort();
    out
}

/// Found by `comments_anywhere_are_kept` in CI: a comment after the comma that follows a
/// binding with its own trailing comment was E0602; it now goes on its own line.
#[test]
fn a_comment_after_a_commented_binding_goes_on_its_own_line() {
    let src =
        "model m {\n  state x\n  input u\n  operating point { x = 0 // a\n, // b\n u = 0 }\n}\n";
    let once = fmt(src);
    assert_eq!(
        once,
        "model m {\n    state x\n    input u\n    operating point {\n        x = 0,  // a\n        \
         // b\n        u = 0,\n    }\n}\n"
    );
    assert_eq!(fmt(&once), once);
    assert_eq!(checked_shape(src), checked_shape(&once));
}

#[test]
fn every_example_is_formatted() {
    // CI's check: the examples are in the canonical layout.
    for (path, src) in examples() {
        let out = fmt(&src);
        if out != src {
            let diff = similar_lines(&src, &out);
            panic!("{path} is not formatted (run `robc fmt {path}`):\n{diff}");
        }
    }
}

/// A plain line diff for the failure message.
fn similar_lines(a: &str, b: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    let mut s = String::new();
    for k in 0..a.len().max(b.len()) {
        let (x, y) = (a.get(k), b.get(k));
        if x != y {
            s.push_str(&format!(
                "line {}:\n- {}\n+ {}\n",
                k + 1,
                x.unwrap_or(&""),
                y.unwrap_or(&"")
            ));
        }
    }
    s
}

#[test]
fn formatting_is_idempotent_and_keeps_the_meaning() {
    for (path, src) in examples().into_iter().chain(cases()) {
        let once = fmt(&src);
        assert_eq!(fmt(&once), once, "{path}: fmt(fmt(x)) != fmt(x)");
        let (a, b) = (syntax::parse(&src).unwrap(), syntax::parse(&once).unwrap());
        assert_eq!(shape(&a), shape(&b), "{path}: the syntax tree changed");
        assert_eq!(
            checked_shape(&src),
            checked_shape(&once),
            "{path}: the checked model changed"
        );
        // Every comment is still there, once.
        let comments = |s: &str| {
            let f = syntax::parse(s).unwrap();
            let fm = Formatter::new(s, &f);
            (0..fm.toks.len())
                .filter(|&i| fm.toks[i].is_comment())
                .map(|i| fm.text(i).to_string())
                .collect::<Vec<_>>()
        };
        assert_eq!(comments(&src), comments(&once), "{path}: comments changed");
    }
}

#[test]
fn statements_go_one_per_line_and_align_in_columns() {
    let src = "model m {\n  const a = 1 [m]  \"first\"   const bee = 22   const c = 3 \"third\"\n\
               state x [rad] \"angle\"  state yy\n input u\n output x\n\
               der x = yy   der yy = -x+u*2^-1\n operating point {x=0,yy=0,}\n}\n\
               design{track x order 1}\n";
    let want = "\
model m {
    const a   = 1  [m]  \"first\"
    const bee = 22
    const c   = 3       \"third\"
    state x  [rad]  \"angle\"
    state yy
    input u
    output x
    der x  = yy
    der yy = -x + u * 2^-1
    operating point { x = 0, yy = 0 }
}

design {
    track x order 1
}
";
    assert_eq!(fmt(src), want);
}

#[test]
fn comments_stay_where_they_were() {
    let src = "// header\n\n// about m\nmodel m { // on the brace\n    state x // the state\n\n\n    // own line\n    input u\n    output x\n    der x = -x // fast\n        + u // input\n    operating point {\n        x = 0, // at rest\n        // the input\n        u = 0\n    }\n    // at the end\n}\ndesign { track x order 1 } // after\n";
    let want = "// header

// about m
model m {  // on the brace
    state x  // the state

    // own line
    input u
    output x
    der x = -x  // fast
        + u  // input
    operating point {
        x = 0,  // at rest
        // the input
        u = 0,
    }
    // at the end
}

design {
    track x order 1
}  // after
";
    assert_eq!(fmt(src), want);
}

#[test]
fn a_comment_before_a_short_operating_points_brace_keeps_its_line() {
    // The bindings would fit on the header's line, but the header ends in a comment.
    let src = "model m { state x input u output x der x = u\n operating point // here\n { x = 0, u = 0 } }\n";
    let want = "model m {
    state x
    input u
    output x
    der x = u
    operating point  // here
    {
        x = 0,
        u = 0,
    }
}
";
    assert_eq!(fmt(src), want);
    assert_eq!(fmt(want), want);
}

#[test]
fn matrices_put_rows_on_lines_of_their_own() {
    let src = "model m { state x state y input u output x\n\
               A = [[1,0],[0,  -1]]  b=[0,1,]  c = [1, 0]\n\
               }\ndesign{track x order 1\nT=[[1,0,0,0],\n // second row\n [0,1,0,0], // third\n[0,0,1,0],[0,0,0,1]]}";
    let want = "model m {
    state x
    state y
    input u
    output x
    A = [[1, 0],
         [0, -1]]
    b = [0, 1]
    c = [1, 0]
}

design {
    track x order 1
    T = [[1, 0, 0, 0],
         // second row
         [0, 1, 0, 0],  // third
         [0, 0, 1, 0],
         [0, 0, 0, 1]]
}
";
    assert_eq!(fmt(src), want);
}

#[test]
fn scenarios_keep_units_signs_and_calls_together() {
    let src = "model m { state x input u output x der x = u operating point { x = 0 } }\n\
               design { track x order 1 epsilon = optimize }\n\
               scenario s \"title\" { duration 10s step 1 ms reference x = step( 0.05 , start = 1 )\n\
               limit x in [ - 25 deg , 25deg ] rate 60 deg/s run x at min , nominal\n\
               disturbance w = table((0,1),(2, -3)) }";
    let out = fmt(src);
    assert!(
        out.contains(
            "scenario s \"title\" {\n    duration 10 s\n    step 1 ms\n    reference x = step(0.05, start = 1)\n    limit x in [-25 deg, 25 deg] rate 60 deg/s\n    run x at min, nominal\n    disturbance w = table((0, 1), (2, -3))\n}\n"
        ),
        "{out}"
    );
    assert!(out.contains("epsilon = optimize"), "{out}");
}

#[test]
fn long_operating_points_put_bindings_one_per_line() {
    let names: Vec<String> = (0..12).map(|i| format!("state_number_{i}")).collect();
    let mut src = String::from("model m {\n");
    for n in &names {
        src.push_str(&format!("state {n}\n"));
    }
    src.push_str("input u\noutput state_number_0\noperating point { ");
    src.push_str(
        &names
            .iter()
            .map(|n| format!("{n} = 0"))
            .collect::<Vec<_>>()
            .join(", "),
    );
    src.push_str(" }\n}\n");
    let out = fmt(&src);
    assert!(
        out.contains("    operating point {\n        state_number_0 = 0,\n"),
        "{out}"
    );
    assert!(
        out.contains("        state_number_11 = 0,\n    }\n"),
        "{out}"
    );
    assert!(out.lines().all(|l| l.len() <= MAX_WIDTH), "{out}");
}

#[test]
fn syntax_errors_are_returned_not_formatted() {
    let d = format("model m { state }").unwrap_err();
    assert_eq!(d.code, "E0001");
    assert_eq!(format("").unwrap(), "");
    assert_eq!(format("// only a comment").unwrap(), "// only a comment\n");
}

#[test]
fn a_layout_robc_could_not_read_back_is_refused() {
    // Just under the 1 MiB limit, written densely: the canonical layout (indentation, a
    // line per statement) would make it too large to parse, so its tree would change.
    let stmt = "const k=1 ";
    let n = (crate::syntax::input_limits::MAX_FILE_BYTES - 20) / stmt.len();
    let src = format!("model m {{ {} }}", stmt.repeat(n));
    assert!(syntax::parse(&src).is_ok());
    let d = format(&src).unwrap_err();
    assert_eq!(d.code, "E0602");
    assert!(crate::diag::codes::lookup("E0602").is_some());
}

#[test]
fn erase_spans_removes_positions_only() {
    assert_eq!(
        erase_spans("Ident { name: \"x\", span: Span { start: 1, end: 2 } }"),
        "Ident { name: \"x\", span: Span }"
    );
}

/// The gaps between the tokens of `src`: (start, end) byte ranges of whitespace, and
/// whether a comment follows.
fn gaps(src: &str) -> Vec<(usize, usize, bool)> {
    let file = syntax::parse(src).unwrap();
    let f = Formatter::new(src, &file);
    f.toks
        .windows(2)
        .map(|w| (w[0].end as usize, w[1].start as usize, w[1].is_comment()))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The layout does not depend on how the input was spaced: any respacing that keeps
    /// the line structure around comments and blank lines formats to the same text.
    #[test]
    fn respacing_does_not_change_the_output(
        example in 0usize..6,
        seed in proptest::collection::vec(0u8..6, 400),
    ) {
        let all = examples();
        let (_, src) = &all[example % all.len()];
        let mut out = String::new();
        let mut last = 0;
        for (k, (a, b, before_comment)) in gaps(src).into_iter().enumerate() {
            out.push_str(&src[last..a]);
            let gap = &src[a..b];
            let newlines = gap.matches('\n').count();
            let pick = seed[k % seed.len()];
            let new = if newlines >= 2 {
                ["\n\n", "\n  \n\t", "\n\n\n\n"][pick as usize % 3].to_string()
            } else if newlines == 1 {
                ["\n", "  \n\t  ", "\n    "][pick as usize % 3].to_string()
            } else if before_comment {
                [" ", "\t", "      "][pick as usize % 3].to_string()
            } else if a == b {
                // Tokens written together (`f(x)`) may stay together or be spaced.
                ["", " "][pick as usize % 2].to_string()
            } else {
                [" ", "\t", "\n", "   ", " \n ", "  "][pick as usize].to_string()
            };
            out.push_str(&new);
            last = b;
        }
        out.push_str(&src[last..]);
        prop_assert_eq!(fmt(&out), fmt(src));
    }

    /// Comments written anywhere survive, once each, and the result is stable and means
    /// the same.
    #[test]
    fn comments_anywhere_are_kept(
        example in 0usize..6,
        at in proptest::collection::vec((0usize..2000, any::<bool>()), 1..12),
    ) {
        let all = examples();
        let (_, src) = &all[example % all.len()];
        let g = gaps(src);
        let mut points: Vec<(usize, bool)> =
            at.iter().map(|(k, own)| (g[k % g.len()].0, *own)).collect();
        points.sort();
        points.dedup_by_key(|p| p.0);
        let mut out = String::new();
        let mut last = 0;
        for (n, (p, own)) in points.iter().enumerate() {
            out.push_str(&src[last..*p]);
            out.push_str(&if *own { format!("\n// note {n}\n") } else { format!(" // note {n}\n") });
            last = *p;
        }
        out.push_str(&src[last..]);
        let once = fmt(&out);
        prop_assert_eq!(fmt(&once), once.clone());
        for n in 0..points.len() {
            prop_assert_eq!(once.matches(&format!("// note {n}\n")).count(), 1, "{}", once);
        }
        prop_assert_eq!(checked_shape(&out), checked_shape(&once));
    }
}
