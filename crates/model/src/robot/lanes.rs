//! Four robots of one structure evaluated together ([`RobotModelX4`]), for the loops that
//! fly several runs in lockstep (campaign groups, vector environments).

use super::model::{RobotModel, Wrench};
use crate::SingularMassMatrix;

/// Four robot models of one structure (the same tree, joints, joint axes and rotors; their
/// masses, inertias and lengths may differ), whose forward dynamics evaluates four states
/// together: lane `l` is, bit for bit, what `models[l]` gives alone.
///
/// **Choice:** an evaluation per lane of the robot's own forward dynamics. The lanes type
/// fixes the interface that lockstep loops are written against; a copy in SIMD lanes
/// replaces the body without changing a result.
#[derive(Debug, Clone, Copy)]
pub struct RobotModelX4<'a> {
    models: [&'a RobotModel; 4],
}

/// Four models that do not share one structure ([`RobotModelX4::new`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the four robot models do not share one structure (joints, axes, rotors)")]
pub struct StructureMismatch;

impl<'a> RobotModelX4<'a> {
    /// The four models side by side; [`StructureMismatch`] unless they have the same
    /// numbers of joints and rotors.
    pub fn new(models: [&'a RobotModel; 4]) -> Result<RobotModelX4<'a>, StructureMismatch> {
        let n = models[0].n_joints();
        let m = models[0].n_rotors();
        if models
            .iter()
            .any(|r| r.n_joints() != n || r.n_rotors() != m)
        {
            return Err(StructureMismatch);
        }
        Ok(RobotModelX4 { models })
    }

    /// The model of lane `l`.
    pub fn model(&self, l: usize) -> &'a RobotModel {
        self.models[l]
    }

    /// [`RobotModel::forward_dynamics_wrench_into`] of each lane: `out[l]` is what
    /// `models[l]` writes for `(xi[l], xi_dot[l], wrench[l], tau[l], external[l])`, bit for
    /// bit; the result per lane. On an error a lane's `out` is unspecified.
    ///
    /// # Panics
    /// If a length is not the robot's (as the scalar call).
    #[allow(clippy::too_many_arguments)]
    pub fn forward_dynamics_wrench_into(
        &self,
        xi: [&[f64]; 4],
        xi_dot: [&[f64]; 4],
        wrench: [&Wrench; 4],
        tau: [&[f64]; 4],
        external: [&[f64]; 4],
        out: [&mut [f64]; 4],
    ) -> [Result<(), SingularMassMatrix>; 4] {
        let mut res = [Ok(()); 4];
        for (l, o) in out.into_iter().enumerate() {
            res[l] = self.models[l].forward_dynamics_wrench_into(
                xi[l],
                xi_dot[l],
                wrench[l],
                tau[l],
                external[l],
                o,
            );
        }
        res
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotDescription;

    #[test]
    fn each_lane_is_its_model_bit_for_bit() {
        let base =
            RobotModel::new(&RobotDescription::paper(&crate::Params::default())).expect("valid");
        let models = [0.0, 0.1, 0.25, 0.4].map(|m| base.with_payload(m));
        let lanes = RobotModelX4::new([&models[0], &models[1], &models[2], &models[3]])
            .expect("one structure");
        let d = base.dof();
        let state = |l: usize, k: usize| 0.1 * (l as f64 + 1.0) + 0.03 * k as f64;
        let xi: Vec<Vec<f64>> = (0..4)
            .map(|l| (0..d).map(|k| state(l, k)).collect())
            .collect();
        let xd: Vec<Vec<f64>> = (0..4)
            .map(|l| (0..d).map(|k| -state(l, k) * 0.7).collect())
            .collect();
        let w = Wrench {
            force: nalgebra::Vector3::new(0.3, -0.2, 20.0),
            torque: nalgebra::Vector3::new(0.01, 0.02, -0.03),
        };
        let tau = [0.1, -0.2];
        let ext = vec![0.05; d];
        let mut outs = vec![vec![0.0; d]; 4];
        let [o0, o1, o2, o3] = &mut outs[..] else {
            unreachable!()
        };
        let res = lanes.forward_dynamics_wrench_into(
            [&xi[0], &xi[1], &xi[2], &xi[3]],
            [&xd[0], &xd[1], &xd[2], &xd[3]],
            [&w; 4],
            [&tau; 4],
            [&ext[..]; 4],
            [o0, o1, o2, o3],
        );
        for l in 0..4 {
            assert_eq!(res[l], Ok(()));
            let alone = models[l]
                .forward_dynamics_wrench(&xi[l], &xd[l], &w, &tau, &ext)
                .expect("regular");
            assert_eq!(outs[l][..], alone[..], "lane {l}");
            assert!(l == 0 || outs[l] != outs[0], "the lanes' models differ");
        }
    }

    #[test]
    fn models_of_two_structures_are_refused() {
        let paper =
            RobotModel::new(&RobotDescription::paper(&crate::Params::default())).expect("valid");
        let mut d = RobotDescription::paper(&crate::Params::default());
        d.joints.pop();
        d.links.pop();
        d.end_effector = d.links.len() - 1;
        let short = RobotModel::new(&d).expect("a one-joint arm is valid");
        assert!(RobotModelX4::new([&paper; 4]).is_ok());
        assert_eq!(
            RobotModelX4::new([&paper, &paper, &paper, &short]).err(),
            Some(StructureMismatch)
        );
    }
}
