//! Configuration-space grid timings: the default instrument at 1°, 0.5° and 0.1° (and at the
//! road-map grid of TAS-Paths' GUI, 1° in a4 × 0.5° in a2), and the imported
//! `instrument.taspaths` at that grid (skipped when the reference directory is absent).
//! Before each benchmark one run prints its block statistics; a single 0.05° run (26 M
//! cells) is timed at the end.
//!
//! `cargo bench --bench grid`

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};

use tasguard::collision::StateChecker;
use tasguard::cspace::{Grid, PlaneSpec};
use tasguard::model::Instrument;

fn default_checker() -> StateChecker {
    StateChecker::new(Arc::new(
        tasguard::instrument_file::load_instrument(None).expect("default instrument"),
    ))
}

fn reference_instrument() -> Option<StateChecker> {
    let dir = std::env::var_os("TASGUARD_REFERENCE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference"));
    let path = dir.join("instrument.taspaths");
    if !path.is_file() {
        eprintln!(
            "skipping the instrument.taspaths benchmark: {} is absent (set TASGUARD_REFERENCE_DIR)",
            path.display()
        );
        return None;
    }
    let params = tasguard::import::import_file(&path).expect("import instrument.taspaths");
    Some(StateChecker::new(Arc::new(
        Instrument::from_params(params).expect("valid instrument"),
    )))
}

fn bench_one(c: &mut Criterion, name: &str, checker: &StateChecker, spec: PlaneSpec) {
    let (_, stats) = Grid::compute_with_stats(checker, spec.clone());
    eprintln!("{name}: {} × {}: {stats}", spec.nx, spec.ny);
    c.bench_function(name, |b| {
        b.iter(|| black_box(Grid::compute(checker, black_box(spec.clone()))))
    });
}

fn grids(c: &mut Criterion) {
    let checker = default_checker();
    let inst = checker.instrument();
    for (name, dx, dy) in [
        ("grid default 1deg", 1.0, 1.0),
        ("grid default a4 1deg x a2 0.5deg", 1.0, 0.5),
        ("grid default 0.5deg", 0.5, 0.5),
        ("grid default 0.1deg", 0.1, 0.1),
    ] {
        bench_one(c, name, &checker, PlaneSpec::for_instrument(inst, dx, dy));
    }
    if let Some(tas) = reference_instrument() {
        let spec = PlaneSpec::default_for(tas.instrument());
        bench_one(c, "grid instrument.taspaths 1deg x 0.5deg", &tas, spec);
    }
    // One timed run at the finest supported step (26 M cells).
    let spec = PlaneSpec::for_instrument(inst, 0.05, 0.05);
    let (g, stats) = Grid::compute_with_stats(&checker, spec);
    eprintln!(
        "grid default 0.05deg (single run): {} × {} = {} cells, {} bytes of cells: {stats}",
        g.spec.nx,
        g.spec.ny,
        g.cells.len(),
        std::mem::size_of_val(g.cells.as_slice())
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = grids
}
criterion_main!(benches);
