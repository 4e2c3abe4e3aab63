//! Benchmark of one RK4 step of 1 ms of the plant (targets: median <= 4
//! microseconds; four evaluations of the input map and the forward dynamics).
//!
//! Run: `cargo bench -p uam-sim --bench step -- --warm-up-time 1 --measurement-time 3`.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uam_model::{Inputs, Mixer, Model, Params, Vector8};
use uam_sim::plant::join;
use uam_sim::{rk4_step, Plant, PlantInput};

fn bench_step(c: &mut Criterion) {
    let p = Params::default();
    let model = Model::new(&p).with_payload(0.025);
    let plant = Plant::new(
        &model,
        Mixer::new(&p),
        PlantInput::Actuators(Inputs::from_column_slice(&[
            5.0, 5.3, 5.2, 5.1, 0.01, -0.005,
        ])),
        Vector8::zeros(),
        None,
    );
    let x = join(
        &Vector8::from_column_slice(&[0.3, -1.2, 2.5, 0.21, -0.34, 0.77, 0.62, -0.48]),
        &Vector8::from_column_slice(&[0.4, -0.3, 0.2, 0.8, -0.6, 0.5, 1.2, -0.9]),
    );
    c.bench_function("rk4_step_1ms", |b| {
        b.iter(|| black_box(rk4_step(&plant, 0.0, black_box(&x), 1e-3)))
    });
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
