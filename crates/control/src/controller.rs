//! A model-based controller: one [`Law`], the nominal [`Model`] and the shared
//! [`Allocation`].

use crate::allocation::Allocation;
use crate::law::Law;
use crate::{ControlOutput, Controller, ReferenceSample};
use uam_model::{DynamicsTerms, Model, Vector8};

/// A law with its nominal model and actuation: what [`crate::build_controller`] returns.
///
/// The nominal model is built from the nominal parameters without payload: the controller
/// does not know the payload of \[P\] section 4.2, so the mismatch is real.
#[derive(Debug, Clone)]
pub struct ModelController<L: Law> {
    name: String,
    model: Model,
    law: L,
    allocation: Allocation,
}

impl<L: Law> ModelController<L> {
    /// A controller named `name` running `law` through `allocation` with the nominal `model`.
    pub fn new(name: &str, model: Model, law: L, allocation: Allocation) -> ModelController<L> {
        ModelController {
            name: name.to_string(),
            model,
            law,
            allocation,
        }
    }

    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The nominal model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The actuation path.
    pub fn allocation(&self) -> &Allocation {
        &self.allocation
    }
}

impl<L: Law> Controller for ModelController<L> {
    fn name(&self) -> &str {
        &self.name
    }

    #[inline]
    fn update(
        &mut self,
        _t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
    ) -> ControlOutput {
        self.allocation
            .step(&mut self.law, &self.model, xi, xi_dot, reference)
    }

    fn reset(&mut self) {
        self.law.reset();
        self.allocation.reset();
    }

    fn nominal_model(&self) -> Option<&Model> {
        Some(&self.model)
    }

    #[inline]
    fn update_with_terms(
        &mut self,
        _t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
        terms: &DynamicsTerms,
    ) -> ControlOutput {
        self.allocation
            .step_with_terms(&mut self.law, terms, xi, xi_dot, reference)
    }
}
