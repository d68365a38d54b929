//! The estimator pipeline. Filled by the estimator issue.
