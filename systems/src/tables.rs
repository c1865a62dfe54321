//! Each body's own lookup tables, the optical depths' and the higher
//! orders of scattering's, rebuilt when its atmosphere, its ground's albedo
//! or the table settings change.

use bevy_ecs::prelude::*;
use glam::Vec3;
use rayon::prelude::*;

use crate::atmosphere::{
    Atmosphere, AtmosphereError, DEFAULT_SAMPLES, MultipleScatteringTable, OpticalDepthTable,
    TableLayout,
};
use crate::body::Surface;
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

/// Builds the tables of every body whose `Atmosphere` or `Surface` changed
/// (which includes newly spawned ones), or of every body when the table
/// settings change.
pub fn rebuild_lookup_tables(
    mut commands: Commands,
    settings: Res<ScatterSettings>,
    all: Query<(Entity, Ref<Atmosphere>, Option<Ref<Surface>>)>,
    mut built_for: Local<Option<TableSettings>>,
    mut timings: ResMut<Timings>,
) {
    let start = std::time::Instant::now();
    // Samples and orders change the colours, not the tables.
    let table_settings = TableSettings::of(&settings);
    let resized = *built_for != Some(table_settings);
    *built_for = Some(table_settings);
    let stale: Vec<(Entity, Atmosphere, Vec3)> = all
        .iter()
        .filter(|(_, atmosphere, surface)| {
            resized || atmosphere.is_changed() || surface.as_ref().is_some_and(|s| s.is_changed())
        })
        .map(|(entity, atmosphere, surface)| {
            let albedo = surface.map_or(NO_SURFACE_ALBEDO, |s| s.albedo);
            (entity, *atmosphere, albedo)
        })
        .collect();
    timings.tables_built = 0;
    if stale.is_empty() {
        timings.record("rebuild_lookup_tables", start);
        return;
    }
    // Bodies build side by side; each build is itself parallel over rows.
    type Built = Result<(OpticalDepthTable, MultipleScatteringTable), AtmosphereError>;
    let built: Vec<(Entity, Built)> = stale
        .into_par_iter()
        .map(|(entity, atmosphere, albedo)| {
            let tables = OpticalDepthTable::with_size(
                &atmosphere,
                settings.table_width,
                settings.table_height,
                settings.table_layout,
            )
            .and_then(|table| Ok((table, MultipleScatteringTable::new(&atmosphere, albedo)?)));
            (entity, tables)
        })
        .collect();
    for (entity, tables) in built {
        timings.tables_built += 1;
        match tables {
            Ok(tables) => {
                commands
                    .entity(entity)
                    .insert(tables)
                    .remove::<TableError>();
            }
            Err(error) => {
                commands
                    .entity(entity)
                    .insert(TableError(error))
                    .remove::<(OpticalDepthTable, MultipleScatteringTable)>();
            }
        }
    }
    timings.tables_built_total += timings.tables_built as u64;
    timings.last_table_rebuild = start.elapsed();
    timings.record("rebuild_lookup_tables", start);
}
