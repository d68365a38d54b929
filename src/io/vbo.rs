//! vbo reader. Filled by the accuracy issue.
