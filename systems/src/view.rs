//! View files: a camera place, light and time that a screenshot or a
//! comparison can reproduce exactly.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt;
use std::path::Path;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use bevy_ecs::system::RunSystemOnce;
use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::body::{Orientation, Radius, Spin, WorldPosition};
use crate::camera::{
    BodyView, Camera, CameraRig, MIN_ALTITUDE_M, fly_to, local_axes, look_rotation, plan_flight,
};
use crate::clock::Clock;
use crate::eclipse::Ephemeris;
use crate::light::{CustomLight, LightSelection};
use crate::orbit::update_orbits;
use crate::scene::SceneError;
use crate::simulation::{Simulation, UnknownBody, body_named};
use crate::system::SolarSystem;

/// A view file as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewSpec {
    /// The body the camera is placed relative to, by name.
    pub focus: String,
    pub camera: CameraSpec,
    /// Vertical field of view, degrees.
    #[serde(default = "default_fov_deg")]
    pub fov_deg: f64,
    #[serde(default)]
    pub light: LightSpec,
    /// Simulated time, seconds since the scene's epoch.
    #[serde(default)]
    pub time_s: f64,
    /// Tone-map exposure.
    #[serde(default = "default_exposure")]
    pub exposure: f32,
}

fn default_fov_deg() -> f64 {
    50.0
}

fn default_exposure() -> f32 {
    2.0
}

/// Where the camera is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum CameraSpec {
    /// Relative to the focus body.
    Body {
        altitude_m: f64,
        #[serde(default)]
        latitude_deg: f64,
        /// Ignored when `sun_elevation_deg` is given, which chooses it.
        #[serde(default)]
        longitude_deg: f64,
        /// From local north toward east; from the light's azimuth instead
        /// when `sun_elevation_deg` is given.
        #[serde(default)]
        heading_deg: f64,
        /// Above the local horizontal; -90 looks at the body's centre.
        #[serde(default)]
        pitch_deg: f64,
        /// Standing on the ground, turning with the body, rather than in an
        /// orbit fixed against the stars.
        #[serde(default)]
        on_ground: bool,
        /// Place the camera (in orbit) or turn the body (on the ground) so
        /// that the light stands this many degrees above the local horizon,
        /// in the evening.
        #[serde(default)]
        sun_elevation_deg: Option<f64>,
        /// On the ground, turn the body so that the local solar time is
        /// this many hours (12 is noon); ignored when `sun_elevation_deg`
        /// is given. A captured view keeps a time of day set by hand this
        /// way.
        #[serde(default)]
        solar_hour: Option<f64>,
    },
    /// A fixed world position (metres) looking at another.
    Absolute {
        position_m: [f64; 3],
        look_at_m: [f64; 3],
        /// The direction the top of the picture leans toward, world axes;
        /// the world's y (or z when looking along y) if absent.
        #[serde(default)]
        up: Option<[f64; 3]>,
    },
}

/// Which light a view uses.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum LightSpec {
    /// The star of that name.
    Star(String),
    /// The scene's first star.
    #[default]
    FirstStar,
    AllStars,
    /// The custom light alone, from this direction (world axes, any
    /// length), with the colour and irradiance it already has.
    Custom {
        to_light: [f64; 3],
    },
}

/// Why a view cannot be applied to a simulation.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewError {
    /// The focus or the light names a body the scene lacks.
    UnknownBody(UnknownBody),
    /// The light names a body that is not a star.
    NotAStar(String),
    /// The view asks for the first star of a scene with none.
    NoStar,
    /// The light never stands `elevation_deg` above the horizon at
    /// `latitude_deg`, however the body turns.
    LightNeverReaches {
        elevation_deg: f64,
        latitude_deg: f64,
    },
    /// The body has no position: it was not spawned from a scene.
    NoPosition,
    /// The light's star has no position.
    NoStarPosition,
    /// The body has no orientation.
    NoOrientation,
    /// The time of day is set by turning the body, and this one does not
    /// spin.
    NoSpin,
    /// There is no camera to capture.
    NoCamera,
    /// The body the view needs to name has no name.
    Unnamed,
}

impl fmt::Display for ViewError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ViewError::UnknownBody(error) => write!(f, "{error}"),
            ViewError::NotAStar(name) => write!(f, "\"{name}\" is not a star"),
            ViewError::NoStar => write!(f, "the scene has no star"),
            ViewError::LightNeverReaches {
                elevation_deg,
                latitude_deg,
            } => write!(
                f,
                "the light never reaches {elevation_deg:.1} degrees elevation at latitude \
                 {latitude_deg:.1} degrees"
            ),
            ViewError::NoPosition => write!(f, "the body has no position"),
            ViewError::NoStarPosition => write!(f, "the star has no position"),
            ViewError::NoOrientation => write!(f, "the body has no orientation"),
            ViewError::NoSpin => write!(f, "the body does not spin"),
            ViewError::NoCamera => write!(f, "there is no camera"),
            ViewError::Unnamed => write!(f, "the body has no name"),
        }
    }
}

impl std::error::Error for ViewError {}

impl From<UnknownBody> for ViewError {
    fn from(error: UnknownBody) -> Self {
        ViewError::UnknownBody(error)
    }
}

/// How far ahead of a free camera a captured view puts the point it looks
/// at, metres: near enough that the direction keeps its digits 10^12 m from
/// the origin.
const LOOK_AHEAD_M: f64 = 1.0e6;

impl ViewSpec {
    /// The view that puts a simulation where `world`'s camera, light, clock
    /// and exposure are now: what a screenshot or a bookmark saves. A
    /// camera in flight or in free flight is kept as a fixed position, the
    /// body it last focused (or the nearest) named as its focus.
    pub fn capture(world: &World) -> Result<ViewSpec, ViewError> {
        let camera = *world.get_resource::<Camera>().ok_or(ViewError::NoCamera)?;
        let name = |body: Entity| {
            world
                .get::<Name>(body)
                .map(|name| name.as_str().to_owned())
                .ok_or(ViewError::Unnamed)
        };
        let light = match world
            .get_resource::<LightSelection>()
            .copied()
            .unwrap_or_default()
        {
            LightSelection::Star(star) => LightSpec::Star(name(star)?),
            LightSelection::AllStars => LightSpec::AllStars,
            LightSelection::Custom => LightSpec::Custom {
                to_light: world
                    .get_resource::<CustomLight>()
                    .copied()
                    .unwrap_or_default()
                    .to_light
                    .to_array(),
            },
        };
        let (focus, camera_spec) = match world.get_resource::<CameraRig>().copied() {
            Some(CameraRig::Body(view)) => {
                let solar_hour = (view.rotates_with_body && world.get::<Spin>(view.body).is_some())
                    .then(|| solar_hour(world, &view))
                    .transpose()?;
                let spec = CameraSpec::Body {
                    altitude_m: view.altitude_m,
                    latitude_deg: view.latitude_rad.to_degrees(),
                    longitude_deg: view.longitude_rad.to_degrees(),
                    heading_deg: view.heading_rad.to_degrees(),
                    pitch_deg: view.pitch_rad.to_degrees(),
                    on_ground: view.rotates_with_body,
                    sun_elevation_deg: None,
                    solar_hour,
                };
                (view.body, spec)
            }
            _ => {
                let focus = camera
                    .focus
                    .or_else(|| nearest_body(world, camera.position))
                    .ok_or(ViewError::NoPosition)?;
                let spec = CameraSpec::Absolute {
                    position_m: camera.position.to_array(),
                    look_at_m: (camera.position + camera.forward() * LOOK_AHEAD_M).to_array(),
                    up: Some((camera.orientation * DVec3::Y).to_array()),
                };
                (focus, spec)
            }
        };
        Ok(ViewSpec {
            focus: name(focus)?,
            camera: camera_spec,
            fov_deg: camera.fov_y_rad.to_degrees(),
            light,
            time_s: world
                .get_resource::<Clock>()
                .map_or(0.0, |clock| clock.time_s),
            exposure: camera.exposure,
        })
    }

    /// The light this view asks for, with the custom light turned its way
    /// if it asks for that one.
    fn light_selection(&self, world: &mut World) -> Result<LightSelection, ViewError> {
        Ok(match &self.light {
            LightSpec::Star(name) => {
                let star = body_named(world, name)?;
                let stars = world.get_resource::<SolarSystem>().map(|s| &s.stars);
                if !stars.is_some_and(|stars| stars.contains(&star)) {
                    return Err(ViewError::NotAStar(name.clone()));
                }
                LightSelection::Star(star)
            }
            LightSpec::FirstStar => LightSelection::Star(
                world
                    .get_resource::<SolarSystem>()
                    .and_then(|s| s.stars.first().copied())
                    .ok_or(ViewError::NoStar)?,
            ),
            LightSpec::AllStars => LightSelection::AllStars,
            LightSpec::Custom { to_light } => {
                let to_light = DVec3::from(*to_light).normalize_or(DVec3::Y);
                world
                    .get_resource_or_insert_with(CustomLight::default)
                    .to_light = to_light;
                LightSelection::Custom
            }
        })
    }

    /// Flies the camera from wherever it is to this view, in the view's
    /// light and at its time, with its field of view and exposure: going
    /// back to a bookmark. A view from a fixed position is jumped to, since
    /// there is no body to fly along; one that places the camera by the
    /// light's elevation is flown to where it stands now.
    pub fn fly(&self, world: &mut World) -> Result<(), ViewError> {
        let focus = body_named(world, &self.focus)?;
        let selection = self.light_selection(world)?;
        world.insert_resource(selection);
        if let Some(mut clock) = world.get_resource_mut::<Clock>() {
            clock.time_s = self.time_s;
        }
        // The bodies where they are at the view's time, for the time of day
        // below and for the flight to start from.
        world
            .run_system_once(update_orbits)
            .map_err(|_| ViewError::NoPosition)?;
        if let Some(mut camera) = world.get_resource_mut::<Camera>() {
            camera.fov_y_rad = self.fov_deg.clamp(1.0, 170.0).to_radians();
            camera.exposure = self.exposure;
        }
        match self.rig(focus) {
            CameraRig::Body(view) => {
                if let CameraSpec::Body {
                    on_ground: true,
                    solar_hour: Some(hour),
                    ..
                } = self.camera
                {
                    set_solar_hour(world, &view, hour)?;
                }
                fly_to(world, view);
            }
            rig => world.insert_resource(rig),
        }
        Ok(())
    }

    /// Where the camera goes, on `focus` for a body view, before any
    /// placing by the light or turning of the body.
    fn rig(&self, focus: Entity) -> CameraRig {
        match self.camera {
            CameraSpec::Absolute {
                position_m,
                look_at_m,
                up,
            } => {
                let position = DVec3::from(position_m);
                let forward = (DVec3::from(look_at_m) - position).normalize_or(DVec3::NEG_Z);
                let fallback = if forward.y.abs() > 0.99 {
                    DVec3::Z
                } else {
                    DVec3::Y
                };
                // An up along the view, or none at all, leaves the roll
                // undefined: the fallback picks one.
                let up = up
                    .map(DVec3::from)
                    .filter(|up| up.cross(forward).length() > 1e-6 * up.length())
                    .unwrap_or(fallback);
                CameraRig::Absolute {
                    position_m: position,
                    orientation: look_rotation(forward, up),
                }
            }
            CameraSpec::Body {
                altitude_m,
                latitude_deg,
                longitude_deg,
                heading_deg,
                pitch_deg,
                on_ground,
                ..
            } => CameraRig::Body(BodyView {
                body: focus,
                altitude_m,
                latitude_rad: latitude_deg.to_radians(),
                longitude_rad: longitude_deg.to_radians(),
                heading_rad: heading_deg.to_radians(),
                pitch_rad: pitch_deg.clamp(-90.0, 90.0).to_radians(),
                rotates_with_body: on_ground,
            }),
        }
    }

    /// The view as the text of a view file.
    pub fn to_ron(&self) -> Result<String, ron::Error> {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
    }

    /// Reads a view file; errors carry the file, line and column.
    pub fn load(path: &Path) -> Result<ViewSpec, SceneError> {
        let (file, source) = SceneError::read(path, "view")?;
        ViewSpec::parse(&source, &file)
    }

    /// Parses view text, such as a view embedded in the program; `file`
    /// names it in errors.
    pub fn parse(source: &str, file: &str) -> Result<ViewSpec, SceneError> {
        ron::from_str(source).map_err(|e| SceneError::from_ron(file, e))
    }

    /// Puts the simulation's clock, light and camera where this view says,
    /// then runs one frame so that the frame data shows it. Names that the
    /// scene lacks are refused with the list of names it has.
    pub fn apply(&self, sim: &mut Simulation) -> Result<(), ViewError> {
        let focus = sim.body_named(&self.focus)?;
        let selection = self.light_selection(&mut sim.world)?;
        sim.world.insert_resource(selection);
        {
            let mut clock = sim.world.resource_mut::<Clock>();
            clock.time_s = self.time_s;
            clock.paused = true;
        }
        {
            let mut camera = sim.world.resource_mut::<Camera>();
            camera.fov_y_rad = self.fov_deg.clamp(1.0, 170.0).to_radians();
            camera.exposure = self.exposure;
        }
        // Solve the orbits at the view's time before placing the camera.
        sim.update(0.0);
        let mut rig = self.rig(focus);
        if let (
            CameraRig::Body(view),
            CameraSpec::Body {
                on_ground,
                sun_elevation_deg,
                solar_hour,
                ..
            },
        ) = (&mut rig, self.camera)
        {
            if let Some(elevation) = sun_elevation_deg {
                place_under_light(sim, view, elevation.to_radians())?;
            } else if let Some(hour) = solar_hour.filter(|_| on_ground) {
                set_solar_hour(&mut sim.world, view, hour)?;
            }
        }
        sim.world.insert_resource(rig);
        sim.update(0.0);
        Ok(())
    }
}

/// The body whose surface is nearest `point_m`, of the scene's bodies.
fn nearest_body(world: &World, point_m: DVec3) -> Option<Entity> {
    let system = world.get_resource::<SolarSystem>()?;
    let gap = |body: Entity| {
        let centre = world.get::<WorldPosition>(body)?.0;
        let radius = world.get::<Radius>(body).map_or(0.0, |r| r.0);
        Some((point_m - centre).length() - radius)
    };
    system
        .bodies
        .iter()
        .filter_map(|&body| Some((body, gap(body)?)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(body, _)| body)
}

/// Moves `view` round its body's axis (in orbit) or turns the body (on the
/// ground) so that the selected light, or the first star, stands at
/// `elevation_rad` above the camera's horizon in the evening, and measures
/// the heading from the light's azimuth.
pub fn place_under_light(
    sim: &mut Simulation,
    view: &mut BodyView,
    elevation_rad: f64,
) -> Result<(), ViewError> {
    let to_light = selected_light_direction(&sim.world, view.body)?;
    let spin = sim.world.get::<Spin>(view.body).copied();
    let tilt = DQuat::from_rotation_x(spin.map_or(0.0, |s| s.axial_tilt_rad));
    // The light in the tilted, non-spinning frame, where longitude is
    // measured from +z toward +x.
    let s = tilt.inverse() * to_light;
    let (sin_lat, cos_lat) = view.latitude_rad.sin_cos();
    let amplitude = s.x.hypot(s.z);
    let wanted = (elevation_rad.sin() - sin_lat * s.y) / (cos_lat * amplitude).max(1e-12);
    if !(-1.0..=1.0).contains(&wanted) {
        return Err(ViewError::LightNeverReaches {
            elevation_deg: elevation_rad.to_degrees(),
            latitude_deg: view.latitude_rad.to_degrees(),
        });
    }
    // Of the two longitudes with that elevation, the evening one has the
    // light in the west.
    let azimuth = s.x.atan2(s.z);
    let longitude = [azimuth + wanted.acos(), azimuth - wanted.acos()]
        .into_iter()
        .find(|&lon| DVec3::new(lon.cos(), 0.0, -lon.sin()).dot(s) < 0.0)
        .unwrap_or(azimuth);
    let (up, east) = local_axes(view.latitude_rad, longitude);
    let north = up.cross(east);
    let light_heading = s.dot(east).atan2(s.dot(north));
    view.heading_rad += light_heading;
    match (view.rotates_with_body, spin) {
        (true, Some(_)) => {
            // A body-fixed longitude sits at itself plus the spin angle in
            // the tilted frame, so turn the spin by what is missing.
            let current = *sim
                .world
                .get::<Orientation>(view.body)
                .ok_or(ViewError::NoOrientation)?;
            let spin_only = tilt.inverse() * current.0;
            let spin_angle = 2.0 * spin_only.y.atan2(spin_only.w);
            let mut spin = sim
                .world
                .get_mut::<Spin>(view.body)
                .ok_or(ViewError::NoSpin)?;
            spin.phase_rad += longitude - view.longitude_rad - spin_angle;
        }
        _ => {
            view.longitude_rad = longitude;
            view.rotates_with_body = false;
        }
    }
    Ok(())
}

/// Unit vector from `body`'s centre toward the selected light (the first
/// star when all are selected), world axes.
pub fn selected_light_direction(world: &World, body: Entity) -> Result<DVec3, ViewError> {
    let centre = world
        .get::<WorldPosition>(body)
        .ok_or(ViewError::NoPosition)?
        .0;
    match selected_star(world)? {
        Some(star) => {
            let position = world.get::<WorldPosition>(star).map(|p| p.0);
            position
                .map(|p| (p - centre).normalize_or(DVec3::Y))
                .ok_or(ViewError::NoStarPosition)
        }
        None => Ok(custom_light_direction(world)),
    }
}

/// As [`selected_light_direction`], at simulated time `time_s` rather than
/// now, with the bodies where `ephemeris` puts them.
pub fn selected_light_direction_at(
    world: &World,
    ephemeris: &Ephemeris,
    body: Entity,
    time_s: f64,
) -> Result<DVec3, ViewError> {
    let centre = ephemeris
        .position_at(body, time_s)
        .ok_or(ViewError::NoPosition)?;
    match selected_star(world)? {
        Some(star) => ephemeris
            .position_at(star, time_s)
            .map(|p| (p - centre).normalize_or(DVec3::Y))
            .ok_or(ViewError::NoStarPosition),
        None => Ok(custom_light_direction(world)),
    }
}

/// The star the selected light comes from (the first when all are
/// selected), or `None` for the custom light.
fn selected_star(world: &World) -> Result<Option<Entity>, ViewError> {
    match *world.resource::<LightSelection>() {
        LightSelection::Star(star) => Ok(Some(star)),
        LightSelection::AllStars => {
            let first = world.resource::<SolarSystem>().stars.first().copied();
            first.map(Some).ok_or(ViewError::NoStar)
        }
        LightSelection::Custom => Ok(None),
    }
}

fn custom_light_direction(world: &World) -> DVec3 {
    world
        .resource::<CustomLight>()
        .to_light
        .normalize_or(DVec3::Y)
}

/// Local solar time at a body-fixed view, hours in [0, 24): 12 when the
/// light crosses the meridian, later as the body turns it west.
pub fn solar_hour(world: &World, view: &BodyView) -> Result<f64, ViewError> {
    let orientation = world
        .get::<Orientation>(view.body)
        .ok_or(ViewError::NoOrientation)?
        .0;
    let light = orientation.inverse() * selected_light_direction(world, view.body)?;
    let hour_angle = view.longitude_rad - light.x.atan2(light.z);
    Ok((12.0 + hour_angle.to_degrees() / 15.0).rem_euclid(24.0))
}

/// Turns the body on its axis so that the local solar time at the
/// body-fixed `view` is `hour`: the time-of-day control.
pub fn set_solar_hour(world: &mut World, view: &BodyView, hour: f64) -> Result<(), ViewError> {
    let now = solar_hour(world, view)?;
    let turn = ((hour - now) * 15.0).to_radians();
    let time_s = world.resource::<Clock>().time_s;
    let mut spin = world.get_mut::<Spin>(view.body).ok_or(ViewError::NoSpin)?;
    // The spin carries body-fixed longitudes east, which moves the light
    // west in their sky: a positive turn is later in the day.
    spin.phase_rad += turn;
    let orientation = spin.orientation_at(time_s);
    world.entity_mut(view.body).insert(Orientation(orientation));
    Ok(())
}

/// Local solar time, hours, at which Land sets down and to which T turns
/// the day: mid-morning, with the light well up in the east.
pub const MORNING_HOUR: f64 = 10.0;

/// The least elevation of the light, radians, that Land counts as daylight.
pub const MIN_DAYLIGHT_ELEVATION_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// How far below the top of the view Land puts the light when it stands
/// higher than the view reaches from the horizon, radians.
const LIGHT_BELOW_TOP_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// Where Land sets down in daylight, as planned when the flight starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landing {
    /// On the ground, facing the light.
    pub view: BodyView,
    /// Local solar time on arrival, hours: [`MORNING_HOUR`], or later where
    /// the light rises to [`MIN_DAYLIGHT_ELEVATION_RAD`] only after it.
    pub hour: f64,
    /// The light's elevation on arrival, radians.
    pub elevation_rad: f64,
    /// The latitude asked for, radians, when the light never stood
    /// [`MIN_DAYLIGHT_ELEVATION_RAD`] up there (polar night) and the landing
    /// moved to the nearest latitude where it does.
    pub moved_from_latitude_rad: Option<f64>,
}

/// Plans a landing on `body` at `latitude_rad`, choosing the longitude where
/// it will be [`MORNING_HOUR`] when the flight there arrives, facing the
/// selected light with it in view. The body turns, and with a running clock
/// moves, during the flight, so the light is taken where it will be then.
pub fn plan_morning_landing(
    world: &mut World,
    body: Entity,
    latitude_rad: f64,
) -> Result<Landing, ViewError> {
    let ephemeris = Ephemeris::from_world(world);
    let mut flight_s = 0.0;
    let mut landing = morning_landing(world, &ephemeris, body, latitude_rad, flight_s)?;
    // The flight's length depends a little on where it ends: a few rounds
    // settle it.
    for _ in 0..4 {
        let Some(flight) = plan_flight(world, landing.view) else {
            break;
        };
        if (flight.duration_s - flight_s).abs() < 1e-3 {
            break;
        }
        flight_s = flight.duration_s;
        landing = morning_landing(world, &ephemeris, body, latitude_rad, flight_s)?;
    }
    Ok(landing)
}

/// The morning landing for a flight of `flight_s` real seconds from now.
fn morning_landing(
    world: &World,
    ephemeris: &Ephemeris,
    body: Entity,
    latitude_rad: f64,
    flight_s: f64,
) -> Result<Landing, ViewError> {
    let clock = world.resource::<Clock>();
    let arrival_s = clock.time_s
        + if clock.paused {
            0.0
        } else {
            clock.rate * flight_s
        };
    let frame = match world.get::<Spin>(body) {
        Some(spin) => spin.orientation_at(arrival_s),
        None => {
            world
                .get::<Orientation>(body)
                .ok_or(ViewError::NoOrientation)?
                .0
        }
    };
    let light = frame.inverse() * selected_light_direction_at(world, ephemeris, body, arrival_s)?;
    let declination = light.y.clamp(-1.0, 1.0).asin();
    let asked = latitude_rad.clamp(-FRAC_PI_2, FRAC_PI_2);
    // Highest at noon, 90 degrees less the latitude's distance from the
    // declination; nearer than that to the pole, the light stays low.
    let farthest = FRAC_PI_2 - MIN_DAYLIGHT_ELEVATION_RAD;
    let latitude = if (asked - declination).abs() > farthest {
        declination + farthest.copysign(asked - declination)
    } else {
        asked
    };
    let hour = morning_hour(latitude, declination);
    // From `solar_hour`: the hour is 12 plus the longitude's angle past the
    // light's, 15 degrees an hour.
    let longitude = light.x.atan2(light.z) + ((hour - 12.0) * 15.0).to_radians();
    let longitude = (longitude + PI).rem_euclid(TAU) - PI;
    let (up, east) = local_axes(latitude, longitude);
    let north = up.cross(east);
    let elevation = light.dot(up).clamp(-1.0, 1.0).asin();
    let half_fov = 0.5 * world.get_resource::<Camera>().map_or(0.87, |c| c.fov_y_rad);
    Ok(Landing {
        view: BodyView {
            body,
            altitude_m: MIN_ALTITUDE_M,
            latitude_rad: latitude,
            longitude_rad: longitude,
            heading_rad: light.dot(east).atan2(light.dot(north)),
            pitch_rad: (elevation - (half_fov - LIGHT_BELOW_TOP_RAD)).max(0.0),
            rotates_with_body: true,
        },
        hour,
        elevation_rad: elevation,
        moved_from_latitude_rad: (latitude != asked).then_some(asked),
    })
}

/// [`MORNING_HOUR`] if the light stands at least
/// [`MIN_DAYLIGHT_ELEVATION_RAD`] up then at `latitude_rad` for a light at
/// `declination_rad`, else the morning hour at which it gets there, at
/// latest noon.
fn morning_hour(latitude_rad: f64, declination_rad: f64) -> f64 {
    // sin(elevation) = sin(lat) sin(dec) + cos(lat) cos(dec) cos(hour angle)
    let (sin_lat, cos_lat) = latitude_rad.sin_cos();
    let (sin_dec, cos_dec) = declination_rad.sin_cos();
    let sin_elevation = |hour: f64| {
        sin_lat * sin_dec + cos_lat * cos_dec * ((hour - 12.0) * 15.0).to_radians().cos()
    };
    if sin_elevation(MORNING_HOUR) >= MIN_DAYLIGHT_ELEVATION_RAD.sin() {
        return MORNING_HOUR;
    }
    let cos_hour_angle =
        (MIN_DAYLIGHT_ELEVATION_RAD.sin() - sin_lat * sin_dec) / (cos_lat * cos_dec).max(1e-12);
    12.0 - cos_hour_angle.clamp(-1.0, 1.0).acos().to_degrees() / 15.0
}

/// The light's elevation above the horizon of the body-fixed `view`,
/// radians, now.
pub fn light_elevation(world: &World, view: &BodyView) -> Result<f64, ViewError> {
    let orientation = world
        .get::<Orientation>(view.body)
        .ok_or(ViewError::NoOrientation)?
        .0;
    let (up, _) = local_axes(view.latitude_rad, view.longitude_rad);
    let to_light = selected_light_direction(world, view.body)?;
    Ok((orientation * up).dot(to_light).clamp(-1.0, 1.0).asin())
}
