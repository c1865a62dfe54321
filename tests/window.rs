//! The window as a user starts it: under a display, and without one.

use std::process::{Command, Output, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use orrery_systems::body::srgb_to_linear;

/// Runs the binary with `args`, after `configure` has adjusted the
/// command; kills it if it outlives `limit`, so that a hang fails the test
/// instead of stalling the suite.
fn orrery(args: &[&str], configure: impl FnOnce(&mut Command), limit: Duration) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_orrery"));
    command
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    configure(&mut command);
    let mut child = command.spawn().expect("the orrery binary starts");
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
    let file = std::io::BufReader::new(std::fs::File::open(&path).expect("the screenshot exists"));
    let mut reader = png::Decoder::new(file).read_info().expect("a PNG header");
    let mut rgba = vec![0; reader.output_buffer_size().expect("a sane size")];
    let info = reader.next_frame(&mut rgba).expect("PNG pixels");
    // The window opens at 1280 × 720, which the screen has room for.
    assert_eq!((info.width, info.height), (1280, 720));
    assert_eq!(info.color_type, png::ColorType::Rgba);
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
    // Colour ratios of the radiance itself, with the tone map
    // `1 - exp(-k L)` and the sRGB encoding undone; k cancels.
    let radiance = |c: [f64; 3]| c.map(|v| -(1.0 - srgb_to_linear(v / 255.0)).ln());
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
