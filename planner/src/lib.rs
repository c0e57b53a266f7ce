//! Multi-contact planning for humanoids.
pub mod robot;
