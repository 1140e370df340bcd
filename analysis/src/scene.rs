//! The scene keys the run analysis needs, read from the run's own `scene.toml` (the canonical
//! scene as run, `docs/log-schema.md`) without the engine: the analysis depends on the record
//! format only. Keys are those of `docs/scene.md`; absent optional keys take the engine's
//! documented defaults (`lubrication.cutoff` = 1 mean radius, `fluid.velocity` = 0).

use std::path::Path;

use toml::Value;

/// A scene key the analysis needs is missing or has the wrong type.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: scene key `{key}` {problem}")]
pub struct SceneError {
    pub file: String,
    pub key: String,
    pub problem: String,
}

impl SceneError {
    fn new(key: &str, problem: &str) -> Self {
        SceneError {
            file: "scene.toml".into(),
            key: key.into(),
            problem: problem.into(),
        }
    }

    /// The same error naming `path`.
    pub fn in_file(mut self, path: &Path) -> Self {
        self.file = path.display().to_string();
        self
    }
}

/// The lubrication cutoff h_max: metres, or a multiple of the pair's mean radius a.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cutoff {
    Relative(f64),
    Absolute(f64),
}

impl Cutoff {
    /// h_max in metres for a pair of mean radius `mean_radius`.
    pub fn metres(self, mean_radius: f64) -> f64 {
        match self {
            Cutoff::Relative(f) => f * mean_radius,
            Cutoff::Absolute(h) => h,
        }
    }
}

/// The melt of a scene (`[fluid]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Melt {
    /// ρ_f, kg m⁻³.
    pub density: f64,
    /// η, Pa s.
    pub viscosity: f64,
    /// The imposed uniform melt velocity (m/s), used when the record holds no u_f at particles.
    pub velocity: [f64; 3],
    /// Whether the scene solves the melt on a grid (`[fluid.grid]`).
    pub has_grid: bool,
}

/// The melt's grid (`[fluid.grid]`): cells over the whole domain.
#[derive(Debug, Clone, PartialEq)]
pub struct GridInfo {
    pub cells: [usize; 3],
    /// `"cell"` (the cell holding the centre) or `"smooth"`.
    pub kernel: String,
    /// The smooth kernel's box side (m); default the largest cell size.
    pub kernel_width: Option<f64>,
    /// Per axis: periodic (`domain.boundaries`).
    pub periodic: [bool; 3],
    /// The melt inlets (`[[fluid.grid.inlet]]`), for figures.
    pub inlets: Vec<Inlet>,
}

/// A melt inlet: the rectangle `from`–`to` on the wall `side` (`"x_lo"` … `"z_hi"`), melt
/// entering at `speed` (m/s).
#[derive(Debug, Clone, PartialEq)]
pub struct Inlet {
    pub side: String,
    pub from: [f64; 3],
    pub to: [f64; 3],
    pub speed: f64,
}

/// At most this many cells per axis receive weight from one particle (the engine's
/// `coupling::MAX_CELLS_PER_AXIS`).
pub const MAX_CELLS_PER_AXIS: usize = 6;

impl GridInfo {
    /// The cell holding coordinate `x` along `axis` of a domain [lo, hi] (the engine's
    /// `Grid::cell_of`: floor((x − lo)/h), wrapped on a periodic axis, else clamped).
    pub fn cell_of(&self, axis: usize, x: f64, lo: f64, hi: f64) -> usize {
        let n = self.cells[axis];
        let spacing = (hi - lo) / n as f64;
        let f = ((x - lo) / spacing).floor();
        if self.periodic[axis] {
            (f as i64).rem_euclid(n as i64) as usize
        } else {
            f.clamp(0.0, (n - 1) as f64) as usize
        }
    }

    /// The kernel's (cell, weight) along `axis` for a particle at `x`, mirrored from the
    /// engine's `coupling::axis_weights`: the cell holding x, or the box of side w centred on x
    /// (kept inside the domain on a closed axis, wrapped on a periodic one) with the overlap of
    /// each cell over w as its weight.
    fn axis_weights(&self, scene: &SceneInfo, axis: usize, x: f64) -> Vec<(usize, f64)> {
        if axis >= scene.dimension as usize {
            return vec![(0, 1.0)];
        }
        let (lo, hi) = (scene.domain_lo[axis], scene.domain_hi[axis]);
        if self.kernel != "smooth" {
            return vec![(self.cell_of(axis, x, lo, hi), 1.0)];
        }
        let spacing = |a: usize| (scene.domain_hi[a] - scene.domain_lo[a]) / self.cells[a] as f64;
        let width = self
            .kernel_width
            .unwrap_or_else(|| (0..scene.dimension as usize).map(spacing).fold(0.0, f64::max));
        let h = spacing(axis);
        let n = self.cells[axis];
        let length = n as f64 * h;
        let periodic = self.periodic[axis];
        let mut start = x - 0.5 * width;
        if !periodic {
            start = start.max(lo).min(lo + length - width);
        }
        let end = start + width;
        let first = ((start - lo) / h).floor() as i64;
        let last = (((end - lo) / h).ceil() as i64 - 1).max(first);
        let mut out = Vec::with_capacity(MAX_CELLS_PER_AXIS);
        for c in first..=last {
            let cell_lo = lo + c as f64 * h;
            let overlap = (end.min(cell_lo + h) - start.max(cell_lo)).max(0.0);
            if overlap <= 0.0 || out.len() == MAX_CELLS_PER_AXIS {
                continue;
            }
            let index = if periodic {
                c.rem_euclid(n as i64) as usize
            } else {
                c.clamp(0, n as i64 - 1) as usize
            };
            out.push((index, overlap / width));
        }
        out
    }

    /// Σ w_c field_c over the cells the kernel gives a particle at `x` (linear cell index, i
    /// fastest), in the engine's order (z, then y, then x cells), as its `coupling::interpolate`.
    pub fn interpolate(&self, scene: &SceneInfo, field: &[f64], x: [f64; 3]) -> f64 {
        let w: [Vec<(usize, f64)>; 3] = std::array::from_fn(|a| self.axis_weights(scene, a, x[a]));
        let (nx, ny) = (self.cells[0], self.cells[1]);
        let mut v = 0.0;
        for &(ck, wk) in &w[2] {
            for &(cj, wj) in &w[1] {
                let wjk = wj * wk;
                let base = nx * (cj + ny * ck);
                for &(ci, wi) in &w[0] {
                    v += wi * wjk * field[base + ci];
                }
            }
        }
        v
    }
}

/// The scene's drag (`[drag]`; the engine's defaults when absent).
#[derive(Debug, Clone, PartialEq)]
pub struct DragInfo {
    pub enabled: bool,
    /// `drag.law`, as written (default `"wen_yu"`).
    pub law: String,
    /// ε_f at every particle without a grid (default 1).
    pub fluid_fraction: f64,
    /// `drag.integrator` (default `"exponential"`).
    pub integrator: String,
}

/// What the analysis reads from a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneInfo {
    pub name: String,
    pub gravity: [f64; 3],
    /// 2 (slab) or 3.
    pub dimension: u8,
    pub domain_lo: [f64; 3],
    pub domain_hi: [f64; 3],
    /// ρ_p per species, kg m⁻³, in species order.
    pub species_density: Vec<f64>,
    pub melt: Option<Melt>,
    /// The drag, in a scene with a melt.
    pub drag: Option<DragInfo>,
    /// The melt's grid, in a scene with `[fluid.grid]`.
    pub grid: Option<GridInfo>,
    /// Whether lubrication is on (`[lubrication]` present and enabled).
    pub lubrication: bool,
    /// h_max (default 1 mean radius, the engine's default and the paper's j = 1).
    pub cutoff: Cutoff,
}

fn get<'a>(table: &'a Value, key: &str) -> Option<&'a Value> {
    key.split('.').try_fold(table, |t, k| t.get(k))
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn req_f64(root: &Value, key: &str) -> Result<f64, SceneError> {
    get(root, key)
        .and_then(number)
        .ok_or_else(|| SceneError::new(key, "is missing or not a number"))
}

fn vec3(root: &Value, key: &str) -> Result<Option<[f64; 3]>, SceneError> {
    let Some(v) = get(root, key) else { return Ok(None) };
    let bad = || SceneError::new(key, "is not a list of three numbers");
    let a = v.as_array().ok_or_else(bad)?;
    if a.len() != 3 {
        return Err(bad());
    }
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(a) {
        *o = number(x).ok_or_else(bad)?;
    }
    Ok(Some(out))
}

impl SceneInfo {
    /// The vertical axis, the one gravity acts along: y in a 2D slab (the x–y plane); in 3D
    /// the larger of gravity's y and z components (z without gravity, or when they tie).
    pub fn vertical_axis(&self) -> usize {
        if self.dimension == 2 || self.gravity[1].abs() > self.gravity[2].abs() {
            1
        } else {
            2
        }
    }

    /// The depth axis: the one neither across (x) nor vertical (z in a 2D slab).
    pub fn depth_axis(&self) -> usize {
        3 - self.vertical_axis()
    }

    /// Parses the scene TOML text.
    pub fn parse(text: &str) -> Result<SceneInfo, SceneError> {
        let root: Value =
            toml::from_str(text).map_err(|e| SceneError::new("(file)", &format!("is not valid TOML: {e}")))?;
        let name = get(&root, "name").and_then(Value::as_str).unwrap_or("").to_string();
        let gravity = vec3(&root, "gravity")?.unwrap_or([0.0, 0.0, 0.0]);
        let dimension = get(&root, "domain.dimension").and_then(Value::as_integer).unwrap_or(3) as u8;
        let domain_lo = vec3(&root, "domain.lo")?.ok_or_else(|| SceneError::new("domain.lo", "is missing"))?;
        let domain_hi = vec3(&root, "domain.hi")?.ok_or_else(|| SceneError::new("domain.hi", "is missing"))?;
        let species = get(&root, "species")
            .and_then(Value::as_array)
            .ok_or_else(|| SceneError::new("species", "is missing or not a list of tables"))?;
        let species_density = species
            .iter()
            .enumerate()
            .map(|(k, s)| {
                req_f64(s, "density")
                    .map_err(|_| SceneError::new(&format!("species[{k}].density"), "is missing or not a number"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let melt = match get(&root, "fluid") {
            None => None,
            Some(_) => Some(Melt {
                density: req_f64(&root, "fluid.density")?,
                viscosity: req_f64(&root, "fluid.viscosity")?,
                velocity: vec3(&root, "fluid.velocity")?.unwrap_or([0.0; 3]),
                has_grid: get(&root, "fluid.grid").is_some(),
            }),
        };
        let text_or = |key: &str, default: &str| -> Result<String, SceneError> {
            match get(&root, key) {
                None => Ok(default.to_string()),
                Some(v) => v
                    .as_str()
                    .map(str::to_string)
                    .ok_or_else(|| SceneError::new(key, "is not a string")),
            }
        };
        let drag = match melt {
            None => None,
            Some(_) => Some(DragInfo {
                enabled: get(&root, "drag.enabled").and_then(Value::as_bool).unwrap_or(true),
                law: text_or("drag.law", "wen_yu")?,
                fluid_fraction: get(&root, "drag.fluid_fraction").and_then(number).unwrap_or(1.0),
                integrator: text_or("drag.integrator", "exponential")?,
            }),
        };
        let grid = match get(&root, "fluid.grid") {
            None => None,
            Some(_) => {
                let bad = || SceneError::new("fluid.grid.cells", "is not a list of three positive integers");
                let list = get(&root, "fluid.grid.cells")
                    .and_then(Value::as_array)
                    .ok_or_else(bad)?;
                if list.len() != 3 {
                    return Err(bad());
                }
                let mut cells = [1usize; 3];
                for (c, v) in cells.iter_mut().zip(list) {
                    *c = v.as_integer().filter(|&n| n >= 1).ok_or_else(bad)? as usize;
                }
                let mut periodic = [false; 3];
                if let Some(b) = get(&root, "domain.boundaries").and_then(Value::as_array) {
                    for (p, v) in periodic.iter_mut().zip(b) {
                        *p = v.as_str() == Some("periodic");
                    }
                }
                let mut inlets = Vec::new();
                let listed = get(&root, "fluid.grid.inlet").and_then(Value::as_array);
                for (k, v) in listed.into_iter().flatten().enumerate() {
                    let key = format!("fluid.grid.inlet[{k}]");
                    let at = |name: &str| {
                        vec3(v, name)?.ok_or_else(|| SceneError::new(&format!("{key}.{name}"), "is missing"))
                    };
                    inlets.push(Inlet {
                        side: v.get("side").and_then(Value::as_str).unwrap_or("").to_string(),
                        from: at("from")?,
                        to: at("to")?,
                        speed: v.get("speed").and_then(number).unwrap_or(0.0),
                    });
                }
                Some(GridInfo {
                    cells,
                    kernel: text_or("fluid.grid.kernel", "cell")?,
                    kernel_width: get(&root, "fluid.grid.kernel_width").and_then(number),
                    periodic,
                    inlets,
                })
            }
        };
        let lubrication = get(&root, "lubrication").is_some()
            && get(&root, "lubrication.enabled")
                .and_then(Value::as_bool)
                .unwrap_or(true);
        let cutoff = match get(&root, "lubrication.cutoff") {
            None => Cutoff::Relative(1.0),
            Some(v) => {
                if let Some(f) = v.get("relative").and_then(number) {
                    Cutoff::Relative(f)
                } else if let Some(h) = v.get("absolute").and_then(number) {
                    Cutoff::Absolute(h)
                } else {
                    return Err(SceneError::new(
                        "lubrication.cutoff",
                        "is neither { relative = … } nor { absolute = … }",
                    ));
                }
            }
        };
        Ok(SceneInfo {
            name,
            gravity,
            dimension,
            domain_lo,
            domain_hi,
            species_density,
            melt,
            drag,
            grid,
            lubrication,
            cutoff,
        })
    }

    /// |g|, m s⁻².
    pub fn gravity_magnitude(&self) -> f64 {
        let g = self.gravity;
        (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt()
    }

    /// The slab thickness of a 2D scene (its z extent), m.
    pub fn slab_thickness(&self) -> f64 {
        self.domain_hi[2] - self.domain_lo[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"
name = "t"
gravity = [0.0, 0.0, -9.81]
[domain]
dimension = 2
lo = [0.0, 0.0, 0.0]
hi = [0.1, 0.2, 0.004]
[[species]]
name = "a"
density = 2500.0
diameter = "1e-3 ± 1e-4"
[fluid]
density = 1250.0
viscosity = 0.2
velocity = [0.0, 0.001, 0.0]
[lubrication]
cutoff = { absolute = 1e-4 }
"#;

    #[test]
    fn reads_the_keys_the_analysis_needs() {
        let s = SceneInfo::parse(SCENE).unwrap();
        assert_eq!(s.dimension, 2);
        assert_eq!(s.species_density, vec![2500.0]);
        let m = s.melt.unwrap();
        assert_eq!(
            (m.density, m.viscosity, m.velocity, m.has_grid),
            (1250.0, 0.2, [0.0, 0.001, 0.0], false)
        );
        assert!(s.lubrication);
        assert_eq!(s.cutoff, Cutoff::Absolute(1e-4));
        // No [drag] section: the engine's defaults.
        let d = s.drag.clone().unwrap();
        assert_eq!(
            (d.enabled, d.law.as_str(), d.fluid_fraction, d.integrator.as_str()),
            (true, "wen_yu", 1.0, "exponential")
        );
        assert_eq!(s.slab_thickness(), 0.004);
        assert_eq!(s.gravity_magnitude(), 9.81);
    }

    #[test]
    fn inlets_are_read_with_their_rectangle_and_speed() {
        let inlet =
            "[[fluid.grid.inlet]]\nside = \"y_lo\"\nfrom = [0.05, 0.0, 0.0]\nto = [0.07, 0.0, 0.0]\nspeed = 0.023\n";
        let text = SCENE.replace(
            "[lubrication]",
            &format!("[fluid.grid]\ncells = [4, 8, 1]\n{inlet}[lubrication]"),
        );
        let g = SceneInfo::parse(&text).unwrap().grid.unwrap();
        assert_eq!(
            g.inlets,
            vec![Inlet {
                side: "y_lo".into(),
                from: [0.05, 0.0, 0.0],
                to: [0.07, 0.0, 0.0],
                speed: 0.023
            }]
        );
    }

    #[test]
    fn grid_cells_and_the_cell_of_a_coordinate() {
        let text = SCENE.replace("[lubrication]", "[fluid.grid]\ncells = [4, 8, 1]\n[lubrication]");
        let g = SceneInfo::parse(&text).unwrap().grid.unwrap();
        assert_eq!(
            (g.cells, g.kernel.as_str(), g.periodic),
            ([4, 8, 1], "cell", [false; 3])
        );
        // x from 0 to 0.1 in 4 cells of 0.025: 0.06 is in cell 2; outside clamps to 0 and 3.
        assert_eq!(g.cell_of(0, 0.06, 0.0, 0.1), 2);
        assert_eq!((g.cell_of(0, -0.01, 0.0, 0.1), g.cell_of(0, 0.2, 0.0, 0.1)), (0, 3));
        // Periodic: −0.01 wraps to the last cell.
        let p = GridInfo {
            periodic: [true, false, false],
            ..g
        };
        assert_eq!(p.cell_of(0, -0.01, 0.0, 0.1), 3);
    }

    #[test]
    fn smooth_kernel_weights_by_hand() {
        // 4 × 8 cells of 25 mm over 0.1 × 0.2 m, a box of one cell (25 mm); the field is the
        // linear cell index c = i + 4 j. At x = 30 mm the box [17.5, 42.5] mm covers 7.5 mm of
        // cell 0 and 17.5 mm of cell 1 (weights 0.3, 0.7); at y = 112.5 mm it is cell j = 4 alone:
        // 0.3·16 + 0.7·17 = 16.7. Against the wall (x = 1 mm) the box is kept inside: cell 0, 16.
        let mut s = SceneInfo::parse(SCENE).unwrap();
        s.domain_hi = [0.1, 0.2, 0.004];
        let g = GridInfo {
            cells: [4, 8, 1],
            kernel: "smooth".into(),
            kernel_width: Some(0.025),
            periodic: [false; 3],
            inlets: Vec::new(),
        };
        let field: Vec<f64> = (0..32).map(|c| c as f64).collect();
        assert!((g.interpolate(&s, &field, [0.03, 0.1125, 0.002]) - 16.7).abs() < 1e-12);
        assert!((g.interpolate(&s, &field, [0.001, 0.1125, 0.002]) - 16.0).abs() < 1e-12);
        // The cell kernel: the cell holding the centre, weight 1.
        let cell = GridInfo {
            kernel: "cell".into(),
            ..g
        };
        assert_eq!(cell.interpolate(&s, &field, [0.03, 0.1125, 0.002]), 17.0);
    }

    #[test]
    fn defaults_and_missing_keys() {
        let s = SceneInfo::parse(&SCENE.replace("[lubrication]\ncutoff = { absolute = 1e-4 }\n", "")).unwrap();
        assert!(!s.lubrication);
        assert_eq!(s.cutoff.metres(5e-4), 5e-4);
        let e = SceneInfo::parse(&SCENE.replace("density = 2500.0", "")).unwrap_err();
        assert_eq!(e.key, "species[0].density");
    }
}
