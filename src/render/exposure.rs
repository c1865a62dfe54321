//! Auto exposure's meter, run by `shaders/exposure.wgsl`: a histogram of
//! the HDR target's log2 luminance, counted on the GPU and read back a few
//! frames late through a ring of staging buffers, so that the window never
//! waits for it. [`Histogram`] holds the counts and the CPU twin of the
//! shader's binning.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use super::{RenderError, shader};

/// Bins of the histogram. Mirrored in shaders/exposure.wgsl.
pub const BINS: usize = 256;
/// log2 of the dimmest luminance metered, renderer units: bin 0 counts
/// everything below (space and the night side), which the metering
/// ignores. Mirrored in shaders/exposure.wgsl.
pub const MIN_LOG2_LUMINANCE: f32 = -10.0;
/// log2 of the luminance where the last bin starts counting everything
/// brighter. Mirrored in shaders/exposure.wgsl.
pub const MAX_LOG2_LUMINANCE: f32 = 14.0;
/// Side of the shader's workgroup, pixels: its 256 invocations each clear
/// and add one bin.
const WORKGROUP_SIDE: u32 = 16;
/// Staging buffers per view: one being written, one in flight, one read.
const RING: usize = 3;

/// A log2-luminance histogram of a view's pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Histogram {
    /// Pixel counts: bin 0 below [`MIN_LOG2_LUMINANCE`], then
    /// [`Histogram::bin_width`] stops each.
    pub bins: [u32; BINS],
}

impl Default for Histogram {
    fn default() -> Self {
        Self { bins: [0; BINS] }
    }
}

impl Histogram {
    /// Stops of log2 luminance per bin above bin 0.
    pub fn bin_width() -> f32 {
        (MAX_LOG2_LUMINANCE - MIN_LOG2_LUMINANCE) / (BINS - 1) as f32
    }

    /// The bin that `radiance` (linear RGB, renderer units) falls in, as the
    /// shader bins it.
    pub fn bin_of(radiance: [f32; 3]) -> usize {
        let luminance = 0.2126 * radiance[0] + 0.7152 * radiance[1] + 0.0722 * radiance[2];
        let position = (luminance.log2() - MIN_LOG2_LUMINANCE) / Self::bin_width();
        if !(luminance > 0.0 && position >= 0.0) {
            return 0;
        }
        1 + position.min((BINS - 2) as f32) as usize
    }

    /// The histogram of `pixels`, linear RGB radiance, as the shader counts
    /// it.
    pub fn of_pixels(pixels: impl IntoIterator<Item = [f32; 3]>) -> Self {
        let mut histogram = Self::default();
        for pixel in pixels {
            histogram.bins[Self::bin_of(pixel)] += 1;
        }
        histogram
    }

    /// log2 luminance at the middle of `bin` (1 and above).
    pub fn bin_centre_log2(bin: usize) -> f32 {
        MIN_LOG2_LUMINANCE + (bin as f32 - 0.5) * Self::bin_width()
    }

    /// Adds `other`'s counts to these, as if the two views were one.
    pub fn add(&mut self, other: &Histogram) {
        for (sum, count) in self.bins.iter_mut().zip(&other.bins) {
            *sum = sum.saturating_add(*count);
        }
    }

    /// The centre of the bin holding the pixel a fraction `fraction` (0 to
    /// 1) up the metered ones (those above bin 0), darkest first.
    pub fn percentile_log2(&self, fraction: f64) -> Option<f64> {
        let metered: u64 = self.bins[1..].iter().map(|&c| u64::from(c)).sum();
        let wanted = fraction.clamp(0.0, 1.0) * metered as f64;
        let mut below = 0u64;
        for (bin, &count) in self.bins.iter().enumerate().skip(1) {
            below += u64::from(count);
            if count > 0 && below as f64 >= wanted {
                return Some(f64::from(Self::bin_centre_log2(bin)));
            }
        }
        None
    }

    /// The mean log2 luminance of the pixels from bin `first` (1 or more)
    /// up, between the fractions `low` and `high` (0 to 1) of them, darkest
    /// first, each bin at its centre and a bin cut by the window counted in
    /// part; `None` when there are none or the window is empty.
    pub fn mean_log2(&self, first: usize, low: f64, high: f64) -> Option<f64> {
        let first = first.clamp(1, BINS);
        let metered: u64 = self.bins[first..].iter().map(|&c| u64::from(c)).sum();
        let (start, end) = (
            low.clamp(0.0, 1.0) * metered as f64,
            high.clamp(0.0, 1.0) * metered as f64,
        );
        if metered == 0 || end <= start {
            return None;
        }
        let (mut below, mut sum) = (0.0, 0.0);
        for (bin, &count) in self.bins.iter().enumerate().skip(first) {
            let above = below + f64::from(count);
            let inside = above.min(end) - below.max(start);
            if inside > 0.0 {
                sum += inside * f64::from(Self::bin_centre_log2(bin));
            }
            below = above;
        }
        Some(sum / (end - start))
    }
}

/// The meter's pipeline, built once per device.
pub(crate) struct Meter {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl Meter {
    /// The meter, or `None` on a device without compute shaders (WebGL-like
    /// GL), where exposure stays manual.
    pub fn new(device: &wgpu::Device) -> Option<Self> {
        if device.limits().max_compute_workgroups_per_dimension == 0 {
            return None;
        }
        let stages = wgpu::ShaderStages::COMPUTE;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("exposure meter"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: stages,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: stages,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: false },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let module = shader::module(device, shader::EXPOSURE);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("exposure meter"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("exposure meter"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("compute_histogram"),
            compilation_options: Default::default(),
            cache: None,
        });
        Some(Self { layout, pipeline })
    }

    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        hdr: &wgpu::TextureView,
        readings: &Readings,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("exposure meter"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(hdr),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: readings.histogram.as_entire_binding(),
                },
            ],
        })
    }
}

/// Where a staging buffer is in its round trip. Set from wgpu's map
/// callback, which may run on any thread.
const FREE: u8 = 0;
const RECORDED: u8 = 1;
const MAPPING: u8 = 2;
const READY: u8 = 3;

struct Slot {
    buffer: wgpu::Buffer,
    state: Arc<AtomicU8>,
    /// Which metering it holds, counted per view, so that the newest wins.
    sequence: u64,
}

/// One view's histogram on the GPU and the staging ring it is read back
/// through.
pub(crate) struct Readings {
    histogram: wgpu::Buffer,
    slots: Vec<Slot>,
    recorded: u64,
}

const HISTOGRAM_BYTES: u64 = (BINS * size_of::<u32>()) as u64;

impl Readings {
    pub fn new(device: &wgpu::Device) -> Self {
        let histogram = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("exposure histogram"),
            size: HISTOGRAM_BYTES,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let slots = (0..RING)
            .map(|_| Slot {
                buffer: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("exposure staging"),
                    size: HISTOGRAM_BYTES,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                }),
                state: Arc::new(AtomicU8::new(FREE)),
                sequence: 0,
            })
            .collect();
        Self {
            histogram,
            slots,
            recorded: 0,
        }
    }

    /// Records the metering of the HDR target `bind_group` reads, `size`
    /// pixels, and its copy into a free staging buffer; nothing when every
    /// buffer is still on its way back.
    pub fn record(
        &mut self,
        meter: &Meter,
        encoder: &mut wgpu::CommandEncoder,
        bind_group: &wgpu::BindGroup,
        (width, height): (u32, u32),
    ) {
        let Some(slot) = self
            .slots
            .iter_mut()
            .find(|slot| slot.state.load(Ordering::Acquire) == FREE)
        else {
            return;
        };
        encoder.clear_buffer(&self.histogram, 0, None);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("exposure meter"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&meter.pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.dispatch_workgroups(
                width.div_ceil(WORKGROUP_SIDE),
                height.div_ceil(WORKGROUP_SIDE),
                1,
            );
        }
        encoder.copy_buffer_to_buffer(&self.histogram, 0, &slot.buffer, 0, HISTOGRAM_BYTES);
        self.recorded += 1;
        slot.sequence = self.recorded;
        slot.state.store(RECORDED, Ordering::Release);
    }

    /// Asks for the buffers recorded into to be mapped, once the commands
    /// that fill them have been submitted.
    pub fn submitted(&mut self) {
        for slot in &self.slots {
            if slot.state.load(Ordering::Acquire) != RECORDED {
                continue;
            }
            slot.state.store(MAPPING, Ordering::Release);
            let state = slot.state.clone();
            slot.buffer
                .map_async(wgpu::MapMode::Read, .., move |result| {
                    // A failed map gives the buffer back for the next frame.
                    let next = if result.is_ok() { READY } else { FREE };
                    state.store(next, Ordering::Release);
                });
        }
    }

    /// The newest histogram that has come back, if any since the last call,
    /// without waiting; the buffers read are freed.
    pub fn take(&mut self, device: &wgpu::Device) -> Result<Option<Histogram>, RenderError> {
        device
            .poll(wgpu::PollType::Poll)
            .map_err(|e| RenderError::Meter(e.to_string()))?;
        self.take_ready()
    }

    /// The newest histogram, waiting for the GPU: for offscreen pictures,
    /// which meter once and then draw.
    pub fn wait(&mut self, device: &wgpu::Device) -> Result<Option<Histogram>, RenderError> {
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Meter(e.to_string()))?;
        self.take_ready()
    }

    fn take_ready(&mut self) -> Result<Option<Histogram>, RenderError> {
        let mut newest: Option<(u64, Histogram)> = None;
        for slot in &mut self.slots {
            if slot.state.load(Ordering::Acquire) != READY {
                continue;
            }
            let read = slot
                .buffer
                .get_mapped_range(..)
                .map_err(|e| RenderError::Meter(e.to_string()))
                .map(|mapped| {
                    let mut histogram = Histogram::default();
                    for (bin, bytes) in histogram.bins.iter_mut().zip(mapped.chunks_exact(4)) {
                        *bin = u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
                    }
                    histogram
                });
            slot.buffer.unmap();
            slot.state.store(FREE, Ordering::Release);
            let histogram = read?;
            if newest
                .as_ref()
                .is_none_or(|(sequence, _)| slot.sequence > *sequence)
            {
                newest = Some((slot.sequence, histogram));
            }
        }
        Ok(newest.map(|(_, histogram)| histogram))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_cover_the_range_from_the_floor_up() {
        assert_eq!(Histogram::bin_of([0.0; 3]), 0);
        assert_eq!(Histogram::bin_of([f32::NAN; 3]), 0);
        assert_eq!(Histogram::bin_of([-1.0; 3]), 0);
        // Grey at the floor and just above one bin's width.
        let floor = MIN_LOG2_LUMINANCE.exp2();
        assert_eq!(Histogram::bin_of([floor * 0.99; 3]), 0);
        assert_eq!(Histogram::bin_of([floor * 1.01; 3]), 1);
        let second = (MIN_LOG2_LUMINANCE + 1.5 * Histogram::bin_width()).exp2();
        assert_eq!(Histogram::bin_of([second; 3]), 2);
        assert_eq!(Histogram::bin_of([f32::INFINITY; 3]), BINS - 1);
        assert_eq!(Histogram::bin_of([1e30; 3]), BINS - 1);
        // Luminance 1 (log2 0) sits 10 stops above the floor.
        let one = (10.0 / Histogram::bin_width()) as usize + 1;
        assert_eq!(Histogram::bin_of([1.0; 3]), one);
    }

    #[test]
    fn the_mean_is_of_the_window_alone() {
        // 10 pixels at 2^-2 and 10 at 2^2, and black that is not metered.
        let quarter = Histogram::bin_of([0.25; 3]);
        let four = Histogram::bin_of([4.0; 3]);
        let mut h = Histogram::default();
        h.bins[0] = 1000;
        h.bins[quarter] = 10;
        h.bins[four] = 10;
        let (low, high) = (
            f64::from(Histogram::bin_centre_log2(quarter)),
            f64::from(Histogram::bin_centre_log2(four)),
        );
        let whole = h.mean_log2(1, 0.0, 1.0).unwrap();
        assert!((whole - (low + high) / 2.0).abs() < 1e-9, "{whole}");
        // The brighter half alone, and a window cutting a bin: 5 of the
        // dark pixels and all 10 bright ones.
        assert!((h.mean_log2(1, 0.5, 1.0).unwrap() - high).abs() < 1e-9);
        let cut = h.mean_log2(1, 0.25, 1.0).unwrap();
        assert!(
            (cut - (5.0 * low + 10.0 * high) / 15.0).abs() < 1e-9,
            "{cut}"
        );
        assert_eq!(h.mean_log2(1, 0.6, 0.6), None);
        // From the bright bin up, the dark ones are not counted.
        assert!((h.mean_log2(four, 0.0, 1.0).unwrap() - high).abs() < 1e-9);
        assert_eq!(h.percentile_log2(0.4), Some(low));
        assert_eq!(h.percentile_log2(0.9), Some(high));
        h.bins[quarter] = 0;
        h.bins[four] = 0;
        assert_eq!(h.mean_log2(1, 0.0, 1.0), None);
    }
}
