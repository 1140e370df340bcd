//! The staggered (MAC) grid: pressure and fluid fraction at cell centres, the
//! velocity component along axis a on the faces normal to a (Harlow & Welch
//! 1965). In 2D the grid is one cell deep: a slab whose depth (the domain's
//! z extent) enters only the cell volume; there is no z velocity and no
//! friction on the slab's faces.
//!
//! Index layout of every array: `i + nx·(j + ny·k)`, i fastest. The faces of
//! component a along a non-periodic axis a are numbered 0..=n_a (0 and n_a on
//! the boundary); along a periodic axis 0..n_a (face 0 is shared by the last
//! and the first cell).

/// The two ends of an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Lo = 0,
    Hi = 1,
}

/// What a side of the box is for the melt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SideKind {
    /// No-slip, impermeable (an inlet may cover part of it).
    Wall,
    /// Pressure outlet: the dynamic pressure is zero on the side, the normal
    /// velocity is what continuity asks, tangential velocities have zero
    /// normal gradient.
    Outlet,
    /// The axis is periodic.
    Periodic,
}

/// A velocity inlet on a rectangle of a wall: crystal-free melt (ε_f = 1)
/// entering along the wall's inward normal at `speed` (m/s).
#[derive(Debug, Clone, PartialEq)]
pub struct Inlet {
    pub axis: usize,
    pub end: End,
    /// Corners of the rectangle; the coordinate along `axis` is ignored.
    pub from: [f64; 3],
    pub to: [f64; 3],
    pub speed: f64,
}

/// What a face of a velocity component is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum FaceKind {
    /// An unknown of the momentum equation.
    Interior,
    /// A prescribed normal velocity on a wall or inlet (m/s, along +axis);
    /// `inlet` marks faces through which melt enters (ε_f = 1 there).
    Fixed { velocity: f64, inlet: bool },
    /// On a pressure outlet: set by the projection.
    Outlet,
}

/// A box of cells with its boundary conditions.
#[derive(Debug, Clone)]
pub struct Grid {
    /// 2 (slab) or 3.
    pub dimension: usize,
    /// Cells per axis (z: 1 in 2D).
    pub cells: [usize; 3],
    pub lo: [f64; 3],
    /// Cell size per axis (m); in 2D the z entry is the slab depth.
    pub spacing: [f64; 3],
    /// Per axis, per end.
    pub sides: [[SideKind; 2]; 3],
    pub inlets: Vec<Inlet>,
    pub(crate) face_kind: [Vec<FaceKind>; 3],
}

/// A grid that cannot be built, as one sentence.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct GridError(pub String);

const AXIS: [&str; 3] = ["x", "y", "z"];

impl Grid {
    /// A grid of `cells` over [lo, hi]; `sides` per axis and end. In 2D,
    /// `cells[2]` must be 1 and the z sides are ignored.
    pub fn new(
        dimension: usize,
        cells: [usize; 3],
        lo: [f64; 3],
        hi: [f64; 3],
        sides: [[SideKind; 2]; 3],
        inlets: Vec<Inlet>,
    ) -> Result<Grid, GridError> {
        if dimension != 2 && dimension != 3 {
            return Err(GridError(format!("a fluid grid is 2D or 3D, not {dimension}D")));
        }
        let mut sides = sides;
        if dimension == 2 {
            if cells[2] != 1 {
                return Err(GridError(format!(
                    "a 2D slab is one cell deep; cells[2] = {} must be 1",
                    cells[2]
                )));
            }
            sides[2] = [SideKind::Periodic; 2];
        }
        let mut spacing = [0.0; 3];
        for a in 0..3 {
            if cells[a] == 0 {
                return Err(GridError(format!("cells along {} must be at least 1", AXIS[a])));
            }
            if !(hi[a] > lo[a]) {
                return Err(GridError(format!("the grid's {} extent is empty", AXIS[a])));
            }
            spacing[a] = (hi[a] - lo[a]) / cells[a] as f64;
            if a < dimension {
                let periodic = sides[a][0] == SideKind::Periodic;
                if periodic != (sides[a][1] == SideKind::Periodic) {
                    return Err(GridError(format!(
                        "both ends of {} must be periodic, or neither",
                        AXIS[a]
                    )));
                }
                if periodic && cells[a] < 2 {
                    return Err(GridError(format!(
                        "a periodic direction needs at least 2 cells; {} has {}",
                        AXIS[a], cells[a]
                    )));
                }
            }
        }
        for (k, inlet) in inlets.iter().enumerate() {
            if inlet.axis >= dimension || sides[inlet.axis][inlet.end as usize] != SideKind::Wall {
                return Err(GridError(format!(
                    "inlet {k} must lie on a wall side; the {} {} side is {:?}",
                    AXIS[inlet.axis.min(2)],
                    ["lo", "hi"][inlet.end as usize],
                    sides[inlet.axis.min(2)][inlet.end as usize]
                )));
            }
            if !(inlet.speed.is_finite()) {
                return Err(GridError(format!("inlet {k} speed must be finite")));
            }
        }
        let mut grid = Grid {
            dimension,
            cells,
            lo,
            spacing,
            sides,
            inlets,
            face_kind: [Vec::new(), Vec::new(), Vec::new()],
        };
        for a in 0..dimension {
            grid.face_kind[a] = grid.classify_faces(a);
        }
        for (k, inlet) in grid.inlets.iter().enumerate() {
            let a = inlet.axis;
            let covered = grid.face_kind[a]
                .iter()
                .any(|f| matches!(f, FaceKind::Fixed { inlet: true, .. }));
            if !covered {
                return Err(GridError(format!(
                    "inlet {k} covers no face of the {} {} wall; check its from/to corners",
                    AXIS[a],
                    ["lo", "hi"][inlet.end as usize]
                )));
            }
        }
        Ok(grid)
    }

    pub fn cell_count(&self) -> usize {
        self.cells.iter().product()
    }

    /// Cell volume (m³); in 2D, area × slab depth.
    pub fn cell_volume(&self) -> f64 {
        self.spacing.iter().product()
    }

    pub fn periodic(&self, axis: usize) -> bool {
        self.sides[axis][0] == SideKind::Periodic
    }

    /// The face on the upper side of cell m along axis a (its lower face has
    /// the cell's own multi-index); wraps on a periodic axis.
    #[inline]
    pub fn upper_face(&self, mut m: [usize; 3], a: usize) -> [usize; 3] {
        m[a] = if self.periodic(a) {
            (m[a] + 1) % self.cells[a]
        } else {
            m[a] + 1
        };
        m
    }

    /// Shape of the face array of velocity component a.
    pub fn face_shape(&self, a: usize) -> [usize; 3] {
        let mut s = self.cells;
        if !self.periodic(a) {
            s[a] += 1;
        }
        s
    }

    pub fn face_count(&self, a: usize) -> usize {
        self.face_shape(a).iter().product()
    }

    /// Linear index in a box of `shape`.
    #[inline]
    pub fn index(shape: &[usize; 3], m: [usize; 3]) -> usize {
        m[0] + shape[0] * (m[1] + shape[1] * m[2])
    }

    /// Multi-index of linear index n in a box of `shape`.
    #[inline]
    pub fn multi(shape: &[usize; 3], n: usize) -> [usize; 3] {
        [n % shape[0], (n / shape[0]) % shape[1], n / (shape[0] * shape[1])]
    }

    /// Centre of cell m (m).
    pub fn cell_centre(&self, m: [usize; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| self.lo[a] + (m[a] as f64 + 0.5) * self.spacing[a])
    }

    fn classify_faces(&self, a: usize) -> Vec<FaceKind> {
        let shape = self.face_shape(a);
        let n = shape.iter().product();
        let mut kind = vec![FaceKind::Interior; n];
        if self.periodic(a) {
            return kind;
        }
        for (idx, slot) in kind.iter_mut().enumerate() {
            let m = Grid::multi(&shape, idx);
            let end = if m[a] == 0 {
                End::Lo
            } else if m[a] == self.cells[a] {
                End::Hi
            } else {
                continue;
            };
            *slot = match self.sides[a][end as usize] {
                SideKind::Outlet => FaceKind::Outlet,
                _ => {
                    let (velocity, inlet) = self.inlet_velocity(a, end, m);
                    FaceKind::Fixed { velocity, inlet }
                }
            };
        }
        kind
    }

    /// Normal velocity (along +a) of the wall face at m: the inlets' speed
    /// times the fraction of the face they cover, so the injected flux is
    /// exact whatever the cell size.
    fn inlet_velocity(&self, a: usize, end: End, m: [usize; 3]) -> (f64, bool) {
        let mut velocity = 0.0;
        let mut any = false;
        for inlet in self.inlets.iter().filter(|i| i.axis == a && i.end == end) {
            let mut fraction = 1.0;
            for b in 0..self.dimension {
                if b == a {
                    continue;
                }
                let lo = self.lo[b] + m[b] as f64 * self.spacing[b];
                let hi = lo + self.spacing[b];
                let (p, q) = (inlet.from[b].min(inlet.to[b]), inlet.from[b].max(inlet.to[b]));
                fraction *= ((hi.min(q) - lo.max(p)) / self.spacing[b]).max(0.0);
            }
            if fraction > 0.0 {
                any = true;
                let inward = if end == End::Lo { 1.0 } else { -1.0 };
                velocity += inward * inlet.speed * fraction;
            }
        }
        (velocity, any)
    }

    /// Total volume flux entering through the inlets (m³/s).
    pub fn inlet_flux(&self) -> f64 {
        let mut flux = 0.0;
        for a in 0..self.dimension {
            let area: f64 = (0..3).filter(|&b| b != a).map(|b| self.spacing[b]).product();
            let shape = self.face_shape(a);
            for (idx, kind) in self.face_kind[a].iter().enumerate() {
                if let FaceKind::Fixed { velocity, inlet: true } = kind {
                    let inward = if Grid::multi(&shape, idx)[a] == 0 { 1.0 } else { -1.0 };
                    flux += inward * velocity * area;
                }
            }
        }
        flux
    }

    /// Does the grid have a pressure outlet (so the pressure is fixed somewhere)?
    pub fn has_outlet(&self) -> bool {
        self.sides.iter().flatten().any(|s| *s == SideKind::Outlet)
    }

    /// Cell index along `axis` that contains coordinate x, clamped to the box
    /// (wrapped if periodic).
    ///
    /// The index is ⌊(x − lo)/h⌋ taken by a saturating cast (truncation
    /// toward zero, one instruction) rather than `f64::floor` (a library
    /// call on baseline x86-64): the two agree wherever the clamp to the box
    /// does not decide, and the periodic branch corrects truncation to floor
    /// below zero.
    #[inline]
    pub fn cell_of(&self, axis: usize, x: f64) -> usize {
        let n = self.cells[axis] as i64;
        let t = (x - self.lo[axis]) / self.spacing[axis];
        let truncated = t as i64;
        if self.periodic(axis) && axis < self.dimension {
            let floor = if (truncated as f64) > t {
                truncated.saturating_sub(1)
            } else {
                truncated
            };
            floor.rem_euclid(n) as usize
        } else {
            truncated.clamp(0, n - 1) as usize
        }
    }

    /// Largest cell size over the grid's axes (m).
    pub fn max_spacing(&self) -> f64 {
        (0..self.dimension).map(|a| self.spacing[a]).fold(0.0, f64::max)
    }

    /// Smallest cell size over the grid's axes (m).
    pub fn min_spacing(&self) -> f64 {
        (0..self.dimension)
            .map(|a| self.spacing[a])
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walls() -> [[SideKind; 2]; 3] {
        [[SideKind::Wall; 2]; 3]
    }

    #[test]
    fn cell_of_is_the_clamped_or_wrapped_floor() {
        // Against ⌊(x − lo)/h⌋ by f64::floor, clamped (walls) or wrapped
        // (periodic), over points inside, outside and on cell faces.
        let mut sides = walls();
        sides[0] = [SideKind::Periodic; 2];
        let g = Grid::new(2, [7, 5, 1], [-0.01, 0.02, 0.0], [0.06, 0.07, 0.004], sides, vec![]).unwrap();
        let reference = |axis: usize, x: f64| {
            let f = ((x - g.lo[axis]) / g.spacing[axis]).floor();
            let n = g.cells[axis];
            if g.periodic(axis) && axis < g.dimension {
                (f as i64).rem_euclid(n as i64) as usize
            } else {
                f.clamp(0.0, (n - 1) as f64) as usize
            }
        };
        for axis in 0..3 {
            for k in -400..=400 {
                let faces = g.lo[axis] + k as f64 * 0.25 * g.spacing[axis];
                for x in [faces, faces + 1e-7, faces - 1e-7, faces * 1.000_000_1] {
                    assert_eq!(g.cell_of(axis, x), reference(axis, x), "axis {axis}, x = {x:e}");
                }
            }
            for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300] {
                assert_eq!(g.cell_of(axis, x), reference(axis, x), "axis {axis}, x = {x:e}");
            }
        }
    }

    #[test]
    fn inlet_flux_is_exact_on_a_grid_that_cuts_it() {
        // The benchmark's floor: 0.24 m wide, 20 cells of 12 mm; inlet
        // 0.04 m centred (0.10–0.14 m) at 0.023 m/s. Faces 8 and 11 are cut
        // (0.096–0.108 covers 8 mm of 12, 0.132–0.144 covers 8 mm).
        // Flux per unit depth 0.04 · 0.023 = 9.2e-4 m²/s; depth 4 mm → 3.68e-6 m³/s.
        let mut sides = walls();
        sides[1][1] = SideKind::Outlet;
        let inlet = Inlet {
            axis: 1,
            end: End::Lo,
            from: [0.10, 0.0, 0.0],
            to: [0.14, 0.0, 0.0],
            speed: 0.023,
        };
        let g = Grid::new(2, [20, 10, 1], [0.0; 3], [0.24, 0.12, 0.004], sides, vec![inlet]).unwrap();
        assert!((g.inlet_flux() - 3.68e-6).abs() < 1e-18, "{}", g.inlet_flux());
        let shape = g.face_shape(1);
        let face8 = g.face_kind[1][Grid::index(&shape, [8, 0, 0])];
        match face8 {
            FaceKind::Fixed { velocity, inlet: true } => assert!((velocity - 0.023 * 8.0 / 12.0).abs() < 1e-15),
            other => panic!("{other:?}"),
        }
        assert_eq!(g.face_kind[1][Grid::index(&shape, [3, 10, 0])], FaceKind::Outlet);
        assert!((g.cell_volume() - 0.012 * 0.012 * 0.004).abs() < 1e-20);
    }

    #[test]
    fn inlet_off_the_wall_or_on_a_periodic_side_is_refused() {
        let inlet = Inlet {
            axis: 0,
            end: End::Lo,
            from: [0.0, 0.0, 0.0],
            to: [0.0, 0.05, 0.0],
            speed: 0.01,
        };
        let mut sides = walls();
        sides[0] = [SideKind::Periodic; 2];
        let e = Grid::new(2, [4, 4, 1], [0.0; 3], [0.1, 0.1, 0.01], sides, vec![inlet.clone()]).unwrap_err();
        assert!(e.0.contains("wall side"), "{e}");
        let mut far = inlet;
        far.from = [0.0, 0.2, 0.0];
        far.to = [0.0, 0.3, 0.0];
        let e = Grid::new(2, [4, 4, 1], [0.0; 3], [0.1, 0.1, 0.01], walls(), vec![far]).unwrap_err();
        assert!(e.0.contains("covers no face"), "{e}");
    }
}
