//! PNG figures. Filled by the accuracy issue.
