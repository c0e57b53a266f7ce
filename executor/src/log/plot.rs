//! PNG plots of a run log (placeholder until written).
