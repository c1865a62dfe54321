//! Phase functions: how much of the light scattered at a point goes toward
//! the camera, per steradian, as a function of `mu`, the cosine between the
//! view direction (camera toward the point) and the direction to the light.

use std::f32::consts::PI;

/// Rayleigh phase function `3 / (16 pi) (1 + mu^2)`, 1/sr; integrates to 1
/// over the sphere.
pub fn rayleigh_phase(mu: f32) -> f32 {
    3.0 / (16.0 * PI) * (1.0 + mu * mu)
}

/// Cornette-Shanks phase function, 1/sr, normalised to integrate to 1 over
/// the sphere; `g` in (-1, 1), g > 0 peaks toward the light (mu = 1).
pub fn mie_phase(mu: f32, g: f32) -> f32 {
    let g2 = g * g;
    let denominator = (1.0 + g2 - 2.0 * g * mu).max(f32::MIN_POSITIVE);
    3.0 / (8.0 * PI) * (1.0 - g2) * (1.0 + mu * mu)
        / ((2.0 + g2) * denominator * denominator.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integral over the sphere of a function of mu: 2 pi integral over mu.
    fn over_sphere(f: impl Fn(f32) -> f32) -> f64 {
        let steps = 200_000;
        (0..steps)
            .map(|i| {
                let mu = -1.0 + 2.0 * (i as f64 + 0.5) / steps as f64;
                f(mu as f32) as f64 * 2.0 / steps as f64
            })
            .sum::<f64>()
            * 2.0
            * std::f64::consts::PI
    }

    #[test]
    fn phase_functions_are_normalised() {
        assert!((over_sphere(rayleigh_phase) - 1.0).abs() < 1e-4);
        for g in [-0.7, 0.0, 0.5, 0.8] {
            let total = over_sphere(|mu| mie_phase(mu, g));
            assert!((total - 1.0).abs() < 1e-3, "g = {g}: {total}");
        }
    }

    #[test]
    fn forward_mie_peaks_toward_the_light() {
        assert!(mie_phase(1.0, 0.8) > 100.0 * mie_phase(-1.0, 0.8));
        // With g = 0 Cornette-Shanks reduces to the Rayleigh shape.
        assert!((mie_phase(0.3, 0.0) - rayleigh_phase(0.3)).abs() < 1e-7);
    }
}
