//! Scene files: both shipped scenes load, and every kind of bad file gives
//! an error with the file, line, column and problem, never a panic.

use std::path::PathBuf;

use orrery_systems::scene::{Scene, SceneError};
use proptest::prelude::*;

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../assets")
        .join(name)
}

fn default_source() -> String {
    std::fs::read_to_string(asset("solar_system.ron")).unwrap()
}

fn error_of(source: &str) -> SceneError {
    Scene::parse(source, "test.ron").expect_err("the scene should be refused")
}

/// 1-based line of the first occurrence of `needle`.
fn line_of(source: &str, needle: &str) -> usize {
    let offset = source
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} is not in the scene"));
    source[..offset].matches('\n').count() + 1
}

#[test]
fn shipped_scenes_load() {
    let solar = Scene::load(&asset("solar_system.ron")).unwrap();
    let names: Vec<&str> = solar.bodies.iter().map(|b| b.name.as_str()).collect();
    for expected in [
        "Sun", "Ember", "Venus", "Earth", "Moon", "Mars", "Saturn", "Titan", "Oneil",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    assert_eq!(solar.bodies.iter().filter(|b| b.star.is_some()).count(), 2);
    let binary = Scene::load(&asset("binary_system.ron")).unwrap();
    assert_eq!(binary.bodies.iter().filter(|b| b.star.is_some()).count(), 2);
}

#[test]
fn syntax_errors_give_the_line_and_column() {
    let source = default_source().replacen("radius_m: 6.36e6,", "radius_m: 6.36e6", 1);
    let error = error_of(&source);
    assert_eq!(error.file, "test.ron");
    // RON reports the missing comma where the next field starts.
    let line = line_of(&source, "radius_m: 6.36e6");
    assert!(error.line == line || error.line == line + 1, "{error}");
    assert!(error.column > 0, "{error}");
    assert!(
        error
            .to_string()
            .starts_with(&format!("test.ron:{}:", error.line)),
        "{error}"
    );
}

#[test]
fn unknown_fields_are_named() {
    let source =
        default_source().replacen("radius_m: 3.3895e6,", "radius_m: 3.3895e6, colour: 3,", 1);
    let error = error_of(&source);
    assert!(error.message.contains("colour"), "{error}");
    assert_eq!(error.line, line_of(&source, "colour: 3"), "{error}");
}

#[test]
fn unknown_parent_is_named_at_its_line() {
    let source =
        default_source().replacen("parent: Some(\"Saturn\")", "parent: Some(\"Saturnus\")", 1);
    let error = error_of(&source);
    assert!(
        error.message.contains("Titan") && error.message.contains("Saturnus"),
        "{error}"
    );
    assert_eq!(
        error.line,
        line_of(&source, "parent: Some(\"Saturnus\")"),
        "{error}"
    );
}

#[test]
fn orbit_without_parent_is_refused() {
    let source = default_source().replacen("parent: Some(\"Earth\"),", "", 1);
    let error = error_of(&source);
    assert!(
        error.message.contains("Moon") && error.message.contains("no parent"),
        "{error}"
    );
}

#[test]
fn parent_cycles_are_refused() {
    // The Sun orbiting the Moon closes Sun → Earth → Moon → Sun.
    let source = default_source().replacen(
        "radius_m: 6.957e8, // [IAU]",
        "parent: Some(\"Moon\"), orbit: Some((semi_major_axis_m: 1e9, period_days: 10.0)), radius_m: 6.957e8,",
        1,
    );
    let error = error_of(&source);
    assert!(error.message.contains("cycle"), "{error}");
    assert!(error.line > 0);
}

#[test]
fn negative_radius_is_refused_at_its_line() {
    let source = default_source().replacen("radius_m: 1.7374e6", "radius_m: -1.7374e6", 1);
    let error = error_of(&source);
    assert!(
        error.message.contains("Moon") && error.message.contains("radius_m"),
        "{error}"
    );
    assert_eq!(
        error.line,
        line_of(&source, "radius_m: -1.7374e6"),
        "{error}"
    );
}

#[test]
fn invalid_atmosphere_names_the_body_and_field() {
    let source = default_source().replacen("mie_g: 0.65, // [T99]", "mie_g: 1.5,", 1);
    let error = error_of(&source);
    assert!(
        error.message.contains("Mars") && error.message.contains("mie_g"),
        "{error}"
    );
    assert_eq!(error.line, line_of(&source, "mie_g: 1.5"), "{error}");
    let source = default_source().replacen(
        "rayleigh_scale_height_m: 8000.0",
        "rayleigh_scale_height_m: -8000.0",
        1,
    );
    let error = error_of(&source);
    assert!(
        error.message.contains("Earth") && error.message.contains("rayleigh_scale_height_m"),
        "{error}"
    );
}

#[test]
fn the_default_scene_paints_every_world_but_saturn() {
    let scene = Scene::parse(&default_source(), "solar_system.ron").unwrap();
    for body in &scene.bodies {
        let painted = body.surface.is_some();
        let expected = body.star.is_none() && body.name != "Saturn";
        assert_eq!(painted, expected, "{}", body.name);
    }
}

#[test]
fn invalid_surface_names_the_body_field_and_place() {
    let source = default_source().replacen("sea_level: 0.71", "sea_level: 1.2", 1);
    let error = error_of(&source);
    assert!(
        error.message.contains("Earth")
            && error.message.contains("sea_level")
            && error.message.contains("1.2"),
        "{error}"
    );
    assert_eq!(error.line, line_of(&source, "sea_level: 1.2"), "{error}");
    assert_eq!(
        error.column,
        source
            .lines()
            .nth(error.line - 1)
            .unwrap()
            .find("sea_level")
            .unwrap()
            + 1,
        "{error}"
    );
    let source = default_source().replacen("polar_caps_deg: 80.0", "polar_caps_deg: -5.0", 1);
    let error = error_of(&source);
    assert!(
        error.message.contains("Mars") && error.message.contains("polar_caps_deg"),
        "{error}"
    );
    let source = default_source().replacen("maria: 0.16", "maria: 0.16, seas: 2", 1);
    assert!(error_of(&source).message.contains("seas"));
    let source = default_source().replacen(
        "star: Some((temperature_k: 4050.0, luminosity_suns: 0.1)),",
        "star: Some((temperature_k: 4050.0, luminosity_suns: 0.1)), surface: Some(Hazy(seed: 1, colour: (0.1, 0.1, 0.1), contrast: 0.1)),",
        1,
    );
    let error = error_of(&source);
    assert!(
        error.message.contains("Ember") && error.message.contains("star"),
        "{error}"
    );
}

#[test]
fn missing_file_is_reported() {
    let error = Scene::load(&asset("no_such_scene.ron")).unwrap_err();
    assert!(error.message.contains("cannot read"), "{error}");
    assert!(error.file.ends_with("no_such_scene.ron"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Any prefix of a good file short of its closing bracket is refused
    /// with a position inside it.
    #[test]
    fn truncated_files_are_refused(cut in 0usize..20_000) {
        let source = default_source();
        let mut cut = cut.min(source.trim_end().len() - 1);
        while !source.is_char_boundary(cut) {
            cut -= 1;
        }
        let truncated = &source[..cut];
        let error = Scene::parse(truncated, "cut.ron").unwrap_err();
        prop_assert!(error.line >= 1 && error.line <= truncated.lines().count() + 1, "{}", error);
    }

    /// Random bytes and random edits never panic.
    #[test]
    fn random_text_never_panics(text in ".{0,400}", at in 0usize..20_000, insert in "[(),:\"a-z0-9.-]{0,12}") {
        let _ = Scene::parse(&text, "random.ron");
        let mut source = default_source();
        let mut at = at.min(source.len());
        while !source.is_char_boundary(at) {
            at -= 1;
        }
        source.insert_str(at, &insert);
        if let Err(error) = Scene::parse(&source, "edited.ron") {
            prop_assert!(!error.message.is_empty());
        }
    }
}

mod save {
    use super::*;
    use orrery_systems::atmosphere::Atmosphere;
    use orrery_systems::scene::{SAVE_STEPS, save_atmosphere, with_atmosphere, write_atomically};

    fn scratch(name: &str) -> PathBuf {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scene-save");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, default_source()).unwrap();
        path
    }

    fn edited_mars() -> Atmosphere {
        let scene = Scene::parse(&default_source(), "x").unwrap();
        let mars = scene.bodies.iter().find(|b| b.name == "Mars").unwrap();
        let mut atmosphere = mars.atmosphere.unwrap().atmosphere(mars.radius_m as f32);
        atmosphere.mie_g = 0.4321;
        atmosphere.mie_scale_height = 9876.5;
        atmosphere.rayleigh_scattering *= 1.1;
        atmosphere
    }

    #[test]
    fn save_then_load_gives_the_same_values() {
        let path = scratch("round_trip.ron");
        let atmosphere = edited_mars();
        save_atmosphere(&path, "Mars", &atmosphere).unwrap();
        let loaded = Scene::load(&path).unwrap();
        let mars = loaded.bodies.iter().find(|b| b.name == "Mars").unwrap();
        assert_eq!(
            mars.atmosphere.unwrap().atmosphere(mars.radius_m as f32),
            atmosphere
        );
        // Everything else is as it was, comments included.
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("// [T99]   M. Tomasko et al."));
        let original = Scene::parse(&default_source(), "x").unwrap();
        for (a, b) in original.bodies.iter().zip(&loaded.bodies) {
            if a.name != "Mars" {
                assert_eq!(a, b);
            }
        }
        // The previous file is kept.
        let backup = std::fs::read_to_string(path.with_extension("ron.bak")).unwrap();
        assert_eq!(backup, default_source());
    }

    #[test]
    fn an_airless_body_gains_an_atmosphere() {
        let source = default_source();
        let moon_air = Atmosphere::earth().scaled_to(1.7374e6);
        let text = with_atmosphere(&source, "x", "Moon", &moon_air).unwrap();
        let scene = Scene::parse(&text, "x").unwrap();
        let moon = scene.bodies.iter().find(|b| b.name == "Moon").unwrap();
        assert_eq!(
            moon.atmosphere.unwrap().atmosphere(moon.radius_m as f32),
            moon_air
        );
    }

    #[test]
    fn a_surface_is_replaced_or_added_and_nothing_else_changes() {
        use orrery_systems::scene::with_surface;
        use orrery_systems::surface::SurfaceSpec;
        let source = default_source();
        let before = Scene::parse(&source, "x").unwrap();
        let dunes = SurfaceSpec::Desert {
            seed: 77,
            dark_share: 0.123,
            polar_caps_deg: 71.5,
        };
        let banded = SurfaceSpec::Hazy {
            seed: 8,
            colour: [0.5, 0.4, 0.3],
            contrast: 0.05,
        };
        let text = with_surface(&source, "x", "Mars", &dunes).unwrap();
        // Saturn has no surface line: one is added.
        let text = with_surface(&text, "x", "Saturn", &banded).unwrap();
        let after = Scene::parse(&text, "x").unwrap();
        for (a, b) in before.bodies.iter().zip(&after.bodies) {
            match a.name.as_str() {
                "Mars" => assert_eq!(b.surface, Some(dunes)),
                "Saturn" => assert_eq!(b.surface, Some(banded)),
                _ => assert_eq!(a, b),
            }
            assert_eq!(a.atmosphere, b.atmosphere);
        }
        // The comments stay.
        assert_eq!(source.matches("//").count(), text.matches("//").count());
    }

    /// Up to the rename the file is the old one; after it, with only the
    /// folder's sync to go, it is the new one.
    #[test]
    fn an_interrupted_save_leaves_the_old_file_or_the_new_one() {
        let new_text = with_atmosphere(&default_source(), "x", "Mars", &edited_mars()).unwrap();
        for step in SAVE_STEPS {
            let path = scratch(&format!("interrupted_{step}.ron"));
            let error = write_atomically(&path, &new_text, &mut |at| {
                if at == step {
                    Err(std::io::Error::other(format!("power cut at {at}")))
                } else {
                    Ok(())
                }
            })
            .unwrap_err();
            assert!(error.to_string().contains(step));
            let expected = if step == "sync-folder" {
                new_text.clone()
            } else {
                default_source()
            };
            assert_eq!(
                std::fs::read_to_string(&path).unwrap(),
                expected,
                "after a failure at {step}"
            );
            let mut temporary = path.clone().into_os_string();
            temporary.push(".saving");
            assert!(
                !PathBuf::from(temporary).exists(),
                "a temporary file is left after {step}"
            );
        }
    }

    /// A second save of the same file begun while the first is about to
    /// rename its temporary into place, and failing before it writes (a
    /// full disk, say), leaves the first one's text: it once emptied the
    /// temporary that became the file.
    #[test]
    fn a_second_save_at_once_leaves_the_first_whole() {
        let path = scratch("at_once.ron");
        let first_text = with_atmosphere(&default_source(), "x", "Mars", &edited_mars()).unwrap();
        let (at_rename, first_waits) = std::sync::mpsc::channel();
        let (go_on, first_goes) = std::sync::mpsc::channel();
        let (first_done, first_ended) = std::sync::mpsc::channel();
        let first = {
            let (path, text) = (path.clone(), first_text.clone());
            std::thread::spawn(move || {
                let saved = write_atomically(&path, &text, &mut |step| {
                    if step == "rename" {
                        at_rename.send(()).unwrap();
                        first_goes.recv().unwrap();
                    }
                    Ok(())
                });
                first_done.send(()).unwrap();
                saved
            })
        };
        first_waits.recv().unwrap();
        let second = write_atomically(&path, "(bodies: [])", &mut |step| {
            if step == "write" {
                // The first save finishes between this one's opening of the
                // temporary and its writing.
                go_on.send(()).unwrap();
                first_ended.recv().unwrap();
                return Err(std::io::Error::other("no space left"));
            }
            Ok(())
        });
        let _ = go_on.send(());
        let first = first.join().unwrap();
        assert!(first.is_ok(), "{first:?}");
        assert!(second.is_err(), "the second save went through");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), first_text);
    }

    #[test]
    fn saving_into_a_broken_file_changes_nothing() {
        let path = scratch("broken.ron");
        std::fs::write(&path, "(distance_scale: 0.1, bodies: [").unwrap();
        let error = save_atmosphere(&path, "Mars", &edited_mars()).unwrap_err();
        assert!(error.to_string().contains("broken.ron"), "{error}");
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "(distance_scale: 0.1, bodies: ["
        );
    }
}

/// The presets the accuracy report measures are the scene's atmospheres,
/// not copies that have drifted from them.
#[test]
fn the_presets_mirror_the_default_scene() {
    use orrery_systems::atmosphere::Atmosphere;
    let scene = Scene::parse(&default_source(), "solar_system.ron").unwrap();
    let of = |name: &str| {
        let body = scene.bodies.iter().find(|b| b.name == name).unwrap();
        body.atmosphere.unwrap().atmosphere(body.radius_m as f32)
    };
    assert_eq!(of("Earth"), Atmosphere::earth());
    assert_eq!(of("Mars"), Atmosphere::mars_like());
    assert_eq!(of("Venus"), Atmosphere::venus_like());
    assert_eq!(of("Titan"), Atmosphere::titan_like());
}

mod albedo_maps {
    use super::*;
    use orrery_systems::albedo_map::AlbedoMap;
    use orrery_systems::simulation::Simulation;

    const SCENE: &str = r#"(
    bodies: [
        (name: "Star", radius_m: 7.0e8, star: Some((temperature_k: 5772.0, luminosity_suns: 1.0))),
        (
            name: "Rock",
            parent: Some("Star"),
            radius_m: 1.0e6,
            orbit: Some((semi_major_axis_m: 1.5e11, period_days: 365.25)),
            albedo_map: Some("MAP"),
        ),
    ],
)"#;

    /// A folder holding a 4 x 2 RGB picture and the scene naming `map`.
    fn folder(name: &str, map: &str) -> PathBuf {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let file = std::fs::File::create(dir.join("ground.png")).unwrap();
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), 4, 2);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let pixels: Vec<u8> = (0..24).map(|i| (i * 10) as u8).collect();
        encoder
            .write_header()
            .unwrap()
            .write_image_data(&pixels)
            .unwrap();
        std::fs::write(dir.join("not_a_picture.png"), "plain text").unwrap();
        std::fs::write(dir.join("scene.ron"), SCENE.replace("MAP", map)).unwrap();
        dir
    }

    #[test]
    fn a_picture_is_read_beside_the_scene_and_given_to_its_body() {
        let dir = folder("albedo-map-read", "ground.png");
        let scene = Scene::load(&dir.join("scene.ron")).unwrap();
        let map = &scene.albedo_maps["Rock"];
        assert_eq!((map.width, map.height), (4, 2));
        // RGB gains an opaque alpha.
        assert_eq!(map.rgba[..8], [0, 10, 20, 255, 30, 40, 50, 255]);
        let sim = Simulation::new(&scene, 2);
        let mut maps = sim.world.try_query::<&AlbedoMap>().unwrap();
        assert_eq!(maps.iter(&sim.world).count(), 1);
    }

    #[test]
    fn a_missing_or_broken_picture_is_an_error_at_its_line() {
        for (map, says) in [
            ("nothing.png", "nothing.png"),
            ("not_a_picture.png", "not_a_picture.png"),
        ] {
            let dir = folder("albedo-map-errors", map);
            let path = dir.join("scene.ron");
            let error = Scene::load(&path).expect_err("the scene should be refused");
            let source = std::fs::read_to_string(&path).unwrap();
            assert_eq!(error.line, line_of(&source, "albedo_map"), "{error}");
            assert!(error.column > 1, "{error}");
            assert!(
                error.message.contains(says) && error.message.starts_with("Rock: "),
                "{error}"
            );
        }
    }
}
