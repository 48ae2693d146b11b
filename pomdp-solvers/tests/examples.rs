//! The examples in `examples/` run, with their own checks, as part of the
//! test suite.

#[path = "../examples/light_dark.rs"]
mod light_dark;

#[test]
fn light_dark_runs() {
    light_dark::main().unwrap();
}
