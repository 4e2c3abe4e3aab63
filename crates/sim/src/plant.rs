//! The simulated plant: the model of `uam-model` as a first-order system, with the inputs
//! held over an interval.

use crate::integrate::OdeSystem;
use nalgebra::SVector;
use uam_model::{generalized_forces, Inputs, Mixer, Model, Vector8};

/// The plant state `[xi; xi_dot]` (m, rad; m/s, rad/s).
pub type PlantState = SVector<f64, 16>;

/// Splits a plant state into `(xi, xi_dot)`.
#[inline]
pub fn split(x: &PlantState) -> (Vector8, Vector8) {
    (
        x.fixed_rows::<8>(0).into_owned(),
        x.fixed_rows::<8>(8).into_owned(),
    )
}

/// Joins `(xi, xi_dot)` into a plant state.
#[inline]
pub fn join(xi: &Vector8, xi_dot: &Vector8) -> PlantState {
    let mut x = PlantState::zeros();
    x.fixed_rows_mut::<8>(0).copy_from(xi);
    x.fixed_rows_mut::<8>(8).copy_from(xi_dot);
    x
}

/// What acts on the plant over one interval of constant commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantInput {
    /// Rotor thrusts and joint torques `f` (N, N m), mapped through `U = Rbar_b N f`.
    Actuators(Inputs),
    /// A generalized force `U` applied as it is (the idealized `generalized` mode).
    Generalized(Vector8),
}

/// The model with the input of the current interval and an external generalized force
/// `U_ext` (N, N m).
#[derive(Debug, Clone)]
pub struct Plant<'a> {
    /// The model in force (with the payload once it is attached).
    pub model: &'a Model,
    /// Mixer of the rotors.
    pub mixer: Mixer,
    /// The held input.
    pub input: PlantInput,
    /// External generalized forces `U_ext`.
    pub external: Vector8,
}

impl OdeSystem<16> for Plant<'_> {
    #[inline]
    fn derivative(&self, _t: f64, x: &PlantState) -> PlantState {
        let (xi, xi_dot) = split(x);
        let u = match &self.input {
            PlantInput::Actuators(f) => generalized_forces(&self.mixer, &xi, f),
            PlantInput::Generalized(u) => *u,
        };
        let acc = self
            .model
            .forward_dynamics(&xi, &xi_dot, &(u + self.external))
            .unwrap_or_else(|| Vector8::from_element(f64::NAN));
        join(&xi_dot, &acc)
    }
}
