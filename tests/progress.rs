//! Long work shows its progress: the panels driven through egui with
//! synthetic input while a table rebuild, an eclipse search or the method
//! comparison's reference runs on another thread; each shows a bar with
//! the time left, and Cancel stops the search and the reference.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use glam::Vec3;
use orrery::compare::{CompareState, LoadedScene};
use orrery::ui::{self, UiState};
use orrery_systems::atmosphere::{Atmosphere, MultipleScatteringTable, OpticalDepthTable};
use orrery_systems::body::{Radius, Surface};
use orrery_systems::camera::{BodyView, CameraRig};
use orrery_systems::clock::Clock;
use orrery_systems::eclipse::{Ephemeris, SEARCH_SPAN_S, find_eclipses};
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::tables::{ScatterSettings, TableBuilds};

const DT: f64 = 1.0 / 60.0;

/// Longer than any of these jobs takes on a loaded machine.
const PATIENCE: Duration = Duration::from_secs(300);

fn default_scene() -> Scene {
    Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/solar_system.ron")).unwrap()
}

/// A star, a planet called Focus, and `rocks` small bodies on inclined
/// orbits inside the planet's: each may pass in front of the star, so the
/// search scans each, and it takes long enough to watch.
fn rocky_scene(rocks: usize) -> Scene {
    let mut bodies = vec![
        "(name: \"Star\", radius_m: 7.0e8, \
         star: Some((temperature_k: 5772.0, luminosity_suns: 1.0)))"
            .to_owned(),
        "(name: \"Focus\", parent: Some(\"Star\"), radius_m: 6.4e6, \
         orbit: Some((semi_major_axis_m: 1.5e11, period_days: 365.25)), \
         spin: Some((period_hours: 24.0)))"
            .to_owned(),
    ];
    for i in 0..rocks {
        let a_m = 0.4e11 + i as f64 * 1e9;
        let period_days = 365.25 * (a_m / 1.5e11f64).powf(1.5);
        bodies.push(format!(
            "(name: \"Rock {i}\", parent: Some(\"Star\"), radius_m: 1.0e3, \
             orbit: Some((semi_major_axis_m: {a_m:?}, period_days: {period_days:?}, \
             inclination_deg: {:?}, phase_deg: {:?})))",
            45.0 + (i % 40) as f64,
            (i * 37 % 360) as f64,
        ));
    }
    let text = format!("(distance_scale: 1.0, bodies: [{}])", bodies.join(", "));
    Scene::parse(&text, "rocky test scene").unwrap()
}

/// The panels over a simulation, frame by frame, with the text each frame
/// drew and where.
struct Screen {
    ctx: egui::Context,
    sim: Simulation,
    time: f64,
    texts: Vec<(String, egui::Rect)>,
}

impl Screen {
    fn new(scene: &Scene) -> Self {
        let mut sim = Simulation::new(scene, 1);
        sim.world.insert_resource(LoadedScene(scene.clone()));
        sim.update(DT);
        let mut screen = Self {
            ctx: egui::Context::default(),
            sim,
            time: 0.0,
            texts: Vec::new(),
        };
        screen.frames(2);
        screen
    }

    /// One window frame: the UI with `events`, then the simulation update.
    fn frame(&mut self, events: Vec<egui::Event>) {
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(1600.0, 1200.0),
            )),
            time: Some(self.time),
            events,
            ..Default::default()
        };
        self.time += DT;
        let world = &mut self.sim.world;
        let mut output = self.ctx.run_pass(input, |ctx| ui::show(ctx, world));
        output.textures_delta.clear();
        self.texts = output
            .shapes
            .iter()
            .filter_map(|clipped| match &clipped.shape {
                egui::Shape::Text(text) => {
                    Some((text.galley.text().to_owned(), text.visual_bounding_rect()))
                }
                _ => None,
            })
            .collect();
        self.sim.update(DT);
    }

    fn frames(&mut self, n: usize) {
        for _ in 0..n {
            self.frame(Vec::new());
        }
    }

    /// The first text drawn that starts with `start`.
    fn text(&self, start: &str) -> Option<&(String, egui::Rect)> {
        self.texts.iter().find(|(text, _)| text.starts_with(start))
    }

    /// Clicks the text `label` (the last drawn, for a label in more than
    /// one place), over three frames.
    fn click(&mut self, label: &str) {
        let at = self
            .texts
            .iter()
            .rev()
            .find(|(text, _)| text == label)
            .unwrap_or_else(|| panic!("no {label:?} among {:?}", self.texts))
            .1
            .center();
        let button = |pressed| egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        };
        self.frame(vec![egui::Event::PointerMoved(at)]);
        self.frame(vec![button(true)]);
        self.frame(vec![button(false)]);
    }

    /// Frames until `done` holds, or panics after [`PATIENCE`].
    fn frames_until(&mut self, what: &str, done: impl Fn(&Self) -> bool) {
        let start = Instant::now();
        while !done(self) {
            assert!(start.elapsed() < PATIENCE, "never: {what}");
            std::thread::sleep(Duration::from_millis(10));
            self.frame(Vec::new());
        }
    }

    /// Orbits `name`, paused, with the Time panel open.
    fn focus_paused(&mut self, name: &str) -> Entity {
        let body = self.sim.body_named(name).unwrap();
        let radius = self.sim.world.get::<Radius>(body).unwrap().0;
        self.sim
            .world
            .insert_resource(CameraRig::Body(BodyView::orbit(body, 3.0 * radius)));
        self.sim.world.resource_mut::<Clock>().paused = true;
        self.frames(3);
        body
    }
}

/// The bar of a job: its label, a percentage and the time left.
fn is_bar(text: &str, what: &str) -> bool {
    text.starts_with(&format!("{what}: ")) && text.contains(" %, ") && text.ends_with(" left")
}

#[test]
fn an_eclipse_search_shows_its_progress_and_cancel_leaves_the_clock_alone() {
    let mut screen = Screen::new(&rocky_scene(200));
    screen.focus_paused("Focus");
    let before = *screen.sim.world.resource::<Clock>();
    screen.click("Next eclipse");
    screen.frame(Vec::new());
    let (bar, _) = screen
        .text("Searching 30 years ahead")
        .unwrap_or_else(|| panic!("no progress bar among {:?}", screen.texts))
        .clone();
    assert!(is_bar(&bar, "Searching 30 years ahead"), "{bar}");
    screen.click("Cancel");
    screen.frames(2);
    assert!(screen.text("Eclipse search cancelled.").is_some());
    assert!(screen.text("Searching").is_none(), "the bar stayed");
    // Wait longer than the whole search takes: nothing arrives later.
    std::thread::sleep(Duration::from_secs(8));
    screen.frames(2);
    assert_eq!(*screen.sim.world.resource::<Clock>(), before);
    assert!(screen.text("Eclipse search cancelled.").is_some());
}

#[test]
fn an_eclipse_search_in_the_background_jumps_to_what_it_found() {
    let scene = rocky_scene(200);
    let mut screen = Screen::new(&scene);
    let focus = screen.focus_paused("Focus");
    let from_s = screen.sim.world.resource::<Clock>().time_s;
    screen.click("Next eclipse");
    screen.frame(Vec::new());
    assert!(screen.text("Searching 30 years ahead").is_some());
    // The window goes on drawing meanwhile.
    screen.frames_until("the search ends", |s| s.text("Searching").is_none());
    let ephemeris = Ephemeris::from_world(&screen.sim.world);
    let expected = find_eclipses(&ephemeris, focus, from_s, SEARCH_SPAN_S, 1)[0];
    let clock = *screen.sim.world.resource::<Clock>();
    assert!(clock.paused);
    assert_eq!(clock.time_s, expected.greatest_s);
    let said = |(text, _): &(String, egui::Rect)| text.contains(" eclipse of Star by Rock ");
    assert!(screen.texts.iter().any(said), "{:?}", screen.texts);
}

#[test]
fn the_atmosphere_panel_shows_a_rebuild_while_the_old_tables_stay() {
    let mut screen = Screen::new(&default_scene());
    screen
        .sim
        .world
        .insert_resource(TableBuilds::in_background());
    let titan = screen.focus_paused("Titan");
    screen.sim.world.resource_mut::<UiState>().editor_open = true;
    screen.frames(2);
    let tables = |screen: &Screen| {
        let world = &screen.sim.world;
        (
            world.get::<OpticalDepthTable>(titan).unwrap().clone(),
            world.get::<MultipleScatteringTable>(titan).unwrap().clone(),
        )
    };
    let before = tables(&screen);
    let mut edited = *screen.sim.world.get::<Atmosphere>(titan).unwrap();
    edited.mie_scale_height *= 0.8;
    *screen.sim.world.get_mut::<Atmosphere>(titan).unwrap() = edited;
    screen.frames(2);
    let (bar, _) = screen
        .text("Rebuilding the tables")
        .unwrap_or_else(|| panic!("no progress bar among {:?}", screen.texts))
        .clone();
    assert!(is_bar(&bar, "Rebuilding the tables"), "{bar}");
    assert_eq!(
        tables(&screen),
        before,
        "the old tables went before the new came"
    );
    screen.frames_until("the rebuild ends", |s| s.text("Rebuilding").is_none());

    let settings = *screen.sim.world.resource::<ScatterSettings>();
    let albedo = screen
        .sim
        .world
        .get::<Surface>(titan)
        .map_or(Vec3::ZERO, |s| s.albedo);
    let direct = (
        OpticalDepthTable::with_size(
            &edited,
            settings.table_width,
            settings.table_height,
            settings.table_layout,
        )
        .unwrap(),
        MultipleScatteringTable::new(&edited, albedo).unwrap(),
    );
    assert_eq!(tables(&screen), direct);
}

#[test]
fn the_method_comparison_shows_the_references_progress_and_cancels_it() {
    let mut screen = Screen::new(&default_scene());
    screen.click("Compare");
    screen.frames(2);
    screen.click("Same view");
    screen.frames(2);
    screen.click("Table vs reference (first viewport)");
    screen.frame(Vec::new());
    let (bar, _) = screen
        .text("Brute-force reference")
        .unwrap_or_else(|| panic!("no progress bar among {:?}", screen.texts))
        .clone();
    assert!(is_bar(&bar, "Brute-force reference"), "{bar}");
    let progress = {
        let state = screen.sim.world.resource::<CompareState>();
        let method = state.method.as_ref().expect("a method comparison");
        method.job.progress_handle().clone()
    };
    screen.click("Cancel");
    assert!(
        screen.sim.world.resource::<CompareState>().method.is_none(),
        "the comparison stayed"
    );
    assert!(progress.is_cancelled(), "the reference thread runs on");
    // Past the batch in hand, it moves no more.
    std::thread::sleep(Duration::from_millis(500));
    let stopped_at = progress.fraction();
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(progress.fraction(), stopped_at, "the reference went on");
    assert!(stopped_at < 1.0);
}
