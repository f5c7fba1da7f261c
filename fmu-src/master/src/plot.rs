//! PNG plots of results, like the thesis's figures: traces over time (Figs 3.4–3.23) and engine
//! operating points over the efficiency map (Figs 3.3, 3.11).
//!
//! Text is drawn with the DejaVu Sans font of the system (Debian package fonts-dejavu-core,
//! installed by `.ci/run`); without it plotting fails with a message saying so, and the CSV
//! results are unaffected.

use plotters::prelude::*;
use std::path::Path;

const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers the font once per call site; cheap enough to repeat.
pub(crate) fn ensure_font() -> Result<(), String> {
    for p in FONT_PATHS {
        if let Ok(bytes) = std::fs::read(p) {
            // plotters keeps a reference for the process's lifetime.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                .map_err(|_| format!("{p} is not a usable font"));
        }
    }
    Err(format!("no font for the plots: install fonts-dejavu-core (looked for {})", FONT_PATHS.join(", ")))
}

fn err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws a `size` picture in memory and writes it to `path` as a PNG through a fresh file
/// renamed over it ([`crate::outdir::write_atomic_bytes`]): never through a link planted at
/// `path`, and `path` is either as before or the complete picture.
pub(crate) fn render(path: &Path, size: (u32, u32), draw: impl FnOnce(&Area) -> Result<(), String>) -> Result<(), String> {
    use image::ImageEncoder as _;
    ensure_font()?;
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(|e| err(path, e))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png).write_image(&rgb, size.0, size.1, image::ColorType::Rgb8).map_err(|e| err(path, e))?;
    crate::outdir::write_atomic_bytes(path, &png).map_err(String::from)
}

/// A named series of (x, y) points.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64)>,
}

fn range(series: &[Series]) -> (f64, f64, f64, f64) {
    let mut r = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                r = (r.0.min(x), r.1.max(x), r.2.min(y), r.3.max(y));
            }
        }
    }
    if !r.0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let pad = ((r.3 - r.2) * 0.05).max(1e-9);
    (r.0, r.1.max(r.0 + 1e-9), r.2 - pad, r.3 + pad)
}

/// Stacked panels sharing the x axis (time), one per `(y label, series)`.
pub fn panels(path: &Path, title: &str, x_label: &str, panels: &[(&str, Vec<Series>)]) -> Result<(), String> {
    let height = 260 * panels.len() as u32 + 40;
    render(path, (1100, height), |root| draw_panels(path, root, title, x_label, panels))
}

fn draw_panels(path: &Path, root: &Area, title: &str, x_label: &str, panels: &[(&str, Vec<Series>)]) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|e| err(path, e))?;
    let areas = root.split_evenly((panels.len(), 1));
    let colors = [BLUE, RED, RGBColor(0, 140, 0), MAGENTA, BLACK, CYAN];
    for (area, (y_label, series)) in areas.iter().zip(panels) {
        let (x0, x1, y0, y1) = range(series);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(*y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(path, e))?;
        for (i, s) in series.iter().enumerate() {
            let color = colors[i % colors.len()];
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
                .map_err(|e| err(path, e))?
                .label(s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        }
        if series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| err(path, e))?;
        }
    }
    Ok(())
}

/// Engine operating points (speed \[rpm\], torque [N.m]) over a map of brake efficiency, with the
/// full-load curve. `map`: (rpm, N.m, efficiency) on a grid.
pub fn operating_points(
    path: &Path,
    title: &str,
    map: &[(f64, f64, f64)],
    full_load: &[(f64, f64)],
    points: &[(f64, f64)],
) -> Result<(), String> {
    render(path, (1000, 700), |root| draw_operating_points(path, root, title, map, full_load, points))
}

fn draw_operating_points(path: &Path, root: &Area, title: &str, map: &[(f64, f64, f64)], full_load: &[(f64, f64)], points: &[(f64, f64)]) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let x1 = map.iter().map(|p| p.0).fold(1000.0, f64::max);
    let y1 = full_load.iter().map(|p| p.1).fold(10.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x1, 0.0..y1)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("engine speed [rpm]")
        .y_desc("engine torque [N.m]")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(path, e))?;
    let eta_max = map.iter().map(|p| p.2).fold(0.0, f64::max).max(1e-9);
    // Efficiency as coloured cells of the grid (light blue: low, dark red: high).
    let spacing = |vals: Vec<f64>| {
        let mut v = vals;
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min)
    };
    let dx = spacing(map.iter().map(|p| p.0).collect()).min(x1) / 2.0;
    let dy = spacing(map.iter().map(|p| p.1).collect()).min(y1) / 2.0;
    chart
        .draw_series(map.iter().filter(|p| p.2 > 0.0).map(|&(x, y, e)| {
            let shade = (e / eta_max).clamp(0.0, 1.0);
            let c = HSLColor(0.6 - 0.6 * shade, 0.8, 0.85 - 0.45 * shade);
            Rectangle::new([(x - dx, y - dy), (x + dx, y + dy)], c.filled())
        }))
        .map_err(|e| err(path, e))?
        .label(format!("brake efficiency, darker = higher (max {:.3})", eta_max))
        .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 10, y + 4)], HSLColor(0.0, 0.8, 0.4).filled()));
    chart
        .draw_series(LineSeries::new(full_load.iter().copied(), BLACK.stroke_width(2)))
        .map_err(|e| err(path, e))?
        .label("full load")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(points.iter().map(|&(x, y)| Cross::new((x, y), 3, RED.stroke_width(1))))
        .map_err(|e| err(path, e))?
        .label("operating points")
        .legend(|(x, y)| Cross::new((x, y), 4, RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| err(path, e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The axes span the finite points (x exactly; y padded by 5 % of its span), a single
    /// point a 1e-9 wide box, and no finite point the unit square.
    #[test]
    fn the_axes_span_the_finite_points() {
        let a = Series { name: "a", points: vec![(0.0, 0.0), (10.0, 2.0)] };
        let b = Series { name: "b", points: vec![(5.0, -1.0), (f64::NAN, 100.0), (20.0, f64::INFINITY)] };
        let (x0, x1, y0, y1) = range(&[a, b]);
        // y from -1 to 2: 3 wide, padded by 0.15 on each side
        assert_eq!((x0, x1), (0.0, 10.0));
        assert!((y0 + 1.15).abs() < 1e-12 && (y1 - 2.15).abs() < 1e-12, "{y0} {y1}");
        let (x0, x1, y0, y1) = range(&[Series { name: "p", points: vec![(3.0, 5.0)] }]);
        assert!(x0 == 3.0 && x1 > 3.0 && x1 - 3.0 < 2e-9 && y0 < 5.0 && y1 > 5.0 && y1 - y0 < 3e-9, "{x0} {x1} {y0} {y1}");
        assert_eq!(range(&[Series { name: "nan", points: vec![(f64::NAN, 1.0)] }]), (0.0, 1.0, 0.0, 1.0));
        assert_eq!(range(&[]), (0.0, 1.0, 0.0, 1.0));
    }

    #[test]
    fn panels_and_operating_points_render_pngs() {
        let dir = tempfile::tempdir().unwrap();
        let sine: Vec<(f64, f64)> = (0..200).map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin())).collect();
        let p = dir.path().join("p.png");
        panels(&p, "test", "time [s]", &[("y", vec![Series { name: "sin", points: sine.clone() }, Series { name: "shifted", points: sine.iter().map(|(x, y)| (*x, y + 0.5)).collect() }])]).unwrap();
        let q = dir.path().join("q.png");
        let map: Vec<(f64, f64, f64)> = (1..10).flat_map(|i| (1..10).map(move |j| (i as f64 * 600.0, j as f64 * 10.0, 0.03 * j as f64))).collect();
        operating_points(&q, "map", &map, &[(600.0, 90.0), (6000.0, 85.0)], &[(2000.0, 50.0)]).unwrap();
        for f in [p, q] {
            let bytes = std::fs::read(&f).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", f.display());
            assert!(bytes.len() > 5000);
        }
    }
}
