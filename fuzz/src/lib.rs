//! The cases of the `cargo fuzz` targets, as a library so that the stable
//! workspace's tests can run them too (`crates/selfi-transport/tests/fuzz_seed_corpus.rs`
//! includes `wire_case.rs` by path).

pub mod wire_case;
