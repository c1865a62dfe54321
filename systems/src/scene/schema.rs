//! The scene file's schema: what a file may say, as serde reads it.

use std::collections::BTreeMap;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::albedo_map::AlbedoMap;
use crate::atmosphere::Atmosphere;
use crate::surface::SurfaceSpec;

/// A scene file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Semi-major axes of orbits around stars are multiplied by this; moons
    /// keep their real distances and irradiance uses the real ones. 1, true
    /// scale, unless the file says otherwise: anything else makes stars
    /// look wider and their shadows shorter than they are.
    #[serde(default = "true_scale")]
    pub distance_scale: f64,
    pub bodies: Vec<BodySpec>,
    /// The decoded `albedo_map` pictures, by body name, read when the
    /// scene is parsed.
    #[serde(skip)]
    pub albedo_maps: BTreeMap<String, AlbedoMap>,
}

/// One star, planet or moon.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    pub name: String,
    /// The body this one orbits; `None` for the scene's root star.
    #[serde(default)]
    pub parent: Option<String>,
    pub radius_m: f64,
    #[serde(default)]
    pub star: Option<StarSpec>,
    #[serde(default)]
    pub orbit: Option<OrbitSpec>,
    #[serde(default)]
    pub spin: Option<SpinSpec>,
    /// Surface albedo, linear RGB in [0, 1].
    #[serde(default = "default_albedo")]
    pub albedo: [f32; 3],
    #[serde(default)]
    pub atmosphere: Option<AtmosphereSpec>,
    /// The procedural ground; absent means one colour, `albedo`, which
    /// stays the ground albedo of the lookup tables either way.
    #[serde(default)]
    pub surface: Option<SurfaceSpec>,
    /// An equirectangular PNG (longitude -180 to 180 left to right, north
    /// at the top) whose sRGB colours paint the ground's albedo instead of
    /// the generator's palette; a path relative to the scene file.
    #[serde(default)]
    pub albedo_map: Option<String>,
}

fn true_scale() -> f64 {
    1.0
}

fn default_albedo() -> [f32; 3] {
    [0.3, 0.3, 0.3]
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StarSpec {
    /// Effective temperature, kelvin; sets the colour.
    pub temperature_k: f64,
    /// Luminosity in units of the Sun's.
    pub luminosity_suns: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitSpec {
    /// Real semi-major axis, metres.
    pub semi_major_axis_m: f64,
    #[serde(default)]
    pub eccentricity: f64,
    #[serde(default)]
    pub inclination_deg: f64,
    #[serde(default)]
    pub ascending_node_deg: f64,
    #[serde(default)]
    pub periapsis_deg: f64,
    pub period_days: f64,
    /// Mean anomaly at time zero, degrees.
    #[serde(default)]
    pub phase_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpinSpec {
    /// Sidereal rotation period, hours.
    pub period_hours: f64,
    #[serde(default)]
    pub axial_tilt_deg: f64,
    #[serde(default)]
    pub phase_deg: f64,
}

/// An atmosphere in the scene's terms; the planet radius is the body's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum AtmosphereSpec {
    /// Exponential Rayleigh and Mie layers.
    Layers {
        /// Thickness of the shell above the surface, metres.
        height_m: f32,
        rayleigh_scattering_per_m: [f32; 3],
        rayleigh_scale_height_m: f32,
        mie_scattering_per_m: [f32; 3],
        mie_extinction_per_m: [f32; 3],
        mie_scale_height_m: f32,
        mie_g: f32,
        /// Peak absorption of the ozone layer; absent means no ozone.
        #[serde(default)]
        ozone_absorption_per_m: [f32; 3],
        #[serde(default)]
        ozone_center_height_m: f32,
        #[serde(default)]
        ozone_width_m: f32,
    },
    /// O'Neil's 2004 demo atmosphere, scaled to the body's radius.
    Oneil2004,
}

impl AtmosphereSpec {
    /// The atmosphere of a body of `planet_radius_m` metres.
    pub fn atmosphere(&self, planet_radius_m: f32) -> Atmosphere {
        match *self {
            AtmosphereSpec::Layers {
                height_m,
                rayleigh_scattering_per_m,
                rayleigh_scale_height_m,
                mie_scattering_per_m,
                mie_extinction_per_m,
                mie_scale_height_m,
                mie_g,
                ozone_absorption_per_m,
                ozone_center_height_m,
                ozone_width_m,
            } => Atmosphere {
                planet_radius: planet_radius_m,
                top_radius: planet_radius_m + height_m,
                rayleigh_scattering: Vec3::from(rayleigh_scattering_per_m),
                rayleigh_scale_height: rayleigh_scale_height_m,
                mie_scattering: Vec3::from(mie_scattering_per_m),
                mie_extinction: Vec3::from(mie_extinction_per_m),
                mie_scale_height: mie_scale_height_m,
                mie_g,
                ozone_absorption: Vec3::from(ozone_absorption_per_m),
                ozone_center_height: ozone_center_height_m,
                ozone_width: ozone_width_m,
            },
            AtmosphereSpec::Oneil2004 => Atmosphere::oneil_2004().scaled_to(planet_radius_m),
        }
    }
}
