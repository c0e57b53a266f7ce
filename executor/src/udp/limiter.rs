//! The last line of defence before the robot's motors: joint targets clamped to the position limits,
//! and to the velocity limits times the control period relative to the previous target sent.

use super::link_model::LinkJoint;

/// How often the limiter changed a target, since the link started (one count per joint per cycle).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClampCounts {
    /// Targets outside `[lower, upper]`, brought to the nearer bound.
    pub position: u64,
    /// Targets more than `velocity × period` from the previous target, brought to that distance.
    pub velocity: u64,
}

/// Clamps targets joint by joint. Allocates nothing per cycle.
#[derive(Clone, Debug)]
pub struct TargetLimiter {
    lower_rad: Vec<f64>,
    upper_rad: Vec<f64>,
    /// Largest change per cycle: velocity limit × control period.
    max_step_rad: Vec<f64>,
    /// The previous targets sent (at start: the measured encoders).
    previous_rad: Vec<f64>,
    counts: ClampCounts,
}

impl TargetLimiter {
    /// A limiter for `joints` at `control_period_s`, starting from `start_rad` (the measured
    /// encoders, one per joint). The start itself may be outside the limits: the first targets then
    /// move it towards them at the velocity limit.
    pub fn new(joints: &[LinkJoint], control_period_s: f64, start_rad: &[f64]) -> Self {
        debug_assert_eq!(joints.len(), start_rad.len());
        Self {
            lower_rad: joints.iter().map(|j| j.lower_rad).collect(),
            upper_rad: joints.iter().map(|j| j.upper_rad).collect(),
            max_step_rad: joints
                .iter()
                .map(|j| j.velocity_radps * control_period_s)
                .collect(),
            previous_rad: start_rad.to_vec(),
            counts: ClampCounts::default(),
        }
    }

    pub fn counts(&self) -> ClampCounts {
        self.counts
    }

    /// The targets last returned by [`Self::limit`] (at start: the start posture).
    pub fn previous_rad(&self) -> &[f64] {
        &self.previous_rad
    }

    /// Restarts from `start_rad` (e.g. after a new handshake), keeping the counts.
    pub fn restart(&mut self, start_rad: &[f64]) {
        self.previous_rad.clear();
        self.previous_rad.extend_from_slice(start_rad);
    }

    /// Clamps `targets_rad` (finite, one per joint) in place, first to the position limits, then to
    /// one velocity step from the previous target, and remembers the result. When the previous target
    /// lies outside the position limits, the velocity step wins: the target moves towards the limits
    /// by one step, never jumps.
    pub fn limit(&mut self, targets_rad: &mut [f64]) {
        for (k, target) in targets_rad.iter_mut().enumerate() {
            let in_range = target.clamp(self.lower_rad[k], self.upper_rad[k]);
            if in_range != *target {
                self.counts.position += 1;
            }
            let previous = self.previous_rad[k];
            let step = self.max_step_rad[k];
            let stepped = in_range.clamp(previous - step, previous + step);
            if stepped != in_range {
                self.counts.velocity += 1;
            }
            *target = stepped;
            self.previous_rad[k] = stepped;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joints() -> Vec<LinkJoint> {
        vec![
            LinkJoint {
                name: "a".into(),
                lower_rad: -1.0,
                upper_rad: 1.0,
                velocity_radps: 2.0,
            },
            LinkJoint {
                name: "unlimited".into(),
                lower_rad: f64::NEG_INFINITY,
                upper_rad: f64::INFINITY,
                velocity_radps: f64::INFINITY,
            },
        ]
    }

    #[test]
    fn position_then_velocity_with_counts() {
        // 2 rad/s × 5 ms = 0.01 rad per cycle.
        let mut limiter = TargetLimiter::new(&joints(), 0.005, &[0.995, 0.0]);
        let mut targets = [0.999, 100.0];
        limiter.limit(&mut targets);
        assert_eq!(targets, [0.999, 100.0]);
        assert_eq!(limiter.counts(), ClampCounts::default());
        let mut targets = [5.0, -100.0];
        limiter.limit(&mut targets);
        assert_eq!(targets, [1.0, -100.0]); // position-clamped, within one step of 0.999
        assert_eq!(
            limiter.counts(),
            ClampCounts {
                position: 1,
                velocity: 0
            }
        );
        let mut targets = [-1.0, 0.0];
        limiter.limit(&mut targets);
        assert!((targets[0] - 0.99).abs() < 1e-12, "{targets:?}");
        assert_eq!(limiter.counts().velocity, 1);
        assert_eq!(limiter.previous_rad(), &targets);
    }

    #[test]
    fn a_start_outside_the_limits_walks_back_at_the_velocity_limit() {
        let mut limiter = TargetLimiter::new(&joints(), 0.005, &[1.05, 0.0]);
        let mut steps = 0;
        loop {
            let mut targets = [0.0, 0.0];
            limiter.limit(&mut targets);
            steps += 1;
            assert!(targets[0] <= 1.05 - 0.01 * steps as f64 + 1e-12);
            if targets[0] == 0.0 {
                break;
            }
        }
        // 1.05 rad at 0.01 rad per cycle: 105 cycles, never a jump.
        assert_eq!(steps, 105);
    }
}
