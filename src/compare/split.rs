//! Compare mode in the window: the 3D view split into one viewport per
//! compared atmosphere, each drawn live every frame into its own rectangle
//! of the window, with a label over it naming the body and its
//! atmosphere's key parameters.
//!
//! Each viewport has a [`View`] of its own, because the viewports are
//! separate worlds whose entity ids coincide and a view caches GPU
//! buffers by entity; they all share the window's pipelines.

use orrery_systems::atmosphere::{Atmosphere, PARAMETERS, Parameter, Unit};
use orrery_systems::camera::{Camera, Viewport};
use orrery_systems::compare::{CompareViewport, Comparison};

use super::ViewportExposure;
use crate::exposure::{self, exposure_value};
use crate::offscreen::{self, HeadlessError};
use crate::render::{Histogram, Pipelines, PixelRect, RenderError, View};
use crate::ui::orders;

/// Width of the lines between viewports, pixels.
pub const SEPARATOR_PX: u32 = 2;

/// The separators' colour: a dark grey, apart from any sky or ground.
const SEPARATOR: wgpu::Color = wgpu::Color {
    r: 0.02,
    g: 0.02,
    b: 0.02,
    a: 1.0,
};

/// The rectangles of `count` viewports in an area of `(width, height)`
/// pixels, in viewport order, [`SEPARATOR_PX`] apart. Two or three sit
/// side by side along the area's longer side; four make a 2 × 2 grid, the
/// first two on top. Sizes differ by at most a pixel; an area too small to
/// hold them gives empty rectangles.
pub fn split(count: usize, (width, height): (u32, u32)) -> Vec<PixelRect> {
    let count_u32 = u32::try_from(count).unwrap_or(u32::MAX);
    let (columns, rows) = match count_u32 {
        0..=3 if width >= height => (count_u32, 1),
        0..=3 => (1, count_u32),
        _ => {
            // The smallest square grid that holds them, less its empty rows.
            let root = count_u32.isqrt();
            let columns = if root * root == count_u32 {
                root
            } else {
                root + 1
            };
            (columns, count_u32.div_ceil(columns))
        }
    };
    let columns_x = spans(columns, width);
    let rows_y = spans(rows, height);
    (0..count_u32)
        .map(|i| {
            let (x, width) = columns_x[(i % columns) as usize];
            let (y, height) = rows_y[(i / columns) as usize];
            PixelRect {
                x,
                y,
                width,
                height,
            }
        })
        .collect()
}

/// Start and length of `parts` spans of `length` pixels with
/// [`SEPARATOR_PX`] between each two.
fn spans(parts: u32, length: u32) -> Vec<(u32, u32)> {
    let usable = length.saturating_sub(parts.saturating_sub(1) * SEPARATOR_PX);
    let edge = |i: u32| (u64::from(i) * u64::from(usable) / u64::from(parts.max(1))) as u32;
    (0..parts)
        .map(|i| (i * SEPARATOR_PX + edge(i), edge(i + 1) - edge(i)))
        .collect()
}

/// The size each viewport of `comparison` has in a window of `size`
/// pixels, for the viewports' culling.
pub fn viewport_sizes(comparison: &Comparison, size: (u32, u32)) -> Vec<Viewport> {
    split(comparison.viewports.len(), size)
        .into_iter()
        .map(|rect| Viewport {
            // The simulation divides by these.
            width_px: rect.width.max(1),
            height_px: rect.height.max(1),
        })
        .collect()
}

/// The views of compare mode's viewports, one per viewport, made when
/// first needed.
pub struct SplitViews {
    output_format: wgpu::TextureFormat,
    views: Vec<View>,
}

impl SplitViews {
    /// Draws into textures of `output_format`, as [`View::new`] does.
    pub fn new(output_format: wgpu::TextureFormat) -> Self {
        Self {
            output_format,
            views: Vec::new(),
        }
    }

    /// Records every viewport of `comparison` into its rectangle of
    /// `target`, a texture of `size` pixels, and the separators between
    /// them.
    pub fn encode(
        &mut self,
        pipelines: &Pipelines,
        encoder: &mut wgpu::CommandEncoder,
        comparison: &Comparison,
        target: &wgpu::TextureView,
        size: (u32, u32),
    ) -> Result<(), RenderError> {
        let rects = split(comparison.viewports.len(), size);
        while self.views.len() < rects.len() {
            self.views.push(View::new(pipelines, self.output_format)?);
        }
        // Views of viewports gone hold buffers of worlds gone.
        self.views.truncate(rects.len());
        // The viewports cover all but the separators, so clearing the whole
        // target paints those.
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("separators"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(SEPARATOR),
                    store: wgpu::StoreOp::Store,
                },
            })],
            ..Default::default()
        });
        for ((viewport, rect), view) in comparison.viewports.iter().zip(rects).zip(&mut self.views)
        {
            view.encode(pipelines, encoder, viewport.sim.frame(), target, rect)?;
        }
        Ok(())
    }

    /// Sets whether each viewport's frames are metered, as
    /// [`View::set_metered`].
    pub fn set_metered(&mut self, metered: bool) {
        for view in &mut self.views {
            view.set_metered(metered);
        }
    }

    /// As [`View::submitted`], for every viewport.
    pub fn submitted(&mut self) {
        for view in &mut self.views {
            view.submitted();
        }
    }

    /// Each viewport's newest histogram, as [`View::take_histogram`].
    pub fn take_histograms(
        &mut self,
        pipelines: &Pipelines,
    ) -> Result<Vec<Option<Histogram>>, RenderError> {
        self.views
            .iter_mut()
            .map(|view| view.take_histogram(pipelines))
            .collect()
    }

    /// Settles every viewport's auto exposure on `pipelines`' device with
    /// no window, as the window's would settle after a while: the
    /// viewports are drawn at `size` pixels, metered, and given the
    /// exposure that calls for.
    pub fn expose_now(
        &mut self,
        pipelines: &Pipelines,
        comparison: &mut Comparison,
        size: (u32, u32),
        how: ViewportExposure,
        compensation_ev: f32,
    ) -> Result<(), HeadlessError> {
        offscreen::capture(pipelines, size, |encoder, target| {
            self.encode(pipelines, encoder, comparison, target, size)?;
            Ok(())
        })?;
        let histograms = self
            .views
            .iter_mut()
            .map(|view| view.meter_now(pipelines))
            .collect::<Result<Vec<_>, _>>()?;
        expose_viewports(comparison, &histograms, how, compensation_ev, f64::INFINITY);
        Ok(())
    }
}

/// Moves each viewport's auto exposure `delta_s` on, as
/// [`exposure::expose`], from `histograms` (one per viewport, this frame's
/// if any came back): each for itself, or all at the exposure metered
/// over their histograms together.
pub fn expose_viewports(
    comparison: &mut Comparison,
    histograms: &[Option<Histogram>],
    how: ViewportExposure,
    compensation_ev: f32,
    delta_s: f64,
) {
    let Some((first, rest)) = comparison.viewports.split_first_mut() else {
        return;
    };
    match how {
        ViewportExposure::Own => {
            let viewports = std::iter::once(first).chain(rest);
            for (i, viewport) in viewports.enumerate() {
                let histogram = histograms.get(i).and_then(Option::as_ref);
                exposure::expose(&mut viewport.sim.world, histogram, compensation_ev, delta_s);
            }
        }
        ViewportExposure::Shared => {
            // The first viewport's state adapts for all, so that they stay
            // at one exposure from the first frame.
            let combined = histograms.iter().flatten().fold(None, |sum, h| {
                let mut sum: Histogram = sum.unwrap_or_default();
                sum.add(h);
                Some(sum)
            });
            exposure::expose(
                &mut first.sim.world,
                combined.as_ref(),
                compensation_ev,
                delta_s,
            );
            let k = first.sim.world.resource::<Camera>().exposure;
            for viewport in rest {
                exposure::stop_auto(&mut viewport.sim.world);
                exposure::set_exposure(&mut viewport.sim.world, k);
            }
        }
    }
}

/// A viewport's label: the body's name, the bodies it leaves out, the
/// orders of scattering it draws, then a line per group of its atmosphere's
/// parameters (the coefficients at the ground per red, green and blue
/// channel, scale heights and the Mie asymmetry), then its light and its
/// exposure value.
pub fn label(viewport: &CompareViewport) -> Vec<String> {
    let name = &viewport.choice.body;
    let ev = format!(
        "EV {:.1}",
        exposure_value(viewport.sim.world.resource::<Camera>().exposure)
    );
    let light = match viewport.light_fraction() {
        Some(fraction) => format!(
            "light {} % of the Sun's at 1 AU · {ev}",
            significant(fraction * 100.0),
        ),
        None => ev,
    };
    let left_out = &viewport.choice.left_out;
    let without = (!left_out.is_empty()).then(|| format!("without {}", left_out.join(", ")));
    let Some(a) = viewport.atmosphere() else {
        return [Some(format!("{name}: no atmosphere")), without, Some(light)]
            .into_iter()
            .flatten()
            .collect();
    };
    let title = if viewport.choice.variant.is_some() {
        format!("{name} (variant)")
    } else {
        name.clone()
    };
    let mut lines = vec![title];
    lines.extend(without);
    lines.push(orders::describe(viewport.choice.orders).to_owned());
    lines.extend(parameter_lines(&a));
    lines.push(light);
    lines
}

/// One line per group of the table that has parameters with a symbol: the
/// group's name, then each symbol and its value.
fn parameter_lines(atmosphere: &Atmosphere) -> Vec<String> {
    PARAMETERS
        .chunk_by(|p, q| p.group == q.group)
        .filter_map(|group| {
            let items: Vec<String> = group
                .iter()
                .filter_map(|p| Some(format!("{} {}", p.symbol?, shown(p, atmosphere))))
                .collect();
            (!items.is_empty()).then(|| format!("{} {}", group[0].group.name(), items.join(" · ")))
        })
        .collect()
}

/// Every channel of `parameter` in the units a glance wants: coefficients
/// per megametre to three figures, lengths in kilometres.
fn shown(parameter: &Parameter, atmosphere: &Atmosphere) -> String {
    let values = (0..parameter.channels.count()).map(|c| parameter.given(atmosphere, c));
    let (numbers, unit): (Vec<String>, &str) = match parameter.unit {
        Unit::PerMetre => (
            values.map(|b| significant(f64::from(b) * 1e6)).collect(),
            " /Mm",
        ),
        Unit::Metres => (values.map(|m| format!("{:.1}", m / 1e3)).collect(), " km"),
        Unit::Dimensionless => (values.map(|v| format!("{v:.2}")).collect(), ""),
    };
    format!("{}{unit}", numbers.join(", "))
}

/// `value` to three significant figures, without an exponent.
fn significant(value: f64) -> String {
    let decimals = if value == 0.0 || !value.is_finite() {
        0
    } else {
        (2 - value.abs().log10().floor() as i32).max(0) as usize
    };
    format!("{value:.decimals$}")
}

/// Where a label sits from its viewport's top-left corner, points: below
/// the toolbar, which spans the top of the window's middle.
const LABEL_OFFSET: egui::Vec2 = egui::vec2(6.0, 44.0);

/// Draws each viewport's label in its top-left corner, beneath the panels,
/// for a window of egui's screen size.
pub fn show_labels(ctx: &egui::Context, comparison: &Comparison) {
    let screen = ctx.content_rect();
    let pixels_per_point = ctx.pixels_per_point();
    let size_px = (
        (screen.width() * pixels_per_point).round() as u32,
        (screen.height() * pixels_per_point).round() as u32,
    );
    let rects = split(comparison.viewports.len(), size_px);
    for (i, (viewport, rect)) in comparison.viewports.iter().zip(rects).enumerate() {
        let corner =
            screen.min + egui::vec2(rect.x as f32, rect.y as f32) / pixels_per_point + LABEL_OFFSET;
        egui::Area::new(egui::Id::unique(("viewport label", i)))
            .order(egui::Order::Background)
            .fixed_pos(corner)
            .interactable(false)
            .show(ctx, |ui| {
                egui::Frame::new()
                    .fill(egui::Color32::from_black_alpha(140))
                    .corner_radius(3.0)
                    .inner_margin(egui::Margin::symmetric(5, 3))
                    .show(ui, |ui| {
                        let mut lines = label(viewport).into_iter();
                        if let Some(title) = lines.next() {
                            ui.label(
                                egui::RichText::new(title)
                                    .strong()
                                    .color(egui::Color32::WHITE),
                            );
                        }
                        for line in lines {
                            ui.label(
                                egui::RichText::new(line)
                                    .small()
                                    .color(egui::Color32::from_gray(220)),
                            );
                        }
                    });
            });
    }
}
