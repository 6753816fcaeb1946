//! PNG figures for validation reports.
//!
//! Three kinds of figure are provided:
//!
//! * [`particle_field`]: particles drawn as squares coloured by a value, with a
//!   colour bar (viridis colour map), optional polylines on top and equal
//!   aspect ratio;
//! * [`shapes_overlay`]: several particle sets in flat colours (e.g. initial and
//!   final positions) with reference polylines on top and a legend, equal aspect;
//! * [`line_chart`]: x–y series (lines or markers) with optional log axes and a
//!   legend.
//!
//! Figures are 1200 px wide; a title too wide for them is set smaller and
//! wrapped. Log axes get labelled ticks at decades, or at 1-2-5 and finer
//! multiples over short ranges. Text uses the DejaVu Sans font embedded in the
//! binary, so no system font libraries are needed.

use std::fmt;
use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, KeyPointWeight, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// An sRGB colour.
pub type Rgb = (u8, u8, u8);

/// Error raised while rendering or writing a figure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotError(String);

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plot error: {}", self.0)
    }
}

impl std::error::Error for PlotError {}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError(e.to_string())
    }
}

/// Particles coloured by a scalar value, for [`particle_field`].
#[derive(Debug, Clone, Copy)]
pub struct ParticleField<'a> {
    /// Title drawn above the figure.
    pub title: &'a str,
    /// Particle x coordinates (m).
    pub xs: &'a [f64],
    /// Particle y coordinates (m).
    pub ys: &'a [f64],
    /// Value of each particle; non-finite values are drawn red.
    pub values: &'a [f64],
    /// Particle spacing dx (m); each particle is drawn as a square of side √2 dx
    /// ([`SQUARE_HALF_SIDE`]).
    pub spacing: f64,
    /// Label of the colour bar, e.g. `"pressure (Pa)"`.
    pub colour_label: &'a str,
    /// Colour range; `None` uses the min..max of the finite values.
    pub range: Option<(f64, f64)>,
    /// Positions of particles drawn grey under the field (e.g. walls).
    pub background: &'a [(f64, f64)],
    /// Polylines drawn on top; their labels are not shown (name them in the title).
    pub lines: &'a [Polyline],
}

/// A set of particles drawn in one flat colour by [`shapes_overlay`].
#[derive(Debug, Clone, Copy)]
pub struct ShapeLayer<'a> {
    /// Legend label; empty to leave the layer out of the legend.
    pub label: &'a str,
    /// Particle x coordinates (m).
    pub xs: &'a [f64],
    /// Particle y coordinates (m).
    pub ys: &'a [f64],
    pub colour: Rgb,
    /// Particle spacing dx (m); each particle is drawn as a square of side √2 dx
    /// ([`SQUARE_HALF_SIDE`]).
    pub spacing: f64,
}

/// A polyline in data coordinates (m) drawn on top by [`shapes_overlay`].
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    /// Legend label; empty to leave the line out of the legend.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub colour: Rgb,
    pub dashed: bool,
}

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Points joined by a solid line.
    Line,
    /// Open circles at the points, not joined.
    Markers,
    /// Crosses (×) at the points, not joined: a second set of markers that circles do not hide.
    Crosses,
}

/// One data series of a [`line_chart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label; empty to leave the series out of the legend.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub colour: Rgb,
    pub style: SeriesStyle,
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type MetreChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FONT: &str = "sans-serif";
const TITLE_SIZE: u32 = 26;
/// Smallest font size a title is shrunk to.
const MIN_TITLE_SIZE: u32 = 10;
/// Smallest font size of a colour bar's label (px).
const MIN_LABEL_SIZE: u32 = 10;
const DESC_SIZE: u32 = 20;
const TICK_SIZE: u32 = 16;
const LEGEND_SIZE: u32 = 18;

/// Width of every figure (px).
const WIDTH: u32 = 1200;
/// Height of a line chart (px).
const CHART_HEIGHT: u32 = 800;
/// Height of the title strip (px).
const TITLE_H: u32 = 50;
/// Margin around each chart (px).
const MARGIN: u32 = 20;
/// Space for the x tick labels and axis label (px).
const X_AREA: u32 = 70;
/// Space for the y tick labels and axis label (px).
const Y_AREA: u32 = 100;
/// Limits on the plot height of equal-aspect figures (px).
const MIN_PLOT_H: f64 = 200.0;
const MAX_PLOT_H: f64 = 1400.0;
/// Colour bar: gap to the plot, bar width, space for its tick labels and for
/// all its labels (px).
const BAR_GAP: u32 = 20;
const BAR_W: u32 = 30;
const BAR_TICK_LABELS: u32 = 80;
const BAR_LABELS: u32 = BAR_TICK_LABELS + DESC_SIZE + 20;
const BAR_SIDE: u32 = BAR_GAP + BAR_W + BAR_LABELS;
/// Legend: padding, sample width, row height and widest allowed (px).
const LEGEND_PAD: u32 = 12;
const LEGEND_MARK: u32 = 30;
const LEGEND_ROW: u32 = 28;
const LEGEND_MAX: u32 = 400;

const BACKGROUND_GREY: RGBColor = RGBColor(170, 170, 170);
const BAD_VALUE: RGBColor = RGBColor(255, 0, 0);

/// Half the side of the square drawn for a particle, in spacings: 1/√2, the smallest that
/// covers a lattice of spacing dx at every rotation (the cell centre of a lattice turned by
/// 45° lies dx/√2 from its corners in each axis), so that a mass that flowed off its
/// lattice leaves no holes and only gaps wider than (√2 − 1) dx show.
pub const SQUARE_HALF_SIDE: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Viridis sampled at 9 evenly spaced points, interpolated linearly.
const VIRIDIS: [Rgb; 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 82, 139),
    (44, 114, 142),
    (33, 145, 140),
    (40, 174, 128),
    (94, 201, 98),
    (173, 220, 48),
    (253, 231, 37),
];

/// Writes a particle field coloured by `field.values`, with `field.lines` on
/// top, to a PNG at `path`.
pub fn particle_field(path: impl AsRef<Path>, field: &ParticleField) -> Result<(), PlotError> {
    let n = field.xs.len();
    if field.ys.len() != n || field.values.len() != n {
        return Err(PlotError(format!(
            "particle_field: {} x, {} y and {} values",
            n,
            field.ys.len(),
            field.values.len()
        )));
    }
    check_spacing(field.spacing)?;
    let half = SQUARE_HALF_SIDE * field.spacing;
    let mut bounds = Bounds::EMPTY;
    for (&x, &y) in field.xs.iter().zip(field.ys) {
        bounds.include_square(x, y, half);
    }
    for &(x, y) in field.background {
        bounds.include_square(x, y, half);
    }
    bounds.include_lines(field.lines);
    let (lo, hi) = colour_range(field.range, field.values)?;

    ensure_font()?;
    let frame = bounds.equal_aspect_frame(BAR_SIDE)?;
    let root = BitMapBackend::new(path.as_ref(), (WIDTH, frame.height)).into_drawing_area();
    root.fill(&WHITE)?;
    draw_title(&root, field.title)?;
    let (_, body) = root.split_vertically(TITLE_H);
    let (main, side) = body.split_horizontally(WIDTH - BAR_SIDE);
    let mut chart = metre_chart(&main, &frame)?;

    let grey = field
        .background
        .iter()
        .map(|&(x, y)| (x, y, BACKGROUND_GREY));
    draw_squares(&root, &chart, grey, half)?;
    let coloured = field.xs.iter().zip(field.ys).zip(field.values);
    let coloured = coloured.map(|((&x, &y), &v)| {
        let colour = if v.is_finite() {
            viridis((v - lo) / (hi - lo))
        } else {
            BAD_VALUE
        };
        (x, y, colour)
    });
    draw_squares(&root, &chart, coloured, half)?;
    draw_lines(&mut chart, field.lines)?;
    colour_bar(&root, &side, lo..hi, field.colour_label)?;
    root.present()?;
    Ok(())
}

/// Writes particle sets (drawn in order, first at the bottom) and polylines on
/// top of them, with a legend and equal aspect ratio, to a PNG at `path`.
pub fn shapes_overlay(
    path: impl AsRef<Path>,
    title: &str,
    layers: &[ShapeLayer],
    lines: &[Polyline],
) -> Result<(), PlotError> {
    let mut bounds = Bounds::EMPTY;
    for layer in layers {
        if layer.xs.len() != layer.ys.len() {
            return Err(PlotError(format!(
                "shapes_overlay: layer '{}' has {} x and {} y",
                layer.label,
                layer.xs.len(),
                layer.ys.len()
            )));
        }
        check_spacing(layer.spacing)?;
        for (&x, &y) in layer.xs.iter().zip(layer.ys) {
            bounds.include_square(x, y, SQUARE_HALF_SIDE * layer.spacing);
        }
    }
    bounds.include_lines(lines);
    let layer_entries = layers
        .iter()
        .map(|l| (l.label, rgb(l.colour), Mark::Square));
    let line_entries = lines.iter().map(|l| {
        let mark = Mark::Line { dashed: l.dashed };
        (l.label.as_str(), rgb(l.colour), mark)
    });
    let entries = legend_entries(layer_entries.chain(line_entries));

    ensure_font()?;
    let side_w = legend_width(&entries)?;
    let frame = bounds.equal_aspect_frame(side_w)?;
    let root = BitMapBackend::new(path.as_ref(), (WIDTH, frame.height)).into_drawing_area();
    root.fill(&WHITE)?;
    draw_title(&root, title)?;
    let (_, body) = root.split_vertically(TITLE_H);
    let (main, side) = body.split_horizontally(WIDTH - side_w);
    let mut chart = metre_chart(&main, &frame)?;

    for layer in layers {
        let colour = rgb(layer.colour);
        let squares = layer.xs.iter().zip(layer.ys).map(|(&x, &y)| (x, y, colour));
        draw_squares(&root, &chart, squares, SQUARE_HALF_SIDE * layer.spacing)?;
    }
    draw_lines(&mut chart, lines)?;
    draw_legend(&root, &side, &entries)?;
    root.present()?;
    Ok(())
}

/// Writes an x–y chart of `series` to a PNG at `path`. On a log axis, points
/// with a non-positive coordinate on that axis are left out; non-finite
/// points are always left out.
pub fn line_chart(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_x: bool,
    log_y: bool,
) -> Result<(), PlotError> {
    let data: Vec<(&Series, Vec<(f64, f64)>)> = series
        .iter()
        .map(|s| (s, finite_points(&s.points, log_x, log_y)))
        .collect();
    let mut bounds = Bounds::EMPTY;
    for &(x, y) in data.iter().flat_map(|(_, p)| p) {
        bounds.include_point(x, y);
    }
    let entries = legend_entries(series.iter().map(|s| {
        let mark = match s.style {
            SeriesStyle::Line => Mark::Line { dashed: false },
            SeriesStyle::Markers => Mark::Circle,
            SeriesStyle::Crosses => Mark::Cross,
        };
        (s.label.as_str(), rgb(s.colour), mark)
    }));

    ensure_font()?;
    let side_w = legend_width(&entries)?;
    let root = BitMapBackend::new(path.as_ref(), (WIDTH, CHART_HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    draw_title(&root, title)?;
    let (_, body) = root.split_vertically(TITLE_H);
    let (main, side) = body.split_horizontally(WIDTH - side_w);

    let x = Axis::new(bounds.x, log_x, x_label);
    let y = Axis::new(bounds.y, log_y, y_label);
    draw_xy(&main, x, y, &data)?;
    draw_legend(&root, &side, &entries)?;
    root.present()?;
    Ok(())
}

/// Registers the embedded font with plotters, once per process.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError("the embedded font could not be loaded".into()))
    }
}

fn check_spacing(spacing: f64) -> Result<(), PlotError> {
    if spacing.is_finite() && spacing >= 0.0 {
        Ok(())
    } else {
        Err(PlotError(format!("invalid particle spacing {spacing}")))
    }
}

fn rgb((r, g, b): Rgb) -> RGBColor {
    RGBColor(r, g, b)
}

/// The viridis colour at `t` in 0..=1 (clamped).
fn viridis(t: f64) -> RGBColor {
    let last = VIRIDIS.len() - 1;
    let s = t.clamp(0.0, 1.0) * last as f64;
    let i = (s.floor() as usize).min(last - 1);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The colour range: the requested one, or min..max of the finite values,
/// widened when it is empty.
fn colour_range(range: Option<(f64, f64)>, values: &[f64]) -> Result<(f64, f64), PlotError> {
    let (lo, hi) = match range {
        Some((lo, hi)) if !(lo.is_finite() && hi.is_finite() && lo <= hi) => {
            return Err(PlotError(format!("invalid colour range {lo}..{hi}")));
        }
        Some(r) => r,
        None => {
            let mut e = Extent::EMPTY;
            values.iter().for_each(|&v| e.include(v));
            if e.is_empty() {
                (0.0, 1.0)
            } else {
                (e.lo, e.hi)
            }
        }
    };
    if lo < hi {
        Ok((lo, hi))
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        Ok((lo - d, hi + d))
    }
}

/// A closed interval of finite values; empty while `lo > hi`.
#[derive(Debug, Clone, Copy)]
struct Extent {
    lo: f64,
    hi: f64,
}

impl Extent {
    const EMPTY: Extent = Extent {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
    };

    fn include(&mut self, v: f64) {
        if v.is_finite() {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    fn is_empty(&self) -> bool {
        self.lo > self.hi
    }

    fn centre(&self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    fn width(&self) -> f64 {
        self.hi - self.lo
    }
}

/// Data bounds of a figure.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    x: Extent,
    y: Extent,
}

/// Image height and axis ranges of an equal-aspect figure.
struct Frame {
    height: u32,
    x: Range<f64>,
    y: Range<f64>,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        x: Extent::EMPTY,
        y: Extent::EMPTY,
    };

    /// Includes a finite point.
    fn include_point(&mut self, x: f64, y: f64) {
        self.include_square(x, y, 0.0);
    }

    /// Includes the finite points of `lines`.
    fn include_lines(&mut self, lines: &[Polyline]) {
        for &(x, y) in lines.iter().flat_map(|l| &l.points) {
            self.include_point(x, y);
        }
    }

    /// Includes the square of half side `half` centred on a finite point.
    fn include_square(&mut self, x: f64, y: f64, half: f64) {
        if x.is_finite() && y.is_finite() {
            self.x.include(x - half);
            self.x.include(x + half);
            self.y.include(y - half);
            self.y.include(y + half);
        }
    }

    /// Chooses the image height and axis ranges so that one metre spans the
    /// same number of pixels in x and y, leaving `side` px on the right.
    fn equal_aspect_frame(&self, side: u32) -> Result<Frame, PlotError> {
        if self.x.is_empty() {
            return Err(PlotError("nothing to plot: no finite positions".into()));
        }
        let plot_w = f64::from(WIDTH - side - 2 * MARGIN - Y_AREA);
        let pad = 0.02 * self.x.width().max(self.y.width());
        let (dx, dy) = if pad > 0.0 {
            (self.x.width() + 2.0 * pad, self.y.width() + 2.0 * pad)
        } else {
            (1.0, 1.0)
        };
        let plot_h = (plot_w * dy / dx).clamp(MIN_PLOT_H, MAX_PLOT_H).round();
        let metres_per_px = (dx / plot_w).max(dy / plot_h);
        let (hx, hy) = (0.5 * metres_per_px * plot_w, 0.5 * metres_per_px * plot_h);
        let (cx, cy) = (self.x.centre(), self.y.centre());
        Ok(Frame {
            height: TITLE_H + 2 * MARGIN + X_AREA + plot_h as u32,
            x: cx - hx..cx + hx,
            y: cy - hy..cy + hy,
        })
    }
}

fn font(size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().color(&BLACK)
}

/// Width of `text` in the font at `size` (px).
fn text_width(text: &str, size: u32) -> Result<u32, PlotError> {
    let (w, _) = font(size)
        .font
        .box_size(text)
        .map_err(|err| PlotError(format!("text layout failed: {err:?}")))?;
    Ok(w)
}

/// Distance between the baselines of title lines at font `size` (px).
fn line_height(size: u32) -> u32 {
    size * 6 / 5
}

/// `text` broken at spaces into lines no wider than `width` at font `size`
/// where the words allow, and the width of the widest line.
fn wrap(text: &str, size: u32, width: u32) -> Result<(Vec<String>, u32), PlotError> {
    let mut lines: Vec<String> = vec![];
    let mut widest = 0;
    for word in text.split_whitespace() {
        if let Some(last) = lines.last_mut() {
            let longer = format!("{last} {word}");
            let w = text_width(&longer, size)?;
            if w <= width {
                *last = longer;
                widest = widest.max(w);
                continue;
            }
        }
        widest = widest.max(text_width(word, size)?);
        lines.push(word.to_string());
    }
    Ok((lines, widest))
}

/// A title laid out to fit the figure: its font size and lines.
#[derive(Debug)]
struct TitleLayout {
    size: u32,
    lines: Vec<String>,
}

/// Lays `title` out in the title strip, `width` px wide: the largest font
/// size down to [`MIN_TITLE_SIZE`] at which its wrapped lines fit, on one
/// line where possible.
fn fit_title(title: &str, width: u32) -> Result<TitleLayout, PlotError> {
    for size in (MIN_TITLE_SIZE..=TITLE_SIZE).rev() {
        let (lines, widest) = wrap(title, size, width)?;
        let height = lines.len() as u32 * line_height(size);
        if widest <= width && height <= TITLE_H || size == MIN_TITLE_SIZE {
            let lines = balance(title, size, lines, widest)?;
            return Ok(TitleLayout { size, lines });
        }
    }
    unreachable!("the smallest size is always returned")
}

/// Rewraps `text`, wrapped into `lines` at most `widest` px wide, as narrow
/// as it goes without taking more lines, so that the last is not left short.
fn balance(
    text: &str,
    size: u32,
    mut lines: Vec<String>,
    mut widest: u32,
) -> Result<Vec<String>, PlotError> {
    while lines.len() > 1 && widest > size {
        let (narrower, w) = wrap(text, size, widest - size)?;
        if narrower.len() > lines.len() || w >= widest {
            break;
        }
        (lines, widest) = (narrower, w);
    }
    Ok(lines)
}

fn draw_title(root: &Area, title: &str) -> Result<(), PlotError> {
    let layout = fit_title(title, WIDTH - 2 * MARGIN)?;
    let style = font(layout.size).pos(Pos::new(HPos::Center, VPos::Center));
    let h = line_height(layout.size) as i32;
    let top = (TITLE_H as i32 - layout.lines.len() as i32 * h) / 2;
    for (i, line) in layout.lines.iter().enumerate() {
        let centre = ((WIDTH / 2) as i32, top + i as i32 * h + h / 2);
        root.draw_text(line, &style, centre)?;
    }
    Ok(())
}

/// Builds the chart of an equal-aspect figure and draws its axes in metres.
fn metre_chart<'a, 'b>(area: &'a Area<'b>, frame: &Frame) -> Result<MetreChart<'a, 'b>, PlotError> {
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(frame.x.clone(), frame.y.clone())?;
    let x_format = tick_formatter(&frame.x, false);
    let y_format = tick_formatter(&frame.y, false);
    let plot_h = frame.height - TITLE_H - 2 * MARGIN - X_AREA;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(10)
        .y_labels((plot_h / 40).max(3) as usize)
        .x_label_formatter(&*x_format)
        .y_label_formatter(&*y_format)
        .label_style(font(TICK_SIZE))
        .axis_desc_style(font(DESC_SIZE))
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()?;
    Ok(chart)
}

/// The continuous pixel position of a point of `chart`, before plotters
/// rounds it down to a whole pixel.
fn pixel_map(chart: &MetreChart) -> impl Fn(f64, f64) -> (f64, f64) {
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let (px, py) = chart.plotting_area().get_pixel_range();
    let lerp = |v: f64, r: &Range<f64>, a: i32, b: i32| {
        f64::from(a) + (v - r.start) / (r.end - r.start) * f64::from(b - a)
    };
    move |x, y| {
        (
            lerp(x, &xr, px.start, px.end - 1),
            lerp(y, &yr, py.end - 1, py.start),
        )
    }
}

/// The pixels `[lo, hi)` touched by the interval between two continuous pixel
/// positions, at least one pixel.
fn covered_pixels(a: f64, b: f64) -> (i32, i32) {
    let lo = a.min(b).floor() as i32;
    (lo, (a.max(b).ceil() as i32).max(lo + 1))
}

/// Draws axis-aligned squares of half side `half` (m) centred on the given
/// points. Each fills every pixel it touches, so squares closer than a
/// pixel (neighbours of a lattice among them) leave no seam.
fn draw_squares(
    root: &Area,
    chart: &MetreChart,
    squares: impl Iterator<Item = (f64, f64, RGBColor)>,
    half: f64,
) -> Result<(), PlotError> {
    let to_pixel = pixel_map(chart);
    for (x, y, colour) in squares {
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        let (ax, ay) = to_pixel(x - half, y - half);
        let (bx, by) = to_pixel(x + half, y + half);
        let ((x0, x1), (y0, y1)) = (covered_pixels(ax, bx), covered_pixels(ay, by));
        root.draw(&Rectangle::new([(x0, y0), (x1, y1)], colour.filled()))?;
    }
    Ok(())
}

/// Draws polylines 3 px wide over a metre chart.
fn draw_lines(chart: &mut MetreChart, lines: &[Polyline]) -> Result<(), PlotError> {
    for line in lines {
        let style = rgb(line.colour).stroke_width(3);
        let points = finite_points(&line.points, false, false);
        if line.dashed {
            chart.draw_series(DashedLineSeries::new(points, 12, 8, style))?;
        } else {
            chart.draw_series(LineSeries::new(points, style))?;
        }
    }
    Ok(())
}

/// The colour bar's labelled values: at least three round values of the range, whatever its
/// size ([`linear_ticks`]).
fn bar_labels(range: &Range<f64>) -> Vec<(f64, String)> {
    let format = tick_formatter(range, false);
    (linear_ticks(range.start, range.end).into_iter())
        .map(|v| (v, format(&v)))
        .collect()
}

/// Draws a vertical colour bar for `range` with its label in `area`, aligned
/// with the plot of [`metre_chart`].
fn colour_bar(root: &Area, area: &Area, range: Range<f64>, label: &str) -> Result<(), PlotError> {
    let bar = ChartBuilder::on(area)
        .margin_top(MARGIN)
        .margin_bottom(MARGIN + X_AREA)
        .margin_left(BAR_GAP)
        .set_label_area_size(LabelAreaPosition::Right, BAR_LABELS)
        .build_cartesian_2d(0.0..1.0, range.clone())?;
    let (xs, ys) = bar.plotting_area().get_pixel_range();
    let h = f64::from(ys.end - ys.start);
    for py in ys.clone() {
        let t = 1.0 - (f64::from(py - ys.start) + 0.5) / h;
        let row = [(xs.start, py), (xs.end, py + 1)];
        root.draw(&Rectangle::new(row, viridis(t).filled()))?;
    }
    let ticks = font(TICK_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    for (v, text) in bar_labels(&range) {
        let t = (v - range.start) / (range.end - range.start);
        let py = ys.start + ((1.0 - t) * (h - 1.0)).round() as i32;
        root.draw(&PathElement::new([(xs.end, py), (xs.end + 6, py)], BLACK))?;
        root.draw_text(&text, &ticks, (xs.end + 10, py))?;
    }
    let outline = [(xs.start, ys.start), (xs.end - 1, ys.end - 1)];
    root.draw(&Rectangle::new(outline, BLACK.stroke_width(1)))?;
    // the label runs along the bar: as large as fits its height, and never up into the title
    let room = (ys.end - ys.start).max(0) as u32;
    let (mut size, mut width) = (DESC_SIZE, text_width(label, DESC_SIZE)?);
    while size > MIN_LABEL_SIZE && width > room {
        size -= 1;
        width = text_width(label, size)?;
    }
    let half = width as i32 / 2;
    let style = font(size)
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Top));
    let at = (
        xs.end + BAR_TICK_LABELS as i32,
        ((ys.start + ys.end) / 2).max(ys.start + half),
    );
    root.draw_text(label, &style, at)?;
    Ok(())
}

/// The coordinate of a [`line_chart`] axis: linear with plotters' ticks, or
/// logarithmic with those of [`log_ticks`].
enum Scale {
    Linear(RangedCoordf64),
    Log {
        range: Range<f64>,
        labelled: Vec<f64>,
        unlabelled: Vec<f64>,
    },
}

impl Scale {
    fn new(range: Range<f64>, log: bool) -> Scale {
        if log {
            let (labelled, unlabelled) = log_ticks(&range);
            Scale::Log {
                range,
                labelled,
                unlabelled,
            }
        } else {
            Scale::Linear(range.into())
        }
    }
}

impl Ranged for Scale {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        match self {
            Scale::Linear(c) => c.map(v, limit),
            Scale::Log { range, .. } => {
                let t = (v / range.start).ln() / (range.end / range.start).ln();
                let span = f64::from(limit.1 - limit.0);
                (f64::from(limit.0) + t * span).round() as i32
            }
        }
    }

    /// Labelled ticks for bold grid lines, and more for light ones.
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        match (self, hint.weight()) {
            (Scale::Linear(c), _) => c.key_points(hint),
            (Scale::Log { labelled, .. }, KeyPointWeight::Bold) => labelled.clone(),
            (Scale::Log { unlabelled, .. }, KeyPointWeight::Any) => unlabelled.clone(),
        }
    }

    fn range(&self) -> Range<f64> {
        match self {
            Scale::Linear(c) => c.range(),
            Scale::Log { range, .. } => range.clone(),
        }
    }
}

/// One axis of a [`line_chart`]: its scale, label and tick format.
struct Axis<'a> {
    scale: Scale,
    label: &'a str,
    format: Box<dyn Fn(&f64) -> String>,
}

impl<'a> Axis<'a> {
    /// The axis over the data `extent`, with a margin.
    fn new(extent: Extent, log: bool, label: &'a str) -> Self {
        let range = padded_range(extent, log);
        Axis {
            format: tick_formatter(&range, log),
            scale: Scale::new(range, log),
            label,
        }
    }
}

fn draw_xy(
    area: &Area,
    x: Axis,
    y: Axis,
    data: &[(&Series, Vec<(f64, f64)>)],
) -> Result<(), PlotError> {
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(x.scale, y.scale)?;
    chart
        .configure_mesh()
        .x_labels(12)
        .y_labels(12)
        .max_light_lines(4)
        .x_label_formatter(&*x.format)
        .y_label_formatter(&*y.format)
        .label_style(font(TICK_SIZE))
        .axis_desc_style(font(DESC_SIZE))
        .x_desc(x.label)
        .y_desc(y.label)
        .draw()?;
    for (series, points) in data {
        let colour = rgb(series.colour);
        match series.style {
            SeriesStyle::Line => {
                // one path per segment: a 2-pixel polyline joins its segments with mitres, and
                // at a spike (up and straight down again) the mitre shot far past the frame
                let style = colour.stroke_width(2);
                chart.draw_series(
                    points
                        .windows(2)
                        .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                )?;
            }
            SeriesStyle::Markers => {
                let style = colour.stroke_width(2);
                chart.draw_series(points.iter().map(|&p| Circle::new(p, 5, style)))?;
            }
            SeriesStyle::Crosses => {
                let style = colour.stroke_width(2);
                chart.draw_series(points.iter().map(|&p| Cross::new(p, 5, style)))?;
            }
        }
    }
    Ok(())
}

/// The finite points, also positive in x (y) when `log_x` (`log_y`).
fn finite_points(points: &[(f64, f64)], log_x: bool, log_y: bool) -> Vec<(f64, f64)> {
    let keep = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    points
        .iter()
        .copied()
        .filter(|&(x, y)| keep(x, log_x) && keep(y, log_y))
        .collect()
}

/// The axis range of a line chart: the data extent with a small margin.
fn padded_range(e: Extent, log: bool) -> Range<f64> {
    match (e.is_empty(), log) {
        (true, false) => 0.0..1.0,
        (true, true) => 1.0..10.0,
        (false, false) => {
            let pad = if e.lo < e.hi {
                0.03 * e.width()
            } else if e.lo == 0.0 {
                1.0
            } else {
                0.1 * e.lo.abs()
            };
            e.lo - pad..e.hi + pad
        }
        (false, true) => decade_ends(e.lo, e.hi).unwrap_or_else(|| {
            let factor = if e.lo < e.hi {
                (e.hi / e.lo).powf(0.03)
            } else {
                2.0
            };
            e.lo / factor..e.hi * factor
        }),
    }
}

/// Data over a log axis holding three or more decades, which [`log_ticks`] labels (every
/// n-th over many): the range out to the labelled decades around them, so that no data lie
/// beyond the outermost labels (data on a decade end there); `None` for fewer decades, labelled
/// at 1-2-5 or finer.
fn decade_ends(lo: f64, hi: f64) -> Option<Range<f64>> {
    let (mut d0, mut d1) = (
        (lo.log10() + 1e-9).floor() as i32,
        (hi.log10() - 1e-9).ceil() as i32,
    );
    let inside = (d0..=d1)
        .filter(|&d| (lo * (1.0 - 1e-9)..=hi * (1.0 + 1e-9)).contains(&10f64.powi(d)))
        .count();
    if inside < 3 {
        return None;
    }
    // out to multiples of the labelling stride, which the wider range may raise
    loop {
        let every = ((f64::from(d1 - d0) / MAX_LOG_LABELS).ceil() as i32).max(1);
        let (e0, e1) = (
            d0.div_euclid(every) * every,
            -((-d1).div_euclid(every)) * every,
        );
        if (e0, e1) == (d0, d1) {
            return Some(10f64.powi(d0)..10f64.powi(d1));
        }
        (d0, d1) = (e0, e1);
    }
}

/// Most labelled decades on a log axis.
const MAX_LOG_LABELS: f64 = 10.0;

/// Tick positions of a log axis over `range` (positive): labelled ones and
/// unlabelled ones for light grid lines. Labels go at the sparsest of these
/// that gives at least three: decades (every n-th over many), 1-2-5 multiples,
/// 1..9 multiples, evenly spaced round values.
fn log_ticks(range: &Range<f64>) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = (range.start.min(range.end), range.start.max(range.end));
    let decades = (hi / lo).log10();
    let (d0, d1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let inside = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let multiples = |mantissas: &[f64], every: i32| -> Vec<f64> {
        (d0..=d1)
            .filter(|d| d.rem_euclid(every) == 0)
            .flat_map(|d| mantissas.iter().map(move |m| m * 10f64.powi(d)))
            .filter(inside)
            .collect()
    };
    let digits: Vec<f64> = (1..=9).map(f64::from).collect();
    let every = (decades / MAX_LOG_LABELS).ceil().max(1.0) as i32;
    let labelled = [
        multiples(&[1.0], every),
        multiples(&[1.0, 2.0, 5.0], 1),
        multiples(&digits, 1),
    ]
    .into_iter()
    .find(|t| t.len() >= 3)
    .unwrap_or_else(|| linear_ticks(lo, hi));
    let unlabelled = if decades <= 6.0 {
        multiples(&digits, 1)
    } else {
        multiples(&[1.0], 1)
    };
    (labelled, unlabelled)
}

/// Round values in `lo..=hi`: multiples of the largest step of 1, 2 or 5 times
/// a power of ten that gives at least three of them.
fn linear_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let most = (hi - lo) / 3.0;
    let magnitude = 10f64.powf(most.log10().floor());
    let step = [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|&s| s <= most)
        .unwrap_or(magnitude);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Tick label format for an axis showing `range`.
fn tick_formatter(range: &Range<f64>, log: bool) -> Box<dyn Fn(&f64) -> String> {
    if log {
        return Box::new(|&v: &f64| {
            let a = v.abs();
            if (1e-3..1e4).contains(&a) {
                let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
                trim_fraction(&format!("{v:.decimals$}"))
            } else {
                scientific(v)
            }
        });
    }
    let span = range.end - range.start;
    let magnitude = if span > 0.0 {
        span.log10().floor() as i32
    } else {
        0
    };
    Box::new(move |&v: &f64| {
        if v.abs() < 1e-9 * span {
            "0".to_string()
        } else if !(-4..5).contains(&magnitude) {
            scientific(v)
        } else {
            let decimals = (2 - magnitude).max(0) as usize;
            trim_fraction(&format!("{v:.decimals$}"))
        }
    })
}

fn trim_fraction(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// `v` with three significant digits, e.g. `1.5e4`.
fn scientific(v: f64) -> String {
    let s = format!("{v:.2e}");
    match s.split_once('e') {
        Some((mantissa, exponent)) => format!("{}e{}", trim_fraction(mantissa), exponent),
        None => s,
    }
}

/// The sample drawn next to a legend label.
#[derive(Debug, Clone, Copy)]
enum Mark {
    Square,
    Line { dashed: bool },
    Circle,
    Cross,
}

struct LegendEntry<'a> {
    label: &'a str,
    colour: RGBColor,
    mark: Mark,
}

fn legend_entries<'a>(
    items: impl Iterator<Item = (&'a str, RGBColor, Mark)>,
) -> Vec<LegendEntry<'a>> {
    items
        .filter(|(label, _, _)| !label.is_empty())
        .map(|(label, colour, mark)| LegendEntry {
            label,
            colour,
            mark,
        })
        .collect()
}

/// Width of the legend strip right of the plot: 0 without entries.
fn legend_width(entries: &[LegendEntry]) -> Result<u32, PlotError> {
    if entries.is_empty() {
        return Ok(0);
    }
    let mut widest = 0;
    for e in entries {
        widest = widest.max(text_width(e.label, LEGEND_SIZE)?);
    }
    Ok((widest + LEGEND_MARK + 4 * LEGEND_PAD).min(LEGEND_MAX))
}

/// Draws the legend at the top of `side`, aligned with the plot top.
fn draw_legend(root: &Area, side: &Area, entries: &[LegendEntry]) -> Result<(), PlotError> {
    if entries.is_empty() {
        return Ok(());
    }
    let (x0, _) = side.get_base_pixel();
    let (w, _) = side.dim_in_pixel();
    let y0 = (TITLE_H + MARGIN) as i32;
    let rows = entries.len() as i32;
    let frame_h = rows * LEGEND_ROW as i32 + LEGEND_PAD as i32;
    let frame = [(x0, y0), (x0 + w as i32 - LEGEND_PAD as i32, y0 + frame_h)];
    root.draw(&Rectangle::new(
        frame,
        RGBColor(120, 120, 120).stroke_width(1),
    ))?;
    let text = font(LEGEND_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    let pad = LEGEND_PAD as i32;
    let mark_w = LEGEND_MARK as i32;
    for (i, e) in entries.iter().enumerate() {
        let y = y0 + pad / 2 + i as i32 * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2;
        let (left, right) = (x0 + pad, x0 + pad + mark_w);
        let cx = (left + right) / 2;
        match e.mark {
            Mark::Square => {
                let square = [(cx - 7, y - 7), (cx + 7, y + 7)];
                root.draw(&Rectangle::new(square, e.colour.filled()))?;
            }
            Mark::Line { dashed: false } => {
                root.draw(&PathElement::new(
                    vec![(left, y), (right, y)],
                    e.colour.stroke_width(3),
                ))?;
            }
            Mark::Line { dashed: true } => {
                for start in [left, left + 11, left + 22] {
                    let dash = vec![(start, y), (start + 8, y)];
                    root.draw(&PathElement::new(dash, e.colour.stroke_width(3)))?;
                }
            }
            Mark::Circle => {
                root.draw(&Circle::new((cx, y), 5, e.colour.stroke_width(2)))?;
            }
            Mark::Cross => {
                root.draw(&Cross::new((cx, y), 5, e.colour.stroke_width(2)))?;
            }
        }
        root.draw_text(e.label, &text, (right + pad, y))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A fixed path per test under the temp dir, overwritten on each run.
    fn temp_png(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join("geosph-plot-tests");
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn read_rgb(path: &Path) -> image::RgbImage {
        image::open(path).expect("PNG decodes").to_rgb8()
    }

    fn viridis_rgb(t: f64) -> image::Rgb<u8> {
        let RGBColor(r, g, b) = viridis(t);
        image::Rgb([r, g, b])
    }

    /// Bounding box (x0, y0, x1, y1, inclusive) and centroid of the pixels of
    /// `colour` with x < `x_max`.
    fn patch(img: &image::RgbImage, colour: image::Rgb<u8>, x_max: u32) -> ([u32; 4], (f64, f64)) {
        let mut bbox = [u32::MAX, u32::MAX, 0, 0];
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for (x, y, p) in img.enumerate_pixels() {
            if x < x_max && *p == colour {
                bbox = [
                    bbox[0].min(x),
                    bbox[1].min(y),
                    bbox[2].max(x),
                    bbox[3].max(y),
                ];
                (sx, sy, n) = (sx + f64::from(x), sy + f64::from(y), n + 1.0);
            }
        }
        assert!(n > 0.0, "no pixel of colour {colour:?}");
        (bbox, (sx / n, sy / n))
    }

    #[test]
    fn colour_map_ends_and_clamping() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(0.5), RGBColor(33, 145, 140));
    }

    #[test]
    fn tick_labels_are_short() {
        let f = tick_formatter(&(0.0..4.0), false);
        assert_eq!(f(&0.5), "0.5");
        assert_eq!(f(&2.0), "2");
        assert_eq!(f(&1e-17), "0");
        let f = tick_formatter(&(0.0..2e5), false);
        assert_eq!(f(&150000.0), "1.5e5");
        let f = tick_formatter(&(1e-6..1.0), true);
        assert_eq!(f(&0.01), "0.01");
        assert_eq!(f(&1e-5), "1e-5");
        assert_eq!(f(&100.0), "100");
    }

    /// The labels of the ticks [`log_ticks`] labels over `lo..hi`.
    fn log_labels(lo: f64, hi: f64) -> Vec<String> {
        let format = tick_formatter(&(lo..hi), true);
        log_ticks(&(lo..hi)).0.iter().map(format).collect()
    }

    #[test]
    fn log_ticks_label_short_ranges() {
        assert_eq!(log_labels(0.3, 10.0), ["0.5", "1", "2", "5", "10"]);
        assert_eq!(log_labels(0.03, 0.05), ["0.03", "0.04", "0.05"]);
        assert_eq!(
            log_labels(0.031, 0.039),
            ["0.032", "0.034", "0.036", "0.038"]
        );
        assert_eq!(
            log_labels(2e-6, 3.0),
            ["1e-5", "1e-4", "0.001", "0.01", "0.1", "1"]
        );
        let (labelled, unlabelled) = log_ticks(&(0.3..10.0));
        assert_eq!(unlabelled.len(), 7 + 9 + 1, "0.3..0.9, 1..9, 10");
        assert!(labelled.iter().all(|v| unlabelled.contains(v)));
    }

    #[test]
    fn log_axes_end_at_labels() {
        // over three decades or more the data lie within the labelled decades, also over many
        // decades where only every n-th is labelled, and data on a decade end there
        for (lo, hi) in [
            (0.004, 8.0),
            (3e-9, 0.02),
            (1e-12, 3.0),
            (1e-6, 0.5),
            (2e-30, 5e9),
        ] {
            let r = padded_range(Extent { lo, hi }, true);
            let labels = log_ticks(&r).0;
            let (first, last) = (labels[0], *labels.last().unwrap());
            let near = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-9;
            assert!(
                near(first, r.start) && near(last, r.end),
                "{lo}..{hi}: {r:?} {labels:?}"
            );
            assert!(first <= lo && last >= hi, "{lo}..{hi}: {labels:?}");
        }
        let r = padded_range(Extent { lo: 1e-6, hi: 0.5 }, true);
        assert!((r.start / 1e-6 - 1.0).abs() < 1e-9, "{r:?}");
        // fewer decades: padded, not widened
        let r = padded_range(Extent { lo: 0.3, hi: 2.0 }, true);
        assert!(r.start > 0.25 && r.end < 2.5, "{r:?}");
    }

    #[test]
    fn colour_bars_label_three_values_of_any_range() {
        for range in [
            -3e-4..2e-4,
            0.0..1.0,
            -0.0021..0.0024,
            5.0..5.001,
            -2e7..-1e7,
        ] {
            let labels = bar_labels(&range);
            let mut texts: Vec<_> = labels.iter().map(|(_, t)| t.clone()).collect();
            texts.dedup();
            assert!(
                texts.len() >= 3 && texts.len() == labels.len(),
                "{range:?}: {texts:?}"
            );
            let slack = 1e-9 * (range.end - range.start);
            let inside = |v: f64| v >= range.start - slack && v <= range.end + slack;
            assert!(labels.iter().all(|&(v, _)| inside(v)), "{range:?}");
        }
    }

    #[test]
    fn log_ticks_label_any_range() {
        for lo in [1.7e-9, 3e-4, 0.03, 0.3, 1.0, 4.2, 950.0, 6e7] {
            for ratio in [1.05, 1.3, 2.0, 5.0, 10.0, 31.6, 1e3, 1e8, 1e40] {
                let hi = lo * ratio;
                let (ticks, _) = log_ticks(&(lo..hi));
                let labels = log_labels(lo, hi);
                let at = format!("{lo}..{hi}: {labels:?}");
                assert!((3..=12).contains(&ticks.len()), "{at}");
                let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
                assert!(ticks.iter().all(|&v| inside(v)), "{at}");
                assert!(ticks.windows(2).all(|w| w[0] < w[1]), "{at}");
                let mut distinct = labels.clone();
                distinct.dedup();
                assert_eq!(distinct.len(), labels.len(), "{at}");
                assert!(labels.iter().all(|l| l.len() <= 7), "{at}");
            }
        }
    }

    #[test]
    fn long_titles_are_shrunk_and_wrapped_to_fit() {
        let width = WIDTH - 2 * MARGIN;
        let short = fit_title("Front position", width).unwrap();
        assert_eq!((short.size, short.lines.len()), (TITLE_SIZE, 1));
        let long = "griffiths_lane_1999_ex1: SPH slip band (plastic strain at F = 1.312) \
                    with the Bishop critical circle (red, F = 1.378)";
        assert!(text_width(long, TITLE_SIZE).unwrap() > width);
        let longer = format!("{long}; {long}");
        for title in [long, &longer] {
            let layout = fit_title(title, width).unwrap();
            assert!(layout.size < TITLE_SIZE && layout.size >= MIN_TITLE_SIZE);
            for line in &layout.lines {
                assert!(text_width(line, layout.size).unwrap() <= width, "{line}");
            }
            assert!(layout.lines.len() as u32 * line_height(layout.size) <= TITLE_H);
            assert_eq!(
                layout.lines.join(" "),
                title.split_whitespace().collect::<Vec<_>>().join(" ")
            );
        }
        assert_eq!(fit_title(long, width).unwrap().lines.len(), 1);
    }

    /// Whether a pixel is dark (text, lines), not white or light grey.
    fn dark(p: &image::Rgb<u8>) -> bool {
        p.0.iter().all(|&c| c < 160)
    }

    /// The number of runs of consecutive rows `ys` with a dark pixel in columns `xs`.
    fn dark_row_runs(img: &image::RgbImage, xs: Range<u32>, ys: Range<u32>) -> usize {
        let rows: Vec<bool> = ys
            .map(|y| xs.clone().any(|x| dark(img.get_pixel(x, y))))
            .collect();
        rows.windows(2).filter(|w| w[1] && !w[0]).count() + usize::from(rows[0])
    }

    #[test]
    fn long_title_stays_inside_and_log_axis_is_labelled() {
        let long = "Dam-break front RMS error against wall time at three spacings \
                    (a/10, a/20, a/40), geosph ISPH beside PySPH WCSPH, two threads each";
        let series = [Series {
            label: String::new(),
            points: vec![(0.4, 0.048), (1.6, 0.041), (9.5, 0.031)],
            colour: (200, 30, 30),
            style: SeriesStyle::Line,
        }];
        let path = temp_png("line_chart_long_title.png");
        line_chart(&path, long, "t (s)", "error", &series, true, true).unwrap();
        let img = read_rgb(&path);
        let edge = MARGIN / 2;
        assert_eq!(dark_row_runs(&img, 0..edge, 0..TITLE_H), 0, "left edge");
        assert_eq!(
            dark_row_runs(&img, WIDTH - edge..WIDTH, 0..TITLE_H),
            0,
            "right edge"
        );
        assert!(dark_row_runs(&img, 0..WIDTH, 0..TITLE_H) >= 1, "no title");
        // y tick labels: right of the axis description, left of the axis
        let label_columns = MARGIN + 40..MARGIN + Y_AREA - 8;
        let plot_rows = TITLE_H + MARGIN..CHART_HEIGHT - MARGIN - X_AREA;
        let y_labels = dark_row_runs(&img, label_columns, plot_rows);
        assert!(y_labels >= 3, "{y_labels} y tick labels");
    }

    #[test]
    fn a_long_colour_bar_label_stays_below_the_title_strip() {
        // a wide, low field: the plot (and the bar) at its smallest height
        let (xs, ys): (Vec<f64>, Vec<f64>) = (0..200).map(|i| (i as f64 * 0.1, 0.0)).unzip();
        let values: Vec<f64> = (0..200).map(f64::from).collect();
        let path = temp_png("long_bar_label.png");
        let field = ParticleField {
            title: "T",
            xs: &xs,
            ys: &ys,
            values: &values,
            spacing: 0.1,
            colour_label: "equivalent plastic strain at the end of the failing trial (-)",
            range: None,
            background: &[],
            lines: &[],
        };
        particle_field(&path, &field).unwrap();
        let img = read_rgb(&path);
        let label_columns = WIDTH - BAR_LABELS + BAR_TICK_LABELS - 10..WIDTH;
        assert_eq!(
            dark_row_runs(&img, label_columns.clone(), 0..TITLE_H + MARGIN),
            0
        );
        assert!(dark_row_runs(&img, label_columns, TITLE_H + MARGIN..img.height()) >= 1);
    }

    #[test]
    fn particle_field_colours_with_equal_aspect() {
        // 12 x 4 particles of spacing 0.1 m; value i + j is smallest at the
        // bottom-left particle and largest at the top-right one.
        let (nx, ny, dx) = (12, 4, 0.1);
        let (mut xs, mut ys, mut values) = (vec![], vec![], vec![]);
        for j in 0..ny {
            for i in 0..nx {
                xs.push((i as f64 + 0.5) * dx);
                ys.push((j as f64 + 0.5) * dx);
                values.push((i + j) as f64);
            }
        }
        let wall: Vec<_> = (0..nx)
            .map(|i| ((i as f64 + 0.5) * dx, -0.5 * dx))
            .collect();
        let path = temp_png("particle_field.png");
        let field = ParticleField {
            title: "Known layout: value = i + j",
            xs: &xs,
            ys: &ys,
            values: &values,
            spacing: dx,
            colour_label: "i + j (-)",
            range: None,
            background: &wall,
            lines: &[],
        };
        particle_field(&path, &field).unwrap();
        let img = read_rgb(&path);
        assert_eq!(img.width(), WIDTH);

        let plot_right = WIDTH - BAR_SIDE;
        let (top_box, top_c) = patch(&img, viridis_rgb(1.0), plot_right);
        let (bottom_box, _) = patch(&img, viridis_rgb(0.0), plot_right);
        for b in [top_box, bottom_box] {
            let (w, h) = (b[2] - b[0] + 1, b[3] - b[1] + 1);
            assert!(
                w > 10 && w.abs_diff(h) <= 1,
                "particle square is {w} x {h} px"
            );
        }
        // Max right of and above min, 11 x 3 spacings apart, squares √2 spacings wide. The
        // top-right square is drawn last, whole; of the bottom-left one only its outer
        // corner is sure to show (its neighbours cover the rest).
        let side = f64::from(top_box[2] - top_box[0] + 1);
        let bottom_centre = (
            f64::from(bottom_box[0]) + 0.5 * side,
            f64::from(bottom_box[3] + 1) - 0.5 * side,
        );
        let (dx_px, dy_px) = (top_c.0 - bottom_centre.0, bottom_centre.1 - top_c.1);
        assert!(dx_px > 0.0 && dy_px > 0.0);
        assert!(
            (dx_px / dy_px - 11.0 / 3.0).abs() < 0.05,
            "{dx_px} vs {dy_px}"
        );
        let expected = 2.0 * SQUARE_HALF_SIDE * dx_px / 11.0;
        assert!((side - expected).abs() <= 1.5, "{side} vs {expected}");
    }

    /// The number of white pixels in the box (x0, y0, x1, y1, inclusive).
    fn white_inside(img: &image::RgbImage, bbox: [u32; 4]) -> usize {
        let white = image::Rgb([255, 255, 255]);
        let mut n = 0;
        for y in bbox[1]..=bbox[3] {
            for x in bbox[0]..=bbox[2] {
                n += usize::from(*img.get_pixel(x, y) == white);
            }
        }
        n
    }

    /// A deterministic value in -0.5..0.5 for index `k`.
    fn jitter(k: usize) -> f64 {
        ((k as f64 * 12.9898).sin() * 43758.5453).rem_euclid(1.0) - 0.5
    }

    /// Particles of one value (the top of the colour range) drawn into `file`, read back.
    fn uniform_field(xs: &[f64], ys: &[f64], dx: f64, file: &str) -> image::RgbImage {
        let values = vec![1.0; xs.len()];
        let path = temp_png(file);
        let field = ParticleField {
            title: "Uniform particles",
            xs,
            ys,
            values: &values,
            spacing: dx,
            colour_label: "v",
            range: Some((0.0, 1.0)),
            background: &[],
            lines: &[],
        };
        particle_field(&path, &field).unwrap();
        read_rgb(&path)
    }

    #[test]
    fn particle_field_lattice_has_no_seams() {
        // A lattice at an awkward spacing, exact and with positions moved by up to 1.5% of
        // the spacing (under half a pixel): its squares must tile the block either way.
        let (nx, ny, dx) = (37, 13, 0.0371);
        for amplitude in [0.0, 0.03] {
            let (mut xs, mut ys) = (vec![], vec![]);
            for j in 0..ny {
                for i in 0..nx {
                    let k = 2 * (j * nx + i);
                    xs.push(0.013 + (i as f64 + amplitude * jitter(k)) * dx);
                    ys.push(-0.41 + (j as f64 + amplitude * jitter(k + 1)) * dx);
                }
            }
            let img = uniform_field(&xs, &ys, dx, "particle_field_lattice.png");
            let (mut bbox, _) = patch(&img, viridis_rgb(1.0), WIDTH - BAR_SIDE);
            // the outer squares may sit a pixel in or out: look inside them
            bbox = [bbox[0] + 2, bbox[1] + 2, bbox[2] - 2, bbox[3] - 2];
            let white = white_inside(&img, bbox);
            assert_eq!(
                white, 0,
                "{white} white pixels inside {bbox:?} at {amplitude}"
            );
        }
    }

    #[test]
    fn particle_field_turned_lattice_has_no_holes() {
        // A lattice turned by 30° and by 45° (a mass that flowed), clipped to a disk: no
        // white pixel inside 0.8 of its radius. Squares of side dx leave holes at 45°.
        let (r, dx) = (1.0, 0.05);
        for angle in [30.0_f64, 45.0] {
            let (c, s) = (angle.to_radians().cos(), angle.to_radians().sin());
            let (mut xs, mut ys) = (vec![], vec![]);
            for j in -30..=30 {
                for i in -30..=30 {
                    let k = (2 * (j + 30) * 61 + 2 * (i + 30)) as usize;
                    let (u, v) = (i as f64 + 0.03 * jitter(k), j as f64 + 0.03 * jitter(k + 1));
                    let (x, y) = (dx * (c * u - s * v), dx * (s * u + c * v));
                    if x.hypot(y) <= r {
                        xs.push(x);
                        ys.push(y);
                    }
                }
            }
            let img = uniform_field(&xs, &ys, dx, "particle_field_turned_lattice.png");
            let (bbox, (cx, cy)) = patch(&img, viridis_rgb(1.0), WIDTH - BAR_SIDE);
            let inner = 0.8 * 0.5 * f64::from(bbox[2] - bbox[0]);
            let white = (img.enumerate_pixels())
                .filter(|&(x, y, p)| {
                    (f64::from(x) - cx).hypot(f64::from(y) - cy) < inner
                        && *p == image::Rgb([255, 255, 255])
                })
                .count();
            assert_eq!(white, 0, "{white} white pixels inside the disk at {angle}°");
        }
    }

    #[test]
    fn particle_field_all_equal_values_use_middle_colour() {
        let xs = [0.0, 1.0, 2.0];
        let ys = [0.0, 0.5, 0.0];
        let values = [3.0; 3];
        let red = (214, 39, 40);
        let line = Polyline {
            label: String::new(),
            points: vec![(0.0, 0.0), (2.0, 0.5)],
            colour: red,
            dashed: false,
        };
        let path = temp_png("particle_field_equal.png");
        let field = ParticleField {
            title: "Equal values, a line on top",
            xs: &xs,
            ys: &ys,
            values: &values,
            spacing: 0.2,
            colour_label: "v",
            range: None,
            background: &[],
            lines: std::slice::from_ref(&line),
        };
        particle_field(&path, &field).unwrap();
        let img = read_rgb(&path);
        patch(&img, viridis_rgb(0.5), WIDTH - BAR_SIDE);
        patch(&img, image::Rgb([red.0, red.1, red.2]), WIDTH - BAR_SIDE);
    }

    #[test]
    fn tiny_particles_are_at_least_one_pixel() {
        let xs = [0.0, 1000.0];
        let ys = [0.0, 1.0];
        let values = [0.0, 1.0];
        let path = temp_png("particle_field_tiny.png");
        let field = ParticleField {
            title: "Tiny",
            xs: &xs,
            ys: &ys,
            values: &values,
            spacing: 1e-6,
            colour_label: "v",
            range: Some((0.0, 1.0)),
            background: &[],
            lines: &[],
        };
        particle_field(&path, &field).unwrap();
        let img = read_rgb(&path);
        patch(&img, viridis_rgb(0.0), WIDTH - BAR_SIDE);
        patch(&img, viridis_rgb(1.0), WIDTH - BAR_SIDE);
    }

    #[test]
    fn bad_input_and_io_errors_are_reported() {
        let field = ParticleField {
            title: "",
            xs: &[0.0, 1.0],
            ys: &[0.0],
            values: &[0.0, 1.0],
            spacing: 0.1,
            colour_label: "",
            range: None,
            background: &[],
            lines: &[],
        };
        assert!(particle_field(temp_png("never.png"), &field).is_err());
        let field = ParticleField {
            ys: &[0.0, 1.0],
            ..field
        };
        let missing_dir = temp_png("no-such-dir").join("sub").join("f.png");
        assert!(particle_field(&missing_dir, &field).is_err());
        let empty = ParticleField {
            xs: &[],
            ys: &[],
            values: &[],
            ..field
        };
        assert!(particle_field(temp_png("empty.png"), &empty).is_err());
    }

    #[test]
    fn shapes_overlay_writes_layers_and_lines() {
        // A column 0.4 m x 0.8 m collapsing into a heap 1.2 m long.
        let dx = 0.02;
        let (mut x0, mut y0, mut x1, mut y1) = (vec![], vec![], vec![], vec![]);
        for j in 0..40 {
            for i in 0..20 {
                x0.push((i as f64 + 0.5) * dx);
                y0.push((j as f64 + 0.5) * dx);
            }
        }
        for i in 0..60 {
            let x = (i as f64 + 0.5) * dx;
            let h = 0.45 * (1.0 - x / 1.2).max(0.0);
            for j in 0..((h / dx) as usize) {
                x1.push(x);
                y1.push((j as f64 + 0.5) * dx);
            }
        }
        let surface: Vec<_> = (0..=12)
            .map(|i| {
                let x = 0.1 * i as f64;
                (x, 0.47 * (1.0 - x / 1.2))
            })
            .collect();
        let grey = (200, 200, 200);
        let blue = (31, 119, 180);
        let layers = [
            ShapeLayer {
                label: "initial",
                xs: &x0,
                ys: &y0,
                colour: grey,
                spacing: dx,
            },
            ShapeLayer {
                label: "final (SPH)",
                xs: &x1,
                ys: &y1,
                colour: blue,
                spacing: dx,
            },
        ];
        let lines = [Polyline {
            label: "experiment surface".into(),
            points: surface,
            colour: (214, 39, 40),
            dashed: true,
        }];
        let path = temp_png("shapes_overlay.png");
        shapes_overlay(&path, "Column collapse, a = 2", &layers, &lines).unwrap();
        let img = read_rgb(&path);
        assert_eq!(img.width(), WIDTH);
        for c in [grey, blue, (214, 39, 40)] {
            patch(&img, image::Rgb([c.0, c.1, c.2]), WIDTH);
        }
    }

    #[test]
    fn line_chart_linear_and_log() {
        let sim: Vec<_> = (0..=100)
            .map(|i| {
                let t = i as f64 * 0.01;
                (t, (1.0 - t * t).max(0.0))
            })
            .collect();
        let exp: Vec<_> = (0..=10)
            .map(|i| (i as f64 * 0.1, 1.0 - (i as f64 * 0.1).powi(2)))
            .collect();
        let series = [
            Series {
                label: "SPH".into(),
                points: sim,
                colour: (31, 119, 180),
                style: SeriesStyle::Line,
            },
            Series {
                label: "experiment".into(),
                points: exp,
                colour: (0, 0, 0),
                style: SeriesStyle::Markers,
            },
        ];
        let path = temp_png("line_chart.png");
        line_chart(
            &path,
            "Front position",
            "t (s)",
            "h (m)",
            &series,
            false,
            false,
        )
        .unwrap();
        let img = read_rgb(&path);
        assert_eq!((img.width(), img.height()), (WIDTH, CHART_HEIGHT));
        patch(&img, image::Rgb([31, 119, 180]), WIDTH);

        let err: Vec<_> = (1..=6)
            .map(|k| {
                let n = 10f64.powi(k);
                (n, 0.5 / n.sqrt())
            })
            .collect();
        let series = [Series {
            label: "L2 error, dx refinement".into(),
            points: err,
            colour: (214, 39, 40),
            style: SeriesStyle::Line,
        }];
        let path = temp_png("line_chart_log.png");
        line_chart(
            &path,
            "Convergence",
            "cost (particle steps)",
            "error (-)",
            &series,
            true,
            true,
        )
        .unwrap();
        let img = read_rgb(&path);
        assert_eq!(img.width(), WIDTH);
        patch(&img, image::Rgb([214, 39, 40]), WIDTH);
    }
}
