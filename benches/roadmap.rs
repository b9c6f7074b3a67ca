//! Road-map build timings on the default instrument: 1° × 1°, 1° × 0.5° (a4 × a2) and
//! 0.1° × 0.1°. The grid is computed once outside the timing; before each benchmark one run
//! prints the road map's statistics (counts and per-stage times).
//!
//! `cargo bench --bench roadmap`

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};

use tasguard::collision::StateChecker;
use tasguard::cspace::{Grid, PlaneSpec};
use tasguard::roadmap;

fn bench_roadmap(c: &mut Criterion) {
    let inst =
        Arc::new(tasguard::instrument_file::load_instrument(None).expect("default instrument"));
    let checker = StateChecker::new(inst.clone());
    let mut group = c.benchmark_group("roadmap");
    group.sample_size(10);
    for (name, dx, dy) in [
        ("default_1x1deg", 1.0, 1.0),
        ("default_1x0.5deg", 1.0, 0.5),
        ("default_0.5deg", 0.5, 0.5),
        ("default_0.1deg", 0.1, 0.1),
    ] {
        let spec = PlaneSpec::for_instrument(&inst, dx, dy);
        let speeds = (
            inst.axis(spec.x_axis).speed_deg_per_s,
            inst.axis(spec.y_axis).speed_deg_per_s,
        );
        let t = Instant::now();
        let grid = Grid::compute(&checker, spec);
        let grid_s = t.elapsed().as_secs_f64();
        let rm = roadmap::build(&grid, speeds).expect("road map");
        let s = rm.stats();
        eprintln!(
            "{name}: grid {} x {} ({grid_s:.2} s), contours {} ({} vertices), segments {}, \
             voronoi {} vertices / {} edges, graph {} nodes / {} edges ({} parabolic), \
             stages: contour {:.1} ms, segments {:.1} ms, voronoi {:.1} ms, graph {:.1} ms",
            grid.spec.nx,
            grid.spec.ny,
            s.contours,
            s.contour_vertices,
            s.segments,
            s.voronoi_vertices,
            s.voronoi_edges,
            s.graph_nodes,
            s.graph_edges,
            s.parabolic_edges,
            1e3 * s.time_contour_s,
            1e3 * s.time_segments_s,
            1e3 * s.time_voronoi_s,
            1e3 * s.time_graph_s,
        );
        group.bench_function(name, |b| {
            b.iter(|| roadmap::build(black_box(&grid), speeds).expect("road map"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_roadmap);
criterion_main!(benches);
