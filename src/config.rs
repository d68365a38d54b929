//! Estimator configuration (TOML). Filled by the estimator issue.
