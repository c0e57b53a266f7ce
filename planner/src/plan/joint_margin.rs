//! Check `joint_limits`: the end-of-state posture keeps every limited joint at least the plan's
//! `joint_limit_margin_rad` inside its range (the IK's limit avoidance aims at this margin and
//! gives it up only where the stance needs it; see [`crate::ik::IkSettings`]).

use nalgebra::DVector;

use crate::ik::joint_limit_margins;
use crate::robot::RobotModel;

/// Largest `joint_limit_margin_rad` a plan or a scenario may ask, rad: beyond it the margin
/// would close most of HRP-4's ranges (its wrist pitch spans ±1.57 rad, its knee 0–2.62 rad).
pub const MAX_JOINT_LIMIT_MARGIN_RAD: f64 = 0.5;

/// Slack on the margin, rad: the IK's bounds hold to the QP's roundoff.
const MARGIN_SLACK_RAD: f64 = 1e-9;

/// `Ok`: the smallest margin and its joint; `Err`: the first joint (in model order) closer to
/// a limit than `margin_rad`, with its value and that limit.
pub fn check_joint_margins(
    model: &RobotModel,
    q: &DVector<f64>,
    margin_rad: f64,
) -> Result<String, String> {
    let margins = joint_limit_margins(model, q);
    if let Some(m) = margins
        .iter()
        .find(|m| m.margin < margin_rad - MARGIN_SLACK_RAD)
    {
        return Err(format!(
            "{} at {:.4} rad is {:.4} rad from its {} limit {:.4} rad (margin {} rad)",
            m.joint, m.value, m.margin, m.side, m.limit, margin_rad
        ));
    }
    Ok(
        match margins.iter().min_by(|a, b| a.margin.total_cmp(&b.margin)) {
            Some(m) => format!(
                "smallest margin {:.4} rad ({} at {:.4} rad, {} limit {:.4} rad; required {} rad)",
                m.margin, m.joint, m.value, m.side, m.limit, margin_rad
            ),
            None => "no limited joint".to_owned(),
        },
    )
}
