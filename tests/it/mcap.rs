//! Integration tests: mcap.
