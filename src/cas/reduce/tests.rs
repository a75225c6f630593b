use super::*;
use num_traits::One;
use proptest::prelude::*;

/// Two's complement limbs of `n`, with `extra` limbs of sign extension on top (the packed
/// engine stores every coefficient of a polynomial in the same width).
fn limbs_of(n: &BigInt, extra: usize) -> Vec<u64> {
    let mag: Vec<u64> = n.magnitude().iter_u64_digits().collect();
    let mut x = mag.clone();
    x.push(0);
    x.extend(std::iter::repeat_n(0, extra));
    if n.sign() == Sign::Minus {
        let mut carry = true;
        for l in x.iter_mut() {
            let (v, o) = (!*l).overflowing_add(u64::from(carry));
            *l = v;
            carry = o;
        }
    }
    x
}

fn prime_product(exps: &[(usize, u32)], twos: u32, cofactor: u64) -> BigInt {
    let mut n = BigInt::from(cofactor) << twos;
    for &(i, e) in exps {
        n *= num_traits::pow(BigInt::from(SMALL_PRIMES[i]), e as usize);
    }
    n
}

/// An odd word coprime to the small primes (forced so by dividing them out).
fn coprime_word(w: u64) -> u64 {
    let mut w = w | 1;
    for &p in &SMALL_PRIMES {
        while w.is_multiple_of(p) {
            w /= p;
        }
    }
    w
}

/// The reducer's answer (the word route when it applies, the general route otherwise)
/// against the reduction of c / (e d^k) by a general gcd; returns whether the word
/// route answered.
fn check(c: &BigInt, e: &BigInt, d: &BigInt, k: u32, extra: usize) -> Result<bool, TestCaseError> {
    let want = Rational::ratio(c.clone(), e * num_traits::pow(d.clone(), k as usize));
    let limbs = limbs_of(c, extra);
    let (se, sd) = (
        Split::of(e).expect("word cofactor"),
        Split::of(d).expect("word cofactor"),
    );
    let words = WordReducer::new(&se, &sd, k).divide(&limbs, &mut Scratch::new());
    if let Some(got) = &words {
        prop_assert_eq!(
            got,
            &want,
            "word route: c = {}, e = {}, d = {}, k = {}",
            c,
            e,
            d,
            k
        );
    }
    let got = PowerDivisors::new(d, Some(&sd), e, k as usize + 1).divide(k as usize, &limbs);
    prop_assert_eq!(got, want, "c = {}, e = {}, d = {}, k = {}", c, e, d, k);
    Ok(words.is_some())
}

#[test]
fn inverse_and_exact_division() {
    for q in [1u64, 3, 5, 25, 2047516149859, u64::MAX, u64::MAX - 2] {
        assert_eq!(q.wrapping_mul(inverse_mod_word(q)), 1, "q = {q}");
    }
    // 5^27 * (2^64 + 2) divided exactly; then a remainder's borrow gives the gcd.
    let x: BigInt = BigInt::from(5u64.pow(27)) * ((BigInt::one() << 64) + 2);
    let mut limbs = Num::zero();
    for l in x.magnitude().iter_u64_digits() {
        limbs.w[limbs.len] = l;
        limbs.len += 1;
    }
    let mut out = Num::zero();
    let q = 5u64.pow(27);
    assert_eq!(hensel_div(&limbs, q, inverse_mod_word(q), &mut out), 0);
    assert_eq!(out.limbs(), &[2, 1]);
    let b = hensel_div(&out, 15, inverse_mod_word(15), &mut Num::zero());
    // 2^64 + 2 is divisible by 3 but not by 5: gcd 3.
    assert_ne!(b, 0);
    assert_eq!(gcd_u64(15, b), 3);
    // The powers of each small prime and their inverses.
    for (i, &p) in SMALL_PRIMES.iter().enumerate() {
        let j = TABLES.chunk[i] as usize;
        assert!(TABLES.pow[i][j].checked_mul(p).is_none() || j == MAX_CHUNK);
        for k in 0..=j {
            assert_eq!(TABLES.pow[i][k], p.pow(k as u32));
            assert_eq!(TABLES.pow[i][k].wrapping_mul(TABLES.inv[i][k]), 1);
        }
        assert_eq!(word_valuation(i, p.pow(3) * 2), 3);
    }
}

#[test]
fn splits_reconstruct() {
    let d = prime_product(&[(1, 24), (5, 1)], 13, 2047516149859);
    let s = Split::of(&d).expect("word cofactor");
    assert_eq!((s.twos, s.cofactor), (13, 2047516149859));
    assert_eq!(s.odd.as_slice(), &[(1, 24), (5, 1)]);
    assert!(Split::of(&(BigInt::from(u64::MAX - 58) * BigInt::from(u64::MAX - 82))).is_none());
    assert!(Split::of(&BigInt::zero()).is_none());
}

#[test]
fn edges_of_the_words() {
    let one = BigInt::one();
    // -2^127 is Small; 2^127 is not.
    let m: BigInt = BigInt::one() << 127;
    check(&-m.clone(), &one, &one, 0, 0).unwrap();
    check(&m, &one, &one, 0, 0).unwrap();
    check(&(m.clone() * 9), &BigInt::from(3), &one, 0, 1).unwrap();
    check(&-m.clone(), &one, &BigInt::from(3), 1, 0).unwrap();
    // A valuation far beyond one word's power of 5, and a cofactor at the word limit.
    let d = prime_product(&[(1, 30)], 3, 18446744073709551557); // the largest 64-bit prime
    let c = prime_product(&[(1, 75)], 7, 18446744073709551557) * 11;
    for k in 0..4 {
        assert!(check(&c, &one, &d, k, 0).unwrap());
        assert!(check(&-c.clone(), &BigInt::from(25), &d, k, 2).unwrap());
    }
    // Beyond the word route's limbs: the general route answers.
    let huge = num_traits::pow(BigInt::from(7), 1000) + 1;
    assert!(!check(&huge, &one, &BigInt::from(3), 2, 0).unwrap());
    assert!(
        !check(
            &BigInt::from(7),
            &one,
            &num_traits::pow(BigInt::from(61), 200),
            2,
            0
        )
        .unwrap()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Random denominators of small primes and a word cofactor (shared factors between
    /// e and d, between the cofactors, valuations above and below the caps).
    #[test]
    fn matches_the_general_reduction(
        d_exps in proptest::collection::vec((0usize..SMALL_PRIMES.len(), 0u32..40), 0..4),
        e_exps in proptest::collection::vec((0usize..SMALL_PRIMES.len(), 0u32..6), 0..3),
        c_exps in proptest::collection::vec((0usize..SMALL_PRIMES.len(), 0u32..90), 0..4),
        d_twos in 0u32..20, e_twos in 0u32..3, c_twos in 0u32..200,
        d_cof in any::<u64>(), e_cof_pick in 0u8..3, c_cof_pick in 0u8..4,
        c_rest in any::<u128>(), c_neg in any::<bool>(), k in 0u32..6, extra in 0usize..3,
    ) {
        let d_cof = coprime_word(d_cof);
        // e's cofactor: 1, d's own, or a factor of it times another word.
        let e_cof = match e_cof_pick {
            0 => 1,
            1 => d_cof,
            _ => coprime_word(d_cof.wrapping_mul(0x9e37_79b9) >> 20),
        };
        let d = prime_product(&d_exps, d_twos, d_cof);
        let e = prime_product(&e_exps, e_twos, e_cof);
        // c: shares some of the denominator's factors.
        let cof_part = match c_cof_pick {
            0 => BigInt::one(),
            1 => BigInt::from(d_cof),
            2 => num_traits::pow(BigInt::from(d_cof), 3),
            _ => BigInt::from(e_cof),
        };
        let mut c = prime_product(&c_exps, c_twos, 1) * cof_part * BigInt::from(c_rest | 1);
        if c_neg {
            c = -c;
        }
        check(&c, &e, &d, k, extra)?;
    }
}
