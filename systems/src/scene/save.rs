//! Saving an edited atmosphere or surface into its scene file: the body's
//! entry is rewritten in place, comments and all, and the file replaced
//! atomically.

use std::fmt;
use std::path::{Path, PathBuf};

use super::SceneError;
use super::schema::{BodySpec, Scene};
use super::text::{body_span, find_word};
use crate::atmosphere::{Atmosphere, Channels, Offered, PARAMETERS};
use crate::surface::SurfaceSpec;

#[derive(Debug)]
pub enum SaveError {
    /// The file's current text is not a valid scene, or lacks the body.
    Scene(SceneError),
    Io {
        path: String,
        error: std::io::Error,
    },
}

impl fmt::Display for SaveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SaveError::Scene(error) => write!(f, "cannot save into it: {error}"),
            SaveError::Io { path, error } => write!(f, "{path}: {error}"),
        }
    }
}

impl std::error::Error for SaveError {}

/// Writes `atmosphere` as the atmosphere of the body named `body` in the
/// scene file at `path`, keeping the rest of the text (comments included)
/// as it was.
///
/// The new text goes to a temporary file beside the scene, which is synced
/// and then renamed over it, so that a crash at any moment leaves either the
/// old file or the new one; the old one is kept as `PATH.bak`.
pub fn save_atmosphere(path: &Path, body: &str, atmosphere: &Atmosphere) -> Result<(), SaveError> {
    save_with(path, &|source, file| {
        with_atmosphere(source, file, body, atmosphere)
    })
}

/// Reads the scene at `path`, rewrites its text with `edit` (given the
/// text and the file's name) and writes the result atomically.
fn save_with(
    path: &Path,
    edit: &dyn Fn(&str, &str) -> Result<String, SceneError>,
) -> Result<(), SaveError> {
    let file = path.display().to_string();
    let io = |error| SaveError::Io {
        path: file.clone(),
        error,
    };
    let source = std::fs::read_to_string(path).map_err(io)?;
    let text = edit(&source, &file).map_err(SaveError::Scene)?;
    write_atomically(path, &text, &mut |_| Ok(())).map_err(io)
}

/// The scene text `source` with the atmosphere of `body` replaced (or
/// added), checked by parsing it back.
pub fn with_atmosphere(
    source: &str,
    file: &str,
    body: &str,
    atmosphere: &Atmosphere,
) -> Result<String, SceneError> {
    with_field(
        source,
        file,
        body,
        "atmosphere",
        &atmosphere_text(atmosphere),
        &|saved| {
            saved
                .atmosphere
                .map(|s| s.atmosphere(atmosphere.planet_radius))
                == Some(*atmosphere)
        },
    )
}

/// Writes `surface` as the ground generator of the body named `body` in
/// the scene file at `path`, as [`save_atmosphere`] does the atmosphere.
pub fn save_surface(path: &Path, body: &str, surface: &SurfaceSpec) -> Result<(), SaveError> {
    save_with(path, &|source, file| {
        with_surface(source, file, body, surface)
    })
}

/// The scene text `source` with the surface of `body` replaced (or added),
/// checked by parsing it back.
pub fn with_surface(
    source: &str,
    file: &str,
    body: &str,
    surface: &SurfaceSpec,
) -> Result<String, SceneError> {
    // Floats in their shortest exact form, as for the atmosphere.
    let value = ron::to_string(surface).map_err(|e| SceneError {
        file: file.to_string(),
        line: 0,
        column: 0,
        message: format!("cannot write {body}'s surface: {e}"),
    })?;
    with_field(
        source,
        file,
        body,
        "surface",
        &format!("Some({value})"),
        &|saved| saved.surface == Some(*surface),
    )
}

/// `source` with the field `key` of `body`'s entry set to the RON `value`
/// (replaced, or added after the name's line), accepted only when the body
/// parsed back from the new text passes `survived`.
fn with_field(
    source: &str,
    file: &str,
    body: &str,
    key: &str,
    value: &str,
    survived: &dyn Fn(&BodySpec) -> bool,
) -> Result<String, SceneError> {
    let scene = Scene::parse(source, file)?;
    let not_found = |message: String| SceneError {
        file: file.to_string(),
        line: 0,
        column: 0,
        message,
    };
    let index = scene
        .bodies
        .iter()
        .position(|b| b.name == body)
        .ok_or_else(|| not_found(format!("the scene has no body named \"{body}\"")))?;
    let (start, end) = body_span(source, &scene, index)
        .ok_or_else(|| not_found(format!("cannot find \"{body}\" in the text")))?;
    let entry = &source[start..end];
    let replaced = match find_word(entry, key) {
        Some(at) => {
            // Replace from the value's start to its matching bracket.
            let value_start = at + entry[at..].find(':').map_or(0, |i| i + 1);
            let value_end = matching_end(entry, value_start)
                .ok_or_else(|| not_found(format!("{body}'s {key} is not balanced")))?;
            format!(
                "{}{} {value}{}",
                &source[..start],
                &entry[..value_start],
                &entry[value_end..]
            ) + &source[end..]
        }
        None => {
            // Add it after the name's line.
            let line_end = entry.find('\n').unwrap_or(entry.len());
            let line = source[..start].rsplit('\n').next().unwrap_or("");
            let indent: String = line.chars().take_while(|c| c.is_whitespace()).collect();
            format!(
                "{}{}\n{indent}{key}: {value},{}",
                &source[..start],
                &entry[..line_end],
                &entry[line_end..]
            ) + &source[end..]
        }
    };
    let saved = Scene::parse(&replaced, file)?;
    if !survived(&saved.bodies[index]) {
        return Err(not_found(format!(
            "{body}'s {key} did not survive the round trip"
        )));
    }
    Ok(replaced)
}

/// The RON for an atmosphere, every parameter the scene writes under its
/// key, every number in its shortest exact form so that loading it gives
/// the same f32 values.
fn atmosphere_text(atmosphere: &Atmosphere) -> String {
    let fields: Vec<String> = PARAMETERS
        .iter()
        .filter(|p| !matches!(p.offered, Offered::Body))
        .map(|p| {
            let given = |c| format!("{:?}", p.given(atmosphere, c));
            let value = match p.channels {
                Channels::One => given(0),
                Channels::Rgb => format!("({}, {}, {})", given(0), given(1), given(2)),
            };
            format!("{}: {value}", p.scene_key)
        })
        .collect();
    format!("Some(Layers({}))", fields.join(", "))
}

/// Where the value starting at `from` ends: after its outermost bracketed
/// group, skipping comments and strings.
fn matching_end(text: &str, from: usize) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut i = from;
    let mut opened = false;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                i += text[i..].find('\n').unwrap_or(text.len() - i);
                continue;
            }
            b'"' => {
                i += 1 + text[i + 1..].find('"')?;
            }
            b'(' | b'[' => {
                depth += 1;
                opened = true;
            }
            b')' | b']' => {
                depth = depth.checked_sub(1)?;
                if depth == 0 && opened {
                    return Some(i + 1);
                }
            }
            _ => {}
        }
        i += 1;
    }
    None
}

/// The environment variable that holds a save just before the step it
/// names, so that a test can kill the process at a chosen point.
pub const SAVE_HOLD_VARIABLE: &str = "ORRERY_SAVE_HOLD";

/// The steps of [`write_atomically`] in order, as `fail_at` and
/// `ORRERY_SAVE_HOLD` name them.
pub const SAVE_STEPS: [&str; 6] = ["create", "write", "sync", "backup", "rename", "sync-folder"];

/// Writes `text` to a temporary file beside `path`, syncs it, keeps the old
/// file as `PATH.bak`, renames the new one into place and syncs the folder
/// so that the rename is on disk too. `fail_at` is called before each step
/// with its name (see [`SAVE_STEPS`]), so tests can simulate a crash;
/// whatever it refuses, the file at `path` is the old one or the new one,
/// never a mixture: the old one up to `rename`, the new one after it. A
/// second save of the same file while one is under way is refused.
///
/// When the environment variable `ORRERY_SAVE_HOLD` names a step, the save
/// stops just before it, writes `orrery: save held before STEP` to stderr
/// and sleeps until the process is killed; it is read once per save.
pub fn write_atomically(
    path: &Path,
    text: &str,
    fail_at: &mut dyn FnMut(&str) -> std::io::Result<()>,
) -> std::io::Result<()> {
    use std::io::Write;
    let beside = |suffix: &str| {
        let mut name = path.as_os_str().to_owned();
        name.push(suffix);
        PathBuf::from(name)
    };
    let temporary = beside(".saving");
    let backup = beside(".bak");
    let hold = std::env::var(SAVE_HOLD_VARIABLE).ok();
    if let Some(hold) = hold.as_deref().filter(|h| !SAVE_STEPS.contains(h)) {
        eprintln!(
            "orrery: {SAVE_HOLD_VARIABLE}={hold} names no step of a save; the steps are {}",
            SAVE_STEPS.join(", ")
        );
    }
    let mut step = |name: &str| {
        if hold.as_deref() == Some(name) {
            hold_before(name);
        }
        fail_at(name)
    };
    step("create")?;
    let mut file = open_temporary(&temporary)?;
    let result = (|| {
        step("write")?;
        file.write_all(text.as_bytes())?;
        step("sync")?;
        file.sync_all()?;
        step("backup")?;
        if path.exists() {
            std::fs::copy(path, &backup)?;
        }
        step("rename")?;
        std::fs::rename(&temporary, path)
    })();
    if result.is_err() {
        // A failed save leaves no half-written temporary behind; it is
        // still locked, so it is this save's own.
        let _ = std::fs::remove_file(&temporary);
    }
    drop(file);
    result?;
    step("sync-folder")?;
    sync_folder(path)
}

/// Opens the temporary file, locked for this save until it is renamed into
/// place, and empties it of whatever an earlier crash left. Without the
/// lock a second save at the same moment could empty the first one's text
/// just as it became the file; the lock goes with the process, so a crash
/// leaves none behind.
fn open_temporary(temporary: &Path) -> std::io::Result<std::fs::File> {
    let busy = || {
        std::io::Error::new(
            std::io::ErrorKind::ResourceBusy,
            "another save of this file is under way",
        )
    };
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(temporary)?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => return Err(busy()),
        Err(std::fs::TryLockError::Error(error)) => return Err(error),
    }
    // Opened just before another save renamed it into place, it is that
    // save's file now, not a temporary to empty.
    if !still_at(temporary, &file)? {
        return Err(busy());
    }
    file.set_len(0)?;
    Ok(file)
}

/// Whether `file` is still the file at `path`.
#[cfg(unix)]
fn still_at(path: &Path, file: &std::fs::File) -> std::io::Result<bool> {
    use std::os::unix::fs::MetadataExt;
    let here = match std::fs::metadata(path) {
        Ok(here) => here,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(error) => return Err(error),
    };
    let opened = file.metadata()?;
    Ok((here.dev(), here.ino()) == (opened.dev(), opened.ino()))
}

/// Elsewhere the standard library cannot tell one file from another, and
/// the lock alone guards the temporary.
#[cfg(not(unix))]
fn still_at(_: &Path, _: &std::fs::File) -> std::io::Result<bool> {
    Ok(true)
}

/// Stops the save for good before `step`, saying so, for a test to kill
/// the process at a known point.
fn hold_before(step: &str) -> ! {
    use std::io::Write;
    {
        // Written and flushed directly, past any capture of `eprintln!`,
        // and the lock let go so that other threads can still write.
        let mut stderr = std::io::stderr().lock();
        let _ = writeln!(stderr, "orrery: save held before {step}");
        let _ = stderr.flush();
    }
    loop {
        std::thread::park();
    }
}

/// Syncs the folder holding `path`: a rename is a change to the folder, and
/// until the folder is on disk a power cut may undo it.
#[cfg(unix)]
fn sync_folder(path: &Path) -> std::io::Result<()> {
    let folder = match path.parent() {
        Some(folder) if !folder.as_os_str().is_empty() => folder,
        _ => Path::new("."),
    };
    std::fs::File::open(folder)?.sync_all()
}

/// Elsewhere a folder cannot be opened as a file to sync it; the rename is
/// as durable as the platform makes it.
#[cfg(not(unix))]
fn sync_folder(_: &Path) -> std::io::Result<()> {
    Ok(())
}
