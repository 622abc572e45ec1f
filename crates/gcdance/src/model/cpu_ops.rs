//! Fused CPU kernels for inference: the dense layer with its bias, exact-erf GELU, and the
//! FiLM-modulated residual of every decoder sub-layer.
//!
//! Unfused, each of these is two to four candle ops, and each op is one more pass over a
//! (B·L, 512…1024) buffer plus a fresh allocation. Together they were about a fifth of a
//! sampling step (`perf` on `examples/step_profile`). No backward passes: training keeps
//! candle's differentiable ops. The callers fall back to those ops off the CPU or for
//! other dtypes.

use candle_core::{CpuStorage, CustomOp1, CustomOp3, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

/// Elements per parallel chunk of an element-wise kernel: big enough that a task is
/// worth its scheduling, small enough that both cores get work on (240, 512) buffers.
const CHUNK: usize = 16 * 1024;

fn f32_slice<'a>(s: &'a CpuStorage, l: &Layout, op: &str) -> Result<&'a [f32]> {
    match (s, l.contiguous_offsets()) {
        (CpuStorage::F32(d), Some((a, b))) => Ok(&d[a..b]),
        (CpuStorage::F32(_), None) => candle_core::bail!("{op}: input must be contiguous"),
        _ => candle_core::bail!("{op}: input must be f32"),
    }
}

/// Whether `t` can take the fused path.
pub fn fusable(t: &Tensor) -> bool {
    t.device().is_cpu() && t.dtype() == candle_core::DType::F32
}

/// y = x·W + b for x (…, K), `wt` = W (K, N) contiguous, b (N,): one gemm that starts
/// from the broadcast bias instead of a zeroed buffer plus a separate bias pass.
pub fn dense(x: &Tensor, wt: &Tensor, b: &Tensor) -> Result<Tensor> {
    let x = x.contiguous()?;
    let dims = x.dims().to_vec();
    let k = *dims.last().unwrap_or(&0);
    let rows = x.elem_count() / k.max(1);
    let y = x.reshape((rows, k))?.apply_op3_no_bwd(wt, b, &DenseBias)?;
    let mut out = dims;
    if let Some(last) = out.last_mut() {
        *last = wt.dim(1)?;
    }
    y.reshape(out)
}

struct DenseBias;

impl CustomOp3 for DenseBias {
    fn name(&self) -> &'static str {
        "dense-bias"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let x = f32_slice(s1, l1, "dense")?;
        let w = f32_slice(s2, l2, "dense")?;
        let b = f32_slice(s3, l3, "dense")?;
        let (m, k) = l1.shape().dims2()?;
        let (kw, n) = l2.shape().dims2()?;
        if kw != k || b.len() != n {
            candle_core::bail!(
                "dense: x {:?}, weight {:?}, bias {:?}",
                l1.shape(),
                l2.shape(),
                l3.shape()
            );
        }
        let mut out = Vec::with_capacity(m * n);
        for _ in 0..m {
            out.extend_from_slice(b);
        }
        let threads = rayon::current_num_threads();
        let par = if threads > 1 && m * n * k >= 1 << 18 {
            gemm::Parallelism::Rayon(threads)
        } else {
            gemm::Parallelism::None
        };
        // SAFETY: x is (m, k), w is (k, n), out is (m, n), all row-major and in bounds.
        unsafe {
            gemm::gemm(
                m,
                n,
                k,
                out.as_mut_ptr(),
                1,
                n as isize,
                true,
                x.as_ptr(),
                1,
                k as isize,
                w.as_ptr(),
                1,
                n as isize,
                1.0,
                1.0,
                false,
                false,
                false,
                par,
            );
        }
        Ok((CpuStorage::F32(out), Shape::from((m, n))))
    }
}

/// GELU with the exact erf, as PyTorch's `nn.GELU()`: 0.5·x·(1 + erf(x/√2)).
pub fn gelu_erf(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1_no_bwd(&GeluErf)
}

struct GeluErf;

impl CustomOp1 for GeluErf {
    fn name(&self) -> &'static str {
        "gelu-erf"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = f32_slice(s, l, "gelu")?;
        let mut out = vec![0f32; x.len()];
        out.par_chunks_mut(CHUNK)
            .zip(x.par_chunks(CHUNK))
            .for_each(|(o, x)| {
                for (o, &x) in o.iter_mut().zip(x) {
                    *o = 0.5 * x * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2));
                }
            });
        Ok((CpuStorage::F32(out), l.shape().clone()))
    }
}

/// erf in f32 as a rational function of x² on [-4, 4] (±1 beyond, where f32 erf is ±1):
/// the coefficients of Eigen's `generic_fast_erf_float`, within 4.5e-7 of the true erf
/// (tested on [-6, 6]; candle's exact GELU uses libm's erff, ~1 ulp).
/// Branch-free, so the compiler vectorises the loops that call it.
pub fn erf(x: f32) -> f32 {
    let x = x.clamp(-4.0, 4.0);
    let x2 = x * x;
    let mut p = x2 * -2.726_142_3e-10 + 2.770_681_4e-8;
    p = x2 * p - 2.101_024e-6;
    p = x2 * p - 5.692_506_4e-5;
    p = x2 * p - 7.349_906_3e-4;
    p = x2 * p - 2.954_600_1e-3;
    p = x2 * p - 1.609_603_3e-2;
    let mut q = x2 * -1.456_607_2e-5 - 2.133_740_6e-4;
    q = x2 * q - 1.682_827e-3;
    q = x2 * q - 7.373_329_2e-3;
    q = x2 * q - 1.426_474e-2;
    x * p / q
}

/// h + (1 + scale)·y + shift, the FiLM-modulated residual of a decoder sub-layer: h and y
/// (B, L, D), `ss` = [scale | shift] (B, 1, 2D) as the FiLM's linear layer produces it.
pub fn film_residual(h: &Tensor, y: &Tensor, ss: &Tensor) -> Result<Tensor> {
    h.contiguous()?
        .apply_op3_no_bwd(&y.contiguous()?, &ss.contiguous()?, &FilmResidual)
}

struct FilmResidual;

impl CustomOp3 for FilmResidual {
    fn name(&self) -> &'static str {
        "film-residual"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let h = f32_slice(s1, l1, "film")?;
        let y = f32_slice(s2, l2, "film")?;
        let ss = f32_slice(s3, l3, "film")?;
        let (b, l, d) = l1.shape().dims3()?;
        if l2.shape() != l1.shape() || l3.shape().dims() != [b, 1, 2 * d] {
            candle_core::bail!(
                "film: h {:?}, y {:?}, scale|shift {:?}",
                l1.shape(),
                l2.shape(),
                l3.shape()
            );
        }
        let mut out = vec![0f32; h.len()];
        // one task per batch row block: each row of that block shares its scale and shift
        out.par_chunks_mut(l * d)
            .zip(h.par_chunks(l * d).zip(y.par_chunks(l * d)))
            .enumerate()
            .for_each(|(bi, (o, (h, y)))| {
                let scale = &ss[bi * 2 * d..bi * 2 * d + d];
                let shift = &ss[bi * 2 * d + d..(bi + 1) * 2 * d];
                for ((o, h), y) in o
                    .chunks_exact_mut(d)
                    .zip(h.chunks_exact(d))
                    .zip(y.chunks_exact(d))
                {
                    for i in 0..d {
                        o[i] = h[i] + (y[i] * (1.0 + scale[i]) + shift[i]);
                    }
                }
            });
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use candle_core::{Device, Module};

    /// Largest absolute difference of two f32 tensors (the fused kernels' tests share it).
    pub(crate) fn max_abs(a: &Tensor, b: &Tensor) -> f32 {
        (a - b)
            .unwrap()
            .abs()
            .unwrap()
            .flatten_all()
            .unwrap()
            .max(0)
            .unwrap()
            .to_scalar::<f32>()
            .unwrap()
    }

    #[test]
    fn erf_is_within_5e7_of_the_true_erf() {
        let mut worst = 0f64;
        for i in -60_000..=60_000 {
            let x = i as f32 * 1e-4; // [-6, 6]
            let want = libm_erf(x as f64);
            worst = worst.max((erf(x) as f64 - want).abs());
        }
        assert!(worst < 5e-7, "max abs error {worst}");
        // saturates (to within an ulp of ±1) and stays odd
        assert!((erf(10.0) - 1.0).abs() <= 1.2e-7 && erf(-10.0) == -erf(10.0));
        assert_eq!(erf(0.0), 0.0);
    }

    /// erf by its Taylor series (|x| <= 3) or continued fraction of erfc, in f64: an
    /// independent reference accurate far beyond f32.
    fn libm_erf(x: f64) -> f64 {
        if x.abs() > 3.0 {
            // erfc(x) = exp(-x²)/(x√π) · 1/(1 + 1/(2x²)/(1 + 2/(2x²)/(1 + …)))
            let a = x.abs();
            let mut f = 0.0;
            for k in (1..60).rev() {
                f = (k as f64 / 2.0) / (a + f);
            }
            let erfc = (-a * a).exp() / std::f64::consts::PI.sqrt() / (a + f);
            return x.signum() * (1.0 - erfc);
        }
        let mut term = x;
        let mut sum = x;
        for n in 1..200 {
            term *= -x * x / n as f64;
            sum += term / (2 * n + 1) as f64;
        }
        sum * 2.0 / std::f64::consts::PI.sqrt()
    }

    #[test]
    fn gelu_matches_candle_exact_gelu() {
        let x = Tensor::randn(0f32, 3.0, (7, 300), &Device::Cpu).unwrap();
        let err = max_abs(&gelu_erf(&x).unwrap(), &x.gelu_erf().unwrap());
        assert!(err < 2e-6, "{err}");
    }

    #[test]
    fn dense_matches_linear() {
        let dev = Device::Cpu;
        for (rows, k, n) in [(3, 5, 4), (240, 512, 1024)] {
            let x = Tensor::randn(0f32, 1.0, (2, rows, k), &dev).unwrap();
            let w = Tensor::randn(0f32, 1.0, (n, k), &dev).unwrap();
            let b = Tensor::randn(0f32, 1.0, n, &dev).unwrap();
            let want = candle_nn::Linear::new(w.clone(), Some(b.clone()))
                .forward(&x)
                .unwrap();
            let wt = w.t().unwrap().contiguous().unwrap();
            let got = dense(&x, &wt, &b).unwrap();
            assert_eq!(got.dims(), &[2, rows, n]);
            let err = max_abs(&got, &want);
            assert!(err < 1e-4 * (k as f32).sqrt(), "{rows}x{k}x{n}: {err}");
        }
        let x = Tensor::zeros((2, 3), candle_core::DType::F32, &dev).unwrap();
        let wt = Tensor::zeros((4, 5), candle_core::DType::F32, &dev).unwrap();
        let b = Tensor::zeros(5, candle_core::DType::F32, &dev).unwrap();
        assert!(dense(&x, &wt, &b).is_err());
    }

    #[test]
    fn film_residual_matches_the_unfused_ops() {
        let dev = Device::Cpu;
        let h = Tensor::randn(0f32, 1.0, (3, 11, 8), &dev).unwrap();
        let y = Tensor::randn(0f32, 1.0, (3, 11, 8), &dev).unwrap();
        let ss = Tensor::randn(0f32, 1.0, (3, 1, 16), &dev).unwrap();
        let (scale, shift) = (ss.narrow(2, 0, 8).unwrap(), ss.narrow(2, 8, 8).unwrap());
        let want = (&h
            + y.broadcast_mul(&(scale + 1.0).unwrap())
                .unwrap()
                .broadcast_add(&shift)
                .unwrap())
        .unwrap();
        let got = film_residual(&h, &y, &ss).unwrap();
        assert!(max_abs(&got, &want) < 1e-6);
        assert!(film_residual(&h, &y, &ss.narrow(2, 0, 8).unwrap()).is_err());
    }
}
