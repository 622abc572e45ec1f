//! Sampling loops: DDIM (official test path: 50 steps, η = 1, guidance 2.7) and DDPM,
//! optionally constrained (inpainting / editing) or long-form (overlapping windows in one
//! batch, stitched with a linear root blend and rotation slerp; spec §5).

use crate::config::NFEATS;
use crate::diffusion::{Noise, Schedule};
use crate::edit::EditMask;
use crate::model::{Prepared, SeqModel, GUIDANCE_WEIGHT};
use candle_core::{Result, Tensor};
use dancebot_motion::rotation::{matrix_to_6d, rotation_6d_to_matrix, slerp};
use nalgebra::{Rotation3, UnitQuaternion};

/// Which reverse process to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// DDIM with `steps` steps and stochasticity `eta` (official: 50, 1.0).
    Ddim { steps: usize, eta: f64 },
    /// Full ancestral DDPM over all T steps (the official inpainting path).
    Ddpm,
}

/// Sampler settings. `Default` = the official test sampler.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleOptions {
    pub method: Method,
    /// Classifier-free guidance weight (official 2.7).
    pub guidance: f64,
    /// Clamp x̂0 to [−1, 1] at every step. The official code does this although its data
    /// are not normalised (spec §9.5: window-relative root translation saturates at ±1 m).
    /// Keep it on for official checkpoints (they were trained to live with it); turn it
    /// off for checkpoints trained on unnormalised data without the clamp.
    pub clamp_x0: bool,
    /// Seed of the noise stream (ChaCha8; not torch's generator).
    pub seed: u64,
    /// Re-impose an editing constraint after the final step. The official loop does not
    /// (spec §9.8), so the known part drifts slightly; on by default.
    pub reimpose_at_end: bool,
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            method: Method::Ddim {
                steps: 50,
                eta: 1.0,
            },
            guidance: GUIDANCE_WEIGHT,
            clamp_x0: true,
            seed: 0,
            reimpose_at_end: true,
        }
    }
}

/// An editing constraint: `value` (B, L, 319) is kept where `mask` is known.
#[derive(Debug, Clone, Copy)]
pub struct Constraint<'a> {
    pub value: &'a Tensor,
    pub mask: &'a EditMask,
}

/// The model with the condition prepared once per sampling run (music/text memory and
/// its keys/values are the same at every step; see [`SeqModel::prepare`]).
struct Denoiser<'a> {
    model: &'a SeqModel,
    cond: &'a Tensor,
    text: &'a Tensor,
    guided: Option<Prepared>,
    cond_only: Option<Prepared>,
}

impl<'a> Denoiser<'a> {
    fn new(model: &'a SeqModel, cond: &'a Tensor, text: &'a Tensor) -> Self {
        Denoiser {
            model,
            cond,
            text,
            guided: None,
            cond_only: None,
        }
    }

    fn denoise(&mut self, x: &Tensor, t: i64, w: f64) -> Result<Tensor> {
        let ts = vec![t; x.dim(0)?];
        if w == 1.0 {
            // u + (c − u)·1 = c: skip the unconditional half.
            if self.cond_only.is_none() {
                self.cond_only = Some(self.model.prepare(self.cond, self.text, true)?);
            }
            let p = self.cond_only.as_ref().expect("prepared above");
            self.model.forward_prepared(x, &ts, p)
        } else {
            if self.guided.is_none() {
                self.guided = Some(self.model.prepare_guided(self.cond, self.text)?);
            }
            let p = self.guided.as_ref().expect("prepared above");
            self.model.guided_forward(x, &ts, p, w)
        }
    }
}

/// Keep the known part: x ← mask·known + (1 − mask)·x.
fn impose(x: &Tensor, known: &Tensor, mask: &Tensor) -> Result<Tensor> {
    let inv = (1.0 - mask)?;
    known.broadcast_mul(mask)? + x.broadcast_mul(&inv)?
}

/// Long-form constraint: window i's first half ← window i−1's second half.
pub fn chain_windows(x: &Tensor) -> Result<Tensor> {
    let (b, l, _) = x.dims3()?;
    if b < 2 {
        return Ok(x.clone());
    }
    let h = l / 2;
    let prev_second = x.narrow(0, 0, b - 1)?.narrow(1, h, l - h)?;
    let own_second = x.narrow(0, 1, b - 1)?.narrow(1, h, l - h)?;
    let rest = Tensor::cat(&[&prev_second, &own_second], 1)?;
    Tensor::cat(&[&x.narrow(0, 0, 1)?, &rest], 0)
}

/// Run the reverse process. cond (B, L, C), text (B, d). Returns x0 (B, L, 319).
/// `long_form` = the batch items are consecutive windows offset by L/2.
pub fn sample(
    model: &SeqModel,
    schedule: &Schedule,
    cond: &Tensor,
    text: &Tensor,
    opts: &SampleOptions,
    constraint: Option<Constraint<'_>>,
    long_form: bool,
) -> Result<Tensor> {
    let dev = model.device().clone();
    let (b, l, _) = cond.dims3()?;
    let shape = [b, l, NFEATS];
    let mut noise = Noise::new(opts.seed);
    let mut x = noise.normal(&shape, &dev)?;
    let mask = match &constraint {
        Some(c) => Some(c.mask.to_tensor(&dev)?),
        None => None,
    };
    let constrain = |x: Tensor, t_next: i64, noise: &mut Noise| -> Result<Tensor> {
        let mut x = x;
        if let (Some(c), Some(m)) = (&constraint, &mask) {
            if t_next >= 0 {
                let eps = noise.normal(&shape, &dev)?;
                let known = schedule.q_sample(c.value, &vec![t_next; b], &eps)?;
                x = impose(&x, &known, m)?;
            } else if opts.reimpose_at_end {
                x = impose(&x, c.value, m)?;
            }
        }
        if long_form && (t_next >= 0 || opts.reimpose_at_end) {
            x = chain_windows(&x)?;
        }
        Ok(x)
    };
    let mut net = Denoiser::new(model, cond, text);
    match opts.method {
        Method::Ddim { steps, eta } => {
            let pairs = schedule.ddim_pairs(steps);
            let n = pairs.len();
            for (k, &(t, t_next)) in pairs.iter().enumerate() {
                // long_ddim_sample ramps guidance from 0 to w over the first half.
                let w = if long_form && n > 1 {
                    (2.0 * opts.guidance * k as f64 / (n - 1) as f64).min(opts.guidance)
                } else {
                    opts.guidance
                };
                let out = net.denoise(&x, t, w)?;
                let z = noise.normal(&shape, &dev)?;
                let (xn, _, _) = schedule.ddim_step(&x, &out, t, t_next, eta, opts.clamp_x0, &z)?;
                x = constrain(xn, t_next, &mut noise)?;
            }
        }
        Method::Ddpm => {
            for t in (0..schedule.len() as i64).rev() {
                let w = if t >= 100 {
                    opts.guidance
                } else {
                    opts.guidance.min(1.0)
                };
                let out = net.denoise(&x, t, w)?;
                let z = noise.normal(&shape, &dev)?;
                let (xn, _) = schedule.ddpm_step(&x, &out, t, opts.clamp_x0, &z)?;
                x = constrain(xn, t - 1, &mut noise)?;
            }
        }
    }
    Ok(x)
}

/// Number of windows for `frames` music frames at window `l` and hop `l/2`.
pub fn n_windows(frames: usize, l: usize) -> usize {
    let h = l / 2;
    if frames <= l {
        1
    } else {
        1 + (frames - l).div_ceil(h)
    }
}

fn rot_of(f: &[f32], j: usize) -> UnitQuaternion<f64> {
    let d: [f64; 6] = std::array::from_fn(|k| f[7 + 6 * j + k] as f64);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation_6d_to_matrix(
        &d,
    )))
}

/// Stitch (b, L, 319) windows offset by L/2 into L + (L/2)(b − 1) frames: window 0's first
/// half and the last window's second half as they are; each overlap blends the previous
/// window's second half into the next window's first half with weight linspace(0, 1, L/2):
/// linear for contacts and root, quaternion slerp for the 52 joint rotations.
pub fn stitch_windows(x: &Tensor) -> Result<Vec<[f32; NFEATS]>> {
    let (b, l, f) = x.dims3()?;
    assert_eq!(f, NFEATS);
    let data: Vec<f32> = x.flatten_all()?.to_vec1()?;
    let frame = |w: usize, t: usize| -> &[f32] { &data[(w * l + t) * f..(w * l + t + 1) * f] };
    let h = l / 2;
    let mut out: Vec<[f32; NFEATS]> = Vec::with_capacity(l + h * (b - 1));
    let copy = |s: &[f32]| -> [f32; NFEATS] { std::array::from_fn(|k| s[k]) };
    for t in 0..h {
        out.push(copy(frame(0, t)));
    }
    for w in 1..b {
        for k in 0..h {
            let s = if h > 1 {
                k as f64 / (h - 1) as f64
            } else {
                1.0
            };
            let a = frame(w - 1, h + k);
            let c = frame(w, k);
            let mut o = [0f32; NFEATS];
            for d in 0..7 {
                o[d] = (a[d] as f64 * (1.0 - s) + c[d] as f64 * s) as f32;
            }
            for j in 0..52 {
                let q = slerp(&rot_of(a, j), &rot_of(c, j), s);
                let six = matrix_to_6d(q.to_rotation_matrix().matrix());
                for k6 in 0..6 {
                    // Exactly equal halves (the constrained case) stay bit-identical.
                    o[7 + 6 * j + k6] = if a[7 + 6 * j..13 + 6 * j] == c[7 + 6 * j..13 + 6 * j] {
                        a[7 + 6 * j + k6]
                    } else {
                        six[k6] as f32
                    };
                }
            }
            out.push(o);
        }
    }
    for t in h..l {
        out.push(copy(frame(b - 1, t)));
    }
    Ok(out)
}
