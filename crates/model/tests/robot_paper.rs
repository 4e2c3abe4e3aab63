//! \[P\]'s robot through the general model (`RobotDescription::paper`) against the closed
//! form `Model`: mass matrix, bias, gravity, input map, forward dynamics, energies, momenta
//! and the end effector agree to 1e-12 (relative to each quantity's largest entry) at 1000
//! random states, with and without payloads.

// Tests are exempt from the 80-line rule: each reads as one scenario of checks.
#![allow(clippy::too_many_lines)]

use nalgebra::{Vector3, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uam_model::robot::{RobotDescription, RobotModel, Wrench};
use uam_model::{generalized_forces, Inputs, Mixer, Model, Params, Vector8};

const TOL: f64 = 1e-12;

/// `|a - b| <= TOL * max(1e-300, max |b|)` entry by entry.
fn close(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}");
    let scale = b.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1e-300);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= TOL * scale,
            "{what}[{i}]: {x} vs {y} (scale {scale})\n{a:?}\n{b:?}"
        );
    }
}

fn random_state(rng: &mut ChaCha8Rng) -> (Vector8, Vector8) {
    let mut xi = Vector8::zeros();
    let mut xd = Vector8::zeros();
    for i in 0..8 {
        xi[i] = rng.random_range(-3.0..3.0);
        xd[i] = rng.random_range(-2.0..2.0);
    }
    xi[4] = rng.random_range(-1.3..1.3);
    (xi, xd)
}

fn models(payload: f64) -> (Model, RobotModel, Mixer) {
    let p = Params::default();
    let closed = Model::new(&p).with_payload(payload);
    let general = RobotModel::new(&RobotDescription::paper(&p))
        .expect("valid")
        .with_payload(payload);
    (closed, general, Mixer::new(&p))
}

#[test]
fn paper_robot_equals_the_closed_form() {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    for case in 0..1000 {
        let payload = [0.0, 0.025, 0.3][case % 3];
        let (closed, general, mixer) = models(payload);
        let (xi, xd) = random_state(&mut rng);
        let (x, v) = (xi.as_slice(), xd.as_slice());
        let b = closed.mass_matrix(&xi);
        let m = general.mass_matrix(x);
        for i in 0..8 {
            close("M row", m.row(i), b.row(i).transpose().as_slice());
        }
        let bias = closed.bias_forces(&xi, &xd);
        close("bias", &general.bias_forces(x, v), bias.as_slice());
        let g = closed.gravity_vector(&xi);
        close("gravity", &general.gravity_vector(x), g.as_slice());
        // Inputs: thrusts and joint torques.
        let f: [f64; 6] =
            std::array::from_fn(|i| rng.random_range(-6.0..10.0) / (1.0 + 5.0 * (i / 4) as f64));
        let u = generalized_forces(&mixer, &xi, &Inputs::from_column_slice(&f));
        let ug = general.generalized_forces(x, &f[..4], &f[4..]);
        close("U", &ug, u.as_slice());
        // Forward dynamics with an external force, as the closed form's hot path.
        let ext = if case % 2 == 0 {
            Vector8::from_fn(|_, _| rng.random_range(-1.0..1.0))
        } else {
            Vector8::zeros()
        };
        let w = mixer.wrench(&Vector4::new(f[0], f[1], f[2], f[3]));
        let acc = closed
            .forward_dynamics_wrench(&xi, &xd, &w, [f[4], f[5]], &ext)
            .expect("closed form");
        let wg = general.rotor_wrench(&f[..4]);
        assert!((wg.force - Vector3::new(0.0, 0.0, w.thrust)).amax() <= TOL * w.thrust.abs());
        close("wrench torque", wg.torque.as_slice(), w.torque.as_slice());
        let accg = general
            .forward_dynamics_wrench(x, v, &wg, &f[4..], ext.as_slice())
            .expect("general");
        close("xi_ddot (wrench)", &accg, acc.as_slice());
        let total = u + ext;
        let acc2 = closed
            .forward_dynamics(&xi, &xd, &total)
            .expect("closed form");
        let accg2 = general
            .forward_dynamics(x, v, total.as_slice())
            .expect("general");
        close("xi_ddot", &accg2, acc2.as_slice());
        // Energies, momenta, centre of mass.
        let ke = closed.kinetic_energy(&xi, &xd);
        close("kinetic", &[general.kinetic_energy(x, v)], &[ke]);
        let pe = closed.potential_energy(&xi);
        let pg = general.potential_energy(x);
        assert!(
            (pg - pe).abs() <= TOL * (pe.abs() + closed.total_mass() * 9.81 * 3.0),
            "{pg} {pe}"
        );
        let c = closed.centre_of_mass(&xi);
        close("com", general.centre_of_mass(x).as_slice(), c.as_slice());
        let l = closed.linear_momentum(&xi, &xd);
        close(
            "linear momentum",
            general.linear_momentum(x, v).as_slice(),
            l.as_slice(),
        );
        let h = closed.angular_momentum(&xi, &xd);
        close(
            "angular momentum",
            general.angular_momentum(x, v).as_slice(),
            h.as_slice(),
        );
        // End effector: position and velocity.
        let s = closed.body_states(&xi, &xd);
        let ee = general.end_effector_state(x, v);
        close(
            "ee position",
            ee.pose.translation.vector.as_slice(),
            s.positions[3].as_slice(),
        );
        close(
            "ee velocity",
            ee.velocity.as_slice(),
            s.velocities[3].as_slice(),
        );
        close(
            "ee angular velocity",
            ee.angular_velocity.as_slice(),
            s.angular_velocities[2].as_slice(),
        );
    }
}

/// The sign convention of the rotors: the description's spins give the mixer's yaw torque,
/// and a lone rotor of spin +1 on the axis through the centre turns the body about +axis.
#[test]
fn rotor_spin_convention() {
    let p = Params::default();
    let mut d = RobotDescription::paper(&p);
    let mixer = Mixer::new(&p);
    let g = RobotModel::new(&d).expect("valid");
    for k in 0..4 {
        let mut u = [0.0; 4];
        u[k] = 1.0;
        let w = mixer.wrench(&Vector4::from_column_slice(&u));
        let wg = g.rotor_wrench(&u);
        assert!(
            (wg.torque - w.torque).amax() < 1e-15,
            "rotor {k}: {wg:?} vs {w:?}"
        );
    }
    d.rotors.truncate(1);
    d.rotors[0].position = Vector3::zeros();
    d.rotors[0].spin = 1.0;
    let one = RobotModel::new(&d).expect("valid");
    let w: Wrench = one.rotor_wrench(&[1.0]);
    assert!(w.torque.z > 0.0, "{w:?}");
    // Free of gravity and at rest, the body's yaw accelerates positively.
    d.gravity = 0.0;
    let one = RobotModel::new(&d).expect("valid");
    let zeros = [0.0; 8];
    let acc = one
        .forward_dynamics_wrench(&zeros, &zeros, &w, &[0.0, 0.0], &zeros)
        .expect("solve");
    assert!(acc[5] > 0.0, "{acc:?}");
}

/// `RobotModel::from_params` runs the closed form's forward dynamics (bit for bit), which
/// the general algorithm of the same description matches to 1e-12, payload included; a
/// wrench with a sideways force goes through the closed form's generalized forces.
#[test]
fn from_params_runs_the_closed_form() {
    let p = Params::default();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for payload in [0.0, 0.025] {
        let fast = RobotModel::from_params(&p)
            .expect("valid")
            .with_payload(payload);
        assert!(fast.is_closed_form());
        let (closed, general, mixer) = models(payload);
        assert!(!general.is_closed_form());
        for _ in 0..100 {
            let (xi, xd) = random_state(&mut rng);
            let (x, v) = (xi.as_slice(), xd.as_slice());
            let u = [5.0, 5.3, 5.2, 5.1];
            let w = mixer.wrench(&Vector4::from(u));
            let ext = Vector8::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let want = closed
                .forward_dynamics_wrench(&xi, &xd, &w, [0.1, -0.2], &ext)
                .expect("closed");
            let wg = Wrench {
                force: Vector3::new(0.0, 0.0, w.thrust),
                torque: w.torque,
            };
            let got = fast
                .forward_dynamics_wrench(x, v, &wg, &[0.1, -0.2], ext.as_slice())
                .expect("fast");
            assert_eq!(got.as_slice(), want.as_slice());
            let gen = general
                .forward_dynamics_wrench(x, v, &wg, &[0.1, -0.2], ext.as_slice())
                .expect("general");
            close("general vs closed", &gen, want.as_slice());
            let side = Wrench {
                force: Vector3::new(0.4, -0.3, 20.0),
                torque: Vector3::new(0.01, 0.02, -0.03),
            };
            let a = fast.forward_dynamics_wrench(x, v, &side, &[0.0, 0.1], ext.as_slice());
            let b = general.forward_dynamics_wrench(x, v, &side, &[0.0, 0.1], ext.as_slice());
            close("sideways", &a.expect("fast"), &b.expect("general"));
            let f = general.generalized_forces(x, &u, &[0.1, -0.2]);
            let c = fast.forward_dynamics(x, v, &f).expect("fast");
            let d = general.forward_dynamics(x, v, &f).expect("general");
            close("generalized", &c, &d);
        }
    }
}

#[test]
fn coriolis_matrix_equals_the_closed_form_christoffel_symbols() {
    // The general model's C by polarization of its bias against the closed form's C from
    // the Christoffel symbols of B by automatic differentiation: two independent routes.
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for payload in [0.0, 0.025] {
        let (closed, general, _) = models(payload);
        for _ in 0..200 {
            let (xi, xi_dot) = random_state(&mut rng);
            let c = closed.coriolis_matrix(&xi, &xi_dot);
            let g = general.coriolis_matrix(xi.as_slice(), xi_dot.as_slice());
            let scale = c.amax().max(1e-3);
            for i in 0..8 {
                for j in 0..8 {
                    let d = (g[(i, j)] - c[(i, j)]).abs();
                    assert!(
                        d <= 1e-11 * scale,
                        "C[{i}][{j}]: {} vs {}",
                        g[(i, j)],
                        c[(i, j)]
                    );
                }
            }
        }
    }
}
