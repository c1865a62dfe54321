//! Gauss-Legendre quadrature on [0, 1].

use std::f64::consts::PI;
use std::sync::OnceLock;

/// Nodes and weights of the n-point Gauss-Legendre rule on [0, 1], exact for
/// polynomials up to degree 2n - 1.
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            // Newton's method on P_n from the usual cosine guess.
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut derivative = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                derivative = if n == 1 {
                    1.0
                } else {
                    n as f64 * (x * p1 - p0) / (x * x - 1.0)
                };
                let step = p1 / derivative;
                x -= step;
                if step.abs() < 1e-15 {
                    break;
                }
            }
            (
                0.5 * (1.0 - x),
                1.0 / ((1.0 - x * x) * derivative * derivative),
            )
        })
        .collect()
}

/// The largest rule in [`rules`].
pub const MAX_RULE: usize = 64;

/// Every rule from 1 to [`MAX_RULE`] points in f32, packed: the n-point rule
/// starts at index `n (n - 1) / 2`.
pub fn rules() -> &'static [(f32, f32)] {
    static RULES: OnceLock<Vec<(f32, f32)>> = OnceLock::new();
    RULES.get_or_init(|| {
        (1..=MAX_RULE)
            .flat_map(gauss_legendre)
            .map(|(x, w)| (x as f32, w as f32))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_integrate_polynomials_exactly() {
        for n in [1, 2, 4, 12, 64] {
            let rule = gauss_legendre(n);
            for degree in 0..2 * n as i32 {
                let sum: f64 = rule.iter().map(|(t, w)| w * t.powi(degree)).sum();
                let exact = 1.0 / (degree as f64 + 1.0);
                assert!(
                    (sum - exact).abs() < 1e-12,
                    "{n} points, degree {degree}: {sum} vs {exact}"
                );
            }
        }
        assert_eq!(rules().len(), MAX_RULE * (MAX_RULE + 1) / 2);
        assert_eq!(rules()[0], (0.5, 1.0));
    }
}
