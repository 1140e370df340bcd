//! Plots as hand-written SVG: no dependency, and the same bytes for the same data (every
//! coordinate is printed with fixed decimals).
//!
//! Three kinds of figure, reusable by the theory and the run analysis:
//! * [`XyChart`]: lines and markers on linear or log axes, with shaded regions (the domains of
//!   the force diagram), text annotations and a legend (time series, trajectories, curves);
//! * [`HistogramGrid`]: a grid of histogram panels with shared styling (Monte-Carlo);
//! * [`DiskChart`]: disks at data coordinates, coloured by a value through a colour map, with a
//!   colour bar (particle snapshots coloured by v_p or Φ).
//!
//! ```
//! use mush_analysis::plots::{Axis, Color, Series, XyChart};
//! let mut chart = XyChart::new("y = x²", Axis::linear("x", 0.0, 2.0), Axis::linear("y", 0.0, 4.0));
//! chart.series.push(Series::line("x²", (0..=20).map(|k| { let x = k as f64 / 10.0; (x, x * x) }).collect(), Color::BLUE));
//! let svg = chart.to_svg();
//! assert!(svg.starts_with("<svg") && svg.contains("<polyline"));
//! ```

use std::fmt::Write as _;
use std::path::Path;

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Color(pub u8, pub u8, pub u8);

impl Color {
    pub const BLACK: Color = Color(0, 0, 0);
    pub const GREY: Color = Color(128, 128, 128);
    pub const BLUE: Color = Color(31, 119, 180);
    pub const ORANGE: Color = Color(255, 127, 14);
    pub const GREEN: Color = Color(44, 160, 44);
    pub const RED: Color = Color(214, 39, 40);
    pub const PURPLE: Color = Color(148, 103, 189);

    /// A colour of the ten-colour qualitative palette (cycles).
    pub fn palette(k: usize) -> Color {
        const P: [Color; 10] = [
            Color(31, 119, 180),
            Color(255, 127, 14),
            Color(44, 160, 44),
            Color(214, 39, 40),
            Color(148, 103, 189),
            Color(140, 86, 75),
            Color(227, 119, 194),
            Color(127, 127, 127),
            Color(188, 189, 34),
            Color(23, 190, 207),
        ];
        P[k % P.len()]
    }

    fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// How an axis maps values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    Linear,
    /// Base-10 logarithmic; the range must be positive.
    Log10,
}

/// One axis: label, range and scale.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub label: String,
    pub min: f64,
    pub max: f64,
    pub scale: Scale,
}

impl Axis {
    pub fn linear(label: &str, min: f64, max: f64) -> Self {
        Axis {
            label: label.to_string(),
            min,
            max,
            scale: Scale::Linear,
        }
    }

    pub fn log(label: &str, min: f64, max: f64) -> Self {
        Axis {
            label: label.to_string(),
            min,
            max,
            scale: Scale::Log10,
        }
    }

    fn transform(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => v,
            Scale::Log10 => v.log10(),
        }
    }

    /// The position of `v` as a fraction of the axis (0 at min, 1 at max); NaN if not drawable.
    pub fn fraction(&self, v: f64) -> f64 {
        let (a, b) = (self.transform(self.min), self.transform(self.max));
        (self.transform(v) - a) / (b - a)
    }

    /// Major ticks (value, label) and minor tick values.
    fn ticks(&self) -> (Vec<(f64, String)>, Vec<f64>) {
        match self.scale {
            Scale::Linear => (linear_ticks(self.min, self.max), Vec::new()),
            Scale::Log10 => log_ticks(self.min, self.max),
        }
    }
}

fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let m = raw / magnitude;
    let nice = if m <= 1.0 {
        1.0
    } else if m <= 1.5 {
        1.5
    } else if m <= 2.0 {
        2.0
    } else if m <= 2.5 {
        2.5
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * magnitude
}

fn format_number(v: f64, step: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    // The fewest decimals that print the step exactly (0.25 → 2, 15 → 0).
    let decimals = (0..=6).find(|&d| {
        let scaled = step * 10f64.powi(d);
        (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
    });
    let decimals = decimals.unwrap_or(6) as usize;
    format!("{v:.decimals$}")
}

fn linear_ticks(min: f64, max: f64) -> Vec<(f64, String)> {
    if max.partial_cmp(&min) != Some(std::cmp::Ordering::Greater) {
        return Vec::new();
    }
    let step = nice_step(max - min, 6);
    let first = (min / step - 1e-9).ceil() as i64;
    let last = (max / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            (v, format_number(v, step))
        })
        .collect()
}

fn log_ticks(min: f64, max: f64) -> (Vec<(f64, String)>, Vec<f64>) {
    if !(min > 0.0 && max > min) {
        return (Vec::new(), Vec::new());
    }
    let lo = (min.log10() - 1e-9).floor() as i32;
    let hi = (max.log10() + 1e-9).ceil() as i32;
    let decades = hi - lo;
    let every = if decades > 12 { 2 } else { 1 };
    let mut major = Vec::new();
    let mut minor = Vec::new();
    for e in lo..=hi {
        let v = 10f64.powi(e);
        if v >= min * (1.0 - 1e-9) && v <= max * (1.0 + 1e-9) && e % every == 0 {
            major.push((v, format!("10^{e}")));
        }
        if decades <= 8 {
            for m in 2..10 {
                let w = m as f64 * v;
                if w > min && w < max {
                    minor.push(w);
                }
            }
        }
    }
    if major.len() < 2 {
        // Less than a decade: label the 2 and 5 multiples too.
        for &w in &minor {
            let m = (w / 10f64.powf(w.log10().floor())).round();
            if m == 2.0 || m == 5.0 {
                major.push((w, format_number(w, w)));
            }
        }
        major.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    (major, minor)
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The printed width of `text` at `size` px, estimated: DejaVu Sans averages about 0.6 em a
/// character; markup characters do not print. Used to keep labels inside their figure.
fn text_width(text: &str, size: f64) -> f64 {
    let mut printed = 0usize;
    let mut escaped = false;
    for c in text.chars() {
        if escaped || !matches!(c, '\\' | '^' | '_') {
            printed += 1;
            escaped = false;
        } else if c == '\\' {
            escaped = true;
        }
    }
    0.6 * size * printed as f64
}

/// The font size at most `size` at which `text` fits in `width` px.
fn fitted_size(text: &str, size: f64, width: f64) -> f64 {
    let w = text_width(text, size);
    if w > width && w > 0.0 {
        (size * width / w).max(6.0)
    } else {
        size
    }
}

/// `text` with its markup characters escaped, so that it prints as written: for names from
/// outside the code (a scene called "smoke_box" must not print "box" as a subscript).
pub fn literal(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if matches!(c, '\\' | '^' | '_') {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// Text with `10^k`, `^x` (superscript) and `_x` (subscript) markup turned into tspans: a marker
/// applies to the following run of characters up to a space, comma, `)`, `/` or `|`. A
/// backslash prints the next character as it is (`\_`, `\^`, `\\`; see [`literal`]).
fn rich_text(text: &str) -> String {
    let mut out = String::new();
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\\' {
            if let Some(next) = chars.next() {
                out.push_str(&escape(&next.to_string()));
            }
        } else if c == '^' || c == '_' {
            let mut run = String::new();
            while let Some(&n) = chars.peek() {
                if n == ' ' || n == ',' || n == ')' || n == '/' || n == '|' || n == '^' || n == '_' {
                    break;
                }
                run.push(n);
                chars.next();
            }
            let (shift, back) = if c == '^' {
                ("-0.45em", "0.45em")
            } else {
                ("0.3em", "-0.3em")
            };
            let _ = write!(
                out,
                "<tspan dy=\"{shift}\" font-size=\"75%\">{}</tspan><tspan dy=\"{back}\">\u{200b}</tspan>",
                escape(&run)
            );
        } else {
            out.push_str(&escape(&c.to_string()));
        }
    }
    out
}

/// A plotting rectangle in pixels.
#[derive(Clone, Copy, Debug)]
struct Frame {
    left: f64,
    top: f64,
    width: f64,
    height: f64,
}

impl Frame {
    fn px(&self, x: &Axis, y: &Axis, p: (f64, f64)) -> Option<(f64, f64)> {
        let fx = x.fraction(p.0);
        let fy = y.fraction(p.1);
        if fx.is_finite() && fy.is_finite() {
            Some((self.left + fx * self.width, self.top + (1.0 - fy) * self.height))
        } else {
            None
        }
    }
}

/// The SVG document being written.
struct Svg {
    out: String,
    clip_count: usize,
}

const FONT: &str = "font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\"";

impl Svg {
    fn new(width: f64, height: f64) -> Self {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\">"
        );
        let _ = writeln!(out, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
        Svg { out, clip_count: 0 }
    }

    fn text(&mut self, x: f64, y: f64, size: f64, anchor: &str, text: &str, extra: &str) {
        let _ = writeln!(
            self.out,
            "<text x=\"{x:.2}\" y=\"{y:.2}\" font-size=\"{size:.1}\" text-anchor=\"{anchor}\" {FONT} {extra}>{}</text>",
            rich_text(text)
        );
    }

    fn line(&mut self, a: (f64, f64), b: (f64, f64), color: Color, width: f64) {
        let _ = writeln!(
            self.out,
            "<line x1=\"{:.2}\" y1=\"{:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"{}\" stroke-width=\"{width:.2}\"/>",
            a.0,
            a.1,
            b.0,
            b.1,
            color.hex()
        );
    }

    /// Starts a group clipped to `frame`; returns nothing, close with `end_group`.
    fn begin_clip(&mut self, frame: Frame) {
        self.clip_count += 1;
        let id = self.clip_count;
        let _ = writeln!(
            self.out,
            "<clipPath id=\"clip{id}\"><rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\"/></clipPath><g clip-path=\"url(#clip{id})\">",
            frame.left, frame.top, frame.width, frame.height
        );
    }

    fn end_group(&mut self) {
        self.out.push_str("</g>\n");
    }

    /// Axes box, ticks, tick labels, axis labels and light grid lines.
    fn axes(&mut self, frame: Frame, x: &Axis, y: &Axis, font: f64, grid: bool) {
        let (xt, xminor) = x.ticks();
        let (yt, yminor) = y.ticks();
        let bottom = frame.top + frame.height;
        let right = frame.left + frame.width;
        for (v, label) in &xt {
            let px = frame.left + x.fraction(*v) * frame.width;
            if grid {
                self.line((px, frame.top), (px, bottom), Color(230, 230, 230), 1.0);
            }
            self.line((px, bottom), (px, bottom + 5.0), Color::BLACK, 1.0);
            self.text(px, bottom + 7.0 + font, font, "middle", label, "");
        }
        for v in &xminor {
            let px = frame.left + x.fraction(*v) * frame.width;
            self.line((px, bottom), (px, bottom + 3.0), Color::BLACK, 0.8);
        }
        for (v, label) in &yt {
            let py = frame.top + (1.0 - y.fraction(*v)) * frame.height;
            if grid {
                self.line((frame.left, py), (right, py), Color(230, 230, 230), 1.0);
            }
            self.line((frame.left - 5.0, py), (frame.left, py), Color::BLACK, 1.0);
            self.text(frame.left - 8.0, py + 0.35 * font, font, "end", label, "");
        }
        for v in &yminor {
            let py = frame.top + (1.0 - y.fraction(*v)) * frame.height;
            self.line((frame.left - 3.0, py), (frame.left, py), Color::BLACK, 0.8);
        }
        let _ = writeln!(
            self.out,
            "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"none\" stroke=\"black\" stroke-width=\"1\"/>",
            frame.left, frame.top, frame.width, frame.height
        );
        self.text(
            frame.left + 0.5 * frame.width,
            bottom + 2.0 * font + 16.0,
            font * 1.1,
            "middle",
            &x.label,
            "",
        );
        let (lx, ly) = (frame.left - 3.6 * font - 14.0, frame.top + 0.5 * frame.height);
        self.text(
            lx,
            ly,
            font * 1.1,
            "middle",
            &y.label,
            &format!("transform=\"rotate(-90 {lx:.2} {ly:.2})\""),
        );
    }

    fn finish(mut self) -> String {
        self.out.push_str("</svg>\n");
        self.out
    }
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// A polyline; a NaN or non-drawable point breaks it.
    Line { width: f64, dashed: bool },
    /// A circle per point (radius in pixels).
    Points { radius: f64 },
}

/// A set of points drawn the same way.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Shown in the legend when present.
    pub label: Option<String>,
    pub points: Vec<(f64, f64)>,
    pub color: Color,
    pub mark: Mark,
}

impl Series {
    pub fn line(label: &str, points: Vec<(f64, f64)>, color: Color) -> Self {
        Series {
            label: Some(label.to_string()),
            points,
            color,
            mark: Mark::Line {
                width: 2.0,
                dashed: false,
            },
        }
    }

    pub fn points(label: &str, points: Vec<(f64, f64)>, color: Color, radius: f64) -> Self {
        Series {
            label: Some(label.to_string()),
            points,
            color,
            mark: Mark::Points { radius },
        }
    }
}

/// A shaded polygon in data coordinates, with its label drawn at `label_at`.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub polygon: Vec<(f64, f64)>,
    pub color: Color,
    pub opacity: f64,
    pub label: Option<(String, (f64, f64))>,
}

/// A text at data coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Annotation {
    pub at: (f64, f64),
    pub text: String,
    pub color: Color,
}

/// A chart of lines, markers and regions on two axes.
#[derive(Clone, Debug, PartialEq)]
pub struct XyChart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub regions: Vec<Region>,
    pub series: Vec<Series>,
    pub annotations: Vec<Annotation>,
    /// Pixels.
    pub width: f64,
    pub height: f64,
}

impl XyChart {
    pub fn new(title: &str, x: Axis, y: Axis) -> Self {
        XyChart {
            title: title.to_string(),
            x,
            y,
            regions: Vec::new(),
            series: Vec::new(),
            annotations: Vec::new(),
            width: 760.0,
            height: 560.0,
        }
    }

    /// The chart as an SVG document.
    pub fn to_svg(&self) -> String {
        let font = 13.0;
        let has_legend = self.series.iter().any(|s| s.label.is_some());
        let longest_label = self
            .series
            .iter()
            .filter_map(|s| s.label.as_deref())
            .map(|l| text_width(l, font))
            .fold(0.0, f64::max);
        let legend_width = if has_legend {
            (45.0 + longest_label).max(170.0)
        } else {
            0.0
        };
        let frame = Frame {
            left: 90.0,
            top: 40.0,
            width: self.width - 90.0 - 25.0 - legend_width,
            height: self.height - 40.0 - 70.0,
        };
        let mut svg = Svg::new(self.width, self.height);
        svg.text(
            self.width / 2.0,
            24.0,
            fitted_size(&self.title, font * 1.25, self.width - 20.0),
            "middle",
            &self.title,
            "font-weight=\"bold\"",
        );
        svg.begin_clip(frame);
        for region in &self.regions {
            let pts: Vec<(f64, f64)> = region
                .polygon
                .iter()
                .filter_map(|&p| frame.px(&self.x, &self.y, p))
                .collect();
            let _ = writeln!(
                svg.out,
                "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"{:.2}\" stroke=\"none\"/>",
                points_attr(&pts),
                region.color.hex(),
                region.opacity
            );
        }
        svg.end_group();
        svg.axes(frame, &self.x, &self.y, font, true);
        svg.begin_clip(frame);
        for region in &self.regions {
            if let Some((text, at)) = &region.label {
                if let Some(p) = frame.px(&self.x, &self.y, *at) {
                    svg.text(p.0, p.1, font * 1.3, "middle", text, "font-style=\"italic\"");
                }
            }
        }
        for s in &self.series {
            draw_series(&mut svg, frame, &self.x, &self.y, s);
        }
        for a in &self.annotations {
            if let Some(p) = frame.px(&self.x, &self.y, a.at) {
                // Kept inside the frame: moved left where it would run past the right edge.
                let right = frame.left + frame.width - 4.0;
                let x = p.0.min(right - text_width(&a.text, font)).max(frame.left + 4.0);
                svg.text(x, p.1, font, "start", &a.text, &format!("fill=\"{}\"", a.color.hex()));
            }
        }
        svg.end_group();
        if has_legend {
            let lx = frame.left + frame.width + 15.0;
            let mut ly = frame.top + 10.0;
            for s in self.series.iter().filter(|s| s.label.is_some()) {
                match s.mark {
                    Mark::Line { width, dashed } => {
                        let dash = if dashed { " stroke-dasharray=\"6 4\"" } else { "" };
                        let _ = writeln!(
                            svg.out,
                            "<line x1=\"{lx:.2}\" y1=\"{ly:.2}\" x2=\"{:.2}\" y2=\"{ly:.2}\" stroke=\"{}\" stroke-width=\"{width:.2}\"{dash}/>",
                            lx + 24.0,
                            s.color.hex()
                        );
                    }
                    Mark::Points { radius } => {
                        let _ = writeln!(
                            svg.out,
                            "<circle cx=\"{:.2}\" cy=\"{ly:.2}\" r=\"{:.2}\" fill=\"{}\"/>",
                            lx + 12.0,
                            radius.max(3.0),
                            s.color.hex()
                        );
                    }
                }
                svg.text(lx + 30.0, ly + 4.5, font, "start", s.label.as_deref().unwrap_or(""), "");
                ly += 20.0;
            }
        }
        svg.finish()
    }

    /// Writes the SVG to `path`.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_svg())
    }
}

fn points_attr(points: &[(f64, f64)]) -> String {
    let mut s = String::new();
    for (k, p) in points.iter().enumerate() {
        if k > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{:.2},{:.2}", p.0, p.1);
    }
    s
}

fn draw_series(svg: &mut Svg, frame: Frame, x: &Axis, y: &Axis, s: &Series) {
    match s.mark {
        Mark::Line { width, dashed } => {
            let dash = if dashed { " stroke-dasharray=\"6 4\"" } else { "" };
            let mut run: Vec<(f64, f64)> = Vec::new();
            let flush = |run: &mut Vec<(f64, f64)>, svg: &mut Svg| {
                if run.len() >= 2 {
                    let _ = writeln!(
                        svg.out,
                        "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width:.2}\" stroke-linejoin=\"round\"{dash}/>",
                        points_attr(run),
                        s.color.hex()
                    );
                }
                run.clear();
            };
            for &p in &s.points {
                match frame.px(x, y, p) {
                    Some(q) => run.push(q),
                    None => flush(&mut run, svg),
                }
            }
            flush(&mut run, svg);
        }
        Mark::Points { radius } => {
            for &p in &s.points {
                if let Some(q) = frame.px(x, y, p) {
                    let _ = writeln!(
                        svg.out,
                        "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"{radius:.2}\" fill=\"{}\"/>",
                        q.0,
                        q.1,
                        s.color.hex()
                    );
                }
            }
        }
    }
}

/// One set of bars of a histogram panel (one value per bin).
#[derive(Clone, Debug, PartialEq)]
pub struct Bars {
    pub label: String,
    pub values: Vec<f64>,
    pub color: Color,
    /// Filled bars when true, a step outline when false.
    pub filled: bool,
}

/// One histogram: bins with edges on `x`, bar sets drawn over each other in order.
#[derive(Clone, Debug, PartialEq)]
pub struct HistogramPanel {
    pub title: String,
    pub x: Axis,
    pub y_label: String,
    /// n + 1 bin edges for n values per bar set.
    pub edges: Vec<f64>,
    pub bars: Vec<Bars>,
}

/// Histogram panels in a grid, with one legend for all.
#[derive(Clone, Debug, PartialEq)]
pub struct HistogramGrid {
    pub title: String,
    pub columns: usize,
    pub panels: Vec<HistogramPanel>,
    /// Pixels per panel.
    pub panel_width: f64,
    pub panel_height: f64,
}

impl HistogramGrid {
    pub fn new(title: &str, columns: usize, panels: Vec<HistogramPanel>) -> Self {
        HistogramGrid {
            title: title.to_string(),
            columns: columns.max(1),
            panels,
            panel_width: 340.0,
            panel_height: 260.0,
        }
    }

    /// The grid as an SVG document.
    pub fn to_svg(&self) -> String {
        let font = 11.0;
        let rows = self.panels.len().div_ceil(self.columns);
        let header = 64.0;
        let width = self.panel_width * self.columns as f64;
        let height = header + self.panel_height * rows as f64;
        let mut svg = Svg::new(width, height);
        svg.text(width / 2.0, 22.0, 16.0, "middle", &self.title, "font-weight=\"bold\"");
        // Legend from the first panel's bar sets.
        if let Some(first) = self.panels.first() {
            let mut lx = 20.0;
            for b in &first.bars {
                let fill = if b.filled { b.color.hex() } else { "none".to_string() };
                let _ = writeln!(
                    svg.out,
                    "<rect x=\"{lx:.2}\" y=\"36\" width=\"18\" height=\"12\" fill=\"{fill}\" fill-opacity=\"0.75\" stroke=\"{}\" stroke-width=\"1.5\"/>",
                    b.color.hex()
                );
                svg.text(lx + 24.0, 46.0, 12.0, "start", &b.label, "");
                lx += 30.0 + 7.0 * b.label.chars().count() as f64;
            }
        }
        for (k, panel) in self.panels.iter().enumerate() {
            let (col, row) = (k % self.columns, k / self.columns);
            let frame = Frame {
                left: col as f64 * self.panel_width + 62.0,
                top: header + row as f64 * self.panel_height + 24.0,
                width: self.panel_width - 62.0 - 14.0,
                height: self.panel_height - 24.0 - 52.0,
            };
            let y_max = panel
                .bars
                .iter()
                .flat_map(|b| b.values.iter().copied())
                .filter(|v| v.is_finite())
                .fold(0.0f64, f64::max);
            let y = Axis::linear(&panel.y_label, 0.0, if y_max > 0.0 { 1.1 * y_max } else { 1.0 });
            svg.text(
                frame.left + frame.width / 2.0,
                frame.top - 8.0,
                12.0,
                "middle",
                &panel.title,
                "",
            );
            svg.begin_clip(frame);
            for b in &panel.bars {
                draw_bars(&mut svg, frame, &panel.x, &y, &panel.edges, b);
            }
            svg.end_group();
            svg.axes(frame, &panel.x, &y, font, false);
        }
        svg.finish()
    }

    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_svg())
    }
}

fn draw_bars(svg: &mut Svg, frame: Frame, x: &Axis, y: &Axis, edges: &[f64], b: &Bars) {
    let base = frame.top + frame.height;
    if b.filled {
        for (k, &v) in b.values.iter().enumerate() {
            let (Some(&e0), Some(&e1)) = (edges.get(k), edges.get(k + 1)) else {
                break;
            };
            if !v.is_finite() {
                continue;
            }
            let x0 = frame.left + x.fraction(e0) * frame.width;
            let x1 = frame.left + x.fraction(e1) * frame.width;
            let top = frame.top + (1.0 - y.fraction(v)) * frame.height;
            let _ = writeln!(
                svg.out,
                "<rect x=\"{x0:.2}\" y=\"{top:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{}\" fill-opacity=\"0.75\"/>",
                (x1 - x0).max(0.0),
                (base - top).max(0.0),
                b.color.hex()
            );
        }
    } else {
        let mut pts = Vec::new();
        for (k, &v) in b.values.iter().enumerate() {
            let (Some(&e0), Some(&e1)) = (edges.get(k), edges.get(k + 1)) else {
                break;
            };
            let v = if v.is_finite() { v } else { 0.0 };
            let top = frame.top + (1.0 - y.fraction(v)) * frame.height;
            pts.push((frame.left + x.fraction(e0) * frame.width, top));
            pts.push((frame.left + x.fraction(e1) * frame.width, top));
        }
        let _ = writeln!(
            svg.out,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>",
            points_attr(&pts),
            b.color.hex()
        );
    }
}

/// A sequential colour map (perceptually ordered, colour-blind safe), sampled at 9 anchors and
/// interpolated linearly in sRGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorMap {
    /// Matplotlib's viridis (dark blue → green → yellow).
    Viridis,
}

impl ColorMap {
    /// The colour at t in [0, 1] (clamped; NaN gives grey).
    pub fn at(self, t: f64) -> Color {
        const VIRIDIS: [(u8, u8, u8); 9] = [
            (68, 1, 84),
            (71, 44, 122),
            (59, 81, 139),
            (44, 113, 142),
            (33, 144, 141),
            (39, 173, 129),
            (92, 200, 99),
            (170, 220, 50),
            (253, 231, 37),
        ];
        if t.is_nan() {
            return Color::GREY;
        }
        let t = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
        let k = (t.floor() as usize).min(VIRIDIS.len() - 2);
        let f = t - k as f64;
        let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
        let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
        Color(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
    }
}

/// A disk at data coordinates, radius in data units, coloured by `value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disk {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
    pub value: f64,
    /// Drawn with an outline in the chart's `outline` colour (e.g. the analysed group).
    pub outlined: bool,
}

/// A thick segment at data coordinates drawn over the chart's frame (e.g. an inlet on a wall),
/// not clipped, so a segment along the frame's edge shows whole.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub from: (f64, f64),
    pub to: (f64, f64),
    pub color: Color,
    /// Pixels.
    pub width: f64,
}

/// Disks on linear axes with equal scales, coloured by value, with a colour bar.
#[derive(Clone, Debug, PartialEq)]
pub struct DiskChart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub disks: Vec<Disk>,
    pub color_map: ColorMap,
    /// The value range and scale of the colour bar (linear or log10), with its label.
    pub color_axis: Axis,
    /// Pixels of the plotting area's width; the height follows from the aspect ratio.
    pub width: f64,
    /// The colour of the outlined disks' outline.
    pub outline: Color,
    pub segments: Vec<Segment>,
    /// Rectangles coloured by value through the same colour map, drawn under the disks (a
    /// field on the cells of a grid).
    pub cells: Vec<CellRect>,
    /// Lines of text under the chart (what the outlines and segments mark, how values were
    /// obtained).
    pub notes: Vec<String>,
}

/// A rectangle from (x0, y0) to (x1, y1) at data coordinates, coloured by `value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellRect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
    pub value: f64,
}

impl DiskChart {
    /// A chart of `disks` with no outline, segment or note.
    pub fn new(title: &str, x: Axis, y: Axis, disks: Vec<Disk>, color_axis: Axis, width: f64) -> Self {
        DiskChart {
            title: title.to_string(),
            x,
            y,
            disks,
            color_map: ColorMap::Viridis,
            color_axis,
            width,
            outline: Color::RED,
            segments: Vec::new(),
            cells: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// The plotting frame and the document's width and height (pixels).
    fn layout(&self) -> (Frame, f64, f64) {
        let (left, top, right_band, bottom_band) = (90.0, 40.0, 130.0, 70.0);
        let aspect = (self.y.max - self.y.min) / (self.x.max - self.x.min);
        let frame = Frame {
            left,
            top,
            width: self.width,
            height: self.width * aspect,
        };
        let notes_h = 18.0 * self.notes.len() as f64;
        (
            frame,
            left + frame.width + right_band,
            top + frame.height + bottom_band + notes_h,
        )
    }

    /// The document's width and height (pixels), as [`DiskChart::to_svg`] draws it.
    pub fn size(&self) -> (f64, f64) {
        let (_, w, h) = self.layout();
        (w, h)
    }

    pub fn to_svg(&self) -> String {
        let font = 13.0;
        let (frame, total_w, total_h) = self.layout();
        let (left, top, bottom_band) = (frame.left, frame.top, 70.0);
        let right_band = total_w - left - frame.width;
        let note_size = 12.0;
        let mut svg = Svg::new(total_w, total_h);
        svg.text(
            total_w / 2.0,
            24.0,
            fitted_size(&self.title, font * 1.25, total_w - 20.0),
            "middle",
            &self.title,
            "font-weight=\"bold\"",
        );
        svg.begin_clip(frame);
        for c in &self.cells {
            let (Some(a), Some(b)) = (
                frame.px(&self.x, &self.y, (c.x0, c.y0)),
                frame.px(&self.x, &self.y, (c.x1, c.y1)),
            ) else {
                continue;
            };
            // Stroked in its own colour, so that no seam shows between neighbouring cells.
            let color = self.color_map.at(self.color_axis.fraction(c.value)).hex();
            let _ = writeln!(
                svg.out,
                "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{color}\" stroke=\"{color}\" stroke-width=\"0.6\"/>",
                a.0.min(b.0),
                a.1.min(b.1),
                (a.0 - b.0).abs(),
                (a.1 - b.1).abs(),
            );
        }
        let scale = frame.width / (self.x.max - self.x.min);
        // Outlined disks last, so that no neighbour covers their outline.
        let order = self
            .disks
            .iter()
            .filter(|d| !d.outlined)
            .chain(self.disks.iter().filter(|d| d.outlined));
        for d in order {
            if let Some(c) = frame.px(&self.x, &self.y, (d.x, d.y)) {
                let color = self.color_map.at(self.color_axis.fraction(d.value));
                let stroke = if d.outlined {
                    format!(" stroke=\"{}\" stroke-width=\"1.8\"", self.outline.hex())
                } else {
                    String::new()
                };
                let _ = writeln!(
                    svg.out,
                    "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.2}\" fill=\"{}\"{stroke}/>",
                    c.0,
                    c.1,
                    d.radius * scale,
                    color.hex()
                );
            }
        }
        svg.end_group();
        svg.axes(frame, &self.x, &self.y, font, false);
        for seg in &self.segments {
            if let (Some(a), Some(b)) = (frame.px(&self.x, &self.y, seg.from), frame.px(&self.x, &self.y, seg.to)) {
                let _ = writeln!(
                    svg.out,
                    "<line x1=\"{:.2}\" y1=\"{:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"{}\" stroke-width=\"{:.2}\" stroke-linecap=\"butt\"/>",
                    a.0,
                    a.1,
                    b.0,
                    b.1,
                    seg.color.hex(),
                    seg.width
                );
            }
        }
        for (k, note) in self.notes.iter().enumerate() {
            let y = top + frame.height + bottom_band + 18.0 * k as f64 + 4.0;
            svg.text(
                left,
                y,
                fitted_size(note, note_size, total_w - left - 10.0),
                "start",
                note,
                "",
            );
        }
        // Colour bar.
        let bar = Frame {
            left: left + frame.width + 30.0,
            top,
            width: 18.0,
            height: frame.height.min(360.0),
        };
        let steps = 64;
        for k in 0..steps {
            let t0 = k as f64 / steps as f64;
            let y0 = bar.top + (1.0 - t0 - 1.0 / steps as f64) * bar.height;
            let _ = writeln!(
                svg.out,
                "<rect x=\"{:.2}\" y=\"{y0:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{}\"/>",
                bar.left,
                bar.width,
                bar.height / steps as f64 + 0.5,
                self.color_map.at(t0 + 0.5 / steps as f64).hex()
            );
        }
        let (ticks, _) = self.color_axis.ticks();
        for (v, label) in ticks {
            let py = bar.top + (1.0 - self.color_axis.fraction(v)) * bar.height;
            svg.line(
                (bar.left + bar.width, py),
                (bar.left + bar.width + 4.0, py),
                Color::BLACK,
                1.0,
            );
            svg.text(bar.left + bar.width + 7.0, py + 4.0, 11.0, "start", &label, "");
        }
        svg.text(
            bar.left,
            bar.top + bar.height + 20.0,
            fitted_size(&self.color_axis.label, 12.0, right_band - 34.0),
            "start",
            &self.color_axis.label,
            "",
        );
        svg.finish()
    }

    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_svg())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_are_round_numbers_inside_the_range() {
        let t = linear_ticks(0.0, 1.0);
        let values: Vec<f64> = t.iter().map(|p| p.0).collect();
        assert_eq!(values, vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
        let labels: Vec<&str> = t.iter().map(|p| p.1.as_str()).collect();
        assert_eq!(labels, vec!["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let t = linear_ticks(0.0, 90.0);
        assert_eq!(t.first().unwrap().1, "0");
        assert_eq!(t.last().unwrap().1, "90");
        assert_eq!(t[1].1, "15");
        let t = linear_ticks(0.0, 1.0e-1);
        assert_eq!(t[1].1, "0.02");
    }

    #[test]
    fn log_ticks_label_decades() {
        let (major, minor) = log_ticks(1e-3, 1e3);
        let labels: Vec<&str> = major.iter().map(|p| p.1.as_str()).collect();
        assert_eq!(labels, vec!["10^-3", "10^-2", "10^-1", "10^0", "10^1", "10^2", "10^3"]);
        assert_eq!(minor.len(), 6 * 8);
    }

    #[test]
    fn axis_fraction_maps_the_ends_to_zero_and_one() {
        let a = Axis::log("x", 1e-2, 1e2);
        assert_eq!(a.fraction(1e-2), 0.0);
        assert_eq!(a.fraction(1.0), 0.5);
        assert_eq!(a.fraction(1e2), 1.0);
        assert!(a.fraction(-1.0).is_nan());
    }

    #[test]
    fn the_same_chart_gives_the_same_bytes_and_skips_bad_points() {
        let mut chart = XyChart::new("t", Axis::log("x", 0.1, 10.0), Axis::linear("y", 0.0, 1.0));
        chart.series.push(Series::line(
            "s",
            vec![(0.1, 0.0), (1.0, 0.5), (-1.0, 0.5), (2.0, 0.6), (10.0, 1.0)],
            Color::RED,
        ));
        let a = chart.to_svg();
        assert_eq!(a, chart.clone().to_svg());
        // The point at x = −1 cannot be drawn on a log axis: the line is broken in two.
        assert_eq!(a.matches("<polyline").count(), 2);
        assert!(a.ends_with("</svg>\n"));
    }

    #[test]
    fn viridis_ends_and_middle() {
        assert_eq!(ColorMap::Viridis.at(0.0), Color(68, 1, 84));
        assert_eq!(ColorMap::Viridis.at(1.0), Color(253, 231, 37));
        assert_eq!(ColorMap::Viridis.at(0.5), Color(33, 144, 141));
        assert_eq!(ColorMap::Viridis.at(2.0), Color(253, 231, 37));
    }

    #[test]
    fn disk_chart_draws_each_disk_with_its_colour() {
        let disk = |x: f64, value: f64, outlined: bool| Disk {
            x,
            y: 0.25,
            radius: 0.1,
            value,
            outlined,
        };
        let mut chart = DiskChart::new(
            "snapshot",
            Axis::linear("x (m)", 0.0, 1.0),
            Axis::linear("y (m)", 0.0, 0.5),
            vec![disk(0.75, 1.0, true), disk(0.25, 0.0, false)],
            Axis::linear("v_p (m/s)", 0.0, 1.0),
            400.0,
        );
        chart.segments.push(Segment {
            from: (0.4, 0.0),
            to: (0.6, 0.0),
            color: Color::ORANGE,
            width: 6.0,
        });
        chart.notes.push("red outline: the group".into());
        let svg = chart.to_svg();
        // Radius 0.1 of a 1.0-wide axis drawn 400 px wide: 40 px.
        assert!(svg.contains("r=\"40.00\" fill=\"#440154\"/>"));
        assert!(svg.contains("r=\"40.00\" fill=\"#fde725\" stroke=\"#d62728\""));
        // The outlined disk is drawn after the other, whatever their order in the chart.
        assert!(svg.find("#440154").unwrap() < svg.find("#fde725\" stroke").unwrap());
        // The segment on the floor: 0.4..0.6 of 400 px from x = 90 px, at the frame's bottom.
        assert!(svg.contains("<line x1=\"250.00\" y1=\"240.00\" x2=\"330.00\" y2=\"240.00\" stroke=\"#ff7f0e\""));
        assert!(svg.contains(">red outline: the group</text>"));
    }

    #[test]
    fn cells_are_drawn_under_the_disks_and_the_size_is_the_documents() {
        let mut chart = DiskChart::new(
            "field",
            Axis::linear("x (m)", 0.0, 1.0),
            Axis::linear("y (m)", 0.0, 0.5),
            vec![Disk {
                x: 0.5,
                y: 0.25,
                radius: 0.05,
                value: 0.0,
                outlined: false,
            }],
            Axis::linear("Φ", 0.0, 1.0),
            400.0,
        );
        chart.cells.push(CellRect {
            x0: 0.0,
            y0: 0.0,
            x1: 0.5,
            y1: 0.25,
            value: 1.0,
        });
        let svg = chart.to_svg();
        // The lower-left quarter: x 90–290 px, y 140–240 px (the frame's top at 40 px, 200 px high).
        let cell =
            "<rect x=\"90.00\" y=\"140.00\" width=\"200.00\" height=\"100.00\" fill=\"#fde725\" stroke=\"#fde725\"";
        assert!(svg.contains(cell), "{svg}");
        assert!(svg.find(cell).unwrap() < svg.find("<circle").unwrap());
        let (w, h) = chart.size();
        assert!(svg.starts_with(&format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\""
        )));
    }

    #[test]
    fn literal_text_prints_underscores_and_markup_still_works() {
        assert_eq!(rich_text(&literal("smoke_box")), "smoke_box");
        assert_eq!(rich_text(&literal("a^b\\c")), "a^b\\c");
        assert!(rich_text("v_p").contains("<tspan dy=\"0.3em\" font-size=\"75%\">p</tspan>"));
        assert_eq!(text_width(&literal("a_b"), 10.0), 18.0);
    }

    #[test]
    fn an_annotation_near_the_right_edge_is_moved_inside_the_frame() {
        let mut chart = XyChart::new("t", Axis::linear("x", 0.0, 1.0), Axis::linear("y", 0.0, 1.0));
        chart.annotations.push(Annotation {
            at: (0.99, 0.5),
            text: "P9: x = y".into(),
            color: Color::BLACK,
        });
        let svg = chart.to_svg();
        let line = svg.lines().find(|l| l.contains(">P9: x = y<")).unwrap();
        let x: f64 = line
            .split("x=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        // The frame ends at 760 − 25 = 735 px; the text is about 9 × 0.6 × 13 = 70 px wide.
        assert!(x + text_width("P9: x = y", 13.0) <= 735.0, "{x}");
    }
}
