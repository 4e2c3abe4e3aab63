//! Rotor layouts shared by the allocation tests and the callgrind example: the hextilt
//! platform's published rotor table and a flat hexarotor of the tests' own design.
#![allow(dead_code)] // each user takes what it needs

use nalgebra::Vector3;

/// One rotor: position (m), thrust axis, spin, reaction torque per newton (m).
pub type RotorSpec = ([f64; 3], [f64; 3], f64, f64);

/// The `[force; torque]` column of each rotor: `(a, p x a + s c a)`.
pub fn wrench_map(rotors: &[RotorSpec]) -> Vec<[f64; 6]> {
    rotors
        .iter()
        .map(|&(p, a, s, c)| {
            let (p, a) = (Vector3::from(p), Vector3::from(a).normalize());
            let t = p.cross(&a) + a * (s * c);
            [a.x, a.y, a.z, t.x, t.y, t.z]
        })
        .collect()
}

/// The hextilt platform: positions, axes and spins of its published rotor table,
/// `cm / cf = 0.016` m, thrusts 0.0854858 N to 10.3437818 N.
pub fn hextilt() -> (Vec<[f64; 6]>, Vec<(f64, f64)>) {
    let table: Vec<RotorSpec> = uam_test_support::layouts::HEXTILT
        .iter()
        .map(|&(p, a, s)| (p, a, s, 0.016))
        .collect();
    (wrench_map(&table), vec![(0.0854858, 10.3437818); 6])
}

/// A flat hexarotor: arms of 0.3 m every 60 degrees, alternating spins, c = 0.016 m,
/// thrusts 0.1 N to 8 N.
pub fn flat_hex() -> (Vec<[f64; 6]>, Vec<(f64, f64)>) {
    let rotors: Vec<RotorSpec> = (0..6)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_3 * k as f64;
            let s = if k % 2 == 0 { -1.0 } else { 1.0 };
            (
                [0.3 * a.cos(), 0.3 * a.sin(), 0.0],
                [0.0, 0.0, 1.0],
                s,
                0.016,
            )
        })
        .collect();
    (wrench_map(&rotors), vec![(0.1, 8.0); 6])
}
