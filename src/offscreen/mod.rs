//! Offscreen rendering to RGBA8 bytes and PNG files, with no window: the
//! frames themselves here, and whole views of a scene in [`screenshot`].

pub mod screenshot;

use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

use orrery_systems::frame::FrameData;

use crate::exposure;
use crate::gpu::Gpu;
use crate::render::{Pipelines, PixelRect, RenderError, View, texture_2d};

/// The offscreen target's format: 8-bit sRGB, as a PNG stores it.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const BYTES_PER_PIXEL: u32 = 4;

/// An sRGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// `width * height` pixels of R, G, B, A.
    pub rgba: Vec<u8>,
}

impl Image {
    /// Sets every pixel's alpha to opaque: a window is opaque, whatever
    /// alpha the UI left in its surface.
    pub fn make_opaque(&mut self) {
        for pixel in self.rgba.chunks_exact_mut(4) {
            pixel[3] = u8::MAX;
        }
    }

    /// The pixel at column `x`, row `y` (0 at the top); `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let start = ((y * self.width + x) * BYTES_PER_PIXEL) as usize;
        let bytes = self.rgba.get(start..start + BYTES_PER_PIXEL as usize)?;
        bytes.try_into().ok()
    }

    /// Writes the image to `path` as a PNG, whole or not at all: it goes
    /// to a file beside `path` first and is renamed into place, so that a
    /// reader never sees half a picture.
    pub fn write_png(&self, path: &Path) -> Result<(), HeadlessError> {
        let png_error =
            |e: &dyn fmt::Display| HeadlessError::Png(format!("{}: {e}", path.display()));
        let mut partial = path.as_os_str().to_owned();
        partial.push(format!(".{}.partial", std::process::id()));
        let partial = PathBuf::from(partial);
        let written = self
            .encode_png(&partial)
            .and_then(|()| std::fs::rename(&partial, path).map_err(|e| png_error(&e)));
        if written.is_err() {
            // Nothing useful is left in a partial file; failing to remove
            // one that was never made is no news.
            let _ = std::fs::remove_file(&partial);
        }
        written
    }

    fn encode_png(&self, path: &Path) -> Result<(), HeadlessError> {
        let png_error =
            |e: &dyn fmt::Display| HeadlessError::Png(format!("{}: {e}", path.display()));
        let file = File::create(path).map_err(|e| png_error(&e))?;
        let mut encoder = png::Encoder::new(BufWriter::new(file), self.width, self.height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut writer = encoder.write_header().map_err(|e| png_error(&e))?;
        writer
            .write_image_data(&self.rgba)
            .map_err(|e| png_error(&e))?;
        writer.finish().map_err(|e| png_error(&e))
    }
}

/// Why an offscreen frame failed.
#[derive(Debug)]
pub enum HeadlessError {
    /// A side is zero or larger than the adapter's `limit`, pixels.
    Size {
        width: u32,
        height: u32,
        limit: u32,
    },
    Render(RenderError),
    /// The pixels could not be read back.
    Readback(String),
    /// The PNG could not be written.
    Png(String),
}

impl fmt::Display for HeadlessError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Size {
                width,
                height,
                limit,
            } => write!(
                f,
                "cannot render at that size: {width}x{height}: each side must be from 1 to {limit} pixels"
            ),
            Self::Render(error) => error.fmt(f),
            Self::Readback(message) => write!(f, "cannot read the frame back: {message}"),
            Self::Png(message) => write!(f, "cannot write the PNG {message}"),
        }
    }
}

impl std::error::Error for HeadlessError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Render(error) => error.source(),
            Self::Size { .. } | Self::Readback(_) | Self::Png(_) => None,
        }
    }
}

impl From<RenderError> for HeadlessError {
    fn from(error: RenderError) -> Self {
        Self::Render(error)
    }
}

/// A device with pipelines and a view for [`FORMAT`], kept so that
/// several frames share the pipelines and buffers.
pub struct Headless {
    gpu: Gpu,
    pipelines: Pipelines,
    view: View,
}

impl Headless {
    pub fn new(gpu: Gpu) -> Result<Self, RenderError> {
        let pipelines = Pipelines::new(&gpu.device, &gpu.queue, &[FORMAT])?;
        let view = View::new(&pipelines, FORMAT)?;
        Ok(Self {
            gpu,
            pipelines,
            view,
        })
    }

    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The device's pipelines, for more views of [`FORMAT`].
    pub fn pipelines(&self) -> &Pipelines {
        &self.pipelines
    }

    /// Draws `frame` at `width` x `height` pixels and reads it back.
    pub fn render(
        &mut self,
        frame: &FrameData,
        width: u32,
        height: u32,
    ) -> Result<Image, HeadlessError> {
        render_frame(&self.pipelines, &mut self.view, frame, (width, height))
    }

    /// Draws `frame` with auto exposure settled, as the window's would be
    /// after a while on it: the frame is drawn, metered and drawn again at
    /// the exposure the metering calls for, brightened by
    /// `compensation_ev` stops. Returns the picture and that exposure k;
    /// with nothing above the meter's floor, the frame's own exposure.
    pub fn render_auto(
        &mut self,
        frame: &FrameData,
        (width, height): (u32, u32),
        compensation_ev: f32,
    ) -> Result<(Image, f32), HeadlessError> {
        let size = (width, height);
        render_frame(&self.pipelines, &mut self.view, frame, size)?;
        let histogram = self.view.meter_now(&self.pipelines)?;
        let mut settled = frame.clone();
        if let Some(metered) = histogram.as_ref().and_then(exposure::metered_log2) {
            settled.camera.exposure = exposure::target_exposure(metered, compensation_ev);
        }
        let image = render_frame(&self.pipelines, &mut self.view, &settled, size)?;
        Ok((image, settled.camera.exposure))
    }
}

/// Draws `frame` with `view`, made for [`FORMAT`] with `pipelines`, at
/// `size` pixels and reads it back.
pub fn render_frame(
    pipelines: &Pipelines,
    view: &mut View,
    frame: &FrameData,
    size: (u32, u32),
) -> Result<Image, HeadlessError> {
    capture(pipelines, size, |encoder, target| {
        view.encode(pipelines, encoder, frame, target, PixelRect::whole(size))?;
        Ok(())
    })
}

/// Runs `draw` on a new `(width, height)` texture of [`FORMAT`] on
/// `pipelines`' device, then reads the texture back; what `draw` records
/// is submitted with the copy.
pub fn capture(
    pipelines: &Pipelines,
    (width, height): (u32, u32),
    draw: impl FnOnce(&mut wgpu::CommandEncoder, &wgpu::TextureView) -> Result<(), HeadlessError>,
) -> Result<Image, HeadlessError> {
    let device = pipelines.device();
    let limit = device.limits().max_texture_dimension_2d;
    if width == 0 || height == 0 || width > limit || height > limit {
        return Err(HeadlessError::Size {
            width,
            height,
            limit,
        });
    }
    let texture = texture_2d(
        device,
        "headless",
        (width, height),
        FORMAT,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    );
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("headless"),
    });
    let target = texture.create_view(&Default::default());
    draw(&mut encoder, &target)?;
    let readback = Readback::record(device, &mut encoder, &texture)?;
    pipelines.queue().submit([encoder.finish()]);
    readback.finish(device)
}

/// A copy of a texture's pixels on its way to the CPU.
pub struct Readback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    /// Bytes per row in `buffer`, a multiple of 256 as copies require.
    padded_row_bytes: u32,
    /// Whether the texture stores blue first, to be swapped into RGBA.
    bgra: bool,
}

impl Readback {
    /// Records the copy of the whole of `texture` (made with `COPY_SRC`,
    /// of an 8-bit RGBA or BGRA format, sRGB or not) into `encoder`, after
    /// whatever it already holds.
    pub fn record(
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) -> Result<Self, HeadlessError> {
        use wgpu::TextureFormat::{Bgra8Unorm, Bgra8UnormSrgb, Rgba8Unorm, Rgba8UnormSrgb};
        let bgra = match texture.format() {
            Rgba8Unorm | Rgba8UnormSrgb => false,
            Bgra8Unorm | Bgra8UnormSrgb => true,
            other => {
                return Err(HeadlessError::Readback(format!(
                    "pixels of format {other:?} cannot be saved as 8-bit RGBA"
                )));
            }
        };
        let (width, height) = (texture.width(), texture.height());
        // Rows of a texture-to-buffer copy start at multiples of 256 bytes.
        let padded_row_bytes = (width * BYTES_PER_PIXEL)
            .div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded_row_bytes) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row_bytes),
                    rows_per_image: Some(height),
                },
            },
            texture.size(),
        );
        Ok(Self {
            buffer,
            width,
            height,
            padded_row_bytes,
            bgra,
        })
    }

    /// Waits for the copy, once the encoder that recorded it has been
    /// submitted, and returns the pixels as RGBA.
    pub fn finish(self, device: &wgpu::Device) -> Result<Image, HeadlessError> {
        let (sender, receiver) = mpsc::channel();
        self.buffer
            .map_async(wgpu::MapMode::Read, .., move |result| {
                // The receiver waits below, so a failed send cannot happen.
                let _ = sender.send(result);
            });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| HeadlessError::Readback(e.to_string()))?;
        receiver
            .recv()
            .map_err(|e| HeadlessError::Readback(e.to_string()))?
            .map_err(|e| HeadlessError::Readback(e.to_string()))?;
        let mapped = self
            .buffer
            .get_mapped_range(..)
            .map_err(|e| HeadlessError::Readback(e.to_string()))?;
        let row_bytes = (self.width * BYTES_PER_PIXEL) as usize;
        let mut rgba: Vec<u8> = mapped
            .chunks_exact(self.padded_row_bytes as usize)
            .flat_map(|row| &row[..row_bytes])
            .copied()
            .collect();
        if self.bgra {
            for pixel in rgba.chunks_exact_mut(BYTES_PER_PIXEL as usize) {
                pixel.swap(0, 2);
            }
        }
        Ok(Image {
            width: self.width,
            height: self.height,
            rgba,
        })
    }
}
