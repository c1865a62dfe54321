//! Procedural ground: albedo and relief of a body as functions of the unit
//! direction in its own frame, the CPU reference for the ground shader.
//!
//! Everything is 3D noise on the sphere point, so nothing depends on a
//! (latitude, longitude) mapping and there is no seam at the poles or the
//! date line. The lattice is hashed with wrapping u32 arithmetic and every
//! value is f32 made of additions, multiplications and comparisons only, so
//! a WGSL twin (u32 and f32, no u64 or f64) can reproduce it and the result
//! is the same on every machine.
//!
//! The body's `albedo` in the scene stays its mean ground colour, the one
//! the lookup tables use; a generator's palette is its own, in absolute
//! linear reflectance, and [`SurfaceGenerator::mean_albedo`] says what it
//! averages to, so a scene can match the two.

use bevy_ecs::component::Component;
use glam::{UVec3, Vec3};
use serde::{Deserialize, Serialize};

/// A body's optional `surface` in the scene file: which generator paints
/// the ground, with its seed and parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SurfaceSpec {
    /// Oceans, continents coloured by latitude and moisture, ice caps.
    Terran {
        seed: u32,
        /// Share of the surface under the sea, in [0, 1].
        sea_level: f32,
        /// Latitude where the ice caps begin, degrees in [0, 90].
        ice_caps_deg: f32,
    },
    /// Mars: bright dusty regions, dark basaltic ones, polar caps.
    Desert {
        seed: u32,
        /// Share of the surface in the dark regions, in [0, 1].
        dark_share: f32,
        /// Latitude where the polar caps begin, degrees in [0, 90].
        polar_caps_deg: f32,
    },
    /// The Moon: dark maria on bright highlands, and craters.
    Cratered {
        seed: u32,
        /// Share of the surface covered by maria, in [0, 1].
        maria: f32,
        /// Share of lattice cells holding a crater at each scale, in [0, 1].
        craters: f32,
    },
    /// A low-contrast ground seen through thick haze (Venus, Titan).
    Hazy {
        seed: u32,
        /// Mean linear albedo, RGB in [0, 1].
        colour: [f32; 3],
        /// Relative variation about the mean, in [0, 1].
        contrast: f32,
    },
}

/// A surface parameter out of its range.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceError {
    /// The offending field, as the scene names it.
    pub field: &'static str,
    /// The value that was given, formatted.
    pub value: String,
    /// What the field must satisfy, in words.
    pub allowed: &'static str,
}

impl SurfaceSpec {
    /// Checks every parameter's range.
    pub fn validate(&self) -> Result<(), SurfaceError> {
        let share = |field, value: f32| check(field, value, 0.0, 1.0, "in [0, 1]");
        let latitude = |field, value: f32| check(field, value, 0.0, 90.0, "in [0, 90] degrees");
        match *self {
            SurfaceSpec::Terran {
                sea_level,
                ice_caps_deg,
                ..
            } => {
                share("sea_level", sea_level)?;
                latitude("ice_caps_deg", ice_caps_deg)
            }
            SurfaceSpec::Desert {
                dark_share,
                polar_caps_deg,
                ..
            } => {
                share("dark_share", dark_share)?;
                latitude("polar_caps_deg", polar_caps_deg)
            }
            SurfaceSpec::Cratered { maria, craters, .. } => {
                share("maria", maria)?;
                share("craters", craters)
            }
            SurfaceSpec::Hazy {
                colour, contrast, ..
            } => {
                for c in colour {
                    share("colour", c)?;
                }
                share("contrast", contrast)
            }
        }
    }
}

fn check(
    field: &'static str,
    value: f32,
    low: f32,
    high: f32,
    allowed: &'static str,
) -> Result<(), SurfaceError> {
    if (low..=high).contains(&value) {
        Ok(())
    } else {
        Err(SurfaceError {
            field,
            value: format!("{value}"),
            allowed,
        })
    }
}

/// Palettes, linear reflectance. Ocean and ice after the usual broadband
/// values (open sea about 0.06, fresh snow and ice 0.6-0.8), land, regolith
/// and dust after the bodies' measured mean albedos.
pub mod palette {
    use glam::Vec3;

    pub const DEEP_SEA: Vec3 = Vec3::new(0.02, 0.04, 0.09);
    pub const SHALLOW_SEA: Vec3 = Vec3::new(0.04, 0.09, 0.14);
    pub const FOREST: Vec3 = Vec3::new(0.06, 0.11, 0.04);
    pub const GRASSLAND: Vec3 = Vec3::new(0.14, 0.17, 0.07);
    pub const SAND: Vec3 = Vec3::new(0.38, 0.30, 0.19);
    pub const ICE: Vec3 = Vec3::new(0.75, 0.78, 0.82);
    pub const MARS_BRIGHT: Vec3 = Vec3::new(0.40, 0.19, 0.08);
    pub const MARS_DARK: Vec3 = Vec3::new(0.16, 0.09, 0.05);
    pub const MARS_CAP: Vec3 = Vec3::new(0.70, 0.66, 0.62);
    pub const HIGHLANDS: Vec3 = Vec3::new(0.16, 0.15, 0.14);
    pub const MARIA: Vec3 = Vec3::new(0.07, 0.065, 0.06);
}

/// Relief, metres: sea floor to mountain tops on the Earth, the swell of
/// Mars's highlands and of low-contrast ground.
const TERRAN_RELIEF_M: f32 = 8_000.0;
const DESERT_RELIEF_M: f32 = 6_000.0;
const HAZY_RELIEF_M: f32 = 2_000.0;
/// A crater's depth as a share of its lattice cell (fresh simple craters
/// are about a fifth as deep as they are wide), and the most it may be:
/// large basins are shallower.
const CRATER_DEPTH_PER_CELL: f32 = 0.1;
const MAX_CRATER_DEPTH_M: f32 = 4_000.0;

/// The hills on every scale, as the height of an octave over its
/// wavelength: about the slope the octave adds, so that each octave shades
/// alike and relief shows from orbit and at a metre. No octave stands
/// higher than `MAX_HILL_M`, so the long wavelengths swell gently instead
/// of piling up continents of their own.
pub const MAX_HILL_M: f32 = 300.0;
const TERRAN_SLOPE: f32 = 0.12;
const DESERT_SLOPE: f32 = 0.08;
const CRATERED_SLOPE: f32 = 0.05;
const HAZY_SLOPE: f32 = 0.05;

/// The ground's tone: albedo mottling in the octaves finer than the
/// generators' own detail, from [`MAX_OCTAVES`] to [`RELIEF_OCTAVES`],
/// each adding this much relative contrast, so that the ground keeps
/// varying in brightness as the camera comes down to it.
pub const TONE_CONTRAST: f32 = 0.25;

/// Octaves of the hills, from `BASE_FREQUENCY` cycles per radius: 24 end
/// at a wavelength of 2^-25 radii, 0.2 m on the Earth. Past about 2^16
/// cycles per radius an f32 direction no longer resolves the lattice, so the
/// ground shader anchors these octaves at the camera
/// ([`SurfaceUniform::anchor_cell`]).
pub const RELIEF_OCTAVES: usize = 24;

/// Octaves of the large-scale fields (continents, maria, dark regions) and
/// of the fine detail over them. 16 octaves from 2 cycles per radius end at
/// a lattice of 2^16 cells per radius, where f32 still resolves a cell to
/// 1/128; finer detail needs coordinates relative to the camera.
pub const MAX_OCTAVES: u32 = 16;
pub const BASE_FREQUENCY: f32 = 2.0;

/// How many directions the share thresholds are measured over.
const CALIBRATION_SAMPLES: u32 = 4096;

/// A checked spec made ready to evaluate: the thresholds that give each
/// share, measured once (the shader gets them as uniforms). A body's
/// component when its scene gives it a `surface`.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct SurfaceGenerator {
    pub spec: SurfaceSpec,
    /// Value of the large-scale field below which lies the share asked for
    /// (sea, dark regions, maria); unused by `Hazy`.
    pub threshold: f32,
    /// Sine of the latitude where ice begins; above 1 when there is none.
    pub ice_sine: f32,
}

/// Smooth step from 0 at `low` to 1 at `high`.
fn smoothstep(low: f32, high: f32, x: f32) -> f32 {
    let t = ((x - low) / (high - low)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl SurfaceGenerator {
    pub fn new(spec: SurfaceSpec) -> SurfaceGenerator {
        let (share, seed) = match spec {
            SurfaceSpec::Terran {
                seed, sea_level, ..
            } => (sea_level, seed),
            SurfaceSpec::Desert {
                seed, dark_share, ..
            } => (dark_share, seed),
            SurfaceSpec::Cratered { seed, maria, .. } => (maria, seed),
            SurfaceSpec::Hazy { seed, .. } => (0.5, seed),
        };
        let ice_deg = match spec {
            SurfaceSpec::Terran { ice_caps_deg, .. } => ice_caps_deg,
            SurfaceSpec::Desert { polar_caps_deg, .. } => polar_caps_deg,
            _ => 90.0,
        };
        let mut values: Vec<f32> = (0..CALIBRATION_SAMPLES)
            .map(|i| large_scale(fibonacci_direction(i, CALIBRATION_SAMPLES), seed))
            .collect();
        values.sort_by(f32::total_cmp);
        let threshold = if share <= 0.0 {
            -2.0
        } else if share >= 1.0 {
            2.0
        } else {
            values[((share * CALIBRATION_SAMPLES as f32) as usize).min(values.len() - 1)]
        };
        // f64 sine rounded to f32: the same bits on any libm.
        let ice_sine = if ice_deg >= 90.0 {
            2.0
        } else {
            f64::from(ice_deg).to_radians().sin() as f32
        };
        SurfaceGenerator {
            spec,
            threshold,
            ice_sine,
        }
    }

    /// Linear albedo, RGB in [0, 1], of the ground in `direction` (body
    /// frame, any length; zero means +y) on a body of `radius_m` metres,
    /// seen with `footprint_m` metres of ground per pixel: octaves whose
    /// wavelength is under a few pixels fade out, so it does not shimmer.
    pub fn albedo_at(&self, direction: Vec3, radius_m: f32, footprint_m: f32) -> Vec3 {
        let d = unit(direction);
        let detail = |seed: u32| fbm(d, seed, MAX_OCTAVES, radius_m, footprint_m);
        // The colour, and the share of it the tone reaches: the land.
        let (colour, land) = match self.spec {
            SurfaceSpec::Terran { seed, .. } => {
                let c = large_scale(d, seed);
                let sea = smoothstep(self.threshold - 0.1, self.threshold, c);
                let water = palette::DEEP_SEA.lerp(palette::SHALLOW_SEA, sea);
                // Deserts in the subtropics where the moisture field is low.
                let moisture = detail(seed ^ 0x6d6f_6973);
                let subtropic = 1.0 - smoothstep(0.1, 0.25, (d.y.abs() - 0.42).abs());
                let dry = smoothstep(-0.1, 0.2, subtropic * 0.6 - moisture - 0.2);
                let green =
                    palette::FOREST.lerp(palette::GRASSLAND, smoothstep(-0.2, 0.3, moisture));
                let land = green.lerp(palette::SAND, dry);
                let coast = smoothstep(self.threshold, self.threshold + 0.01, c);
                let ground = water.lerp(land, coast);
                // The sea keeps its colour, as the ground shader's tone
                // keeps to where the height is above it.
                let above_sea = smoothstep(0.0, 0.02, c - self.threshold);
                (ground.lerp(palette::ICE, self.ice(d, seed)), above_sea)
            }
            SurfaceSpec::Desert { seed, .. } => {
                let c = large_scale(d, seed);
                let bright = smoothstep(self.threshold - 0.03, self.threshold + 0.03, c);
                let ground = palette::MARS_DARK.lerp(palette::MARS_BRIGHT, bright)
                    * (1.0 + 0.15 * detail(seed ^ 0x6475_7374));
                (ground.lerp(palette::MARS_CAP, self.ice(d, seed)), 1.0)
            }
            SurfaceSpec::Cratered { seed, craters, .. } => {
                let c = large_scale(d, seed);
                let highland = smoothstep(self.threshold - 0.03, self.threshold + 0.03, c);
                let (_, brightening) = crater_field(d, seed, craters, radius_m, footprint_m);
                let colour = palette::MARIA.lerp(palette::HIGHLANDS, highland)
                    * (1.0 + 0.1 * detail(seed ^ 0x7265_676f) + brightening);
                (colour, 1.0)
            }
            SurfaceSpec::Hazy {
                seed,
                colour,
                contrast,
            } => (Vec3::from(colour) * (1.0 + contrast * detail(seed)), 1.0),
        };
        let toned = colour * (1.0 + land * self.tone(d, radius_m, footprint_m));
        toned.clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// Height of the ground above the body's radius in `direction`, metres
    /// (negative under the sea and in craters), with octaves under the
    /// `footprint_m` faded as in [`albedo_at`](Self::albedo_at). For bump
    /// normals: the mesh itself stays on the sphere.
    pub fn height_at(&self, direction: Vec3, radius_m: f32, footprint_m: f32) -> f32 {
        let d = unit(direction);
        let detail = |seed: u32| fbm(d, seed, MAX_OCTAVES, radius_m, footprint_m);
        match self.spec {
            SurfaceSpec::Terran { seed, .. } => {
                let c = large_scale(d, seed);
                // Detail only roughens the land, so the coast stays where
                // the share puts it.
                let land = (c - self.threshold).max(0.0);
                let roughness = smoothstep(0.0, 0.05, land) * 0.05 * detail(seed ^ 0x6d6f_756e);
                let base = (c - self.threshold + roughness.max(-land)) * TERRAN_RELIEF_M;
                // The sea stays flat, for the glint.
                base + smoothstep(0.0, 0.02, land) * self.hills(d, radius_m, footprint_m)
            }
            SurfaceSpec::Desert { seed, .. } => {
                (large_scale(d, seed) + 0.2 * detail(seed ^ 0x6475_7374)) * DESERT_RELIEF_M
                    + self.hills(d, radius_m, footprint_m)
            }
            SurfaceSpec::Cratered { seed, craters, .. } => {
                let (depth, _) = crater_field(d, seed, craters, radius_m, footprint_m);
                depth + self.hills(d, radius_m, footprint_m)
            }
            SurfaceSpec::Hazy { seed, .. } => {
                detail(seed ^ 0x6861_7a65) * HAZY_RELIEF_M + self.hills(d, radius_m, footprint_m)
            }
        }
    }

    /// The hills' slope: the height of an octave over its wavelength.
    pub fn slope(&self) -> f32 {
        match self.spec {
            SurfaceSpec::Terran { .. } => TERRAN_SLOPE,
            SurfaceSpec::Desert { .. } => DESERT_SLOPE,
            SurfaceSpec::Cratered { .. } => CRATERED_SLOPE,
            SurfaceSpec::Hazy { .. } => HAZY_SLOPE,
        }
    }

    /// The lattice offset of the hills' octaves.
    pub fn hills_seed(&self) -> u32 {
        self.seed() ^ 0x6869_6c6c
    }

    /// Which generator, as the ground shader numbers them (0 is a flat
    /// albedo).
    pub fn kind(&self) -> u32 {
        match self.spec {
            SurfaceSpec::Terran { .. } => 1,
            SurfaceSpec::Desert { .. } => 2,
            SurfaceSpec::Cratered { .. } => 3,
            SurfaceSpec::Hazy { .. } => 4,
        }
    }

    pub fn seed(&self) -> u32 {
        match self.spec {
            SurfaceSpec::Terran { seed, .. }
            | SurfaceSpec::Desert { seed, .. }
            | SurfaceSpec::Cratered { seed, .. }
            | SurfaceSpec::Hazy { seed, .. } => seed,
        }
    }

    /// The hills at `d`, metres: every octave of [`RELIEF_OCTAVES`] over
    /// the footprint, each [`hill_m`] high.
    fn hills(&self, d: Vec3, radius_m: f32, footprint_m: f32) -> f32 {
        let slope = self.slope();
        fine_octaves(
            d,
            self.hills_seed(),
            0,
            radius_m,
            footprint_m,
            |wavelength_m| hill_m(wavelength_m, slope),
        )
    }

    /// The tone at `d`: the relative change it makes to the albedo. Its
    /// octaves are the hills' own noise, so that crests are lighter and
    /// hollows darker, and the ground shader gets it for no more noise.
    pub fn tone(&self, d: Vec3, radius_m: f32, footprint_m: f32) -> f32 {
        let (seed, first) = (self.hills_seed(), MAX_OCTAVES);
        fine_octaves(d, seed, first, radius_m, footprint_m, |_| TONE_CONTRAST)
    }

    /// Mean albedo over the sphere at continental scale, from a fixed set
    /// of evenly spread directions.
    pub fn mean_albedo(&self, radius_m: f32) -> Vec3 {
        let footprint_m = radius_m / 64.0;
        (0..CALIBRATION_SAMPLES)
            .map(|i| {
                self.albedo_at(
                    fibonacci_direction(i, CALIBRATION_SAMPLES),
                    radius_m,
                    footprint_m,
                )
            })
            .sum::<Vec3>()
            / CALIBRATION_SAMPLES as f32
    }

    /// How much ice covers `d`, 0 to 1: above the cap's latitude, with an
    /// edge ragged by at most `ICE_EDGE_JITTER` in sine of latitude.
    fn ice(&self, d: Vec3, seed: u32) -> f32 {
        let jitter = ICE_EDGE_JITTER * fbm(d, seed ^ 0x6963_6531, 6, 1.0, 0.0);
        smoothstep(
            self.ice_sine - 0.005,
            self.ice_sine + 0.005,
            d.y.abs() + jitter,
        )
    }
}

/// The octaves of the lattice at `d` from `first` to [`RELIEF_OCTAVES`]
/// over the footprint, each of the amplitude its wavelength (m) gives:
/// the hills and the tone, which the ground shader continues per pixel.
fn fine_octaves(
    d: Vec3,
    seed: u32,
    first: u32,
    radius_m: f32,
    footprint_m: f32,
    amplitude: impl Fn(f32) -> f32,
) -> f32 {
    let mut sum = 0.0;
    for octave in first..RELIEF_OCTAVES as u32 {
        let frequency = BASE_FREQUENCY * (octave as f32).exp2();
        let wavelength_m = radius_m / frequency;
        let weight = octave_weight(wavelength_m, footprint_m);
        if weight == 0.0 {
            break;
        }
        sum += weight
            * amplitude(wavelength_m)
            * gradient_noise(d * frequency, octave_offset(seed, octave));
    }
    sum
}

/// The amplitude of an octave of the hills of `wavelength_m`, metres: a
/// quarter of its wavelength times `slope`, at most [`MAX_HILL_M`].
pub fn hill_m(wavelength_m: f32, slope: f32) -> f32 {
    (0.25 * wavelength_m * slope).min(MAX_HILL_M)
}

/// Largest shift of the ice edge, in sine of latitude.
pub const ICE_EDGE_JITTER: f32 = 0.03;

/// The normalised direction; zero (or anything not finite) reads as +y, so
/// that bad input gives a defined colour and never NaN.
fn unit(direction: Vec3) -> Vec3 {
    let d = direction.normalize_or_zero();
    if d == Vec3::ZERO || !d.is_finite() {
        Vec3::Y
    } else {
        d
    }
}

/// Continents, dark regions, maria: six octaves from two cycles per radius,
/// unfaded, so that the shares hold at every distance.
fn large_scale(d: Vec3, seed: u32) -> f32 {
    fbm(d, seed, 6, 1.0, 0.0)
}

/// The `i`th of `n` directions spread evenly over the sphere (golden-angle
/// spiral).
pub fn fibonacci_direction(i: u32, n: u32) -> Vec3 {
    let y = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
    let r = (1.0 - y * y).sqrt();
    let phi = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
    Vec3::new((r * phi.cos()) as f32, y as f32, (r * phi.sin()) as f32)
}

/// How much an octave of `wavelength_m` metres on the ground counts when a
/// pixel covers `footprint_m`: 1 down to four pixels per wavelength, 0 at
/// two, linear in between so that it changes continuously with distance.
/// A zero (or negative, or NaN) footprint keeps every octave, an infinite
/// one none.
pub fn octave_weight(wavelength_m: f32, footprint_m: f32) -> f32 {
    let footprint_m = footprint_m.max(0.0);
    let weight = (wavelength_m - 2.0 * footprint_m) / (2.0 * footprint_m);
    if weight >= 0.0 { weight.min(1.0) } else { 0.0 }
}

/// Fractal sum of `octaves` octaves of gradient noise on the unit
/// direction `d`, doubling in frequency and halving in amplitude from
/// `BASE_FREQUENCY` cycles per radius, each weighted by
/// [`octave_weight`] on a body of `radius_m`; in [-1, 1].
pub fn fbm(d: Vec3, seed: u32, octaves: u32, radius_m: f32, footprint_m: f32) -> f32 {
    let mut sum = 0.0;
    let mut total = 0.0;
    let mut frequency = BASE_FREQUENCY;
    let mut amplitude = 1.0;
    for octave in 0..octaves {
        let weight = octave_weight(radius_m / frequency, footprint_m);
        if weight > 0.0 {
            sum += weight * amplitude * gradient_noise(d * frequency, octave_offset(seed, octave));
        }
        total += amplitude;
        frequency *= 2.0;
        amplitude *= 0.5;
    }
    sum / total
}

/// Lattice offset of one octave of one seed, so octaves and seeds are
/// independent without moving the f32 coordinates.
fn octave_offset(seed: u32, octave: u32) -> UVec3 {
    pcg3d(UVec3::new(seed, octave, 0x5eed_0c7a))
}

/// Jarzynski and Olano's pcg3d hash ("Hash Functions for GPU Rendering",
/// JCGT 2020), wrapping u32 only.
pub fn pcg3d(v: UVec3) -> UVec3 {
    let mut v = UVec3::new(
        v.x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223),
        v.y.wrapping_mul(1_664_525).wrapping_add(1_013_904_223),
        v.z.wrapping_mul(1_664_525).wrapping_add(1_013_904_223),
    );
    let mix = |v: &mut UVec3| {
        v.x = v.x.wrapping_add(v.y.wrapping_mul(v.z));
        v.y = v.y.wrapping_add(v.z.wrapping_mul(v.x));
        v.z = v.z.wrapping_add(v.x.wrapping_mul(v.y));
    };
    mix(&mut v);
    v ^= v >> 16;
    mix(&mut v);
    v
}

/// Lattice cell of `p` as wrapping u32 coordinates.
fn cell_of(p: Vec3) -> (UVec3, Vec3) {
    let floor = p.floor();
    let cell = UVec3::new(
        floor.x as i32 as u32,
        floor.y as i32 as u32,
        floor.z as i32 as u32,
    );
    (cell, p - floor)
}

/// Perlin's improved gradient noise at `p`, lattice hashed with `offset`;
/// in [-1, 1].
pub fn gradient_noise(p: Vec3, offset: UVec3) -> f32 {
    let (cell, f) = cell_of(p);
    lattice_noise(cell, f, offset)
}

/// Gradient noise in lattice cell `cell` (wrapping u32 coordinates) at
/// fraction `f` in [0, 1)^3 of it: how the ground shader evaluates octaves
/// whose cell it knows relative to the camera's.
pub fn lattice_noise(cell: UVec3, f: Vec3, offset: UVec3) -> f32 {
    let fade = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    let corner = |dx: u32, dy: u32, dz: u32| {
        let h = pcg3d(
            cell.wrapping_add(UVec3::new(dx, dy, dz))
                .wrapping_add(offset),
        )
        .x;
        gradient(h).dot(f - Vec3::new(dx as f32, dy as f32, dz as f32))
    };
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), fade.x);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), fade.x);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), fade.x);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), fade.x);
    let y0 = lerp(x00, x10, fade.y);
    let y1 = lerp(x01, x11, fade.y);
    lerp(y0, y1, fade.z).clamp(-1.0, 1.0)
}

/// One of Perlin's twelve cube-edge gradients (four repeated), from the
/// hash's top bits.
fn gradient(hash: u32) -> Vec3 {
    const GRADIENTS: [Vec3; 16] = [
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(0.0, -1.0, 1.0),
        Vec3::new(0.0, 1.0, -1.0),
        Vec3::new(0.0, -1.0, -1.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, -1.0, 1.0),
        Vec3::new(-1.0, 1.0, 0.0),
        Vec3::new(0.0, -1.0, -1.0),
    ];
    GRADIENTS[(hash >> 28) as usize]
}

/// Crater scales: level l has 8 × 4^l cells a radius, the lattice of the
/// hills' octave 2l + 2, whose anchors the ground shader shares; the finest
/// is the hills' finest but one.
pub const CRATER_LEVELS: u32 = 11;

/// The level from which craters are fresh: small craters are the young
/// ones, whose ejecta are still bright.
pub const FRESH_LEVEL: f32 = 4.0;

/// Craters at every scale around `d`: (height in metres, albedo
/// brightening of fresh rims and ejecta). In each lattice cell a share
/// `craters` of cells hold one crater, its centre jittered in the middle
/// half of the cell and its radius a quarter to 0.45 of the cell; the
/// sphere cuts these balls into craters of many sizes. A crater reaches
/// 0.675 of a cell from its centre (its rim ends at 1.5 radii), so only the
/// 2 × 2 × 2 cells nearest `d` can touch it.
fn crater_field(d: Vec3, seed: u32, craters: f32, radius_m: f32, footprint_m: f32) -> (f32, f32) {
    let mut height = 0.0;
    let mut brightening = 0.0;
    for level in 0..CRATER_LEVELS {
        let frequency = BASE_FREQUENCY * ((2 * level + 2) as f32).exp2();
        let wavelength_m = radius_m / frequency;
        let weight = octave_weight(wavelength_m, footprint_m);
        if weight == 0.0 {
            break;
        }
        let (cell, f) = cell_of(d * frequency);
        let (shape, rims) = crater_cells(cell, f, crater_offset(seed, level), craters);
        height += weight * crater_depth_m(wavelength_m) * shape;
        brightening += weight * crater_freshness(level) * rims;
    }
    (height, brightening)
}

/// The lattice offset of the craters of `level`.
pub fn crater_offset(seed: u32, level: u32) -> UVec3 {
    octave_offset(seed ^ 0x6372_6174, level)
}

/// How deep the craters of a lattice of `cell_m` metres are.
pub fn crater_depth_m(cell_m: f32) -> f32 {
    (CRATER_DEPTH_PER_CELL * cell_m).min(MAX_CRATER_DEPTH_M)
}

/// How bright the rims of `level`'s craters are, 0 to 1.
pub fn crater_freshness(level: u32) -> f32 {
    ((level + 1) as f32 / (FRESH_LEVEL + 1.0)).min(1.0)
}

/// The craters of the 2 × 2 × 2 cells nearest fraction `f` of lattice
/// cell `cell`: their shape, in crater depths (bowls below 0, rims above),
/// and the brightening of their rims. Positions are taken relative to
/// `cell`, so that the ground shader may know the cell only relative to the
/// camera's.
pub fn crater_cells(cell: UVec3, f: Vec3, offset: UVec3, craters: f32) -> (f32, f32) {
    let near = UVec3::select(f.cmplt(Vec3::splat(0.5)), UVec3::ONE, UVec3::ZERO);
    let mut shape = 0.0;
    let mut rims = 0.0;
    for dz in 0..2u32 {
        for dy in 0..2u32 {
            for dx in 0..2u32 {
                let step = UVec3::new(dx, dy, dz);
                let neighbour = cell.wrapping_sub(near).wrapping_add(step);
                let h = pcg3d(neighbour.wrapping_add(offset));
                if unit_float(h.x) >= craters {
                    continue;
                }
                let jitter = Vec3::new(unit_float(h.y), unit_float(h.z), unit_float(h.x ^ h.y));
                let from_centre = f + near.as_vec3() - step.as_vec3() - 0.25 - 0.5 * jitter;
                let radius = 0.25 + 0.2 * unit_float(h.z ^ h.x);
                let r = from_centre.length() / radius;
                let bowl = (r * r - 1.0).min(0.0);
                let rim = (1.0 - ((r - 1.0) * 2.0) * ((r - 1.0) * 2.0)).max(0.0);
                let rim = rim * rim;
                shape += bowl + 0.3 * rim;
                rims += 0.25 * rim;
            }
        }
    }
    (shape, rims)
}

/// A u32 hash as a float in [0, 1).
fn unit_float(h: u32) -> f32 {
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// The unit direction through texel coordinates `u`, `v` (each in [-1, 1],
/// `v` growing downward) of cube face `face` (0 to 5: +x, -x, +y, -y, +z,
/// -z), in the layout WebGPU samples cube textures with; as
/// `cube_direction` in shaders/surface_bake.wgsl.
pub fn cube_direction(face: u32, u: f32, v: f32) -> Vec3 {
    let d = match face {
        0 => Vec3::new(1.0, -v, -u),
        1 => Vec3::new(-1.0, -v, u),
        2 => Vec3::new(u, 1.0, v),
        3 => Vec3::new(u, -1.0, -v),
        4 => Vec3::new(u, -v, 1.0),
        _ => Vec3::new(-u, -v, -1.0),
    };
    d.normalize()
}
