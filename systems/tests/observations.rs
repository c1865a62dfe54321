//! The presets with every order, as the renderer draws them (the tables,
//! `scatter_all_orders`, `sky_irradiance`), against what was observed on the
//! worlds they stand for; the scene file cites the observations.

use glam::Vec3;
use orrery_systems::atmosphere::{
    Atmosphere, MultipleScatteringTable, OpticalDepthTable, Scattering, scatter_all_orders,
    sky_irradiance, trace_sky_irradiance, transmittance_many,
};

/// Rec. 709 luminance weights of linear RGB.
fn luminance(rgb: Vec3) -> f32 {
    rgb.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

struct World {
    atmosphere: Atmosphere,
    table: OpticalDepthTable,
    ms: MultipleScatteringTable,
}

impl World {
    /// `albedo` is the ground's in `assets/solar_system.ron`.
    fn new(atmosphere: Atmosphere, albedo: Vec3) -> Self {
        Self {
            table: OpticalDepthTable::new(&atmosphere).expect("preset"),
            ms: MultipleScatteringTable::new(&atmosphere, albedo).expect("preset"),
            atmosphere,
        }
    }

    /// A point 2 m above the ground at the north pole of the body frame.
    fn ground(&self) -> Vec3 {
        Vec3::Z * (self.atmosphere.planet_radius + 2.0)
    }

    /// The sunlight and skylight on a horizontal surface on the ground
    /// under a light at `elevation_deg`, per unit irradiance above the air.
    fn ground_light(&self, elevation_deg: f32) -> (Vec3, Vec3) {
        let to_light = toward(elevation_deg, 0.0);
        let mut direct = [Vec3::ZERO];
        transmittance_many(
            &self.atmosphere,
            &self.table,
            to_light,
            &[self.ground()],
            &mut direct,
        );
        let sky = sky_irradiance(
            &self.atmosphere,
            &self.table,
            &self.ms,
            self.ground(),
            to_light,
        );
        (direct[0] * to_light.z, sky)
    }

    /// The sky's radiance (every order, unit irradiance) seen from the
    /// ground toward `view`, under a light toward `to_light`.
    fn sky(&self, view: Vec3, to_light: Vec3) -> Vec3 {
        let camera = self.ground();
        let top = self.atmosphere.top_radius;
        let along = camera.dot(view);
        let t = -along + (along * along - camera.length_squared() + top * top).sqrt();
        self.radiance(camera, camera + view * t, to_light)
    }

    fn radiance(&self, camera: Vec3, vertex: Vec3, to_light: Vec3) -> Vec3 {
        let s: Scattering = scatter_all_orders(
            &self.atmosphere,
            &self.table,
            &self.ms,
            camera,
            vertex,
            to_light,
            16,
        );
        let view = (vertex - camera).normalize();
        s.radiance(view, to_light, self.atmosphere.mie_g, Vec3::ONE)
    }
}

/// The unit vector at `elevation_deg` above the horizontal of the pole,
/// toward azimuth `azimuth_deg` from the x axis.
fn toward(elevation_deg: f32, azimuth_deg: f32) -> Vec3 {
    let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
    Vec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

/// Tomasko et al. (2005), the Huygens descent imager: most of the light on
/// Titan's ground comes from the sky, the surface is orange, and it is
/// about a thousandth as bright as the Earth's at noon.
#[test]
fn titan_s_ground_is_orange_dim_and_lit_mostly_by_the_sky() {
    let titan = World::new(Atmosphere::titan_like(), Vec3::new(0.25, 0.18, 0.10));
    let (sun, sky) = titan.ground_light(60.0);
    let sky_share = luminance(sky) / luminance(sun + sky);
    // Saturn is 9.54 AU out: the sunlight above the air is 1/91 of the Earth's.
    let earth = World::new(Atmosphere::earth(), Vec3::new(0.06, 0.09, 0.14));
    let (earth_sun, earth_sky) = earth.ground_light(60.0);
    let brightness = luminance(sun + sky) / 9.54f32.powi(2) / luminance(earth_sun + earth_sky);
    let light = sun + sky;
    println!(
        "Titan: sun {sun}, sky {sky}, sky share {sky_share:.2}, {brightness:.1e} of the Earth"
    );
    assert!(sky_share >= 0.8, "sky share {sky_share}");
    assert!(
        (3e-4..=3e-3).contains(&brightness),
        "{brightness:e} of the Earth's noon"
    );
    assert!(
        light.x > light.y && light.y > light.z && light.y / light.x < 0.6,
        "orange: {light}"
    );
}

/// Venera 8, 13 and 14 (Avduevsky et al. 1973; Ekonomov et al. 1983): a
/// few per cent of the sunlight above the air reaches the ground, reddened;
/// from orbit the disc is yellow-white.
#[test]
fn venus_s_ground_gets_a_few_per_cent_and_its_disc_is_yellow_white() {
    let albedo = Vec3::new(0.8, 0.75, 0.6);
    let venus = World::new(Atmosphere::venus_like(), albedo);
    let (sun, table_sky) = venus.ground_light(60.0);
    // Deep in the clouds the table is too bright (see `tests/multiple.rs`),
    // so the preset is judged by the path tracer's skylight.
    let (sky, _) = trace_sky_irradiance(
        &venus.atmosphere,
        albedo,
        venus.ground(),
        toward(60.0, 0.0),
        2000,
        3,
    );
    let share = luminance(sun + sky) / 60f32.to_radians().sin();
    println!(
        "Venus: sun {sun}, sky {sky} (the table's {table_sky}), {:.1} % of the sunlight",
        share * 100.0
    );
    assert!((0.005..=0.1).contains(&share), "{share} of the sunlight");
    assert!(sky.x > sky.z, "reddened: {sky}");

    // The disc's centre seen from three radii out, the light behind the camera.
    let radius = venus.atmosphere.planet_radius;
    let disc = venus.radiance(Vec3::Z * 3.0 * radius, Vec3::Z * radius, toward(80.0, 0.0));
    println!("Venus's disc: {disc}");
    assert!(
        disc.x >= disc.y && disc.y >= disc.z && disc.y / disc.x > 0.85 && disc.z / disc.x > 0.5,
        "yellow-white: {disc}"
    );
}

/// Mars Pathfinder and the rovers (Smith et al. 1997; Lemmon et al. 2015):
/// a butterscotch sky by day, blue round the setting sun.
#[test]
fn mars_s_sky_is_butterscotch_by_day_and_blue_round_the_setting_sun() {
    let mars = World::new(Atmosphere::mars_like(), Vec3::new(0.35, 0.16, 0.07));
    let noon = toward(60.0, 0.0);
    let day = mars.sky(toward(30.0, 180.0), noon);
    println!("Mars by day: {day}");
    assert!(day.x > day.y && day.y > day.z, "butterscotch: {day}");

    let setting = toward(2.0, 0.0);
    let round_the_sun = mars.sky(toward(6.0, 4.0), setting);
    println!("Mars beside the setting sun: {round_the_sun}");
    assert!(
        round_the_sun.z > round_the_sun.x,
        "blue round the setting sun: {round_the_sun}"
    );
}

/// Hulburt (1953): the Earth's zenith stays blue at sunset, from the
/// ozone's Chappuis band; without ozone it is greyer.
#[test]
fn the_earth_s_zenith_is_blue_at_sunset() {
    let albedo = Vec3::new(0.06, 0.09, 0.14);
    let earth = World::new(Atmosphere::earth(), albedo);
    let sunset = toward(0.0, 0.0);
    let zenith = earth.sky(Vec3::Z, sunset);
    let no_ozone = World::new(
        Atmosphere {
            ozone_absorption: Vec3::ZERO,
            ..Atmosphere::earth()
        },
        albedo,
    )
    .sky(Vec3::Z, sunset);
    println!("the Earth's zenith at sunset: {zenith}, without ozone {no_ozone}");
    // The ozone takes most from the green, so the blue leads both others.
    assert!(zenith.z > 1.5 * zenith.x.max(zenith.y), "blue: {zenith}");
    assert!(
        zenith.z / zenith.x > no_ozone.z / no_ozone.x,
        "ozone makes it bluer: {zenith} vs {no_ozone}"
    );
}
