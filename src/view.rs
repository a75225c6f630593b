//! The view layer (issue 15 item 4): sections of the JSON documents robc writes, as typed
//! `Serialize` structs built from the stages' results, instead of `serde_json::Value`s
//! assembled by hand in each stage. A view holds exactly the fields of its section, with
//! the same names and values: objects serialise through `serde_json::Value`, whose maps
//! keep their keys sorted, so the document is the same byte for byte whatever the field
//! order here (tests/json_documents.rs holds it as reviewed snapshots).
//!
//! Numbers are plain `f64`: a non-finite one serialises as `null`, as the hand-built
//! documents had it. A point of Q is an object from parameter name to value ([`Point`]).
//!
//! So far: the design ([`Synthesis`], whose fields are top-level fields of the document),
//! the certificate ([`Verification`]), the sampled-data certificate ([`Sampled`]) and the
//! actuator-limit checks ([`ScenarioLimits`]).
#![warn(missing_docs)]

use serde::Serialize;
use std::collections::BTreeMap;

/// A point of the box Q: each uncertain parameter's name with its value.
pub type Point = BTreeMap<String, f64>;

/// The point `q` of Q under the parameters' `names`.
pub fn point(names: &[String], q: &[f64]) -> Point {
    names.iter().cloned().zip(q.iter().copied()).collect()
}

/// The design's fields of `robc compile --emit json` (method.md sections 4, 5 and 8), merged
/// into the top level of the document.
#[derive(Clone, Debug, Serialize)]
pub struct Synthesis {
    /// T, row by row, as f64.
    pub t: Vec<Vec<f64>>,
    /// The columns of A** T that form the staircase.
    pub staircase_columns: Vec<usize>,
    /// The degree of the staircase's core.
    pub core_degree: usize,
    /// Per step, the admissible eps intervals (lo, hi); hi is null when unbounded.
    pub eps_regions: Vec<Vec<(f64, Option<f64>)>>,
    /// The chosen eps of each step.
    pub eps: Vec<f64>,
    /// How each eps was chosen.
    pub eps_rules: Vec<String>,
    /// The gains f: integral gains first, then state gains.
    pub gains: Vec<f64>,
    /// The exact rationals of the gains when the design knows them (null otherwise): the
    /// floats in `gains` are their nearest f64s.
    pub gains_exact: Option<Vec<String>>,
    /// The control law u = ... in the spec's names.
    pub control_law: String,
    /// The grid estimate of the worst spectral abscissa and where.
    pub margin: Margin,
    /// What the limit-aware eps search did; absent when it did not run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit_search: Option<String>,
}

/// The design's margin: the worst spectral abscissa over the grid, and where.
#[derive(Clone, Debug, Serialize)]
pub struct Margin {
    /// The largest real part of a closed-loop eigenvalue on the grid.
    pub worst_spectral_abscissa: f64,
    /// Where.
    pub at: Point,
}

/// The "verification" object of `robc compile --emit json` (method.md section 6): the
/// eigenvalue sweep's worst points and the interval proof.
#[derive(Clone, Debug, Serialize)]
pub struct Verification {
    /// Whether the interval proof succeeded: the closed loop is Hurwitz for every q in Q.
    pub certified: bool,
    /// The largest real part of a closed-loop eigenvalue over the grid.
    pub worst_spectral_abscissa: f64,
    /// Where it is attained.
    pub worst_at: Point,
    /// The smallest damping ratio over the grid.
    pub min_damping_ratio: f64,
    /// Where it is attained.
    pub damping_at: Point,
    /// The size of the grid swept.
    pub grid_points: usize,
    /// What the interval proof found.
    pub proof: VerificationProof,
}

/// The outcome of the interval proof over Q, tagged by `result`.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "result", rename_all = "lowercase")]
pub enum VerificationProof {
    /// Hurwitz on every box of a subdivision of Q.
    Proven {
        /// `lienard-chipart-symbolic` or `kharitonov`.
        method: &'static str,
        /// How many boxes the subdivision has.
        boxes: usize,
    },
    /// A closed-loop eigenvalue in the closed right half plane at `at`.
    Counterexample {
        /// The point of Q.
        at: Point,
        /// The spectral abscissa there.
        abscissa: f64,
        /// `exact Routh test` or `interval Routh test`.
        confirmed_by: &'static str,
    },
    /// Not decided within the limits.
    Undecided {
        /// Where the proof stopped.
        at: Point,
        /// Why.
        reason: String,
    },
}

/// The "sampled" object of `robc compile --emit json` (method.md section 6a): the
/// sampled-data certificate at the declared rate and the largest certified period (every
/// time in seconds; null where the spec declares no rate or nothing was found).
#[derive(Clone, Debug, Serialize)]
pub struct Sampled {
    /// The declared sample period.
    pub period: Option<f64>,
    /// The declared delay in samples (0 without a rate).
    pub delay: usize,
    /// Whether the sampled loop is proven Schur stable on Q at the declared rate.
    pub certified: Option<bool>,
    /// The worst discrete spectral radius over Q, at the declared period or, without a
    /// rate, at the largest certified period.
    pub worst_spectral_radius: Option<f64>,
    /// Where that radius is attained.
    pub worst_at: Option<Point>,
    /// The largest period at which the proof holds, at `delay`.
    pub max_certified_period: Option<f64>,
    /// The first period the screening grid finds unstable.
    pub unstable_period: Option<f64>,
    /// The proof at the declared period.
    pub proof: Option<SampledProof>,
}

/// The outcome of the sampled-data proof at the declared period, tagged by `result`.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "result", rename_all = "lowercase")]
pub enum SampledProof {
    /// Proven on a subdivision of Q.
    Proven {
        /// How many boxes the subdivision has.
        boxes: usize,
    },
    /// The loop diverges at `at`.
    Counterexample {
        /// The point of Q.
        at: Point,
        /// The discrete spectral radius there (>= 1).
        radius: f64,
    },
    /// Not decided within the limits.
    Undecided {
        /// Where the proof stopped.
        at: Point,
        /// Why.
        reason: String,
    },
}

/// One limited scenario in the "limits" array of `robc compile --emit json`.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioLimits {
    /// The scenario's name.
    pub scenario: String,
    /// Whether every run keeps every limited state strictly inside its bounds.
    pub within: bool,
    /// One entry per run and limited state.
    pub runs: Vec<LimitRun>,
}

/// One run's peaks against one limited state's bounds, in SI units of the state (an
/// absent bound is null).
#[derive(Clone, Debug, Serialize)]
pub struct LimitRun {
    /// The run's label (`CLa=1.5`).
    pub run: String,
    /// The limited state's name.
    pub state: String,
    /// Peak |x| of the unlimited response.
    pub peak: f64,
    /// The position bound on the side of the peak.
    pub bound: f64,
    /// Peak |dx/dt|.
    pub peak_rate: f64,
    /// The rate bound.
    pub rate_bound: f64,
    /// Whether both peaks stay strictly inside their bounds.
    pub within: bool,
}

/// A view as the JSON value the documents embed. Views hold strings, numbers, options,
/// vectors and string-keyed maps, which always serialise.
pub fn to_value<T: Serialize>(view: &T) -> serde_json::Value {
    serde_json::to_value(view).unwrap_or(serde_json::Value::Null)
}
