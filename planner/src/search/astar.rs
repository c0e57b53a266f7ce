//! Best-first (A*) search over stances: expands the node of least `moves + h`, where `h` counts
//! the goal tasks left plus, for each placement of the current step, the distance of its limb to
//! its target in units of the longest step. Deterministic: ties go to the older node, moves are
//! generated in scenario order, and only the budget cut-off looks at the clock.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, BinaryHeap};
use std::time::Instant;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::checks::{Blocked, Checker, StateSpec};
use super::lazy::LazyKeys;
use super::moves::{candidates_on, Move, MoveRunner};
use super::node::{FreeLimb, Node, NodeContact};
use super::settings::SearchSettings;
use crate::plan::{Completion, PlanState, StateKind};
use crate::scenario::{Scenario, TaskFile};

/// Auxiliary placements farther than this from the point they aim at are not tried, m.
const AUXILIARY_REACH_M: f64 = 0.5;
/// A placement counts as a support (step-length limited) when its normal is within 45° of up.
const SUPPORT_NORMAL_Z: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Counters of one search.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SearchStats {
    pub nodes_expanded: usize,
    pub moves_tried: usize,
    pub moves_blocked: usize,
    /// Chebyshev QPs solved.
    pub stance_checks: usize,
    /// Nodes generated without the `path` check whose move failed a check when run again with
    /// every check before their expansion ([`super::lazy`]).
    pub nodes_rejected: usize,
    pub elapsed_s: f64,
}

/// The deepest stance reached when no plan was found, and what blocked each move from it.
#[derive(Clone, Debug, PartialEq)]
pub struct NoPlan {
    /// Why the search stopped: the graph was exhausted, or a budget ran out.
    pub reason: String,
    /// Goal step the deepest node was working on, and its name.
    pub step: usize,
    pub step_name: String,
    /// The moves that led to it.
    pub path: Vec<String>,
    /// The contacts of the deepest stance (`name on surface`).
    pub contacts: Vec<String>,
    /// Each move tried from it and the check that blocked it.
    pub blocked: Vec<(String, Blocked)>,
}

/// The result of a search.
pub enum SearchResult {
    Found(Vec<PlanState>),
    NoPlan(NoPlan),
}

/// The search over one scenario.
pub struct Search<'c, 'a> {
    pub scenario: &'c Scenario,
    pub settings: &'c SearchSettings,
    pub runner: MoveRunner<'c, 'a>,
    pub stats: SearchStats,
    /// Progress lines on stderr every this many expansions (0: silent).
    pub progress_every: usize,
    /// Generate nodes without the `path` check and verify them when popped ([`super::lazy`]);
    /// `false`: every check at generation (the eager search, kept to test that both emit the
    /// same plans).
    pub lazy: bool,
}

struct Entry {
    f: i64,
    seq: usize,
    node: usize,
}

impl PartialEq for Entry {
    fn eq(&self, o: &Self) -> bool {
        self.f == o.f && self.seq == o.seq
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        // BinaryHeap pops the largest: least f first, then the oldest.
        (Reverse(self.f), Reverse(self.seq)).cmp(&(Reverse(o.f), Reverse(o.seq)))
    }
}

impl<'a> Search<'_, 'a> {
    fn checker(&mut self) -> &mut Checker<'a> {
        self.runner.checker
    }

    fn goal_pose(&self, p: &crate::scenario::PlacementFile) -> Option<(usize, Isometry3<f64>)> {
        let s = self
            .scenario
            .surfaces
            .iter()
            .position(|s| s.name == p.surface)?;
        let surface = &self.scenario.surfaces[s];
        Some((
            s,
            Isometry3::from_parts(
                Translation3::from(Vector3::from(p.position_world_m)),
                surface.pose_world_surface.rotation
                    * UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw_surface_rad),
            ),
        ))
    }

    /// Where `limb` is: its contact, or its robot surface in the node's posture.
    fn limb_pose(&mut self, node: &Node, limb: &str) -> Option<Isometry3<f64>> {
        if let Some(c) = node.contact(limb) {
            return Some(c.pose_world_patch);
        }
        let name = self.runner.limb_surfaces.get(limb)?.0.clone();
        let q = node.q.clone();
        self.checker().surface_pose(&q, &name)
    }

    fn tasks(&self, step: usize) -> &[TaskFile] {
        self.scenario
            .file
            .goal
            .get(step)
            .map_or(&[], |g| g.tasks.as_slice())
    }

    /// Marks the tasks a node's stance satisfies; advances through completed steps.
    fn settle(&self, node: &mut Node) {
        loop {
            let tasks = self.tasks(node.step);
            if tasks.is_empty() {
                return;
            }
            for (i, t) in tasks.iter().enumerate() {
                let ok = match t {
                    TaskFile::Place(p) => self.goal_pose(p).is_some_and(|(s, pose)| {
                        node.contact(&p.limb).is_some_and(|c| {
                            c.surface == s
                                && !c.sliding
                                && (c.pose_world_patch.translation.vector - pose.translation.vector)
                                    .norm()
                                    <= p.tolerance_m + 1e-3
                        })
                    }),
                    TaskFile::Release { limb } => node.contact(limb).is_none(),
                    _ => false,
                };
                if ok {
                    node.done |= 1 << i;
                }
            }
            if node.done.count_ones() as usize == tasks.len() {
                node.step += 1;
                node.done = 0;
            } else {
                return;
            }
        }
    }

    /// Moves still needed, estimated: one per task left in this and later steps, plus, for a
    /// support placement of this step (a foot), its distance / `max_step_m` (the steps or
    /// slides it takes). A hand reaches any placement in one move, so its distance does not
    /// count: counting it made finishing a step raise `h` (the next step's hands came into
    /// the sum), and the search preferred auxiliary hand placements to the step itself.
    fn heuristic(&mut self, node: &Node) -> f64 {
        let mut h = 0.0;
        let goal = &self.scenario.file.goal;
        for (step, g) in goal.iter().enumerate().skip(node.step) {
            for (i, t) in g.tasks.iter().enumerate() {
                if step == node.step && node.done & (1 << i) != 0 {
                    continue;
                }
                let mut moves = 1.0;
                if step == node.step {
                    if let TaskFile::Place(p) = t {
                        if let (Some((_, target)), Some(at)) =
                            (self.goal_pose(p), self.limb_pose(node, &p.limb))
                        {
                            if (target.rotation * Vector3::z()).z > SUPPORT_NORMAL_Z {
                                let d = (target.translation.vector - at.translation.vector).norm();
                                moves += (d - p.tolerance_m).max(0.0) / self.settings.max_step_m;
                            }
                        }
                    }
                }
                h += moves;
            }
        }
        h
    }

    /// The moves to try from `node`, in a fixed order: the current step's tasks, then
    /// auxiliary contacts (free limbs onto allowed surfaces), then auxiliary releases.
    fn moves(&mut self, node: &Node) -> Vec<(Move, u64)> {
        let tasks = self.tasks(node.step).to_vec();
        let mut out: Vec<(Move, u64)> = Vec::new();
        let mut task_limbs: BTreeSet<String> = BTreeSet::new();
        let max_step = self.settings.max_step_m;
        let count = self.settings.candidates_per_surface;
        let mut wipes = Vec::new();
        let mut toward: Option<Vector3<f64>> = None;
        for (i, t) in tasks.iter().enumerate() {
            if let Some(l) = t.limb() {
                task_limbs.insert(l.to_owned());
            }
            if node.done & (1 << i) != 0 {
                continue;
            }
            match t {
                TaskFile::Place(p) => {
                    let Some((s, target)) = self.goal_pose(p) else {
                        continue;
                    };
                    toward.get_or_insert(target.translation.vector);
                    let support = (target.rotation * Vector3::z()).z > SUPPORT_NORMAL_Z;
                    let at = self.limb_pose(node, &p.limb);
                    let (dist, from) = match at {
                        Some(a) => ((target.translation.vector - a.translation.vector).norm(), a),
                        None => (0.0, target),
                    };
                    let reach = !support || dist <= max_step + p.tolerance_m;
                    if let Some(c) = node.contact(&p.limb).cloned() {
                        if c.surface == s {
                            let goal = if reach {
                                target
                            } else {
                                let f = max_step / dist;
                                Isometry3::from_parts(
                                    Translation3::from(
                                        from.translation.vector.lerp(&target.translation.vector, f),
                                    ),
                                    target.rotation,
                                )
                            };
                            out.push((
                                Move::SlideTo {
                                    limb: p.limb.clone(),
                                    target: goal,
                                    normal_force_n: (self.settings.auxiliary_slide_force_fraction
                                        * self.scenario.start.weight_n())
                                    .max(p.normal_force_n),
                                    duration_s: None,
                                },
                                0,
                            ));
                        }
                        out.push((
                            Move::Remove {
                                limb: p.limb.clone(),
                            },
                            0,
                        ));
                        continue;
                    }
                    let Some((_, half)) = self.runner.limb_surfaces.get(&p.limb).cloned() else {
                        continue;
                    };
                    let mut poses: Vec<(usize, Isometry3<f64>)> = Vec::new();
                    if reach {
                        let spread = p.tolerance_m;
                        let n = if spread > 0.0 { count } else { 1 };
                        for pose in candidates_on(
                            &self.scenario.surfaces[s],
                            &target.translation.vector,
                            p.yaw_surface_rad,
                            half,
                            spread,
                            n,
                        ) {
                            poses.push((s, pose));
                        }
                    } else {
                        let f = max_step / dist;
                        let desired = from.translation.vector.lerp(&target.translation.vector, f);
                        for (k, surface) in self.scenario.surfaces.iter().enumerate() {
                            if !surface.allows(&p.limb) {
                                continue;
                            }
                            for pose in candidates_on(surface, &desired, 0.0, half, 0.05, count) {
                                let pose = if k == s {
                                    Isometry3::from_parts(pose.translation, target.rotation)
                                } else {
                                    pose
                                };
                                poses.push((k, pose));
                            }
                        }
                    }
                    for (k, pose) in poses {
                        out.push((
                            Move::Add {
                                limb: p.limb.clone(),
                                surface: k,
                                pose_world_patch: pose,
                                normal_force_n: Some(p.normal_force_n),
                                duration_s: if reach { p.duration_s } else { None },
                                approach_speed_mps: p.approach_speed_mps,
                            },
                            0,
                        ));
                    }
                }
                TaskFile::Release { limb } => {
                    out.push((Move::Remove { limb: limb.clone() }, 0));
                }
                TaskFile::WipeCircle(w) => wipes.push((i, w.clone())),
                TaskFile::Slide(s) => out.push((Move::Slide(s.clone()), 1 << i)),
                TaskFile::ComRegion {
                    min_world_m,
                    max_world_m,
                } => {
                    toward.get_or_insert(
                        (Vector3::from(*min_world_m) + Vector3::from(*max_world_m)) / 2.0,
                    );
                    out.push((Move::ComRegion(*min_world_m, *max_world_m), 1 << i));
                }
                TaskFile::Stance { .. } => {}
            }
        }
        if !wipes.is_empty() {
            let mask = wipes.iter().fold(0u64, |m, (i, _)| m | (1 << i));
            out.push((
                Move::Wipe(wipes.into_iter().map(|(_, w)| w).collect()),
                mask,
            ));
        }
        // Auxiliary contacts: a free limb that no task of this step moves, on each surface it
        // may touch, near the CoM (raised 0.2 m, 0.2 m ahead towards the goal), within reach.
        let com = Vector3::from(node.com_world_m);
        let ahead = toward.map_or(Vector3::zeros(), |t| {
            let mut d = t - com;
            d.z = 0.0;
            d.try_normalize(1e-9).map_or(Vector3::zeros(), |d| d * 0.2)
        });
        let desired = com + Vector3::new(0.0, 0.0, 0.2) + ahead;
        let limbs: Vec<(String, [f64; 2])> = self
            .runner
            .limb_surfaces
            .iter()
            .map(|(l, (_, h))| (l.clone(), *h))
            .collect();
        for (limb, half) in &limbs {
            if task_limbs.contains(limb) {
                continue;
            }
            match node.contact(limb) {
                None => {
                    for (k, surface) in self.scenario.surfaces.iter().enumerate() {
                        if !surface.allows(limb) {
                            continue;
                        }
                        // Within an arm's length of the desired point (a floor is not).
                        let near = |pose: &Isometry3<f64>| {
                            (pose.translation.vector - desired).norm() <= AUXILIARY_REACH_M
                        };
                        for pose in candidates_on(surface, &desired, 0.0, *half, 0.15, count)
                            .into_iter()
                            .filter(near)
                        {
                            out.push((
                                Move::Add {
                                    limb: limb.clone(),
                                    surface: k,
                                    pose_world_patch: pose,
                                    normal_force_n: None,
                                    duration_s: None,
                                    approach_speed_mps: None,
                                },
                                0,
                            ));
                        }
                    }
                }
                // An auxiliary hand follows the body along its surface (feet move by tasks).
                Some(c) if (c.pose_world_patch.rotation * Vector3::z()).z <= SUPPORT_NORMAL_Z => {
                    let c = c.clone();
                    let surface = &self.scenario.surfaces[c.surface];
                    if let Some(pose) = candidates_on(surface, &desired, 0.0, *half, 0.0, 1).first()
                    {
                        let pose =
                            Isometry3::from_parts(pose.translation, c.pose_world_patch.rotation);
                        if (pose.translation.vector - c.pose_world_patch.translation.vector).norm()
                            > 0.05
                        {
                            out.push((
                                Move::SlideTo {
                                    limb: limb.clone(),
                                    target: pose,
                                    // Slides at the force it holds.
                                    normal_force_n: c
                                        .regulated
                                        .map_or(c.force_local_n[2], |t| t.target_n)
                                        .max(1.0),
                                    duration_s: None,
                                },
                                0,
                            ));
                        }
                    }
                    out.push((Move::Remove { limb: limb.clone() }, 0));
                }
                Some(_) => out.push((Move::Remove { limb: limb.clone() }, 0)),
            }
        }
        out
    }

    /// The start node: the scenario's start stance held.
    pub fn start(&mut self, contacts: Vec<NodeContact>) -> Result<Node, Blocked> {
        let com = self.scenario.start.com().target_world();
        let spec = StateSpec {
            name: "start".to_owned(),
            kind: StateKind::Hold,
            contacts: contacts.clone(),
            trajectories: Vec::new(),
            duration_s: self.settings.switch_duration_s,
            completion: vec![Completion::TimeElapsed],
            added: None,
            com_box: None,
        };
        let f = self
            .runner
            .checker
            .finish(&contacts, com.coords.into(), &[], spec)?;
        self.stats.stance_checks += f.stance_checks;
        let mut idle_limbs = Vec::new();
        for (limb, (surface_name, _)) in self.runner.limb_surfaces.iter() {
            if f.contacts.iter().any(|c| &c.limb == limb) {
                continue;
            }
            if let Some(pose_world_patch) = self.runner.checker.surface_pose(&f.q, surface_name) {
                idle_limbs.push(FreeLimb {
                    limb: limb.clone(),
                    surface_name: surface_name.clone(),
                    pose_world_patch,
                });
            }
        }
        let mut node = Node {
            contacts: f.contacts,
            com_world_m: f.com_world_m,
            q: f.q,
            free_limbs: Vec::new(),
            idle_limbs,
            step: 0,
            done: 0,
            states: vec![f.state],
            parent: None,
            moves: 0,
            label: "start".to_owned(),
            unverified: None,
        };
        self.settle(&mut node);
        Ok(node)
    }

    /// `moves + w h` of `node`, scaled to an integer (the open list's order), and `h`.
    fn priority(&mut self, node: &Node) -> (i64, f64) {
        let h = self.heuristic(node);
        let f = node.moves as f64 + self.settings.heuristic_weight * h;
        ((f * 1e6) as i64, h)
    }

    /// Runs `m` from `node` (as `id`); `None` when a check blocks it (recorded for reports).
    fn child(
        &mut self,
        nodes: &[Node],
        id: usize,
        (m, task): &(Move, u64),
        label: String,
        blocked_at: &mut BTreeMap<usize, Vec<(String, Blocked)>>,
    ) -> Option<Node> {
        let node = &nodes[id];
        let step_name = self.scenario.file.goal[node.step].name.clone();
        match self.runner.run(node, m, &step_name) {
            Err(b) => {
                self.stats.moves_blocked += 1;
                if std::env::var_os("PLANNER_TRACE").is_some() {
                    crate::errln!("  [{id} step {}] {label}: {b}", node.step);
                }
                blocked_at.entry(id).or_default().push((label, b));
                None
            }
            Ok(r) => {
                self.stats.stance_checks += r.stance_checks;
                let mut child = r.node;
                child.parent = Some(id);
                child.moves = node.moves + 1;
                child.label = label;
                child.done |= task;
                self.settle(&mut child);
                Some(child)
            }
        }
    }

    /// Verifies the unverified node `id` ([`super::lazy`]): its move run again from its parent
    /// with every check, `path` included. Passed, the node becomes that run's (the same stance,
    /// its states possibly with another swing shape); `false`: blocked.
    fn verify(
        &mut self,
        nodes: &mut [Node],
        id: usize,
        blocked_at: &mut BTreeMap<usize, Vec<(String, Blocked)>>,
    ) -> bool {
        let (Some(parent), Some(m)) = (nodes[id].parent, nodes[id].unverified.clone()) else {
            return true;
        };
        let label = nodes[id].label.clone();
        self.runner.checker.defer_paths = false;
        let child = self.child(nodes, parent, &m, label, blocked_at);
        self.runner.checker.defer_paths = self.lazy;
        match child {
            Some(child) => {
                nodes[id] = child;
                true
            }
            None => {
                self.stats.nodes_rejected += 1;
                false
            }
        }
    }

    /// Runs the search from `start`: best first, every node verified before it is expanded
    /// (the goal node too), nodes generated without the `path` check ([`super::lazy`]).
    pub fn run(&mut self, start: Node) -> SearchResult {
        self.runner.checker.defer_paths = self.lazy;
        let result = self.best_first(start);
        self.runner.checker.defer_paths = false;
        result
    }

    fn best_first(&mut self, start: Node) -> SearchResult {
        let clock = Instant::now();
        let goal_len = self.scenario.file.goal.len();
        let mut nodes: Vec<Node> = Vec::new();
        let mut open = BinaryHeap::new();
        let mut keys = LazyKeys::default();
        let mut blocked_at: BTreeMap<usize, Vec<(String, Blocked)>> = BTreeMap::new();
        // Each node's place in the open list: its priority then and its sequence number; an
        // entry with another priority is stale (the node was re-queued when verified).
        let mut queued: Vec<(i64, usize)> = Vec::new();
        let (f0, h0) = self.priority(&start);
        keys.hold(&start.key());
        nodes.push(start);
        queued.push((f0, 0));
        open.push(Entry {
            f: f0,
            seq: 0,
            node: 0,
        });
        let mut deepest = 0usize;
        let depth = |n: &Node, h: f64| (n.step, n.done.count_ones(), Reverse((h * 1e6) as i64));
        let mut deepest_key = depth(&nodes[0], h0);
        let reason;
        loop {
            let Some(Entry { node: id, f, .. }) = open.pop() else {
                reason = "every reachable stance was explored".to_owned();
                break;
            };
            if queued[id].0 != f {
                continue;
            }
            if nodes[id].unverified.is_some() {
                // Verify the key's unverified nodes, oldest first, until one passes.
                let key = nodes[id].key();
                while let Some(v) = keys.next_to_verify(&key) {
                    let passed = self.verify(&mut nodes, v, &mut blocked_at);
                    keys.settle(&key, v, passed);
                    if passed {
                        let (fv, h) = self.priority(&nodes[v]);
                        let d = depth(&nodes[v], h);
                        if d > deepest_key {
                            deepest_key = d;
                            deepest = v;
                        }
                        if fv != queued[v].0 {
                            queued[v].0 = fv;
                            open.push(Entry {
                                f: fv,
                                seq: queued[v].1,
                                node: v,
                            });
                        }
                    }
                }
                if nodes[id].unverified.is_some() || queued[id].0 != f {
                    // Blocked, a duplicate of the node that passed, or re-queued.
                    continue;
                }
            }
            if nodes[id].step >= goal_len {
                self.stats.elapsed_s = clock.elapsed().as_secs_f64();
                let mut chain = Vec::new();
                let mut cursor = Some(id);
                while let Some(c) = cursor {
                    chain.push(c);
                    cursor = nodes[c].parent;
                }
                let states = chain
                    .iter()
                    .rev()
                    .flat_map(|&c| nodes[c].states.clone())
                    .collect();
                return SearchResult::Found(states);
            }
            if self.stats.nodes_expanded >= self.settings.max_nodes {
                reason = format!("the node budget ({}) ran out", self.settings.max_nodes);
                break;
            }
            if clock.elapsed().as_secs_f64() > self.settings.max_time_s {
                reason = format!("the time budget ({} s) ran out", self.settings.max_time_s);
                break;
            }
            self.stats.nodes_expanded += 1;
            let node = &nodes[id];
            if self.progress_every > 0
                && self
                    .stats
                    .nodes_expanded
                    .is_multiple_of(self.progress_every)
            {
                crate::errln!(
                    "planner plan: {} stances expanded, {} moves tried ({} blocked), {} balance checks, {:.1} s; at step {}/{} `{}`",
                    self.stats.nodes_expanded,
                    self.stats.moves_tried,
                    self.stats.moves_blocked,
                    self.stats.stance_checks,
                    clock.elapsed().as_secs_f64(),
                    node.step + 1,
                    goal_len,
                    self.scenario.file.goal[node.step].name
                );
            }
            let node = node.clone();
            for m in self.moves(&node) {
                let label = m.0.label(&self.scenario.surfaces);
                self.stats.moves_tried += 1;
                let Some(mut child) = self.child(&nodes, id, &m, label, &mut blocked_at) else {
                    continue;
                };
                let cid = nodes.len();
                let key = child.key();
                if !keys.admit(&key, cid) {
                    continue;
                }
                if self.lazy {
                    child.unverified = Some(m);
                } else {
                    keys.hold(&key);
                }
                let (fc, h) = self.priority(&child);
                nodes.push(child);
                if std::env::var_os("PLANNER_TRACE").is_some() {
                    crate::errln!(
                        "  [{id} → {cid}, step {}] {}: g = {}, h = {h:.3}",
                        nodes[cid].step,
                        nodes[cid].label,
                        nodes[cid].moves
                    );
                }
                queued.push((fc, cid));
                open.push(Entry {
                    f: fc,
                    seq: cid,
                    node: cid,
                });
            }
        }
        self.stats.elapsed_s = clock.elapsed().as_secs_f64();
        // The deepest node; if it was never expanded, report its parent's blocked moves too.
        let n = &nodes[deepest];
        let mut path = Vec::new();
        let mut cursor = Some(deepest);
        while let Some(c) = cursor {
            path.push(nodes[c].label.clone());
            cursor = nodes[c].parent;
        }
        path.reverse();
        let mut blocked = blocked_at.get(&deepest).cloned().unwrap_or_default();
        if blocked.is_empty() {
            if let Some(p) = n.parent {
                blocked = blocked_at.get(&p).cloned().unwrap_or_default();
            }
        }
        SearchResult::NoPlan(NoPlan {
            reason,
            step: n.step,
            step_name: self
                .scenario
                .file
                .goal
                .get(n.step)
                .map_or("done".to_owned(), |g| g.name.clone()),
            path,
            contacts: n
                .contacts
                .iter()
                .map(|c| format!("{} on {}", c.name, self.scenario.surfaces[c.surface].name))
                .collect(),
            blocked,
        })
    }
}
