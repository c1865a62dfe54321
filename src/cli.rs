//! Command line parsing, by hand: a few subcommands whose flags all take
//! one value do not justify an argument-parsing dependency.

use std::ffi::{OsStr, OsString};
use std::path::PathBuf;
use std::str::FromStr;

use orrery_systems::atmosphere::{Atmosphere, OpticalDepthTable, TableLayout};
use orrery_systems::compare::MAX_VIEWPORTS;
use orrery_systems::eclipse::SEARCH_SPAN_S;
use orrery_systems::tables::Orders;

/// Ray directions per view that `orrery accuracy` uses unless told otherwise.
pub const DEFAULT_DIRECTIONS: usize = 60;

/// What the command line asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Help,
    /// No subcommand: open the window.
    Window(WindowOptions),
    Table(TableOptions),
    Accuracy {
        directions: usize,
    },
    Render(RenderOptions),
    Eclipses(EclipseOptions),
}

/// `orrery eclipses`: the next eclipses seen from one body.
#[derive(Clone, Debug, PartialEq)]
pub struct EclipseOptions {
    /// The scene file; `None` for the embedded default scene.
    pub scene: Option<PathBuf>,
    /// The body the eclipses are seen from, as named on the command line.
    pub body: String,
    /// Where the search starts, seconds since the scene's epoch.
    pub from_s: f64,
    pub count: usize,
}

/// The window's flags; each `None` means the default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WindowOptions {
    /// The scene file; the embedded `assets/solar_system.ron` by default.
    pub scene: Option<PathBuf>,
    /// The view file; the embedded `assets/views/earth_orbit.ron` by default.
    pub view: Option<PathBuf>,
    /// Close after this many frames.
    pub frames: Option<u64>,
    /// Open in compare mode with these viewports (1 to [`MAX_VIEWPORTS`]).
    pub compare: Option<Vec<CompareEntry>>,
    /// Save the last frame drawn to this PNG; only with `frames`.
    pub screenshot: Option<PathBuf>,
    /// The orders of scattering drawn, in the main view and in every
    /// compare viewport.
    pub orders: Option<Orders>,
    /// Tone-map exposure instead of the view's or compare mode's, > 0.
    pub exposure: Option<f32>,
    /// The window's inner size, pixels, instead of 1280x720.
    pub size: Option<(usize, usize)>,
    /// Where to write, after the last of `frames`, the rectangles of the
    /// panels and labels drawn: a test's measure of the layout.
    pub layout_report: Option<PathBuf>,
    /// Where to write, each frame, the window's size and the GPU objects
    /// alive: a test's measure of leaks.
    pub gpu_report: Option<PathBuf>,
}

/// One `--compare` viewport, its names as written on the command line;
/// whether the scene has them is for the scene to say.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareEntry {
    /// The body the viewport stands on.
    pub body: String,
    /// The bodies its world is built without.
    pub without: Vec<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// The scene file; `None` for the embedded default scene.
    pub scene: Option<PathBuf>,
    pub view: PathBuf,
    /// Image size, pixels.
    pub width: u32,
    pub height: u32,
    /// The orders of scattering drawn.
    pub orders: Orders,
    pub out: PathBuf,
}

/// The image size `orrery render` uses unless told otherwise.
pub const DEFAULT_RENDER_SIZE: (u32, u32) = (1280, 720);

#[derive(Clone, Debug, PartialEq)]
pub struct TableOptions {
    pub preset: Preset,
    pub layout: TableLayout,
    /// Texels along the height axis.
    pub width: usize,
    /// Texels along the angle axis.
    pub height: usize,
    pub out: PathBuf,
}

/// Why the command line could not be understood.
#[derive(Clone, Debug, PartialEq)]
pub enum ParseError {
    /// One line naming what is wrong.
    Invalid(String),
}

/// The atmospheres that can be named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    Earth,
    Oneil2004,
    MarsLike,
    VenusLike,
    TitanLike,
}

impl Preset {
    pub const ALL: [Self; 5] = [
        Self::Earth,
        Self::Oneil2004,
        Self::MarsLike,
        Self::VenusLike,
        Self::TitanLike,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Self::Earth => "earth",
            Self::Oneil2004 => "oneil-2004",
            Self::MarsLike => "mars-like",
            Self::VenusLike => "venus-like",
            Self::TitanLike => "titan-like",
        }
    }

    pub fn atmosphere(self) -> Atmosphere {
        match self {
            Self::Earth => Atmosphere::earth(),
            Self::Oneil2004 => Atmosphere::oneil_2004(),
            Self::MarsLike => Atmosphere::mars_like(),
            Self::VenusLike => Atmosphere::venus_like(),
            Self::TitanLike => Atmosphere::titan_like(),
        }
    }
}

/// Both layouts, in the order `orrery accuracy` reports them.
pub const LAYOUTS: [TableLayout; 2] = [TableLayout::Horizon, TableLayout::Uniform];

pub fn layout_name(layout: TableLayout) -> &'static str {
    match layout {
        TableLayout::Horizon => "horizon",
        TableLayout::Uniform => "uniform",
    }
}

pub fn usage() -> String {
    format!(
        "\
Orrery: a small solar system whose bodies have physically based atmospheres.

Usage:
  orrery [--scene FILE.ron] [--view FILE.ron] [--compare VIEWPORT,VIEWPORT,...] [--orders single|all] [--exposure K] [--size WxH] [--frames N [--screenshot FILE.png] [--layout-report FILE.ron]] [--gpu-report FILE]
      Open the window, on the scene (default: the built-in solar system) seen
      from the view (default: the Earth from orbit, as in
      assets/views/earth_orbit.ron). With --compare, open in compare mode:
      the view split into viewports (1 to {max_viewports}), each BODY, or
      BODY without BODY[+BODY...] for a world built without those bodies
      (e.g. \"Earth,Earth without Moon\"), all at sunset from 2 m up, or,
      with --view as well, each at that view's time and place on its own
      body, with the view's exposure. --exposure K replaces the view's
      exposure (and compare mode's). A view file's exposure and K are
      manual: the tone map shows radiance L as Khronos PBR Neutral of K L.
      Otherwise the window exposes for what it shows, like a camera.
      --orders draws light scattered once (single) or every order of it and
      the sky's light on the ground (all, the default), in the view and
      every compare viewport. --size sets the window's size in pixels
      (default 1280x720). With --frames, close after N frames; with
      --screenshot as well, save the last frame, UI included, as a PNG;
      with --layout-report, write the rectangles of the panels and labels
      of the last frame (for tests). --gpu-report writes a line a frame of
      the window's size and the GPU objects alive (for finding leaks). The
      window keeps its panels, labels,
      bookmarks and last view in settings.ron in the platform's config
      folder (or in $ORRERY_CONFIG_DIR); a run with --frames leaves them
      alone unless ORRERY_CONFIG_DIR is set. F12 saves the view as a PNG,
      and the view file that `orrery render --view` redraws it from, in the
      platform's pictures folder (or in $ORRERY_SCREENSHOT_DIR).
      Press F1 in the window for the controls.

  orrery table --preset earth|oneil-2004|mars-like|venus-like|titan-like [--layout horizon|uniform] [--size WxH] --out FILE.png
      Build an optical-depth lookup table and write its four channels side by
      side as a greyscale PNG: Rayleigh density, Rayleigh optical length, Mie
      density, Mie optical length (lengths on a log scale). Columns are
      heights, ground at left; rows are angles from vertical, 0 deg at top.
      Defaults: --layout horizon, --size {width}x{height}.

  orrery accuracy [--directions N]
      Print a Markdown table of the error of per-vertex scattering against
      the brute-force reference, for every preset and both layouts, with
      N ray directions per view (default {directions}).

  orrery render [--scene FILE.ron] --view FILE.ron [--size WxH] [--orders single|all] --out FILE.png
      Render one view of a scene offscreen, with no window, on any GPU
      adapter including software ones (Mesa's lavapipe or llvmpipe). The
      view file names the focus body, the camera, the light, the time and the
      exposure; see assets/views/. --orders as for the window. Defaults: the
      embedded solar system, --size {render_width}x{render_height}, --orders all.

  orrery eclipses --body NAME [--scene FILE.ron] [--from T] [--count N]
      Print the next N eclipses (default 1) seen from the body that begin
      after T (default 0), within {eclipse_years} years: when another body
      covers part of a star as seen from the body's surface. T is seconds
      since the scene's epoch, or a number with a unit: 90d, 12h, 30min, 2y
      (Julian years). One line each: the kind seen from the best point on the
      ground, the occluder, the star, the times of first contact, greatest
      eclipse and last contact, the magnitude, and that ground point.

  orrery help | --help | -h
      Print this help.
",
        width = OpticalDepthTable::DEFAULT_WIDTH,
        height = OpticalDepthTable::DEFAULT_HEIGHT,
        directions = DEFAULT_DIRECTIONS,
        render_width = DEFAULT_RENDER_SIZE.0,
        render_height = DEFAULT_RENDER_SIZE.1,
        max_viewports = MAX_VIEWPORTS,
        eclipse_years = SEARCH_SPAN_S / (365.25 * 86_400.0),
    )
}

/// Parses the arguments that follow the program name.
pub fn parse<I>(args: I) -> Result<Command, ParseError>
where
    I: IntoIterator<Item = OsString>,
{
    let mut args = args.into_iter().peekable();
    let Some(first) = args.peek() else {
        return Ok(Command::Window(WindowOptions::default()));
    };
    let first = text(first)?.to_owned();
    // Flags without a subcommand are the window's.
    if first.starts_with("--") && first != "--help" {
        return parse_window(Args(args));
    }
    args.next();
    let args = Args(args);
    match first.as_str() {
        "help" | "--help" | "-h" => Ok(Command::Help),
        "table" => parse_table(args),
        "accuracy" => parse_accuracy(args),
        "render" => parse_render(args),
        "eclipses" => parse_eclipses(args),
        other if other.starts_with('-') => Err(invalid(format!("unknown option `{other}`"))),
        other => Err(invalid(format!("unknown command `{other}`"))),
    }
}

fn parse_window(mut args: Args<impl Iterator<Item = OsString>>) -> Result<Command, ParseError> {
    let mut options = WindowOptions::default();
    while let Some(flag) = args.next_flag("orrery")? {
        match flag.as_str() {
            "--scene" => set(&mut options.scene, &flag, args.value_os(&flag)?.into())?,
            "--view" => set(&mut options.view, &flag, args.value_os(&flag)?.into())?,
            "--frames" => set(
                &mut options.frames,
                &flag,
                count(&flag, &args.value(&flag)?)?,
            )?,
            "--compare" => set(
                &mut options.compare,
                &flag,
                compare_entries(&args.value(&flag)?)?,
            )?,
            "--screenshot" => set(&mut options.screenshot, &flag, args.value_os(&flag)?.into())?,
            "--orders" => set(
                &mut options.orders,
                &flag,
                orders_named(&args.value(&flag)?)?,
            )?,
            "--exposure" => set(&mut options.exposure, &flag, exposure(&args.value(&flag)?)?)?,
            "--size" => set(&mut options.size, &flag, parse_size(&args.value(&flag)?)?)?,
            "--layout-report" => set(
                &mut options.layout_report,
                &flag,
                args.value_os(&flag)?.into(),
            )?,
            "--gpu-report" => set(&mut options.gpu_report, &flag, args.value_os(&flag)?.into())?,
            "--help" | "-h" => return Ok(Command::Help),
            other => return Err(invalid(format!("unknown option `{other}`"))),
        }
    }
    for (given, flag) in [
        (options.screenshot.is_some(), "--screenshot"),
        (options.layout_report.is_some(), "--layout-report"),
    ] {
        if given && options.frames.is_none() {
            return Err(invalid(format!(
                "`{flag}` writes after the last of `--frames N` frames, so it needs `--frames`"
            )));
        }
    }
    Ok(Command::Window(options))
}

fn parse_table(mut args: Args<impl Iterator<Item = OsString>>) -> Result<Command, ParseError> {
    let (mut preset, mut layout, mut size, mut out) = (None, None, None, None);
    while let Some(flag) = args.next_flag("table")? {
        match flag.as_str() {
            "--preset" => set(&mut preset, &flag, preset_named(&args.value(&flag)?)?)?,
            "--layout" => set(&mut layout, &flag, layout_named(&args.value(&flag)?)?)?,
            "--size" => set(&mut size, &flag, parse_size(&args.value(&flag)?)?)?,
            "--out" => set(&mut out, &flag, PathBuf::from(args.value_os(&flag)?))?,
            "--help" | "-h" => return Ok(Command::Help),
            other => return Err(invalid(format!("unknown option `{other}` for `table`"))),
        }
    }
    let preset = preset.ok_or_else(|| {
        invalid(
            "`table` needs `--preset earth`, `oneil-2004`, `mars-like`, `venus-like` or `titan-like`"
                .to_owned(),
        )
    })?;
    let out = out.ok_or_else(|| invalid("`table` needs `--out FILE.png`".to_owned()))?;
    let (width, height) = size.unwrap_or((
        OpticalDepthTable::DEFAULT_WIDTH,
        OpticalDepthTable::DEFAULT_HEIGHT,
    ));
    Ok(Command::Table(TableOptions {
        preset,
        layout: layout.unwrap_or_default(),
        width,
        height,
        out,
    }))
}

fn parse_accuracy(mut args: Args<impl Iterator<Item = OsString>>) -> Result<Command, ParseError> {
    let mut directions = None;
    while let Some(flag) = args.next_flag("accuracy")? {
        match flag.as_str() {
            "--directions" => set(&mut directions, &flag, count(&flag, &args.value(&flag)?)?)?,
            "--help" | "-h" => return Ok(Command::Help),
            other => return Err(invalid(format!("unknown option `{other}` for `accuracy`"))),
        }
    }
    Ok(Command::Accuracy {
        directions: directions.unwrap_or(DEFAULT_DIRECTIONS),
    })
}

fn parse_render(mut args: Args<impl Iterator<Item = OsString>>) -> Result<Command, ParseError> {
    let (mut scene, mut view, mut size, mut orders, mut out) = (None, None, None, None, None);
    while let Some(flag) = args.next_flag("render")? {
        match flag.as_str() {
            "--scene" => set(&mut scene, &flag, PathBuf::from(args.value_os(&flag)?))?,
            "--view" => set(&mut view, &flag, PathBuf::from(args.value_os(&flag)?))?,
            "--size" => set(&mut size, &flag, parse_size(&args.value(&flag)?)?)?,
            "--orders" => set(&mut orders, &flag, orders_named(&args.value(&flag)?)?)?,
            "--out" => set(&mut out, &flag, PathBuf::from(args.value_os(&flag)?))?,
            "--help" | "-h" => return Ok(Command::Help),
            other => return Err(invalid(format!("unknown option `{other}` for `render`"))),
        }
    }
    let view = view.ok_or_else(|| invalid("`render` needs `--view FILE.ron`".to_owned()))?;
    let out = out.ok_or_else(|| invalid("`render` needs `--out FILE.png`".to_owned()))?;
    let (width, height) = match size {
        Some((w, h)) => (
            u32::try_from(w).map_err(|_| invalid(format!("width {w} is too large")))?,
            u32::try_from(h).map_err(|_| invalid(format!("height {h} is too large")))?,
        ),
        None => DEFAULT_RENDER_SIZE,
    };
    Ok(Command::Render(RenderOptions {
        scene,
        view,
        width,
        height,
        orders: orders.unwrap_or_default(),
        out,
    }))
}

fn parse_eclipses(mut args: Args<impl Iterator<Item = OsString>>) -> Result<Command, ParseError> {
    let (mut scene, mut body, mut from_s, mut wanted) = (None, None, None, None);
    while let Some(flag) = args.next_flag("eclipses")? {
        match flag.as_str() {
            "--scene" => set(&mut scene, &flag, PathBuf::from(args.value_os(&flag)?))?,
            "--body" => set(&mut body, &flag, args.value(&flag)?)?,
            "--from" => set(&mut from_s, &flag, time_s(&flag, &args.value(&flag)?)?)?,
            "--count" => set(&mut wanted, &flag, count(&flag, &args.value(&flag)?)?)?,
            "--help" | "-h" => return Ok(Command::Help),
            other => return Err(invalid(format!("unknown option `{other}` for `eclipses`"))),
        }
    }
    let body = body.ok_or_else(|| invalid("`eclipses` needs `--body NAME`".to_owned()))?;
    Ok(Command::Eclipses(EclipseOptions {
        scene,
        body,
        from_s: from_s.unwrap_or(0.0),
        count: wanted.unwrap_or(1),
    }))
}

/// Units a time on the command line may carry, with their seconds.
const TIME_UNITS: [(&str, f64); 5] = [
    ("s", 1.0),
    ("min", 60.0),
    ("h", 3_600.0),
    ("d", 86_400.0),
    ("y", 365.25 * 86_400.0),
];

/// A time since the scene's epoch, the value of `flag`: seconds, or a
/// number followed by one of [`TIME_UNITS`].
fn time_s(flag: &str, value: &str) -> Result<f64, ParseError> {
    let (number, unit) = TIME_UNITS
        .iter()
        .find_map(|&(unit, seconds)| Some((value.strip_suffix(unit)?, seconds)))
        .unwrap_or((value, 1.0));
    number
        .trim()
        .parse::<f64>()
        .ok()
        .map(|n| n * unit)
        .filter(|t| t.is_finite())
        .ok_or_else(|| {
            invalid(format!(
                "`{flag}` expects seconds since the epoch, or a number with a unit (s, min, h, d, y), e.g. 90d, got `{value}`"
            ))
        })
}

/// The value of `--exposure`: a positive number.
fn exposure(value: &str) -> Result<f32, ParseError> {
    value
        .parse::<f32>()
        .ok()
        .filter(|k| k.is_finite() && *k > 0.0)
        .ok_or_else(|| {
            invalid(format!(
                "`--exposure` expects a number above 0, e.g. 4, got `{value}`"
            ))
        })
}

/// The arguments after the subcommand, read as flags each followed by its value.
struct Args<I>(I);

impl<I: Iterator<Item = OsString>> Args<I> {
    fn next_flag(&mut self, command: &str) -> Result<Option<String>, ParseError> {
        let Some(arg) = self.0.next() else {
            return Ok(None);
        };
        let arg = text(&arg)?;
        if arg.starts_with('-') {
            Ok(Some(arg.to_owned()))
        } else {
            Err(invalid(format!(
                "unexpected argument `{arg}` for `{command}`"
            )))
        }
    }

    /// The value after `flag`, kept as the OS gave it so that any file name works.
    fn value_os(&mut self, flag: &str) -> Result<OsString, ParseError> {
        let missing = || invalid(format!("missing value for `{flag}`"));
        let value = self.0.next().ok_or_else(missing)?;
        // A following flag means the value was left out; a lone `-` or a
        // negative number is still a value, and gets its own error later.
        let bytes = value.as_encoded_bytes();
        if bytes.is_empty() || bytes.starts_with(b"--") || bytes == b"-h" {
            return Err(missing());
        }
        Ok(value)
    }

    fn value(&mut self, flag: &str) -> Result<String, ParseError> {
        let value = self.value_os(flag)?;
        Ok(text(&value)?.to_owned())
    }
}

fn set<T>(slot: &mut Option<T>, flag: &str, value: T) -> Result<(), ParseError> {
    if slot.replace(value).is_some() {
        return Err(invalid(format!("`{flag}` given more than once")));
    }
    Ok(())
}

/// A whole number of at least 1, the value of `flag`.
fn count<T: FromStr + PartialOrd + From<u8>>(flag: &str, value: &str) -> Result<T, ParseError> {
    value
        .parse::<T>()
        .ok()
        .filter(|n| *n >= T::from(1))
        .ok_or_else(|| {
            invalid(format!(
                "`{flag}` expects a whole number of at least 1, got `{value}`"
            ))
        })
}

/// The value of `--compare`: 1 to [`MAX_VIEWPORTS`] viewports separated by
/// commas, each `BODY` or `BODY without BODY[+BODY...]`.
fn compare_entries(value: &str) -> Result<Vec<CompareEntry>, ParseError> {
    let names: Vec<&str> = value.split(',').map(str::trim).collect();
    if names.iter().any(|n| n.is_empty()) {
        return Err(invalid(format!(
            "`--compare` expects body names separated by commas, e.g. Earth,Mars,Titan, got `{value}`"
        )));
    }
    if names.len() > MAX_VIEWPORTS {
        return Err(invalid(format!(
            "`--compare` shows at most {MAX_VIEWPORTS} bodies, not {} (`{value}`)",
            names.len()
        )));
    }
    names.into_iter().map(compare_entry).collect()
}

/// One viewport of `--compare`: `BODY` or `BODY without BODY[+BODY...]`,
/// names of any number of words.
fn compare_entry(entry: &str) -> Result<CompareEntry, ParseError> {
    let words: Vec<&str> = entry.split_whitespace().collect();
    let mut parts = words.split(|w| w.eq_ignore_ascii_case("without"));
    let body = parts.next().unwrap_or_default().join(" ");
    let without: Vec<String> = match parts.next() {
        Some(rest) => rest
            .join(" ")
            .split('+')
            .map(|n| n.trim().to_owned())
            .collect(),
        None => Vec::new(),
    };
    if body.is_empty() || without.iter().any(String::is_empty) || parts.next().is_some() {
        return Err(invalid(format!(
            "`--compare` expects each viewport as BODY or BODY without BODY[+BODY...], \
             e.g. `Earth,Earth without Moon`, got `{entry}`"
        )));
    }
    Ok(CompareEntry { body, without })
}

fn preset_named(name: &str) -> Result<Preset, ParseError> {
    Preset::ALL
        .into_iter()
        .find(|p| p.name() == name)
        .ok_or_else(|| {
            invalid(format!(
                "unknown preset `{name}` (expected `earth`, `oneil-2004`, `mars-like`, `venus-like` or `titan-like`)"
            ))
        })
}

fn orders_named(name: &str) -> Result<Orders, ParseError> {
    name.parse()
        .map_err(|e| invalid(format!("`--orders`: {e}")))
}

fn layout_named(name: &str) -> Result<TableLayout, ParseError> {
    LAYOUTS
        .into_iter()
        .find(|&l| layout_name(l) == name)
        .ok_or_else(|| {
            invalid(format!(
                "unknown layout `{name}` (expected `horizon` or `uniform`)"
            ))
        })
}

/// `WxH` in texels. Only the shape is checked here; the table builder owns
/// the limits and says what they are.
fn parse_size(value: &str) -> Result<(usize, usize), ParseError> {
    value
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
        .ok_or_else(|| {
            invalid(format!(
                "`--size` expects WIDTHxHEIGHT in texels, e.g. 256x256, got `{value}`"
            ))
        })
}

fn text(arg: &OsStr) -> Result<&str, ParseError> {
    arg.to_str()
        .ok_or_else(|| invalid(format!("argument {arg:?} is not valid UTF-8")))
}

fn invalid(message: String) -> ParseError {
    ParseError::Invalid(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_strs(args: &[&str]) -> Result<Command, ParseError> {
        parse(args.iter().map(OsString::from))
    }

    fn error_of(args: &[&str]) -> String {
        match parse_strs(args) {
            Err(ParseError::Invalid(message)) => message,
            other => panic!("{args:?} parsed as {other:?}"),
        }
    }

    #[test]
    fn no_arguments_opens_the_window() {
        assert_eq!(
            parse_strs(&[]),
            Ok(Command::Window(WindowOptions::default()))
        );
    }

    #[test]
    fn window_flags() {
        assert_eq!(
            parse_strs(&["--frames", "30", "--view", "v.ron", "--scene", "s.ron"]),
            Ok(Command::Window(WindowOptions {
                scene: Some(PathBuf::from("s.ron")),
                view: Some(PathBuf::from("v.ron")),
                frames: Some(30),
                ..WindowOptions::default()
            }))
        );
        assert_eq!(parse_strs(&["--frames", "3", "-h"]), Ok(Command::Help));
    }

    fn entry(body: &str, without: &[&str]) -> CompareEntry {
        CompareEntry {
            body: body.to_owned(),
            without: without.iter().map(|&b| b.to_owned()).collect(),
        }
    }

    #[test]
    fn compare_entries_may_leave_bodies_out() {
        let compare = |value: &str| match parse_strs(&["--compare", value]) {
            Ok(Command::Window(options)) => options.compare.unwrap(),
            other => panic!("{value}: {other:?}"),
        };
        assert_eq!(
            compare("Earth,Earth without Moon"),
            [entry("Earth", &[]), entry("Earth", &["Moon"])]
        );
        assert_eq!(
            compare(" Earth  WITHOUT  Saturn + Titan ,Mars without Phobos+Deimos"),
            [
                entry("Earth", &["Saturn", "Titan"]),
                entry("Mars", &["Phobos", "Deimos"])
            ]
        );
        // Names of several words, on either side.
        assert_eq!(
            compare("New Earth without Big Moon+Sun"),
            [entry("New Earth", &["Big Moon", "Sun"])]
        );
    }

    #[test]
    fn exposure_flag() {
        assert_eq!(
            parse_strs(&["--exposure", "4.5"]),
            Ok(Command::Window(WindowOptions {
                exposure: Some(4.5),
                ..WindowOptions::default()
            }))
        );
        for bad in ["0", "-2", "bright", "inf", "NaN"] {
            let message = error_of(&["--exposure", bad]);
            assert!(message.contains(&format!("got `{bad}`")), "{message}");
        }
    }

    #[test]
    fn bad_compare_entries_say_why() {
        for bad in [
            "Earth without",
            "without Moon",
            "Earth without Moon+",
            "Earth without +Moon",
            "Earth without Moon without Sun",
            "Earth,without",
        ] {
            let message = error_of(&["--compare", bad]);
            assert!(
                message.contains("BODY without BODY[+BODY...]") && message.contains("got `"),
                "{bad}: {message}"
            );
        }
        let message = error_of(&["--compare", "Earth,Earth without Moon+"]);
        assert!(message.ends_with("got `Earth without Moon+`"), "{message}");
    }

    #[test]
    fn compare_and_screenshot_flags() {
        assert_eq!(
            parse_strs(&[
                "--compare",
                "Earth, Mars,Titan",
                "--frames",
                "10",
                "--screenshot",
                "shot.png",
            ]),
            Ok(Command::Window(WindowOptions {
                frames: Some(10),
                compare: Some(vec![
                    entry("Earth", &[]),
                    entry("Mars", &[]),
                    entry("Titan", &[])
                ]),
                screenshot: Some(PathBuf::from("shot.png")),
                ..WindowOptions::default()
            }))
        );
        let one = parse_strs(&["--compare", "Moon"]);
        assert_eq!(
            one,
            Ok(Command::Window(WindowOptions {
                compare: Some(vec![entry("Moon", &[])]),
                ..WindowOptions::default()
            }))
        );
    }

    #[test]
    fn bad_compare_and_screenshot_flags_say_why() {
        let five = error_of(&["--compare", "Earth,Mars,Titan,Venus,Moon"]);
        assert!(
            five.contains("at most 4") && five.contains("not 5"),
            "{five}"
        );
        for empty in [",", "Earth,,Mars", "Earth,", " "] {
            let message = error_of(&["--compare", empty]);
            assert!(
                message.contains("body names separated by commas"),
                "{message}"
            );
        }
        assert!(error_of(&["--compare"]).contains("missing value for `--compare`"));
        assert!(error_of(&["--compare", "Earth", "--compare", "Mars"]).contains("more than once"));
        let alone = error_of(&["--screenshot", "shot.png"]);
        assert!(alone.contains("needs `--frames`"), "{alone}");
        assert!(error_of(&["--screenshot"]).contains("missing value for `--screenshot`"));
    }

    #[test]
    fn orders_flag_for_the_window_and_render() {
        assert_eq!(
            parse_strs(&["--orders", "single", "--compare", "Earth"]),
            Ok(Command::Window(WindowOptions {
                compare: Some(vec![entry("Earth", &[])]),
                orders: Some(Orders::Single),
                ..WindowOptions::default()
            }))
        );
        let render = |extra: &[&str]| {
            let args = [&["render", "--view", "v.ron", "--out", "r.png"][..], extra].concat();
            match parse_strs(&args) {
                Ok(Command::Render(options)) => options.orders,
                other => panic!("{args:?} parsed as {other:?}"),
            }
        };
        assert_eq!(render(&[]), Orders::All);
        assert_eq!(render(&["--orders", "single"]), Orders::Single);
        assert_eq!(render(&["--orders", "all"]), Orders::All);
    }

    #[test]
    fn eclipses_flags_and_times() {
        let parsed = |args: &[&str]| match parse_strs(&[&["eclipses"][..], args].concat()) {
            Ok(Command::Eclipses(options)) => options,
            other => panic!("{args:?} parsed as {other:?}"),
        };
        assert_eq!(
            parsed(&["--body", "Earth"]),
            EclipseOptions {
                scene: None,
                body: "Earth".into(),
                from_s: 0.0,
                count: 1,
            }
        );
        let options = parsed(&[
            "--count", "3", "--from", "1.5e6", "--body", "Moon", "--scene", "s.ron",
        ]);
        assert_eq!((options.from_s, options.count), (1.5e6, 3));
        assert_eq!(options.scene, Some(PathBuf::from("s.ron")));
        for (written, seconds) in [
            ("90d", 90.0 * 86_400.0),
            ("12h", 43_200.0),
            ("30min", 1_800.0),
            ("2y", 2.0 * 365.25 * 86_400.0),
            ("-60s", -60.0),
            ("-86400", -86_400.0),
        ] {
            assert_eq!(
                parsed(&["--body", "Earth", "--from", written]).from_s,
                seconds,
                "{written}"
            );
        }
    }

    #[test]
    fn help_in_every_spelling() {
        for args in [
            &["help"][..],
            &["--help"],
            &["-h"],
            &["table", "--help"],
            &["accuracy", "-h"],
        ] {
            assert_eq!(parse_strs(args), Ok(Command::Help), "{args:?}");
        }
    }

    #[test]
    fn table_defaults() {
        let command = parse_strs(&["table", "--preset", "earth", "--out", "t.png"]);
        assert_eq!(
            command,
            Ok(Command::Table(TableOptions {
                preset: Preset::Earth,
                layout: TableLayout::Horizon,
                width: 256,
                height: 256,
                out: PathBuf::from("t.png"),
            }))
        );
    }

    #[test]
    fn table_every_flag_in_any_order() {
        let command = parse_strs(&[
            "table",
            "--out",
            "dir/t.png",
            "--size",
            "32x16",
            "--layout",
            "uniform",
            "--preset",
            "oneil-2004",
        ]);
        assert_eq!(
            command,
            Ok(Command::Table(TableOptions {
                preset: Preset::Oneil2004,
                layout: TableLayout::Uniform,
                width: 32,
                height: 16,
                out: PathBuf::from("dir/t.png"),
            }))
        );
    }

    #[test]
    fn accuracy_directions() {
        assert_eq!(
            parse_strs(&["accuracy"]),
            Ok(Command::Accuracy {
                directions: DEFAULT_DIRECTIONS
            })
        );
        assert_eq!(
            parse_strs(&["accuracy", "--directions", "8"]),
            Ok(Command::Accuracy { directions: 8 })
        );
    }

    #[test]
    fn errors_name_the_problem() {
        let cases: &[(&[&str], &str)] = &[
            (&["orbit"], "unknown command `orbit`"),
            (&["--verbose"], "unknown option `--verbose`"),
            (&["table", "--preset", "mars", "--out", "t.png"], "`mars`"),
            (&["table", "--preset", "earth", "--layout", "log"], "`log`"),
            (&["table", "--preset", "earth", "--size", "3x"], "`3x`"),
            (&["table", "--preset", "earth", "--size", "32"], "`32`"),
            (&["table", "--preset", "earth", "--size", "-3x4"], "`-3x4`"),
            (&["table", "--preset", "earth"], "`--out FILE.png`"),
            (&["table", "--out", "t.png"], "`--preset earth`"),
            (&["table", "--preset"], "missing value for `--preset`"),
            (
                &["table", "--out", "--preset", "earth"],
                "missing value for `--out`",
            ),
            (&["table", "--out", ""], "missing value for `--out`"),
            (
                &["table", "--preset", "earth", "--preset", "earth"],
                "`--preset` given more than once",
            ),
            (&["table", "earth"], "unexpected argument `earth`"),
            (&["table", "--depth", "3"], "unknown option `--depth`"),
            (&["accuracy", "--directions", "0"], "got `0`"),
            (&["accuracy", "--directions", "many"], "got `many`"),
            (&["accuracy", "--directions", "-4"], "got `-4`"),
            (&["accuracy", "--size", "8x8"], "unknown option `--size`"),
            (&["--frames", "0"], "got `0`"),
            (&["--frames", "ten"], "got `ten`"),
            (&["--frames"], "missing value for `--frames`"),
            (
                &["--orders", "double"],
                "`--orders`: orders must be `single` or `all`, not `double`",
            ),
            (&["--orders"], "missing value for `--orders`"),
            (
                &["--orders", "all", "--orders", "single"],
                "`--orders` given more than once",
            ),
            (
                &["render", "--view", "v.ron", "--orders", "Single"],
                "not `Single`",
            ),
            (
                &["--view", "a.ron", "--view", "b.ron"],
                "`--view` given more than once",
            ),
            (
                &["--scene", "s.ron", "table"],
                "unexpected argument `table`",
            ),
            (&["eclipses"], "`--body NAME`"),
            (
                &["eclipses", "--body", "Earth", "--from", "soon"],
                "got `soon`",
            ),
            (
                &["eclipses", "--body", "Earth", "--from", "3 weeks"],
                "got `3 weeks`",
            ),
            (
                &["eclipses", "--body", "Earth", "--from", "infd"],
                "got `infd`",
            ),
            (&["eclipses", "--body", "Earth", "--count", "0"], "got `0`"),
            (&["eclipses", "--body"], "missing value for `--body`"),
            (
                &["eclipses", "--body", "Earth", "--until", "2y"],
                "unknown option `--until`",
            ),
        ];
        for (args, expected) in cases {
            let message = error_of(args);
            assert!(
                message.contains(expected),
                "{args:?}: {message:?} lacks {expected:?}"
            );
        }
    }

    #[cfg(unix)]
    #[test]
    fn output_path_need_not_be_utf8() {
        use std::os::unix::ffi::OsStringExt;
        let path = OsString::from_vec(b"t\xff.png".to_vec());
        let args = ["table", "--preset", "earth", "--out"]
            .map(OsString::from)
            .into_iter()
            .chain([path.clone()]);
        match parse(args) {
            Ok(Command::Table(options)) => assert_eq!(options.out, PathBuf::from(path)),
            other => panic!("{other:?}"),
        }
        let bad_flag = [
            OsString::from("table"),
            OsString::from_vec(b"--\xff".to_vec()),
        ];
        assert!(matches!(parse(bad_flag), Err(ParseError::Invalid(m)) if m.contains("UTF-8")));
    }

    #[test]
    fn names_round_trip() {
        for layout in LAYOUTS {
            assert_eq!(layout_named(layout_name(layout)), Ok(layout));
        }
        for preset in Preset::ALL {
            assert_eq!(preset_named(preset.name()), Ok(preset));
        }
        for orders in [Orders::Single, Orders::All] {
            assert_eq!(orders_named(orders.name()), Ok(orders));
        }
    }
}
