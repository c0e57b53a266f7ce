//! The transitions of the stance graph, each a short sequence of plan states: add a contact
//! (swing and landing at a candidate placement), remove one (unloading first), fixed→sliding,
//! slide, sliding→fixed (a slide move switches, ramps, slides and sticks), and the tasks' own
//! motions (wiping circles, straight slides, a CoM region).

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Point2, Translation3, UnitQuaternion, Vector2, Vector3};

use super::checks::{Blocked, Checker, StateSpec};
use super::node::{FreeLimb, Node, NodeContact};
use crate::plan::{Completion, NormalForceTarget, StateKind};
use crate::scenario::{Rotation, SlideFile, Surface, WipeCircleFile};
use crate::stance::NormalForceFile;
use crate::timing::{
    reach, reach_from_standoff, swing, time_path, ArcLengthPath, CirclePath, DurationGoal,
    LinePath, TimingOptions,
};

/// Smallest landing force of an auxiliary contact, N (the paper's hand landings).
const AUXILIARY_LANDING_FORCE_N: f64 = 10.0;

/// Directions tried for the centre of a wiping circle.
const CIRCLE_DIRECTIONS: usize = 8;

/// The path of a sliding contact.
#[derive(Clone, Debug)]
enum SlideShape {
    Line(LinePath),
    Circle(CirclePath),
}

/// A slide of one contact: its name, limb, normal force, path and duration goal.
type SlidePath = (String, String, f64, SlideShape, DurationGoal);

/// Approach distance of a landing along the surface normal (the part timed at the
/// placement's approach speed), m.
const APPROACH_DISTANCE_M: f64 = 0.03;

/// Stand-off of the third swing shape ([`reach_from_standoff`]), m: the limb lines up with
/// the target's normal this far from it before it comes down.
const STANDOFF_DISTANCE_M: f64 = 0.10;

/// `path` timed within `limits` (`planner::timing`) and sampled every `period_s`.
fn timed<P: ArcLengthPath + Clone>(
    name: &str,
    path: &P,
    limits: &crate::plan::MotionLimits,
    options: &TimingOptions,
    period_s: f64,
) -> Result<crate::plan::Trajectory, Blocked> {
    let blocked = |e: crate::timing::TimingError| Blocked {
        check: "timing",
        detail: format!("{name}: {e}"),
    };
    time_path(path, limits, options)
        .map_err(blocked)?
        .to_trajectory(name, period_s)
        .map_err(blocked)
}

fn timed_slide(
    name: &str,
    shape: &SlideShape,
    limits: &crate::plan::MotionLimits,
    goal: DurationGoal,
    period_s: f64,
) -> Result<crate::plan::Trajectory, Blocked> {
    let options = TimingOptions {
        duration: goal,
        approach_speed_mps: None,
    };
    match shape {
        SlideShape::Line(p) => timed(name, p, limits, &options, period_s),
        SlideShape::Circle(p) => timed(name, p, limits, &options, period_s),
    }
}

/// A move the search may try from a node.
#[derive(Clone, Debug)]
pub enum Move {
    /// Swing `limb` (free) to a placement on `surface` and land at `normal_force_n`.
    Add {
        limb: String,
        surface: usize,
        pose_world_patch: Isometry3<f64>,
        /// The landing force; `None`: an auxiliary contact (the default force, then free).
        normal_force_n: Option<f64>,
        duration_s: Option<f64>,
        /// Speed of the last centimetres along the normal, m/s.
        approach_speed_mps: Option<f64>,
    },
    /// Unload (if regulated) and release `limb`.
    Remove { limb: String },
    /// Slide `limb`'s contact on its surface to `target` (switch, ramp, slide, stick).
    SlideTo {
        limb: String,
        target: Isometry3<f64>,
        normal_force_n: f64,
        duration_s: Option<f64>,
    },
    /// The wiping circles of a step, together.
    Wipe(Vec<WipeCircleFile>),
    /// A straight slide task.
    Slide(SlideFile),
    /// Move the CoM into a box.
    ComRegion([f64; 3], [f64; 3]),
}

impl Move {
    pub fn label(&self, surfaces: &[Surface]) -> String {
        match self {
            Move::Add {
                limb,
                surface,
                pose_world_patch,
                ..
            } => {
                let p = pose_world_patch.translation.vector;
                format!(
                    "{limb} to {} at [{:.3}, {:.3}, {:.3}]",
                    surfaces[*surface].name, p.x, p.y, p.z
                )
            }
            Move::Remove { limb } => format!("release {limb}"),
            Move::SlideTo { limb, target, .. } => {
                let p = target.translation.vector;
                format!("slide {limb} to [{:.3}, {:.3}, {:.3}]", p.x, p.y, p.z)
            }
            Move::Wipe(w) => format!(
                "wipe with {}",
                w.iter()
                    .map(|w| w.limb.as_str())
                    .collect::<Vec<_>>()
                    .join(" and ")
            ),
            Move::Slide(s) => format!("slide {} by {:?} m", s.limb, s.displacement_local_m),
            Move::ComRegion(..) => "CoM into its region".to_owned(),
        }
    }
}

/// Builds and checks the states of moves; `step` names them.
pub struct MoveRunner<'c, 'a> {
    pub checker: &'c mut Checker<'a>,
    pub limb_surfaces: &'c std::collections::BTreeMap<String, (String, [f64; 2])>,
    /// The scenario's `limb_max_normal_force_n`: the upper bound of a placed limb's contacts.
    pub limb_max_normal_force_n: &'c std::collections::BTreeMap<String, f64>,
}

/// The result of a move: its states and the node after it.
pub struct MoveResult {
    pub node: Node,
    pub stance_checks: usize,
}

impl MoveRunner<'_, '_> {
    fn settings(&self) -> &super::settings::SearchSettings {
        self.checker.settings
    }

    /// Runs `spec` after `node`'s last state and appends it.
    fn push(
        &mut self,
        node: &mut Node,
        spec: StateSpec,
        checks: &mut usize,
    ) -> Result<(), Blocked> {
        // The limbs a removal just lifted are held by its own IK; any later state lets the IK
        // place them (the body moves on, a limb held in the world would soon be out of reach).
        let removal = spec.kind == StateKind::RemoveContact;
        let held: &[FreeLimb] = if removal { &node.free_limbs } else { &[] };
        let f = self
            .checker
            .finish(&node.contacts, node.com_world_m, held, spec)?;
        if !removal {
            node.free_limbs.clear();
        }
        *checks += f.stance_checks;
        node.contacts = f.contacts;
        node.com_world_m = f.com_world_m;
        node.q = f.q;
        node.states.push(f.state);
        Ok(())
    }

    fn ramp_spec(
        &self,
        node: &Node,
        name: String,
        targets: &[(String, f64)],
        tolerance_n: f64,
    ) -> Option<StateSpec> {
        let s = self.settings();
        // A ramp starts where the previous state left the force: its regulated target, else its
        // stored force (as `planner validate`'s continuity check), read before `held` drops the
        // regulation of a support.
        let start_n: Vec<(String, f64)> = node
            .contacts
            .iter()
            .map(|c| {
                let f = c.regulated.map_or(c.force_local_n[2], |t| t.target_n);
                (c.name.clone(), f)
            })
            .collect();
        let from_n = |c: &NodeContact| {
            start_n
                .iter()
                .find(|(n, _)| *n == c.name)
                .map_or(c.force_local_n[2], |(_, f)| *f)
        };
        let mut contacts = node.contacts.clone();
        contacts.iter_mut().for_each(Self::held);
        // Every force of the state ramps over the same duration: the settings' at least, longer
        // where a force changes faster than `max_force_rate_n_per_s`.
        let largest_change_n = contacts
            .iter()
            .filter_map(|c| {
                let (_, f) = targets.iter().find(|(n, _)| *n == c.name)?;
                Some((f - from_n(c)).abs())
            })
            .fold(0.0, f64::max);
        let duration_s = s
            .ramp_duration_s
            .max(largest_change_n / s.max_force_rate_n_per_s);
        let mut completion = vec![Completion::TimeElapsed];
        let mut changed = false;
        for c in contacts.iter_mut() {
            if let Some((_, f)) = targets.iter().find(|(n, _)| *n == c.name) {
                let from = from_n(c);
                if c.regulated.is_some_and(|t| (t.target_n - f).abs() < 1e-9) {
                    continue;
                }
                changed = true;
                c.regulated = Some(NormalForceTarget {
                    target_n: *f,
                    from_n: Some((from * 1e4).round() / 1e4),
                    ramp_duration_s: duration_s,
                    tolerance_n,
                });
                completion.push(Completion::NormalForceReached {
                    contact: c.name.clone(),
                    target_n: *f,
                    tolerance_n,
                    timeout_s: duration_s + 1.0,
                });
            }
        }
        changed.then_some(StateSpec {
            name,
            kind: StateKind::ForceRamp,
            contacts,
            trajectories: Vec::new(),
            duration_s,
            completion,
            added: None,
            com_box: None,
        })
    }

    /// Holds a regulated force at its target (no ramp) for the next state; a support contact
    /// (a foot: normal within 45° of up) or an auxiliary one is regulated only while it lands,
    /// ramps or slides, and is left to the balance's force distribution afterwards.
    fn held(c: &mut NodeContact) {
        let support =
            (c.pose_world_patch.rotation * Vector3::z()).z > std::f64::consts::FRAC_1_SQRT_2;
        if !c.sliding && (support || c.auxiliary) {
            c.regulated = None;
        }
        if let Some(t) = c.regulated.as_mut() {
            t.from_n = None;
            t.ramp_duration_s = 0.0;
        }
    }

    fn switch_spec(&self, node: &Node, name: String, limbs: &[&str], sliding: bool) -> StateSpec {
        let mut contacts = node.contacts.clone();
        for c in contacts.iter_mut() {
            // The mode first: a foot switched to sliding keeps the force it was ramped to.
            if limbs.contains(&c.limb.as_str()) {
                c.sliding = sliding;
            }
            Self::held(c);
        }
        StateSpec {
            name,
            kind: if sliding {
                StateKind::FixedToSliding
            } else {
                StateKind::SlidingToFixed
            },
            contacts,
            trajectories: Vec::new(),
            duration_s: self.settings().switch_duration_s,
            completion: vec![Completion::TimeElapsed],
            added: None,
            com_box: None,
        }
    }

    /// Runs `m` from `node` (a copy becomes the child).
    pub fn run(&mut self, node: &Node, m: &Move, step_name: &str) -> Result<MoveResult, Blocked> {
        let mut child = node.clone();
        child.states = Vec::new();
        let mut checks = 0;
        let surfaces = self.checker.surfaces;
        match m {
            Move::Add {
                limb,
                surface,
                pose_world_patch,
                normal_force_n,
                duration_s,
                approach_speed_mps,
            } => {
                let Some((name, half)) = self.limb_surfaces.get(limb) else {
                    return Err(Blocked {
                        check: "reachability",
                        detail: format!("{limb} has no robot contact surface (limb_surfaces)"),
                    });
                };
                // A limb the search released swings from where it was lifted to; a limb that
                // never touched anything, from its pose in the start posture (where the executor
                // holds it: from the last state's IK posture instead, the steep slope's hand
                // swing started 21–44 cm behind the robot, and the executor's move there shook
                // it off balance); otherwise from its posture's pose.
                let start = match (
                    node.free_limbs.iter().find(|l| l.limb == *limb),
                    node.idle_limbs.iter().find(|l| l.limb == *limb),
                ) {
                    (Some(l), _) | (None, Some(l)) => l.pose_world_patch,
                    (None, None) => self
                        .checker
                        .surface_pose(&node.q, name)
                        .unwrap_or(*pose_world_patch),
                };
                child.free_limbs.retain(|l| l.limb != *limb);
                child.idle_limbs.retain(|l| l.limb != *limb);
                let end = NodeContact::canonical_pose(pose_world_patch);
                let s = self.settings().clone();
                let new_contact = NodeContact {
                    name: name.clone(),
                    limb: limb.clone(),
                    surface: *surface,
                    pose_world_patch: end,
                    half_extents_m: *half,
                    friction: surfaces[*surface].friction,
                    bounds_n: self.limb_max_normal_force_n.get(limb).map(|&max_n| {
                        NormalForceFile {
                            min: 0.0,
                            max: Some(max_n),
                        }
                    }),
                    sliding: false,
                    regulated: None,
                    force_local_n: [0.0; 3],
                    auxiliary: normal_force_n.is_none(),
                };
                // An auxiliary contact (no force asked by the scenario) lands at the default
                // force; the balance distributes its force once it has landed.
                let normal_force_n = normal_force_n.unwrap_or(AUXILIARY_LANDING_FORCE_N);
                let normal_force_n = &normal_force_n;
                // Swing shapes (`planner::timing`), each tried when the one before's sweep
                // collides or validate's path check (the IK at every waypoint and between) does
                // not reach it: `swing` lifts off along the start patch's normal by the swing
                // height and lands along the surface's; `reach` goes straight to the approach
                // point above the target (a limb in free space); `reach_from_standoff` lines up
                // with the target's normal 10 cm out first; then the swing at half and at twice
                // its height. The last 3 cm of each are timed at the placement's approach speed.
                let options = TimingOptions {
                    duration: duration_s.map_or(DurationGoal::Fastest, DurationGoal::AtLeast),
                    approach_speed_mps: *approach_speed_mps,
                };
                let shapes = [
                    swing(&start, &end, s.swing_height_m, APPROACH_DISTANCE_M),
                    reach(&start, &end, APPROACH_DISTANCE_M),
                    reach_from_standoff(&start, &end, STANDOFF_DISTANCE_M, APPROACH_DISTANCE_M),
                    swing(&start, &end, 0.5 * s.swing_height_m, APPROACH_DISTANCE_M),
                    swing(&start, &end, 2.0 * s.swing_height_m, APPROACH_DISTANCE_M),
                ];
                let mut last = None;
                for shape in shapes {
                    let path = shape.map_err(|e| Blocked {
                        check: "timing",
                        detail: format!("{name}: {e}"),
                    })?;
                    let trajectory =
                        timed(name, &path, &s.swing_limits, &options, s.sample_period_s)?;
                    let duration = trajectory.waypoints.last().map_or(1.0, |w| w.time_s);
                    let mut contacts = node.contacts.clone();
                    contacts.iter_mut().for_each(Self::held);
                    // Regulated from first touch (the band's low end at 0 N) to the landing force.
                    let mut landing = new_contact.clone();
                    landing.regulated = Some(NormalForceTarget {
                        target_n: *normal_force_n,
                        from_n: Some(s.landing_tolerance_n),
                        ramp_duration_s: duration,
                        tolerance_n: s.landing_tolerance_n,
                    });
                    contacts.push(landing);
                    let spec = StateSpec {
                        name: format!("{step_name}_{limb}_to_{}", surfaces[*surface].name),
                        kind: StateKind::AddContact,
                        contacts,
                        trajectories: vec![trajectory],
                        duration_s: duration,
                        completion: vec![Completion::NormalForceReached {
                            contact: name.clone(),
                            target_n: *normal_force_n,
                            tolerance_n: s.landing_tolerance_n,
                            timeout_s: duration + 2.0,
                        }],
                        added: Some(name.clone()),
                        com_box: None,
                    };
                    match self.push(&mut child, spec, &mut checks) {
                        Ok(()) => {
                            last = None;
                            break;
                        }
                        Err(b) if b.check == "swing_collision" || b.check == "path" => {
                            last = Some(b)
                        }
                        Err(b) => return Err(b),
                    }
                }
                if let Some(b) = last {
                    return Err(b);
                }
            }
            Move::Remove { limb } => {
                let Some(c) = node.contact(limb).cloned() else {
                    return Err(Blocked {
                        check: "continuity",
                        detail: format!("{limb} is not in contact"),
                    });
                };
                if c.regulated.is_some() {
                    let release = self.settings().release_force_n;
                    if let Some(spec) = self.ramp_spec(
                        &child,
                        format!("{step_name}_unload_{limb}"),
                        &[(c.name.clone(), release)],
                        self.settings().landing_tolerance_n,
                    ) {
                        self.push(&mut child, spec, &mut checks)?;
                    }
                }
                let mut contacts: Vec<NodeContact> = child
                    .contacts
                    .iter()
                    .filter(|x| x.limb != *limb)
                    .cloned()
                    .collect();
                contacts.iter_mut().for_each(Self::held);
                // Lifted off along the surface's normal (the patch's z) and held there.
                let mut lifted = c.pose_world_patch;
                lifted.translation.vector +=
                    lifted.rotation * Vector3::z() * self.settings().release_lift_m;
                child.free_limbs.push(FreeLimb {
                    limb: limb.clone(),
                    surface_name: c.name.clone(),
                    pose_world_patch: lifted,
                });
                let spec = StateSpec {
                    name: format!("{step_name}_release_{limb}"),
                    kind: StateKind::RemoveContact,
                    contacts,
                    trajectories: Vec::new(),
                    duration_s: self.settings().switch_duration_s,
                    completion: vec![Completion::TimeElapsed],
                    added: None,
                    com_box: None,
                };
                self.push(&mut child, spec, &mut checks)?;
            }
            Move::SlideTo {
                limb,
                target,
                normal_force_n,
                duration_s,
            } => {
                let Some(c) = node.contact(limb).cloned() else {
                    return Err(Blocked {
                        check: "continuity",
                        detail: format!("{limb} is not in contact"),
                    });
                };
                let start = c.pose_world_patch;
                let end = NodeContact::canonical_pose(target);
                let line = LinePath::new(&start, &end).map_err(|e| Blocked {
                    check: "timing",
                    detail: format!("{}: {e}", c.name),
                })?;
                self.slide_sequence(
                    &mut child,
                    &[(
                        c.name.clone(),
                        limb.clone(),
                        *normal_force_n,
                        SlideShape::Line(line),
                        duration_s.map_or(DurationGoal::Fastest, DurationGoal::AtLeast),
                    )],
                    step_name,
                    &mut checks,
                )?;
            }
            Move::Slide(task) => {
                let Some(c) = node.contact(&task.limb).cloned() else {
                    return Err(Blocked {
                        check: "continuity",
                        detail: format!("{} must be in contact to slide", task.limb),
                    });
                };
                let start = c.pose_world_patch;
                let d = start.rotation
                    * Vector3::new(
                        task.displacement_local_m[0],
                        task.displacement_local_m[1],
                        0.0,
                    );
                let end = Isometry3::from_parts(
                    Translation3::from(start.translation.vector + d),
                    start.rotation,
                );
                let line = LinePath::new(&start, &end).map_err(|e| Blocked {
                    check: "timing",
                    detail: format!("{}: {e}", c.name),
                })?;
                self.slide_sequence(
                    &mut child,
                    &[(
                        c.name.clone(),
                        task.limb.clone(),
                        task.normal_force_n,
                        SlideShape::Line(line),
                        DurationGoal::Exactly(task.duration_s),
                    )],
                    step_name,
                    &mut checks,
                )?;
            }
            Move::Wipe(wipes) => {
                // The circles' centres: the same direction from each placement, the first of
                // 8 (from the patch's −x) for which every check passes.
                let mut last = None;
                for direction in 0..CIRCLE_DIRECTIONS {
                    let mut paths: Vec<SlidePath> = Vec::new();
                    let mut fits = true;
                    for w in wipes {
                        let Some(c) = node.contact(&w.limb).cloned() else {
                            return Err(Blocked {
                                check: "continuity",
                                detail: format!("{} must be on {} to wipe", w.limb, w.surface),
                            });
                        };
                        let surface = &surfaces[c.surface];
                        let Some(path) = circle_on(surface, &c, w, direction) else {
                            fits = false;
                            last = Some(Blocked {
                                check: "on_surface",
                                detail: format!(
                                    "no circle of radius {} m through {}'s placement fits on {}",
                                    w.radius_m, c.name, surface.name
                                ),
                            });
                            break;
                        };
                        paths.push((
                            c.name.clone(),
                            w.limb.clone(),
                            w.normal_force_n,
                            SlideShape::Circle(path),
                            DurationGoal::Exactly(w.period_s * w.turns as f64),
                        ));
                    }
                    if !fits {
                        continue;
                    }
                    let mut attempt = child.clone();
                    let mut attempt_checks = 0;
                    match self.slide_sequence(&mut attempt, &paths, step_name, &mut attempt_checks)
                    {
                        Ok(()) => {
                            checks += attempt_checks;
                            child = attempt;
                            last = None;
                            break;
                        }
                        Err(b) => {
                            checks += attempt_checks;
                            last = Some(b);
                        }
                    }
                }
                if let Some(b) = last {
                    return Err(b);
                }
            }
            Move::ComRegion(min, max) => {
                let mut contacts = node.contacts.clone();
                contacts.iter_mut().for_each(Self::held);
                let s = self.settings();
                let spec = StateSpec {
                    name: format!("{step_name}_com_to_region"),
                    kind: StateKind::Hold,
                    contacts,
                    trajectories: Vec::new(),
                    duration_s: s.ramp_duration_s,
                    completion: vec![
                        Completion::TimeElapsed,
                        Completion::ComInRegion {
                            min_world_m: *min,
                            max_world_m: *max,
                            hold_s: s.com_region_hold_s,
                            timeout_s: s.com_region_timeout_s,
                        },
                    ],
                    added: None,
                    com_box: Some(inset_box(min, max, s.com_region_inset_m)),
                };
                self.push(&mut child, spec, &mut checks)?;
            }
        }
        Ok(MoveResult {
            node: child,
            stance_checks: checks,
        })
    }

    /// Ramp to the sliding forces, fixed→sliding, slide along the paths together, sliding→fixed.
    #[allow(clippy::type_complexity)]
    fn slide_sequence(
        &mut self,
        node: &mut Node,
        paths: &[SlidePath],
        step_name: &str,
        checks: &mut usize,
    ) -> Result<(), Blocked> {
        let s = self.settings().clone();
        let limbs: Vec<&str> = paths.iter().map(|p| p.1.as_str()).collect();
        let forces: Vec<(String, f64)> = paths.iter().map(|p| (p.0.clone(), p.2)).collect();
        let tag = limbs.join("_and_");
        let tolerance = s.force_tolerance_n;
        if let Some(spec) =
            self.ramp_spec(node, format!("{step_name}_load_{tag}"), &forces, tolerance)
        {
            self.push(node, spec, checks)?;
        }
        let spec = self.switch_spec(node, format!("{step_name}_{tag}_to_sliding"), &limbs, true);
        self.push(node, spec, checks)?;
        let mut trajectories = Vec::new();
        for (name, _, _, shape, goal) in paths {
            trajectories.push(timed_slide(
                name,
                shape,
                &s.slide_limits,
                *goal,
                s.sample_period_s,
            )?);
        }
        // Together: every trajectory lasts the longest one's duration (the shorter ones re-timed
        // to it).
        let end_time = |t: &crate::plan::Trajectory| t.waypoints.last().map_or(0.0, |w| w.time_s);
        let duration = trajectories.iter().map(end_time).fold(0.0, f64::max);
        for (k, (name, _, _, shape, _)) in paths.iter().enumerate() {
            if end_time(&trajectories[k]) < duration - 1e-9 {
                trajectories[k] = timed_slide(
                    name,
                    shape,
                    &s.slide_limits,
                    DurationGoal::Exactly(duration),
                    s.sample_period_s,
                )?;
            }
        }
        let duration = trajectories.iter().map(end_time).fold(0.0, f64::max);
        let ends: Vec<(String, Isometry3<f64>)> = trajectories
            .iter()
            .filter_map(|t| {
                t.waypoints.last().map(|w| {
                    (
                        t.contact.clone(),
                        crate::plan::pose_from_file(w.position_world_m, w.rpy_world_rad),
                    )
                })
            })
            .collect();
        // Every sample of a sliding contact must stay on its surface.
        for t in &trajectories {
            let Some(c) = node.contacts.iter().find(|c| c.name == t.contact) else {
                continue;
            };
            let surface = &self.checker.surfaces[c.surface];
            for w in &t.waypoints {
                let pose = crate::plan::pose_from_file(w.position_world_m, w.rpy_world_rad);
                surface
                    .check_patch(&pose, c.half_extents_m)
                    .map_err(|off| Blocked {
                        check: "on_surface",
                        detail: format!(
                            "{} slides off {} at t = {:.2} s: {off}",
                            c.name, surface.name, w.time_s
                        ),
                    })?;
            }
        }
        let mut contacts = node.contacts.clone();
        for c in contacts.iter_mut() {
            Self::held(c);
            if let Some((_, end)) = ends.iter().find(|(n, _)| *n == c.name) {
                c.pose_world_patch = NodeContact::canonical_pose(end);
            }
        }
        let spec = StateSpec {
            name: format!("{step_name}_slide_{tag}"),
            kind: StateKind::Slide,
            contacts,
            trajectories,
            duration_s: duration,
            completion: vec![Completion::TimeElapsed],
            added: None,
            com_box: None,
        };
        self.push(node, spec, checks)?;
        let spec = self.switch_spec(node, format!("{step_name}_{tag}_to_fixed"), &limbs, false);
        self.push(node, spec, checks)?;
        Ok(())
    }
}

/// The circle a wipe follows from the contact's placement: starting there, in the contact's
/// plane, its centre in direction number `direction` of [`CIRCLE_DIRECTIONS`] (from −x of the
/// patch), if every point keeps the patch on the surface.
fn circle_on(
    surface: &Surface,
    c: &NodeContact,
    w: &WipeCircleFile,
    direction: usize,
) -> Option<CirclePath> {
    let start = c.pose_world_patch;
    let rotation = match w.direction {
        Rotation::CounterClockwise => crate::timing::Rotation::CounterClockwise,
        Rotation::Clockwise => crate::timing::Rotation::Clockwise,
    };
    let sign = rotation.sign();
    let turns = w.turns as f64;
    let r = w.radius_m;
    let phi = PI + TAU * direction as f64 / CIRCLE_DIRECTIONS as f64;
    // Centre at r·(cos φ, sin φ) in the patch plane; the start at angle φ + π from it.
    let centre = Point2::new(r * phi.cos(), r * phi.sin());
    let a0 = phi + PI;
    let at = |u: f64| {
        let a = a0 + sign * TAU * turns * u;
        let local = centre.coords + Vector2::new(r * a.cos(), r * a.sin());
        Isometry3::from_parts(
            Translation3::from(start * nalgebra::Point3::new(local.x, local.y, 0.0)),
            start.rotation,
        )
    };
    let fits = (0..=64).all(|i| {
        surface
            .check_patch(&at(i as f64 / 64.0), c.half_extents_m)
            .is_ok()
    });
    if !fits {
        return None;
    }
    let centre_world = Isometry3::from_parts(
        Translation3::from(start * nalgebra::Point3::new(centre.x, centre.y, 0.0)),
        start.rotation,
    );
    CirclePath::new(&centre_world, r, a0, turns, rotation).ok()
}

/// Candidate placements of a patch with `half_extents` on `surface`, near `desired` (world):
/// the desired point projected on the plane and pulled inside the outline, then points around
/// it at `spread` (deterministic order), orientation `rotation` (about the surface normal).
pub fn candidates_on(
    surface: &Surface,
    desired: &Vector3<f64>,
    yaw_surface_rad: f64,
    half_extents: [f64; 2],
    spread_m: f64,
    count: usize,
) -> Vec<Isometry3<f64>> {
    let rotation = surface.pose_world_surface.rotation
        * UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_surface_rad);
    let local = surface.pose_world_surface.inverse() * nalgebra::Point3::from(*desired);
    let base = Vector2::new(local.x, local.y);
    let offsets = [
        Vector2::new(0.0, 0.0),
        Vector2::new(-1.0, 0.0),
        Vector2::new(0.0, 1.0),
        Vector2::new(0.0, -1.0),
        Vector2::new(1.0, 0.0),
    ];
    let mut out: Vec<Isometry3<f64>> = Vec::new();
    for o in offsets.iter() {
        if out.len() >= count {
            break;
        }
        let mut p = base + o * spread_m;
        // Pull towards the surface frame's origin until the patch fits (≤ 20 halvings).
        let mut fits = None;
        for _ in 0..20 {
            let pose = Isometry3::from_parts(
                Translation3::from(
                    surface.pose_world_surface * nalgebra::Point3::new(p.x, p.y, 0.0),
                ),
                rotation,
            );
            if surface.check_patch(&pose, half_extents).is_ok() {
                fits = Some(pose);
                break;
            }
            p *= 0.8;
        }
        if let Some(pose) = fits {
            let dup = out
                .iter()
                .any(|q| (q.translation.vector - pose.translation.vector).norm() < 0.01);
            if !dup {
                out.push(pose);
            }
        }
    }
    out
}

/// The box `[min, max]` shrunk by `inset` on every side, an axis no further than to its centre.
fn inset_box(min: &[f64; 3], max: &[f64; 3], inset: f64) -> ([f64; 3], [f64; 3]) {
    let mut lo = *min;
    let mut hi = *max;
    for i in 0..3 {
        let d = inset.min(0.5 * (max[i] - min[i]).max(0.0));
        lo[i] += d;
        hi[i] -= d;
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{SurfaceFile, SurfaceShapeFile};

    #[test]
    fn a_com_box_is_inset_on_every_side_but_never_past_its_centre() {
        let (lo, hi) = inset_box(&[0.0, -0.1, 0.5], &[0.3, 0.1, 0.505], 0.01);
        let near = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12);
        assert!(near(lo, [0.01, -0.09, 0.5025]), "{lo:?}");
        assert!(near(hi, [0.29, 0.09, 0.5025]), "{hi:?}");
    }

    fn wall() -> Surface {
        SurfaceFile {
            name: "wall".into(),
            position_world_m: [0.45, 0.35, 1.0],
            rpy_world_rad: [0.0, -std::f64::consts::FRAC_PI_2, 0.0],
            shape: SurfaceShapeFile::Rectangle {
                half_extents_m: [0.3, 0.2],
            },
            friction: 0.5,
            limbs: vec!["left_hand".into()],
        }
        .to_surface()
        .unwrap()
    }

    fn contact_at(pose: Isometry3<f64>) -> NodeContact {
        NodeContact {
            name: "LeftHandBlock".into(),
            limb: "left_hand".into(),
            surface: 0,
            pose_world_patch: pose,
            half_extents_m: [0.0375, 0.0375],
            friction: 0.5,
            bounds_n: None,
            sliding: false,
            regulated: None,
            force_local_n: [0.0; 3],
            auxiliary: false,
        }
    }

    #[test]
    fn candidates_lie_on_the_surface_even_when_the_desired_point_is_off_it() {
        let s = wall();
        // 1 m above the wall's top edge and 0.2 m in front of it.
        let desired = Vector3::new(0.25, 0.35, 2.3);
        let c = candidates_on(&s, &desired, 0.0, [0.1, 0.05], 0.15, 3);
        assert_eq!(c.len(), 3);
        for pose in &c {
            assert!(s.check_patch(pose, [0.1, 0.05]).is_ok());
        }
        // Deterministic: the same call gives the same candidates.
        assert_eq!(c, candidates_on(&s, &desired, 0.0, [0.1, 0.05], 0.15, 3));
    }

    #[test]
    fn a_wiping_circle_starts_at_the_contact_and_stays_on_the_surface() {
        let s = wall();
        let start = s.pose_world_surface * Isometry3::translation(0.1, 0.0, 0.0);
        let c = contact_at(start);
        let w = WipeCircleFile {
            limb: "left_hand".into(),
            surface: "wall".into(),
            radius_m: 0.08,
            normal_force_n: 15.0,
            period_s: 12.0,
            turns: 1,
            direction: Rotation::CounterClockwise,
        };
        let circle = circle_on(&s, &c, &w, 0).expect("fits");
        assert!((circle.length_m() - TAU * 0.08).abs() < 1e-9);
        let p0 = circle.pose_at(0.0);
        assert!((p0.translation.vector - start.translation.vector).norm() < 1e-9);
        let n = 200;
        for k in 0..=n {
            let pose = circle.pose_at(circle.length_m() * k as f64 / n as f64);
            assert!(s.check_patch(&pose, c.half_extents_m).is_ok(), "k = {k}");
            // Every point is 8 cm from the centre, in the wall's plane.
            let local = s.pose_world_surface.inverse() * pose;
            assert!(local.translation.vector.z.abs() < 1e-9);
        }
        // Counter-clockwise seen from the normal: the first move turns left of the radius.
        let a = s.pose_world_surface.inverse() * circle.pose_at(0.0);
        let b = s.pose_world_surface.inverse() * circle.pose_at(0.01);
        let centre = Vector2::new(0.1 - 0.08, 0.0);
        let ra = a.translation.vector.xy() - centre;
        let rb = b.translation.vector.xy() - centre;
        assert!(ra.perp(&rb) > 0.0, "{ra} → {rb}");
        // Near the edge the circle does not fit in the first direction but in another.
        let edge = contact_at(s.pose_world_surface * Isometry3::translation(-0.2, 0.0, 0.0));
        assert!(circle_on(&s, &edge, &w, 0).is_none());
        assert!((0..CIRCLE_DIRECTIONS).any(|d| circle_on(&s, &edge, &w, d).is_some()));
    }
}
