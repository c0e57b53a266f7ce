//! The plan runner: executes the plan's states in order, evaluates their completion conditions,
//! interpolates their trajectories and force ramps, and reports the current state and progress.

use nalgebra::Vector3;

use planner::plan::{Completion, PlanContact, PlanContactMode, PlanState, StateKind, Trajectory};

use super::output::ContactRole;

/// Where the plan stands after a cycle.
#[derive(Clone, Debug, PartialEq)]
pub enum FsmStatus {
    /// A state is running.
    Running,
    /// Every state completed.
    Completed,
    /// A completion condition timed out.
    Failed { state: String, reason: String },
}

/// The regulated normal force of `c` at `time_s` from the start of its state (linear ramp from
/// `from_n` over `ramp_duration_s`, then held), N; `None` when the force is not regulated.
pub fn normal_force_target_n(c: &PlanContact, time_s: f64) -> Option<f64> {
    c.normal_force.as_ref().map(|t| t.at_n(time_s))
}

/// What the runner knows about each state beyond the plan: which contacts it adds and removes.
#[derive(Clone, Debug)]
struct StateInfo {
    /// Indices in the state's `contacts` of the contacts it adds (absent from the previous state).
    added: Vec<usize>,
    /// Contacts of the previous state absent from this one.
    removed: Vec<PlanContact>,
}

/// Runs the states of a plan in order (Samadi 2021, §IV: "for each scenario, a finite state
/// machine"). Time is injected: [`PlanRunner::update`] takes the cycle's time.
#[derive(Clone, Debug)]
pub struct PlanRunner {
    states: Vec<PlanState>,
    info: Vec<StateInfo>,
    current: usize,
    state_start_s: f64,
    status: FsmStatus,
    /// Since when (s) the measured CoM has been inside the current state's `com_in_region`
    /// box without a break.
    com_inside_since_s: Option<f64>,
    /// Per contact of the current state: an added contact that has landed (touched near its
    /// planned pose before its swing ended, [`PlanRunner::note_landing`]).
    landed: Vec<bool>,
}

impl PlanRunner {
    /// A runner at the start of the first state, which starts at `start_time_s`.
    pub fn new(states: &[PlanState], start_time_s: f64) -> Self {
        let info = states
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let prev = i.checked_sub(1).map(|p| &states[p]);
                let added = s
                    .contacts
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| {
                        prev.is_some_and(|p| !p.contacts.iter().any(|pc| pc.name == c.name))
                    })
                    .map(|(k, _)| k)
                    .collect();
                let removed = prev
                    .map(|p| {
                        p.contacts
                            .iter()
                            .filter(|pc| !s.contacts.iter().any(|c| c.name == pc.name))
                            .cloned()
                            .collect()
                    })
                    .unwrap_or_default();
                StateInfo { added, removed }
            })
            .collect();
        let status = if states.is_empty() {
            FsmStatus::Completed
        } else {
            FsmStatus::Running
        };
        Self {
            states: states.to_vec(),
            info,
            current: 0,
            state_start_s: start_time_s,
            status,
            com_inside_since_s: None,
            landed: vec![false; states.iter().map(|s| s.contacts.len()).max().unwrap_or(0)],
        }
    }

    /// Contact `k` of the current state, an added one, has landed: it approaches its surface
    /// from now on, whatever is left of its swing, until the state ends.
    pub fn note_landing(&mut self, k: usize) {
        if let Some(l) = self.landed.get_mut(k) {
            *l = true;
        }
    }

    pub fn status(&self) -> &FsmStatus {
        &self.status
    }

    /// Index of the current state (the last one once completed).
    pub fn current_index(&self) -> usize {
        self.current.min(self.states.len().saturating_sub(1))
    }

    /// The current state (the last one once completed).
    pub fn current(&self) -> &PlanState {
        &self.states[self.current_index()]
    }

    pub fn states(&self) -> &[PlanState] {
        &self.states
    }

    /// Time since the current state started, s.
    pub fn time_in_state_s(&self, time_s: f64) -> f64 {
        (time_s - self.state_start_s).max(0.0)
    }

    /// Elapsed fraction of the current state's nominal duration, in [0, 1].
    pub fn progress(&self, time_s: f64) -> f64 {
        (self.time_in_state_s(time_s) / self.current().duration_s).clamp(0.0, 1.0)
    }

    /// Whether contact `k` of the current state is one it adds (in an `add_contact` state, not
    /// established before the state completes).
    pub fn is_added(&self, k: usize) -> bool {
        self.info[self.current_index()].added.contains(&k)
    }

    /// The contacts the current state removes (from the previous state's set).
    pub fn removed(&self) -> &[PlanContact] {
        &self.info[self.current_index()].removed
    }

    /// What contact `k` of the current state does at `t_state` (time in the state, s): an added
    /// contact swings along its trajectory, then (or once it has landed) approaches its
    /// surface; a sliding contact slides; a fixed one is regulated when the plan gives it a
    /// normal force, else held.
    pub fn role(&self, k: usize, t_state: f64) -> ContactRole {
        let c = &self.current().contacts[k];
        if self.is_added(k) {
            return match self.trajectory(&c.name) {
                Some(tr) if tr.sample_at(t_state).active && !self.landed[k] => ContactRole::Swing,
                _ => ContactRole::Approach,
            };
        }
        match (c.mode, c.normal_force.is_some()) {
            (PlanContactMode::Sliding, _) => ContactRole::Sliding,
            (PlanContactMode::Fixed, true) => ContactRole::Regulated,
            (PlanContactMode::Fixed, false) => ContactRole::Held,
        }
    }

    /// The current state's trajectory for `contact`, if any.
    pub fn trajectory(&self, contact: &str) -> Option<&Trajectory> {
        self.current()
            .trajectories
            .iter()
            .find(|t| t.contact == contact)
    }

    /// Evaluates the current state's completion conditions at `time_s` with the measured normal
    /// forces (`normal_force_n(contact)`, N; `None` when unknown) and the estimated CoM
    /// (`com_world_m`, world, m), and moves to the next state when they all hold. A
    /// `normal_force_reached` or `com_in_region` condition that still fails after its
    /// `timeout_s` fails the plan.
    pub fn update(
        &mut self,
        time_s: f64,
        normal_force_n: impl Fn(&str) -> Option<f64>,
        com_world_m: Option<&Vector3<f64>>,
    ) -> &FsmStatus {
        if self.status != FsmStatus::Running {
            return &self.status;
        }
        let state = &self.states[self.current];
        let t = self.time_in_state_s(time_s);
        let mut done = true;
        for c in &state.completion {
            match c {
                Completion::TimeElapsed => done &= t >= state.duration_s,
                Completion::NormalForceReached {
                    contact,
                    target_n,
                    tolerance_n,
                    timeout_s,
                } => {
                    // A contact still swinging has not landed, whatever it measures (an
                    // impact's transient passes through the band).
                    let swinging = state
                        .contacts
                        .iter()
                        .position(|c| &c.name == contact)
                        .is_some_and(|k| self.role(k, t) == ContactRole::Swing);
                    let reached = !swinging
                        && normal_force_n(contact)
                            .is_some_and(|f| (f - target_n).abs() <= *tolerance_n);
                    if !reached && t > *timeout_s {
                        let measured = normal_force_n(contact)
                            .map_or("no measurement".to_owned(), |f| format!("{f:.2} N"));
                        self.status = FsmStatus::Failed {
                            state: state.name.clone(),
                            reason: format!(
                                "timeout: {contact} did not reach {target_n:.2} ± {tolerance_n:.2} N \
                                 within {timeout_s:.2} s ({measured})"
                            ),
                        };
                        return &self.status;
                    }
                    done &= reached;
                }
                Completion::ComInRegion {
                    min_world_m,
                    max_world_m,
                    hold_s,
                    timeout_s,
                } => {
                    let inside = com_world_m.is_some_and(|c| {
                        (0..3).all(|i| c[i] >= min_world_m[i] && c[i] <= max_world_m[i])
                    });
                    self.com_inside_since_s = if inside {
                        Some(self.com_inside_since_s.unwrap_or(time_s))
                    } else {
                        None
                    };
                    let held = self
                        .com_inside_since_s
                        .is_some_and(|since| time_s - since >= *hold_s);
                    if !held && t > *timeout_s {
                        let measured = com_world_m.map_or("no estimate".to_owned(), |c| {
                            format!("[{:.3}, {:.3}, {:.3}] m", c[0], c[1], c[2])
                        });
                        self.status = FsmStatus::Failed {
                            state: state.name.clone(),
                            reason: format!(
                                "timeout: the CoM did not hold its region [{:.3}, {:.3}, {:.3}]–\
                                 [{:.3}, {:.3}, {:.3}] m for {hold_s} s within {timeout_s} s \
                                 (at {measured})",
                                min_world_m[0],
                                min_world_m[1],
                                min_world_m[2],
                                max_world_m[0],
                                max_world_m[1],
                                max_world_m[2]
                            ),
                        };
                        return &self.status;
                    }
                    done &= held;
                }
            }
        }
        if done {
            self.com_inside_since_s = None;
            self.landed.iter_mut().for_each(|l| *l = false);
            if self.current + 1 < self.states.len() {
                self.current += 1;
                self.state_start_s = time_s;
            } else {
                self.status = FsmStatus::Completed;
            }
        }
        &self.status
    }

    /// Holds the current state's clock at 0 from `time_s` on (the state waits: nothing of it
    /// has started yet).
    pub fn hold_clock(&mut self, time_s: f64) {
        self.state_start_s = time_s;
    }

    /// The kind of the current state.
    pub fn kind(&self) -> StateKind {
        self.current().kind
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::plan::NormalForceTarget;

    fn example() -> planner::plan::LoadedPlan {
        let text = include_str!("../../../planner/src/plan/testdata/example.plan.json");
        planner::plan::parse_plan_json(text, std::path::Path::new("example.plan.json"))
            .expect("the example plan loads")
    }

    /// Index of the contact `name` in the runner's current state.
    fn contact_index(fsm: &PlanRunner, name: &str) -> usize {
        fsm.current()
            .contacts
            .iter()
            .position(|c| c.name == name)
            .unwrap()
    }

    #[test]
    fn states_run_in_order_on_time_and_force() {
        let plan = example().plan;
        let mut fsm = PlanRunner::new(&plan.states, 0.0);
        assert_eq!(fsm.current().name, "stand");
        // `stand` is time_elapsed (1 s).
        fsm.update(0.5, |_| None, None);
        assert_eq!(fsm.current_index(), 0);
        assert!((fsm.progress(0.5) - 0.5).abs() < 1e-12);
        fsm.update(1.0, |_| None, None);
        assert_eq!(fsm.current().name, "right_hand_to_board");
        // The hand is added by this state.
        let k = contact_index(&fsm, "RightHandPad");
        assert!(fsm.is_added(k) && !fsm.is_added(0));
        // Normal force not reached: running, then reached at 3 s into the state.
        fsm.update(2.0, |c| (c == "RightHandPad").then_some(2.0), None);
        assert_eq!(fsm.current_index(), 1);
        fsm.update(4.0, |c| (c == "RightHandPad").then_some(9.2), None);
        assert_eq!(fsm.current().name, "press_right_hand");
        // time_elapsed AND force: the force alone is not enough.
        fsm.update(4.5, |_| Some(15.0), None);
        assert_eq!(fsm.current().name, "press_right_hand");
        fsm.update(6.0, |_| Some(15.0), None);
        assert_eq!(fsm.current().name, "right_hand_to_sliding");
    }

    /// A landing: the hand's completion force measured mid-swing (an impact's transient) does
    /// not complete the state; once the hand has landed it approaches, and the same force
    /// completes it.
    #[test]
    fn a_swinging_contact_completes_only_once_it_has_landed() {
        let plan = example().plan;
        let mut fsm = PlanRunner::new(&plan.states, 0.0);
        fsm.update(1.0, |_| None, None);
        assert_eq!(fsm.current().name, "right_hand_to_board");
        let k = contact_index(&fsm, "RightHandPad");
        let target_n = fsm
            .current()
            .completion
            .iter()
            .find_map(|c| match c {
                Completion::NormalForceReached { target_n, .. } => Some(*target_n),
                _ => None,
            })
            .unwrap();
        let mid_s = 0.5 * fsm.trajectory("RightHandPad").unwrap().end_time_s();
        assert_eq!(fsm.role(k, mid_s), ContactRole::Swing);
        fsm.update(1.0 + mid_s, |_| Some(target_n), None);
        assert_eq!(fsm.current().name, "right_hand_to_board", "still swinging");
        fsm.note_landing(k);
        assert_eq!(fsm.role(k, mid_s), ContactRole::Approach);
        fsm.update(1.0 + mid_s + 0.005, |_| Some(target_n), None);
        assert_eq!(fsm.current().name, "press_right_hand");
    }

    /// The example's first state (`stand`, 1 s) asked also to hold its CoM in a 4 cm box for
    /// 1 s, failing after 5 s.
    fn com_region_runner() -> PlanRunner {
        let mut plan = example().plan;
        plan.states[0].completion.push(Completion::ComInRegion {
            min_world_m: [-0.02, -0.02, 0.70],
            max_world_m: [0.02, 0.02, 0.80],
            hold_s: 1.0,
            timeout_s: 5.0,
        });
        PlanRunner::new(&plan.states, 0.0)
    }

    #[test]
    fn a_com_region_completes_once_held_without_a_break() {
        let inside = Vector3::new(0.0, 0.0, 0.75);
        let short = Vector3::new(0.03, 0.0, 0.75);
        let mut fsm = com_region_runner();
        // Past the state's duration, but the CoM is 1 cm short of its box.
        for k in 0..=300 {
            fsm.update(k as f64 * 0.005, |_| None, Some(&short));
        }
        assert_eq!(fsm.current().name, "stand");
        // In from 1.5 s, out again at 2.0 s: the hold starts over.
        for k in 300..=400 {
            fsm.update(k as f64 * 0.005, |_| None, Some(&inside));
        }
        fsm.update(2.005, |_| None, Some(&short));
        fsm.update(2.01, |_| None, Some(&inside));
        fsm.update(3.0, |_| None, Some(&inside));
        assert_eq!(fsm.current().name, "stand", "held 0.99 s since 2.01 s");
        fsm.update(3.02, |_| None, Some(&inside));
        assert_eq!(fsm.current().name, "right_hand_to_board");
    }

    #[test]
    fn a_com_region_never_held_times_out_naming_the_region() {
        let mut fsm = com_region_runner();
        fsm.update(5.0, |_| None, Some(&Vector3::new(0.05, 0.0, 0.75)));
        assert_eq!(fsm.status(), &FsmStatus::Running);
        match fsm.update(5.01, |_| None, None) {
            FsmStatus::Failed { state, reason } => {
                assert_eq!(state, "stand");
                assert!(
                    reason.contains("CoM did not hold") && reason.contains("no estimate"),
                    "{reason}"
                );
            }
            s => panic!("{s:?}"),
        }
    }

    #[test]
    fn a_force_never_reached_times_out() {
        let plan = example().plan;
        let mut fsm = PlanRunner::new(&plan.states, 0.0);
        fsm.update(1.0, |_| None, None);
        // timeout_s = 5 s: still running at 5 s into the state, failed after.
        fsm.update(6.0, |_| Some(3.0), None);
        assert_eq!(fsm.status(), &FsmStatus::Running);
        match fsm.update(6.01, |_| Some(3.0), None) {
            FsmStatus::Failed { state, reason } => {
                assert_eq!(state, "right_hand_to_board");
                assert!(
                    reason.contains("RightHandPad") && reason.contains("3.00 N"),
                    "{reason}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_whole_example_completes_and_reports_removed_contacts() {
        let plan = example().plan;
        let mut fsm = PlanRunner::new(&plan.states, 0.0);
        let mut t = 0.0;
        let mut saw_removed = false;
        while fsm.status() == &FsmStatus::Running && t < 100.0 {
            t += 0.005;
            // Report every regulated force at its target.
            let targets: Vec<(String, f64)> = fsm
                .current()
                .completion
                .iter()
                .filter_map(|c| match c {
                    Completion::NormalForceReached {
                        contact, target_n, ..
                    } => Some((contact.clone(), *target_n)),
                    _ => None,
                })
                .collect();
            fsm.update(
                t,
                |c| targets.iter().find(|(n, _)| n == c).map(|(_, f)| *f),
                None,
            );
            if fsm.kind() == StateKind::RemoveContact {
                saw_removed |= fsm.removed().iter().any(|c| c.name == "RightHandPad");
            }
        }
        assert_eq!(fsm.status(), &FsmStatus::Completed);
        assert!(saw_removed);
        // Sum of the durations: 1 + 4(force at once) ... at least the time_elapsed states.
        let min: f64 = plan
            .states
            .iter()
            .filter(|s| s.completion.contains(&Completion::TimeElapsed))
            .map(|s| s.duration_s)
            .sum();
        assert!(t >= min - 0.01, "{t} < {min}");
    }

    #[test]
    fn force_targets_ramp() {
        let mut c = example().plan.states[0].contacts[0].clone();
        assert_eq!(normal_force_target_n(&c, 1.0), None);
        c.normal_force = Some(NormalForceTarget {
            target_n: 15.0,
            from_n: Some(10.0),
            ramp_duration_s: 2.0,
            tolerance_n: 1.0,
        });
        assert_eq!(normal_force_target_n(&c, 0.0), Some(10.0));
        assert_eq!(normal_force_target_n(&c, 1.0), Some(12.5));
        assert_eq!(normal_force_target_n(&c, 5.0), Some(15.0));
    }
}
