//! `uam.RobotSimulation`: any robot flown open loop from Python, classic RK4 on
//! `[xi, xi_dot]` over the general model (`uam_model::robot::RobotModel`), inputs held over
//! each step.
//!
//! The plant and the integrator are `uam-sim`'s (`RobotPlant`, `rk4_step`), as the open-loop
//! replay of any robot uses them. No thrust or torque limits, no rotor lag: the
//! inputs are applied as given (as `uam replay` applies them).

use crate::arrays::to_python;
use crate::robot::{input_error, robot_model, PyRobot};
use pyo3::prelude::*;
use std::sync::Mutex;
use uam_model::robot::RobotModel;
use uam_sim::integrate::rk4_step;
use uam_sim::robot_plant::{RobotPlant, RobotState};

/// The state of a simulation: time and `[xi, xi_dot]`.
struct SimState {
    t: f64,
    x: Vec<f64>,
    steps: u64,
}

/// Open-loop flight of a robot: `RobotSimulation(robot, dt=0.001, payload=0.0, xi=None,
/// xi_dot=None)`; `step(...)` holds the inputs (rotor thrusts and joint torques, or a
/// generalized force `u`) over a duration; `run(inputs, steps_per_row)` replays a table of
/// inputs. The integrator is RK4 at `dt`.
#[pyclass(frozen, name = "RobotSimulation", module = "uam")]
pub struct PyRobotSimulation {
    model: RobotModel,
    dt: f64,
    state: Mutex<SimState>,
}

/// What is held over a step: rotor thrusts (N), joint torques (N m or N) and external
/// generalized forces (one per coordinate); a generalized force `u` given directly is held as
/// external forces with no thrust and no torque.
struct Held {
    thrusts: Vec<f64>,
    torques: Vec<f64>,
    external: Vec<f64>,
}

impl PyRobotSimulation {
    /// Steps `count` times with `f` held; an error names the step where the state stopped
    /// being finite or the mass matrix singular.
    fn advance(&self, st: &mut SimState, f: &Held, count: u64) -> PyResult<()> {
        let plant = RobotPlant::new(&self.model, &f.thrusts, &f.torques).with_external(&f.external);
        let n = st.x.len();
        let mut x = RobotState::zeros();
        x.as_mut_slice()[..n].copy_from_slice(&st.x);
        for _ in 0..count {
            x = rk4_step(&plant, st.t, &x, self.dt);
            st.steps += 1;
            st.t = st.steps as f64 * self.dt;
            st.x.copy_from_slice(&x.as_slice()[..n]);
            if plant.met_singular_mass_matrix() || !st.x.iter().all(|a| a.is_finite()) {
                return Err(input_error(format!(
                    "RobotSimulation: the state is no longer finite (or the mass matrix not \
                     positive definite) at t = {} s",
                    st.t
                )));
            }
        }
        Ok(())
    }

    fn read_state(&self, name: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
        let d = self.model.dof();
        match v {
            None => Ok(vec![0.0; d]),
            Some(a) => {
                let r = crate::robot::rows(name, a, d)?;
                if r.batch.is_some() || !r.row(0).iter().all(|x| x.is_finite()) {
                    return Err(input_error(format!(
                        "{name} must be one finite state of shape ({d},)"
                    )));
                }
                Ok(r.row(0).to_vec())
            }
        }
    }

    fn one_row(
        &self,
        name: &str,
        v: Option<&Bound<'_, PyAny>>,
        width: usize,
    ) -> PyResult<Vec<f64>> {
        match v {
            None => Ok(vec![0.0; width]),
            Some(a) => {
                let r = crate::robot::rows(name, a, width)?;
                if r.batch.is_some() || !r.row(0).iter().all(|x| x.is_finite()) {
                    return Err(input_error(format!(
                        "{name} must be {width} finite numbers, shape ({width},)"
                    )));
                }
                Ok(r.row(0).to_vec())
            }
        }
    }

    /// The number of steps of `duration` (a positive multiple of `dt`).
    fn steps_of(&self, duration: Option<f64>) -> PyResult<u64> {
        let Some(t) = duration else { return Ok(1) };
        let k = (t / self.dt).round();
        if !(t.is_finite() && t > 0.0 && k >= 1.0 && (k * self.dt - t).abs() <= 1e-9 * t.max(1.0)) {
            return Err(input_error(format!(
                "duration = {t}: must be a positive multiple of dt = {} s",
                self.dt
            )));
        }
        Ok(k as u64)
    }
}

#[pymethods]
impl PyRobotSimulation {
    /// A simulation of `robot` with RK4 at `dt` (s), a `payload` (kg) at the end effector,
    /// from `xi`, `xi_dot` (default: rest at the origin) at t = 0.
    #[new]
    #[pyo3(signature = (robot, dt = 0.001, payload = 0.0, xi = None, xi_dot = None))]
    fn new(
        robot: PyRef<'_, PyRobot>,
        dt: f64,
        payload: f64,
        xi: Option<&Bound<'_, PyAny>>,
        xi_dot: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyRobotSimulation> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(input_error(format!(
                "dt = {dt}: must be a finite number > 0 (s)"
            )));
        }
        if !(payload.is_finite() && payload >= 0.0) {
            return Err(input_error(format!(
                "payload = {payload}: must be a finite number >= 0 (kg)"
            )));
        }
        let model = robot_model(&robot, payload)?;
        let mut sim = PyRobotSimulation {
            model,
            dt,
            state: Mutex::new(SimState {
                t: 0.0,
                x: Vec::new(),
                steps: 0,
            }),
        };
        let mut x = sim.read_state("xi", xi)?;
        x.extend(sim.read_state("xi_dot", xi_dot)?);
        sim.state = Mutex::new(SimState {
            t: 0.0,
            x,
            steps: 0,
        });
        Ok(sim)
    }

    /// The step of the integrator (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// Time (s).
    #[getter]
    fn t(&self) -> f64 {
        self.lock().t
    }

    /// The coordinates `xi`, shape `(6 + n,)`.
    #[getter]
    fn xi<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = self.model.dof();
        let x = self.lock().x[..d].to_vec();
        to_python(py, None, &[d], x)
    }

    /// Their rates `xi_dot`, shape `(6 + n,)`.
    #[getter]
    fn xi_dot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = self.model.dof();
        let x = self.lock().x[d..].to_vec();
        to_python(py, None, &[d], x)
    }

    /// Holds rotor `thrusts` (m, N) and joint `torques` (n, N m), or a generalized force `u`
    /// (6 + n), plus `external` (6 + n), over `duration` (s, a multiple of dt; default one
    /// step). Returns `(xi, xi_dot)` at the end.
    #[pyo3(signature = (thrusts = None, torques = None, duration = None, u = None, external = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        thrusts: Option<&Bound<'py, PyAny>>,
        torques: Option<&Bound<'py, PyAny>>,
        duration: Option<f64>,
        u: Option<&Bound<'py, PyAny>>,
        external: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let d = self.model.dof();
        let count = self.steps_of(duration)?;
        let force = if let Some(u) = u {
            if thrusts.is_some() || torques.is_some() {
                return Err(input_error(
                    "step: give either the actuators (thrusts, torques) or a generalized force u, not both",
                ));
            }
            let mut g = self.one_row("u", Some(u), d)?;
            for (a, e) in g.iter_mut().zip(self.one_row("external", external, d)?) {
                *a += e;
            }
            Held {
                thrusts: vec![0.0; self.model.n_rotors()],
                torques: vec![0.0; self.model.n_joints()],
                external: g,
            }
        } else {
            Held {
                thrusts: self.one_row("thrusts", thrusts, self.model.n_rotors())?,
                torques: self.one_row("torques", torques, self.model.n_joints())?,
                external: self.one_row("external", external, d)?,
            }
        };
        let x = py.detach(|| {
            let mut st = self.lock();
            self.advance(&mut st, &force, count).map(|_| st.x.clone())
        })?;
        Ok((
            to_python(py, None, &[d], x[..d].to_vec())?,
            to_python(py, None, &[d], x[d..].to_vec())?,
        ))
    }

    /// Replays a table of inputs: row k (`[u_1 .. u_m, tau_1 .. tau_n]`) held over
    /// `steps_per_row` steps. Returns the states `[xi, xi_dot]` after each row, shape
    /// `(K, 2 (6 + n))`.
    #[pyo3(signature = (inputs, steps_per_row = 1))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        steps_per_row: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (m, n, d) = (
            self.model.n_rotors(),
            self.model.n_joints(),
            self.model.dof(),
        );
        let rows = crate::robot::rows("inputs", inputs, m + n)?;
        let k = rows.batch.unwrap_or(1);
        if steps_per_row == 0 {
            return Err(input_error("steps_per_row must be at least 1"));
        }
        if let Some(bad) = (0..k).find(|&i| !rows.row(i).iter().all(|a| a.is_finite())) {
            return Err(input_error(format!("inputs: row {bad} is not finite")));
        }
        let out = py.detach(|| -> PyResult<Vec<f64>> {
            let mut st = self.lock();
            let mut out = Vec::with_capacity(k * 2 * d);
            for i in 0..k {
                let r = rows.row(i);
                let f = Held {
                    thrusts: r[..m].to_vec(),
                    torques: r[m..].to_vec(),
                    external: vec![0.0; d],
                };
                self.advance(&mut st, &f, steps_per_row)?;
                out.extend_from_slice(&st.x);
            }
            Ok(out)
        })?;
        to_python(py, Some(k), &[2 * d], out)
    }

    fn __repr__(&self) -> String {
        format!(
            "RobotSimulation(robot={:?}, dt={}, t={})",
            self.model.description().name,
            self.dt,
            self.lock().t
        )
    }
}

impl PyRobotSimulation {
    fn lock(&self) -> std::sync::MutexGuard<'_, SimState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}
