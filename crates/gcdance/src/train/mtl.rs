//! Multi-task balancing of the per-task gradients (spec §6): EDGE's fixed weights,
//! Aligned-MTL and Nash-MTL.
//!
//! Both balancers only need the task Gram matrix `M = G Gᵀ` (k × k, k = 4 or 5) of the
//! per-task gradients over the shared parameters (all model parameters, as in the official
//! code); they return task weights `w`, and the update direction is `Gᵀ w = Σ wᵢ gᵢ`. Unlike
//! the official training loop (spec §9.1), the Nash weights are really applied.
//!
//! The small linear algebra runs on the host in f64: a cyclic Jacobi eigensolver for
//! Aligned-MTL and a damped Newton solve for Nash-MTL's fixed point.

use crate::GcDanceError;
use serde::{Deserialize, Serialize};

/// Which balancing rule combines the per-task gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MtlMethod {
    /// EDGE's fixed weights 0.636 / 2.964 / 0.646 / 10.942 (one backward pass).
    Fixed,
    /// Aligned-MTL (SamsungLabs `ProcrustesSolver`, scale mode `min`).
    Aligned,
    /// Nash-MTL (`NashMTL.get_weighted_loss`), weights applied to the update.
    Nash,
}

impl std::str::FromStr for MtlMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "fixed" => Ok(Self::Fixed),
            "aligned" => Ok(Self::Aligned),
            "nash" => Ok(Self::Nash),
            other => Err(format!(
                "unknown MTL method {other:?}: expected fixed, aligned or nash"
            )),
        }
    }
}

impl std::fmt::Display for MtlMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Fixed => "fixed",
            Self::Aligned => "aligned",
            Self::Nash => "nash",
        })
    }
}

/// A small dense symmetric matrix, row-major.
pub type Gram = Vec<Vec<f64>>;

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations. Returns the
/// eigenvalues and the eigenvectors as the COLUMNS of `v` (`a = v diag(λ) vᵀ`), unsorted.
#[allow(clippy::needless_range_loop)] // index notation mirrors the textbook algorithm
pub fn symmetric_eigen(a: &Gram) -> (Vec<f64>, Gram) {
    let n = a.len();
    let mut a = a.clone();
    let mut v: Gram = (0..n)
        .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let scale: f64 = (0..n)
            .map(|i| a[i][i] * a[i][i])
            .sum::<f64>()
            .max(f64::MIN_POSITIVE);
        if off <= scale * 1e-32 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q] == 0.0 {
                    continue;
                }
                // Rotation that zeroes a[p][q] (Golub & Van Loan, sym.schur2).
                let tau = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = tau.signum() / (tau.abs() + (1.0 + tau * tau).sqrt());
                let t = if tau == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i][i]).collect(), v)
}

/// Result of Aligned-MTL on one Gram matrix.
#[derive(Debug, Clone)]
pub struct Aligned {
    /// Task weights `wᵢ = Σⱼ Wᵢⱼ`.
    pub weights: Vec<f64>,
    /// `W = V diag(√(λ_min/λᵢ)) Vᵀ` over the kept eigenpairs.
    pub w: Gram,
    /// Kept eigenvalues, descending.
    pub eigenvalues: Vec<f64>,
}

/// `ProcrustesSolver.apply(G.T.unsqueeze(0), 'min')` (GC_Dance `methodMTL/Aligned/solver.py`,
/// c352754c) on `M = G Gᵀ`: eigenpairs with λ > max λ · k · ε_f32 are kept (torch's default
/// dtype eps, as upstream), sorted descending, λ_min = the smallest kept one.
pub fn aligned_mtl(gram: &Gram) -> Aligned {
    let k = gram.len();
    let (lambda, v) = symmetric_eigen(gram);
    let max = lambda.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let tol = max * k as f64 * f64::from(f32::EPSILON);
    let mut order: Vec<usize> = (0..k).filter(|&i| lambda[i] > tol).collect();
    order.sort_by(|&a, &b| lambda[b].total_cmp(&lambda[a]));
    let eigenvalues: Vec<f64> = order.iter().map(|&i| lambda[i]).collect();
    let mut w = vec![vec![0.0; k]; k];
    if let Some(&lmin) = eigenvalues.last() {
        for (&e, &l) in order.iter().zip(&eigenvalues) {
            let s = (lmin / l).sqrt();
            for (i, wi) in w.iter_mut().enumerate() {
                for (j, wij) in wi.iter_mut().enumerate() {
                    *wij += v[i][e] * s * v[j][e];
                }
            }
        }
    }
    let weights = w.iter().map(|row| row.iter().sum()).collect();
    Aligned {
        weights,
        w,
        eigenvalues,
    }
}

/// Result of Nash-MTL on one Gram matrix.
#[derive(Debug, Clone)]
pub struct Nash {
    /// Task weights α (what multiplies each loss / gradient).
    pub alpha: Vec<f64>,
    /// `‖G Gᵀ‖_F`, the official `normalization_factor`.
    pub normalization_factor: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// max |α_i (GGᵀα)_i − 1| at the solution.
    pub residual: f64,
}

/// Nash-MTL weights (GC_Dance `methodMTL/Nash/weight_methods.py` `NashMTL`).
///
/// Upstream normalises `GTG_n = GGᵀ / nf` with `nf = ‖GGᵀ‖_F` and then solves, with
/// cvxpy/ECOS, a sequence of convex problems whose constraint `−log(αᵢ nf) − log((GTG_n α)ᵢ)
/// ≤ 0` also carries `nf`; the iterates converge to `nf · αᵢ (GTG_n α)ᵢ = 1` (golden
/// README §6), i.e. `αᵢ (GGᵀ α)ᵢ = 1`: the textbook Nash solution of `GTG_n` divided by `√nf`.
/// That fixed point is the unique minimiser of the strictly convex
/// `f(β) = ½ βᵀ GTG_n β − Σ log βᵢ` (its gradient is `GTG_n β − 1/β`), so it is found here by
/// damped Newton on `f` and returned as `α = β / √nf`. `init` (the previous step's α) warm
/// starts it, as upstream's `prvs_alpha` does.
pub fn nash_mtl(gram: &Gram, init: Option<&[f64]>) -> Result<Nash, GcDanceError> {
    let k = gram.len();
    let nf = gram.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    if !nf.is_finite() || nf <= 0.0 || (0..k).any(|i| gram[i][i].is_nan() || gram[i][i] <= 0.0) {
        return Err(GcDanceError::NashDegenerate);
    }
    let kn: Gram = gram
        .iter()
        .map(|r| r.iter().map(|x| x / nf).collect())
        .collect();
    let f = |b: &[f64]| -> f64 {
        let kb = matvec(&kn, b);
        0.5 * dot(b, &kb) - b.iter().map(|x| x.ln()).sum::<f64>()
    };
    let mut beta: Vec<f64> = match init {
        Some(a) if a.len() == k && a.iter().all(|x| x.is_finite() && *x > 0.0) => {
            a.iter().map(|x| x * nf.sqrt()).collect()
        }
        _ => vec![1.0; k],
    };
    const MAX_ITERS: usize = 200;
    for it in 0..MAX_ITERS {
        let kb = matvec(&kn, &beta);
        let grad: Vec<f64> = (0..k).map(|i| kb[i] - 1.0 / beta[i]).collect();
        // Converged when every product βᵢ(Kβ)ᵢ is 1 to machine precision.
        let residual = (0..k)
            .map(|i| (beta[i] * kb[i] - 1.0).abs())
            .fold(0.0, f64::max);
        if residual < 1e-13 {
            let s = nf.sqrt();
            return Ok(Nash {
                alpha: beta.iter().map(|b| b / s).collect(),
                normalization_factor: nf,
                iterations: it,
                residual,
            });
        }
        let mut h = kn.clone();
        for i in 0..k {
            h[i][i] += 1.0 / (beta[i] * beta[i]);
        }
        let Some(step) = solve_spd(&h, &grad.iter().map(|g| -g).collect::<Vec<_>>()) else {
            return Err(GcDanceError::NashNoConvergence { steps: it });
        };
        // Stay inside β > 0 (fraction to the boundary), then backtrack (Armijo).
        let mut t: f64 = 1.0;
        for i in 0..k {
            if step[i] < 0.0 {
                t = t.min(-0.99 * beta[i] / step[i]);
            }
        }
        let f0 = f(&beta);
        let slope = dot(&grad, &step);
        let mut next: Vec<f64>;
        loop {
            next = (0..k).map(|i| beta[i] + t * step[i]).collect();
            if f(&next) <= f0 + 1e-4 * t * slope || t < 1e-12 {
                break;
            }
            t *= 0.5;
        }
        if next.iter().any(|x| !x.is_finite() || *x > 1e12) {
            return Err(GcDanceError::NashNoConvergence { steps: it });
        }
        beta = next;
    }
    Err(GcDanceError::NashNoConvergence { steps: MAX_ITERS })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn matvec(m: &Gram, x: &[f64]) -> Vec<f64> {
    m.iter().map(|r| dot(r, x)).collect()
}

#[allow(clippy::needless_range_loop)]
/// Cholesky solve of a symmetric positive definite system; None if not SPD.
fn solve_spd(a: &Gram, b: &[f64]) -> Option<Vec<f64>> {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (y[i] - (i + 1..n).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

/// Balancer state carried across steps (and saved in checkpoints).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct MtlState {
    /// Nash: the previous step's α (upstream `prvs_alpha`), used as warm start and as the
    /// fallback when the fixed point does not exist. Stored as IEEE bit patterns: a JSON
    /// decimal read back by serde_json may differ in the last bit, and the warm start
    /// would then break bit-identical resume.
    #[serde(with = "f64_bits")]
    pub nash_prev_alpha: Option<Vec<f64>>,
    /// Nash: how many steps fell back to the previous weights.
    pub nash_failures: u64,
}

mod f64_bits {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<Vec<f64>>, s: S) -> Result<S::Ok, S::Error> {
        v.as_ref()
            .map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>())
            .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
        let bits: Option<Vec<u64>> = Option::deserialize(d)?;
        Ok(bits.map(|b| b.into_iter().map(f64::from_bits).collect()))
    }
}

/// Task weights for one step. `gram` is `G Gᵀ` (unused for `Fixed`); `n_tasks` is 4 or 5
/// (the genre task gets weight 1 under `Fixed`).
pub fn task_weights(
    method: MtlMethod,
    gram: Option<&Gram>,
    n_tasks: usize,
    state: &mut MtlState,
) -> Vec<f64> {
    let fixed = || {
        let mut w = super::losses::EDGE_WEIGHTS.to_vec();
        w.resize(n_tasks, 1.0);
        w
    };
    match (method, gram) {
        (MtlMethod::Fixed, _) | (_, None) => fixed(),
        (MtlMethod::Aligned, Some(g)) => aligned_mtl(g).weights,
        (MtlMethod::Nash, Some(g)) => match nash_mtl(g, state.nash_prev_alpha.as_deref()) {
            Ok(n) => {
                state.nash_prev_alpha = Some(n.alpha.clone());
                n.alpha
            }
            Err(_) => {
                state.nash_failures += 1;
                state
                    .nash_prev_alpha
                    .clone()
                    .unwrap_or_else(|| vec![1.0; n_tasks])
            }
        },
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::train::testutil::{golden, golden_json};
    use candle_core::Tensor;

    fn case(i: usize) -> (Vec<Vec<f32>>, Gram) {
        let g: Vec<Vec<f32>> = Tensor::read_npy(golden(&format!("mtl/case{i}_G.npy")))
            .unwrap()
            .to_vec2()
            .unwrap();
        let gram = g
            .iter()
            .map(|a| {
                g.iter()
                    .map(|b| a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum())
                    .collect()
            })
            .collect();
        (g, gram)
    }

    fn rel_err(got: f64, want: f64, scale: f64) -> f64 {
        (got - want).abs() / want.abs().max(scale)
    }

    #[test]
    fn jacobi_reconstructs_matrix() {
        let (_, gram) = case(1);
        let (l, v) = symmetric_eigen(&gram);
        for i in 0..4 {
            for j in 0..4 {
                let r: f64 = (0..4).map(|e| v[i][e] * l[e] * v[j][e]).sum();
                assert!((r - gram[i][j]).abs() < 1e-10 * gram[i][i].abs().max(1.0));
            }
        }
    }

    #[test]
    fn aligned_mtl_matches_golden() {
        let v = golden_json("mtl/values.json");
        for c in 0..3 {
            let (g, gram) = case(c);
            let a = aligned_mtl(&gram);
            let want_l = v["cases"][c]["aligned_eigenvalues_f64"].as_array().unwrap();
            let want_w = v["cases"][c]["aligned_weights_f64"].as_array().unwrap();
            assert_eq!(
                a.eigenvalues.len(),
                v["cases"][c]["aligned_rank_f64"].as_u64().unwrap() as usize
            );
            for (x, y) in a.eigenvalues.iter().zip(want_l) {
                assert!(
                    rel_err(*x, y.as_f64().unwrap(), 0.0) < 1e-8,
                    "case {c} λ {x} vs {y}"
                );
            }
            for (x, y) in a.weights.iter().zip(want_w) {
                assert!(
                    rel_err(*x, y.as_f64().unwrap(), 0.0) < 1e-8,
                    "case {c} w {x} vs {y}"
                );
            }
            let wm: Vec<Vec<f64>> =
                Tensor::read_npy(golden(&format!("mtl/case{c}_aligned_W_f64.npy")))
                    .unwrap()
                    .to_vec2()
                    .unwrap();
            let wmax = wm.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
            for i in 0..4 {
                for j in 0..4 {
                    assert!(
                        rel_err(a.w[i][j], wm[i][j], 1e-3 * wmax) < 1e-8,
                        "case {c} W[{i}][{j}] {} vs {}",
                        a.w[i][j],
                        wm[i][j]
                    );
                }
            }
            // aligned gradient Gᵀ W 1 = Σ wᵢ gᵢ
            let ag: Vec<f64> =
                Tensor::read_npy(golden(&format!("mtl/case{c}_aligned_grad_f64.npy")))
                    .unwrap()
                    .to_vec1()
                    .unwrap();
            let gmax = ag.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for (p, want) in ag.iter().enumerate() {
                let got: f64 = (0..4).map(|i| a.weights[i] * g[i][p] as f64).sum();
                assert!(
                    rel_err(got, *want, 1e-3 * gmax) < 1e-8,
                    "case {c} grad[{p}] {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn nash_mtl_matches_exact_fixed_point() {
        let v = golden_json("mtl/values.json");
        for c in 0..3 {
            let (_, gram) = case(c);
            let n = nash_mtl(&gram, None).unwrap();
            let nf = v["cases"][c]["nash_normalization_factor"].as_f64().unwrap();
            assert!(
                rel_err(n.normalization_factor, nf, 0.0) < 1e-6,
                "case {c} nf {} vs {nf}",
                n.normalization_factor
            );
            let want = v["cases"][c]["nash_exact_fixed_point_f64"]
                .as_array()
                .unwrap();
            let official = v["cases"][c]["nash_alpha"].as_array().unwrap();
            for i in 0..4 {
                let w = want[i].as_f64().unwrap();
                assert!(
                    rel_err(n.alpha[i], w, 0.0) < 1e-4,
                    "case {c} α{i} {} vs {w}",
                    n.alpha[i]
                );
                let o = official[i].as_f64().unwrap();
                assert!(
                    rel_err(n.alpha[i], o, 0.0) < 1e-4,
                    "case {c} α{i} vs official ECOS {o}"
                );
            }
            // warm start from a perturbed α lands on the same point
            let init: Vec<f64> = n.alpha.iter().map(|a| a * 1.7).collect();
            let m = nash_mtl(&gram, Some(&init)).unwrap();
            for i in 0..4 {
                assert!(rel_err(m.alpha[i], n.alpha[i], 0.0) < 1e-10);
            }
        }
    }

    #[test]
    fn nash_fails_cleanly_on_opposed_gradients() {
        // g1 = −g0: GGᵀ is singular along (1, 1) and the fixed point does not exist.
        let gram = vec![vec![1.0, -1.0], vec![-1.0, 1.0]];
        assert!(nash_mtl(&gram, None).is_err());
        let mut st = MtlState {
            nash_prev_alpha: Some(vec![0.3, 0.4]),
            ..Default::default()
        };
        assert_eq!(
            task_weights(MtlMethod::Nash, Some(&gram), 2, &mut st),
            vec![0.3, 0.4]
        );
        assert_eq!(st.nash_failures, 1);
    }
}
