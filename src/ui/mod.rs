//! The egui panels over the 3D view. They keep their own state in ECS
//! resources and act only by reading and editing the world: the camera rig,
//! the clock, the light selection and the atmospheres. The window calls
//! [`show`] once a frame, after the simulation update and before rendering.

mod bodies;
mod bookmarks;
pub mod dock;
mod editor;
pub mod help;
pub mod labels;
mod light;
pub mod orders;
pub mod overlay;
pub(crate) mod progress;
pub mod sliders;
mod stats;
mod surface_editor;
pub mod table_image;
mod time;

use std::path::PathBuf;
use std::sync::Arc;

use bevy_ecs::name::Name;
use bevy_ecs::prelude::*;

pub use editor::EditorState;
pub use surface_editor::SurfaceEditorState;
pub use time::EclipseSearch;

use crate::compare::{self, CompareState};
use crate::settings::{Bookmark, Settings, SettingsError, SettingsFile};
pub use labels::project;
use orrery_systems::view::ViewSpec;

/// What the window knows and the panels show: the window keeps the frame
/// rate and the adapter up to date, and whoever loads the scene sets its
/// path. Without it the panels say "unknown" and cannot save.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct AppInfo {
    /// Frames per second, averaged by the window.
    pub fps: f64,
    /// The graphics adapter's name and backend, e.g. "llvmpipe (Vulkan)".
    pub adapter: String,
    /// The scene file the world was loaded from; `None` for the embedded
    /// default scene, which cannot be saved into.
    pub scene_path: Option<PathBuf>,
    /// The latest news for the status line: a screenshot saved, a settings
    /// file that could not be read.
    pub status: Option<String>,
    /// Set by F12 or the toolbar: the window saves its next frame.
    pub screenshot_requested: bool,
}

/// Which panels are open and what they are set to, kept in the world so
/// that the UI itself holds nothing between frames.
#[derive(Resource)]
pub struct UiState {
    pub bodies_open: bool,
    pub time_open: bool,
    pub light_open: bool,
    pub editor_open: bool,
    pub stats_open: bool,
    pub bookmarks_open: bool,
    pub help_open: bool,
    /// Whether body names are drawn over the view.
    pub labels: bool,
    /// Where Land puts the camera, degrees; the longitude only when
    /// `land_exact`, else Land chooses it for a morning.
    pub land_latitude_deg: f64,
    pub land_longitude_deg: f64,
    pub land_exact: bool,
    /// What the last Land had to change, such as a latitude in polar night.
    pub landing_note: Option<String>,
    /// What the Time panel's last eclipse search found, and one under way.
    pub eclipse_status: EclipseSearch,
    pub editor: EditorState,
    pub surface_editor: SurfaceEditorState,
    /// The saved views, kept in the settings.
    pub bookmarks: Vec<Bookmark>,
    /// The name being typed for the next bookmark.
    pub bookmark_name: String,
    /// Where each panel is, by title, as of the latest frame: top-left
    /// corners in points, for the settings.
    pub panel_places: Vec<(String, [f32; 2])>,
    /// Panel places from the settings, to hand to the dock on the first
    /// frame.
    pub restore_places: Option<Vec<(String, [f32; 2])>>,
}

impl Default for UiState {
    fn default() -> Self {
        Self {
            bodies_open: true,
            time_open: true,
            light_open: false,
            editor_open: false,
            stats_open: false,
            bookmarks_open: false,
            help_open: false,
            labels: true,
            land_latitude_deg: 0.0,
            land_longitude_deg: 0.0,
            land_exact: false,
            landing_note: None,
            eclipse_status: EclipseSearch::default(),
            editor: EditorState::default(),
            surface_editor: SurfaceEditorState::default(),
            bookmarks: Vec::new(),
            bookmark_name: String::new(),
            panel_places: Vec::new(),
            restore_places: None,
        }
    }
}

/// Every panel the dock places, by title.
pub const PANELS: &[&str] = &[
    "Bodies",
    "Time",
    "Light",
    "Atmosphere",
    "Stats",
    "Bookmarks",
    "Compare atmospheres",
];

impl UiState {
    /// Whether the panel titled `title` is open, to read or set; `None`
    /// for a title the toolbar does not open.
    fn panel_open(&mut self, title: &str) -> Option<&mut bool> {
        Some(match title {
            "Bodies" => &mut self.bodies_open,
            "Time" => &mut self.time_open,
            "Light" => &mut self.light_open,
            "Atmosphere" => &mut self.editor_open,
            "Stats" => &mut self.stats_open,
            "Bookmarks" => &mut self.bookmarks_open,
            _ => return None,
        })
    }

    /// What the settings keep of this state and of `world`'s view.
    pub fn settings(&mut self, world: &World) -> Settings {
        let open_panels = PANELS
            .iter()
            .filter(|title| self.panel_open(title).is_some_and(|open| *open))
            .map(|title| (*title).to_owned())
            .collect();
        Settings {
            open_panels,
            panel_places: self.panel_places.clone(),
            labels: self.labels,
            last_view: ViewSpec::capture(world).ok(),
            exposure: world
                .get_resource::<crate::exposure::ExposureControl>()
                .copied(),
            bookmarks: self.bookmarks.clone(),
        }
    }

    /// Takes on what `settings` kept: the open panels, their places, the
    /// labels and the bookmarks. The last view is the caller's to apply.
    pub fn apply_settings(&mut self, settings: &Settings) {
        for title in PANELS {
            if let Some(open) = self.panel_open(title) {
                *open = settings.open_panels.iter().any(|t| t == title);
            }
        }
        self.labels = settings.labels;
        self.bookmarks = settings.bookmarks.clone();
        self.restore_places = Some(settings.panel_places.clone());
    }
}

/// Writes the settings of `state` and `world` to the world's settings
/// file, if it has one.
pub(crate) fn save_settings(state: &mut UiState, world: &World) -> Result<(), SettingsError> {
    match world.get_resource::<SettingsFile>() {
        Some(SettingsFile(path)) => state.settings(world).save(path),
        None => Ok(()),
    }
}

/// Lets go of every texture the UI made, after the window's renderer was
/// made anew, so that the next frame makes them again.
pub fn forget_textures(world: &mut World) {
    if let Some(mut state) = world.get_resource_mut::<UiState>() {
        state.editor.forget_textures();
    }
    if let Some(mut state) = world.get_resource_mut::<CompareState>() {
        state.forget_textures();
    }
}

/// Builds every panel for this frame from `world`, and applies what the
/// user did to it.
pub fn show(ctx: &egui::Context, world: &mut World) {
    world.get_resource_or_insert_with(UiState::default);
    world.resource_scope(|world, mut state: Mut<UiState>| {
        let state = &mut *state;
        if let Some(places) = state.restore_places.take() {
            dock::restore(ctx, &places);
        }
        help::handle_keys(ctx, state);
        let screenshot = ctx.input(|i| i.key_pressed(egui::Key::F12));
        let mut compare = world.get_resource_or_insert_with(CompareState::default);
        let comparing = compare.shown().is_some();
        let clicked = toolbar(ctx, state, &mut compare.open, comparing);
        if (screenshot || clicked.screenshot)
            && let Some(mut info) = world.get_resource_mut::<AppInfo>()
        {
            info.screenshot_requested = true;
        }
        if clicked.reset_layout {
            dock::reset(ctx);
        }
        // The main view's panels act on the main view, which compare mode
        // hides; they come back with it.
        if !comparing {
            labels::draw(ctx, world, state.labels);
            time::handle_keys(ctx, world);
            bodies::window(ctx, world, state);
            time::window(ctx, world, state);
            light::window(ctx, world, &mut state.light_open);
            editor::window(ctx, world, state);
            bookmarks::window(ctx, world, state);
        }
        stats::window(ctx, world, &mut state.stats_open);
        help::window(ctx, &mut state.help_open);
        compare::show(ctx, world);
        state.panel_places = dock::places(ctx, PANELS);
    });
}

/// The rectangles of the panels and labels of `ctx`'s latest pass.
pub fn layout_report(ctx: &egui::Context, world: &World) -> dock::LayoutReport {
    let titles: Vec<&str> = PANELS.iter().copied().chain(["Help"]).collect();
    let mut report = dock::LayoutReport::panels(ctx, &titles);
    // A layout of an earlier pass is no longer on the screen.
    let latest = ctx.cumulative_pass_nr().saturating_sub(1);
    if let Some(layout) = world
        .get_resource::<labels::LabelLayout>()
        .filter(|layout| layout.pass >= latest)
    {
        report.labels = layout
            .labels
            .iter()
            .filter_map(|label| match label.placement {
                labels::Placement::Label { rect, .. } => Some((
                    label.name.clone(),
                    [rect.left(), rect.top(), rect.right(), rect.bottom()],
                )),
                _ => None,
            })
            .collect();
    }
    report
}

/// The toolbar's buttons that act once rather than toggle a panel.
#[derive(Clone, Copy, Debug, Default)]
struct ToolbarClicks {
    screenshot: bool,
    reset_layout: bool,
}

/// The row of toggles that opens and closes the panels, and the buttons
/// beside them; the main view's panels are greyed out while `comparing`
/// hides that view.
fn toolbar(
    ctx: &egui::Context,
    state: &mut UiState,
    compare_open: &mut bool,
    comparing: bool,
) -> ToolbarClicks {
    let mut clicks = ToolbarClicks::default();
    egui::Area::new(egui::Id::unique(dock::FIXED_AREAS[0]))
        .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 4.0))
        .show(ctx, |ui| {
            egui::Frame::popup(ui.style()).show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.add_enabled_ui(!comparing, |ui| {
                        ui.toggle_value(&mut state.bodies_open, "Bodies");
                        ui.toggle_value(&mut state.time_open, "Time");
                        ui.toggle_value(&mut state.light_open, "Light");
                        ui.toggle_value(&mut state.editor_open, "Atmosphere");
                        ui.toggle_value(&mut state.bookmarks_open, "Bookmarks");
                    });
                    ui.toggle_value(&mut state.stats_open, "Stats");
                    ui.toggle_value(compare_open, "Compare");
                    ui.add_enabled_ui(!comparing, |ui| {
                        ui.toggle_value(&mut state.labels, "Labels");
                    });
                    ui.toggle_value(&mut state.help_open, "Help (F1)");
                    clicks.screenshot = ui
                        .button("Screenshot (F12)")
                        .on_hover_text(
                            "save the view as a PNG, and beside it the view file that \
                             `orrery render --view` redraws it from",
                        )
                        .clicked();
                    clicks.reset_layout = ui
                        .button("Tidy panels")
                        .on_hover_text("dock every panel down the sides again")
                        .clicked();
                });
            });
        });
    clicks
}

/// The display name of `entity`, or a placeholder for one without a name.
fn name_of(world: &World, entity: Entity) -> String {
    world
        .get::<Name>(entity)
        .map_or_else(|| format!("{entity}"), |n| n.as_str().to_owned())
}

/// The body the camera is attached to, if any.
fn focus(world: &World) -> Option<Entity> {
    world
        .get_resource::<orrery_systems::camera::Camera>()
        .and_then(|c| c.focus)
}

/// egui's usual fonts: Ubuntu Light for text, Hack for code.
pub fn fonts() -> egui::FontDefinitions {
    let mut fonts = egui::FontDefinitions::empty();
    for (name, bytes) in [
        ("Ubuntu-Light", epaint_default_fonts::UBUNTU_LIGHT),
        ("Hack", epaint_default_fonts::HACK_REGULAR),
    ] {
        fonts.font_data.insert(
            name.to_owned(),
            Arc::new(egui::FontData::from_static(bytes)),
        );
    }
    let family = |names: &[&str]| names.iter().map(|&name| name.to_owned()).collect();
    fonts.families.insert(
        egui::FontFamily::Proportional,
        family(&["Ubuntu-Light", "Hack"]),
    );
    fonts.families.insert(
        egui::FontFamily::Monospace,
        family(&["Hack", "Ubuntu-Light"]),
    );
    fonts
}
