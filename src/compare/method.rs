//! Compare mode's method comparison: the table method's picture of the
//! first viewport beside the brute-force reference's of the same orders
//! of scattering, with an error heatmap between them. These are offscreen
//! pictures, shown in the compare window and drawn by the window on its
//! own device ([`MethodViews`]); the viewports themselves are drawn into
//! the window by [`crate::compare::split`].

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

use orrery_systems::body::srgb_to_linear;
use orrery_systems::compare::{Comparison, ReferenceJob, SameView};
use orrery_systems::tables::Orders;

use crate::offscreen::{self, FORMAT, HeadlessError, Image};
use crate::render::{Pipelines, RenderError, View};

/// The table method, the reference and their difference for one viewport:
/// the pictures as images, with no hold on a device.
pub struct MethodComparison {
    pub job: ReferenceJob,
    /// The conditions the reference was started under; it says nothing
    /// about any other view.
    pub same_view: SameView,
    /// The orders of scattering the first viewport drew, and the reference
    /// computes, when it started.
    pub orders: Orders,
    /// Tells this comparison's views from those of one before it.
    id: u64,
    /// Progress of the reference when the pictures were last drawn.
    drawn_at: Option<f64>,
    pub table_image: Option<Image>,
    pub reference_image: Option<Image>,
    pub heatmap: Option<Heatmap>,
}

/// Why a method comparison could not start or draw.
#[derive(Debug)]
pub enum MethodError {
    /// The comparison has no viewport.
    NoViewport,
    /// The first viewport's body has no atmosphere, so no reference.
    Airless { body: String },
    /// A picture could not be drawn or read back.
    Picture(HeadlessError),
}

impl fmt::Display for MethodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoViewport => write!(f, "no viewport to compare"),
            Self::Airless { .. } => write!(f, "the viewport's body has no atmosphere to compare"),
            Self::Picture(error) => error.fmt(f),
        }
    }
}

impl std::error::Error for MethodError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Picture(error) => error.source(),
            Self::NoViewport | Self::Airless { .. } => None,
        }
    }
}

impl From<HeadlessError> for MethodError {
    fn from(error: HeadlessError) -> Self {
        Self::Picture(error)
    }
}

impl From<RenderError> for MethodError {
    fn from(error: RenderError) -> Self {
        Self::Picture(error.into())
    }
}

static NEXT_ID: AtomicU64 = AtomicU64::new(0);

impl MethodComparison {
    /// Starts the reference for the first viewport of `comparison`.
    pub fn start(comparison: &Comparison) -> Result<Self, MethodError> {
        let viewport = comparison
            .viewports
            .first()
            .ok_or(MethodError::NoViewport)?;
        let job = ReferenceJob::start(&viewport.sim).ok_or_else(|| MethodError::Airless {
            body: viewport.choice.body.clone(),
        })?;
        Ok(Self {
            job,
            same_view: comparison.same_view,
            orders: viewport.choice.orders,
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            drawn_at: None,
            table_image: None,
            reference_image: None,
            heatmap: None,
        })
    }

    /// Whether the reference still stands for the first viewport of
    /// `comparison`: the same view, the same orders.
    pub fn is_for(&self, comparison: &Comparison) -> bool {
        self.same_view == comparison.same_view
            && comparison
                .viewports
                .first()
                .is_some_and(|v| v.choice.orders == self.orders)
    }

    /// Redraws the pictures with `views` on `pipelines`' device when the
    /// reference has moved on since the last time, and says whether it
    /// did; cheap otherwise. `comparison` must be the one it started from.
    pub fn draw(
        &mut self,
        pipelines: &Pipelines,
        views: &mut MethodViews,
        comparison: &Comparison,
        size: (u32, u32),
    ) -> Result<bool, MethodError> {
        let progress = self.job.progress();
        if self.drawn_at == Some(progress) {
            return Ok(false);
        }
        let viewport = comparison
            .viewports
            .first()
            .ok_or(MethodError::NoViewport)?;
        let frame = viewport.sim.frame();
        let (table_view, reference_view) = views.of(pipelines, self.id)?;
        let table = offscreen::render_frame(pipelines, table_view, frame, size)?;
        let reference =
            offscreen::render_frame(pipelines, reference_view, &self.job.frame(frame), size)?;
        self.heatmap = Some(Heatmap::between(&table, &reference));
        self.table_image = Some(table);
        self.reference_image = Some(reference);
        self.drawn_at = Some(progress);
        Ok(true)
    }
}

/// The GPU side of the method comparison: a view for each picture, so that
/// neither uploads the other's colours, on the pipelines of the device
/// that draws them. They serve one [`MethodComparison`] at a time, since
/// they cache its world's buffers by entity.
#[derive(Default)]
pub struct MethodViews {
    /// The comparison they were made for, and the table's and the
    /// reference's views.
    views: Option<(u64, View, View)>,
}

impl MethodViews {
    /// The views for the comparison `id`, made afresh for a new one.
    fn of(
        &mut self,
        pipelines: &Pipelines,
        id: u64,
    ) -> Result<(&mut View, &mut View), RenderError> {
        let views = match self.views.take() {
            Some(views) if views.0 == id => views,
            _ => (
                id,
                View::new(pipelines, FORMAT)?,
                View::new(pipelines, FORMAT)?,
            ),
        };
        let (_, table, reference) = self.views.insert(views);
        Ok((table, reference))
    }
}

/// Width of the method comparison's pictures, pixels; their height
/// follows the first viewport's aspect.
const METHOD_PICTURE_WIDTH_PX: u32 = 400;

/// The method comparison's pictures' size: [`METHOD_PICTURE_WIDTH_PX`]
/// wide, at the first viewport's aspect.
pub fn picture_size(comparison: &Comparison) -> (u32, u32) {
    let viewport = comparison
        .viewports
        .first()
        .map_or_else(orrery_systems::camera::Viewport::default, |v| {
            *v.sim.world.resource::<orrery_systems::camera::Viewport>()
        });
    let height = u64::from(METHOD_PICTURE_WIDTH_PX) * u64::from(viewport.height_px)
        / u64::from(viewport.width_px.max(1));
    (METHOD_PICTURE_WIDTH_PX, (height as u32).max(1))
}

/// Where and how much the table method's picture differs from the
/// reference's, pixel by pixel.
pub struct Heatmap {
    /// Black for no error, through blue (1 %) and green (10 %) to red (100 %
    /// or more), on a log scale.
    pub image: Image,
    /// Mean over lit pixels of the relative error of the displayed
    /// (tone-mapped, linear) value.
    pub mean_error: f64,
    /// 99th percentile of the same.
    pub p99_error: f64,
}

/// Displayed values under this (linear, of 1) are too dark for their
/// relative error to mean anything; 8-bit quantisation alone is a few
/// per cent there.
const DARK: f64 = 0.02;

impl Heatmap {
    pub fn between(table: &Image, reference: &Image) -> Self {
        let linear = |c: u8| srgb_to_linear(c as f64 / 255.0);
        let mut errors = Vec::new();
        let rgba = table
            .rgba
            .chunks(4)
            .zip(reference.rgba.chunks(4))
            .flat_map(|(a, b)| {
                let error = (0..3)
                    .filter_map(|i| {
                        let (a, b) = (linear(a[i]), linear(b[i]));
                        (b.max(a) > DARK).then(|| (a - b).abs() / b.max(DARK))
                    })
                    .fold(None, |worst: Option<f64>, e| {
                        Some(worst.map_or(e, |w| w.max(e)))
                    });
                if let Some(e) = error {
                    errors.push(e);
                }
                heat_colour(error.unwrap_or(0.0))
            })
            .collect();
        errors.sort_by(f64::total_cmp);
        let mean_error = if errors.is_empty() {
            0.0
        } else {
            errors.iter().sum::<f64>() / errors.len() as f64
        };
        let p99_error = errors
            .get(errors.len().saturating_sub(1) * 99 / 100)
            .copied()
            .unwrap_or(0.0);
        Self {
            image: Image {
                width: table.width,
                height: table.height,
                rgba,
            },
            mean_error,
            p99_error,
        }
    }
}

/// The heatmap's colour for a relative error: log10 from 0.1 % to 100 %
/// mapped through black, blue, green, yellow and red.
fn heat_colour(error: f64) -> [u8; 4] {
    let t = ((error.max(1e-3).log10() + 3.0) / 3.0).clamp(0.0, 1.0);
    const STOPS: [[f64; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.1, 0.2, 1.0],
        [0.1, 0.9, 0.2],
        [1.0, 0.9, 0.1],
        [1.0, 0.1, 0.1],
    ];
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let c = |k: usize| ((STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f) * 255.0).round() as u8;
    [c(0), c(1), c(2), 255]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(width: u32, height: u32, value: u8) -> Image {
        Image {
            width,
            height,
            rgba: [value, value, value, 255].repeat((width * height) as usize),
        }
    }

    #[test]
    fn identical_pictures_have_no_error() {
        let heatmap = Heatmap::between(&flat(4, 3, 180), &flat(4, 3, 180));
        assert_eq!(heatmap.mean_error, 0.0);
        assert!(heatmap.image.rgba.chunks(4).all(|p| p == [0, 0, 0, 255]));
    }

    #[test]
    fn errors_are_relative_and_coloured_by_size() {
        // 200 against 100 in sRGB is about 3.6 times brighter in linear.
        let heatmap = Heatmap::between(&flat(2, 2, 200), &flat(2, 2, 100));
        let expected = (0.578 - 0.127) / 0.127;
        assert!(
            (heatmap.mean_error - expected).abs() < 0.05,
            "{}",
            heatmap.mean_error
        );
        assert_eq!(heatmap.image.pixel(0, 0), Some(heat_colour(expected)));
        assert_eq!(heat_colour(10.0), [255, 26, 26, 255]);
        assert_eq!(heat_colour(0.0), [0, 0, 0, 255]);
        // Dark pixels do not count.
        let dark = Heatmap::between(&flat(2, 2, 2), &flat(2, 2, 1));
        assert_eq!(dark.mean_error, 0.0);
    }
}
