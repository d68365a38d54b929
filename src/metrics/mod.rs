//! Accuracy metrics. Filled by the accuracy issue.
