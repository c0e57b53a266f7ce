//! A kinematic test backend, independent of rapier: the joints follow their targets exactly, the
//! floating base follows from one fixed foot (the anchor) staying on its planned pose, and the
//! robot's other contact patches touch the environment's surfaces through stiff linear springs
//! at their four corners (normal force `k·penetration`, Coulomb friction `μ f_n` against the
//! corner's sliding velocity, regularised below `SLIP_SPEED_MPS`). The support feet carry what
//! gravity and the springs leave (the minimum-norm wrench distribution over the feet). F/T
//! readings are these wrenches in the sensor frames; the IMU reads the base's motion.

use nalgebra::{DMatrix, DVector, Isometry3, UnitQuaternion, Vector3};

use planner::robot::configuration::set_base_pose;
use planner::robot::{
    center_of_mass, forward_kinematics, FrameId, LoadedRobot, RobotData, RobotModel,
};

use crate::backend::{BackendError, ForceSensorReading, ImuReading, JointTargets, Robot, Sensors};

/// Below this tangential speed friction is viscous (`μ f_n v / SLIP_SPEED_MPS`), m/s.
pub const SLIP_SPEED_MPS: f64 = 1e-4;

/// A spring surface of the environment.
#[derive(Clone, Debug)]
pub struct SpringSurface {
    /// Surface frame: z the normal, out of the surface (into the robot).
    pub pose_world_surface: Isometry3<f64>,
    pub friction: f64,
    /// Extent of the surface along its x and y, m.
    pub half_extents_m: [f64; 2],
    /// Total normal stiffness of a patch pressed flat, N/m (k/4 per corner).
    pub stiffness_n_per_m: f64,
}

struct Patch {
    frame: FrameId,
    half_extents: [f64; 2],
    corners_prev_world: Option<[Vector3<f64>; 4]>,
}

struct Sensor {
    name: String,
    frame: FrameId,
    body: usize,
}

/// The kinematic robot.
pub struct KinematicRobot {
    model: RobotModel,
    data: RobotData,
    joint_names: Vec<String>,
    q_index: Vec<usize>,
    q: DVector<f64>,
    dt_s: f64,
    anchor: (FrameId, Isometry3<f64>),
    supports: Vec<(FrameId, usize)>,
    patches: Vec<Patch>,
    pub surfaces: Vec<SpringSurface>,
    sensors_def: Vec<Sensor>,
    sensors: Sensors,
    base_history: Vec<Isometry3<f64>>,
    /// Last spring wrench per patch (world force, N), for tests.
    pub patch_forces_world_n: Vec<Vector3<f64>>,
}

impl KinematicRobot {
    /// `joints_rad` in the model's actuated order; `anchor` the surface frame held at its pose
    /// (`anchor_pose`); `supports` the surfaces (including the anchor) that carry the rest of
    /// the load; `spring_patches` the robot surfaces that touch `surfaces` through springs.
    pub fn new(
        robot: &LoadedRobot,
        joints_rad: &[f64],
        anchor: (&str, Isometry3<f64>),
        supports: &[&str],
        spring_patches: &[&str],
        surfaces: Vec<SpringSurface>,
        dt_s: f64,
    ) -> Self {
        let model = robot.model.clone();
        let frame = |n: &str| model.frame_id(n).unwrap_or_else(|| panic!("no frame {n}"));
        let joint_names: Vec<String> = model.actuated_joints().map(|j| j.name.clone()).collect();
        let q_index: Vec<usize> = model.actuated_joints().map(|j| j.idx_q).collect();
        let mut q = planner::robot::neutral(&model);
        for (k, &v) in q_index.iter().zip(joints_rad) {
            q[*k] = v;
        }
        let patches = spring_patches
            .iter()
            .map(|n| {
                let spec = robot
                    .description
                    .surfaces
                    .iter()
                    .find(|s| s.name == *n)
                    .unwrap_or_else(|| panic!("no surface {n}"));
                Patch {
                    frame: frame(n),
                    half_extents: spec.half_extents_m,
                    corners_prev_world: None,
                }
            })
            .collect();
        let sensors_def: Vec<Sensor> = robot
            .description
            .force_sensors
            .iter()
            .map(|s| {
                let f = frame(&s.frame);
                Sensor {
                    name: s.name.clone(),
                    frame: f,
                    body: model.frame(f).body,
                }
            })
            .collect();
        let n_patches = spring_patches.len();
        let mut me = Self {
            data: RobotData::new(&model),
            joint_names,
            q_index,
            q,
            dt_s,
            anchor: (frame(anchor.0), anchor.1),
            supports: supports
                .iter()
                .map(|n| {
                    let f = frame(n);
                    (f, model.frame(f).body)
                })
                .collect(),
            patches,
            surfaces,
            sensors_def,
            sensors: Sensors {
                cycle: 0,
                time_s: 0.0,
                joint_positions_rad: vec![],
                joint_velocities_radps: vec![],
                force_sensors: vec![],
                imu: ImuReading {
                    orientation_world_imu: UnitQuaternion::identity(),
                    angular_velocity_imu_radps: Vector3::zeros(),
                    linear_acceleration_imu_mps2: Vector3::zeros(),
                },
            },
            base_history: Vec::new(),
            patch_forces_world_n: vec![Vector3::zeros(); n_patches],
            model,
        };
        me.step_physics(true);
        me
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The true configuration.
    pub fn q(&self) -> &DVector<f64> {
        &self.q
    }

    /// Kinematics at the true configuration.
    pub fn data(&self) -> &RobotData {
        &self.data
    }

    /// Places the base so the anchor is on its pose, computes the contact wrenches and sensors.
    fn step_physics(&mut self, first: bool) {
        let model = &self.model;
        set_base_pose(model, &mut self.q, &Isometry3::identity());
        forward_kinematics(model, &mut self.data, &self.q);
        let pose_base_anchor = self.data.pose_world_frame[self.anchor.0 .0];
        let base = self.anchor.1 * pose_base_anchor.inverse();
        set_base_pose(model, &mut self.q, &base);
        forward_kinematics(model, &mut self.data, &self.q);
        let com = center_of_mass(model, &mut self.data);
        let gravity = Vector3::new(0.0, 0.0, -9.80665);
        let mass = model.total_mass_kg();

        // Spring contacts: (body, force world, moment about the world origin).
        let mut wrenches: Vec<(usize, Vector3<f64>, Vector3<f64>)> = Vec::new();
        for (i, patch) in self.patches.iter_mut().enumerate() {
            let pose = self.data.pose_world_frame[patch.frame.0];
            let [hx, hy] = patch.half_extents;
            let corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
                .map(|(x, y)| pose * nalgebra::Point3::new(x, y, 0.0))
                .map(|p| p.coords);
            let mut force_total = Vector3::zeros();
            let mut moment_total = Vector3::zeros();
            for surface in &self.surfaces {
                let n = surface.pose_world_surface.rotation * Vector3::z();
                let o = surface.pose_world_surface.translation.vector;
                for (c, p) in corners.iter().enumerate() {
                    let depth = -n.dot(&(p - o));
                    if depth <= 0.0 {
                        continue;
                    }
                    // Only on the surface, and not from behind it.
                    let local = surface.pose_world_surface.inverse() * nalgebra::Point3::from(*p);
                    if local.x.abs() > surface.half_extents_m[0]
                        || local.y.abs() > surface.half_extents_m[1]
                        || depth > 0.05
                    {
                        continue;
                    }
                    let f_n = surface.stiffness_n_per_m / 4.0 * depth;
                    let v = match (&patch.corners_prev_world, first) {
                        (Some(prev), false) => (p - prev[c]) / self.dt_s,
                        _ => Vector3::zeros(),
                    };
                    let v_t = v - n * n.dot(&v);
                    let speed = v_t.norm();
                    let f_t = -surface.friction * f_n * v_t / speed.max(SLIP_SPEED_MPS);
                    let f = n * f_n + f_t;
                    force_total += f;
                    moment_total += p.cross(&f);
                }
            }
            patch.corners_prev_world = Some(corners);
            self.patch_forces_world_n[i] = force_total;
            wrenches.push((model.frame(patch.frame).body, force_total, moment_total));
        }
        // Supports: the minimum-norm wrenches (at the patch centres) that balance the rest.
        let mut f_req = -mass * gravity;
        let mut m_req = -com.cross(&(mass * gravity));
        for (_, f, m) in &wrenches {
            f_req -= f;
            m_req -= m;
        }
        let ns = self.supports.len();
        let mut g = DMatrix::zeros(6, 6 * ns);
        for (s, (frame, _)) in self.supports.iter().enumerate() {
            let p = self.data.pose_world_frame[frame.0].translation.vector;
            for a in 0..3 {
                g[(a, 6 * s + a)] = 1.0;
                g[(3 + a, 6 * s + 3 + a)] = 1.0;
            }
            let px = p.cross_matrix();
            g.view_mut((3, 6 * s), (3, 3)).copy_from(&px);
        }
        let w_req = DVector::from_iterator(6, f_req.iter().chain(m_req.iter()).copied());
        let ggt = &g * g.transpose();
        let x = g.transpose() * ggt.lu().solve(&w_req).unwrap_or_else(|| DVector::zeros(6));
        for (s, (frame, body)) in self.supports.iter().enumerate() {
            let p = self.data.pose_world_frame[frame.0].translation.vector;
            let f = Vector3::new(x[6 * s], x[6 * s + 1], x[6 * s + 2]);
            let tau = Vector3::new(x[6 * s + 3], x[6 * s + 4], x[6 * s + 5]);
            wrenches.push((*body, f, tau + p.cross(&f)));
        }
        // Sensors.
        let mut readings = Vec::with_capacity(self.sensors_def.len());
        for s in &self.sensors_def {
            let pose = self.data.pose_world_frame[s.frame.0];
            let (mut f, mut m) = (Vector3::zeros(), Vector3::zeros());
            for (body, fw, mw) in &wrenches {
                if *body == s.body {
                    f += fw;
                    m += mw;
                }
            }
            let p = pose.translation.vector;
            let r_inv = pose.rotation.inverse();
            readings.push(ForceSensorReading {
                name: s.name.clone(),
                force_sensor_n: r_inv * f,
                torque_sensor_nm: r_inv * (m - p.cross(&f)),
            });
        }
        // IMU from the base's motion.
        self.base_history.push(base);
        if self.base_history.len() > 3 {
            self.base_history.remove(0);
        }
        let dt = self.dt_s;
        let h = &self.base_history;
        let (omega, accel) = match h.len() {
            3 => {
                let w = (h[1].rotation.inverse() * h[2].rotation).scaled_axis() / dt;
                let a = (h[2].translation.vector - 2.0 * h[1].translation.vector
                    + h[0].translation.vector)
                    / (dt * dt);
                (w, a)
            }
            2 => (
                (h[0].rotation.inverse() * h[1].rotation).scaled_axis() / dt,
                Vector3::zeros(),
            ),
            _ => (Vector3::zeros(), Vector3::zeros()),
        };
        self.sensors.joint_positions_rad = self.q_index.iter().map(|&k| self.q[k]).collect();
        self.sensors.force_sensors = readings;
        self.sensors.imu = ImuReading {
            orientation_world_imu: base.rotation,
            angular_velocity_imu_radps: omega,
            linear_acceleration_imu_mps2: base.rotation.inverse() * (accel - gravity),
        };
    }
}

impl Robot for KinematicRobot {
    fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    fn control_period_s(&self) -> f64 {
        self.dt_s
    }

    fn read_sensors(&mut self) -> Result<&Sensors, BackendError> {
        Ok(&self.sensors)
    }

    fn write_targets(&mut self, targets: &JointTargets) -> Result<(), BackendError> {
        if targets.positions_rad.len() != self.q_index.len()
            || targets.positions_rad.iter().any(|v| !v.is_finite())
        {
            return Err(BackendError::InvalidTargets(format!(
                "{} finite targets expected",
                self.q_index.len()
            )));
        }
        for (&k, &v) in self.q_index.iter().zip(&targets.positions_rad) {
            self.q[k] = v;
        }
        self.step_physics(false);
        self.sensors.cycle += 1;
        self.sensors.time_s = self.sensors.cycle as f64 * self.dt_s;
        Ok(())
    }
}
