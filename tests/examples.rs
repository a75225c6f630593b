//! Every file in examples/ checks with no diagnostics, and the F-16 checked model has the
//! shape the paper describes (method.md sections 7 and 9).

use robc::cas::Rational;
use robc::ir;

fn check(path: &std::path::Path) -> ir::Spec {
    let src = std::fs::read_to_string(path).unwrap();
    match robc::check(&src) {
        Ok(spec) => spec,
        Err(diags) => panic!(
            "{} has diagnostics:\n{}",
            path.display(),
            robc::diag::render::plain(&path.display().to_string(), &src, &diags)
        ),
    }
}

#[test]
fn every_example_checks_clean() {
    let mut n = 0;
    let mut paths: Vec<_> = std::fs::read_dir("examples")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "rt"))
        .collect();
    paths.sort();
    for p in paths {
        check(&p);
        n += 1;
    }
    assert!(n >= 5, "expected at least five examples, found {n}");
}

fn rat(n: i64, d: i64) -> Rational {
    Rational::new(n, d)
}

#[test]
fn f16_checked_model() {
    let spec = check(std::path::Path::new("examples/f16.rt"));
    let m = &spec.model;
    assert_eq!(m.name, "f16");
    let names: Vec<&str> = m.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["alpha", "q", "de"]);
    assert_eq!(m.input.name, "ue");
    assert_eq!(m.disturbances.len(), 2);
    assert_eq!(m.output.expr.kind, ir::ExprKind::State(0));
    let rho = m.consts.iter().find(|c| c.name == "rho").unwrap();
    assert_eq!(rho.value, rat(65381, 100000));
    let cmq = m.consts.iter().find(|c| c.name == "Cmq").unwrap();
    assert_eq!(cmq.value, rat(-2382, 1000));
    assert_eq!(m.params.len(), 1);
    assert_eq!(m.params[0].min, rat(3, 2));
    assert_eq!(m.params[0].max, rat(6, 1));
    assert_eq!(m.params[0].nominal, rat(7, 2));
    // Lets are in dependency order: each refers only to earlier ones.
    for (i, l) in m.lets.iter().enumerate() {
        let mut stack = vec![&l.expr];
        while let Some(e) = stack.pop() {
            match &e.kind {
                ir::ExprKind::Let(j) => assert!(*j < i, "let {} uses a later let", l.name),
                ir::ExprKind::Neg(a) | ir::ExprKind::Deg(a) => stack.push(a),
                ir::ExprKind::Binary(_, a, b) => stack.extend([&**a, &**b]),
                ir::ExprKind::Call(_, args) => stack.extend(args.iter()),
                _ => {}
            }
        }
    }
    let nl = m.nonlinear.as_ref().unwrap();
    assert_eq!(nl.der.len(), 3);
    assert_eq!(nl.operating_point.states.len(), 3);
    assert!(m.linear.is_none());
    let d = &spec.design;
    assert_eq!(d.order, 1);
    let t = d.t.as_ref().unwrap();
    assert_eq!(t.rows.len(), 5);
    assert!(t.rows.iter().all(|r| r.len() == 5));
    let one = || Rational::from_integer(1.into());
    assert_eq!(
        t.rows[1],
        [
            Rational::from_integer(0.into()),
            -one(),
            one(),
            one(),
            one()
        ]
    );
    match &d.epsilon {
        ir::EpsChoice::Explicit(v) => {
            let vals: Vec<_> = v.iter().map(|(x, _)| x.clone()).collect();
            assert_eq!(vals, [rat(9, 10), rat(12, 100), rat(4, 10000)]);
        }
        other => panic!("expected explicit epsilons, got {other:?}"),
    }
    let s = &spec.scenarios[0];
    assert_eq!(s.duration, 10.0);
    assert_eq!(s.step, 0.001);
    assert_eq!(s.faults[0].efficiency, 0.2);
    let lim = &s.limits.entries[0];
    assert_eq!(lim.state, 2);
    assert!((lim.max.unwrap() - 25f64.to_radians()).abs() < 1e-15);
    assert!((lim.rate.unwrap() - 60f64.to_radians()).abs() < 1e-15);
    assert_eq!(s.disturbances.len(), 2);
    match &s.runs[0] {
        ir::Run::Values { param, values } => {
            assert_eq!(*param, 0);
            assert_eq!(
                values,
                &[ir::RunValue::Min, ir::RunValue::Nominal, ir::RunValue::Max]
            );
        }
        other => panic!("{other:?}"),
    }
}
