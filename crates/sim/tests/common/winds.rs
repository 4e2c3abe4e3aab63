//! The wind of the tests that fly every kind at once: a gust, a sinusoid, an impulse and a
//! constant force (N, N s, s), shared by the robot loop's tests against \[P\]'s loop and the
//! lockstep tests (the latter include this file by its path).

use uam_sim::effects::WindConfig;

/// A gust, a sinusoid, an impulse at `impulse_time` (s) and a constant force.
pub fn four_winds(impulse_time: f64) -> Vec<WindConfig> {
    vec![
        WindConfig::Gust {
            sigma: [0.3, 0.4, 0.15],
            correlation_time: 1.0,
        },
        WindConfig::Sinusoid {
            amplitude: [0.2, -0.1, 0.05],
            frequency: 0.3,
            phase: 0.4,
        },
        WindConfig::Impulse {
            time: impulse_time,
            impulse: [0.5, -0.3, 0.2],
            duration: 0.0234,
        },
        WindConfig::Constant {
            force: [0.1, 0.05, -0.02],
        },
    ]
}
