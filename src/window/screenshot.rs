//! F12's screenshots: the scene as a PNG and, beside it, the view file
//! that `orrery render --view` redraws the same picture from, numbered in
//! a folder of their own.

use std::fmt;
use std::path::{Path, PathBuf};

use orrery_systems::scene::write_atomically;
use orrery_systems::view::ViewSpec;

use crate::offscreen::{HeadlessError, Image};

/// The environment variable that names the screenshot folder instead of
/// the platform's pictures folder.
pub const FOLDER_VARIABLE: &str = "ORRERY_SCREENSHOT_DIR";

/// Where screenshots go: `ORRERY_SCREENSHOT_DIR` if set, else `Orrery/` in
/// the platform's pictures folder, else in the home folder, else here.
pub fn folder() -> PathBuf {
    match std::env::var_os(FOLDER_VARIABLE) {
        Some(folder) if !folder.is_empty() => PathBuf::from(folder),
        _ => dirs::picture_dir()
            .or_else(dirs::home_dir)
            .map_or_else(|| PathBuf::from("."), |base| base.join("Orrery")),
    }
}

/// What a screenshot wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Saved {
    pub png: PathBuf,
    /// The view file, absent when the picture has no single view (compare
    /// mode).
    pub view: Option<PathBuf>,
}

impl fmt::Display for Saved {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = |path: &Path| {
            path.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        };
        let folder = self.png.parent().unwrap_or(Path::new("."));
        match &self.view {
            Some(view) => write!(
                f,
                "saved {} and its view {} in {}",
                name(&self.png),
                name(view),
                folder.display()
            ),
            None => write!(
                f,
                "saved {} in {} (compare mode has no single view to save)",
                name(&self.png),
                folder.display()
            ),
        }
    }
}

/// Why a screenshot was not saved.
#[derive(Debug)]
pub enum ScreenshotError {
    Image(HeadlessError),
    Io(PathBuf, std::io::Error),
}

impl fmt::Display for ScreenshotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScreenshotError::Image(error) => error.fmt(f),
            ScreenshotError::Io(path, error) => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for ScreenshotError {}

/// Saves `image`, made opaque, as the next free `orrery-NNNN.png` in
/// [`folder`], and `view` beside it as `orrery-NNNN.ron`.
pub fn save(image: Image, view: Option<&ViewSpec>) -> Result<Saved, ScreenshotError> {
    save_in(&folder(), image, view)
}

/// [`save`] into `folder`.
pub fn save_in(
    folder: &Path,
    mut image: Image,
    view: Option<&ViewSpec>,
) -> Result<Saved, ScreenshotError> {
    std::fs::create_dir_all(folder).map_err(|e| ScreenshotError::Io(folder.to_owned(), e))?;
    image.make_opaque();
    let free = (1..=u32::MAX)
        .map(|n| folder.join(format!("orrery-{n:04}")))
        .find(|stem| !stem.with_extension("png").exists() && !stem.with_extension("ron").exists())
        .ok_or_else(|| {
            ScreenshotError::Io(folder.to_owned(), std::io::Error::other("no free name"))
        })?;
    let view_path = match view {
        Some(view) => {
            let path = free.with_extension("ron");
            let text = view
                .to_ron()
                .map_err(|e| ScreenshotError::Io(path.clone(), std::io::Error::other(e)))?;
            write_atomically(&path, &text, &mut |_| Ok(()))
                .map_err(|e| ScreenshotError::Io(path.clone(), e))?;
            Some(path)
        }
        None => None,
    };
    let png = free.with_extension("png");
    image.write_png(&png).map_err(ScreenshotError::Image)?;
    Ok(Saved {
        png,
        view: view_path,
    })
}
