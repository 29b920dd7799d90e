//! The `vsrehab` command-line tool.
fn main() {}
