use super::*;
use crate::cas::poly::Var;
use nalgebra::DMatrix;
use proptest::prelude::*;

/// A random polynomial in 3 symbols: up to 3 terms, small coefficients, degree <= 2 each.
fn poly_strategy() -> impl Strategy<Value = Poly> {
    proptest::collection::vec((-3i64..=3, 0i32..=2, 0i32..=2, 0i32..=1), 0..=3).prop_map(|ts| {
        poly_from(
            ts.into_iter()
                .map(|(c, e0, e1, e2)| (Rational::int(c), [e0, e1, e2])),
        )
    })
}

/// `sum c * x0^e0 * x1^e1 * x2^e2` over the terms.
fn poly_from(terms: impl Iterator<Item = (Rational, [i32; 3])>) -> Poly {
    terms.fold(Poly::zero(), |p, (c, [e0, e1, e2])| {
        let t = Poly::var_pow(Var(0), e0)
            .mul(&Poly::var_pow(Var(1), e1))
            .mul(&Poly::var_pow(Var(2), e2))
            .scale(&c);
        p.add(&t)
    })
}

fn matrix_strategy() -> impl Strategy<Value = (Matrix<Poly>, Vec<Poly>, [f64; 3], f64)> {
    (1usize..=10).prop_flat_map(|n| {
        (
            proptest::collection::vec(poly_strategy(), n * n),
            proptest::collection::vec(poly_strategy(), n),
            [-1.2f64..1.2, -1.2f64..1.2, -1.2f64..1.2],
            -2.0f64..2.0,
        )
            .prop_map(move |(d, b, pt, s)| {
                (
                    Matrix {
                        rows: n,
                        cols: n,
                        data: d,
                    },
                    b,
                    pt,
                    s,
                )
            })
    })
}

fn horner(c: &[f64], s: f64) -> f64 {
    c.iter().fold(0.0, |acc, &x| acc * s + x)
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-8 * scale.max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn agrees_with_nalgebra((m, b, pt, s) in matrix_strategy()) {
        let n = m.rows;
        let mf = m.map(|p| p.eval_f64(&pt));
        let bf: Vec<f64> = b.iter().map(|p| p.eval_f64(&pt)).collect();
        let (cp, adj) = charpoly_and_adj_b(&m, &b);
        let cpf: Vec<f64> = cp.iter().map(|p| p.eval_f64(&pt)).collect();
        let na = DMatrix::from_row_slice(n, n, &mf.data);
        let si = DMatrix::<f64>::identity(n, n) * s - &na;
        let scale = si.iter().map(|x| x.abs()).fold(1.0, f64::max).powi(n as i32);
        // det(sI - M) at s.
        prop_assert!(close(horner(&cpf, s), si.determinant(), scale), "charpoly");
        // det(M) itself.
        prop_assert!(close(det(&m).eval_f64(&pt), na.determinant(), scale));
        // adj(sI - M) b = det(sI - M) (sI - M)^-1 b, when sI - M is well conditioned.
        if let Some(inv) = si.clone().try_inverse() {
            let d = si.determinant();
            if d.abs() > 1e-3 * scale.min(1e6) {
                let want = inv * nalgebra::DVector::from_vec(bf.clone()) * d;
                for i in 0..n {
                    let ci: Vec<f64> = adj[i].iter().map(|p| p.eval_f64(&pt)).collect();
                    prop_assert!(close(horner(&ci, s), want[i], scale * 10.0), "adj entry {i}");
                }
            }
        }
        // The same algorithms over f64 at the point agree with the symbolic ones.
        let cpn = charpoly(&mf);
        for (a, b) in cpn.iter().zip(&cpf) {
            prop_assert!(close(*a, *b, scale));
        }
    }
}

#[test]
fn exact_rational_identities() {
    // M = [[1, 2], [3, 4]]: det(sI - M) = s^2 - 5 s - 2; adj(sI - M) b for b = [1, 0]:
    // adj = [[s - 4, 2], [3, s - 1]] so adj b = [s - 4, 3].
    let r = |n| Rational::int(n);
    let m = Matrix::from_rows(vec![vec![r(1), r(2)], vec![r(3), r(4)]]);
    let (cp, adj) = charpoly_and_adj_b(&m, &[r(1), r(0)]);
    assert_eq!(cp, vec![r(1), r(-5), r(-2)]);
    assert_eq!(adj, vec![vec![r(1), r(-4)], vec![r(0), r(3)]]);
    assert_eq!(det(&m), r(-2));
}

/// A random polynomial with rational coefficients whose denominators differ (so the
/// denominator-clearing route of `charpoly_and_adj_b` for `Poly` is taken).
fn rational_poly_strategy() -> impl Strategy<Value = Poly> {
    proptest::collection::vec((-30i64..=30, 1i64..=12, 0i32..=2, 0i32..=1), 0..=3).prop_map(|ts| {
        poly_from(
            ts.into_iter()
                .map(|(c, d, e0, e1)| (Rational::new(c, d * 1_000_003), [e0, e1, 0])),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Clearing denominators (integers scaled back by d^k and e d^k) gives exactly the
    /// result of Berkowitz and Krylov run directly over the rationals.
    #[test]
    fn cleared_denominators_are_exact(
        (n, data, b) in (1usize..=6).prop_flat_map(|n| (
            Just(n),
            proptest::collection::vec(rational_poly_strategy(), n * n),
            proptest::collection::vec(rational_poly_strategy(), n),
        ))
    ) {
        let m = Matrix { rows: n, cols: n, data };
        let direct = charpoly_and_adj_b_generic(&m, &b, Charpoly::Berkowitz, &mut Budget::unlimited()).unwrap();
        prop_assert_eq!(&charpoly_and_adj_b(&m, &b), &direct);
        prop_assert_eq!(&charpoly(&m), &direct.0);
        // A known characteristic polynomial enters the integer recurrence scaled by d^k.
        prop_assert_eq!(&adj_b_with_charpoly(&m, &b, &direct.0), &direct.1);
    }
}

/// Polynomials whose products are the term-by-term definition (`mono_mul`, `Rational`
/// products, sort and combine): a reference for the packed engine that shares none of it.
#[derive(Clone, Debug, PartialEq)]
struct Naive(Poly);

impl Ring for Naive {
    fn zero() -> Self {
        Naive(Poly::zero())
    }
    fn one() -> Self {
        Naive(Poly::one())
    }
    fn add(&self, o: &Self) -> Self {
        Naive(self.0.add(&o.0))
    }
    fn sub(&self, o: &Self) -> Self {
        Naive(self.0.sub(&o.0))
    }
    fn mul(&self, o: &Self) -> Self {
        let mut terms = Vec::new();
        for (ma, ca) in self.0.terms() {
            for (mb, cb) in o.0.terms() {
                terms.push((crate::cas::poly::mono_mul(ma, mb), ca * cb));
            }
        }
        Naive(Poly::from_terms(terms))
    }
    fn neg(&self) -> Self {
        Naive(self.0.neg())
    }
    fn is_zero(&self) -> bool {
        self.0.is_zero()
    }
}

/// A random Laurent polynomial in 3 symbols with rational coefficients, some of them
/// beyond a word (so every coefficient width and the monomial clearing are exercised).
fn laurent_poly_strategy() -> impl Strategy<Value = Poly> {
    proptest::collection::vec(
        (
            -30i64..=30,
            1i64..=5,
            0u32..=2,
            -1i32..=2,
            0i32..=2,
            -1i32..=1,
        ),
        0..=3,
    )
    .prop_map(|ts| {
        poly_from(ts.into_iter().map(|(c, d, p, e0, e1, e2)| {
            let c = Rational::new(c, d)
                .pow(1 + 20 * p as i32)
                .unwrap_or(Rational::ZERO);
            (c, [e0, e1, e2])
        }))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// The packed route (cleared denominators and negative exponents, one layout for the
    /// whole computation, multi-limb coefficients) equals Berkowitz and Krylov computed
    /// term by term over the rationals.
    #[test]
    fn packed_route_matches_term_by_term(
        (n, data, b) in (1usize..=5).prop_flat_map(|n| (
            Just(n),
            proptest::collection::vec(laurent_poly_strategy(), n * n),
            proptest::collection::vec(laurent_poly_strategy(), n),
        ))
    ) {
        let m = Matrix { rows: n, cols: n, data };
        let naive_m = m.map(|p| Naive(p.clone()));
        let naive_b: Vec<Naive> = b.iter().map(|p| Naive(p.clone())).collect();
        let (cp, adj) = charpoly_and_adj_b_generic(&naive_m, &naive_b, Charpoly::Berkowitz, &mut Budget::unlimited()).unwrap();
        let cp: Vec<Poly> = cp.into_iter().map(|p| p.0).collect();
        let adj: Vec<Vec<Poly>> = adj.into_iter().map(|e| e.into_iter().map(|p| p.0).collect()).collect();
        prop_assert_eq!(&charpoly_and_adj_b(&m, &b), &(cp.clone(), adj.clone()));
        prop_assert_eq!(&adj_b_with_charpoly(&m, &b, &cp), &adj);
    }
}

/// An augmented matrix [[N, C], [0, A]] of method.md section 2 (N the r x r shift, C with
/// the output row r - 1) from random entries: `data` fills C and A, `extra` (if any) is put
/// at (r + 1, 0) below N, which breaks the structure the block route relies on.
fn augmented(n: usize, r: usize, data: &[Poly], extra: Option<&Poly>) -> Matrix<Poly> {
    let size = n + r;
    let mut m = Matrix::zeros(size, size);
    for i in 0..r.saturating_sub(1) {
        m.set(i, i + 1, Poly::one());
    }
    let mut it = data.iter().cycle();
    for i in r - 1..size {
        for j in r..size {
            m.set(i, j, it.next().cloned().unwrap_or_else(Poly::zero));
        }
    }
    if let Some(x) = extra.filter(|_| size > r + 1) {
        m.set(r + 1, 0, x.clone());
    }
    m
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// The block route (Berkowitz on A alone, det(sI - A~) = s^r det(sI - A), one packing
    /// for both parts) equals Berkowitz and Krylov on the whole matrix computed term by
    /// term, and a matrix without the structure falls back to the whole Berkowitz.
    #[test]
    fn block_route_matches_the_whole_matrix(
        (n, r, data, b, extra) in (1usize..=4, 1usize..=3).prop_flat_map(|(n, r)| (
            Just(n),
            Just(r),
            proptest::collection::vec(laurent_poly_strategy(), (n + 1) * n),
            proptest::collection::vec(laurent_poly_strategy(), n + r),
            proptest::option::of(laurent_poly_strategy()),
        ))
    ) {
        let m = augmented(n, r, &data, extra.as_ref());
        let naive_m = m.map(|p| Naive(p.clone()));
        let naive_b: Vec<Naive> = b.iter().map(|p| Naive(p.clone())).collect();
        let (cp, adj) = charpoly_and_adj_b_generic(&naive_m, &naive_b, Charpoly::Berkowitz, &mut Budget::unlimited()).unwrap();
        let cp: Vec<Poly> = cp.into_iter().map(|p| p.0).collect();
        let adj: Vec<Vec<Poly>> = adj.into_iter().map(|e| e.into_iter().map(|p| p.0).collect()).collect();
        let block = charpoly_and_adj_b_of_block_within(&m, &b, r, &mut Budget::unlimited()).unwrap();
        prop_assert_eq!(&block, &(cp.clone(), adj.clone()));
        // The generic route takes the same shortcut.
        let generic = charpoly_and_adj_b_generic(&naive_m, &naive_b, Charpoly::Block(r), &mut Budget::unlimited()).unwrap();
        let generic_cp: Vec<Poly> = generic.0.into_iter().map(|p| p.0).collect();
        prop_assert_eq!(&generic_cp, &cp);
        // Without b: the characteristic polynomial alone.
        let alone = charpoly_and_adj_b_of_block_within(&m, &[], r, &mut Budget::unlimited()).unwrap();
        prop_assert_eq!(&alone.0, &cp);
        prop_assert!(alone.1.is_empty());
    }
}

/// The structure check of [`Charpoly::Block`]: a non-zero entry on or below N's diagonal,
/// or under N, makes it run Berkowitz on the whole matrix.
#[test]
fn block_structure_is_checked() {
    let x = Poly::var(Var(0));
    let m = augmented(2, 2, std::slice::from_ref(&x), None);
    assert_eq!(Charpoly::<Poly>::Block(2).block_of(&m), Some(2));
    assert_eq!(Charpoly::<Poly>::Block(5).block_of(&m), None);
    for (i, j) in [(0, 0), (1, 0), (1, 1), (2, 0), (3, 1)] {
        let mut broken = m.clone();
        broken.set(i, j, x.clone());
        assert_eq!(
            Charpoly::<Poly>::Block(2).block_of(&broken),
            None,
            "({i}, {j})"
        );
    }
    // Above N's diagonal and in C, entries are free.
    let mut free = m.clone();
    free.set(0, 1, x.clone());
    free.set(0, 3, x);
    assert_eq!(Charpoly::<Poly>::Block(2).block_of(&free), Some(2));
}

/// A budget stops Berkowitz and the Krylov recurrence before the work or the size passes
/// it, and a computation within it is the unlimited one.
#[test]
fn budgets_stop_before_the_limit_and_do_not_change_results() {
    // A 6 x 6 matrix of distinct symbols: det(sI - M) has 6! terms in its last coefficient.
    let n = 6;
    let mut m = Matrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            m.set(i, j, Poly::var(Var((i * n + j) as u32)));
        }
    }
    let b: Vec<Poly> = (0..n).map(|i| Poly::var(Var(100 + i as u32))).collect();
    let (cp, adj) = charpoly_and_adj_b(&m, &b);
    assert_eq!(cp[n].len(), 720);
    let mut full = Budget::unlimited();
    let cp_full = charpoly_within(&m, &mut full).unwrap();
    let adj_full = adj_b_with_charpoly_within(&m, &b, &cp_full, &mut full).unwrap();
    assert_eq!((&cp_full, &adj_full), (&cp, &adj));
    let (work, words) = (full.work(), full.words());
    assert!(work > 720 && words > 720, "{work} {words}");
    // Exactly enough is enough.
    let mut exact = Budget::new(work, words);
    let cp_exact = charpoly_within(&m, &mut exact).unwrap();
    assert_eq!(
        adj_b_with_charpoly_within(&m, &b, &cp_exact, &mut exact).unwrap(),
        adj
    );
    // One less of either measure stops it, at a total past the limit, having charged
    // no more than the limit.
    for (max_work, max_words, measure) in [
        (work - 1, words, Measure::Work),
        (work, words - 1, Measure::Size),
    ] {
        let mut short = Budget::new(max_work, max_words);
        let err = charpoly_within(&m, &mut short)
            .and_then(|cp| adj_b_with_charpoly_within(&m, &b, &cp, &mut short))
            .unwrap_err();
        assert_eq!(err.measure, measure);
        assert!(err.reached > err.limit);
        assert!(short.work() <= max_work && short.words() <= max_words);
    }
    // A small budget stops early: the work charged stays below it.
    let mut tiny = Budget::new(50, u64::MAX);
    let err = charpoly_within(&m, &mut tiny).unwrap_err();
    assert_eq!((err.measure, err.limit), (Measure::Work, 50));
    assert!(tiny.work() <= 50);
}
