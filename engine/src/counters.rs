//! Wall-clock time spent in each stage of the step, for `mush run` to print
//! where the time went. Never reaches the state.

use std::time::{Duration, Instant};

#[derive(Debug, Clone, Default)]
pub struct StageTimes {
    pub neighbors: Duration,
    pub contact: Duration,
    pub body_forces: Duration,
    pub buoyancy: Duration,
    pub drag: Duration,
    /// Film search, forces and (implicit schemes) the solve.
    pub lubrication: Duration,
    /// Fluid steps on the grid and sampling the melt at the particles.
    pub fluid: Duration,
    pub integrate: Duration,
    pub steps: u64,
    pub neighbor_rebuilds: u64,
}

impl StageTimes {
    pub fn total(&self) -> Duration {
        self.neighbors
            + self.contact
            + self.body_forces
            + self.fluid
            + self.buoyancy
            + self.drag
            + self.lubrication
            + self.integrate
    }

    /// (stage name, seconds, share of the step) for each stage.
    pub fn shares(&self) -> Vec<(&'static str, f64, f64)> {
        let total = self.total().as_secs_f64().max(f64::MIN_POSITIVE);
        [
            ("neighbors", self.neighbors),
            ("contact", self.contact),
            ("body forces", self.body_forces),
            ("fluid", self.fluid),
            ("buoyancy", self.buoyancy),
            ("lubrication", self.lubrication),
            ("drag", self.drag),
            ("integrate", self.integrate),
        ]
        .into_iter()
        .map(|(name, d)| (name, d.as_secs_f64(), d.as_secs_f64() / total))
        .collect()
    }
}

/// Run `f`, adding its wall time to `slot`.
#[inline]
pub(crate) fn timed<T>(slot: &mut Duration, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    *slot += start.elapsed();
    out
}
