//! Exact rational linear algebra for the staircase search (method.md section 4): reduced
//! row echelon form, nullspaces, rank, and primitive integer scaling of vectors.

use crate::cas::Rational;
use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{One, Zero};

/// Reduces `m` (rows of equal length) to reduced row echelon form in place and returns the
/// pivot column of each nonzero row, in order.
pub fn rref(m: &mut [Vec<Rational>]) -> Vec<usize> {
    let rows = m.len();
    let cols = m.first().map_or(0, Vec::len);
    let mut pivots = Vec::new();
    let mut r = 0;
    for c in 0..cols {
        if r == rows {
            break;
        }
        let Some(p) = (r..rows).find(|&i| !m[i][c].is_zero()) else {
            continue;
        };
        m.swap(r, p);
        let inv = Rational::one() / m[r][c].clone();
        for x in m[r].iter_mut() {
            *x = &*x * &inv;
        }
        for i in 0..rows {
            if i != r && !m[i][c].is_zero() {
                let factor = m[i][c].clone();
                #[allow(clippy::needless_range_loop)]
                for j in 0..cols {
                    let delta = &factor * &m[r][j];
                    m[i][j] -= delta;
                }
            }
        }
        pivots.push(c);
        r += 1;
    }
    pivots
}

/// The rank of a rational matrix given as rows.
pub fn rank(rows: &[Vec<Rational>]) -> usize {
    let mut m = rows.to_vec();
    rref(&mut m).len()
}

/// A basis of the nullspace {t : M t = 0} of the matrix whose rows are `rows`, each of
/// length `cols`, as primitive integer vectors (one per free column, in column order).
pub fn nullspace(rows: &[Vec<Rational>], cols: usize) -> Vec<Vec<Rational>> {
    let mut m = rows.to_vec();
    let pivots = rref(&mut m);
    let free: Vec<usize> = (0..cols).filter(|c| !pivots.contains(c)).collect();
    free.iter()
        .map(|&f| {
            let mut v = vec![Rational::zero(); cols];
            v[f] = Rational::one();
            for (row, &p) in pivots.iter().enumerate() {
                v[p] = -m[row][f].clone();
            }
            primitive(&v)
        })
        .collect()
}

/// Scales a nonzero rational vector to the integer vector with coprime entries pointing the
/// same way (the zero vector is returned unchanged).
pub fn primitive(v: &[Rational]) -> Vec<Rational> {
    let mut lcm = BigInt::one();
    for x in v {
        lcm = lcm.lcm(&x.denom());
    }
    let scale = Rational::from_integer(lcm);
    let ints: Vec<BigInt> = v.iter().map(|x| (x * &scale).trunc()).collect();
    let mut g = BigInt::zero();
    for x in &ints {
        g = g.gcd(x);
    }
    if g.is_zero() {
        return v.to_vec();
    }
    ints.into_iter()
        .map(|x| Rational::from_integer(x / &g))
        .collect()
}

/// Whether `v` is a linear combination of `basis` (exact).
pub fn in_span(basis: &[Vec<Rational>], v: &[Rational]) -> bool {
    let r0 = rank(basis);
    let mut all = basis.to_vec();
    all.push(v.to_vec());
    rank(&all) == r0
}

/// Exact inverse-free invertibility test of a square rational matrix.
pub fn is_invertible(rows: &[Vec<Rational>]) -> bool {
    rows.iter().all(|r| r.len() == rows.len()) && rank(rows) == rows.len()
}

/// Sum of absolute values of the entries (the "size" of an integer candidate column).
pub fn l1(v: &[Rational]) -> Rational {
    v.iter().fold(Rational::zero(), |acc, x| acc + x.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn q(n: i64) -> Rational {
        Rational::from_integer(n.into())
    }

    fn mat(rows: &[&[i64]]) -> Vec<Vec<Rational>> {
        rows.iter()
            .map(|r| r.iter().map(|&x| q(x)).collect())
            .collect()
    }

    fn apply(m: &[Vec<Rational>], v: &[Rational]) -> Vec<Rational> {
        m.iter()
            .map(|r| r.iter().zip(v).fold(q(0), |a, (x, y)| a + x * y))
            .collect()
    }

    #[test]
    fn nullspace_of_a_rank_one_matrix() {
        let m = mat(&[&[1, 2, 3], &[2, 4, 6]]);
        let ns = nullspace(&m, 3);
        assert_eq!(ns.len(), 2);
        for v in &ns {
            assert!(apply(&m, v).iter().all(Zero::is_zero));
        }
        assert_eq!(rank(&ns), 2);
    }

    #[test]
    fn primitive_clears_denominators_and_gcd() {
        let v = vec![
            Rational::new(2.into(), 3.into()),
            Rational::new((-4).into(), 9.into()),
            q(0),
        ];
        assert_eq!(primitive(&v), vec![q(3), q(-2), q(0)]);
    }

    #[test]
    fn the_papers_t_is_invertible() {
        let t = mat(&[
            &[1, 0, 0, 0, 0],
            &[0, -1, 1, 1, 1],
            &[0, 0, 1, 0, 0],
            &[0, 0, 0, 0, 1],
            &[0, -1, 0, 0, 0],
        ]);
        assert!(is_invertible(&t));
        let mut singular = t.clone();
        singular[4] = singular[2].clone();
        assert!(!is_invertible(&singular));
    }

    proptest! {
        #[test]
        fn nullspace_vectors_are_annihilated_and_rank_nullity_holds(
            entries in proptest::collection::vec(-3i64..4, 12)
        ) {
            let m: Vec<Vec<Rational>> = entries.chunks(4).map(|r| r.iter().map(|&x| q(x)).collect()).collect();
            let ns = nullspace(&m, 4);
            prop_assert_eq!(ns.len() + rank(&m), 4);
            for v in &ns {
                prop_assert!(apply(&m, v).iter().all(Zero::is_zero));
            }
            prop_assert_eq!(rank(&ns), ns.len());
        }
    }
}
