use super::*;
use proptest::prelude::*;

fn f16() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/f16.rt")).unwrap()
}

/// The offset of the `k`-th occurrence (0-based) of `word` as a whole word.
fn at(src: &str, word: &str, k: usize) -> usize {
    let mut found = 0;
    let b = src.as_bytes();
    let is_ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    for (i, _) in src.match_indices(word) {
        let before = i == 0 || !is_ident(b[i - 1]);
        let after = b.get(i + word.len()).is_none_or(|c| !is_ident(*c));
        if before && after {
            if found == k {
                return i;
            }
            found += 1;
        }
    }
    panic!("no occurrence {k} of `{word}`")
}

fn text(src: &str, span: Span) -> &str {
    &src[span.range()]
}

#[test]
fn names_resolve_to_their_declarations() {
    let src = f16();
    let a = Analysis::new(&src);
    assert!(a.diagnostics.is_empty());
    // `CLa` in `let L = ...` goes to `uncertain CLa`.
    let use_at = src.find("CLa * aw").unwrap();
    let def = a.definition(use_at).unwrap();
    assert_eq!(def.start as usize, at(&src, "CLa", 0));
    assert_eq!(text(&src, def), "CLa");
    // `alpha`: declared once, used in let aw, der alpha (twice cos(alpha)...), the output,
    // the operating point, the design and the scenario.
    let refs = a.references(at(&src, "alpha", 1), true);
    let n = src
        .match_indices("alpha")
        .filter(|(i, _)| {
            let b = src.as_bytes();
            let ok = |c: Option<&u8>| c.is_none_or(|c| !(c.is_ascii_alphanumeric() || *c == b'_'));
            ok(i.checked_sub(1).and_then(|j| b.get(j))) && ok(b.get(i + 5))
        })
        .filter(|(i, _)| {
            // not inside comments or strings
            let line_start = src[..*i].rfind('\n').map_or(0, |l| l + 1);
            let line = &src[line_start..*i];
            !line.contains("//") && line.matches('"').count().is_multiple_of(2)
        })
        .count();
    assert_eq!(refs.len(), n);
    assert!(refs.iter().all(|s| text(&src, *s) == "alpha"));
    // Without the declaration, one fewer.
    assert_eq!(a.references(at(&src, "alpha", 1), false).len(), n - 1);
    // A let used before its declaration: `Vt` in `qbar` goes to `let Vt`.
    let vt = src.find("Vt^2").unwrap();
    assert_eq!(
        a.definition(vt).map(|s| s.start as usize),
        Some(at(&src, "Vt", 0))
    );
    // Scenario names: the disturbance `wg` in `disturbance wg = ...` is the declared one.
    let wg = src.find("wg = one_minus").unwrap();
    assert_eq!(
        a.definition(wg).map(|s| s.start as usize),
        Some(at(&src, "wg", 0))
    );
}

#[test]
fn every_kind_of_name_has_a_definition_and_references() {
    let src = "model m \"t\" {\n const k = 2\n uncertain p in [1, 2]\n state x\n state v\n input u\n \
               disturbance w\n output y = x + k\n let z = p * x\n der x = v\n der v = -z + u + w\n \
               operating point { x = 0, v = 0 }\n}\ndesign { track y order 1 }\n\
               scenario s { duration 1 s reference y = step(1) disturbance w = step(1) run p at min }\n";
    let a = Analysis::new(src);
    assert!(a.diagnostics.is_empty(), "{:?}", a.diagnostics);
    for (name, uses) in [
        ("k", 1),
        ("p", 2),
        ("x", 4),
        ("v", 3),
        ("u", 1),
        ("w", 2),
        ("y", 2),
        ("z", 1),
    ] {
        let decl = at(src, name, 0);
        let def = a.definition(at(src, name, 1)).unwrap();
        assert_eq!(def.start as usize, decl, "{name}");
        assert_eq!(a.references(decl, false).len(), uses, "{name}");
    }
    // The model and the scenario are names too (declared, never used).
    assert_eq!(
        a.definition(at(src, "m", 0)).map(|s| s.start as usize),
        Some(at(src, "m", 0))
    );
    assert_eq!(a.references(at(src, "s", 0), true).len(), 1);
    // Built-in words: references of `step` are both calls.
    assert_eq!(a.references(src.find("step(").unwrap(), true).len(), 2);
    assert_eq!(a.definition(src.find("step(").unwrap()), None);
}

#[test]
fn hover_shows_declaration_unit_description_and_interval() {
    let src = f16();
    let a = Analysis::new(&src);
    let stages = Stages::default();
    let h = a.hover(src.find("CLa * aw").unwrap(), &stages).unwrap();
    assert!(h.markdown.contains("uncertain parameter"), "{}", h.markdown);
    assert!(
        h.markdown.contains("interval [1.5, 6] · nominal 3.5"),
        "{}",
        h.markdown
    );
    assert!(h.markdown.contains("lift-curve slope"), "{}", h.markdown);
    let h = a
        .hover(src.find("0.5 * rho").unwrap() + 6, &stages)
        .unwrap();
    assert!(
        h.markdown.contains("unit kg/m^3 · air density"),
        "{}",
        h.markdown
    );
    assert!(h.markdown.contains("value 0.65381"), "{}", h.markdown);
    let h = a.hover(at(&src, "de", 0), &stages).unwrap();
    assert!(h.markdown.contains("x_3 of 3"), "{}", h.markdown);
    // When the spec does not check, the interval is shown as written.
    let broken = src.replace("der q     = M / Iyy", "der q = M / Iyyy");
    let b = Analysis::new(&broken);
    assert!(!b.diagnostics.is_empty());
    let h = b.hover(broken.find("CLa * aw").unwrap(), &stages).unwrap();
    assert!(
        h.markdown
            .contains("interval [1.5, 6.0] · nominal 3.5 (as written"),
        "{}",
        h.markdown
    );
    // Built-ins.
    let h = a.hover(src.find("sqrt(").unwrap(), &stages).unwrap();
    assert!(h.markdown.contains("square root"), "{}", h.markdown);
    let h = a.hover(src.find("length = 2").unwrap(), &stages).unwrap();
    assert!(h.markdown.contains("argument `length`"), "{}", h.markdown);
    let h = a.hover(src.find("nominal, max").unwrap(), &stages).unwrap();
    assert!(h.markdown.contains("nominal value"), "{}", h.markdown);
    let h = a.hover(src.find("uncertain").unwrap(), &stages).unwrap();
    assert!(h.markdown.contains("box Q"), "{}", h.markdown);
}

#[test]
fn hover_on_der_shows_the_derived_row() {
    let src = f16();
    let a = Analysis::new(&src);
    let spec = a.spec.clone().unwrap();
    let d = crate::derive::derive(&spec).unwrap();
    let rows = derived_rows(&d, &spec);
    assert_eq!(rows.len(), 3);
    // der de = -20 de + 20 ue (method.md section 7: the actuator row of A and b).
    assert!(
        rows[2].contains("de' = (-20) de\n     + (20) ue"),
        "{}",
        rows[2]
    );
    // der alpha: A[1, 1] = -rho S U / (2 m) CLa = -0.27197033 CLa (model (19) of the
    // paper), at the nominal CLa = 3.5 that is -0.95189616.
    assert!(
        rows[0].contains("(-0.27197*CLa) alpha   [nominal -0.951896]"),
        "{}",
        rows[0]
    );
    let stages = Stages {
        derived: Stage::Ready(rows.clone()),
        design: Stage::Running,
    };
    let der = src.find("der de").unwrap();
    let h = a.hover(der, &stages).unwrap();
    assert!(h.markdown.contains(&rows[2]), "{}", h.markdown);
    assert_eq!(text(&src, h.span), "der de");
    let h = a.hover(der + 4, &stages).unwrap();
    assert!(h.markdown.contains("**state** `de`"), "{}", h.markdown);
    let running = Stages {
        derived: Stage::Running,
        design: Stage::Running,
    };
    assert!(
        a.hover(der, &running)
            .unwrap()
            .markdown
            .contains("deriving")
    );
}

#[test]
fn hover_on_the_design_block_shows_the_design() {
    let src = f16();
    let a = Analysis::new(&src);
    let c = crate::compile("f16.rt", &src).unwrap();
    let design = design_text(&c);
    assert!(
        design.contains("gains f = [4450, 2250, 0, -300]"),
        "{design}"
    );
    assert!(
        design.contains("eps_2 in (0, 0.12464) U (1.15601, 1.9); chosen 0.12"),
        "{design}"
    );
    assert!(design.contains("certified for every q in Q"), "{design}");
    let stages = Stages {
        derived: Stage::Running,
        design: Stage::Ready(design.clone()),
    };
    let on = src.find("epsilon = [").unwrap();
    let h = a.hover(on, &stages).unwrap();
    assert!(h.markdown.contains(&design), "{}", h.markdown);
    assert_eq!(text(&src, h.span), "design");
    let waiting = Stages::default();
    assert!(
        a.hover(on, &waiting)
            .unwrap()
            .markdown
            .contains("no design yet")
    );
}

#[test]
fn completion_offers_names_keywords_functions_and_signals() {
    let src = f16();
    let a = Analysis::new(&src);
    let labels =
        |off: usize| -> Vec<String> { a.completions(off).into_iter().map(|c| c.label).collect() };
    let in_model = labels(src.find("let aw").unwrap());
    for w in [
        "CLa",
        "rho",
        "alpha",
        "Vt",
        "sin",
        "atan2",
        "const",
        "der",
        "operating point",
    ] {
        assert!(
            in_model.iter().any(|l| l == w),
            "{w} missing in {in_model:?}"
        );
    }
    assert!(!in_model.iter().any(|l| l == "one_minus_cosine"));
    let in_scenario = labels(src.find("fault ue").unwrap());
    for w in [
        "step",
        "one_minus_cosine",
        "dryden",
        "min",
        "stiff",
        "limit",
        "CLa",
    ] {
        assert!(
            in_scenario.iter().any(|l| l == w),
            "{w} missing in {in_scenario:?}"
        );
    }
    let top = labels(0);
    assert_eq!(top, ["model", "design", "scenario"]);
}

#[test]
fn document_symbols_outline_the_file() {
    let src = f16();
    let a = Analysis::new(&src);
    let s = a.document_symbols();
    let names: Vec<&str> = s.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["f16", "design", "paper"]);
    let kids: Vec<&str> = s[0].children.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(kids[..3], ["rho", "S", "cbar"]);
    assert!(kids.contains(&"CLa") && kids.contains(&"M"));
    assert_eq!(text(&src, s[0].name_span), "f16");
}

#[test]
fn semantic_tokens_classify_every_word() {
    let src = f16();
    let a = Analysis::new(&src);
    let toks = a.semantic_tokens();
    let class_of = |off: usize| toks.iter().find(|t| t.span.start as usize == off).unwrap();
    let t = class_of(at(&src, "CLa", 0));
    assert_eq!((t.class, t.declaration), (TokenClass::Parameter, true));
    let t = class_of(src.find("rho * Vt").unwrap());
    assert_eq!(
        (t.class, t.readonly, t.declaration),
        (TokenClass::Variable, true, false)
    );
    assert_eq!(class_of(0).class, TokenClass::Comment);
    assert_eq!(
        class_of(src.find("\nmodel").unwrap() + 1).class,
        TokenClass::Keyword
    );
    assert_eq!(
        class_of(src.find("[kg/m^3]").unwrap()).class,
        TokenClass::Unit
    );
    assert_eq!(
        class_of(src.find("\"air density\"").unwrap()).class,
        TokenClass::String
    );
    assert_eq!(
        class_of(src.find("0.65381").unwrap()).class,
        TokenClass::Number
    );
    let t = class_of(src.find("sqrt").unwrap());
    assert_eq!((t.class, t.builtin), (TokenClass::Function, true));
    assert_eq!(class_of(src.find("deg/s").unwrap()).class, TokenClass::Unit);
    assert_eq!(
        class_of(src.find("T = [[").unwrap()).class,
        TokenClass::Property
    );
    // In order, without overlaps, each on one line.
    for w in toks.windows(2) {
        assert!(w[0].span.end <= w[1].span.start);
    }
    assert!(toks.iter().all(|t| !src[t.span.range()].contains('\n')));
}

#[test]
fn the_tables_agree_with_the_checker() {
    // Every signal with its named arguments is accepted where the table says it may go.
    let model = "model m { state x input u disturbance w output x der x = u + w operating point { x = 0 } }\ndesign { track x order 1 }\n";
    for s in SIGNALS {
        let args: Vec<String> = match s.name {
            "poly" => vec!["1".into(), "2".into()],
            "table" => vec!["(0, 1)".into(), "(1, 2)".into()],
            _ => s.args.iter().map(|(n, _)| format!("{n} = 1")).collect(),
        };
        let call = format!("{}({})", s.name, args.join(", "));
        let reference = !matches!(s.usable, builtins::SignalUse::Disturbance);
        let disturbance = !matches!(s.usable, builtins::SignalUse::Reference);
        for (place, ok) in [("reference x", reference), ("disturbance w", disturbance)] {
            let other = if place.starts_with("reference") {
                "disturbance w = step(1)"
            } else {
                "reference x = step(1)"
            };
            let src = format!("{model}scenario s {{ duration 2 s {place} = {call} {other} }}");
            let r = crate::check(&src);
            assert_eq!(r.is_ok(), ok, "{src}: {:?}", r.err());
        }
    }
    // Every keyword of the grammar is explained, and every explained keyword is one.
    let pest = include_str!("../../grammar/robc.pest");
    let mut grammar_words: Vec<&str> = Vec::new();
    for line in pest.lines().filter(|l| l.starts_with("kw_")) {
        grammar_words.extend(line.split('"').skip(1).step_by(2));
    }
    for w in &grammar_words {
        assert!(
            builtins::keyword_doc(w, Block::File).is_some(),
            "keyword `{w}` has no description"
        );
    }
    for k in builtins::KEYWORDS {
        for w in k.word.split(' ') {
            assert!(
                grammar_words.contains(&w),
                "`{w}` is not a keyword of the grammar"
            );
        }
    }
    for (w, _) in builtins::OTHER_KEYWORDS {
        assert!(
            grammar_words.contains(w) || *w == "deg",
            "`{w}` is not a keyword"
        );
    }
    let both: Vec<&str> = builtins::RUN_VALUES
        .iter()
        .chain(builtins::INTEGRATORS)
        .copied()
        .collect();
    assert_eq!(both, builtins::VALUE_WORDS);
    // The run values and integrators are the ones the checker knows.
    for (word, ok) in [
        ("min", true),
        ("nominal", true),
        ("max", true),
        ("mid", false),
    ] {
        let src = format!(
            "model m {{ uncertain p in [1, 2] state x input u output x der x = p * u operating point {{ x = 0 }} }}\n\
             design {{ track x order 1 }}\nscenario s {{ duration 1 s reference x = step(1) run p at {word} }}"
        );
        assert_eq!(crate::check(&src).is_ok(), ok, "{word}");
        assert_eq!(builtins::RUN_VALUES.contains(&word), ok);
    }
    for i in builtins::INTEGRATORS {
        let src = format!(
            "model m {{ state x input u output x der x = u operating point {{ x = 0 }} }}\n\
             design {{ track x order 1 }}\nscenario s {{ duration 1 s reference x = step(1) integrator {i} }}"
        );
        assert!(crate::check(&src).is_ok(), "{i}");
    }
}

#[test]
fn exact_values_read_as_people_write_them() {
    let r = |n: i64, d: i64| crate::cas::Rational::new(n, d);
    assert_eq!(show_exact(&r(65381, 100000)), "0.65381");
    assert_eq!(show_exact(&r(-2382, 1000)), "-2.382");
    assert_eq!(show_exact(&r(7, 2)), "3.5");
    assert_eq!(show_exact(&r(6, 1)), "6");
    assert_eq!(show_exact(&r(1, 3)), "1/3 (about 0.33333333)");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Half-typed text never makes the analysis fail: every prefix of the F-16 spec, with
    /// every query at a few offsets.
    #[test]
    fn any_prefix_can_be_analysed(cut in 0usize..3000, offs in proptest::collection::vec(0usize..3000, 4)) {
        let src = f16();
        let mut cut = cut.min(src.len());
        while !src.is_char_boundary(cut) {
            cut -= 1;
        }
        let text = &src[..cut];
        let a = Analysis::new(text);
        let stages = Stages::default();
        for o in offs {
            let o = o.min(text.len());
            let _ = a.hover(o, &stages);
            let _ = a.completions(o);
            let _ = a.definition(o);
            let _ = a.references(o, true);
            let p = a.position(o);
            prop_assert!(a.offset(p) <= text.len());
        }
        let _ = a.document_symbols();
        let toks = a.semantic_tokens();
        for w in toks.windows(2) {
            prop_assert!(w[0].span.end <= w[1].span.start);
        }
    }
}
