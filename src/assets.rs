//! The scene and view built into the program from `assets/`, so that
//! `orrery` opens with no files beside it.

/// The scene the window opens without `--scene`, and the name its errors
/// carry.
pub const DEFAULT_SCENE: (&str, &str) = (
    include_str!("../assets/solar_system.ron"),
    "assets/solar_system.ron",
);

/// The view the window opens without `--view`: the Earth from orbit with
/// its sun in view.
pub const DEFAULT_VIEW: (&str, &str) = (
    include_str!("../assets/views/earth_orbit.ron"),
    "assets/views/earth_orbit.ron",
);
