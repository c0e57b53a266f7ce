//! Shared test fixtures: the shipped HRP-4-class robot and the example plan.

use std::path::PathBuf;

use planner::robot::{load_robot, LoadOptions, LoadedRobot};

pub fn hrp4() -> LoadedRobot {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/robots/hrp4/hrp4.robot.json");
    match load_robot(&path, &LoadOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("shipped robot does not load: {e}"),
    }
}

pub fn example_plan() -> planner::plan::LoadedPlan {
    let text = include_str!("../../../planner/src/plan/testdata/example.plan.json");
    match planner::plan::parse_plan_json(text, std::path::Path::new("example.plan.json")) {
        Ok(p) => p,
        Err(e) => panic!("example plan: {e}"),
    }
}

/// The test binary's allocator: the system's, counting each thread's allocations (the
/// zero-allocation test reads its own thread's count while other tests run beside it).
pub struct CountingAllocator;

std::thread_local! {
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

// SAFETY: every call is forwarded to `System` unchanged; the count is a thread-local `Cell`
// with a const initialiser, which does not allocate.
unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: as `System::alloc`, with the caller's layout.
        unsafe { std::alloc::System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: as `System::realloc`, with the caller's pointer and layout.
        unsafe { std::alloc::System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Allocations made by this thread so far.
pub fn thread_allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}
