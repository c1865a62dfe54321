//! The GPU bake of the procedural ground against its CPU reference
//! (`orrery_systems::surface`), texel by texel on every face, for every
//! generator: the WGSL twin must paint the same world. Runs on any
//! adapter, software ones included.

use std::sync::mpsc;

use glam::{DVec3, Vec3};
use orrery::gpu::{self, Gpu};
use orrery::render::surface::{BAKE_FORMAT, Bake, Baker, Picture};
use orrery_systems::albedo_map::AlbedoMap;
use orrery_systems::frame::SurfaceUniform;
use orrery_systems::surface::{SurfaceGenerator, SurfaceSpec, cube_direction};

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

/// Every face of level 0 of `texture`, as RGBA per texel, face by face and
/// row by row.
fn read_faces(gpu: &Gpu, texture: &wgpu::Texture) -> Vec<[f32; 4]> {
    let row_bytes = TEXELS * 8;
    assert_eq!(row_bytes % wgpu::COPY_BYTES_PER_ROW_ALIGNMENT, 0);
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("bake readback"),
        size: u64::from(row_bytes * TEXELS * 6),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row_bytes),
                rows_per_image: Some(TEXELS),
            },
        },
        wgpu::Extent3d {
            width: TEXELS,
            height: TEXELS,
            depth_or_array_layers: 6,
        },
    );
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
    let halves: &[u16] = bytemuck::cast_slice(&mapped);
    halves
        .chunks_exact(4)
        .map(|t| [0, 1, 2, 3].map(|i| from_f16(t[i])))
        .collect()
}

/// Bakes `uniform` with `picture` at one level of `TEXELS` and reads back
/// the albedo and relief textures.
fn bake(
    gpu: &Gpu,
    baker: &Baker,
    uniform: &SurfaceUniform,
    picture: &Picture,
) -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
    let bake = Bake::new(&gpu.device, TEXELS, 1);
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    bake.record(&gpu.device, baker, &mut encoder, uniform, &picture.view);
    gpu.queue.submit([encoder.finish()]);
    (read_faces(gpu, &bake.albedo), read_faces(gpu, &bake.relief))
}

/// The centre of texel `i` of a face, in [-1, 1].
fn centre(i: u32) -> f32 {
    (i as f32 + 0.5) / TEXELS as f32 * 2.0 - 1.0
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
fn the_bake_matches_the_cpu_reference_on_every_face() {
    assert_eq!(BAKE_FORMAT, wgpu::TextureFormat::Rgba16Float);
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.describe());
    let baker = Baker::new(&gpu.device);
    let no_picture = Picture::new(&gpu.device, &gpu.queue, None);
    let footprint_m = 2.0 * RADIUS_M / TEXELS as f32;
    for generator in generators() {
        let uniform =
            SurfaceUniform::new(Some(&generator), false, RADIUS_M, DVec3::Y * 1e7, TEXELS);
        let (albedo, relief) = bake(&gpu, &baker, &uniform, &no_picture);
        let (mut worst_albedo, mut worst_height) = (0f32, 0f32);
        // Sums of baked . reference, |baked|^2 and |reference|^2.
        let mut slopes = [0f64; 3];
        for face in 0..6 {
            for row in 0..TEXELS {
                for column in 0..TEXELS {
                    let d = cube_direction(face, centre(column), centre(row));
                    let index = ((face * TEXELS + row) * TEXELS + column) as usize;
                    let [r, g, b, _] = albedo[index];
                    let expected = generator.albedo_at(d, RADIUS_M, footprint_m);
                    worst_albedo =
                        worst_albedo.max((Vec3::new(r, g, b) - expected).abs().max_element());
                    let height = generator.height_at(d, RADIUS_M, footprint_m);
                    // A half float keeps 11 bits.
                    let error = (albedo[index][3] - height).abs() / (height.abs() / 1024.0 + 2.0);
                    worst_height = worst_height.max(error);
                    // The baked slope (differences across the GPU's 2 x 2
                    // texel quads) follows the reference's central
                    // differences a texel apart.
                    let east = Vec3::Y.cross(d).try_normalize().unwrap_or(Vec3::X);
                    let north = d.cross(east);
                    let step = 1.0 / TEXELS as f32;
                    let slope = |t: Vec3| {
                        (generator.height_at(d + t * step, RADIUS_M, footprint_m)
                            - generator.height_at(d - t * step, RADIUS_M, footprint_m))
                            / (2.0 * step * RADIUS_M)
                    };
                    let reference = east * slope(east) + north * slope(north);
                    let baked = Vec3::new(relief[index][0], relief[index][1], relief[index][2]);
                    slopes[0] += f64::from(baked.dot(reference));
                    slopes[1] += f64::from(baked.length_squared());
                    slopes[2] += f64::from(reference.length_squared());
                }
            }
        }
        let spec = generator.spec;
        let correlation = slopes[0] / (slopes[1] * slopes[2]).sqrt();
        eprintln!(
            "{spec:?}: albedo off by {worst_albedo}, height by {worst_height} of its \
             tolerance, slopes correlate by {correlation}"
        );
        assert!(
            worst_albedo < 4e-3,
            "{spec:?}: albedo off by {worst_albedo}"
        );
        assert!(
            worst_height <= 1.0,
            "{spec:?}: height off by {worst_height}"
        );
        assert!(
            correlation > 0.9,
            "{spec:?}: the baked slopes correlate with the reference's by {correlation}"
        );
    }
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
        let (albedo, _) = bake(&gpu, &baker, &uniform, &picture);
        let mut worst = 0f32;
        let mut worst_height = 0f32;
        for face in 0..6 {
            for row in 0..TEXELS {
                for column in 0..TEXELS {
                    let d = cube_direction(face, centre(column), centre(row));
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
