//! Reports. Filled by the accuracy issue.
