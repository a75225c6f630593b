//! The benchmark matrices of `shared/bench/matrices.json`, rebuilt with the generator that
//! file documents (SplitMix64, seed 1000 + n). Shared by `benches/cas.rs` and
//! `tests/bench_matrices.rs` (which checks them against the JSON).
//!
//! The scaling inputs beyond the file ([`bench_matrix_params`]) use the same scheme: with
//! two parameters and seed 1000 + n it is exactly the file's generator (so n = 14, 16
//! extend its sequence), with three parameters (q1, q2, q3 = `Var(0..3)`) the monomial is
//! drawn from the ten of total degree <= 2 in three variables, in the order listed in
//! `MONOMIALS3`, and the seed is 2000 + n.

use robc::cas::{Matrix, Poly, Rational, Var};

/// SplitMix64 with u64 wrapping arithmetic.
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

const MONOMIALS: [[i32; 3]; 6] = [
    [0, 0, 0],
    [1, 0, 0],
    [0, 1, 0],
    [2, 0, 0],
    [1, 1, 0],
    [0, 2, 0],
];
const MONOMIALS3: [[i32; 3]; 10] = [
    [0, 0, 0],
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
    [2, 0, 0],
    [1, 1, 0],
    [1, 0, 1],
    [0, 2, 0],
    [0, 1, 1],
    [0, 0, 2],
];
const COEFS: [i64; 6] = [-3, -2, -1, 1, 2, 3];

/// `poly(maxterms)` of the generator, over the symbols q1, q2 (, q3) = `Var(0..)`, with
/// the monomials drawn from `monos`.
fn poly(rng: &mut SplitMix64, maxterms: u64, monos: &[[i32; 3]]) -> Poly {
    let nterms = 1 + rng.next_u64() % maxterms;
    let mut p = Poly::zero();
    for _ in 0..nterms {
        let e = monos[(rng.next_u64() % monos.len() as u64) as usize];
        let c = COEFS[(rng.next_u64() % 6) as usize];
        let t = (0..3)
            .fold(Poly::one(), |t, v| {
                t.mul(&Poly::var_pow(Var(v), e[v as usize]))
            })
            .scale(&Rational::int(c));
        p = p.add(&t);
    }
    p
}

/// The n x n matrix A and vector b for size `n` (the file's inputs for n = 4..12).
pub fn bench_matrix(n: usize) -> (Matrix<Poly>, Vec<Poly>) {
    bench_matrix_params(n, 2)
}

/// The n x n matrix A and vector b for size `n` in `params` (2 or 3) parameters.
pub fn bench_matrix_params(n: usize, params: usize) -> (Matrix<Poly>, Vec<Poly>) {
    let (seed, monos): (u64, &[[i32; 3]]) = if params == 3 {
        (2000, &MONOMIALS3)
    } else {
        (1000, &MONOMIALS)
    };
    let mut rng = SplitMix64(seed + n as u64);
    let mut a = Matrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            let u = rng.next_u64() % 100;
            if j == i || j == i + 1 || u < 30 {
                a.set(i, j, poly(&mut rng, 3, monos));
            }
        }
    }
    let mut b: Vec<Poly> = (0..n)
        .map(|_| {
            if rng.next_u64() % 100 < 50 {
                poly(&mut rng, 2, monos)
            } else {
                Poly::zero()
            }
        })
        .collect();
    if b.iter().all(|p| p.is_zero()) {
        b[n - 1] = Poly::one();
    }
    (a, b)
}
