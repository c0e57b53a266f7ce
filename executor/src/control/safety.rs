//! Safety inside the controller: stop the motion and hold when balance is lost or a measurement
//! leaves what the plan allows, and say why.

/// Why the controller stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum StopReason {
    /// The Chebyshev QP of the current contact set has no balanced solution (r < 0), or failed.
    BalanceInfeasible { detail: String },
    /// The whole-body QP failed (its constraints conflict).
    WholeBodyQpFailed { detail: String },
    /// A measured normal force is above its plan bound, or far from its regulated target.
    ForceOutOfBounds { contact: String, detail: String },
    /// A sliding contact's estimated friction is below what the plan assumed.
    FrictionBelowPlan {
        contact: String,
        estimated: f64,
        planned: f64,
    },
    /// The robot is falling: tilt, free fall, a fixed contact moved, or the CoM ran away.
    Falling { detail: String },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::BalanceInfeasible { detail } => write!(f, "balance infeasible: {detail}"),
            StopReason::WholeBodyQpFailed { detail } => write!(f, "whole-body QP failed: {detail}"),
            StopReason::ForceOutOfBounds { contact, detail } => {
                write!(f, "force out of bounds at {contact}: {detail}")
            }
            StopReason::FrictionBelowPlan {
                contact,
                estimated,
                planned,
            } => write!(
                f,
                "friction at {contact} estimated {estimated:.3} below the plan's {planned:.3}"
            ),
            StopReason::Falling { detail } => write!(f, "falling: {detail}"),
        }
    }
}

/// How far and how long a regulated force may stray from its target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceBand {
    /// Largest `|f_measured − f_target|`, N.
    pub band_n: f64,
    /// For longer than this, s.
    pub duration_s: f64,
}

/// The safety monitor's state: a stop is latched (the controller holds from then on).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SafetyMonitor {
    stop: Option<(f64, StopReason)>,
    /// Since when (s) a regulated force has been out of its band, per contact slot.
    force_error_since_s: Vec<Option<f64>>,
    acceleration_since_s: Option<f64>,
}

impl SafetyMonitor {
    pub fn new(contact_slots: usize) -> Self {
        Self {
            stop: None,
            force_error_since_s: vec![None; contact_slots],
            acceleration_since_s: None,
        }
    }

    /// The latched stop, with the time it fired.
    pub fn stopped(&self) -> Option<&(f64, StopReason)> {
        self.stop.as_ref()
    }

    /// Latches `reason` at `time_s` (the first reason wins).
    pub fn trip(&mut self, time_s: f64, reason: StopReason) {
        if self.stop.is_none() {
            self.stop = Some((time_s, reason));
        }
    }

    /// A regulated force's error check with persistence: trips when `|error| > band` for longer
    /// than `duration_s`. `slot` identifies the contact.
    pub fn check_force_error(
        &mut self,
        time_s: f64,
        slot: usize,
        contact: &str,
        measured_n: f64,
        target_n: f64,
        band: ForceBand,
    ) {
        let ForceBand { band_n, duration_s } = band;
        if slot >= self.force_error_since_s.len() {
            self.force_error_since_s.resize(slot + 1, None);
        }
        if (measured_n - target_n).abs() <= band_n {
            self.force_error_since_s[slot] = None;
            return;
        }
        let since = *self.force_error_since_s[slot].get_or_insert(time_s);
        if time_s - since >= duration_s {
            self.trip(
                time_s,
                StopReason::ForceOutOfBounds {
                    contact: contact.to_owned(),
                    detail: format!(
                        "normal force {measured_n:.1} N, target {target_n:.1} ± {band_n:.1} N \
                         for {:.3} s",
                        time_s - since
                    ),
                },
            );
        }
    }

    /// Forgets a slot's persistence (its contact changed).
    pub fn reset_slot(&mut self, slot: usize) {
        if let Some(s) = self.force_error_since_s.get_mut(slot) {
            *s = None;
        }
    }

    /// Free fall / impact check with persistence.
    pub fn check_acceleration(&mut self, time_s: f64, deviation: f64, max: f64, duration_s: f64) {
        if deviation <= max {
            self.acceleration_since_s = None;
            return;
        }
        let since = *self.acceleration_since_s.get_or_insert(time_s);
        if time_s - since >= duration_s {
            self.trip(
                time_s,
                StopReason::Falling {
                    detail: format!(
                        "base acceleration {deviation:.1} m/s² from gravity (limit {max}) for {:.3} s",
                        time_s - since
                    ),
                },
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BAND: ForceBand = ForceBand {
        band_n: 5.0,
        duration_s: 0.1,
    };

    #[test]
    fn persistence_latches_and_the_first_reason_wins() {
        let mut s = SafetyMonitor::new(2);
        s.check_force_error(0.0, 0, "Hand", 30.0, 10.0, BAND);
        assert!(s.stopped().is_none());
        // Back in the band: the timer restarts.
        s.check_force_error(0.05, 0, "Hand", 12.0, 10.0, BAND);
        s.check_force_error(0.1, 0, "Hand", 30.0, 10.0, BAND);
        assert!(s.stopped().is_none());
        s.check_force_error(0.2, 0, "Hand", 30.0, 10.0, BAND);
        let (t, r) = s.stopped().unwrap().clone();
        assert_eq!(t, 0.2);
        assert!(r.to_string().contains("Hand"), "{r}");
        s.trip(0.3, StopReason::Falling { detail: "x".into() });
        assert_eq!(s.stopped().unwrap().0, 0.2);
    }
}
