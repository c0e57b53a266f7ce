//! Reading a plan file: parse errors with line, column and field; then the rules that make a
//! plan well-formed (known format, surfaces, names, numbers), as bad input rather than infeasibility.

use std::path::Path;

use nalgebra::Vector3;

use super::completion::{Completion, COM_REGION_TOLERANCE_M};
use super::format::{Plan, PLAN_FORMAT};
use super::joint_margin::MAX_JOINT_LIMIT_MARGIN_RAD;
use crate::error::{finite, Error, InvalidValue};
use crate::input_bounds::{
    self, components_at_most, in_range, position_m, positive_at_most, rpy_rad, MAX_FORCE_N,
};
use crate::json_file::{invalid_in, parse_json, read_text};
use crate::robot::collision::Obstacle;
use crate::scenario::{surfaces_from_files, Surface};
use crate::stance::STANDARD_GRAVITY_MPS2;

/// A parsed plan whose every field is well-formed (its states may still be infeasible). Built
/// only by [`check_plan`] (outside this crate), so the checks may rely on its rules (e.g. ≥ 2 waypoints).
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct LoadedPlan {
    pub plan: Plan,
    pub surfaces: Vec<Surface>,
    pub obstacles: Vec<Obstacle>,
    pub gravity_world_mps2: Vector3<f64>,
}

impl LoadedPlan {
    /// The surface named `name` (every contact's surface exists once loaded).
    pub fn surface(&self, name: &str) -> Option<&Surface> {
        self.surfaces.iter().find(|s| s.name == name)
    }
}

fn positive(field: &str, v: f64) -> Result<(), InvalidValue> {
    if finite(field, v)? <= 0.0 {
        return Err(InvalidValue::new(field, format!("must be > 0, got {v}")));
    }
    Ok(())
}

fn finite_all(field: &str, v: &[f64]) -> Result<(), InvalidValue> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

/// A `com_in_region` completion at `field`: a finite, non-empty box that holds the state's own
/// CoM target (`com_field`), a hold ≥ 0 and a timeout > 0.
fn check_com_region(
    field: &str,
    com_field: &str,
    com: [f64; 3],
    (min, max): (&[f64; 3], &[f64; 3]),
    hold_s: f64,
    timeout_s: f64,
) -> Result<(), InvalidValue> {
    finite_all(&format!("{field}.min_world_m"), min)?;
    finite_all(&format!("{field}.max_world_m"), max)?;
    if let Some(i) = (0..3).find(|&i| min[i] > max[i]) {
        return Err(InvalidValue::new(
            format!("{field}.max_world_m[{i}]"),
            format!("{} is below min_world_m[{i}] = {}", max[i], min[i]),
        ));
    }
    finite(&format!("{field}.hold_s"), hold_s)?;
    if hold_s < 0.0 {
        return Err(InvalidValue::new(
            format!("{field}.hold_s"),
            format!("must be ≥ 0, got {hold_s}"),
        ));
    }
    positive(&format!("{field}.timeout_s"), timeout_s)?;
    if hold_s >= timeout_s {
        return Err(InvalidValue::new(
            format!("{field}.timeout_s"),
            format!("{timeout_s} s leaves no time to hold the region for {hold_s} s"),
        ));
    }
    if let Some(i) = (0..3).find(|&i| {
        com[i] < min[i] - COM_REGION_TOLERANCE_M || com[i] > max[i] + COM_REGION_TOLERANCE_M
    }) {
        return Err(InvalidValue::new(
            format!("{com_field}[{i}]"),
            format!(
                "{:.4} m is outside the state's com_in_region [{:.4}, {:.4}] m",
                com[i], min[i], max[i]
            ),
        ));
    }
    Ok(())
}

/// Checks that `plan` is well-formed and builds its surfaces and obstacles.
pub fn check_plan(plan: Plan) -> Result<LoadedPlan, InvalidValue> {
    if plan.format != PLAN_FORMAT {
        return Err(InvalidValue::new(
            "format",
            format!("expected \"{PLAN_FORMAT}\", got \"{}\"", plan.format),
        ));
    }
    input_bounds::mass_kg("mass_kg", plan.mass_kg)?;
    let gravity = plan
        .gravity_world_mps2
        .unwrap_or([0.0, 0.0, -STANDARD_GRAVITY_MPS2]);
    input_bounds::gravity_mps2("gravity_world_mps2", gravity)?;
    finite("margin", plan.margin)?;
    if let Some(m) = plan.torque_margin {
        if !(finite("torque_margin", m)? >= 0.0 && m < 1.0) {
            return Err(InvalidValue::new(
                "torque_margin",
                format!("must be in [0, 1), got {m}"),
            ));
        }
    }
    if let Some(m) = plan.joint_limit_margin_rad {
        if !(finite("joint_limit_margin_rad", m)? >= 0.0 && m <= MAX_JOINT_LIMIT_MARGIN_RAD) {
            return Err(InvalidValue::new(
                "joint_limit_margin_rad",
                format!("must be in [0, {MAX_JOINT_LIMIT_MARGIN_RAD}] rad, got {m}"),
            ));
        }
    }
    let surfaces = surfaces_from_files(&plan.surfaces)?;
    let obstacles = crate::stance::StanceFile {
        description: None,
        mass_kg: plan.mass_kg,
        gravity_world_mps2: gravity,
        com: crate::stance::ComFile::Free {
            target_world_m: [0.0; 3],
        },
        contacts: Vec::new(),
        obstacles: plan.obstacles.clone(),
    }
    .obstacles()?;
    if plan.states.is_empty() {
        return Err(InvalidValue::new(
            "states",
            "a plan needs at least one state",
        ));
    }
    for (i, state) in plan.states.iter().enumerate() {
        let field = format!("states[{i}]");
        if state.name.trim().is_empty() {
            return Err(InvalidValue::new(
                format!("{field}.name"),
                "must not be empty",
            ));
        }
        if let Some(j) = plan.states[..i].iter().position(|s| s.name == state.name) {
            return Err(InvalidValue::new(
                format!("{field}.name"),
                format!("`{}` is already the name of states[{j}]", state.name),
            ));
        }
        positive(&format!("{field}.duration_s"), state.duration_s)?;
        position_m(
            &format!("{field}.com_target_world_m"),
            state.com_target_world_m,
        )?;
        finite(&format!("{field}.chebyshev_radius"), state.chebyshev_radius)?;
        for (k, c) in state.contacts.iter().enumerate() {
            let cf = format!("{field}.contacts[{k}]");
            c.to_fixed_contact().map_err(|e| e.within(&cf))?;
            if !surfaces.iter().any(|s| s.name == c.surface) {
                return Err(InvalidValue::new(
                    format!("{cf}.surface"),
                    format!("no surface of the plan is named `{}`", c.surface),
                ));
            }
            components_at_most(
                &format!("{cf}.force_target_local_n"),
                &c.force_target_local_n,
                MAX_FORCE_N,
                "N",
            )?;
            if let Some(t) = &c.normal_force {
                let nf = format!("{cf}.normal_force");
                finite(&format!("{nf}.target_n"), t.target_n)?;
                finite(&format!("{nf}.from_n"), t.start_n())?;
                if t.target_n < 0.0 || t.start_n() < 0.0 {
                    return Err(InvalidValue::new(
                        nf,
                        "a unilateral contact cannot pull: forces must be ≥ 0 N",
                    ));
                }
                in_range(&format!("{nf}.target_n"), t.target_n, 0.0, MAX_FORCE_N, "N")?;
                in_range(&format!("{nf}.from_n"), t.start_n(), 0.0, MAX_FORCE_N, "N")?;
                finite(&format!("{nf}.ramp_duration_s"), t.ramp_duration_s)?;
                if t.ramp_duration_s < 0.0 {
                    return Err(InvalidValue::new(
                        format!("{nf}.ramp_duration_s"),
                        "must be ≥ 0 s",
                    ));
                }
                positive_at_most(
                    &format!("{nf}.tolerance_n"),
                    t.tolerance_n,
                    MAX_FORCE_N,
                    "N",
                )?;
            }
            for (j, other) in state.contacts[..k].iter().enumerate() {
                if other.name == c.name || other.limb == c.limb {
                    return Err(InvalidValue::new(
                        format!("{cf}.name"),
                        format!(
                            "contacts[{j}] already has this name or limb (`{}`, `{}`)",
                            c.name, c.limb
                        ),
                    ));
                }
            }
        }
        for (k, t) in state.trajectories.iter().enumerate() {
            let tf = format!("{field}.trajectories[{k}]");
            if !state.contacts.iter().any(|c| c.name == t.contact) {
                return Err(InvalidValue::new(
                    format!("{tf}.contact"),
                    format!("the state has no contact named `{}`", t.contact),
                ));
            }
            if state.trajectories[..k]
                .iter()
                .any(|o| o.contact == t.contact)
            {
                return Err(InvalidValue::new(
                    format!("{tf}.contact"),
                    format!("`{}` already has a trajectory in this state", t.contact),
                ));
            }
            positive(
                &format!("{tf}.limits.max_velocity_mps"),
                t.limits.max_velocity_mps,
            )?;
            positive(
                &format!("{tf}.limits.max_acceleration_mps2"),
                t.limits.max_acceleration_mps2,
            )?;
            positive(
                &format!("{tf}.limits.max_jerk_mps3"),
                t.limits.max_jerk_mps3,
            )?;
            if t.waypoints.len() < 2 {
                return Err(InvalidValue::new(
                    format!("{tf}.waypoints"),
                    format!("needs at least 2 waypoints, got {}", t.waypoints.len()),
                ));
            }
            for (w, p) in t.waypoints.iter().enumerate() {
                let wf = format!("{tf}.waypoints[{w}]");
                finite(&format!("{wf}.time_s"), p.time_s)?;
                position_m(&format!("{wf}.position_world_m"), p.position_world_m)?;
                rpy_rad(&format!("{wf}.rpy_world_rad"), p.rpy_world_rad)?;
            }
        }
        if state.completion.is_empty() {
            return Err(InvalidValue::new(
                format!("{field}.completion"),
                "needs at least one completion condition",
            ));
        }
        for (k, c) in state.completion.iter().enumerate() {
            if let Completion::NormalForceReached {
                contact,
                target_n,
                tolerance_n,
                timeout_s,
            } = c
            {
                let cf = format!("{field}.completion[{k}].normal_force_reached");
                if !state.contacts.iter().any(|c| &c.name == contact) {
                    return Err(InvalidValue::new(
                        format!("{cf}.contact"),
                        format!("the state has no contact named `{contact}`"),
                    ));
                }
                in_range(&format!("{cf}.target_n"), *target_n, 0.0, MAX_FORCE_N, "N")?;
                positive_at_most(&format!("{cf}.tolerance_n"), *tolerance_n, MAX_FORCE_N, "N")?;
                positive(&format!("{cf}.timeout_s"), *timeout_s)?;
            }
            if let Completion::ComInRegion {
                min_world_m,
                max_world_m,
                hold_s,
                timeout_s,
            } = c
            {
                check_com_region(
                    &format!("{field}.completion[{k}].com_in_region"),
                    &format!("{field}.com_target_world_m"),
                    state.com_target_world_m,
                    (min_world_m, max_world_m),
                    *hold_s,
                    *timeout_s,
                )?;
            }
        }
    }
    super::bounds::check_bounds(&plan)?;
    Ok(LoadedPlan {
        plan,
        surfaces,
        obstacles,
        gravity_world_mps2: Vector3::from(gravity),
    })
}

/// Parses and checks a plan from JSON text; `file` is only used in messages.
pub fn parse_plan_json(text: &str, file: &Path) -> Result<LoadedPlan, Error> {
    let plan: Plan = parse_json(text, file)?;
    check_plan(plan).map_err(|source| invalid_in(text, file, source))
}

/// Reads, parses and checks a plan file.
pub fn load_plan_file(path: &Path) -> Result<LoadedPlan, Error> {
    parse_plan_json(&read_text(path)?, path)
}
