//! The packed engine against the term-by-term definition in `Rational`s (num-bigint
//! behind them), on inputs that force every promotion and overflow path.

use super::*;
use proptest::prelude::*;

/// `sum_k a_k b_k` term by term: `mono_mul` and `Rational` products, sorted and combined
/// by `Poly::from_terms` (no packing anywhere).
fn definition(pairs: &[(&Poly, &Poly)]) -> Poly {
    let mut terms = Vec::new();
    for (a, b) in pairs {
        for (ma, ca) in a.terms() {
            for (mb, cb) in b.terms() {
                terms.push((super::super::poly::mono_mul(ma, mb), ca * cb));
            }
        }
    }
    Poly::from_terms(terms)
}

/// `sum c_t prod_i x_(v_i)^(e_i)` over terms `(c, [(v, e)])`.
fn build(terms: &[(Rational, Vec<(u32, i32)>)]) -> Poly {
    terms.iter().fold(Poly::zero(), |p, (c, m)| {
        let t = m.iter().fold(Poly::constant(c.clone()), |t, &(v, e)| {
            t.mul(&Poly::var_pow(Var(v), e))
        });
        p.add(&t)
    })
}

/// Integer coefficients at the word boundaries: around ±2^62, ±2^63, ±2^64, ±2^126,
/// ±2^127 and far beyond, with small ones mixed in.
fn boundary_coef() -> impl Strategy<Value = Rational> {
    (0usize..9, -3i64..=3, any::<bool>()).prop_map(|(k, off, neg)| {
        let base = match k {
            0 => BigInt::from(off),
            1 => BigInt::from(1u64 << 62),
            2 => BigInt::from(i64::MAX),
            3 => BigInt::from(u64::MAX),
            4 => BigInt::from(1u128 << 126),
            5 => BigInt::from(i128::MAX),
            6 => BigInt::from(u128::MAX),
            7 => BigInt::from(3u8).pow(200),
            _ => BigInt::from(7),
        };
        let v = base + off;
        Rational::from_integer(if neg { -v } else { v })
    })
}

fn boundary_poly() -> impl Strategy<Value = Poly> {
    proptest::collection::vec((boundary_coef(), 0i32..=2, -1i32..=2), 1..5).prop_map(|ts| {
        let terms: Vec<_> = ts
            .into_iter()
            .map(|(c, e0, e1)| (c, vec![(0, e0), (3, e1)]))
            .collect();
        build(&terms)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// Coefficients at and across the i64 / i128 / multi-limb boundaries, in dense and
    /// sparse accumulation (the pair count changes the work and so the choice), with a
    /// negative exponent in the mix (origin shift).
    #[test]
    fn word_boundary_coefficients(ps in proptest::collection::vec(boundary_poly(), 2..7)) {
        let pairs: Vec<(&Poly, &Poly)> = ps.iter().zip(ps.iter().skip(1)).collect();
        prop_assert_eq!(Poly::sum_of_products(&pairs), definition(&pairs));
        // Squares: every product sign, sums that cancel to zero exactly.
        let a = &ps[0];
        let neg = a.neg();
        prop_assert!(Poly::sum_of_products(&[(a, a), (a, &neg)]).is_zero());
    }

    /// Rational coefficients with different denominators per pair (common denominator,
    /// reduction once per term), including denominators beyond a word.
    #[test]
    fn rational_coefficients(
        ts in proptest::collection::vec(
            proptest::collection::vec((-40i64..=40, 1i64..=9, any::<bool>(), 0i32..=2, 0i32..=2), 1..4),
            2..6,
        ),
    ) {
        let ps: Vec<Poly> = ts
            .iter()
            .map(|t| {
                let terms: Vec<_> = t
                    .iter()
                    .map(|&(n, d, big, e0, e1)| {
                        let den = if big { Rational::int(d).pow(30).unwrap_or(Rational::ONE) } else { Rational::int(d) };
                        let c = Rational::int(n).checked_div(&den).unwrap_or(Rational::ZERO);
                        (c, vec![(1, e0), (2, e1)])
                    })
                    .collect();
                build(&terms)
            })
            .collect();
        let pairs: Vec<(&Poly, &Poly)> = ps.iter().zip(ps.iter().rev()).collect();
        prop_assert_eq!(Poly::sum_of_products(&pairs), definition(&pairs));
    }

    /// Exponents at the packing limit: bounds whose radices fill a word exactly or spill
    /// into the next, and 70 variables, more than one word holds even at radix 2.
    #[test]
    fn exponents_at_the_packing_limit(
        big in proptest::collection::vec((0u32..4, 0i32..=(1 << 30)), 1..4),
        many in proptest::collection::vec(proptest::collection::vec((0u32..70, 1i32..=2), 1..70), 1..4),
        c in -5i64..=5,
    ) {
        // Huge exponents in few variables: radices up to 2^31 each, two per word at most.
        let a = build(&big.iter().map(|&(v, e)| (Rational::int(c), vec![(v, e)])).collect::<Vec<_>>());
        let b = build(&big.iter().map(|&(v, e)| (Rational::int(3), vec![(v, e), ((v + 1) % 4, 1)])).collect::<Vec<_>>());
        prop_assert_eq!(Poly::sum_of_products(&[(&a, &b), (&b, &b)]), definition(&[(&a, &b), (&b, &b)]));
        // Many variables.
        let ps: Vec<Poly> = many
            .iter()
            .map(|m| {
                let mut mono: Vec<(u32, i32)> = m.clone();
                mono.sort_unstable();
                mono.dedup_by_key(|t| t.0);
                build(&[(Rational::int(c), mono.clone()), (Rational::int(2), mono[..1].to_vec())])
            })
            .collect();
        let pairs: Vec<(&Poly, &Poly)> = ps.iter().zip(ps.iter().rev()).collect();
        prop_assert_eq!(Poly::sum_of_products(&pairs), definition(&pairs));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// Packing and unpacking restore a polynomial exactly, terms in the canonical order:
    /// the unpacker's ordering of key-ordered rows (absent variables, Laurent exponents
    /// below and above zero, rows that are prefixes of others) against `Poly`'s sort, in
    /// one word and across several (radix 2^31 + 1 fits two variables per word).
    #[test]
    fn pack_then_unpack_is_the_identity(
        terms in proptest::collection::vec(
            (-9i64..=9, proptest::collection::vec((0u32..6, -2i32..=2), 0..6)),
            1..24,
        ),
        wide in any::<bool>(),
    ) {
        let p = build(
            &terms
                .iter()
                .map(|(c, m)| (Rational::int(*c), m.clone()))
                .collect::<Vec<_>>(),
        );
        let vars = vars_of([&p]);
        let nv = vars.len();
        let (mut lo, mut hi) = (vec![0i64; nv], vec![0i64; nv]);
        exponent_range(&p, &vars, &mut lo, &mut hi);
        let max: Vec<u64> = (0..nv)
            .map(|i| if wide { 1 << 31 } else { (hi[i] - lo[i]) as u64 })
            .collect();
        let layout = Layout::new(vars, &max).expect("packs");
        let packed = PackedPoly::pack(&p, &layout, &lo, |c| Some(Int::of_big(c.numer())))
            .expect("fits its own layout");
        let back = packed.unpack(&layout, &lo, &mut Unpacker::default(), |c| {
            Rational::from_integer(Int::read(c).to_big())
        });
        prop_assert_eq!(back, p);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    /// Scaling a coefficient by a multiple of its denominator, every combination of word
    /// and big operands, against the product in `BigRational`s.
    #[test]
    fn scaling_to_integers_matches_big_rationals(
        n in any::<i64>(),
        wide_n in any::<bool>(),
        d in 1u64..=u64::MAX,
        m in boundary_coef(),
    ) {
        let n = if wide_n { BigInt::from(n) << 70 } else { BigInt::from(n) };
        let c = Rational::from_big(num_rational::BigRational::new(n, BigInt::from(d)));
        // s: the denominator times a factor at and across the word boundaries.
        let s = c.denom() * m.numer();
        let want = (c.to_big() * num_rational::BigRational::from_integer(s.clone())).to_integer();
        prop_assert_eq!(scale_to_int(&c, &Int::of_big(s)).to_big(), want);
    }
}

#[test]
fn layouts_spill_into_further_words() {
    let vars: Vec<Var> = (0..70).map(Var).collect();
    // Radix 2 per variable: 62 share the first word (2^62 < 2^63), the rest the second.
    let l = Layout::new(vars.clone(), &[1; 70]).expect("packs");
    assert_eq!(l.words(), 2);
    // Radix 2^31 + 1: two per word ((2^31 + 1)^2 < 2^63).
    let l = Layout::new(vars[..3].to_vec(), &[1 << 31; 3]).expect("packs");
    assert_eq!(l.words(), 2);
    // A bound that alone needs 64 bits cannot be packed.
    assert!(Layout::new(vars[..1].to_vec(), &[u64::MAX - 1]).is_none());
}

#[test]
fn limb_arithmetic_matches_big_integers() {
    // Int round trips through every width, and the multiply-add against num-bigint.
    let vals = [
        BigInt::from(0),
        BigInt::from(-1),
        BigInt::from(i64::MIN),
        BigInt::from(i64::MAX) + 1,
        BigInt::from(i128::MIN),
        -(BigInt::from(i128::MIN)),
        BigInt::from(5u8).pow(90),
        -BigInt::from(5u8).pow(90),
    ];
    for v in &vals {
        let i = Int::of_big(v.clone());
        let limbs = limbs_for(i.bits());
        let mut buf = vec![0u64; limbs];
        i.write(&mut buf);
        assert_eq!(&Int::read(&buf).to_big(), v);
    }
    for a in &vals {
        for b in &vals {
            let want = a * b + BigInt::from(12345);
            let width = limbs_for((a.bits() + b.bits() + 2) as u32);
            let mut acc = vec![0u64; width];
            Int::Small(12345).write(&mut acc);
            let (mut ma, mut mb, mut prod) = (Vec::new(), Vec::new(), Vec::new());
            let mut ba = vec![0u64; limbs_for(a.bits() as u32)];
            Int::of_big(a.clone()).write(&mut ba);
            let mut bb = vec![0u64; limbs_for(b.bits() as u32)];
            Int::of_big(b.clone()).write(&mut bb);
            let na = load_magnitude(&ba, &mut ma);
            let nb = load_magnitude(&bb, &mut mb);
            mul_add_into(&mut acc, &ma, &mb, na != nb, &mut prod);
            assert_eq!(Int::read(&acc).to_big(), want, "{a} * {b}");
        }
    }
}
