//! A long run of the default scene, drawn headless on any adapter: a camera
//! tour that visits every body, lands, takes off, switches the light and
//! opens compare mode, while the clock sweeps from 1x to 10^7x and back.
//! Every frame is checked for NaN, every step of the clock for rounding,
//! and at the end memory, GPU objects and orbits are held against where
//! they started. `ORRERY_SOAK_S` sets the wall time, 600 s unless set; the
//! tour under way then ends.

use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use glam::DVec3;
use orrery::compare::split::{self, SplitViews};
use orrery::gpu::{self, Gpu, GpuObjects};
use orrery::offscreen::{self, FORMAT, Headless};
use orrery_systems::body::{Radius, WorldPosition};
use orrery_systems::camera::{BodyView, CameraRig, fly_to};
use orrery_systems::clock::{Clock, MAX_RATE};
use orrery_systems::compare::{Comparison, SameView, ViewportChoice};
use orrery_systems::light::LightSelection;
use orrery_systems::orbit::Orbit;
use orrery_systems::scene::Scene;
use orrery_systems::simulation::Simulation;
use orrery_systems::view::plan_morning_landing;

const SIZE: (u32, u32) = (192, 108);
/// The real time each frame stands for, seconds: about what the software
/// adapter draws, so that flights take as many frames as on screen.
const FRAME_S: f64 = 1.0 / 15.0;
/// Frames on each rung of the rate ladder.
const FRAMES_PER_RATE: usize = 8;
/// The most frames a flight may take before the tour moves on; the longest
/// flight is 6 s.
const MAX_FLIGHT_FRAMES: usize = 120;
const METRES_PER_AU: f64 = 1.495_978_707e11;

fn scene() -> Scene {
    let (text, file) = orrery::assets::DEFAULT_SCENE;
    Scene::parse(text, file).unwrap_or_else(|e| panic!("{e}"))
}

/// Resident memory of this process, bytes, once the allocator has handed
/// back its free pages: what it keeps free swings by 8 % from one tour to
/// the next.
fn resident_bytes() -> u64 {
    // SAFETY: malloc_trim only returns free memory to the system.
    unsafe {
        libc::malloc_trim(0);
    }
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .expect("VmRSS in /proc/self/status");
    let kib: u64 = line
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .expect("VmRSS in kB");
    kib * 1024
}

/// The 1-2-5 ladder from 1x to the fastest rate and back down, one rung
/// every [`FRAMES_PER_RATE`] frames.
fn rate_at(frame: usize) -> f64 {
    let mut rungs = vec![1.0];
    while *rungs.last().unwrap() < MAX_RATE {
        let rate = *rungs.last().unwrap();
        rungs.push(
            Clock {
                rate,
                ..Clock::default()
            }
            .faster(),
        );
    }
    let period = 2 * (rungs.len() - 1);
    let step = (frame / FRAMES_PER_RATE) % period;
    rungs[step.min(period - step)]
}

/// The place of `orbit`'s body relative to its parent at `time_s`, from
/// the elements alone: Kepler's equation solved by bisection, the orbit's
/// plane turned by explicit rotation matrices.
fn kepler_offset(orbit: &Orbit, time_s: f64) -> DVec3 {
    let e = orbit.eccentricity;
    let turns = time_s.rem_euclid(orbit.period_s) / orbit.period_s;
    let mean = (std::f64::consts::TAU * turns + orbit.phase_rad).rem_euclid(std::f64::consts::TAU);
    // E - e sin E rises monotonically from 0 to 2 pi.
    let (mut low, mut high) = (0.0, std::f64::consts::TAU);
    for _ in 0..200 {
        let mid = 0.5 * (low + high);
        if mid - e * f64::sin(mid) < mean {
            low = mid;
        } else {
            high = mid;
        }
    }
    let eccentric = 0.5 * (low + high);
    let a = orbit.semi_major_axis_m;
    let (x, z) = (
        a * (eccentric.cos() - e),
        -a * (1.0 - e * e).sqrt() * eccentric.sin(),
    );
    let about_y = |angle: f64, v: DVec3| {
        let (s, c) = angle.sin_cos();
        DVec3::new(c * v.x + s * v.z, v.y, -s * v.x + c * v.z)
    };
    let about_x = |angle: f64, v: DVec3| {
        let (s, c) = angle.sin_cos();
        DVec3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z)
    };
    let in_plane = DVec3::new(x, 0.0, z);
    about_y(
        orbit.ascending_node_rad,
        about_x(
            orbit.inclination_rad,
            about_y(orbit.periapsis_rad, in_plane),
        ),
    )
}

/// Every orbiting body's place relative to its parent, world metres.
fn offsets(world: &mut World) -> Vec<(Entity, Orbit, DVec3)> {
    let mut orbits = world.query::<(Entity, &Orbit, &WorldPosition)>();
    let found: Vec<(Entity, Orbit, DVec3)> =
        orbits.iter(world).map(|(e, o, p)| (e, *o, p.0)).collect();
    found
        .into_iter()
        .map(|(body, orbit, position)| {
            let parent = world.get::<WorldPosition>(orbit.parent).unwrap().0;
            (body, orbit, position - parent)
        })
        .collect()
}

/// The allowed error of a place on `orbit`: a metre per AU of its size.
fn tolerance_m(orbit: &Orbit) -> f64 {
    orbit.semi_major_axis_m / METRES_PER_AU
}

/// The run: the main simulation drawn headless, and what it recorded.
struct Soak {
    scene: Scene,
    sim: Simulation,
    headless: Headless,
    frames: usize,
    frame_times: Vec<Duration>,
    /// Frames where the clock moved by other than the rate said.
    clock_slips: Vec<String>,
}

impl Soak {
    /// One frame of the main view at the ladder's rate, checked and drawn.
    fn frame(&mut self) {
        let rate = rate_at(self.frames);
        let before_s = {
            let mut clock = self.sim.world.resource_mut::<Clock>();
            clock.rate = rate;
            clock.time_s
        };
        let start = Instant::now();
        self.sim.update(FRAME_S);
        let frame = self.sim.frame();
        if let Some(problem) = frame.first_non_finite() {
            panic!("frame {}: {problem}", self.frames);
        }
        self.headless
            .render(frame, SIZE.0, SIZE.1)
            .unwrap_or_else(|e| panic!("frame {}: {e}", self.frames));
        self.frame_times.push(start.elapsed());
        let after_s = self.sim.world.resource::<Clock>().time_s;
        // The rounding of one sum, and what the clock carries from the last.
        let ulp_s = 2.0 * f64::EPSILON * after_s.abs().max(1.0);
        if ((after_s - before_s) - rate * FRAME_S).abs() > 2.0 * ulp_s {
            self.clock_slips.push(format!(
                "frame {}: {rate}x moved {before_s} s to {after_s} s",
                self.frames
            ));
        }
        self.frames += 1;
    }

    /// Frames until the camera's flight is over, or the tour's patience.
    fn fly(&mut self, to: BodyView) {
        fly_to(&mut self.sim.world, to);
        for _ in 0..MAX_FLIGHT_FRAMES {
            if !matches!(self.sim.world.resource::<CameraRig>(), CameraRig::Flight(_)) {
                break;
            }
            self.frame();
        }
    }

    fn orbit_view(&self, body: Entity) -> BodyView {
        let radius = self.sim.world.get::<Radius>(body).unwrap().0;
        BodyView::orbit(body, 1.5 * radius)
    }

    /// Every light the scene offers in turn, a few frames each.
    fn switch_lights(&mut self) {
        let mut selections: Vec<LightSelection> = self
            .sim
            .system()
            .stars
            .iter()
            .map(|&s| LightSelection::Star(s))
            .collect();
        selections.extend([LightSelection::AllStars, LightSelection::Custom]);
        let first = selections[0];
        for selection in selections.into_iter().chain([first]) {
            self.sim.world.insert_resource(selection);
            for _ in 0..3 {
                self.frame();
            }
        }
    }

    /// `bodies` side by side for `frames` frames, drawn split.
    fn compare(&mut self, bodies: [&str; 2], frames: usize) {
        let choices = bodies.map(ViewportChoice::of);
        let mut comparison = Comparison::new(&self.scene, &choices, SameView::default(), 4)
            .unwrap_or_else(|e| panic!("comparing {bodies:?}: {e}"));
        let mut views = SplitViews::new(FORMAT);
        for _ in 0..frames {
            let start = Instant::now();
            comparison.update(FRAME_S, &split::viewport_sizes(&comparison, SIZE));
            for viewport in &comparison.viewports {
                if let Some(problem) = viewport.sim.frame().first_non_finite() {
                    panic!("comparing {bodies:?}: {problem}");
                }
            }
            offscreen::capture(self.headless.pipelines(), SIZE, |encoder, target| {
                views.encode(
                    self.headless.pipelines(),
                    encoder,
                    &comparison,
                    target,
                    SIZE,
                )?;
                Ok(())
            })
            .unwrap_or_else(|e| panic!("comparing {bodies:?}: {e}"));
            self.frame_times.push(start.elapsed());
            self.frames += 1;
        }
    }

    /// The tour once: to each body's orbit, down to its morning, the
    /// lights, back up, and compare mode with the next; stars are seen
    /// from orbit alone. A tour is never cut short, so that memory is
    /// always measured at the same point of it.
    fn tour(&mut self) {
        let system = self.sim.system();
        let stars = system.stars.clone();
        let bodies = system.bodies.clone();
        let worlds: Vec<Entity> = bodies
            .iter()
            .copied()
            .filter(|b| !stars.contains(b))
            .collect();
        for &body in &bodies {
            self.fly(self.orbit_view(body));
            if stars.contains(&body) {
                continue;
            }
            if let Ok(landing) = plan_morning_landing(&mut self.sim.world, body, 0.4) {
                self.fly(landing.view);
            }
            self.switch_lights();
            self.fly(self.orbit_view(body));
            let next = worlds[(worlds.iter().position(|&w| w == body).unwrap() + 1) % worlds.len()];
            let names = [body, next].map(|b| {
                self.sim
                    .world
                    .get::<bevy_ecs::name::Name>(b)
                    .unwrap()
                    .as_str()
                    .to_owned()
            });
            self.compare([&names[0], &names[1]], 4);
        }
    }

    /// The same few frames of the first body from orbit, by day, after
    /// which memory and GPU objects are compared.
    fn checkpoint(&mut self) -> (u64, GpuObjects) {
        let first = self.sim.system().bodies[0];
        let stars = self.sim.system().stars.clone();
        self.sim
            .world
            .insert_resource(LightSelection::Star(stars[0]));
        self.sim
            .world
            .insert_resource(CameraRig::Body(self.orbit_view(first)));
        for _ in 0..5 {
            self.frame();
        }
        (resident_bytes(), self.headless.gpu().objects())
    }
}

fn percentile(sorted: &[Duration], share: f64) -> Duration {
    sorted[((sorted.len() - 1) as f64 * share).round() as usize]
}

#[test]
#[ignore = "ten minutes: ORRERY_SOAK_S=60 cargo test --test soak -- --ignored --nocapture"]
fn a_tour_of_every_body_at_every_rate_runs_clean() {
    let wall_s: f64 = std::env::var("ORRERY_SOAK_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(600.0);
    let gpu = Gpu::new(gpu::instance(), None).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.describe());
    let scene = scene();
    let mut soak = Soak {
        sim: Simulation::with_default_meshes(&scene),
        scene,
        headless: Headless::new(gpu).unwrap_or_else(|e| panic!("{e}")),
        frames: 0,
        frame_times: Vec::new(),
        clock_slips: Vec::new(),
    };
    // The tour twice before anything is measured, so that what is made on
    // first sight is made and the allocator's pools have grown to what the
    // tour needs: after one, resident memory still rises by 8 %, after two
    // it stays within 1 %.
    soak.sim.update(0.0);
    soak.tour();
    soak.tour();
    let deadline = Instant::now() + Duration::from_secs_f64(wall_s);
    let start_s = soak.sim.world.resource::<Clock>().time_s;
    let start_offsets = offsets(&mut soak.sim.world);
    let (start_bytes, start_objects) = soak.checkpoint();
    let warm_frames = soak.frames;
    let started = Instant::now();

    let mut tours = 0;
    while Instant::now() < deadline {
        soak.tour();
        tours += 1;
        println!(
            "soak: tour {tours} done, resident {} MiB",
            resident_bytes() >> 20
        );
    }
    let (end_bytes, end_objects) = soak.checkpoint();
    let ran = started.elapsed();
    let end_s = soak.sim.world.resource::<Clock>().time_s;

    let mut times = soak.frame_times[warm_frames..].to_vec();
    times.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "soak: {:.0} s, {} frames, {tours} tours, {:.1} simulated years; \
         frame median {:.1} ms, 99th percentile {:.1} ms, worst {:.1} ms; \
         resident {:.1} MiB at the start, {:.1} MiB at the end; \
         GPU {start_objects:?} then {end_objects:?}",
        ran.as_secs_f64(),
        times.len(),
        (end_s - start_s) / (365.25 * 86_400.0),
        ms(percentile(&times, 0.5)),
        ms(percentile(&times, 0.99)),
        ms(*times.last().unwrap()),
        start_bytes as f64 / 1048576.0,
        end_bytes as f64 / 1048576.0,
    );
    assert!(
        soak.clock_slips.is_empty(),
        "{} slips of the clock, the first: {}",
        soak.clock_slips.len(),
        soak.clock_slips[0]
    );
    assert!(
        end_bytes as f64 <= start_bytes as f64 * 1.05,
        "resident memory grew from {start_bytes} to {end_bytes} bytes"
    );
    assert_eq!(start_objects, end_objects, "GPU objects at the same view");

    // The orbits, at the end of the run and after whole periods: the
    // clock is the only state they have, so neither may drift.
    for (body, orbit, offset) in offsets(&mut soak.sim.world) {
        let expected = kepler_offset(&orbit, end_s);
        assert!(
            (offset - expected).length() <= tolerance_m(&orbit),
            "{body:?} is {} m from its Kepler place at {end_s} s",
            (offset - expected).length()
        );
    }
    for (body, orbit, start) in start_offsets {
        let periods = ((end_s - start_s) / orbit.period_s).floor();
        soak.sim.world.resource_mut::<Clock>().time_s = start_s + periods * orbit.period_s;
        soak.sim.update(0.0);
        let (_, _, back) = offsets(&mut soak.sim.world)
            .into_iter()
            .find(|(b, ..)| *b == body)
            .unwrap();
        assert!(
            (back - start).length() <= tolerance_m(&orbit),
            "{body:?} is {} m from where it was {periods} periods before",
            (back - start).length()
        );
    }
}

#[test]
fn the_kepler_reference_agrees_with_a_circle() {
    // A circular orbit in the ecliptic a quarter turn on: the reference
    // the soak holds the orbits to must itself be right.
    let orbit = Orbit {
        parent: Entity::PLACEHOLDER,
        semi_major_axis_m: METRES_PER_AU,
        eccentricity: 0.0,
        inclination_rad: 0.0,
        ascending_node_rad: 0.0,
        periapsis_rad: 0.0,
        period_s: 4.0,
        phase_rad: 0.0,
    };
    let quarter = kepler_offset(&orbit, 1.0);
    assert!((quarter - DVec3::new(0.0, 0.0, -METRES_PER_AU)).length() < 1e-3);
    // An eccentric, inclined one, against the orbits the systems solve.
    let tilted = Orbit {
        eccentricity: 0.3,
        inclination_rad: 0.4,
        ascending_node_rad: 1.1,
        periapsis_rad: 2.3,
        phase_rad: 0.7,
        ..orbit
    };
    for time_s in [-7.1, 0.0, 1.3, 2.9, 1e6 + 0.5] {
        let error_m = (kepler_offset(&tilted, time_s) - tilted.offset_at(time_s)).length();
        assert!(error_m < 1e-3, "{error_m} m at {time_s} s");
    }
}
