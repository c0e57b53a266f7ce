//! Multi-contact planning for humanoids.
