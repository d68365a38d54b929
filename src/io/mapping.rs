//! Column and topic mapping file (TOML): other headers, units and topics.
/// How to find the SPEC's columns and topics in a user's files.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mapping {}
