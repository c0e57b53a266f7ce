//! The clock the controller times its own stages with, injected. The control time is the
//! sensors' (`Sensors::time_s`); this one only fills the report's [`super::StageTimings`], so
//! with a [`FrozenClock`] every output of a cycle is a function of its sensors and the
//! controller's state alone, and a run replays identically from its log's inputs.

use std::time::Instant;

/// Seconds since some fixed instant.
pub trait StageClock: std::fmt::Debug + Send {
    fn now_s(&self) -> f64;
}

/// The machine's monotonic clock.
#[derive(Clone, Copy, Debug)]
pub struct MonotonicClock {
    origin: Instant,
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl StageClock for MonotonicClock {
    fn now_s(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }
}

/// A clock that never moves: every stage takes 0 s.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrozenClock;

impl StageClock for FrozenClock {
    fn now_s(&self) -> f64 {
        0.0
    }
}
