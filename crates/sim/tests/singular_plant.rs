//! The plant's derivative flags a singular mass matrix (the model's forward dynamics fails)
//! at a finite state, and only there: a state that is already NaN is not blamed on the
//! matrix, so that a run ends as non-finite, not as singular. (The run-level consequence,
//! `Divergence::SingularMassMatrix`, is checked in `typed_api.rs`.)

use uam_model::{Inputs, Mixer, Model, Params, Vector8};
use uam_sim::plant::join;
use uam_sim::{OdeSystem, Plant, PlantInput};

/// The default vehicle with a massless arm and a base without inertia: `B` is singular.
fn singular_params() -> Params {
    let mut p = Params::default();
    p.arm.link1.mass = 0.0;
    p.arm.link2.mass = 0.0;
    p.arm.link1.inertia = [[0.0; 3]; 3];
    p.arm.link2.inertia = [[0.0; 3]; 3];
    p.base.inertia = [[0.0; 3]; 3];
    p
}

fn plant(model: &Model) -> Plant<'_> {
    Plant::new(
        model,
        Mixer::new(model.params()),
        PlantInput::Actuators(Inputs::from_element(5.0)),
        Vector8::zeros(),
        None,
    )
}

#[test]
fn the_derivative_flags_a_singular_matrix_at_a_finite_state_only() {
    let model = Model::new(&singular_params());
    let x = join(&Vector8::from_element(0.1), &Vector8::zeros());
    let p = plant(&model);
    let d = p.derivative(0.0, &x);
    assert!(d.fixed_rows::<8>(8).iter().all(|v| v.is_nan()));
    assert!(p.met_singular_mass_matrix());
    // A state that is already NaN is not blamed on the matrix.
    let p = plant(&model);
    let nan = join(&Vector8::from_element(f64::NAN), &Vector8::zeros());
    assert!(p.derivative(0.0, &nan).iter().any(|v| v.is_nan()));
    assert!(!p.met_singular_mass_matrix());
    // The physical model is not flagged, and neither is it at that NaN state.
    let good = Model::new(&Params::default());
    let p = plant(&good);
    assert!(p.derivative(0.0, &x).iter().all(|v| v.is_finite()));
    assert!(!p.met_singular_mass_matrix());
    assert!(p.derivative(0.0, &nan).iter().any(|v| v.is_nan()));
    assert!(!p.met_singular_mass_matrix());
}
