//! Saves survive a crash. A child process, this test binary run again,
//! saves a new scene file or settings file over an old one and is killed
//! with SIGKILL part way: 200 times in all, some held before each step of
//! the save by `ORRERY_SAVE_HOLD` so that every step is covered every run,
//! the rest at random moments spread over a save's measured duration.
//! After each kill the file is the old text or the new one, byte for byte,
//! and it loads; a temporary file left by an earlier crash stops neither
//! the save nor the load.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use orrery::assets::DEFAULT_VIEW;
use orrery::exposure::ExposureControl;
use orrery::settings::{Bookmark, Settings};
use orrery_systems::atmosphere::Atmosphere;
use orrery_systems::scene::{SAVE_HOLD_VARIABLE, SAVE_STEPS, Scene, save_atmosphere};
use orrery_systems::view::ViewSpec;

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/solar_system.ron");
/// Tells the child what to save and where: `scene:PATH` or `settings:PATH`.
const CHILD_VARIABLE: &str = "ORRERY_CRASH_CHILD";
/// The child's test in this binary.
const CHILD_TEST: &str = "child_saves";
/// What the child says just before its save, and just after it with the
/// save's duration in nanoseconds: `saved in N ns`.
const SAVING: &str = "crash child: saving";
const SAVED: &str = "crash child: saved";
/// Kills per file, of them this many held before each step.
const KILLS: usize = 100;
const HELD_PER_STEP: usize = 5;
/// Random kills land up to this many times the median measured save after
/// the child says it is saving, so that some land after the end even when
/// the disk is slow to sync; denser early (the square of a uniform number),
/// so that the quick first steps are hit as well as the syncs.
const SPREAD: f64 = 3.0;
/// The body whose atmosphere the new scene changes.
const BODY: &str = "Mars";
/// The temporary file an earlier crash left, planted before every save:
/// the first line of a save that never finished.
const LEFTOVER: &str = "// torn by an earlier crash\n(";

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Scene,
    Settings,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Scene => "scene",
            Kind::Settings => "settings",
        }
    }

    fn named(name: &str) -> Kind {
        [Kind::Scene, Kind::Settings]
            .into_iter()
            .find(|kind| kind.name() == name)
            .unwrap_or_else(|| panic!("{CHILD_VARIABLE} names no kind of file: {name}"))
    }

    /// Saves the new text over the file at `path` the way the program does:
    /// the editor's Save of an atmosphere, or the window's settings.
    fn save_new(self, path: &Path) -> Result<(), String> {
        match self {
            Kind::Scene => {
                save_atmosphere(path, BODY, &new_atmosphere()).map_err(|e| e.to_string())
            }
            Kind::Settings => new_settings().save(path).map_err(|e| e.to_string()),
        }
    }

    /// The old text, written as the program writes it, and the new text,
    /// made by the same save in this process.
    fn texts(self, folder: &Path) -> (Vec<u8>, Vec<u8>) {
        let reference = folder.join(format!("reference-{}.ron", self.name()));
        match self {
            Kind::Scene => std::fs::copy(SCENE, &reference).map(|_| ()).unwrap(),
            Kind::Settings => Settings::default().save(&reference).unwrap(),
        }
        let old = std::fs::read(&reference).unwrap();
        self.save_new(&reference).unwrap();
        let new = std::fs::read(&reference).unwrap();
        (old, new)
    }

    /// Loads the file the way the program does.
    fn load(self, path: &Path) -> Result<(), String> {
        match self {
            Kind::Scene => Scene::load(path).map(|_| ()).map_err(|e| e.to_string()),
            Kind::Settings => match Settings::load(path) {
                Ok(Some(_)) => Ok(()),
                Ok(None) => Err("no settings file".to_owned()),
                Err(error) => Err(error.to_string()),
            },
        }
    }
}

/// Mars's atmosphere with every parameter the editor offers changed, so
/// that its entry in the new scene is rewritten whole.
fn new_atmosphere() -> Atmosphere {
    let scene = Scene::load(Path::new(SCENE)).unwrap();
    let body = scene.bodies.iter().find(|b| b.name == BODY).unwrap();
    let mut atmosphere = body.atmosphere.unwrap().atmosphere(body.radius_m as f32);
    atmosphere.rayleigh_scattering *= 1.25;
    atmosphere.rayleigh_scale_height *= 0.8;
    atmosphere.mie_scattering *= 0.5;
    atmosphere.mie_extinction *= 0.5;
    atmosphere.mie_scale_height = 9876.5;
    atmosphere.mie_g = 0.4321;
    atmosphere
}

/// Settings unlike the defaults in every field, with enough bookmarks to
/// make the file many times longer.
fn new_settings() -> Settings {
    let view = ViewSpec::parse(DEFAULT_VIEW.0, DEFAULT_VIEW.1).unwrap();
    Settings {
        open_panels: vec!["Light".into(), "Atmosphere".into()],
        panel_places: vec![
            ("Light".into(), [400.0, 60.5]),
            ("Atmosphere".into(), [12.0, 300.0]),
        ],
        labels: false,
        last_view: Some(view.clone()),
        exposure: Some(ExposureControl {
            compensation_ev: -1.5,
            ..ExposureControl::default()
        }),
        bookmarks: (1..=20)
            .map(|n| Bookmark {
                name: format!("bookmark {n}"),
                view: view.clone(),
            })
            .collect(),
    }
}

/// A file beside `path` with `suffix` added to its name.
fn beside(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    PathBuf::from(name)
}

/// A child process saving the new text, and the lines of its stderr.
struct Saver {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Saver {
    fn spawn(kind: Kind, path: &Path, hold: Option<&str>) -> Saver {
        let mut command = Command::new(std::env::current_exe().unwrap());
        command
            .args(["--exact", CHILD_TEST, "--ignored", "--nocapture"])
            .env(
                CHILD_VARIABLE,
                format!("{}:{}", kind.name(), path.display()),
            )
            .env_remove(SAVE_HOLD_VARIABLE)
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if let Some(step) = hold {
            command.env(SAVE_HOLD_VARIABLE, step);
        }
        let mut child = command.spawn().unwrap();
        let stderr = child.stderr.take().unwrap();
        let (send, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if send.send(line).is_err() {
                    break;
                }
            }
        });
        Saver {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// Waits for the child to write a line that is `line` or starts with
    /// it and a space, and returns that line.
    fn wait_for(&mut self, line: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            match self
                .lines
                .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            {
                Ok(got) if got == line || got.starts_with(&format!("{line} ")) => return got,
                Ok(got) => self.seen.push(got),
                Err(RecvTimeoutError::Timeout) => {
                    panic!("the child never said \"{line}\"; it said {:?}", self.seen)
                }
                Err(RecvTimeoutError::Disconnected) => panic!(
                    "the child ended ({:?}) without saying \"{line}\"; it said {:?}",
                    self.child.wait(),
                    self.seen
                ),
            }
        }
    }

    /// Waits for the child to end by itself.
    fn finish(mut self) -> (ExitStatus, Vec<String>) {
        let status = self.child.wait().unwrap();
        let mut seen = std::mem::take(&mut self.seen);
        seen.extend(self.lines.try_iter());
        (status, seen)
    }
}

impl Drop for Saver {
    /// Kills the child with SIGKILL, and reaps it: also when the test
    /// fails, so that no held child is left sleeping.
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Where the save was when it was killed, told by what it left.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Stage {
    /// The old file, and the temporary an earlier crash left untouched.
    NotStarted,
    /// The old file, and the temporary holding the start of the new text
    /// (perhaps nothing).
    Writing,
    /// The old file, and the whole new text beside it.
    Written,
    /// The new file, the temporary gone.
    Renamed,
    /// The old file or the new one beside a temporary that none of the
    /// above explains.
    Other,
}

fn stage(file: &[u8], temporary: Option<&[u8]>, old: &[u8], new: &[u8]) -> Stage {
    match temporary {
        None if file == new => Stage::Renamed,
        Some(left) if file == old && left == LEFTOVER.as_bytes() => Stage::NotStarted,
        Some(left) if file == old && left == new => Stage::Written,
        Some(left) if file == old && new.starts_with(left) => Stage::Writing,
        _ => Stage::Other,
    }
}

/// How a kill is timed: held before a step, or a delay after the child says
/// it is saving.
#[derive(Clone, Copy, Debug)]
enum Kill {
    Held(&'static str),
    After(Duration),
}

/// The stage a kill held before each step must find.
fn held_stage(step: &str) -> Stage {
    match step {
        "create" => Stage::NotStarted,
        "write" => Stage::Writing,
        "sync" | "backup" | "rename" => Stage::Written,
        "sync-folder" => Stage::Renamed,
        _ => panic!("no stage known for the step {step}"),
    }
}

/// A small deterministic generator (SplitMix64), uniform in [0, 1).
struct SplitMix(u64);

impl SplitMix {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    }
}

/// The old file in place, the temporary of an earlier crash beside it and
/// no backup, before each save.
fn reset(path: &Path, old: &[u8]) {
    std::fs::write(path, old).unwrap();
    std::fs::write(beside(path, ".saving"), LEFTOVER).unwrap();
    let _ = std::fs::remove_file(beside(path, ".bak"));
}

/// An empty folder of this test's own.
fn scratch(name: &str) -> PathBuf {
    let folder = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("crash")
        .join(name);
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    folder
}

/// A save run to its end in a child: it succeeds over a leftover
/// temporary, the file is the new text and loads, and nothing is left
/// beside it but the backup. Returns how long the save took, as the
/// child timed it.
fn save_whole(kind: Kind, path: &Path, new: &[u8]) -> Duration {
    let mut saver = Saver::spawn(kind, path, None);
    saver.wait_for(SAVING);
    let saved = saver.wait_for(SAVED);
    let took = saved[SAVED.len()..]
        .strip_prefix(" in ")
        .and_then(|rest| rest.strip_suffix(" ns"))
        .and_then(|nanos| nanos.parse().ok())
        .map(Duration::from_nanos)
        .unwrap_or_else(|| panic!("no duration in \"{saved}\""));
    let (status, said) = saver.finish();
    assert!(status.success(), "{status}: {said:?}");
    assert!(std::fs::read(path).unwrap() == new, "a whole save");
    kind.load(path).unwrap();
    assert!(!beside(path, ".saving").exists(), "the temporary is left");
    took
}

fn kills_leave_the_old_file_or_the_new_one(kind: Kind, seed: u64) {
    let folder = scratch(kind.name());
    let path = folder.join(format!("{}.ron", kind.name()));
    let (old, new) = kind.texts(&folder);
    // A new text cut short cannot pass for the old one, nor the reverse.
    assert!(!new.starts_with(&old) && !old.starts_with(&new));

    let mut took: Vec<Duration> = (0..5)
        .map(|_| {
            reset(&path, &old);
            save_whole(kind, &path, &new)
        })
        .collect();
    took.sort();
    let median = took[took.len() / 2];

    let mut kills: Vec<Kill> = SAVE_STEPS
        .iter()
        .flat_map(|&step| [Kill::Held(step); HELD_PER_STEP])
        .collect();
    let mut random = SplitMix(seed);
    let latest = median.mul_f64(SPREAD);
    while kills.len() < KILLS {
        kills.push(Kill::After(latest.mul_f64(random.uniform().powi(2))));
    }

    let mut stages = std::collections::BTreeMap::<Stage, usize>::new();
    let (mut random_old, mut random_new) = (0, 0);
    for (n, &kill) in kills.iter().enumerate() {
        reset(&path, &old);
        let mut saver = match kill {
            Kill::Held(step) => {
                let mut saver = Saver::spawn(kind, &path, Some(step));
                saver.wait_for(&format!("orrery: save held before {step}"));
                saver
            }
            Kill::After(delay) => {
                let mut saver = Saver::spawn(kind, &path, None);
                saver.wait_for(SAVING);
                std::thread::sleep(delay);
                saver
            }
        };
        saver.child.kill().unwrap();
        saver.child.wait().unwrap();

        let file = std::fs::read(&path).unwrap();
        assert!(
            file == old || file == new,
            "kill {n} ({kill:?}) left a {} file of {} bytes, neither the old ({}) nor the new ({})",
            kind.name(),
            file.len(),
            old.len(),
            new.len()
        );
        if let Err(error) = kind.load(&path) {
            panic!("kill {n} ({kill:?}) left a file that does not load: {error}");
        }
        let temporary = std::fs::read(beside(&path, ".saving")).ok();
        let at = stage(&file, temporary.as_deref(), &old, &new);
        match kill {
            Kill::Held(step) => {
                assert_eq!(at, held_stage(step), "kill {n}, held before {step}");
                let backup = std::fs::read(beside(&path, ".bak")).ok();
                let backed_up = SAVE_STEPS.iter().position(|&s| s == step)
                    > SAVE_STEPS.iter().position(|&s| s == "backup");
                assert_eq!(
                    backup,
                    backed_up.then(|| old.clone()),
                    "the backup after a kill held before {step}"
                );
            }
            Kill::After(_) => {
                *stages.entry(at).or_default() += 1;
                if file == old {
                    random_old += 1;
                } else {
                    random_new += 1;
                }
            }
        }
    }
    let summary = format!(
        "{}: {} kills, whole saves {took:?}, random kills up to {latest:?}: \
         {random_old} old, {random_new} new, by stage {stages:?}",
        kind.name(),
        kills.len(),
    );
    eprintln!("{summary}");
    assert!(
        random_old > 0 && random_new > 0,
        "the random kills all ended one way: {summary}"
    );

    // A fresh process saves over what the last kill left.
    save_whole(kind, &path, &new);
}

#[test]
fn scene_saves_survive_sigkill() {
    kills_leave_the_old_file_or_the_new_one(Kind::Scene, 19);
}

#[test]
fn settings_saves_survive_sigkill() {
    kills_leave_the_old_file_or_the_new_one(Kind::Settings, 20);
}

/// A settings file cut short anywhere is refused, so that a torn write
/// could never load as settings (`systems/tests/scenes.rs` checks scenes).
#[test]
fn a_settings_file_cut_short_does_not_load() {
    let (_, new) = Kind::Settings.texts(&scratch("cut-short"));
    let text = String::from_utf8(new).unwrap();
    let whole = text.trim_end().len();
    for end in (0..whole).filter(|&end| text.is_char_boundary(end)) {
        assert!(
            Settings::parse(&text[..end], "cut.ron").is_err(),
            "the settings cut at byte {end} of {whole} load"
        );
    }
}

/// A hold naming no step is said to be wrong, and the save goes on.
#[test]
fn a_hold_naming_no_step_is_reported() {
    let path = scratch("no-step").join("settings.ron");
    let mut saver = Saver::spawn(Kind::Settings, &path, Some("renam"));
    saver.wait_for(SAVED);
    let (status, said) = saver.finish();
    assert!(status.success(), "{status}: {said:?}");
    assert!(
        said.iter().any(|line| line.contains("renam names no step")),
        "{said:?}"
    );
    assert_eq!(Settings::load(&path).unwrap(), Some(new_settings()));
}

/// The child: saves the new text where the parent says, telling it when
/// the save starts and when it is done. Without the parent's word it does
/// nothing.
#[test]
#[ignore = "the child process of the tests above, which run it"]
fn child_saves() {
    let Ok(order) = std::env::var(CHILD_VARIABLE) else {
        return;
    };
    let (kind, path) = order.split_once(':').expect("KIND:PATH");
    let say = |line: &str| {
        let mut stderr = std::io::stderr().lock();
        writeln!(stderr, "{line}").unwrap();
        stderr.flush().unwrap();
    };
    say(SAVING);
    let start = Instant::now();
    Kind::named(kind).save_new(Path::new(path)).unwrap();
    say(&format!("{SAVED} in {} ns", start.elapsed().as_nanos()));
}
