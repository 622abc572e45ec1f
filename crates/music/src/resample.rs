//! Resampling to the model rate with rubato's FFT resampler (synchronous, exact ratio).
//!
//! The output length follows librosa: `ceil(n * out / in)` samples, zero-padded at the end
//! (`librosa.util.fix_length`). rubato's delay is removed so sample `k` of the output is the
//! input at time `k / out`.

use crate::MusicError;
use rubato::{FftFixedInOut, Resampler};
use std::path::Path;

/// Resample mono `x` from `from` Hz to `to` Hz. Returns a copy when the rates are equal.
pub fn resample(x: &[f32], from: u32, to: u32, name: &Path) -> Result<Vec<f32>, MusicError> {
    if from == to {
        return Ok(x.to_vec());
    }
    let err = |detail: String| MusicError::Resample {
        path: name.to_path_buf(),
        from,
        to,
        detail,
    };
    let want = (x.len() as u64 * to as u64).div_ceil(from as u64) as usize;
    let mut rs = FftFixedInOut::<f32>::new(from as usize, to as usize, chunk_hint(from, to), 1)
        .map_err(|e| err(e.to_string()))?;
    let chunk_in = rs.input_frames_next();
    let chunk_out = rs.output_frames_next();
    let delay = rs.output_delay();
    let n_chunks = (want + delay).div_ceil(chunk_out);
    let mut out = Vec::with_capacity(n_chunks * chunk_out);
    let mut inbuf = vec![0f32; chunk_in];
    let mut outbuf = vec![vec![0f32; chunk_out]];
    for c in 0..n_chunks {
        let start = (c * chunk_in).min(x.len());
        let end = ((c + 1) * chunk_in).min(x.len());
        inbuf[..end - start].copy_from_slice(&x[start..end]);
        inbuf[end - start..].fill(0.0);
        let (_, n_out) = rs
            .process_into_buffer(&[&inbuf[..]], &mut outbuf, None)
            .map_err(|e| err(e.to_string()))?;
        out.extend_from_slice(&outbuf[0][..n_out]);
    }
    let mut y: Vec<f32> = out.into_iter().skip(delay).take(want).collect();
    y.resize(want, 0.0);
    Ok(y)
}

/// Input frames per FFT unit: about 1024 (the anti-alias filter is as long as the unit),
/// and an even number. With an odd unit rubato's filter centre sits half an input sample
/// off its reported delay, which costs ~25 dB of agreement with soxr (measured).
fn chunk_hint(from: u32, to: u32) -> usize {
    let g = gcd(from as usize, to as usize);
    let min_in = from as usize / g;
    let mut units = 1024usize.div_ceil(min_in);
    if (units * min_in) % 2 == 1 {
        units += 1;
    }
    units * min_in
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_length_follows_librosa_fix_length() {
        let x = vec![0.25f32; 123_457];
        let y = resample(&x, 44_100, 15_360, Path::new("t")).unwrap();
        assert_eq!(y.len(), (123_457u64 * 15_360).div_ceil(44_100) as usize);
        // A constant stays constant away from the edges.
        assert!(y[2000..40000].iter().all(|v| (v - 0.25).abs() < 1e-3));
    }

    #[test]
    fn a_tone_keeps_its_phase() {
        // 440 Hz at 22 050 Hz resampled: compare with the tone sampled at 15 360 Hz.
        let f = 440.0;
        let x: Vec<f32> = (0..44_100)
            .map(|i| (std::f64::consts::TAU * f * i as f64 / 22_050.0).sin() as f32)
            .collect();
        let y = resample(&x, 22_050, 15_360, Path::new("t")).unwrap();
        let err = (3000..27000)
            .map(|i| (y[i] as f64 - (std::f64::consts::TAU * f * i as f64 / 15_360.0).sin()).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-3, "{err}");
    }

    #[test]
    fn chunk_is_even() {
        for (a, b) in [
            (44_100, 15_360),
            (22_050, 15_360),
            (48_000, 15_360),
            (8_000, 15_360),
        ] {
            assert_eq!(chunk_hint(a, b) % 2, 0);
        }
    }
}
