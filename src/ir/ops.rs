//! The exact arithmetic of the language. Constant folding, the interpreter and the JIT all use
//! these definitions (the JIT calls the same functions or emits the same IEEE instruction),
//! so every evaluator gives identical bits.

/// `min`: NaN if either operand is NaN; -0 counts as less than +0 (IEEE 754-2019 `minimum`).
pub fn min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a < b || (a == b && a.is_sign_negative()) {
        a
    } else {
        b
    }
}

/// `max`: NaN if either operand is NaN; +0 counts as greater than -0 (IEEE 754-2019 `maximum`).
pub fn max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a > b || (a == b && a.is_sign_positive()) {
        a
    } else {
        b
    }
}

pub extern "C" fn pow(a: f64, b: f64) -> f64 {
    a.powf(b)
}
pub extern "C" fn exp(a: f64) -> f64 {
    a.exp()
}
pub extern "C" fn log(a: f64) -> f64 {
    a.ln()
}
pub extern "C" fn sin(a: f64) -> f64 {
    a.sin()
}
pub extern "C" fn cos(a: f64) -> f64 {
    a.cos()
}
pub extern "C" fn tanh(a: f64) -> f64 {
    a.tanh()
}

/// Hill function `x^n / (K^n + x^n)`, evaluated literally (x = K gives exactly 1/2).
pub extern "C" fn hill(x: f64, k: f64, n: f64) -> f64 {
    let xn = pow(x, n);
    xn / (pow(k, n) + xn)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_signed_zero_and_nan() {
        assert!(min(0.0, -0.0).is_sign_negative());
        assert!(min(-0.0, 0.0).is_sign_negative());
        assert!(max(0.0, -0.0).is_sign_positive());
        assert!(max(-0.0, 0.0).is_sign_positive());
        assert!(min(f64::NAN, 1.0).is_nan());
        assert!(max(1.0, f64::NAN).is_nan());
        assert_eq!(min(2.0, -3.0), -3.0);
        assert_eq!(max(2.0, -3.0), 2.0);
        assert_eq!(min(f64::NEG_INFINITY, 1.0), f64::NEG_INFINITY);
    }

    #[test]
    fn hill_known_values() {
        assert_eq!(hill(2.0, 2.0, 3.0), 0.5);
        assert_eq!(hill(0.0, 1.0, 2.0), 0.0);
        assert_eq!(hill(1.0, 0.0, 2.0), 1.0);
        assert!((hill(3.0, 1.0, 2.0) - 0.9).abs() < 1e-15);
    }
}
