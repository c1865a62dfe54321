//! Scene files: the bodies of a solar system in RON, checked and spawned
//! into the world.
//!
//! Every error names the file, the line and column, and what is wrong.
//! Syntax errors and unknown fields come with RON's own position; errors
//! found after parsing (a missing parent, a negative radius, an invalid
//! atmosphere) point at the offending body's field in the text.
//!
//! The schema is what a file may say, validation what it must satisfy,
//! spawning turns it into entities, and saving writes an edited atmosphere
//! back into the text without disturbing the rest of it.

mod save;
mod schema;
mod spawn;
mod text;
mod validate;

use std::fmt;
use std::path::Path;

use crate::albedo_map::AlbedoMap;

pub use save::{
    SAVE_HOLD_VARIABLE, SAVE_STEPS, SaveError, save_atmosphere, save_surface, with_atmosphere,
    with_surface, write_atomically,
};
pub use schema::{AtmosphereSpec, BodySpec, OrbitSpec, Scene, SpinSpec, StarSpec};
pub use spawn::spawn_scene;

/// A scene file that could not be used.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneError {
    pub file: String,
    /// 1-based line and column of the problem; 0 when it has no place in
    /// the text (the file could not be read).
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.column, self.message
            )
        }
    }
}

impl std::error::Error for SceneError {}

impl SceneError {
    /// The name and text of the `what` file (scene, view) at `path`, or why
    /// it cannot be read.
    pub(crate) fn read(path: &Path, what: &str) -> Result<(String, String), SceneError> {
        let file = path.display().to_string();
        match std::fs::read_to_string(path) {
            Ok(source) => Ok((file, source)),
            Err(e) => Err(SceneError {
                file,
                line: 0,
                column: 0,
                message: format!("cannot read the {what} file: {e}"),
            }),
        }
    }

    /// RON's own error, at its position in `file`.
    pub(crate) fn from_ron(file: &str, error: ron::error::SpannedError) -> SceneError {
        SceneError {
            file: file.to_string(),
            line: error.span.start.line,
            column: error.span.start.col,
            message: error.code.to_string(),
        }
    }
}

impl Scene {
    /// Reads and checks the scene at `path`.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let (file, source) = SceneError::read(path, "scene")?;
        Scene::parse(&source, &file)
    }

    /// Parses and checks scene text; `file` names it in errors.
    /// An `albedo_map` is read relative to the folder of `file`.
    pub fn parse(source: &str, file: &str) -> Result<Scene, SceneError> {
        let mut scene: Scene = ron::from_str(source).map_err(|e| SceneError::from_ron(file, e))?;
        let located = |scene: &Scene, problem: validate::Problem| {
            let (line, column) = problem.locate(source, scene);
            SceneError {
                file: file.to_string(),
                line,
                column,
                message: problem.message,
            }
        };
        scene.check().map_err(|problem| located(&scene, problem))?;
        let folder = Path::new(file).parent().unwrap_or(Path::new(""));
        for (index, body) in scene.bodies.iter().enumerate() {
            let Some(name) = &body.albedo_map else {
                continue;
            };
            let path = folder.join(name);
            let map = AlbedoMap::load(&path).map_err(|why| {
                let message = format!(
                    "{}: cannot use the albedo map {}: {why}",
                    body.name,
                    path.display()
                );
                located(&scene, validate::Problem::new(index, "albedo_map", message))
            })?;
            scene.albedo_maps.insert(body.name.clone(), map);
        }
        Ok(scene)
    }
}
