//! Criterion benchmarks of the fast inner stages (`cargo bench`): holder optimisation per type
//! and the grip interpolant. The whole-pipeline stages (renderers, shells, previews) are timed by
//! `autoconnect bench`, which needs the shared meshes and the OpenSCAD binary.

use autoconnect::bench::typical_case;
use autoconnect::holders::optimize::{grip, optimise};
use autoconnect::holders::HolderKind;
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn optimisation(c: &mut Criterion) {
    let mut g = c.benchmark_group("optimise (20 COBYLA starts)");
    for kind in HolderKind::ALL {
        let (fit, load) = typical_case(kind);
        g.bench_function(kind.name(), |b| b.iter(|| optimise(kind, black_box(&fit), &load, 1)));
    }
    g.finish();
}

fn interpolation(c: &mut Criterion) {
    let kind = HolderKind::SnapPipeClamp;
    let (fit, _) = typical_case(kind);
    let spec = autoconnect::holders::table::spec(kind);
    let args: Vec<f64> = fit.iter().copied().chain(spec.params.iter().map(|p| p.default)).collect();
    c.bench_function("grip interpolant (force + torque)", |b| b.iter(|| grip(kind, black_box(&args))));
}

criterion_group!(benches, optimisation, interpolation);
criterion_main!(benches);
