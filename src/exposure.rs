//! Exposure like a camera's: manual, or automatic from the frame's own
//! luminance, with a compensation in stops.
//!
//! [`orrery_systems::camera::Camera::exposure`] stays the k the tone map
//! uses each frame (`tonemap(k L)`, see `crate::render::tonemap`); auto
//! exposure writes it. The settings are [`ExposureControl`], in the
//! window's world; each world drawn (the main one, and each of compare
//! mode's viewports) keeps its own [`AutoExposure`] state.
//!
//! Exposure values are photographers' EV at ISO 100 ([`exposure_value`]):
//! what a reflected-light meter reads for the luminance that the exposure
//! shows as middle grey.

use std::ops::RangeInclusive;

use bevy_ecs::prelude::*;
use orrery_systems::camera::Camera;
use orrery_systems::frame::FrameData;

use crate::render::Histogram;

/// The tone curve's input that auto exposure puts the metered luminance
/// at: middle grey, an 18 % reflector.
pub const MIDDLE_GREY: f64 = 0.18;
/// Candela per square metre in one renderer unit of radiance (and lux in
/// one of irradiance): the Sun at 1 AU, 20 units, is 128 000 lx.
pub const CANDELA_PER_UNIT: f64 = 6_400.0;
/// A reflected-light meter's calibration constant K, cd s / m² (ISO 2720).
const METER_CALIBRATION: f64 = 12.5;
/// The film speed EV are given for.
const ISO: f64 = 100.0;

/// Time constant of the adaptation, seconds: after one the exposure has
/// gone 63 % of the way (in stops) to its target, after three 95 %, as an
/// eye adapts.
pub const ADAPTATION_TIME_S: f64 = 1.0;
/// The metered pixels that count toward the exposure, as fractions of them
/// from the darkest: the darkest fifth (a few stars, the shadowed limb) and
/// the brightest twentieth (the Sun's disc and glow) are left out.
pub const METERED_WINDOW: (f64, f64) = (0.2, 0.95);
/// Where the highlights are, as a fraction of the metered pixels from the
/// darkest: above, the Sun's disc and glow.
const HIGHLIGHTS: f64 = 0.98;
/// How far below the highlights a pixel still counts, stops: a camera's
/// useful range, which leaves the night side and the stars out.
pub const METERED_RANGE_EV: f64 = 8.0;
/// The exposures auto exposure chooses from, k: EV 23 to EV -3.
pub const AUTO_RANGE: RangeInclusive<f32> = 1e-3..=1e5;
/// The compensation the Light panel offers, stops.
pub const COMPENSATION_RANGE_EV: RangeInclusive<f32> = -4.0..=4.0;

/// How the exposure is chosen: the window's setting.
#[derive(Resource, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExposureControl {
    pub mode: ExposureMode,
    /// Stops added to auto exposure's choice: +1 shows the scene twice as
    /// bright.
    pub compensation_ev: f32,
}

impl Default for ExposureControl {
    /// Auto, without compensation: the window's default.
    fn default() -> Self {
        Self {
            mode: ExposureMode::Auto,
            compensation_ev: 0.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ExposureMode {
    /// From the frame's own luminance.
    Auto,
    /// The camera's exposure, as the user or a view file set it.
    Manual,
}

/// The EV of exposure `k`: log2 of `L S / K` for the luminance `L`
/// (cd/m², at [`CANDELA_PER_UNIT`]) that `k` shows as [`MIDDLE_GREY`],
/// film speed `S` = 100 and meter constant `K` = 12.5. A brighter scene
/// needs a higher EV; the Earth's daylit sky reads about 12, as a camera's
/// meter would, and `k` = 2 is EV 12.2.
pub fn exposure_value(k: f32) -> f64 {
    let grey_cd_per_m2 = MIDDLE_GREY / f64::from(k) * CANDELA_PER_UNIT;
    (grey_cd_per_m2 * ISO / METER_CALIBRATION).log2()
}

/// The exposure k that shows a scene of mean log2 luminance
/// `metered_log2` (renderer units) as middle grey, brightened by
/// `compensation_ev` stops, within [`AUTO_RANGE`].
pub fn target_exposure(metered_log2: f64, compensation_ev: f32) -> f32 {
    let k = MIDDLE_GREY * (f64::from(compensation_ev) - metered_log2).exp2();
    if k.is_nan() {
        return 1.0;
    }
    (k as f32).clamp(*AUTO_RANGE.start(), *AUTO_RANGE.end())
}

/// The mean log2 luminance auto exposure meters in `histogram`: over
/// [`METERED_WINDOW`] of its pixels no more than [`METERED_RANGE_EV`] below
/// its highlights, so that black space, the night side and the faint stars
/// do not count however bright the light, and a small lit planet is
/// exposed for itself. `None` when nothing is above the meter's floor.
pub fn metered_log2(histogram: &Histogram) -> Option<f64> {
    let highlights = histogram.percentile_log2(HIGHLIGHTS)?;
    let floor = (highlights - METERED_RANGE_EV).exp2() as f32;
    let first = Histogram::bin_of([floor; 3]);
    histogram.mean_log2(first, METERED_WINDOW.0, METERED_WINDOW.1)
}

/// The exposure `delta_s` seconds on from `current` toward `target`,
/// exponentially in stops with [`ADAPTATION_TIME_S`]: never past the
/// target, and never NaN. An unusable current exposure jumps to the
/// target; an unusable target keeps the current one.
pub fn adapt(current: f32, target: f32, delta_s: f64) -> f32 {
    let usable = |k: f32| k.is_finite() && k > 0.0;
    match (usable(current), usable(target)) {
        (_, false) if usable(current) => return current,
        (_, false) => return 1.0,
        (false, true) => return target,
        (true, true) => {}
    }
    let delta_s = if delta_s.is_nan() {
        0.0
    } else {
        delta_s.max(0.0)
    };
    let blend = 1.0 - (-delta_s / ADAPTATION_TIME_S).exp();
    let (from, to) = (f64::from(current).log2(), f64::from(target).log2());
    let k = (from + (to - from) * blend).exp2() as f32;
    // Rounding must not step past the target.
    if current < target {
        k.clamp(current, target)
    } else {
        k.clamp(target, current)
    }
}

/// One world's auto exposure between frames.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct AutoExposure {
    /// The last metering, [`metered_log2`]; `None` until one comes back.
    pub metered_log2: Option<f64>,
    /// The exposure chosen last frame; `None` until the first, which starts
    /// from the camera's.
    pub adapted: Option<f32>,
}

/// Sets the exposure of `world`'s camera and of the frame already
/// extracted from it, which the renderer is about to draw.
pub fn set_exposure(world: &mut World, k: f32) {
    if let Some(mut camera) = world.get_resource_mut::<Camera>() {
        camera.exposure = k;
    }
    if let Some(mut frame) = world.get_resource_mut::<FrameData>() {
        frame.camera.exposure = k;
    }
}

/// Moves `world`'s exposure `delta_s` seconds on toward what `histogram`
/// (this frame's metering, if one came back) or the last metering calls
/// for, with `compensation_ev`; `delta_s` infinite settles it at once.
/// Before any metering the exposure is left as it is.
pub fn expose(
    world: &mut World,
    histogram: Option<&Histogram>,
    compensation_ev: f32,
    delta_s: f64,
) {
    let mut auto = world
        .get_resource::<AutoExposure>()
        .copied()
        .unwrap_or_default();
    if let Some(metered) = histogram.and_then(metered_log2) {
        auto.metered_log2 = Some(metered);
    }
    let Some(metered) = auto.metered_log2 else {
        world.insert_resource(auto);
        return;
    };
    let current = auto
        .adapted
        .or_else(|| world.get_resource::<Camera>().map(|c| c.exposure))
        .unwrap_or(1.0);
    let k = adapt(current, target_exposure(metered, compensation_ev), delta_s);
    auto.adapted = Some(k);
    world.insert_resource(auto);
    set_exposure(world, k);
}

/// Leaves auto exposure in `world`: the camera keeps the exposure it has,
/// and a return to auto starts from there.
pub fn stop_auto(world: &mut World) {
    world.remove_resource::<AutoExposure>();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposure_values_follow_the_meter_equation() {
        // k = 2 shows 0.09 units, 576 cd/m², as grey: log2(576 * 8).
        assert!((exposure_value(2.0) - 4608f64.log2()).abs() < 1e-12);
        // Twice the exposure is one stop less.
        assert!((exposure_value(1.0) - exposure_value(2.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_target_puts_the_metered_luminance_at_middle_grey() {
        // A scene of mean luminance 2^-3 wants k 0.18 * 8.
        assert!((target_exposure(-3.0, 0.0) - 1.44).abs() < 1e-6);
        assert!((target_exposure(-3.0, 1.0) - 2.88).abs() < 1e-6);
        assert_eq!(target_exposure(-100.0, 0.0), *AUTO_RANGE.end());
        assert_eq!(target_exposure(100.0, 0.0), *AUTO_RANGE.start());
        assert!(target_exposure(f64::NAN, 0.0).is_finite());
    }
}
