//! The record of one closed-loop run of any robot: one row per control period, a column per
//! channel (`x, y, z, phi, theta, psi`, then the joints' names), per rotor and per joint.

use uam_control::RobotControlOutput;

/// Time series of a run of a robot of `d = 6 + n` coordinates, `m` rotors and `n` joints,
/// field by field, each field's rows packed one after the other (row `k` of a field of
/// width `w` is `field[k w .. (k + 1) w]`; see [`RobotTrace::row`]). Reserved whole when the
/// run starts: no allocation while it runs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RobotTrace {
    /// The channel names, `6 + n` (`x` ... `psi`, then the joints' names).
    pub channels: Vec<String>,
    /// Number of rotors `m`.
    pub rotors: usize,
    /// Time (s).
    pub t: Vec<f64>,
    /// The plant's coordinates `xi` (m, rad), `6 + n` per row.
    pub xi: Vec<f64>,
    /// Their rates `xi_dot` (m/s, rad/s).
    pub xi_dot: Vec<f64>,
    /// The reference the controller tracked, `xi_d` (m, rad).
    pub reference: Vec<f64>,
    /// The errors `e = xi - xi_d` as the controller saw them (m, rad).
    pub error: Vec<f64>,
    /// Sliding variables `S` (zeros for laws without them).
    pub sliding: Vec<f64>,
    /// The generalized force `U` (N, N m).
    pub generalized_force: Vec<f64>,
    /// Square-root gains `beta`.
    pub beta: Vec<f64>,
    /// Integral gains `alpha`.
    pub alpha: Vec<f64>,
    /// Commanded rotor thrusts (N), `m` per row.
    pub thrusts: Vec<f64>,
    /// Commanded joint torques (N m, or N for prismatic joints), `n` per row.
    pub torques: Vec<f64>,
    /// Whether any actuator was at its limit (the controller's or the plant's).
    pub saturated: Vec<bool>,
    /// Payload mass in force (kg).
    pub payload: Vec<f64>,
}

impl RobotTrace {
    /// An empty trace of the channels `channels` and `rotors` rotors, with room for `rows`.
    pub fn with_capacity(channels: Vec<String>, rotors: usize, rows: usize) -> RobotTrace {
        let d = channels.len();
        let n = d.saturating_sub(6);
        let wide = || Vec::with_capacity(rows * d);
        RobotTrace {
            channels,
            rotors,
            t: Vec::with_capacity(rows),
            xi: wide(),
            xi_dot: wide(),
            reference: wide(),
            error: wide(),
            sliding: wide(),
            generalized_force: wide(),
            beta: wide(),
            alpha: wide(),
            thrusts: Vec::with_capacity(rows * rotors),
            torques: Vec::with_capacity(rows * n),
            saturated: Vec::with_capacity(rows),
            payload: Vec::with_capacity(rows),
        }
    }

    /// Number of coordinates `6 + n`.
    pub fn dof(&self) -> usize {
        self.channels.len()
    }

    /// Number of joints `n`.
    pub fn joints(&self) -> usize {
        self.dof().saturating_sub(6)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Row `k` of `field`, a field of this trace (`xi`, `reference`, `thrusts`, ...): its
    /// width is the field's length over the number of rows.
    pub fn row<'a>(&self, field: &'a [f64], k: usize) -> &'a [f64] {
        let w = field.len().checked_div(self.len()).unwrap_or(0);
        &field[k * w..(k + 1) * w]
    }

    /// Column `i` of `field` (a field of this trace) as a vector.
    pub fn column(&self, field: &[f64], i: usize) -> Vec<f64> {
        let w = field.len().checked_div(self.len()).unwrap_or(0);
        field.iter().skip(i).step_by(w.max(1)).copied().collect()
    }

    /// The true error `xi - xi_d` of channel `i` at every row (m, rad): the plant's state
    /// against the reference the controller tracked.
    pub fn true_error(&self, i: usize) -> Vec<f64> {
        let d = self.dof();
        (0..self.len())
            .map(|k| self.xi[k * d + i] - self.reference[k * d + i])
            .collect()
    }

    /// The names of the inputs: `u1 ... um`, then `tau_<joint>` per joint.
    pub fn input_names(&self) -> Vec<String> {
        let mut names: Vec<String> = (1..=self.rotors).map(|k| format!("u{k}")).collect();
        names.extend(self.channels[6..].iter().map(|j| format!("tau_{j}")));
        names
    }

    /// Input `j` (a thrust for `j < m`, then a torque) at row `k`.
    pub fn input(&self, k: usize, j: usize) -> f64 {
        let (m, n) = (self.rotors, self.joints());
        if j < m {
            self.thrusts[k * m + j]
        } else {
            self.torques[k * n + j - m]
        }
    }

    /// Input `j` ([`RobotTrace::input`]) at every row into `col` (of length at most the
    /// number of rows).
    pub fn input_column(&self, j: usize, col: &mut [f64]) {
        let (m, n) = (self.rotors, self.joints());
        let (field, w, i) = if j < m {
            (&self.thrusts, m, j)
        } else {
            (&self.torques, n, j - m)
        };
        for (c, row) in col.iter_mut().zip(field.chunks_exact(w)) {
            *c = row[i];
        }
    }

    /// Appends one control instant: the state, what the controller output, the actuators
    /// it commanded, whether an actuator was at a limit and the payload in force.
    pub fn push(
        &mut self,
        t: f64,
        (xi, xi_dot): (&[f64], &[f64]),
        out: &RobotControlOutput,
        saturated: bool,
        payload: f64,
    ) {
        self.t.push(t);
        self.xi.extend_from_slice(xi);
        self.xi_dot.extend_from_slice(xi_dot);
        self.reference.extend_from_slice(&out.reference);
        self.error.extend_from_slice(&out.error);
        self.sliding.extend_from_slice(&out.sliding);
        self.generalized_force
            .extend_from_slice(&out.generalized_force);
        self.beta.extend_from_slice(&out.beta);
        self.alpha.extend_from_slice(&out.alpha);
        self.thrusts.extend_from_slice(out.actuators.thrusts());
        self.torques.extend_from_slice(out.actuators.torques());
        self.saturated.push(saturated);
        self.payload.push(payload);
    }
}
