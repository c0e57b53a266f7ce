//! Randomised robustness of `planner plan` (seeded, 20 variants): library scenarios with their
//! surfaces moved in their own plane by up to 3 cm (obstacles of the same name with them) and
//! every μ scaled by up to ±10 % (a start contact's μ kept within its surface's) never make the
//! planner exit 3 (the search emitted a plan its own validation rejects); a plan it writes passes
//! `planner validate`. Its first run found one: a start contact's μ above its surface's was
//! planned with and then rejected by `surface_friction` (now bad input, exit 2).

use nalgebra::{UnitQuaternion, Vector3};
use scenario_tests::{planner, scratch_dir, stderr, stdout, workspace_root};
use serde_json::{json, Value};

/// Scenarios the search answers in seconds (plans, or a clean "no plan").
const SCENARIOS: [&str; 7] = [
    "flat-step-forward",
    "flat-sidestep",
    "flat-walk-footsteps",
    "flat-turn-30deg",
    "slide-foot-forward",
    "slide-foot-sideways",
    "infeasible-gap",
];
const VARIANTS: usize = 20;
const SHIFT_M: f64 = 0.03;
const FRICTION_FACTOR: f64 = 0.1;

/// xorshift64*: a fixed sequence for a fixed seed, in [-1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        2.0 * (x as f64 / (1u64 << 53) as f64) - 1.0
    }
}

fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    )
}

/// `scenario` with each surface shifted along its own x and y axes and its μ scaled; an obstacle
/// named like a surface moves with it; the robot directory made absolute.
fn perturbed(mut scenario: Value, rng: &mut Rng) -> Value {
    let robot = workspace_root().join("environments/robots/hrp4");
    scenario["robot"] = json!(robot.display().to_string());
    let mut shifts = Vec::new();
    for s in scenario["surfaces"].as_array_mut().unwrap() {
        let rpy = vec3(&s["rpy_world_rad"]);
        let r = UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z);
        let shift = r * Vector3::new(SHIFT_M * rng.next(), SHIFT_M * rng.next(), 0.0);
        let p = vec3(&s["position_world_m"]) + shift;
        s["position_world_m"] = json!([p.x, p.y, p.z]);
        let mu = s["friction"].as_f64().unwrap() * (1.0 + FRICTION_FACTOR * rng.next());
        s["friction"] = json!(mu);
        shifts.push((s["name"].as_str().unwrap().to_owned(), shift, mu));
    }
    // A start contact keeps its μ within its surface's (a higher one is bad input, exit 2).
    for c in scenario["start"]["contacts"].as_array_mut().unwrap() {
        if let Some((_, _, mu)) = shifts.iter().find(|(n, ..)| c["surface"] == n.as_str()) {
            let own = c["contact"]["friction"].as_f64().unwrap_or(*mu);
            c["contact"]["friction"] = json!(own.min(*mu));
        }
    }
    if let Some(obstacles) = scenario["obstacles"].as_array_mut() {
        for o in obstacles {
            if let Some((_, shift, _)) = shifts.iter().find(|(n, ..)| o["name"] == n.as_str()) {
                let p = vec3(&o["position_world_m"]) + shift;
                o["position_world_m"] = json!([p.x, p.y, p.z]);
            }
        }
    }
    scenario
}

#[test]
fn perturbed_library_scenarios_never_emit_a_plan_their_validation_rejects() {
    let dir = scratch_dir("plan_random", "variants");
    let mut rng = Rng(2021);
    let mut planned = 0;
    for k in 0..VARIANTS {
        let name = SCENARIOS[k % SCENARIOS.len()];
        let path = workspace_root().join(format!(
            "environments/scenarios/library/{name}.scenario.json"
        ));
        let scenario: Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let file = dir.join(format!("{k:02}-{name}.scenario.json"));
        std::fs::write(&file, perturbed(scenario, &mut rng).to_string()).unwrap();
        let out = dir.join(format!("{k:02}-{name}.plan.json"));
        let o = planner(&[
            "plan",
            file.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let code = o.status.code();
        // 0: planned, 1: no plan. 3 (internal) is the failure this test looks for; 2 would be
        // a perturbation the scenario format rejects (the variant then tests nothing).
        assert!(
            matches!(code, Some(0 | 1)),
            "variant {k} ({name}) exited {code:?}\n{}\n{}",
            stdout(&o),
            stderr(&o)
        );
        if code == Some(0) {
            planned += 1;
            let v = planner(&["validate", out.to_str().unwrap()]);
            assert_eq!(v.status.code(), Some(0), "variant {k}: {}", stdout(&v));
        }
    }
    eprintln!("{planned} of {VARIANTS} variants planned and validated");
    // The perturbations are small: most variants of feasible scenarios still plan.
    assert!(
        planned >= VARIANTS / 2,
        "only {planned} of {VARIANTS} planned"
    );
}
