//! A user's picture of a body's ground: an equirectangular PNG (longitude
//! -180 to 180 degrees left to right, the north pole at the top), read as
//! sRGB, that paints the albedo in place of a generator's palette. The
//! generator, if the body has one, still shapes the relief.

use std::path::Path;
use std::sync::Arc;

use bevy_ecs::component::Component;
use glam::Vec3;

/// The decoded picture, 8-bit sRGB with alpha ignored, rows from the north.
#[derive(Component, Clone, PartialEq)]
pub struct AlbedoMap {
    pub width: u32,
    pub height: u32,
    /// `width * height` RGBA texels; shared, since the renderer keeps a
    /// copy of the frame's and tells a new picture from the same one by
    /// pointer.
    pub rgba: Arc<Vec<u8>>,
}

// Its size, not its million texels.
impl std::fmt::Debug for AlbedoMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "AlbedoMap({}x{})", self.width, self.height)
    }
}

/// The longest side a picture may have, texels: what every GPU can hold.
pub const MAX_ALBEDO_MAP_TEXELS: u32 = 8192;

impl AlbedoMap {
    /// Reads and decodes the PNG at `path`; the error says why not, in
    /// words.
    pub fn load(path: &Path) -> Result<AlbedoMap, String> {
        let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
        AlbedoMap::decode(&bytes)
    }

    /// Decodes a PNG of any colour type and depth to 8-bit RGBA.
    pub fn decode(bytes: &[u8]) -> Result<AlbedoMap, String> {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
        let (width, height) = {
            let info = reader.info();
            (info.width, info.height)
        };
        if width.max(height) > MAX_ALBEDO_MAP_TEXELS {
            return Err(format!(
                "it is {width}x{height}; at most {MAX_ALBEDO_MAP_TEXELS} a side is allowed"
            ));
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| "it is too large".to_string())?;
        let mut buffer = vec![0; size];
        let frame = reader.next_frame(&mut buffer).map_err(|e| e.to_string())?;
        let channels = match frame.color_type {
            png::ColorType::Grayscale => 1,
            png::ColorType::GrayscaleAlpha => 2,
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            png::ColorType::Indexed => return Err("its palette was not expanded".into()),
        };
        let rgba = buffer[..frame.buffer_size()]
            .chunks_exact(channels)
            .flat_map(|texel| match channels {
                1 | 2 => [texel[0], texel[0], texel[0], 255],
                _ => [texel[0], texel[1], texel[2], 255],
            })
            .collect();
        Ok(AlbedoMap {
            width,
            height,
            rgba: Arc::new(rgba),
        })
    }

    /// Linear albedo in `direction` (body frame, any length; zero reads as
    /// +y), bilinear between the texels as the GPU filters, across the date
    /// line too: the CPU reference for the bake.
    pub fn albedo_at(&self, direction: Vec3) -> Vec3 {
        let (u, v) = equirectangular(direction);
        let x = u * self.width as f32 - 0.5;
        let y = (v * self.height as f32 - 0.5).clamp(0.0, (self.height - 1) as f32);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |column: i64, row: i64| {
            let column = column.rem_euclid(i64::from(self.width)) as usize;
            let row = row.clamp(0, i64::from(self.height) - 1) as usize;
            let at = (row * self.width as usize + column) * 4;
            Vec3::new(
                srgb_to_linear(self.rgba[at]),
                srgb_to_linear(self.rgba[at + 1]),
                srgb_to_linear(self.rgba[at + 2]),
            )
        };
        let (c, r) = (x0 as i64, y0 as i64);
        let top = texel(c, r).lerp(texel(c + 1, r), fx);
        let bottom = texel(c, r + 1).lerp(texel(c + 1, r + 1), fx);
        top.lerp(bottom, fy)
    }
}

/// Texture coordinates in [0, 1]^2 of `direction` on an equirectangular
/// picture, as `equirectangular` in shaders/surface_bake.wgsl: longitude 0
/// at +z and east toward +x (as `camera::local_axes`), -180 degrees at the
/// left edge, the north pole (+y) at the top.
pub fn equirectangular(direction: Vec3) -> (f32, f32) {
    let d = direction.normalize_or_zero();
    let d = if d == Vec3::ZERO || !d.is_finite() {
        Vec3::Y
    } else {
        d
    };
    let longitude = d.x.atan2(d.z);
    let latitude = d.y.clamp(-1.0, 1.0).asin();
    (
        longitude / std::f32::consts::TAU + 0.5,
        0.5 - latitude / std::f32::consts::PI,
    )
}

/// The sRGB transfer function undone: an 8-bit value to linear [0, 1].
pub fn srgb_to_linear(value: u8) -> f32 {
    let c = f32::from(value) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
