//! The executor: runs multi-contact plans through a whole-body admittance controller, on rapier
//! physics or on a real HRP-4 over its UDP link.
//!
//! One cycle every 5 ms: a [`backend::Robot`] ([`sim::SimRobot`] on rapier, or [`udp::UdpRobot`]
//! on the real robot's mc_udp link) gives the sensors, [`control::Controller::cycle`] turns them
//! into joint targets (estimator, plan FSM, the planner's Chebyshev QP online, whole-body QP,
//! admittance, friction estimation, safety), [`execution`] logs the cycle ([`log`]: MCAP, summary,
//! plots) and sends the targets. The executor depends on the planner (model, balance core, plan
//! format), never the reverse. Where the controller stands against issue 5's acceptance: README,
//! "Executing plans".

pub use planner::balance;

pub mod backend;
pub mod control;
pub mod execution;
pub mod log;
pub mod sim;
pub mod udp;
