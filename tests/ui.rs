//! The panels driven headlessly: an `egui::Context` gets synthetic pointer,
//! key and accessibility input over a real simulation, and the tests assert
//! on the world's resources and components.
//!
//! Widgets are found the way a screen reader finds them, by label in the
//! AccessKit tree that egui builds each frame, which gives their bounds to
//! click on and their ids for "set value" requests (what typing a number
//! amounts to).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;
use egui::accesskit::{self, Action, ActionData, ActionRequest, NodeId, Role, TreeId};
use glam::Vec3;
use orrery::compare::CompareState;
use orrery::ui::{self, AppInfo, UiState};
use orrery_systems::atmosphere::{Atmosphere, MultipleScatteringTable, OpticalDepthTable};
use orrery_systems::body::Surface;
use orrery_systems::camera::{Camera, CameraRig};
use orrery_systems::clock::Clock;
use orrery_systems::colours::VertexColours;
use orrery_systems::eclipse::{Ephemeris, SEARCH_SPAN_S, find_eclipses};
use orrery_systems::light::{LightSelection, LightSource};
use orrery_systems::mesh::Shells;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::surface::{SurfaceGenerator, SurfaceSpec};
use orrery_systems::tables::{Orders, ScatterSettings, TableBuilds};
use orrery_systems::timings::Timings;

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/solar_system.ron");
const DT: f64 = 1.0 / 60.0;

struct Harness {
    ctx: egui::Context,
    sim: Simulation,
    time: f64,
    /// The window's size, points.
    screen: egui::Vec2,
    /// The AccessKit nodes of the latest frame.
    nodes: Vec<(NodeId, accesskit::Node)>,
    /// The text the latest frame drew, and where.
    texts: Vec<(String, egui::Rect)>,
}

impl Harness {
    fn new(scene_path: &Path) -> Self {
        Self::of_scene(&Scene::load(scene_path).unwrap())
    }

    fn of_scene(scene: &Scene) -> Self {
        Self::sized(scene, egui::vec2(1600.0, 1200.0), None)
    }

    /// A harness whose window is `screen` points, with the shipped fonts,
    /// so that panels are as wide as in the window.
    fn with_screen(scene_path: &Path, screen: egui::Vec2) -> Self {
        Self::sized(&Scene::load(scene_path).unwrap(), screen, Some(ui::fonts()))
    }

    fn sized(scene: &Scene, screen: egui::Vec2, fonts: Option<egui::FontDefinitions>) -> Self {
        let mut sim = Simulation::new(scene, 1);
        sim.world
            .insert_resource(orrery::compare::LoadedScene(scene.clone()));
        sim.update(DT);
        let ctx = egui::Context::default();
        if let Some(fonts) = fonts {
            ctx.set_fonts(fonts);
        }
        ctx.enable_accesskit();
        let mut harness = Self {
            ctx,
            sim,
            time: 0.0,
            screen,
            nodes: Vec::new(),
            texts: Vec::new(),
        };
        // Windows measure themselves on their first frame and show on the
        // next.
        harness.frames(2);
        harness
    }

    /// One window frame: the UI with `events`, then the simulation update
    /// that follows it.
    fn frame(&mut self, events: Vec<egui::Event>) {
        let input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, self.screen)),
            time: Some(self.time),
            events,
            ..Default::default()
        };
        self.time += DT;
        let world = &mut self.sim.world;
        let mut output = self.ctx.run_pass(input, |ctx| ui::show(ctx, world));
        self.nodes = output
            .platform_output
            .accesskit_update
            .take()
            .map(|update| update.nodes)
            .unwrap_or_default();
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
        // There is no renderer to upload the font atlas and table images to.
        output.drop_without_applying_deltas();
        self.sim.update(DT);
    }

    fn frames(&mut self, n: usize) {
        for _ in 0..n {
            self.frame(Vec::new());
        }
    }

    /// The first text the latest frame drew that starts with `start`.
    fn text(&self, start: &str) -> Option<&(String, egui::Rect)> {
        self.texts.iter().find(|(text, _)| text.starts_with(start))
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
        let body = self.body(name);
        let radius = self
            .sim
            .world
            .get::<orrery_systems::body::Radius>(body)
            .unwrap()
            .0;
        self.sim
            .world
            .insert_resource(CameraRig::Body(orrery_systems::camera::BodyView::orbit(
                body,
                3.0 * radius,
            )));
        self.sim
            .world
            .resource_mut::<orrery_systems::clock::Clock>()
            .paused = true;
        self.frames(3);
        body
    }

    /// The first node labelled `label`.
    fn node(&self, label: &str) -> (NodeId, &accesskit::Node) {
        self.node_where(label, |_| true)
    }

    /// The first node labelled `label` that is a `role`, for names that
    /// appear in more than one panel (or as the plain label beside a
    /// slider).
    fn node_as(&self, label: &str, role: Role) -> (NodeId, &accesskit::Node) {
        self.node_where(label, |node| node.role() == role)
    }

    /// The first node labelled `label` (any, if empty) that is `wanted`.
    fn node_where(
        &self,
        label: &str,
        wanted: impl Fn(&accesskit::Node) -> bool,
    ) -> (NodeId, &accesskit::Node) {
        self.nodes
            .iter()
            .find(|(_, node)| (label.is_empty() || name(node) == Some(label)) && wanted(node))
            .map(|(id, node)| (*id, node))
            .unwrap_or_else(|| {
                let labels: Vec<(Role, &str)> = self
                    .nodes
                    .iter()
                    .filter_map(|(_, n)| Some((n.role(), name(n)?)))
                    .collect();
                panic!("no such widget labelled {label:?}; there are {labels:?}")
            })
    }

    /// Opens a panel from the toolbar; a window measures itself on its
    /// first frame and shows its contents from the next, where the dock
    /// places it by the size it measured.
    fn open(&mut self, panel: &str) {
        self.click(panel);
        self.frames(3);
    }

    /// Clicks the widget labelled `label`.
    fn click(&mut self, label: &str) {
        let at = centre(self.node_as(label, Role::Button).1);
        self.click_at(at);
    }

    /// Moves the pointer to `at`, presses and releases, over three frames.
    fn click_at(&mut self, at: egui::Pos2) {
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

    /// Asks the widget labelled `label` to take `value`, as entering a
    /// number does.
    fn set_value(&mut self, label: &str, value: f64) {
        let (label_id, _) = self.node_as(label, Role::Label);
        let (target_node, _) = self.node_where("", |node| {
            node.role() == Role::Slider && node.labelled_by().contains(&label_id)
        });
        self.frame(vec![egui::Event::AccessKitActionRequest(ActionRequest {
            action: Action::SetValue,
            target_tree: TreeId::ROOT,
            target_node,
            data: Some(ActionData::NumericValue(value)),
        })]);
    }

    /// Runs a frame of compare mode's viewports, as the window does.
    fn update_comparison(&mut self) {
        self.sim
            .world
            .resource_mut::<orrery::compare::CompareState>()
            .active()
            .expect("shown while the window is open")
            .update(DT, &[]);
    }

    fn body(&mut self, name: &str) -> Entity {
        let mut names = self.sim.world.query::<(Entity, &Name)>();
        names
            .iter(&self.sim.world)
            .find(|(_, n)| n.as_str() == name)
            .map(|(e, _)| e)
            .unwrap()
    }

    fn focus(&self) -> Option<Entity> {
        self.sim.world.resource::<Camera>().focus
    }

    fn atmosphere(&self, body: Entity) -> Atmosphere {
        *self.sim.world.get::<Atmosphere>(body).unwrap()
    }

    fn texels(&self, body: Entity) -> Vec<f32> {
        let table = self.sim.world.get::<OpticalDepthTable>(body).unwrap();
        table.texels().to_vec()
    }
}

/// What a screen reader calls a node: its label, or a plain label's text.
fn name(node: &accesskit::Node) -> Option<&str> {
    node.label().or(node.value())
}

fn centre(node: &accesskit::Node) -> egui::Pos2 {
    let bounds = node.bounds().unwrap();
    egui::pos2(
        ((bounds.x0 + bounds.x1) / 2.0) as f32,
        ((bounds.y0 + bounds.y1) / 2.0) as f32,
    )
}

#[test]
fn clicking_a_body_flies_the_camera_there() {
    let mut h = Harness::new(Path::new(SCENE));
    let mars = h.body("Mars");
    assert_ne!(h.focus(), Some(mars));
    h.click("Mars");
    let rig = *h.sim.world.resource::<CameraRig>();
    let CameraRig::Flight(flight) = rig else {
        panic!("no flight started: {rig:?}");
    };
    assert_eq!(flight.to.body, mars);
    assert_eq!(h.focus(), Some(mars));
    let mut frames = 0;
    while matches!(h.sim.world.resource::<CameraRig>(), CameraRig::Flight(_)) {
        assert!(
            frames < MAX_FLIGHT_FRAMES,
            "still flying after {frames} frames"
        );
        h.sim.update(DT);
        frames += 1;
    }
    let CameraRig::Body(view) = *h.sim.world.resource::<CameraRig>() else {
        panic!("the flight ended somewhere else");
    };
    assert_eq!(view.body, mars);
    assert_eq!(h.focus(), Some(mars));
    let radius = 3.3895e6;
    let camera = h.sim.world.resource::<Camera>().position;
    let centre = h
        .sim
        .world
        .get::<orrery_systems::body::WorldPosition>(mars)
        .unwrap()
        .0;
    let altitude = (camera - centre).length() - radius;
    assert!((altitude / (2.0 * radius) - 1.0).abs() < 1e-6, "{altitude}");
}

#[test]
fn choosing_a_light_changes_the_selection_and_the_colours() {
    let mut h = Harness::new(Path::new(SCENE));
    let (sun, ember) = (h.body("Sun"), h.body("Ember"));
    let venus = h.focus().unwrap();
    assert_eq!(
        *h.sim.world.resource::<LightSelection>(),
        LightSelection::Star(sun)
    );
    let sky = h.sim.world.get::<Shells>(venus).unwrap().sky.unwrap();
    let colours = |h: &Harness| h.sim.world.get::<VertexColours>(sky).unwrap().clone();
    let before = colours(&h);
    assert_eq!(before.lights.len(), 1);
    assert_eq!(before.lights[0].source, LightSource::Star(sun));

    h.open("Light");
    let at = centre(h.node_as("Ember", Role::RadioButton).1);
    h.click_at(at);
    assert_eq!(
        *h.sim.world.resource::<LightSelection>(),
        LightSelection::Star(ember)
    );
    let after = colours(&h);
    assert_eq!(after.lights.len(), 1);
    assert_eq!(after.lights[0].source, LightSource::Star(ember));
    assert_ne!(after.lights[0].irradiance, before.lights[0].irradiance);
    assert_ne!(*after.lights[0].scattering, *before.lights[0].scattering);

    let at = centre(h.node_as("All stars, summed", Role::RadioButton).1);
    h.click_at(at);
    assert_eq!(
        *h.sim.world.resource::<LightSelection>(),
        LightSelection::AllStars
    );
    assert_eq!(colours(&h).lights.len(), 2);
}

#[test]
fn editing_a_parameter_rebuilds_only_that_bodys_table() {
    let mut h = Harness::new(Path::new(SCENE));
    let venus = h.focus().unwrap();
    let others: Vec<Entity> = ["Earth", "Mars", "Titan", "Oneil"]
        .map(|n| h.body(n))
        .to_vec();
    let tables_before: Vec<Vec<f32>> = others.iter().map(|&b| h.texels(b)).collect();
    let venus_before = h.texels(venus);
    h.open("Atmosphere");
    // Opening the editor writes nothing.
    assert_eq!(h.sim.world.resource::<Timings>().tables_built, 0);

    h.set_value("Rayleigh scale height (m)", 9_000.0);
    assert_eq!(h.atmosphere(venus).rayleigh_scale_height, 9_000.0);
    assert_eq!(h.sim.world.resource::<Timings>().tables_built, 1);
    assert_ne!(h.texels(venus), venus_before);
    for (body, before) in others.iter().zip(&tables_before) {
        assert_eq!(&h.texels(*body), before);
    }
    h.frames(2);
    assert_eq!(h.sim.world.resource::<Timings>().tables_built, 0);
}

#[test]
fn values_outside_their_ranges_are_refused() {
    let mut h = Harness::new(Path::new(SCENE));
    let venus = h.focus().unwrap();
    h.open("Atmosphere");
    h.set_value("Mie asymmetry g (> 0 scatters forward)", 1.5);
    // Clamped to the slider's end, just short of the invalid 1.
    assert_eq!(h.atmosphere(venus).mie_g, 0.999);
    h.set_value("Rayleigh scale height (m)", -500.0);
    // Clamped to the smallest scale height offered, 1 m.
    assert_eq!(h.atmosphere(venus).rayleigh_scale_height, 1.0);
    h.set_value("Rayleigh scale height (m)", f64::NAN);
    let a = h.atmosphere(venus);
    assert!(a.rayleigh_scale_height > 0.0, "{}", a.rayleigh_scale_height);
    a.validate().unwrap();
}

#[test]
fn saving_writes_the_scene_file_that_loads_back_the_same() {
    let dir = std::env::temp_dir().join(format!("orrery-ui-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join("solar_system.ron");
    std::fs::copy(SCENE, &path).unwrap();

    let mut h = Harness::new(&path);
    let venus = h.focus().unwrap();
    h.open("Atmosphere");
    assert!(
        h.node_as("Save", Role::Button).1.is_disabled(),
        "Save without a scene file"
    );
    h.sim.world.insert_resource(AppInfo {
        scene_path: Some(path.clone()),
        ..Default::default()
    });
    h.set_value("Mie asymmetry g (> 0 scatters forward)", 0.5);
    h.set_value("Rayleigh scale height (m)", 12_345.0);
    h.frames(1);
    assert!(!h.node_as("Save", Role::Button).1.is_disabled());
    h.click("Save");
    let said: Vec<&str> = h
        .nodes
        .iter()
        .filter_map(|(_, n)| name(n))
        .filter(|t| t.contains("saved") || t.contains("Saved"))
        .collect();
    assert!(
        said.iter().any(|t| t.starts_with("Saved Venus into")),
        "{said:?}"
    );
    let edited = h.atmosphere(venus);
    assert_eq!(
        (edited.mie_g, edited.rayleigh_scale_height),
        (0.5, 12_345.0)
    );

    let saved = Scene::load(&path).unwrap();
    let spec = saved.bodies.iter().find(|b| b.name == "Venus").unwrap();
    let loaded = spec.atmosphere.unwrap().atmosphere(spec.radius_m as f32);
    assert_eq!(loaded, edited);
    assert!(dir.join("solar_system.ron.bak").exists());

    // Reset goes back to what was saved, which is now the scene's value.
    h.set_value("Mie asymmetry g (> 0 scatters forward)", 0.1);
    h.click("Reset");
    assert_eq!(h.atmosphere(venus), edited);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_surface_section_edits_the_ground_live_and_saves_it() {
    let dir = std::env::temp_dir().join(format!("orrery-ui-surface-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join("solar_system.ron");
    std::fs::copy(SCENE, &path).unwrap();

    let mut h = Harness::new(&path);
    let venus = h.focus().unwrap();
    let spec = |h: &Harness| h.sim.world.get::<SurfaceGenerator>(venus).unwrap().spec;
    let scene_spec = spec(&h);
    h.open("Atmosphere");
    h.sim.world.insert_resource(AppInfo {
        scene_path: Some(path.clone()),
        ..Default::default()
    });
    let header = centre(h.node("Surface").1);
    h.click_at(header);
    h.frames(2);
    h.set_value("contrast", 0.6);
    h.frames(1);
    let edited = spec(&h);
    let SurfaceSpec::Hazy { contrast, .. } = edited else {
        panic!("Venus's ground is {edited:?}");
    };
    assert_eq!(contrast, 0.6, "the edit reaches the component at once");
    assert_ne!(edited, scene_spec);
    h.click("Save surface");
    let saved = Scene::load(&path).unwrap();
    let spec_saved = saved.bodies.iter().find(|b| b.name == "Venus").unwrap();
    assert_eq!(spec_saved.surface, Some(edited));
    // The atmosphere is untouched by the surface's save.
    assert_eq!(
        spec_saved.atmosphere,
        Scene::load(Path::new(SCENE))
            .unwrap()
            .bodies
            .iter()
            .find(|b| b.name == "Venus")
            .unwrap()
            .atmosphere
    );
    h.set_value("contrast", 0.1);
    h.frames(1);
    h.click("Reset surface");
    assert_eq!(spec(&h), edited, "Reset goes back to what was saved");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A save that fails part way, once before the new text is written and
/// once after, with the temporary file and then the backup blocked by a
/// directory in their place: the editor says why, and the scene file is
/// the old one, byte for byte.
#[test]
fn an_interrupted_save_leaves_the_scene_file_as_it_was() {
    let dir = std::env::temp_dir().join(format!("orrery-ui-failed-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join("solar_system.ron");
    std::fs::copy(SCENE, &path).unwrap();
    let original = std::fs::read(&path).unwrap();

    let mut h = Harness::new(&path);
    let venus = h.focus().unwrap();
    h.sim.world.insert_resource(AppInfo {
        scene_path: Some(path.clone()),
        ..Default::default()
    });
    h.open("Atmosphere");
    for (blocked, value) in [
        ("solar_system.ron.saving", 11_000.0),
        ("solar_system.ron.bak", 12_000.0),
    ] {
        let blocker = dir.join(blocked);
        std::fs::create_dir_all(blocker.join("in the way")).unwrap();
        h.set_value("Rayleigh scale height (m)", value);
        h.click("Save");
        let refused = h
            .nodes
            .iter()
            .filter_map(|(_, n)| name(n))
            .find(|t| t.starts_with("Not saved: "))
            .map(str::to_owned);
        assert!(refused.is_some(), "no error shown with {blocked} blocked");
        // The edit is kept, to save again once the way is clear.
        assert!(!h.node_as("Save", Role::Button).1.is_disabled());
        assert_eq!(f64::from(h.atmosphere(venus).rayleigh_scale_height), value);
        assert_eq!(
            std::fs::read(&path).unwrap(),
            original,
            "with {blocked} blocked"
        );
        std::fs::remove_dir_all(&blocker).unwrap();
    }
    // Nothing half-written is left behind.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["solar_system.ron"], "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn f1_toggles_the_help() {
    let mut h = Harness::new(Path::new(SCENE));
    let open = |h: &Harness| h.sim.world.resource::<UiState>().help_open;
    assert!(!open(&h));
    h.frame(tap(egui::Key::F1));
    assert!(open(&h));
    h.frames(2);
    let (_, first) = ui::help::CONTROLS[0];
    h.node(first);
    h.frame(tap(egui::Key::F1));
    assert!(!open(&h));
}

#[test]
fn the_light_panel_sets_the_exposure_within_its_range() {
    let mut h = Harness::new(Path::new(SCENE));
    h.open("Light");
    h.set_value("exposure", 12.5);
    let exposure = |h: &Harness| {
        h.sim
            .world
            .resource::<orrery_systems::camera::Camera>()
            .exposure
    };
    assert_eq!(exposure(&h), 12.5);
    h.set_value("exposure", 1e9);
    assert_eq!(exposure(&h), 200.0);
    h.set_value("exposure", f64::NAN);
    assert!(exposure(&h).is_finite() && exposure(&h) > 0.0);
    // The frame the renderer draws carries it.
    h.frames(1);
    assert_eq!(h.sim.frame().camera.exposure, exposure(&h));
}

/// Frames of [`DT`] in the longest flight, and one to arrive.
const MAX_FLIGHT_FRAMES: usize = (orrery_systems::camera::MAX_FLIGHT_S / DT) as usize + 2;

/// Runs the simulation until the camera's flight ends.
fn arrive(h: &mut Harness) {
    let mut frames = 0;
    while matches!(h.sim.world.resource::<CameraRig>(), CameraRig::Flight(_)) {
        assert!(
            frames < MAX_FLIGHT_FRAMES,
            "still flying after {frames} frames"
        );
        h.sim.update(DT);
        frames += 1;
    }
}

#[test]
fn land_set_the_time_of_day_and_take_off() {
    let mut h = Harness::new(Path::new(SCENE));
    let venus = h.focus().unwrap();
    h.click("Land");
    arrive(&mut h);
    let CameraRig::Body(view) = *h.sim.world.resource::<CameraRig>() else {
        panic!("Land did not put the camera on a body");
    };
    assert!(view.rotates_with_body && view.body == venus);
    let centre = h
        .sim
        .world
        .get::<orrery_systems::body::WorldPosition>(venus)
        .unwrap()
        .0;
    let radius = h
        .sim
        .world
        .get::<orrery_systems::body::Radius>(venus)
        .unwrap()
        .0;
    let altitude = (h.sim.world.resource::<Camera>().position - centre).length() - radius;
    assert!((altitude - 2.0).abs() < 0.01, "landed at {altitude} m");

    // The time panel now offers the time of day; setting it turns the body.
    h.open("Time");
    h.frames(2);
    h.set_value("local solar time (turns the body)", 17.25);
    h.frames(1);
    let hour = orrery_systems::view::solar_hour(&h.sim.world, &view).unwrap();
    assert!(
        (hour - 17.25).abs() < 1e-6,
        "the local solar time is {hour} h"
    );

    h.click("Take off");
    arrive(&mut h);
    let CameraRig::Body(view) = *h.sim.world.resource::<CameraRig>() else {
        panic!("Take off did not return to orbit");
    };
    assert!(!view.rotates_with_body);
    assert!((view.altitude_m / (2.0 * radius) - 1.0).abs() < 1e-6);
}

#[test]
fn follow_off_leaves_the_camera_where_it_is_and_on_picks_the_body_up() {
    let mut h = Harness::new(Path::new(SCENE));
    h.frames(1);
    let at = centre(h.node_as("Follow", Role::CheckBox).1);
    h.click_at(at);
    assert!(matches!(
        h.sim.world.resource::<CameraRig>(),
        CameraRig::Absolute { .. }
    ));
    // Released, the camera stays put while the planet moves on.
    let before = h.sim.world.resource::<Camera>().position;
    h.sim.update(DT);
    assert!((h.sim.world.resource::<Camera>().position - before).length() < 1e-3);
    let at = centre(h.node_as("Follow", Role::CheckBox).1);
    h.click_at(at);
    let CameraRig::Body(view) = *h.sim.world.resource::<CameraRig>() else {
        panic!("Follow did not attach the camera to the body");
    };
    assert_eq!(Some(view.body), h.focus());
    // From now on it keeps its place relative to the body.
    let attached = h.sim.world.resource::<Camera>().position;
    // One frame of the planet's motion (tens of metres) from where it was
    // released, not a jump to some other place.
    assert!(
        (attached - before).length() < 1e3,
        "the camera jumped by {} m",
        (attached - before).length()
    );
    let centre_of = |h: &Harness| {
        let body = h.focus().unwrap();
        h.sim
            .world
            .get::<orrery_systems::body::WorldPosition>(body)
            .unwrap()
            .0
    };
    let offset = attached - centre_of(&h);
    h.sim.update(DT);
    let after = h.sim.world.resource::<Camera>().position - centre_of(&h);
    assert!(
        (after - offset).length() < 1.0,
        "the camera drifted by {} m",
        (after - offset).length()
    );
}

/// Light elevation and pitch (degrees) of each compare viewport's camera,
/// relative to its own body.
fn compare_conditions(h: &Harness) -> Vec<(f64, f64)> {
    use orrery::compare::CompareState;
    use orrery_systems::body::WorldPosition;
    let state = h.sim.world.resource::<CompareState>();
    let comparison = state.comparison.as_ref().expect("a comparison");
    comparison
        .viewports
        .iter()
        .map(|viewport| {
            let world = &viewport.sim.world;
            let camera = *world.resource::<Camera>();
            let centre = world.get::<WorldPosition>(camera.focus.unwrap()).unwrap().0;
            let LightSelection::Star(star) = *world.resource::<LightSelection>() else {
                panic!("not lit by a star");
            };
            let up = (camera.position - centre).normalize();
            let to_light = (world.get::<WorldPosition>(star).unwrap().0 - centre).normalize();
            (
                to_light.dot(up).asin().to_degrees(),
                camera.forward().dot(up).asin().to_degrees(),
            )
        })
        .collect()
}

#[test]
fn compare_controls_apply_live_and_hide_the_main_panels() {
    use orrery::compare::{CompareState, LoadedScene};
    let mut h = Harness::new(Path::new(SCENE));
    let scene = Scene::load(Path::new(SCENE)).unwrap();
    h.sim.world.insert_resource(LoadedScene(scene));
    // The bodies panel is open by default.
    assert!(h.nodes.iter().any(|(_, n)| name(n) == Some("Mars")));
    h.open("Compare");
    h.click("Same view");
    // The panel widens, and the dock moves it to fit.
    h.frames(3);
    assert_eq!(h.sim.world.resource::<CompareState>().error, None);
    // The main view's panels act on a view compare mode hides.
    assert!(
        !h.nodes
            .iter()
            .any(|(_, n)| name(n) == Some("Mars") && n.role() == Role::Button)
    );
    h.set_value("light elevation (°)", 20.0);
    h.set_value("pitch (°)", -5.0);
    // The window runs the viewports' frames; here the test does.
    h.update_comparison();
    let conditions = compare_conditions(&h);
    assert_eq!(conditions.len(), 3);
    for (elevation, pitch) in conditions {
        assert!((elevation - 20.0).abs() < 0.05, "light at {elevation}°");
        assert!((pitch + 5.0).abs() < 0.05, "pitch {pitch}°");
    }
    let same = h.sim.world.resource::<CompareState>().same_view;
    assert_eq!((same.sun_elevation_deg, same.pitch_deg), (20.0, -5.0));
    // Closing the window brings the main view and its panels back.
    h.click("Compare");
    h.frames(2);
    assert!(
        h.sim
            .world
            .resource_mut::<CompareState>()
            .active()
            .is_none()
    );
    assert!(h.nodes.iter().any(|(_, n)| name(n) == Some("Mars")));
}

#[test]
fn a_compare_variant_is_edited_live_and_reset() {
    use orrery::compare::{CompareState, LoadedScene};
    let mut h = Harness::new(Path::new(SCENE));
    h.sim
        .world
        .insert_resource(LoadedScene(Scene::load(Path::new(SCENE)).unwrap()));
    h.open("Compare");
    h.click("Same view");
    // The panel widens, and the dock moves it to fit.
    h.frames(3);
    let shown = |h: &Harness, i: usize| {
        let state = h.sim.world.resource::<CompareState>();
        let viewport = &state.comparison.as_ref().unwrap().viewports[i];
        let world = &viewport.sim.world;
        let body = world.resource::<Camera>().focus.unwrap();
        let table = world
            .get::<OpticalDepthTable>(body)
            .unwrap()
            .texels()
            .to_vec();
        (*world.get::<Atmosphere>(body).unwrap(), table)
    };
    let before: Vec<_> = (0..3).map(|i| shown(&h, i)).collect();
    // The second viewport's Edit button, from the top: Mars. AccessKit
    // lists nodes in no particular order.
    let mut edits: Vec<egui::Pos2> = h
        .nodes
        .iter()
        .filter(|(_, n)| name(n) == Some("Edit"))
        .map(|(_, n)| centre(n))
        .collect();
    edits.sort_by(|a, b| a.y.total_cmp(&b.y));
    let edit = *edits.get(1).expect("an Edit button per viewport");
    h.click_at(edit);
    h.frames(2);
    h.set_value("Mie scale height (m)", 3_000.0);
    h.update_comparison();
    let state = h.sim.world.resource::<CompareState>();
    assert_eq!(state.error, None);
    let variant = state.choices[1].variant.expect("Mars is now a variant");
    assert_eq!(variant.mie_scale_height, 3_000.0);
    let (atmosphere, table) = shown(&h, 1);
    assert_eq!(atmosphere, variant);
    assert_ne!(table, before[1].1, "Mars's table was not rebuilt");
    for i in [0, 2] {
        assert_eq!(shown(&h, i), before[i], "viewport {i} changed");
    }
    // The label names the variant.
    let viewport = &state.comparison.as_ref().unwrap().viewports[1];
    assert!(orrery::compare::split::label(viewport)[0].contains("variant"));

    h.click("Reset");
    h.update_comparison();
    assert_eq!(
        h.sim.world.resource::<CompareState>().choices[1].variant,
        None
    );
    assert_eq!(shown(&h, 1), before[1]);
}

#[test]
fn a_compare_viewport_is_built_without_the_moon() {
    use orrery::compare::{CompareState, LoadedScene, split};
    let mut h = Harness::new(Path::new(SCENE));
    h.sim
        .world
        .insert_resource(LoadedScene(Scene::load(Path::new(SCENE)).unwrap()));
    h.open("Compare");
    // The first viewport's menu: Earth.
    h.click("Without…");
    h.frames(1);
    let moon = centre(h.node_as("Moon", Role::CheckBox).1);
    h.click_at(moon);
    h.click("Same view");
    h.frames(2);
    let state = h.sim.world.resource::<CompareState>();
    assert_eq!(state.error, None);
    assert_eq!(state.choices[0].left_out, ["Moon"]);
    let comparison = state.comparison.as_ref().expect("a comparison");
    let mut has_moon = comparison
        .viewports
        .iter()
        .map(|v| {
            let world = &v.sim.world;
            let mut names = world.try_query::<&Name>().unwrap();
            names.iter(world).any(|n| n.as_str() == "Moon")
        })
        .collect::<Vec<_>>();
    assert!(
        !has_moon.remove(0),
        "the first viewport leaves the Moon out"
    );
    assert!(
        has_moon.into_iter().all(|m| m),
        "only the first leaves it out"
    );
    assert_eq!(split::label(&comparison.viewports[0])[1], "without Moon");
    // Its menu now says so.
    h.node_as("Without Moon", Role::Button);
}

#[test]
fn free_flight_detaches_the_camera_and_the_keys_fly_it() {
    let mut h = Harness::new(Path::new(SCENE));
    h.click("Free flight");
    let CameraRig::Absolute { position_m, .. } = *h.sim.world.resource::<CameraRig>() else {
        panic!("the camera is still on its body");
    };
    // Detached, it stays put while the bodies move on.
    h.frames(3);
    let before = *h.sim.world.resource::<Camera>();
    assert_eq!(before.position, position_m);
    // W held, as the window reports it.
    h.sim
        .world
        .resource_mut::<orrery_systems::camera::CameraInput>()
        .fly = glam::DVec3::Z;
    h.frames(1);
    let moved = h.sim.world.resource::<Camera>().position - before.position;
    assert!(moved.length() > 0.0, "W did not move the camera");
    assert!(
        moved.normalize().dot(before.forward()) > 0.999,
        "moved {moved} rather than forward"
    );
}

#[test]
fn the_custom_lights_pad_points_it_where_it_is_dragged() {
    let mut h = Harness::new(Path::new(SCENE));
    h.open("Light");
    let at = centre(h.node_as("Custom light", Role::RadioButton).1);
    h.click_at(at);
    assert_eq!(
        *h.sim.world.resource::<LightSelection>(),
        LightSelection::Custom
    );
    // The pad makes the panel wider, and the dock moves it to fit.
    h.frames(2);
    // The pad is the one widget of its size, 180 by 90 points.
    let pad = h
        .nodes
        .iter()
        .filter_map(|(_, n)| n.bounds())
        .map(|b| {
            egui::Rect::from_min_max(
                egui::pos2(b.x0 as f32, b.y0 as f32),
                egui::pos2(b.x1 as f32, b.y1 as f32),
            )
        })
        .find(|r| (r.width() - 180.0).abs() < 0.5 && (r.height() - 90.0).abs() < 0.5)
        .expect("the pad");
    // A quarter of the pad's width right of centre is 90 degrees of
    // azimuth (toward +x), and a quarter of its height above the middle
    // 45 degrees of elevation.
    let target = egui::pos2(
        pad.left() + 0.75 * pad.width(),
        pad.center().y - 0.25 * 90.0,
    );
    h.click_at(target);
    let to_light = h
        .sim
        .world
        .resource::<orrery_systems::light::CustomLight>()
        .to_light;
    let expected = glam::DVec3::new(1.0, 1.0, 0.0).normalize();
    assert!(
        to_light.angle_between(expected).to_degrees() < 3.0,
        "the light points along {to_light}"
    );
}

/// Whether the first light's colours of `shell` carry no higher orders
/// (and, on the ground, no skylight), as single scattering has it.
fn scatters_once(world: &World, shell: Entity) -> bool {
    let light = &world.get::<VertexColours>(shell).unwrap().lights[0];
    light.scattering.iter().all(|s| s.multiple == Vec3::ZERO)
        && light.skylight.iter().all(|&s| s == Vec3::ZERO)
}

#[test]
fn the_light_panel_switches_between_single_scattering_and_every_order() {
    let mut h = Harness::new(Path::new(SCENE));
    let venus = h.focus().unwrap();
    let shells = *h.sim.world.get::<Shells>(venus).unwrap();
    let orders = |h: &Harness| h.sim.world.resource::<ScatterSettings>().orders;
    let shells = [shells.ground, shells.sky.unwrap()];
    assert_eq!(orders(&h), Orders::All);
    for shell in shells {
        assert!(!scatters_once(&h.sim.world, shell));
    }
    h.open("Light");
    let at = centre(h.node_as("single", Role::RadioButton).1);
    h.click_at(at);
    assert_eq!(orders(&h), Orders::Single);
    for shell in shells {
        assert!(scatters_once(&h.sim.world, shell));
    }
    let at = centre(h.node_as("all", Role::RadioButton).1);
    h.click_at(at);
    assert_eq!(orders(&h), Orders::All);
    for shell in shells {
        assert!(!scatters_once(&h.sim.world, shell));
    }
}

#[test]
fn compare_shows_single_beside_every_order_and_each_viewport_chooses() {
    use orrery::compare::{CompareState, LoadedScene, split};
    let mut h = Harness::new(Path::new(SCENE));
    h.sim
        .world
        .insert_resource(LoadedScene(Scene::load(Path::new(SCENE)).unwrap()));
    h.open("Compare");
    h.click("Single vs all orders");
    h.frames(2);
    let viewports = |h: &Harness| {
        let state = h.sim.world.resource::<CompareState>();
        assert_eq!(state.error, None);
        let comparison = state.comparison.as_ref().expect("a comparison");
        comparison
            .viewports
            .iter()
            .map(|v| {
                let world = &v.sim.world;
                let sky = world
                    .get::<Shells>(world.resource::<Camera>().focus.unwrap())
                    .unwrap()
                    .sky
                    .unwrap();
                (
                    v.choice.body.clone(),
                    world.resource::<ScatterSettings>().orders,
                    scatters_once(world, sky),
                    split::label(v)[1].clone(),
                )
            })
            .collect::<Vec<_>>()
    };
    // The first viewport's body, Earth, twice.
    assert_eq!(
        viewports(&h),
        [
            (
                "Earth".into(),
                Orders::Single,
                true,
                "single scattering".into()
            ),
            (
                "Earth".into(),
                Orders::All,
                false,
                "every order of scattering".into()
            ),
        ]
    );
    // The second viewport's own choice, live: its row is the lower.
    let single = h
        .nodes
        .iter()
        .filter(|(_, n)| name(n) == Some("single") && n.role() == Role::RadioButton)
        .map(|(_, n)| centre(n))
        .max_by(|a, b| a.y.total_cmp(&b.y))
        .expect("a choice of orders per viewport");
    h.click_at(single);
    h.update_comparison();
    let after = viewports(&h);
    assert_eq!((after[1].1, after[1].2), (Orders::Single, true));
    assert_eq!(
        h.sim.world.resource::<CompareState>().choices[1].orders,
        Orders::Single
    );
}

#[test]
fn next_eclipse_moves_the_clock_to_an_eclipse_of_the_focused_body() {
    use orrery_systems::body::{Radius, WorldPosition};
    use orrery_systems::clock::Clock;
    use orrery_systems::eclipse::{Occluder, visible_fraction};

    let mut h = Harness::new(Path::new(SCENE));
    let (sun, earth, moon) = (h.body("Sun"), h.body("Earth"), h.body("Moon"));
    h.click("Earth");
    arrive(&mut h);
    let before = h.sim.world.resource::<Clock>().time_s;
    h.click("Next eclipse");
    let clock = *h.sim.world.resource::<Clock>();
    assert!(clock.paused, "the clock runs on past the eclipse");
    assert!(
        clock.time_s > before,
        "the clock went from {before} s to {} s",
        clock.time_s
    );
    arrive(&mut h);
    h.frames(1);
    assert_eq!(h.sim.world.resource::<Clock>().time_s, clock.time_s);
    assert_eq!(h.focus(), Some(earth));

    // At the new time some of the Earth's ground sees part of the Sun
    // hidden by the Moon: sampled over a Fibonacci lattice of 20000 points.
    let world = &h.sim.world;
    let at = |body| world.get::<WorldPosition>(body).unwrap().0;
    let radius = |body| world.get::<Radius>(body).unwrap().0;
    let moon_sphere = Occluder {
        centre: at(moon),
        radius: radius(moon),
    };
    let points = 20_000;
    let least_seen = (0..points)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / points as f64;
            let around = i as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let r = (1.0 - y * y).sqrt();
            let up = glam::DVec3::new(r * around.cos(), y, r * around.sin());
            let ground = at(earth) + up * radius(earth) * (1.0 + 1e-9);
            visible_fraction(ground, at(sun), radius(sun), &[moon_sphere])
        })
        .fold(1.0, f64::min);
    assert!(
        least_seen < 0.999,
        "the whole Sun is seen from all the Earth: {least_seen}"
    );

    // Landed in the shadow, the camera itself sees the Sun partly hidden.
    if let CameraRig::Body(view) = *h.sim.world.resource::<CameraRig>()
        && view.rotates_with_body
    {
        let camera = h.sim.world.resource::<Camera>().position;
        let seen = visible_fraction(camera, at(sun), radius(sun), &[moon_sphere]);
        assert!(seen < 1.0, "landed where the Sun is whole");
    }
    let said = h
        .nodes
        .iter()
        .filter_map(|(_, node)| name(node))
        .find(|text| text.contains("eclipse of Sun by Moon, magnitude"));
    assert!(said.is_some(), "the status does not name the eclipse");
}

/// The panels and fixed areas of the latest frame, by name.
fn panel_rects(h: &Harness) -> Vec<(String, egui::Rect)> {
    ui::layout_report(&h.ctx, &h.sim.world)
        .panels
        .into_iter()
        .map(|(name, [l, t, r, b])| {
            (
                name,
                egui::Rect::from_min_max(egui::pos2(l, t), egui::pos2(r, b)),
            )
        })
        .collect()
}

/// Fails if any two of `rects` overlap or one leaves the screen.
fn assert_apart(rects: &[(String, egui::Rect)], screen: egui::Vec2, what: &str) {
    let whole = egui::Rect::from_min_size(egui::Pos2::ZERO, screen);
    for (i, (a, ra)) in rects.iter().enumerate() {
        assert!(
            whole.contains_rect(*ra),
            "{what}: {a} {ra:?} leaves the {screen:?} screen"
        );
        for (b, rb) in &rects[i + 1..] {
            assert!(
                !ra.intersects(*rb),
                "{what}: {a} {ra:?} overlaps {b} {rb:?}"
            );
        }
    }
}

#[test]
fn panels_open_docked_at_the_sides_without_overlap() {
    for screen in [egui::vec2(1280.0, 720.0), egui::vec2(1920.0, 1080.0)] {
        // The middle quarter of the view, which the panels leave clear
        // while they fit at the sides.
        let centre = egui::Rect::from_center_size((screen / 2.0).to_pos2(), screen / 4.0);
        for extra in ["Light", "Atmosphere", "Stats", "Bookmarks"] {
            let mut h = Harness::with_screen(Path::new(SCENE), screen);
            h.open(extra);
            let rects = panel_rects(&h);
            let names: Vec<&str> = rects.iter().map(|(n, _)| n.as_str()).collect();
            for wanted in ["Bodies", "Time", extra, "orrery toolbar"] {
                assert!(names.contains(&wanted), "{wanted} not shown: {names:?}");
            }
            assert_apart(&rects, screen, extra);
            for (name, rect) in rects.iter().filter(|(n, _)| n != "orrery toolbar") {
                assert!(
                    !rect.intersects(centre),
                    "{name} {rect:?} covers the centre {centre:?}"
                );
            }
        }
        // Everything at once still overlaps nothing.
        let mut h = Harness::with_screen(Path::new(SCENE), screen);
        for panel in ["Light", "Atmosphere", "Stats", "Bookmarks"] {
            h.open(panel);
        }
        h.frames(2);
        assert_apart(&panel_rects(&h), screen, "every panel");
    }
}

#[test]
fn closing_a_docked_panel_moves_the_ones_below_it_up() {
    let mut h = Harness::with_screen(Path::new(SCENE), egui::vec2(1280.0, 720.0));
    let top_of = |h: &Harness, name: &str| {
        panel_rects(h)
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(_, r)| r.top())
    };
    let time_top = top_of(&h, "Time").unwrap();
    let bodies_top = top_of(&h, "Bodies").unwrap();
    assert!(time_top > bodies_top);
    h.open("Bodies");
    // A closing window fades out first.
    h.frames(30);
    assert_eq!(top_of(&h, "Bodies"), None);
    assert_eq!(top_of(&h, "Time"), Some(bodies_top));
}

#[test]
fn a_bookmark_is_saved_kept_in_the_settings_and_flown_back_to() {
    let folder = std::env::temp_dir().join(format!("orrery-bookmarks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&folder);
    let path = folder.join(orrery::settings::FILE_NAME);
    let mut h = Harness::new(Path::new(SCENE));
    h.sim
        .world
        .insert_resource(orrery::settings::SettingsFile(path.clone()));
    h.open("Bookmarks");
    // Fly to Mars and keep the view there.
    h.click("Mars");
    arrive(&mut h);
    h.frames(2);
    let mars = h.body("Mars");
    assert_eq!(h.focus(), Some(mars));
    let at_mars = h.sim.world.resource::<Camera>().position
        - h.sim
            .world
            .get::<orrery_systems::body::WorldPosition>(mars)
            .unwrap()
            .0;
    let at = centre(h.node_where("", |n| n.role() == Role::TextInput).1);
    h.click_at(at);
    h.frame(vec![egui::Event::Text("Red planet".into())]);
    h.click("Save view");
    let kept = orrery::settings::Settings::load(&path)
        .unwrap()
        .expect("written at once");
    assert_eq!(kept.bookmarks.len(), 1);
    assert_eq!(kept.bookmarks[0].name, "Red planet");
    assert_eq!(kept.bookmarks[0].view.focus, "Mars");
    // Away to the Earth, then back by the bookmark.
    h.click("Earth");
    arrive(&mut h);
    h.frames(2);
    assert_eq!(h.focus(), Some(h.body("Earth")));
    h.click("Red planet");
    arrive(&mut h);
    h.frames(2);
    assert_eq!(h.focus(), Some(mars));
    let back = h.sim.world.resource::<Camera>().position
        - h.sim
            .world
            .get::<orrery_systems::body::WorldPosition>(mars)
            .unwrap()
            .0;
    assert!((back - at_mars).length() < 1.0, "{back} against {at_mars}");
    h.click("Delete");
    let kept = orrery::settings::Settings::load(&path).unwrap().unwrap();
    assert!(kept.bookmarks.is_empty());
    let _ = std::fs::remove_dir_all(&folder);
}

#[test]
fn the_window_title_says_what_is_in_view() {
    let mut h = Harness::new(Path::new(SCENE));
    h.click("Earth");
    arrive(&mut h);
    h.frames(2);
    assert_eq!(ui::overlay::title(&h.sim.world), "Orrery: Earth, in orbit");
    h.click("Mars");
    h.frame(Vec::new());
    assert_eq!(ui::overlay::title(&h.sim.world), "Orrery: flying to Mars");
    arrive(&mut h);
    h.frames(2);
    h.click("Land");
    arrive(&mut h);
    h.frames(2);
    let CameraRig::Body(view) = *h.sim.world.resource::<CameraRig>() else {
        panic!("landed on Mars")
    };
    let hour = orrery_systems::view::solar_hour(&h.sim.world, &view).unwrap();
    let minutes = (hour * 60.0).floor() as u32;
    assert_eq!(
        ui::overlay::title(&h.sim.world),
        format!(
            "Orrery: Mars, landed, {:02}:{:02} local",
            minutes / 60,
            minutes % 60
        )
    );
}

#[test]
fn f12_and_the_toolbar_ask_the_window_for_a_screenshot() {
    let mut h = Harness::new(Path::new(SCENE));
    h.sim.world.insert_resource(AppInfo::default());
    let asked = |h: &Harness| h.sim.world.resource::<AppInfo>().screenshot_requested;
    assert!(!asked(&h));
    h.frame(vec![egui::Event::Key {
        key: egui::Key::F12,
        physical_key: None,
        pressed: true,
        repeat: false,
        modifiers: egui::Modifiers::NONE,
    }]);
    assert!(asked(&h));
    h.sim.world.resource_mut::<AppInfo>().screenshot_requested = false;
    h.click("Screenshot (F12)");
    assert!(asked(&h));
}

/// A key pressed and released, as egui-winit reports it: egui takes a
/// press of a key it holds down for a repeat.
fn tap(key: egui::Key) -> Vec<egui::Event> {
    [true, false]
        .map(|pressed| egui::Event::Key {
            key,
            physical_key: None,
            pressed,
            repeat: false,
            modifiers: egui::Modifiers::NONE,
        })
        .to_vec()
}

/// Puts the camera in free flight just outside `from`, looking at `at`.
fn look_from(h: &mut Harness, from: &str, at: &str) {
    use orrery_systems::body::{Radius, WorldPosition};
    let (from, at) = (h.body(from), h.body(at));
    let world = &h.sim.world;
    let (centre, target) = (
        world.get::<WorldPosition>(from).unwrap().0,
        world.get::<WorldPosition>(at).unwrap().0,
    );
    let radius = world.get::<Radius>(from).unwrap().0;
    let forward = (target - centre).normalize();
    let position = centre + forward * 3.0 * radius;
    h.sim.world.insert_resource(CameraRig::Absolute {
        position_m: position,
        orientation: orrery_systems::camera::look_rotation(forward, glam::DVec3::Y),
    });
    // The same shape as the harness's screen, so that the labels sit where
    // the renderer draws the bodies.
    h.sim
        .world
        .insert_resource(orrery_systems::camera::Viewport {
            width_px: 1600,
            height_px: 1200,
        });
    h.frames(2);
}

#[test]
fn labels_seen_from_mars_give_way_rather_than_overlap() {
    use orrery::ui::labels::{LabelLayout, Placement};
    let mut h = Harness::new(Path::new(SCENE));
    for (near, far) in [("Earth", "Moon"), ("Saturn", "Titan")] {
        look_from(&mut h, "Mars", near);
        let layout = h.sim.world.resource::<LabelLayout>().clone();
        let find = |name: &str| {
            layout
                .labels
                .iter()
                .find(|l| l.name == name)
                .unwrap_or_else(|| panic!("{name} is not in view: {layout:?}"))
        };
        let (big, small) = (find(near), find(far));
        // So close on screen that two labels 14 points tall and wider than
        // "Moon" would collide if both were drawn above their bodies.
        let apart = big.centre.distance(small.centre);
        assert!(apart < 10.0, "{near} and {far} are {apart} points apart");
        assert!(
            matches!(big.placement, Placement::Label { .. }),
            "{near}: {:?}",
            big.placement
        );
        assert_eq!(small.placement, Placement::Marker, "{far}");

        // No two labels touch, and none lies under a window.
        let rects: Vec<egui::Rect> = layout
            .labels
            .iter()
            .filter_map(|l| match l.placement {
                Placement::Label { rect, .. } => Some(rect),
                _ => None,
            })
            .collect();
        for (i, a) in rects.iter().enumerate() {
            for b in &rects[i + 1..] {
                assert!(!a.intersects(*b), "labels at {a:?} and {b:?} overlap");
            }
        }
        let windows: Vec<egui::Rect> = h
            .nodes
            .iter()
            .filter(|(_, n)| n.role() == Role::Window && name(n).is_some_and(|t| !t.is_empty()))
            .filter_map(|(_, n)| n.bounds())
            .map(|b| {
                egui::Rect::from_min_max(
                    egui::pos2(b.x0 as f32, b.y0 as f32),
                    egui::pos2(b.x1 as f32, b.y1 as f32),
                )
            })
            .collect();
        assert!(
            windows.len() >= 2,
            "the Bodies and Time windows: {windows:?}"
        );
        for rect in &rects {
            for window in &windows {
                assert!(
                    !rect.intersects(*window),
                    "a label at {rect:?} under {window:?}"
                );
            }
        }
    }
    // Switched off, nothing is drawn.
    h.click("Labels");
    h.frames(1);
    assert!(h.sim.world.resource::<LabelLayout>().labels.is_empty());
}

/// Local solar time (hours) and the light's elevation (degrees) where the
/// camera stands on `body`, from the camera's position alone: the hour
/// angle between the camera's and the star's directions round the body's
/// axis, and the star's height over the camera's horizontal.
fn day_at_camera(h: &mut Harness, body: Entity) -> (f64, f64) {
    use orrery_systems::body::{Orientation, WorldPosition};
    let sun = h.body("Sun");
    let world = &h.sim.world;
    let at = |b: Entity| world.get::<WorldPosition>(b).unwrap().0;
    let camera = world.resource::<Camera>().position;
    let up = (camera - at(body)).normalize();
    let to_sun = (at(sun) - camera).normalize();
    let elevation = up.dot(to_sun).asin().to_degrees();
    let frame = world.get::<Orientation>(body).unwrap().0.inverse();
    let (up_b, sun_b) = (frame * up, frame * (at(sun) - at(body)).normalize());
    let hour_angle = up_b.x.atan2(up_b.z) - sun_b.x.atan2(sun_b.z);
    let hour = (12.0 + hour_angle.to_degrees() / 15.0).rem_euclid(24.0);
    (hour, elevation)
}

#[test]
fn land_sets_down_in_the_morning_facing_the_star() {
    let mut h = Harness::new(Path::new(SCENE));
    for name in ["Mars", "Earth", "Venus", "Titan", "Moon"] {
        let body = h.body(name);
        h.click(name);
        h.click("Land");
        arrive(&mut h);
        let CameraRig::Body(view) = *h.sim.world.resource::<CameraRig>() else {
            panic!("Land did not put the camera on {name}");
        };
        assert!(view.rotates_with_body && view.body == body, "{name}");
        let (hour, elevation) = day_at_camera(&mut h, body);
        assert!((hour - 10.0).abs() < 1.0, "{name}: landed at {hour} h");
        assert!(elevation > 0.0, "{name}: the Sun is {elevation} degrees up");
        // Facing it: the Sun is inside the 50 degree view.
        let camera = *h.sim.world.resource::<Camera>();
        let sun = h.body("Sun");
        let to_sun = h
            .sim
            .world
            .get::<orrery_systems::body::WorldPosition>(sun)
            .unwrap()
            .0
            - camera.position;
        let off_axis = camera.forward().angle_between(to_sun).to_degrees();
        assert!(
            off_axis < 25.0,
            "{name}: the Sun is {off_axis} degrees off the view's axis"
        );
        // No word of night.
        assert_eq!(overlay_night(&mut h), None, "{name}");
    }
}

/// The status line's night message, from the overlay drawn on its own
/// context.
fn overlay_night(h: &mut Harness) -> Option<String> {
    h.sim.world.get_resource_or_insert_with(AppInfo::default);
    let ctx = egui::Context::default();
    let mut texts = Vec::new();
    for _ in 0..2 {
        let world = &mut h.sim.world;
        let mut output = ctx.run_pass(egui::RawInput::default(), |ctx| {
            ui::overlay::show(ctx, world)
        });
        output.textures_delta.clear();
        texts = output
            .shapes
            .iter()
            .filter_map(|clipped| match &clipped.shape {
                egui::Shape::Text(text) => Some(text.galley.text().to_owned()),
                _ => None,
            })
            .collect();
    }
    texts.into_iter().find(|t| t.starts_with("night"))
}

#[test]
fn landing_at_night_on_purpose_says_so_and_t_brings_the_morning() {
    let mut h = Harness::new(Path::new(SCENE));
    let mars = h.body("Mars");
    h.click("Mars");
    let exact = centre(
        h.node_as("at this latitude and longitude", Role::CheckBox)
            .1,
    );
    h.click_at(exact);
    assert!(h.sim.world.resource::<UiState>().land_exact);
    h.click("Land");
    arrive(&mut h);
    let (hour, elevation) = day_at_camera(&mut h, mars);
    assert!(elevation < 0.0, "the Sun is up at {hour} h");
    assert_eq!(
        overlay_night(&mut h).as_deref(),
        Some(
            format!("night: {hour:.1} h local time; drag the time of day or press T for morning")
                .as_str()
        )
    );
    h.frame(tap(egui::Key::T));
    let (hour, elevation) = day_at_camera(&mut h, mars);
    assert!((hour - 10.0).abs() < 0.01, "T set {hour} h");
    assert!(elevation > 0.0);
    assert_eq!(overlay_night(&mut h), None);
}

#[test]
fn time_keys_drive_the_clock_unless_a_field_has_the_keyboard() {
    use orrery_systems::clock::Clock;
    let mut h = Harness::new(Path::new(SCENE));
    let clock = |h: &Harness| *h.sim.world.resource::<Clock>();
    assert_eq!((clock(&h).rate, clock(&h).paused), (1.0, false));
    h.frame(tap(egui::Key::Period));
    assert_eq!(clock(&h).rate, 2.0);
    h.frame([tap(egui::Key::Period), tap(egui::Key::Period)].concat());
    assert_eq!(clock(&h).rate, 10.0);
    h.frame(tap(egui::Key::Comma));
    assert_eq!(clock(&h).rate, 5.0);
    h.frame(tap(egui::Key::Slash));
    assert_eq!(clock(&h).rate, -5.0);
    // Reversed, the clock runs back by 5 s each real second.
    let before = clock(&h).time_s;
    h.frames(6);
    let ran = clock(&h).time_s - before;
    assert!((ran + 5.0 * 6.0 * DT).abs() < 1e-6, "ran {ran} s");
    h.frame(tap(egui::Key::Space));
    assert!(clock(&h).paused);
    let paused_at = clock(&h).time_s;
    h.frames(3);
    assert_eq!(clock(&h).time_s, paused_at);
    h.frame(tap(egui::Key::Space));
    assert!(!clock(&h).paused);

    // Typing into the latitude leaves the clock alone.
    let latitude = h
        .nodes
        .iter()
        .find(|(_, n)| n.role() == Role::SpinButton && !n.is_disabled())
        .map(|(_, n)| centre(n))
        .expect("the latitude field");
    h.click_at(latitude);
    h.frame([tap(egui::Key::Space), tap(egui::Key::Period)].concat());
    assert_eq!((clock(&h).rate, clock(&h).paused), (-5.0, false));
}

#[test]
fn the_rate_reaches_ten_million_both_ways() {
    use orrery_systems::clock::Clock;
    let mut h = Harness::new(Path::new(SCENE));
    h.open("Time");
    let rate = |h: &Harness| h.sim.world.resource::<Clock>().rate;
    h.set_value("rate (simulated s per real s)", 1e7);
    assert_eq!(rate(&h), 1e7);
    h.set_value("rate (simulated s per real s)", 1e9);
    assert_eq!(rate(&h), 1e7);
    let reverse = centre(h.node_as("Reverse", Role::CheckBox).1);
    h.click_at(reverse);
    assert_eq!(rate(&h), -1e7);
    // The calendar date is shown.
    h.frames(1);
    assert!(
        h.nodes
            .iter()
            .filter_map(|(_, n)| name(n))
            .any(|t| t.contains(" TT, J2000 ")),
        "no date shown"
    );
}

#[test]
fn a_panel_dragged_out_of_the_dock_stays_where_it_is_put() {
    let mut h = Harness::with_screen(Path::new(SCENE), egui::vec2(1280.0, 720.0));
    let rect_of = |h: &Harness, name: &str| {
        panel_rects(h)
            .into_iter()
            .find(|(n, _)| n == name)
            .map(|(_, r)| r)
            .unwrap()
    };
    let before = rect_of(&h, "Bodies");
    // Drag the title bar 600 points right and 100 down, a step a frame.
    let grip = egui::pos2(before.center().x, before.top() + 12.0);
    let steps = 20;
    let mut events = vec![vec![
        egui::Event::PointerMoved(grip),
        egui::Event::PointerButton {
            pos: grip,
            button: egui::PointerButton::Primary,
            pressed: true,
            modifiers: egui::Modifiers::NONE,
        },
    ]];
    for step in 1..=steps {
        let at = grip + egui::vec2(600.0, 100.0) * step as f32 / steps as f32;
        events.push(vec![egui::Event::PointerMoved(at)]);
    }
    let end = grip + egui::vec2(600.0, 100.0);
    events.push(vec![egui::Event::PointerButton {
        pos: end,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    }]);
    for frame in events {
        h.frame(frame);
    }
    h.frames(5);
    let after = rect_of(&h, "Bodies");
    let moved = after.min - before.min;
    assert!(
        (moved - egui::vec2(600.0, 100.0)).length() < 2.0,
        "moved by {moved:?}"
    );
    let state = h.sim.world.resource::<UiState>();
    assert_eq!(
        state.panel_places,
        vec![("Bodies".to_owned(), [after.min.x, after.min.y])],
        "the settings keep where it went"
    );
    // The panel that was below it takes the top of the side.
    assert_eq!(rect_of(&h, "Time").top(), before.top());
}

/// Enough rocks that finding the first eclipse takes the search several
/// frames even on a fast machine: 200 were found within one.
const ROCKS: usize = 1000;

/// Longer than any of these jobs takes on a loaded machine.
const PATIENCE: Duration = Duration::from_secs(300);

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

/// The bar of a job: its label, a percentage and the time left.
fn is_bar(text: &str, what: &str) -> bool {
    text.starts_with(&format!("{what}: ")) && text.contains(" %, ") && text.ends_with(" left")
}

#[test]
fn an_eclipse_search_shows_its_progress_and_cancel_leaves_the_clock_alone() {
    let mut screen = Harness::of_scene(&rocky_scene(ROCKS));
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
    let scene = rocky_scene(ROCKS);
    let mut screen = Harness::of_scene(&scene);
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
    let mut screen = Harness::new(Path::new(SCENE));
    screen
        .sim
        .world
        .insert_resource(TableBuilds::in_background());
    let titan = screen.focus_paused("Titan");
    screen.sim.world.resource_mut::<UiState>().editor_open = true;
    screen.frames(2);
    let tables = |screen: &Harness| {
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
    use orrery_systems::compare::REFERENCE_BATCH;
    let mut screen = Harness::new(Path::new(SCENE));
    screen.click("Compare");
    screen.frames(2);
    screen.click("Same view");
    screen.frames(2);
    // The whole reference takes under a second here, so on a loaded
    // machine it may end before the click lands; then try again.
    for _ in 0..5 {
        screen.click("Table vs reference (first viewport)");
        screen.frame(Vec::new());
        let (bar, _) = screen
            .text("Brute-force reference")
            .unwrap_or_else(|| panic!("no progress bar among {:?}", screen.texts))
            .clone();
        assert!(is_bar(&bar, "Brute-force reference"), "{bar}");
        let (progress, total) = {
            let state = screen.sim.world.resource::<CompareState>();
            let method = state.method.as_ref().expect("a method comparison");
            (method.job.progress_handle().clone(), method.job.total())
        };
        screen.click("Cancel");
        assert!(
            screen.sim.world.resource::<CompareState>().method.is_none(),
            "the comparison stayed"
        );
        assert!(progress.is_cancelled(), "the reference thread runs on");
        let at_cancel = progress.fraction();
        if at_cancel >= 1.0 {
            continue;
        }
        // Past the batch in hand, it moves no more: still for 2 s, which a
        // running reference never is, however loaded the machine.
        let deadline = Instant::now() + Duration::from_secs(30);
        let (mut stopped_at, mut since) = (at_cancel, Instant::now());
        while since.elapsed() < Duration::from_secs(2) {
            assert!(Instant::now() < deadline, "the reference went on");
            std::thread::sleep(Duration::from_millis(100));
            let now = progress.fraction();
            if now != stopped_at {
                (stopped_at, since) = (now, Instant::now());
            }
        }
        let after = ((stopped_at - at_cancel) * total as f64).round() as usize;
        assert!(
            after <= REFERENCE_BATCH,
            "{after} vertices of {total} after the cancel, more than a batch"
        );
        return;
    }
    panic!("the reference ended before each of 5 clicks on Cancel");
}
