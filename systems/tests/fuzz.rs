//! The scene and view parsers under byte-level mutations of the shipped
//! files: each mutated input gives a scene or view, or an error with its
//! place, never a panic or a hang, and every atmosphere of a scene that
//! loads passes `validate`, so no NaN reaches a table.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

use orrery_systems::scene::Scene;
use orrery_systems::view::ViewSpec;

/// How long one parse may take, well above what a well-formed file takes.
const PER_INPUT: Duration = Duration::from_millis(100);

/// Tokens a mutation may write in, chosen to reach the parsers' and the
/// checks' edges: non-numbers, extremes, and RON's structure.
const TOKENS: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "-1e308",
    "1e309",
    "0",
    "-0.0",
    "1e-320",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "Some(",
    "None",
    "//",
    "/*",
    "\u{0}",
    "é",
    "18446744073709551616",
];

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

/// The shipped scenes and views, each as (is a scene, text).
fn seeds() -> Vec<(bool, Vec<u8>)> {
    let mut seeds: Vec<(bool, Vec<u8>)> = ["solar_system.ron", "binary_system.ron"]
        .iter()
        .map(|name| (true, std::fs::read(assets().join(name)).unwrap()))
        .collect();
    let mut views: Vec<PathBuf> = std::fs::read_dir(assets().join("views"))
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .collect();
    views.sort();
    seeds.extend(
        views
            .iter()
            .map(|path| (false, std::fs::read(path).unwrap())),
    );
    seeds
}

/// One edit of a file's bytes; positions are taken modulo the file's
/// length, and lengths cut at its end.
#[derive(Clone, Debug)]
enum Edit {
    Flip {
        at: usize,
        bit: u8,
    },
    Insert {
        at: usize,
        byte: u8,
    },
    Delete {
        at: usize,
        len: usize,
    },
    Duplicate {
        at: usize,
        len: usize,
    },
    Token {
        at: usize,
        token: usize,
        replace: usize,
    },
    /// A stretch of another seed, spliced in.
    Splice {
        at: usize,
        seed: usize,
        from: usize,
        len: usize,
    },
}

fn edit() -> impl Strategy<Value = Edit> {
    let at = any::<usize>();
    prop_oneof![
        (at, 0u8..8).prop_map(|(at, bit)| Edit::Flip { at, bit }),
        (at, any::<u8>()).prop_map(|(at, byte)| Edit::Insert { at, byte }),
        (at, 1usize..64).prop_map(|(at, len)| Edit::Delete { at, len }),
        (at, 1usize..256).prop_map(|(at, len)| Edit::Duplicate { at, len }),
        (at, 0..TOKENS.len(), 0usize..12).prop_map(|(at, token, replace)| Edit::Token {
            at,
            token,
            replace
        }),
        (at, any::<usize>(), any::<usize>(), 1usize..512).prop_map(|(at, seed, from, len)| {
            Edit::Splice {
                at,
                seed,
                from,
                len,
            }
        }),
    ]
}

fn apply(bytes: &mut Vec<u8>, edit: &Edit, seeds: &[(bool, Vec<u8>)]) {
    let span = |at: usize, len: usize, bytes: &Vec<u8>| {
        let start = at.checked_rem(bytes.len()).unwrap_or(0);
        (start, (start + len).min(bytes.len()))
    };
    match *edit {
        Edit::Flip { at, bit } => {
            if !bytes.is_empty() {
                let at = at % bytes.len();
                bytes[at] ^= 1 << bit;
            }
        }
        Edit::Insert { at, byte } => bytes.insert(at % (bytes.len() + 1), byte),
        Edit::Delete { at, len } => {
            let (start, end) = span(at, len, bytes);
            bytes.drain(start..end);
        }
        Edit::Duplicate { at, len } => {
            let (start, end) = span(at, len, bytes);
            let copy: Vec<u8> = bytes[start..end].to_vec();
            bytes.splice(end..end, copy);
        }
        Edit::Token { at, token, replace } => {
            let (start, end) = span(at, replace, bytes);
            bytes.splice(start..end, TOKENS[token].bytes());
        }
        Edit::Splice {
            at,
            seed,
            from,
            len,
        } => {
            let other = &seeds[seed % seeds.len()].1;
            let from = from % other.len();
            let piece = other[from..(from + len).min(other.len())].to_vec();
            let at = at % (bytes.len() + 1);
            bytes.splice(at..at, piece);
        }
    }
}

/// Parses `text` as a scene or a view, within [`PER_INPUT`]; a scene that
/// loads has only atmospheres that `validate` accepts. Counts the inputs
/// that load in `loaded`.
fn parses_safely(scene: bool, text: &str, loaded: &AtomicUsize) -> Result<(), TestCaseError> {
    let start = Instant::now();
    if scene {
        if let Ok(parsed) = Scene::parse(text, "mutated.ron") {
            loaded.fetch_add(1, Ordering::Relaxed);
            for body in &parsed.bodies {
                if let Some(spec) = &body.atmosphere {
                    let atmosphere = spec.atmosphere(body.radius_m as f32);
                    prop_assert!(
                        atmosphere.validate().is_ok(),
                        "{}: a loaded atmosphere fails validate: {atmosphere:?}",
                        body.name
                    );
                }
            }
        }
    } else if ViewSpec::parse(text, "mutated.ron").is_ok() {
        loaded.fetch_add(1, Ordering::Relaxed);
    }
    let took = start.elapsed();
    prop_assert!(took < PER_INPUT, "a parse took {took:?}");
    Ok(())
}

/// Runs `cases` mutated inputs, each of one to eight edits of a seed; a
/// share of them still load, so the checks past the parser are reached.
fn fuzz(cases: u32) {
    let loaded = AtomicUsize::new(0);
    let seeds = seeds();
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let strategy = (any::<usize>(), proptest::collection::vec(edit(), 1..8));
    let result = runner.run(&strategy, |(seed, edits)| {
        let (scene, original) = &seeds[seed % seeds.len()];
        let mut bytes = original.clone();
        for edit in &edits {
            apply(&mut bytes, edit, &seeds);
        }
        // The parsers take text: invalid UTF-8 never reaches them from a
        // file (reading it fails first), so it is mended here.
        parses_safely(*scene, &String::from_utf8_lossy(&bytes), &loaded)
    });
    if let Err(failure) = result {
        panic!("{failure}");
    }
    let loaded = loaded.into_inner();
    assert!(
        loaded * 50 > cases as usize,
        "only {loaded} of {cases} mutated inputs loaded"
    );
}

#[test]
fn mutated_scenes_and_views_load_or_are_refused() {
    fuzz(3_000);
}

#[test]
#[ignore = "100 000 inputs, a few minutes: cargo test -p orrery-systems --test fuzz -- --ignored"]
fn a_hundred_thousand_mutated_scenes_and_views_load_or_are_refused() {
    fuzz(100_000);
    // No input's parse grew the process past a gibibyte.
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let peak_kib: u64 = status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.split_whitespace().next()?.parse().ok())
        .unwrap_or(0);
    assert!(peak_kib < 1 << 20, "peak resident memory {peak_kib} KiB");
}

#[test]
fn the_seeds_themselves_load() {
    for (scene, text) in seeds() {
        let text = String::from_utf8(text).unwrap();
        if scene {
            Scene::parse(&text, "seed").unwrap();
        } else {
            ViewSpec::parse(&text, "seed").unwrap();
        }
    }
}
