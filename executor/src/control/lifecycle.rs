//! A plan state's lifecycle in the controller: its **entry** (each moving patch's offset from
//! its trajectory's start, blended out or first travelled as a pre-move; the measured forces
//! the state's force ramps start from), its **settling** (a state that removes contacts waits,
//! its clock held, until the CoM reference is over the remaining contacts and the departing ones
//! are unloaded) and its **release** (the unload's progress the [`super::tasks::release`] task
//! follows). The plan runner ([`super::fsm`]) decides completion; this type decides what the
//! controller does at the edges of a state.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use planner::plan::{PlanContact, PlanState, StateKind, TrajectorySample};
use planner::robot::{FrameId, RobotData};

use super::estimator::PatchWrench;
use super::output::ContactRole;
use super::settings::ControllerSettings;

/// A landing limb further than this from its swing's start moves there first, m.
const PRE_MOVE_MIN_M: f64 = 0.005;

/// What the settling of a removal state asks of the controller this cycle.
#[derive(Clone, Debug, PartialEq)]
pub enum Settle {
    /// No removal is settling.
    Idle,
    /// Still settling: hold the state's clock.
    Hold,
    /// The remaining contacts hold the robot: the state's clock runs.
    Settled,
    /// The CoM did not settle in time (a safety stop, with its reason).
    TimedOut(String),
}

/// The controller's view of the current state's edges.
#[derive(Clone, Debug)]
pub struct StateLifecycle {
    /// The state whose entry was taken.
    entered: Option<usize>,
    /// Since when the current removal state waits for the CoM to settle, s.
    settling_since: Option<f64>,
    /// The CoM reference's distance from the remaining contacts' Chebyshev CoM at the start of
    /// that wait, m.
    release_shift_m: Option<f64>,
    /// The measured CoM at the start of that wait, world, m.
    release_com_start_m: Option<Vector3<f64>>,
    /// How far the departing contacts' unload has got (0 → 1): the smallest of the CoM
    /// reference's progress, the measured CoM's (with `release_com_lead_m` of lead) and the
    /// time over `release_unload_duration_s`.
    release_progress: f64,
    /// Per surface slot: the offset between the patch and its trajectory's start at the entry,
    /// faded out over the trajectory.
    offsets: Vec<Option<EntryOffset>>,
    /// A swing whose start is too far from its planned start to blend in: the patch first
    /// moves there (the state's clock held), then the plan's trajectory runs unmodified.
    pre_move: Option<PreMove>,
    /// Per surface slot: the measured normal force a force ramp of the state starts from;
    /// `None` outside ramps and for contacts the state adds.
    ramp_from_n: Vec<Option<f64>>,
}

impl StateLifecycle {
    pub fn new(n_surfaces: usize) -> Self {
        Self {
            entered: None,
            settling_since: None,
            release_shift_m: None,
            release_com_start_m: None,
            release_progress: 0.0,
            offsets: vec![None; n_surfaces],
            pre_move: None,
            ramp_from_n: vec![None; n_surfaces],
        }
    }

    /// Whether `state_index` has not been entered yet.
    pub fn is_new(&self, state_index: usize) -> bool {
        self.entered != Some(state_index)
    }

    /// Enters `state` (index `state_index`) at `time_s`. `slots[k]` is the surface slot of
    /// contact k, `frames[slot]` its frame, `added(k)` whether the state adds contact k.
    #[allow(clippy::too_many_arguments)]
    pub fn enter(
        &mut self,
        state_index: usize,
        state: &PlanState,
        time_s: f64,
        slots: &[usize],
        frames: &[FrameId],
        added: impl Fn(usize) -> bool,
        measured: &[Option<PatchWrench>],
        data: &RobotData,
    ) {
        self.entered = Some(state_index);
        self.settling_since = (state.kind == StateKind::RemoveContact).then_some(time_s);
        self.release_shift_m = None;
        self.release_com_start_m = None;
        self.release_progress = 0.0;
        self.offsets.iter_mut().for_each(|o| *o = None);
        self.ramp_from_n.iter_mut().for_each(|o| *o = None);
        self.pre_move = None;
        for (k, c) in state.contacts.iter().enumerate() {
            let ramps = c
                .normal_force
                .as_ref()
                .is_some_and(|t| t.from_n.is_some() && t.ramp_duration_s > 0.0);
            let slot = slots[k];
            if ramps && !added(k) {
                self.ramp_from_n[slot] = measured[slot].map(|w| w.force_local_n.z);
            }
        }
        for tr in &state.trajectories {
            let Some(k) = state.contacts.iter().position(|c| c.name == tr.contact) else {
                continue;
            };
            let slot = slots[k];
            let start = tr.sample_at(0.0).pose_world_patch;
            let actual = data.pose_world_frame[frames[slot].0];
            let duration = tr.end_time_s();
            let position_world_m = actual.translation.vector - start.translation.vector;
            // A landing swing runs as planned (its approach is what makes the touch slow): a
            // limb more than `PRE_MOVE_MIN_M` off the swing's start first moves there. A blended
            // entry offset reshapes the travel's speed profile, and on a board 3 cm nearer than
            // planned the hand then arrived fast enough to pass its force bound.
            if added(k) && duration > 0.0 && position_world_m.norm() > PRE_MOVE_MIN_M {
                self.pre_move = Some(PreMove::new(
                    slot,
                    actual,
                    start,
                    state.contacts[k].pose_world_surface().rotation * Vector3::z(),
                    tr.limits.max_velocity_mps,
                    time_s,
                ));
            } else if duration > 0.0 {
                self.offsets[slot] = Some(EntryOffset {
                    position_world_m,
                    rotation_world_rad: (actual.rotation * start.rotation.inverse()).scaled_axis(),
                    duration_s: entry_blend_s(
                        position_world_m.norm(),
                        tr.limits.max_velocity_mps,
                        duration,
                    ),
                });
            }
        }
    }

    /// Whether a pre-move is under way at `time_s` (the state's clock must be held).
    pub fn pre_moving(&mut self, time_s: f64) -> bool {
        match &self.pre_move {
            Some(pm) if time_s - pm.start_s < pm.duration_s => true,
            Some(_) => {
                self.pre_move = None;
                false
            }
            None => false,
        }
    }

    /// Whether a removal of the current state is still settling.
    pub fn is_settling(&self) -> bool {
        self.settling_since.is_some()
    }

    /// The unload's progress, 0 → 1.
    pub fn release_progress(&self) -> f64 {
        self.release_progress
    }

    /// The regulated normal force of `c` (surface slot `slot`) at `t_state`: the plan's ramp,
    /// started from the force measured at the state's entry when there is one. The plan's
    /// `from_n` is the balance's force at the end of the previous state; a held foot's actual
    /// load differs by what the closed chain gives it (the corridor's left foot carried 306 N
    /// against the plan's 294 N), and a ramp from the plan's value began with its error already
    /// near the safety band.
    pub fn ramp_target_n(&self, c: &PlanContact, slot: usize, t_state: f64) -> Option<f64> {
        ramp_target_n(c, self.ramp_from_n[slot], t_state)
    }

    /// The goal pose and feed-forward velocities (world) of contact `c` in `role` at surface
    /// slot `slot`: a swing's pre-move, or the trajectory's `sample` with the entry offset
    /// faded out, or the plan's pose at rest.
    pub fn goal(
        &self,
        c: &PlanContact,
        role: ContactRole,
        slot: usize,
        sample: Option<TrajectorySample>,
        time_s: f64,
        t_state: f64,
    ) -> (Isometry3<f64>, Vector3<f64>, Vector3<f64>) {
        let pre_move = self.pre_move.as_ref().filter(|p| p.slot == slot);
        match (role, sample, pre_move) {
            (ContactRole::Swing, _, Some(pm)) => pm.sample(time_s),
            (ContactRole::Swing | ContactRole::Sliding, Some(sm), _) => {
                blend(sm, self.offsets[slot], t_state)
            }
            _ => (c.pose_world_surface(), Vector3::zeros(), Vector3::zeros()),
        }
    }

    /// One cycle of a removal's settling: the unload follows the CoM (a departing foot
    /// unloaded faster than the CoM moves over the other one tips the robot towards it; the
    /// paper plan's step-down shifts the CoM 17 cm, 3.3 s at the reference speed). Settled once
    /// the CoM reference has arrived and the departing contacts carry (almost) nothing
    /// (`departing_n`, their largest measured normal force): the remaining contacts hold the
    /// robot, whatever the CoM task's residual (on the steep slope's first release it stays
    /// 1.8 cm short of the reference, the robot standing on the other foot).
    pub fn settle(
        &mut self,
        s: &ControllerSettings,
        time_s: f64,
        com_reference: &Vector3<f64>,
        chebyshev_com: &Vector3<f64>,
        com_measured: &Vector3<f64>,
        departing_n: f64,
    ) -> Settle {
        let Some(since) = self.settling_since else {
            return Settle::Idle;
        };
        let tol = s.com_settle_tolerance_m;
        let remaining_m = (com_reference - chebyshev_com).norm();
        let shift_m = *self.release_shift_m.get_or_insert(remaining_m);
        let com_progress = if shift_m > tol {
            1.0 - remaining_m / shift_m
        } else {
            1.0
        };
        // The measured CoM's progress along the shift: a departing contact unloaded ahead of
        // the CoM is pushed off its surface while it still carries the robot, and the robot
        // rolls towards it (the platform step-up's floor foot, 383 N, unloaded on the
        // reference's schedule while the CoM stayed over it: the robot sank onto that side
        // and the platform foot lifted off).
        let com_start = *self.release_com_start_m.get_or_insert(*com_measured);
        let measured_progress = if shift_m > tol {
            let towards = (chebyshev_com - com_start) / (chebyshev_com - com_start).norm().max(tol);
            ((com_measured - com_start).dot(&towards) + s.release_com_lead_m) / shift_m
        } else {
            1.0
        };
        let time_progress = (time_s - since) / s.release_unload_duration_s;
        self.release_progress = com_progress
            .min(measured_progress)
            .min(time_progress)
            .clamp(0.0, 1.0);
        let unloaded = self.release_progress >= 1.0 && departing_n <= s.release_max_normal_force_n;
        if remaining_m <= tol && unloaded {
            self.settling_since = None;
            Settle::Settled
        } else if time_s - since > shift_m / s.com_reference_speed_mps + s.com_settle_timeout_s {
            self.settling_since = None;
            Settle::TimedOut(format!(
                "the CoM did not settle over the remaining contacts in {:.1} s \
                 (reference {:.3} m from the Chebyshev CoM, measured {:.3} m from the reference, \
                 {departing_n:.1} N still on the departing contact)",
                time_s - since,
                remaining_m,
                (com_measured - com_reference).norm()
            ))
        } else {
            Settle::Hold
        }
    }
}

/// [`StateLifecycle::ramp_target_n`] from an explicit starting force.
pub fn ramp_target_n(c: &PlanContact, from_measured_n: Option<f64>, t_state: f64) -> Option<f64> {
    let t = c.normal_force.as_ref()?;
    Some(match from_measured_n {
        Some(f0) => t.ramped_from_n(f0, t_state),
        None => t.at_n(t_state),
    })
}

/// Where a patch was, relative to its trajectory's start, when the state began.
#[derive(Clone, Copy, Debug, PartialEq)]
struct EntryOffset {
    position_world_m: Vector3<f64>,
    /// Rotation vector of `R_actual R_startᵀ`, world axes.
    rotation_world_rad: Vector3<f64>,
    /// Time the offset fades over from the trajectory's start, s.
    duration_s: f64,
}

/// The move of a swinging patch from where it is to its trajectory's start, before the
/// trajectory: the component along the target surface's normal first (over the first half),
/// then the tangential one (second half), each a smoothstep, the rotation over the whole. A
/// hand resting below a tilted board's plane thus rises to the plan's side of the plane, off
/// the board's edge, before it moves over it; the straight line crossed the board (the
/// hand-written example plan's swing starts 10 cm in front of the board, the arm's rest pose
/// 12 cm behind its plane).
#[derive(Clone, Copy, Debug, PartialEq)]
struct PreMove {
    slot: usize,
    from: Isometry3<f64>,
    to: Isometry3<f64>,
    normal_world: Vector3<f64>,
    start_s: f64,
    duration_s: f64,
}

impl PreMove {
    fn new(
        slot: usize,
        from: Isometry3<f64>,
        to: Isometry3<f64>,
        normal_world: Vector3<f64>,
        max_velocity_mps: f64,
        start_s: f64,
    ) -> Self {
        let d = to.translation.vector - from.translation.vector;
        let along = normal_world.dot(&d).abs();
        let across = (d - normal_world * normal_world.dot(&d)).norm();
        // Each half at a peak speed of 1.5 × its mean: the mean 2/3 of the limit.
        let half = |l: f64| 1.5 * l / max_velocity_mps.max(f64::MIN_POSITIVE);
        let duration_s = (half(along) + half(across)).max(0.5);
        Self {
            slot,
            from,
            to,
            normal_world,
            start_s,
            duration_s,
        }
    }

    /// Goal pose, linear and angular feed-forward velocity (world) at `time_s`.
    fn sample(&self, time_s: f64) -> (Isometry3<f64>, Vector3<f64>, Vector3<f64>) {
        let t = self.duration_s;
        let s = ((time_s - self.start_s) / t).clamp(0.0, 1.0);
        let smooth = |u: f64| (3.0 * u * u - 2.0 * u * u * u, 6.0 * u - 6.0 * u * u);
        let (sn, dsn) = smooth((2.0 * s).min(1.0));
        let (st, dst) = smooth((2.0 * s - 1.0).max(0.0));
        let (sr, dsr) = smooth(s);
        let d = self.to.translation.vector - self.from.translation.vector;
        let d_n = self.normal_world * self.normal_world.dot(&d);
        let d_t = d - d_n;
        let mut goal = self.from;
        goal.translation.vector += d_n * sn + d_t * st;
        let dr = (self.to.rotation * self.from.rotation.inverse()).scaled_axis();
        goal.rotation = UnitQuaternion::from_scaled_axis(dr * sr) * self.from.rotation;
        let moving = s < 1.0;
        let v = if moving {
            d_n * (2.0 * dsn / t) * f64::from(s < 0.5) + d_t * (2.0 * dst / t) * f64::from(s >= 0.5)
        } else {
            Vector3::zeros()
        };
        let w = if moving {
            dr * (dsr / t)
        } else {
            Vector3::zeros()
        };
        (goal, v, w)
    }
}

/// How long the state-entry offset of a trajectory takes to fade out, s: the time to cover
/// it at 2/3 of the trajectory's speed limit (the smoothstep's peak rate is 1.5 × the mean),
/// at least 0.5 s, and at most the first third of the trajectory. The offset must be gone
/// early: the plan's path is collision-checked, the path bent by the offset is not, and a
/// swing ends at its target surface, so a path still bent when it reaches the surface can
/// meet it from the wrong side (the right hand caught the board's edge that way, its
/// sensor reading −100 N along the pad normal).
fn entry_blend_s(offset_m: f64, max_velocity_mps: f64, duration_s: f64) -> f64 {
    let cover = if max_velocity_mps > 0.0 {
        1.5 * offset_m / max_velocity_mps
    } else {
        duration_s
    };
    let third = duration_s / 3.0;
    cover.max(0.5).min(third).min(duration_s)
}

/// A trajectory sample with the state-entry offset faded out: `goal = traj(t) + (1 − σ) Δ`,
/// `σ(u) = 3u² − 2u³` over the blend time ([`entry_blend_s`]), so the motion starts where the
/// patch was and ends where the plan puts it; the feed-forward includes `−σ' Δ / T`.
fn blend(
    sample: TrajectorySample,
    offset: Option<EntryOffset>,
    t: f64,
) -> (Isometry3<f64>, Vector3<f64>, Vector3<f64>) {
    let mut goal = sample.pose_world_patch;
    let mut v = sample.linear_velocity_world_mps;
    let mut w = sample.angular_velocity_world_radps;
    if let Some(EntryOffset {
        position_world_m: dp,
        rotation_world_rad: dr,
        duration_s: duration,
    }) = offset
    {
        let u = (t / duration).clamp(0.0, 1.0);
        let fade = 1.0 - (3.0 * u * u - 2.0 * u * u * u);
        let rate = if u < 1.0 {
            -(6.0 * u - 6.0 * u * u) / duration
        } else {
            0.0
        };
        goal.translation.vector += dp * fade;
        goal.rotation = UnitQuaternion::from_scaled_axis(dr * fade) * goal.rotation;
        v += dp * rate;
        w += dr * rate;
    }
    (goal, v, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::plan::NormalForceTarget;

    /// The unload follows the measured CoM, `release_com_lead_m` ahead at most: a reference
    /// that has arrived and a time that has run out do not unload a foot the CoM is still over.
    #[test]
    fn the_unload_waits_for_the_measured_com() {
        let s = ControllerSettings::default();
        let mut lc = StateLifecycle::new(2);
        lc.settling_since = Some(0.0);
        let start = Vector3::new(0.0, -0.09, 0.78);
        let chebyshev = Vector3::new(0.3, -0.09, 0.78);
        let shift = 0.3;
        assert_eq!(
            lc.settle(&s, 0.0, &start, &chebyshev, &start, 380.0),
            Settle::Hold
        );
        assert_eq!(lc.release_progress(), 0.0);
        // 8 s on, the reference has arrived; the measured CoM has not moved.
        assert_eq!(
            lc.settle(&s, 8.0, &chebyshev, &chebyshev, &start, 380.0),
            Settle::Hold
        );
        let lead = s.release_com_lead_m / shift;
        assert!(
            (lc.release_progress() - lead).abs() < 1e-12,
            "{}",
            lc.release_progress()
        );
        // Half-way (and 1 cm off the line, which does not count).
        let half = start + Vector3::new(0.15, 0.01, 0.0);
        lc.settle(&s, 8.1, &chebyshev, &chebyshev, &half, 190.0);
        assert!((lc.release_progress() - (0.5 + lead)).abs() < 1e-12);
        // Arrived and unloaded: settled.
        assert_eq!(
            lc.settle(&s, 8.2, &chebyshev, &chebyshev, &chebyshev, 0.0),
            Settle::Settled
        );
    }

    #[test]
    fn a_ramp_starts_from_the_force_measured_at_the_state_entry() {
        let text = include_str!("../../../planner/src/plan/testdata/example.plan.json");
        let plan = planner::plan::parse_plan_json(text, std::path::Path::new("example.plan.json"))
            .expect("the example plan loads");
        let mut c = plan.plan.states[0].contacts[0].clone();
        c.normal_force = Some(NormalForceTarget {
            target_n: 38.0,
            from_n: Some(294.0),
            ramp_duration_s: 4.0,
            tolerance_n: 1.0,
        });
        // Without a measurement: the plan's ramp, 294 → 38 N.
        assert_eq!(ramp_target_n(&c, None, 0.0), Some(294.0));
        assert_eq!(ramp_target_n(&c, None, 2.0), Some(166.0));
        // From the 306 N measured at the entry: 306 → 38 N over the same 4 s, then the target.
        assert_eq!(ramp_target_n(&c, Some(306.0), 0.0), Some(306.0));
        assert_eq!(ramp_target_n(&c, Some(306.0), 2.0), Some(172.0));
        assert_eq!(ramp_target_n(&c, Some(306.0), 4.0), Some(38.0));
        assert_eq!(ramp_target_n(&c, Some(306.0), 9.0), Some(38.0));
        c.normal_force = None;
        assert_eq!(ramp_target_n(&c, Some(306.0), 1.0), None);
    }

    #[test]
    fn an_entry_offset_fades_out_and_its_feed_forward_is_the_derivative() {
        let sample = TrajectorySample {
            pose_world_patch: Isometry3::translation(1.0, 0.0, 0.0),
            linear_velocity_world_mps: Vector3::zeros(),
            angular_velocity_world_radps: Vector3::zeros(),
            active: true,
        };
        let offset = EntryOffset {
            position_world_m: Vector3::new(0.0, 0.02, 0.0),
            rotation_world_rad: Vector3::zeros(),
            duration_s: 1.0,
        };
        let at = |t: f64| blend(sample, Some(offset), t);
        assert!((at(0.0).0.translation.vector.y - 0.02).abs() < 1e-15);
        assert!(at(1.0).0.translation.vector.y.abs() < 1e-15);
        // Finite difference of the goal against the feed-forward, mid-blend.
        let h = 1e-6;
        let fd =
            (at(0.4 + h).0.translation.vector.y - at(0.4 - h).0.translation.vector.y) / (2.0 * h);
        assert!((fd - at(0.4).1.y).abs() < 1e-8, "{fd} vs {}", at(0.4).1.y);
    }
}
