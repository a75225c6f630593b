//! The box Q of the uncertain parameters (method.md section 2: q ranges over a box), in the
//! three views the stages need: the exact ends, their nearest f64s (grids, screens,
//! reported points) and an interval box that encloses the exact one (every "for all q"
//! proof). Built once, from the derivation ([`crate::derive::Derivation::param_box`]), so
//! that synthesis and both certificates work on the same box.

use crate::cas::Rational;
use crate::cas::interval::IntervalBox;
use crate::numeric::math;

/// The box Q: each uncertain parameter's name and interval. A parameter held at its
/// nominal value (one that does not enter A**, issue 18 item 7) has an interval of one
/// point.
#[derive(Clone, Debug)]
pub struct ParamBox {
    /// The parameters' names.
    pub names: Vec<String>,
    /// The nearest f64s of the lower ends, one per parameter.
    pub lo: Vec<f64>,
    /// The nearest f64s of the upper ends.
    pub hi: Vec<f64>,
    /// The exact ends.
    exact: Vec<(Rational, Rational)>,
}

impl ParamBox {
    /// The box with these exact ends (`min <= max` for each parameter).
    pub fn new(names: Vec<String>, exact: Vec<(Rational, Rational)>) -> ParamBox {
        let (lo, hi) = exact.iter().map(|(a, b)| (a.to_f64(), b.to_f64())).unzip();
        ParamBox {
            names,
            lo,
            hi,
            exact,
        }
    }

    /// The box whose ends are exactly these finite f64s (hand-built boxes of tests and
    /// benches). A non-finite end is an empty interval view: no proof can succeed on it.
    pub fn from_f64(names: Vec<String>, lo: Vec<f64>, hi: Vec<f64>) -> ParamBox {
        let exact = |x: f64| Rational::from_f64(x).unwrap_or(Rational::ZERO);
        let ends = lo
            .iter()
            .zip(&hi)
            .map(|(&a, &b)| (exact(a), exact(b)))
            .collect();
        ParamBox {
            names,
            lo,
            hi,
            exact: ends,
        }
    }

    /// The number of parameters.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    /// The exact ends, one (min, max) per parameter.
    pub fn exact(&self) -> &[(Rational, Rational)] {
        &self.exact
    }

    /// Q as intervals: each exact end enclosed by outward rounding (a point interval where
    /// it is an f64), so that the box contains the exact one.
    pub fn interval(&self) -> IntervalBox {
        IntervalBox::new(
            self.exact
                .iter()
                .map(|(a, b)| a.to_interval().hull(b.to_interval()))
                .collect(),
        )
    }

    /// A tensor grid with `per_dim` points per parameter (vertices included, `per_dim >= 2`),
    /// in lexicographic order.
    /// A parameter whose interval is one point (held at its nominal value) has one level.
    pub fn grid(&self, per_dim: usize) -> Vec<Vec<f64>> {
        let per_dim = per_dim.max(2);
        let d = self.dim();
        let levels: Vec<usize> = (0..d)
            .map(|p| if self.lo[p] == self.hi[p] { 1 } else { per_dim })
            .collect();
        let total: usize = levels.iter().product();
        (0..total)
            .map(|mut idx| {
                (0..d)
                    .map(|p| {
                        let k = levels[p];
                        let i = idx % k;
                        idx /= k;
                        if k == 1 {
                            return self.lo[p];
                        }
                        let t = i as f64 / (k - 1) as f64;
                        self.lo[p] + t * (self.hi[p] - self.lo[p])
                    })
                    .collect()
            })
            .collect()
    }

    /// Points per dimension so that a grid has at most about `budget` points (counting only
    /// the parameters whose interval is not one point).
    pub fn per_dim_for(&self, budget: usize) -> usize {
        let d = (0..self.dim())
            .filter(|&p| self.lo[p] != self.hi[p])
            .count()
            .max(1) as f64;
        (math::powf(budget as f64, 1.0 / d).floor() as usize).max(2)
    }

    /// Clamps a point into Q (its f64 view).
    pub fn clamp(&self, q: &mut [f64]) {
        for (p, x) in q.iter_mut().enumerate() {
            *x = x.clamp(self.lo[p], self.hi[p]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The interval view encloses the exact ends tightly: a point where the end is an f64,
    /// one rounding step either side of the nearest f64 otherwise; the f64 view is the
    /// nearest f64.
    #[test]
    fn the_views_agree_with_the_exact_ends() {
        let tenth = Rational::new(1, 10);
        let q = ParamBox::new(
            vec!["a".into(), "b".into()],
            vec![
                (tenth.clone(), Rational::new(3, 2)),
                (Rational::new(-2, 1), tenth),
            ],
        );
        assert_eq!(q.lo, vec![0.1, -2.0]);
        assert_eq!(q.hi, vec![1.5, 0.1]);
        let b = q.interval();
        let (a, c) = (b.0[0], b.0[1]);
        assert!(a.lo < 0.1 && 0.1 <= a.hi && a.hi == 1.5, "{a:?}");
        assert!(c.lo == -2.0 && c.lo < c.hi && c.hi >= 0.1 && c.hi < 0.1f64.next_up().next_up());
        // Exact f64 ends give exact views.
        let e = ParamBox::from_f64(vec!["x".into()], vec![1.5], vec![6.0]);
        assert_eq!(e.exact()[0], (Rational::new(3, 2), Rational::new(6, 1)));
        let i = e.interval().0[0];
        assert_eq!((i.lo, i.hi), (1.5, 6.0));
    }
}
