//! Charts drawn into one PNG file as a grid of panels: learning curves (each panel a line chart
//! of named series) and grouped bar charts (each panel a value per group for every series).
//!
//! Text is rendered with DejaVu Sans compiled into the binary (`engine/assets/DejaVuSans.ttf`,
//! licence in `engine/assets/DejaVuSans-LICENSE.txt`), so drawing needs neither system fonts nor
//! fontconfig. The image is rendered in memory, encoded and then written atomically, so a reader
//! sees either the previous file or the complete new one.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::RgbImage;
use plotters::backend::RGBPixel;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::data::float::FloatPrettyPrinter;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::maps::{MapError, save_png_atomically};

/// The width in pixels of one panel; the image is this times the number of columns wide.
pub const PANEL_WIDTH: u32 = 640;
/// The height in pixels of one panel; the image is this times the number of rows high.
pub const PANEL_HEIGHT: u32 = 420;
/// The largest width or height, in pixels, that [`draw_panels`] draws (about 400 panels in one
/// row or column), so that an unreasonable layout is an error rather than a huge allocation.
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// One named curve: its points as (x, y), for example (training step, loss).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The name shown in the panel's legend.
    pub name: String,
    /// The points in drawing order. Points with a non-finite coordinate, or one beyond ±1e300,
    /// are skipped.
    pub points: Vec<(f64, f64)>,
}

/// One chart of the grid: a title, axis labels and the series drawn on shared axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// The caption above the chart.
    pub title: String,
    /// The description of the horizontal axis.
    pub x_label: String,
    /// The description of the vertical axis.
    pub y_label: String,
    /// The curves; the series at index `i` has the same colour in every panel.
    pub series: Vec<Series>,
}

/// Why learning curves could not be drawn or saved. Every error names the file.
#[derive(Debug, thiserror::Error)]
pub enum CurvesError {
    /// There was nothing to draw.
    #[error("{}: no panels to draw", path.display())]
    NoPanels { path: PathBuf },
    /// The grid would make an image wider or higher than [`MAX_IMAGE_SIDE`].
    #[error(
        "{}: {panels} panels in {columns} columns would need an image of {width}x{height} \
         pixels, more than {MAX_IMAGE_SIDE} on a side",
        path.display()
    )]
    TooLarge {
        path: PathBuf,
        panels: usize,
        columns: usize,
        width: u64,
        height: u64,
    },
    /// The font compiled into the binary could not be loaded.
    #[error("{}: the built-in font DejaVu Sans cannot be loaded", path.display())]
    Font { path: PathBuf },
    /// The plotting library failed while drawing.
    #[error("{}: cannot draw the learning curves: {source}", path.display())]
    Draw {
        path: PathBuf,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The drawn image could not be encoded or written.
    #[error(transparent)]
    Save(#[from] MapError),
}

/// The font family name that plotters asks for by default and that the built-in font answers.
const FONT_FAMILY: &str = "sans-serif";

/// DejaVu Sans 2.37, unmodified; see `engine/assets/DejaVuSans-LICENSE.txt`.
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The colours of the series by index, repeating after the last: the Tableau 10 palette, whose
/// neighbours stay distinguishable on white.
const SERIES_COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of the series at `index` in every panel.
fn series_colour(index: usize) -> RGBColor {
    SERIES_COLOURS[index % SERIES_COLOURS.len()]
}

/// Draws `panels` in a grid of `columns` columns (filled row by row) and writes the PNG to
/// `path` atomically, creating missing directories.
///
/// Each panel is [`PANEL_WIDTH`] by [`PANEL_HEIGHT`] pixels. A `columns` of zero is taken as
/// one, and more columns than panels as one row. Points with a non-finite coordinate are skipped
/// (see [`Series::points`]); a series left with a single point, or only coinciding ones, is
/// drawn as a dot, an empty series only in the legend, and a panel whose values all coincide
/// (or that has none) gets padded axes.
pub fn draw_panels(panels: &[Panel], columns: usize, path: &Path) -> Result<(), CurvesError> {
    draw_grid(panels, columns, path, draw_panel)
}

/// One chart of grouped bars: for each group (a task, say) one bar per series (an agent), side
/// by side in the series' colours.
#[derive(Debug, Clone, PartialEq)]
pub struct BarPanel {
    /// The caption above the chart.
    pub title: String,
    /// The description of the vertical axis.
    pub y_label: String,
    /// The groups' names along the horizontal axis.
    pub groups: Vec<String>,
    /// The bars; the series at index `i` has the same colour in every panel.
    pub series: Vec<BarSeries>,
}

/// One named set of bars: a value per group of its panel.
#[derive(Debug, Clone, PartialEq)]
pub struct BarSeries {
    /// The name shown in the panel's legend.
    pub name: String,
    /// One value per group; a group without a value (missing, or not drawable) has no bar.
    pub values: Vec<f64>,
}

/// Draws bar `panels` in a grid of `columns` columns and writes the PNG to `path` atomically,
/// as [`draw_panels`] draws line panels. The vertical axis starts at zero.
pub fn draw_bar_panels(
    panels: &[BarPanel],
    columns: usize,
    path: &Path,
) -> Result<(), CurvesError> {
    draw_grid(panels, columns, path, draw_bar_panel)
}

/// Draws `panels` with `draw`, each [`PANEL_WIDTH`] by [`PANEL_HEIGHT`] pixels in a grid of
/// `columns` columns, and writes the PNG to `path`.
fn draw_grid<P>(
    panels: &[P],
    columns: usize,
    path: &Path,
    draw: fn(&P, &DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult,
) -> Result<(), CurvesError> {
    if panels.is_empty() {
        return Err(CurvesError::NoPanels {
            path: path.to_path_buf(),
        });
    }
    let columns = columns.clamp(1, panels.len());
    let rows = panels.len().div_ceil(columns);
    let (width, height) = image_size(columns, rows).ok_or_else(|| CurvesError::TooLarge {
        path: path.to_path_buf(),
        panels: panels.len(),
        columns,
        width: u64::from(PANEL_WIDTH) * columns as u64,
        height: u64::from(PANEL_HEIGHT) * rows as u64,
    })?;
    if !register_built_in_font() {
        return Err(CurvesError::Font {
            path: path.to_path_buf(),
        });
    }
    let mut image = RgbImage::new(width, height);
    render(panels, draw, rows, columns, (width, height), &mut image).map_err(|source| {
        CurvesError::Draw {
            path: path.to_path_buf(),
            source,
        }
    })?;
    save_png_atomically(&image, path)?;
    Ok(())
}

/// The image size in pixels for a grid of `columns` by `rows` panels, or `None` when a side
/// would exceed [`MAX_IMAGE_SIDE`].
fn image_size(columns: usize, rows: usize) -> Option<(u32, u32)> {
    let width = u32::try_from(columns).ok()?.checked_mul(PANEL_WIDTH)?;
    let height = u32::try_from(rows).ok()?.checked_mul(PANEL_HEIGHT)?;
    (width <= MAX_IMAGE_SIDE && height <= MAX_IMAGE_SIDE).then_some((width, height))
}

/// Registers the built-in font with plotters once per process; true when it is available.
fn register_built_in_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok())
}

/// Any error of the plotting library, boxed so that its generic types stay out of the API.
type DrawResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// A panel's chart: floating-point axes on the image buffer.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Renders the grid into `pixels`, an RGB buffer of `size`, each panel with `draw`.
fn render<P>(
    panels: &[P],
    draw: fn(&P, &DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult,
    rows: usize,
    columns: usize,
    size: (u32, u32),
    pixels: &mut [u8],
) -> DrawResult {
    let backend = BitMapBackend::<RGBPixel>::with_buffer_and_format(pixels, size)?;
    let root = backend.into_drawing_area();
    root.fill(&WHITE)?;
    for (panel, area) in panels.iter().zip(root.split_evenly((rows, columns))) {
        draw(panel, &area)?;
    }
    root.present()?;
    Ok(())
}

/// Draws one panel, with its axes, tick labels, title, series and legend, into `area`.
fn draw_panel(panel: &Panel, area: &DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult {
    let drawable_series: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|series| series.points.iter().copied().filter(is_drawable).collect())
        .collect();
    let all_points = drawable_series.iter().flatten();
    let x_range = axis_range(all_points.clone().map(|(x, _)| *x));
    let y_range = axis_range(all_points.clone().map(|(_, y)| *y));
    let legend_corner = legend_corner(all_points, panel.series.len(), &x_range, &y_range);

    let mut chart = titled_chart(area, &panel.title, x_range, y_range)?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .label_style((FONT_FAMILY, 13))
        .axis_desc_style((FONT_FAMILY, 15))
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .draw()?;

    for (index, (series, points)) in panel.series.iter().zip(&drawable_series).enumerate() {
        let colour = series_colour(index);
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(&series.name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 2), (x + 20, y + 2)], colour.filled()));
        // A line whose points all coincide has no length, so that point is marked instead.
        if let Some(&first) = points.first()
            && points.iter().all(|&point| point == first)
        {
            chart.draw_series(std::iter::once(Circle::new(first, 4, colour.filled())))?;
        }
    }
    if !panel.series.is_empty() {
        draw_legend(&mut chart, legend_corner)?;
    }
    Ok(())
}

/// A chart of the panels' layout in `area`: `title` above, room for tick labels, and
/// `x_range` × `y_range` as its axes.
fn titled_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    title: &str,
    x_range: Range<f64>,
    y_range: Range<f64>,
) -> Result<Chart<'a, 'b>, Box<dyn std::error::Error + Send + Sync>> {
    Ok(ChartBuilder::on(area)
        .caption(title, (FONT_FAMILY, 20))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(68)
        .build_cartesian_2d(x_range, y_range)?)
}

/// Draws the legend of the chart's labelled series at `position`.
fn draw_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, position: SeriesLabelPosition) -> DrawResult {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 13))
        .draw()?;
    Ok(())
}

/// Draws one bar panel into `area`: group `i` is centred at `i` on the horizontal axis, where
/// its name is the tick label, and its bars share 80 % of the unit width.
fn draw_bar_panel(panel: &BarPanel, area: &DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult {
    let groups = panel.groups.len().max(1);
    let values = panel.series.iter().flat_map(|series| series.values.iter());
    let highest = values
        .copied()
        .filter(|value| is_drawable_value(*value))
        .fold(0.0, f64::max);
    // Room above the highest bar for the legend.
    let y_range = 0.0..if highest > 0.0 { 1.3 * highest } else { 1.0 };
    let x_range = -0.5..groups as f64 - 0.5;
    let mut chart = titled_chart(area, &panel.title, x_range, y_range)?;
    let group_name = |x: &f64| {
        let index = x.round();
        let at_centre = (x - index).abs() < 1e-6 && index >= 0.0;
        at_centre
            .then(|| panel.groups.get(index as usize).cloned())
            .flatten()
            .unwrap_or_default()
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups)
        .y_desc(&panel.y_label)
        .label_style((FONT_FAMILY, 13))
        .axis_desc_style((FONT_FAMILY, 15))
        .x_label_formatter(&group_name)
        .y_label_formatter(&tick_label)
        .draw()?;
    let width = 0.8 / panel.series.len().max(1) as f64;
    for (index, series) in panel.series.iter().enumerate() {
        let colour = series_colour(index);
        let left_of = |group: usize| group as f64 - 0.4 + index as f64 * width;
        let bars = series
            .values
            .iter()
            .enumerate()
            .filter(|(_, value)| is_drawable_value(**value))
            .map(|(group, &value)| {
                Rectangle::new(
                    [(left_of(group), 0.0), (left_of(group) + width, value)],
                    colour.filled(),
                )
            });
        chart
            .draw_series(bars)?
            .label(&series.name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled()));
    }
    if !panel.series.is_empty() {
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}

/// A tick label as plotters prints floating-point ticks by default, but with scientific notation
/// for very large and small magnitudes and without a decimal point on integers.
fn tick_label(value: &f64) -> String {
    FloatPrettyPrinter {
        allow_scientific: true,
        min_decimal: 0,
        max_decimal: 5,
    }
    .print(*value)
}

/// The corner of the plot for the legend of `series_count` series: the first of upper right,
/// upper left, lower right and lower left whose legend-sized region holds the fewest `points`,
/// so that the legend hides as little of the curves as it can.
fn legend_corner<'a>(
    points: impl Iterator<Item = &'a (f64, f64)>,
    series_count: usize,
    x_range: &Range<f64>,
    y_range: &Range<f64>,
) -> SeriesLabelPosition {
    // The legend's extent as fractions of the plot: a fixed width that fits short names, and a
    // margin plus one line per series, each about 16 of the plot's 330 pixels high.
    let width = 0.3;
    let height = (0.05 + 0.05 * series_count as f64).min(0.5);
    let mut counts = [0_usize; 4];
    for (x, y) in points {
        let across = (x - x_range.start) / (x_range.end - x_range.start);
        let up = (y - y_range.start) / (y_range.end - y_range.start);
        let (right, left) = (across >= 1.0 - width, across <= width);
        let (top, bottom) = (up >= 1.0 - height, up <= height);
        for (count, inside) in
            counts
                .iter_mut()
                .zip([right && top, left && top, right && bottom, left && bottom])
        {
            *count += usize::from(inside);
        }
    }
    let corners = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    // `min_by_key` keeps the first of equal counts, so upper right wins ties.
    corners
        .into_iter()
        .zip(counts)
        .min_by_key(|(_, count)| *count)
        .map_or(SeriesLabelPosition::UpperRight, |(corner, _)| corner)
}

/// Whether a point can be placed on the axes: both coordinates finite and no larger in
/// magnitude than [`LARGEST_MAGNITUDE`].
fn is_drawable(&(x, y): &(f64, f64)) -> bool {
    is_drawable_value(x) && is_drawable_value(y)
}

/// Whether a coordinate can be placed on an axis: finite and no larger in magnitude than
/// [`LARGEST_MAGNITUDE`].
fn is_drawable_value(value: f64) -> bool {
    value.is_finite() && value.abs() <= LARGEST_MAGNITUDE
}

/// The largest coordinate magnitude drawn, far beyond any learning curve. It keeps the axis
/// arithmetic finite: plotters' search for tick marks does not end on an axis whose span
/// overflows to infinity.
const LARGEST_MAGNITUDE: f64 = 1e300;

/// The axis range covering `values` with a margin of 5% of their span on each side. Without
/// values it is 0..1; when all values are equal it is padded around them by 10% of their
/// magnitude, or by 1 where that is zero or too small to represent, so that the axis never has
/// zero length.
fn axis_range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (minimum, maximum) = values
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), value| {
            (low.min(value), high.max(value))
        });
    if minimum > maximum {
        return 0.0..1.0;
    }
    let span = maximum - minimum;
    let padding = if span > 0.0 {
        span * 0.05
    } else {
        let relative = minimum.abs() * 0.1;
        if relative.is_normal() { relative } else { 1.0 }
    };
    (minimum - padding)..(maximum + padding)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;
    use std::fs;

    const BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);

    fn series(name: &str, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.to_string(),
            points,
        }
    }

    fn panel(title: &str, series: Vec<Series>) -> Panel {
        Panel {
            title: title.to_string(),
            x_label: "step".to_string(),
            y_label: "value".to_string(),
            series,
        }
    }

    /// A curve of `count` points rising like a square root, scaled by `scale`.
    fn rising(count: usize, scale: f64) -> Vec<(f64, f64)> {
        (0..count)
            .map(|step| (step as f64 * 100.0, scale * (step as f64).sqrt()))
            .collect()
    }

    /// The same panels with every series emptied, so that only the legend shows its colour.
    fn legend_only(panels: &[Panel]) -> Vec<Panel> {
        panels
            .iter()
            .map(|panel| Panel {
                series: panel
                    .series
                    .iter()
                    .map(|series| self::series(&series.name, Vec::new()))
                    .collect(),
                ..panel.clone()
            })
            .collect()
    }

    /// Draws `panels` into a temporary file and decodes it, checking that it is a PNG.
    fn draw_and_decode(panels: &[Panel], columns: usize) -> RgbImage {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path().join("curves.png");
        draw_panels(panels, columns, &path).unwrap();
        let reader = image::ImageReader::open(&path)
            .unwrap()
            .with_guessed_format()
            .unwrap();
        assert_eq!(reader.format(), Some(image::ImageFormat::Png));
        reader.decode().unwrap().to_rgb8()
    }

    /// How many pixels of the panel at `index`, in a grid of `columns`, satisfy `predicate`.
    fn count_in_panel(
        image: &RgbImage,
        columns: usize,
        index: usize,
        predicate: impl Fn(Rgb<u8>) -> bool,
    ) -> usize {
        let left = (index % columns) as u32 * PANEL_WIDTH;
        let top = (index / columns) as u32 * PANEL_HEIGHT;
        (top..top + PANEL_HEIGHT)
            .flat_map(|y| (left..left + PANEL_WIDTH).map(move |x| (x, y)))
            .filter(|&(x, y)| predicate(*image.get_pixel(x, y)))
            .count()
    }

    fn colour_count(image: &RgbImage, columns: usize, index: usize, series_index: usize) -> usize {
        let RGBColor(red, green, blue) = series_colour(series_index);
        count_in_panel(image, columns, index, |pixel| {
            pixel == Rgb([red, green, blue])
        })
    }

    fn directory_entries(directory: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(directory)
            .unwrap()
            .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// Asserts that every series of every panel shows more of its colour than its legend entry
    /// alone, that is, that its curve was drawn.
    fn assert_curves_drawn(panels: &[Panel], columns: usize) {
        let drawn = draw_and_decode(panels, columns);
        let legends = draw_and_decode(&legend_only(panels), columns);
        for (index, panel) in panels.iter().enumerate() {
            for series_index in 0..panel.series.len() {
                let with_curve = colour_count(&drawn, columns, index, series_index);
                let legend = colour_count(&legends, columns, index, series_index);
                assert!(
                    legend > 0 && with_curve > legend,
                    "panel {index}, series {series_index}: {with_curve} pixels with the curve, \
                     {legend} with the legend only"
                );
            }
        }
    }

    #[test]
    fn the_file_is_a_png_with_one_panel_size_per_grid_cell() {
        let panels: Vec<Panel> = ["loss", "reward", "success"]
            .iter()
            .map(|title| panel(title, vec![series("train", rising(20, 1.0))]))
            .collect();
        let two_columns = draw_and_decode(&panels, 2);
        assert_eq!(
            two_columns.dimensions(),
            (2 * PANEL_WIDTH, 2 * PANEL_HEIGHT)
        );
        // The fourth cell has no panel and stays background.
        assert_eq!(
            count_in_panel(&two_columns, 2, 3, |pixel| pixel != BACKGROUND),
            0
        );
        let zero_columns = draw_and_decode(&panels, 0);
        assert_eq!(zero_columns.dimensions(), (PANEL_WIDTH, 3 * PANEL_HEIGHT));
        let many_columns = draw_and_decode(&panels, 5);
        assert_eq!(many_columns.dimensions(), (3 * PANEL_WIDTH, PANEL_HEIGHT));
    }

    #[test]
    fn every_panel_shows_each_series_in_its_colour() {
        let panels = vec![
            panel(
                "loss",
                vec![
                    series("train", rising(50, -1.0)),
                    series("evaluation", rising(10, -0.5)),
                ],
            ),
            panel(
                "reward",
                vec![
                    series("train", rising(50, 3.0)),
                    series("evaluation", rising(10, 2.0)),
                ],
            ),
        ];
        let image = draw_and_decode(&panels, 2);
        for index in 0..panels.len() {
            assert!(count_in_panel(&image, 2, index, |pixel| pixel != BACKGROUND) > 0);
        }
        assert_ne!(series_colour(0), series_colour(1));
        assert_curves_drawn(&panels, 2);
    }

    #[test]
    fn a_single_point_and_non_finite_points_still_draw() {
        let panels = vec![
            panel("one point", vec![series("train", vec![(3.0, 0.5)])]),
            panel(
                "gaps",
                vec![series(
                    "train",
                    vec![
                        (0.0, 1.0),
                        (1.0, f64::NAN),
                        (2.0, f64::INFINITY),
                        (f64::NAN, 3.0),
                        (3.0, 2.0),
                        (4.0, f64::NEG_INFINITY),
                        (5.0, 1e301),
                        (6.0, 1.5),
                    ],
                )],
            ),
        ];
        assert_curves_drawn(&panels, 2);
        let only_non_finite = [panel(
            "diverged",
            vec![series(
                "train",
                vec![(f64::NAN, f64::NAN), (1.0, f64::INFINITY)],
            )],
        )];
        let image = draw_and_decode(&only_non_finite, 1);
        assert!(
            colour_count(&image, 1, 0, 0) > 0,
            "the legend names the series"
        );
    }

    #[test]
    fn empty_series_panels_without_series_and_constant_values_draw() {
        let constant = vec![
            panel(
                "flat",
                vec![series("train", vec![(1.0, 0.25), (2.0, 0.25), (3.0, 0.25)])],
            ),
            panel(
                "vertical",
                vec![series("train", vec![(5.0, 0.0), (5.0, 1.0)])],
            ),
            panel("zero", vec![series("train", vec![(0.0, 0.0), (0.0, 0.0)])]),
        ];
        assert_curves_drawn(&constant, 3);
        let empty = [
            panel("no series", Vec::new()),
            panel("empty series", vec![series("train", Vec::new())]),
        ];
        let image = draw_and_decode(&empty, 2);
        for index in 0..empty.len() {
            assert!(count_in_panel(&image, 2, index, |pixel| pixel != BACKGROUND) > 0);
        }
        assert!(
            colour_count(&image, 2, 1, 0) > 0,
            "the legend names the series"
        );
    }

    #[test]
    fn axis_ranges_never_have_zero_length() {
        assert_eq!(axis_range(std::iter::empty()), 0.0..1.0);
        assert_eq!(axis_range([0.0, 0.0].into_iter()), -1.0..1.0);
        let around_two = axis_range([2.0].into_iter());
        assert!((around_two.start - 1.8).abs() < 1e-12 && (around_two.end - 2.2).abs() < 1e-12);
        let tiny = axis_range([f64::MIN_POSITIVE / 4.0].into_iter());
        assert!(tiny.start < tiny.end);
        let spread = axis_range([1.0, 3.0, 2.0].into_iter());
        assert!((spread.start - 0.9).abs() < 1e-12 && (spread.end - 3.1).abs() < 1e-12);
        let extreme = axis_range([-LARGEST_MAGNITUDE, LARGEST_MAGNITUDE].into_iter());
        assert!((extreme.end - extreme.start).is_finite());
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(&0.0), "0");
        assert_eq!(tick_label(&200.0), "200");
        assert_eq!(tick_label(&-0.25), "-0.25");
        assert_eq!(tick_label(&2e6), "2e6");
        assert_eq!(tick_label(&0.000_15), "0.00015");
        assert_eq!(tick_label(&2.5e-7), "2.5e-7");
        assert_eq!(tick_label(&(0.1 + 0.2)), "0.3");
    }

    #[test]
    fn the_legend_goes_to_the_corner_the_curves_leave_free() {
        let corner = |points: &[(f64, f64)]| {
            let x_range = axis_range(points.iter().map(|(x, _)| *x));
            let y_range = axis_range(points.iter().map(|(_, y)| *y));
            legend_corner(points.iter(), 1, &x_range, &y_range)
        };
        let falling: Vec<(f64, f64)> = rising(50, -1.0);
        assert_eq!(corner(&falling), SeriesLabelPosition::UpperRight);
        assert_eq!(corner(&rising(50, 1.0)), SeriesLabelPosition::UpperLeft);
        // High at both ends, so both upper corners are taken.
        let valley: Vec<(f64, f64)> = (0..=40)
            .map(|step| (step as f64, (step as f64 - 20.0).abs()))
            .collect();
        assert_eq!(corner(&valley), SeriesLabelPosition::LowerRight);
        assert_eq!(corner(&[]), SeriesLabelPosition::UpperRight);
    }

    #[test]
    fn an_existing_file_is_replaced_whole() {
        let panels = [panel("loss", vec![series("train", rising(30, 1.0))])];
        let directory = tempfile::tempdir().unwrap();
        let fresh = directory.path().join("fresh.png");
        draw_panels(&panels, 1, &fresh).unwrap();
        let expected = fs::read(&fresh).unwrap();
        fs::remove_file(&fresh).unwrap();

        let path = directory.path().join("curves.png");
        // Longer than the image, so that a write in place would leave a tail behind.
        fs::write(&path, vec![0xAB; expected.len() * 2]).unwrap();
        draw_panels(&panels, 1, &path).unwrap();
        assert_eq!(fs::read(&path).unwrap(), expected);
        assert_eq!(directory_entries(directory.path()), ["curves.png"]);
    }

    #[test]
    fn a_failed_write_names_the_path_and_leaves_nothing_behind() {
        let panels = [panel("loss", vec![series("train", rising(5, 1.0))])];
        let directory = tempfile::tempdir().unwrap();
        // A regular file where the output directory should be: that directory cannot exist.
        let blocker = directory.path().join("run");
        fs::write(&blocker, b"not a directory").unwrap();
        let path = blocker.join("curves.png");
        let error = draw_panels(&panels, 1, &path).unwrap_err();
        assert!(
            matches!(error, CurvesError::Save(MapError::Io { .. })),
            "{error:?}"
        );
        assert!(
            error.to_string().contains(&path.display().to_string()),
            "{error}"
        );
        assert_eq!(directory_entries(directory.path()), ["run"]);
        assert_eq!(fs::read(&blocker).unwrap(), b"not a directory");
    }

    #[test]
    fn missing_directories_are_created() {
        let panels = [panel("loss", vec![series("train", rising(5, 1.0))])];
        let directory = tempfile::tempdir().unwrap();
        let path = directory
            .path()
            .join("runs")
            .join("first")
            .join("curves.png");
        draw_panels(&panels, 1, &path).unwrap();
        assert_eq!(
            image::image_dimensions(&path).unwrap(),
            (PANEL_WIDTH, PANEL_HEIGHT)
        );
    }

    #[test]
    fn no_panels_and_oversized_grids_are_errors_naming_the_path() {
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path().join("curves.png");
        let error = draw_panels(&[], 2, &path).unwrap_err();
        assert!(matches!(error, CurvesError::NoPanels { .. }), "{error:?}");
        assert!(error.to_string().contains(&path.display().to_string()));

        let panels = vec![panel("loss", Vec::new()); 1000];
        let error = draw_panels(&panels, 1, &path).unwrap_err();
        assert!(matches!(error, CurvesError::TooLarge { .. }), "{error:?}");
        assert!(error.to_string().contains(&path.display().to_string()));
        assert!(directory_entries(directory.path()).is_empty());
    }
}
