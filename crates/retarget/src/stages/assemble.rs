//! Upper and lower body joined into one trajectory (leg joints from the lower body, the
//! others from the upper body), then the safety net that bounds every joint's position,
//! speed and acceleration by construction.

use crate::filter::safety_net;
use crate::setup::Setup;

/// The assembled joint angles, before and after the safety net.
pub(crate) struct Assembled {
    pub assembled: Vec<Vec<f64>>,
    pub netted: Vec<Vec<f64>>,
    /// Frames the safety net changed.
    pub net_frames: usize,
}

pub(crate) fn assemble(setup: &Setup, upper: &[Vec<f64>], legs_q: &[Vec<f64>]) -> Assembled {
    let assembled: Vec<Vec<f64>> = (0..upper.len())
        .map(|t| {
            let mut row = upper[t].clone();
            for s in 0..2 {
                for &d in &setup.legs()[s].dofs {
                    row[d] = legs_q[t][d];
                }
            }
            row
        })
        .collect();
    let mut netted = assembled.clone();
    let net_frames = safety_net(&mut netted, &setup.bounds());
    Assembled {
        assembled,
        netted,
        net_frames,
    }
}
