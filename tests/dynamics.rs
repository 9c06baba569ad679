//! The cell-system integrators against exact solutions: exponential decay, logistic growth and
//! a rotation (exact sines), each method's fitted order of convergence, a stiff linear system,
//! and the stability numbers `check` uses.

mod common;

use common::numerics::{max_abs_diff as max_error, order as fitted_order};
use polymorph::dynamics::adaptive::{Adaptive, Tolerances};
use polymorph::dynamics::method::Method;
use polymorph::dynamics::step::{Stepper, System};

/// A system given by closures of one cell's states (and t), replicated over `n` cells whose
/// parameters differ, to check that cells do not mix.
struct Closure<F, J> {
    m: usize,
    n: usize,
    f: F,
    jac: J,
}

impl<F, J> System for Closure<F, J>
where
    F: Fn(usize, f64, &[f64], &mut [f64]),
    J: Fn(usize, f64, &[f64], &mut [f64], &mut [f64]),
{
    fn states(&self) -> usize {
        self.m
    }
    fn cells(&self) -> usize {
        self.n
    }
    fn rates(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        let (m, n) = (self.m, self.n);
        let mut yc = vec![0.0; m];
        let mut fc = vec![0.0; m];
        for p in 0..n {
            for k in 0..m {
                yc[k] = y[k * n + p];
            }
            (self.f)(p, t, &yc, &mut fc);
            for k in 0..m {
                out[k * n + p] = fc[k];
            }
        }
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64], dfdt: &mut [f64]) {
        let (m, n) = (self.m, self.n);
        let mut yc = vec![0.0; m];
        let mut jc = vec![0.0; m * m];
        let mut dc = vec![0.0; m];
        for p in 0..n {
            for k in 0..m {
                yc[k] = y[k * n + p];
            }
            (self.jac)(p, t, &yc, &mut jc, &mut dc);
            for i in 0..m * m {
                jac[i * n + p] = jc[i];
            }
            for k in 0..m {
                dfdt[k * n + p] = dc[k];
            }
        }
    }
}

/// Integrates with `steps` fixed steps from 0 to `end`.
fn run(method: Method, sys: &mut dyn System, y0: &[f64], end: f64, steps: usize) -> Vec<f64> {
    let mut y = y0.to_vec();
    let mut stepper = Stepper::new();
    let h = end / steps as f64;
    for s in 0..steps {
        stepper.step(method, sys, s as f64 * h, h, &mut y).unwrap();
    }
    y
}

const METHODS: [Method; 3] = [Method::Euler, Method::Rk4, Method::Rosenbrock];

/// Decay y' = -k y for cells with different k: y = exp(-k t).
fn decay() -> Closure<
    impl Fn(usize, f64, &[f64], &mut [f64]),
    impl Fn(usize, f64, &[f64], &mut [f64], &mut [f64]),
> {
    let k = |p: usize| 0.5 + p as f64;
    Closure {
        m: 1,
        n: 3,
        f: move |p, _t, y: &[f64], f: &mut [f64]| f[0] = -k(p) * y[0],
        jac: move |p, _t, _y: &[f64], j: &mut [f64], d: &mut [f64]| {
            j[0] = -k(p);
            d[0] = 0.0;
        },
    }
}

/// Logistic growth y' = r y (1 - y) with a forcing-free exact solution
/// y = 1 / (1 + (1/y0 - 1) e^{-r t}).
fn logistic() -> Closure<
    impl Fn(usize, f64, &[f64], &mut [f64]),
    impl Fn(usize, f64, &[f64], &mut [f64], &mut [f64]),
> {
    let r = |p: usize| 1.0 + 0.5 * p as f64;
    Closure {
        m: 1,
        n: 2,
        f: move |p, _t, y: &[f64], f: &mut [f64]| f[0] = r(p) * y[0] * (1.0 - y[0]),
        jac: move |p, _t, y: &[f64], j: &mut [f64], d: &mut [f64]| {
            j[0] = r(p) * (1.0 - 2.0 * y[0]);
            d[0] = 0.0;
        },
    }
}

/// A rotation x' = -w y, y' = w x: (cos wt, sin wt) from (1, 0).
fn rotation() -> Closure<
    impl Fn(usize, f64, &[f64], &mut [f64]),
    impl Fn(usize, f64, &[f64], &mut [f64], &mut [f64]),
> {
    let w = |p: usize| 1.0 + p as f64;
    Closure {
        m: 2,
        n: 2,
        f: move |p, _t, y: &[f64], f: &mut [f64]| {
            f[0] = -w(p) * y[1];
            f[1] = w(p) * y[0];
        },
        jac: move |p, _t, _y: &[f64], j: &mut [f64], d: &mut [f64]| {
            j.copy_from_slice(&[0.0, -w(p), w(p), 0.0]);
            d.fill(0.0);
        },
    }
}

/// A forced decay y' = -y + sin(t) (non-autonomous: the Rosenbrock method's df/dt term):
/// y = (sin t - cos t) / 2 + (y0 + 1/2) e^{-t}.
fn forced() -> Closure<
    impl Fn(usize, f64, &[f64], &mut [f64]),
    impl Fn(usize, f64, &[f64], &mut [f64], &mut [f64]),
> {
    Closure {
        m: 1,
        n: 1,
        f: |_p, t: f64, y: &[f64], f: &mut [f64]| f[0] = -y[0] + t.sin(),
        jac: |_p, t: f64, _y: &[f64], j: &mut [f64], d: &mut [f64]| {
            j[0] = -1.0;
            d[0] = t.cos();
        },
    }
}

/// Checks every method's fitted order on a problem with exact solution `exact(end)`.
fn orders(name: &str, sys: &mut dyn System, y0: &[f64], end: f64, exact: &[f64]) {
    for method in METHODS {
        let base = match method {
            Method::Euler => 200,
            _ => 10,
        };
        let errors: Vec<(f64, f64)> = (0..4)
            .map(|k| {
                let steps = base << k;
                let y = run(method, sys, y0, end, steps);
                (end / steps as f64, max_error(&y, exact))
            })
            .collect();
        let (h, e): (Vec<f64>, Vec<f64>) = errors.iter().copied().unzip();
        let order = fitted_order(&h, &e);
        let want = method.order() as f64;
        assert!(
            (order - want).abs() <= 0.2,
            "{name} with {method:?}: fitted order {order:.3}, theory {want}; errors {errors:?}"
        );
    }
}

#[test]
fn exponential_decay_converges_at_each_methods_order() {
    let mut sys = decay();
    let end = 2.0;
    let exact: Vec<f64> = (0..3).map(|p| (-(0.5 + p as f64) * end).exp()).collect();
    orders("decay", &mut sys, &[1.0; 3], end, &exact);
}

#[test]
fn logistic_growth_converges_at_each_methods_order() {
    let mut sys = logistic();
    let (end, y0) = (3.0, 0.1);
    let exact: Vec<f64> = (0..2)
        .map(|p| {
            let r = 1.0 + 0.5 * p as f64;
            1.0 / (1.0 + (1.0 / y0 - 1.0) * (-r * end).exp())
        })
        .collect();
    orders("logistic", &mut sys, &[y0; 2], end, &exact);
}

#[test]
fn a_rotation_follows_the_exact_sines_at_each_methods_order() {
    let mut sys = rotation();
    let end: f64 = 2.0;
    // State-major: x of both cells, then y of both.
    let exact = [
        (1.0 * end).cos(),
        (2.0 * end).cos(),
        (1.0 * end).sin(),
        (2.0 * end).sin(),
    ];
    orders("rotation", &mut sys, &[1.0, 1.0, 0.0, 0.0], end, &exact);
}

#[test]
fn a_forced_decay_keeps_the_orders_with_time_in_the_rates() {
    let mut sys = forced();
    let (end, y0): (f64, f64) = (2.0, 0.3);
    let exact = [(end.sin() - end.cos()) / 2.0 + (y0 + 0.5) * (-end).exp()];
    orders("forced decay", &mut sys, &[y0], end, &exact);
}

/// y' = A y with eigenvalues -1 and -1e6 (A = V diag(-1, -1e6) V^-1, V = [[1, 1], [1, -1]]).
fn stiff() -> Closure<
    impl Fn(usize, f64, &[f64], &mut [f64]),
    impl Fn(usize, f64, &[f64], &mut [f64], &mut [f64]),
> {
    let (l1, l2) = (-1.0, -1e6);
    let a = [
        0.5 * (l1 + l2),
        0.5 * (l1 - l2),
        0.5 * (l1 - l2),
        0.5 * (l1 + l2),
    ];
    Closure {
        m: 2,
        n: 1,
        f: move |_p, _t, y: &[f64], f: &mut [f64]| {
            f[0] = a[0] * y[0] + a[1] * y[1];
            f[1] = a[2] * y[0] + a[3] * y[1];
        },
        jac: move |_p, _t, _y: &[f64], j: &mut [f64], d: &mut [f64]| {
            j.copy_from_slice(&a);
            d.fill(0.0);
        },
    }
}

#[test]
fn the_stiff_method_integrates_eigenvalues_minus_1_and_minus_1e6_at_dt_0_1() {
    let mut sys = stiff();
    // y0 = (2, 0) = 1 * (1, 1) + 1 * (1, -1): both modes at amplitude 1.
    let end = 2.0;
    let y = run(Method::Rosenbrock, &mut sys, &[2.0, 0.0], end, 20);
    let slow = (-end).exp();
    let exact = [slow, slow];
    let err = max_error(&y, &exact);
    assert!(
        err <= 1e-3,
        "error {err:e} at dt = 0.1: {y:?} against {exact:?}"
    );
    // Explicit Euler at that step blows up, as its stability number says.
    let e = run(Method::Euler, &mut sys, &[2.0, 0.0], end, 20);
    assert!(e.iter().any(|v| !v.is_finite() || v.abs() > 1e10), "{e:?}");
    let limit = Method::Euler.largest_stable_step(-1e6, 0.0).unwrap();
    assert!((limit - 2e-6).abs() <= 1e-15, "Euler's limit {limit:e}");
}

#[test]
fn stability_steps_match_the_known_regions() {
    // Euler: |1 + z| <= 1, so 2 / |lambda| on the real axis; RK4 reaches 2.7853 there.
    let euler = Method::Euler.largest_stable_step(-4.0, 0.0).unwrap();
    assert!((euler - 0.5).abs() < 1e-12, "{euler}");
    let rk4 = Method::Rk4.largest_stable_step(-1.0, 0.0).unwrap();
    assert!((rk4 - 2.785_293_563_405_282).abs() < 1e-9, "{rk4}");
    // Euler on lambda = -1 + i: |1 + h(-1 + i)|^2 = 1 - 2h + 2h^2 <= 1 for h <= 1.
    let complex = Method::Euler.largest_stable_step(-1.0, 1.0).unwrap();
    assert!((complex - 1.0).abs() < 1e-9, "{complex}");
    assert_eq!(Method::Rosenbrock.largest_stable_step(-1e9, 0.0), None);
    assert_eq!(Method::Euler.largest_stable_step(0.5, 0.0), None);
}

#[test]
fn the_adaptive_driver_meets_its_tolerances_on_the_stiff_system() {
    let mut sys = stiff();
    let mut a = Adaptive::new(Tolerances {
        absolute: 1e-10,
        relative: 1e-8,
    });
    let mut y = vec![2.0, 0.0];
    for k in 1..=10 {
        let (t0, t1) = ((k - 1) as f64 * 0.5, k as f64 * 0.5);
        a.integrate(&mut sys, t0, t1, &mut y).unwrap();
        let slow = (-t1).exp();
        let err = max_error(&y, &[slow, slow]);
        assert!(err <= 1e-7 * slow + 1e-9, "t = {t1}: error {err:e}");
    }
    // Stiff but cheap: a few hundred steps, not the 2.5 million explicit Euler needs.
    assert!(a.stats.accepted < 1000, "{:?}", a.stats);
}
