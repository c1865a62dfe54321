//! How far long work on another thread has got: the fraction done, the
//! time it has taken and about how long is left, and a request to stop
//! that the work reads between its steps.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::task::Poll;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A handle on one job's progress, shared by the thread that does the work
/// and whoever shows it; clones share the same progress. A handle made by
/// [`Progress::part`] reports its own [0, 1] as a stretch of the whole.
#[derive(Clone, Debug)]
pub struct Progress {
    shared: Arc<Shared>,
    /// The stretch of the whole this handle's [0, 1] covers: where it
    /// starts and how long it is, fractions of the whole.
    from: f64,
    width: f64,
}

#[derive(Debug)]
struct Shared {
    /// The fraction of the whole done, as `f64` bits. Non-negative floats
    /// order as their bits do, so `fetch_max` keeps it from going back.
    done_bits: AtomicU64,
    cancelled: AtomicBool,
    started: Instant,
}

/// Before this much time has passed, or while nothing is done, the rate so
/// far says too little to tell the time left.
const FIRST_ESTIMATE_AFTER: Duration = Duration::from_millis(200);

impl Default for Progress {
    fn default() -> Self {
        Self::new()
    }
}

impl Progress {
    /// Nothing done, started now.
    pub fn new() -> Self {
        Self {
            shared: Arc::new(Shared {
                done_bits: AtomicU64::new(0f64.to_bits()),
                cancelled: AtomicBool::new(false),
                started: Instant::now(),
            }),
            from: 0.0,
            width: 1.0,
        }
    }

    /// The fraction of the whole done, in [0, 1]; it never goes back.
    pub fn fraction(&self) -> f64 {
        f64::from_bits(self.shared.done_bits.load(Ordering::Relaxed))
    }

    /// Says that `fraction` (of this handle's stretch, clamped to [0, 1])
    /// is done. Less than is already done changes nothing, and NaN is
    /// ignored.
    pub fn advance_to(&self, fraction: f64) {
        if fraction.is_nan() {
            return;
        }
        let whole = (self.from + self.width * fraction.clamp(0.0, 1.0)).clamp(0.0, 1.0);
        self.shared
            .done_bits
            .fetch_max(whole.to_bits(), Ordering::Relaxed);
    }

    /// Says that all of this handle's stretch is done.
    pub fn finish(&self) {
        self.advance_to(1.0);
    }

    /// A handle whose [0, 1] is the stretch from `from` to `to` of this
    /// one's, for a step of the work that reports on its own.
    pub fn part(&self, from: f64, to: f64) -> Self {
        let (from, to) = (from.clamp(0.0, 1.0), to.clamp(0.0, 1.0));
        Self {
            shared: self.shared.clone(),
            from: self.from + self.width * from,
            width: self.width * (to - from).max(0.0),
        }
    }

    /// A counter of `total` equal steps over this handle's stretch, which
    /// threads may tick in any order.
    pub fn steps(&self, total: usize) -> Steps {
        Steps {
            progress: self.clone(),
            done: AtomicUsize::new(0),
            total,
        }
    }

    /// Time since the job started.
    pub fn elapsed(&self) -> Duration {
        self.shared.started.elapsed()
    }

    /// About how long the job has left, at the rate so far; `None` until
    /// the rate says anything.
    pub fn time_left(&self) -> Option<Duration> {
        time_left(self.fraction(), self.elapsed())
    }

    /// Asks the job to stop at its next check; what it has done so far is
    /// thrown away.
    pub fn cancel(&self) {
        self.shared.cancelled.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.shared.cancelled.load(Ordering::Relaxed)
    }
}

/// About how long is left of a job that has done `fraction` in `elapsed`,
/// if it goes on at the same rate; `None` while nothing is done or too
/// little time has passed to tell a rate, zero once all is done.
pub fn time_left(fraction: f64, elapsed: Duration) -> Option<Duration> {
    if fraction >= 1.0 {
        return Some(Duration::ZERO);
    }
    if fraction.is_nan() || fraction <= 0.0 || elapsed < FIRST_ESTIMATE_AFTER {
        return None;
    }
    let left_s = elapsed.as_secs_f64() * (1.0 - fraction) / fraction;
    Duration::try_from_secs_f64(left_s).ok()
}

/// Equal steps of a job, ticked from any thread; see [`Progress::steps`].
#[derive(Debug)]
pub struct Steps {
    progress: Progress,
    done: AtomicUsize,
    total: usize,
}

impl Steps {
    /// One more step is done.
    pub fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        self.progress
            .advance_to(done as f64 / self.total.max(1) as f64);
    }

    /// Whether the job was asked to stop.
    pub fn is_cancelled(&self) -> bool {
        self.progress.is_cancelled()
    }
}

/// Work on a thread of its own, with its progress. Dropping the job
/// cancels it.
#[derive(Debug)]
pub struct Job<T> {
    progress: Progress,
    /// `None` once its result has been taken.
    thread: Option<JoinHandle<T>>,
}

/// How often [`Job::wait_for`] looks whether the work is done.
const WAIT_POLL: Duration = Duration::from_millis(1);

impl<T: Send + 'static> Job<T> {
    /// Starts `work` on a new thread, with a progress started now.
    pub fn spawn(work: impl FnOnce(&Progress) -> T + Send + 'static) -> Self {
        Self::spawn_with(Progress::new(), work)
    }

    /// Starts `work` on a new thread, reporting on `progress`, which
    /// may have been shown before the work could start.
    pub fn spawn_with(
        progress: Progress,
        work: impl FnOnce(&Progress) -> T + Send + 'static,
    ) -> Self {
        let shared = progress.clone();
        Self {
            progress,
            thread: Some(std::thread::spawn(move || work(&shared))),
        }
    }

    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    /// The work's result once it is done, taken only once:
    /// `Ready(None)` if the work panicked, or its result was taken before.
    pub fn poll(&mut self) -> Poll<Option<T>> {
        match self.thread.take_if(|thread| thread.is_finished()) {
            Some(thread) => Poll::Ready(thread.join().ok()),
            None if self.thread.is_some() => Poll::Pending,
            None => Poll::Ready(None),
        }
    }

    /// [`Job::poll`], after waiting up to `budget` for the work to end.
    pub fn wait_for(&mut self, budget: Duration) -> Poll<Option<T>> {
        let start = Instant::now();
        loop {
            let poll = self.poll();
            if poll.is_ready() || start.elapsed() >= budget {
                return poll;
            }
            std::thread::sleep(WAIT_POLL);
        }
    }
}

impl<T> Drop for Job<T> {
    fn drop(&mut self) {
        self.progress.cancel();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fraction_only_grows_and_parts_fill_their_stretch() {
        let progress = Progress::new();
        assert_eq!(progress.fraction(), 0.0);
        progress.advance_to(0.5);
        progress.advance_to(0.25);
        assert_eq!(progress.fraction(), 0.5, "went back");
        progress.advance_to(f64::NAN);
        progress.advance_to(7.0);
        assert_eq!(progress.fraction(), 1.0, "past the end is the end");

        let whole = Progress::new();
        let second = whole.part(0.2, 0.6);
        second.advance_to(0.5);
        assert!((whole.fraction() - 0.4).abs() < 1e-12);
        // A part of a part: the second half of 0.2..0.6 is 0.4..0.6.
        second.part(0.5, 1.0).finish();
        assert!((whole.fraction() - 0.6).abs() < 1e-12);
        whole.part(0.6, 1.0).finish();
        assert_eq!(whole.fraction(), 1.0);
    }

    #[test]
    fn steps_from_many_threads_reach_one_without_going_back() {
        let progress = Progress::new();
        let steps = progress.steps(4_000);
        let seen = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..4 {
                scope.spawn(|| {
                    for _ in 0..1_000 {
                        steps.tick();
                    }
                });
            }
            scope.spawn(|| {
                for _ in 0..2_000 {
                    seen.lock().unwrap().push(progress.fraction());
                }
            });
        });
        let seen = seen.into_inner().unwrap();
        assert!(seen.windows(2).all(|w| w[0] <= w[1]), "not monotone");
        assert_eq!(progress.fraction(), 1.0);
    }

    #[test]
    fn the_time_left_follows_the_rate_so_far() {
        let s = Duration::from_secs_f64;
        // Half done in 2 s: 2 s more; a quarter in 1 s: 3 s more.
        assert_eq!(time_left(0.5, s(2.0)), Some(s(2.0)));
        assert_eq!(time_left(0.25, s(1.0)), Some(s(3.0)));
        assert_eq!(time_left(1.0, s(5.0)), Some(Duration::ZERO));
        assert_eq!(time_left(0.0, s(5.0)), None, "no rate yet");
        assert_eq!(time_left(f64::NAN, s(5.0)), None);
        assert_eq!(time_left(0.5, s(0.01)), None, "too soon to tell");
        // A tiny fraction gives a long wait, not an overflow.
        assert!(time_left(1e-300, s(1.0)).is_none_or(|t| t > s(1e6)));
    }

    #[test]
    fn a_job_gives_its_result_once_and_is_cancelled_when_dropped() {
        let mut job = Job::spawn(|progress| {
            progress.finish();
            6 * 7
        });
        assert_eq!(job.wait_for(Duration::from_secs(30)), Poll::Ready(Some(42)));
        assert_eq!(job.poll(), Poll::Ready(None), "taken twice");

        let mut waiting = Job::spawn(|progress| {
            while !progress.is_cancelled() {
                std::thread::sleep(Duration::from_millis(1));
            }
            "stopped"
        });
        assert_eq!(waiting.wait_for(Duration::from_millis(20)), Poll::Pending);
        let progress = waiting.progress().clone();
        drop(waiting);
        assert!(progress.is_cancelled());
    }

    #[test]
    fn cancelling_is_seen_by_every_clone() {
        let progress = Progress::new();
        let part = progress.part(0.5, 1.0);
        let steps = part.steps(3);
        assert!(!steps.is_cancelled());
        progress.cancel();
        assert!(part.is_cancelled() && steps.is_cancelled());
    }
}
