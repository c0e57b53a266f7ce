//! The checks of every transition: the Chebyshev QP at every sample of the state (before,
//! during, after), the swing limb's collision shapes swept along its path, and `planner
//! validate`'s posture checks on the state as stored ([`IkReachability::check_state`]: IK
//! reachability with collision, joint-limit margins, torques, and the IK along its swings and
//! slides).

use nalgebra::{DVector, Isometry3, Point3, Vector2, Vector3};

use super::node::{FreeLimb, NodeContact};
use super::settings::SearchSettings;
use crate::balance::{BalanceStatus, ChebyshevQp, ChebyshevSettings, CoulombForces, Limiter};
use crate::contact::{Contact, MIN_SLIDING_SPEED_MPS};
use crate::ik::{describe_shortfalls, ContactTarget, IkStatus, IkTargets, TargetMode};
use crate::plan::{Completion, IkReachability, LoadedPlan, PlanState, StateKind, Trajectory};
use crate::qp::ActiveSetSolver;
use crate::robot::collision::{separation, Environment};
use crate::robot::{forward_kinematics, LoadedRobot, RobotData};
use crate::scenario::Surface;
use crate::stance::{ComConstraint, Stance};

/// Penetration a swinging contact body may have with an obstacle (it touches its surface at
/// lift-off and landing), m — the IK's tolerance for contact bodies.
const SWING_PENETRATION_M: f64 = 0.005;
/// Samples of the state the CoM candidates are taken from.
const COM_CANDIDATE_SAMPLES: usize = 8;

/// Radii (fraction of the weight) this close count as equal when the state's CoM is chosen.
const RADIUS_TIE: f64 = 1e-5;

/// Which check blocked a transition, with its numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Blocked {
    /// `balance`, `reachability`, `collision`, `swing_collision`, `on_surface`, `timing`, or
    /// one of `planner validate`'s posture checks (`joint_limits`, `torque`, `path`).
    pub check: &'static str,
    pub detail: String,
}

impl std::fmt::Display for Blocked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.check, self.detail)
    }
}

fn blocked(check: &'static str, detail: impl Into<String>) -> Blocked {
    Blocked {
        check,
        detail: detail.into(),
    }
}

/// What a move asks of one state; [`Checker::finish`] chooses its CoM, force targets and checks it.
pub struct StateSpec {
    pub name: String,
    pub kind: StateKind,
    /// The contact set at the end of the state (poses, modes, regulations).
    pub contacts: Vec<NodeContact>,
    pub trajectories: Vec<Trajectory>,
    pub duration_s: f64,
    pub completion: Vec<Completion>,
    /// The contact an `add_contact` state adds (absent during the swing).
    pub added: Option<String>,
    /// A box the CoM must stay in (a `com_region` task).
    pub com_box: Option<([f64; 3], [f64; 3])>,
}

/// The Chebyshev QP's answer for one sample.
struct Verdict {
    radius: Option<f64>,
    status: BalanceStatus,
    /// The first limiting constraint family, by contact.
    limiter: String,
    com: Point3<f64>,
    forces_local_n: Vec<[f64; 3]>,
}

/// One balance sample of a state: its contacts and a label for reports.
struct Sample {
    label: String,
    contacts: Vec<Contact>,
}

/// A checked state: the plan state and the node contacts with their force targets.
pub struct Finished {
    pub state: PlanState,
    pub contacts: Vec<NodeContact>,
    pub com_world_m: [f64; 3],
    pub q: DVector<f64>,
    /// Balance problems solved.
    pub stance_checks: usize,
}

/// The checker: the QP, the IK and their workspaces (built once per search).
pub struct Checker<'a> {
    pub robot: &'a LoadedRobot,
    pub surfaces: &'a [Surface],
    pub settings: &'a SearchSettings,
    mass_kg: f64,
    gravity_world_mps2: Vector3<f64>,
    qp: ChebyshevQp,
    solver: ActiveSetSolver,
    coulomb: CoulombForces,
    /// `planner validate`'s IK and posture checks.
    posture: IkReachability<'a>,
    /// Validate's view of the scenario (its surfaces and obstacles) for the posture checks.
    plan: LoadedPlan,
    data: RobotData,
    /// Balance problems solved so far.
    pub stance_checks: usize,
    /// Leave out validate's `path` check (the IK along swings and slides): the search sets it
    /// while it generates nodes and clears it to verify a node before expanding it
    /// ([`super::lazy`]).
    pub defer_paths: bool,
}

impl<'a> Checker<'a> {
    pub fn new(
        robot: &'a LoadedRobot,
        surfaces: &'a [Surface],
        environment: Environment,
        settings: &'a SearchSettings,
        mass_kg: f64,
        gravity_world_mps2: Vector3<f64>,
    ) -> Result<Self, crate::Error> {
        let plan = LoadedPlan {
            plan: crate::plan::Plan {
                format: crate::plan::PLAN_FORMAT.to_owned(),
                name: String::new(),
                description: None,
                scenario: None,
                robot: None,
                mass_kg,
                gravity_world_mps2: Some(gravity_world_mps2.into()),
                margin: settings.margin,
                torque_margin: Some(settings.torque_margin),
                joint_limit_margin_rad: Some(settings.joint_limit_margin_rad),
                surfaces: Vec::new(),
                obstacles: Vec::new(),
                states: Vec::new(),
            },
            surfaces: surfaces.to_vec(),
            obstacles: environment.obstacles.clone(),
            gravity_world_mps2,
        };
        Ok(Self {
            robot,
            surfaces,
            settings,
            mass_kg,
            gravity_world_mps2,
            qp: ChebyshevQp::new(ChebyshevSettings::default()).map_err(crate::Error::Settings)?,
            solver: ActiveSetSolver::default(),
            coulomb: CoulombForces::default(),
            posture: IkReachability::new(robot, &plan)?,
            plan,
            data: RobotData::new(&robot.model),
            stance_checks: 0,
            defer_paths: false,
        })
    }

    /// The Chebyshev QP of `contacts` with `com`: radius (None when unsolvable), status, the
    /// first limiting family, and the CoM found.
    fn balance(&mut self, contacts: &[Contact], com: ComConstraint) -> Result<Verdict, String> {
        let stance = Stance::new(
            self.mass_kg,
            self.gravity_world_mps2,
            contacts.to_vec(),
            com,
        )
        .map_err(|e| format!("cannot form the stance: {e}"))?;
        self.stance_checks += 1;
        let result = self.qp.solve(&stance, &mut self.solver, None);
        let limiter = result
            .limiting
            .first()
            .map(|l| match l.limiter {
                Limiter::Contact { contact, family } => {
                    format!("{}: {}", stance.contacts()[contact].name, family.describe())
                }
                Limiter::ComBox => "the CoM box".to_owned(),
                Limiter::Equilibrium => "the equilibrium with the sliding forces".to_owned(),
                Limiter::JointTorque { coordinate } => {
                    format!("the torque of coordinate {coordinate}")
                }
            })
            .unwrap_or_default();
        let (com, forces) = match &result.solution {
            Some(s) => (
                s.com_world_m,
                s.contacts.iter().map(|w| w.force_local_n.into()).collect(),
            ),
            None => (com.target_world(), Vec::new()),
        };
        Ok(Verdict {
            radius: result.radius(),
            status: result.status,
            limiter,
            com,
            forces_local_n: forces,
        })
    }

    /// The regulated force of `c` at `time_s` from the start of a state and its tolerance, N.
    fn band(&self, c: &NodeContact, time_s: f64) -> Option<(f64, f64)> {
        c.regulated.map(|t| (t.at_n(time_s), t.tolerance_n))
    }

    /// The balance contacts of `contacts` at `time_s`, sliding ones moving along `trajectories`.
    fn contacts_at(
        &self,
        contacts: &[NodeContact],
        trajectories: &[Trajectory],
        time_s: f64,
        without: Option<&str>,
    ) -> Result<Vec<Contact>, String> {
        let mut out = Vec::with_capacity(contacts.len());
        for c in contacts {
            if without == Some(c.name.as_str()) {
                continue;
            }
            let band = self.band(c, time_s);
            let mut pose = c.pose_world_patch;
            let mut sliding = None;
            if c.sliding {
                if let Some(t) = trajectories.iter().find(|t| t.contact == c.name) {
                    let (p, v_world) = t.sample(time_s);
                    pose = p;
                    let v = pose.rotation.inverse() * v_world;
                    let v = Vector2::new(v.x, v.y);
                    if v.norm() >= MIN_SLIDING_SPEED_MPS {
                        let f_n = band.map_or(c.force_local_n[2], |(f, _)| f);
                        sliding = Some((v, f_n));
                    }
                }
            }
            out.push(c.to_contact(&pose, band, sliding)?);
        }
        Ok(out)
    }

    /// Chooses the state's CoM, checks balance at every sample, the IK at its end (and along
    /// slides), and the swing's sweep; fills in the force targets. The IK holds `free_limbs`
    /// where they are.
    pub fn finish(
        &mut self,
        previous: &[NodeContact],
        previous_com: [f64; 3],
        free_limbs: &[FreeLimb],
        spec: StateSpec,
    ) -> Result<Finished, Blocked> {
        let checks_before = self.stance_checks;
        // Samples: the start (the previous contacts, where the CoM shifts), the swing, then
        // every instant of the state (its ends and every slide waypoint).
        let mut samples = Vec::new();
        let mut push = |label: String, r: Result<Vec<Contact>, String>| -> Result<(), Blocked> {
            let contacts = r.map_err(|e| blocked("balance", format!("{label}: {e}")))?;
            samples.push(Sample { label, contacts });
            Ok(())
        };
        // The start: the previous contacts under this state's force regulation, the CoM
        // shifting to this state's. A contact the state removes is left out: it is unloaded
        // while the CoM shifts and lifted after, so the margin that matters is that of the
        // support it leaves (any CoM balanced there is balanced with it, at zero load). Kept
        // in, its unilateral row `f_n ≥ 0` would count in the radius and pull the CoM back
        // towards it: the paper plan's step-down put the CoM 9 mm from the sole's edge.
        let start: Vec<NodeContact> = previous
            .iter()
            .filter(|p| spec.contacts.iter().any(|n| n.name == p.name))
            .map(|p| {
                let mut c = p.clone();
                if let Some(now) = spec.contacts.iter().find(|n| n.name == p.name) {
                    c.regulated = now.regulated.map(|t| crate::plan::NormalForceTarget {
                        target_n: t.start_n(),
                        from_n: None,
                        ramp_duration_s: 0.0,
                        tolerance_n: t.tolerance_n,
                    });
                }
                c
            })
            .collect();
        push(
            "start (previous contacts)".to_owned(),
            self.contacts_at(&start, &[], f64::INFINITY, None),
        )?;
        if let Some(added) = &spec.added {
            push(
                format!("swing (without {added})"),
                self.contacts_at(&spec.contacts, &spec.trajectories, 0.0, Some(added)),
            )?;
        }
        let mut times = vec![0.0, spec.duration_s];
        for t in &spec.trajectories {
            if spec
                .contacts
                .iter()
                .any(|c| c.name == t.contact && c.sliding)
            {
                times.extend(t.waypoints.iter().map(|w| w.time_s));
            }
        }
        times.sort_by(f64::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for &t in &times {
            push(
                format!("t = {t:.3} s"),
                self.contacts_at(&spec.contacts, &spec.trajectories, t, None),
            )?;
        }
        // CoM candidates: the free-CoM optimum of a few samples, and their mean.
        let hint = Point3::from(previous_com);
        let free = |target_world: Point3<f64>| match spec.com_box {
            Some((min, max)) => ComConstraint::Box {
                min_world: Point3::from(min),
                max_world: Point3::from(max),
                target_world,
            },
            None => ComConstraint::Free { target_world },
        };
        let stride = samples.len().div_ceil(COM_CANDIDATE_SAMPLES).max(1);
        let mut candidates: Vec<Point3<f64>> = Vec::new();
        for k in (0..samples.len()).step_by(stride) {
            let contacts = samples[k].contacts.clone();
            let Verdict { radius: r, com, .. } = self
                .balance(&contacts, free(hint))
                .map_err(|e| blocked("balance", e))?;
            if r.is_some() {
                candidates.push(com);
            }
        }
        if !candidates.is_empty() {
            let mean = candidates
                .iter()
                .fold(Vector3::zeros(), |a, c| a + c.coords)
                / candidates.len() as f64;
            candidates.push(Point3::from(mean));
        }
        let inside = |c: &Point3<f64>| {
            spec.com_box.is_none_or(|(min, max)| {
                (0..3).all(|i| c[i] >= min[i] - 1e-9 && c[i] <= max[i] + 1e-9)
            })
        };
        // The candidate with the largest smallest radius over the samples; among those within
        // `RADIUS_TIE` of it, the one nearest the previous CoM (eq. 35's CoM term). Radii tie
        // often: a regulated force band caps every candidate's radius at the same value, and
        // the first one found was then an arbitrary pick (CoM jumps of 5–14 cm between states).
        let distance = |c: &Point3<f64>| (c - hint).norm();
        let better = |r: f64, c: &Point3<f64>, best: &Option<(f64, Point3<f64>)>| match best {
            None => true,
            Some((b, bc)) => {
                r > b + RADIUS_TIE || (r >= b - RADIUS_TIE && distance(c) < distance(bc))
            }
        };
        let mut best: Option<(f64, Point3<f64>)> = None;
        let mut worst_report = String::from("no sample balances with a free CoM");
        for com in candidates.iter().filter(|c| inside(c)) {
            let mut min_r = f64::INFINITY;
            let mut report = String::new();
            for s in &samples {
                let Verdict {
                    radius: r,
                    status,
                    limiter,
                    ..
                } = self
                    .balance(
                        &s.contacts,
                        ComConstraint::Fixed {
                            position_world: *com,
                        },
                    )
                    .map_err(|e| blocked("balance", e))?;
                let r = match (status, r) {
                    (BalanceStatus::SolverFailed(q), _) => {
                        return Err(blocked(
                            "balance",
                            format!("{}: the QP solver failed ({q:?})", s.label),
                        ))
                    }
                    (BalanceStatus::Feasible, Some(r)) => r,
                    (_, r) => r.unwrap_or(f64::NEG_INFINITY).min(0.0),
                };
                if r < min_r {
                    min_r = r;
                    report = format!(
                        "{}: r = {r:.5} < margin {} at CoM [{:.3}, {:.3}, {:.3}] m (limited by {limiter})",
                        s.label, self.settings.margin, com.x, com.y, com.z
                    );
                }
                if !better(min_r, com, &best) {
                    break;
                }
            }
            if better(min_r, com, &best) {
                best = Some((min_r, *com));
                worst_report = report;
            }
        }
        let (radius, com) = match best {
            Some((r, c)) if r >= self.settings.margin => (r, c),
            _ => return Err(blocked("balance", worst_report)),
        };
        // Force targets at the end of the state.
        let end = samples.len() - 1;
        let end_contacts = samples[end].contacts.clone();
        let Verdict {
            forces_local_n: forces,
            ..
        } = self
            .balance(
                &end_contacts,
                ComConstraint::Fixed {
                    position_world: com,
                },
            )
            .map_err(|e| blocked("balance", e))?;
        // The Chebyshev QP's friction pyramid admits up to √2 μ f_n: the stored targets are the
        // nearest forces inside the Coulomb cones that still carry the robot at this CoM.
        let stance = Stance::new(
            self.mass_kg,
            self.gravity_world_mps2,
            end_contacts.clone(),
            ComConstraint::Fixed {
                position_world: com,
            },
        )
        .map_err(|e| blocked("balance", format!("cannot form the stance: {e}")))?;
        let near: Vec<Vector3<f64>> = forces.iter().map(|f| Vector3::from(*f)).collect();
        self.stance_checks += 1;
        let forces = self
            .coulomb
            .solve(&stance, com, &near, &mut self.solver)
            .map_err(|e| blocked("friction", e.to_string()))?;
        let mut contacts = spec.contacts.clone();
        for (c, f) in contacts.iter_mut().zip(&forces) {
            c.force_local_n = [f.x, f.y, f.z].map(|x| (x * 1e6).round() / 1e6);
        }
        // The swing's sweep, then the whole-body IK at the end.
        for t in &spec.trajectories {
            if !contacts.iter().any(|c| c.name == t.contact && c.sliding) {
                self.sweep(t)?;
            }
        }
        let q = self.reach(&contacts, free_limbs, com, &spec.name)?;
        // A state without trajectories lasts at least its CoM shift at `max_com_speed_mps`
        // (its force ramps stretched with it, their completion timeouts moved as much).
        let mut duration_s = spec.duration_s;
        let mut completion = spec.completion;
        // Not a removal: the executor holds its clock until the CoM is over the other contacts.
        if spec.trajectories.is_empty() && spec.kind != StateKind::RemoveContact {
            let shift_m = (com - Point3::from(previous_com)).norm();
            let needed_s = (shift_m / self.settings.max_com_speed_mps * 1e3).ceil() / 1e3;
            if needed_s > duration_s {
                let extra_s = needed_s - duration_s;
                for t in contacts.iter_mut().filter_map(|c| c.regulated.as_mut()) {
                    if t.ramp_duration_s > 0.0 {
                        t.ramp_duration_s = needed_s;
                    }
                }
                for k in completion.iter_mut() {
                    if let Completion::NormalForceReached { timeout_s, .. } = k {
                        *timeout_s += extra_s;
                    }
                }
                duration_s = needed_s;
            }
        }
        let state = PlanState {
            name: spec.name,
            kind: spec.kind,
            contacts: contacts.iter().map(|c| c.to_plan(self.surfaces)).collect(),
            com_target_world_m: com.coords.map(|x| (x * 1e6).round() / 1e6).into(),
            chebyshev_radius: (radius * 1e6).round() / 1e6,
            trajectories: spec.trajectories,
            duration_s,
            completion,
        };
        // `planner validate`'s posture checks, on the state as it is stored (rounded poses and
        // CoM, no free-limb targets, the same IK and seed), through the function validate runs:
        // a state the search emits is one validation accepts, not one a different IK run
        // happened to reach. While the search generates nodes (`defer_paths`) all but `path`;
        // it runs the move again with every check before it expands or emits the node.
        self.stance_checks += 1;
        let posture = if self.defer_paths {
            self.posture.check_end_posture(&self.plan, &state)
        } else {
            self.posture.check_state(&self.plan, &state)
        };
        posture.map_err(|(check, e)| blocked(check.as_str(), format!("{}: {e}", state.name)))?;
        let com_world_m = state.com_target_world_m;
        if com_world_m != <[f64; 3]>::from(com.coords) {
            // The stored (rounded) CoM is what validate checks: re-check the end there.
            let Verdict {
                radius: r,
                status,
                limiter,
                ..
            } = self
                .balance(
                    &end_contacts,
                    ComConstraint::Fixed {
                        position_world: Point3::from(com_world_m),
                    },
                )
                .map_err(|e| blocked("balance", e))?;
            if status != BalanceStatus::Feasible || r.is_none_or(|r| r < self.settings.margin) {
                return Err(blocked(
                    "balance",
                    format!("the rounded CoM loses the margin (r = {r:?}, limited by {limiter})"),
                ));
            }
        }
        Ok(Finished {
            state,
            contacts,
            com_world_m,
            q,
            stance_checks: self.stance_checks - checks_before,
        })
    }

    /// Whole-body IK of `contacts`, the held `free_limbs` and `com`, seeded at half-sitting
    /// (as `planner validate`).
    pub fn reach(
        &mut self,
        contacts: &[NodeContact],
        free_limbs: &[FreeLimb],
        com: Point3<f64>,
        what: &str,
    ) -> Result<DVector<f64>, Blocked> {
        let targets = IkTargets {
            contacts: contacts
                .iter()
                .map(|c| ContactTarget {
                    surface: c.name.clone(),
                    pose_world_surface: NodeContact::canonical_pose(&c.pose_world_patch),
                    // At a known instant every patch pose is known: sliding ones too.
                    mode: TargetMode::Fixed,
                })
                .chain(free_limbs.iter().map(|l| ContactTarget {
                    surface: l.surface_name.clone(),
                    pose_world_surface: NodeContact::canonical_pose(&l.pose_world_patch),
                    mode: TargetMode::Fixed,
                }))
                .collect(),
            com_world: Some(com),
        };
        self.reach_targets(&targets, what)
    }

    /// Whole-body IK of `targets`, seeded at half-sitting moved onto the supports and pulled
    /// towards it (validate's posture query, [`IkReachability::solve`]).
    fn reach_targets(&mut self, targets: &IkTargets, what: &str) -> Result<DVector<f64>, Blocked> {
        let result = self
            .posture
            .solve(targets, None)
            .map_err(|e| blocked("reachability", format!("{what}: {e}")))?;
        match result.status {
            IkStatus::Reached => Ok(result.q),
            IkStatus::Unreachable(short) => Err(blocked(
                "reachability",
                format!("{what}: {}", describe_shortfalls(&short)),
            )),
            IkStatus::Colliding(pair) => Err(blocked("collision", format!("{what}: {pair}"))),
            IkStatus::SolverFailed(s) => Err(blocked(
                "reachability",
                format!("{what}: the IK's QP failed ({s:?})"),
            )),
        }
    }

    /// The pose of robot surface `name` in the posture `q`.
    pub fn surface_pose(&mut self, q: &DVector<f64>, name: &str) -> Option<Isometry3<f64>> {
        let model = &self.robot.model;
        let id = model.frame_id(name)?;
        forward_kinematics(model, &mut self.data, q);
        Some(self.data.pose_world_frame[id.0])
    }

    /// The swinging limb's collision shapes (its contact body and what it carries, posed
    /// relative to the patch as in half-sitting) along the swing's interior waypoints vs every
    /// obstacle.
    fn sweep(&mut self, t: &Trajectory) -> Result<(), Blocked> {
        let model = &self.robot.model;
        let Some(id) = model.frame_id(&t.contact) else {
            return Err(blocked(
                "swing_collision",
                format!("no robot surface {}", t.contact),
            ));
        };
        let posture = self.robot.description.half_sitting(model);
        forward_kinematics(model, &mut self.data, &posture);
        let body = model.frame(id).body;
        let carried = |mut b: usize| loop {
            if b == body {
                return true;
            }
            match model.bodies()[b].parent {
                Some(p) => b = p,
                None => return false,
            }
        };
        let pose_world_patch = self.data.pose_world_frame[id.0];
        let collision = self.posture.collision();
        let shapes: Vec<(usize, Isometry3<f64>)> = (0..collision.shapes().len())
            .filter(|&i| carried(collision.shapes()[i].body))
            .map(|i| {
                (
                    i,
                    pose_world_patch.inverse() * collision.pose_world_shape(&self.data, i),
                )
            })
            .collect();
        let n = t.waypoints.len();
        for w in &t.waypoints[1..n - 1] {
            let pose = crate::plan::pose_from_file(w.position_world_m, w.rpy_world_rad);
            for (i, pose_patch_shape) in &shapes {
                let shape = &collision.shapes()[*i];
                let pose_world_shape = pose * pose_patch_shape;
                for o in &self.posture.environment().obstacles {
                    if let Some(s) = separation(
                        &shape.geometry,
                        &pose_world_shape,
                        &o.geometry,
                        &o.pose_world_obstacle,
                        0.0,
                    ) {
                        if s.distance_m < -SWING_PENETRATION_M {
                            return Err(blocked(
                                "swing_collision",
                                format!(
                                    "{}'s swing: {} – {}: {:+.1} mm at t = {:.2} s",
                                    t.contact,
                                    shape.link,
                                    o.name,
                                    s.distance_m * 1e3,
                                    w.time_s
                                ),
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
