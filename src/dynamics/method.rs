//! The integrators a cell system may use, their order and their stability on the linear test
//! equation y' = lambda y (the numbers `check` reports).

pub use crate::ir::model::CellMethod as Method;

impl Method {
    pub fn order(self) -> u32 {
        match self {
            Method::Euler => 1,
            Method::Rk4 | Method::Rosenbrock => 4,
        }
    }

    /// Whether the method is stable for every decaying mode, whatever the step.
    pub fn unconditionally_stable(self) -> bool {
        self == Method::Rosenbrock
    }

    /// The amplification factor |R(z)| of one step on y' = lambda y, z = h lambda = (re, im).
    pub fn amplification(self, re: f64, im: f64) -> f64 {
        match self {
            Method::Euler => (1.0 + re).hypot(im),
            Method::Rk4 => {
                // R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, by Horner in complex arithmetic.
                let (mut pr, mut pi) = (1.0 / 24.0, 0.0);
                for c in [1.0 / 6.0, 0.5, 1.0, 1.0] {
                    let (r, i) = (pr * re - pi * im, pr * im + pi * re);
                    pr = r + c;
                    pi = i;
                }
                pr.hypot(pi)
            }
            Method::Rosenbrock => 0.0,
        }
    }

    /// The largest step that keeps the mode `lambda = (re, im)` (re < 0) from growing: the
    /// first h at which |R(h lambda)| exceeds 1, found by bisection after a scan (the stability
    /// regions of Euler and RK4 meet every ray into the left half plane in one interval).
    /// `None` when every step is stable.
    pub fn largest_stable_step(self, re: f64, im: f64) -> Option<f64> {
        if self.unconditionally_stable() || re >= 0.0 {
            return None;
        }
        let modulus = re.hypot(im);
        let stable = |h: f64| self.amplification(h * re, h * im) <= 1.0 + 1e-12;
        // Every explicit region lies within |z| <= 4 (RK4's reaches 2.79 on the real axis).
        let (mut lo, mut hi) = (0.0, 4.0 / modulus);
        let samples = 400;
        for k in 1..=samples {
            let h = hi * k as f64 / samples as f64;
            if !stable(h) {
                hi = h;
                lo = hi * (k - 1) as f64 / samples as f64;
                break;
            }
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if stable(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(lo)
    }
}
