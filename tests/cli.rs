//! The `orrery` binary as a user meets it: exit statuses, messages and the
//! files it writes.

use std::fs;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn orrery(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_orrery"))
        .args(args)
        .output()
        .expect("the orrery binary runs")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A path of its own for each test, so that tests run in parallel.
fn scratch(name: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_file(&path);
    path
}

struct Decoded {
    width: u32,
    height: u32,
    /// One byte a pixel.
    grey: Vec<u8>,
}

fn decode(path: &Path) -> Decoded {
    let file = BufReader::new(fs::File::open(path).expect("the PNG exists"));
    let mut reader = png::Decoder::new(file).read_info().expect("a PNG header");
    let mut buffer = vec![0; reader.output_buffer_size().expect("a sane size")];
    let info = reader.next_frame(&mut buffer).expect("PNG pixels");
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let channels = info.color_type.samples();
    assert!(
        matches!(
            info.color_type,
            png::ColorType::Grayscale | png::ColorType::Rgb
        ),
        "{:?}",
        info.color_type
    );
    buffer.truncate(info.buffer_size());
    Decoded {
        width: info.width,
        height: info.height,
        // Red stands for grey in an RGB image.
        grey: buffer.iter().step_by(channels).copied().collect(),
    }
}

#[test]
fn table_writes_the_four_channels_side_by_side() {
    let path = scratch("earth-32x16.png");
    let output = orrery(&[
        "table",
        "--preset",
        "earth",
        "--size",
        "32x16",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let said = stdout(&output);
    assert_eq!(said.lines().count(), 1, "{said}");
    assert!(said.contains(path.to_str().unwrap()), "{said}");
    assert!(said.contains(" ms"), "{said}");

    let image = decode(&path);
    let (w, h) = (32, 16);
    assert_eq!((image.width, image.height), (4 * w + 3 * 4, h));
    let at = |column: u32, row: u32| image.grey[(row * image.width + column) as usize];
    // Straight down from the ground hits the planet: no density there.
    assert_eq!(at(0, h - 1), 0);
    // Straight up from the ground: full density.
    assert_eq!(at(0, 0), 255);
    assert!((0..w).any(|column| at(column, 0) > 0));
    for row in 0..h {
        for gap in 0..3 {
            for column in 0..4 {
                assert_eq!(
                    at(w + gap * (w + 4) + column, row),
                    0,
                    "gap {gap}, row {row}"
                );
            }
        }
    }
    // Optical lengths are normalised per channel: each panel reaches white.
    for panel in [1, 3] {
        let left = panel * (w + 4);
        let max = (0..h)
            .flat_map(|row| (left..left + w).map(move |column| (column, row)))
            .map(|(column, row)| at(column, row))
            .max();
        assert_eq!(max, Some(255), "panel {panel}");
    }
}

#[test]
fn uniform_layout_accepts_an_odd_height() {
    let path = scratch("oneil-uniform-8x5.png");
    let out = path.to_str().unwrap();
    let args = |layout| {
        [
            "table",
            "--preset",
            "oneil-2004",
            "--layout",
            layout,
            "--size",
            "8x5",
            "--out",
            out,
        ]
    };
    let output = orrery(&args("uniform"));
    assert!(output.status.success(), "{}", stderr(&output));
    let image = decode(&path);
    assert_eq!((image.width, image.height), (4 * 8 + 3 * 4, 5));

    // The horizon layout needs an even number of rows.
    let output = orrery(&args("horizon"));
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr(&output).contains("table height"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn bad_input_exits_2_and_names_the_problem() {
    let path = scratch("never-written.png");
    let out = path.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["table", "--preset", "mars", "--out", out], "mars"),
        (
            &["table", "--preset", "earth", "--size", "3x", "--out", out],
            "3x",
        ),
        (
            &["table", "--preset", "earth", "--size", "1x8", "--out", out],
            "table width",
        ),
        (&["table", "--preset", "earth", "--size", "32x16"], "--out"),
        (&["table", "--preset", "earth", "--out"], "--out"),
        (&["table", "--preset", "earth", "--bogus", "1"], "--bogus"),
        (&["accuracy", "--directions", "eight"], "eight"),
        (&["orbit"], "orbit"),
        // Compare mode's bodies are checked against the scene before any
        // window opens.
        (
            &["--compare", "Earth,Vulcan", "--frames", "1"],
            "no body named `Vulcan`",
        ),
        (&["--compare", "Sun", "--frames", "1"], "Sun is a star"),
        (&["--compare", "Earth,Mars,Titan,Venus,Moon"], "at most 4"),
        (&["--compare", "Earth,,Mars"], "separated by commas"),
        (
            &["--compare", "Earth,Earth without Vulcan"],
            "no body named `Vulcan`",
        ),
        (
            &["--compare", "Earth without earth"],
            "Earth without Earth: a viewport cannot leave out the body it stands on",
        ),
        (
            &["--compare", "Mars without Earth"],
            "Mars without Earth: Moon orbits Earth, so leave Moon out too",
        ),
        (
            &["--compare", "Earth without"],
            "BODY without BODY[+BODY...]",
        ),
        (
            &["--exposure", "0"],
            "`--exposure` expects a number above 0",
        ),
        (&["--screenshot", out], "needs `--frames`"),
        (&["--orders", "every"], "not `every`"),
        (
            &["eclipses", "--body", "Vulcan"],
            "no body named \"Vulcan\"",
        ),
        (
            &["eclipses", "--body", "Earth", "--from", "soon"],
            "got `soon`",
        ),
        (
            &[
                "render", "--view", "v.ron", "--orders", "both", "--out", out,
            ],
            "`--orders`",
        ),
    ];
    for (args, problem) in cases {
        let output = orrery(args);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {message}");
        assert!(message.contains(problem), "{args:?}: {message}");
        assert!(message.contains("orrery --help"), "{args:?}: {message}");
        assert_eq!(message.lines().count(), 1, "{args:?}: {message}");
        assert!(output.stdout.is_empty(), "{args:?}");
    }
    assert!(!path.exists());
}

#[test]
fn unwritable_output_exits_1_naming_the_path() {
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("no-such-dir/table.png");
    let output = orrery(&[
        "table",
        "--preset",
        "earth",
        "--size",
        "4x4",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        stderr(&output).contains(path.to_str().unwrap()),
        "{}",
        stderr(&output)
    );
}

// No arguments opens the window: see tests/window.rs.
#[test]
fn help_goes_to_stdout() {
    for spelling in ["--help", "help", "-h"] {
        let output = orrery(&[spelling]);
        assert!(output.status.success(), "{spelling}");
        let said = stdout(&output);
        assert!(said.contains("orrery table --preset"), "{spelling}");
        assert!(said.contains("--frames N"), "{spelling}");
    }
}

#[test]
fn accuracy_prints_a_markdown_table() {
    let output = orrery(&["accuracy", "--directions", "8"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("| atmosphere | layout | samples | median | 99th percentile | worst | vertices |")
    );
    assert!(lines.next().unwrap().starts_with("| --- |"));
    let rows: Vec<Vec<&str>> = lines
        .map(|line| {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            assert_eq!(cells.len(), 9, "{line}");
            cells[1..8].to_vec()
        })
        .collect();
    let presets = [
        "earth",
        "oneil-2004",
        "mars-like",
        "venus-like",
        "titan-like",
    ];
    assert_eq!(rows.len(), presets.len() * 2 * 5, "{text}");
    for preset in presets {
        for layout in ["horizon", "uniform"] {
            let samples: Vec<&str> = rows
                .iter()
                .filter(|row| row[0] == preset && row[1] == layout)
                .map(|row| row[2])
                .collect();
            assert_eq!(samples, ["3", "4", "8", "16", "64"], "{preset} {layout}");
        }
    }
    for row in &rows {
        for percent in &row[3..6] {
            let number = percent.strip_suffix('%').expect("a percentage");
            let (_, decimals) = number.split_once('.').expect("decimals");
            assert_eq!(decimals.len(), 2, "{percent}");
            assert!(number.parse::<f32>().unwrap() >= 0.0, "{percent}");
        }
        assert!(row[6].parse::<usize>().unwrap() > 0, "{row:?}");
    }
}

#[test]
fn render_writes_the_view_as_a_png() {
    let out = scratch("render-earth-noon.png");
    let view = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/views/earth_noon.ron");
    let output = orrery(&[
        "render",
        "--view",
        view,
        "--size",
        "64x36",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(stdout(&output).contains("64x36"), "{}", stdout(&output));
    let file = BufReader::new(fs::File::open(&out).expect("the PNG exists"));
    let reader = png::Decoder::new(file).read_info().expect("a PNG header");
    assert_eq!((reader.info().width, reader.info().height), (64, 36));
}

/// The RGBA pixels of the Earth's sunset rendered small with `orders`.
fn sunset_with(orders: &str) -> Vec<u8> {
    let out = scratch(&format!("render-earth-sunset-{orders}.png"));
    let view = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/views/earth_sunset.ron");
    let output = orrery(&[
        "render",
        "--view",
        view,
        "--size",
        "64x36",
        "--orders",
        orders,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let file = BufReader::new(fs::File::open(&out).expect("the PNG exists"));
    let mut reader = png::Decoder::new(file).read_info().expect("a PNG header");
    let mut rgba = vec![0; reader.output_buffer_size().expect("a sane size")];
    reader.next_frame(&mut rgba).expect("PNG pixels");
    rgba
}

#[test]
fn render_draws_the_orders_it_is_told() {
    let (single, all) = (sunset_with("single"), sunset_with("all"));
    // The higher orders and the sky's light on the ground only add light:
    // no pixel darker (but for rounding), and the picture brighter. A
    // pixel's brightest channel is what the tone curve keeps in order: past
    // its knee it scales the others down as the brightest one compresses.
    let peak = |rgba: &[u8]| -> Vec<u8> {
        rgba.chunks_exact(4)
            .map(|p| p[0].max(p[1]).max(p[2]))
            .collect()
    };
    for (i, (a, b)) in peak(&single).iter().zip(&peak(&all)).enumerate() {
        assert!(
            u16::from(*b) + 1 >= u16::from(*a),
            "pixel {i}: brightest channel {a} with one order, {b} with all"
        );
    }
    let sum = |p: &[u8]| p.iter().map(|&c| u64::from(c)).sum::<u64>();
    assert!(sum(&all) > sum(&single), "every order adds no light");
}

#[test]
fn render_refuses_bad_views_and_scenes_with_their_place() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let view = dir.join("broken-view.ron");
    fs::write(&view, "(\n    focus: \"Earth\",\n    camera: Orbit,\n)\n").unwrap();
    let out = scratch("never-written.png");
    let output = orrery(&[
        "render",
        "--view",
        view.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    let message = stderr(&output);
    assert!(message.contains("broken-view.ron:3:"), "{message}");
    assert!(!out.exists());
    let good_view = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/views/earth_noon.ron");
    let binary = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/binary_system.ron");
    let output = orrery(&[
        "render",
        "--scene",
        binary,
        "--view",
        good_view,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(1));
    let message = stderr(&output);
    assert!(
        message.contains("no body named \"Earth\"") && message.contains("Verdant"),
        "{message}"
    );
    let output = orrery(&["render", "--out", out.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("--view"), "{}", stderr(&output));
}

/// One line of `orrery eclipses`: its text before the colon, and the
/// numbers after `start`, `greatest`, `end` and `magnitude`.
fn eclipse_fields(line: &str) -> (String, [f64; 4]) {
    let (what, rest) = line.split_once(": ").expect("a colon after the names");
    let number = |key: &str| -> f64 {
        let after = rest.split(&format!("{key} ")).nth(1).expect(key);
        after
            .split([' ', ','])
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no number after {key} in {line}"))
    };
    (
        what.to_owned(),
        ["start", "greatest", "end", "magnitude"].map(number),
    )
}

#[test]
fn eclipses_prints_the_next_ones_seen_from_a_body() {
    let output = orrery(&["eclipses", "--body", "Earth", "--count", "3"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    let fields: Vec<(String, [f64; 4])> = lines.iter().map(|l| eclipse_fields(l)).collect();
    assert!(
        fields
            .iter()
            .any(|(what, _)| what.ends_with("eclipse of Sun by Moon")),
        "{text}"
    );
    for (line, (what, [start, greatest, end, magnitude])) in lines.iter().zip(&fields) {
        let kind = what.split(' ').next().unwrap();
        assert!(["partial", "annular", "total"].contains(&kind), "{line}");
        assert!(0.0 < *start && start < greatest && greatest < end, "{line}");
        assert!(*magnitude > 0.0, "{line}");
        assert!(
            line.contains(" deg N ") && line.contains(" deg E"),
            "{line}"
        );
    }
    assert!(fields[0].1[0] < fields[1].1[0] && fields[1].1[0] < fields[2].1[0]);

    // From just after the first begins, in days, the second comes first.
    let from = format!("{}d", (fields[0].1[0] + 60.0) / 86_400.0);
    let output = orrery(&["eclipses", "--body", "Earth", "--from", &from]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(stdout(&output).lines().collect::<Vec<_>>(), [lines[1]]);

    // An unknown body is refused with the names the scene has.
    let output = orrery(&["eclipses", "--body", "Vulcan"]);
    assert_eq!(output.status.code(), Some(2));
    let message = stderr(&output);
    assert!(
        message.contains("Vulcan") && message.contains("Earth, "),
        "{message}"
    );
}
