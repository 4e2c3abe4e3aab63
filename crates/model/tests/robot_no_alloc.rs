//! The general model's evaluations do not touch the heap: forward dynamics (both forms), the
//! mass matrix, bias, gravity, input map, energies, momenta and the end effector, on
//! \[P\]'s robot and on a 12-joint random tree with 12 rotors. Counted by
//! `uam-test-support`'s counting allocator; the same loop with one deliberate allocation per
//! evaluation must count them, so the test cannot pass by counting nothing.

mod common;

use std::hint::black_box;
use uam_model::robot::{RobotDescription, RobotModel};
use uam_model::Params;
use uam_test_support::alloc::count;

uam_test_support::count_allocations!();

fn evaluate(model: &RobotModel, leak: bool) {
    let nv = model.dof();
    let mut xi = [0.0; 18];
    let mut xd = [0.0; 18];
    for i in 0..nv {
        xi[i] = 0.1 * i as f64 - 0.4;
        xd[i] = 0.3 - 0.05 * i as f64;
    }
    let (xi, xd) = (&xi[..nv], &xd[..nv]);
    let u = [4.0; 12];
    let tau = [0.1; 12];
    let (u, tau) = (&u[..model.n_rotors()], &tau[..model.n_joints()]);
    for _ in 0..100 {
        let w = model.rotor_wrench(black_box(u));
        let f = model.generalized_forces(xi, u, tau);
        black_box(
            model
                .forward_dynamics(black_box(xi), black_box(xd), &f)
                .expect("solve"),
        );
        black_box(
            model
                .forward_dynamics_wrench(xi, xd, &w, tau, &f)
                .expect("solve"),
        );
        black_box(model.mass_matrix(xi));
        black_box(model.bias_forces(xi, xd));
        black_box(model.gravity_vector(xi));
        black_box(model.damping_forces(xd));
        black_box(model.kinetic_energy(xi, xd));
        black_box(model.potential_energy(xi));
        black_box(model.linear_momentum(xi, xd));
        black_box(model.angular_momentum(xi, xd));
        black_box(model.end_effector_state(xi, xd));
        black_box(model.link_poses(xi));
        if leak {
            black_box(vec![1u8; 8]);
        }
    }
}

#[test]
fn evaluations_do_not_allocate() {
    let paper = RobotModel::new(&RobotDescription::paper(&Params::default()))
        .expect("valid")
        .with_payload(0.025);
    let big = RobotModel::new(&common::random_robot(7, 12, 12, true)).expect("valid");
    for model in [&paper, &big] {
        evaluate(model, false); // warm-up
        assert_eq!(count(|| evaluate(model, false)), 0);
        assert!(count(|| evaluate(model, true)) >= 100, "the counter counts");
    }
}
