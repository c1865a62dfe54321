//! The WGSL sources, one file per primitive in `shaders/`, each with the
//! shared files it needs prepended: WGSL has no includes, and prepending
//! keeps the phase functions and frame constants in one place.

use std::borrow::Cow;

/// One shader module's source, as handed to wgpu.
#[derive(Clone, Copy, Debug)]
pub struct Shader {
    /// The primitive's file in `shaders/`, which ends the source.
    pub file: &'static str,
    /// The shared files followed by the primitive's file.
    pub source: &'static str,
}

macro_rules! shader {
    ($file:literal $(, $shared:literal)*) => {
        Shader {
            file: $file,
            source: concat!(
                $(include_str!(concat!("../../shaders/", $shared)), "\n",)*
                include_str!(concat!("../../shaders/", $file))
            ),
        }
    };
}

pub const GROUND: Shader = shader!(
    "ground.wgsl",
    "common.wgsl",
    "globals.wgsl",
    "body.wgsl",
    "surface.wgsl"
);
pub const SURFACE_BAKE: Shader = shader!("surface_bake.wgsl", "common.wgsl", "surface.wgsl");
pub const SKY: Shader = shader!("sky.wgsl", "common.wgsl", "globals.wgsl", "body.wgsl");
pub const STAR: Shader = shader!("star.wgsl", "common.wgsl", "globals.wgsl");
pub const STARFIELD: Shader = shader!("starfield.wgsl", "common.wgsl", "globals.wgsl");
pub const TONEMAP: Shader = shader!("tonemap.wgsl", "common.wgsl");
pub const EXPOSURE: Shader = shader!("exposure.wgsl");

/// Every module the renderer builds; `tests/shaders.rs` validates each and
/// checks that every file in `shaders/` is used by one.
pub const ALL: [Shader; 7] = [
    GROUND,
    SURFACE_BAKE,
    SKY,
    STAR,
    STARFIELD,
    TONEMAP,
    EXPOSURE,
];

/// The files prepended to primitives rather than built on their own.
pub const SHARED: [&str; 4] = ["common.wgsl", "globals.wgsl", "body.wgsl", "surface.wgsl"];

pub(crate) fn module(device: &wgpu::Device, shader: Shader) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(shader.file),
        source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(shader.source)),
    })
}
