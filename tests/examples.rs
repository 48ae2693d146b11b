//! Every example in `examples/` runs, with its own checks, as part of the
//! test suite.

#[path = "../examples/crying_baby.rs"]
mod crying_baby;
#[path = "../examples/grid_localisation.rs"]
mod grid_localisation;

#[test]
fn crying_baby_runs() {
    crying_baby::main().unwrap();
}

#[test]
fn grid_localisation_runs() {
    grid_localisation::main().unwrap();
}

#[test]
fn the_maze_sums_slips_into_walls() {
    let (model, warnings) = grid_localisation::maze().unwrap();
    assert!(warnings.iter().any(|w| w.contains("summed")), "{warnings:?}");
    // From the north-west corner, north slips are walls: north stays put
    // with 0.8 (the wall) + 0.1 (the west wall), and slips east with 0.1.
    let corner = model.state_index("x1y1").unwrap();
    let east = model.state_index("x2y1").unwrap();
    assert!((model.transition(0).get(corner, corner) - 0.9).abs() < 1e-12);
    assert!((model.transition(0).get(corner, east) - 0.1).abs() < 1e-12);
}
