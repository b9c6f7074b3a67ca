//! Pictures: the configuration space with road map and path (like Fig. 2 of the TAS-Paths
//! paper) and a top view of the instrument at a pose (Fig. 1). Drawn with plotters' SVG
//! backend; PNG by rasterising the SVG with resvg and the embedded DejaVu Sans font
//! (`DejaVuSans.ttf`, Bitstream Vera / DejaVu licence: free redistribution).

use std::collections::HashSet;

use plotters::prelude::*;

use crate::collision::StateChecker;
use crate::cspace::Cell;
use crate::model::{Pose, Shape};
use crate::planner::PlannerMap;

const FONT: &[u8] = include_bytes!("DejaVuSans.ttf");

const FREE: RGBColor = RGBColor(250, 250, 250);
const COLLISION: RGBColor = RGBColor(178, 52, 52);
const LIMITS: RGBColor = RGBColor(150, 150, 160);
const ROAD: RGBColor = RGBColor(40, 90, 200);
const PATH: RGBColor = RGBColor(20, 150, 60);

/// A line drawn over the configuration plane: plane points (x, y), motor degrees.
#[derive(Clone, Debug)]
pub struct Overlay {
    pub points: Vec<[f64; 2]>,
    /// RGB.
    pub colour: [u8; 3],
    pub width: u32,
    /// Dots at these points (e.g. the waypoints, where the motors stop).
    pub dots: Vec<[f64; 2]>,
    /// Legend entry.
    pub label: Option<String>,
}

/// What [`cspace_picture_svg`] draws.
#[derive(Clone, Debug)]
pub struct Picture {
    pub overlays: Vec<Overlay>,
    /// Plane window [[x_min, y_min], [x_max, y_max]], degrees; `None`: the whole grid.
    pub window: Option<[[f64; 2]; 2]>,
    pub caption: String,
    pub size: (u32, u32),
}

/// Colour of a planned path (its driven trace), RGB.
pub const PATH_COLOUR: [u8; 3] = [PATH.0, PATH.1, PATH.2];

/// The configuration plane with the road map and, optionally, a path drawn through its
/// waypoints (SVG text).
pub fn cspace_svg(
    map: &PlannerMap,
    path: Option<&[Pose]>,
    size: (u32, u32),
) -> Result<String, String> {
    let s = &map.grid.spec;
    let overlays = path
        .map(|p| {
            let pts: Vec<[f64; 2]> = p
                .iter()
                .map(|q| [q.get(s.x_axis), q.get(s.y_axis)])
                .collect();
            let dots = [pts.first(), pts.last()]
                .into_iter()
                .flatten()
                .copied()
                .collect();
            vec![Overlay {
                points: pts,
                colour: PATH_COLOUR,
                width: 3,
                dots,
                label: None,
            }]
        })
        .unwrap_or_default();
    cspace_picture_svg(
        map,
        &Picture {
            overlays,
            window: None,
            caption: "configuration space (motor angles)".into(),
            size,
        },
    )
}

/// The configuration plane (or a window of it) with the road map and overlays (SVG text).
pub fn cspace_picture_svg(map: &PlannerMap, pic: &Picture) -> Result<String, String> {
    let g = &map.grid;
    let s = &g.spec;
    let (x, y) = match pic.window {
        Some([lo, hi]) => ((lo[0], hi[0]), (lo[1], hi[1])),
        None => (
            (s.x0_deg - 0.5 * s.dx_deg, s.x_of(s.nx - 1) + 0.5 * s.dx_deg),
            (s.y0_deg - 0.5 * s.dy_deg, s.y_of(s.ny - 1) + 0.5 * s.dy_deg),
        ),
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, pic.size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&pic.caption, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
            .map_err(|e| e.to_string())?;
        // Cells as horizontal runs of one class.
        let mut runs = Vec::new();
        for j in 0..s.ny {
            let mut i = 0;
            while i < s.nx {
                let c = g.get(i, j);
                let start = i;
                while i < s.nx && g.get(i, j) == c {
                    i += 1;
                }
                if c != Cell::Free {
                    let colour = if c == Cell::Collision {
                        COLLISION
                    } else {
                        LIMITS
                    };
                    let (xa, xb) = (
                        s.x_of(start) - 0.5 * s.dx_deg,
                        s.x_of(i - 1) + 0.5 * s.dx_deg,
                    );
                    let (ya, yb) = (s.y_of(j) - 0.5 * s.dy_deg, s.y_of(j) + 0.5 * s.dy_deg);
                    runs.push(Rectangle::new([(xa, ya), (xb, yb)], colour.filled()));
                }
            }
        }
        chart
            .plotting_area()
            .fill(&FREE)
            .map_err(|e| e.to_string())?;
        chart.draw_series(runs).map_err(|e| e.to_string())?;
        let graph = map.roadmap.graph();
        chart
            .draw_series(graph.edge_indices().filter_map(|e| {
                let (a, b) = graph.edge_endpoints(e)?;
                let (a, b) = (&graph[a], &graph[b]);
                Some(PathElement::new(
                    vec![(a.x_deg, a.y_deg), (b.x_deg, b.y_deg)],
                    ROAD.stroke_width(1),
                ))
            }))
            .map_err(|e| e.to_string())?;
        for o in &pic.overlays {
            let pts: Vec<(f64, f64)> = o.points.iter().map(|p| (p[0], p[1])).collect();
            let colour = RGBColor(o.colour[0], o.colour[1], o.colour[2]);
            let line = chart
                .draw_series(std::iter::once(PathElement::new(
                    pts,
                    colour.stroke_width(o.width),
                )))
                .map_err(|e| e.to_string())?;
            if let Some(l) = &o.label {
                line.label(l.as_str()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
                });
            }
            chart
                .draw_series(
                    o.dots
                        .iter()
                        .map(|p| Circle::new((p[0], p[1]), 4 + o.width / 2, colour.filled())),
                )
                .map_err(|e| e.to_string())?;
        }
        if pic.overlays.iter().any(|o| o.label.is_some()) {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| e.to_string())?;
        }
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(format!("{} (deg)", s.x_axis))
            .y_desc(format!("{} (deg)", s.y_axis))
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// A body's floor outlines (m), its colour, and whether it is an obstacle.
type Outline = (Vec<Vec<(f64, f64)>>, RGBColor, bool);

/// Floor outlines of a shape in world coordinates, metres: one for every shape but a mesh,
/// which is drawn as it is, by the shadows of its upward-facing triangles (together they
/// cover the mesh's shadow exactly).
fn footprints(shape: &Shape) -> Vec<Vec<(f64, f64)>> {
    match shape {
        Shape::Mesh(m) => m
            .triangles
            .iter()
            .filter_map(|t| {
                let [a, b, c] = t.map(|k| m.placed_vertex(k as usize));
                let up = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                (up > 0.0).then(|| vec![(a[0], a[1]), (b[0], b[1]), (c[0], c[1]), (a[0], a[1])])
            })
            .collect(),
        Shape::Hull(h) => vec![hull_2d(h.points_m.iter().map(|p| (p[0], p[1])).collect())],
        s => vec![footprint(s)],
    }
}

/// The convex hull of points in the plane (monotone chain), closed.
fn hull_2d(mut p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let turn = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut h: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in it {
            while h.len() >= start + 2 && turn(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    if let Some(&f) = h.first() {
        h.push(f);
    }
    h
}

/// Floor outline of a shape in world coordinates, metres: a box's rectangle, a cylinder's or
/// sphere's circle, a capsule's segment widened by its radius (a stadium); a mesh's or hull's
/// is the hull of its shadow (see [`footprints`] for how they are drawn).
fn footprint(shape: &Shape) -> Vec<(f64, f64)> {
    use std::f64::consts::{PI, TAU};
    // `n + 1` points on the circle (x, y, r) from angle `from`, turning by `turn`.
    let arc = |x: f64, y: f64, r: f64, from: f64, turn: f64, n: usize| {
        (0..=n).map(move |k| {
            let t = from + turn * k as f64 / n as f64;
            (x + r * t.cos(), y + r * t.sin())
        })
    };
    match shape {
        Shape::Box(b) => {
            let (s, c) = b.yaw_deg.to_radians().sin_cos();
            let [x, y, _] = b.center_m;
            let (hx, hy) = (0.5 * b.size_m[0], 0.5 * b.size_m[1]);
            let corner =
                |a: f64, b: f64| (x + c * a * hx - s * b * hy, y + s * a * hx + c * b * hy);
            vec![
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
                corner(1.0, 1.0),
            ]
        }
        Shape::Cylinder(c) => arc(c.base_m[0], c.base_m[1], c.radius_m, 0.0, TAU, 36).collect(),
        Shape::Sphere(s) => arc(s.center_m[0], s.center_m[1], s.radius_m, 0.0, TAU, 36).collect(),
        Shape::Capsule(c) => {
            let (a, b, r) = (c.a_m, c.b_m, c.radius_m);
            // Along the segment's shadow (any direction when it stands upright).
            let along = (b[1] - a[1]).atan2(b[0] - a[0]);
            let mut pts: Vec<(f64, f64)> = arc(b[0], b[1], r, along - PI / 2.0, PI, 18)
                .chain(arc(a[0], a[1], r, along + PI / 2.0, PI, 18))
                .collect();
            pts.push(pts[0]);
            pts
        }
        Shape::Mesh(m) => hull_2d(
            (0..m.vertices_m.len())
                .map(|k| {
                    let v = m.placed_vertex(k);
                    (v[0], v[1])
                })
                .collect(),
        ),
        Shape::Hull(h) => hull_2d(h.points_m.iter().map(|p| (p[0], p[1])).collect()),
    }
}

/// A top view of the instrument at a pose: obstacles grey, instrument bodies blue, bodies in
/// contact red (SVG text).
pub fn top_view_svg(checker: &StateChecker, q: &Pose, size: (u32, u32)) -> Result<String, String> {
    let inst = checker.instrument();
    let frames = inst.planar_frames(q);
    let report = checker.check_pose(q);
    let touching: HashSet<&str> = report
        .contacts
        .iter()
        .flatten()
        .map(String::as_str)
        .collect();
    let shapes: Vec<Outline> = inst
        .bodies
        .iter()
        .map(|b| {
            let outline = footprints(&b.geometry.placed(&frames[b.frame.index()]));
            let colour = if touching.contains(b.name.as_str()) {
                COLLISION
            } else if b.is_obstacle {
                LIMITS
            } else {
                ROAD
            };
            (outline, colour, b.is_obstacle)
        })
        .collect();
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for (pts, _, _) in &shapes {
        for p in pts.iter().flatten() {
            lo = (lo.0.min(p.0), lo.1.min(p.1));
            hi = (hi.0.max(p.0), hi.1.max(p.1));
        }
    }
    if !lo.0.is_finite() {
        lo = (-1.0, -1.0);
        hi = (1.0, 1.0);
    }
    // Equal scales: widen the shorter side.
    let (w, h) = (hi.0 - lo.0, hi.1 - lo.1);
    let aspect = size.0 as f64 / size.1 as f64;
    let (w2, h2) = if w / h > aspect {
        (w, w / aspect)
    } else {
        (h * aspect, h)
    };
    let (cx, cy) = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let title = if report.collides {
            format!("COLLISION at {q}")
        } else {
            format!("free at {q}")
        };
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(
                (cx - 0.55 * w2)..(cx + 0.55 * w2),
                (cy - 0.55 * h2)..(cy + 0.55 * h2),
            )
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .draw()
            .map_err(|e| e.to_string())?;
        for (outlines, colour, obstacle) in shapes {
            let alpha = if obstacle { 0.5 } else { 0.35 };
            // A mesh's triangles are filled without edges, one shade, so it reads as one body.
            let edges = outlines.len() == 1;
            for pts in outlines {
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        pts.clone(),
                        colour.mix(alpha).filled(),
                    )))
                    .map_err(|e| e.to_string())?;
                if edges {
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            pts,
                            colour.stroke_width(1),
                        )))
                        .map_err(|e| e.to_string())?;
                }
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Rasterises SVG text to PNG bytes with the embedded font.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, String> {
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_font_data(FONT.to_vec());
    opt.font_family = "DejaVu Sans".into();
    let tree = resvg::usvg::Tree::from_str(&svg.replace("sans-serif", "DejaVu Sans"), &opt)
        .map_err(|e| e.to_string())?;
    let size = tree.size().to_int_size();
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("empty picture")?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    pixmap.encode_png().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn pictures_render() {
        let inst = Arc::new(crate::instrument_file::load_instrument(None).unwrap());
        let checker = StateChecker::new(inst.clone());
        let map = PlannerMap::build(&checker, 2.0, 2.0).unwrap();
        let svg = cspace_svg(
            &map,
            Some(&[
                inst.current,
                inst.current.with(crate::model::Axis::A4, 60.0),
            ]),
            (600, 400),
        )
        .unwrap();
        assert!(svg.contains("<svg") && svg.contains("a4 (deg)") && svg.contains("a2 (deg)"));
        let png = svg_to_png(&svg).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let top = top_view_svg(
            &checker,
            &inst.current.with(crate::model::Axis::A4, -170.0),
            (500, 500),
        )
        .unwrap();
        assert!(top.contains("COLLISION"));
        assert!(svg_to_png(&top).unwrap().len() > 1000);
    }

    /// A capsule's outline is its segment's shadow widened by the radius: every point lies
    /// at the radius from the segment, and it reaches the radius beyond both ends.
    #[test]
    fn a_capsule_is_drawn_as_a_stadium() {
        use crate::model::params::CapsuleParams;
        let cap = Shape::Capsule(CapsuleParams {
            a_m: [0.0, 0.0, 0.3],
            b_m: [2.0, 2.0, 0.5],
            radius_m: 0.5,
        });
        let pts = footprint(&cap);
        let u = std::f64::consts::FRAC_1_SQRT_2;
        for &(x, y) in &pts {
            let t = ((x + y) * u).clamp(0.0, 8f64.sqrt());
            let d = (x - t * u).hypot(y - t * u);
            assert!(
                (d - 0.5).abs() < 1e-12,
                "({x}, {y}) is {d} m from the segment"
            );
        }
        let along: Vec<f64> = pts.iter().map(|&(x, y)| (x + y) * u).collect();
        let max = along.iter().cloned().fold(f64::MIN, f64::max);
        let min = along.iter().cloned().fold(f64::MAX, f64::min);
        assert!((max - (8f64.sqrt() + 0.5)).abs() < 1e-12 && (min + 0.5).abs() < 1e-12);
        assert_eq!(pts.first(), pts.last());
    }

    /// Every body is drawn, a capsule too: one filled outline per body.
    #[test]
    fn the_top_view_draws_every_body() {
        use crate::model::params::{BodyParams, CapsuleParams};
        let mut p = crate::instrument_file::parse_instrument_toml(
            crate::instrument_file::DEFAULT_INSTRUMENT_TOML,
            "x",
        )
        .unwrap();
        let pipe = Shape::Capsule(CapsuleParams {
            a_m: [7.0, -8.5, 0.3],
            b_m: [9.0, -8.5, 0.3],
            radius_m: 0.15,
        });
        p.obstacles.push(BodyParams::with_shape("pipe", pipe));
        let inst = Arc::new(crate::model::Instrument::from_params(p).unwrap());
        let checker = StateChecker::new(inst.clone());
        let top = top_view_svg(&checker, &inst.current, (500, 500)).unwrap();
        assert_eq!(top.matches("<polygon").count(), inst.bodies.len());
    }
}
