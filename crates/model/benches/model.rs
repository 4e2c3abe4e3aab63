//! Benchmarks of the model's hot path (target: one `forward_dynamics` evaluation, i.e. `B`,
//! `C xi_dot`, `G` and the solve, with a median <= 1 microsecond). It runs the copy the CPU
//! dispatches to (printed first); `UAM_NO_SIMD=1` measures the portable one.
//!
//! Also timed for reference: `terms` alone (B, C xi_dot, G from one kinematics pass) and the
//! slow, exact Christoffel `coriolis_matrix` (automatic differentiation; not on the hot path).
//!
//! Run: `cargo bench -p uam-model --bench model -- --warm-up-time 1 --measurement-time 3`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uam_model::{
    generalized_forces, BodyWrench, Inputs, LaneInputs, Lanes8, Mixer, Model, ModelX4, Params,
    Vector8,
};

/// A generic state: every angle away from zero, every rate nonzero, payload attached.
fn generic_state() -> (Vector8, Vector8) {
    (
        Vector8::from_column_slice(&[0.3, -1.2, 2.5, 0.21, -0.34, 0.77, 0.62, -0.48]),
        Vector8::from_column_slice(&[0.4, -0.3, 0.2, 0.8, -0.6, 0.5, 1.2, -0.9]),
    )
}

fn bench_model(c: &mut Criterion) {
    eprintln!("hot path: {:?}", uam_model::hot_path());
    let p = Params::default();
    let model = Model::new(&p).with_payload(0.025);
    let mixer = Mixer::new(&p);
    let (xi, xd) = generic_state();
    let f = Inputs::from_column_slice(&[5.0, 5.3, 5.2, 5.1, 0.01, -0.005]);
    let u = generalized_forces(&mixer, &xi, &f);

    c.bench_function("forward_dynamics", |b| {
        b.iter(|| black_box(model.forward_dynamics(black_box(&xi), black_box(&xd), black_box(&u))))
    });
    // Four states (and four models: payloads differ) one after the other, and in lanes.
    let models: [Model; 4] = std::array::from_fn(|j| Model::new(&p).with_payload(0.025 * j as f64));
    let x4 = ModelX4::new([&models[0], &models[1], &models[2], &models[3]]);
    let xis: [Vector8; 4] = std::array::from_fn(|j| xi.add_scalar(0.05 * j as f64));
    let xds: [Vector8; 4] = std::array::from_fn(|j| xd.add_scalar(-0.03 * j as f64));
    let w = mixer.wrench(&nalgebra::Vector4::new(f[0], f[1], f[2], f[3]));
    let ws: [BodyWrench; 4] = [w; 4];
    let taus = [[f[4], f[5]]; 4];
    let ext = [Vector8::zeros(); 4];
    c.bench_function("forward_dynamics_wrench_4_scalar", |b| {
        b.iter(|| {
            let xis = black_box(&xis);
            std::array::from_fn::<_, 4, _>(|j| {
                black_box(
                    models[j].forward_dynamics_wrench(&xis[j], &xds[j], &ws[j], taus[j], &ext[j]),
                )
            })
        })
    });
    c.bench_function("forward_dynamics_wrench_x4", |b| {
        b.iter(|| {
            black_box(x4.forward_dynamics_wrench(
                black_box(&xis),
                black_box(&xds),
                &ws,
                &taus,
                &ext,
            ))
        })
    });
    // The same four in the lanes' own layout, as the lockstep runs hold them.
    let lanes =
        |v: &[Vector8; 4]| -> Lanes8 { std::array::from_fn(|i| std::array::from_fn(|j| v[j][i])) };
    let (xil, xdl) = (lanes(&xis), lanes(&xds));
    let mut inputs = LaneInputs::default();
    for j in 0..4 {
        inputs.set(j, &ws[j], taus[j], &ext[j]);
    }
    let mut acc = [[0.0; 4]; 8];
    c.bench_function("accelerations_x4", |b| {
        b.iter(|| {
            black_box(x4.accelerations(black_box(&xil), black_box(&xdl), &inputs, &mut acc));
            black_box(&acc);
        })
    });
    c.bench_function("terms", |b| {
        b.iter(|| black_box(model.terms(black_box(&xi), black_box(&xd))))
    });
    c.bench_function("generalized_forces", |b| {
        b.iter(|| black_box(generalized_forces(&mixer, black_box(&xi), black_box(&f))))
    });
    c.bench_function("mass_matrix", |b| {
        b.iter(|| black_box(model.mass_matrix(black_box(&xi))))
    });
    c.bench_function("coriolis_matrix_christoffel", |b| {
        b.iter(|| black_box(model.coriolis_matrix(black_box(&xi), black_box(&xd))))
    });
}

criterion_group!(benches, bench_model);
criterion_main!(benches);
