//! The work budget of the synthesis (issue 18 item 6): every stage whose work grows with the
//! model rather than with the text (the T search's interval proofs, the eps regions' grids,
//! the eps optimiser's objective) charges its estimated operations to one [`Work`] meter.
//! Once the budget is spent the meter stays exhausted: every later charge fails, the stages
//! stop doing work (a proof is undecided, a region empty, an objective value infinite) and
//! the synthesis reports [`Exceeded`] instead of whatever those stages returned. The estimate
//! is deterministic (operation counts, not time), so the same spec stops at the same place
//! on every machine.

use std::cell::Cell;

/// The synthesis's default budget, in estimated operations (about one floating-point
/// operation each; an interval operation counts as eight, an exact rational one as
/// twenty): about 20 s of one core on the development machine. The examples spend at most
/// about 5e7 (two_mass); a 12-state chain in three parameters at r = 1 about 5e9.
pub const SYNTH_WORK: u64 = 8_000_000_000;

/// The stages that charge the meter, named as the user knows them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The search for T: interval proofs of the staircase's positivity conditions.
    TSearch,
    /// The admissible eps regions over the grid of Q.
    EpsRegions,
    /// The optimised eps choice's objective over the grid of Q.
    EpsChoice,
}

impl Stage {
    /// What the stage is, in the report's words.
    pub fn describe(self) -> &'static str {
        match self {
            Stage::TSearch => "the search for T (interval proofs of the staircase conditions)",
            Stage::EpsRegions => "the admissible eps regions over the grid of Q",
            Stage::EpsChoice => "the optimised eps choice over the grid of Q",
        }
    }
}

/// Where the budget ran out: the stage that asked for more, the operations it would have
/// reached, and the limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Exceeded {
    /// The stage that asked for more.
    pub stage: Stage,
    /// The operations it would have reached.
    pub reached: u64,
    /// The limit.
    pub limit: u64,
}

/// A work meter; see the module docs.
#[derive(Debug)]
pub struct Work {
    spent: Cell<u64>,
    limit: u64,
    exceeded: Cell<Option<Exceeded>>,
}

impl Default for Work {
    /// A meter with the default budget [`SYNTH_WORK`].
    fn default() -> Work {
        Work::new(SYNTH_WORK)
    }
}

impl Work {
    /// A meter that allows `limit` operations.
    pub fn new(limit: u64) -> Work {
        Work {
            spent: Cell::new(0),
            limit,
            exceeded: Cell::new(None),
        }
    }

    /// Charges `ops` operations to `stage`; false (and the meter exhausted from then on)
    /// when they do not fit. The work is charged before it is done, so a stage that gets
    /// false does not do it.
    pub fn charge(&self, stage: Stage, ops: u64) -> bool {
        if self.exceeded.get().is_some() {
            return false;
        }
        let reached = self.spent.get().saturating_add(ops);
        if reached > self.limit {
            self.exceeded.set(Some(Exceeded {
                stage,
                reached,
                limit: self.limit,
            }));
            return false;
        }
        self.spent.set(reached);
        true
    }

    /// Whether the budget is spent.
    pub fn exhausted(&self) -> bool {
        self.exceeded.get().is_some()
    }

    /// Where the budget ran out, if it did.
    pub fn exceeded(&self) -> Option<Exceeded> {
        self.exceeded.get()
    }

    /// The operations charged so far.
    pub fn spent(&self) -> u64 {
        self.spent.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_charge_that_does_not_fit_exhausts_the_meter_for_good() {
        let w = Work::new(100);
        assert!(w.charge(Stage::TSearch, 60));
        assert!(w.charge(Stage::TSearch, 40));
        assert_eq!(w.spent(), 100);
        assert!(!w.exhausted());
        assert!(!w.charge(Stage::EpsRegions, 1));
        assert_eq!(
            w.exceeded(),
            Some(Exceeded {
                stage: Stage::EpsRegions,
                reached: 101,
                limit: 100
            })
        );
        // Later charges fail, however small, and do not move the record.
        assert!(!w.charge(Stage::TSearch, 0));
        assert_eq!(w.exceeded().map(|e| e.stage), Some(Stage::EpsRegions));
        assert_eq!(w.spent(), 100);
    }

    #[test]
    fn huge_charges_saturate_instead_of_wrapping() {
        let w = Work::new(u64::MAX - 1);
        assert!(w.charge(Stage::EpsChoice, u64::MAX - 1));
        assert!(!w.charge(Stage::EpsChoice, u64::MAX));
        assert_eq!(w.exceeded().map(|e| e.reached), Some(u64::MAX));
    }
}
