// Frame constants shared by the scene shaders; prepended to them by
// src/render/shader.rs. Keep in sync with `Globals` in src/render/mod.rs;
// src/render/layout.rs checks that they agree.

struct Globals {
    // Camera-relative world (metres, world axes) to clip space: reversed-Z
    // with an infinite far plane, so depth is near / distance.
    clip_from_world: mat4x4<f32>,
    // Its inverse, to turn a pixel back into a world direction.
    world_from_clip: mat4x4<f32>,
    // x: the angle one pixel spans vertically, radians; yzw unused.
    pixel: vec4<f32>,
}

@group(0) @binding(0) var<uniform> globals: Globals;
