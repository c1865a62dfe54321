//! Each body's own lookup tables, the optical depths' and the higher
//! orders of scattering's, rebuilt when its atmosphere, its ground's albedo
//! or the table settings change: within the frame, or on a background
//! thread while the old tables stay in use (see [`TableBuilds`]).

use std::collections::HashMap;
use std::sync::OnceLock;
use std::task::Poll;
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use glam::Vec3;
use rayon::prelude::*;

use crate::atmosphere::{
    Atmosphere, AtmosphereError, DEFAULT_SAMPLES, InstructionSet, MultipleScatteringTable,
    OpticalDepthTable, TableLayout,
};
use crate::body::Surface;
use crate::progress::{Job, Progress};
use crate::timings::Timings;

/// Which orders of scattering the vertex colours carry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Orders {
    /// Light scattered once, as O'Neil's method has it.
    Single,
    /// Every order, and the sky's light on the ground.
    #[default]
    All,
}

impl Orders {
    /// The name the command line and the interface use.
    pub fn name(self) -> &'static str {
        match self {
            Orders::Single => "single",
            Orders::All => "all",
        }
    }
}

impl std::str::FromStr for Orders {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "single" => Ok(Orders::Single),
            "all" => Ok(Orders::All),
            other => Err(format!("orders must be `single` or `all`, not `{other}`")),
        }
    }
}

/// How vertex colours are computed.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScatterSettings {
    /// Samples along each view ray.
    pub samples: u32,
    /// Lookup table size, texels: heights × angles.
    pub table_width: usize,
    pub table_height: usize,
    pub table_layout: TableLayout,
    /// Which orders of scattering the colours carry.
    pub orders: Orders,
}

impl Default for ScatterSettings {
    fn default() -> Self {
        Self {
            samples: DEFAULT_SAMPLES,
            table_width: 256,
            table_height: 256,
            table_layout: TableLayout::Horizon,
            orders: Orders::All,
        }
    }
}

/// What the tables are built with, of the [`ScatterSettings`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TableSettings {
    width: usize,
    height: usize,
    layout: TableLayout,
}

impl TableSettings {
    fn of(settings: &ScatterSettings) -> Self {
        Self {
            width: settings.table_width,
            height: settings.table_height,
            layout: settings.table_layout,
        }
    }
}

/// Why a body has no table: its atmosphere or the settings were refused.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct TableError(pub AtmosphereError);

/// The ground's albedo that a body without a [`Surface`] reflects into its
/// sky: black, so that its sky is what its air alone scatters.
const NO_SURFACE_ALBEDO: Vec3 = Vec3::ZERO;

/// The optical depths' share of a rebuild's time, for its progress; the
/// higher orders take the rest (a 256 × 256 table against the orders'
/// iterative solve).
const OPTICAL_DEPTH_SHARE: f64 = 0.1;

/// Both of a body's tables, or why its atmosphere has none.
type Built = Result<(OpticalDepthTable, MultipleScatteringTable), AtmosphereError>;

/// How table rebuilds run, and those under way.
///
/// Within the frame by default, so that the frame after an edit draws with
/// the new tables, as a command-line render or a test wants. With
/// `background` set, as a window wants, a body that has tables rebuilds
/// them on another thread and keeps drawing with the old ones until the
/// new are ready. A later edit cancels a rebuild under way and waits for
/// it to stop, so that the latest wins and a dragged slider keeps no more
/// than one thread per body busy. A body's first tables are always built
/// within the frame, since there is nothing to draw it with meanwhile.
#[derive(Resource, Default)]
pub struct TableBuilds {
    pub background: bool,
    running: HashMap<Entity, Rebuild>,
}

/// One body's rebuild in the background.
struct Rebuild {
    /// The thread under way; its result is `None` if it was cancelled.
    job: Job<Option<Built>>,
    /// The latest edit, with the progress shown for it, to build once
    /// `job`, cancelled, has stopped.
    next: Option<(TableRequest, Progress)>,
}

/// What a body's tables are to be built from.
#[derive(Clone, Copy)]
struct TableRequest {
    atmosphere: Atmosphere,
    albedo: Vec3,
    settings: TableSettings,
}

impl Rebuild {
    /// The progress of the latest edit's tables.
    fn progress(&self) -> &Progress {
        self.next
            .as_ref()
            .map_or_else(|| self.job.progress(), |(_, progress)| progress)
    }
}

impl TableBuilds {
    /// Rebuilds on background threads.
    pub fn in_background() -> Self {
        Self {
            background: true,
            running: HashMap::new(),
        }
    }

    /// The progress of `body`'s rebuild under way, if one is: of its
    /// latest edit's.
    pub fn progress(&self, body: Entity) -> Option<&Progress> {
        self.running.get(&body).map(Rebuild::progress)
    }

    /// Every rebuild under way, by body.
    pub fn running(&self) -> impl Iterator<Item = (Entity, &Progress)> {
        self.running
            .iter()
            .map(|(&body, rebuild)| (body, rebuild.progress()))
    }

    /// Rebuilds `body`'s tables from `request` in the background: now, or
    /// once the rebuild under way, cancelled, has stopped.
    fn request(&mut self, body: Entity, request: TableRequest) {
        match self.running.get_mut(&body) {
            Some(rebuild) => {
                rebuild.job.progress().cancel();
                rebuild.next = Some((request, Progress::new()));
            }
            None => {
                let job = start_rebuild(request, Progress::new());
                self.running.insert(body, Rebuild { job, next: None });
            }
        }
    }

    /// Stops `body`'s rebuild under way, if any: its thread ends at its
    /// next check, and its tables are thrown away.
    fn stop(&mut self, body: Entity) {
        // Dropping the job cancels it.
        self.running.remove(&body);
    }

    /// The rebuilds that have ended and are the latest of their bodies,
    /// with how long each took; those superseded start their successors.
    /// One that panicked leaves the old tables in use.
    fn take_finished(&mut self) -> Vec<(Entity, Built, Duration)> {
        let mut finished = Vec::new();
        self.running.retain(|&body, rebuild| {
            let Poll::Ready(built) = rebuild.job.poll() else {
                return true;
            };
            match rebuild.next.take() {
                Some((request, progress)) => {
                    rebuild.job = start_rebuild(request, progress);
                    true
                }
                None => {
                    if let Some(Some(built)) = built {
                        finished.push((body, built, rebuild.job.progress().elapsed()));
                    }
                    false
                }
            }
        });
        finished
    }
}

/// Starts building the tables of `request` on a thread of its own,
/// reporting on `progress`.
fn start_rebuild(request: TableRequest, progress: Progress) -> Job<Option<Built>> {
    // The thread runs with the instruction set this one would have.
    let instructions = InstructionSet::current();
    Job::spawn_with(progress, move |progress| {
        let TableRequest {
            atmosphere,
            albedo,
            settings,
        } = request;
        let build = || instructions.limit(|| build_tables(&atmosphere, albedo, settings, progress));
        match background_pool() {
            Some(pool) => pool.install(build),
            None => build(),
        }
    })
}

/// The threads background rebuilds run their parallel loops on, apart from
/// the global pool that the frame's vertex colours use, which would
/// otherwise queue behind a rebuild's rows; `None` if it could not be made,
/// and then they share the global pool.
fn background_pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();
    POOL.get_or_init(|| {
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("orrery tables {i}"))
            .build()
            .ok()
    })
    .as_ref()
}

/// Both tables of `atmosphere` over a ground of `albedo`, saying on
/// `progress` how far it has got; `None` if cancelled on `progress`
/// before it finished.
fn build_tables(
    atmosphere: &Atmosphere,
    albedo: Vec3,
    settings: TableSettings,
    progress: &Progress,
) -> Option<Built> {
    let table = OpticalDepthTable::with_size_and_progress(
        atmosphere,
        settings.width,
        settings.height,
        settings.layout,
        &progress.part(0.0, OPTICAL_DEPTH_SHARE),
    );
    let table = match table {
        Ok(table) if !progress.is_cancelled() => table,
        Ok(_) => return None,
        Err(error) => return Some(Err(error)),
    };
    let higher_orders = MultipleScatteringTable::with_progress(
        atmosphere,
        albedo,
        &progress.part(OPTICAL_DEPTH_SHARE, 1.0),
    );
    (!progress.is_cancelled()).then(|| higher_orders.map(|ms| (table, ms)))
}

/// What [`rebuild_lookup_tables`] reads of each body with an atmosphere:
/// whether its atmosphere or surface changed, and whether it has tables.
type TableInputs = (
    Entity,
    Ref<'static, Atmosphere>,
    Option<Ref<'static, Surface>>,
    Has<OpticalDepthTable>,
);

/// Builds the tables of every body whose `Atmosphere` or `Surface` changed
/// (which includes newly spawned ones), or of every body when the table
/// settings change; within the frame or in the background, as
/// [`TableBuilds`] says, and puts in place those finished in the
/// background.
pub fn rebuild_lookup_tables(
    mut commands: Commands,
    settings: Res<ScatterSettings>,
    all: Query<TableInputs>,
    mut built_for: Local<Option<TableSettings>>,
    mut builds: ResMut<TableBuilds>,
    mut timings: ResMut<Timings>,
) {
    let start = Instant::now();
    // Samples and orders change the colours, not the tables.
    let table_settings = TableSettings::of(&settings);
    let resized = *built_for != Some(table_settings);
    *built_for = Some(table_settings);
    let mut stale: Vec<(Entity, Atmosphere, Vec3)> = Vec::new();
    for (entity, atmosphere, surface, has_tables) in &all {
        let changed =
            resized || atmosphere.is_changed() || surface.as_ref().is_some_and(|s| s.is_changed());
        if !changed {
            continue;
        }
        let albedo = surface.map_or(NO_SURFACE_ALBEDO, |s| s.albedo);
        if builds.background && has_tables {
            let request = TableRequest {
                atmosphere: *atmosphere,
                albedo,
                settings: table_settings,
            };
            builds.request(entity, request);
        } else {
            builds.stop(entity);
            stale.push((entity, *atmosphere, albedo));
        }
    }
    // Rebuilds of bodies gone, or gone airless, have nothing to go to.
    let gone: Vec<Entity> = builds
        .running
        .keys()
        .copied()
        .filter(|&body| !all.contains(body))
        .collect();
    for body in gone {
        builds.stop(body);
    }
    timings.tables_built = 0;
    let mut put = |entity: Entity, built: Built| {
        timings.tables_built += 1;
        let Ok(mut body) = commands.get_entity(entity) else {
            return;
        };
        match built {
            Ok(tables) => {
                body.insert(tables).remove::<TableError>();
            }
            Err(error) => {
                body.insert(TableError(error))
                    .remove::<(OpticalDepthTable, MultipleScatteringTable)>();
            }
        }
    };
    let mut last_rebuild = None;
    for (entity, built, elapsed) in builds.take_finished() {
        put(entity, built);
        last_rebuild = Some(elapsed);
    }
    if !stale.is_empty() {
        // Bodies build side by side; each build is itself parallel over rows.
        let never_cancelled = Progress::new();
        let built: Vec<(Entity, Option<Built>)> = stale
            .into_par_iter()
            .map(|(entity, atmosphere, albedo)| {
                let built = build_tables(&atmosphere, albedo, table_settings, &never_cancelled);
                (entity, built)
            })
            .collect();
        for (entity, built) in built {
            if let Some(built) = built {
                put(entity, built);
            }
        }
        last_rebuild = Some(start.elapsed());
    }
    timings.tables_built_total += timings.tables_built as u64;
    if let Some(elapsed) = last_rebuild {
        timings.last_table_rebuild = elapsed;
    }
    timings.record("rebuild_lookup_tables", start);
}
