//! Multi-head attention for CPU inference as one fused op.
//!
//! candle runs attention as separate ops: copy each of q, k, v into (B, H, L, hd), scale q,
//! a batched matmul (one gemm call per head, each waking the thread pool), a softmax into a
//! new buffer, a second batched matmul, and a copy back to (B, L, H·hd). For the model's
//! small heads (L ≈ 120, hd = 64) those copies and the 2·B·H thread-pool round trips cost
//! more than the products themselves. Here every (batch, head) pair is one task on rayon's
//! pool: its q·kᵀ (scaled by the gemm itself), an in-place softmax and the product with v,
//! read from and written into the (B, L, H·hd) layouts directly, with single-threaded gemm.
//! Same arithmetic as the unfused path up to float rounding (checked in the tests below and
//! by the golden parity tests). No backward pass: training uses the differentiable path.

use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

/// softmax(q·kᵀ / √hd)·v per head; q (B, Lq, D), k and v (B, Lk, D), D = heads·hd, f32,
/// any batch and row strides with unit column stride. Output (B, Lq, D), contiguous.
pub fn attention(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize) -> Result<Tensor> {
    let unit_cols = |t: &Tensor| -> Result<Tensor> {
        if t.stride().last() == Some(&1) {
            Ok(t.clone())
        } else {
            t.contiguous()
        }
    };
    let (q, k, v) = (unit_cols(q)?, unit_cols(k)?, unit_cols(v)?);
    q.apply_op3_no_bwd(&k, &v, &FusedAttention { heads })
}

struct FusedAttention {
    heads: usize,
}

/// Batch and row strides of a (B, L, D) layout whose columns are contiguous.
struct View<'a> {
    data: &'a [f32],
    batch: usize,
    row: usize,
    dims: (usize, usize, usize),
}

fn view<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<View<'a>> {
    let data = match s {
        CpuStorage::F32(d) => &d[l.start_offset()..],
        _ => candle_core::bail!("fused attention: {what} must be f32"),
    };
    let dims = l.shape().dims3()?;
    let st = l.stride();
    if st[2] != 1 {
        candle_core::bail!("fused attention: {what} needs contiguous columns");
    }
    Ok(View {
        data,
        batch: st[0],
        row: st[1],
        dims,
    })
}

/// A raw output pointer shared by tasks that write disjoint (batch, head) column blocks.
#[derive(Clone, Copy)]
struct OutPtr(*mut f32);
// SAFETY: every task writes only its own (batch, head) block of the output; no two tasks
// touch the same element, and the buffer outlives the parallel loop.
unsafe impl Send for OutPtr {}
unsafe impl Sync for OutPtr {}

impl CustomOp3 for FusedAttention {
    fn name(&self) -> &'static str {
        "fused-attention"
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
        let q = view(s1, l1, "q")?;
        let k = view(s2, l2, "k")?;
        let v = view(s3, l3, "v")?;
        let (b, lq, d) = q.dims;
        let (bk, lk, dk) = k.dims;
        if bk != b || dk != d || v.dims != k.dims || d % self.heads != 0 {
            candle_core::bail!(
                "fused attention: q {:?}, k {:?}, v {:?} with {} heads",
                q.dims,
                k.dims,
                v.dims,
                self.heads
            );
        }
        let hd = d / self.heads;
        let scale = 1.0 / (hd as f32).sqrt();
        let mut out = vec![0f32; b * lq * d];
        let out_ptr = OutPtr(out.as_mut_ptr());
        (0..b * self.heads).into_par_iter().for_each_init(
            || vec![0f32; lq * lk],
            |scores, task| {
                let (bi, h) = (task / self.heads, task % self.heads);
                let qp = q.data[bi * q.batch + h * hd..].as_ptr();
                let kp = k.data[bi * k.batch + h * hd..].as_ptr();
                let vp = v.data[bi * v.batch + h * hd..].as_ptr();
                let out = out_ptr;
                // SAFETY: the pointers and strides describe in-bounds (L, hd) blocks of q,
                // k, v (checked shapes and strides above) and of `out` (row stride d);
                // `scores` is a private lq × lk buffer.
                unsafe {
                    // scores = scale · q_h · k_hᵀ
                    gemm::gemm(
                        lq,
                        lk,
                        hd,
                        scores.as_mut_ptr(),
                        1,
                        lk as isize,
                        false,
                        qp,
                        1,
                        q.row as isize,
                        kp,
                        k.row as isize,
                        1,
                        0.0,
                        scale,
                        false,
                        false,
                        false,
                        gemm::Parallelism::None,
                    );
                }
                for row in scores.chunks_exact_mut(lk) {
                    softmax_in_place(row);
                }
                unsafe {
                    // out_h = softmax(scores) · v_h
                    gemm::gemm(
                        lq,
                        hd,
                        lk,
                        out.0.add(bi * lq * d + h * hd),
                        1,
                        d as isize,
                        false,
                        scores.as_ptr(),
                        1,
                        lk as isize,
                        vp,
                        1,
                        v.row as isize,
                        0.0,
                        1.0,
                        false,
                        false,
                        false,
                        gemm::Parallelism::None,
                    );
                }
            },
        );
        Ok((CpuStorage::F32(out), Shape::from((b, lq, d))))
    }
}

fn softmax_in_place(row: &mut [f32]) {
    let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0f32;
    for x in row.iter_mut() {
        *x = (*x - max).exp();
        sum += *x;
    }
    let inv = 1.0 / sum;
    for x in row.iter_mut() {
        *x *= inv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, D};

    /// The unfused reference: split heads, scaled scores, softmax, weighted values.
    fn reference(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize) -> Tensor {
        let split = |x: &Tensor| {
            let (b, l, d) = x.dims3().unwrap();
            x.reshape((b, l, heads, d / heads))
                .unwrap()
                .transpose(1, 2)
                .unwrap()
                .contiguous()
                .unwrap()
        };
        let (b, lq, d) = q.dims3().unwrap();
        let hd = d / heads;
        let s = split(q)
            .matmul(&split(k).t().unwrap())
            .unwrap()
            .affine(1.0 / (hd as f64).sqrt(), 0.0)
            .unwrap();
        let p = candle_nn::ops::softmax(&s, D::Minus1).unwrap();
        p.matmul(&split(v))
            .unwrap()
            .transpose(1, 2)
            .unwrap()
            .reshape((b, lq, d))
            .unwrap()
    }

    #[test]
    fn matches_the_unfused_attention_on_strided_inputs() {
        let dev = Device::Cpu;
        let (b, lq, lk, heads, hd) = (3, 17, 23, 4, 8);
        let d = heads * hd;
        // q and k as views into a wider packed projection, as self-attention passes them
        let qk = Tensor::randn(0f32, 1.0, (b, lq, 2 * d), &dev).unwrap();
        let q = qk.narrow(2, 0, d).unwrap();
        let kv = Tensor::randn(0f32, 1.0, (b, lk, 2 * d), &dev).unwrap();
        let k = kv.narrow(2, d, d).unwrap();
        let v = Tensor::randn(0f32, 1.0, (b, lk, d), &dev).unwrap();
        let got = attention(&q, &k, &v, heads).unwrap();
        let want = reference(&q, &k, &v, heads);
        assert_eq!(got.dims(), &[b, lq, d]);
        let err = crate::model::cpu_ops::tests::max_abs(&got, &want);
        assert!(err < 1e-5, "max abs difference {err}");
    }

    #[test]
    fn large_logits_do_not_overflow() {
        let dev = Device::Cpu;
        let q = (Tensor::ones((1, 2, 4), candle_core::DType::F32, &dev).unwrap() * 300.0).unwrap();
        let k = Tensor::new(&[[[1f32, 1., 1., 1.], [-1., -1., -1., -1.]]], &dev).unwrap();
        let v = Tensor::new(&[[[1f32, 2., 3., 4.], [5., 6., 7., 8.]]], &dev).unwrap();
        let out = attention(&q, &k, &v, 1).unwrap();
        let o: Vec<f32> = out.flatten_all().unwrap().to_vec1().unwrap();
        // all weight on the first key: the output is its value row, for both queries
        assert_eq!(o, vec![1., 2., 3., 4., 1., 2., 3., 4.]);
    }

    #[test]
    fn mismatched_shapes_are_an_error() {
        let dev = Device::Cpu;
        let q = Tensor::zeros((1, 3, 8), candle_core::DType::F32, &dev).unwrap();
        let k = Tensor::zeros((1, 5, 6), candle_core::DType::F32, &dev).unwrap();
        assert!(attention(&q, &k, &k, 2).is_err());
        assert!(attention(&q, &q, &q, 3).is_err());
    }
}
