//! The record of one closed-loop run: one row per control period.

use uam_control::ControlOutput;
use uam_model::{Inputs, Vector8};

/// Time series of a run, column by column (structure of arrays), one entry per control
/// instant `t_k = k T_s`. A 60 s run at `T_s = 10 ms` holds 6001 rows, about 3.5 MB.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Time (s).
    pub t: Vec<f64>,
    /// Generalized coordinates `xi` of the plant (m, rad).
    pub xi: Vec<[f64; 8]>,
    /// Their rates `xi_dot` (m/s, rad/s).
    pub xi_dot: Vec<[f64; 8]>,
    /// The reference the controller tracked, `xi_d` (m, rad): in the `rotors` mode roll and
    /// pitch are the filtered tilt set-points.
    pub reference: Vec<[f64; 8]>,
    /// Tracking errors `e = xi - xi_d` as the controller saw them (m, rad).
    pub error: Vec<[f64; 8]>,
    /// Sliding variables `S`, \[P\] eq. (5).
    pub sliding: Vec<[f64; 8]>,
    /// Commanded rotor thrusts (N) and joint torques (N m).
    pub actuators: Vec<[f64; 6]>,
    /// Generalized force `U` applied to the plant (N, N m).
    pub generalized_force: Vec<[f64; 8]>,
    /// Square-root gains `beta` (adapted, for ANTSTW).
    pub beta: Vec<[f64; 8]>,
    /// Integral gains `alpha` (adapted, for ANTSTW).
    pub alpha: Vec<[f64; 8]>,
    /// Whether any actuator was at its limit.
    pub saturated: Vec<bool>,
    /// Payload mass in force (kg).
    pub payload: Vec<f64>,
}

fn arr8(v: &Vector8) -> [f64; 8] {
    let mut a = [0.0; 8];
    a.copy_from_slice(v.as_slice());
    a
}

fn arr6(v: &Inputs) -> [f64; 6] {
    let mut a = [0.0; 6];
    a.copy_from_slice(v.as_slice());
    a
}

impl Trace {
    /// An empty trace with room for `n` rows.
    pub fn with_capacity(n: usize) -> Trace {
        Trace {
            t: Vec::with_capacity(n),
            xi: Vec::with_capacity(n),
            xi_dot: Vec::with_capacity(n),
            reference: Vec::with_capacity(n),
            error: Vec::with_capacity(n),
            sliding: Vec::with_capacity(n),
            actuators: Vec::with_capacity(n),
            generalized_force: Vec::with_capacity(n),
            beta: Vec::with_capacity(n),
            alpha: Vec::with_capacity(n),
            saturated: Vec::with_capacity(n),
            payload: Vec::with_capacity(n),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Appends one control instant.
    pub fn push(
        &mut self,
        t: f64,
        xi: &Vector8,
        xi_dot: &Vector8,
        out: &ControlOutput,
        payload: f64,
    ) {
        self.t.push(t);
        self.xi.push(arr8(xi));
        self.xi_dot.push(arr8(xi_dot));
        self.reference.push(arr8(&out.reference));
        self.error.push(arr8(&out.error));
        self.sliding.push(arr8(&out.sliding));
        self.actuators.push(arr6(&out.actuators));
        self.generalized_force.push(arr8(&out.generalized_force));
        self.beta.push(arr8(&out.beta));
        self.alpha.push(arr8(&out.alpha));
        self.saturated.push(out.saturated);
        self.payload.push(payload);
    }

    /// Bytes held by the trace's columns.
    pub fn heap_bytes(&self) -> usize {
        let n = self.t.capacity();
        n * (8 + 8 * 8 * 8 + 6 * 8 + 1 + 8)
    }

    /// The true tracking errors `xi - xi_d` per row (m, rad): the plant's state against the
    /// reference the controller tracked. Equal to `error` when the controller sees the true
    /// state; with measurement noise or bias, `error` is what it saw.
    pub fn true_error(&self) -> Vec<[f64; 8]> {
        self.xi
            .iter()
            .zip(&self.reference)
            .map(|(x, r)| std::array::from_fn(|i| x[i] - r[i]))
            .collect()
    }

    /// One column of an 8-channel field as a vector.
    pub fn channel(rows: &[[f64; 8]], i: usize) -> Vec<f64> {
        rows.iter().map(|r| r[i]).collect()
    }
}
