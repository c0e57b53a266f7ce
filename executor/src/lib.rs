//! The executor: runs multi-contact plans through a whole-body admittance controller, on rapier
//! physics or on a real HRP-4 over its UDP link.
//!
//! Mostly not implemented yet (see README.md, "Status"). It fixes the dependency direction (the
//! executor reuses the planner's balance core online, every control cycle) and holds [`udp`], the
//! HRP-4 link's wire protocol (codec and handshake, no sockets yet), and [`log`]: the run log
//! (MCAP), its end-of-run summary and plots.

pub use planner::balance;

pub mod backend;
pub mod control;
pub mod execution;
pub mod log;
pub mod sim;
pub mod udp;
