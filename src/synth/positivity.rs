//! Positivity on Q by interval branch and bound (method.md section 4): consumes an enclosure
//! function (box -> interval) and a point evaluator, produces `Proven`, `Refuted` with a
//! point where the function is <= 0, or `Undecided` past the depth or box limits. Sampling
//! is used only to look for counterexamples, never as a proof.

use crate::cas::interval::{Interval, IntervalBox};

/// The outcome of a positivity question "g(q) > 0 for every q in Q".
#[derive(Clone, Debug, PartialEq)]
pub enum Positivity {
    /// Every sub-box of a subdivision of Q has a positive lower bound; `boxes` is how many
    /// sub-boxes the proof needed.
    Proven {
        /// How many sub-boxes.
        boxes: usize,
    },
    /// g(point) <= value bound `value` (an upper bound of an enclosure of g at the point,
    /// so the point is a rigorous counterexample).
    Refuted {
        /// The counterexample.
        point: Vec<f64>,
        /// The upper bound of g there.
        value: f64,
    },
    /// Neither proven nor refuted within the limits; `point` is where a sub-box stayed
    /// undecided.
    Undecided {
        /// Where.
        point: Vec<f64>,
    },
}

impl Positivity {
    /// Whether it is [`Positivity::Proven`].
    pub fn is_proven(&self) -> bool {
        matches!(self, Positivity::Proven { .. })
    }
}

/// The work budget of the branch and bound (how deep and how many boxes it may go).
#[derive(Clone, Copy, Debug)]
pub struct SearchBudget {
    /// Largest number of bisections along any path.
    pub max_depth: u32,
    /// Largest number of boxes examined.
    pub max_boxes: usize,
}

impl Default for SearchBudget {
    fn default() -> SearchBudget {
        SearchBudget {
            max_depth: 40,
            max_boxes: 20_000,
        }
    }
}

fn point_box(q: &[f64]) -> IntervalBox {
    IntervalBox::new(q.iter().map(|&x| Interval::point(x)).collect())
}

/// Decides g > 0 on `q` with `enclose` (an enclosure of g over a box; must contain every
/// value of g on it; None when the work budget allows no more enclosures, which leaves the
/// question undecided). Vertices and the centre are tried first as counterexamples.
pub fn prove_positive(
    q: &IntervalBox,
    limits: SearchBudget,
    enclose: &dyn Fn(&IntervalBox) -> Option<Interval>,
) -> Positivity {
    let mut probes = q.vertices();
    probes.push(q.midpoint());
    for p in probes {
        let Some(v) = enclose(&point_box(&p)) else {
            return Positivity::Undecided { point: p };
        };
        if v.hi <= 0.0 {
            return Positivity::Refuted {
                point: p,
                value: v.hi,
            };
        }
    }
    let mut stack = vec![(q.clone(), 0u32)];
    let mut boxes = 0usize;
    while let Some((b, depth)) = stack.pop() {
        boxes += 1;
        let mid = b.midpoint();
        let Some(v) = enclose(&b) else {
            return Positivity::Undecided { point: mid };
        };
        if v.lo > 0.0 {
            continue;
        }
        let Some(vm) = enclose(&point_box(&mid)) else {
            return Positivity::Undecided { point: mid };
        };
        if vm.hi <= 0.0 {
            return Positivity::Refuted {
                point: mid,
                value: vm.hi,
            };
        }
        if depth >= limits.max_depth || boxes >= limits.max_boxes || b.max_width() == 0.0 {
            return Positivity::Undecided { point: mid };
        }
        let (l, r) = b.bisect_widest();
        stack.push((r, depth + 1));
        stack.push((l, depth + 1));
    }
    Positivity::Proven { boxes }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q1(lo: f64, hi: f64) -> IntervalBox {
        IntervalBox::new(vec![Interval::new(lo, hi)])
    }

    // g(x) = (x - 1)^2 + c written naively (dependency problem: needs subdivision).
    fn shifted_square(c: f64) -> impl Fn(&IntervalBox) -> Option<Interval> {
        move |b: &IntervalBox| {
            let x = b.0[0];
            Some(x * x - Interval::point(2.0) * x + Interval::point(1.0 + c))
        }
    }

    #[test]
    fn proves_a_positive_function_that_needs_subdivision() {
        let r = prove_positive(
            &q1(0.0, 3.0),
            SearchBudget::default(),
            &shifted_square(0.01),
        );
        assert!(
            matches!(r, Positivity::Proven { boxes } if boxes > 1),
            "{r:?}"
        );
    }

    #[test]
    fn refutes_with_a_real_counterexample() {
        let r = prove_positive(
            &q1(0.0, 3.0),
            SearchBudget::default(),
            &shifted_square(-0.01),
        );
        match r {
            Positivity::Refuted { point, value } => {
                assert!(value <= 0.0);
                assert!((point[0] - 1.0).powi(2) - 0.01 <= 0.0);
            }
            other => panic!("expected a refutation, got {other:?}"),
        }
    }

    #[test]
    fn a_touching_minimum_is_undecided_not_proven() {
        // (x-1)^2 >= 0 with equality at 1, which no bisection of [0, 3] hits exactly
        // before the depth limit ... except that midpoints are dyadic; use [0, 2.9].
        let r = prove_positive(
            &q1(0.1, 2.9),
            SearchBudget {
                max_depth: 12,
                max_boxes: 10_000,
            },
            &shifted_square(0.0),
        );
        assert!(!r.is_proven(), "{r:?}");
    }

    #[test]
    fn a_spent_budget_leaves_the_question_undecided() {
        // The enclosure stops answering after `n` calls (the work budget is spent): the
        // proof that needs subdivision ends undecided, never proven or refuted.
        for n in [0, 1, 3, 5] {
            let calls = std::cell::Cell::new(0);
            let g = shifted_square(0.01);
            let r = prove_positive(&q1(0.0, 3.0), SearchBudget::default(), &|b| {
                calls.set(calls.get() + 1);
                if calls.get() > n { None } else { g(b) }
            });
            assert!(matches!(r, Positivity::Undecided { .. }), "{n}: {r:?}");
            assert_eq!(calls.get(), n + 1);
        }
    }

    #[test]
    fn two_parameter_box() {
        // g = 1 + x*y - 0.5 (x + y) on [0,1]^2 is >= 0.25 ... minimum at corners (0,1),(1,0): 0.5
        let b = IntervalBox::new(vec![Interval::new(0.0, 1.0), Interval::new(0.0, 1.0)]);
        let g = |b: &IntervalBox| {
            let (x, y) = (b.0[0], b.0[1]);
            Some(Interval::point(1.0) + x * y - Interval::point(0.5) * (x + y))
        };
        assert!(prove_positive(&b, SearchBudget::default(), &g).is_proven());
        let h = |b: &IntervalBox| g(b).map(|v| v - Interval::point(0.6));
        assert!(matches!(
            prove_positive(&b, SearchBudget::default(), &h),
            Positivity::Refuted { .. }
        ));
    }
}
