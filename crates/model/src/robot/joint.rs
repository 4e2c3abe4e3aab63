//! How each joint moves its link, classified once when a [`super::RobotModel`] is built, so
//! that the forward dynamics takes the cheapest exact path for it.
//!
//! URDFs mostly give joint frames that are translated only (`rpy="0 0 0"`) and axes along a
//! coordinate axis (`xyz="0 1 0"`); a revolute joint of that form turns its link by an
//! elementary rotation, which takes two columns of the parent's rotation (twelve products)
//! instead of a 3x3 product (27), and its axis is a column of the rotation. A joint frame
//! offset along one coordinate axis moves the origin by one column (three products instead
//! of nine). A link whose rotational inertia about its frame's origin is diagonal (centre of
//! mass on an axis of a principal frame) is rotated into the base's coordinates as a sum of
//! three outer products. A robot takes that path only when every joint is of that form;
//! any other robot (a rotated joint frame, an axis off the coordinate axes, a prismatic
//! joint) runs the general path, which gives the same results to rounding (the tests compare
//! the two on random robots).

use super::description::{JointKind, RobotDescription, MAX_LINKS};
use super::spatial::Inertia;
use nalgebra::{Matrix3, Vector3};

/// The rotation a joint gives its link, relative to its parent link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum JointAxis {
    /// Revolute about `sign e_k` (`k` = 0, 1, 2 for x, y, z; `sign` = 1 or -1) of the joint
    /// frame, which is rotated in the parent when `rotated` (else translated only).
    Coordinate {
        /// The coordinate axis.
        k: usize,
        /// `1.0` or `-1.0`.
        sign: f64,
        /// Whether the joint frame's rotation in the parent is not the identity.
        rotated: bool,
    },
    /// Any other axis, or a prismatic joint: the general path.
    General,
}

/// The position of a joint frame's origin in its parent link (a revolute joint's; a
/// prismatic joint's moves and always takes [`Offset::General`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Offset {
    /// `d e_k`: along coordinate axis `k` only (or zero).
    Along(usize, f64),
    /// Any other position.
    General,
}

/// The classification of every joint of a description (entry `i` for link `i`'s joint;
/// entry 0, the base, unused).
pub(crate) fn classify(d: &RobotDescription) -> ([JointAxis; MAX_LINKS], [Offset; MAX_LINKS]) {
    let mut axes = [JointAxis::General; MAX_LINKS];
    let mut offsets = [Offset::General; MAX_LINKS];
    for (j, jt) in d.joints.iter().enumerate() {
        if jt.kind != JointKind::Revolute {
            continue;
        }
        let rot = jt.origin.rotation.to_rotation_matrix().into_inner();
        let rotated = rot != Matrix3::identity();
        match coordinate(&jt.axis) {
            Some((k, sign)) if sign.abs() == 1.0 => {
                axes[j + 1] = JointAxis::Coordinate { k, sign, rotated };
            }
            _ => {}
        }
        let p = jt.origin.translation.vector;
        if let Some((k, d)) = coordinate(&p) {
            offsets[j + 1] = Offset::Along(k, d);
        } else if p == Vector3::zeros() {
            offsets[j + 1] = Offset::Along(0, 0.0);
        }
    }
    (axes, offsets)
}

/// `(k, v_k)` if `v = v_k e_k` exactly (one nonzero entry).
fn coordinate(v: &Vector3<f64>) -> Option<(usize, f64)> {
    let mut found = None;
    for k in 0..3 {
        if v[k] != 0.0 {
            if found.is_some() {
                return None;
            }
            found = Some((k, v[k]));
        }
    }
    found
}

/// `Some(j)` if `v` is along coordinate axis `j` (one nonzero entry; `Some(0)` for zero).
pub(crate) fn along_axis(v: &Vector3<f64>) -> Option<usize> {
    if *v == Vector3::zeros() {
        return Some(0);
    }
    coordinate(v).map(|(k, _)| k)
}

/// Whether a link's rotational inertia about its frame's origin is diagonal (exactly).
pub(crate) fn diagonal(i: &Inertia) -> bool {
    let m = &i.ibar;
    m[(0, 1)] == 0.0
        && m[(0, 2)] == 0.0
        && m[(1, 2)] == 0.0
        && m[(1, 0)] == 0.0
        && m[(2, 0)] == 0.0
        && m[(2, 1)] == 0.0
}
