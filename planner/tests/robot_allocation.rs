//! The per-cycle robot algorithms allocate nothing once `RobotData` exists (counting global allocator).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;

use nalgebra::{DVector, Matrix3xX, Matrix6xX};
use planner::robot::{
    com_jacobian, crba, forward_kinematics, frame_jacobian, integrate_into, load_robot, rnea,
    LoadOptions, RobotData,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts calls on the current thread.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|n| n.get())
}

#[test]
fn robot_cycle_does_not_allocate() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/robots/hrp4/hrp4.robot.json");
    let robot = match load_robot(&path, &LoadOptions::default()) {
        Ok(robot) => robot,
        Err(e) => panic!("{e}"),
    };
    let model = &robot.model;
    let q = robot.description.half_sitting(model);
    let v = DVector::from_element(model.nv(), 0.1);
    let a = DVector::from_element(model.nv(), -0.2);
    let mut q_next = q.clone();
    let frames: Vec<_> = robot
        .description
        .surfaces
        .iter()
        .filter_map(|s| model.frame_id(&s.name))
        .collect();
    let mut data = RobotData::new(model);
    let mut jac = Matrix6xX::zeros(model.nv());
    let mut jac_com = Matrix3xX::zeros(model.nv());
    let g = model.gravity_world();

    // The counter sees allocations on this thread.
    let probe_before = allocations();
    let probe: Vec<u8> = Vec::with_capacity(16);
    assert!(allocations() > probe_before && probe.capacity() >= 16);

    let before = allocations();
    for _ in 0..3 {
        forward_kinematics(model, &mut data, &q);
        for &f in &frames {
            frame_jacobian(model, &data, f, &mut jac);
        }
        com_jacobian(model, &mut data, &mut jac_com);
        crba(model, &mut data, &q);
        rnea(model, &mut data, &q, &v, &a, &g);
        integrate_into(model, &q, &v, 0.005, &mut q_next);
    }
    assert_eq!(allocations() - before, 0, "allocations in the cycle");
}
