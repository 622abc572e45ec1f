//! Seeded dropout, so that training is a pure function of its seed.
//!
//! candle's `ops::dropout` draws its mask from the thread's OS-seeded generator, which no
//! checkpoint can capture: a resumed run (or a rerun with the same seed) would drop other
//! units. Here the trainer installs a ChaCha8 stream on its thread for the duration of the
//! forward pass (seeded from its own checkpointed stream, once per step), and the model's
//! dropout draws from it. Without an installed stream (inference, other callers) this falls
//! back to candle's dropout.

use candle_core::{bail, Result, Tensor};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;

thread_local! {
    static STREAM: RefCell<Option<ChaCha8Rng>> = const { RefCell::new(None) };
}

/// Restores the previously installed stream (usually none) when dropped.
#[must_use = "the stream is uninstalled when the guard is dropped"]
pub struct SeededDropout {
    prev: Option<ChaCha8Rng>,
}

/// Makes every [`dropout`] on this thread draw from a ChaCha8 stream seeded with `seed`
/// until the guard is dropped.
pub fn seeded(seed: u64) -> SeededDropout {
    let prev = STREAM.with(|s| s.replace(Some(ChaCha8Rng::seed_from_u64(seed))));
    SeededDropout { prev }
}

impl Drop for SeededDropout {
    fn drop(&mut self) {
        let prev = self.prev.take();
        STREAM.with(|s| *s.borrow_mut() = prev);
    }
}

/// Inverted dropout: each element is zeroed with probability `p`, the rest scaled by
/// 1 / (1 − p) (as `torch.nn.Dropout` in training mode). The mask comes from the seeded
/// stream when one is installed on this thread.
pub fn dropout(x: &Tensor, p: f32) -> Result<Tensor> {
    if !(0.0..1.0).contains(&p) {
        bail!("dropout probability has to be in [0, 1), got {p}")
    }
    let n = x.elem_count();
    let scale = 1.0 / (1.0 - p);
    // keep when a uniform u32 ≥ p·2³² (exactly probability 1 − p up to 2⁻³²)
    let threshold = (f64::from(p) * 4_294_967_296.0) as u64;
    let mask = STREAM.with(|s| {
        s.borrow_mut().as_mut().map(|rng| {
            (0..n)
                .map(|_| {
                    if u64::from(rng.next_u32()) >= threshold {
                        scale
                    } else {
                        0.0
                    }
                })
                .collect::<Vec<f32>>()
        })
    });
    match mask {
        Some(m) => {
            let m = Tensor::from_vec(m, x.shape(), x.device())?.to_dtype(x.dtype())?;
            x * m
        }
        None => candle_nn::ops::dropout(x, p),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn mask_of(seed: Option<u64>) -> Vec<f32> {
        let x = Tensor::ones(10_000, candle_core::DType::F32, &Device::Cpu).unwrap();
        let _g = seed.map(seeded);
        dropout(&x, 0.25).unwrap().to_vec1().unwrap()
    }

    #[test]
    fn seeded_masks_repeat_and_keep_the_expected_fraction() {
        let a = mask_of(Some(5));
        assert_eq!(a, mask_of(Some(5)), "same seed, same mask");
        assert_ne!(a, mask_of(Some(6)), "another seed, another mask");
        let kept = a.iter().filter(|&&v| v > 0.0).count() as f64 / a.len() as f64;
        assert!((kept - 0.75).abs() < 0.02, "kept {kept}");
        assert!(a.iter().all(|&v| v == 0.0 || (v - 1.0 / 0.75).abs() < 1e-6));
        // the guard uninstalls the stream: candle's own (unseeded) dropout again
        assert_ne!(mask_of(None), mask_of(None));
        assert!(dropout(
            &Tensor::ones(3, candle_core::DType::F32, &Device::Cpu).unwrap(),
            1.0
        )
        .is_err());
    }
}
