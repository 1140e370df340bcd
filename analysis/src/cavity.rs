//! The cavity that injected melt opens above a floor inlet (the paper's run 2), from recorded
//! frames alone: at each step the **roof** is the lowest crystal centre in a
//! column above the inlet's centre (half-width one mean diameter), its height measured from the
//! inlet's wall; the **rise speed** is the least-squares slope of the roof height over the steps
//! after the cavity opened (the roof risen more than half a mean diameter above its first
//! height). An empty column means the cavity has crossed the bed: the roof is then undefined.
//!
//! `docs/examples/cavity_roof.py` computes the same roof with Polars.

use crate::load::Frame;
use crate::scene::{Inlet, SceneInfo};

/// The roof at one recorded step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoofPoint {
    pub step: u64,
    pub time: f64,
    /// Height of the roof's centre above the inlet's wall (m); None when the column is empty.
    pub height: Option<f64>,
}

/// The cavity above one inlet over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Cavity {
    /// The column's centre on the floor (x, and the depth coordinate in 3D), m.
    pub centre: [f64; 2],
    /// The column's half-width (m): one mean diameter.
    pub half_width: f64,
    pub points: Vec<RoofPoint>,
    /// The rise speed (m/s) and the time span it was fitted over (s), once the cavity opened.
    pub rise: Option<(f64, f64, f64)>,
}

/// The vertical axis of a scene ([`SceneInfo::vertical_axis`]) and the floor's side name.
fn vertical(scene: &SceneInfo) -> (usize, &'static str) {
    let up = scene.vertical_axis();
    (up, if up == 1 { "y_lo" } else { "z_lo" })
}

/// The first inlet of `scene` on its floor, if any.
pub fn floor_inlet(scene: &SceneInfo) -> Option<&Inlet> {
    let (_, floor) = vertical(scene);
    scene.grid.as_ref()?.inlets.iter().find(|i| i.side == floor)
}

/// The cavity above `inlet` (an inlet on the floor of `scene`) over `frames` (in step order).
pub fn cavity(frames: &[Frame], scene: &SceneInfo, inlet: &Inlet) -> Cavity {
    let (up, _) = vertical(scene);
    let depth = scene.depth_axis();
    let slab = scene.dimension == 2;
    let centre = [
        0.5 * (inlet.from[0] + inlet.to[0]),
        0.5 * (inlet.from[depth] + inlet.to[depth]),
    ];
    let wall = scene.domain_lo[up];
    let radii = frames.first().map_or(&[][..], |f| &f.radius[..]);
    let mean_diameter = if radii.is_empty() {
        0.0
    } else {
        2.0 * radii.iter().sum::<f64>() / radii.len() as f64
    };
    let half_width = mean_diameter;
    let points: Vec<RoofPoint> = frames
        .iter()
        .map(|f| RoofPoint {
            step: f.step,
            time: f.time,
            height: f
                .position
                .iter()
                .filter(|p| {
                    (p[0] - centre[0]).abs() <= half_width && (slab || (p[depth] - centre[1]).abs() <= half_width)
                })
                .map(|p| p[up] - wall)
                .reduce(f64::min),
        })
        .collect();
    let rise = rise_speed(&points, 0.5 * mean_diameter);
    Cavity {
        centre,
        half_width,
        points,
        rise,
    }
}

/// The cavity of `points` gathered over several calls of [`cavity`] (frames read in chunks, in
/// step order), with its rise speed refitted over all of them.
pub fn joined(parts: Vec<Cavity>) -> Option<Cavity> {
    let mut parts = parts.into_iter();
    let mut out = parts.next()?;
    for p in parts {
        out.points.extend(p.points);
    }
    out.rise = rise_speed(&out.points, 0.5 * out.half_width);
    Some(out)
}

/// The first time the roof reaches the bed's top: its height comes within `margin` of the top
/// (`top`: the bed top's height above the same wall at each point's step, NaN when unknown), or
/// its column empties — the cavity has crossed the bed. Only after a step where the roof was
/// below the top by more than `margin` (a column empty from the start holds no cavity).
pub fn reaches_top(c: &Cavity, top: &[f64], margin: f64) -> Option<f64> {
    let mut below = false;
    for (p, &t) in c.points.iter().zip(top) {
        match p.height {
            Some(h) if h < t - margin => below = true,
            Some(h) if below && h >= t - margin => return Some(p.time),
            None if below => return Some(p.time),
            _ => {}
        }
    }
    None
}

/// The least-squares slope of the roof height over the steps from the first at which it has
/// risen more than `opened` above its first height to the last step it is defined; with the
/// fit's first and last times. None before the cavity opens or with fewer than two such steps.
fn rise_speed(points: &[RoofPoint], opened: f64) -> Option<(f64, f64, f64)> {
    let first = points.first()?.height?;
    let start = points
        .iter()
        .position(|p| p.height.is_some_and(|h| h - first > opened))?;
    let fit: Vec<(f64, f64)> = points[start..]
        .iter()
        .map_while(|p| p.height.map(|h| (p.time, h)))
        .collect();
    if fit.len() < 2 {
        return None;
    }
    let n = fit.len() as f64;
    let (mt, mh) = (
        fit.iter().map(|p| p.0).sum::<f64>() / n,
        fit.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let covariance: f64 = fit.iter().map(|p| (p.0 - mt) * (p.1 - mh)).sum();
    let variance: f64 = fit.iter().map(|p| (p.0 - mt) * (p.0 - mt)).sum();
    (variance > 0.0).then(|| (covariance / variance, fit[0].0, fit[fit.len() - 1].0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(k: u64, height: Option<f64>) -> RoofPoint {
        RoofPoint {
            step: k,
            time: 0.1 * k as f64,
            height,
        }
    }

    #[test]
    fn the_rise_speed_is_the_slope_after_the_cavity_opened() {
        // 2 mm until t = 0.2 s, then 2 cm/s: heights 2, 2, 2, 4, 6, 8 mm at t = 0 … 0.5 s.
        let points: Vec<RoofPoint> = [2.0, 2.0, 2.0, 4.0, 6.0, 8.0]
            .iter()
            .enumerate()
            .map(|(k, h)| point(k as u64, Some(h * 1e-3)))
            .collect();
        let (speed, from, to) = rise_speed(&points, 1e-3).unwrap();
        assert!((speed - 0.02).abs() < 1e-12, "{speed}");
        assert!((from - 0.3).abs() < 1e-12 && (to - 0.5).abs() < 1e-12);
        // A roof that never rises has no speed; the fit stops where the column empties.
        assert_eq!(rise_speed(&points[..3], 1e-3), None);
        let mut crossed = points.clone();
        crossed.push(point(6, None));
        crossed.push(point(7, Some(0.0)));
        assert_eq!(rise_speed(&crossed, 1e-3).map(|r| r.2), Some(0.5));
    }

    #[test]
    fn the_roof_reaches_the_top_when_near_it_or_when_its_column_empties() {
        let c = |heights: &[Option<f64>]| Cavity {
            centre: [0.0; 2],
            half_width: 1e-3,
            points: heights.iter().enumerate().map(|(k, &h)| point(k as u64, h)).collect(),
            rise: None,
        };
        let top = [0.02; 5];
        // 2, 8, 15, 19.5 mm under a top at 20 mm, margin 1 mm: reached at t = 0.3 s.
        let rising = c(&[Some(2e-3), Some(8e-3), Some(15e-3), Some(19.5e-3), None]);
        assert_eq!(reaches_top(&rising, &top, 1e-3), Some(0.1 * 3.0));
        // The column empties at t = 0.2 s before the roof came near the top.
        let crossed = c(&[Some(2e-3), Some(8e-3), None, None, None]);
        assert_eq!(reaches_top(&crossed, &top, 1e-3), Some(0.1 * 2.0));
        // Empty from the start: no cavity, no time.
        assert_eq!(reaches_top(&c(&[None, None]), &top, 1e-3), None);
    }
}
