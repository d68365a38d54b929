//! Integration tests: cep.
