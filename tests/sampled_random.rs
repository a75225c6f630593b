//! The sampled-data certificate on random plants (issue 13 items 2 and 6): for plants in one
//! to three uncertain parameters entering A and b nonlinearly, every period the compile
//! reports as certified is one where the loop as it runs (an independent discretisation:
//! nalgebra's Pade exponential, and the controller's update applied step by step) has
//! spectral radius below 1 on a dense grid of Q; and at a period where that grid finds the
//! loop unstable, the proof does not claim stability.

use nalgebra::DMatrix;
use robc::verify::ClosedLoopPlant;
use robc::verify::sampled::{DerivedSampledPlant, Options, SampledProof, Timing, prove};

/// SplitMix64: uniform numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[(self.uniform() * items.len() as f64) as usize % items.len()]
    }
}

/// A random plant x' = A(q) x + b(q) u in companion form of order n, with `params`
/// uncertain parameters entering its coefficients through products, quotients and
/// functions; output x1, r = 1.
fn random_spec(rng: &mut Rng, n: usize, params: usize) -> String {
    let names = ["p", "q2", "w"];
    let mut src = String::from("model random \"random plant\" {\n");
    for name in &names[..params] {
        let lo = 0.5 + rng.uniform();
        let hi = lo * (1.2 + 2.0 * rng.uniform());
        src += &format!("    uncertain {name} in [{lo:.3}, {hi:.3}]\n");
    }
    for i in 0..n {
        src += &format!("    state x{i}\n");
    }
    src += "    input u\n    output x0\n";
    let term = |rng: &mut Rng| -> String {
        let p = names[(rng.uniform() * params as f64) as usize % params];
        let c = 0.2 + 2.0 * rng.uniform();
        match rng.pick(&["lin", "inv", "sqrt", "sq", "exp"]) {
            "lin" => format!("{c:.3} * {p}"),
            "inv" => format!("{c:.3} / {p}"),
            "sqrt" => format!("{c:.3} * sqrt({p})"),
            "sq" => format!("{c:.3} * {p}^2"),
            _ => format!("{c:.3} * exp(-{p})"),
        }
    };
    let mut rows = Vec::new();
    for i in 0..n - 1 {
        let row: Vec<String> = (0..n)
            .map(|j| if j == i + 1 { "1".into() } else { "0".into() })
            .collect();
        rows.push(format!("[{}]", row.join(", ")));
    }
    let last: Vec<String> = (0..n)
        .map(|_| {
            let sign = if rng.uniform() < 0.7 { "-" } else { "" };
            format!("{sign}({})", term(rng))
        })
        .collect();
    rows.push(format!("[{}]", last.join(", ")));
    src += &format!("    A = [{}]\n", rows.join(",\n         "));
    let mut b = vec!["0".to_string(); n];
    b[n - 1] = format!("1 + {}", term(rng));
    src += &format!("    b = [{}]\n}}\n", b.join(", "));
    src += "design { track x0 order 1 }\n";
    src
}

/// The loop as it runs for one sample period, column by column (r = 1, no delay): measure
/// y, advance the integrator z <- z + h y, command u = f_z z + f_x x, hold it over the
/// period (Phi and Gamma by nalgebra's exponential of [[A, b], [0, 0]] h).
fn independent_radius(at: &[Vec<f64>], bt: &[f64], gains: &[f64], h: f64) -> f64 {
    let n = bt.len() - 1;
    let x = DMatrix::from_fn(n + 1, n + 1, |i, j| {
        if i == n {
            0.0
        } else if j == n {
            bt[1 + i] * h
        } else {
            at[1 + i][1 + j] * h
        }
    });
    let e = x.exp();
    let c = &at[0][1..];
    let dim = n + 1;
    let mut m = DMatrix::zeros(dim, dim);
    for col in 0..dim {
        let mut s = vec![0.0; dim];
        s[col] = 1.0;
        let y: f64 = c.iter().zip(&s[..n]).map(|(ci, xi)| ci * xi).sum();
        let z = s[n] + h * y;
        let u = gains[0] * z + (0..n).map(|j| gains[1 + j] * s[j]).sum::<f64>();
        for i in 0..n {
            m[(i, col)] = (0..n).map(|j| e[(i, j)] * s[j]).sum::<f64>() + e[(i, n)] * u;
        }
        m[(n, col)] = z;
    }
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

#[test]
fn every_certified_period_of_random_plants_is_stable_on_a_dense_grid() {
    let mut rng = Rng(0x5eed_0013);
    let mut certified = 0;
    for k in 0..12 {
        let (n, params) = (2 + k % 3, 1 + k % 3 + usize::from(k % 3 == 0 && k > 0));
        let src = random_spec(&mut rng, n, params);
        let Ok(c) = robc::compile("random.rt", &src) else {
            continue;
        };
        let Some(h) = c.sampled.search.certified else {
            continue;
        };
        certified += 1;
        let plant = DerivedSampledPlant::new(&c.derivation);
        let q = c.derivation.q_box();
        let steps = [40, 12, 6][params.min(3) - 1];
        let total = (steps + 1usize).pow(params as u32);
        let grid: Vec<(Vec<Vec<f64>>, Vec<f64>)> = (0..total)
            .map(|idx| {
                let mut rest = idx;
                let point: Vec<f64> =
                    q.0.iter()
                        .map(|side| {
                            let t = (rest % (steps + 1)) as f64 / steps as f64;
                            rest /= steps + 1;
                            side.lo + (side.hi - side.lo) * t
                        })
                        .collect();
                plant.eval(&point)
            })
            .collect();
        let gains = &c.design.gains;
        let worst = |h: f64| {
            grid.iter()
                .map(|(at, bt)| independent_radius(at, bt, gains, h))
                .fold(0.0, f64::max)
        };
        let rho = worst(h);
        assert!(rho < 1.0, "radius {rho}, certified period {h}:\n{src}");
        // The first unstable period on the grid, by doubling and bisection from h.
        let (mut lo, mut hi) = (h, 2.0 * h);
        while worst(hi) < 1.0 && hi < 1e3 * h {
            lo = hi;
            hi *= 2.0;
        }
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if worst(mid) < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        if worst(hi) >= 1.0 {
            let past = Timing {
                period: hi,
                delay: 0,
            };
            let opts = Options {
                max_boxes: 300,
                ..Options::default()
            };
            let proof = prove(&plant, c.derivation.r, gains, past, &q, &opts);
            assert!(
                !matches!(proof, SampledProof::Proven { .. }),
                "proven at {} past the grid's unstable {hi}:\n{src}",
                past.period
            );
        }
    }
    assert!(
        certified >= 5,
        "only {certified} random plants certified a period"
    );
}
