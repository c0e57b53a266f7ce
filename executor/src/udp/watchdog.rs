//! The link's watchdog: how long since the last valid sensors datagram, against a budget of a few
//! control cycles. Time comes in as an argument (`Instant`), so the logic is tested without waiting.

use std::time::{Duration, Instant};

/// Expires when no valid sensors arrived for longer than its budget.
#[derive(Clone, Copy, Debug)]
pub struct Watchdog {
    budget: Duration,
    last_fed: Instant,
}

impl Watchdog {
    /// A watchdog fed at `now`.
    pub fn new(budget: Duration, now: Instant) -> Self {
        Self {
            budget,
            last_fed: now,
        }
    }

    pub fn budget(&self) -> Duration {
        self.budget
    }

    /// A valid sensors datagram arrived at `now`.
    pub fn feed(&mut self, now: Instant) {
        self.last_fed = now;
    }

    /// Time since the last valid sensors datagram.
    pub fn silent_for(&self, now: Instant) -> Duration {
        now.saturating_duration_since(self.last_fed)
    }

    /// Time left before the watchdog expires, or `None` once it has (silent for more than the budget).
    pub fn remaining(&self, now: Instant) -> Option<Duration> {
        let silent = self.silent_for(now);
        (silent <= self.budget).then(|| self.budget - silent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expires_after_the_budget_and_feeding_rearms_it() {
        let start = Instant::now();
        let ms = Duration::from_millis;
        let mut dog = Watchdog::new(ms(20), start);
        assert_eq!(dog.remaining(start), Some(ms(20)));
        assert_eq!(dog.remaining(start + ms(15)), Some(ms(5)));
        assert_eq!(dog.remaining(start + ms(20)), Some(ms(0)));
        assert_eq!(dog.remaining(start + ms(21)), None);
        dog.feed(start + ms(18));
        assert_eq!(dog.remaining(start + ms(30)), Some(ms(8)));
        assert_eq!(dog.silent_for(start + ms(30)), ms(12));
        assert_eq!(dog.silent_for(start), ms(0), "an earlier instant saturates");
    }
}
