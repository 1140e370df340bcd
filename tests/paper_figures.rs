//! The paper's figures drawn by `mush metrics` from records, checked in their SVG against what
//! the records hold: Fig. 3 and the fronts with their delays on the synthetic pair of the
//! run-metrics tests (`common::front`: a bed at rest and a block falling at a set speed), Fig. 6
//! on a 3D lattice with gravity along −y, Fig. 7 on the shrunk injection bed's fluid table.

mod common;

use common::front::record;
use common::ok;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::RowAccessor;
use std::path::{Path, PathBuf};

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The panels of a tiled figure, in row order.
fn panels(svg: &str) -> Vec<&str> {
    svg.split("<g transform=\"translate(").skip(1).collect()
}

/// The synthetic pair: the block at 0.1 m/s, then at 0.05 m/s (`pair.json` as `mush pair` writes it).
fn synthetic_pair(dir: &Path) -> PathBuf {
    let pair = dir.join("pair");
    std::fs::create_dir_all(&pair).unwrap();
    for (name, speed) in [("speed=0.1", 0.1), ("speed=0.05", 0.05)] {
        let run = record(dir, "tmp", speed);
        std::fs::rename(&run, pair.join(name)).unwrap();
    }
    std::fs::write(
        pair.join("pair.json"),
        r#"{"key": "speed", "shared_initial_state_hash": "-", "runs": [
            {"value": "0.1", "dir": "speed=0.1", "final_state_hash": "-", "chain_hash": "-"},
            {"value": "0.05", "dir": "speed=0.05", "final_state_hash": "-", "chain_hash": "-"}]}"#,
    )
    .unwrap();
    pair
}

#[test]
fn fig3_and_the_fronts_of_a_pair_show_what_the_records_hold() {
    let dir = common::temp_dir("paper-figures", "pair");
    let pair = synthetic_pair(&dir);
    let out = dir.join("pair-metrics");
    ok(&[
        "metrics",
        path(&pair),
        "--out",
        path(&out),
        "--column-width",
        "1.2",
        "--onset-depth",
        "10",
    ]);
    // The runs last 0.2 s: of the paper's times, 0 s shows step 0 and 6 … 25 s the last step
    // (2000), so two rows of the two runs side by side.
    let fig3 = read(&out, "fig3_snapshots.svg");
    let p = panels(&fig3);
    assert_eq!(p.len(), 4);
    assert!(p[0].contains("speed=0.1: t = 0.000 s (step 0)"), "{}", p[0]);
    assert!(p[1].contains("speed=0.05: t = 0.000 s (step 0)"));
    assert!(p[3].contains("speed=0.05: t = 0.200 s (step 2000)"));
    assert!(p[2].contains("asked t = 6, 12, 15, 18.8, 25 s"));
    // Every crystal in every panel (24 × 10 bed, 4 × 6 under it, the block of 16), coloured by
    // v_y on the range of all panels, −0.1 … 0 m/s: the resting bed at the top of the map
    // (#fde725), the fast block at its bottom (#440154), the slow one half way (#21908d).
    for panel in &p {
        assert_eq!(panel.matches("<circle").count(), 280);
    }
    for (panel, block) in [
        (p[0], "#440154"),
        (p[1], "#21908d"),
        (p[2], "#440154"),
        (p[3], "#21908d"),
    ] {
        assert_eq!(panel.matches(&format!("fill=\"{block}\"/>")).count(), 16, "{block}");
        assert_eq!(panel.matches("fill=\"#fde725\"/>").count(), 264);
    }
    // The fronts: both runs' plume fronts, and the delays of the onset (2.6 mm / v: 26 ms) and
    // of the plume at half the tank (8 mm / v: 80 ms) marked.
    let fronts = read(&out, "fronts_delay.svg");
    assert!(fronts.contains(">plume_onset: +26.000 ms<"), "{fronts}");
    assert!(fronts.contains(">plume_half_tank: +80.000 ms<"));
    assert!(fronts.contains("speed=0.05 plume_front"));
    // The block's bottom is 8 mm lower after 0.08 s at 0.1 m/s and 0.16 s at 0.05 m/s: the
    // plume front's last common level, 38 mm − its smallest drop (10 mm at 0.05 m/s in 0.2 s).
    assert!(fronts.contains(">plume_front at 28.000 mm: +100.000 ms<"), "{fronts}");
    // Given times; a 2D run without melt has no Fig. 6 or 7, and says so.
    let index = read(&out, "index.html");
    assert!(index.contains("fig6_slice.svg: drawn for 3D runs only"));
    assert!(index.contains("fig7_phi.svg: the run has no melt grid"));
    assert!(index.contains("<img src=\"fig3_snapshots.svg\""));
    let out2 = dir.join("pair-metrics-times");
    ok(&[
        "metrics",
        path(&pair),
        "--out",
        path(&out2),
        "--snapshot-times",
        "0.05,0.1,0.1,0.15",
    ]);
    let p = panels(&read(&out2, "fig3_snapshots.svg")).len();
    assert_eq!(p, 6, "three distinct times, two runs");
}

/// A 5 × 5 × 5 lattice of d = 1 mm crystals 1.2 mm apart (surface gap 0.2 mm: one cluster)
/// from y = 2 mm and z = 1 mm, in a 10 × 10 × 6.8 mm box, with a faint gravity along −y.
const LATTICE_3D: &str = r#"
name = "lattice_3d"
gravity = [0.0, -1e-6, 0.0]
[domain]
dimension = 3
lo = [0.0, 0.0, 0.0]
hi = [0.01, 0.01, 0.0068]
[[species]]
name = "crystal"
density = 2500.0
diameter = 1e-3
[[initial.region]]
kind = "lattice"
species = "crystal"
spacing = 0.0012
first = [0.001, 0.002, 0.001]
counts = [5, 5, 5]
[contact]
kn = 1.0
en = 0.7
friction = 0.3
[numerics]
dt = 1e-4
steps = 20
[output]
every = 10
"#;

#[test]
fn fig6_of_a_3d_run_with_gravity_along_y_slices_it_at_mid_depth() {
    let dir = common::temp_dir("paper-figures", "3d");
    let file = dir.join("lattice.toml");
    std::fs::write(&file, LATTICE_3D).unwrap();
    let run = dir.join("run");
    ok(&["run", path(&file), "--out", path(&run)]);
    let out = dir.join("metrics");
    ok(&["metrics", path(&run), "--out", path(&out), "--slice-time", "0"]);
    // Heights along y (gravity's axis): the lowest row at 2 mm, the top row at 6.8 mm.
    let m: serde_json::Value = serde_json::from_str(&read(&out, "metrics.json")).unwrap();
    assert_eq!(m["vertical_axis"], "y");
    let file = std::fs::File::open(out.join("metrics.parquet")).unwrap();
    let reader = SerializedFileReader::new(file).unwrap();
    let names: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let column = |name: &str| names.iter().position(|n| n == name).unwrap();
    let (front, top) = (column("front_median"), column("bed_top"));
    for row in reader.get_row_iter(None).unwrap() {
        let row = row.unwrap();
        assert!((row.get_double(front).unwrap() - 0.002).abs() < 1e-9);
        assert!((row.get_double(top).unwrap() - 0.0068).abs() < 1e-9);
    }
    let fig6 = read(&out, "fig6_slice.svg");
    let p = panels(&fig6);
    assert_eq!(p.len(), 2);
    // Mid-depth z = 3.4 mm, a slab 2 d̄ thick: only the layer at z = 3.4 mm, 25 of 125.
    assert!(
        p[0].contains("25 of 125 crystals: centres within 1.000 mm of z = 3.400 mm"),
        "{}",
        p[0]
    );
    assert_eq!(p[0].matches("<circle").count(), 25);
    assert_eq!(p[1].matches("<circle").count(), 125);
    // Drawn in the x–y plane: the panel's vertical axis is y.
    assert!(p[0].contains(">y (m)<"));
    let fig3 = read(&out, "fig3_snapshots.svg");
    assert!(fig3.contains("every crystal, projected along z"));
}

#[test]
fn fig7_maps_every_cell_of_the_fluid_table() {
    let dir = common::temp_dir("paper-figures", "phi");
    let file = dir.join("inject.toml");
    std::fs::write(&file, common::injection_bed("inject_bed", "every = 200\n")).unwrap();
    let run = dir.join("run");
    ok(&["run", path(&file), "--out", path(&run)]);
    let out = dir.join("metrics");
    ok(&["metrics", path(&run), "--out", path(&out)]);
    // 9.8 s is past the 400 steps: the last step's Φ of the 8 × 5 cells, each a rectangle (the
    // colour bar's 64 bands, the frame and its clip are the other rectangles of the panel).
    let fig7 = read(&out, "fig7_phi.svg");
    assert!(fig7.contains("(step 400)"), "{fig7}");
    assert!(fig7.contains("8×5 cells"));
    assert!(fig7.contains("asked t = 9.8 s"));
    let p = panels(&fig7);
    assert_eq!(p.len(), 1);
    let rects = p[0].matches("<rect x=").count();
    assert_eq!(rects, 40 + 64 + 2, "cells, colour bar bands, frame and clip");
}
