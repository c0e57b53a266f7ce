//! Kinematics cycle at half-sitting: forward kinematics, the four contact-surface Jacobians and the CoM Jacobian.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Matrix3xX, Matrix6xX};
use planner::robot::{
    com_jacobian, forward_kinematics, frame_jacobian, load_robot, LoadOptions, RobotData,
};

fn kinematics(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/robots/hrp4/hrp4.robot.json");
    let robot = match load_robot(&path, &LoadOptions::default()) {
        Ok(robot) => robot,
        Err(e) => panic!("{e}"),
    };
    let model = &robot.model;
    let q = robot.description.half_sitting(model);
    let surfaces: Vec<_> = ["RightFoot", "LeftFoot", "RightHandPad", "LeftHandBlock"]
        .iter()
        .filter_map(|name| model.frame_id(name))
        .collect();
    assert_eq!(surfaces.len(), 4, "the four contact surfaces");
    let mut data = RobotData::new(model);
    let mut jac_surfaces = vec![Matrix6xX::zeros(model.nv()); surfaces.len()];
    let mut jac_com = Matrix3xX::zeros(model.nv());

    c.bench_function("fk_4_surface_jacobians_com_jacobian_half_sitting", |b| {
        b.iter(|| {
            forward_kinematics(model, &mut data, black_box(&q));
            for (frame, jac) in surfaces.iter().zip(jac_surfaces.iter_mut()) {
                frame_jacobian(model, &data, *frame, jac);
            }
            com_jacobian(model, &mut data, &mut jac_com);
            black_box((&jac_surfaces, &jac_com));
        })
    });
    c.bench_function("fk_only_half_sitting", |b| {
        b.iter(|| forward_kinematics(model, &mut data, black_box(&q)))
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
