//! The self-contained numerical core of the simulator: consumes a plant right-hand side
//! (trait [`Plant`]), the designed gains and a scenario in plain `f64` data, and produces
//! the sampled closed-loop trajectory (method.md sections 2 and 9).
//!
//! This file uses no crate and nothing outside itself: only `Vec` and `f64` maths. Code
//! generation (issue 6) emits it verbatim (`include_str!`) into generated simulators, so
//! that they reproduce the in-process results bit for bit. Keep it that way: no `use`, no
//! `crate::`, no `super::`.
//!
//! Contents: signal generators (step, 1-cosine, sine, table, Dryden turbulence from a
//! SplitMix64 seed), references (step, ramp, polynomial), the closed loop in original
//! coordinates (r integrators of e, efficiency faults, position and rate limits), four
//! integrators (Rodas5P, Rodas4, RK4, Dormand-Prince 5(4)) with a small dense LU, and the
//! run driver that integrates exactly to every breakpoint and samples every output time.

// Index loops are the clearest form of the numerical kernels below.
#![allow(clippy::needless_range_loop)]

// ---------------------------------------------------------------------------------------
// Maths
// ---------------------------------------------------------------------------------------

/// The transcendental functions a simulation calls: in the plant (the compiled plant's
/// instructions), in the signals and the Dryden filter, and in the step-size control. The
/// plant says which ([`Plant::math`]) and the loop around it follows. [`Math::STD`], the
/// standard library's, is what the generated plants and this core use in generated code,
/// so that `robc simulate` reproduces generated code bit for bit. The standard library calls
/// the platform's C maths library, whose last bits differ between platforms; robc's own
/// simulations that decide a design or a verdict pass a table of functions that give the
/// same bits everywhere (robc's `sim::PORTABLE`).
#[derive(Clone, Copy)]
pub struct Math {
    /// `exp(x)`, e to the power x.
    pub exp: fn(f64) -> f64,
    /// `ln(x)`, the natural logarithm.
    pub ln: fn(f64) -> f64,
    /// `sin(x)`, x in radians.
    pub sin: fn(f64) -> f64,
    /// `cos(x)`, x in radians.
    pub cos: fn(f64) -> f64,
    /// `tan(x)`, x in radians.
    pub tan: fn(f64) -> f64,
    /// `atan(x)`, in radians.
    pub atan: fn(f64) -> f64,
    /// `tanh(x)`, the hyperbolic tangent.
    pub tanh: fn(f64) -> f64,
    /// `atan2(y, x)`.
    pub atan2: fn(f64, f64) -> f64,
    /// `powf(x, y)`, x to the real power y.
    pub powf: fn(f64, f64) -> f64,
    /// `powi(x, n)`, x to the integer power n.
    pub powi: fn(f64, i32) -> f64,
}

impl Math {
    /// The standard library's functions (`f64::exp`, ...).
    #[allow(clippy::disallowed_methods)]
    pub const STD: Math = Math {
        exp: f64::exp,
        ln: f64::ln,
        sin: f64::sin,
        cos: f64::cos,
        tan: f64::tan,
        atan: f64::atan,
        tanh: f64::tanh,
        atan2: f64::atan2,
        powf: f64::powf,
        powi: f64::powi,
    };
}

impl core::fmt::Debug for Math {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Math")
    }
}

// ---------------------------------------------------------------------------------------
// Random numbers and signals
// ---------------------------------------------------------------------------------------

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, fully specified 64-bit generator, so a
/// seed gives the same gust on every platform and in generated code.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The generator whose sequence `seed` fixes.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in the open interval (0, 1): 53 random bits, offset by half an ulp.
    pub fn next_open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
    }
    /// A standard normal sample (Box-Muller, cosine branch only: one normal per two uniforms,
    /// which keeps the sequence simple to reproduce).
    pub fn next_gaussian(&mut self, math: &Math) -> f64 {
        let u1 = self.next_open01();
        let u2 = self.next_open01();
        (-2.0 * (math.ln)(u1)).sqrt() * (math.cos)(2.0 * core::f64::consts::PI * u2)
    }
}

/// A disturbance signal w(t). Every signal is a smooth function of t between its
/// breakpoints; [`Signal::value`] takes a `side` time strictly inside the current smooth
/// piece, which decides the branch at a discontinuity, so integrators only ever see a
/// smooth input (the driver integrates exactly to every breakpoint).
#[derive(Clone, Debug, PartialEq)]
pub enum Signal {
    /// w = 0 at all times (a disturbance the scenario does not drive).
    Zero,
    /// `amplitude` for t >= start, 0 before.
    Step {
        /// The value from `start` on, in the disturbance's units.
        amplitude: f64,
        /// When it switches on, seconds.
        start: f64,
    },
    /// `amplitude / 2 * (1 - cos(2 pi (t - start) / length))` on [start, start + length):
    /// a single gust with peak `amplitude` at its middle.
    OneMinusCosine {
        /// The peak, at t = start + length / 2, in the disturbance's units.
        amplitude: f64,
        /// When the gust begins, seconds.
        start: f64,
        /// How long it lasts, seconds.
        length: f64,
    },
    /// `amplitude * sin(2 pi frequency (t - start) + phase)` on [start, stop), phase in rad.
    Sine {
        /// The peak value, in the disturbance's units.
        amplitude: f64,
        /// Hz (cycles per second, not rad/s).
        frequency: f64,
        /// The phase at t = start, rad.
        phase: f64,
        /// When it switches on, seconds.
        start: f64,
        /// When it switches off, seconds (0 from then on).
        stop: f64,
    },
    /// Piecewise linear through (t, value) points sorted by t, constant outside.
    Table(Vec<(f64, f64)>),
    /// Piecewise linear through `values[k]` at `t0 + k dt`, constant outside (pre-sampled
    /// Dryden turbulence).
    Sampled {
        /// The time of `values[0]`, seconds.
        t0: f64,
        /// The sample spacing, seconds.
        dt: f64,
        /// The samples, in the disturbance's units.
        values: Vec<f64>,
    },
}

impl Signal {
    /// Dryden vertical turbulence, pre-sampled every `dt` seconds on [0, duration].
    ///
    /// Shaping filter (MIL-F-8785C vertical form) with tau = L / V:
    /// `H(s) = sigma sqrt(tau) (1 + sqrt(3) tau s) / (1 + tau s)^2`, driven by unit white noise
    /// (two-sided PSD 1), so the stationary variance is exactly sigma^2. It is realised as
    /// `H = sigma sqrt(tau) (sqrt(3) a + (1 - sqrt(3)) b)` with the lags `a = n / (1 + tau s)`
    /// and `b = a / (1 + tau s)`, each advanced by its exact zero-order-hold recurrence
    /// `a <- phi a + (1 - phi) n`, phi = exp(-dt / tau), with n a SplitMix64 Gaussian scaled by
    /// 1 / sqrt(dt). The filter first runs for 10 tau (at least 64 samples) so the signal is
    /// stationary from t = 0. With the standard library's functions ([`Math::STD`]).
    pub fn dryden(
        sigma: f64,
        length_scale: f64,
        airspeed: f64,
        seed: u64,
        dt: f64,
        duration: f64,
    ) -> Signal {
        Signal::dryden_with(
            &Math::STD,
            sigma,
            length_scale,
            airspeed,
            seed,
            dt,
            duration,
        )
    }

    /// [`Signal::dryden`] with the functions of `math`.
    pub fn dryden_with(
        math: &Math,
        sigma: f64,
        length_scale: f64,
        airspeed: f64,
        seed: u64,
        dt: f64,
        duration: f64,
    ) -> Signal {
        let tau = length_scale / airspeed;
        let phi = (math.exp)(-dt / tau);
        let gain = sigma * tau.sqrt();
        let noise_scale = 1.0 / dt.sqrt();
        let mut rng = SplitMix64::new(seed);
        let (mut a, mut b) = (0.0f64, 0.0f64);
        let warmup = ((10.0 * tau / dt).ceil() as usize).clamp(64, 1_000_000);
        let samples = (duration / dt).ceil() as usize + 1;
        let mut values = Vec::with_capacity(samples);
        for k in 0..warmup + samples {
            if k >= warmup {
                values.push(gain * (3.0f64.sqrt() * a + (1.0 - 3.0f64.sqrt()) * b));
            }
            let n = rng.next_gaussian(math) * noise_scale;
            b = phi * b + (1.0 - phi) * a;
            a = phi * a + (1.0 - phi) * n;
        }
        Signal::Sampled {
            t0: 0.0,
            dt,
            values,
        }
    }

    /// w(t) on the smooth piece that contains `side`, with the functions of `math`.
    pub fn value(&self, math: &Math, t: f64, side: f64) -> f64 {
        match self {
            Signal::Zero => 0.0,
            Signal::Step { amplitude, start } => {
                if side >= *start {
                    *amplitude
                } else {
                    0.0
                }
            }
            Signal::OneMinusCosine {
                amplitude,
                start,
                length,
            } => one_minus_cosine(math, *amplitude, *start, *length, t, side),
            Signal::Sine {
                amplitude,
                frequency,
                phase,
                start,
                stop,
            } => sine(
                math,
                *amplitude,
                *frequency,
                *phase,
                (*start, *stop),
                t,
                side,
            ),
            Signal::Table(points) => table_value(points, t, side),
            Signal::Sampled { t0, dt, values } => {
                let last = values.len().saturating_sub(1);
                if values.is_empty() {
                    return 0.0;
                }
                let pos = (side - t0) / dt;
                if pos < 0.0 {
                    return values[0];
                }
                let k = pos.floor() as usize;
                if k >= last {
                    return values[last];
                }
                let s = (t - (t0 + k as f64 * dt)) / dt;
                values[k] + s * (values[k + 1] - values[k])
            }
        }
    }

    /// `out[k * stride] = self.value(math, t[k], t[k])` for every k: the right-continuous
    /// value at each sample time, with the variant matched once for the whole block.
    pub fn fill(&self, math: &Math, t: &[f64], out: &mut [f64], stride: usize) {
        let out = out.iter_mut().step_by(stride.max(1)).zip(t);
        match *self {
            Signal::Zero => out.for_each(|(o, _)| *o = 0.0),
            Signal::Step { amplitude, start } => {
                out.for_each(|(o, &tk)| *o = if tk >= start { amplitude } else { 0.0 })
            }
            Signal::OneMinusCosine {
                amplitude,
                start,
                length,
            } => out
                .for_each(|(o, &tk)| *o = one_minus_cosine(math, amplitude, start, length, tk, tk)),
            Signal::Sine {
                amplitude,
                frequency,
                phase,
                start,
                stop,
            } => out.for_each(|(o, &tk)| {
                *o = sine(math, amplitude, frequency, phase, (start, stop), tk, tk)
            }),
            _ => out.for_each(|(o, &tk)| *o = self.value(math, tk, tk)),
        }
    }

    /// Whether the signal is constant on the smooth piece that contains `side`.
    pub fn is_constant(&self, side: f64) -> bool {
        match self {
            Signal::Zero | Signal::Step { .. } => true,
            Signal::OneMinusCosine { start, length, .. } => side < *start || side >= start + length,
            Signal::Sine {
                amplitude,
                start,
                stop,
                ..
            } => *amplitude == 0.0 || side < *start || side >= *stop,
            Signal::Table(points) => {
                points.len() < 2
                    || side < points[0].0
                    || side >= points[points.len() - 1].0
                    || table_value(points, 0.0, side) == table_value(points, 1.0, side)
            }
            Signal::Sampled { t0, dt, values } => {
                values.len() < 2 || side < *t0 || side >= t0 + (values.len() - 1) as f64 * dt
            }
        }
    }

    /// Appends the times where the signal (or its derivative) is not smooth.
    pub fn breakpoints(&self, out: &mut Vec<f64>) {
        match self {
            Signal::Zero => {}
            Signal::Step { start, .. } => out.push(*start),
            Signal::OneMinusCosine { start, length, .. } => {
                out.push(*start);
                out.push(start + length);
            }
            Signal::Sine { start, stop, .. } => {
                out.push(*start);
                out.push(*stop);
            }
            Signal::Table(points) => out.extend(points.iter().map(|p| p.0)),
            Signal::Sampled { t0, dt, values } => {
                out.extend((0..values.len()).map(|k| t0 + k as f64 * dt));
            }
        }
    }
}

/// The 1 - cosine gust on the piece containing `side`, evaluated at `t`.
#[inline]
fn one_minus_cosine(
    math: &Math,
    amplitude: f64,
    start: f64,
    length: f64,
    t: f64,
    side: f64,
) -> f64 {
    if side >= start && side < start + length {
        0.5 * amplitude * (1.0 - (math.cos)(2.0 * core::f64::consts::PI * (t - start) / length))
    } else {
        0.0
    }
}

/// The sine on [start, stop) on the piece containing `side`, evaluated at `t`.
#[inline]
fn sine(
    math: &Math,
    amplitude: f64,
    frequency: f64,
    phase: f64,
    on: (f64, f64),
    t: f64,
    side: f64,
) -> f64 {
    if side >= on.0 && side < on.1 {
        amplitude * (math.sin)(2.0 * core::f64::consts::PI * frequency * (t - on.0) + phase)
    } else {
        0.0
    }
}

/// Piecewise-linear table: the piece is chosen by `side`, then evaluated at `t`.
fn table_value(points: &[(f64, f64)], t: f64, side: f64) -> f64 {
    match points {
        [] => 0.0,
        [only] => only.1,
        _ => {
            let last = points.len() - 1;
            if side < points[0].0 {
                return points[0].1;
            }
            if side >= points[last].0 {
                return points[last].1;
            }
            let mut k = 0;
            while k + 1 < last && side >= points[k + 1].0 {
                k += 1;
            }
            let (t0, v0) = points[k];
            let (t1, v1) = points[k + 1];
            if t1 <= t0 {
                return v1;
            }
            v0 + (t - t0) / (t1 - t0) * (v1 - v0)
        }
    }
}

/// The reference y_r(t) for the output.
#[derive(Clone, Debug, PartialEq)]
pub enum Reference {
    /// `amplitude` for t >= start, 0 before.
    Step {
        /// The value from `start` on, in absolute output units.
        amplitude: f64,
        /// When the step is taken, seconds.
        start: f64,
    },
    /// `slope (t - start)` for t >= start, 0 before.
    Ramp {
        /// Output units per second.
        slope: f64,
        /// When the ramp begins, seconds.
        start: f64,
    },
    /// c0 + c1 t + c2 t^2 + ...
    Poly(Vec<f64>),
}

impl Reference {
    /// y_r(t) on the smooth piece that contains `side` (which decides the branch at a
    /// step or the start of a ramp).
    pub fn value(&self, t: f64, side: f64) -> f64 {
        match self {
            Reference::Step { amplitude, start } => {
                if side >= *start {
                    *amplitude
                } else {
                    0.0
                }
            }
            Reference::Ramp { slope, start } => {
                if side >= *start {
                    slope * (t - start)
                } else {
                    0.0
                }
            }
            Reference::Poly(c) => c.iter().rev().fold(0.0, |acc, ci| acc * t + ci),
        }
    }
    /// `out[k] = self.value(t[k], t[k])` for every k.
    pub fn fill(&self, t: &[f64], out: &mut [f64]) {
        for (o, &tk) in out.iter_mut().zip(t) {
            *o = self.value(tk, tk);
        }
    }
    /// Whether the reference is constant on the smooth piece that contains `side`.
    pub fn is_constant(&self, side: f64) -> bool {
        match self {
            Reference::Step { .. } => true,
            Reference::Ramp { slope, start } => *slope == 0.0 || side < *start,
            Reference::Poly(c) => c.iter().skip(1).all(|ci| *ci == 0.0),
        }
    }
    /// Appends the time where the reference is not smooth (a step's or a ramp's start).
    pub fn breakpoints(&self, out: &mut Vec<f64>) {
        match self {
            Reference::Step { start, .. } | Reference::Ramp { start, .. } => out.push(*start),
            Reference::Poly(_) => {}
        }
    }
}

// ---------------------------------------------------------------------------------------
// The closed loop
// ---------------------------------------------------------------------------------------

/// The plant's right-hand side x' = f(x, u, w) and output y = h(x, w), with the uncertain
/// parameters already fixed for the run.
pub trait Plant {
    /// The number n of plant states: the length of `x` and `dx`.
    fn n_states(&self) -> usize;
    /// The number of disturbance inputs: the length of `w`.
    fn n_disturbances(&self) -> usize;
    /// Writes f(x, u, w) into `dx`; `u` is the input actually applied (after faults).
    fn derivatives(&mut self, x: &[f64], u: f64, w: &[f64], dx: &mut [f64]);
    /// The tracked output y = h(x, w).
    fn output(&mut self, x: &[f64], w: &[f64]) -> f64;
    /// Optional exact Jacobian: writes f(x, u, w) into `dx`, df/dx (row-major n x n) into
    /// `jx` and df/du into `ju`, and returns true. The default returns false, and the
    /// stiff integrator then uses forward differences of [`Plant::derivatives`].
    fn jacobian(
        &mut self,
        _x: &[f64],
        _u: f64,
        _w: &[f64],
        _dx: &mut [f64],
        _jx: &mut [f64],
        _ju: &mut [f64],
    ) -> bool {
        false
    }
    /// Optional exact gradient dh/dx of the output into `g` (length n); returns true. The
    /// default returns false (forward differences are used).
    fn output_gradient(&mut self, _x: &[f64], _w: &[f64], _g: &mut [f64]) -> bool {
        false
    }
    /// The functions the plant is evaluated with, which the closed loop around it uses too
    /// (signals, step-size control); the default is [`Math::STD`].
    fn math(&self) -> Math {
        Math::STD
    }
}

/// An actuator efficiency fault: the applied input is `efficiency * u` on [start, end).
#[derive(Clone, Debug, PartialEq)]
pub struct Fault {
    /// The factor on u while the fault is active (0.2: 80% of the actuator lost); the
    /// factors of overlapping faults multiply.
    pub efficiency: f64,
    /// When the fault begins, seconds (included).
    pub start: f64,
    /// When it ends, seconds (excluded).
    pub end: f64,
}

/// Limits on one state. Model: the state's derivative is first clamped to
/// [-rate, rate]; then at (or beyond) a position bound a derivative pointing outwards is set
/// to zero, and after every accepted step the state is projected back into [min, max]. Use
/// infinities for absent limits.
#[derive(Clone, Debug, PartialEq)]
pub struct StateLimit {
    /// Index of the limited state in the plant's state vector (0 first).
    pub state: usize,
    /// The lower position bound, in the state's units (negative infinity: none).
    pub min: f64,
    /// The upper position bound, in the state's units (infinity: none).
    pub max: f64,
    /// The bound on |dx/dt|, the state's units per second (infinity: none).
    pub rate: f64,
}

/// Everything that defines one closed-loop run apart from the plant.
///
/// State vector of the closed loop: `[x_1..x_n, z_1..z_r]` with `z_1 = int e`,
/// `z_k = int z_(k-1)` (so `z_k = I^k[e]`), all integrators starting at zero, the plant at
/// `x0`. Control law (method.md section 2), in deviations from the operating point:
/// `u = u0 + sum_(i=1..r) gains[i-1] z_(r-i+1) + sum_j gains[r+j] (x_j - x0_j)`.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopConfig {
    /// Reference order r >= 1.
    pub order: usize,
    /// f = [f_1..f_r, f_(r+1)..f_(r+n)]: integral gains first, then state gains.
    pub gains: Vec<f64>,
    /// The plant's operating point x_op (n states; zero for a linear-only model): its
    /// initial state and the point the state gains measure deviations from.
    pub x0: Vec<f64>,
    /// The input at the operating point, added to the law.
    pub u0: f64,
    /// The output's reference y_r(t).
    pub reference: Reference,
    /// One signal per plant disturbance.
    pub disturbances: Vec<Signal>,
    /// The actuator efficiency faults.
    pub faults: Vec<Fault>,
    /// Position and rate limits on plant states.
    pub limits: Vec<StateLimit>,
    /// How the controller runs when the design declares a rate: then the run is the
    /// sampled-data loop ([`Sampling`]); None simulates the continuous-time law above.
    pub sampling: Option<Sampling>,
}

/// The discrete controller of the design's `controller { rate ... }` block: the generated
/// `Controller::step` (the robc crate's `codegen::CONTROLLER`) called every `period` seconds
/// with dt = `period`, its command held between calls (zero-order hold) and, with
/// `delay = 1`, applied one period late. The closed loop then keeps z_1..z_r in its state
/// vector only as the controller's memory: they change at the sample instants, not in
/// between, and the plant sees the held command.
#[derive(Clone, Debug, PartialEq)]
pub struct Sampling {
    /// The sample period h, seconds.
    pub period: f64,
    /// 0: the command computed from the samples at t_k acts from t_k; 1: from t_(k+1).
    pub delay: usize,
    /// The command's lower bound (negative infinity when not declared).
    pub command_min: f64,
    /// The command's upper bound (infinity when not declared).
    pub command_max: f64,
    /// The command's slew limit, input units per second (infinity when not declared).
    pub command_rate: f64,
    /// Conditional integration while the command is limited (`antiwindup stop`).
    pub anti_windup: bool,
}

impl Sampling {
    /// One step of the discrete controller: advances the integrators `z` (z_1..z_r) by one
    /// period with the error `e` held, limits the command and returns it; `last` is the
    /// previous command (the slew limit's reference), updated. These are the operations of
    /// the generated `Controller::step` in the same order, so that the simulation runs the
    /// controller that flies bit for bit (the generated-code test compares the two);
    /// `x` is the plant state and `config` gives the gains and the operating point.
    /// Inputs that are not finite hold the last command and leave `z` alone, as there.
    pub fn step(
        &self,
        config: &LoopConfig,
        z: &mut [f64],
        last: &mut f64,
        e: f64,
        x: &[f64],
    ) -> f64 {
        let dt = self.period;
        if !(e.is_finite() && dt.is_finite() && dt >= 0.0 && x.iter().all(|v| v.is_finite())) {
            return *last;
        }
        let r = z.len();
        let old = z.to_vec();
        for k in 0..r {
            // term = dt^j / j! while summing z_(k+1-j), then dt^(k+1) / (k+1)!.
            let mut term = 1.0;
            let mut acc = 0.0;
            for j in 0..=k {
                acc += old[k - j] * term;
                term *= dt / (j + 1) as f64;
            }
            z[k] = acc + e * term;
        }
        let law = config.law(z, x);
        if !law.is_finite() || z.iter().any(|v| !v.is_finite()) {
            z.copy_from_slice(&old);
            return *last;
        }
        let (mut lo, mut hi) = (self.command_min, self.command_max);
        if self.command_rate.is_finite() {
            lo = lo.max(*last - self.command_rate * dt);
            hi = hi.min(*last + self.command_rate * dt);
        }
        let u = if law < lo {
            lo
        } else if law > hi {
            hi
        } else {
            law
        };
        if u != law && self.anti_windup {
            // Keep the step only if it moves the law back towards the limit.
            let before = config.law(&old, x);
            if (law - before) * (law - u) > 0.0 {
                z.copy_from_slice(&old);
            }
        }
        *last = u;
        u
    }
}

impl LoopConfig {
    /// The product of the efficiencies of the faults active at `side`.
    pub fn efficiency(&self, side: f64) -> f64 {
        let mut eta = [0.0];
        self.efficiency_block(&[side], &mut eta);
        eta[0]
    }

    /// The controller's command u for closed-loop state `y`.
    /// The same sums in the same order as [`LoopConfig::command_block`] (a test holds them
    /// to the same bits); a copy of its own because it runs at every evaluation, where
    /// going through the block form costs 6% of a simulation.
    pub fn command(&self, y: &[f64]) -> f64 {
        let r = self.order;
        let n = self.x0.len();
        let mut u = self.u0;
        let (g_z, g_x) = self.gains.split_at(r.min(self.gains.len()));
        for (g, z) in g_z.iter().zip(y[n..n + r].iter().rev()) {
            u += g * z;
        }
        for ((g, yj), x0j) in g_x.iter().zip(&y[..n]).zip(&self.x0) {
            u += g * (yj - x0j);
        }
        u
    }

    /// The law for integrator states `z` (z_1..z_r) and plant state `x`: the sums of
    /// [`LoopConfig::command`] in the same order, for the discrete controller.
    pub fn law(&self, z: &[f64], x: &[f64]) -> f64 {
        let r = self.order;
        let mut u = self.u0;
        let (g_z, g_x) = self.gains.split_at(r.min(self.gains.len()));
        for (g, zk) in g_z.iter().zip(z.iter().rev()) {
            u += g * zk;
        }
        for ((g, xj), x0j) in g_x.iter().zip(x).zip(&self.x0) {
            u += g * (xj - x0j);
        }
        u
    }

    /// [`LoopConfig::command`] for each closed-loop state in `rows` (n + r per row) into
    /// `u`: u0 + sum f_i z_(r-i+1) + sum f_(r+j) (x_j - x0_j), term by term over the whole
    /// block.
    pub fn command_block(&self, rows: &[f64], u: &mut [f64]) {
        let r = self.order;
        let n = self.x0.len();
        let stride = n + r;
        u.fill(self.u0);
        let (g_z, g_x) = self.gains.split_at(r.min(self.gains.len()));
        for (i, g) in g_z.iter().enumerate() {
            let col = n + r - 1 - i;
            for (uk, row) in u.iter_mut().zip(rows.chunks_exact(stride)) {
                *uk += g * row[col];
            }
        }
        for (j, (g, x0j)) in g_x.iter().zip(&self.x0).enumerate() {
            for (uk, row) in u.iter_mut().zip(rows.chunks_exact(stride)) {
                *uk += g * (row[j] - x0j);
            }
        }
    }

    /// [`LoopConfig::efficiency`] at each time of `t` into `out`, fault by fault.
    pub fn efficiency_block(&self, t: &[f64], out: &mut [f64]) {
        out.fill(1.0);
        for f in &self.faults {
            for (o, &tk) in out.iter_mut().zip(t) {
                if tk >= f.start && tk < f.end {
                    *o *= f.efficiency;
                }
            }
        }
    }

    /// Whether every input of the loop is constant on the smooth piece containing `side`,
    /// so that the closed loop does not depend on t explicitly there.
    pub fn autonomous(&self, side: f64) -> bool {
        self.reference.is_constant(side) && self.disturbances.iter().all(|s| s.is_constant(side))
    }

    /// Every time in (0, duration) where an input of the loop is not smooth, sorted.
    pub fn breakpoints(&self, duration: f64) -> Vec<f64> {
        let mut out = Vec::new();
        self.reference.breakpoints(&mut out);
        for s in &self.disturbances {
            s.breakpoints(&mut out);
        }
        for f in &self.faults {
            out.push(f.start);
            out.push(f.end);
        }
        out.retain(|t| *t > 0.0 && *t < duration && t.is_finite());
        out.sort_by(|a, b| a.total_cmp(b));
        out.dedup();
        out
    }
}

/// A right-hand side y' = F(t, y) for the integrators.
pub trait Rhs {
    /// The dimension of y.
    fn dim(&self) -> usize;
    /// Announces that the next evaluations lie in [t0, t1], an interval with no breakpoint
    /// inside it.
    fn set_interval(&mut self, t0: f64, t1: f64);
    /// Writes F(t, y) into `dy`.
    fn eval(&mut self, t: f64, y: &[f64], dy: &mut [f64]);
    /// Whether F does not depend on t explicitly on the current interval (then the
    /// Rosenbrock method skips its dF/dt evaluation).
    fn autonomous(&self) -> bool;
    /// Projects an accepted state back onto its constraints (position limits).
    fn project(&mut self, y: &mut [f64]);
    /// Optional exact Jacobian: writes F(t, y) into `f` and dF/dy (row-major) into `jac`
    /// and returns true; the default returns false (forward differences are used).
    fn jacobian(&mut self, _t: f64, _y: &[f64], _f: &mut [f64], _jac: &mut [f64]) -> bool {
        false
    }
    /// The functions the integrator's step-size control calls; the default is [`Math::STD`].
    fn math(&self) -> Math {
        Math::STD
    }
}

/// The plant in closed loop with the controller: an [`Rhs`] of dimension n + r.
pub struct ClosedLoop<'a, P: Plant> {
    /// The plant, its parameters fixed for the run.
    pub plant: &'a mut P,
    /// The controller and the scenario's inputs around the plant.
    pub config: &'a LoopConfig,
    /// The plant's functions ([`Plant::math`]).
    math: Math,
    side: f64,
    /// The actuator efficiency on the current interval (faults change only at breakpoints).
    eta: f64,
    /// Whether the loop is autonomous on the current interval.
    autonomous: bool,
    /// Per disturbance, its value if it is constant on the current interval.
    w_fixed: Vec<Option<f64>>,
    w: Vec<f64>,
    /// Work arrays of [`Rhs::jacobian`]: df/dx, df/du, dh/dx.
    jx: Vec<f64>,
    ju: Vec<f64>,
    gh: Vec<f64>,
    /// The columns of the last block of samples (see [`Samples`]).
    block: SampleColumns,
    /// With a sampled controller ([`LoopConfig::sampling`]): the command the plant sees
    /// until the next sample instant (before faults). None: the continuous-time law.
    held: Option<f64>,
}

/// Work arrays for [`Samples`]: per sample u, y_r, e and the efficiency, and the
/// disturbances row by row.
#[derive(Default)]
struct SampleColumns {
    u: Vec<f64>,
    reference: Vec<f64>,
    error: Vec<f64>,
    efficiency: Vec<f64>,
    w: Vec<f64>,
}

impl<'a, P: Plant> ClosedLoop<'a, P> {
    /// The loop of `plant` and `config` under the continuous-time law (no command held),
    /// its inputs on the piece at t = 0 until [`Rhs::set_interval`] announces another.
    pub fn new(plant: &'a mut P, config: &'a LoopConfig) -> ClosedLoop<'a, P> {
        let w = vec![0.0; plant.n_disturbances()];
        let n = config.x0.len();
        let math = plant.math();
        ClosedLoop {
            plant,
            config,
            math,
            side: 0.0,
            eta: config.efficiency(0.0),
            autonomous: false,
            w_fixed: vec![None; w.len()],
            w,
            jx: vec![0.0; n * n],
            ju: vec![0.0; n],
            gh: vec![0.0; n],
            block: SampleColumns::default(),
            held: None,
        }
    }

    /// Holds the command `u` (before faults) from now until the next call: the zero-order
    /// hold of the sampled loop. The integrators in the state vector are then constant.
    pub fn hold(&mut self, u: f64) {
        self.held = Some(u);
    }

    /// The tracking error e = y - y_r measured at time `t` from the plant state `x`, the
    /// inputs right-continuous there (as the output samples see them).
    fn error_at(&mut self, t: f64, x: &[f64]) -> f64 {
        let side = [t];
        self.w.fill(0.0);
        for (j, signal) in self.config.disturbances.iter().enumerate() {
            if let Some(w) = self.w.get_mut(j..) {
                signal.fill(&self.math, &side, w, 1);
            }
        }
        self.plant.output(x, &self.w) - self.config.reference.value(t, t)
    }

    /// The command at closed-loop state `y`: the held one, or the continuous law.
    fn command_at(&self, y: &[f64]) -> f64 {
        match self.held {
            Some(u) => u,
            None => self.config.command(y),
        }
    }

    /// The disturbances at t on the current interval: those constant there were computed
    /// once by `set_interval`.
    fn load_disturbances(&mut self, t: f64) {
        let side = self.side;
        for ((wk, s), fixed) in self
            .w
            .iter_mut()
            .zip(&self.config.disturbances)
            .zip(&self.w_fixed)
        {
            *wk = match fixed {
                Some(v) => *v,
                None => s.value(&self.math, t, side),
            };
        }
    }

    /// The recorded quantities at the times `t` of closed-loop states `rows` (one row of
    /// n + r per time), right-continuous (discontinuities at t are taken as already
    /// happened), handed to `on_samples`. Each quantity is computed for the whole block in
    /// one loop, which is what makes 1 ms output cheap. If u or e is not finite, the
    /// samples before it are handed on and the divergence is returned.
    pub fn sample_block(
        &mut self,
        first: usize,
        t: &[f64],
        rows: &[f64],
        on_samples: &mut dyn FnMut(&Samples<'_>) -> bool,
    ) -> Result<(), Failure> {
        let cfg = self.config;
        let n = cfg.x0.len();
        let stride = n + cfg.order;
        let m = self.w.len();
        let c = t.len();
        let b = &mut self.block;
        for col in [&mut b.u, &mut b.reference, &mut b.error, &mut b.efficiency] {
            col.resize(c, 0.0);
        }
        // Zero first: a plant disturbance without a signal stays 0.
        b.w.clear();
        b.w.resize(c * m, 0.0);
        for (j, signal) in cfg.disturbances.iter().enumerate().take(m) {
            signal.fill(&self.math, t, &mut b.w[j..], m);
        }
        cfg.reference.fill(t, &mut b.reference);
        let rows = &rows[..c * stride];
        match self.held {
            // A block of samples lies between two sample instants: one held command.
            Some(u) => b.u.fill(u),
            None => cfg.command_block(rows, &mut b.u),
        }
        let outs = b.error.iter_mut().zip(rows.chunks_exact(stride));
        if m == 0 {
            // (No chunks of 0: every sample gets the empty disturbance vector.)
            for ((e, row), yr) in outs.zip(&b.reference) {
                *e = self.plant.output(&row[..n], &[]) - yr;
            }
        } else {
            for (((e, row), w), yr) in outs.zip(b.w.chunks_exact(m)).zip(&b.reference) {
                *e = self.plant.output(&row[..n], w) - yr;
            }
        }
        cfg.efficiency_block(t, &mut b.efficiency);
        let finite =
            b.u.iter()
                .zip(&b.error)
                .position(|(u, e)| !(u.is_finite() && e.is_finite()))
                .unwrap_or(c);
        if finite > 0 {
            let go_on = on_samples(&Samples {
                first,
                t: &t[..finite],
                rows: &rows[..finite * stride],
                stride,
                n,
                u: &b.u[..finite],
                reference: &b.reference[..finite],
                error: &b.error[..finite],
                efficiency: &b.efficiency[..finite],
                w: &b.w[..finite * m],
                m,
            });
            if !go_on {
                return Err(Failure::Stopped { t: t[finite - 1] });
            }
        }
        match t.get(finite) {
            Some(&t) => Err(Failure::Diverged { t }),
            None => Ok(()),
        }
    }
}

impl<P: Plant> Rhs for ClosedLoop<'_, P> {
    fn dim(&self) -> usize {
        self.config.x0.len() + self.config.order
    }
    fn set_interval(&mut self, t0: f64, t1: f64) {
        let side = 0.5 * (t0 + t1);
        self.side = side;
        self.eta = self.config.efficiency(side);
        self.autonomous = self.config.autonomous(side);
        for (fixed, s) in self.w_fixed.iter_mut().zip(&self.config.disturbances) {
            *fixed = s.is_constant(side).then(|| s.value(&self.math, side, side));
        }
    }
    fn autonomous(&self) -> bool {
        self.autonomous
    }
    fn math(&self) -> Math {
        self.math
    }
    fn eval(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let cfg = self.config;
        let n = cfg.x0.len();
        let side = self.side;
        self.load_disturbances(t);
        let u = self.command_at(y) * self.eta;
        let (x, z) = y.split_at(n);
        let (dx, dz) = dy.split_at_mut(n);
        self.plant.derivatives(x, u, &self.w, dx);
        for lim in &cfg.limits {
            let mut d = dx[lim.state].clamp(-lim.rate, lim.rate);
            let xi = x[lim.state];
            if (xi >= lim.max && d > 0.0) || (xi <= lim.min && d < 0.0) {
                d = 0.0;
            }
            dx[lim.state] = d;
        }
        if self.held.is_some() {
            // The discrete controller's integrators move only at the sample instants.
            dz.fill(0.0);
            return;
        }
        let e = self.plant.output(x, &self.w) - cfg.reference.value(t, side);
        dz[0] = e;
        dz[1..cfg.order].copy_from_slice(&z[..cfg.order - 1]);
    }
    fn project(&mut self, y: &mut [f64]) {
        for lim in &self.config.limits {
            y[lim.state] = y[lim.state].clamp(lim.min, lim.max);
        }
    }
    /// The exact closed-loop Jacobian from the plant's (method.md section 2): with
    /// u = eta (u0 + sum f_i z_(r-i+1) + sum f_(r+j) (x_j - x0_j)),
    /// dF_x/dx = f_x + eta f_u f_state, dF_x/dz_k = eta f_u f_(r-k), de/dx = h_x and the
    /// integrator chain z_k' = z_(k-1). A limited state whose derivative is clamped to its
    /// rate or stopped at a position bound has a zero row, as the clamped F has.
    fn jacobian(&mut self, t: f64, y: &[f64], f: &mut [f64], jac: &mut [f64]) -> bool {
        let cfg = self.config;
        let n = cfg.x0.len();
        let r = cfg.order;
        let dim = n + r;
        let side = self.side;
        self.load_disturbances(t);
        let eta = self.eta;
        let u = self.command_at(y) * eta;
        // A held command does not depend on the state: no feedback terms in the Jacobian.
        let sampled = self.held.is_some();
        let (x, z) = y.split_at(n);
        if !self
            .plant
            .jacobian(x, u, &self.w, &mut f[..n], &mut self.jx, &mut self.ju)
            || !self.plant.output_gradient(x, &self.w, &mut self.gh)
        {
            return false;
        }
        jac[..dim * dim].fill(0.0);
        for i in 0..n {
            let fu = if sampled { 0.0 } else { self.ju[i] * eta };
            let row = &mut jac[i * dim..(i + 1) * dim];
            for j in 0..n {
                row[j] = self.jx[i * n + j] + fu * cfg.gains[r + j];
            }
            for k in 0..r {
                row[n + k] = fu * cfg.gains[r - 1 - k];
            }
        }
        for lim in &cfg.limits {
            let s = lim.state;
            let mut d = f[s].clamp(-lim.rate, lim.rate);
            let clamped = d != f[s];
            let xi = x[s];
            let stopped = (xi >= lim.max && d > 0.0) || (xi <= lim.min && d < 0.0);
            if stopped {
                d = 0.0;
            }
            f[s] = d;
            if clamped || stopped {
                jac[s * dim..(s + 1) * dim].fill(0.0);
            }
        }
        if sampled {
            // Constant integrators: zero rows, as in `eval`.
            f[n..dim].fill(0.0);
            return true;
        }
        f[n] = self.plant.output(x, &self.w) - cfg.reference.value(t, side);
        jac[n * dim..n * dim + n].copy_from_slice(&self.gh);
        for k in 1..r {
            f[n + k] = z[k - 1];
            jac[(n + k) * dim + n + k - 1] = 1.0;
        }
        true
    }
}

// ---------------------------------------------------------------------------------------
// Dense LU with partial pivoting (row-major n x n)
// ---------------------------------------------------------------------------------------

/// Evaluates `$body` with the constant `$N` equal to `$n` when that is at most 8, else 0:
/// the copies of a vector routine for the small closed loops robc usually simulates, with
/// the size known at compile time so that the loops unroll. Each routine reads
/// `N == 0` as "any size" and then takes the size from its argument.
#[cfg(not(target_arch = "wasm32"))]
macro_rules! by_size {
    ($n:expr, $N:ident => $body:expr) => {
        by_size!(@arms $n, $N, $body; 1 2 3 4 5 6 7 8)
    };
    (@arms $n:expr, $N:ident, $body:expr; $($k:literal)*) => {
        match $n {
            $($k => {
                const $N: usize = $k;
                $body
            })*
            _ => {
                const $N: usize = 0;
                $body
            }
        }
    };
}

/// In WebAssembly, size over speed: one copy, for any size (the same arithmetic in the
/// same order, so the same bits).
#[cfg(target_arch = "wasm32")]
macro_rules! by_size {
    ($n:expr, $N:ident => $body:expr) => {{
        const $N: usize = 0;
        $body
    }};
}

/// Factors `a` in place (L unit lower, U upper, row swaps in `piv`). Returns false if a
/// pivot is exactly zero or not finite.
pub fn lu_factor(a: &mut [f64], n: usize, piv: &mut [usize]) -> bool {
    lu_factor_n(&mut a[..n * n], n, &mut piv[..n])
}

#[inline(always)]
fn lu_factor_n(a: &mut [f64], n: usize, piv: &mut [usize]) -> bool {
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let inv = 1.0 / a[k * n + k];
        for i in k + 1..n {
            let l = a[i * n + k] * inv;
            a[i * n + k] = l;
            if l != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= l * a[k * n + j];
                }
            }
        }
    }
    true
}

/// The continuous extension of a Rosenbrock step of size h from t, y0 -> y1 with dense
/// vectors D1..D3 (one after the other in `dense`), at each time of `times`, one row of n
/// per time in `out`: y(s) = (1 - s) y0 + s (y1 + (1 - s) (D1 + s (D2 + s D3))),
/// s = (t_k - t) / h. Sized copies for small n, as in [`lu_solve`].
fn interpolate(
    n: usize,
    step: (f64, f64),
    times: &[f64],
    ends: (&[f64], &[f64]),
    dense: &[f64],
    out: &mut [f64],
) {
    by_size!(n, N => interpolate_n(if N == 0 { n } else { N }, step, times, ends, dense, out))
}

#[inline(always)]
fn interpolate_n(
    n: usize,
    (t, h): (f64, f64),
    times: &[f64],
    (y0, y1): (&[f64], &[f64]),
    dense: &[f64],
    out: &mut [f64],
) {
    let (y0, y1) = (&y0[..n], &y1[..n]);
    let (d1, d2, d3) = (&dense[..n], &dense[n..2 * n], &dense[2 * n..3 * n]);
    for (&tk, row) in times.iter().zip(out.chunks_exact_mut(n)) {
        let sk = (tk - t) / h;
        let s1 = 1.0 - sk;
        for k in 0..n {
            row[k] = s1 * y0[k] + sk * (y1[k] + s1 * (d1[k] + sk * (d2[k] + sk * d3[k])));
        }
    }
}

/// Solves A x = b in place with the factors from [`lu_factor`]. Small systems (the usual
/// closed loops) go through a copy of the loop with the size known at compile time, which
/// the optimiser unrolls without bounds checks; the arithmetic is the same, in the same
/// order, for every size.
pub fn lu_solve(a: &[f64], n: usize, piv: &[usize], b: &mut [f64]) {
    by_size!(n, N => {
        let n = if N == 0 { n } else { N };
        lu_solve_n(&a[..n * n], n, &piv[..n], &mut b[..n])
    })
}

#[inline(always)]
fn lu_solve_n(a: &[f64], n: usize, piv: &[usize], b: &mut [f64]) {
    for k in 0..n {
        b.swap(k, piv[k]);
    }
    for i in 1..n {
        let mut s = b[i];
        for j in 0..i {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i * n + j] * b[j];
        }
        b[i] = s / a[i * n + i];
    }
}

// ---------------------------------------------------------------------------------------
// Integrators
// ---------------------------------------------------------------------------------------

/// The integration methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Rodas4 (Hairer & Wanner, Solving ODEs II, section IV.7): a 6-stage Rosenbrock method
    /// of order 4 with an embedded order-3 solution, L-stable and stiffly accurate. The
    /// Jacobian is evaluated at every step: exact when the plant provides
    /// [`Plant::jacobian`] and [`Plant::output_gradient`], else forward differences; dF/dt
    /// is a forward difference (skipped where the loop is autonomous). Error control: the
    /// difference of the two solutions (the last stage), in the RMS norm weighted by
    /// `atol + rtol max(|y|, |y_new|)`; steps with norm <= 1 are accepted. Next step:
    /// `h * min(clamp(0.9 err^(-1/4), 1/6, 5), clamp(0.9 (h / h_prev) (err_prev / err^2)^(1/4),
    /// 1/6, 5))` (Gustafsson's predictive controller, as in Hairer's RODAS; the second term
    /// only once a step of the current interval was accepted), no increase right after a
    /// rejection.
    Rodas4,
    /// Rodas5P (Steinebach 2023): an 8-stage Rosenbrock method of order 5 with an
    /// embedded order-4 solution, L-stable and stiffly accurate, with an order-4 continuous
    /// extension; the default. Jacobian, dF/dt and error control as for
    /// [`Method::Rodas4`], with the exponent 1/5 in place of 1/4.
    Rodas5P,
    /// Classical fixed-step Runge-Kutta of order 4; no error control. Each interval between
    /// stops is split into equal steps no longer than the fixed step.
    Rk4,
    /// Dormand-Prince 5(4) (the FSAL pair of DOPRI5), local extrapolation. Error control:
    /// the order-4/5 difference in the same weighted RMS norm; next step
    /// `h * clamp(0.9 err^(-1/5), 0.2, 10)`.
    DormandPrince,
}

impl Method {
    /// The tableau of a Rosenbrock method, `None` for the explicit ones.
    fn rosenbrock(self) -> Option<&'static Rosenbrock> {
        match self {
            Method::Rodas4 => Some(&RODAS4),
            Method::Rodas5P => Some(&RODAS5P),
            Method::Rk4 | Method::DormandPrince => None,
        }
    }
}

/// Counters of the work done.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps (RK4: every step).
    pub steps: u64,
    /// Steps the error control rejected.
    pub rejected: u64,
    /// Evaluations of the right-hand side, those of finite-difference Jacobians and dF/dt
    /// included; an exact Jacobian, with F alongside, counts as one.
    pub rhs_evals: u64,
    /// Jacobians of the Rosenbrock methods, exact or by differences: one at each point a
    /// step starts from, none more when a rejected step is retried.
    pub jacobians: u64,
}

/// Why an integration stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Failure {
    /// A state became NaN, infinite or larger than the blow-up bound, or the command or
    /// the error at an output sample was not finite.
    Diverged {
        /// When it was detected, seconds.
        t: f64,
    },
    /// The step-size control drove the step below round-off.
    StepTooSmall {
        /// Where the step would have started, seconds.
        t: f64,
    },
    /// The model's derivatives or their Jacobian were not finite at a finite state (an
    /// intermediate value overflowed in f64, as written): the implicit method cannot step.
    NotFinite {
        /// Where the step started, seconds.
        t: f64,
    },
    /// The iteration matrix of the implicit method was singular.
    Singular {
        /// Where the step started, seconds.
        t: f64,
    },
    /// More steps than the configured maximum.
    TooManySteps {
        /// The end of the step that was one too many, seconds.
        t: f64,
    },
    /// The sample callback of [`run_while`] asked to stop after the block ending at `t`.
    Stopped {
        /// The time of the block's last sample, seconds.
        t: f64,
    },
}

/// Integrator settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The integration method.
    pub method: Method,
    /// Relative tolerance of the adaptive methods; RK4 ignores it.
    pub rtol: f64,
    /// Absolute tolerance of the adaptive methods, the same for every component of the
    /// closed-loop state (plant states and integrators); RK4 ignores it.
    pub atol: f64,
    /// RK4's step; also the largest step of the adaptive methods.
    pub h_max: f64,
    /// |state| above this counts as divergence.
    pub blow_up: f64,
    /// Most steps a [`Stepper`] takes ([`Stats::steps`]; one stepper per [`run`]) before
    /// [`Failure::TooManySteps`].
    pub max_steps: u64,
    /// Rosenbrock methods only: step past output times and sample them with the method's
    /// continuous extension (order 3 for Rodas4, 4 for Rodas5P) instead of stopping at each.
    /// Breakpoints and the final time are still hit exactly. `false`: stop exactly at
    /// every output time.
    pub dense: bool,
}

// Rodas4 coefficients, transcribed from Hairer's RODAS (METH = 1).
const RO_GAMMA: f64 = 0.25;
const RO_C2: f64 = 0.386;
const RO_C3: f64 = 0.21;
const RO_C4: f64 = 0.63;
const RO_D: [f64; 4] = [0.25, -0.1043, 0.1035, -0.036_200_000_000_000_23];
const RO_A: [[f64; 4]; 4] = [
    [1.544, 0.0, 0.0, 0.0],
    [0.946_678_528_081_582_6, 0.255_701_169_898_328_4, 0.0, 0.0],
    [
        3.314_825_187_068_521,
        2.896_124_015_972_201,
        0.998_641_913_997_781_7,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
    ],
];
const RO_C: [[f64; 5]; 5] = [
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [
        -2.430_093_356_833_875,
        -0.206_359_915_709_191_5,
        0.0,
        0.0,
        0.0,
    ],
    [
        -0.107_352_905_815_137_5,
        -9.594_562_251_023_355,
        -20.470_286_148_096_16,
        0.0,
        0.0,
    ],
    [
        7.496_443_313_967_647,
        -10.246_804_314_643_52,
        -33.999_903_528_199_05,
        11.708_908_932_061_6,
        0.0,
    ],
    [
        8.083_246_795_921_522,
        -7.981_132_988_064_893,
        -31.521_594_328_743_71,
        16.319_305_431_231_36,
        -6.058_818_238_834_054,
    ],
];

// Rodas4 dense output: y(s) = (1 - s) y0 + s (y1 + (1 - s) (D1 + s D2)),
// D1 = sum h2j k_j, D2 = sum h3j k_j.
const RO_H: [[f64; 5]; 2] = [
    [
        10.126_235_083_445_86,
        -7.487_995_877_610_167,
        -34.800_918_615_557_47,
        -7.992_771_707_568_823,
        1.025_137_723_295_662,
    ],
    [
        -0.676_280_339_280_125_3,
        6.087_714_651_680_015,
        16.430_843_208_924_78,
        24.767_225_114_183_86,
        -6.594_389_125_716_872,
    ],
];

// Rodas5P coefficients (Steinebach, "Construction of Rosenbrock-Wanner method Rodas5P and
// numerical benchmarks within the Julia Differential Equations package", BIT 63, 2023), in
// the same form as Rodas4 above: stages 2..6 from y + sum a_sj k_j, stages 7 and 8 continue
// from the previous stage value plus the previous increment, all at c = 1.
const R5_GAMMA: f64 = 0.211_937_563_194_290_14;
const R5_CS: [f64; 8] = [
    0.0,
    0.635_812_689_582_870_4,
    0.409_579_839_339_753_5,
    0.976_930_672_506_071_6,
    0.428_840_360_955_866_4,
    1.0,
    1.0,
    1.0,
];
const R5_D: [f64; 5] = [
    0.211_937_563_194_290_14,
    -0.423_875_126_388_580_27,
    -0.338_462_712_623_592_4,
    1.804_645_287_288_273_4,
    2.325_825_639_765_069,
];
const R5_A: [&[f64]; 5] = [
    &[3.0],
    &[2.849_394_379_747_939, 0.458_422_422_044_639_23],
    &[
        -6.954_028_509_809_101,
        2.489_845_061_869_568,
        -10.358_996_098_473_584,
    ],
    &[
        2.802_998_627_562_896_4,
        0.507_246_473_622_820_6,
        -0.398_831_254_177_052_4,
        -0.047_211_872_304_046_41,
    ],
    &[
        -7.502_846_399_306_121,
        2.561_846_144_803_919,
        -11.627_539_656_261_098,
        -0.182_687_676_599_422_56,
        0.030_198_172_008_377_946,
    ],
];
const R5_C: [&[f64]; 7] = [
    &[-14.155_112_264_123_755],
    &[-17.972_960_358_859_52, -2.859_693_295_451_294],
    &[
        147.121_502_757_117_16,
        -1.412_214_027_182_13,
        71.689_402_513_023_58,
    ],
    &[
        165.435_170_248_716_76,
        -0.459_282_345_649_112_6,
        42.909_383_369_586_03,
        -5.961_986_721_573_306,
    ],
    &[
        24.854_864_614_690_072,
        -3.000_922_700_283_218_6,
        47.493_111_002_076_8,
        5.581_419_782_155_812_5,
        -0.661_069_182_524_947_1,
    ],
    &[
        30.912_732_140_285_99,
        -3.120_824_334_993_797_4,
        77.799_546_460_708_92,
        34.286_460_282_947_83,
        -19.097_331_116_725_623,
        -28.087_943_162_872_662,
    ],
    &[
        37.802_771_233_905_63,
        -3.257_196_902_907_227_6,
        112.269_188_494_963_27,
        66.934_723_124_404_7,
        -40.066_189_370_910_02,
        -54.667_802_628_779_68,
        -9.488_616_523_096_27,
    ],
];
// Rodas5P dense output (order 4): y(s) = (1 - s) y0 + s (y1 + (1 - s) (D1 + s (D2 + s D3))).
const R5_H: [&[f64]; 3] = [
    &[
        25.948_786_856_663_858,
        -2.557_972_484_584_623_5,
        10.433_815_404_888_879,
        -2.367_925_102_268_520_4,
        0.524_948_541_321_073,
        1.124_108_831_045_040_4,
        0.427_287_619_443_187_4,
        -0.172_022_210_701_554_93,
    ],
    &[
        -9.915_688_506_951_71,
        -0.968_994_459_411_515_4,
        3.043_803_724_297_845_3,
        -24.495_224_566_215_796,
        20.176_138_334_709_044,
        15.980_663_614_246_51,
        -6.789_040_303_419_874,
        -6.710_236_069_923_372,
    ],
    &[
        11.419_903_575_922_262,
        2.887_964_514_613_699_4,
        72.921_379_959_960_29,
        80.125_118_346_226_43,
        -52.072_871_366_152_654,
        -59.789_936_252_667_29,
        -0.155_826_842_827_519_13,
        4.883_087_185_713_722,
    ],
];

/// A Rosenbrock method in Hairer's form: stage i solves
/// (I / (h gamma) - J) k_i = F(t + c_i h, Y_i) + sum_(j<i) (C_ij / h) k_j + h d_i dF/dt,
/// with Y_1 = y, Y_i = y + sum_(j<i) a_ij k_j for the stages with an `a` row and
/// Y_i = Y_(i-1) + k_(i-1) for the rest; y_new = Y_s + k_s, and k_s is the error estimate
/// (both methods are stiffly accurate). Dense output from the `h` rows (see R5_H).
struct Rosenbrock {
    gamma: f64,
    /// c_i for every stage.
    cs: &'static [f64],
    /// Rows a_(i, 1..i-1) for stages 2..=a.len() + 1 (only the first i - 1 entries used).
    a: &'static [&'static [f64]],
    /// Rows C_(i, 1..i-1) for stages 2..=s.
    c: &'static [&'static [f64]],
    /// d_i for the first d.len() stages (zero after).
    d: &'static [f64],
    /// Dense-output rows D_m = sum_j h_mj k_j.
    h: &'static [&'static [f64]],
    /// 1 / (order of the error estimate + 1), the step-size exponent.
    expo: f64,
}

const RODAS4: Rosenbrock = Rosenbrock {
    gamma: RO_GAMMA,
    cs: &[0.0, RO_C2, RO_C3, RO_C4, 1.0, 1.0],
    a: &[&RO_A[0], &RO_A[1], &RO_A[2], &RO_A[3]],
    c: &[&RO_C[0], &RO_C[1], &RO_C[2], &RO_C[3], &RO_C[4]],
    d: &RO_D,
    h: &[&RO_H[0], &RO_H[1]],
    expo: 0.25,
};

const RODAS5P: Rosenbrock = Rosenbrock {
    gamma: R5_GAMMA,
    cs: &R5_CS,
    a: &R5_A,
    c: &R5_C,
    d: &R5_D,
    h: &R5_H,
    expo: 0.2,
};

/// The most stages of any method here (Rodas5P).
const MAX_STAGES: usize = 8;
/// The most dense-output rows (Rodas5P); methods with fewer leave the rest zero.
const DENSE_ROWS: usize = 3;

// Dormand-Prince 5(4) coefficients.
const DP_C: [f64; 6] = [0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const DP_A: [[f64; 6]; 6] = [
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const DP_E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Receives dense-output samples block by block: `(system, index into the times of the
/// first, their times, y at each of them, one row of `dim` after the other)`; an error
/// stops the integration.
pub type DenseSink<'a, R> = dyn FnMut(&mut R, usize, &[f64], &[f64]) -> Result<(), Failure> + 'a;

/// An integrator with its work arrays and its step-size proposal, which it carries from one
/// interval to the next.
pub struct Stepper {
    /// The method and its tolerances.
    pub settings: Settings,
    /// The work done so far, over every interval.
    pub stats: Stats,
    n: usize,
    h: f64,
    k: Vec<Vec<f64>>,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    f0: Vec<f64>,
    ft: Vec<f64>,
    jac: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    fsal_valid: bool,
    /// The dense-output states of the samples inside the last accepted step, row by row.
    yblock: Vec<f64>,
    /// Dense-output vectors D_1..D_3 of the last accepted step, one after the other.
    dense: Vec<f64>,
}

impl Stepper {
    /// A stepper for a system of dimension `n`, with no step size proposed yet.
    pub fn new(settings: Settings, n: usize) -> Stepper {
        Stepper {
            settings,
            stats: Stats::default(),
            n,
            h: 0.0,
            k: vec![vec![0.0; n]; MAX_STAGES],
            ytmp: vec![0.0; n],
            ynew: vec![0.0; n],
            f0: vec![0.0; n],
            ft: vec![0.0; n],
            jac: vec![0.0; n * n],
            lu: vec![0.0; n * n],
            piv: vec![0; n],
            fsal_valid: false,
            yblock: Vec::new(),
            dense: vec![0.0; DENSE_ROWS * n],
        }
    }

    /// Integrates `y` from `t0` to exactly `t1` (t1 > t0); the interval must contain no
    /// breakpoint of the right-hand side in its interior.
    pub fn advance<R: Rhs>(
        &mut self,
        sys: &mut R,
        t0: f64,
        y: &mut [f64],
        t1: f64,
    ) -> Result<(), Failure> {
        sys.set_interval(t0, t1);
        self.fsal_valid = false;
        match self.settings.method {
            Method::Rk4 => self.advance_rk4(sys, t0, y, t1),
            Method::Rodas4 | Method::Rodas5P | Method::DormandPrince => {
                self.advance_adaptive(sys, t0, y, t1, &[], &mut |_, _, _, _| Ok(()))
            }
        }
    }

    /// Like [`Stepper::advance`] with a Rosenbrock method, but also samples the solution at
    /// every time in `times` (sorted, inside (t0, t1)) from the continuous extension,
    /// handing the samples inside each accepted step to `emit` as one block. Other methods
    /// stop at each time instead (blocks of one).
    pub fn advance_dense<R: Rhs>(
        &mut self,
        sys: &mut R,
        t0: f64,
        y: &mut [f64],
        t1: f64,
        times: &[f64],
        emit: &mut DenseSink<'_, R>,
    ) -> Result<(), Failure> {
        if self.settings.method.rosenbrock().is_none() {
            let mut t = t0;
            for (k, &tk) in times.iter().enumerate() {
                self.advance(sys, t, y, tk)?;
                emit(sys, k, &times[k..=k], y)?;
                t = tk;
            }
            return self.advance(sys, t, y, t1);
        }
        sys.set_interval(t0, t1);
        self.advance_adaptive(sys, t0, y, t1, times, emit)
    }

    fn check(&self, y: &[f64], t: f64) -> Result<(), Failure> {
        if y.iter()
            .all(|v| v.is_finite() && v.abs() <= self.settings.blow_up)
        {
            Ok(())
        } else {
            Err(Failure::Diverged { t })
        }
    }

    fn advance_rk4<R: Rhs>(
        &mut self,
        sys: &mut R,
        t0: f64,
        y: &mut [f64],
        t1: f64,
    ) -> Result<(), Failure> {
        let n = self.n;
        let steps = ((t1 - t0) / self.settings.h_max * (1.0 - 1e-12))
            .ceil()
            .max(1.0) as u64;
        let h = (t1 - t0) / steps as f64;
        for s in 0..steps {
            let t = t0 + s as f64 * h;
            let [k1, k2, k3, k4, ..] = &mut self.k[..] else {
                // Invariant: `k` always holds 7 work vectors (see `new`).
                return Err(Failure::Singular { t });
            };
            sys.eval(t, y, k1);
            for i in 0..n {
                self.ytmp[i] = y[i] + 0.5 * h * k1[i];
            }
            sys.eval(t + 0.5 * h, &self.ytmp, k2);
            for i in 0..n {
                self.ytmp[i] = y[i] + 0.5 * h * k2[i];
            }
            sys.eval(t + 0.5 * h, &self.ytmp, k3);
            for i in 0..n {
                self.ytmp[i] = y[i] + h * k3[i];
            }
            sys.eval(t + h, &self.ytmp, k4);
            for i in 0..n {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            sys.project(y);
            self.stats.steps += 1;
            self.stats.rhs_evals += 4;
            let t_end = if s + 1 == steps { t1 } else { t + h };
            self.check(y, t_end)?;
            if self.stats.steps > self.settings.max_steps {
                return Err(Failure::TooManySteps { t: t_end });
            }
        }
        Ok(())
    }

    fn error_norm(&self, err: &[f64], y: &[f64], ynew: &[f64]) -> f64 {
        let s = &self.settings;
        let mut sum = 0.0;
        for i in 0..self.n {
            let sk = s.atol + s.rtol * y[i].abs().max(ynew[i].abs());
            let q = err[i] / sk;
            sum += q * q;
        }
        (sum / self.n as f64).sqrt()
    }

    fn advance_adaptive<R: Rhs>(
        &mut self,
        sys: &mut R,
        t0: f64,
        y: &mut [f64],
        t1: f64,
        times: &[f64],
        emit: &mut DenseSink<'_, R>,
    ) -> Result<(), Failure> {
        let mut t = t0;
        let mut pending = 0;
        // The last accepted step and its error, for the predictive controller.
        let mut previous: Option<(f64, f64)> = None;
        let rosenbrock = self.settings.method.rosenbrock();
        let powf = sys.math().powf;
        if self.h <= 0.0 {
            self.h = (1e-4 * (t1 - t0).max(1e-3)).min(self.settings.h_max);
        }
        let mut reject = false;
        let mut new_point = true;
        loop {
            let remaining = t1 - t;
            let last = self.h >= remaining * (1.0 - 1e-10);
            // Avoid a sliver of a last step: split what is left in two equal steps.
            let h = if last {
                remaining
            } else if 2.0 * self.h > remaining {
                0.5 * remaining
            } else {
                self.h
            };
            if h <= 1e-14 * t.abs().max(1.0) {
                return Err(Failure::StepTooSmall { t });
            }
            let err = match rosenbrock {
                Some(tab) => self.rosenbrock_step(tab, sys, t, y, h, new_point)?,
                None => self.dopri5_step(sys, t, y, h),
            };
            let (expo, fac_min, fac_max) = match rosenbrock {
                Some(tab) => (tab.expo, 1.0 / 6.0, 5.0),
                None => (0.2, 0.2, 10.0),
            };
            if err.is_finite() && err <= 1.0 {
                let t_new = if last { t1 } else { t + h };
                if pending < times.len() && times[pending] < t_new {
                    // Only Rosenbrock methods are given output times (advance_dense).
                    if let Some(tab) = rosenbrock {
                        self.rosenbrock_dense(tab);
                    }
                    let n = self.n;
                    let count = times[pending..].partition_point(|&tk| tk < t_new);
                    let block = &times[pending..pending + count];
                    self.yblock.resize(count * n, 0.0);
                    let ends = (y as &[f64], &self.ynew[..]);
                    interpolate(n, (t, h), block, ends, &self.dense, &mut self.yblock);
                    for row in self.yblock.chunks_exact_mut(n) {
                        sys.project(row);
                    }
                    emit(sys, pending, block, &self.yblock)?;
                    pending += count;
                }
                y.copy_from_slice(&self.ynew);
                sys.project(y);
                self.stats.steps += 1;
                self.check(y, t_new)?;
                if self.stats.steps > self.settings.max_steps {
                    return Err(Failure::TooManySteps { t: t_new });
                }
                let mut fac = (0.9 * powf(err.max(1e-10), -expo)).clamp(fac_min, fac_max);
                if rosenbrock.is_some() {
                    // Gustafsson's predictive controller (Hairer & Wanner II, IV.8, as in
                    // RODAS): also extrapolate the error's trend from the previous step and
                    // take the smaller proposal, which avoids the accept/reject cycles of
                    // the plain controller on smooth solutions.
                    if let Some((h_prev, err_prev)) = previous {
                        let gus = 0.9 * (h / h_prev) * powf(err_prev / (err * err), expo);
                        fac = fac.min(gus.clamp(fac_min, fac_max));
                    }
                    previous = Some((h, err.max(1e-2)));
                }
                if reject {
                    fac = fac.min(1.0);
                }
                // A step shortened to land on t1 must not shrink the proposal.
                if !last || h >= self.h {
                    self.h = (h * fac).min(self.settings.h_max);
                } else {
                    self.h = self.h.max(h * fac).min(self.settings.h_max);
                }
                reject = false;
                new_point = true;
                t = t_new;
                if last {
                    return Ok(());
                }
            } else {
                self.stats.rejected += 1;
                let fac = if err.is_finite() {
                    (0.9 * powf(err, -expo)).clamp(fac_min, 1.0)
                } else {
                    0.1
                };
                self.h = h * fac;
                reject = true;
                new_point = false;
                self.fsal_valid = false;
            }
        }
    }

    /// One step of the Rosenbrock method `tab` of size h from (t, y) into `ynew`; returns
    /// the error norm. `new_point` says whether f, dF/dt and the Jacobian must be
    /// (re)computed at (t, y).
    fn rosenbrock_step<R: Rhs>(
        &mut self,
        tab: &Rosenbrock,
        sys: &mut R,
        t: f64,
        y: &[f64],
        h: f64,
        new_point: bool,
    ) -> Result<f64, Failure> {
        // Small closed loops (the usual case) get a copy of the step with their dimension
        // known at compile time, so that the vector loops unroll (as in `lu_solve`); the
        // arithmetic is the same, in the same order, for every size.
        by_size!(self.n, N => self.rosenbrock_step_sized::<N, R>(tab, sys, t, y, h, new_point))
    }

    /// [`Stepper::rosenbrock_step`] for dimension N (0: any, read from `self.n`).
    #[inline(always)]
    fn rosenbrock_step_sized<const N: usize, R: Rhs>(
        &mut self,
        tab: &Rosenbrock,
        sys: &mut R,
        t: f64,
        y: &[f64],
        h: f64,
        new_point: bool,
    ) -> Result<f64, Failure> {
        let n = if N == 0 { self.n } else { N };
        let y = &y[..n];
        if new_point {
            if sys.jacobian(t, y, &mut self.f0, &mut self.jac) {
                // The exact Jacobian, with F evaluated alongside it.
                self.stats.rhs_evals += 1;
            } else {
                sys.eval(t, y, &mut self.f0);
                // Forward-difference Jacobian, column by column (Hairer's increment).
                self.ytmp.copy_from_slice(y);
                for j in 0..n {
                    let yj = y[j];
                    let delta = (1e-16f64 * yj.abs().max(1e-5)).sqrt();
                    self.ytmp[j] = yj + delta;
                    sys.eval(t, &self.ytmp, &mut self.ft);
                    self.ytmp[j] = yj;
                    for i in 0..n {
                        self.jac[i * n + j] = (self.ft[i] - self.f0[i]) / delta;
                    }
                }
                self.stats.rhs_evals += n as u64 + 1;
            }
            if sys.autonomous() {
                self.ft.fill(0.0);
            } else {
                let dt = (1e-16f64 * t.abs().max(1e-5)).sqrt();
                sys.eval(t + dt, y, &mut self.ft);
                for i in 0..n {
                    self.ft[i] = (self.ft[i] - self.f0[i]) / dt;
                }
                self.stats.rhs_evals += 1;
            }
            self.stats.jacobians += 1;
            let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
            if !(finite(&self.f0[..n]) && finite(&self.jac[..n * n]) && finite(&self.ft[..n])) {
                return Err(Failure::NotFinite { t });
            }
        }
        let fac = 1.0 / (h * tab.gamma);
        for (l, j) in self.lu[..n * n].iter_mut().zip(&self.jac[..n * n]) {
            *l = -j;
        }
        for i in 0..n {
            self.lu[i * n + i] += fac;
        }
        if !lu_factor_n(&mut self.lu[..n * n], n, &mut self.piv[..n]) {
            return Err(Failure::Singular { t });
        }
        let stages = tab.cs.len();
        let hinv = 1.0 / h;
        // Stage s: ytmp = y + sum a_sj k_j (later stages continue from Y_(s-1) + k_(s-1));
        // rhs = F(t + c_s h, ytmp) + sum c_sj / h k_j + h d_s dF/dt.
        // The sums run term by term over whole vectors (same order per component as a
        // per-component loop, so the same bits), which the optimiser vectorises.
        for s in 0..stages {
            if s == 0 {
                self.k[0][..n].copy_from_slice(&self.f0[..n]);
            } else {
                if let Some(row) = tab.a.get(s - 1) {
                    let ytmp = &mut self.ytmp[..n];
                    ytmp.copy_from_slice(y);
                    for (a, kj) in row.iter().zip(&self.k[..s]) {
                        for (v, kji) in ytmp.iter_mut().zip(&kj[..n]) {
                            *v += a * kji;
                        }
                    }
                } else {
                    for (v, kji) in self.ytmp[..n].iter_mut().zip(&self.k[s - 1][..n]) {
                        *v += kji;
                    }
                }
                let (before, after) = self.k.split_at_mut(s);
                let ks = &mut after[0][..n];
                sys.eval(t + tab.cs[s] * h, &self.ytmp[..n], ks);
                self.stats.rhs_evals += 1;
                for (c, kj) in tab.c[s - 1].iter().zip(before.iter()) {
                    let coef = c * hinv;
                    for (v, kji) in ks.iter_mut().zip(&kj[..n]) {
                        *v += coef * kji;
                    }
                }
            }
            if let Some(&ds) = tab.d.get(s) {
                let d = h * ds;
                for (v, fti) in self.k[s][..n].iter_mut().zip(&self.ft[..n]) {
                    *v += d * fti;
                }
            }
            lu_solve_n(&self.lu[..n * n], n, &self.piv[..n], &mut self.k[s][..n]);
        }
        let last = &self.k[stages - 1][..n];
        for ((v, yt), l) in self.ynew[..n].iter_mut().zip(&self.ytmp[..n]).zip(last) {
            *v = yt + l;
        }
        Ok(self.error_norm(last, y, &self.ynew))
    }

    /// After an accepted Rosenbrock step: the dense-output vectors D_m into `dense` (rows
    /// the method does not have stay zero).
    fn rosenbrock_dense(&mut self, tab: &Rosenbrock) {
        by_size!(self.n, N => self.rosenbrock_dense_sized::<N>(tab))
    }

    /// [`Stepper::rosenbrock_dense`] for dimension N (0: any).
    #[inline(always)]
    fn rosenbrock_dense_sized<const N: usize>(&mut self, tab: &Rosenbrock) {
        let n = if N == 0 { self.n } else { N };
        for (row, dm) in tab.h.iter().zip(self.dense.chunks_exact_mut(n)) {
            let dm = &mut dm[..n];
            // Term by term over whole vectors: per component the same sum in the same
            // order as a per-component loop.
            dm.fill(0.0);
            for (hj, kj) in row.iter().zip(&self.k) {
                for (d, kji) in dm.iter_mut().zip(&kj[..n]) {
                    *d += hj * kji;
                }
            }
        }
    }

    /// One Dormand-Prince step of size h from (t, y) into `ynew`; returns the error norm.
    fn dopri5_step<R: Rhs>(&mut self, sys: &mut R, t: f64, y: &[f64], h: f64) -> f64 {
        let n = self.n;
        if !self.fsal_valid {
            sys.eval(t, y, &mut self.k[0]);
            self.stats.rhs_evals += 1;
        }
        for s in 1..7 {
            for i in 0..n {
                let mut v = y[i];
                for j in 0..s {
                    v += h * DP_A[s - 1][j] * self.k[j][i];
                }
                self.ytmp[i] = v;
            }
            let ks = &mut self.k[s];
            sys.eval(t + DP_C[s - 1] * h, &self.ytmp, ks);
            self.stats.rhs_evals += 1;
        }
        // Stage 7 was evaluated at the 5th-order solution (row 6 of A).
        self.ynew.copy_from_slice(&self.ytmp);
        for i in 0..n {
            let mut e = 0.0;
            for s in 0..7 {
                e += DP_E[s] * self.k[s][i];
            }
            self.ft[i] = h * e;
        }
        let err = self.error_norm(&self.ft, y, &self.ynew);
        if err.is_finite() && err <= 1.0 {
            // FSAL: the last stage is F at the new point; keep it as the next first stage.
            self.k.swap(0, 6);
            self.fsal_valid = true;
        } else {
            self.fsal_valid = false;
        }
        err
    }
}

// ---------------------------------------------------------------------------------------
// The run driver
// ---------------------------------------------------------------------------------------

/// The output samples of one stretch of a run (those inside one accepted step, or one
/// exact stop): sample k of the block is sample `first + k` of the run.
pub struct Samples<'a> {
    /// The run's index of the block's first sample (sample 0 is at t = 0).
    pub first: usize,
    /// The samples' times, seconds.
    pub t: &'a [f64],
    /// Closed-loop states (the plant's n, then the r integrators), `stride` per sample.
    rows: &'a [f64],
    stride: usize,
    n: usize,
    /// The controller's command (before any efficiency fault).
    pub u: &'a [f64],
    /// The reference y_r, in absolute output units.
    pub reference: &'a [f64],
    /// e = y - y_r.
    pub error: &'a [f64],
    /// The actuator efficiency (product of the active faults').
    pub efficiency: &'a [f64],
    /// Disturbances, `m` per sample.
    w: &'a [f64],
    m: usize,
}

impl<'a> Samples<'a> {
    /// Number of samples in the block.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether the block has no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Plant state i at each sample.
    pub fn state(&self, i: usize) -> impl Iterator<Item = f64> + 'a {
        self.rows.chunks_exact(self.stride).map(move |row| row[i])
    }
    /// Disturbance j at each sample.
    pub fn disturbance(&self, j: usize) -> impl Iterator<Item = f64> + 'a {
        self.w.chunks_exact(self.m.max(1)).map(move |row| row[j])
    }
    /// Sample k of the block.
    pub fn get(&self, k: usize) -> Sample<'a> {
        let row = &self.rows[k * self.stride..];
        Sample {
            index: self.first + k,
            t: self.t[k],
            x: &row[..self.n],
            u: self.u[k],
            reference: self.reference[k],
            error: self.error[k],
            w: &self.w[k * self.m..(k + 1) * self.m],
        }
    }
}

/// One recorded output sample.
pub struct Sample<'a> {
    /// Index of the sample (t = index * step, the last one clipped to the duration).
    pub index: usize,
    /// Its time, seconds.
    pub t: f64,
    /// The plant states.
    pub x: &'a [f64],
    /// The controller's command (before any efficiency fault).
    pub u: f64,
    /// The reference y_r, in absolute output units.
    pub reference: f64,
    /// e = y - y_r.
    pub error: f64,
    /// The disturbances, one per plant disturbance.
    pub w: &'a [f64],
}

/// The output times: 0, step, 2 step, ..., duration (the last one clipped).
pub fn sample_times(duration: f64, step: f64) -> Vec<f64> {
    let count = (duration / step * (1.0 - 1e-12)).ceil().max(0.0) as usize;
    let mut times: Vec<f64> = (0..=count)
        .map(|k| (k as f64 * step).min(duration))
        .collect();
    times.dedup();
    times
}

/// A stretch of a run between breakpoints of the loop's inputs: it ends at `end`, where
/// sample `at_end` is taken if there is one, and the samples `inner` lie strictly inside.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Segment {
    pub(crate) end: f64,
    pub(crate) at_end: Option<usize>,
    pub(crate) inner: core::ops::Range<usize>,
}

/// Cuts [0, duration] at the breakpoints into segments; a breakpoint closer than 1e-9 step
/// to an output time is merged into it. Sample 0 (at t = 0) is in no segment.
pub(crate) fn segments(times: &[f64], breaks: &[f64], step: f64) -> Vec<Segment> {
    let mut out = Vec::with_capacity(breaks.len() + 1);
    let last = times.len().saturating_sub(1);
    // The first sample not yet in a segment.
    let mut start = 1;
    let mut b = 0;
    while b < breaks.len() && breaks[b] <= 1e-9 * step {
        b += 1;
    }
    while b < breaks.len() {
        let tb = breaks[b];
        // The first sample k with tb <= t_k + 1e-9 step: the breakpoint merges into it
        // unless tb < t_k - 1e-9 step, where the segment ends at the breakpoint itself.
        let k = start + times[start..].partition_point(|&t| tb > t + 1e-9 * step);
        if k > last {
            break;
        }
        if tb >= times[k] - 1e-9 * step {
            if k == last {
                break;
            }
            out.push(Segment {
                end: times[k],
                at_end: Some(k),
                inner: start..k,
            });
            start = k + 1;
            // Every breakpoint merged into sample k.
            while b < breaks.len() && breaks[b] <= times[k] + 1e-9 * step {
                b += 1;
            }
        } else {
            out.push(Segment {
                end: tb,
                at_end: None,
                inner: start..k,
            });
            start = k;
            b += 1;
        }
    }
    if last >= 1 {
        out.push(Segment {
            end: times[last],
            at_end: Some(last),
            inner: start..last,
        });
    }
    out
}

/// Simulates one closed-loop run from t = 0 to `duration`, handing the output samples to
/// `on_samples` in order, block by block (see [`Samples`]). The integrator stops exactly at
/// every breakpoint of the loop's inputs and, without dense output, at every output time.
pub fn run<P: Plant>(
    plant: &mut P,
    config: &LoopConfig,
    settings: Settings,
    duration: f64,
    step: f64,
    on_samples: &mut dyn FnMut(&Samples<'_>),
) -> Result<Stats, Failure> {
    run_while(plant, config, settings, duration, step, &mut |s| {
        on_samples(s);
        true
    })
}

/// [`run`] with a callback that can stop the run: when it returns false the run ends with
/// [`Failure::Stopped`] (a search that has seen enough of a run need not finish it).
///
/// With [`LoopConfig::sampling`] the run is the sampled-data loop: the controller steps at
/// every sample instant t_j = j h in [0, duration] (from the state there, right-continuous
/// inputs), and the plant is integrated with the held command in between. The integrator
/// stops exactly at every sample instant, as at a breakpoint (the command jumps there); an
/// instant within 1e-9 of the smaller of h and the output step from an output time or a
/// breakpoint is merged into it, as breakpoints are merged into output times.
pub fn run_while<P: Plant>(
    plant: &mut P,
    config: &LoopConfig,
    settings: Settings,
    duration: f64,
    step: f64,
    on_samples: &mut dyn FnMut(&Samples<'_>) -> bool,
) -> Result<Stats, Failure> {
    let n = config.x0.len();
    let times = sample_times(duration, step);
    let breaks = config.breakpoints(duration);
    let mut sys = ClosedLoop::new(plant, config);
    let dim = sys.dim();
    let mut y = vec![0.0; dim];
    y[..n].copy_from_slice(&config.x0);
    let mut stepper = Stepper::new(settings, dim);
    let dense = settings.dense && settings.method.rosenbrock().is_some();
    let mut clock = config
        .sampling
        .as_ref()
        .map(|s| Clock::new(s, config, step, duration));
    if let Some(c) = &mut clock {
        // The first sample instant is t = 0, before the first output sample.
        c.tick(&mut sys, 0.0, &mut y);
    }
    sys.sample_block(0, &times[..1], &y, on_samples)?;
    let mut t = 0.0;
    for seg in segments(&times, &breaks, step) {
        let mut start = seg.inner.start;
        if let Some(c) = &mut clock {
            // Cut the segment at the sample instants strictly inside it.
            while let Some(tj) = c.next_before(seg.end) {
                let k = start + times[start..seg.inner.end].partition_point(|&s| s < tj - c.tol);
                let (end, at_end) = match times.get(k) {
                    Some(&tk) if k < seg.inner.end && tk <= tj + c.tol => (tk, Some(k)),
                    _ => (tj, None),
                };
                piece(
                    &mut stepper,
                    &mut sys,
                    &times,
                    (&mut t, &mut y),
                    end,
                    start..k,
                    dense,
                    on_samples,
                )?;
                c.tick(&mut sys, end, &mut y);
                if let Some(k) = at_end {
                    sys.sample_block(k, &times[k..=k], &y, on_samples)?;
                    start = k + 1;
                } else {
                    start = k;
                }
            }
        }
        piece(
            &mut stepper,
            &mut sys,
            &times,
            (&mut t, &mut y),
            seg.end,
            start..seg.inner.end,
            dense,
            on_samples,
        )?;
        // No let chain: this file is generated code too, which a crate on edition 2021
        // must compile.
        if let Some(c) = clock.as_mut().filter(|c| c.due(seg.end)) {
            c.tick(&mut sys, seg.end, &mut y);
        }
        if let Some(k) = seg.at_end {
            sys.sample_block(k, &times[k..=k], &y, on_samples)?;
        }
    }
    Ok(stepper.stats)
}

/// Integrates from `*t` to `end` (and sets `*t` to it), handing the output samples `inner`
/// (all inside (t, end)) on: from the continuous extension with dense output, else by
/// stopping at each.
#[allow(clippy::too_many_arguments)]
fn piece<P: Plant>(
    stepper: &mut Stepper,
    sys: &mut ClosedLoop<'_, P>,
    times: &[f64],
    (t, y): (&mut f64, &mut [f64]),
    end: f64,
    inner: core::ops::Range<usize>,
    dense: bool,
    on_samples: &mut dyn FnMut(&Samples<'_>) -> bool,
) -> Result<(), Failure> {
    if dense {
        let first = inner.start;
        let mut emit = |s: &mut ClosedLoop<'_, P>, k: usize, tk: &[f64], rows: &[f64]| {
            s.sample_block(first + k, tk, rows, on_samples)
        };
        if end > *t {
            stepper.advance_dense(sys, *t, y, end, &times[inner], &mut emit)?;
        }
    } else {
        for k in inner {
            if times[k] > *t {
                stepper.advance(sys, *t, y, times[k])?;
                *t = times[k];
            }
            sys.sample_block(k, &times[k..=k], y, on_samples)?;
        }
        if end > *t {
            stepper.advance(sys, *t, y, end)?;
        }
    }
    *t = t.max(end);
    Ok(())
}

/// The sample clock of the sampled-data loop: the next instant j h, the discrete
/// controller's memory (its last command and, with a delay, the command not yet applied).
struct Clock<'a> {
    sampling: &'a Sampling,
    config: &'a LoopConfig,
    /// The index j of the next sample instant j h.
    next: u64,
    /// The last instant's index: j h <= duration.
    last_index: u64,
    /// Instants this close to an output time or a breakpoint are merged into it.
    tol: f64,
    /// The controller's last command (the slew limit's reference).
    last: f64,
    /// With a one-sample delay, the command computed at the last instant.
    pending: f64,
    z: Vec<f64>,
}

impl<'a> Clock<'a> {
    fn new(sampling: &'a Sampling, config: &'a LoopConfig, step: f64, duration: f64) -> Clock<'a> {
        let h = sampling.period;
        let tol = 1e-9 * h.min(step);
        // (Validated by the caller: a positive period and a bounded number of instants.)
        let last_index = ((duration + tol) / h).floor().max(0.0) as u64;
        Clock {
            sampling,
            config,
            next: 0,
            last_index,
            tol,
            // The controller starts at rest at the operating input, as the generated one.
            last: config.u0,
            pending: config.u0,
            z: vec![0.0; config.order],
        }
    }

    fn time(&self, j: u64) -> f64 {
        j as f64 * self.sampling.period
    }

    /// The next sample instant if it lies before `end` by more than the tolerance.
    fn next_before(&self, end: f64) -> Option<f64> {
        let tj = self.time(self.next);
        (self.next <= self.last_index && tj < end - self.tol).then_some(tj)
    }

    /// Whether the next sample instant is at `t` (within the tolerance) or before it.
    fn due(&self, t: f64) -> bool {
        self.next <= self.last_index && self.time(self.next) <= t + self.tol
    }

    /// The controller's step at time `t` with the closed-loop state `y` (its integrators
    /// in `y[n..]`): measures, steps, and holds the command the plant sees from `t` on.
    fn tick<P: Plant>(&mut self, sys: &mut ClosedLoop<'_, P>, t: f64, y: &mut [f64]) {
        let cfg = self.config;
        let n = cfg.x0.len();
        let e = sys.error_at(t, &y[..n]);
        let u = self
            .sampling
            .step(cfg, &mut self.z, &mut self.last, e, &y[..n]);
        y[n..].copy_from_slice(&self.z);
        let applied = if self.sampling.delay == 0 {
            u
        } else {
            core::mem::replace(&mut self.pending, u)
        };
        sys.hold(applied);
        self.next += 1;
    }
}
