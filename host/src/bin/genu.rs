//! The `genu` command line.
fn main() {}
