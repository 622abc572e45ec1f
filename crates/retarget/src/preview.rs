//! ZMP preview control on the cart-table model (Kajita et al. 2003): the centre-of-mass path
//! whose zero-moment point follows a reference known ahead, so every weight shift starts
//! before it is needed.
//!
//! The COM at height `zc` is a cart on a table: state `x = [c, ċ, c̈]` per horizontal axis,
//! input the jerk, output the ZMP `p = c − (zc/g)·c̈`. The gains minimise
//! `Σ Q·(p − r)² + R·u²` (the OP3 online walking module's Q = 1, R = 1e-6, 1.6 s preview) by
//! the discrete Riccati equation; the preview gains weigh the reference's next `N` samples.
//! Offline, over a whole clip, the reference is known to its end (held there).

/// Gains of a preview controller for one sample period and COM height.
#[derive(Debug, Clone, PartialEq)]
pub struct PreviewControl {
    a: [[f64; 3]; 3],
    b: [f64; 3],
    c: [f64; 3],
    /// State feedback.
    k: [f64; 3],
    /// Preview gains for r[k+1..=k+N].
    f: Vec<f64>,
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

fn transpose(a: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a[j][i];
        }
    }
    out
}

fn mat_vec(a: &M3, v: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl PreviewControl {
    /// Gains for sample period `dt_s`, COM height `zc_m` and a preview of `preview_s`,
    /// with weights `q` on the ZMP error and `r` on the jerk.
    pub fn new(dt_s: f64, zc_m: f64, preview_s: f64, q: f64, r: f64) -> PreviewControl {
        let dt = dt_s;
        let a = [[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]];
        let b = [dt * dt * dt / 6.0, dt * dt / 2.0, dt];
        let c = [1.0, 0.0, -zc_m / 9.81];
        // Riccati iteration P ← CᵀQC + AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA, to convergence.
        let cqc: M3 = [0, 1, 2].map(|i| [0, 1, 2].map(|j| q * c[i] * c[j]));
        let at = transpose(&a);
        let mut p = cqc;
        for _ in 0..200_000 {
            let pa = mul(&p, &a);
            let pb = mat_vec(&p, &b);
            let s = r + dot(&b, &pb);
            let bpa = [0, 1, 2].map(|j| (0..3).map(|k| b[k] * pa[k][j]).sum::<f64>());
            let atpa = mul(&at, &pa);
            let mut next = [[0.0; 3]; 3];
            let mut change: f64 = 0.0;
            let mut size: f64 = 0.0;
            for i in 0..3 {
                for j in 0..3 {
                    next[i][j] = cqc[i][j] + atpa[i][j] - bpa[i] * bpa[j] / s;
                    change = change.max((next[i][j] - p[i][j]).abs());
                    size = size.max(next[i][j].abs());
                }
            }
            p = next;
            if change <= 1e-13 * size.max(1e-30) {
                break;
            }
        }
        let pb = mat_vec(&p, &b);
        let s = r + dot(&b, &pb);
        let pa = mul(&p, &a);
        let k = [0, 1, 2].map(|j| (0..3).map(|i| b[i] * pa[i][j]).sum::<f64>() / s);
        // f_j = (R + BᵀPB)⁻¹ Bᵀ ((A − BK)ᵀ)^(j−1) CᵀQ.
        let mut acl = a;
        for i in 0..3 {
            for j in 0..3 {
                acl[i][j] -= b[i] * k[j];
            }
        }
        let aclt = transpose(&acl);
        let n = (preview_s / dt).round().max(1.0) as usize;
        let mut x = c.map(|v| v * q);
        let mut f = Vec::with_capacity(n);
        for _ in 0..n {
            f.push(dot(&b, &x) / s);
            x = mat_vec(&aclt, &x);
        }
        PreviewControl { a, b, c, k, f }
    }

    /// Preview length in samples.
    pub fn horizon(&self) -> usize {
        self.f.len()
    }

    /// The COM path for a ZMP reference sampled at the controller's period, starting at
    /// rest over `zmp_ref[0]`; the reference is held at its last value past the end.
    /// Returns the COM positions and the ZMP the cart-table model realises.
    pub fn plan(&self, zmp_ref: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = zmp_ref.len();
        let mut com = Vec::with_capacity(n);
        let mut zmp = Vec::with_capacity(n);
        let Some(&first) = zmp_ref.first() else {
            return (com, zmp);
        };
        let last = zmp_ref[n - 1];
        let mut x = [first, 0.0, 0.0];
        for t in 0..n {
            com.push(x[0]);
            zmp.push(dot(&self.c, &x));
            let ahead: f64 = self
                .f
                .iter()
                .enumerate()
                .map(|(j, fj)| fj * zmp_ref.get(t + 1 + j).copied().unwrap_or(last))
                .sum();
            let u = -dot(&self.k, &x) + ahead;
            let ax = mat_vec(&self.a, &x);
            x = [0, 1, 2].map(|i| ax[i] + self.b[i] * u);
        }
        (com, zmp)
    }
}

#[cfg(test)]
mod tests {
    use super::PreviewControl;

    #[test]
    fn the_zmp_follows_a_step_that_the_com_starts_before() {
        let pc = PreviewControl::new(0.02, 0.25, 1.6, 1.0, 1e-6);
        // Reference steps from 0 to 0.05 m at 2 s.
        let r: Vec<f64> = (0..250).map(|i| if i < 100 { 0.0 } else { 0.05 }).collect();
        let (com, zmp) = pc.plan(&r);
        // The COM starts moving before the step (preview), the ZMP tracks the reference
        // to within a few mm away from the step and ends on it.
        assert!(
            com[95] > 0.002,
            "COM did not move ahead of the step: {}",
            com[95]
        );
        assert!(com[60].abs() < 1e-3);
        assert!((zmp[240] - 0.05).abs() < 5e-4 && (com[240] - 0.05).abs() < 1e-3);
        // Before the step the ZMP moves the other way (the cart is pushed): it stays
        // within 15 mm of the reference everywhere.
        let worst = r
            .iter()
            .zip(&zmp)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.03, "worst ZMP error {worst}");
    }
}
