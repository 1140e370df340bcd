//! The lone sphere of `cases/validate_settling.toml` settling in a box whose
//! melt is solved on a grid agrees with the grid-free result (U_Stokes here,
//! η = 1 Pa s, d = 1 mm, Re ≈ 1e-3) once the cells are large against the
//! sphere.
//!
//! A coupled sphere drags the melt of its own cell with it, and the drag law
//! then sees that self-induced melt velocity as if it were the undisturbed
//! one: the sphere settles faster. The disturbance falls with the cell's
//! solid fraction, (d/h)³: measured +35 % at h = 2.5 d, +11 % at 5 d, +1.0 %
//! at 10 d, +0.16 % at 20 d, +0.02 % at 40 d. Tolerances: 1.5 % at 10 d and
//! 0.5 % at 20 d (the box is four cells wide, the sphere on its axis, the
//! walls 2 cells away). Cell binning, creeping flow (advection off).

use super::settling::{settling_speed, stokes_speed};
use super::{set, Check};

/// (cell size in diameters; box width and height, m; cells; tolerance).
const BOXES: [(f64, f64, f64, [usize; 3], f64); 2] = [
    (10.0, 0.04, 0.05, [4, 5, 4], 0.015),
    (20.0, 0.08, 0.06, [4, 3, 4], 0.005),
];

pub fn run() -> Result<Vec<Check>, String> {
    let grid_free = settling_speed(&[])?;
    let stokes = stokes_speed(1500.0, 9.81, 1e-3, 1.0);
    let mut checks = vec![Check::relative(
        "grid-free settling speed",
        grid_free,
        stokes,
        0.01,
        "m/s, U_Stokes",
    )];
    for (diameters, width, height, cells, tolerance) in BOXES {
        let centre = 0.5 * width;
        let start = height - 0.005;
        let overrides = set(&[
            &format!("domain.hi=[{width}, {height}, {width}]"),
            &format!("initial.region.0.particles=[[{centre}, {start}, {centre}, 1e-3]]"),
            &format!("fluid.grid.cells=[{}, {}, {}]", cells[0], cells[1], cells[2]),
            "fluid.grid.advection=false",
        ]);
        let speed = settling_speed(&overrides)?;
        checks.push(Check::relative(
            format!("settling speed on a grid of {diameters} d cells vs grid-free"),
            speed,
            grid_free,
            tolerance,
            "m/s; faster by the self-induced melt velocity of the sphere's cell",
        ));
    }
    Ok(checks)
}
