//! Long work off the frame: table rebuilds in the background, which end in
//! the tables the synchronous build makes, and an eclipse search that
//! reports its progress and stops when cancelled.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use glam::Vec3;
use orrery_systems::atmosphere::{Atmosphere, MultipleScatteringTable, OpticalDepthTable};
use orrery_systems::body::Surface;
use orrery_systems::eclipse::{Ephemeris, find_eclipses, find_eclipses_with_progress};
use orrery_systems::progress::Progress;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::tables::{ScatterSettings, TableBuilds};
use orrery_systems::timings::Timings;

const YEAR_S: f64 = 365.25 * 86_400.0;

fn simulation() -> Simulation {
    let scene =
        Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/solar_system.ron"))
            .unwrap();
    Simulation::new(&scene, 2)
}

/// Both of `body`'s tables as the world holds them.
fn tables(sim: &Simulation, body: Entity) -> (OpticalDepthTable, MultipleScatteringTable) {
    let world = &sim.world;
    (
        world.get::<OpticalDepthTable>(body).unwrap().clone(),
        world.get::<MultipleScatteringTable>(body).unwrap().clone(),
    )
}

/// Both tables of `atmosphere` by the plain synchronous builds.
fn built_directly(
    sim: &Simulation,
    body: Entity,
    atmosphere: &Atmosphere,
) -> (OpticalDepthTable, MultipleScatteringTable) {
    let settings = *sim.world.resource::<ScatterSettings>();
    let albedo = sim
        .world
        .get::<Surface>(body)
        .map_or(Vec3::ZERO, |s| s.albedo);
    (
        OpticalDepthTable::with_size(
            atmosphere,
            settings.table_width,
            settings.table_height,
            settings.table_layout,
        )
        .unwrap(),
        MultipleScatteringTable::new(atmosphere, albedo).unwrap(),
    )
}

#[test]
fn a_background_rebuild_keeps_the_old_tables_until_the_latest_edits_are_built() {
    let mut sim = simulation();
    sim.world.insert_resource(TableBuilds::in_background());
    // The first tables are built within the frame: nothing to show before.
    sim.update(0.0);
    let mars = sim.body_named("Mars").unwrap();
    assert!(sim.world.get::<OpticalDepthTable>(mars).is_some());
    let before = tables(&sim, mars);

    // Two edits in two frames, as a dragged slider makes them.
    let mut first = *sim.world.get::<Atmosphere>(mars).unwrap();
    first.mie_scale_height *= 2.0;
    *sim.world.get_mut::<Atmosphere>(mars).unwrap() = first;
    sim.update(0.0);
    let superseded = sim
        .world
        .resource::<TableBuilds>()
        .progress(mars)
        .expect("a rebuild under way")
        .clone();
    let mut latest = first;
    latest.rayleigh_scale_height *= 0.7;
    *sim.world.get_mut::<Atmosphere>(mars).unwrap() = latest;

    let started = Instant::now();
    let mut fractions = Vec::new();
    loop {
        sim.update(0.0);
        let Some(progress) = sim.world.resource::<TableBuilds>().progress(mars) else {
            break;
        };
        fractions.push(progress.fraction());
        // Meanwhile the frame draws with the old tables, whole.
        assert_eq!(tables(&sim, mars), before);
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "never finished"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        superseded.is_cancelled(),
        "the first edit's rebuild went on"
    );
    assert!(fractions.windows(2).all(|w| w[0] <= w[1]), "{fractions:?}");
    assert_eq!(sim.world.resource::<Timings>().tables_built, 1);

    // Bit for bit the synchronous build's tables, of the latest atmosphere.
    assert_eq!(tables(&sim, mars), built_directly(&sim, mars, &latest));
    assert_ne!(tables(&sim, mars), built_directly(&sim, mars, &first));
    sim.update(0.0);
    assert_eq!(sim.world.resource::<Timings>().tables_built, 0);
}

#[test]
fn without_background_builds_an_edit_is_built_within_the_frame() {
    let mut sim = simulation();
    sim.update(0.0);
    let earth = sim.body_named("Earth").unwrap();
    let mut edited = *sim.world.get::<Atmosphere>(earth).unwrap();
    edited.mie_scale_height *= 1.5;
    *sim.world.get_mut::<Atmosphere>(earth).unwrap() = edited;
    sim.update(0.0);
    assert_eq!(sim.world.resource::<TableBuilds>().running().count(), 0);
    assert_eq!(tables(&sim, earth), built_directly(&sim, earth, &edited));
}

#[test]
fn the_eclipse_search_reports_progress_and_finds_what_the_plain_search_does() {
    let mut sim = simulation();
    let earth = sim.body_named("Earth").unwrap();
    let ephemeris = Ephemeris::from_world(&sim.world);
    let progress = Progress::new();
    let span_s = 5.0 * YEAR_S;
    let found = find_eclipses_with_progress(&ephemeris, earth, 0.0, span_s, usize::MAX, &progress);
    assert_eq!(
        found.as_deref(),
        Some(&find_eclipses(&ephemeris, earth, 0.0, span_s, usize::MAX)[..])
    );
    assert!(
        found.is_some_and(|f| f.len() > 5),
        "Earth sees eclipses yearly"
    );
    assert_eq!(progress.fraction(), 1.0);
}

#[test]
fn a_cancelled_eclipse_search_stops_soon_and_returns_nothing() {
    let mut sim = simulation();
    let earth = sim.body_named("Earth").unwrap();
    let ephemeris = Ephemeris::from_world(&sim.world);
    let progress = Progress::new();
    // Three thousand years of every eclipse: far longer than the test waits.
    let search = {
        let progress = progress.clone();
        std::thread::spawn(move || {
            let found = find_eclipses_with_progress(
                &ephemeris,
                earth,
                0.0,
                3e3 * YEAR_S,
                usize::MAX,
                &progress,
            );
            (found, Instant::now())
        })
    };
    let mut fractions = Vec::new();
    let started = Instant::now();
    while progress.fraction() < 0.002 && started.elapsed() < Duration::from_secs(60) {
        fractions.push(progress.fraction());
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(fractions.windows(2).all(|w| w[0] <= w[1]), "{fractions:?}");
    assert!(
        progress.fraction() < 0.5,
        "finished before it could be cancelled"
    );
    let cancelled_at = Instant::now();
    progress.cancel();
    let (found, returned_at) = search.join().unwrap();
    assert_eq!(found, None);
    let took = returned_at - cancelled_at;
    assert!(took < Duration::from_millis(500), "took {took:?} to stop");
}
