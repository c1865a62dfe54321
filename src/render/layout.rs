//! The structs the renderer hands to shaders, checked against their WGSL
//! twins: a field added, moved or resized on one side only fails here
//! rather than drawing garbage.

use std::mem::{offset_of, size_of};

use orrery_systems::frame::{BodyUniform, LightUniform, StarDraw, SurfaceUniform};
use orrery_systems::surface::{
    BASE_FREQUENCY, CRATER_LEVELS, FRESH_LEVEL, ICE_EDGE_JITTER, MAX_HILL_M, MAX_OCTAVES,
    RELIEF_OCTAVES, TONE_CONTRAST,
};

use super::Globals;
use super::shader::{self, Shader};
use super::surface::BakeTarget;
use super::tonemap::TonemapUniform;

/// A struct's size and its fields' names and offsets, bytes.
#[derive(Debug, PartialEq)]
struct Layout {
    size: usize,
    fields: Vec<(String, usize)>,
}

/// The [`Layout`] of a Rust struct, from every one of its fields in order.
macro_rules! rust_layout {
    ($type:ty { $($field:ident),* $(,)? }) => {
        Layout {
            size: size_of::<$type>(),
            fields: vec![$((stringify!($field).to_owned(), offset_of!($type, $field))),*],
        }
    };
}

/// The [`Layout`] naga gives the struct `name` of `shader`'s module.
fn wgsl_layout(shader: Shader, name: &str) -> Layout {
    let module = naga::front::wgsl::parse_str(shader.source).unwrap_or_else(|e| {
        panic!(
            "{} does not parse:\n{}",
            shader.file,
            e.emit_to_string(shader.source)
        )
    });
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .unwrap_or_else(|e| panic!("{}: {e}", shader.file));
    let (handle, ty) = module
        .types
        .iter()
        .find(|(_, ty)| ty.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("{} has no type `{name}`", shader.file));
    let naga::TypeInner::Struct { members, .. } = &ty.inner else {
        panic!("`{name}` in {} is not a struct", shader.file);
    };
    Layout {
        size: layouter[handle].size as usize,
        fields: members
            .iter()
            .map(|member| {
                let name = member.name.clone().unwrap_or_default();
                (name, member.offset as usize)
            })
            .collect(),
    }
}

#[test]
fn uniforms_match_their_wgsl_twins() {
    let twins = [
        (
            "Globals",
            rust_layout!(Globals {
                clip_from_world,
                world_from_clip,
                pixel
            }),
            shader::STARFIELD,
            "Globals",
        ),
        (
            "BodyUniform",
            rust_layout!(BodyUniform {
                world_from_body,
                camera_high,
                camera_low,
                albedo,
                shape
            }),
            shader::GROUND,
            "Body",
        ),
        (
            "LightUniform",
            rust_layout!(LightUniform {
                to_light,
                irradiance,
                star,
                occluders
            }),
            shader::SKY,
            "Light",
        ),
        (
            "StarDraw",
            rust_layout!(StarDraw {
                centre_radius,
                radiance
            }),
            shader::STAR,
            "StarIn",
        ),
        (
            "SurfaceUniform",
            // WGSL's `Surface` opens with its first three fields as one
            // `Generator`, which the bake reads alone.
            Layout {
                size: size_of::<SurfaceUniform>(),
                fields: vec![
                    ("generator".to_owned(), offset_of!(SurfaceUniform, kind)),
                    ("nadir".to_owned(), offset_of!(SurfaceUniform, nadir)),
                    (
                        "anchor_cell".to_owned(),
                        offset_of!(SurfaceUniform, anchor_cell),
                    ),
                    (
                        "anchor_fraction".to_owned(),
                        offset_of!(SurfaceUniform, anchor_fraction),
                    ),
                ],
            },
            shader::GROUND,
            "Surface",
        ),
        (
            "SurfaceUniform's generator",
            Layout {
                size: offset_of!(SurfaceUniform, nadir),
                fields: vec![
                    ("kind".to_owned(), offset_of!(SurfaceUniform, kind)),
                    ("params".to_owned(), offset_of!(SurfaceUniform, params)),
                    ("colour".to_owned(), offset_of!(SurfaceUniform, colour)),
                ],
            },
            shader::SURFACE_BAKE,
            "Generator",
        ),
        (
            "BakeTarget",
            rust_layout!(BakeTarget {
                face,
                level,
                texels,
                row
            }),
            shader::SURFACE_BAKE,
            "BakeTarget",
        ),
        (
            "TonemapUniform",
            rust_layout!(TonemapUniform {
                exposure,
                encode_srgb,
                origin_px
            }),
            shader::TONEMAP,
            "Tonemap",
        ),
    ];
    for (rust_name, rust, shader, wgsl_name) in twins {
        assert_eq!(
            rust,
            wgsl_layout(shader, wgsl_name),
            "`{rust_name}` (left) against `{wgsl_name}` in {} (right)",
            shader.file
        );
    }
}

/// The value of the scalar constant `name` in `shader`'s module.
fn wgsl_constant(shader: Shader, name: &str) -> f64 {
    let module = naga::front::wgsl::parse_str(shader.source)
        .unwrap_or_else(|e| panic!("{}: {}", shader.file, e.emit_to_string(shader.source)));
    let (_, constant) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("{} has no constant `{name}`", shader.file));
    match module.global_expressions[constant.init] {
        naga::Expression::Literal(naga::Literal::F32(value)) => f64::from(value),
        naga::Expression::Literal(naga::Literal::U32(value)) => f64::from(value),
        ref other => panic!("`{name}` in {} is {other:?}", shader.file),
    }
}

#[test]
fn constants_match_their_wgsl_twins() {
    use super::exposure::{BINS, MAX_LOG2_LUMINANCE, MIN_LOG2_LUMINANCE};
    let twins = [
        (shader::EXPOSURE, "BINS", BINS as f64),
        (
            shader::EXPOSURE,
            "MIN_LOG2_LUMINANCE",
            f64::from(MIN_LOG2_LUMINANCE),
        ),
        (
            shader::EXPOSURE,
            "MAX_LOG2_LUMINANCE",
            f64::from(MAX_LOG2_LUMINANCE),
        ),
        (
            shader::TONEMAP,
            "START_COMPRESSION",
            f64::from(super::tonemap::START_COMPRESSION),
        ),
        (
            shader::TONEMAP,
            "DESATURATION",
            f64::from(super::tonemap::DESATURATION),
        ),
        (
            shader::TONEMAP,
            "MAX_INPUT",
            f64::from(super::tonemap::MAX_INPUT),
        ),
        (
            shader::SURFACE_BAKE,
            "BASE_FREQUENCY",
            f64::from(BASE_FREQUENCY),
        ),
        (shader::SURFACE_BAKE, "MAX_OCTAVES", f64::from(MAX_OCTAVES)),
        (
            shader::SURFACE_BAKE,
            "RELIEF_OCTAVES",
            RELIEF_OCTAVES as f64,
        ),
        (shader::SURFACE_BAKE, "MAX_HILL_M", f64::from(MAX_HILL_M)),
        (
            shader::SURFACE_BAKE,
            "TONE_CONTRAST",
            f64::from(TONE_CONTRAST),
        ),
        (
            shader::SURFACE_BAKE,
            "CRATER_LEVELS",
            f64::from(CRATER_LEVELS),
        ),
        (shader::SURFACE_BAKE, "FRESH_LEVEL", f64::from(FRESH_LEVEL)),
        (
            shader::SURFACE_BAKE,
            "ICE_EDGE_JITTER",
            f64::from(ICE_EDGE_JITTER),
        ),
        (
            shader::SURFACE_BAKE,
            "BAKE_TARGETS",
            super::surface::BAKE_TARGETS as f64,
        ),
        (
            shader::SURFACE_BAKE,
            "ALBEDO_MAP_KIND",
            f64::from(orrery_systems::frame::ALBEDO_MAP_KIND),
        ),
    ];
    for (shader, name, rust) in twins {
        assert_eq!(
            wgsl_constant(shader, name),
            rust,
            "`{name}` in {}",
            shader.file
        );
    }
}
