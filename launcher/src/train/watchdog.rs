//! The launcher's policies for processes that stop helping the run, as pure code with the
//! clock passed in, so that they are tested without processes: the progress watchdog (a run
//! whose scene steps and updates stand still while every process is alive) and the restart
//! back-off.

use std::time::{Duration, Instant};
use yana_learner::rate_limit::{self, Counters};
use yana_shared::config::RateConfig;

/// What the watchdog concludes from the latest progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The run moves, or has not stood still for long.
    Moving,
    /// No progress for the timeout: restart the side that is stuck.
    Stalled,
    /// Stalled again, with no progress since the last stall's restart: stop the run.
    StalledAgain,
}

/// Watches the run's scene steps and updates.
#[derive(Clone, Debug)]
pub struct Watchdog {
    timeout: Duration,
    last: (u64, u64),
    since: Instant,
    /// A stall was acted on, and nothing moved since.
    acted: bool,
}

impl Watchdog {
    /// A watchdog that calls a run stalled after `timeout` without progress.
    pub fn new(timeout: Duration, now: Instant) -> Self {
        Self { timeout, last: (0, 0), since: now, acted: false }
    }

    /// Looks at the learner's latest `(inserted, updates)`. While not every process is
    /// alive (one is being restarted, or the learner has not spoken yet) the clock does not
    /// run: that is the restart policy's business.
    pub fn observe(&mut self, inserted: u64, updates: u64, all_alive: bool, now: Instant) -> Verdict {
        if (inserted, updates) != self.last {
            (self.last, self.since, self.acted) = ((inserted, updates), now, false);
            return Verdict::Moving;
        }
        if !all_alive {
            self.since = now;
            return Verdict::Moving;
        }
        if now.duration_since(self.since) < self.timeout {
            return Verdict::Moving;
        }
        self.since = now;
        if std::mem::replace(&mut self.acted, true) { Verdict::StalledAgain } else { Verdict::Stalled }
    }

    /// The stall just reported is waited out, not acted on (the run waits for a lost actor
    /// host, whose own limit applies): the next one is a stall again, not a second one.
    pub fn wait_out(&mut self) {
        self.acted = false;
    }
}

/// Which side of a stalled run to restart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stuck {
    /// The learner may update (or the limiter itself holds both sides) and does not.
    Learner,
    /// The actors may bring steps and do not.
    Actors,
}

/// Which side is stuck, and the rate limiter's state in words, from the learner's last
/// progress and what the actors report having sent.
pub fn diagnose(rate: &RateConfig, c: Counters, in_flight: u64) -> (Stuck, String) {
    let words = rate_limit::waiting_for(rate, c, in_flight);
    let actors_may = c.inserted + in_flight < rate_limit::step_ceiling(rate, c);
    let stuck = if actors_may && !rate_limit::may_update(rate, c) { Stuck::Actors } else { Stuck::Learner };
    (stuck, words)
}

/// The restart limit of one process: at most `max` restarts within `window`, and at most
/// `max` in a row without the run advancing in between, however slowly they come (a process
/// that crashes again before the run moved would crash again after any number of restarts;
/// counting only a time window missed a learner that failed once a minute, for ever).
#[derive(Clone, Debug)]
pub struct RestartLimit {
    max: usize,
    window: Duration,
    recent: Vec<Instant>,
    /// The run's scene steps at the last restart, and the restarts in a row at that count.
    stuck_at: Option<u64>,
    in_a_row: usize,
}

/// What the limit says about one more failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Restart {
    /// Restart it: the `n`-th restart within the window (1-based), for the back-off.
    Again(usize),
    /// Too many within the window.
    TooManyInWindow(usize),
    /// Too many in a row without the run advancing.
    TooManyWithoutProgress(usize),
}

impl RestartLimit {
    /// `max` restarts within `window`, and `max` in a row without progress.
    pub fn new(max: usize, window: Duration) -> Self {
        Self { max, window, recent: Vec::new(), stuck_at: None, in_a_row: 0 }
    }

    /// One more failure, at `now`, with the run at `steps` scene steps.
    pub fn failed(&mut self, now: Instant, steps: u64) -> Restart {
        self.recent.retain(|t| now.duration_since(*t) < self.window);
        self.in_a_row = if self.stuck_at == Some(steps) { self.in_a_row + 1 } else { 1 };
        self.stuck_at = Some(steps);
        if self.recent.len() >= self.max {
            return Restart::TooManyInWindow(self.recent.len());
        }
        if self.in_a_row > self.max {
            return Restart::TooManyWithoutProgress(self.in_a_row - 1);
        }
        self.recent.push(now);
        Restart::Again(self.recent.len())
    }
}

/// The delay before the `n`-th restart (1-based) of a process within its restart window:
/// `base`, doubled for each further one, at most `max`.
pub fn backoff(n: usize, base: Duration, max: Duration) -> Duration {
    let doublings = n.saturating_sub(1).min(30) as u32;
    base.saturating_mul(1 << doublings).min(max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_that_stands_still_is_stalled_once_then_stopped_unless_it_moves() {
        let t0 = Instant::now();
        let s = |secs: u64| t0 + Duration::from_secs(secs);
        let mut w = Watchdog::new(Duration::from_secs(60), t0);
        assert_eq!(w.observe(100, 90, true, s(1)), Verdict::Moving);
        assert_eq!(w.observe(100, 90, true, s(60)), Verdict::Moving);
        assert_eq!(w.observe(100, 90, true, s(62)), Verdict::Stalled);
        // The restart takes a while: the clock does not run while a process is down.
        assert_eq!(w.observe(100, 90, false, s(200)), Verdict::Moving);
        assert_eq!(w.observe(100, 90, true, s(230)), Verdict::Moving);
        assert_eq!(w.observe(100, 90, true, s(261)), Verdict::StalledAgain);
        // Progress after a stall clears it.
        let mut w = Watchdog::new(Duration::from_secs(60), t0);
        assert_eq!(w.observe(5, 5, true, s(61)), Verdict::Moving);
        assert_eq!(w.observe(5, 5, true, s(122)), Verdict::Stalled);
        assert_eq!(w.observe(6, 5, true, s(130)), Verdict::Moving);
        assert_eq!(w.observe(6, 5, true, s(191)), Verdict::Stalled, "a new stall, not the same one");
    }

    #[test]
    fn the_stuck_side_is_the_one_the_limiter_lets_move() {
        let rate = RateConfig::default();
        // Replay full, updates behind the steps: the learner may update and does not.
        let (side, why) = diagnose(&rate, Counters { updates: 900, inserted: 1000, replay_len: 1000, total: 10_000 }, 0);
        assert_eq!(side, Stuck::Learner);
        assert!(why.contains("the learner may update"), "{why}");
        // Updates caught up, room under the ceiling: the actors may step and do not.
        let (side, why) = diagnose(&rate, Counters { updates: 1000, inserted: 1000, replay_len: 1000, total: 10_000 }, 10);
        assert_eq!(side, Stuck::Actors);
        assert!(why.contains("the actors may bring 990 more steps"), "{why}");
    }

    #[test]
    fn restarts_are_limited_in_a_window_and_in_a_row_without_progress() {
        let t0 = Instant::now();
        let at = |s: u64| t0 + Duration::from_secs(s);
        // Within the window: two restarts allowed, the third failure stops.
        let mut l = RestartLimit::new(2, Duration::from_secs(60));
        assert_eq!(l.failed(at(0), 10), Restart::Again(1));
        assert_eq!(l.failed(at(1), 20), Restart::Again(2));
        assert_eq!(l.failed(at(2), 30), Restart::TooManyInWindow(2));
        // Slow failures, once every 90 s, always at the same step: the window alone would let
        // them go on for ever; without progress the third one stops.
        let mut l = RestartLimit::new(2, Duration::from_secs(60));
        assert_eq!(l.failed(at(0), 5000), Restart::Again(1));
        assert_eq!(l.failed(at(90), 5000), Restart::Again(1));
        assert_eq!(l.failed(at(180), 5000), Restart::TooManyWithoutProgress(2));
        // Slow failures with progress in between go on.
        let mut l = RestartLimit::new(2, Duration::from_secs(60));
        for k in 0..10 {
            assert_eq!(l.failed(at(90 * k), 1000 * k), Restart::Again(1), "failure {k}");
        }
    }

    #[test]
    fn restarts_back_off_doubling_up_to_the_cap() {
        let (b, m) = (Duration::from_millis(500), Duration::from_secs(30));
        let d: Vec<u64> = (1..=9).map(|n| backoff(n, b, m).as_millis() as u64).collect();
        assert_eq!(d, [500, 1000, 2000, 4000, 8000, 16_000, 30_000, 30_000, 30_000]);
        assert_eq!(backoff(usize::MAX, b, m), m);
        assert_eq!(backoff(3, Duration::ZERO, m), Duration::ZERO);
    }
}
