//! Integration tests: fuse.
