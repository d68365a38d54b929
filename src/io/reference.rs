//! reference reader. Filled by the accuracy issue.
