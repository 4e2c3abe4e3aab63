//! From commanded accelerations to actuator commands (`control.md`, "Six inputs for eight
//! coordinates"): the one actuation path that every law goes through.
//!
//! A law gives a commanded acceleration `v_i` per channel ([`Law`]); [`Allocation::step`]
//! turns it into the generalized force `U = C xi_dot + G + B v` of \[P\] eq. (9) with the
//! controller's nominal model, and then, by the actuation mode:
//! - [`ActuationMode::Rotors`]: rotor thrusts and joint torques, the roll and pitch
//!   references coming from the translational law through the thrust direction;
//! - [`ActuationMode::Generalized`]: the 8-vector `U` as it is.

use crate::gains::SuperTwistingGains;
use crate::law::{ChannelCommand, Law};
use crate::{Command, ControlOutput, ReferenceSample};
use nalgebra::{SVector, Vector3, Vector4};
use uam_model::{idx, BodyWrench, DynamicsTerms, Inputs, Mixer, Model, Params, Vector8};

/// How the generalized force of the law reaches the plant (`control.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum ActuationMode {
    /// The physical mode: the controller outputs rotor thrusts and joint torques only; x and
    /// y are steered by tilting.
    #[default]
    Rotors,
    /// The idealized mode of \[P\]'s equations: the 8-vector `U` of eq. (9)/(16) is applied
    /// as it is, with the references `phi_d = theta_d = 0`.
    Generalized,
}

impl ActuationMode {
    /// `"rotors"` or `"generalized"`, as in the configuration files.
    pub fn as_str(&self) -> &'static str {
        match self {
            ActuationMode::Rotors => "rotors",
            ActuationMode::Generalized => "generalized",
        }
    }
}

/// Actuator limits (`model.md`, "Inputs").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorLimits {
    /// Lowest thrust of one rotor (N).
    pub thrust_min: f64,
    /// Highest thrust of one rotor (N).
    pub thrust_max: f64,
    /// Largest magnitude of each joint torque (N m).
    pub torque_limit: [f64; 2],
}

impl ActuatorLimits {
    /// The limits of a parameter set.
    pub fn new(p: &Params) -> ActuatorLimits {
        ActuatorLimits {
            thrust_min: p.rotors.thrust_min,
            thrust_max: p.rotors.thrust_max,
            torque_limit: p.joints.torque_limit,
        }
    }

    /// Whether every entry of `f` lies within the limits.
    pub fn contains(&self, f: &Inputs) -> bool {
        (0..4).all(|i| f[i] >= self.thrust_min && f[i] <= self.thrust_max)
            && (0..2).all(|j| f[4 + j].abs() <= self.torque_limit[j])
    }
}

/// A critically damped second-order command filter,
/// `x_ddot = omega_n^2 (u - x) - 2 omega_n x_dot`, with its set-point `u` held over each
/// period (zero-order hold) and discretized exactly: with `d = x - u`, `E = exp(-omega_n T)`,
/// `d(T) = E ((1 + omega_n T) d + T x_dot)`, `x_dot(T) = E (-omega_n^2 T d + (1 - omega_n T) x_dot)`.
///
/// It gives a smooth reference with its rate and acceleration, as in command-filtered
/// backstepping (Farrell, Polycarpou, Sharma, Dong, IEEE TAC 54(6) (2009) 1391-1395).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandFilter {
    omega_n: f64,
    /// `omega_n^2` (rad^2/s^2) and `2 omega_n` (rad/s), the gains of
    /// [`CommandFilter::acceleration`].
    omega_n_sq: f64,
    two_omega_n: f64,
    a: [[f64; 2]; 2],
    x: f64,
    x_dot: f64,
}

impl CommandFilter {
    /// A filter of natural frequency `omega_n` (rad/s) advanced by `period` (s), at rest at 0.
    pub fn new(omega_n: f64, period: f64) -> CommandFilter {
        let wt = omega_n * period;
        let e = (-wt).exp();
        CommandFilter {
            omega_n,
            omega_n_sq: omega_n * omega_n,
            two_omega_n: 2.0 * omega_n,
            a: [
                [e * (1.0 + wt), e * period],
                [-e * omega_n * omega_n * period, e * (1.0 - wt)],
            ],
            x: 0.0,
            x_dot: 0.0,
        }
    }

    /// Natural frequency (rad/s).
    pub fn omega_n(&self) -> f64 {
        self.omega_n
    }

    /// Output `x` and its rate `x_dot`.
    pub fn state(&self) -> (f64, f64) {
        (self.x, self.x_dot)
    }

    /// Sets the output and its rate.
    pub fn set_state(&mut self, x: f64, x_dot: f64) {
        self.x = x;
        self.x_dot = x_dot;
    }

    /// The acceleration of the output with the set-point `u` applied now:
    /// `omega_n^2 (u - x) - 2 omega_n x_dot`.
    #[inline]
    pub fn acceleration(&self, u: f64) -> f64 {
        self.omega_n_sq * (u - self.x) - self.two_omega_n * self.x_dot
    }

    /// Advances the filter by one period with `u` held (exact).
    #[inline]
    pub fn advance(&mut self, u: f64) {
        let d = self.x - u;
        let (d1, v1) = (
            self.a[0][0] * d + self.a[0][1] * self.x_dot,
            self.a[1][0] * d + self.a[1][1] * self.x_dot,
        );
        self.x = u + d1;
        self.x_dot = v1;
    }
}

/// `(phi_d, theta_d)` that point the thrust axis `R_WB e_z` along the force `f_w` (N, in W)
/// for the yaw reference `psi_d` (rad), with the tilt from vertical held to `tilt_limit` (rad):
/// `phi_d = asin((n_x s_psi - n_y c_psi))`, `theta_d = atan2(n_x c_psi + n_y s_psi, n_z)`,
/// `n` the direction of `f_w` (`control.md`).
///
/// **Choice:** the limit acts on the thrust direction, not on each angle: when `n` is more
/// than `tilt_limit` away from `+z` (including a force pointing down, which rotors cannot
/// produce), `n` is turned towards `+z` in its vertical plane until the tilt equals the limit;
/// with no horizontal component it is `+z`. Both angles then stay within the limit.
pub fn tilt_setpoint(f_w: &Vector3<f64>, psi_d: f64, tilt_limit: f64) -> (f64, f64) {
    tilt_setpoint_sc(f_w, psi_d.sin_cos(), tilt_limit.sin_cos())
}

/// [`tilt_setpoint`] with `(sin, cos)` of the yaw reference and of the tilt limit given.
#[inline]
fn tilt_setpoint_sc(f_w: &Vector3<f64>, (sp, cp): (f64, f64), (s, c): (f64, f64)) -> (f64, f64) {
    let norm = f_w.norm();
    let mut n = if norm > 0.0 && norm.is_finite() {
        f_w / norm
    } else {
        Vector3::z()
    };
    if !n.iter().all(|v| v.is_finite()) {
        n = Vector3::z();
    }
    if n.z < c {
        let h = (n.x * n.x + n.y * n.y).sqrt();
        n = if h > 0.0 {
            Vector3::new(s * n.x / h, s * n.y / h, c)
        } else {
            Vector3::z()
        };
    }
    let phi = (n.x * sp - n.y * cp).clamp(-1.0, 1.0).asin();
    let theta = (n.x * cp + n.y * sp).atan2(n.z);
    (phi, theta)
}

/// `Q^-T u`: the body torque `tau_B` whose generalized force `Q^T tau_B` is `u` (N m), with
/// `Q` of `model.md` (`det Q = cos theta`).
///
/// **Choice:** `cos theta` is kept at least `1e-6` in magnitude, so that the solve stays finite
/// at the singularity `|theta| = pi/2` of the Euler angles.
#[inline]
pub fn body_torque(phi: f64, theta: f64, u: &Vector3<f64>) -> Vector3<f64> {
    body_torque_sc(phi.sin_cos(), theta.sin_cos(), u)
}

/// [`body_torque`] from `(sin phi, cos phi)` and `(sin theta, cos theta)` (`f64::sin_cos` of
/// the angles), for a step that has them; `psi`'s sine and cosine are exactly those of 0.
#[inline]
pub(crate) fn body_torque_sc(
    (sf, cf): (f64, f64),
    (st, ct): (f64, f64),
    u: &Vector3<f64>,
) -> Vector3<f64> {
    let att = Attitude {
        sf,
        cf,
        st,
        ct,
        sp: 0.0,
        cp: 1.0,
    };
    att.body_torque(u)
}

/// Sines and cosines of the measured Euler angles, computed once per step.
#[derive(Debug, Clone, Copy)]
struct Attitude {
    sf: f64,
    cf: f64,
    st: f64,
    ct: f64,
    sp: f64,
    cp: f64,
}

impl Attitude {
    #[inline]
    fn new(phi: f64, theta: f64, psi: f64) -> Attitude {
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = psi.sin_cos();
        Attitude {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        }
    }

    /// The thrust axis `R_WB e_z` (third column of `rotation_zyx`).
    #[inline]
    fn thrust_axis(&self) -> Vector3<f64> {
        let Attitude {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        } = *self;
        Vector3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf)
    }

    /// `Q^T tau` (generalized force of a body torque).
    #[inline]
    fn q_transpose(&self, tau: &Vector3<f64>) -> Vector3<f64> {
        let Attitude { sf, cf, st, ct, .. } = *self;
        Vector3::new(
            tau.x,
            cf * tau.y - sf * tau.z,
            -st * tau.x + sf * ct * tau.y + cf * ct * tau.z,
        )
    }

    /// `Q^-T u`; see [`body_torque`].
    #[inline]
    fn body_torque(&self, u: &Vector3<f64>) -> Vector3<f64> {
        let Attitude { sf, cf, st, ct, .. } = *self;
        let ct = if ct.abs() < 1e-6 {
            1e-6_f64.copysign(ct)
        } else {
            ct
        };
        // Q^T = [[1, 0, 0], [0, cf, -sf], [-st, sf ct, cf ct]].
        let tx = u.x;
        let r = (u.z + st * tx) / ct; // = sf ty + cf tz
        Vector3::new(tx, cf * u.y + sf * r, -sf * u.y + cf * r)
    }
}

/// Rotor thrusts (N) for a body wrench, held to `[thrust_min, thrust_max]` with the priority of
/// `control.md`: the collective thrust is clipped to `[4 u_min, 4 u_max]`; the roll and pitch
/// torques are clipped to the headroom `min(T/4 - u_min, u_max - T/4)` that it leaves each
/// rotor; the yaw torque is clipped to what is then left. Returns the thrusts and whether
/// anything was clipped. Without clipping the thrusts are exactly [`Mixer::thrusts`].
pub fn saturating_thrusts(
    mixer: &Mixer,
    thrust_min: f64,
    thrust_max: f64,
    w: &BodyWrench,
) -> (Vector4<f64>, bool) {
    let (l, c) = (mixer.arm_length, mixer.yaw_moment_ratio);
    let mut clipped = false;
    let mut clip = |v: f64, lo: f64, hi: f64| {
        if v < lo {
            clipped = true;
            lo
        } else if v > hi {
            clipped = true;
            hi
        } else {
            v
        }
    };
    let t4 = clip(w.thrust / 4.0, thrust_min, thrust_max);
    let head = (t4 - thrust_min).min(thrust_max - t4).max(0.0);
    // Per-rotor contributions: a_x = tau_x / (2 l), a_y = tau_y / (2 l), y = tau_z / (4 c).
    let ax = clip(w.torque.x / (2.0 * l), -head, head);
    let ay = clip(w.torque.y / (2.0 * l), -head, head);
    // u1 = t4 - ay - y, u3 = t4 + ay - y, u2 = t4 + ax + y, u4 = t4 - ax + y.
    let hi = (t4 - ay.abs() - thrust_min).min(thrust_max - t4 - ax.abs());
    let lo = -(thrust_max - t4 - ay.abs()).min(t4 - ax.abs() - thrust_min);
    let y = clip(w.torque.z / (4.0 * c), lo.min(0.0), hi.max(0.0));
    let u = Vector4::new(t4 - ay - y, t4 + ax + y, t4 + ay - y, t4 - ax + y);
    // Rounding only: the clipping above already keeps every rotor within its limits.
    (u.map(|v| v.clamp(thrust_min, thrust_max)), clipped)
}

/// The shared actuation path and the state it keeps (command filters, the previous roll and
/// pitch commanded accelerations).
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    mode: ActuationMode,
    mixer: Mixer,
    limits: ActuatorLimits,
    /// `4 u_min`, `4 u_max`: the limits of the collective thrust (N).
    collective_limits: (f64, f64),
    tilt: TiltCascade,
}

/// The state of the tilt cascade of a layout with parallel thrust axes (the `rotors` mode of
/// \[P\]'s robot and of any robot whose rotors all point along `+z` of the base): the roll
/// and pitch set-points that point the thrust axis along the translational force
/// ([`tilt_setpoint`]), their command filters, and the previous roll and pitch commanded
/// accelerations (the force of a step is computed before this step's roll and pitch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltCascade {
    tilt_limit: f64,
    tilt_sin_cos: (f64, f64),
    /// The last yaw reference (rad) as bits, and its `(sin, cos)`: a reference yaw that
    /// stays the same (as it does in most scenarios) costs no `sin_cos` per step.
    yaw_reference: (u64, (f64, f64)),
    filters: [CommandFilter; 2],
    filters_ready: bool,
    previous_tilt_accel: [f64; 2],
}

/// One attitude channel (roll or pitch) tracked through its command filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedTilt {
    /// The filtered set-point tracked, `xi_d` (rad).
    pub reference: f64,
    /// `e = xi - xi_d` (rad).
    pub error: f64,
    /// `e_dot = xi_dot - xi_d_dot` (rad/s).
    pub error_rate: f64,
    /// The law's output on the channel.
    pub command: ChannelCommand,
}

impl TiltCascade {
    /// The yaw cache before the first step: the yaw `0` and its `(sin, cos)`.
    const YAW_CACHE_START: (u64, (f64, f64)) = (0, (0.0, 1.0));

    /// A cascade with the command filters `omega_n` (rad/s) advanced every `period` (s), the
    /// tilt limit `tilt_limit` (rad); at rest, filters started at the first step.
    pub fn new(omega_n: f64, tilt_limit: f64, period: f64) -> TiltCascade {
        TiltCascade {
            tilt_limit,
            tilt_sin_cos: tilt_limit.sin_cos(),
            yaw_reference: Self::YAW_CACHE_START,
            filters: [CommandFilter::new(omega_n, period); 2],
            filters_ready: false,
            previous_tilt_accel: [0.0; 2],
        }
    }

    /// The tilt limit of the thrust axis (rad).
    pub fn tilt_limit(&self) -> f64 {
        self.tilt_limit
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        for f in &mut self.filters {
            f.set_state(0.0, 0.0);
        }
        self.filters_ready = false;
        self.previous_tilt_accel = [0.0; 2];
        self.yaw_reference = Self::YAW_CACHE_START;
    }

    /// The roll and pitch commanded accelerations of the previous step (rad/s^2; 0 at the
    /// first).
    #[inline(always)]
    pub fn previous_accelerations(&self) -> [f64; 2] {
        self.previous_tilt_accel
    }

    /// `(phi_d, theta_d)` (rad) that point the thrust axis along `force` (N, in W) for the
    /// yaw reference `psi_d` (rad), within the tilt limit ([`tilt_setpoint`]).
    #[inline(always)]
    pub fn setpoint(&mut self, force: &Vector3<f64>, psi_d: f64) -> (f64, f64) {
        if psi_d.to_bits() != self.yaw_reference.0 {
            self.yaw_reference = (psi_d.to_bits(), psi_d.sin_cos());
        }
        tilt_setpoint_sc(force, self.yaw_reference.1, self.tilt_sin_cos)
    }

    /// Starts the command filters at the measured roll and pitch (rad) with zero rate, at
    /// the first step after construction or [`TiltCascade::reset`].
    #[inline(always)]
    pub fn start(&mut self, phi: f64, theta: f64) {
        if !self.filters_ready {
            self.filters[0].set_state(phi, 0.0);
            self.filters[1].set_state(theta, 0.0);
            self.filters_ready = true;
        }
    }

    /// Attitude channel `k` (0: roll, 1: pitch), channel `ch` of `law`, at the measured
    /// angle `x` (rad) and rate `x_dot` (rad/s), with the set-point `setpoint` (rad): the
    /// filter's output and its rate and acceleration are the reference, the filter advances
    /// one period, and the law's command is kept as the previous acceleration.
    #[inline(always)]
    pub fn track<const N: usize, L: Law<N> + ?Sized>(
        &mut self,
        law: &mut L,
        k: usize,
        ch: usize,
        setpoint: f64,
        (x, x_dot): (f64, f64),
    ) -> TrackedTilt {
        let f = &mut self.filters[k];
        let (x_f, x_f_dot) = f.state();
        let x_f_ddot = f.acceleration(setpoint);
        f.advance(setpoint);
        let error = x - x_f;
        let error_rate = x_dot - x_f_dot;
        let command = law.channel(ch, error, error_rate, x_f_ddot);
        self.previous_tilt_accel[k] = command.v;
        TrackedTilt {
            reference: x_f,
            error,
            error_rate,
            command,
        }
    }
}

/// The order in which the `rotors` mode evaluates the channels: those with direct references
/// first, roll and pitch (whose references come from the translational force) last.
const DIRECT_CHANNELS: [usize; 6] = [idx::X, idx::Y, idx::Z, idx::PSI, idx::ETA1, idx::ETA2];

impl Allocation {
    /// The allocation for `mode` with the nominal parameters `nominal` (mixer and limits),
    /// the command filter `omega_n` (rad/s), the `tilt_limit` (rad) and the control `period` (s).
    pub fn new(
        mode: ActuationMode,
        nominal: &Params,
        omega_n: f64,
        tilt_limit: f64,
        period: f64,
    ) -> Allocation {
        let limits = ActuatorLimits::new(nominal);
        Allocation {
            mode,
            mixer: Mixer::new(nominal),
            limits,
            collective_limits: (4.0 * limits.thrust_min, 4.0 * limits.thrust_max),
            tilt: TiltCascade::new(omega_n, tilt_limit, period),
        }
    }

    /// The actuation mode.
    pub fn mode(&self) -> ActuationMode {
        self.mode
    }

    /// The tilt limit of the thrust axis (rad).
    pub fn tilt_limit(&self) -> f64 {
        self.tilt.tilt_limit()
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.tilt.reset();
    }

    /// One control step: runs `law` on every channel and turns its commanded accelerations
    /// into the command, with the nominal `model` at the measured state.
    pub fn step<L: Law + ?Sized>(
        &mut self,
        law: &mut L,
        model: &Model,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
    ) -> ControlOutput {
        self.step_with_terms(law, &model.terms(xi, xi_dot), xi, xi_dot, reference)
    }

    /// [`Allocation::step`] with the nominal model's terms at the measured state given
    /// (`model.terms(xi, xi_dot)`, computed by the caller, e.g. for several controllers at
    /// once in lanes).
    #[inline]
    pub fn step_with_terms<L: Law + ?Sized>(
        &mut self,
        law: &mut L,
        terms: &DynamicsTerms,
        xi: &Vector8,
        xi_dot: &Vector8,
        reference: &ReferenceSample,
    ) -> ControlOutput {
        match self.mode {
            ActuationMode::Generalized => self.generalized(law, terms, xi, xi_dot, reference),
            ActuationMode::Rotors => self.rotors(law, terms, xi, xi_dot, reference),
        }
    }

    /// The `generalized` mode: `U = C xi_dot + G + B v` applied as it is, \[P\] eq. (9).
    ///
    /// Roll and pitch track `phi_d = theta_d = 0` (with zero rates and accelerations), as
    /// `control.md` fixes, whatever the reference sample holds in those channels; the other
    /// channels track the sample. **Choice:** the reported actuators are those this `U` would
    /// need, unsaturated: `T = U[x,y,z] . R_WB e_z` (the part of the force the rotors
    /// could give), `tau_B = Q^-T U[phi,theta,psi]`, joint torques `U[eta1, eta2]`, through the
    /// exact inverse mixer; `saturated` says whether any of them lies outside its limits.
    fn generalized<L: Law + ?Sized>(
        &mut self,
        law: &mut L,
        terms: &DynamicsTerms,
        xi: &Vector8,
        xi_dot: &Vector8,
        r: &ReferenceSample,
    ) -> ControlOutput {
        let mut v = Vector8::zeros();
        let mut s = Vector8::zeros();
        let mut reference = *r;
        for ch in [idx::PHI, idx::THETA] {
            reference.xi[ch] = 0.0;
            reference.xi_dot[ch] = 0.0;
            reference.xi_ddot[ch] = 0.0;
        }
        let r = &reference;
        let e = xi - r.xi;
        let e_dot = xi_dot - r.xi_dot;
        for i in 0..8 {
            let c = law.channel(i, e[i], e_dot[i], r.xi_ddot[i]);
            v[i] = c.v;
            s[i] = c.s;
        }
        let u = terms.bias + terms.gravity + terms.mass_matrix * v;
        let att = Attitude::new(xi[idx::PHI], xi[idx::THETA], xi[idx::PSI]);
        let thrust = att.thrust_axis().dot(&u.fixed_rows::<3>(0));
        let torque = att.body_torque(&Vector3::new(u[3], u[4], u[5]));
        let rotors = self.mixer.thrusts(&BodyWrench { thrust, torque });
        let f = Inputs::from_column_slice(&[
            rotors[0],
            rotors[1],
            rotors[2],
            rotors[3],
            u[idx::ETA1],
            u[idx::ETA2],
        ]);
        let SuperTwistingGains { beta, alpha } = law.gains();
        ControlOutput {
            command: Command::Generalized(u),
            sliding: s,
            error: e,
            reference: r.xi,
            generalized_force: u,
            actuators: f,
            beta,
            alpha,
            saturated: !self.limits.contains(&f),
        }
    }

    /// The `rotors` mode (`control.md`):
    /// 1. the channels with direct references (x, y, z, psi, eta1, eta2) give `v`;
    /// 2. `F = [C xi_dot + G]_t + B_tt v_t + B_tr v_r` (N, in W), with the roll and pitch
    ///    entries of `v_r` from the previous step (they are computed later in this one);
    /// 3. `T = F . R_WB e_z`, clipped to `[4 u_min, 4 u_max]`, and the set-points
    ///    `phi_d`, `theta_d` for `psi_d` ([`tilt_setpoint`]);
    /// 4. the set-points pass through the command filters; roll and pitch track the filtered
    ///    values with the filters' rates and accelerations as `xi_d_dot`, `xi_d_ddot`;
    /// 5. consistent realization: `a_t = B_tt^-1 (R_WB e_z T - [C xi_dot + G]_t - B_tr v_r)`,
    ///    `U_r = [C xi_dot + G]_r + B_rt a_t + B_rr v_r`;
    /// 6. `tau_B = Q^-T U_r[phi, theta, psi]`, joint torques `U_r[eta1, eta2]`, rotor thrusts by
    ///    [`saturating_thrusts`]; joint torques clipped.
    ///
    /// **Deviation from \[P\]:** the `U` of eq. (9) has eight entries and the rotors span six
    /// directions, so it is not applied as it stands; \[P\] does not say how it was realized.
    /// Its translational part only sets the thrust and the tilt, and the rotational and joint
    /// forces are those of the acceleration the real thrust causes (`control.md`).
    ///
    /// **Choice:** `T` is clipped before step 5, so that `a_t` is the acceleration of the force
    /// the rotors can give. `B_tt = m I` (the block form of \[L\] eq. (14)), so its inverse is a
    /// division by `B[0][0]`. The filters start, at the first step after construction or
    /// [`Allocation::reset`], at the measured roll and pitch with zero rate.
    fn rotors<L: Law + ?Sized>(
        &mut self,
        law: &mut L,
        terms: &DynamicsTerms,
        xi: &Vector8,
        xi_dot: &Vector8,
        r: &ReferenceSample,
    ) -> ControlOutput {
        let (mut v, mut s, mut e, mut e_dot) = direct_channels(law, xi, xi_dot, r);
        let mut reference = r.xi;
        let h = terms.bias + terms.gravity;
        let b = &terms.mass_matrix;
        let b_tr = b.fixed_view::<3, 5>(0, 3);
        let mut v_r = SVector::<f64, 5>::from_column_slice(&v.as_slice()[3..8]);
        [v_r[0], v_r[1]] = self.tilt.previous_accelerations();
        let v_t = v.fixed_rows::<3>(0);
        let force = h.fixed_rows::<3>(0) + b.fixed_view::<3, 3>(0, 0) * v_t + b_tr * v_r;

        let (phi, theta, psi) = (xi[idx::PHI], xi[idx::THETA], xi[idx::PSI]);
        let att = Attitude::new(phi, theta, psi);
        let e_z = att.thrust_axis();
        let thrust_raw = force.dot(&e_z);
        let (t_min, t_max) = self.collective_limits;
        let thrust = thrust_raw.clamp(t_min, t_max);
        let thrust = if thrust.is_nan() { t_min } else { thrust };
        let (phi_sp, theta_sp) = self.tilt.setpoint(&force, r.xi[idx::PSI]);

        self.tilt.start(phi, theta);
        for (k, (ch, sp)) in [(idx::PHI, phi_sp), (idx::THETA, theta_sp)]
            .into_iter()
            .enumerate()
        {
            let t = self.tilt.track(law, k, ch, sp, (xi[ch], xi_dot[ch]));
            reference[ch] = t.reference;
            e[ch] = t.error;
            e_dot[ch] = t.error_rate;
            v[ch] = t.command.v;
            s[ch] = t.command.s;
            v_r[k] = t.command.v;
        }

        let (f, generalized_force, saturated) =
            self.realize(b, &h, &att, &e_z, (thrust, thrust_raw), &v_r);
        let SuperTwistingGains { beta, alpha } = law.gains();
        ControlOutput {
            command: Command::Actuators(f),
            sliding: s,
            error: e,
            reference,
            generalized_force,
            actuators: f,
            beta,
            alpha,
            saturated,
        }
    }

    /// The consistent realization of the rotational and joint forces (steps 5-7 of
    /// [`Allocation::rotors`]): the translational acceleration `a_t` that the clipped
    /// collective thrust `thrust.0` (N) gives, the rotational and joint forces of that
    /// acceleration, the rotor thrusts by the inverse mixer with its saturation priority and
    /// the joint torques within their limits. Returns the actuator inputs, the generalized
    /// force `U = Rbar_b N f` they apply, and whether any limit was hit (`thrust.1` is the
    /// collective thrust before clipping).
    #[inline(always)]
    fn realize(
        &self,
        b: &uam_model::Matrix8,
        h: &Vector8,
        att: &Attitude,
        e_z: &Vector3<f64>,
        (thrust, thrust_raw): (f64, f64),
        v_r: &SVector<f64, 5>,
    ) -> (Inputs, Vector8, bool) {
        let (u_min, u_max) = (self.limits.thrust_min, self.limits.thrust_max);
        let b_tr = b.fixed_view::<3, 5>(0, 3);
        let m = b[(0, 0)];
        let a_t = (e_z * thrust - h.fixed_rows::<3>(0) - b_tr * v_r) / m;
        let u_r = h.fixed_rows::<5>(3)
            + b.fixed_view::<5, 3>(3, 0) * a_t
            + b.fixed_view::<5, 5>(3, 3) * v_r;
        let torque = att.body_torque(&Vector3::new(u_r[0], u_r[1], u_r[2]));
        let (rotors, mut saturated) =
            saturating_thrusts(&self.mixer, u_min, u_max, &BodyWrench { thrust, torque });
        saturated |= thrust != thrust_raw;
        let mut joints = [u_r[3], u_r[4]];
        for (j, tau) in joints.iter_mut().enumerate() {
            let lim = self.limits.torque_limit[j];
            let c = tau.clamp(-lim, lim);
            let c = if c.is_nan() { 0.0 } else { c };
            saturated |= c != *tau;
            *tau = c;
        }
        let f = Inputs::from_column_slice(&[
            rotors[0], rotors[1], rotors[2], rotors[3], joints[0], joints[1],
        ]);
        // U = Rbar_b N f of what is commanded (`generalized_forces`, with the trigonometry of
        // this step).
        let given = self.mixer.wrench(&rotors);
        let force_w = e_z * given.thrust;
        let torque_q = att.q_transpose(&given.torque);
        let generalized_force = Vector8::from_column_slice(&[
            force_w.x, force_w.y, force_w.z, torque_q.x, torque_q.y, torque_q.z, joints[0],
            joints[1],
        ]);
        (f, generalized_force, saturated)
    }
}

/// The laws' commands on the channels they track directly (every channel but roll and
/// pitch, whose references come from the tilt set-points): `(v, s, e, e_dot)`, the
/// commanded accelerations and sliding variables, with the errors `xi - xi_d` and
/// `xi_dot - xi_d_dot` of every channel.
#[inline(always)]
fn direct_channels<L: Law + ?Sized>(
    law: &mut L,
    xi: &Vector8,
    xi_dot: &Vector8,
    r: &ReferenceSample,
) -> (Vector8, Vector8, Vector8, Vector8) {
    let mut v = Vector8::zeros();
    let mut s = Vector8::zeros();
    let e = xi - r.xi;
    let e_dot = xi_dot - r.xi_dot;
    for i in DIRECT_CHANNELS {
        let c = law.channel(i, e[i], e_dot[i], r.xi_ddot[i]);
        v[i] = c.v;
        s[i] = c.s;
    }
    (v, s, e, e_dot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use uam_model::kinematics::rotation_zyx;

    #[test]
    fn body_torque_inverts_q_transpose() {
        let (phi, theta) = (0.3, -0.5);
        let q = uam_model::kinematics::euler_rate_matrix(phi, theta);
        let tau = Vector3::new(0.1, -0.2, 0.05);
        let u = q.transpose() * tau;
        assert_relative_eq!(body_torque(phi, theta, &u), tau, epsilon = 1e-14);
        let t = body_torque(0.1, std::f64::consts::FRAC_PI_2, &u);
        assert!(t.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn attitude_matches_model_kinematics() {
        let (phi, theta, psi) = (0.3, -0.5, 1.2);
        let a = Attitude::new(phi, theta, psi);
        let r = rotation_zyx(phi, theta, psi);
        assert_relative_eq!(a.thrust_axis(), r.column(2).into_owned(), epsilon = 1e-15);
        let q = uam_model::kinematics::euler_rate_matrix(phi, theta);
        let tau = Vector3::new(0.1, -0.2, 0.05);
        assert_relative_eq!(a.q_transpose(&tau), q.transpose() * tau, epsilon = 1e-15);
    }

    #[test]
    fn yaw_cache_is_transparent() {
        // The cache's start is what `sin_cos` gives, bit for bit.
        let (s, c) = 0.0_f64.sin_cos();
        let start = TiltCascade::YAW_CACHE_START;
        assert_eq!(
            (s.to_bits(), c.to_bits()),
            (start.1 .0.to_bits(), start.1 .1.to_bits())
        );
        assert_eq!(start.0, 0.0_f64.to_bits());
        // Steps with a changing, a repeated and a signed-zero yaw reference give the same
        // output as with the cache emptied before every step.
        let p = Params::default();
        let model = Model::new(&p);
        let gains = crate::gains::GainSet::paper(crate::gains::GainReading::Swapped);
        let mut law_a = crate::ntstw::Ntstw::new(
            gains.surface(),
            gains.twisting,
            crate::ntstw::Adaptation::Constant,
            0.01,
        );
        let mut law_b = law_a.clone();
        let mut a = Allocation::new(ActuationMode::Rotors, &p, 20.0, 0.6, 0.01);
        let mut b = a.clone();
        let xi = Vector8::from_column_slice(&[0.1, -0.2, 1.0, 0.05, -0.03, 0.2, 0.3, -0.4]);
        let xi_dot = Vector8::from_column_slice(&[0.2, 0.1, -0.3, 0.01, 0.02, -0.05, 0.1, 0.2]);
        for psi_d in [-0.0, 0.0, -0.0, 0.5, 0.5, -0.0, 0.0, -1.2, -1.2] {
            let mut r = ReferenceSample {
                xi: Vector8::zeros(),
                xi_dot: Vector8::zeros(),
                xi_ddot: Vector8::zeros(),
            };
            r.xi[idx::PSI] = psi_d;
            b.tilt.yaw_reference = (f64::NAN.to_bits(), (f64::NAN, f64::NAN));
            let oa = a.step(&mut law_a, &model, &xi, &xi_dot, &r);
            let ob = b.step(&mut law_b, &model, &xi, &xi_dot, &r);
            let bits = |o: &ControlOutput| {
                o.actuators
                    .iter()
                    .chain(o.generalized_force.iter())
                    .chain(o.reference.iter())
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&oa), bits(&ob), "psi_d = {psi_d}");
        }
    }

    #[test]
    fn tilt_setpoint_points_thrust_along_force() {
        let f = Vector3::new(1.0, -2.0, 19.0);
        for psi in [0.0, 0.7, -2.0] {
            let (phi, theta) = tilt_setpoint(&f, psi, 1.0);
            let n = rotation_zyx(phi, theta, psi).column(2).into_owned();
            assert_relative_eq!(n, f.normalize(), epsilon = 1e-12);
        }
        // Beyond the limit: the tilt equals the limit, in the force's vertical plane.
        let f = Vector3::new(10.0, 0.0, 1.0);
        let (phi, theta) = tilt_setpoint(&f, 0.0, 0.6);
        assert_relative_eq!(phi, 0.0, epsilon = 1e-14);
        assert_relative_eq!(theta, 0.6, epsilon = 1e-14);
        // Downward force with no horizontal part, or no force: level.
        assert_eq!(
            tilt_setpoint(&Vector3::new(0.0, 0.0, -5.0), 0.3, 0.6),
            (0.0, 0.0)
        );
        assert_eq!(tilt_setpoint(&Vector3::zeros(), 0.3, 0.6), (0.0, 0.0));
    }
}
