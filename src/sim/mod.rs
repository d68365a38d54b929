//! Simulated logs. Filled by the foundation issue.
