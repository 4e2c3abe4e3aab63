//! The general model of any robot ([`RobotModel`]) as a first-order system, with the rotor
//! thrusts and joint torques held over an interval: the plant of an open-loop replay on any
//! robot.

use crate::integrate::{IntegrationError, Integrator, IntegratorKind, OdeSystem};
use nalgebra::SVector;
use std::cell::Cell;
use uam_model::robot::{RobotModel, Wrench, MAX_DOF, MAX_JOINTS};

/// Capacity of a [`RobotState`]: `2 MAX_DOF`.
pub const ROBOT_STATE_CAPACITY: usize = 2 * MAX_DOF;

/// The state of a robot of `d = 6 + n` coordinates: `[xi (d); xi_dot (d)]` packed in the
/// first `2 d` entries (m, rad; m/s, rad/s), the rest zero. **Choice:** one fixed size for
/// every robot, so that the integrators (generic over a fixed size) and the replay work on
/// the stack for any robot; the unused entries stay zero (their derivative is zero).
pub type RobotState = SVector<f64, ROBOT_STATE_CAPACITY>;

/// A robot driven by constant rotor thrusts and joint torques over an interval.
#[derive(Debug, Clone)]
pub struct RobotPlant<'a> {
    model: &'a RobotModel,
    wrench: Wrench,
    tau: [f64; MAX_JOINTS],
    /// External generalized forces `U_ext` (N, N m; the first `6 + n` entries).
    external: [f64; MAX_DOF],
    /// Set when an evaluation met a mass matrix that is not positive definite at a finite
    /// state (the derivative is then NaN, which ends the integration).
    singular: Cell<bool>,
}

impl<'a> RobotPlant<'a> {
    /// The plant of `model` under rotor thrusts `thrusts` (N, one per rotor) and joint torques
    /// `torques` (N m or N, one per joint).
    ///
    /// # Panics
    /// If the lengths are not the model's numbers of rotors and joints.
    pub fn new(model: &'a RobotModel, thrusts: &[f64], torques: &[f64]) -> RobotPlant<'a> {
        assert_eq!(torques.len(), model.n_joints(), "one torque per joint");
        let mut tau = [0.0; MAX_JOINTS];
        tau[..torques.len()].copy_from_slice(torques);
        RobotPlant {
            model,
            wrench: model.rotor_wrench(thrusts),
            tau,
            external: [0.0; MAX_DOF],
            singular: Cell::new(false),
        }
    }

    /// The plant of `model` under the rotor wrench `wrench` (N, N m, in B), the joint
    /// torques `tau` (the first `n` entries) and the external generalized forces `external`
    /// (the first `6 + n` entries): what [`RobotPlant::new`] and
    /// [`RobotPlant::with_external`] hold, from those numbers themselves.
    pub(crate) fn from_parts(
        model: &'a RobotModel,
        wrench: Wrench,
        tau: &[f64; MAX_JOINTS],
        external: &[f64; MAX_DOF],
    ) -> RobotPlant<'a> {
        RobotPlant {
            model,
            wrench,
            tau: *tau,
            external: *external,
            singular: Cell::new(false),
        }
    }

    /// The same plant with external generalized forces `external` (N, N m, one per
    /// coordinate) held too. A generalized force `U` applied directly is this with no thrust
    /// and no torque.
    ///
    /// # Panics
    /// If `external` is not of the model's `6 + n` entries.
    pub fn with_external(mut self, external: &[f64]) -> RobotPlant<'a> {
        assert_eq!(external.len(), self.model.dof(), "one force per coordinate");
        self.external[..external.len()].copy_from_slice(external);
        self
    }

    /// Whether an evaluation met a singular mass matrix.
    pub fn met_singular_mass_matrix(&self) -> bool {
        self.singular.get()
    }

    /// The model, the rotor wrench, the joint torques (`n`) and the external forces
    /// (`6 + n`) held: the arguments of the forward dynamics of
    /// [`RobotOde::derivative_into`], for loops that evaluate several plants together.
    #[inline]
    pub(crate) fn held(&self) -> (&'a RobotModel, &Wrench, &[f64], &[f64]) {
        let (n, d) = (self.model.n_joints(), self.model.dof());
        (
            self.model,
            &self.wrench,
            &self.tau[..n],
            &self.external[..d],
        )
    }
}

/// A robot's first-order system on the packed entries of its state: `[xi; xi_dot]` of
/// `2 d` entries (`d = 6 + n`), without the zero padding of a [`RobotState`]. What the
/// robot's RK4 ([`advance_robot`]) steps in place.
pub trait RobotOde {
    /// The number of coordinates `d = 6 + n`.
    fn dof(&self) -> usize;

    /// Writes `f(t, x)` into `out` (both `2 d` entries: m/s, rad/s; m/s^2, rad/s^2).
    fn derivative_into(&self, t: f64, x: &[f64], out: &mut [f64]);

    /// [`RobotOde::derivative_into`] on `S = 2 d` entries known when compiled (the copy
    /// of [`advance_robot`] for this `d`), where a system can copy by fixed lengths.
    #[inline]
    fn derivative_packed<const S: usize>(&self, t: f64, x: &[f64; S], out: &mut [f64; S]) {
        self.derivative_into(t, x, out);
    }
}

/// `f(t, x)` of `sys` as a padded [`RobotState`] (the unused entries zero): the generic
/// integrators' view of a [`RobotOde`].
#[inline]
pub fn padded_derivative<P: RobotOde + ?Sized>(sys: &P, t: f64, x: &RobotState) -> RobotState {
    let s = 2 * sys.dof();
    let mut out = RobotState::zeros();
    sys.derivative_into(t, &x.as_slice()[..s], &mut out.as_mut_slice()[..s]);
    out
}

impl RobotPlant<'_> {
    /// `f(t, x)` into `out` (`2 d` entries each) with `d = out.len() / 2`: the rates
    /// `xi_dot`, then the forward dynamics' accelerations (NaN where the mass matrix is
    /// singular, which is recorded). Inlined into each caller, so that with a length known
    /// when compiled the copies are fixed-size moves.
    #[inline(always)]
    fn derivative_of(&self, x: &[f64], out: &mut [f64]) {
        let d = out.len() / 2;
        debug_assert_eq!(d, self.model.dof());
        let n = self.model.n_joints();
        let (xi, xi_dot) = x.split_at(d);
        let (out_rate, out_acc) = out.split_at_mut(d);
        out_rate.copy_from_slice(xi_dot);
        let acc = self.model.forward_dynamics_wrench_into(
            xi,
            xi_dot,
            &self.wrench,
            &self.tau[..n],
            &self.external[..d],
            out_acc,
        );
        if acc.is_err() {
            self.failed_at(x, out_acc);
        }
    }

    /// What an evaluation at `x` whose forward dynamics failed leaves: NaN accelerations
    /// `acc`, and a singular mass matrix recorded if `x` is finite (a state that is not
    /// finite is reported as such, not as a singular matrix).
    #[inline]
    pub(crate) fn failed_at(&self, x: &[f64], acc: &mut [f64]) {
        if x.iter().all(|v| v.is_finite()) {
            self.singular.set(true);
        }
        acc.fill(f64::NAN);
    }
}

impl RobotOde for RobotPlant<'_> {
    #[inline]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    #[inline]
    fn derivative_into(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        assert_eq!(out.len(), 2 * self.model.dof(), "2 d entries");
        self.derivative_of(&x[..out.len()], out);
    }

    #[inline]
    fn derivative_packed<const S: usize>(&self, _t: f64, x: &[f64; S], out: &mut [f64; S]) {
        assert_eq!(S, 2 * self.model.dof(), "2 d entries");
        self.derivative_of(x, out);
    }
}

impl OdeSystem<ROBOT_STATE_CAPACITY> for RobotPlant<'_> {
    fn derivative(&self, t: f64, x: &RobotState) -> RobotState {
        padded_derivative(self, t, x)
    }
}

/// [`Integrator::advance`] of `sys` from `(t0, x0)` to `t1` (s) for a robot: with RK4, the
/// classic stages over the packed `2 d` entries in place, each entry by
/// the operations of [`crate::integrate::rk4_step`] in its order (the same state to the
/// bit), the steps and their count as `advance` takes them; Dormand-Prince by `advance`.
///
/// **Choice:** the packed length is a constant of each copy (one per `d`, dispatched once
/// per call), so that the stage combinations are straight-line code over exactly the
/// robot's entries: neither the padding of [`RobotState`] nor a call to `memcpy` per copy.
pub fn advance_robot<P>(
    integ: &mut Integrator,
    sys: &P,
    t0: f64,
    x0: &RobotState,
    t1: f64,
) -> Result<RobotState, IntegrationError>
where
    P: RobotOde + OdeSystem<ROBOT_STATE_CAPACITY>,
{
    let IntegratorKind::Rk4 { step } = integ.kind() else {
        return integ.advance(sys, t0, x0, t1, |_, _| {});
    };
    let mut x = *x0;
    macro_rules! by_dof {
        ($($d:literal)*) => {
            match sys.dof() {
                $($d => {
                    let packed: &mut [f64; 2 * $d] =
                        (&mut x.as_mut_slice()[..2 * $d]).try_into().expect("2 d entries");
                    advance_packed(integ, sys, step, (t0, t1), packed)
                })*
                d => unreachable!("{d} coordinates: 6 + at most {MAX_JOINTS} joints"),
            }
        };
    }
    by_dof!(6 7 8 9 10 11 12 13 14 15 16 17 18)?;
    Ok(x)
}

/// The loop of fixed-step RK4 of `step` (s) over `[t0, t1]` on the packed state `x` of `S`
/// entries: the steps of `Integrator::advance` (the last one shortened to land on `t1`, a
/// remainder below `1e-9 step` absorbed), counted in `integ`; a non-finite state is an
/// error at the time it is reached.
#[inline]
fn advance_packed<P: RobotOde, const S: usize>(
    integ: &mut Integrator,
    sys: &P,
    step: f64,
    (t0, t1): (f64, f64),
    x: &mut [f64; S],
) -> Result<(), IntegrationError> {
    let mut stages = Stages::<S>::new();
    let mut t = t0;
    while t1 - t > 1e-9 * step {
        let h = if t1 - t < step * (1.0 + 1e-9) {
            t1 - t
        } else {
            step
        };
        let finite = rk4_packed(sys, t, x, h, &mut stages);
        integ.count_rk4_steps(1);
        t = if t1 - (t + h) <= 1e-9 * step {
            t1
        } else {
            t + h
        };
        if !finite {
            return Err(IntegrationError::NonFinite { t });
        }
    }
    Ok(())
}

/// The storage of one RK4 step of `S` entries: a stage's state, its derivative and the
/// running sum `k1 + 2 k2 + 2 k3`.
struct Stages<const S: usize> {
    state: [f64; S],
    rate: [f64; S],
    sum: [f64; S],
}

impl<const S: usize> Stages<S> {
    fn new() -> Stages<S> {
        Stages {
            state: [0.0; S],
            rate: [0.0; S],
            sum: [0.0; S],
        }
    }
}

/// One classic RK4 step of size `h` (s) from `(t, x)`, `x` replaced by the new state:
/// entry by entry `x + k1 h/2`, `x + k2 h/2`, `x + k3 h`, then
/// `x + (((k1 + 2 k2) + 2 k3) + k4) (h / 6)`, the operations of
/// [`crate::integrate::rk4_step`] in its order. Returns whether the new state is finite
/// (the sum of `0 x_i` is zero exactly then: NaN for an infinite or NaN entry).
#[inline]
fn rk4_packed<P: RobotOde, const S: usize>(
    sys: &P,
    t: f64,
    x: &mut [f64; S],
    h: f64,
    st: &mut Stages<S>,
) -> bool {
    let half = 0.5 * h;
    sys.derivative_packed(t, x, &mut st.rate);
    for i in 0..S {
        st.state[i] = x[i] + st.rate[i] * half;
        st.sum[i] = st.rate[i];
    }
    sys.derivative_packed(t + 0.5 * h, &st.state, &mut st.rate);
    for i in 0..S {
        st.state[i] = x[i] + st.rate[i] * half;
        st.sum[i] += st.rate[i] * 2.0;
    }
    sys.derivative_packed(t + 0.5 * h, &st.state, &mut st.rate);
    for i in 0..S {
        st.state[i] = x[i] + st.rate[i] * h;
        st.sum[i] += st.rate[i] * 2.0;
    }
    sys.derivative_packed(t + h, &st.state, &mut st.rate);
    let sixth = h / 6.0;
    let mut nan = 0.0;
    for i in 0..S {
        x[i] += (st.sum[i] + st.rate[i]) * sixth;
        nan += x[i] * 0.0;
    }
    nan == 0.0
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use uam_model::robot::RobotDescription;
    use uam_model::Params;

    /// \[P\]'s robot with `extra` more links and joints, each a copy of its last ones hung
    /// from the one before: robots of `8 + extra` coordinates.
    pub(crate) fn chain(extra: usize) -> RobotModel {
        let mut desc = RobotDescription::paper(&Params::default());
        for k in 0..extra {
            let mut link = desc.links.last().expect("links").clone();
            link.name = format!("extra_{k}");
            let mut joint = desc.joints.last().expect("joints").clone();
            joint.name = format!("extra_joint_{k}");
            joint.parent = joint.child;
            joint.child = desc.links.len();
            desc.links.push(link);
            desc.joints.push(joint);
        }
        RobotModel::new(&desc).expect("a valid chain")
    }

    /// A state away from rest (m, rad; m/s, rad/s), entries `i < 2 d` set.
    pub(crate) fn moving_state(d: usize) -> RobotState {
        let mut x = RobotState::zeros();
        for i in 0..2 * d {
            x[i] = 0.1 * (1.3 * i as f64 + 0.4).sin();
        }
        x
    }

    /// Hover-like thrusts (N) for `model`, unequal so that the base turns.
    pub(crate) fn thrusts(model: &RobotModel) -> Vec<f64> {
        let m = model.n_rotors();
        let each = model.total_mass() * 9.81 / m as f64;
        (0..m).map(|k| each * (1.0 + 0.05 * k as f64)).collect()
    }

    #[test]
    fn the_robots_rk4_is_the_generic_rk4_to_the_bit() {
        for extra in [0, 3, 10] {
            let model = chain(extra);
            let d = model.dof();
            let tau: Vec<f64> = (0..model.n_joints()).map(|j| 0.01 * j as f64).collect();
            let plant = RobotPlant::new(&model, &thrusts(&model), &tau);
            let x0 = moving_state(d);
            // Whole steps, and a period that ends in a shortened step.
            for (t0, t1) in [(0.0, 0.01), (0.25, 0.2603)] {
                let kind = IntegratorKind::Rk4 { step: 1e-3 };
                let (mut fast, mut generic) = (Integrator::new(kind), Integrator::new(kind));
                let a = advance_robot(&mut fast, &plant, t0, &x0, t1).expect("finite");
                let b = generic
                    .advance(&plant, t0, &x0, t1, |_, _| {})
                    .expect("finite");
                assert_eq!(a, b, "d = {d}, [{t0}, {t1}]");
                assert_ne!(a, x0);
                assert_eq!(
                    (fast.steps(), fast.evaluations()),
                    (generic.steps(), generic.evaluations())
                );
                assert!(a.as_slice()[2 * d..].iter().all(|v| *v == 0.0));
            }
        }
    }

    #[test]
    fn the_robots_rk4_stops_where_the_generic_one_does() {
        let model = chain(1);
        let plant = RobotPlant::new(&model, &thrusts(&model), &[0.0; 3]);
        let mut x0 = moving_state(model.dof());
        x0[4] = f64::NAN;
        let kind = IntegratorKind::Rk4 { step: 1e-3 };
        let (mut fast, mut generic) = (Integrator::new(kind), Integrator::new(kind));
        let a = advance_robot(&mut fast, &plant, 0.0, &x0, 0.01);
        let b = generic.advance(&plant, 0.0, &x0, 0.01, |_, _| {});
        assert_eq!(a, Err(IntegrationError::NonFinite { t: 0.001 }));
        assert_eq!(a, b);
        assert_eq!(fast.evaluations(), generic.evaluations());
    }

    #[test]
    fn dormand_prince_goes_through_the_generic_integrator() {
        let model = chain(0);
        let plant = RobotPlant::new(&model, &thrusts(&model), &[0.0; 2]);
        let x0 = moving_state(model.dof());
        let kind = IntegratorKind::DormandPrince45 {
            rtol: 1e-9,
            atol: 1e-9,
            max_step: 1e-3,
        };
        let (mut fast, mut generic) = (Integrator::new(kind), Integrator::new(kind));
        let a = advance_robot(&mut fast, &plant, 0.0, &x0, 0.01).expect("finite");
        let b = generic
            .advance(&plant, 0.0, &x0, 0.01, |_, _| {})
            .expect("finite");
        assert_eq!(a, b);
        assert_eq!(fast.evaluations(), generic.evaluations());
    }
}
