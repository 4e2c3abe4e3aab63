//! Rotor tables the tests of several crates share.

/// One rotor of a table: position in the base link's frame (m), thrust axis (not normalized),
/// spin (+1 or -1: the reaction torque is `spin * torque_ratio * thrust` about the axis).
pub type RotorRow = ([f64; 3], [f64; 3], f64);

/// The published layout of the hextilt platform: six rotors whose axes are tilted 36.2 degrees
/// from the base's z, fully actuated (torque ratio 0.016 m, thrusts 0.0854858-10.3437818 N).
pub const HEXTILT: [RotorRow; 6] = [
    (
        [0.390797, 0.029938, -0.042755],
        [0.173648, -0.564863, 0.806707],
        -1.0,
    ),
    (
        [0.221325, 0.323471, -0.042755],
        [-0.402361, 0.432815, 0.806707],
        1.0,
    ),
    (
        [-0.221325, 0.323471, -0.042755],
        [0.402361, 0.432815, 0.806707],
        -1.0,
    ),
    (
        [-0.390797, 0.029938, -0.042755],
        [-0.173648, -0.564863, 0.806707],
        1.0,
    ),
    (
        [-0.169472, -0.353409, -0.042755],
        [-0.576009, 0.132048, 0.806707],
        -1.0,
    ),
    (
        [0.169472, -0.353409, -0.042755],
        [0.576009, 0.132048, 0.806707],
        1.0,
    ),
];
