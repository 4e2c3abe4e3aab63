//! No NaN and no infinity in anything a controller outputs, for random finite states and
//! references, for every law in both actuation modes (including the Euler-angle singularity
//! `theta = +-pi/2`, zero errors and zero error rates).

use proptest::prelude::*;
use uam_control::{
    build_controller, ActuationMode, Command, ControlOutput, ControllerConfig, LawKind,
    ReferenceSample,
};
use uam_model::{Params, Vector8};

fn vec8(range: f64) -> impl Strategy<Value = Vector8> {
    proptest::collection::vec(-range..range, 8).prop_map(|v| Vector8::from_column_slice(&v))
}

fn finite(out: &ControlOutput) -> bool {
    let cmd = match out.command {
        Command::Actuators(f) => f.iter().all(|v| v.is_finite()),
        Command::Generalized(u) => u.iter().all(|v| v.is_finite()),
    };
    cmd && [
        out.sliding,
        out.error,
        out.reference,
        out.generalized_force,
        out.beta,
        out.alpha,
    ]
    .iter()
    .all(|v| v.iter().all(|x| x.is_finite()))
        && out.actuators.iter().all(|v| v.is_finite())
}

const LAWS: [LawKind; 4] = [LawKind::Ntstw, LawKind::Antstw, LawKind::Pd, LawKind::Tsm];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn outputs_are_finite(
        xi in vec8(50.0),
        xi_dot in vec8(100.0),
        r_xi in vec8(50.0),
        r_dot in vec8(20.0),
        r_ddot in vec8(20.0),
        special in 0usize..4,
    ) {
        let mut xi = xi;
        let mut xi_dot = xi_dot;
        match special {
            1 => xi[4] = std::f64::consts::FRAC_PI_2, // Euler singularity
            2 => { xi = r_xi; xi_dot = r_dot; }       // exactly on the reference
            3 => xi_dot = Vector8::zeros(),
            _ => {}
        }
        let r = ReferenceSample { xi: r_xi, xi_dot: r_dot, xi_ddot: r_ddot };
        let params = Params::default();
        for law in LAWS {
            for mode in [ActuationMode::Rotors, ActuationMode::Generalized] {
                let mut cfg = ControllerConfig::new("c", law);
                cfg.actuation = mode;
                let mut c = build_controller(&cfg, &params, 0.01)
        .expect("valid controller settings");
                for k in 0..3 {
                    let out = c.update(k as f64 * 0.01, &xi, &xi_dot, &r);
                    prop_assert!(finite(&out), "{law:?} {mode:?} step {k}: {out:?}");
                    if mode == ActuationMode::Rotors {
                        let p = &params;
                        for i in 0..4 {
                            prop_assert!(out.actuators[i] >= p.rotors.thrust_min);
                            prop_assert!(out.actuators[i] <= p.rotors.thrust_max);
                        }
                        for j in 0..2 {
                            prop_assert!(out.actuators[4 + j].abs() <= p.joints.torque_limit[j]);
                        }
                    }
                }
            }
        }
    }
}
