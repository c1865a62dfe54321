//! Compare mode: several atmospheres under identical conditions, and the
//! table method next to the brute-force reference.
//!
//! Each viewport is its own [`Simulation`] of the scene, with its own body
//! (or an edited variant of one) and a camera placed by the same rule: the
//! same altitude, the same view direction relative to the local horizon and
//! the light, and the same elevation of the light. What differs on screen is
//! then the atmosphere alone. A view file can place them instead: the same
//! place on each body at the same moment, such as an eclipse beside the
//! same moment without the Moon.

use std::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use bevy_ecs::prelude::*;
use glam::{DVec3, Vec2, Vec3};

use crate::atmosphere::{
    Atmosphere, AtmosphereError, MultipleScatteringTable, Scattering, scatter_all_orders_reference,
    scatter_reference,
};
use crate::body::{Light, Orientation, SUN_AT_1_AU_UNITS, Spin, WorldPosition};
use crate::camera::{Camera, CameraRig, DRAG_RAD_PER_PX, Viewport, ZOOM_PER_STEP};
use crate::clock::Clock;
use crate::colours::{VertexColours, visible_vertex_indices};
use crate::frame::FrameData;
use crate::light::LightSelection;
use crate::mesh::{Shell, Shells};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::simulation::{Simulation, UnknownBody};
use crate::system::SolarSystem;
use crate::tables::{Orders, ScatterSettings};
use crate::view::{CameraSpec, LightSpec, ViewError, ViewSpec, selected_light_direction};

/// The most viewports compare mode splits the window into.
pub const MAX_VIEWPORTS: usize = 4;

/// The conditions every viewport shares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SameView {
    /// Height above each body's surface, metres.
    pub altitude_m: f64,
    /// Latitude on each body, degrees.
    pub latitude_deg: f64,
    /// View direction from the light's azimuth toward east, degrees.
    pub heading_deg: f64,
    /// View direction above the local horizontal, degrees.
    pub pitch_deg: f64,
    /// Elevation of the light above the local horizon, degrees.
    pub sun_elevation_deg: f64,
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    /// Exposure k (the tone map shows PBR Neutral of `k L`) for a light as bright as
    /// the Sun at 1 AU; see `exposure_per_light`.
    pub exposure: f32,
    /// Whether each viewport divides `exposure` by the irradiance its light
    /// gives its body (relative to the Sun's at 1 AU), as a photographer
    /// exposes for the light there, so that the distance from the light
    /// does not tell the viewports apart: only their atmospheres do.
    /// Without it, Titan's sky, under a ninetieth of the Earth's sunlight,
    /// is black beside the Earth's.
    pub exposure_per_light: bool,
}

impl Default for SameView {
    /// Sunset from two metres up, facing the light.
    fn default() -> Self {
        Self {
            altitude_m: 2.0,
            latitude_deg: 10.0,
            heading_deg: 0.0,
            pitch_deg: 8.0,
            sun_elevation_deg: 3.0,
            fov_deg: 70.0,
            exposure: 2.0,
            exposure_per_light: true,
        }
    }
}

/// What one viewport shows.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewportChoice {
    /// The body, by name.
    pub body: String,
    /// An edited atmosphere to use instead of the body's own.
    pub variant: Option<Atmosphere>,
    /// The orders of scattering the viewport draws.
    pub orders: Orders,
    /// Bodies, by name, that the viewport's world is built without: there
    /// they are not drawn, cast no shadow and scatter no light. Orbits
    /// depend on their parents alone, so every other body is where it is
    /// in the full scene at the same moment.
    pub left_out: Vec<String>,
}

impl ViewportChoice {
    /// `body` with its own atmosphere and every order.
    pub fn of(body: &str) -> Self {
        Self {
            body: body.to_owned(),
            variant: None,
            orders: Orders::default(),
            left_out: Vec::new(),
        }
    }

    /// The same choice with `bodies` left out of its world.
    pub fn without(mut self, bodies: &[&str]) -> Self {
        self.left_out = bodies.iter().map(|&b| b.to_owned()).collect();
        self
    }
}

/// Why a viewport cannot leave a body out.
#[derive(Clone, Debug, PartialEq)]
pub enum LeftOutProblem {
    /// The scene has no body of that name; it has these.
    Unknown { known: Vec<String> },
    /// It is the body the viewport stands on.
    OwnBody,
    /// A body the viewport keeps orbits it.
    Orbited { by: String },
}

/// Why compare mode cannot show what was asked.
#[derive(Clone, Debug, PartialEq)]
pub enum CompareError {
    /// Not 1 to [`MAX_VIEWPORTS`] viewports: how many were asked for.
    ViewportCount(usize),
    /// A viewport names a body the scene lacks.
    UnknownBody(UnknownBody),
    /// A viewport names a star, which has no ground to stand on.
    Star(String),
    /// A variant atmosphere for `body` fails validation.
    InvalidVariant {
        body: String,
        error: AtmosphereError,
    },
    /// A variant was given for an airless body.
    NoAtmosphere(String),
    /// The shared view cannot be applied to `body`'s viewport (a light that
    /// never reaches the elevation at that latitude).
    View { body: String, error: ViewError },
    /// `body`'s viewport cannot leave out the body named `left_out`.
    LeftOut {
        body: String,
        left_out: String,
        problem: LeftOutProblem,
    },
    /// A view to place the viewports by has its camera at a fixed world
    /// position, which is on no viewport's body.
    AbsoluteCamera,
}

impl fmt::Display for CompareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CompareError::ViewportCount(count) => write!(
                f,
                "compare mode shows 1 to {MAX_VIEWPORTS} viewports, not {count}"
            ),
            CompareError::UnknownBody(error) => write!(f, "{error}"),
            CompareError::Star(body) => write!(
                f,
                "{body} is a star; compare mode stands on planets and moons"
            ),
            CompareError::InvalidVariant { body, error } => write!(f, "{body}: {error}"),
            CompareError::NoAtmosphere(body) => write!(f, "{body} has no atmosphere to vary"),
            CompareError::View { body, error } => write!(f, "{body}: {error}"),
            CompareError::LeftOut {
                body,
                left_out,
                problem,
            } => {
                write!(f, "{body} without {left_out}: ")?;
                match problem {
                    LeftOutProblem::Unknown { known } => write!(
                        f,
                        "the scene has no body named \"{left_out}\"; it has {}",
                        known.join(", ")
                    ),
                    LeftOutProblem::OwnBody => {
                        write!(f, "a viewport cannot leave out the body it stands on")
                    }
                    LeftOutProblem::Orbited { by } => {
                        write!(f, "{by} orbits {left_out}, so leave {by} out too")
                    }
                }
            }
            CompareError::AbsoluteCamera => write!(
                f,
                "compare mode places each camera on its viewport's body, and the view's camera \
                 is at a fixed world position (`Absolute`); use a `Body` camera"
            ),
        }
    }
}

impl std::error::Error for CompareError {}

impl From<UnknownBody> for CompareError {
    fn from(error: UnknownBody) -> Self {
        CompareError::UnknownBody(error)
    }
}

/// One viewport: its choice and its simulation.
pub struct CompareViewport {
    pub choice: ViewportChoice,
    pub sim: Simulation,
    /// The body's own atmosphere, as the scene gives it, for a variant to
    /// return to; `None` for an airless body.
    own_atmosphere: Option<Atmosphere>,
    /// The body's spin as the scene gives it, which placing under the
    /// light turns and a view's time of day needs again; `None` for a body
    /// that does not spin.
    own_spin: Option<Spin>,
}

impl CompareViewport {
    /// Shows `variant` instead of the body's own atmosphere, or the body's
    /// own again for `None`. Only a real change touches the body's
    /// `Atmosphere`, so that change detection rebuilds this viewport's
    /// table alone. Refuses an invalid variant, or one for an airless body,
    /// and keeps what was shown.
    pub fn set_variant(&mut self, variant: Option<Atmosphere>) -> Result<(), CompareError> {
        let name = &self.choice.body;
        let shown = match variant {
            Some(variant) => {
                variant
                    .validate()
                    .map_err(|error| CompareError::InvalidVariant {
                        body: name.clone(),
                        error,
                    })?;
                if self.own_atmosphere.is_none() {
                    return Err(CompareError::NoAtmosphere(name.clone()));
                }
                Some(variant)
            }
            None => self.own_atmosphere,
        };
        let body = self.sim.body_named(name)?;
        if let Some(shown) = shown
            && let Some(mut atmosphere) = self.sim.world.get_mut::<Atmosphere>(body)
            && *atmosphere != shown
        {
            *atmosphere = shown;
        }
        self.choice.variant = variant;
        Ok(())
    }

    /// Draws `orders` of scattering. Only a real change touches the
    /// viewport's `ScatterSettings`, so that the colours are recomputed
    /// (the tables do not depend on it) on its next update alone.
    pub fn set_orders(&mut self, orders: Orders) {
        let mut settings = self.sim.world.resource_mut::<ScatterSettings>();
        if settings.orders != orders {
            settings.orders = orders;
        }
        self.choice.orders = orders;
    }

    /// The body's own atmosphere, as the scene gives it; `None` for an
    /// airless body.
    pub fn own_atmosphere(&self) -> Option<Atmosphere> {
        self.own_atmosphere
    }

    /// The atmosphere this viewport shows (its variant, if it has one), as
    /// its world holds it; `None` for an airless body.
    pub fn atmosphere(&self) -> Option<Atmosphere> {
        let world = &self.sim.world;
        let body = world.resource::<Camera>().focus?;
        world.get::<Atmosphere>(body).copied()
    }

    /// The irradiance the viewport's light gives its body, as a fraction
    /// of the Sun's at 1 AU (by the brightest channel); `None` without a
    /// star for a light.
    pub fn light_fraction(&self) -> Option<f64> {
        let world = &self.sim.world;
        let body = world.resource::<Camera>().focus?;
        let LightSelection::Star(star) = *world.get_resource::<LightSelection>()? else {
            return None;
        };
        let offset_m = world.get::<WorldPosition>(star)?.0 - world.get::<WorldPosition>(body)?.0;
        let distance_m = offset_m.length() / world.resource::<SolarSystem>().distance_scale;
        let irradiance = world.get::<Light>(star)?.irradiance_at(distance_m);
        let fraction = f64::from(irradiance.max_element()) / SUN_AT_1_AU_UNITS;
        (fraction > 0.0).then_some(fraction)
    }

    /// The exposure this viewport's camera gets under `same`.
    pub fn exposure(&self, same: &SameView) -> f32 {
        match self.light_fraction() {
            Some(fraction) if same.exposure_per_light => {
                (f64::from(same.exposure) / fraction) as f32
            }
            _ => same.exposure,
        }
    }
}

/// The shared altitudes offered, metres: from standing on the ground to
/// well beyond every scene atmosphere's top.
pub const ALTITUDE_RANGE_M: std::ops::RangeInclusive<f64> = 2.0..=1.0e7;

/// Steepest pitch a drag turns the shared view to, degrees: the same limit
/// as dragging the camera on the ground, short of the zenith and nadir.
const MAX_DRAG_PITCH_DEG: f64 = 88.8;

/// Compare mode's viewports.
#[derive(Resource)]
pub struct Comparison {
    pub same_view: SameView,
    pub viewports: Vec<CompareViewport>,
    /// The view the viewports were placed by, if the shared view's latitude
    /// and light elevation have not placed them since.
    placed_by: Option<ViewSpec>,
}

impl Comparison {
    /// Builds up to [`MAX_VIEWPORTS`] viewports of `scene` under `same_view`.
    /// Refuses unknown bodies, invalid variants and conditions a body cannot
    /// meet (a light that never reaches the elevation at that latitude).
    pub fn new(
        scene: &Scene,
        choices: &[ViewportChoice],
        same_view: SameView,
        subdivisions: u32,
    ) -> Result<Self, CompareError> {
        let mut comparison = Self::unplaced(scene, choices, same_view, subdivisions)?;
        comparison.place(0.0)?;
        Ok(comparison)
    }

    /// Builds up to [`MAX_VIEWPORTS`] viewports of `scene` placed by `view`
    /// (see [`Comparison::place_view`]). Refuses what [`Comparison::new`]
    /// refuses and a view a viewport cannot meet.
    pub fn with_view(
        scene: &Scene,
        choices: &[ViewportChoice],
        view: &ViewSpec,
        subdivisions: u32,
    ) -> Result<Self, CompareError> {
        let mut comparison = Self::unplaced(scene, choices, SameView::default(), subdivisions)?;
        comparison.place_view(view)?;
        Ok(comparison)
    }

    /// The viewports as their scenes leave them, before any placing.
    fn unplaced(
        scene: &Scene,
        choices: &[ViewportChoice],
        same_view: SameView,
        subdivisions: u32,
    ) -> Result<Self, CompareError> {
        if choices.is_empty() || choices.len() > MAX_VIEWPORTS {
            return Err(CompareError::ViewportCount(choices.len()));
        }
        let viewports = choices
            .iter()
            .map(|choice| {
                let spec = scene.bodies.iter().find(|b| b.name == choice.body);
                if spec.is_some_and(|b| b.star.is_some()) {
                    return Err(CompareError::Star(choice.body.clone()));
                }
                let mut sim = Simulation::new(&scene_without(scene, choice)?, subdivisions);
                let body = sim.body_named(&choice.body)?;
                let mut viewport = CompareViewport {
                    own_atmosphere: sim.world.get::<Atmosphere>(body).copied(),
                    own_spin: sim.world.get::<Spin>(body).copied(),
                    choice: ViewportChoice {
                        left_out: choice.left_out.clone(),
                        ..ViewportChoice::of(&choice.body)
                    },
                    sim,
                };
                viewport.set_variant(choice.variant)?;
                viewport.set_orders(choice.orders);
                Ok(viewport)
            })
            .collect::<Result<Vec<_>, CompareError>>()?;
        Ok(Self {
            same_view,
            viewports,
            placed_by: None,
        })
    }

    /// Puts every viewport's camera and clock where the shared view says, at
    /// simulated time `time_s`.
    pub fn place(&mut self, time_s: f64) -> Result<(), CompareError> {
        let same = self.same_view;
        self.placed_by = None;
        for viewport in &mut self.viewports {
            let view = ViewSpec {
                focus: viewport.choice.body.clone(),
                camera: CameraSpec::Body {
                    altitude_m: same.altitude_m,
                    latitude_deg: same.latitude_deg,
                    longitude_deg: 0.0,
                    heading_deg: same.heading_deg,
                    pitch_deg: same.pitch_deg,
                    on_ground: true,
                    sun_elevation_deg: Some(same.sun_elevation_deg),
                    solar_hour: None,
                },
                fov_deg: same.fov_deg,
                light: LightSpec::FirstStar,
                time_s,
                exposure: same.exposure,
            };
            view.apply(&mut viewport.sim)
                .map_err(|error| CompareError::View {
                    body: viewport.choice.body.clone(),
                    error,
                })?;
            // The light's distance is known once the view has solved the
            // orbits; one more frame carries the exposure into the frame
            // data.
            let exposure = viewport.exposure(&same);
            if exposure != same.exposure {
                viewport.sim.world.resource_mut::<Camera>().exposure = exposure;
                viewport.sim.update(0.0);
            }
        }
        Ok(())
    }

    /// Puts every viewport's clock, light and camera where `view` says, each
    /// on its own body (the view's focus names none of them), and makes the
    /// shared view the view's, so that drags, the wheel and the controls go
    /// on from there. Every viewport gets the view's exposure, so that
    /// their brightness compares honestly. Refuses a view with an absolute
    /// camera, and one a viewport cannot meet; then the viewports are as
    /// the refusal left them, to be placed again.
    pub fn place_view(&mut self, view: &ViewSpec) -> Result<(), CompareError> {
        let CameraSpec::Body {
            altitude_m,
            latitude_deg,
            pitch_deg,
            ..
        } = view.camera
        else {
            return Err(CompareError::AbsoluteCamera);
        };
        for viewport in &mut self.viewports {
            let body = viewport.sim.body_named(&viewport.choice.body)?;
            // The view's time of day is the scene's spin at its time, not
            // one turned for an earlier placement.
            if let Some(spin) = viewport.own_spin {
                viewport.sim.world.entity_mut(body).insert(spin);
            }
            let own = ViewSpec {
                focus: viewport.choice.body.clone(),
                ..view.clone()
            };
            own.apply(&mut viewport.sim)
                .map_err(|error| CompareError::View {
                    body: viewport.choice.body.clone(),
                    error,
                })?;
        }
        let (heading_deg, sun_elevation_deg) = self
            .viewports
            .first()
            .and_then(|v| bearing_from_light(&v.sim))
            .unwrap_or((0.0, 0.0));
        self.same_view = SameView {
            altitude_m,
            latitude_deg,
            heading_deg,
            pitch_deg,
            sun_elevation_deg,
            fov_deg: view.fov_deg,
            exposure: view.exposure,
            exposure_per_light: false,
        };
        self.placed_by = Some(view.clone());
        Ok(())
    }

    /// The view the viewports were placed by, unless the shared view's
    /// latitude or light elevation has placed them since.
    pub fn placed_by(&self) -> Option<&ViewSpec> {
        self.placed_by.as_ref()
    }

    /// Sets the conditions every viewport shares, live. A new latitude or
    /// light elevation places every viewport again; anything else only
    /// moves the cameras, which is cheap enough for every frame of a drag.
    /// When the viewports cannot be placed (a light that never reaches the
    /// elevation), the previous conditions stay and the error says why.
    pub fn set_same_view(&mut self, same: SameView) -> Result<(), CompareError> {
        let old = self.same_view;
        if same.latitude_deg == old.latitude_deg && same.sun_elevation_deg == old.sun_elevation_deg
        {
            self.move_cameras(same);
            return Ok(());
        }
        let time_s = self
            .viewports
            .first()
            .map_or(0.0, |v| v.sim.world.resource::<Clock>().time_s);
        let old_view = self.placed_by.take();
        self.same_view = same;
        let placed = self.place(time_s);
        if placed.is_err() {
            // The old placement was met before, so it is met again; after a
            // view, the drags since then carry over as move_cameras does.
            match &old_view {
                Some(view) => {
                    self.place_view(view)?;
                    self.move_cameras(old);
                }
                None => {
                    self.same_view = old;
                    self.place(time_s)?;
                }
            }
        }
        placed
    }

    /// Turns the shared view direction by a mouse drag of `drag_px` (x
    /// right, y down), at the rate a drag turns the camera on the ground,
    /// in every viewport alike.
    pub fn turn(&mut self, drag_px: Vec2) {
        if drag_px == Vec2::ZERO {
            return;
        }
        let drag_deg = (drag_px.as_dvec2() * DRAG_RAD_PER_PX).map(f64::to_degrees);
        let mut same = self.same_view;
        same.heading_deg = wrap_deg(same.heading_deg + drag_deg.x);
        same.pitch_deg =
            (same.pitch_deg + drag_deg.y).clamp(-MAX_DRAG_PITCH_DEG, MAX_DRAG_PITCH_DEG);
        self.move_cameras(same);
    }

    /// Moves every camera up or down by `steps` wheel steps (positive is
    /// down), in proportion to the altitude as the wheel zooms the camera,
    /// within [`ALTITUDE_RANGE_M`].
    pub fn zoom(&mut self, steps: f32) {
        if steps == 0.0 || !steps.is_finite() {
            return;
        }
        let mut same = self.same_view;
        let factor = (1.0 - ZOOM_PER_STEP).powf(f64::from(steps));
        same.altitude_m =
            (same.altitude_m * factor).clamp(*ALTITUDE_RANGE_M.start(), *ALTITUDE_RANGE_M.end());
        self.move_cameras(same);
    }

    /// Applies `same`'s direction, altitude, field of view and exposure to
    /// every camera; its latitude and light elevation are taken to be the
    /// ones the viewports were placed for.
    fn move_cameras(&mut self, same: SameView) {
        let turn_rad = (same.heading_deg - self.same_view.heading_deg).to_radians();
        self.same_view = same;
        for viewport in &mut self.viewports {
            let world = &mut viewport.sim.world;
            if let CameraRig::Body(view) = &mut *world.resource_mut::<CameraRig>() {
                // The rig's heading is from north, the shared one from the
                // light's azimuth, so only the change carries over.
                view.heading_rad += turn_rad;
                view.pitch_rad = same.pitch_deg.clamp(-90.0, 90.0).to_radians();
                view.altitude_m = same.altitude_m;
            }
            let exposure = viewport.exposure(&same);
            let mut camera = viewport.sim.world.resource_mut::<Camera>();
            camera.fov_y_rad = same.fov_deg.clamp(1.0, 170.0).to_radians();
            camera.exposure = exposure;
        }
    }

    /// Runs a frame of every viewport after `real_delta_s` real seconds;
    /// viewport `i` is `sizes[i]` big (its culling depends on it), and
    /// those past the end of `sizes` keep their size.
    pub fn update(&mut self, real_delta_s: f64, sizes: &[Viewport]) {
        for (i, viewport) in self.viewports.iter_mut().enumerate() {
            if let Some(&size) = sizes.get(i) {
                viewport.sim.world.insert_resource(size);
            }
            viewport.sim.update(real_delta_s);
        }
    }
}

/// `angle_deg` in (-180, 180], the range of the compare panel's heading
/// slider.
fn wrap_deg(angle_deg: f64) -> f64 {
    180.0 - (180.0 - angle_deg).rem_euclid(360.0)
}

/// The camera's heading from the light's azimuth and the light's elevation
/// above the horizon, degrees, for a camera on its body; `None` for any
/// other camera.
fn bearing_from_light(sim: &Simulation) -> Option<(f64, f64)> {
    let world = &sim.world;
    let CameraRig::Body(view) = *world.resource::<CameraRig>() else {
        return None;
    };
    let centre = world.get::<WorldPosition>(view.body)?.0;
    let pole = world.get::<Orientation>(view.body)?.0 * DVec3::Y;
    let up = (world.resource::<Camera>().position - centre).normalize_or(DVec3::Y);
    // The rig's heading is from the north of a frame that shares the
    // body's pole, whichever frame it is.
    let north = (pole - up * pole.dot(up)).normalize_or(DVec3::Z);
    let east = north.cross(up);
    let to_light = selected_light_direction(world, view.body).ok()?;
    let light_azimuth_rad = to_light.dot(east).atan2(to_light.dot(north));
    Some((
        wrap_deg((view.heading_rad - light_azimuth_rad).to_degrees()),
        to_light.dot(up).clamp(-1.0, 1.0).asin().to_degrees(),
    ))
}

/// `scene` without the bodies `choice` leaves out. Refuses names the scene
/// lacks, the viewport's own body, and a body that one kept orbits, since
/// that one would have nowhere to be.
fn scene_without(scene: &Scene, choice: &ViewportChoice) -> Result<Scene, CompareError> {
    let refuse = |left_out: &str, problem| CompareError::LeftOut {
        body: choice.body.clone(),
        left_out: left_out.to_owned(),
        problem,
    };
    let leaves_out = |name: &str| choice.left_out.iter().any(|n| n == name);
    for name in &choice.left_out {
        if !scene.bodies.iter().any(|b| &b.name == name) {
            let known = scene.bodies.iter().map(|b| b.name.clone()).collect();
            return Err(refuse(name, LeftOutProblem::Unknown { known }));
        }
        if *name == choice.body {
            return Err(refuse(name, LeftOutProblem::OwnBody));
        }
        let orbiting = scene
            .bodies
            .iter()
            .find(|b| b.parent.as_ref() == Some(name) && !leaves_out(&b.name));
        if let Some(child) = orbiting {
            let by = child.name.clone();
            return Err(refuse(name, LeftOutProblem::Orbited { by }));
        }
    }
    let mut kept = scene.clone();
    kept.bodies.retain(|b| !leaves_out(&b.name));
    Ok(kept)
}

/// The brute-force reference for one viewport's focus body, computed on a
/// background thread, vertex by vertex, so that frames never wait for it.
/// Until it finishes, vertices not yet done keep their table colours. It
/// computes the orders the viewport draws: every order, from the body's
/// multiple-scattering table, with the vertex colours' higher orders on;
/// single scattering otherwise. The ground's light (sunlight and skylight)
/// stays the table path's: the reference is of the scattering along the
/// view rays.
pub struct ReferenceJob {
    body: Entity,
    /// Vertices done, of `total`.
    done: Arc<AtomicUsize>,
    total: usize,
    /// The same as a fraction, with the time left; cancelling it stops
    /// the thread.
    progress: Progress,
    /// The ground and sky colours, updated in batches.
    colours: Arc<Mutex<[Arc<Vec<Scattering>>; 2]>>,
}

/// Vertices the reference thread computes between publishing its results,
/// and so the most it computes after being cancelled.
pub const REFERENCE_BATCH: usize = 64;

impl ReferenceJob {
    /// Starts the reference for the focus body of `sim`, for its camera and
    /// first light as they are now. `None` if the camera has no focus with
    /// an atmosphere and colours.
    pub fn start(sim: &Simulation) -> Option<Self> {
        let world = &sim.world;
        let camera = *world.resource::<Camera>();
        let viewport = *world.resource::<Viewport>();
        let body = camera.focus?;
        let atmosphere = *world.get::<Atmosphere>(body)?;
        let centre = world.get::<WorldPosition>(body)?.0;
        let orientation = world.get::<Orientation>(body)?.0;
        let shells = *world.get::<Shells>(body)?;
        // As the vertex colours choose: the higher orders where every order
        // is on and the body has their table. Small enough to copy into the
        // thread.
        let every_order = world.resource::<ScatterSettings>().orders == Orders::All;
        let ms = world
            .get::<MultipleScatteringTable>(body)
            .filter(|_| every_order)
            .cloned();
        let camera_local = (orientation.inverse() * (camera.position - centre)).as_vec3();
        let mut work = Vec::new();
        let mut start_colours = Vec::new();
        for entity in [Some(shells.ground), shells.sky] {
            let shell = entity.and_then(|e| world.get::<Shell>(e));
            let colours = entity.and_then(|e| world.get::<VertexColours>(e));
            match (shell, colours.and_then(|c| c.lights.first())) {
                (Some(shell), Some(light)) => {
                    let visible = visible_vertex_indices(
                        shell,
                        &atmosphere,
                        &camera,
                        &viewport,
                        centre,
                        orientation,
                    );
                    let positions: Vec<(u32, Vec3)> = visible
                        .iter()
                        .map(|&i| (i, shell.mesh.positions[i as usize]))
                        .collect();
                    work.push((positions, light.to_light));
                    start_colours.push(light.scattering.clone());
                }
                _ => {
                    work.push((Vec::new(), Vec3::Y));
                    start_colours.push(Arc::default());
                }
            }
        }
        let total = work.iter().map(|(w, _)| w.len()).sum();
        let colours = Arc::new(Mutex::new([
            start_colours[0].clone(),
            start_colours[1].clone(),
        ]));
        let (done, progress) = (Arc::new(AtomicUsize::new(0)), Progress::new());
        if total == 0 {
            progress.finish();
        }
        let job = Self {
            body,
            done: done.clone(),
            total,
            progress: progress.clone(),
            colours: colours.clone(),
        };
        std::thread::spawn(move || {
            for (shell, (positions, to_light)) in work.into_iter().enumerate() {
                for batch in positions.chunks(REFERENCE_BATCH) {
                    if progress.is_cancelled() {
                        return;
                    }
                    let results: Vec<(u32, Scattering)> = batch
                        .iter()
                        .map(|&(i, p)| {
                            let scattering = match &ms {
                                Some(ms) => scatter_all_orders_reference(
                                    &atmosphere,
                                    ms,
                                    camera_local,
                                    p,
                                    to_light,
                                ),
                                None => scatter_reference(&atmosphere, camera_local, p, to_light),
                            };
                            (i, scattering)
                        })
                        .collect();
                    let mut shared = colours.lock().unwrap_or_else(|e| e.into_inner());
                    let target = Arc::make_mut(&mut shared[shell]);
                    for (i, s) in results {
                        target[i as usize] = s;
                    }
                    let done = done.fetch_add(batch.len(), Ordering::Relaxed) + batch.len();
                    progress.advance_to(done as f64 / total as f64);
                }
            }
        });
        Some(job)
    }

    /// Fraction done, in [0, 1].
    pub fn progress(&self) -> f64 {
        self.progress.fraction()
    }

    /// The job's progress, with its time left; cancelling it stops the job
    /// where it is.
    pub fn progress_handle(&self) -> &Progress {
        &self.progress
    }

    /// Vertices the reference computes in all.
    pub fn total(&self) -> usize {
        self.total
    }

    pub fn finished(&self) -> bool {
        self.done.load(Ordering::Relaxed) >= self.total
    }

    /// `frame` with the reference colours, as far as they go, in place of
    /// the table's for the job's body and first light.
    pub fn frame(&self, frame: &FrameData) -> FrameData {
        let mut frame = frame.clone();
        let shared = self
            .colours
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        let revision = self.done.load(Ordering::Relaxed) as u64;
        for body in frame.bodies.iter_mut().filter(|b| b.body == self.body) {
            if let Some(light) = body.lights.first_mut() {
                light.ground = shared[0].clone();
                light.sky = shared[1].clone();
                // Distinct from the table's revisions, which count up from 1
                // in the low bits.
                light.revision = (1 << 63) | revision;
            }
        }
        frame
    }
}

impl Drop for ReferenceJob {
    fn drop(&mut self) {
        self.progress.cancel();
    }
}
