//! The Chebyshev QP online (Samadi 2021, §III): every cycle on the current contact set, sliding
//! contacts with their current planned velocity and the estimated friction, warm-started.

use nalgebra::{Isometry3, Point3, Vector2, Vector3};

use planner::balance::{BalanceResult, ChebyshevQp, ChebyshevSettings};
use planner::contact::{
    Contact, ContactMode, FrictionCoefficient, NormalForceBounds, SlidingMotion,
    MIN_SLIDING_SPEED_MPS,
};
use planner::qp::ActiveSetSolver;
use planner::stance::{ComConstraint, Stance};

/// One contact as the balance sees it this cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceContactInput {
    /// Patch pose: the planned pose (fixed) or the trajectory's current pose (sliding).
    pub pose_world_surface: Isometry3<f64>,
    /// μ: the plan's for fixed contacts, the estimate for sliding ones.
    pub friction: f64,
    /// The regulated normal force `(target, tolerance)`, N, if any.
    pub regulated_normal_force_n: Option<(f64, f64)>,
    /// Sliding velocity in the surface plane (local x, y), m/s; `None` for a fixed contact.
    pub sliding_velocity_local_mps: Option<Vector2<f64>>,
}

/// The online Chebyshev QP: its solver, buffers and warm start kept between cycles.
#[derive(Debug)]
pub struct OnlineBalance {
    mass_kg: f64,
    gravity_world_mps2: Vector3<f64>,
    qp: ChebyshevQp,
    /// The balance of the contacts with the CoM free (the paper's use, [`Self::solve`]).
    free: WarmSolve,
    /// The contacts of the last solve (reused; their fields are rewritten every cycle).
    contacts: Vec<Contact>,
    /// The plan's normal-force bounds of each of `contacts`.
    plan_bounds: Vec<NormalForceBounds>,
    /// Per contact: sliding in the last solve, for the warm-start check.
    signature: Vec<(usize, bool)>,
    new_signature: Vec<(usize, bool)>,
    /// The balance of the last solve's contacts with the CoM held at a given point
    /// ([`Self::radius_at`]).
    held: WarmSolve,
    /// Whether the last `solve` kept the contact set and modes of the one before.
    same_set: bool,
    /// The validated stance of the last solve, rebuilt in place every cycle.
    stance: Option<Stance>,
}

/// The signature buffers' room: more contacts than a humanoid has limbs.
const MAX_CONTACTS: usize = 16;

fn not_built() -> planner::InvalidValue {
    planner::InvalidValue::new("stance", "not built")
}

/// One Chebyshev QP kept between cycles: its solver, its result, and the active set the next
/// solve starts from.
#[derive(Debug, Default)]
struct WarmSolve {
    solver: ActiveSetSolver,
    result: BalanceResult,
    warm: Vec<usize>,
}

/// Room for the active sets, rows: more than the Chebyshev QP of `MAX_CONTACTS` contacts has
/// (so that an active set growing mid-run does not allocate).
const ACTIVE_SET_ROOM: usize = 1024;

impl WarmSolve {
    fn with_room() -> Self {
        let mut w = Self::default();
        w.warm.reserve(ACTIVE_SET_ROOM);
        w.result.active_set.reserve(ACTIVE_SET_ROOM);
        w
    }

    /// Solves `stance`, warm-started on the last active set when `same_set` (the contact set and
    /// modes unchanged since the last solve).
    fn solve(&mut self, qp: &mut ChebyshevQp, stance: &Stance, same_set: bool) -> &BalanceResult {
        let warm = same_set && !self.result.active_set.is_empty();
        self.warm.clear();
        self.warm.reserve(self.result.active_set.capacity());
        self.warm.extend_from_slice(&self.result.active_set);
        qp.solve_into(
            stance,
            &mut self.solver,
            warm.then_some(self.warm.as_slice()),
            &mut self.result,
        );
        &self.result
    }
}

impl OnlineBalance {
    /// The balance of a robot of `mass_kg` under `gravity_world_mps2`.
    pub fn new(
        settings: ChebyshevSettings,
        mass_kg: f64,
        gravity_world_mps2: Vector3<f64>,
    ) -> Result<Self, planner::InvalidValue> {
        Ok(Self {
            mass_kg,
            gravity_world_mps2,
            qp: ChebyshevQp::new(settings)?,
            free: WarmSolve::with_room(),
            contacts: Vec::new(),
            plan_bounds: Vec::new(),
            signature: Vec::with_capacity(MAX_CONTACTS),
            new_signature: Vec::with_capacity(MAX_CONTACTS),
            held: WarmSolve::with_room(),
            same_set: false,
            stance: None,
        })
    }

    pub fn result(&self) -> &BalanceResult {
        &self.free.result
    }

    /// Solves the balance of the contacts `members` (indices in `state_contacts`, which give
    /// name, limb, patch size and bounds) with this cycle's `inputs` (one per member), the CoM
    /// pulled towards `com_target_world_m`. `ids[k]` is a stable id of `state_contacts[k]` (its
    /// robot surface), to reuse the warm start while the set and modes stay the same.
    ///
    /// A regulated normal force becomes the bounds `[f − tol, f + tol]` and a sliding contact
    /// slower than [`MIN_SLIDING_SPEED_MPS`] is balanced as fixed (it sticks), as `planner
    /// validate` checks plans. The stance is rebuilt every cycle, in place.
    pub fn solve(
        &mut self,
        state_contacts: &[planner::plan::PlanContact],
        members: &[usize],
        ids: &[usize],
        inputs: &[BalanceContactInput],
        com_target_world_m: Point3<f64>,
    ) -> Result<&BalanceResult, planner::InvalidValue> {
        self.contacts.truncate(members.len());
        self.plan_bounds.truncate(members.len());
        for (k, (&m, input)) in members.iter().zip(inputs).enumerate() {
            let pc = &state_contacts[m];
            if self.contacts.len() <= k || self.contacts[k].name != pc.name {
                let contact = pc.to_fixed_contact().map_err(|e| e.within(&pc.name))?;
                self.contacts.truncate(k);
                self.plan_bounds.truncate(k);
                self.plan_bounds.push(contact.normal_force);
                self.contacts.push(contact);
            }
            let base = self.plan_bounds[k];
            let c = &mut self.contacts[k];
            c.pose_world_surface = input.pose_world_surface;
            c.friction = FrictionCoefficient::new(input.friction)
                .map_err(|e| e.within(&format!("{}.friction", pc.name)))?;
            c.normal_force = match input.regulated_normal_force_n {
                Some((f, tol)) => NormalForceBounds::regulated(f, tol)
                    .map_err(|e| e.within(&format!("{}.normal_force", pc.name)))?,
                None => base,
            };
            c.mode = match input.sliding_velocity_local_mps {
                Some(v) if v.norm() >= MIN_SLIDING_SPEED_MPS => {
                    let f_n = input
                        .regulated_normal_force_n
                        .map_or(pc.force_target_local_n[2], |(f, _)| f)
                        .max(1e-3);
                    ContactMode::Sliding(
                        SlidingMotion::new(v, f_n)
                            .map_err(|e| e.within(&format!("{}.mode", pc.name)))?,
                    )
                }
                _ => ContactMode::Fixed,
            };
        }
        self.new_signature.clear();
        self.new_signature.extend(
            members
                .iter()
                .zip(&self.contacts)
                .map(|(&m, c)| (ids[m], c.mode.is_sliding())),
        );
        self.same_set = self.new_signature == self.signature;
        std::mem::swap(&mut self.signature, &mut self.new_signature);
        self.rebuild_stance(ComConstraint::Free {
            target_world: com_target_world_m,
        })?;
        let stance = self.stance.as_ref().ok_or_else(not_built)?;
        Ok(self.free.solve(&mut self.qp, stance, self.same_set))
    }

    /// Makes `self.stance` the last solve's contacts with `com`, validated, in place (no
    /// allocation once warm: [`Stance::assign`]).
    fn rebuild_stance(&mut self, com: ComConstraint) -> Result<(), planner::InvalidValue> {
        match &mut self.stance {
            Some(s) => s.assign(&self.contacts, com)?,
            None => {
                self.stance = Some(Stance::new(
                    self.mass_kg,
                    self.gravity_world_mps2,
                    self.contacts.clone(),
                    com,
                )?)
            }
        }
        Ok(())
    }

    /// The Chebyshev radius of the last [`Self::solve`]'s contacts with the CoM held at
    /// `com_world` (eq. 31–37 with the CoM fixed): `r ≥ 0` when that CoM can be balanced by
    /// them, negative by how far it is from balance. At the free solution's own CoM it equals
    /// the free solution's radius (with `c` fixed the remaining problem is the same). `None`
    /// when the QP has no solution (its equalities cannot hold, or the solver failed).
    pub fn radius_at(
        &mut self,
        com_world: Point3<f64>,
    ) -> Result<Option<f64>, planner::InvalidValue> {
        self.rebuild_stance(ComConstraint::Fixed {
            position_world: com_world,
        })?;
        let stance = self.stance.as_ref().ok_or_else(not_built)?;
        let result = self.held.solve(&mut self.qp, stance, self.same_set);
        Ok(match result.status {
            planner::balance::BalanceStatus::SolverFailed(_) => None,
            _ => result.radius(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> planner::plan::LoadedPlan {
        let text = include_str!("../../../planner/src/plan/testdata/example.plan.json");
        planner::plan::parse_plan_json(text, std::path::Path::new("example.plan.json")).unwrap()
    }

    /// The plan's inputs of `contacts`: their poses and friction, regulated forces at their
    /// targets, the sliding ones moving at `v`.
    fn inputs_of(
        contacts: &[planner::plan::PlanContact],
        v: Vector2<f64>,
    ) -> Vec<BalanceContactInput> {
        contacts
            .iter()
            .map(|c| BalanceContactInput {
                pose_world_surface: c.pose_world_surface(),
                friction: c.friction,
                regulated_normal_force_n: c.normal_force.map(|t| (t.target_n, t.tolerance_n)),
                sliding_velocity_local_mps: (c.mode == planner::plan::PlanContactMode::Sliding)
                    .then_some(v),
            })
            .collect()
    }

    fn online(plan: &planner::plan::Plan) -> OnlineBalance {
        OnlineBalance::new(
            ChebyshevSettings::default(),
            plan.mass_kg,
            Vector3::new(0.0, 0.0, -9.80665),
        )
        .unwrap()
    }

    #[test]
    fn the_wiping_state_balances_and_slides_against_its_velocity() {
        let plan = example().plan;
        let state = plan
            .states
            .iter()
            .find(|s| s.name == "wipe_circle")
            .unwrap();
        let contacts = &state.contacts;
        let v = Vector2::new(0.03, -0.04);
        let inputs = inputs_of(contacts, v);
        let ids: Vec<usize> = (0..contacts.len()).collect();
        let members = ids.clone();
        let mut b = online(&plan);
        let target = Point3::from(state.com_target_world_m);
        let r = b.solve(contacts, &members, &ids, &inputs, target).unwrap();
        assert!(r.is_feasible(), "{:?}", r.status);
        let sol = r.solution.as_ref().unwrap();
        let hand = contacts
            .iter()
            .position(|c| c.name == "RightHandPad")
            .unwrap();
        let f = sol.contacts[hand].force_local_n;
        // f_t = −μ f_n v/|v| (eq. 9) with μ = 1.0 and the regulated 15 N.
        assert!((f.z - 15.0).abs() < 1e-6, "{f}");
        assert!((f.xy() + 15.0 * v.normalize()).norm() < 1e-6, "{f}");
        let cold_iterations = r.iterations;
        // The same stance again is warm-started: no more iterations than cold.
        let r = b.solve(contacts, &members, &ids, &inputs, target).unwrap();
        assert!(r.is_feasible());
        assert!(
            r.iterations <= cold_iterations,
            "{} > {cold_iterations}",
            r.iterations
        );
        // With the hand's friction estimated at 0.2 the tangential force follows the estimate.
        let mut low = inputs.clone();
        low[hand].friction = 0.2;
        let r = b.solve(contacts, &members, &ids, &low, target).unwrap();
        let f = r.solution.as_ref().unwrap().contacts[hand].force_local_n;
        assert!((f.xy().norm() - 0.2 * 15.0).abs() < 1e-6, "{f}");
    }

    #[test]
    fn the_radius_at_a_held_com_matches_the_free_solution_and_turns_negative_past_the_toes() {
        // The example plan's `stand` (two flat fixed feet, μ 0.5, nothing regulated).
        let plan = example().plan;
        let state = &plan.states[0];
        let contacts = &state.contacts;
        let inputs = inputs_of(contacts, Vector2::zeros());
        let ids: Vec<usize> = (0..contacts.len()).collect();
        let mut b = online(&plan);
        let target = Point3::from(state.com_target_world_m);
        let free = b.solve(contacts, &ids, &ids, &inputs, target).unwrap();
        assert!(free.is_feasible());
        let r_free = free.radius().unwrap();
        let com = free.solution.as_ref().unwrap().com_world_m;
        // With c fixed at the free optimum the rest of the problem is the free one's.
        let r = b.radius_at(com).unwrap().unwrap();
        assert!((r - r_free).abs() < 1e-6, "{r} vs {r_free}");
        // 5 cm past the toes (feet 0.24 m long, centred on their patches) no force
        // distribution balances the robot: the gravity moment exceeds what the soles' CoP can
        // give (static balance needs the CoM over the support polygon).
        let toes_x = contacts
            .iter()
            .map(|c| c.position_world_m[0] + c.half_extents_m[0])
            .fold(f64::NEG_INFINITY, f64::max);
        let ahead = Point3::new(toes_x + 0.05, com.y, com.z);
        let r = b.radius_at(ahead).unwrap().unwrap();
        assert!(r < 0.0, "{r}");
        // Just inside the toes the margin is positive but smaller than at the optimum.
        let inside = Point3::new(toes_x - 0.02, com.y, com.z);
        let r = b.radius_at(inside).unwrap().unwrap();
        assert!(r > 0.0 && r < r_free, "{r} vs {r_free}");
    }
}
