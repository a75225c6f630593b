//! The transcendental functions of every f64 computation that can change a design, a
//! certificate or a verdict, the same bits on every platform (issue 12 item 4: the same spec
//! gives the same gains from `robc compile`, from `robc::Config` and from the playground).
//!
//! Rust's `f64::exp`, `f64::ln`, `f64::sin`, `f64::powf`, `f64::hypot`, ... call the
//! platform's C maths library: glibc's natively on Linux, another on macOS or Windows, and on
//! `wasm32-unknown-unknown` the Rust port of musl's libm inside the standard library. These
//! are not correctly rounded and differ from each other in the last bit now and then; one
//! such bit in an eps search or an optimiser step moves the designed gains by far more than an
//! ulp. Here every function is the `libm` crate's (the same Rust port of musl's libm, built
//! from source into robc on every target), so natively and in WebAssembly robc computes the
//! same bits. `sqrt`, `abs`, `floor`, `trunc` and the basic operations are correctly rounded
//! (or exact) by IEEE 754 and stay std's; [`powi`] is written out here (binary powering, the
//! products in the order of compiler-builtins' `__powidf2`) instead of leaving it to the
//! code generator, whose expansion depends on the target and the optimisation level.
//!
//! Accuracy: musl's functions are faithful (error below 1 ulp) for `exp`, `ln`, `log10`,
//! `log2`, `sin`, `cos`, `tan`, `atan`, `powf`, `hypot` and `cbrt`, and within about 2 ulp
//! for `atan2` and `tanh`; [`crate::cas::interval`] widens every result by
//! [`crate::cas::interval::LIBM_ULPS`] ulps, which covers that.
//!
//! The simulator behind `robc simulate` keeps std's functions instead, as the generated Rust
//! does (`sim::core::Math::STD`): generated code is compiled into the user's program with the
//! user's standard library, and `robc simulate` must reproduce it bit for bit. Simulations
//! that decide a design or a verdict (the actuator-limit search and check) run with
//! [`crate::sim::PORTABLE`], built from the functions here. The lint configuration
//! (`clippy.toml`, `disallowed-methods`) rejects std's transcendental functions everywhere
//! else, so a new call cannot slip in unnoticed.

/// e^x.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// The natural logarithm.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// The base-10 logarithm.
#[inline]
pub fn log10(x: f64) -> f64 {
    libm::log10(x)
}

/// The base-2 logarithm.
#[inline]
pub fn log2(x: f64) -> f64 {
    libm::log2(x)
}

/// sin x (x in radians).
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// cos x (x in radians).
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// tan x (x in radians).
#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

/// atan x, in (-pi/2, pi/2).
#[inline]
pub fn atan(x: f64) -> f64 {
    libm::atan(x)
}

/// The angle of (x, y), in [-pi, pi]: `atan2(y, x)` like `y.atan2(x)`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// tanh x.
#[inline]
pub fn tanh(x: f64) -> f64 {
    libm::tanh(x)
}

/// x^y, like `x.powf(y)`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// sqrt(x^2 + y^2) without undue overflow or underflow, like `x.hypot(y)`.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

/// The real cube root.
#[inline]
pub fn cbrt(x: f64) -> f64 {
    libm::cbrt(x)
}

/// x^n by binary powering, like `x.powi(n)`: the products of compiler-builtins'
/// `__powidf2` in its order (the same bits as `powi` where that is called), and 1 / x^|n|
/// for a negative n.
#[inline]
pub fn powi(x: f64, n: i32) -> f64 {
    let mut base = x;
    let mut e = n.unsigned_abs();
    let mut r = 1.0;
    loop {
        if e & 1 != 0 {
            r *= base;
        }
        e >>= 1;
        if e == 0 {
            break;
        }
        base *= base;
    }
    if n < 0 { 1.0 / r } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::disallowed_methods)]
    fn powi_is_std_powi() {
        let xs = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1.1,
            -2.75,
            3.0e10,
            1e-300,
            f64::INFINITY,
            f64::NAN,
        ];
        for x in xs {
            for n in [
                -70,
                -7,
                -3,
                -2,
                -1,
                0,
                1,
                2,
                3,
                4,
                5,
                7,
                12,
                31,
                64,
                65,
                i32::MIN,
                i32::MAX,
            ] {
                let (ours, std) = (
                    powi(x, n),
                    std::hint::black_box(x).powi(std::hint::black_box(n)),
                );
                assert!(
                    ours.to_bits() == std.to_bits() || ours.is_nan() && std.is_nan(),
                    "{x}^{n}: {ours} vs {std}"
                );
            }
        }
    }

    /// Known values to within an ulp (a check of the wiring, not of the accuracy).
    #[test]
    fn known_values() {
        use std::f64::consts::{E, FRAC_PI_4};
        let close = |x: f64, y: f64| (x - y).abs() <= f64::EPSILON * y.abs();
        assert!(close(exp(1.0), E));
        assert!(close(ln(E), 1.0));
        assert_eq!(sin(0.0), 0.0);
        assert_eq!(cos(0.0), 1.0);
        assert!(close(atan2(1.0, 1.0), FRAC_PI_4));
        assert!(close(atan(1.0), FRAC_PI_4));
        assert!(close(tan(FRAC_PI_4), 1.0));
        assert!(close(tanh(1.0), 0.761_594_155_955_764_9));
        assert_eq!(powf(2.0, 10.0), 1024.0);
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert_eq!(cbrt(27.0), 3.0);
        assert_eq!(log10(1000.0), 3.0);
        assert_eq!(log2(1024.0), 10.0);
    }
}
