mod accuracy;
mod cli;

use std::io::{self, Write};
use std::process::ExitCode;
use std::time::Instant;

use bevy_ecs::name::Name;
use bevy_ecs::world::World;
use orrery::assets::{DEFAULT_SCENE, DEFAULT_VIEW};
use orrery::compare::{CompareState, LoadedScene};
use orrery::exposure::ExposureMode;
use orrery::gpu::{self, Gpu};
use orrery::offscreen::Headless;
use orrery::offscreen::screenshot;
use orrery::settings::{self, Settings, SettingsFile};
use orrery::ui::overlay;
use orrery::ui::table_image;
use orrery::ui::{self, AppInfo, UiState};
use orrery::window::hooks::Hooks;
use orrery::window::{self, AppError};
use orrery_systems::atmosphere::OpticalDepthTable;
use orrery_systems::compare::ViewportChoice;
use orrery_systems::eclipse::{EclipseEvent, Ephemeris, SEARCH_SPAN_S, find_eclipses};
use orrery_systems::scene::{Scene, SceneError};
use orrery_systems::simulation::Simulation;
use orrery_systems::tables::{Orders, ScatterSettings};
use orrery_systems::view::ViewSpec;

use cli::{
    Command, CompareEntry, EclipseOptions, ParseError, RenderOptions, TableOptions, WindowOptions,
};

/// How a run can fail; the two kinds exit differently so that scripts can
/// tell a mistyped command from a full disk.
enum Failure {
    /// The command line asked for something impossible (exit status 2).
    Usage(String),
    /// A sound request that could not be carried out (exit status 1).
    Run(String),
    /// The GPU device was lost while the window ran (exit status 2).
    DeviceLost(String),
}

fn main() -> ExitCode {
    let result = match cli::parse(std::env::args_os().skip(1)) {
        Ok(command) => run(command),
        Err(ParseError::Invalid(message)) => Err(Failure::Usage(message)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Usage(message)) => {
            eprintln!("orrery: {message}; see `orrery --help`");
            ExitCode::from(2)
        }
        Err(Failure::Run(message)) => {
            eprintln!("orrery: {message}");
            ExitCode::FAILURE
        }
        Err(Failure::DeviceLost(message)) => {
            eprintln!("orrery: {message}");
            ExitCode::from(2)
        }
    }
}

fn run(command: Command) -> Result<(), Failure> {
    match command {
        Command::Help => print(&cli::usage()),
        Command::Window(options) => window(&options),
        Command::Table(options) => table(&options),
        Command::Accuracy { directions } => accuracy::report(directions, &mut io::stdout().lock())
            .map_err(|e| Failure::Run(format!("accuracy: {e}"))),
        Command::Render(options) => render(&options),
        Command::Eclipses(options) => eclipses(&options),
    }
}

fn eclipses(options: &EclipseOptions) -> Result<(), Failure> {
    let scene = match &options.scene {
        Some(path) => Scene::load(path),
        None => Scene::parse(DEFAULT_SCENE.0, DEFAULT_SCENE.1),
    }
    .map_err(|e| Failure::Run(e.to_string()))?;
    // The search needs only orbits and spins: no meshes to speak of.
    let mut sim = Simulation::new(&scene, 0);
    let focus = sim
        .body_named(&options.body)
        .map_err(|e| Failure::Usage(format!("`--body`: {e}")))?;
    let ephemeris = Ephemeris::from_world(&sim.world);
    let events = find_eclipses(
        &ephemeris,
        focus,
        options.from_s,
        SEARCH_SPAN_S,
        options.count,
    );
    let name = |body| {
        sim.world
            .get::<Name>(body)
            .map_or_else(|| format!("{body}"), |n| n.as_str().to_owned())
    };
    let lines: String = events
        .iter()
        .map(|event| eclipse_line(event, &name(event.star), &name(event.occluder)))
        .collect();
    print(&lines)?;
    if events.len() < options.count {
        eprintln!(
            "orrery: {} of the {} eclipses asked for are seen from {} within {} years after {} s",
            events.len(),
            options.count,
            options.body,
            SEARCH_SPAN_S / (365.25 * 86_400.0),
            options.from_s
        );
    }
    Ok(())
}

/// One eclipse as `orrery eclipses` prints it, newline included.
fn eclipse_line(event: &EclipseEvent, star: &str, occluder: &str) -> String {
    let ground = event.ground;
    format!(
        "{kind} eclipse of {star} by {occluder}: start {start:.1} s, greatest {greatest:.1} s, \
         end {end:.1} s, magnitude {magnitude:.4}, ground {latitude:.3} deg N {longitude:.3} deg E, \
         {star} {elevation:.1} deg high{central}\n",
        kind = event.kind,
        start = event.start_s,
        greatest = event.greatest_s,
        end = event.end_s,
        magnitude = event.magnitude,
        latitude = ground.latitude_rad.to_degrees(),
        longitude = ground.longitude_rad.to_degrees(),
        elevation = ground.star_elevation_rad.to_degrees(),
        central = if ground.central {
            ", under the shadow axis"
        } else {
            ""
        },
    )
}

fn render(options: &RenderOptions) -> Result<(), Failure> {
    let scene = match &options.scene {
        Some(path) => Scene::load(path),
        None => Scene::parse(DEFAULT_SCENE.0, DEFAULT_SCENE.1),
    }
    .map_err(|e| Failure::Run(e.to_string()))?;
    let view = ViewSpec::load(&options.view).map_err(|e| Failure::Run(e.to_string()))?;
    let gpu = Gpu::new(gpu::instance(), None).map_err(|e| Failure::Run(e.to_string()))?;
    let adapter = gpu.describe();
    let mut headless = Headless::new(gpu).map_err(|e| Failure::Run(e.to_string()))?;
    let start = Instant::now();
    let size = (options.width, options.height);
    let image = screenshot::render_view(
        &mut headless,
        &scene,
        &view,
        size,
        screenshot::SUBDIVISIONS,
        options.orders,
    )
    .map_err(|e| Failure::Run(format!("{}: {e}", options.view.display())))?;
    let seconds = start.elapsed().as_secs_f64();
    image
        .write_png(&options.out)
        .map_err(|e| Failure::Run(e.to_string()))?;
    print(&format!(
        "wrote {}: {}x{} px on {adapter} in {seconds:.2} s\n",
        options.out.display(),
        image.width,
        image.height,
    ))
}

fn table(options: &TableOptions) -> Result<(), Failure> {
    let atmosphere = options.preset.atmosphere();
    let start = Instant::now();
    let table =
        OpticalDepthTable::with_size(&atmosphere, options.width, options.height, options.layout)
            .map_err(|e| {
                let size = format!("{}x{}", options.width, options.height);
                Failure::Usage(format!("cannot use `--size {size}`: {e}"))
            })?;
    let build_ms = start.elapsed().as_secs_f64() * 1e3;
    let image = table_image::channel_strip(&table, &atmosphere);
    let path = options.out.display();
    table_image::write_png(&image, &options.out)
        .map_err(|e| Failure::Run(format!("cannot write `{path}`: {e}")))?;
    print(&format!(
        "wrote {path}: {}x{} px, channels 0-3 of the {} {}x{} {} table, built in {build_ms:.1} ms\n",
        image.width,
        image.height,
        options.preset.name(),
        table.width(),
        table.height(),
        cli::layout_name(table.layout()),
    ))
}

fn window(options: &WindowOptions) -> Result<(), Failure> {
    let file_error = |e: SceneError| Failure::Run(e.to_string());
    let scene = match &options.scene {
        Some(path) => Scene::load(path),
        None => Scene::parse(DEFAULT_SCENE.0, DEFAULT_SCENE.1),
    }
    .map_err(file_error)?;
    // A scripted run (--frames) leaves the user's settings alone unless
    // told where to keep its own.
    let settings_path =
        if options.frames.is_none() || std::env::var_os(settings::CONFIG_DIR_VARIABLE).is_some() {
            settings::default_path()
        } else {
            None
        };
    let (kept, settings_news) = match settings_path.as_deref().map(Settings::load) {
        Some(Ok(kept)) => (kept, None),
        Some(Err(error)) => {
            // Said once, here and on the status line; the damaged file has
            // been set aside, so the next save loses nothing.
            let _ = writeln!(io::stderr(), "orrery: {error}");
            (None, Some(error.to_string()))
        }
        None => (None, None),
    };
    let mut view = match (
        &options.view,
        kept.as_ref().and_then(|k| k.last_view.clone()),
    ) {
        (Some(path), _) => ViewSpec::load(path).map_err(file_error)?,
        (None, Some(last)) => last,
        (None, None) => ViewSpec::parse(DEFAULT_VIEW.0, DEFAULT_VIEW.1).map_err(file_error)?,
    };
    if let Some(exposure) = options.exposure {
        view.exposure = exposure;
    }
    let orders = options.orders.unwrap_or_default();
    let mut sim = Simulation::with_default_meshes(&scene);
    sim.world.resource_mut::<ScatterSettings>().orders = orders;
    let mut news = settings_news;
    if let Err(error) = view.apply(&mut sim) {
        // The last view may be of another scene; the default one is not.
        if options.view.is_some() || kept.is_none() {
            return Err(Failure::Run(format!("cannot apply the view: {error}")));
        }
        news = Some(format!("cannot go back to the last view ({error})"));
        ViewSpec::parse(DEFAULT_VIEW.0, DEFAULT_VIEW.1)
            .map_err(file_error)?
            .apply(&mut sim)
            .map_err(|e| Failure::Run(format!("cannot apply the view: {e}")))?;
    }
    // The exposure as the last run left it, or for what the window shows; a
    // view file's exposure, and `--exposure`, are manual.
    let mut control = kept.as_ref().and_then(|k| k.exposure).unwrap_or_default();
    if options.view.is_some() || options.exposure.is_some() {
        control.mode = ExposureMode::Manual;
    }
    sim.world.insert_resource(control);
    let mut ui_state = UiState::default();
    if let Some(kept) = &kept {
        ui_state.apply_settings(kept);
    }
    sim.world.insert_resource(ui_state);
    if let Some(path) = &settings_path {
        sim.world.insert_resource(SettingsFile(path.clone()));
    }
    let size = match options.size {
        Some((width, height)) => Some(window_size(width, height)?),
        None => None,
    };
    let app_options = window::Options {
        frames: options.frames,
        screenshot: options.screenshot.clone(),
        size,
        layout_report: options.layout_report.clone(),
        gpu_report: options.gpu_report.clone(),
        hooks: Hooks::from_env().map_err(|e| Failure::Usage(e.to_string()))?,
    };
    if let Some(entries) = &options.compare {
        // Only a view asked for places compare mode; the default one is the
        // main view's alone.
        let placed_by = options.view.as_ref().map(|_| &view);
        sim.world.insert_resource(compare_mode(
            &scene,
            entries,
            orders,
            options.exposure,
            placed_by,
        )?);
    }
    sim.world.insert_resource(LoadedScene(scene));
    sim.world.insert_resource(AppInfo {
        scene_path: options.scene.clone(),
        status: news,
        ..AppInfo::default()
    });
    let panels = |ctx: &egui::Context, world: &mut World| {
        overlay::show(ctx, world);
        ui::show(ctx, world);
    };
    window::run(sim, app_options, panels).map_err(|error| match error {
        AppError::DeviceLost(_) => Failure::DeviceLost(error.to_string()),
        _ => Failure::Run(error.to_string()),
    })
}

/// The window's size from `--size`, within what a window can be.
fn window_size(width: usize, height: usize) -> Result<(u32, u32), Failure> {
    const MAX_SIDE: usize = 16_384;
    if (1..=MAX_SIDE).contains(&width) && (1..=MAX_SIDE).contains(&height) {
        Ok((width as u32, height as u32))
    } else {
        Err(Failure::Usage(format!(
            "`--size {width}x{height}`: each side must be 1 to {MAX_SIDE} pixels"
        )))
    }
}

/// Compare mode open on `entries`, each drawing `orders`, placed by `view`
/// or under the default same view with `exposure` if given; each name is the scene's own spelling
/// of it, whatever its case on the command line.
fn compare_mode(
    scene: &Scene,
    entries: &[CompareEntry],
    orders: Orders,
    exposure: Option<f32>,
    view: Option<&ViewSpec>,
) -> Result<CompareState, Failure> {
    let named = |wanted: &str, stars: bool| {
        scene
            .bodies
            .iter()
            .find(|b| b.name.eq_ignore_ascii_case(wanted))
            .map(|b| b.name.as_str())
            .ok_or_else(|| {
                let known: Vec<&str> = scene
                    .bodies
                    .iter()
                    .filter(|b| stars || b.star.is_none())
                    .map(|b| b.name.as_str())
                    .collect();
                Failure::Usage(format!(
                    "`--compare`: the scene has no body named `{wanted}`; it has {}",
                    known.join(", ")
                ))
            })
    };
    let choices = entries
        .iter()
        .map(|entry| {
            let without = entry
                .without
                .iter()
                .map(|name| named(name, true))
                .collect::<Result<Vec<&str>, Failure>>()?;
            let choice = ViewportChoice {
                orders,
                ..ViewportChoice::of(named(&entry.body, false)?)
            };
            Ok(choice.without(&without))
        })
        .collect::<Result<Vec<ViewportChoice>, Failure>>()?;
    let mut state = CompareState::with_choices(choices);
    state.open = true;
    if let Some(exposure) = exposure {
        state.same_view.exposure = exposure;
    }
    state.apply_at(scene, view);
    match state.error.take() {
        Some(error) => Err(Failure::Usage(format!("`--compare`: {error}"))),
        None => Ok(state),
    }
}

/// `print!` without its panic when stdout is closed (e.g. piped to `head`).
fn print(text: &str) -> Result<(), Failure> {
    io::stdout()
        .lock()
        .write_all(text.as_bytes())
        .map_err(|e| Failure::Run(format!("cannot write to standard output: {e}")))
}
