//! What the window keeps between runs: which panels are open and where,
//! the body labels, the bookmarks and the last view. They live in
//! `settings.ron` in the platform's config folder, or in the folder that
//! `ORRERY_CONFIG_DIR` names. The file is written whole or not at all, and
//! a damaged one is set aside and treated as absent.

use std::fmt;
use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
use orrery_systems::scene::{SceneError, write_atomically};
use orrery_systems::view::ViewSpec;
use serde::{Deserialize, Serialize};

use crate::exposure::ExposureControl;

/// The environment variable that names the settings folder instead of the
/// platform's.
pub const CONFIG_DIR_VARIABLE: &str = "ORRERY_CONFIG_DIR";
/// The settings file's name within its folder.
pub const FILE_NAME: &str = "settings.ron";

/// Everything kept, as written in the file. Fields a file lacks take their
/// defaults, so that files from earlier versions still load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// The panels open, by title.
    pub open_panels: Vec<String>,
    /// Where each panel was, by title: top-left corners in points.
    pub panel_places: Vec<(String, [f32; 2])>,
    /// Whether body names are drawn over the view.
    pub labels: bool,
    /// The view when the window closed.
    pub last_view: Option<ViewSpec>,
    /// Auto or manual exposure and the compensation, as the window closed
    /// with them; a manual exposure's value is the last view's.
    pub exposure: Option<ExposureControl>,
    pub bookmarks: Vec<Bookmark>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            open_panels: vec!["Bodies".to_owned(), "Time".to_owned()],
            panel_places: Vec::new(),
            labels: true,
            last_view: None,
            exposure: None,
            bookmarks: Vec::new(),
        }
    }
}

/// A view saved under a name, to fly back to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bookmark {
    pub name: String,
    pub view: ViewSpec,
}

/// Where the settings are kept this run; absent when they are not kept
/// (a scripted run, or a platform with no config folder).
#[derive(Resource, Clone, Debug, PartialEq, Eq)]
pub struct SettingsFile(pub PathBuf);

/// Why the settings could not be read or written.
#[derive(Debug)]
pub enum SettingsError {
    /// The file is not settings: where and what is wrong, and where the
    /// damaged file was set aside, if it could be.
    Damaged {
        error: SceneError,
        kept_as: Option<PathBuf>,
    },
    /// The file or its folder could not be read or written.
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingsError::Damaged { error, kept_as } => {
                write!(
                    f,
                    "the settings file is damaged ({error}); starting with defaults"
                )?;
                match kept_as {
                    Some(path) => write!(f, ", the damaged file kept as {}", path.display()),
                    None => Ok(()),
                }
            }
            SettingsError::Io { path, error } => {
                write!(
                    f,
                    "cannot use the settings file {}: {error}",
                    path.display()
                )
            }
        }
    }
}

impl std::error::Error for SettingsError {}

/// The settings file's path: in the folder `ORRERY_CONFIG_DIR` names if it
/// is set, else in `orrery/` in the platform's config folder (e.g.
/// `~/.config/orrery/` on Linux); `None` where there is neither.
pub fn default_path() -> Option<PathBuf> {
    let folder = match std::env::var_os(CONFIG_DIR_VARIABLE) {
        Some(folder) if !folder.is_empty() => PathBuf::from(folder),
        _ => dirs::config_dir()?.join("orrery"),
    };
    Some(folder.join(FILE_NAME))
}

impl Settings {
    /// Reads the settings at `path`: `Ok(None)` when there are none yet. A
    /// damaged file is renamed to `settings.ron.damaged` so that the next
    /// save does not lose it, and reported once, here.
    pub fn load(path: &Path) -> Result<Option<Settings>, SettingsError> {
        let source = match std::fs::read_to_string(path) {
            Ok(source) => source,
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(error) => {
                return Err(SettingsError::Io {
                    path: path.to_owned(),
                    error,
                });
            }
        };
        match Settings::parse(&source, &path.display().to_string()) {
            Ok(settings) => Ok(Some(settings)),
            Err(error) => {
                let mut damaged = path.as_os_str().to_owned();
                damaged.push(".damaged");
                let damaged = PathBuf::from(damaged);
                let kept_as = std::fs::rename(path, &damaged).ok().map(|()| damaged);
                Err(SettingsError::Damaged { error, kept_as })
            }
        }
    }

    /// Parses settings text; `file` names it in errors.
    pub fn parse(source: &str, file: &str) -> Result<Settings, SceneError> {
        ron::from_str(source).map_err(|error| SceneError {
            file: file.to_owned(),
            line: error.span.start.line,
            column: error.span.start.col,
            message: error.code.to_string(),
        })
    }

    /// Writes the settings to `path` whole or not at all, making its folder
    /// if need be.
    pub fn save(&self, path: &Path) -> Result<(), SettingsError> {
        let io = |error| SettingsError::Io {
            path: path.to_owned(),
            error,
        };
        let text = ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .map_err(|e| io(std::io::Error::other(e)))?;
        if let Some(folder) = path.parent() {
            std::fs::create_dir_all(folder).map_err(io)?;
        }
        write_atomically(path, &text, &mut |_| Ok(())).map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(name: &str) -> PathBuf {
        let folder = std::env::temp_dir().join(format!("orrery-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&folder);
        folder
    }

    #[test]
    fn settings_written_read_back_the_same() {
        let folder = folder("settings-round-trip");
        let path = folder.join("deeper").join(FILE_NAME);
        assert!(Settings::load(&path).unwrap().is_none(), "none yet");
        let view = ViewSpec::parse(crate::assets::DEFAULT_VIEW.0, "earth_orbit.ron").unwrap();
        let settings = Settings {
            open_panels: vec!["Light".into()],
            panel_places: vec![("Light".into(), [400.0, 60.5])],
            labels: false,
            last_view: Some(view.clone()),
            exposure: Some(ExposureControl {
                compensation_ev: 1.5,
                ..ExposureControl::default()
            }),
            bookmarks: vec![Bookmark {
                name: "home".into(),
                view,
            }],
        };
        settings.save(&path).unwrap();
        assert_eq!(Settings::load(&path).unwrap(), Some(settings));
        let _ = std::fs::remove_dir_all(&folder);
    }

    #[test]
    fn a_file_of_an_earlier_version_takes_defaults_for_what_it_lacks() {
        let settings = Settings::parse("(labels: false)", "old.ron").unwrap();
        assert_eq!(
            settings,
            Settings {
                labels: false,
                ..Settings::default()
            }
        );
    }

    #[test]
    fn a_damaged_file_is_reported_once_with_its_place_and_set_aside() {
        let folder = folder("settings-damaged");
        std::fs::create_dir_all(&folder).unwrap();
        let path = folder.join(FILE_NAME);
        let damaged = "(\n    labels: true,\n    open_panels: [\"Bodies\", 3],\n)";
        std::fs::write(&path, damaged).unwrap();
        let error = Settings::load(&path).unwrap_err();
        let SettingsError::Damaged { error: at, kept_as } = &error else {
            panic!("{error}")
        };
        // The 3 after four spaces, `open_panels: [` and `"Bodies", `.
        assert_eq!((at.line, at.column), (3, 4 + 14 + 10 + 1), "{error}");
        let kept_as = kept_as.as_ref().expect("set aside");
        assert_eq!(std::fs::read_to_string(kept_as).unwrap(), damaged);
        let message = error.to_string();
        assert!(
            message.contains("damaged") && message.contains("defaults"),
            "{message}"
        );
        // Set aside, it is absent from now on: said once.
        assert!(Settings::load(&path).unwrap().is_none());
        let _ = std::fs::remove_dir_all(&folder);
    }
}
