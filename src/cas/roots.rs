//! Real roots of a univariate polynomial with rational coefficients, isolated exactly:
//! consumes dense coefficients and a closed rational interval, produces disjoint rational
//! intervals that each hold exactly one root (issue 14 item 10 finds the parameter values
//! where a pair loses controllability this way, instead of sampling between grid points).
//!
//! The square-free part is taken first (`p / gcd(p, p')`), so every root counts once; a
//! Sturm sequence of it counts the distinct roots in a half-open interval `(a, b]` as
//! `V(a) - V(b)` (sign variations, zeros dropped), and bisection at rational midpoints splits
//! an interval until each piece holds one root, then narrows that piece by the sign of the
//! polynomial until both ends round to the same f64 (or the work budget ends).
#![warn(missing_docs)]

use super::rational::Rational;
use std::cmp::Ordering;

/// A real root isolated in `[lo, hi]` (`lo == hi` when the root is that rational).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IsolatedRoot {
    /// The lower end of the isolating interval.
    pub lo: Rational,
    /// The upper end.
    pub hi: Rational,
}

impl IsolatedRoot {
    /// The nearest f64 to the midpoint of the isolating interval (within one rounding step
    /// of the root once the interval is narrowed).
    pub fn to_f64(&self) -> f64 {
        self.midpoint().to_f64()
    }

    /// The midpoint of the isolating interval, exactly: the point that stands for the root.
    pub fn midpoint(&self) -> Rational {
        midpoint(&self.lo, &self.hi)
    }

    /// Whether the root is known exactly (a rational root).
    pub fn is_exact(&self) -> bool {
        self.lo == self.hi
    }
}

/// Dense coefficients, `p[k]` of `x^k`, no trailing zero (empty for the zero polynomial).
type Dense = Vec<Rational>;

/// Counts rational operations against a limit: coefficient growth makes a step's cost
/// vary, so the limit is a bound on work, not a guarantee of time per step.
struct Work {
    left: u64,
}

impl Work {
    fn charge(&mut self, ops: usize) -> Option<()> {
        self.left = self.left.checked_sub(ops as u64)?;
        Some(())
    }
}

fn trim(mut p: Dense) -> Dense {
    while p.last().is_some_and(Rational::is_zero) {
        p.pop();
    }
    p
}

fn midpoint(a: &Rational, b: &Rational) -> Rational {
    &(a + b) * &Rational::new(1, 2)
}

/// p(x) by Horner's rule.
fn eval(p: &[Rational], x: &Rational, work: &mut Work) -> Option<Rational> {
    work.charge(2 * p.len())?;
    let mut acc = Rational::ZERO;
    for c in p.iter().rev() {
        acc = &(&acc * x) + c;
    }
    Some(acc)
}

fn sign(x: &Rational) -> Ordering {
    x.cmp(&Rational::ZERO)
}

fn derivative(p: &[Rational]) -> Dense {
    trim(
        p.iter()
            .enumerate()
            .skip(1)
            .map(|(k, c)| c * &Rational::int(k as i64))
            .collect(),
    )
}

/// p divided by its leading coefficient's absolute value (same signs everywhere, smaller
/// numbers).
fn normalise(p: Dense) -> Option<Dense> {
    let lead = p.last()?.abs();
    let inv = lead.recip()?;
    Some(p.iter().map(|c| c * &inv).collect())
}

/// (quotient, remainder) of a / b, b non-zero.
fn div_rem(a: &[Rational], b: &[Rational], work: &mut Work) -> Option<(Dense, Dense)> {
    let lead_inv = b.last()?.recip()?;
    let mut rem: Dense = a.to_vec();
    if rem.len() < b.len() {
        return Some((Vec::new(), trim(rem)));
    }
    let mut quo = vec![Rational::ZERO; rem.len() - b.len() + 1];
    while rem.len() >= b.len() {
        let shift = rem.len() - b.len();
        let k = rem.last().map(|c| c * &lead_inv)?;
        work.charge(b.len())?;
        for (i, bc) in b.iter().enumerate() {
            rem[shift + i] = &rem[shift + i] - &(&k * bc);
        }
        quo[shift] = k;
        // The leading term cancels exactly.
        rem.pop();
        rem = trim(rem);
    }
    Some((trim(quo), rem))
}

fn gcd(a: &[Rational], b: &[Rational], work: &mut Work) -> Option<Dense> {
    let (mut a, mut b) = (trim(a.to_vec()), trim(b.to_vec()));
    while !b.is_empty() {
        let (_, r) = div_rem(&a, &b, work)?;
        a = b;
        b = match normalise(r.clone()) {
            Some(n) => n,
            None => r,
        };
    }
    Some(a)
}

/// The Sturm sequence of a square-free p: p, p', then minus each remainder.
fn sturm(p: &[Rational], work: &mut Work) -> Option<Vec<Dense>> {
    let mut seq = vec![p.to_vec(), derivative(p)];
    while seq[seq.len() - 1].len() > 1 {
        let (_, r) = div_rem(&seq[seq.len() - 2], &seq[seq.len() - 1], work)?;
        if r.is_empty() {
            break;
        }
        let neg: Dense = r.iter().map(|c| -c).collect();
        seq.push(normalise(neg)?);
    }
    Some(seq)
}

/// Sign variations of the sequence at x, zeros dropped.
fn variations(seq: &[Dense], x: &Rational, work: &mut Work) -> Option<usize> {
    let mut count = 0;
    let mut last = Ordering::Equal;
    for p in seq {
        let s = sign(&eval(p, x, work)?);
        if s == Ordering::Equal {
            continue;
        }
        if last != Ordering::Equal && s != last {
            count += 1;
        }
        last = s;
    }
    Some(count)
}

/// The real roots of `p` (`p[k]` the coefficient of `x^k`) in `[lo, hi]`, in increasing
/// order, each in its own isolating interval; `None` if `p` is zero (every point is a
/// root), `lo > hi`, or the work (about `max_work` rational operations) runs out.
pub fn real_roots_in(
    p: &[Rational],
    lo: &Rational,
    hi: &Rational,
    max_work: u64,
) -> Option<Vec<IsolatedRoot>> {
    real_roots_within(p, lo, hi, max_work, None)
}

/// [`real_roots_in`], each isolating interval narrowed further to at most `width` (when
/// given): a point of it then stands for the root beyond f64 precision, so that values
/// computed exactly there round to the values at the root.
pub fn real_roots_within(
    p: &[Rational],
    lo: &Rational,
    hi: &Rational,
    max_work: u64,
    width: Option<&Rational>,
) -> Option<Vec<IsolatedRoot>> {
    let p = trim(p.to_vec());
    if p.is_empty() || lo > hi {
        return None;
    }
    let mut work = Work { left: max_work };
    if p.len() == 1 {
        return Some(Vec::new());
    }
    let g = gcd(&p, &derivative(&p), &mut work)?;
    let s = if g.len() > 1 {
        div_rem(&p, &g, &mut work)?.0
    } else {
        p
    };
    let seq = sturm(&s, &mut work)?;
    let mut roots = Vec::new();
    if eval(&s, lo, &mut work)?.is_zero() {
        roots.push(IsolatedRoot {
            lo: lo.clone(),
            hi: lo.clone(),
        });
    }
    if lo == hi {
        return Some(roots);
    }
    // Depth-first, left piece first, so the roots come out in increasing order.
    let mut stack = vec![(
        lo.clone(),
        hi.clone(),
        variations(&seq, lo, &mut work)?,
        variations(&seq, hi, &mut work)?,
    )];
    while let Some((a, b, va, vb)) = stack.pop() {
        match va.saturating_sub(vb) {
            0 => {}
            1 => roots.push(narrow(&s, a, b, width, &mut work)?),
            _ => {
                let m = midpoint(&a, &b);
                let vm = variations(&seq, &m, &mut work)?;
                stack.push((m.clone(), b, vm, vb));
                stack.push((a, m, va, vm));
            }
        }
    }
    Some(roots)
}

/// The one root of the square-free `s` in `(a, b]`, narrowed by bisection on the sign of
/// `s` (which changes at the root and nowhere else in the interval) until both ends round
/// to the same f64 and the interval is no wider than `width`.
fn narrow(
    s: &[Rational],
    mut a: Rational,
    mut b: Rational,
    width: Option<&Rational>,
    work: &mut Work,
) -> Option<IsolatedRoot> {
    let at_b = sign(&eval(s, &b, work)?);
    if at_b == Ordering::Equal {
        return Some(IsolatedRoot {
            lo: b.clone(),
            hi: b,
        });
    }
    // 1100 halvings take any pair of f64-sized ends together; the f64 test stops far
    // sooner. A `width` needs as many more as it has bits below the interval's.
    let extra = width.map_or(0, |w| w.bits() + (&b - &a).bits()) as usize;
    for _ in 0..1100 + extra {
        if a.to_f64() == b.to_f64() && width.is_none_or(|w| &b - &a <= *w) {
            break;
        }
        let m = midpoint(&a, &b);
        match sign(&eval(s, &m, work)?) {
            Ordering::Equal => {
                return Some(IsolatedRoot {
                    lo: m.clone(),
                    hi: m,
                });
            }
            side if side == at_b => b = m,
            _ => a = m,
        }
    }
    Some(IsolatedRoot { lo: a, hi: b })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn r(n: i64, d: i64) -> Rational {
        Rational::new(n, d)
    }

    /// Coefficients of prod (x - root_i).
    fn from_roots(roots: &[Rational]) -> Dense {
        let mut p = vec![Rational::ONE];
        for root in roots {
            let mut next = vec![Rational::ZERO; p.len() + 1];
            for (k, c) in p.iter().enumerate() {
                next[k + 1] = &next[k + 1] + c;
                next[k] = &next[k] - &(c * root);
            }
            p = next;
        }
        p
    }

    #[test]
    fn sqrt_two_to_the_last_bit() {
        // x^2 - 2 on [1, 2] and its square (a double root, no sign change).
        let p = vec![r(-2, 1), r(0, 1), r(1, 1)];
        for q in [p.clone(), {
            let mut sq = vec![Rational::ZERO; 5];
            for (i, a) in p.iter().enumerate() {
                for (j, b) in p.iter().enumerate() {
                    sq[i + j] = &sq[i + j] + &(a * b);
                }
            }
            sq
        }] {
            let roots = real_roots_in(&q, &r(1, 1), &r(2, 1), 1 << 24).unwrap();
            assert_eq!(roots.len(), 1);
            assert_eq!(roots[0].to_f64(), std::f64::consts::SQRT_2);
            assert!(
                &roots[0].lo * &roots[0].lo <= r(2, 1) && &roots[0].hi * &roots[0].hi >= r(2, 1)
            );
        }
        // Outside the interval: none; both roots of x^2 - 2 on [-2, 2].
        assert!(
            real_roots_in(&p, &r(3, 2), &r(2, 1), 1 << 24)
                .unwrap()
                .is_empty()
        );
        assert_eq!(
            real_roots_in(&p, &r(-2, 1), &r(2, 1), 1 << 24)
                .unwrap()
                .len(),
            2
        );
    }

    #[test]
    fn roots_at_the_ends_and_degenerate_input() {
        let p = from_roots(&[r(1, 1), r(3, 1)]);
        let roots = real_roots_in(&p, &r(1, 1), &r(3, 1), 1 << 20).unwrap();
        assert_eq!(
            roots,
            vec![
                IsolatedRoot {
                    lo: r(1, 1),
                    hi: r(1, 1)
                },
                IsolatedRoot {
                    lo: r(3, 1),
                    hi: r(3, 1)
                }
            ]
        );
        assert!(real_roots_in(&[], &r(0, 1), &r(1, 1), 1 << 20).is_none());
        assert!(real_roots_in(&p, &r(2, 1), &r(1, 1), 1 << 20).is_none());
        assert!(
            real_roots_in(&[r(5, 1)], &r(0, 1), &r(1, 1), 1 << 20)
                .unwrap()
                .is_empty()
        );
        // A budget too small for the work is an honest None, not a wrong answer.
        let wide = from_roots(&(1..=12).map(|k| r(k, 7)).collect::<Vec<_>>());
        assert!(real_roots_in(&wide, &r(0, 1), &r(2, 1), 50).is_none());
    }

    #[test]
    fn narrowed_beyond_f64() {
        let p = vec![r(-2, 1), r(0, 1), r(1, 1)];
        let w = Rational::new(1, 1 << 62).pow(4).unwrap();
        let roots = real_roots_within(&p, &r(1, 1), &r(2, 1), 1 << 24, Some(&w)).unwrap();
        let x = &roots[0].lo;
        assert!(&roots[0].hi - x <= w);
        // x^2 - 2 at that end is below 2^-240 in magnitude.
        let residue = (&(x * x) - &r(2, 1)).abs();
        assert!(residue <= &w * &r(4, 1), "{residue}");
        assert_eq!(roots[0].to_f64(), std::f64::consts::SQRT_2);
    }

    #[test]
    fn close_roots_are_separated() {
        // Two roots 1e-12 apart and a third far away.
        let roots = [r(1, 1), &r(1, 1) + &r(1, 1_000_000_000_000), r(5, 1)];
        let found = real_roots_in(&from_roots(&roots), &r(0, 1), &r(4, 1), 1 << 24).unwrap();
        assert_eq!(found.len(), 2);
        for (f, t) in found.iter().zip(&roots) {
            assert!(f.lo <= *t && *t <= f.hi);
        }
    }

    proptest! {
        /// Random products of (x - root) with repeated roots: every distinct root in the
        /// interval is found once, in order, inside its isolating interval, and nothing else.
        #[test]
        fn finds_every_root_once(
            picks in proptest::collection::vec((-40i64..40, 1i64..9, 1usize..3), 1..7),
            lo in -6i64..0,
            hi in 0i64..6,
        ) {
            let mut roots = Vec::new();
            for (n, d, mult) in &picks {
                for _ in 0..*mult {
                    roots.push(r(*n, *d));
                }
            }
            let p = from_roots(&roots);
            let (lo, hi) = (r(lo, 1), r(hi, 1));
            let found = real_roots_in(&p, &lo, &hi, 1 << 26).unwrap();
            let mut expected: Vec<Rational> =
                roots.iter().filter(|x| **x >= lo && **x <= hi).cloned().collect();
            expected.sort();
            expected.dedup();
            prop_assert_eq!(found.len(), expected.len());
            for (f, t) in found.iter().zip(&expected) {
                prop_assert!(f.lo <= *t && *t <= f.hi, "{:?} does not hold {}", f, t);
                prop_assert!((f.to_f64() - t.to_f64()).abs() <= 1e-15 * t.to_f64().abs().max(1.0));
            }
        }

        /// Irrational roots: x^2 - k for a non-square k, scaled and shifted.
        #[test]
        fn irrational_roots_round_right(k in 2i64..500, shift in -5i64..5) {
            prop_assume!((k as f64).sqrt().fract() != 0.0);
            // (x - shift)^2 - k
            let p = vec![r(shift * shift - k, 1), r(-2 * shift, 1), r(1, 1)];
            let found = real_roots_in(&p, &r(-100, 1), &r(100, 1), 1 << 24).unwrap();
            prop_assert_eq!(found.len(), 2);
            let s = (k as f64).sqrt();
            prop_assert!((found[0].to_f64() - (shift as f64 - s)).abs() <= 1e-13);
            prop_assert!((found[1].to_f64() - (shift as f64 + s)).abs() <= 1e-13);
        }
    }
}
