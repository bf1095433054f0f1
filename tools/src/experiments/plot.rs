//! SVG charts for the experiments (plotters' SVG backend: no fonts needed, text stays text).

use plotters::prelude::*;

/// One line of a chart: name, colour, points.
pub struct Line {
    /// Legend name.
    pub name: String,
    /// Colour.
    pub color: RGBColor,
    /// (x, y) points; non-finite y breaks the line.
    pub points: Vec<(f64, f64)>,
}

/// One band of a chart: name, colour, (x, low, high).
pub struct Band {
    /// Legend name.
    pub name: String,
    /// Colour.
    pub color: RGBColor,
    /// (x, low, high).
    pub points: Vec<(f64, f64, f64)>,
}

/// The colours the quantities keep in every chart.
pub fn color_of(name: &str) -> RGBColor {
    match name {
        "AC" | "AC_discrete" => RGBColor(120, 120, 120),
        "BC" | "BS" => RGBColor(31, 119, 180),
        "CC" | "CS" => RGBColor(44, 160, 44),
        "DC" | "DS" => RGBColor(214, 39, 40),
        _ => RGBColor(0, 0, 0),
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-6);
    (lo - pad, hi + pad)
}

fn segments(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for p in points {
        if p.1.is_finite() {
            out.last_mut().unwrap_or_else(|| unreachable!()).push(*p);
        } else if out.last().is_some_and(|l| !l.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

/// A chart of `lines` (left axis) and optionally `right` lines on a second axis, with `bands`
/// shaded, written to `path`.
pub fn chart(
    path: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
    bands: &[Band],
    right: Option<(&str, &[Line])>,
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| format!("{path}: {e}");
    let root = SVGBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let xs = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.0))
        .chain(bands.iter().flat_map(|b| b.points.iter().map(|p| p.0)));
    let (x0, x1) = range(xs);
    let ys = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .chain(
            bands
                .iter()
                .flat_map(|b| b.points.iter().flat_map(|p| [p.1, p.2])),
        );
    let (y0, y1) = range(ys);
    let (r0, r1) = right.map_or((0.0, 1.0), |(_, ls)| {
        range(ls.iter().flat_map(|l| l.points.iter().map(|p| p.1)))
    });
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .right_y_label_area_size(if right.is_some() { 56 } else { 0 })
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?
        .set_secondary_coord(x0..x1, r0..r1);
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|x| e(&x))?;
    for b in bands {
        let mut poly: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.1)).collect();
        poly.extend(b.points.iter().rev().map(|p| (p.0, p.2)));
        let c = b.color;
        chart
            .draw_series(std::iter::once(Polygon::new(poly, c.mix(0.25).filled())))
            .map_err(|x| e(&x))?
            .label(b.name.clone())
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 18, y + 5)], c.mix(0.4).filled())
            });
    }
    for l in lines {
        let c = l.color;
        let mut first = true;
        for seg in segments(&l.points) {
            let s = chart
                .draw_series(LineSeries::new(seg, c.stroke_width(2)))
                .map_err(|x| e(&x))?;
            if first {
                s.label(l.name.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
                first = false;
            }
        }
    }
    if let Some((label, ls)) = right {
        chart
            .configure_secondary_axes()
            .y_desc(label)
            .draw()
            .map_err(|x| e(&x))?;
        for l in ls {
            let c = l.color;
            let mut first = true;
            for seg in segments(&l.points) {
                let s = chart
                    .draw_secondary_series(LineSeries::new(
                        seg,
                        ShapeStyle::from(c).stroke_width(1),
                    ))
                    .map_err(|x| e(&x))?;
                if first {
                    s.label(format!("{} (right)", l.name))
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
                    first = false;
                }
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
