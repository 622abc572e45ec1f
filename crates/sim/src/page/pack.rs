//! Numbers into the page compactly: each column quantised to 16 bits (motion) or 8 bits
//! (the strips, drawn a few pixels high) over its own range, row-major little-endian, base64. A 3-minute dance at 30 fps is 5 400 frames × 27 columns
//! (20 joints, base position and orientation): 290 kB this way against ~2.5 MB as JSON
//! floats, which is what keeps a 3-minute page under the 5 MB.

use serde::Serialize;

/// A table of `rows` × `cols` numbers; value = `min[c] + step[c] · q` with `q` a u16 (or a
/// u8 when `bits` is 8). The page decodes it with `unpack` in app.js.
#[derive(Debug, Clone, Serialize)]
pub struct Packed {
    pub rows: usize,
    pub cols: usize,
    /// 16 or 8.
    pub bits: u8,
    pub min: Vec<f64>,
    pub step: Vec<f64>,
    /// `rows · cols` little-endian u16 (or u8), base64 (RFC 4648, padded).
    pub b64: String,
}

impl Packed {
    /// Quantise `rows` to 16 bits (each `cols` long; non-finite values become the column
    /// minimum).
    pub fn new(rows: &[Vec<f64>], cols: usize) -> Packed {
        Packed::with_bits(rows, cols, 16)
    }

    /// [`Packed::new`] at 8 bits.
    pub fn coarse(rows: &[Vec<f64>], cols: usize) -> Packed {
        Packed::with_bits(rows, cols, 8)
    }

    fn with_bits(rows: &[Vec<f64>], cols: usize, bits: u8) -> Packed {
        let top = if bits == 8 { 255.0 } else { 65535.0 };
        let mut min = vec![f64::INFINITY; cols];
        let mut max = vec![f64::NEG_INFINITY; cols];
        for r in rows {
            for (c, v) in r.iter().take(cols).enumerate() {
                if v.is_finite() {
                    min[c] = min[c].min(*v);
                    max[c] = max[c].max(*v);
                }
            }
        }
        let mut step = vec![0.0; cols];
        for c in 0..cols {
            if !min[c].is_finite() {
                (min[c], max[c]) = (0.0, 0.0);
            }
            // A constant column keeps step 0: every value decodes to its minimum exactly.
            step[c] = (max[c] - min[c]) / top;
        }
        let mut bytes = Vec::with_capacity(rows.len() * cols * bits as usize / 8);
        for r in rows {
            for c in 0..cols {
                let v = r.get(c).copied().unwrap_or(min[c]);
                let q = if step[c] > 0.0 && v.is_finite() {
                    ((v - min[c]) / step[c]).round().clamp(0.0, top) as u16
                } else {
                    0
                };
                if bits == 8 {
                    bytes.push(q as u8);
                } else {
                    bytes.extend_from_slice(&q.to_le_bytes());
                }
            }
        }
        Packed {
            rows: rows.len(),
            cols,
            bits,
            min,
            step,
            b64: base64(&bytes),
        }
    }

    /// The values back, as the page decodes them (for tests).
    #[cfg(test)]
    pub fn unpack(&self) -> Vec<Vec<f64>> {
        let bytes = unbase64(&self.b64);
        (0..self.rows)
            .map(|r| {
                (0..self.cols)
                    .map(|c| {
                        let i = r * self.cols + c;
                        let q = if self.bits == 8 {
                            bytes[i] as u16
                        } else {
                            u16::from_le_bytes([bytes[2 * i], bytes[2 * i + 1]])
                        };
                        self.min[c] + self.step[c] * q as f64
                    })
                    .collect()
            })
            .collect()
    }
}

/// Standard base64 with padding (what the browser's `atob` reads).
fn base64(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

#[cfg(test)]
fn unbase64(s: &str) -> Vec<u8> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD
        .decode(s)
        .expect("our own base64")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_are_little_endian_u16_row_major() {
        let p = Packed::new(&[vec![0.0, 10.0], vec![1.0, 10.0]], 2);
        // Row 0: 0 → 0, constant 10 → 0; row 1: the column maximum → 65535.
        assert_eq!(unbase64(&p.b64), [0, 0, 0, 0, 0xff, 0xff, 0, 0]);
    }

    #[test]
    fn quantised_columns_come_back_within_half_a_step() {
        let rows: Vec<Vec<f64>> = (0..500)
            .map(|i| {
                let t = i as f64 / 30.0;
                vec![(3.0 * t).sin() * 2.5, 0.25, -0.001 * i as f64]
            })
            .collect();
        let p = Packed::new(&rows, 3);
        let back = p.unpack();
        for (r, b) in rows.iter().zip(&back) {
            for c in 0..3 {
                assert!(
                    (r[c] - b[c]).abs() <= p.step[c] / 2.0 + 1e-12,
                    "{r:?} {b:?}"
                );
            }
        }
        // The constant column is exact, and a 5-rad range keeps 0.1 mrad resolution.
        assert_eq!(back[7][1], 0.25);
        assert!(p.step[0] < 1e-4);
        let c = Packed::coarse(&rows, 3);
        assert_eq!(c.b64.len(), (500 * 3usize).div_ceil(3) * 4);
        for (r, b) in rows.iter().zip(c.unpack()) {
            assert!((r[0] - b[0]).abs() <= c.step[0] / 2.0 + 1e-12);
        }
    }
}
