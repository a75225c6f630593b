//! The benchmark inputs rebuilt in Rust equal `shared/bench/matrices.json` (vendored as
//! `tests/data/bench_matrices.json`), and robc's characteristic polynomial and adj(sI - A) b
//! hit the file's exact check values.

#[path = "../benches/matrices.rs"]
mod matrices;

use robc::cas::{Poly, Rational, Var, charpoly_and_adj_b};
use serde_json::Value;

/// The vendored copy of `../shared/bench/matrices.json` (tests read nothing outside the
/// repository; `scripts/check-vendored.sh` compares the copy with the shared file where it
/// exists). The tests below rebuild every matrix with the generator of benches/matrices.rs
/// and check it against this copy, so a stale or edited copy fails them.
const VENDORED: &str = include_str!("data/bench_matrices.json");

fn json() -> Value {
    serde_json::from_str(VENDORED).expect("tests/data/bench_matrices.json parses")
}

fn terms_poly(v: &Value) -> Poly {
    let mut p = Poly::zero();
    for t in v.as_array().unwrap() {
        let t = t.as_array().unwrap();
        let (e1, e2, c) = (
            t[0].as_i64().unwrap(),
            t[1].as_i64().unwrap(),
            t[2].as_i64().unwrap(),
        );
        p = p.add(
            &Poly::var_pow(Var(0), e1 as i32)
                .mul(&Poly::var_pow(Var(1), e2 as i32))
                .scale(&Rational::int(c)),
        );
    }
    p
}

/// Exact value of `p` at integer (q1, q2), with s as an extra factor via `s_pow`.
fn at(p: &Poly, q1: i64, q2: i64) -> Rational {
    let mut sum = Rational::ZERO;
    for (m, c) in p.terms() {
        let mut t = c.clone();
        for &(v, e) in m.iter() {
            let x = Rational::int(if v == Var(0) { q1 } else { q2 });
            t = &t * &x.pow(e).unwrap();
        }
        sum = &sum + &t;
    }
    sum
}

#[test]
fn rebuilt_matrices_and_check_values() {
    let data = json();
    for m in data["matrices"].as_array().unwrap() {
        let n = m["n"].as_u64().unwrap() as usize;
        let (a, b) = matrices::bench_matrix(n);
        for i in 0..n {
            for j in 0..n {
                assert_eq!(
                    a.get(i, j),
                    &terms_poly(&m["A_terms"][i][j]),
                    "n={n} A[{i}][{j}]"
                );
            }
            assert_eq!(b[i], terms_poly(&m["b_terms"][i]), "n={n} b[{i}]");
        }
        let (cp, adj) = charpoly_and_adj_b(&a, &b);
        for chk in m["check"]["charpoly_at"].as_array().unwrap() {
            let (q1, q2) = (chk["q1"].as_i64().unwrap(), chk["q2"].as_i64().unwrap());
            let want: Vec<i64> = chk["coeffs"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_i64().unwrap())
                .collect();
            let got: Vec<Rational> = cp.iter().map(|p| at(p, q1, q2)).collect();
            assert_eq!(
                got,
                want.iter().map(|&x| Rational::int(x)).collect::<Vec<_>>(),
                "n={n} charpoly"
            );
        }
        for chk in m["check"]["adjb_at"].as_array().unwrap() {
            let s = Rational::int(chk["s"].as_i64().unwrap());
            let (q1, q2) = (chk["q1"].as_i64().unwrap(), chk["q2"].as_i64().unwrap());
            let want: Vec<i64> = chk["value"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_i64().unwrap())
                .collect();
            for (i, entry) in adj.iter().enumerate() {
                // Horner in s over the exact coefficient values.
                let v = entry
                    .iter()
                    .fold(Rational::ZERO, |acc, p| &(&acc * &s) + &at(p, q1, q2));
                assert_eq!(v, Rational::int(want[i]), "n={n} adj b entry {i}");
            }
        }
    }
}

/// The scaling inputs (`bench_matrix_params`: n = 14 in two parameters, three
/// parameters): the characteristic polynomial and adj(sI - A) b at integer points equal
/// those of the matrix evaluated first (Berkowitz and Krylov over exact rationals), so
/// the growth bench measures correct results.
#[test]
fn scaling_inputs_commute_with_evaluation() {
    use robc::cas::Matrix;
    for (n, params) in [(14, 2), (5, 3), (9, 3)] {
        let (a, b) = matrices::bench_matrix_params(n, params);
        let (cp, adj) = charpoly_and_adj_b(&a, &b);
        for q in [[1i64, -2, 3], [-1, 2, 1]] {
            let val = |p: &Poly| {
                let mut sum = Rational::ZERO;
                for (m, c) in p.terms() {
                    let mut t = c.clone();
                    for &(v, e) in m.iter() {
                        t = &t * &Rational::int(q[v.index()]).pow(e).unwrap();
                    }
                    sum = &sum + &t;
                }
                sum
            };
            let aq = Matrix {
                rows: n,
                cols: n,
                data: a.data.iter().map(val).collect(),
            };
            let bq: Vec<Rational> = b.iter().map(val).collect();
            let (cpq, adjq) = charpoly_and_adj_b(&aq, &bq);
            assert_eq!(
                cp.iter().map(val).collect::<Vec<_>>(),
                cpq,
                "n={n} charpoly"
            );
            for (e, eq) in adj.iter().zip(&adjq) {
                assert_eq!(&e.iter().map(val).collect::<Vec<_>>(), eq, "n={n} adj b");
            }
        }
    }
}
