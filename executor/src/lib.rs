//! The executor: runs multi-contact plans through a whole-body admittance controller, on rapier
//! physics or on a real HRP-4 over its UDP link.
//!
//! Not implemented yet (see README.md, "Status"): today this crate only fixes the dependency
//! direction: the executor reuses the planner's balance core online, every control cycle.

pub use planner::balance;
