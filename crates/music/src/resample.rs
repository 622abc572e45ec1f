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
    // ~1024 input frames per FFT unit: a long anti-alias filter (its length is the unit).
    let mut rs = FftFixedInOut::<f32>::new(from as usize, to as usize, 1024, 1)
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
