//! Small dense numeric kernels shared by the stages that evaluate designs in floating point
//! (synthesis' spectral abscissae and eps roots, the verifier's eigenvalue sweep): consumes
//! f64 coefficient vectors or square matrices, produces eigenvalues. Every routine is
//! allocation-free up to [`MAX_DIM`], bounded (a fixed number of QR sweeps per eigenvalue)
//! and total: non-finite input or a failed iteration gives `None`, never a hang or a panic
//! (issue 14 item 1).
//!
//! The eigenvalue routine is the classical one (EISPACK `balanc`, `elmhes`, `hqr`, as in
//! LAPACK's `dgeev` without vectors): balancing by powers of two, reduction to upper
//! Hessenberg form by stabilised elementary similarity transformations, and Francis'
//! double-shift QR with exceptional shifts. Roots of a polynomial are the eigenvalues of
//! its companion matrix (what `numpy.roots` and MATLAB's `roots` compute).

pub mod math;
pub mod parallel;
pub mod sort;

/// The largest dimension handled on the stack; larger problems use a heap buffer.
pub const MAX_DIM: usize = 16;

/// QR sweeps allowed per eigenvalue before giving up (EISPACK uses 30).
const MAX_SWEEPS: usize = 60;

/// Eigenvalues as (re, im) pairs, in no particular order.
pub type Eigenvalues = smallvec::SmallVec<[(f64, f64); MAX_DIM]>;

/// A square working matrix, 1-based (`a[(i, j)]` for `1 <= i, j <= n`) like the EISPACK
/// routines it serves, so that their index arithmetic is kept verbatim.
struct Work {
    n: usize,
    data: Store,
}

/// The working storage: on the stack up to [`MAX_DIM`]. The size difference is the point:
/// the kernels run in tight loops where a heap allocation per call would dominate.
#[allow(clippy::large_enum_variant)]
enum Store {
    Stack([f64; (MAX_DIM + 1) * (MAX_DIM + 1)]),
    Heap(Vec<f64>),
}

impl Work {
    fn zeros(n: usize) -> Work {
        let data = if n <= MAX_DIM {
            Store::Stack([0.0; (MAX_DIM + 1) * (MAX_DIM + 1)])
        } else {
            Store::Heap(vec![0.0; (n + 1) * (n + 1)])
        };
        Work { n, data }
    }
    fn slice(&self) -> &[f64] {
        match &self.data {
            Store::Stack(a) => a,
            Store::Heap(v) => v,
        }
    }
    fn slice_mut(&mut self) -> &mut [f64] {
        match &mut self.data {
            Store::Stack(a) => a,
            Store::Heap(v) => v,
        }
    }
}

impl std::ops::Index<(usize, usize)> for Work {
    type Output = f64;
    fn index(&self, (i, j): (usize, usize)) -> &f64 {
        &self.slice()[i * (self.n + 1) + j]
    }
}

impl std::ops::IndexMut<(usize, usize)> for Work {
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut f64 {
        let n = self.n;
        &mut self.slice_mut()[i * (n + 1) + j]
    }
}

/// The roots of a0 s^d + a1 s^(d-1) + ... + ad (coefficients highest power first,
/// a0 != 0), or `None` when a coefficient is not finite, a0 is zero or the iteration fails.
pub fn poly_roots(a: &[f64]) -> Option<Eigenvalues> {
    let d = a.len().checked_sub(1)?;
    if a.iter().any(|c| !c.is_finite()) || a[0] == 0.0 {
        return None;
    }
    let mut out = Eigenvalues::new();
    match d {
        0 => return Some(out),
        1 => {
            out.push((-a[1] / a[0], 0.0));
            return Some(out);
        }
        _ => {}
    }
    // The companion matrix is already upper Hessenberg: first row -a_k / a0, ones below
    // the diagonal.
    let mut w = Work::zeros(d);
    for k in 1..=d {
        w[(1, k)] = -a[k] / a[0];
        if !w[(1, k)].is_finite() {
            return None;
        }
    }
    for k in 2..=d {
        w[(k, k - 1)] = 1.0;
    }
    balance(&mut w);
    hqr(&mut w, &mut out)?;
    Some(out)
}

/// The eigenvalues of the square matrix `m` (rows), or `None` when an entry is not finite,
/// the matrix is not square or the iteration fails.
pub fn eigenvalues(m: &[Vec<f64>]) -> Option<Eigenvalues> {
    let n = m.len();
    let mut out = Eigenvalues::new();
    if n == 0 {
        return Some(out);
    }
    let mut w = Work::zeros(n);
    for (i, row) in m.iter().enumerate() {
        if row.len() != n {
            return None;
        }
        for (j, &v) in row.iter().enumerate() {
            if !v.is_finite() {
                return None;
            }
            w[(i + 1, j + 1)] = v;
        }
    }
    balance(&mut w);
    hessenberg(&mut w);
    hqr(&mut w, &mut out)?;
    Some(out)
}

/// The largest real part of a root of the polynomial (highest power first); `None` as in
/// [`poly_roots`]; -inf for a constant.
pub fn poly_spectral_abscissa(a: &[f64]) -> Option<f64> {
    poly_roots(a).map(|r| r.iter().map(|z| z.0).fold(f64::NEG_INFINITY, f64::max))
}

/// EISPACK `balanc`: scales rows and columns by powers of two so that their norms are
/// comparable, which makes the eigenvalues of badly scaled matrices (companions of
/// polynomials with widely spread roots) accurate. Bounded: each pass changes an exponent
/// by at least one, and the exponents of finite numbers are bounded.
fn balance(a: &mut Work) {
    const RADIX: f64 = 2.0;
    let n = a.n;
    let sqrdx = RADIX * RADIX;
    // Each pass that changes something moves some scale factor by a power of two; finite
    // doubles allow about 2100 such moves per row, so this cap is never reached on finite
    // input and only guards the loop.
    for _pass in 0..4 * 2100 {
        let mut done = true;
        for i in 1..=n {
            let (mut r, mut c) = (0.0f64, 0.0f64);
            for j in 1..=n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c != 0.0 && r != 0.0 && c.is_finite() && r.is_finite() {
                let mut g = r / RADIX;
                let mut f = 1.0;
                let s = c + r;
                while c < g && f < 1e300 {
                    f *= RADIX;
                    c *= sqrdx;
                }
                g = r * RADIX;
                while c > g && f > 1e-300 {
                    f /= RADIX;
                    c /= sqrdx;
                }
                if (c + r) / f < 0.95 * s {
                    done = false;
                    let g = 1.0 / f;
                    for j in 1..=n {
                        a[(i, j)] *= g;
                    }
                    for j in 1..=n {
                        a[(j, i)] *= f;
                    }
                }
            }
        }
        if done {
            return;
        }
    }
}

/// EISPACK `elmhes`: reduction to upper Hessenberg form by elementary similarity
/// transformations with partial pivoting.
fn hessenberg(a: &mut Work) {
    let n = a.n;
    for m in 2..n {
        let mut x = 0.0f64;
        let mut i = m;
        for j in m..=n {
            if a[(j, m - 1)].abs() > x.abs() {
                x = a[(j, m - 1)];
                i = j;
            }
        }
        if i != m {
            for j in (m - 1)..=n {
                let t = a[(i, j)];
                a[(i, j)] = a[(m, j)];
                a[(m, j)] = t;
            }
            for j in 1..=n {
                let t = a[(j, i)];
                a[(j, i)] = a[(j, m)];
                a[(j, m)] = t;
            }
        }
        if x != 0.0 {
            for i in (m + 1)..=n {
                let mut y = a[(i, m - 1)];
                if y != 0.0 {
                    y /= x;
                    a[(i, m - 1)] = y;
                    for j in m..=n {
                        a[(i, j)] -= y * a[(m, j)];
                    }
                    for j in 1..=n {
                        a[(j, m)] += y * a[(j, i)];
                    }
                }
            }
        }
    }
    // The multipliers stored below the subdiagonal are not part of the Hessenberg matrix.
    for i in 3..=n {
        for j in 1..(i - 1) {
            a[(i, j)] = 0.0;
        }
    }
}

fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 { a.abs() } else { -a.abs() }
}

/// EISPACK `hqr`: all eigenvalues of an upper Hessenberg matrix by Francis' double-shift
/// QR, deflating one or two at a time. `None` when an eigenvalue needs more than
/// [`MAX_SWEEPS`] sweeps or a non-finite value appears.
fn hqr(a: &mut Work, out: &mut Eigenvalues) -> Option<()> {
    let n = a.n;
    let mut wr = [0.0f64; MAX_DIM + 1];
    let mut wi = [0.0f64; MAX_DIM + 1];
    let mut wr_heap;
    let mut wi_heap;
    let (wr, wi): (&mut [f64], &mut [f64]) = if n <= MAX_DIM {
        (&mut wr[..], &mut wi[..])
    } else {
        wr_heap = vec![0.0; n + 1];
        wi_heap = vec![0.0; n + 1];
        (&mut wr_heap[..], &mut wi_heap[..])
    };
    let mut anorm = 0.0;
    for i in 1..=n {
        for j in i.saturating_sub(1).max(1)..=n {
            anorm += a[(i, j)].abs();
        }
    }
    if !anorm.is_finite() {
        return None;
    }
    let mut nn = n;
    let mut t = 0.0;
    while nn >= 1 {
        let mut its = 0;
        loop {
            let mut l = nn;
            while l >= 2 {
                let mut s = a[(l - 1, l - 1)].abs() + a[(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[(l, l - 1)].abs() + s == s {
                    a[(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[(nn, nn)];
            if l == nn {
                wr[nn] = x + t;
                wi[nn] = 0.0;
                nn -= 1;
                break;
            }
            let mut y = a[(nn - 1, nn - 1)];
            let mut w = a[(nn, nn - 1)] * a[(nn - 1, nn)];
            if l == nn - 1 {
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let mut z = q.abs().sqrt();
                x += t;
                if q >= 0.0 {
                    z = p + sign(z, p);
                    wr[nn - 1] = x + z;
                    wr[nn] = x + z;
                    if z != 0.0 {
                        wr[nn] = x - w / z;
                    }
                    wi[nn - 1] = 0.0;
                    wi[nn] = 0.0;
                } else {
                    wr[nn - 1] = x + p;
                    wr[nn] = x + p;
                    wi[nn - 1] = -z;
                    wi[nn] = z;
                }
                nn = nn.saturating_sub(2);
                break;
            }
            if its >= MAX_SWEEPS {
                return None;
            }
            if its == 10 || its == 20 || its == 40 {
                // Exceptional shift.
                t += x;
                for i in 1..=nn {
                    a[(i, i)] -= x;
                }
                let s = a[(nn, nn - 1)].abs() + a[(nn - 1, nn - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            let (mut p, mut q, mut r);
            let mut z;
            let mut m = nn - 2;
            loop {
                z = a[(m, m)];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / a[(m + 1, m)] + a[(m, m + 1)];
                q = a[(m + 1, m + 1)] - z - rr - ss;
                r = a[(m + 2, m + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = a[(m, m - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs() * (a[(m - 1, m - 1)].abs() + z.abs() + a[(m + 1, m + 1)].abs());
                if u + v == v {
                    break;
                }
                m -= 1;
            }
            if !(p.is_finite() && q.is_finite() && r.is_finite()) {
                return None;
            }
            for i in (m + 2)..=nn {
                a[(i, i - 2)] = 0.0;
                if i != m + 2 {
                    a[(i, i - 3)] = 0.0;
                }
            }
            for k in m..nn {
                if k != m {
                    p = a[(k, k - 1)];
                    q = a[(k + 1, k - 1)];
                    r = 0.0;
                    if k != nn - 1 {
                        r = a[(k + 2, k - 1)];
                    }
                    x = p.abs() + q.abs() + r.abs();
                    if x != 0.0 {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                let s = sign((p * p + q * q + r * r).sqrt(), p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            a[(k, k - 1)] = -a[(k, k - 1)];
                        }
                    } else {
                        a[(k, k - 1)] = -s * x;
                    }
                    p += s;
                    x = p / s;
                    y = q / s;
                    z = r / s;
                    q /= p;
                    r /= p;
                    for j in k..=nn {
                        let mut pp = a[(k, j)] + q * a[(k + 1, j)];
                        if k != nn - 1 {
                            pp += r * a[(k + 2, j)];
                            a[(k + 2, j)] -= pp * z;
                        }
                        a[(k + 1, j)] -= pp * y;
                        a[(k, j)] -= pp * x;
                    }
                    let mmin = if nn < k + 3 { nn } else { k + 3 };
                    for i in l..=mmin {
                        let mut pp = x * a[(i, k)] + y * a[(i, k + 1)];
                        if k != nn - 1 {
                            pp += z * a[(i, k + 2)];
                            a[(i, k + 2)] -= pp * r;
                        }
                        a[(i, k + 1)] -= pp * q;
                        a[(i, k)] -= pp;
                    }
                }
            }
            if l >= nn - 1 {
                break;
            }
        }
    }
    for i in 1..=n {
        if !(wr[i].is_finite() && wi[i].is_finite()) {
            return None;
        }
        out.push((wr[i], wi[i]));
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Coefficients (highest power first) of prod (s - z) over real roots and conjugate
    /// pairs.
    fn from_roots(real: &[f64], pairs: &[(f64, f64)]) -> Vec<f64> {
        let mut p = vec![1.0];
        let mul = |p: &[f64], f: &[f64]| {
            let mut q = vec![0.0; p.len() + f.len() - 1];
            for (i, a) in p.iter().enumerate() {
                for (j, b) in f.iter().enumerate() {
                    q[i + j] += a * b;
                }
            }
            q
        };
        for &r in real {
            p = mul(&p, &[1.0, -r]);
        }
        for &(re, im) in pairs {
            p = mul(&p, &[1.0, -2.0 * re, re * re + im * im]);
        }
        p
    }

    fn nalgebra_eigs(m: &[Vec<f64>]) -> Vec<(f64, f64)> {
        let n = m.len();
        nalgebra::DMatrix::from_fn(n, n, |i, j| m[i][j])
            .complex_eigenvalues()
            .iter()
            .map(|z| (z.re, z.im))
            .collect()
    }

    /// Each eigenvalue of `a` has a distinct partner in `b` within `tol` (relative to the
    /// spectrum's size).
    fn same_spectrum(a: &[(f64, f64)], b: &[(f64, f64)], tol: f64) -> bool {
        if a.len() != b.len() {
            return false;
        }
        let scale = a.iter().map(|z| z.0.hypot(z.1)).fold(1.0, f64::max);
        let mut used = vec![false; b.len()];
        a.iter().all(|z| {
            let best = (0..b.len()).filter(|&k| !used[k]).min_by(|&i, &j| {
                let di = (b[i].0 - z.0).hypot(b[i].1 - z.1);
                let dj = (b[j].0 - z.0).hypot(b[j].1 - z.1);
                di.total_cmp(&dj)
            });
            match best {
                Some(k) if (b[k].0 - z.0).hypot(b[k].1 - z.1) <= tol * scale => {
                    used[k] = true;
                    true
                }
                _ => false,
            }
        })
    }

    #[test]
    fn roots_of_known_polynomials() {
        let p = from_roots(&[-1.0, -2.0, 3.0], &[(-0.5, 4.0)]);
        let r = poly_roots(&p).unwrap();
        let want = [
            (-1.0, 0.0),
            (-2.0, 0.0),
            (3.0, 0.0),
            (-0.5, 4.0),
            (-0.5, -4.0),
        ];
        assert!(same_spectrum(&r, &want, 1e-12), "{r:?}");
        assert_eq!(
            poly_spectral_abscissa(&p),
            Some(r.iter().map(|z| z.0).fold(f64::MIN, f64::max))
        );
        assert!((poly_spectral_abscissa(&p).unwrap() - 3.0).abs() < 1e-12);
        // The F-16 closed loop's spread: a fast pole near -6019 and a slow pair near the axis.
        let p = from_roots(&[-6019.0, -2.5], &[(-0.0019363, 13.3)]);
        let sa = poly_spectral_abscissa(&p).unwrap();
        assert!((sa + 0.0019363).abs() < 1e-9, "{sa}");
    }

    #[test]
    fn bad_input_gives_none_not_a_hang() {
        assert_eq!(poly_roots(&[0.0, 1.0, 2.0]), None);
        assert_eq!(poly_roots(&[1.0, f64::INFINITY, 2.0]), None);
        assert_eq!(poly_roots(&[1.0, f64::NAN]), None);
        assert_eq!(poly_roots(&[1e-300, 1e300, 1.0]), None);
        assert!(eigenvalues(&[vec![1.0, f64::INFINITY], vec![0.0, 1.0]]).is_none());
        assert!(eigenvalues(&[vec![1.0, 2.0]]).is_none());
        assert_eq!(eigenvalues(&[]).map(|e| e.len()), Some(0));
        assert_eq!(poly_spectral_abscissa(&[2.0]), Some(f64::NEG_INFINITY));
    }

    #[test]
    fn larger_than_the_stack_buffer() {
        let real: Vec<f64> = (1..=20).map(|k| -(k as f64)).collect();
        let p = from_roots(&real, &[]);
        let r = poly_roots(&p).unwrap();
        assert_eq!(r.len(), 20);
        // Wilkinson-like: the roots are ill-conditioned; the abscissa (-1) is not.
        assert!((poly_spectral_abscissa(&p).unwrap() + 1.0).abs() < 1e-6);
    }

    proptest! {
        #[test]
        fn polynomial_roots_match_nalgebra(
            coeffs in proptest::collection::vec(-10.0f64..10.0, 2..10),
            lead in 0.1f64..5.0,
        ) {
            let mut a = vec![lead];
            a.extend(coeffs);
            let d = a.len() - 1;
            let mut c = vec![vec![0.0; d]; d];
            for k in 0..d {
                c[0][k] = -a[k + 1] / a[0];
            }
            for k in 1..d {
                c[k][k - 1] = 1.0;
            }
            let ours = poly_roots(&a).unwrap();
            prop_assert!(same_spectrum(&ours, &nalgebra_eigs(&c), 1e-6), "{a:?}: {ours:?}");
        }

        #[test]
        fn matrix_eigenvalues_match_nalgebra(
            n in 1usize..9,
            entries in proptest::collection::vec(-5.0f64..5.0, 81),
        ) {
            let m: Vec<Vec<f64>> = (0..n).map(|i| entries[i * 9..i * 9 + n].to_vec()).collect();
            let ours = eigenvalues(&m).unwrap();
            prop_assert!(same_spectrum(&ours, &nalgebra_eigs(&m), 1e-7), "{m:?}: {ours:?}");
        }
    }
}
