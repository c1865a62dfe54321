//! Simulated time: the clock, its rate ladder, and the calendar date of a
//! simulated time.

use bevy_ecs::prelude::*;

use crate::timings::Timings;

/// Simulated time and how fast it runs.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    /// Simulated seconds since the scene's epoch, J2000.0 (see
    /// [`CalendarTime`]).
    pub time_s: f64,
    /// Simulated seconds per real second; negative runs time backwards.
    pub rate: f64,
    pub paused: bool,
    /// Real seconds since the previous frame, set by the caller of the
    /// schedule before each run.
    pub real_delta_s: f64,
    /// Simulated seconds to advance once even while paused (single step).
    pub pending_step_s: f64,
}

impl Default for Clock {
    fn default() -> Self {
        Self {
            time_s: 0.0,
            rate: 1.0,
            paused: false,
            real_delta_s: 0.0,
            pending_step_s: 0.0,
        }
    }
}

/// The fastest rate offered either way, simulated seconds per real second.
pub const MAX_RATE: f64 = 1e7;

impl Clock {
    /// The next rate up the 1-2-5 ladder from 1x to [`MAX_RATE`], in the
    /// same direction; a rate between rungs goes to the rung above it.
    pub fn faster(&self) -> f64 {
        let magnitude = self.rate.abs();
        let next = rate_ladder()
            .find(|&rung| rung > magnitude * (1.0 + 1e-9))
            .unwrap_or(MAX_RATE);
        next.copysign(self.rate)
    }

    /// The next rate down the ladder, at least 1x, in the same direction.
    pub fn slower(&self) -> f64 {
        let magnitude = self.rate.abs();
        let next = rate_ladder()
            .take_while(|&rung| rung < magnitude * (1.0 - 1e-9))
            .last()
            .unwrap_or(1.0);
        next.copysign(self.rate)
    }
}

/// 1, 2, 5, 10, 20, 50, ... up to [`MAX_RATE`].
fn rate_ladder() -> impl Iterator<Item = f64> {
    (0..=21).map(|i: u32| [1.0, 2.0, 5.0][i as usize % 3] * 10f64.powi((i / 3) as i32))
}

/// Advances the clock by the frame's real time times the rate, plus any
/// pending single step.
///
/// Centuries from the epoch a 1x frame is a few thousand ulps of
/// `time_s`, so each sum rounds; the rounding is carried into the next
/// frame, which keeps ten minutes of frames ten minutes to the microsecond.
pub fn advance_clock(
    mut clock: ResMut<Clock>,
    mut carry: Local<Carry>,
    mut timings: ResMut<Timings>,
) {
    let start = std::time::Instant::now();
    let running = if clock.paused {
        0.0
    } else {
        clock.real_delta_s.max(0.0) * clock.rate
    };
    let advance = running + clock.pending_step_s;
    if advance != 0.0 && advance.is_finite() {
        // A time set from outside (a view, a jump to an eclipse) starts
        // afresh.
        if clock.time_s != carry.after_s {
            carry.rounding_s = 0.0;
        }
        let (sum, rounding) = two_sum(clock.time_s, advance + carry.rounding_s);
        clock.time_s = sum;
        *carry = Carry {
            after_s: sum,
            rounding_s: rounding,
        };
    }
    if clock.pending_step_s != 0.0 {
        clock.pending_step_s = 0.0;
    }
    timings.record("advance_clock", start);
}

/// What [`advance_clock`] lost to rounding in its last sum, seconds, and
/// the time that sum gave.
#[derive(Default)]
pub struct Carry {
    after_s: f64,
    rounding_s: f64,
}

/// `a + b` rounded, and exactly what the rounding lost (Knuth's TwoSum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let sum = a + b;
    let b_part = sum - a;
    let lost = (a - (sum - b_part)) + (b - b_part);
    (sum, lost)
}

/// Seconds in a day.
pub const DAY_S: f64 = 86_400.0;

/// A simulated time as a Gregorian calendar date and clock time.
///
/// Scenes have no epoch field: their time zero is J2000.0, 2000-01-01
/// 12:00:00 TT, the epoch of the orbital elements they take. The simulated
/// seconds are uniform, so the calendar is Terrestrial Time; UTC runs
/// behind it by 32.184 s plus the leap seconds (64.184 s in 2000, 69.184 s
/// since 2017), which this does not subtract.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CalendarTime {
    /// Astronomical year numbering: 0 is 1 BC.
    pub year: i64,
    /// 1 to 12.
    pub month: u32,
    /// 1 to 31.
    pub day: u32,
    pub hour: u32,
    pub minute: u32,
    pub second: u32,
}

/// Days from 1970-01-01 to 2000-01-01, and seconds from midnight to noon.
const J2000_DAYS_FROM_1970: i64 = 10_957;
const NOON_S: i64 = 43_200;

impl CalendarTime {
    /// The calendar time `time_s` seconds after J2000.0, rounded down to the
    /// second; `None` if it is not finite or beyond the year +-10^9.
    pub fn from_j2000_s(time_s: f64) -> Option<Self> {
        if !time_s.is_finite() || time_s.abs() > 3e16 {
            return None;
        }
        let seconds = time_s.floor() as i64 + NOON_S;
        let (days, of_day) = (seconds.div_euclid(86_400), seconds.rem_euclid(86_400));
        let (year, month, day) = civil_from_days(days + J2000_DAYS_FROM_1970);
        Some(Self {
            year,
            month,
            day,
            hour: (of_day / 3_600) as u32,
            minute: (of_day / 60 % 60) as u32,
            second: (of_day % 60) as u32,
        })
    }

    /// Seconds after J2000.0 of this calendar time.
    pub fn to_j2000_s(&self) -> f64 {
        let days = days_from_civil(self.year, self.month, self.day) - J2000_DAYS_FROM_1970;
        let of_day = i64::from(self.hour * 3_600 + self.minute * 60 + self.second);
        (days * 86_400 + of_day - NOON_S) as f64
    }
}

impl std::fmt::Display for CalendarTime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:04}-{:02}-{:02} {:02}:{:02}:{:02} TT",
            self.year, self.month, self.day, self.hour, self.minute, self.second
        )
    }
}

/// Days from 1970-01-01 to the proleptic Gregorian date `year`-`month`-`day`
/// (Howard Hinnant, "chrono-Compatible Low-Level Date Algorithms").
pub fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    let year = if month <= 2 { year - 1 } else { year };
    let era = year.div_euclid(400);
    let year_of_era = year.rem_euclid(400);
    let month = i64::from(month);
    let day_of_year =
        (153 * (if month > 2 { month - 3 } else { month + 9 }) + 2) / 5 + i64::from(day) - 1;
    let day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
    era * 146_097 + day_of_era - 719_468
}

/// The proleptic Gregorian (year, month, day) `days` after 1970-01-01, the
/// inverse of [`days_from_civil`].
pub fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let days = days + 719_468;
    let era = days.div_euclid(146_097);
    let day_of_era = days.rem_euclid(146_097);
    let year_of_era =
        (day_of_era - day_of_era / 1_460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let shifted_month = (5 * day_of_year + 2) / 153;
    let day = (day_of_year - (153 * shifted_month + 2) / 5 + 1) as u32;
    let month = if shifted_month < 10 {
        shifted_month + 3
    } else {
        shifted_month - 9
    } as u32;
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(year: i64, month: u32, day: u32, hour: u32, minute: u32, second: u32) -> CalendarTime {
        CalendarTime {
            year,
            month,
            day,
            hour,
            minute,
            second,
        }
    }

    /// A world with a clock at `time_s` running at `rate`, and its schedule.
    fn running_clock(time_s: f64, rate: f64) -> (World, Schedule) {
        let mut world = World::new();
        world.insert_resource(Clock {
            time_s,
            rate,
            real_delta_s: 1.0 / 60.0,
            ..Clock::default()
        });
        world.init_resource::<Timings>();
        let mut schedule = Schedule::default();
        schedule.add_systems(advance_clock);
        (world, schedule)
    }

    #[test]
    fn ten_minutes_of_frames_three_centuries_out_are_ten_minutes() {
        let start_s = 300.0 * 365.25 * DAY_S;
        let (mut world, mut schedule) = running_clock(start_s, 1.0);
        let mut naive_s = start_s;
        let mut previous_s = start_s;
        for _ in 0..60 * 600 {
            schedule.run(&mut world);
            let time_s = world.resource::<Clock>().time_s;
            assert!(time_s > previous_s, "a frame was lost at {time_s} s");
            previous_s = time_s;
            naive_s += 1.0 / 60.0;
        }
        let error_s = world.resource::<Clock>().time_s - (start_s + 600.0);
        // One ulp of the time is 1.9e-6 s.
        assert!(error_s.abs() < 4e-6, "ten minutes off by {error_s} s");
        // What the plain sum would have made of it, so the test measures
        // something.
        let naive_error_s = naive_s - (start_s + 600.0);
        assert!(naive_error_s.abs() > 1e-4, "plain sum {naive_error_s} s");
    }

    #[test]
    fn every_rate_advances_the_clock_centuries_out() {
        let mut rate = 1.0;
        loop {
            for direction in [1.0, -1.0] {
                let start_s = 500.0 * 365.25 * DAY_S;
                let (mut world, mut schedule) = running_clock(start_s, direction * rate);
                schedule.run(&mut world);
                let advanced_s = world.resource::<Clock>().time_s - start_s;
                let wanted_s = direction * rate / 60.0;
                assert!(
                    (advanced_s - wanted_s).abs() <= 4e-6,
                    "{rate}x advanced {advanced_s} s"
                );
            }
            if rate >= MAX_RATE {
                break;
            }
            rate = Clock {
                rate,
                ..Clock::default()
            }
            .faster();
        }
    }

    #[test]
    fn a_time_set_from_outside_starts_without_the_old_rounding() {
        let (mut world, mut schedule) = running_clock(3e9, 1.0);
        schedule.run(&mut world);
        world.resource_mut::<Clock>().time_s = 1e3;
        schedule.run(&mut world);
        assert_eq!(world.resource::<Clock>().time_s, 1e3 + 1.0 / 60.0);
    }

    #[test]
    fn j2000_and_days_after_it() {
        assert_eq!(
            CalendarTime::from_j2000_s(0.0),
            Some(at(2000, 1, 1, 12, 0, 0))
        );
        // 2000 is a leap year: 366 days after J2000 is 2001-01-01 noon.
        assert_eq!(
            CalendarTime::from_j2000_s(366.0 * DAY_S),
            Some(at(2001, 1, 1, 12, 0, 0))
        );
        // The rest of January and 28 days of February: 2000-02-29 exists.
        assert_eq!(
            CalendarTime::from_j2000_s((30.5 + 28.0) * DAY_S),
            Some(at(2000, 2, 29, 0, 0, 0))
        );
        assert_eq!(
            CalendarTime::from_j2000_s(3_723.9),
            Some(at(2000, 1, 1, 13, 2, 3))
        );
        // JD 2460000.5 is 2023-02-25 00:00 (USNO's converter).
        assert_eq!(
            CalendarTime::from_j2000_s((2_460_000.5 - 2_451_545.0) * DAY_S),
            Some(at(2023, 2, 25, 0, 0, 0))
        );
    }

    #[test]
    fn times_before_j2000() {
        // One second before is still 1 January, at 11:59:59.
        assert_eq!(
            CalendarTime::from_j2000_s(-1.0),
            Some(at(2000, 1, 1, 11, 59, 59))
        );
        // Half a day and a second before is the last second of 1999.
        assert_eq!(
            CalendarTime::from_j2000_s(-43_201.0),
            Some(at(1999, 12, 31, 23, 59, 59))
        );
        // The Unix epoch, 10957 days before 2000-01-01 00:00.
        assert_eq!(
            CalendarTime::from_j2000_s(-(10_957.5 * DAY_S)),
            Some(at(1970, 1, 1, 0, 0, 0))
        );
        // JD 0 is noon of 24 November 4714 BC (-4713) in the proleptic
        // Gregorian calendar.
        assert_eq!(
            CalendarTime::from_j2000_s(-2_451_545.0 * DAY_S),
            Some(at(-4713, 11, 24, 12, 0, 0))
        );
        assert_eq!(CalendarTime::from_j2000_s(f64::NAN), None);
        assert_eq!(CalendarTime::from_j2000_s(f64::INFINITY), None);
    }

    #[test]
    fn leap_years_follow_the_gregorian_rule() {
        // Days in February by counting to 1 March: 1900 and 2100 are not
        // leap years, 2000 and 2024 are.
        for (year, february) in [(1900, 28), (2000, 29), (2024, 29), (2100, 28)] {
            let days = days_from_civil(year, 3, 1) - days_from_civil(year, 2, 1);
            assert_eq!(days, february, "{year}");
            assert_eq!(
                civil_from_days(days_from_civil(year, 3, 1) - 1),
                (year, 2, february as u32)
            );
        }
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 1, 1), J2000_DAYS_FROM_1970);
        // Round trips over 2000 years either side, day by day.
        for days in (-1_000_000..1_000_000).step_by(7) {
            let (y, m, d) = civil_from_days(days);
            assert_eq!(days_from_civil(y, m, d), days);
        }
        let t = at(1987, 4, 10, 19, 21, 0);
        assert_eq!(CalendarTime::from_j2000_s(t.to_j2000_s()), Some(t));
    }

    #[test]
    fn the_rate_ladder_runs_one_two_five_both_ways() {
        let mut clock = Clock::default();
        let mut seen = vec![clock.rate];
        while clock.rate < MAX_RATE {
            clock.rate = clock.faster();
            seen.push(clock.rate);
        }
        assert_eq!(seen.len(), 22);
        assert_eq!(&seen[..7], [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0]);
        assert_eq!(clock.faster(), MAX_RATE);
        clock.rate = 37.0;
        assert_eq!((clock.slower(), clock.faster()), (20.0, 50.0));
        clock.rate = -2e3;
        assert_eq!((clock.slower(), clock.faster()), (-1e3, -5e3));
        clock.rate = 1.0;
        assert_eq!(clock.slower(), 1.0);
    }
}
