//! The physical description of one body's atmosphere and its presets; its
//! validation and scaling walk the table in `descriptors.rs`.

use std::fmt;

use glam::Vec3;

/// A single-scattering atmosphere (Nishita 1993) around a spherical body.
///
/// All quantities are SI. Densities fall off exponentially with height
/// `h = |P| - planet_radius` (metres); heights below the ground are treated
/// as the ground, so the density never exceeds its ground value.
#[derive(Clone, Copy, Debug, PartialEq, bevy_ecs::component::Component)]
pub struct Atmosphere {
    /// Radius of the solid surface, metres.
    pub planet_radius: f32,
    /// Radius of the top of the atmosphere, metres; above it the density is zero.
    pub top_radius: f32,
    /// Rayleigh scattering coefficient `beta_R` at the ground, 1/m, per RGB channel.
    pub rayleigh_scattering: Vec3,
    /// Height over which the Rayleigh density falls by a factor e, metres.
    pub rayleigh_scale_height: f32,
    /// Mie scattering coefficient `beta_M` at the ground, 1/m, per RGB channel.
    pub mie_scattering: Vec3,
    /// Mie extinction coefficient at the ground, 1/m; scattering plus absorption,
    /// so never below `mie_scattering`.
    pub mie_extinction: Vec3,
    /// Height over which the Mie density falls by a factor e, metres.
    pub mie_scale_height: f32,
    /// Cornette-Shanks asymmetry, dimensionless in (-1, 1); g > 0 scatters forward.
    pub mie_g: f32,
    /// Absorption coefficient of the ozone layer at its peak, 1/m, RGB; zero
    /// means no ozone. Ozone only absorbs: it adds to every path's extinction.
    pub ozone_absorption: Vec3,
    /// Height of the ozone layer's peak above the ground, metres.
    pub ozone_center_height: f32,
    /// Full width of the ozone layer, metres: its density is a tent, 1 at
    /// the centre height and falling linearly to 0 half a width above and below.
    pub ozone_width: f32,
}

/// Why a set of atmosphere parameters was rejected.
#[derive(Clone, Debug, PartialEq)]
pub struct AtmosphereError {
    /// The offending field, as named in [`Atmosphere`].
    pub field: &'static str,
    /// What the field must satisfy, in words.
    pub allowed: String,
    /// The value that was given, formatted.
    pub value: String,
}

impl fmt::Display for AtmosphereError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "atmosphere field `{}` is {}, but must be {}",
            self.field, self.value, self.allowed
        )
    }
}

impl std::error::Error for AtmosphereError {}

impl Atmosphere {
    /// The fields of an atmosphere with no ozone layer, for the presets
    /// that have none.
    const NO_OZONE: Self = Self {
        planet_radius: 1.0,
        top_radius: 2.0,
        rayleigh_scattering: Vec3::ZERO,
        rayleigh_scale_height: 1.0,
        mie_scattering: Vec3::ZERO,
        mie_extinction: Vec3::ZERO,
        mie_scale_height: 1.0,
        mie_g: 0.0,
        ozone_absorption: Vec3::ZERO,
        ozone_center_height: 0.0,
        ozone_width: 0.0,
    };

    /// Earth's clear sky as used by Bruneton's reference implementation
    /// ("Precomputed Atmospheric Scattering", 2008, and its 2017 demo):
    /// a 60 km shell, Rayleigh coefficients for 680/550/440 nm, the
    /// Shettle-Fenn rural aerosol at 80 % humidity for Mie, and the ozone
    /// layer of Bruneton 2017 and Hillaire 2020 (Chappuis band, peak at 25 km).
    pub fn earth() -> Self {
        Self {
            planet_radius: 6_360_000.0,
            top_radius: 6_420_000.0,
            rayleigh_scattering: Vec3::new(5.802e-6, 13.558e-6, 33.1e-6),
            rayleigh_scale_height: 8_000.0,
            mie_scattering: Vec3::splat(3.996e-6),
            mie_extinction: Vec3::splat(4.40e-6),
            mie_scale_height: 1_200.0,
            mie_g: 0.8,
            ozone_absorption: Vec3::new(0.650e-6, 1.881e-6, 0.085e-6),
            ozone_center_height: 25_000.0,
            ozone_width: 30_000.0,
        }
    }

    /// The demo atmosphere of O'Neil's 2004 article, in its own units:
    /// radii 10 and 10.25, scale depths 0.25 (Rayleigh) and 0.1 (Mie) of the
    /// thickness, Kr = 0.0025 and Km = 0.0010 at 650/570/475 nm.
    ///
    /// O'Neil's optical depth is `4 pi K / lambda^4 * integral(density ds)`
    /// with lambda in micrometres and `ds` measured in atmosphere thicknesses,
    /// so the coefficients per unit length divide by the thickness. His Mie
    /// term is grey, and his g = -0.99 is our 0.99 (his sign is reversed).
    pub fn oneil_2004() -> Self {
        const KR: f32 = 0.0025;
        const KM: f32 = 0.0010;
        let planet_radius = 10.0;
        let top_radius = 10.25;
        let thickness = top_radius - planet_radius;
        let wavelength_um = Vec3::new(0.650, 0.570, 0.475);
        let rayleigh = 4.0 * std::f32::consts::PI * KR / (wavelength_um.powf(4.0) * thickness);
        let mie = Vec3::splat(4.0 * std::f32::consts::PI * KM / thickness);
        Self {
            planet_radius,
            top_radius,
            rayleigh_scattering: rayleigh,
            rayleigh_scale_height: 0.25 * thickness,
            mie_scattering: mie,
            mie_extinction: mie,
            mie_scale_height: 0.1 * thickness,
            mie_g: 0.99,
            ..Self::NO_OZONE
        }
    }

    /// Mars in the clear season as `assets/solar_system.ron` has it: a thin
    /// CO2 shell of 110 km but a dusty one, with a vertical dust optical
    /// depth of about 0.5 that grows past 20 along a grazing ray, reddish
    /// dust scattering (single-scattering albedo low in the blue) and g = 0.65.
    pub fn mars_like() -> Self {
        Self {
            planet_radius: 3.3895e6,
            top_radius: 3.3895e6 + 110_000.0,
            rayleigh_scattering: Vec3::new(1.16e-7, 2.7e-7, 6.6e-7),
            rayleigh_scale_height: 11_100.0,
            mie_scattering: Vec3::new(4.37e-5, 3.56e-5, 2.03e-5),
            mie_extinction: Vec3::new(4.5e-5, 4.14e-5, 3.38e-5),
            mie_scale_height: 11_100.0,
            mie_g: 0.65,
            ..Self::NO_OZONE
        }
    }

    /// Venus as `assets/solar_system.ron` has it: optically thick, with a
    /// 200 km shell, dense CO2 (vertical Rayleigh optical depth about 45 in
    /// the blue) and the sulphuric-acid clouds as one exponential layer of
    /// vertical optical depth 30 (grey extinction, scattering a little less
    /// in the blue), g = 0.7.
    pub fn venus_like() -> Self {
        Self {
            planet_radius: 6.0518e6,
            top_radius: 6.0518e6 + 200_000.0,
            rayleigh_scattering: Vec3::new(4.9e-4, 1.15e-3, 2.8e-3),
            rayleigh_scale_height: 15_900.0,
            mie_scattering: Vec3::new(1.1976e-3, 1.1964e-3, 1.1796e-3),
            mie_extinction: Vec3::splat(1.2e-3),
            mie_scale_height: 25_000.0,
            mie_g: 0.7,
            ..Self::NO_OZONE
        }
    }

    /// Titan as `assets/solar_system.ron` has it: a 600 km shell of nitrogen
    /// under an organic haze of vertical optical depth 3 (red) to 6.5 (blue)
    /// and scale height 65 km, absorbing in the blue, g = 0.65.
    pub fn titan_like() -> Self {
        Self {
            planet_radius: 2.5747e6,
            top_radius: 2.5747e6 + 600_000.0,
            rayleigh_scattering: Vec3::new(2.58e-5, 6.04e-5, 1.47e-4),
            rayleigh_scale_height: 20_600.0,
            mie_scattering: Vec3::new(4.38e-5, 5.54e-5, 5.5e-5),
            mie_extinction: Vec3::new(4.62e-5, 6.92e-5, 1.0e-4),
            mie_scale_height: 65_000.0,
            mie_g: 0.65,
            ..Self::NO_OZONE
        }
    }

    /// Thickness of the shell, metres.
    pub fn thickness(&self) -> f32 {
        self.top_radius - self.planet_radius
    }

    /// The ozone layer's density at `height` metres above the ground,
    /// dimensionless: 1 at its centre, 0 beyond half its width.
    pub fn ozone_density(&self, height: f32) -> f32 {
        self.ozone_density_f64(f64::from(height)) as f32
    }

    /// [`Atmosphere::ozone_density`] in f64, for the references.
    pub(crate) fn ozone_density_f64(&self, height: f64) -> f64 {
        let half = 0.5 * f64::from(self.ozone_width);
        if half <= 0.0 {
            return 0.0;
        }
        (1.0 - (height - f64::from(self.ozone_center_height)).abs() / half).max(0.0)
    }

    /// Whether the atmosphere has an ozone layer at all.
    pub fn has_ozone(&self) -> bool {
        self.ozone_absorption != Vec3::ZERO && self.ozone_width > 0.0
    }
}
