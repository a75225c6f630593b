//! Test support: builds `ir::Spec` values by hand (the front end is another stage), with a
//! tiny expression parser so that models read like the paper. Shared by tests/sim.rs and
//! benches/sim.rs.
#![allow(dead_code)]

use num_bigint::BigInt;
use num_rational::BigRational;
use robc::diag::Span;
use robc::ir::*;

/// An exact decimal: "0.65381" -> 65381/100000, "-2.5e-3" -> -1/400.
pub fn rat(s: &str) -> BigRational {
    let (mant, exp) = match s.find(['e', 'E']) {
        Some(i) => (&s[..i], s[i + 1..].parse::<i32>().unwrap()),
        None => (s, 0),
    };
    let (neg, mant) = match mant.strip_prefix('-') {
        Some(m) => (true, m),
        None => (false, mant),
    };
    let (int, frac) = match mant.find('.') {
        Some(i) => (&mant[..i], &mant[i + 1..]),
        None => (mant, ""),
    };
    let digits: BigInt = format!("{int}{frac}").parse().unwrap();
    let scale = exp - frac.len() as i32;
    let ten = BigRational::from_integer(BigInt::from(10));
    let mut q = BigRational::from_integer(digits);
    if scale >= 0 {
        for _ in 0..scale {
            q *= ten.clone();
        }
    } else {
        for _ in 0..-scale {
            q /= ten.clone();
        }
    }
    if neg { -q } else { q }
}

fn ex(kind: ExprKind) -> Expr {
    Expr {
        kind,
        span: Span::default(),
    }
}

/// Names visible in model expressions.
pub struct Names {
    pub consts: Vec<String>,
    pub params: Vec<String>,
    pub states: Vec<String>,
    pub input: String,
    pub disturbances: Vec<String>,
    pub lets: Vec<String>,
}

struct P<'a> {
    toks: Vec<String>,
    pos: usize,
    names: &'a Names,
}

fn tokenize(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let cs: Vec<char> = s.chars().collect();
    let mut i = 0;
    while i < cs.len() {
        let c = cs[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let st = i;
            while i < cs.len() && (cs[i].is_ascii_digit() || cs[i] == '.') {
                i += 1;
            }
            if i < cs.len() && (cs[i] == 'e' || cs[i] == 'E') {
                i += 1;
                if cs[i] == '-' || cs[i] == '+' {
                    i += 1;
                }
                while i < cs.len() && cs[i].is_ascii_digit() {
                    i += 1;
                }
            }
            out.push(cs[st..i].iter().collect());
        } else if c.is_alphabetic() || c == '_' {
            let st = i;
            while i < cs.len() && (cs[i].is_alphanumeric() || cs[i] == '_') {
                i += 1;
            }
            out.push(cs[st..i].iter().collect());
        } else {
            out.push(c.to_string());
            i += 1;
        }
    }
    out
}

impl P<'_> {
    fn peek(&self) -> Option<&str> {
        self.toks.get(self.pos).map(|s| s.as_str())
    }
    fn next(&mut self) -> String {
        self.pos += 1;
        self.toks[self.pos - 1].clone()
    }
    fn expr(&mut self) -> Expr {
        let mut l = self.term();
        while let Some(op) = self.peek() {
            let op = match op {
                "+" => BinOp::Add,
                "-" => BinOp::Sub,
                _ => break,
            };
            self.pos += 1;
            let r = self.term();
            l = ex(ExprKind::Binary(op, Box::new(l), Box::new(r)));
        }
        l
    }
    fn term(&mut self) -> Expr {
        let mut l = self.unary();
        while let Some(op) = self.peek() {
            let op = match op {
                "*" => BinOp::Mul,
                "/" => BinOp::Div,
                _ => break,
            };
            self.pos += 1;
            let r = self.unary();
            l = ex(ExprKind::Binary(op, Box::new(l), Box::new(r)));
        }
        l
    }
    fn unary(&mut self) -> Expr {
        if self.peek() == Some("-") {
            self.pos += 1;
            let e = self.unary();
            return ex(ExprKind::Neg(Box::new(e)));
        }
        let base = self.atom();
        if self.peek() == Some("^") {
            self.pos += 1;
            let e = self.unary();
            return ex(ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(e)));
        }
        base
    }
    fn atom(&mut self) -> Expr {
        let t = self.next();
        if t == "(" {
            let e = self.expr();
            assert_eq!(self.next(), ")");
            return e;
        }
        if t.chars().next().unwrap().is_ascii_digit() || t.starts_with('.') {
            let n = ex(ExprKind::Num(rat(&t)));
            if self.peek() == Some("deg") {
                self.pos += 1;
                return ex(ExprKind::Deg(Box::new(n)));
            }
            return n;
        }
        if self.peek() == Some("(") {
            self.pos += 1;
            let f = *Func::ALL.iter().find(|f| f.name() == t).unwrap();
            let mut args = vec![self.expr()];
            while self.peek() == Some(",") {
                self.pos += 1;
                args.push(self.expr());
            }
            assert_eq!(self.next(), ")");
            return ex(ExprKind::Call(f, args));
        }
        let n = self.names;
        let find = |v: &[String]| v.iter().position(|x| *x == t);
        if let Some(i) = find(&n.lets) {
            ex(ExprKind::Let(i))
        } else if let Some(i) = find(&n.states) {
            ex(ExprKind::State(i))
        } else if let Some(i) = find(&n.params) {
            ex(ExprKind::Param(i))
        } else if let Some(i) = find(&n.consts) {
            ex(ExprKind::Const(i))
        } else if let Some(i) = find(&n.disturbances) {
            ex(ExprKind::Disturbance(i))
        } else if t == n.input {
            ex(ExprKind::Input)
        } else {
            panic!("unknown name {t}")
        }
    }
}

/// Parses one expression against `names`.
pub fn expr(src: &str, names: &Names) -> Expr {
    let mut p = P {
        toks: tokenize(src),
        pos: 0,
        names,
    };
    let e = p.expr();
    assert_eq!(p.pos, p.toks.len(), "trailing tokens in {src}");
    e
}

fn signal(name: &str, unit: Option<&str>) -> Signal {
    Signal {
        name: name.into(),
        unit: unit.map(Into::into),
        description: None,
        span: Span::default(),
    }
}

/// A linear form in strings: (A rows, b, c).
pub type LinearSrc<'a> = (&'a [&'a [&'a str]], &'a [&'a str], &'a [&'a str]);

/// A model description in strings.
pub struct ModelSrc<'a> {
    pub name: &'a str,
    pub consts: &'a [(&'a str, &'a str)],
    /// (name, min, max, nominal)
    pub params: &'a [(&'a str, &'a str, &'a str, &'a str)],
    /// (name, unit)
    pub states: &'a [(&'a str, &'a str)],
    pub input: (&'a str, &'a str),
    pub disturbances: &'a [(&'a str, &'a str)],
    pub output: &'a str,
    pub lets: &'a [(&'a str, &'a str)],
    /// Nonlinear `der` right-hand sides (empty: no nonlinear form).
    pub ders: &'a [&'a str],
    /// Linear form (A rows, b, c), if any.
    pub linear: Option<LinearSrc<'a>>,
}

pub fn model(src: &ModelSrc<'_>) -> Model {
    let names = Names {
        consts: src.consts.iter().map(|c| c.0.to_string()).collect(),
        params: src.params.iter().map(|c| c.0.to_string()).collect(),
        states: src.states.iter().map(|c| c.0.to_string()).collect(),
        input: src.input.0.to_string(),
        disturbances: src.disturbances.iter().map(|c| c.0.to_string()).collect(),
        lets: src.lets.iter().map(|c| c.0.to_string()).collect(),
    };
    let consts = src
        .consts
        .iter()
        .map(|(n, v)| Const {
            name: n.to_string(),
            value: rat(v),
            expr: ex(ExprKind::Num(rat(v))),
            unit: None,
            description: None,
            span: Span::default(),
        })
        .collect();
    let params = src
        .params
        .iter()
        .map(|(n, lo, hi, nom)| Param {
            name: n.to_string(),
            min: rat(lo),
            max: rat(hi),
            nominal: rat(nom),
            unit: None,
            description: None,
            span: Span::default(),
        })
        .collect();
    let zero = || ex(ExprKind::Num(rat("0")));
    let nonlinear = (!src.ders.is_empty()).then(|| Nonlinear {
        der: src.ders.iter().map(|d| expr(d, &names)).collect(),
        der_spans: src.ders.iter().map(|_| Span::default()).collect(),
        operating_point: OperatingPoint {
            states: src.states.iter().map(|_| zero()).collect(),
            input: zero(),
            disturbances: src.disturbances.iter().map(|_| zero()).collect(),
            span: Span::default(),
        },
    });
    let linear = src.linear.map(|(a, b, c)| Linear {
        a: a.iter()
            .map(|row| row.iter().map(|e| expr(e, &names)).collect())
            .collect(),
        b: b.iter().map(|e| expr(e, &names)).collect(),
        c: c.iter().map(|e| expr(e, &names)).collect(),
        span: Span::default(),
    });
    Model {
        name: src.name.into(),
        title: None,
        span: Span::default(),
        consts,
        params,
        states: src.states.iter().map(|(n, u)| signal(n, Some(u))).collect(),
        input: signal(src.input.0, Some(src.input.1)),
        disturbances: src
            .disturbances
            .iter()
            .map(|(n, u)| signal(n, Some(u)))
            .collect(),
        output: Output {
            name: src.output.into(),
            expr: expr(src.output, &names),
            span: Span::default(),
        },
        lets: src
            .lets
            .iter()
            .map(|(n, e)| Let {
                name: n.to_string(),
                expr: expr(e, &names),
                span: Span::default(),
            })
            .collect(),
        nonlinear,
        linear,
    }
}

pub fn spec(model: Model, order: u32, scenarios: Vec<Scenario>) -> Spec {
    Spec {
        model,
        design: Design {
            order,
            order_span: Span::default(),
            t: None,
            epsilon: EpsChoice::Optimise,
            core_degree: None,
            gain_bound: None,
            controller: None,
            span: Span::default(),
        },
        scenarios,
    }
}

/// A scenario with a step reference and nothing else.
pub fn step_scenario(name: &str, duration: f64, step: f64, amplitude: f64) -> Scenario {
    Scenario {
        name: name.into(),
        title: None,
        span: Span::default(),
        duration,
        step,
        reference: Reference::Step {
            amplitude,
            start: 0.0,
        },
        disturbances: vec![],
        faults: vec![],
        limits: Limits::default(),
        runs: vec![],
        integrator: None,
    }
}

pub const F16_CONSTS: &[(&str, &str)] = &[
    ("rho", "0.65381"),
    ("S", "27.87899"),
    ("cbar", "3.450336"),
    ("m", "9530.302"),
    ("U", "284.4"),
    ("Iyy", "73046.53"),
    ("CLq", "3.162"),
    ("CLde", "0.55"),
    ("Cma", "0.1146"),
    ("Cmq", "-2.382"),
    ("Cmde", "-0.6933"),
    ("CDa", "0.151261"),
    ("CDde", "0.009912"),
];

/// The paper's gains [4450, 2250, 0, -300] (method.md section 7).
pub const F16_GAINS: [f64; 4] = [4450.0, 2250.0, 0.0, -300.0];

/// The AFTI/F-16 short-period model of method.md section 7 with the gust inputs of
/// language.md, nonlinear form.
pub fn f16_model() -> Model {
    model(&ModelSrc {
        name: "f16",
        consts: F16_CONSTS,
        params: &[("CLa", "1.5", "6.0", "3.5")],
        states: &[("alpha", "rad"), ("q", "rad/s"), ("de", "rad")],
        input: ("ue", "rad"),
        disturbances: &[("wg", "m/s"), ("qg", "rad/s")],
        output: "alpha",
        lets: &[
            ("aw", "alpha + wg / U"),
            ("Vt", "sqrt((U * tan(aw))^2 + U^2)"),
            ("qbar", "0.5 * rho * Vt^2"),
            ("D", "qbar * S * (CDa * aw + CDde * de)"),
            (
                "L",
                "qbar * S * (CLa * aw + CLq * cbar / Vt * (q - qg) + CLde * de)",
            ),
            (
                "M",
                "qbar * S * cbar * (Cma * aw + Cmq * cbar / (2 * Vt) * (q - qg) + Cmde * de)",
            ),
        ],
        ders: &[
            "-(L * cos(alpha) + D * sin(alpha)) / (m * U) * cos(alpha)^2 + q * cos(alpha)^2",
            "M / Iyy",
            "-20 * de + 20 * ue",
        ],
        linear: None,
    })
}

/// The paper's linear model (19), linear form only.
pub fn f16_linear_model() -> Model {
    model(&ModelSrc {
        name: "f16_linear",
        consts: F16_CONSTS,
        params: &[("CLa", "1.5", "6.0", "3.5")],
        states: &[("alpha", "rad"), ("q", "rad/s"), ("de", "rad")],
        input: ("ue", "rad"),
        disturbances: &[],
        output: "alpha",
        lets: &[],
        ders: &[],
        linear: Some((
            &[
                &[
                    "-0.5*CLa*rho*S*U/m",
                    "1 - 0.5*cbar*CLq*rho*S/m",
                    "-0.5*CLde*rho*S*U/m",
                ],
                &[
                    "0.5*cbar*Cma*rho*S*U^2/Iyy",
                    "0.25*cbar^2*Cmq*rho*S*U/Iyy",
                    "0.5*cbar*Cmde*rho*S*U^2/Iyy",
                ],
                &["0", "0", "-20"],
            ],
            &["0", "0", "20"],
            &["1", "0", "0"],
        )),
    })
}

/// method.md section 9's reference case: step 0.05, efficiency 0.2 on [2, 3], no gusts,
/// no limits, 10 s at 1 ms, runs at the given C_La values.
pub fn f16_fault_scenario(cla: &[f64]) -> Scenario {
    let mut s = step_scenario("fault", 10.0, 1e-3, 0.05);
    s.faults.push(Fault {
        efficiency: 0.2,
        start: 2.0,
        end: 3.0,
        span: Span::default(),
    });
    s.runs.push(Run::Values {
        param: 0,
        values: cla.iter().map(|v| RunValue::Value(*v)).collect(),
    });
    s
}

/// The paper scenario of language.md: gusts, fault, limits, runs at min, nominal, max.
pub fn f16_paper_scenario() -> Scenario {
    let mut s = f16_fault_scenario(&[]);
    s.name = "paper".into();
    s.title = Some("loop at alpha = 0.05 rad through gusts with an elevator fault".into());
    s.runs = vec![Run::Values {
        param: 0,
        values: vec![RunValue::Min, RunValue::Nominal, RunValue::Max],
    }];
    s.disturbances = vec![
        (
            0,
            SignalShape::OneMinusCosine {
                amplitude: 10.0,
                start: 4.0,
                length: 2.0,
            },
        ),
        (
            1,
            SignalShape::Sine {
                amplitude: 0.02,
                frequency: 0.5,
                phase: 0.0,
                start: 6.0,
                stop: 9.0,
            },
        ),
    ];
    s.limits.entries.push(Limit {
        state: 2,
        min: Some(-25f64.to_radians()),
        max: Some(25f64.to_radians()),
        rate: Some(60f64.to_radians()),
        span: Span::default(),
    });
    s
}
