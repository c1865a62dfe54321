//! The GPU bake of the procedural ground against its CPU reference
//! (`orrery_systems::surface`), texel by texel on every face, for every
//! generator: the WGSL twin must paint the same world. Runs on any
//! adapter, software ones included.

use std::sync::mpsc;

use glam::{DVec3, Vec3};
use orrery::gpu::{self, Gpu};
use orrery::render::surface::{BAKE_FORMAT, Bake, Baker, Picture};
use orrery::render::texture_2d;
use orrery_systems::albedo_map::AlbedoMap;
use orrery_systems::frame::{BAKE_LEVELS, SurfaceUniform};
use orrery_systems::surface::{SurfaceGenerator, SurfaceSpec, cube_direction};
use wgpu::util::DeviceExt;

const TEXELS: u32 = 32;
const RADIUS_M: f32 = 6.36e6;

/// A half float's value.
fn from_f16(bits: u16) -> f32 {
    let sign = if bits & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exponent = i32::from((bits >> 10) & 0x1f);
    let mantissa = f32::from(bits & 0x3ff);
    let magnitude = match exponent {
        0 => mantissa * 2f32.powi(-24),
        31 => f32::INFINITY,
        _ => (1.0 + mantissa / 1024.0) * 2f32.powi(exponent - 15),
    };
    sign * magnitude
}

/// Reads a cube's faces back by drawing each into a plain texture: wgpu's
/// GL backend copies no cube into a buffer or texture.
const READ_CUBE: &str = r"
@group(0) @binding(0) var cube: texture_cube<f32>;
@group(0) @binding(1) var cube_sampler: sampler;
// Face, level and texels a side there.
@group(0) @binding(2) var<uniform> at: vec4<u32>;

@vertex
fn vs(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let corner = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(corner * 2.0 - 1.0, 0.0, 1.0);
}

// The texel's centre, in WebGPU's cube layout, as the bake lays it out.
@fragment
fn fs(@builtin(position) pixel: vec4<f32>) -> @location(0) vec4<f32> {
    let uv = pixel.xy / f32(at.z) * 2.0 - 1.0;
    let u = uv.x;
    let v = uv.y;
    var d: vec3<f32>;
    switch at.x {
        case 0u: { d = vec3<f32>(1.0, -v, -u); }
        case 1u: { d = vec3<f32>(-1.0, -v, u); }
        case 2u: { d = vec3<f32>(u, 1.0, v); }
        case 3u: { d = vec3<f32>(u, -1.0, -v); }
        case 4u: { d = vec3<f32>(u, -v, 1.0); }
        default: { d = vec3<f32>(-u, -v, -1.0); }
    }
    return textureSampleLevel(cube, cube_sampler, d, f32(at.y));
}
";

/// Every face of `level` of `texture`, `texels` a side there, as RGBA per
/// texel, face by face and row by row.
fn read_faces(gpu: &Gpu, texture: &wgpu::Texture, level: u32, texels: u32) -> Vec<[f32; 4]> {
    let device = &gpu.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("read cube"),
        source: wgpu::ShaderSource::Wgsl(READ_CUBE.into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("read cube"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(BAKE_FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let cube = texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::Cube),
        ..Default::default()
    });
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor::default());
    let face_size = wgpu::Extent3d {
        width: texels,
        height: texels,
        depth_or_array_layers: 1,
    };
    let row_bytes = (texels * 8).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("bake readback"),
        size: u64::from(row_bytes * texels * 6),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    for face in 0..6 {
        let at = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("read cube"),
            contents: bytemuck::cast_slice(&[face, level, texels, 0]),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("read cube"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&cube),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: at.as_entire_binding(),
                },
            ],
        });
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let target = texture_2d(
            device,
            "bake readback",
            (texels, texels),
            BAKE_FORMAT,
            usage,
        );
        {
            let view = target.create_view(&Default::default());
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("read cube"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations::default(),
                })],
                ..Default::default()
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        encoder.copy_texture_to_buffer(
            target.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: u64::from(row_bytes * texels * face),
                    bytes_per_row: Some(row_bytes),
                    rows_per_image: Some(texels),
                },
            },
            face_size,
        );
    }
    gpu.queue.submit([encoder.finish()]);
    let (sender, receiver) = mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |result| {
        let _ = sender.send(result);
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("the device answers");
    receiver
        .recv()
        .expect("the map finishes")
        .expect("the buffer maps");
    let mapped = buffer.get_mapped_range(..).expect("a mapped range");
    mapped
        .chunks_exact(row_bytes as usize)
        .flat_map(|row| {
            let halves: &[u16] = bytemuck::cast_slice(&row[..texels as usize * 8]);
            halves
                .chunks_exact(4)
                .map(|t| [0, 1, 2, 3].map(|i| from_f16(t[i])))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The albedo and relief of one level of a bake, `texels` a side.
struct Level {
    texels: u32,
    albedo: Vec<[f32; 4]>,
    relief: Vec<[f32; 4]>,
}

/// Bakes `uniform` with `picture` from `TEXELS` down through `levels`
/// levels and reads back the albedo and relief textures, level by level.
fn bake(
    gpu: &Gpu,
    baker: &Baker,
    uniform: &SurfaceUniform,
    picture: &Picture,
    levels: u32,
) -> Vec<Level> {
    let bake = Bake::new(&gpu.device, TEXELS, levels);
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    bake.record(&gpu.device, baker, &mut encoder, uniform, &picture.view);
    gpu.queue.submit([encoder.finish()]);
    (0..levels)
        .map(|level| {
            let texels = TEXELS >> level;
            Level {
                texels,
                albedo: read_faces(gpu, &bake.albedo, level, texels),
                relief: read_faces(gpu, &bake.relief, level, texels),
            }
        })
        .collect()
}

/// The centre of texel `i` of a face `texels` wide, in [-1, 1].
fn centre(i: u32, texels: u32) -> f32 {
    (i as f32 + 0.5) / texels as f32 * 2.0 - 1.0
}

fn generators() -> Vec<SurfaceGenerator> {
    [
        SurfaceSpec::Terran {
            seed: 1,
            sea_level: 0.7,
            ice_caps_deg: 66.0,
        },
        SurfaceSpec::Desert {
            seed: 3,
            dark_share: 0.35,
            polar_caps_deg: 80.0,
        },
        SurfaceSpec::Cratered {
            seed: 2,
            maria: 0.16,
            craters: 0.3,
        },
        SurfaceSpec::Hazy {
            seed: 4,
            colour: [0.12, 0.1, 0.08],
            contrast: 0.3,
        },
    ]
    .into_iter()
    .map(SurfaceGenerator::new)
    .collect()
}

#[test]
fn the_bake_matches_the_cpu_reference_on_every_face_and_level() {
    assert_eq!(BAKE_FORMAT, wgpu::TextureFormat::Rgba16Float);
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.describe());
    let baker = Baker::new(&gpu.device);
    let no_picture = Picture::new(&gpu.device, &gpu.queue, None);
    for generator in generators() {
        let uniform =
            SurfaceUniform::new(Some(&generator), false, RADIUS_M, DVec3::Y * 1e7, TEXELS);
        for level in bake(&gpu, &baker, &uniform, &no_picture, BAKE_LEVELS) {
            let texels = level.texels;
            let footprint_m = 2.0 * RADIUS_M / texels as f32;
            let (mut worst_albedo, mut worst_height, mut worst_slope) = (0f32, 0f32, 0f32);
            // Sums of baked . reference, |baked|^2 and |reference|^2, on the
            // finest level.
            let mut slopes = [0f64; 3];
            for face in 0..6 {
                for row in 0..texels {
                    for column in 0..texels {
                        let d = cube_direction(face, centre(column, texels), centre(row, texels));
                        let index = ((face * texels + row) * texels + column) as usize;
                        let [r, g, b, baked_height] = level.albedo[index];
                        let expected = generator.albedo_at(d, RADIUS_M, footprint_m);
                        worst_albedo =
                            worst_albedo.max((Vec3::new(r, g, b) - expected).abs().max_element());
                        let height = generator.height_at(d, RADIUS_M, footprint_m);
                        // A half float keeps 11 bits.
                        let error = (baked_height - height).abs() / (height.abs() / 1024.0 + 2.0);
                        worst_height = worst_height.max(error);
                        let [sx, sy, sz, _] = level.relief[index];
                        let baked = Vec3::new(sx, sy, sz);
                        // Inside a face the slope pass reads the baked
                        // heights at the four neighbouring texels exactly.
                        let inside = |i: u32| (1..texels - 1).contains(&i);
                        if inside(row) && inside(column) {
                            let neighbour = |dc: i32, dr: i32| {
                                let (c, r) = (column as i32 + dc, row as i32 + dr);
                                let d = cube_direction(
                                    face,
                                    centre(c as u32, texels),
                                    centre(r as u32, texels),
                                );
                                let h = level.albedo
                                    [((face * texels + r as u32) * texels + c as u32) as usize][3];
                                (d, h)
                            };
                            let expected = surface_gradient(
                                d,
                                [neighbour(1, 0), neighbour(-1, 0)],
                                [neighbour(0, 1), neighbour(0, -1)],
                            );
                            let error =
                                (baked - expected).length() / (expected.length() / 256.0 + 1e-6);
                            worst_slope = worst_slope.max(error);
                        }
                        if texels == TEXELS {
                            // And the slope follows the reference's own
                            // central differences a texel apart.
                            let east = Vec3::Y.cross(d).try_normalize().unwrap_or(Vec3::X);
                            let north = d.cross(east);
                            let step = 1.0 / texels as f32;
                            let slope = |t: Vec3| {
                                (generator.height_at(d + t * step, RADIUS_M, footprint_m)
                                    - generator.height_at(d - t * step, RADIUS_M, footprint_m))
                                    / (2.0 * step * RADIUS_M)
                            };
                            let reference = east * slope(east) + north * slope(north);
                            slopes[0] += f64::from(baked.dot(reference));
                            slopes[1] += f64::from(baked.length_squared());
                            slopes[2] += f64::from(reference.length_squared());
                        }
                    }
                }
            }
            let spec = generator.spec;
            eprintln!(
                "{spec:?} at {texels} texels: albedo off by {worst_albedo}, height by \
                 {worst_height} and slope by {worst_slope} of their tolerances"
            );
            assert!(
                worst_albedo < 4e-3,
                "{spec:?} at {texels} texels: albedo off by {worst_albedo}"
            );
            assert!(
                worst_height <= 1.0,
                "{spec:?} at {texels} texels: height off by {worst_height}"
            );
            assert!(
                worst_slope <= 1.0,
                "{spec:?} at {texels} texels: slope off by {worst_slope}"
            );
            if texels == TEXELS {
                let correlation = slopes[0] / (slopes[1] * slopes[2]).sqrt();
                eprintln!("{spec:?}: slopes correlate with the reference's by {correlation}");
                assert!(
                    correlation > 0.9,
                    "{spec:?}: the baked slopes correlate with the reference's by {correlation}"
                );
            }
        }
    }
}

/// As `fs_slope` in shaders/surface_bake.wgsl: the surface gradient at `d`
/// of a unit sphere of `RADIUS_M` from the directions and heights (m) of
/// the texels either side along the face's two axes, after Mikkelsen.
fn surface_gradient(d: Vec3, across: [(Vec3, f32); 2], down: [(Vec3, f32); 2]) -> Vec3 {
    let [(east, h_east), (west, h_west)] = across;
    let [(south, h_south), (north, h_north)] = down;
    let sx = (east - west) * RADIUS_M;
    let sy = (south - north) * RADIUS_M;
    let r1 = sy.cross(d);
    let r2 = d.cross(sx);
    ((h_east - h_west) * r1 + (h_south - h_north) * r2) / sx.dot(r1)
}

/// A smooth picture whose colours change across the date line and toward
/// the poles: red with longitude, green with latitude, blue with both.
fn test_picture() -> AlbedoMap {
    let (width, height) = (128u32, 64u32);
    let mut rgba = Vec::new();
    for row in 0..height {
        for column in 0..width {
            let longitude = (column as f32 + 0.5) / width as f32 * std::f32::consts::TAU;
            let latitude = ((row as f32 + 0.5) / height as f32 - 0.5) * std::f32::consts::PI;
            let level = |x: f32| (127.5 + 100.0 * x).round() as u8;
            rgba.extend([
                level(longitude.sin()),
                level(latitude.cos() - 0.5),
                level((longitude + latitude).cos() * 0.5),
                255,
            ]);
        }
    }
    AlbedoMap {
        width,
        height,
        rgba: std::sync::Arc::new(rgba),
    }
}

#[test]
fn a_picture_paints_the_albedo_and_the_generator_keeps_the_relief() {
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    let baker = Baker::new(&gpu.device);
    let map = test_picture();
    let picture = Picture::new(&gpu.device, &gpu.queue, Some(&map));
    let generator = generators()[1];
    let footprint_m = 2.0 * RADIUS_M / TEXELS as f32;
    for with_generator in [Some(&generator), None] {
        let uniform = SurfaceUniform::new(with_generator, true, RADIUS_M, DVec3::Y * 1e7, TEXELS);
        let albedo = bake(&gpu, &baker, &uniform, &picture, 1).remove(0).albedo;
        let mut worst = 0f32;
        let mut worst_height = 0f32;
        for face in 0..6 {
            for row in 0..TEXELS {
                for column in 0..TEXELS {
                    let d = cube_direction(face, centre(column, TEXELS), centre(row, TEXELS));
                    let [r, g, b, height] =
                        albedo[((face * TEXELS + row) * TEXELS + column) as usize];
                    worst = worst.max((Vec3::new(r, g, b) - map.albedo_at(d)).abs().max_element());
                    let expected =
                        with_generator.map_or(0.0, |g| g.height_at(d, RADIUS_M, footprint_m));
                    worst_height = worst_height
                        .max((height - expected).abs() / (expected.abs() / 1024.0 + 2.0));
                }
            }
        }
        eprintln!(
            "picture with {with_generator:?}: albedo off by {worst}, height by {worst_height}"
        );
        // The bake reads a level a little coarser than the picture, and a
        // texel is 8 bits.
        assert!(worst < 0.01, "albedo off by {worst}");
        assert!(
            worst_height <= 1.0,
            "height off by {worst_height} of its tolerance"
        );
    }
}
