//! Saving an edited atmosphere into its scene file: the body's entry is
//! rewritten in place, comments and all, and the file replaced atomically.

use std::fmt;
use std::path::Path;

use super::SceneError;
use super::schema::Scene;
use super::text::{body_span, find_word};
use crate::atmosphere::{Atmosphere, Channels, Offered, PARAMETERS};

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
    let file = path.display().to_string();
    let io = |error| SaveError::Io {
        path: file.clone(),
        error,
    };
    let source = std::fs::read_to_string(path).map_err(io)?;
    let text = with_atmosphere(&source, &file, body, atmosphere).map_err(SaveError::Scene)?;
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
    let value = atmosphere_text(atmosphere);
    let replaced = match find_word(entry, "atmosphere") {
        Some(at) => {
            // Replace from the value's start to its matching bracket.
            let value_start = at + entry[at..].find(':').map_or(0, |i| i + 1);
            let value_end = matching_end(entry, value_start)
                .ok_or_else(|| not_found(format!("{body}'s atmosphere is not balanced")))?;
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
                "{}{}\n{indent}atmosphere: {value},{}",
                &source[..start],
                &entry[..line_end],
                &entry[line_end..]
            ) + &source[end..]
        }
    };
    let saved = Scene::parse(&replaced, file)?;
    let spec = saved.bodies[index].atmosphere;
    if spec.map(|s| s.atmosphere(atmosphere.planet_radius)) != Some(*atmosphere) {
        return Err(not_found(format!(
            "{body}'s atmosphere did not survive the round trip"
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

/// Writes `text` to a temporary file beside `path`, syncs it, keeps the old
/// file as `PATH.bak` and renames the new one into place. `fail_at` is
/// called before each step with its name, so tests can simulate a crash;
/// whatever it refuses, the file at `path` is the old one or the new one,
/// never a mixture.
pub fn write_atomically(
    path: &Path,
    text: &str,
    fail_at: &mut dyn FnMut(&str) -> std::io::Result<()>,
) -> std::io::Result<()> {
    use std::io::Write;
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(".saving");
    let temporary = std::path::PathBuf::from(temporary);
    let mut backup = path.as_os_str().to_owned();
    backup.push(".bak");
    let result = (|| {
        fail_at("create")?;
        let mut file = std::fs::File::create(&temporary)?;
        fail_at("write")?;
        file.write_all(text.as_bytes())?;
        fail_at("sync")?;
        file.sync_all()?;
        drop(file);
        fail_at("backup")?;
        if path.exists() {
            std::fs::copy(path, &backup)?;
        }
        fail_at("rename")?;
        std::fs::rename(&temporary, path)
    })();
    if result.is_err() {
        // A failed save leaves no half-written temporary behind.
        let _ = std::fs::remove_file(&temporary);
    }
    result
}
