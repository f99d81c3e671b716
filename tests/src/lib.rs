//! genu-tests: scenario tests that cross crates live in `tests/tests/*.rs`.
