//! The interner of symbols and atoms: consumes names and non-polynomial subexpressions,
//! produces [`Var`] ids, and implements everything that needs to know what a variable
//! means: division, roots, elementary functions (with exact constant folding),
//! differentiation through atoms by the chain rule, substitution, evaluation in f64 and
//! intervals, and the printers (method.md sections 3 and 7).

use super::interval::{DomainError, Interval};
use super::poly::{Mono, Poly, Var};
use super::rational::Rational;
use crate::ir::Func;
use crate::numeric::math;
use crate::numeric::sort::CompactSort;
use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::fmt;

/// A non-polynomial subexpression kept as a variable.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Atom {
    /// An elementary function of polynomial arguments (`sqrt` is a [`Atom::Root`]).
    Func(Func, Vec<Poly>),
    /// `P^(1/k)`. `k >= 2` is a root; `k == 1` is `P` kept opaque: with negative exponents
    /// a denominator (`1/(1 + q)` is `Root(1 + q, 1)^-1`), with positive ones a large shared
    /// subexpression ([`Context::share`]).
    Root(Poly, u32),
}

/// What a variable is.
#[derive(Clone, Debug)]
pub enum VarKind {
    /// A plain symbol, with its name.
    Symbol(String),
    /// An atom: a function, root or reciprocal that the polynomial arithmetic treats as a variable.
    Atom(Atom),
}

#[derive(Clone, Debug)]
struct VarInfo {
    kind: VarKind,
    /// Known to be > 0 everywhere it is evaluated (used to simplify sqrt(U^2) to U).
    positive: bool,
    /// The atom this one was derived from (by differentiation or substitution), so that
    /// errors found on it can be traced back to the source expression.
    parent: Option<Var>,
    /// The plain symbols it depends on, ascending (itself for a symbol): an atom's are
    /// the union of its arguments', formed once when it is interned, so that
    /// [`Context::depends_on`] does not walk a shared subexpression once per path to it.
    deps: Box<[u32]>,
}

/// Errors of the algebra. The CAS has no spans: callers attach them.
#[derive(Clone, Debug, PartialEq)]
pub enum CasError {
    /// Division by an expression that is identically zero.
    DivisionByZero,
    /// A function applied to a constant outside its domain (sqrt(-1), log(0), ...).
    Domain(Func, DomainError),
    /// `a ^ b` where `b` is not a constant rational.
    NonConstantExponent,
    /// An exponent too large to expand.
    ExponentTooLarge,
}

impl fmt::Display for CasError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CasError::DivisionByZero => {
                f.write_str("division by an expression that is identically zero")
            }
            CasError::Domain(func, e) => write!(f, "{}: {e}", func.name()),
            CasError::NonConstantExponent => {
                f.write_str("an exponent must be a constant rational number")
            }
            CasError::ExponentTooLarge => f.write_str("an exponent is too large to expand"),
        }
    }
}

impl std::error::Error for CasError {}

/// `m` with the exponent of its `i`-th factor lowered by one (the factor dropped at 1).
fn without_one(m: &Mono, i: usize) -> Mono {
    let mut rest = Mono::new();
    for (j, &(u, k)) in m.iter().enumerate() {
        if j != i {
            rest.push((u, k));
        } else if k != 1 {
            rest.push((u, k - 1));
        }
    }
    rest
}

/// The printed form of each (variable, style) met in one call of the printer.
type PrintMemo = HashMap<(Var, Style), String>;

/// Characters of a whole printed form that messages and the report show
/// ([`Context::print_brief`]).
pub const PRINT_BRIEF: usize = 2000;

/// Characters of an atom's argument printed before the rest is elided as ` ...`.
pub const PRINT_ARGUMENT: usize = 400;

/// `s`, or its first [`PRINT_ARGUMENT`] characters followed by ` ...`.
fn elide(mut s: String) -> String {
    if s.len() > PRINT_ARGUMENT {
        s.truncate(char_floor(&s, PRINT_ARGUMENT));
        s.push_str(" ...");
    }
    s
}

/// The largest char boundary of `s` at or below byte `i` (where a printed form is cut).
fn char_floor(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Sort key of a term for printing: (-degree, factor names, monomial, coefficient).
type PrintKey<'a> = (i64, Vec<(String, i32)>, &'a Mono, &'a Rational);

/// Largest integer exponent expanded symbolically.
pub const MAX_EXPONENT: i64 = 64;

/// Terms above which a let's value, an atom's derivative or a substituted shared
/// subexpression is kept as one opaque atom ([`Context::share`]) instead of expanded
/// into its users (issue 18 item 5). Above the examples' expressions, so their reports
/// are unchanged; each atom's polynomial stays small, so that many of them (a long chain
/// of lets makes thousands) fit in memory: at 128 terms and 4096 products, a chain of 30
/// random lets reached 16 GB.
pub const SHARE_TERMS: usize = 32;

/// Term products above which [`Context::mul`] and [`Context::powi`] keep their operands
/// opaque: the expanded product of nested shared subexpressions grows exponentially with
/// the nesting, `(a + q)^2` ten levels deep is a polynomial of degree 1024.
pub const SHARE_PRODUCT: usize = 256;

/// Bits of numerator and denominator beyond which [`Context::eval_exact`] gives up.
pub const EXACT_BITS: u64 = 1 << 16;

/// Printer styles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Style {
    /// `-C_La*rho*S*U/(2*m)`.
    Plain,
    /// A Rust f64 expression: `-0.5 * c_la * rho * s * u / m`.
    Rust,
    /// LaTeX: `-\frac{C_{La} \rho S U}{2 m}`.
    Latex,
    /// Like `Plain` with coefficients as decimals to 6 significant digits (for reports;
    /// not exact): `0.27197*CLa + 20.5031`.
    Decimal,
}

/// The interner and the operations that need to know what variables mean.
#[derive(Clone, Debug, Default)]
pub struct Context {
    vars: Vec<VarInfo>,
    atoms: HashMap<Atom, Var>,
    symbols: HashMap<String, Var>,
    /// Printed forms of the variables met by [`Context::print`] (whose names are the
    /// symbols' own): an atom is immutable once interned, so its text is too, and a
    /// report that prints many entries sharing deep atoms prints each atom once.
    printed: RefCell<PrintMemo>,
    /// d w / d v of every atom w differentiated so far, per variable v: an atom never
    /// changes once interned, so neither does its derivative, and the many polynomials of
    /// one model (the entries of A, the basis functions of A** and their gradients) share
    /// their atoms' derivatives instead of forming them once per call.
    derivatives: HashMap<Var, HashMap<Var, Poly>>,
}

impl Context {
    /// An empty context.
    pub fn new() -> Context {
        Context::default()
    }

    /// Number of interned variables (ids are `0..len`).
    pub fn len(&self) -> usize {
        self.vars.len()
    }

    /// Whether nothing has been interned yet.
    pub fn is_empty(&self) -> bool {
        self.vars.is_empty()
    }

    /// Interns a plain symbol.
    pub fn symbol(&mut self, name: &str) -> Var {
        if let Some(&v) = self.symbols.get(name) {
            return v;
        }
        let v = Var(self.vars.len() as u32);
        self.vars.push(VarInfo {
            kind: VarKind::Symbol(name.to_string()),
            positive: false,
            parent: None,
            deps: Box::new([v.0]),
        });
        self.symbols.insert(name.to_string(), v);
        v
    }

    /// Looks up a symbol without interning it.
    pub fn lookup(&self, name: &str) -> Option<Var> {
        self.symbols.get(name).copied()
    }

    /// Declares that `v` is positive wherever it is evaluated (a constant with a positive
    /// value, a parameter whose interval is positive).
    pub fn set_positive(&mut self, v: Var, positive: bool) {
        self.vars[v.index()].positive = positive;
    }

    /// Whether `v` was marked positive (see [`Context::set_positive`]).
    pub fn is_positive(&self, v: Var) -> bool {
        self.vars[v.index()].positive
    }

    /// Whether `v` is a symbol or an atom, and which.
    pub fn kind(&self, v: Var) -> &VarKind {
        &self.vars[v.index()].kind
    }

    /// The symbol's name, or `None` for an atom.
    pub fn symbol_name(&self, v: Var) -> Option<&str> {
        match &self.vars[v.index()].kind {
            VarKind::Symbol(s) => Some(s),
            VarKind::Atom(_) => None,
        }
    }

    /// The atom `v` stands for, or `None` for a symbol.
    pub fn atom(&self, v: Var) -> Option<&Atom> {
        match &self.vars[v.index()].kind {
            VarKind::Atom(a) => Some(a),
            VarKind::Symbol(_) => None,
        }
    }

    fn intern_atom(&mut self, a: Atom) -> Var {
        if let Some(&v) = self.atoms.get(&a) {
            return v;
        }
        let positive = match &a {
            Atom::Root(p, k) => *k >= 2 && self.poly_positive(p),
            Atom::Func(Func::Exp, _) => true,
            _ => false,
        };
        let mut deps: Vec<u32> = Vec::new();
        let args: &[Poly] = match &a {
            Atom::Func(_, args) => args,
            Atom::Root(p, _) => std::slice::from_ref(p),
        };
        for p in args {
            for w in p.vars() {
                deps.extend_from_slice(&self.vars[w.index()].deps);
            }
        }
        deps.compact_sort();
        deps.dedup();
        let v = Var(self.vars.len() as u32);
        self.vars.push(VarInfo {
            kind: VarKind::Atom(a.clone()),
            positive,
            parent: None,
            deps: deps.into(),
        });
        self.atoms.insert(a, v);
        v
    }

    /// A sufficient test: every coefficient positive and every variable positive.
    fn poly_positive(&self, p: &Poly) -> bool {
        !p.is_zero()
            && p.terms().iter().all(|(m, c)| {
                !c.is_negative() && m.iter().all(|&(v, e)| e % 2 == 0 || self.is_positive(v))
            })
    }

    /// `1 / p`: a single term is inverted exactly (negative exponents); otherwise the
    /// polynomial is made monic in its first term and kept as an atom.
    pub fn recip(&mut self, p: &Poly) -> Result<Poly, CasError> {
        if p.is_zero() {
            return Err(CasError::DivisionByZero);
        }
        if let Some((m, c)) = p.as_term() {
            let inv: Mono = m.iter().map(|&(v, e)| (v, -e)).collect();
            let ci = c.recip().ok_or(CasError::DivisionByZero)?;
            return Ok(Poly::term(inv, ci));
        }
        // p = c * p1 with p1's first coefficient 1, so 1/p = (1/c) * Root(p1, 1)^-1.
        let c = p.terms()[0].1.clone();
        let ci = c.recip().ok_or(CasError::DivisionByZero)?;
        let p1 = p.scale(&ci);
        let v = self.intern_atom(Atom::Root(p1, 1));
        Ok(Poly::var_pow(v, -1).scale(&ci))
    }

    /// `a / b`: `a` times the reciprocal of `b` (see [`Context::recip`]).
    pub fn div(&mut self, a: &Poly, b: &Poly) -> Result<Poly, CasError> {
        Ok(a.mul(&self.recip(b)?))
    }

    /// `p` itself when it has at most [`SHARE_TERMS`] terms, otherwise the opaque atom
    /// `Root(p, 1)` (see `Context::opaque`). Users of `p` then hold one variable: a subexpression used in many
    /// places is stored once, differentiated once and evaluated once (issue 18 item 5).
    pub fn share(&mut self, p: Poly) -> Poly {
        if p.len() <= SHARE_TERMS {
            return p;
        }
        self.opaque(p)
    }

    /// `p` as the atom `Root(p, 1)` whatever its length (a single term stays as it is).
    /// Unlike [`Context::recip`]'s atoms it is not scaled to a leading coefficient of 1:
    /// that coefficient, kept outside, would be raised to every power the atom enters,
    /// and its size would double with each level of `(a + q)^2`.
    fn opaque(&mut self, p: Poly) -> Poly {
        if p.len() <= 1 {
            return p;
        }
        Poly::var(self.intern_atom(Atom::Root(p, 1)))
    }

    /// `a * b`, with the larger operand kept opaque while the expanded product would have
    /// more than [`SHARE_PRODUCT`] terms.
    pub fn mul(&mut self, a: &Poly, b: &Poly) -> Poly {
        if a.len().saturating_mul(b.len()) <= SHARE_PRODUCT {
            return a.mul(b);
        }
        let (big, small) = if a.len() >= b.len() { (a, b) } else { (b, a) };
        let big = self.opaque(big.clone());
        if small.len() <= SHARE_PRODUCT {
            return big.mul(small);
        }
        let small = self.opaque(small.clone());
        big.mul(&small)
    }

    /// `p^n` for any integer `n`.
    pub fn powi(&mut self, p: &Poly, n: i64) -> Result<Poly, CasError> {
        if n.abs() > MAX_EXPONENT {
            return Err(CasError::ExponentTooLarge);
        }
        if n >= 0 {
            if p.len() > 1 {
                // p^n has at most binom(len - 1 + n, n) terms.
                let t = p.len() as u128;
                let bound = (1..=n as u128).try_fold(1u128, |acc, k| {
                    let next = acc * (t - 1 + k) / k;
                    (next <= SHARE_PRODUCT as u128).then_some(next)
                });
                if bound.is_none() {
                    return Ok(self.opaque(p.clone()).pow(n as u32));
                }
            }
            Ok(p.pow(n as u32))
        } else {
            Ok(self.recip(p)?.pow((-n) as u32))
        }
    }

    /// `p^r` for a rational exponent `r = a/k`: `(p^(1/k))^a`.
    pub fn pow_rational(&mut self, p: &Poly, r: &Rational) -> Result<Poly, CasError> {
        if let Some(n) = r.to_i64() {
            return self.powi(p, n);
        }
        let big = r.to_big();
        let (a, k) = match (
            num_traits::ToPrimitive::to_i64(big.numer()),
            num_traits::ToPrimitive::to_u32(big.denom()),
        ) {
            (Some(a), Some(k)) => (a, k),
            _ => return Err(CasError::ExponentTooLarge),
        };
        let root = self.root(p, k)?;
        self.powi(&root, a)
    }

    /// `p^(1/k)` for `k >= 1`, simplified exactly when `p` is a constant with an exact
    /// root or a single term whose root is a term (even roots only of positive factors).
    pub fn root(&mut self, p: &Poly, k: u32) -> Result<Poly, CasError> {
        if k == 1 {
            return Ok(p.clone());
        }
        if let Some(c) = p.as_constant() {
            if c.is_negative() && k.is_multiple_of(2) {
                return Err(CasError::Domain(Func::Sqrt, DomainError::SqrtOfNegative));
            }
            if let Some(r) = c.root(k) {
                return Ok(Poly::constant(r));
            }
        } else if let Some((m, c)) = p.as_term()
            && let Some(rc) = c.root(k)
            && m.iter().all(|&(v, e)| {
                e % k as i32 == 0 && (k % 2 == 1 || (e / k as i32) % 2 == 0 || self.is_positive(v))
            })
        {
            let rm: Mono = m.iter().map(|&(v, e)| (v, e / k as i32)).collect();
            return Ok(Poly::term(rm, rc));
        }
        let v = self.intern_atom(Atom::Root(p.clone(), k));
        Ok(Poly::var(v))
    }

    /// `f(args)`, folding exact constant values (sin 0 = 0, cos 0 = 1, exp 0 = 1,
    /// log 1 = 0, |c|, ...) and reporting constant arguments outside the domain.
    pub fn func(&mut self, f: Func, args: Vec<Poly>) -> Result<Poly, CasError> {
        if f == Func::Sqrt {
            return self.root(&args[0], 2);
        }
        let consts: Vec<Option<Rational>> = args.iter().map(|a| a.as_constant()).collect();
        let zero = |i: usize| {
            consts
                .get(i)
                .is_some_and(|c| c.as_ref().is_some_and(|c| c.is_zero()))
        };
        match f {
            Func::Sin | Func::Tan | Func::Atan | Func::Tanh if zero(0) => return Ok(Poly::zero()),
            Func::Cos | Func::Exp if zero(0) => return Ok(Poly::one()),
            Func::Log => {
                if let Some(c) = &consts[0] {
                    if c.is_one() {
                        return Ok(Poly::zero());
                    }
                    if !c.is_negative() && !c.is_zero() {
                        // log of a positive constant other than 1 stays an atom.
                    } else {
                        return Err(CasError::Domain(f, DomainError::LogOfNonPositive));
                    }
                }
            }
            Func::Abs => {
                if let Some(c) = &consts[0] {
                    return Ok(Poly::constant(c.abs()));
                }
                if self.poly_positive(&args[0]) {
                    return Ok(args[0].clone());
                }
            }
            Func::Atan2 => {
                if let (Some(y), Some(x)) = (&consts[0], &consts[1]) {
                    if y.is_zero() && x.is_zero() {
                        return Err(CasError::Domain(f, DomainError::Atan2Discontinuity));
                    }
                    if y.is_zero() && !x.is_negative() {
                        return Ok(Poly::zero());
                    }
                }
            }
            _ => {}
        }
        let v = self.intern_atom(Atom::Func(f, args));
        Ok(Poly::var(v))
    }

    /// The atom `v` was derived from, if any (see [`Context::origin_chain`]).
    pub fn parent(&self, v: Var) -> Option<Var> {
        self.vars[v.index()].parent
    }

    /// `v`, its parent, its parent's parent, ... (the atoms it was derived from).
    pub fn origin_chain(&self, v: Var) -> Vec<Var> {
        let mut out = vec![v];
        let mut cur = v;
        while let Some(p) = self.parent(cur) {
            if out.contains(&p) {
                break;
            }
            out.push(p);
            cur = p;
        }
        out
    }

    /// Marks the atoms interned since `since` (that have no parent yet) as derived from `parent`.
    fn adopt(&mut self, since: usize, parent: Var) {
        for info in &mut self.vars[since..] {
            if info.parent.is_none() && matches!(info.kind, VarKind::Atom(_)) {
                info.parent = Some(parent);
            }
        }
    }

    /// Whether variable `w` is `v` or an atom that depends on `v`.
    pub fn depends_on(&self, w: Var, v: Var) -> bool {
        if w == v {
            return true;
        }
        if let VarKind::Symbol(_) = self.vars[v.index()].kind {
            return self.vars[w.index()].deps.binary_search(&v.0).is_ok();
        }
        // `v` is an atom: one walk over the atoms below `w`, each visited once (an atom's
        // arguments were interned before it, so nothing below `v`'s id can contain `v`).
        let mut seen = vec![false; self.vars.len()];
        let mut stack = vec![w];
        while let Some(u) = stack.pop() {
            if u == v {
                return true;
            }
            if u.0 < v.0 || std::mem::replace(&mut seen[u.index()], true) {
                continue;
            }
            match &self.vars[u.index()].kind {
                VarKind::Symbol(_) => {}
                VarKind::Atom(Atom::Func(_, args)) => {
                    stack.extend(args.iter().flat_map(|a| a.vars()));
                }
                VarKind::Atom(Atom::Root(p, _)) => stack.extend(p.vars()),
            }
        }
        false
    }

    /// Whether `p` depends on `v`, through its atoms too.
    pub fn poly_depends_on(&self, p: &Poly, v: Var) -> bool {
        p.vars().into_iter().any(|w| self.depends_on(w, v))
    }

    /// d p / d v, through atoms by the chain rule.
    pub fn diff(&mut self, p: &Poly, v: Var) -> Poly {
        let mut memo = self.derivatives.remove(&v).unwrap_or_default();
        let d = self.diff_memo(p, v, &mut memo);
        self.derivatives.insert(v, memo);
        d
    }

    /// [`Context::diff`] with the derivatives of the atoms met so far: one memo for the
    /// whole recursion, so an atom reached along many paths is differentiated once, and
    /// each atom's derivative is shared ([`Context::share`]) rather than expanded into
    /// every product it enters (issue 18 item 5).
    fn diff_memo(&mut self, p: &Poly, v: Var, memo: &mut HashMap<Var, Poly>) -> Poly {
        // Every chain-rule term is collected and the sum formed once: adding each term's
        // polynomial to a running sum copies the sum every time, quadratic in its length
        // (minutes for the Hurwitz determinants of a 7th-order loop in six parameters).
        let mut acc: Vec<(Mono, Rational)> = Vec::new();
        // A long polynomial multiplies each factor's derivative into many terms: past
        // SHARE_PRODUCT term products the derivative enters as one atom (formed once here).
        let many = p.len();
        let mut opaque: HashMap<Var, Poly> = HashMap::new();
        for (m, c) in p.terms() {
            for (i, &(w, e)) in m.iter().enumerate() {
                if !self.depends_on(w, v) {
                    continue;
                }
                let dw = match (opaque.get(&w), memo.get(&w)) {
                    (Some(d), _) | (None, Some(d)) => d.clone(),
                    (None, None) => {
                        let since = self.vars.len();
                        let d = self.diff_var_atom(w, v, memo);
                        let d = self.share(d);
                        self.adopt(since, w);
                        memo.insert(w, d.clone());
                        d
                    }
                };
                if dw.is_zero() {
                    continue;
                }
                let dw = if dw.len() > 1 && many.saturating_mul(dw.len()) > SHARE_PRODUCT {
                    let d = self.opaque(dw);
                    opaque.insert(w, d.clone());
                    d
                } else {
                    dw
                };
                // c * e * w^(e-1) * (other factors) * dw
                let rest = without_one(m, i);
                let coef = c * &Rational::int(e as i64);
                acc.extend(dw.mul_term(&rest, &coef).into_terms());
            }
        }
        Poly::from_terms(acc)
    }

    /// d w / d v for a single variable.
    fn diff_var_atom(&mut self, w: Var, v: Var, memo: &mut HashMap<Var, Poly>) -> Poly {
        if w == v {
            return Poly::one();
        }
        let atom = match &self.vars[w.index()].kind {
            VarKind::Symbol(_) => return Poly::zero(),
            VarKind::Atom(a) => a.clone(),
        };
        // Every constructor below only fails on constant arguments, and an atom's
        // arguments are never constant in a way that fails (they were accepted when the
        // atom was built), so failures fall back to keeping the atom unsimplified.
        match atom {
            Atom::Root(p, k) => {
                // d P^(1/k) = (1/k) P^(1/k) / P * dP; with w = P^(1/k): w^(1-k) * dP / k.
                let dp = self.diff_memo(&p, v, memo);
                if k == 1 {
                    return dp;
                }
                Poly::var_pow(w, 1 - k as i32)
                    .mul(&dp)
                    .scale(&Rational::new(1, k as i64))
            }
            Atom::Func(f, args) => {
                let da: Vec<Poly> = args.iter().map(|a| self.diff_memo(a, v, memo)).collect();
                if da.iter().all(|d| d.is_zero()) {
                    return Poly::zero();
                }
                let a = args[0].clone();
                let wp = Poly::var(w);
                let outer = match f {
                    Func::Sin => self
                        .func(Func::Cos, vec![a])
                        .unwrap_or_else(|_| Poly::zero()),
                    Func::Cos => self
                        .func(Func::Sin, vec![a])
                        .unwrap_or_else(|_| Poly::zero())
                        .neg(),
                    Func::Tan => Poly::one().add(&wp.pow(2)),
                    Func::Exp => wp,
                    Func::Log => self.recip(&a).unwrap_or_else(|_| Poly::zero()),
                    Func::Sqrt => {
                        // Not produced (sqrt is a root atom); kept for completeness.
                        Poly::var_pow(w, -1).scale(&Rational::new(1, 2))
                    }
                    Func::Abs => {
                        // d|a| = |a| / a (valid where a != 0; continuity is checked elsewhere).
                        let r = self.recip(&a).unwrap_or_else(|_| Poly::zero());
                        wp.mul(&r)
                    }
                    Func::Atan => {
                        let a2 = self.mul(&a, &a);
                        let d = Poly::one().add(&a2);
                        self.recip(&d).unwrap_or_else(|_| Poly::zero())
                    }
                    Func::Tanh => Poly::one().sub(&wp.pow(2)),
                    Func::Atan2 => {
                        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2).
                        let (y, x) = (&args[0], &args[1]);
                        let num = self.mul(x, &da[0]).sub(&self.mul(y, &da[1]));
                        let den = self.mul(x, x).add(&self.mul(y, y));
                        let r = self.recip(&den).unwrap_or_else(|_| Poly::zero());
                        return num.mul(&r);
                    }
                };
                self.mul(&outer, &da[0])
            }
        }
    }

    /// Substitutes `map` (variable -> polynomial) everywhere, atoms included (their
    /// arguments are substituted and the atom rebuilt, folding constants).
    pub fn subs(&mut self, p: &Poly, map: &BTreeMap<Var, Poly>) -> Result<Poly, CasError> {
        let mut memo: HashMap<Var, Poly> = HashMap::new();
        self.subs_memo(p, map, &mut memo)
    }

    fn subs_memo(
        &mut self,
        p: &Poly,
        map: &BTreeMap<Var, Poly>,
        memo: &mut HashMap<Var, Poly>,
    ) -> Result<Poly, CasError> {
        // The terms' images are collected and combined once (adding each to a running sum
        // is quadratic in the length), and an image of more than SHARE_TERMS terms enters
        // as one atom, so that each term of `p` gives at most SHARE_TERMS terms.
        let mut acc: Vec<(Mono, Rational)> = Vec::new();
        for (m, c) in p.terms() {
            let mut t = Poly::constant(c.clone());
            let mut keep = Mono::new();
            for &(w, e) in m.iter() {
                let img = self.subs_var(w, map, memo)?;
                if img == Poly::var(w) {
                    keep.push((w, e));
                } else {
                    let power = self.powi(&img, e as i64)?;
                    t = self.mul(&t, &power);
                }
            }
            let t = self.share(t);
            acc.extend(t.mul_term(&keep, &Rational::ONE).into_terms());
        }
        Ok(Poly::from_terms(acc))
    }

    fn subs_var(
        &mut self,
        w: Var,
        map: &BTreeMap<Var, Poly>,
        memo: &mut HashMap<Var, Poly>,
    ) -> Result<Poly, CasError> {
        if let Some(p) = map.get(&w) {
            return Ok(p.clone());
        }
        if let Some(p) = memo.get(&w) {
            return Ok(p.clone());
        }
        let since = self.vars.len();
        let img = if map.keys().any(|&v| self.depends_on(w, v)) {
            match self.vars[w.index()].kind.clone() {
                VarKind::Symbol(_) => Poly::var(w),
                VarKind::Atom(Atom::Root(p, k)) => {
                    let q = self.subs_memo(&p, map, memo)?;
                    if k == 1 {
                        // The opaque P itself (inverted by powi where it appears as P^-1),
                        // opaque again while it is large.
                        self.share(q)
                    } else {
                        self.root(&q, k)?
                    }
                }
                VarKind::Atom(Atom::Func(f, args)) => {
                    let mut na = Vec::with_capacity(args.len());
                    for a in &args {
                        na.push(self.subs_memo(a, map, memo)?);
                    }
                    self.func(f, na)?
                }
            }
        } else {
            Poly::var(w)
        };
        self.adopt(since, w);
        memo.insert(w, img.clone());
        Ok(img)
    }

    /// f64 value of `p`; `symbol` gives the value of every plain symbol that occurs
    /// (a missing value gives NaN). Atoms are evaluated from their arguments.
    pub fn eval_f64(&self, p: &Poly, symbol: &dyn Fn(Var) -> Option<f64>) -> f64 {
        let mut memo: Vec<Option<f64>> = vec![None; self.vars.len()];
        self.eval_f64_memo(p, symbol, &mut memo)
    }

    fn eval_f64_memo(
        &self,
        p: &Poly,
        symbol: &dyn Fn(Var) -> Option<f64>,
        memo: &mut Vec<Option<f64>>,
    ) -> f64 {
        let mut sum = 0.0;
        for (m, c) in p.terms() {
            let mut t = c.to_f64();
            for &(w, e) in m.iter() {
                let x = match memo[w.index()] {
                    Some(x) => x,
                    None => {
                        let x = self.var_f64(w, symbol, memo);
                        memo[w.index()] = Some(x);
                        x
                    }
                };
                t *= math::powi(x, e);
            }
            sum += t;
        }
        sum
    }

    fn var_f64(
        &self,
        w: Var,
        symbol: &dyn Fn(Var) -> Option<f64>,
        memo: &mut Vec<Option<f64>>,
    ) -> f64 {
        match &self.vars[w.index()].kind {
            VarKind::Symbol(_) => symbol(w).unwrap_or(f64::NAN),
            VarKind::Atom(Atom::Root(p, k)) => {
                let x = self.eval_f64_memo(p, symbol, memo);
                match k {
                    1 => x,
                    2 => x.sqrt(),
                    3 => math::cbrt(x),
                    _ => math::powf(x, 1.0 / *k as f64),
                }
            }
            VarKind::Atom(Atom::Func(f, args)) => {
                let a: Vec<f64> = args
                    .iter()
                    .map(|a| self.eval_f64_memo(a, symbol, memo))
                    .collect();
                apply_f64(*f, &a)
            }
        }
    }

    /// The exact value of `p` when every symbol has an exact value and every atom is
    /// rational there (quotients, and roots that happen to be exact); `None` otherwise (a
    /// transcendental function, an irrational root, a division by zero, or a value of more
    /// than [`EXACT_BITS`] bits: nested shared subexpressions can be doubly exponential).
    pub fn eval_exact(
        &self,
        p: &Poly,
        symbol: &dyn Fn(Var) -> Option<Rational>,
    ) -> Option<Rational> {
        let mut memo: Vec<Option<Option<Rational>>> = vec![None; self.vars.len()];
        self.eval_exact_memo(p, symbol, &mut memo)
    }

    fn eval_exact_memo(
        &self,
        p: &Poly,
        symbol: &dyn Fn(Var) -> Option<Rational>,
        memo: &mut Vec<Option<Option<Rational>>>,
    ) -> Option<Rational> {
        let mut sum = Rational::ZERO;
        for (m, c) in p.terms() {
            let mut t = c.clone();
            for &(w, e) in m.iter() {
                let x = match &memo[w.index()] {
                    Some(x) => x.clone(),
                    None => {
                        let x = match &self.vars[w.index()].kind {
                            VarKind::Symbol(_) => symbol(w),
                            VarKind::Atom(Atom::Root(p, k)) => self
                                .eval_exact_memo(p, symbol, memo)
                                .and_then(|x| x.root(*k)),
                            VarKind::Atom(Atom::Func(..)) => None,
                        };
                        memo[w.index()] = Some(x.clone());
                        x
                    }
                };
                let x = x?;
                if x.bits().saturating_mul(e.unsigned_abs() as u64) > EXACT_BITS {
                    return None;
                }
                t = &t * &x.pow(e)?;
            }
            sum = &sum + &t;
            if sum.bits() > EXACT_BITS {
                return None;
            }
        }
        Some(sum)
    }

    /// An enclosure of `p` over the given symbol intervals, or the first atom (by id) whose
    /// argument leaves the function's domain, with the reason.
    pub fn eval_interval(
        &self,
        p: &Poly,
        symbol: &dyn Fn(Var) -> Option<Interval>,
    ) -> Result<Interval, (Var, DomainError)> {
        let mut memo: Vec<Option<Interval>> = vec![None; self.vars.len()];
        self.eval_iv_memo(p, symbol, &mut memo)
    }

    fn eval_iv_memo(
        &self,
        p: &Poly,
        symbol: &dyn Fn(Var) -> Option<Interval>,
        memo: &mut Vec<Option<Interval>>,
    ) -> Result<Interval, (Var, DomainError)> {
        let mut sum = Interval::ZERO;
        for (m, c) in p.terms() {
            let mut t = c.to_interval();
            for &(w, e) in m.iter() {
                let x = match memo[w.index()] {
                    Some(x) => x,
                    None => {
                        let x = self.var_interval(w, symbol, memo)?;
                        memo[w.index()] = Some(x);
                        x
                    }
                };
                t = t * x.powi(e).map_err(|d| (w, d))?;
            }
            sum = sum + t;
        }
        Ok(sum)
    }

    fn var_interval(
        &self,
        w: Var,
        symbol: &dyn Fn(Var) -> Option<Interval>,
        memo: &mut Vec<Option<Interval>>,
    ) -> Result<Interval, (Var, DomainError)> {
        match &self.vars[w.index()].kind {
            VarKind::Symbol(_) => symbol(w).ok_or((w, DomainError::NotANumber)),
            VarKind::Atom(Atom::Root(p, k)) => {
                let x = self.eval_iv_memo(p, symbol, memo)?;
                root_interval(x, *k).map_err(|d| (w, d))
            }
            VarKind::Atom(Atom::Func(f, args)) => {
                let mut a = Vec::with_capacity(args.len());
                for arg in args {
                    a.push(self.eval_iv_memo(arg, symbol, memo)?);
                }
                apply_interval(*f, &a).map_err(|d| (w, d))
            }
        }
    }

    /// [`Context::print`] for messages and the report: a form longer than [`PRINT_BRIEF`]
    /// shows its first half and its length (issue 18 item 5: deeply nested lets give forms
    /// of tens of thousands of characters, which made reports hundreds of kilobytes and
    /// diagnostics unreadable). The JSON keeps every form whole.
    pub fn print_brief(&self, p: &Poly, style: Style) -> String {
        let text = self.print(p, style);
        if text.len() <= PRINT_BRIEF {
            return text;
        }
        let end = char_floor(&text, PRINT_BRIEF / 2);
        format!("{} ... ({} characters in all)", &text[..end], text.len())
    }

    /// Prints `p` in the given style. Terms are ordered by descending degree, then by the
    /// names of their factors, so the output does not depend on interning order.
    pub fn print(&self, p: &Poly, style: Style) -> String {
        let mut memo = self.printed.take();
        let s = self.print_memo(p, style, &|s: &str| s.to_string(), &mut memo, usize::MAX);
        self.printed.replace(memo);
        s
    }

    /// Like [`Context::print`], with symbol names mapped by `name` (for generated code).
    pub fn print_with(&self, p: &Poly, style: Style, name: &dyn Fn(&str) -> String) -> String {
        self.print_memo(p, style, name, &mut HashMap::new(), usize::MAX)
    }

    /// The printer with the printed form of every variable met so far: an atom shared by
    /// many terms (or by other atoms) is printed once per call, not once per path to it.
    /// Terms after the output has passed `limit` bytes are not printed (the caller elides).
    fn print_memo(
        &self,
        p: &Poly,
        style: Style,
        name: &dyn Fn(&str) -> String,
        memo: &mut PrintMemo,
        limit: usize,
    ) -> String {
        if p.is_zero() {
            return match style {
                Style::Rust => "0.0".into(),
                _ => "0".into(),
            };
        }
        let mut keyed: Vec<PrintKey<'_>> = p
            .terms()
            .iter()
            .map(|(m, c)| {
                let deg: i64 = m.iter().map(|&(_, e)| e as i64).sum();
                let mut key: Vec<(String, i32)> = m
                    .iter()
                    .map(|&(v, e)| (self.print_var_memo(v, Style::Plain, name, memo), -e))
                    .collect();
                key.compact_sort();
                (-deg, key, m, c)
            })
            .collect();
        keyed.compact_sort_by(|a, b| (a.0, &a.1, a.3).cmp(&(b.0, &b.1, b.3)));
        let mut out = String::new();
        for (i, (_, _, m, c)) in keyed.iter().enumerate() {
            if out.len() > limit {
                break;
            }
            let t = self.print_term(m, c, style, name, memo);
            if i == 0 {
                out.push_str(&t);
            } else if let Some(rest) = t.strip_prefix('-') {
                out.push_str(" - ");
                out.push_str(rest);
            } else {
                out.push_str(" + ");
                out.push_str(&t);
            }
        }
        out
    }

    fn print_term(
        &self,
        m: &Mono,
        c: &Rational,
        style: Style,
        name: &dyn Fn(&str) -> String,
        memo: &mut PrintMemo,
    ) -> String {
        let neg = c.is_negative();
        let c = c.abs();
        let big = c.to_big();
        let (num, den) = if style == Style::Decimal {
            (c.clone(), Rational::ONE)
        } else {
            (
                Rational::from_big(big.numer().clone().into()),
                Rational::from_big(big.denom().clone().into()),
            )
        };
        // Factors sorted by printed name for a stable order.
        let mut pos: Vec<(String, i32)> = Vec::new();
        let mut negf: Vec<(String, i32)> = Vec::new();
        for &(v, e) in m.iter() {
            let s = self.print_var_memo(v, style, name, memo);
            if e > 0 {
                pos.push((s, e));
            } else {
                negf.push((s, -e));
            }
        }
        pos.compact_sort();
        negf.compact_sort();
        let sign = if neg { "-" } else { "" };
        match style {
            Style::Plain | Style::Rust | Style::Decimal => {
                let rust = style == Style::Rust;
                let numlit = |r: &Rational| {
                    if rust {
                        rust_float(r)
                    } else if style == Style::Decimal && !r.is_integer() {
                        crate::numfmt::coefficient(r.to_f64())
                    } else {
                        r.to_string()
                    }
                };
                let powf = |(s, e): &(String, i32)| -> String {
                    if *e == 1 {
                        s.clone()
                    } else if rust {
                        format!("{s}.powi({e})")
                    } else {
                        format!("{s}^{e}")
                    }
                };
                let mul = if rust { " * " } else { "*" };
                let div = if rust { " / " } else { "/" };
                let mut numer: Vec<String> = Vec::new();
                if !num.is_one()
                    || pos.is_empty()
                    || rust && negf.is_empty() && den.is_one() && pos.is_empty()
                {
                    numer.push(numlit(&num));
                }
                numer.extend(pos.iter().map(powf));
                let mut denom: Vec<String> = Vec::new();
                if !den.is_one() {
                    denom.push(numlit(&den));
                }
                denom.extend(negf.iter().map(powf));
                let mut s = format!("{sign}{}", numer.join(mul));
                if denom.len() == 1 {
                    s.push_str(div);
                    s.push_str(&denom[0]);
                } else if denom.len() > 1 {
                    s.push_str(&format!("{div}({})", denom.join(mul)));
                }
                s
            }
            Style::Latex => {
                let powf = |(s, e): &(String, i32)| -> String {
                    if *e == 1 {
                        s.clone()
                    } else {
                        format!("{s}^{{{e}}}")
                    }
                };
                let mut numer: Vec<String> = Vec::new();
                if !num.is_one() || pos.is_empty() {
                    numer.push(num.to_string());
                }
                numer.extend(pos.iter().map(powf));
                let mut denom: Vec<String> = Vec::new();
                if !den.is_one() {
                    denom.push(den.to_string());
                }
                denom.extend(negf.iter().map(powf));
                if denom.is_empty() {
                    format!("{sign}{}", numer.join(" "))
                } else {
                    format!("{sign}\\frac{{{}}}{{{}}}", numer.join(" "), denom.join(" "))
                }
            }
        }
    }

    /// One variable as a printable factor (atoms parenthesised as needed).
    pub fn print_var(&self, v: Var, style: Style, name: &dyn Fn(&str) -> String) -> String {
        self.print_var_memo(v, style, name, &mut HashMap::new())
    }

    /// [`Context::print_var`], each variable's text formed once per memo.
    fn print_var_memo(
        &self,
        v: Var,
        style: Style,
        name: &dyn Fn(&str) -> String,
        memo: &mut PrintMemo,
    ) -> String {
        if let Some(s) = memo.get(&(v, style)) {
            return s.clone();
        }
        // An atom's argument longer than PRINT_ARGUMENT is elided: a subexpression shared
        // at every level of a nested chain would otherwise print exponentially long.
        let mut arg = |p: &Poly| {
            let full = self.print_memo(p, style, name, memo, PRINT_ARGUMENT);
            elide(full)
        };
        let text = match &self.vars[v.index()].kind {
            VarKind::Symbol(s) => match style {
                Style::Latex => latex_name(s),
                _ => name(s),
            },
            VarKind::Atom(Atom::Root(p, k)) => {
                let inner = arg(p);
                match (style, k) {
                    (_, 1) => format!("({inner})"),
                    (Style::Plain | Style::Decimal, 2) => format!("sqrt({inner})"),
                    (Style::Plain | Style::Decimal, k) => format!("({inner})^(1/{k})"),
                    (Style::Rust, 2) => format!("({inner}).sqrt()"),
                    (Style::Rust, 3) => format!("({inner}).cbrt()"),
                    (Style::Rust, k) => format!("({inner}).powf(1.0 / {k}.0)"),
                    (Style::Latex, 2) => format!("\\sqrt{{{inner}}}"),
                    (Style::Latex, k) => format!("\\sqrt[{k}]{{{inner}}}"),
                }
            }
            VarKind::Atom(Atom::Func(f, args)) => {
                let a: Vec<String> = args.iter().map(&mut arg).collect();
                match style {
                    Style::Plain | Style::Decimal => format!("{}({})", f.name(), a.join(", ")),
                    Style::Rust => match f {
                        Func::Atan2 => format!("({}).atan2({})", a[0], a[1]),
                        Func::Log => format!("({}).ln()", a[0]),
                        _ => format!("({}).{}()", a[0], f.name()),
                    },
                    Style::Latex => match f {
                        Func::Abs => format!("\\left|{}\\right|", a[0]),
                        Func::Atan2 => {
                            format!("\\operatorname{{atan2}}\\left({}, {}\\right)", a[0], a[1])
                        }
                        Func::Atan => format!("\\arctan\\left({}\\right)", a[0]),
                        Func::Log => format!("\\ln\\left({}\\right)", a[0]),
                        _ => format!("\\{}\\left({}\\right)", f.name(), a[0]),
                    },
                }
            }
        };
        memo.insert((v, style), text.clone());
        text
    }
}

/// A Rust f64 literal for an exact rational (`0.5`, `-3.0`, `(1.0 / 3.0)`).
pub fn rust_float(r: &Rational) -> String {
    let f = r.to_f64();
    if Rational::parse(&format!("{f:?}")).is_some_and(|p| &p == r) {
        format!("{f:?}")
    } else {
        let big = r.to_big();
        format!(
            "({:?} / {:?})",
            big.numer().to_string().parse::<f64>().unwrap_or(f64::NAN),
            big.denom().to_string().parse::<f64>().unwrap_or(f64::NAN)
        )
    }
}

fn latex_name(s: &str) -> String {
    const GREEK: [&str; 24] = [
        "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
        "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
        "omega", "varphi",
    ];
    let (head, sub) = match s.split_once('_') {
        Some((h, t)) => (h, Some(t)),
        None => (s, None),
    };
    let head = if GREEK.contains(&head) {
        format!("\\{head}")
    } else {
        head.to_string()
    };
    match sub {
        Some(t) => format!("{head}_{{{}}}", t.replace('_', "\\_")),
        None => head,
    }
}

/// `f(args)` in f64.
pub fn apply_f64(f: Func, a: &[f64]) -> f64 {
    match f {
        Func::Sin => math::sin(a[0]),
        Func::Cos => math::cos(a[0]),
        Func::Tan => math::tan(a[0]),
        Func::Exp => math::exp(a[0]),
        Func::Log => math::ln(a[0]),
        Func::Sqrt => a[0].sqrt(),
        Func::Abs => a[0].abs(),
        Func::Atan => math::atan(a[0]),
        Func::Atan2 => math::atan2(a[0], a[1]),
        Func::Tanh => math::tanh(a[0]),
    }
}

/// `f(args)` in interval arithmetic.
pub fn apply_interval(f: Func, a: &[Interval]) -> Result<Interval, DomainError> {
    Ok(match f {
        Func::Sin => a[0].sin(),
        Func::Cos => a[0].cos(),
        Func::Tan => a[0].tan()?,
        Func::Exp => a[0].exp(),
        Func::Log => a[0].ln()?,
        Func::Sqrt => a[0].sqrt()?,
        Func::Abs => a[0].abs(),
        Func::Atan => a[0].atan(),
        Func::Atan2 => a[0].atan2(a[1])?,
        Func::Tanh => a[0].tanh(),
    })
}

/// `x^(1/k)` in intervals (k = 1 is the identity).
pub fn root_interval(x: Interval, k: u32) -> Result<Interval, DomainError> {
    match k {
        1 => Ok(x),
        2 => x.sqrt(),
        _ => {
            if x.lo < 0.0 && k.is_multiple_of(2) {
                return Err(DomainError::SqrtOfNegative);
            }
            // Monotone; powf is not correctly rounded, so widen generously.
            let r = |v: f64| v.signum() * math::powf(v.abs(), 1.0 / k as f64);
            let (l, h) = (r(x.lo), r(x.hi));
            Ok(Interval::new(
                l - l.abs() * 1e-15 - f64::MIN_POSITIVE,
                h + h.abs() * 1e-15 + f64::MIN_POSITIVE,
            ))
        }
    }
}

#[cfg(test)]
mod tests;
