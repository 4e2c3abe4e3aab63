//! Benchmarks of the general model (`uam_model::robot::RobotModel`): forward dynamics on
//! \[P\]'s robot beside the closed form's `Model::forward_dynamics_wrench` and the
//! closed form reached through `RobotModel::from_params` (the fast path), and on an
//! 11-coordinate hexarotor with tilted rotors and a five-joint arm (`hextilt_arm5` in
//! `tests/common`); also the mass matrix and the bias on their own.
//!
//! Run: `cargo bench -p uam-model --bench robot -- --warm-up-time 1 --measurement-time 3`.
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector4;
use std::hint::black_box;
use uam_model::robot::{RobotDescription, RobotModel};
use uam_model::{Mixer, Model, Params, Vector8};

/// The closed form bench's generic state: every angle away from zero, every rate nonzero.
const XI: [f64; 8] = [0.3, -1.2, 2.5, 0.21, -0.34, 0.77, 0.62, -0.48];
const XD: [f64; 8] = [0.4, -0.3, 0.2, 0.8, -0.6, 0.5, 1.2, -0.9];
const U: [f64; 4] = [5.0, 5.3, 5.2, 5.1];
const TAU: [f64; 2] = [0.01, -0.005];

fn bench_paper(c: &mut Criterion) {
    let p = Params::default();
    let closed = Model::new(&p).with_payload(0.025);
    let general = RobotModel::new(&RobotDescription::paper(&p))
        .expect("valid")
        .with_payload(0.025);
    let (xi, xd) = (Vector8::from(XI), Vector8::from(XD));
    let w = Mixer::new(&p).wrench(&Vector4::from(U));
    let wg = general.rotor_wrench(&U);
    let ext = [0.0; 8];
    c.bench_function("paper/closed_form/forward_dynamics_wrench", |b| {
        b.iter(|| {
            black_box(closed.forward_dynamics_wrench(
                black_box(&xi),
                black_box(&xd),
                &w,
                TAU,
                &Vector8::zeros(),
            ))
        })
    });
    let fast = RobotModel::from_params(&p)
        .expect("valid")
        .with_payload(0.025);
    c.bench_function("paper/from_params/forward_dynamics_wrench", |b| {
        b.iter(|| {
            black_box(fast.forward_dynamics_wrench(black_box(&XI), black_box(&XD), &wg, &TAU, &ext))
        })
    });
    c.bench_function("paper/general/forward_dynamics_wrench", |b| {
        b.iter(|| {
            black_box(general.forward_dynamics_wrench(
                black_box(&XI),
                black_box(&XD),
                &wg,
                &TAU,
                &ext,
            ))
        })
    });
}

fn bench_hextilt(c: &mut Criterion) {
    let model = RobotModel::new(&common::hextilt_arm5()).expect("valid");
    let xi = [
        0.3, -1.2, 2.5, 0.21, -0.34, 0.77, 0.62, -0.48, 0.35, -0.7, 0.9,
    ];
    let xd = [0.4, -0.3, 0.2, 0.8, -0.6, 0.5, 1.2, -0.9, 0.7, -0.4, 1.1];
    let u = [3.0, 3.2, 3.1, 2.9, 3.05, 3.15];
    let tau = [0.01, -0.02, 0.005, 0.003, -0.004];
    let w = model.rotor_wrench(&u);
    let ext = [0.0; 11];
    c.bench_function("hextilt/forward_dynamics_wrench", |b| {
        b.iter(|| {
            black_box(model.forward_dynamics_wrench(black_box(&xi), black_box(&xd), &w, &tau, &ext))
        })
    });
    c.bench_function("hextilt/mass_matrix", |b| {
        b.iter(|| black_box(model.mass_matrix(black_box(&xi))))
    });
    c.bench_function("hextilt/bias_forces", |b| {
        b.iter(|| black_box(model.bias_forces(black_box(&xi), black_box(&xd))))
    });
}

criterion_group!(benches, bench_paper, bench_hextilt);
criterion_main!(benches);
