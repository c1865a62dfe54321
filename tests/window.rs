//! The window as a user starts it: under a display, and without one.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use orrery_systems::body::srgb_to_linear;

/// Runs the binary with `args`, after `configure` has adjusted the
/// command; kills it if it outlives `limit`, so that a hang fails the test
/// instead of stalling the suite.
fn orrery(args: &[&str], configure: impl FnOnce(&mut Command), limit: Duration) -> Output {
    finish(start(args, configure), args, limit)
}

/// Starts the binary with `args`, after `configure` has adjusted the
/// command.
fn start(args: &[&str], configure: impl FnOnce(&mut Command)) -> Child {
    let mut command = Command::new(env!("CARGO_BIN_EXE_orrery"));
    command
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    configure(&mut command);
    command.spawn().expect("the orrery binary starts")
}

/// Waits for `child`, started with `args`, killing it if it outlives
/// `limit`.
fn finish(mut child: Child, args: &[&str], limit: Duration) -> Output {
    let deadline = Instant::now() + limit;
    while child
        .try_wait()
        .expect("the child can be waited on")
        .is_none()
    {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("orrery {args:?} ran longer than {limit:?}");
        }
        thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().expect("the output can be read")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn without_a_display_it_names_the_headless_command() {
    let output = orrery(
        &["--frames", "1"],
        |command| {
            command
                .env_remove("DISPLAY")
                .env_remove("WAYLAND_DISPLAY")
                .env_remove("WAYLAND_SOCKET");
        },
        Duration::from_secs(60),
    );
    let message = text(&output.stderr);
    assert!(!output.status.success(), "{message}");
    // 101 is Rust's exit status for a panic.
    assert_ne!(output.status.code(), Some(101), "{message}");
    assert!(!message.contains("panicked"), "{message}");
    assert_eq!(message.lines().count(), 1, "{message}");
    assert!(message.contains("cannot open a window"), "{message}");
    assert!(
        message.contains("orrery render --scene assets/solar_system.ron"),
        "{message}"
    );
}

#[test]
#[ignore = "needs an X server: xvfb-run -a cargo test --test window -- --ignored"]
fn draws_thirty_frames_under_x_and_exits() {
    let output = orrery(&["--frames", "30"], |_| {}, Duration::from_secs(300));
    let (said, complained) = (text(&output.stdout), text(&output.stderr));
    assert!(output.status.success(), "{said}\n{complained}");
    assert!(said.contains("orrery: drawing with "), "{said}");
    assert!(said.contains("drew 30 frames"), "{said}");
    assert!(!complained.contains("panicked"), "{complained}");
}

/// The size and RGBA pixels of the PNG at `path`.
fn read_rgba(path: &Path) -> ((u32, u32), Vec<u8>) {
    let file = std::io::BufReader::new(
        std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    );
    let mut reader = png::Decoder::new(file).read_info().expect("a PNG header");
    let mut rgba = vec![0; reader.output_buffer_size().expect("a sane size")];
    let info = reader.next_frame(&mut rgba).expect("PNG pixels");
    assert_eq!(info.color_type, png::ColorType::Rgba);
    rgba.truncate(info.buffer_size());
    ((info.width, info.height), rgba)
}

/// A fresh folder for one test's files.
fn scratch(name: &str) -> PathBuf {
    let folder = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    folder
}

/// Mean sRGB colour of the pixels of an RGBA image `width` wide in the
/// rectangle from `(x0, y0)` to `(x1, y1)`, exclusive.
fn mean(rgba: &[u8], width: u32, (x0, y0): (u32, u32), (x1, y1): (u32, u32)) -> [f64; 3] {
    let mut sum = [0.0; 3];
    for y in y0..y1 {
        for x in x0..x1 {
            let at = ((y * width + x) * 4) as usize;
            for (c, total) in sum.iter_mut().enumerate() {
                *total += f64::from(rgba[at + c]);
            }
        }
    }
    sum.map(|s| s / f64::from((x1 - x0) * (y1 - y0)))
}

#[test]
#[ignore = "needs an X server: xvfb-run -a cargo test --test window -- --ignored"]
fn compare_mode_splits_the_window_and_saves_its_screenshot() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare-sunset.png");
    let _ = std::fs::remove_file(&path);
    let output = orrery(
        &[
            "--compare",
            "Earth,Mars,Titan",
            "--frames",
            "4",
            "--screenshot",
            path.to_str().unwrap(),
        ],
        |_| {},
        Duration::from_secs(300),
    );
    let (said, complained) = (text(&output.stdout), text(&output.stderr));
    assert!(output.status.success(), "{said}\n{complained}");
    assert!(said.contains("drew 4 frames"), "{said}");
    let (size, rgba) = read_rgba(&path);
    // The window opens at 1280 × 720, which the screen has room for.
    assert_eq!(size, (1280, 720));
    // Three columns of 425 or 426 pixels. With a 70° field of view pitched
    // 8° up, the horizon is tan(8°) / tan(35°) = 0.20 of the half height
    // below the middle, at y = 432, and the light, 3° up, is at the middle
    // of each column near y = 405. The sky is sampled 25 to 35° above the
    // horizon (y 150 to 220), to the right of the labels and clear of the
    // toolbar, the compare window and the light's own glare.
    let sky = |column: u32| {
        mean(
            &rgba,
            1280,
            (column * 427 + 250, 150),
            (column * 427 + 400, 220),
        )
    };
    let (earth, mars, titan) = (sky(0), sky(1), sky(2));
    let report = format!("Earth {earth:.0?}, Mars {mars:.0?}, Titan {titan:.0?}");
    // Titan's haze has a vertical optical depth of 3 to 6.5; toward a light
    // 3° up, through an air mass of about 7, that is at least 20, so single
    // scattering leaves e^-20 of the light and drew the sky black. Every
    // order, the default, lights it from the haze above: orange, the blue
    // absorbed.
    let [r, g, b] = titan;
    assert!(r > 60.0 && r > g && g > b, "{report}");
    assert!(earth.iter().chain(&mars).all(|&c| c > 60.0), "{report}");
    // Colour ratios of the radiance itself, with the sRGB encoding undone:
    // below its knee the tone curve is k L, and k cancels. Above it the
    // curve desaturates toward white, which only narrows the ratios.
    let radiance = |c: [f64; 3]| c.map(|v| srgb_to_linear(v / 255.0));
    let (earth, mars) = (radiance(earth), radiance(mars));
    let (earth_blue, mars_blue) = (earth[2] / earth[0], mars[2] / mars[0]);
    let report =
        format!("{report}; blue/red of the radiance: Earth {earth_blue:.2}, Mars {mars_blue:.2}");
    // Mars's dust scatters red 2.15 times as strongly as blue (43.7 against
    // 20.3 per Mm), and its thin air adds almost no Rayleigh blue: a
    // butterscotch sky. (Its extinction is highest in the red, which blues
    // the light along the low sun's path and keeps the ratio below 2.15.)
    assert!(mars_blue < 1.0 / 1.3, "{report}");
    // The Earth's sky is Rayleigh's, 5.7 times stronger in the blue than in
    // the red, so however reddened its sunset light, it stays clearly
    // bluer than Mars's.
    assert!(earth_blue > 1.25 * mars_blue, "{report}");
}

/// The rectangles a `--layout-report` wrote.
fn layout(path: &Path) -> orrery::ui::dock::LayoutReport {
    let text = std::fs::read_to_string(path).unwrap();
    ron::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn rect([l, t, r, b]: [f32; 4]) -> egui::Rect {
    egui::Rect::from_min_max(egui::pos2(l, t), egui::pos2(r, b))
}

#[test]
#[ignore = "needs an X server: xvfb-run -a cargo test --test window -- --ignored"]
fn panels_and_labels_open_apart_at_1280x720_and_1920x1080() {
    let folder = scratch("layout");
    // Bodies and Time, as on a first run, with Light and Bookmarks opened.
    std::fs::write(
        folder.join("settings.ron"),
        r#"(open_panels: ["Bodies", "Time", "Light", "Bookmarks"])"#,
    )
    .unwrap();
    for size in ["1280x720", "1920x1080"] {
        let shot = folder.join(format!("ui-{size}.png"));
        let report = folder.join(format!("ui-{size}.ron"));
        let output = orrery(
            &[
                "--size",
                size,
                "--frames",
                "6",
                "--screenshot",
                shot.to_str().unwrap(),
                "--layout-report",
                report.to_str().unwrap(),
            ],
            |command| {
                command.env("ORRERY_CONFIG_DIR", &folder);
            },
            Duration::from_secs(300),
        );
        let (said, complained) = (text(&output.stdout), text(&output.stderr));
        assert!(output.status.success(), "{said}\n{complained}");
        let report = layout(&report);
        let screen = rect(report.screen);
        let (width, height) = size.split_once('x').unwrap();
        assert_eq!(
            (screen.width(), screen.height()),
            (width.parse().unwrap(), height.parse().unwrap())
        );
        let names: Vec<&str> = report.panels.iter().map(|(n, _)| n.as_str()).collect();
        for wanted in [
            "Bodies",
            "Time",
            "Light",
            "Bookmarks",
            "orrery toolbar",
            "status",
        ] {
            assert!(
                names.contains(&wanted),
                "{size}: {wanted} not shown: {names:?}"
            );
        }
        let boxes: Vec<(&str, egui::Rect)> = report
            .panels
            .iter()
            .chain(&report.labels)
            .map(|(name, corners)| (name.as_str(), rect(*corners)))
            .collect();
        for (i, (a, ra)) in boxes.iter().enumerate() {
            assert!(
                screen.contains_rect(*ra),
                "{size}: {a} {ra:?} leaves the screen"
            );
            for (b, rb) in &boxes[i + 1..] {
                assert!(
                    !ra.intersects(*rb),
                    "{size}: {a} {ra:?} overlaps {b} {rb:?}"
                );
            }
        }
        // The middle quarter of the view is clear of every panel.
        let centre = egui::Rect::from_center_size(screen.center(), screen.size() / 4.0);
        for (name, panel) in &report.panels {
            assert!(
                !rect(*panel).intersects(centre),
                "{size}: {name} covers the centre"
            );
        }
        if std::env::var_os("ORRERY_UPDATE_SNAPSHOTS").is_some() {
            let kept = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("assets/screenshots")
                .join(format!("ui-{size}.png"));
            std::fs::copy(&shot, kept).unwrap();
        }
    }
}

/// Waits for the window of the process `pid` and presses `key` in it,
/// with xdotool, as a user would. Other tests' windows share the X server,
/// so the window is found by its process.
fn press_in_window(pid: u32, key: &str) {
    let deadline = Instant::now() + Duration::from_secs(120);
    let window = loop {
        let found = Command::new("xdotool")
            .args(["search", "--onlyvisible", "--pid", &pid.to_string()])
            .output()
            .expect("xdotool runs: apt-get install xdotool");
        let found = text(&found.stdout);
        if let Some(id) = found.lines().next() {
            break id.to_owned();
        }
        assert!(Instant::now() < deadline, "no window appeared");
        thread::sleep(Duration::from_millis(200));
    };
    // A few frames in, so that the view has settled.
    thread::sleep(Duration::from_secs(3));
    let pressed = Command::new("xdotool")
        .args(["windowfocus", "--sync", &window, "key", key])
        .status()
        .unwrap();
    assert!(pressed.success());
}

#[test]
#[ignore = "needs an X server and xdotool: xvfb-run -a cargo test --test window -- --ignored"]
fn f12_saves_the_view_and_render_redraws_the_same_picture() {
    let folder = scratch("f12");
    let shots = folder.join("shots");
    let args = ["--view", "assets/views/mars_sunset.ron", "--frames", "40"];
    let child = start(&args, |command| {
        command
            .env("ORRERY_SCREENSHOT_DIR", &shots)
            .env("ORRERY_CONFIG_DIR", &folder)
            .current_dir(env!("CARGO_MANIFEST_DIR"));
    });
    press_in_window(child.id(), "F12");
    let output = finish(child, &args, Duration::from_secs(300));
    assert!(output.status.success(), "{}", text(&output.stderr));
    let (png, view) = (shots.join("orrery-0001.png"), shots.join("orrery-0001.ron"));
    let ((width, height), window) = read_rgba(&png);
    let redrawn = folder.join("redrawn.png");
    let output = orrery(
        &[
            "render",
            "--view",
            view.to_str().unwrap(),
            "--size",
            &format!("{width}x{height}"),
            "--out",
            redrawn.to_str().unwrap(),
        ],
        |_| {},
        Duration::from_secs(300),
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    let (size, offscreen) = read_rgba(&redrawn);
    assert_eq!(size, (width, height));
    // The same renderer on the same adapter: the picture agrees to a level
    // or two of 255 on average, with no UI in either.
    let differences: Vec<u32> = window
        .iter()
        .zip(&offscreen)
        .map(|(a, b)| u32::from(a.abs_diff(*b)))
        .collect();
    let mean = f64::from(differences.iter().sum::<u32>()) / differences.len() as f64;
    let large = differences.iter().filter(|&&d| d > 16).count();
    assert!(mean < 1.0, "mean difference {mean}");
    assert!(
        large * 1000 < differences.len(),
        "{large} channels differ by more than 16"
    );
}

#[test]
#[ignore = "needs an X server: xvfb-run -a cargo test --test window -- --ignored"]
fn the_next_run_opens_with_the_panels_and_the_view_of_the_last() {
    let folder = scratch("next-run");
    std::fs::write(
        folder.join("settings.ron"),
        r#"(open_panels: ["Bodies", "Light"], labels: false,
            exposure: Some((mode: Auto, compensation_ev: 1.5)))"#,
    )
    .unwrap();
    let run = |args: &[&str]| {
        let report = folder.join("layout.ron");
        let mut all = vec!["--frames", "3", "--layout-report", report.to_str().unwrap()];
        all.extend_from_slice(args);
        let output = orrery(
            &all,
            |command| {
                command
                    .env("ORRERY_CONFIG_DIR", &folder)
                    .current_dir(env!("CARGO_MANIFEST_DIR"));
            },
            Duration::from_secs(300),
        );
        assert!(output.status.success(), "{}", text(&output.stderr));
        layout(&report)
    };
    let first = run(&["--view", "assets/views/mars_noon.ron"]);
    let names = |report: &orrery::ui::dock::LayoutReport| -> Vec<String> {
        report.panels.iter().map(|(n, _)| n.clone()).collect()
    };
    assert!(names(&first).contains(&"Light".to_owned()));
    assert!(!names(&first).contains(&"Time".to_owned()));
    assert!(first.labels.is_empty(), "labels were turned off");
    let kept = orrery::settings::Settings::load(&folder.join("settings.ron"))
        .unwrap()
        .expect("written on exit");
    assert_eq!(
        kept.last_view.as_ref().map(|v| v.focus.as_str()),
        Some("Mars")
    );
    // No view asked for: the last one, and the same panels.
    let second = run(&[]);
    assert_eq!(names(&second), names(&first));
    let kept = orrery::settings::Settings::load(&folder.join("settings.ron"))
        .unwrap()
        .unwrap();
    assert_eq!(kept.last_view.map(|v| v.focus), Some("Mars".to_owned()));
    // The first run's view file made it manual; the second kept that.
    assert_eq!(
        kept.exposure.map(|e| (e.mode, e.compensation_ev)),
        Some((orrery::exposure::ExposureMode::Manual, 1.5))
    );
}

#[test]
#[ignore = "needs an X server: xvfb-run -a cargo test --test window -- --ignored"]
fn a_damaged_settings_file_is_told_once_set_aside_and_replaced() {
    let folder = scratch("damaged-settings");
    let damaged = "(open_panels: [\"Bodies\"";
    std::fs::write(folder.join("settings.ron"), damaged).unwrap();
    let output = orrery(
        &["--frames", "3"],
        |command| {
            command.env("ORRERY_CONFIG_DIR", &folder);
        },
        Duration::from_secs(300),
    );
    let complained = text(&output.stderr);
    assert!(output.status.success(), "{complained}");
    let told: Vec<&str> = complained
        .lines()
        .filter(|line| line.contains("settings"))
        .collect();
    assert_eq!(told.len(), 1, "{complained}");
    assert!(told[0].contains("settings.ron:1:"), "{}", told[0]);
    assert_eq!(
        std::fs::read_to_string(folder.join("settings.ron.damaged")).unwrap(),
        damaged
    );
    // The window wrote good settings on exit, and they load.
    orrery::settings::Settings::load(&folder.join("settings.ron"))
        .unwrap()
        .expect("written on exit");
}
