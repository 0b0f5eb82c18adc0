//! The two mission plots, each drawn once per backend and written as SVG and
//! PNG: the top-down view (arena, obstacles by kind with their paths, gate,
//! start, goal, every drone's path) at equal scale in metres, and speed over
//! time. Owns layout, colours and the legend; computes no metric.
//!
//! Lines are thinned on screen: a point is kept when it lies at least
//! [`MIN_SEGMENT_PX`] pixels from the last one kept (and the last point always
//! is), so long logs stay small, thick lines render cleanly, and any feature
//! larger than that, such as a one-sample speed spike, survives. Swarms
//! larger than [`MAX_NAMED_FOLLOWERS`] are drawn with thin lines and one
//! legend entry; their speed plot shows the followers' max and mean.

use super::trajectory::{Role, Sample, Trajectory};
use super::{ensure_font, ReportError, FONT_FAMILY};
use crate::params::ObstacleKind;
use crate::scene::Scene;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Shortest segment drawn, in pixels.
pub const MIN_SEGMENT_PX: i32 = 6;
/// Beyond this many followers, followers share one legend entry.
pub const MAX_NAMED_FOLLOWERS: usize = 10;

const LEADER: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
const FOLLOWERS: [RGBColor; 10] = [
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x17, 0xbe, 0xcf),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x39, 0x3b, 0x79),
    RGBColor(0x63, 0x79, 0x39),
    RGBColor(0x84, 0x3c, 0x39),
    RGBColor(0x7b, 0x41, 0x73),
];
const SOFT: RGBColor = RGBColor(0xff, 0x7f, 0x0e);
const HARD: RGBColor = RGBColor(0x5f, 0x6b, 0x7a);
const GOAL: RGBColor = RGBColor(0xd6, 0x27, 0x28);
const ARENA_FILL: RGBColor = RGBColor(0xf5, 0xf6, 0xf8);

const MARGIN_PX: u32 = 15;
const X_LABELS_PX: u32 = 45;
const Y_LABELS_PX: u32 = 60;
const LEGEND_PX: u32 = 230;
const TITLE_PX: u32 = 40;

/// Top-down view of the flight over the arena, written to `svg` and `png`.
pub fn plot_top_down(
    scene: &Scene,
    traj: &Trajectory,
    title: &str,
    svg: &Path,
    png: &Path,
) -> Result<(), ReportError> {
    let a = &scene.arena;
    let (w_m, h_m) = (a.max[0] - a.min[0], a.max[1] - a.min[1]);
    let long_px = 720.0;
    let scale = long_px / w_m.max(h_m);
    let plot_w = (w_m * scale).clamp(240.0, long_px) as u32;
    let plot_h = (h_m * scale).clamp(240.0, long_px) as u32;
    let size = (
        plot_w + Y_LABELS_PX + 2 * MARGIN_PX + LEGEND_PX,
        plot_h + X_LABELS_PX + 2 * MARGIN_PX + TITLE_PX,
    );
    render(size, svg, png, &Plot::TopDown { scene, traj, title })
}

/// Speed (norm of the recorded velocity) of every drone over time.
pub fn plot_speeds(
    traj: &Trajectory,
    title: &str,
    svg: &Path,
    png: &Path,
) -> Result<(), ReportError> {
    let size = (1000 + LEGEND_PX, 520);
    render(size, svg, png, &Plot::Speeds { traj, title })
}

/// What to draw; drawn once per backend (plotters backends share no object type).
enum Plot<'a> {
    TopDown {
        scene: &'a Scene,
        traj: &'a Trajectory,
        title: &'a str,
    },
    Speeds {
        traj: &'a Trajectory,
        title: &'a str,
    },
}

impl Plot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), ReportError> {
        match self {
            Plot::TopDown { scene, traj, title } => top_down(root, scene, traj, title),
            Plot::Speeds { traj, title } => speeds(root, traj, title),
        }
    }
}

fn render(size: (u32, u32), svg: &Path, png: &Path, f: &Plot) -> Result<(), ReportError> {
    ensure_font()?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        f.draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    std::fs::write(svg, text.as_bytes()).map_err(|source| ReportError::Io {
        path: svg.to_path_buf(),
        source,
    })?;
    let mut buf = vec![0_u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        f.draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buf)
        .ok_or_else(|| ReportError::Draw("bitmap buffer has the wrong size".into()))?;
    img.save_with_format(png, image::ImageFormat::Png)
        .map_err(|source| match source {
            image::ImageError::IoError(source) => ReportError::Io {
                path: png.to_path_buf(),
                source,
            },
            source => ReportError::Encode {
                path: png.to_path_buf(),
                source,
            },
        })
}

fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> ReportError {
    ReportError::Draw(e.to_string())
}

type Font = TextStyle<'static>;

fn font(px: u32) -> Font {
    TextStyle::from((FONT_FAMILY, px).into_font())
}

/// One legend line: a small picture and its text.
struct Entry {
    label: String,
    swatch: Swatch,
}

enum Swatch {
    Line(RGBAColor, u32),
    Dashed(RGBAColor),
    Disc(RGBAColor, RGBAColor),
    Cross(RGBAColor),
    Square(RGBAColor),
}

fn entry(label: impl Into<String>, swatch: Swatch) -> Entry {
    Entry {
        label: label.into(),
        swatch,
    }
}

/// Colour of each drone: the leader blue, followers from a palette (or
/// spread over the hue circle for large swarms).
fn drone_colors(traj: &Trajectory) -> Vec<RGBAColor> {
    let followers = traj.roles.iter().filter(|r| **r == Role::Follower).count();
    let mut f = 0;
    (0..traj.drones())
        .map(|d| match traj.role(d) {
            Role::Leader => LEADER.to_rgba(),
            Role::Follower => {
                f += 1;
                if followers <= FOLLOWERS.len() {
                    FOLLOWERS[(f - 1) % FOLLOWERS.len()].to_rgba()
                } else {
                    HSLColor(f as f64 / followers as f64 * 0.85 + 0.2, 0.65, 0.42).to_rgba()
                }
            }
        })
        .collect()
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The points worth drawing: each at least [`MIN_SEGMENT_PX`] from the last
/// one kept on screen, plus the final point; non-finite points are dropped.
fn on_screen<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    points: impl IntoIterator<Item = (f64, f64)>,
) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut last_px: Option<(i32, i32)> = None;
    let mut skipped = None;
    for p in points
        .into_iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
    {
        let px = chart.backend_coord(&p);
        let far = last_px.is_none_or(|l| {
            let (dx, dy) = (px.0 - l.0, px.1 - l.1);
            dx * dx + dy * dy >= MIN_SEGMENT_PX * MIN_SEGMENT_PX
        });
        if far {
            out.push(p);
            last_px = Some(px);
            skipped = None;
        } else {
            skipped = Some(p);
        }
    }
    out.extend(skipped);
    out
}

fn circle(c: (f64, f64), r: f64) -> Vec<(f64, f64)> {
    (0..=48)
        .map(|i| {
            let a = i as f64 / 48.0 * std::f64::consts::TAU;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

fn speed(s: &Sample) -> f64 {
    let v = s.vel_mps;
    super::horizontal_speed_mps(v)
}

/// (chart area, legend area).
type Split<DB> = (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>);

/// Split off the title and the legend column; returns (chart area, legend area).
fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<Split<DB>, ReportError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let body = root.titled(title, font(22)).map_err(draw_err)?;
    let (w, _) = body.dim_in_pixel();
    Ok(body.split_horizontally(w.saturating_sub(LEGEND_PX)))
}

fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Result<(), ReportError> {
    let text = font(14).pos(Pos::new(HPos::Left, VPos::Center));
    for (i, e) in entries.iter().enumerate() {
        let y = MARGIN_PX as i32 + 12 + 24 * i as i32;
        let (x0, x1) = (8, 38);
        let xm = (x0 + x1) / 2;
        let r = match &e.swatch {
            Swatch::Line(c, w) => area.draw(&PathElement::new(
                vec![(x0, y), (x1, y)],
                c.stroke_width(*w),
            )),
            Swatch::Dashed(c) => (0..3).try_for_each(|k| {
                let xa = x0 + 11 * k;
                area.draw(&PathElement::new(
                    vec![(xa, y), (xa + 6, y)],
                    c.stroke_width(2),
                ))
            }),
            Swatch::Disc(fill, edge) => area
                .draw(&Circle::new((xm, y), 8, fill.filled()))
                .and_then(|_| area.draw(&Circle::new((xm, y), 8, edge.stroke_width(1)))),
            Swatch::Cross(c) => area.draw(&Cross::new((xm, y), 6, c.stroke_width(3))),
            Swatch::Square(c) => area.draw(&Rectangle::new(
                [(xm - 6, y - 6), (xm + 6, y + 6)],
                c.stroke_width(2),
            )),
        };
        r.map_err(draw_err)?;
        area.draw(&Text::new(e.label.clone(), (x1 + 10, y), text.clone()))
            .map_err(draw_err)?;
    }
    Ok(())
}

fn top_down<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scene: &Scene,
    traj: &Trajectory,
    title: &str,
) -> Result<(), ReportError> {
    let (chart_area, legend_area) = frame(root, title)?;
    let a = &scene.arena;
    let (w_m, h_m) = (a.max[0] - a.min[0], a.max[1] - a.min[1]);
    let pad_m = 0.04 * w_m.max(h_m);
    // Equal scale: the plotting area's pixel size is known before building
    // (area minus margins and label areas), so choose the ranges to match.
    let (cw, ch) = chart_area.dim_in_pixel();
    let pw = cw.saturating_sub(2 * MARGIN_PX + Y_LABELS_PX).max(1) as f64;
    let ph = ch.saturating_sub(2 * MARGIN_PX + X_LABELS_PX).max(1) as f64;
    let px_per_m = (pw / (w_m + 2.0 * pad_m)).min(ph / (h_m + 2.0 * pad_m));
    let (cx, cy) = ((a.min[0] + a.max[0]) / 2.0, (a.min[1] + a.max[1]) / 2.0);
    let (hx, hy) = (pw / px_per_m / 2.0, ph / px_per_m / 2.0);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABELS_PX)
        .y_label_area_size(Y_LABELS_PX)
        .build_cartesian_2d(cx - hx..cx + hx, cy - hy..cy + hy)
        .map_err(draw_err)?;
    let arena = [(a.min[0], a.min[1]), (a.max[0], a.max[1])];
    chart
        .draw_series(std::iter::once(Rectangle::new(arena, ARENA_FILL.filled())))
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(font(14))
        .axis_desc_style(font(15))
        .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd).stroke_width(1))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(draw_err)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            arena,
            BLACK.stroke_width(2),
        )))
        .map_err(draw_err)?;
    let mut entries = Vec::new();

    // Obstacles at t = 0, their paths dashed and their final positions faint.
    let mut moving: Option<RGBColor> = None;
    for kind in [ObstacleKind::Soft, ObstacleKind::Hard] {
        let (color, name) = match kind {
            ObstacleKind::Soft => (SOFT, "soft obstacle (alive)"),
            ObstacleKind::Hard => (HARD, "hard obstacle"),
        };
        let mut any = false;
        for o in scene.obstacles.iter().filter(|o| o.kind == kind) {
            any = true;
            if let Some(path) = o.path.as_ref().filter(|p| p.len() > 1) {
                moving = moving.or(Some(color));
                let pts: Vec<(f64, f64)> = path.iter().map(|w| (w[1], w[2])).collect();
                let end = pts[pts.len() - 1];
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        circle(end, o.radius),
                        color.mix(0.15).filled(),
                    )))
                    .map_err(draw_err)?;
                chart
                    .draw_series(LineSeries::new(circle(end, o.radius), color.mix(0.4)))
                    .map_err(draw_err)?;
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 6, color.stroke_width(2)))
                    .map_err(draw_err)?;
            }
            let c = (o.pos[0], o.pos[1]);
            chart
                .draw_series(std::iter::once(Polygon::new(
                    circle(c, o.radius),
                    color.mix(0.6).filled(),
                )))
                .map_err(draw_err)?;
            chart
                .draw_series(LineSeries::new(circle(c, o.radius), color.stroke_width(1)))
                .map_err(draw_err)?;
        }
        if any {
            entries.push(entry(name, Swatch::Disc(color.mix(0.6), color.to_rgba())));
        }
    }
    if let Some(color) = moving {
        entries.push(entry("obstacle path", Swatch::Dashed(color.to_rgba())));
        entries.push(entry(
            "obstacle at the end",
            Swatch::Disc(color.mix(0.15), color.mix(0.4)),
        ));
    }
    if let Some(g) = &scene.gate {
        let posts: Vec<(f64, f64)> = g.posts.iter().map(|p| (p[0], p[1])).collect();
        chart
            .draw_series(DashedLineSeries::new(
                posts.clone(),
                3,
                5,
                BLACK.mix(0.5).into(),
            ))
            .map_err(draw_err)?;
        for p in posts {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    circle(p, g.post_radius),
                    BLACK.filled(),
                )))
                .map_err(draw_err)?;
        }
        entries.push(entry(
            "gate post",
            Swatch::Disc(BLACK.to_rgba(), BLACK.to_rgba()),
        ));
    }

    // Drones: followers under the leader; a dot where each ended.
    let colors = drone_colors(traj);
    let followers = traj.roles.iter().filter(|r| **r == Role::Follower).count();
    let many = followers > MAX_NAMED_FOLLOWERS;
    let mut order: Vec<usize> = (0..traj.drones()).collect();
    order.sort_by_key(|d| traj.role(*d) == Role::Leader);
    let (mut f, mut drones) = (0, Vec::new());
    for d in order {
        let samples = &traj.samples[d];
        let leader = traj.role(d) == Role::Leader;
        let (color, width) = match (leader, many) {
            (true, _) => (colors[d], 3),
            (false, false) => (colors[d], 2),
            (false, true) => (colors[d].mix(0.6), 1),
        };
        let pts = on_screen(&chart, samples.iter().map(|s| (s.pos_m[0], s.pos_m[1])));
        chart
            .draw_series(LineSeries::new(
                pts.iter().copied(),
                color.stroke_width(width),
            ))
            .map_err(draw_err)?;
        if let Some(end) = pts.last() {
            chart
                .draw_series(std::iter::once(Circle::new(
                    *end,
                    width + 2,
                    color.filled(),
                )))
                .map_err(draw_err)?;
        }
        if leader {
            drones.insert(0, entry("leader", Swatch::Line(color, 3)));
        } else if !many {
            f += 1;
            drones.push(entry(format!("follower {f}"), Swatch::Line(color, 2)));
        }
    }
    if many {
        let c = colors
            .iter()
            .zip(&traj.roles)
            .find(|(_, r)| **r == Role::Follower);
        if let Some((c, _)) = c {
            drones.push(entry(
                format!("followers ({followers})"),
                Swatch::Line(*c, 1),
            ));
        }
    }
    entries.splice(0..0, drones);

    // Start and goal (with its path when it moves) on top of everything.
    let start = (scene.start[0], scene.start[1]);
    let square = |p: (f64, f64)| {
        EmptyElement::at(p) + Rectangle::new([(-6, -6), (6, 6)], BLACK.stroke_width(2))
    };
    chart
        .draw_series(std::iter::once(square(start)))
        .map_err(draw_err)?;
    entries.push(entry("start", Swatch::Square(BLACK.to_rgba())));
    let g0 = scene.goal_at(0.0);
    if let Some(path) = scene.goal_path.as_ref().filter(|p| p.len() > 1) {
        let pts: Vec<(f64, f64)> = path.iter().map(|w| (w[1], w[2])).collect();
        let end = pts[pts.len() - 1];
        chart
            .draw_series(DashedLineSeries::new(pts, 8, 6, GOAL.stroke_width(2)))
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(Cross::new(
                end,
                6,
                GOAL.mix(0.35).stroke_width(3),
            )))
            .map_err(draw_err)?;
        entries.push(entry(
            "goal path (faint: end)",
            Swatch::Dashed(GOAL.to_rgba()),
        ));
    }
    chart
        .draw_series(std::iter::once(Cross::new(
            (g0.x, g0.y),
            7,
            GOAL.stroke_width(3),
        )))
        .map_err(draw_err)?;
    entries.push(entry("goal", Swatch::Cross(GOAL.to_rgba())));
    legend(&legend_area, &entries)
}

fn speeds<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    traj: &Trajectory,
    title: &str,
) -> Result<(), ReportError> {
    let (chart_area, legend_area) = frame(root, title)?;
    let colors = drone_colors(traj);
    let followers: Vec<usize> = (0..traj.drones())
        .filter(|d| traj.role(*d) == Role::Follower)
        .collect();
    let curve = |d: usize| -> Vec<(f64, f64)> {
        traj.samples[d]
            .iter()
            .map(|s| (s.t_s, speed(s)))
            .filter(|(t, v)| t.is_finite() && v.is_finite())
            .collect()
    };
    // (label, colour, width, points)
    type Curve = (String, RGBAColor, u32, Vec<(f64, f64)>);
    let mut lines: Vec<Curve> = Vec::new();
    let peak = |pts: &[(f64, f64)]| pts.iter().map(|p| p.1).fold(0.0, f64::max);
    for d in (0..traj.drones()).filter(|d| traj.role(*d) == Role::Leader) {
        let pts = curve(d);
        lines.push((
            format!("leader (max {:.2} m/s)", peak(&pts)),
            colors[d],
            3,
            pts,
        ));
    }
    if followers.len() <= MAX_NAMED_FOLLOWERS {
        for (i, d) in followers.iter().enumerate() {
            let pts = curve(*d);
            let label = format!("follower {} (max {:.2})", i + 1, peak(&pts));
            lines.push((label, colors[*d], 2, pts));
        }
    } else {
        let (mut max, mut mean) = (Vec::new(), Vec::new());
        for k in 0..traj.ticks() {
            let at: Vec<&Sample> = followers
                .iter()
                .filter_map(|d| traj.samples[*d].get(k))
                .collect();
            let v: Vec<f64> = at
                .iter()
                .map(|s| speed(s))
                .filter(|v| v.is_finite())
                .collect();
            let t = at.first().map(|s| s.t_s).filter(|t| t.is_finite());
            if let (Some(t), false) = (t, v.is_empty()) {
                max.push((t, v.iter().copied().fold(0.0, f64::max)));
                mean.push((t, v.iter().sum::<f64>() / v.len() as f64));
            }
        }
        let n = followers.len();
        let label = format!("followers ({n}): max {:.2}", peak(&max));
        lines.push((label, FOLLOWERS[0].to_rgba(), 2, max));
        lines.push((
            format!("followers ({n}): mean"),
            FOLLOWERS[1].to_rgba(),
            2,
            mean,
        ));
    }
    let all = lines.iter().flat_map(|l| l.3.iter());
    let (t0, t1, vmax) = all.fold((f64::INFINITY, f64::NEG_INFINITY, 0.0_f64), |a, p| {
        (a.0.min(p.0), a.1.max(p.0), a.2.max(p.1))
    });
    let (t0, t1) = if t0 < t1 { (t0, t1) } else { (0.0, 1.0) };
    let vtop = (vmax * 1.08).max(0.1);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABELS_PX)
        .y_label_area_size(Y_LABELS_PX)
        .build_cartesian_2d(t0..t1, 0.0..vtop)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("horizontal speed (m/s)")
        .label_style(font(14))
        .axis_desc_style(font(15))
        .bold_line_style(RGBColor(0xdd, 0xdd, 0xdd).stroke_width(1))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(draw_err)?;
    let mut entries = Vec::new();
    // Draw followers first so the leader stays on top.
    for (label, color, width, pts) in lines.iter().rev() {
        chart
            .draw_series(LineSeries::new(
                on_screen(&chart, pts.iter().copied()),
                color.stroke_width(*width),
            ))
            .map_err(draw_err)?;
        entries.insert(0, entry(label.clone(), Swatch::Line(*color, *width)));
    }
    legend(&legend_area, &entries)
}
