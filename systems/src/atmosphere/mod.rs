//! Single-scattering atmospheres (Nishita 1993) rendered per vertex with
//! O'Neil's (2004) optical-depth lookup table, beside a brute-force reference
//! and a path tracer of every order.

pub mod accuracy;
mod descriptors;
mod instructions;
mod lanes;
mod multiple;
mod nodes;
mod occlusion;
mod parameters;
mod path_tracer;
mod phase;
mod quadrature;
mod reference;
mod scatter;
mod segment;
mod table;

pub use descriptors::{
    Allowed, Channels, Group, Limit, Offered, OfferedRange, PARAMETERS, Parameter, Unit, parameter,
};
pub use instructions::{BATCH_LANES, InstructionSet};
pub use multiple::{MultipleSample, MultipleScatteringTable};
pub use occlusion::Occlusion;
pub use parameters::{Atmosphere, AtmosphereError};
pub use path_tracer::{
    TracedScattering, trace_irradiance, trace_radiance, trace_segment, trace_sky_irradiance,
    trace_transmittance,
};
pub use phase::{mie_phase, rayleigh_phase};
pub use reference::{
    REFERENCE_RESOLUTION, scatter_all_orders_reference, scatter_eclipsed_reference,
    scatter_reference, scatter_reference_at,
};
pub use scatter::{
    DEFAULT_SAMPLES, Scattering, scatter, scatter_all_orders, scatter_all_orders_many,
    scatter_eclipsed_many, scatter_many, sky_irradiance, sky_irradiance_many, transmittance_many,
    visible_fraction_many,
};
pub use table::{OpticalDepthTable, TableLayout};
