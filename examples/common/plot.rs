//! The examples' plots, as SVG with text (plotters' SVG backend: text stays text, no
//! font is needed, and repository pages render it), each written atomically.

// Each example uses some of these.
#![allow(dead_code)]

use plotters::prelude::*;
use std::path::Path;

/// One measured point of the speed-against-error plot.
pub struct Point {
    /// The legend group (one colour each): `multipass cpu`, `fused8 gpu`, ...
    pub group: String,
    /// M samples/s.
    pub msamples: f64,
    /// RMS error in LSB against the model.
    pub rms: f64,
}

fn write(path: &Path, svg: String) -> Result<(), String> {
    mpnoise::io::write_atomic(path, |w| w.write_all(svg.as_bytes())).map_err(|e| e.to_string())
}

const PALETTE: [RGBColor; 10] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(60, 60, 60),
];

/// M samples/s against RMS error, both log scales: the points coloured by group with
/// a legend, the Pareto front (no other point both faster and at most as far off)
/// joined and labelled, each peer a labelled grey line at its speed.
pub fn speed_vs_error(
    path: &Path,
    title: &str,
    points: &[Point],
    peers: &[(String, f64)],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let speeds = points
        .iter()
        .map(|p| p.msamples)
        .chain(peers.iter().map(|p| p.1));
    let (lo_s, hi_s) = speeds.fold((f64::INFINITY, 0.0f64), |(a, b), s| (a.min(s), b.max(s)));
    let rms = points.iter().map(|p| p.rms.max(1e-7));
    let (lo_e, hi_e) = rms.fold((f64::INFINITY, 0.0f64), |(a, b), e| (a.min(e), b.max(e)));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(
                (lo_e / 2.0..hi_e * 2.0).log_scale(),
                (lo_s / 2.0..hi_s * 2.0).log_scale(),
            )
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("RMS error against the model, LSB (log scale)")
            .y_desc("M samples/s (log scale)")
            .draw()
            .map_err(err)?;
        for (k, (name, speed)) in peers.iter().enumerate() {
            let grey = RGBColor(150, 150, 150);
            chart
                .draw_series(LineSeries::new(
                    [(lo_e / 2.0, *speed), (hi_e * 2.0, *speed)],
                    grey,
                ))
                .map_err(err)?;
            chart
                .draw_series([Text::new(
                    format!("{name}: {speed:.1}"),
                    // Alternately at the left and in the middle, so close speeds stay
                    // legible.
                    (
                        if k % 2 == 0 {
                            lo_e / 1.8
                        } else {
                            (lo_e * hi_e).sqrt()
                        },
                        *speed * 1.06,
                    ),
                    ("sans-serif", 12).into_font().color(&grey),
                )])
                .map_err(err)?;
        }
        let mut groups: Vec<&str> = points.iter().map(|p| p.group.as_str()).collect();
        groups.dedup();
        groups.sort_unstable();
        groups.dedup();
        for (k, group) in groups.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            let mine = points.iter().filter(|p| p.group == *group);
            chart
                .draw_series(
                    mine.map(|p| Circle::new((p.rms.max(1e-7), p.msamples), 4, colour.filled())),
                )
                .map_err(err)?
                .label(*group)
                .legend(move |(x, y)| Circle::new((x, y), 4, colour.filled()));
        }
        let mut front: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| {
                !points
                    .iter()
                    .any(|o| o.msamples > p.msamples && o.rms <= p.rms)
            })
            .map(|p| (p.rms.max(1e-7), p.msamples))
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        let green = RGBColor(0, 130, 0);
        chart
            .draw_series(LineSeries::new(front, green.stroke_width(2)))
            .map_err(err)?
            .label("Pareto front")
            .legend(move |(x, y)| {
                PathElement::new([(x - 8, y), (x + 8, y)], green.stroke_width(2))
            });
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    write(path, svg)
}

/// Histograms side by side, one panel per `(title, bytes)`: 16 bins of 16 byte values,
/// the share of texels in each.
pub fn histograms(path: &Path, panels: &[(&str, &[u8])]) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (320 * panels.len() as u32, 300)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        for (area, (title, bytes)) in root.split_evenly((1, panels.len())).iter().zip(panels) {
            let mut counts = [0u64; 16];
            bytes.iter().for_each(|&b| counts[usize::from(b >> 4)] += 1);
            let share = counts.map(|c| c as f64 / bytes.len().max(1) as f64);
            let top = share.iter().copied().fold(0.0, f64::max).max(1e-9) * 1.1;
            let mut chart = ChartBuilder::on(area)
                .caption(*title, ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(48)
                .build_cartesian_2d(0u32..256u32, 0.0..top)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("byte")
                .y_desc("share of texels")
                .disable_x_mesh()
                .draw()
                .map_err(err)?;
            chart
                .draw_series(share.iter().enumerate().map(|(b, &s)| {
                    let x = 16 * b as u32;
                    Rectangle::new([(x, 0.0), (x + 15, s)], BLACK.filled())
                }))
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    write(path, svg)
}
