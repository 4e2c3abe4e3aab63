//! The simulated plant: the model of `uam-model` as a first-order system, with the inputs
//! held over an interval.

use crate::effects::Disturbances;
use crate::integrate::OdeSystem;
use nalgebra::SVector;
use nalgebra::Vector4;
use std::cell::Cell;
use uam_model::{BodyWrench, Inputs, Mixer, Model, SingularMassMatrix, Vector8};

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
    /// Actuators whose rotor thrusts follow a first-order lag of time constant `tau` (s)
    /// from `start` (at time `t0`) towards the commanded `target`; solved exactly:
    /// `u(t) = target + (start - target) e^(-(t - t0) / tau)`. Joint torques act at once.
    Lagged {
        /// Rotor thrusts at `t0` (N) (torques unused).
        start: Inputs,
        /// Commanded inputs (N, N m).
        target: Inputs,
        /// Start of the interval (s).
        t0: f64,
        /// Time constant (s).
        tau: f64,
    },
}

impl PlantInput {
    /// The actuator inputs in force at time `t` (s), if the input is made of actuators.
    #[inline]
    pub fn actuators_at(&self, t: f64) -> Option<Inputs> {
        match self {
            PlantInput::Actuators(f) => Some(*f),
            PlantInput::Generalized(_) => None,
            PlantInput::Lagged {
                start,
                target,
                t0,
                tau,
            } => {
                let a = (-(t - t0) / tau).exp();
                let mut f = *target;
                for i in 0..4 {
                    f[i] = target[i] + (start[i] - target[i]) * a;
                }
                Some(f)
            }
        }
    }
}

/// The model with the input of the current interval and an external generalized force
/// `U_ext` (N, N m).
#[derive(Debug, Clone)]
pub struct Plant<'a> {
    model: &'a Model,
    mixer: Mixer,
    input: PlantInput,
    external: Vector8,
    varying: Option<&'a Disturbances>,
    /// Set when an evaluation met a mass matrix that is not positive definite at a finite
    /// state (the derivative is then NaN, which ends the integration).
    singular: Cell<bool>,
}

impl<'a> Plant<'a> {
    /// The plant of `model` (with the payload once it is attached) driven by `input` through
    /// the rotors' `mixer`, with the constant external force `external` (N, N m) and the
    /// forces of `varying` that change within the interval (sinusoidal wind), if any.
    pub fn new(
        model: &'a Model,
        mixer: Mixer,
        input: PlantInput,
        external: Vector8,
        varying: Option<&'a Disturbances>,
    ) -> Plant<'a> {
        Plant {
            model,
            mixer,
            input,
            external,
            varying,
            singular: Cell::new(false),
        }
    }

    /// Whether an evaluation met a singular mass matrix.
    pub fn met_singular_mass_matrix(&self) -> bool {
        self.singular.get()
    }
}

/// What the forward dynamics of one evaluation of a [`Plant`] in the actuators' modes takes:
/// the state, the rotors' wrench, the joint torques and the external forces.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WrenchInput {
    pub(crate) xi: Vector8,
    pub(crate) xi_dot: Vector8,
    pub(crate) wrench: BodyWrench,
    pub(crate) tau: [f64; 2],
    pub(crate) external: Vector8,
}

impl Plant<'_> {
    /// The model this plant evaluates.
    pub(crate) fn model(&self) -> &Model {
        self.model
    }

    /// The external forces at `t` (N, N m).
    #[inline]
    fn external_at(&self, t: f64) -> Vector8 {
        let mut external = self.external;
        if let Some(d) = self.varying {
            external += d.varying(t);
        }
        external
    }

    /// What drives the forward dynamics at `t` (s) in the actuators' modes: the rotors'
    /// wrench, the joint torques (N m) and the external forces (N, N m).
    #[inline]
    pub(crate) fn wrench_at(&self, t: f64) -> (BodyWrench, [f64; 2], Vector8) {
        let external = self.external_at(t);
        let f = self.input.actuators_at(t).unwrap_or_else(Inputs::zeros);
        let wrench = self.mixer.wrench(&Vector4::new(f[0], f[1], f[2], f[3]));
        (wrench, [f[4], f[5]], external)
    }

    /// Whether [`Plant::wrench_at`] changes within the interval (lagged rotors, or forces
    /// that vary in time); if not, one call gives it for the whole interval.
    #[inline]
    pub(crate) fn wrench_varies(&self) -> bool {
        self.varying.is_some() || matches!(self.input, PlantInput::Lagged { .. })
    }

    /// The arguments of the forward dynamics at `(t, x)` in the actuators' modes.
    #[inline]
    pub(crate) fn wrench_input(&self, t: f64, x: &PlantState) -> WrenchInput {
        let (xi, xi_dot) = split(x);
        let (wrench, tau, external) = self.wrench_at(t);
        WrenchInput {
            xi,
            xi_dot,
            wrench,
            tau,
            external,
        }
    }

    /// Records that an evaluation at a finite state met a singular mass matrix.
    #[inline]
    pub(crate) fn set_singular(&self) {
        self.singular.set(true);
    }

    /// The derivative at `x` from the accelerations `acc` (NaN, and the flag set, where the
    /// mass matrix was singular at a finite state).
    #[inline]
    pub(crate) fn derivative_from(
        &self,
        x: &PlantState,
        xi_dot: &Vector8,
        acc: Result<Vector8, SingularMassMatrix>,
    ) -> PlantState {
        let acc = acc.unwrap_or_else(|_| {
            // A state that is not finite is reported as such, not as a singular matrix.
            if x.iter().all(|v| v.is_finite()) {
                self.set_singular();
            }
            Vector8::from_element(f64::NAN)
        });
        join(xi_dot, &acc)
    }
}

impl OdeSystem<16> for Plant<'_> {
    #[inline]
    fn derivative(&self, t: f64, x: &PlantState) -> PlantState {
        match &self.input {
            PlantInput::Generalized(u) => {
                let (xi, xi_dot) = split(x);
                let external = self.external_at(t);
                let acc = self.model.forward_dynamics(&xi, &xi_dot, &(u + external));
                self.derivative_from(x, &xi_dot, acc)
            }
            _ => {
                let w = self.wrench_input(t, x);
                let acc = self.model.forward_dynamics_wrench(
                    &w.xi,
                    &w.xi_dot,
                    &w.wrench,
                    w.tau,
                    &w.external,
                );
                self.derivative_from(x, &w.xi_dot, acc)
            }
        }
    }
}
