//! A hand-written SVG of postures: the robot's link shapes, the contact surfaces and obstacles
//! in three orthographic views (front, side, top) of one posture, or a strip of side views of
//! many, with a legend.

use std::fmt::Write as _;

use nalgebra::{Point3, Vector2, Vector3};
use planner::robot::check_support::convex_hull_2d;

/// One thing to draw: a convex outline (world points, hulled per view) with its style.
pub struct Item {
    pub points_world: Vec<Point3<f64>>,
    pub fill: &'static str,
    pub stroke: &'static str,
    pub opacity: f64,
    /// Items of a higher layer are drawn over those of a lower one whatever their depth.
    pub layer: u8,
}

/// A legend entry.
pub struct LegendEntry {
    pub label: String,
    pub color: &'static str,
}

/// A marker (the CoM): a cross at a world point.
pub struct Marker {
    pub point_world: Point3<f64>,
    pub color: &'static str,
}

/// An orthographic view: screen x and y (down) axes, and the viewing direction (into the screen).
struct View {
    title: &'static str,
    right: Vector3<f64>,
    down: Vector3<f64>,
    into: Vector3<f64>,
}

fn views() -> [View; 3] {
    [
        View {
            title: "front (from +x, robot's left on the right)",
            right: Vector3::y(),
            down: -Vector3::z(),
            into: -Vector3::x(),
        },
        View {
            title: "side (from −y, forward to the right)",
            right: Vector3::x(),
            down: -Vector3::z(),
            into: Vector3::y(),
        },
        View {
            title: "top (from +z, forward up)",
            right: -Vector3::y(),
            down: -Vector3::x(),
            into: -Vector3::z(),
        },
    ]
}

pub use planner::robot::check_support::rectangle_corners as rectangle;

/// The SVG text.
pub fn render(title: &str, items: &[Item], markers: &[Marker], legend: &[LegendEntry]) -> String {
    const PANEL_W: f64 = 420.0;
    const PANEL_H: f64 = 480.0;
    const MARGIN: f64 = 30.0;
    const LEGEND_W: f64 = 220.0;
    let views = views();
    // One scale for every view: the largest extent of the scene along any screen axis.
    let (lo, hi) = bounds(
        items
            .iter()
            .flat_map(|i| i.points_world.iter())
            .chain(markers.iter().map(|m| &m.point_world)),
    );
    let extent = (hi - lo).max().max(1e-3);
    let scale = (PANEL_W.min(PANEL_H) - 2.0 * MARGIN) / extent;
    let centre = (lo + hi) / 2.0;
    let width = 3.0 * PANEL_W + LEGEND_W;
    let height = PANEL_H + 40.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        svg,
        r#"<text x="10" y="22" font-size="16">{}</text>"#,
        escape(title)
    );
    for (v, view) in views.iter().enumerate() {
        let x0 = v as f64 * PANEL_W;
        let y0 = 40.0;
        let to_screen = |p: &Point3<f64>| {
            let d = p.coords - centre;
            Vector2::new(
                x0 + PANEL_W / 2.0 + scale * d.dot(&view.right),
                y0 + PANEL_H / 2.0 + scale * d.dot(&view.down),
            )
        };
        let _ = writeln!(
            svg,
            r##"<rect x="{:.1}" y="{y0}" width="{:.1}" height="{PANEL_H}" fill="none" stroke="#bbb"/>"##,
            x0 + 2.0,
            PANEL_W - 4.0
        );
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="13">{}</text>"#,
            x0 + 10.0,
            y0 + 18.0,
            escape(view.title)
        );
        draw_items(&mut svg, items, markers, view, &to_screen);
        // A 0.5 m scale bar.
        let _ = writeln!(
            svg,
            r#"<path d="M {:.1} {:.1} h {:.1}" stroke="black" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="11">0.5 m</text>"#,
            x0 + 15.0,
            y0 + PANEL_H - 15.0,
            0.5 * scale,
            x0 + 20.0 + 0.5 * scale,
            y0 + PANEL_H - 11.0
        );
    }
    let lx = 3.0 * PANEL_W + 10.0;
    let _ = writeln!(svg, r#"<text x="{lx}" y="62" font-size="14">legend</text>"#);
    for (k, e) in legend.iter().enumerate() {
        let y = 80.0 + 22.0 * k as f64;
        let _ = writeln!(
            svg,
            r#"<rect x="{lx}" y="{y}" width="16" height="14" fill="{}" stroke="black"/><text x="{:.1}" y="{:.1}" font-size="12">{}</text>"#,
            e.color,
            lx + 22.0,
            y + 12.0,
            escape(&e.label)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// The world box holding `points` (±1 m about the origin when there is none).
fn bounds<'a>(points: impl Iterator<Item = &'a Point3<f64>>) -> (Vector3<f64>, Vector3<f64>) {
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for p in points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    if !lo.iter().all(|v| v.is_finite()) {
        lo = Vector3::repeat(-1.0);
        hi = Vector3::repeat(1.0);
    }
    (lo, hi)
}

/// One panel of a strip: a title and what to draw.
pub struct Panel {
    pub title: String,
    pub items: Vec<Item>,
    pub markers: Vec<Marker>,
}

/// The SVG text of a strip: the panels in rows of `columns`, all in the side view (from −y,
/// forward to the right) at one scale, with the legend below.
pub fn render_strip(
    title: &str,
    panels: &[Panel],
    columns: usize,
    legend: &[LegendEntry],
) -> String {
    const PANEL_W: f64 = 240.0;
    const PANEL_H: f64 = 300.0;
    const MARGIN: f64 = 16.0;
    let view = &views()[1];
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let (lo, hi) = bounds(panels.iter().flat_map(|p| {
        p.items
            .iter()
            .flat_map(|i| i.points_world.iter())
            .chain(p.markers.iter().map(|m| &m.point_world))
    }));
    let extent_right = (hi - lo).dot(&view.right.abs()).max(1e-3);
    let extent_down = (hi - lo).dot(&view.down.abs()).max(1e-3);
    let scale = ((PANEL_W - 2.0 * MARGIN) / extent_right)
        .min((PANEL_H - 2.0 * MARGIN - 20.0) / extent_down);
    let centre = (lo + hi) / 2.0;
    let legend_h = 30.0 + 20.0 * legend.len().div_ceil(3) as f64;
    let width = columns as f64 * PANEL_W;
    let height = 40.0 + rows as f64 * PANEL_H + legend_h;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        svg,
        r#"<text x="10" y="24" font-size="16">{}</text>"#,
        escape(title)
    );
    for (k, panel) in panels.iter().enumerate() {
        let x0 = (k % columns) as f64 * PANEL_W;
        let y0 = 40.0 + (k / columns) as f64 * PANEL_H;
        let to_screen = |p: &Point3<f64>| {
            let d = p.coords - centre;
            Vector2::new(
                x0 + PANEL_W / 2.0 + scale * d.dot(&view.right),
                y0 + 10.0 + PANEL_H / 2.0 + scale * d.dot(&view.down),
            )
        };
        let _ = writeln!(
            svg,
            r##"<rect x="{:.1}" y="{y0}" width="{:.1}" height="{:.1}" fill="none" stroke="#bbb"/>"##,
            x0 + 2.0,
            PANEL_W - 4.0,
            PANEL_H - 4.0
        );
        let _ = writeln!(
            svg,
            r#"<text x="{:.1}" y="{:.1}" font-size="11">{}</text>"#,
            x0 + 8.0,
            y0 + 16.0,
            escape(&panel.title)
        );
        draw_items(&mut svg, &panel.items, &panel.markers, view, &to_screen);
    }
    let y_legend = 40.0 + rows as f64 * PANEL_H + 10.0;
    let _ = writeln!(
        svg,
        r#"<path d="M 10 {:.1} h {:.1}" stroke="black" stroke-width="2"/><text x="{:.1}" y="{:.1}" font-size="11">0.5 m (side view, from −y: forward to the right)</text>"#,
        y_legend + 6.0,
        0.5 * scale,
        15.0 + 0.5 * scale,
        y_legend + 10.0
    );
    for (k, e) in legend.iter().enumerate() {
        let x = 10.0 + (k % 3) as f64 * (width / 3.0).max(200.0);
        let y = y_legend + 22.0 + 20.0 * (k / 3) as f64;
        let _ = writeln!(
            svg,
            r#"<rect x="{x:.1}" y="{y:.1}" width="16" height="14" fill="{}" stroke="black"/><text x="{:.1}" y="{:.1}" font-size="12">{}</text>"#,
            e.color,
            x + 22.0,
            y + 12.0,
            escape(&e.label)
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// The items (painter's order: by layer, then far first along the view) and markers of one view.
fn draw_items(
    svg: &mut String,
    items: &[Item],
    markers: &[Marker],
    view: &View,
    to_screen: &dyn Fn(&Point3<f64>) -> Vector2<f64>,
) {
    // Painter's order: far first (largest depth along the viewing direction).
    let mut order: Vec<(u8, f64, usize)> = items
        .iter()
        .enumerate()
        .map(|(k, i)| {
            let n = i.points_world.len().max(1) as f64;
            let mean: Vector3<f64> = i
                .points_world
                .iter()
                .map(|p| p.coords)
                .sum::<Vector3<f64>>()
                / n;
            (i.layer, -mean.dot(&view.into), k)
        })
        .collect();
    order.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    for (_, _, k) in order {
        let item = &items[k];
        let outline = convex_hull_2d(item.points_world.iter().map(to_screen).collect());
        if outline.len() < 2 {
            continue;
        }
        let points: Vec<String> = outline
            .iter()
            .map(|p| format!("{:.1},{:.1}", p.x, p.y))
            .collect();
        let _ = writeln!(
            svg,
            r#"<polygon points="{}" fill="{}" fill-opacity="{:.2}" stroke="{}" stroke-width="1"/>"#,
            points.join(" "),
            item.fill,
            item.opacity,
            item.stroke
        );
    }
    for m in markers {
        let c = to_screen(&m.point_world);
        let _ = writeln!(
            svg,
            r#"<path d="M {:.1} {:.1} l 12 12 M {:.1} {:.1} l 12 -12" stroke="{}" stroke-width="2.5"/>"#,
            c.x - 6.0,
            c.y - 6.0,
            c.x - 6.0,
            c.y + 6.0,
            m.color
        );
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
