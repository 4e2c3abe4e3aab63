//! One control step of NTSTW and ANTSTW in the `rotors` mode, model terms included
//! (`B`, `C xi_dot`, `G` of the nominal model, the laws, the command filter, the consistent
//! realization and the saturating inverse mixer). Target: median <= 1 us.

#![allow(missing_docs)] // criterion_group! generates an undocumented function
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uam_control::{build_controller, ControllerConfig, LawKind, ReferenceSample};
use uam_model::{Params, Vector8};

/// A state in flight, away from the reference (every channel active).
fn fixture() -> (Vector8, Vector8, ReferenceSample) {
    let xi = Vector8::from_column_slice(&[0.45, 0.12, 2.9, 0.02, -0.015, 0.01, 0.2, -0.1]);
    let xi_dot = Vector8::from_column_slice(&[-0.1, 0.24, 0.6, 0.05, -0.03, 0.01, 0.3, 0.2]);
    let r = ReferenceSample {
        xi: Vector8::from_column_slice(&[0.5, 0.1, 3.0, 0.0, 0.0, 0.0, 0.25, 0.0]),
        xi_dot: Vector8::from_column_slice(&[-0.12, 0.25, 0.5, 0.0, 0.0, 0.0, 0.2, 0.1]),
        xi_ddot: Vector8::from_column_slice(&[-0.12, -0.03, -0.4, 0.0, 0.0, 0.0, 0.1, 0.0]),
    };
    (xi, xi_dot, r)
}

fn step(c: &mut Criterion) {
    let params = Params::default();
    let (xi, xi_dot, r) = fixture();
    for (name, law) in [
        ("ntstw_rotors_step", LawKind::Ntstw),
        ("antstw_rotors_step", LawKind::Antstw),
    ] {
        let mut ctrl = build_controller(&ControllerConfig::new(name, law), &params, 0.01)
            .expect("valid controller settings");
        let mut t = 0.0;
        c.bench_function(name, |b| {
            b.iter(|| {
                t += 0.01;
                black_box(ctrl.update(
                    black_box(t),
                    black_box(&xi),
                    black_box(&xi_dot),
                    black_box(&r),
                ))
            })
        });
    }
}

/// The nominal model's `B`, `C xi_dot`, `G` alone, for comparison (part of every step).
fn model_terms(c: &mut Criterion) {
    let model = uam_model::Model::new(&Params::default());
    let (xi, xi_dot, _) = fixture();
    c.bench_function("model_terms", |b| {
        b.iter(|| black_box(model.terms(black_box(&xi), black_box(&xi_dot))))
    });
}

criterion_group!(benches, step, model_terms);
criterion_main!(benches);
