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

/// The X window of the process `pid`, once it is shown. Other tests'
/// windows share the X server, so the window is found by its process.
fn window_of(pid: u32) -> String {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let found = Command::new("xdotool")
            .args(["search", "--onlyvisible", "--pid", &pid.to_string()])
            .output()
            .expect("xdotool runs: apt-get install xdotool");
        if let Some(id) = text(&found.stdout).lines().next() {
            return id.to_owned();
        }
        assert!(Instant::now() < deadline, "no window appeared");
        thread::sleep(Duration::from_millis(200));
    }
}

/// Runs xdotool with `args`, which must succeed.
fn xdotool(args: &[&str]) {
    assert!(xdotool_ran(args), "xdotool {args:?}");
}

/// Whether xdotool did what `args` asked; it fails on a window gone.
fn xdotool_ran(args: &[&str]) -> bool {
    Command::new("xdotool")
        .args(args)
        .status()
        .unwrap()
        .success()
}

/// Waits for the window of the process `pid` and presses `key` in it,
/// with xdotool, as a user would.
fn press_in_window(pid: u32, key: &str) {
    let window = window_of(pid);
    // A few frames in, so that the view has settled.
    thread::sleep(Duration::from_secs(3));
    xdotool(&["windowfocus", "--sync", &window, "key", key]);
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

/// One line of `--gpu-report`: the frame, the surface's size and the GPU
/// objects alive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct GpuLine {
    frame: u64,
    size: (u32, u32),
    /// Buffers, texture views, bind groups, buffer bytes and texture
    /// bytes.
    objects: [i64; 5],
}

fn gpu_report(path: &Path) -> Vec<GpuLine> {
    let report = std::fs::read_to_string(path).unwrap_or_default();
    report
        .lines()
        .skip(1)
        .filter_map(|line| {
            let values: Vec<i64> = line
                .split_whitespace()
                .map(|v| v.parse().ok())
                .collect::<Option<_>>()?;
            // A line being written is short.
            let [frame, width, height, objects @ ..] = values.as_slice() else {
                return None;
            };
            Some(GpuLine {
                frame: *frame as u64,
                size: (*width as u32, *height as u32),
                objects: objects.try_into().ok()?,
            })
        })
        .collect()
}

/// Each GPU count's least over `lines` and its most: staging buffers for
/// uploads come and go within a frame or two, so a leak shows as the least
/// of later frames passing the most of earlier ones.
fn least_and_most(lines: &[GpuLine]) -> ([i64; 5], [i64; 5]) {
    let mut least = [i64::MAX; 5];
    let mut most = [i64::MIN; 5];
    for line in lines {
        for (i, &value) in line.objects.iter().enumerate() {
            least[i] = least[i].min(value);
            most[i] = most[i].max(value);
        }
    }
    (least, most)
}

/// Whether each of `counts` is at most its partner in `limits`.
fn at_most(counts: &[i64], limits: &[i64]) -> bool {
    counts
        .iter()
        .zip(limits)
        .all(|(count, limit)| count <= limit)
}

/// Waits until the window has drawn `more` frames past those in `report`
/// now, and returns the report then.
fn frames_beyond(report: &Path, more: usize) -> Vec<GpuLine> {
    let wanted = gpu_report(report).len() + more;
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let lines = gpu_report(report);
        if lines.len() >= wanted {
            return lines;
        }
        assert!(
            Instant::now() < deadline,
            "the window stopped drawing after {} frames",
            lines.len()
        );
        thread::sleep(Duration::from_millis(100));
    }
}

#[test]
#[ignore = "needs an X server and xdotool: xvfb-run -a cargo test --test window -- --ignored"]
fn resizes_and_minimising_leave_it_drawing_with_no_more_on_the_gpu() {
    let folder = scratch("abuse");
    let report = folder.join("gpu.txt");
    let args = [
        "--size",
        "640x360",
        "--gpu-report",
        report.to_str().unwrap(),
    ];
    let child = start(&args, |command| {
        command.env("ORRERY_CONFIG_DIR", &folder);
    });
    let window = window_of(child.id());
    let before = frames_beyond(&report, 30);
    let before = &before[before.len() - 20..];
    assert!(before.iter().all(|line| line.size == (640, 360)));
    // Twice over: 200 sizes in 10 s, the extremes among them, the rest
    // spread between by a fixed sequence; then minimised and restored.
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut rounds = Vec::new();
    let mut lines = Vec::new();
    for _ in 0..2 {
        let started = Instant::now();
        for i in 0..200u32 {
            let (width, height) = match i % 10 {
                0 => (1, 1),
                5 => (3840, 2160),
                _ => {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (
                        1 + (seed >> 33) as u32 % 3840,
                        1 + (seed >> 13) as u32 % 2160,
                    )
                }
            };
            let target = started + Duration::from_millis(50 * u64::from(i));
            thread::sleep(target.saturating_duration_since(Instant::now()));
            if !xdotool_ran(&[
                "windowsize",
                &window,
                &width.to_string(),
                &height.to_string(),
            ]) {
                let output = finish(child, &args, Duration::from_secs(10));
                panic!(
                    "the window went at {width}x{height}: {}",
                    text(&output.stderr)
                );
            }
        }
        assert!(
            started.elapsed() < Duration::from_secs(12),
            "{:?}",
            started.elapsed()
        );
        // Minimising unmaps the window, which is what a window manager does
        // to iconify one; restoring maps it again.
        for _ in 0..3 {
            xdotool(&["windowunmap", "--sync", &window]);
            thread::sleep(Duration::from_millis(500));
            xdotool(&["windowmap", "--sync", &window]);
            thread::sleep(Duration::from_millis(500));
        }
        xdotool(&["windowsize", "--sync", &window, "640", "360"]);
        lines = frames_beyond(&report, 30);
        rounds.push(lines[lines.len() - 20..].to_vec());
    }
    xdotool(&["windowfocus", "--sync", &window, "key", "Escape"]);
    let output = finish(child, &args, Duration::from_secs(60));
    let complained = text(&output.stderr);
    assert!(output.status.success(), "{complained}");
    assert!(!complained.contains("panicked"), "{complained}");
    // It drew at both extremes, not only between them.
    let drawn_at = |test: fn((u32, u32)) -> bool| lines.iter().filter(|l| test(l.size)).count();
    assert!(drawn_at(|(w, h)| w * h <= 4) > 0, "no frame at 1x1");
    assert!(
        drawn_at(|(w, h)| w >= 3840 && h >= 2160) > 0,
        "no frame at 3840x2160"
    );
    let (_, most_before) = least_and_most(before);
    let (_, most_first) = least_and_most(&rounds[0]);
    let (least_second, _) = least_and_most(&rounds[1]);
    assert!(rounds.iter().flatten().all(|line| line.size == (640, 360)));
    // As many objects as before; the bytes may rise once, as buffers grow
    // to the largest frame's needs, but not again.
    assert!(
        at_most(&least_second[..3], &most_before[..3]),
        "GPU objects {least_second:?} after, {most_before:?} before"
    );
    assert!(
        at_most(&least_second[3..], &most_first[3..]),
        "GPU bytes {least_second:?} after the second round, {most_first:?} after the first"
    );
}

#[test]
#[ignore = "needs an X server: xvfb-run -a cargo test --test window -- --ignored"]
fn a_lost_surface_and_a_lost_device_are_rebuilt_and_it_draws_on() {
    let folder = scratch("lost");
    let (report, shot) = (folder.join("gpu.txt"), folder.join("last.png"));
    let args = [
        "--size",
        "320x180",
        "--frames",
        "80",
        "--gpu-report",
        report.to_str().unwrap(),
        "--screenshot",
        shot.to_str().unwrap(),
    ];
    let output = orrery(
        &args,
        |command| {
            command
                .env("ORRERY_CONFIG_DIR", &folder)
                .env("ORRERY_TEST_HOOKS", "lose-surface@20,lose-device@45");
        },
        Duration::from_secs(300),
    );
    let (said, complained) = (text(&output.stdout), text(&output.stderr));
    assert!(output.status.success(), "{said}\n{complained}");
    assert!(!complained.contains("panicked"), "{complained}");
    assert!(
        said.contains("surface was lost; drawing again on"),
        "{said}"
    );
    assert!(said.contains("device was lost"), "{said}");
    assert!(said.contains("drew 80 frames"), "{said}");
    let lines = gpu_report(&report);
    assert_eq!(lines.len(), 80);
    // Each rebuild starts a device's count afresh; the view is the same, so
    // what it holds settles to what the first device held.
    // The bytes depend on how large the UI's buffers have grown on each.
    let (_, first) = least_and_most(&lines[5..20]);
    let (last, _) = least_and_most(&lines[60..]);
    assert!(
        at_most(&last[..3], &first[..3]),
        "GPU objects {last:?} on the last device, {first:?} on the first"
    );
    // The last frame, on the third device, shows the Earth and the UI's
    // text: the font atlas reached the new renderer.
    let ((width, height), rgba) = read_rgba(&shot);
    let earth = mean(
        &rgba,
        width,
        (width / 3, height / 3),
        (2 * width / 3, 2 * height / 3),
    );
    assert!(earth.iter().sum::<f64>() > 60.0, "{earth:?}");
    let toolbar_bright = (0..width)
        .flat_map(|x| (0..16).map(move |y| (x, y)))
        .filter(|&(x, y)| rgba[((y * width + x) * 4) as usize] > 180)
        .count();
    assert!(
        toolbar_bright > 20,
        "{toolbar_bright} bright pixels in the toolbar"
    );
}

#[test]
#[ignore = "needs an X server: xvfb-run -a cargo test --test window -- --ignored"]
fn closing_while_tables_rebuild_or_the_reference_runs_ends_at_once() {
    let folder = scratch("close-busy");
    let report = folder.join("gpu.txt");
    for (mut args, hooks) in [
        (vec![], "rebuild-tables@3,close@5"),
        (vec!["--compare", "Earth,Mars"], "start-reference@3,close@5"),
    ] {
        args.extend(["--gpu-report", report.to_str().unwrap()]);
        let output = orrery(
            &args,
            |command| {
                command
                    .env("ORRERY_CONFIG_DIR", &folder)
                    .env("ORRERY_TEST_HOOKS", hooks);
            },
            Duration::from_secs(300),
        );
        let exited = std::time::SystemTime::now();
        let (said, complained) = (text(&output.stdout), text(&output.stderr));
        assert!(output.status.success(), "{hooks}: {said}\n{complained}");
        assert!(!complained.contains("panicked"), "{hooks}: {complained}");
        assert!(!complained.contains("cannot"), "{hooks}: {complained}");
        assert_eq!(gpu_report(&report).len(), 5, "{hooks}");
        // The last frame's line is the last thing written before closing;
        // the work under way must not hold the exit back.
        let last_frame = std::fs::metadata(&report).unwrap().modified().unwrap();
        let closing = exited.duration_since(last_frame).unwrap_or_default();
        assert!(
            closing < Duration::from_secs(3),
            "{hooks}: {closing:?} to exit"
        );
    }
}
