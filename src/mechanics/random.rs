//! Reproducible randomness: every draw comes from a stream keyed by (seed, cell birth id,
//! purpose), never from a shared generator, so results do not depend on the order in which
//! threads or cells ask.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a stream is for; part of its key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// A cell's sampled attributes and coefficients, drawn at its birth.
    Attributes = 1,
    /// The random division axis of a cell whose shape is isotropic.
    DivisionAxis = 2,
    /// A starting cell's drawn initial states.
    States = 3,
}

/// The source of every random stream of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Streams {
    pub seed: u64,
}

impl Streams {
    pub fn new(seed: u64) -> Self {
        Streams { seed }
    }
    /// The generator for one cell and purpose; the same arguments always give the same draws.
    pub fn rng(&self, birth_id: u64, purpose: Purpose) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(birth_id.wrapping_mul(8).wrapping_add(purpose as u64));
        rng
    }
}

/// A lognormal draw with the given mean and coefficient of variation (sigma^2 = ln(1 + CV^2),
/// mu = ln(mean) - sigma^2 / 2), redrawn while above `max`.
pub fn lognormal(rng: &mut ChaCha8Rng, mean: f64, cv: f64, max: Option<f64>) -> f64 {
    use rand_distr::Distribution;
    if cv == 0.0 {
        return mean;
    }
    let s2 = (1.0 + cv * cv).ln();
    let d = rand_distr::LogNormal::new(mean.ln() - 0.5 * s2, s2.sqrt()).expect("valid lognormal");
    loop {
        let v = d.sample(rng);
        if max.is_none_or(|m| v <= m) {
            return v;
        }
    }
}

/// A normal draw, redrawn outside `[min, max]`.
pub fn normal(rng: &mut ChaCha8Rng, mean: f64, sd: f64, min: Option<f64>, max: Option<f64>) -> f64 {
    use rand_distr::Distribution;
    if sd == 0.0 {
        return mean;
    }
    let d = rand_distr::Normal::new(mean, sd).expect("valid normal");
    loop {
        let v = d.sample(rng);
        if min.is_none_or(|m| v >= m) && max.is_none_or(|m| v <= m) {
            return v;
        }
    }
}

pub fn uniform(rng: &mut ChaCha8Rng, min: f64, max: f64) -> f64 {
    use rand::Rng;
    min + (max - min) * rng.random::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_keyed_and_reproducible() {
        let s = Streams::new(7);
        let a: Vec<f64> = (0..4)
            .map(|_| lognormal(&mut s.rng(3, Purpose::Attributes), 1.0, 0.3, None))
            .collect();
        assert!(
            a.windows(2).all(|w| w[0] == w[1]),
            "the same key gives the same first draw"
        );
        let b = lognormal(&mut s.rng(4, Purpose::Attributes), 1.0, 0.3, None);
        let c = lognormal(&mut s.rng(3, Purpose::DivisionAxis), 1.0, 0.3, None);
        let d = lognormal(
            &mut Streams::new(8).rng(3, Purpose::Attributes),
            1.0,
            0.3,
            None,
        );
        assert!(b != a[0] && c != a[0] && d != a[0]);
    }

    #[test]
    fn lognormal_moments_and_cap() {
        let s = Streams::new(1);
        let mut rng = s.rng(0, Purpose::Attributes);
        let n = 200_000;
        let v: Vec<f64> = (0..n)
            .map(|_| lognormal(&mut rng, 32.0, 0.3, None))
            .collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean - 32.0).abs() < 0.1, "mean {mean}");
        assert!((sd / mean - 0.3).abs() < 0.005, "cv {}", sd / mean);
        let capped: Vec<f64> = (0..10_000)
            .map(|_| lognormal(&mut rng, 32.0, 0.3, Some(40.0)))
            .collect();
        assert!(capped.iter().all(|&x| x <= 40.0));
    }
}
