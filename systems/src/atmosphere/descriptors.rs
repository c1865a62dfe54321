//! One descriptor per parameter of an [`Atmosphere`]: its name in the
//! struct and in scene files, its unit, what validation allows and what the
//! editor offers, and how to read and write it.
//!
//! Validation and scaling (here, as methods of [`Atmosphere`]), the scene
//! file's writer, the editor's sliders and compare mode's labels all walk
//! [`PARAMETERS`], so that a new parameter is described here once rather
//! than in each of them.

use std::ops::RangeInclusive;

use glam::Vec3;

use super::parameters::{Atmosphere, AtmosphereError};

/// The largest scattering or extinction coefficient the editor offers, 1/m:
/// an optical depth of 100 per kilometre, far thicker than Venus's clouds.
const MAX_COEFFICIENT_PER_M: f32 = 0.1;
/// The smallest non-zero coefficient the editor's log sliders reach, 1/m.
const MIN_COEFFICIENT_PER_M: f64 = 1e-10;
/// Shell thickness and scale heights offered, as fractions of the body's
/// radius: wide enough for every scene atmosphere (Titan's haze is 0.23
/// radii thick), and small enough that the shell stays a thin layer.
const MAX_THICKNESS_RADII: f32 = 0.5;
const MAX_SCALE_HEIGHT_RADII: f32 = 0.1;
/// The thinnest shell and smallest scale height offered, metres.
const MIN_LENGTH_M: f32 = 1.0;
/// Mie asymmetry stays off +-1, where the phase function is a delta.
const MAX_MIE_G: f32 = 0.999;

/// What a parameter measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// A length, metres.
    Metres,
    /// A coefficient per unit length, 1/m.
    PerMetre,
    /// A pure number.
    Dimensionless,
}

impl Unit {
    /// The unit's symbol; empty for a pure number.
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Metres => "m",
            Unit::PerMetre => "1/m",
            Unit::Dimensionless => "",
        }
    }

    /// `value` for a body `k` times as large with the same optical depths:
    /// lengths grow with it and coefficients shrink.
    pub fn scaled(self, value: f32, k: f32) -> f32 {
        match self {
            Unit::Metres => value * k,
            Unit::PerMetre => value / k,
            Unit::Dimensionless => value,
        }
    }
}

/// What a parameter belongs to: the shell itself or one kind of
/// scatterer. The editor and compare mode's labels group by it, in the
/// order of [`PARAMETERS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    Shell,
    Rayleigh,
    Mie,
    Ozone,
}

impl Group {
    /// The group's name, as compare mode's labels start its line.
    pub fn name(self) -> &'static str {
        match self {
            Group::Shell => "Shell",
            Group::Rayleigh => "Rayleigh",
            Group::Mie => "Mie",
            Group::Ozone => "Ozone",
        }
    }

    /// The editor's heading over the group; none for the shell, which
    /// comes first.
    pub fn heading(self) -> Option<&'static str> {
        match self {
            Group::Shell => None,
            Group::Rayleigh => Some("Rayleigh (molecules)"),
            Group::Mie => Some("Mie (aerosols)"),
            Group::Ozone => Some("Ozone (absorbs only)"),
        }
    }
}

/// How many values a parameter holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channels {
    One,
    /// One per RGB channel.
    Rgb,
}

impl Channels {
    pub fn count(self) -> usize {
        self.names().len()
    }

    /// Each channel's name, as the editor puts it after the parameter's
    /// label: empty for a single value.
    pub fn names(self) -> &'static [&'static str] {
        match self {
            Channels::One => &[""],
            Channels::Rgb => &["R", "G", "B"],
        }
    }
}

/// A bound on a parameter: zero, or another parameter's value in the same
/// channel.
#[derive(Clone, Copy)]
pub enum Limit {
    Zero,
    Parameter(&'static Parameter),
}

impl Limit {
    fn value(self, atmosphere: &Atmosphere, channel: usize) -> f32 {
        match self {
            Limit::Zero => 0.0,
            Limit::Parameter(other) => (other.get)(atmosphere, channel),
        }
    }
}

/// What validation requires of every channel of a parameter, besides being
/// finite.
#[derive(Clone, Copy)]
pub enum Allowed {
    /// Greater than the limit.
    Above(Limit),
    /// At least the limit.
    AtLeast(Limit),
    /// Strictly between minus this and this.
    Within(f32),
}

/// Computes the range the editor offers for one channel of a parameter, as
/// the scene file gives it (see [`Parameter::above`]), from the atmosphere
/// being edited.
pub type OfferedRange = fn(&Atmosphere, usize) -> RangeInclusive<f64>;

/// How the editor offers a parameter: always inside what validation allows.
#[derive(Clone, Copy)]
pub enum Offered {
    /// Not at all: the value is the body's (the ground radius is its
    /// radius), shown but neither edited nor written with the atmosphere.
    Body,
    /// A logarithmic slider, for values spanning orders of magnitude; it
    /// reaches zero when the range does, through `smallest_positive`.
    Log {
        range: OfferedRange,
        smallest_positive: f64,
    },
    /// A linear slider.
    Linear(OfferedRange),
}

/// One parameter of an [`Atmosphere`].
pub struct Parameter {
    /// The field of [`Atmosphere`], as validation errors name it.
    pub name: &'static str,
    /// The key the scene file writes it under.
    pub scene_key: &'static str,
    /// What the editor calls it, without the unit.
    pub label: &'static str,
    /// Compare mode's symbol for it (`β`, `H`, `g`); `None` leaves it off
    /// the viewports' labels.
    pub symbol: Option<&'static str>,
    pub group: Group,
    pub unit: Unit,
    pub channels: Channels,
    /// The scene file and the editor give the value as a height above this
    /// limit: the top of the atmosphere as the shell's thickness.
    pub above: Limit,
    pub allowed: Allowed,
    pub offered: Offered,
    /// Reads one channel of the field (the only one of a single value).
    pub get: fn(&Atmosphere, usize) -> f32,
    /// Writes one channel of the field.
    pub set: fn(&mut Atmosphere, usize, f32),
}

impl Parameter {
    /// Channel `channel` as the scene file and the editor give it.
    pub fn given(&self, atmosphere: &Atmosphere, channel: usize) -> f32 {
        (self.get)(atmosphere, channel) - self.above.value(atmosphere, channel)
    }

    /// Sets channel `channel` from a value as the scene file and the editor
    /// give it.
    pub fn set_given(&self, atmosphere: &mut Atmosphere, channel: usize, value: f32) {
        let base = self.above.value(atmosphere, channel);
        (self.set)(atmosphere, channel, base + value);
    }

    /// Every channel of the field.
    pub fn values(&self, atmosphere: &Atmosphere) -> impl Iterator<Item = f32> {
        (0..self.channels.count()).map(move |c| (self.get)(atmosphere, c))
    }

    /// The field as errors show it: a number, or `[r, g, b]`.
    pub fn value_text(&self, atmosphere: &Atmosphere) -> String {
        match self.channels {
            Channels::One => (self.get)(atmosphere, 0).to_string(),
            Channels::Rgb => {
                let v: Vec<f32> = self.values(atmosphere).collect();
                Vec3::from_slice(&v).to_string()
            }
        }
    }

    /// Checks every channel against [`Parameter::allowed`].
    pub fn check(&self, atmosphere: &Atmosphere) -> Result<(), AtmosphereError> {
        let ok = (0..self.channels.count()).all(|c| {
            let value = (self.get)(atmosphere, c);
            value.is_finite()
                && match self.allowed {
                    Allowed::Above(limit) => value > limit.value(atmosphere, c),
                    Allowed::AtLeast(limit) => value >= limit.value(atmosphere, c),
                    Allowed::Within(bound) => value.abs() < bound,
                }
        });
        if ok {
            return Ok(());
        }
        Err(AtmosphereError {
            field: self.name,
            allowed: self.allowed_text(atmosphere),
            value: self.value_text(atmosphere),
        })
    }

    /// What [`Parameter::allowed`] says, in words, with the value of any
    /// parameter it depends on.
    fn allowed_text(&self, atmosphere: &Atmosphere) -> String {
        let (operator, limit) = match self.allowed {
            Allowed::Above(limit) => (">", limit),
            Allowed::AtLeast(limit) => (">=", limit),
            Allowed::Within(bound) => {
                return format!("finite and strictly between {} and {bound}", -bound);
            }
        };
        let unit = match self.unit.symbol() {
            "" => String::new(),
            symbol => format!(" {symbol}"),
        };
        let every = match self.channels {
            Channels::One => "",
            Channels::Rgb => " in every channel",
        };
        match limit {
            Limit::Zero => format!("finite and {operator} 0{unit}{every}"),
            Limit::Parameter(other) => {
                let value = other.value_text(atmosphere);
                match self.channels {
                    Channels::One => {
                        format!("finite and {operator} {} ({value}{unit})", other.name)
                    }
                    Channels::Rgb => {
                        format!(
                            "finite and {operator} {} ({value}){unit}{every}",
                            other.name
                        )
                    }
                }
            }
        }
    }
}

/// What the table gives every atmosphere: scaling and validation field by
/// field, with no list of fields of their own.
impl Atmosphere {
    /// The same atmosphere for a planet of `planet_radius` metres: every
    /// length scales by the same factor and every coefficient (1/m) by its
    /// inverse, so optical depths along corresponding rays, and so the
    /// colours, are unchanged.
    pub fn scaled_to(&self, planet_radius: f32) -> Self {
        let k = planet_radius / self.planet_radius;
        let mut scaled = *self;
        for parameter in PARAMETERS {
            for c in 0..parameter.channels.count() {
                let value = parameter.unit.scaled((parameter.get)(self, c), k);
                (parameter.set)(&mut scaled, c, value);
            }
        }
        // The radius asked for exactly, not the old one times k.
        scaled.planet_radius = planet_radius;
        scaled
    }

    /// Checks every parameter in [`PARAMETERS`], returning the first
    /// violation with its field name and allowed range.
    pub fn validate(&self) -> Result<(), AtmosphereError> {
        PARAMETERS.iter().try_for_each(|p| p.check(self))
    }
}

/// The parameter whose field is `name`.
pub fn parameter(name: &str) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.name == name)
}

/// The shell's thickness and a scale height, on log sliders from
/// [`MIN_LENGTH_M`] to their fraction of the body's radius.
const THICKNESS: Offered = Offered::Log {
    range: |a, _| length_range(MAX_THICKNESS_RADII * a.planet_radius),
    smallest_positive: MIN_LENGTH_M as f64,
};
const SCALE_HEIGHT: Offered = Offered::Log {
    range: |a, _| length_range(MAX_SCALE_HEIGHT_RADII * a.planet_radius),
    smallest_positive: MIN_LENGTH_M as f64,
};

/// The ozone layer's height and width: zero (no layer) up to the shell's
/// thickness.
const OZONE_LENGTH: Offered = Offered::Log {
    range: |a, _| 0.0..=f64::from(a.thickness().max(MIN_LENGTH_M)),
    smallest_positive: MIN_LENGTH_M as f64,
};

fn length_range(max_m: f32) -> RangeInclusive<f64> {
    f64::from(MIN_LENGTH_M)..=f64::from(max_m.max(MIN_LENGTH_M))
}

const PLANET_RADIUS: Parameter = Parameter {
    name: "planet_radius",
    scene_key: "radius_m",
    label: "Ground radius",
    symbol: None,
    group: Group::Shell,
    unit: Unit::Metres,
    channels: Channels::One,
    above: Limit::Zero,
    allowed: Allowed::Above(Limit::Zero),
    offered: Offered::Body,
    get: |a, _| a.planet_radius,
    set: |a, _, v| a.planet_radius = v,
};

const RAYLEIGH_SCATTERING: Parameter = Parameter {
    name: "rayleigh_scattering",
    scene_key: "rayleigh_scattering_per_m",
    label: "Rayleigh scattering",
    symbol: Some("β"),
    group: Group::Rayleigh,
    unit: Unit::PerMetre,
    channels: Channels::Rgb,
    above: Limit::Zero,
    allowed: Allowed::AtLeast(Limit::Zero),
    offered: Offered::Log {
        range: |_, _| 0.0..=f64::from(MAX_COEFFICIENT_PER_M),
        smallest_positive: MIN_COEFFICIENT_PER_M,
    },
    get: |a, c| a.rayleigh_scattering[c],
    set: |a, c, v| a.rayleigh_scattering[c] = v,
};

/// A scale height is a length above zero like the ground radius, but edited.
const RAYLEIGH_SCALE_HEIGHT: Parameter = Parameter {
    name: "rayleigh_scale_height",
    scene_key: "rayleigh_scale_height_m",
    label: "Rayleigh scale height",
    symbol: Some("H"),
    group: Group::Rayleigh,
    offered: SCALE_HEIGHT,
    get: |a, _| a.rayleigh_scale_height,
    set: |a, _, v| a.rayleigh_scale_height = v,
    ..PLANET_RADIUS
};

/// Mie scattering is a coefficient like Rayleigh's, but extinction bounds it.
const MIE_SCATTERING: Parameter = Parameter {
    name: "mie_scattering",
    scene_key: "mie_scattering_per_m",
    label: "Mie scattering",
    group: Group::Mie,
    // Extinction is scattering plus absorption, so each bounds the other:
    // neither slider can cross the other's value.
    offered: Offered::Log {
        range: |a, c| 0.0..=f64::from(a.mie_extinction[c].min(MAX_COEFFICIENT_PER_M)),
        smallest_positive: MIN_COEFFICIENT_PER_M,
    },
    get: |a, c| a.mie_scattering[c],
    set: |a, c, v| a.mie_scattering[c] = v,
    ..RAYLEIGH_SCATTERING
};

/// Every parameter of an [`Atmosphere`], grouped, in the order the editor
/// shows them and the scene file writes them. Each starts from a parameter
/// of its kind (a single value, a coefficient, a scale height) and says
/// what differs.
pub const PARAMETERS: &[Parameter] = &[
    PLANET_RADIUS,
    Parameter {
        name: "top_radius",
        scene_key: "height_m",
        label: "top of the atmosphere above the ground",
        above: Limit::Parameter(&PLANET_RADIUS),
        allowed: Allowed::Above(Limit::Parameter(&PLANET_RADIUS)),
        offered: THICKNESS,
        get: |a, _| a.top_radius,
        set: |a, _, v| a.top_radius = v,
        ..PLANET_RADIUS
    },
    RAYLEIGH_SCATTERING,
    RAYLEIGH_SCALE_HEIGHT,
    MIE_SCATTERING,
    Parameter {
        name: "mie_extinction",
        scene_key: "mie_extinction_per_m",
        label: "Mie extinction",
        symbol: None,
        allowed: Allowed::AtLeast(Limit::Parameter(&MIE_SCATTERING)),
        offered: Offered::Log {
            range: |a, c| f64::from(a.mie_scattering[c])..=f64::from(MAX_COEFFICIENT_PER_M),
            smallest_positive: MIN_COEFFICIENT_PER_M,
        },
        get: |a, c| a.mie_extinction[c],
        set: |a, c, v| a.mie_extinction[c] = v,
        ..MIE_SCATTERING
    },
    Parameter {
        name: "mie_scale_height",
        scene_key: "mie_scale_height_m",
        label: "Mie scale height",
        group: Group::Mie,
        get: |a, _| a.mie_scale_height,
        set: |a, _, v| a.mie_scale_height = v,
        ..RAYLEIGH_SCALE_HEIGHT
    },
    Parameter {
        name: "mie_g",
        scene_key: "mie_g",
        label: "Mie asymmetry g (> 0 scatters forward)",
        symbol: Some("g"),
        group: Group::Mie,
        unit: Unit::Dimensionless,
        allowed: Allowed::Within(1.0),
        offered: Offered::Linear(|_, _| f64::from(-MAX_MIE_G)..=f64::from(MAX_MIE_G)),
        get: |a, _| a.mie_g,
        set: |a, _, v| a.mie_g = v,
        ..PLANET_RADIUS
    },
    Parameter {
        name: "ozone_absorption",
        scene_key: "ozone_absorption_per_m",
        label: "Ozone absorption at the peak",
        symbol: Some("β"),
        group: Group::Ozone,
        get: |a, c| a.ozone_absorption[c],
        set: |a, c, v| a.ozone_absorption[c] = v,
        ..RAYLEIGH_SCATTERING
    },
    Parameter {
        name: "ozone_center_height",
        scene_key: "ozone_center_height_m",
        label: "Ozone peak height",
        symbol: None,
        group: Group::Ozone,
        allowed: Allowed::AtLeast(Limit::Zero),
        offered: OZONE_LENGTH,
        get: |a, _| a.ozone_center_height,
        set: |a, _, v| a.ozone_center_height = v,
        ..PLANET_RADIUS
    },
    Parameter {
        name: "ozone_width",
        scene_key: "ozone_width_m",
        label: "Ozone layer width",
        symbol: None,
        group: Group::Ozone,
        allowed: Allowed::AtLeast(Limit::Zero),
        offered: OZONE_LENGTH,
        get: |a, _| a.ozone_width,
        set: |a, _, v| a.ozone_width = v,
        ..PLANET_RADIUS
    },
];
