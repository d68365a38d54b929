//! Filters: generic UKF and linear KF. Filled by the estimator issue.
