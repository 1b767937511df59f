//! Small SVG line plots, written by hand (no plotting dependency): lines, markers and shaded
//! bands on linear axes with 1-2-5 ticks, panels stacked in one figure. Used by `musco fit`
//! (data, fitted curve, confidence band, residuals) and meant for time series of other
//! commands as well.

use std::fmt::Write;

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    /// A polyline (broken at non-finite values).
    Line {
        /// CSS colour.
        color: String,
        /// Stroke width in px.
        width: f64,
        /// Dashed stroke.
        dashed: bool,
    },
    /// One circle per point.
    Points {
        /// CSS colour.
        color: String,
        /// Radius in px.
        radius: f64,
    },
    /// A shaded band between the series' `y` (lower edge) and `upper`.
    Band {
        /// Upper edge, one value per x.
        upper: Vec<f64>,
        /// CSS colour.
        color: String,
        /// Fill opacity in [0, 1].
        opacity: f64,
    },
}

impl Style {
    /// A solid line of width 2.
    pub fn line(color: &str) -> Self {
        Style::Line {
            color: color.to_string(),
            width: 2.0,
            dashed: false,
        }
    }

    /// Markers of radius 3.5.
    pub fn points(color: &str) -> Self {
        Style::Points {
            color: color.to_string(),
            radius: 3.5,
        }
    }
}

/// One named data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (empty: no entry).
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (the lower edge for a band).
    pub y: Vec<f64>,
    /// How it is drawn.
    pub style: Style,
}

/// A plot panel: title, axis labels, series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinePlot {
    /// Title above the panel.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Series drawn in order (later ones on top).
    pub series: Vec<Series>,
}

/// Tick positions with a 1-2-5 step covering [low, high] with about `target` intervals.
pub fn nice_ticks(low: f64, high: f64, target: usize) -> Vec<f64> {
    if !(low.is_finite() && high.is_finite()) || high <= low {
        return vec![low];
    }
    let raw = (high - low) / target.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (low / step).floor() as i64;
    let last = (high / step).ceil() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn format_tick(value: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{value:.decimals$}");
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Pixel geometry of one panel.
struct Frame {
    left: f64,
    top: f64,
    width: f64,
    height: f64,
    x: [f64; 2],
    y: [f64; 2],
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        self.left + (x - self.x[0]) / (self.x[1] - self.x[0]) * self.width
    }
    fn py(&self, y: f64) -> f64 {
        self.top + (self.y[1] - y) / (self.y[1] - self.y[0]) * self.height
    }
}

fn range(values: impl Iterator<Item = f64>) -> [f64; 2] {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        [0.0, 1.0]
    } else if hi > lo {
        [lo, hi]
    } else {
        [lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0)]
    }
}

impl LinePlot {
    /// The axis ranges after rounding to ticks: (x ticks, y ticks).
    pub fn ticks(&self) -> (Vec<f64>, Vec<f64>) {
        let xs = range(self.series.iter().flat_map(|s| s.x.iter().copied()));
        let ys = range(self.series.iter().flat_map(|s| {
            let upper = match &s.style {
                Style::Band { upper, .. } => upper.as_slice(),
                _ => &[],
            };
            s.y.iter().chain(upper).copied()
        }));
        (nice_ticks(xs[0], xs[1], 6), nice_ticks(ys[0], ys[1], 5))
    }

    fn draw(&self, svg: &mut String, top: f64, width: f64, height: f64) {
        let (xt, yt) = self.ticks();
        let frame = Frame {
            left: 70.0,
            top: top + 30.0,
            width: width - 90.0,
            height: height - 75.0,
            x: [xt[0], *xt.last().unwrap_or(&1.0)],
            y: [yt[0], *yt.last().unwrap_or(&1.0)],
        };
        let (fx, fy) = (&frame, &frame);
        let _ = writeln!(
            svg,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="15">{}</text>"##,
            frame.left + frame.width / 2.0,
            top + 20.0,
            escape(&self.title)
        );
        let _ = writeln!(
            svg,
            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#444"/>"##,
            frame.left, frame.top, frame.width, frame.height
        );
        let xstep = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
        for &t in &xt {
            let _ = writeln!(
                svg,
                r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#ddd"/><text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="11">{}</text>"##,
                frame.top,
                frame.top + frame.height,
                frame.top + frame.height + 15.0,
                format_tick(t, xstep),
                x = fx.px(t)
            );
        }
        let ystep = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
        for &t in &yt {
            let _ = writeln!(
                svg,
                r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end" font-size="11">{}</text>"##,
                frame.left,
                frame.left + frame.width,
                frame.left - 6.0,
                fy.py(t) + 4.0,
                format_tick(t, ystep),
                y = fy.py(t)
            );
        }
        let _ = writeln!(
            svg,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="12">{}</text>"##,
            frame.left + frame.width / 2.0,
            frame.top + frame.height + 35.0,
            escape(&self.x_label)
        );
        let _ = writeln!(
            svg,
            r##"<text transform="translate({:.1},{:.1}) rotate(-90)" text-anchor="middle" font-size="12">{}</text>"##,
            frame.left - 50.0,
            frame.top + frame.height / 2.0,
            escape(&self.y_label)
        );
        for series in &self.series {
            draw_series(svg, &frame, series);
        }
        let mut legend_y = frame.top + 16.0;
        for series in self.series.iter().filter(|s| !s.name.is_empty()) {
            let color = match &series.style {
                Style::Line { color, .. }
                | Style::Points { color, .. }
                | Style::Band { color, .. } => color,
            };
            let _ = writeln!(
                svg,
                r##"<rect x="{:.1}" y="{:.1}" width="12" height="12" fill="{}"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}</text>"##,
                frame.left + frame.width - 18.0,
                legend_y - 10.0,
                escape(color),
                frame.left + frame.width - 24.0,
                legend_y,
                escape(&series.name)
            );
            legend_y += 16.0;
        }
    }

    /// The plot alone as an SVG document of `width` × `height` px.
    pub fn to_svg(&self, width: f64, height: f64) -> String {
        stack(std::slice::from_ref(self), width, height)
    }
}

fn draw_series(svg: &mut String, frame: &Frame, series: &Series) {
    let points = series.x.iter().zip(&series.y);
    match &series.style {
        Style::Line {
            color,
            width,
            dashed,
        } => {
            let mut path = String::new();
            let mut pen_down = false;
            for (&x, &y) in points {
                if x.is_finite() && y.is_finite() {
                    let _ = write!(
                        path,
                        "{}{:.2},{:.2} ",
                        if pen_down { "L" } else { "M" },
                        frame.px(x),
                        frame.py(y)
                    );
                    pen_down = true;
                } else {
                    pen_down = false;
                }
            }
            let dash = if *dashed {
                r#" stroke-dasharray="6,4""#
            } else {
                ""
            };
            let _ = writeln!(
                svg,
                r#"<path d="{}" fill="none" stroke="{}" stroke-width="{width}"{dash}/>"#,
                path.trim_end(),
                escape(color)
            );
        }
        Style::Points { color, radius } => {
            for (&x, &y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
                let _ = writeln!(
                    svg,
                    r#"<circle cx="{:.2}" cy="{:.2}" r="{radius}" fill="{}"/>"#,
                    frame.px(x),
                    frame.py(y),
                    escape(color)
                );
            }
        }
        Style::Band {
            upper,
            color,
            opacity,
        } => {
            let mut path = String::new();
            let valid: Vec<usize> = (0..series.x.len().min(upper.len()))
                .filter(|&i| {
                    series.x[i].is_finite() && series.y[i].is_finite() && upper[i].is_finite()
                })
                .collect();
            for (k, &i) in valid.iter().enumerate() {
                let _ = write!(
                    path,
                    "{}{:.2},{:.2} ",
                    if k == 0 { "M" } else { "L" },
                    frame.px(series.x[i]),
                    frame.py(upper[i])
                );
            }
            for &i in valid.iter().rev() {
                let _ = write!(
                    path,
                    "L{:.2},{:.2} ",
                    frame.px(series.x[i]),
                    frame.py(series.y[i])
                );
            }
            let _ = writeln!(
                svg,
                r#"<path d="{}Z" fill="{}" fill-opacity="{opacity}" stroke="none"/>"#,
                path,
                escape(color)
            );
        }
    }
}

/// Panels stacked vertically in one SVG document, each `panel_height` px high.
pub fn stack(panels: &[LinePlot], width: f64, panel_height: f64) -> String {
    let height = panel_height * panels.len() as f64;
    let mut svg = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">
<rect width="100%" height="100%" fill="white"/>
"#
    );
    for (k, panel) in panels.iter().enumerate() {
        panel.draw(&mut svg, k as f64 * panel_height, width, panel_height);
    }
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_cover_the_range_with_a_1_2_5_step() {
        for (lo, hi) in [(0.0, 9.3), (-0.013, 0.021), (120.0, 3150.0), (0.2, 0.2001)] {
            let t = nice_ticks(lo, hi, 5);
            assert!(t[0] <= lo && *t.last().unwrap() >= hi, "{lo}..{hi}: {t:?}");
            let step = t[1] - t[0];
            let mantissa = step / 10f64.powf(step.log10().floor());
            assert!(
                [1.0, 2.0, 5.0, 10.0]
                    .iter()
                    .any(|m| (mantissa - m).abs() < 1e-9),
                "step {step}"
            );
            assert!((3..=12).contains(&(t.len() - 1)), "{t:?}");
        }
    }

    #[test]
    fn points_land_inside_the_frame_and_text_is_escaped() {
        let plot = LinePlot {
            title: "a < b & c".into(),
            x_label: "v".into(),
            y_label: "F".into(),
            series: vec![Series {
                name: "data".into(),
                x: vec![0.0, 1.0, 2.0],
                y: vec![3.0, 2.0, 0.5],
                style: Style::points("black"),
            }],
        };
        let svg = plot.to_svg(600.0, 400.0);
        assert!(svg.contains("a &lt; b &amp; c"));
        let circles: Vec<(f64, f64)> = svg
            .lines()
            .filter(|l| l.starts_with("<circle"))
            .map(|l| {
                let num = |key: &str| -> f64 {
                    let s = &l[l.find(key).unwrap() + key.len()..];
                    s[..s.find('"').unwrap()].parse().unwrap()
                };
                (num("cx=\""), num("cy=\""))
            })
            .collect();
        assert_eq!(circles.len(), 3);
        // Frame: x from 70 to 580, y from 30 to 355; x = 0 is the left tick.
        assert!((circles[0].0 - 70.0).abs() < 1e-9);
        assert!(circles
            .iter()
            .all(|&(x, y)| (70.0..=580.0).contains(&x) && (30.0..=355.0).contains(&y)));
        // Larger y is higher up (smaller pixel y).
        assert!(circles[0].1 < circles[1].1 && circles[1].1 < circles[2].1);
    }
}
