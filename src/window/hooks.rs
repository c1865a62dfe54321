//! Faults and actions a test can ask of the running window at chosen
//! frames, through `ORRERY_TEST_HOOKS`: a lost surface or device never
//! comes on demand, and clicks are slow and brittle to script.
//!
//! The value is a comma-separated list of `ACTION@FRAME`, such as
//! `lose-surface@20,lose-device@40,close@60`; an action happens before the
//! frame after that many have been drawn.

use std::fmt;

use bevy_ecs::prelude::*;
use orrery_systems::atmosphere::Atmosphere;

use crate::compare::CompareState;
use crate::compare::method::MethodComparison;

/// The environment variable the hooks come from.
pub const VARIABLE: &str = "ORRERY_TEST_HOOKS";

/// What a hook does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hook {
    /// The surface reports itself lost on the next frame.
    LoseSurface,
    /// The device is destroyed and reported lost.
    LoseDevice,
    /// Every table is rebuilt, in the background, as after an edit.
    RebuildTables,
    /// Compare mode's method comparison starts its reference.
    StartReference,
    /// The window closes, as its close button would.
    Close,
}

const NAMES: [(&str, Hook); 5] = [
    ("lose-surface", Hook::LoseSurface),
    ("lose-device", Hook::LoseDevice),
    ("rebuild-tables", Hook::RebuildTables),
    ("start-reference", Hook::StartReference),
    ("close", Hook::Close),
];

/// The hooks still to come, by the frame count they wait for.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Hooks(Vec<(u64, Hook)>);

/// Why a hooks list was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HooksError(String);

impl fmt::Display for HooksError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = NAMES.iter().map(|(name, _)| *name).collect();
        write!(
            f,
            "{VARIABLE}: {}; it takes ACTION@FRAME, comma-separated, with ACTION one of {}",
            self.0,
            names.join(", ")
        )
    }
}

impl std::error::Error for HooksError {}

impl Hooks {
    /// The hooks `ORRERY_TEST_HOOKS` asks for; none if it is unset.
    pub fn from_env() -> Result<Self, HooksError> {
        match std::env::var(VARIABLE) {
            Ok(text) => Self::parse(&text),
            Err(std::env::VarError::NotPresent) => Ok(Self::default()),
            Err(std::env::VarError::NotUnicode(_)) => {
                Err(HooksError("the value is not Unicode".into()))
            }
        }
    }

    pub fn parse(text: &str) -> Result<Self, HooksError> {
        let mut hooks = Vec::new();
        for item in text.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (name, frame) = item
                .split_once('@')
                .ok_or_else(|| HooksError(format!("\"{item}\" has no @FRAME")))?;
            let hook = NAMES
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, hook)| *hook)
                .ok_or_else(|| HooksError(format!("no action \"{name}\"")))?;
            let frame = frame.parse().map_err(|_| {
                HooksError(format!("\"{frame}\" in \"{item}\" is not a frame count"))
            })?;
            hooks.push((frame, hook));
        }
        Ok(Self(hooks))
    }

    /// The hooks due once `frames` frames are drawn, taken from the list.
    pub fn due(&mut self, frames: u64) -> Vec<Hook> {
        let (due, later) = self.0.iter().partition(|(at, _)| *at <= frames);
        self.0 = later;
        due.into_iter().map(|(_, hook)| hook).collect()
    }
}

/// Marks every atmosphere changed, so that its tables are built again.
pub fn rebuild_tables(world: &mut World) {
    let mut atmospheres = world.query::<&mut Atmosphere>();
    for mut atmosphere in atmospheres.iter_mut(world) {
        atmosphere.set_changed();
    }
}

/// Starts the reference of the comparison open in compare mode; without
/// one, or for an airless body, says why not.
pub fn start_reference(world: &mut World) -> Result<(), String> {
    let mut state = world
        .get_resource_mut::<CompareState>()
        .ok_or("compare mode is not open")?;
    let comparison = state
        .comparison
        .as_ref()
        .ok_or("compare mode has no comparison")?;
    state.method = Some(MethodComparison::start(comparison).map_err(|e| e.to_string())?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hooks_come_due_in_order_once() {
        let mut hooks = Hooks::parse("lose-surface@3, close@10,lose-device@3").unwrap();
        assert_eq!(hooks.due(2), vec![]);
        assert_eq!(hooks.due(3), vec![Hook::LoseSurface, Hook::LoseDevice]);
        assert_eq!(hooks.due(9), vec![]);
        assert_eq!(hooks.due(12), vec![Hook::Close]);
        assert_eq!(hooks.due(100), vec![]);
    }

    #[test]
    fn a_bad_list_says_what_is_wrong_and_what_is_offered() {
        for (text, wanted) in [
            ("close", "no @FRAME"),
            ("explode@3", "no action \"explode\""),
            (
                "close@soon",
                "\"soon\" in \"close@soon\" is not a frame count",
            ),
        ] {
            let message = Hooks::parse(text).unwrap_err().to_string();
            assert!(message.contains(wanted), "{message}");
            assert!(message.contains("lose-surface, lose-device"), "{message}");
        }
        assert_eq!(Hooks::parse(""), Ok(Hooks::default()));
    }
}
