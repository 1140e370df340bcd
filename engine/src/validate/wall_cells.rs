//! A uniform suspension is carried at Richardson–Zaki in *every* cell row,
//! the rows beside the floor, the lid and an inlet included: the batch
//! settling scene (`cases/validate_batch_settling.toml`) at ε_f = 0.6, its
//! crystals' settling speed averaged per cell row, in 2D and 3D, in a box
//! periodic in x and z or closed on every side, with both kernels, and over
//! an inlet covering the whole floor (outlet on top) that feeds melt at half
//! the hindered speed.
//!
//! Expected: with Wen–Yu in the Stokes limit the crystals' slip relative to
//! the mixture's volume flux j is U_Stokes ε_f^4.65 (batch_settling.rs): in
//! the closed boxes j = 0, over the inlet j = U_inlet, so each row's
//! j − v_y is U_Stokes ε_f^4.65. The speeds are read after ≥ 100 drag
//! relaxation times, while the crystals have moved 10⁻⁵ of a diameter and
//! the suspension is still uniform. The rows beside a side are where the
//! sampling of ∇p′ and u_f at the crystals must not see the side's
//! conditions on what crosses it (`fluid/cell_fields.rs`).
//!
//! Tolerance: 5 % in every row and every cell of the laterally periodic
//! boxes. Measured before the side cells were reconstructed from the
//! interior (3D, periodic, cell binning): 1.77× in the floor and lid rows,
//! 0.90× next to them (docs/validation.md).
//!
//! A closed box is 6 cells wide. Its side walls hold the suspension's volume
//! flux ε u + Φ v_s to rest (`fluid/solve.rs`, `momentum_system`), so in a
//! closed box (j = 0 everywhere) they exert no force on the uniform state,
//! and every cell must settle at Richardson–Zaki once the start-up
//! transient, a circulation of the whole suspension that only the melt's
//! viscosity damps, has decayed: the speeds are read after
//! `RELAXATION_TIMES` of the mixture's slowest viscous mode across the box,
//! ρ_mix W²/(π² ε η). With an inlet floor the mixture itself flows up
//! (j = U_inlet on average), the side walls hold it back, and j takes a
//! profile across the box; Richardson–Zaki is a statement about the slip
//! relative to the *local* flux, j_local − v = ε (u_f − v), which is checked
//! in every cell of every box; the slip relative to the mean flux is checked
//! too where the mean is the local flux (laterally periodic boxes, closed
//! boxes without an inlet) and shown for a closed box over an inlet.

use super::batch_settling::{lattice_spacing, SCENE, WEN_YU_EXPONENT};
use super::{scene, simulation, Check};

/// The fluid fraction of the suspension.
pub const FLUID_FRACTION: f64 = 0.6;

/// Inlet speed as a fraction of the hindered settling speed.
const INLET_FRACTION: f64 = 0.5;

/// Tolerance on each row's speed.
pub const TOLERANCE: f64 = 0.05;

/// How many e-folding times of the mixture's slowest viscous mode pass
/// before the speeds are read (a start-up circulation decays to e⁻⁵ ≈ 0.7 %).
const RELAXATION_TIMES: f64 = 5.0;

/// One configuration of the box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    pub dimension: usize,
    /// Walls on x and z too (else periodic there).
    pub closed: bool,
    pub smooth: bool,
    /// The floor is an inlet over its whole area, the lid an outlet.
    pub inlet: bool,
}

impl Variant {
    pub fn label(&self) -> String {
        format!(
            "{}D, {}, {}{}",
            self.dimension,
            match (self.closed, self.dimension) {
                (true, _) => "closed",
                (false, 2) => "periodic x",
                _ => "periodic x, z",
            },
            if self.smooth { "cloud-in-cell" } else { "cell binning" },
            if self.inlet { ", inlet floor" } else { "" }
        )
    }
}

/// Every configuration `run` checks.
pub fn variants() -> Vec<Variant> {
    let mut out = Vec::new();
    for dimension in [3, 2] {
        for inlet in [false, true] {
            for closed in [false, true] {
                for smooth in [false, true] {
                    out.push(Variant {
                        dimension,
                        closed,
                        smooth,
                        inlet,
                    });
                }
            }
        }
    }
    out
}

/// The crystals' mean slip over the Richardson–Zaki speed U_Stokes ε_f^4.65.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// Slip relative to the mean volume flux, j − v_y, per cell row, floor to lid.
    pub rows: Vec<f64>,
    /// Of the cell farthest from 1.
    pub worst_cell: f64,
    /// Slip relative to the local volume flux, ε_f (u_f − v)_y, per cell
    /// row, floor to lid.
    pub local_rows: Vec<f64>,
    /// Of the cell farthest from 1.
    pub local_worst_cell: f64,
}

/// Run one variant.
pub fn measure(v: Variant) -> Result<Measured, String> {
    let probe = scene(SCENE, "cases/validate_batch_settling.toml", &[])?;
    let d = probe.species[0].diameter.diameters()?[0];
    let fluid = probe.fluid.as_ref().ok_or("the batch-settling scene needs [fluid]")?;
    let gravity = crate::state::Vec3::from(probe.gravity).norm();
    let stokes = (probe.species[0].density - fluid.density) * gravity * d * d / (18.0 * fluid.viscosity);
    let hindered = stokes * crate::math::pow(FLUID_FRACTION, WEN_YU_EXPONENT);

    let s = lattice_spacing(d, FLUID_FRACTION);
    // Two lattice spacings per cell, as in batch settling: 3 × 8 (× 3) cells,
    // a closed box 6 cells wide (its side walls' share of the rows halves).
    let across = if v.closed { 12 } else { 6 };
    let counts: [usize; 3] = [across, 16, if v.dimension == 3 { across } else { 1 }];
    let cells = counts.map(|n| n.div_ceil(2));
    let rows = cells[1];
    let size = counts.map(|n| n as f64 * s);
    let side = if v.closed { "wall" } else { "periodic" };
    let mut overrides = vec![
        format!("domain.dimension={}", v.dimension),
        format!("domain.hi=[{:e}, {:e}, {:e}]", size[0], size[1], size[2]),
        format!("domain.boundaries=[\"{side}\", \"wall\", \"{side}\"]"),
        format!("initial.region.0.spacing={s:e}"),
        format!("initial.region.0.first=[{0:e}, {0:e}, {0:e}]", 0.5 * s),
        format!("initial.region.0.counts=[{}, {}, {}]", counts[0], counts[1], counts[2]),
        format!("fluid.grid.cells=[{}, {}, {}]", cells[0], cells[1], cells[2]),
        format!("fluid.grid.kernel=\"{}\"", if v.smooth { "smooth" } else { "cell" }),
    ];
    let inlet_speed = if v.inlet { INLET_FRACTION * hindered } else { 0.0 };
    if v.inlet {
        overrides.push("fluid.grid.outlet=\"y_hi\"".into());
        overrides.push(format!(
            "fluid.grid.inlet=[{{ side = \"y_lo\", from = [0.0, 0.0, 0.0], to = [{:e}, 0.0, {:e}], speed = {inlet_speed:e} }}]",
            size[0], size[2]
        ));
    }
    let particle_fraction = 1.0 - FLUID_FRACTION;
    let mixture_density = particle_fraction * probe.species[0].density + FLUID_FRACTION * fluid.density;
    let relaxation =
        mixture_density * size[0] * size[0] / (std::f64::consts::PI.powi(2) * FLUID_FRACTION * fluid.viscosity);
    let duration = probe
        .numerics
        .duration
        .unwrap_or(0.0)
        .max(RELAXATION_TIMES * relaxation);
    overrides.push(format!("numerics.duration={duration:e}"));
    let scene = scene(SCENE, "cases/validate_batch_settling.toml", &overrides)?;
    let mut sim = simulation(&scene)?;
    for _ in 0..sim.derived().steps {
        sim.try_step().map_err(|e| e.to_string())?;
    }
    let p = &sim.state().particles;
    let melt = sim.fluid_at_particles();
    let h = size[0] / cells[0] as f64;
    let cell_count = cells.iter().product::<usize>();
    let mut mean_slip = vec![0.0; cell_count];
    let mut local_slip = vec![0.0; cell_count];
    let mut count = vec![0usize; cell_count];
    for k in 0..p.len() {
        let m = [0, 1, 2].map(|a| ((p.position[k][a] / h).floor().max(0.0) as usize).min(cells[a] - 1));
        let c = m[0] + cells[0] * (m[1] + cells[1] * m[2]);
        mean_slip[c] += inlet_speed - p.velocity[k].y;
        local_slip[c] += melt[k].fluid_fraction * (melt[k].velocity.y - p.velocity[k].y);
        count[c] += 1;
    }
    if count.contains(&0) {
        return Err(format!("a cell holds no crystal: {count:?}"));
    }
    let by_row = |sum: &[f64]| -> Vec<f64> {
        (0..rows)
            .map(|j| {
                let in_row = |c: &usize| (c / cells[0]) % cells[1] == j;
                let total: f64 = (0..cell_count).filter(in_row).map(|c| sum[c]).sum();
                let n: usize = (0..cell_count).filter(in_row).map(|c| count[c]).sum();
                total / n as f64 / hindered
            })
            .collect()
    };
    let worst = |sum: &[f64]| -> f64 {
        (0..cell_count)
            .map(|c| sum[c] / count[c] as f64 / hindered)
            .max_by(|a, b| (a - 1.0).abs().total_cmp(&(b - 1.0).abs()))
            .expect("cells")
    };
    Ok(Measured {
        rows: by_row(&mean_slip),
        worst_cell: worst(&mean_slip),
        local_rows: by_row(&local_slip),
        local_worst_cell: worst(&local_slip),
    })
}

/// The checks of one variant: its floor row, its lid row, the worst of the
/// rows between (every row's ratio in the note) and its worst cell, for the
/// slip relative to the mean flux and (the worst row and cell) relative to
/// the local flux. Over an inlet in a closed box the mean-flux checks are
/// shown, not enforced: the side walls give the rising mixture a profile
/// (module doc).
pub fn checks(v: Variant) -> Result<Vec<Check>, String> {
    let m = measure(v)?;
    let ratios = &m.rows;
    let last = ratios.len() - 1;
    let inner = (1..last)
        .max_by(|&a, &b| (ratios[a] - 1.0).abs().total_cmp(&(ratios[b] - 1.0).abs()))
        .ok_or("fewer than three rows")?;
    let rows: Vec<String> = ratios.iter().map(|r| format!("{r:.3}")).collect();
    let note = format!("(j − v)/U_RZ by row, floor → lid: {}", rows.join(" "));
    let label = v.label();
    let floor = if v.inlet { "inlet row" } else { "floor row" };
    let lid = if v.inlet { "outlet row" } else { "lid row" };
    let (tolerance, cell_note) = if v.closed && v.inlet {
        (
            f64::INFINITY,
            "the side walls hold the rising mixture back: j has a profile",
        )
    } else {
        (TOLERANCE, "")
    };
    let local = &m.local_rows;
    let worst_local_row = (0..local.len())
        .max_by(|&a, &b| (local[a] - 1.0).abs().total_cmp(&(local[b] - 1.0).abs()))
        .ok_or("no rows")?;
    Ok(vec![
        Check::relative(format!("{label}: {floor}"), ratios[0], 1.0, tolerance, &note),
        Check::relative(
            format!("{label}: worst inner row ({})", inner + 1),
            ratios[inner],
            1.0,
            tolerance,
            "",
        ),
        Check::relative(format!("{label}: {lid}"), ratios[last], 1.0, tolerance, ""),
        Check::relative(format!("{label}: worst cell"), m.worst_cell, 1.0, tolerance, cell_note),
        Check::relative(
            format!("{label}: local slip, worst row ({})", worst_local_row + 1),
            local[worst_local_row],
            1.0,
            TOLERANCE,
            "ε_f (u_f − v)/U_RZ",
        ),
        Check::relative(
            format!("{label}: local slip, worst cell"),
            m.local_worst_cell,
            1.0,
            TOLERANCE,
            "",
        ),
    ])
}

pub fn run() -> Result<Vec<Check>, String> {
    let mut out = Vec::new();
    for v in variants() {
        out.extend(checks(v)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quickest configuration with an inlet and an outlet row:
    /// 2D, periodic in x, cell binning, fed through the floor.
    #[test]
    fn a_2d_suspension_over_an_inlet_settles_at_richardson_zaki_in_every_row() {
        let v = Variant {
            dimension: 2,
            closed: false,
            smooth: false,
            inlet: true,
        };
        let m = measure(v).unwrap();
        for (row, r) in m.rows.iter().enumerate() {
            assert!((r - 1.0).abs() < TOLERANCE, "row {row}: {r} ({m:?})");
        }
        assert!((m.worst_cell - 1.0).abs() < TOLERANCE, "{m:?}");
    }
}
