//! Helpers shared by the golden tests.
#![allow(dead_code)]

use candle_core::{DType, Device, Tensor};
use dancebot_gcdance::model::SeqModel;
use std::path::{Path, PathBuf};

pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

pub fn golden(rel: &str) -> PathBuf {
    shared().join("golden").join(rel)
}

pub fn npy(rel: &str) -> Tensor {
    Tensor::read_npy(golden(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

pub fn npy_f32(rel: &str) -> Tensor {
    npy(rel).to_dtype(DType::F32).unwrap()
}

pub fn npy_i64(rel: &str) -> Vec<i64> {
    npy(rel)
        .to_dtype(DType::I64)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap()
}

/// max |a - b| over all elements (shapes must match).
pub fn max_abs_diff(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims(), "shape mismatch");
    let a = a
        .to_device(&Device::Cpu)
        .unwrap()
        .to_dtype(DType::F32)
        .unwrap();
    let b = b
        .to_device(&Device::Cpu)
        .unwrap()
        .to_dtype(DType::F32)
        .unwrap();
    (a - b)
        .unwrap()
        .abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar()
        .unwrap()
}

/// Classifier-free guidance through the model's one guided forward (condition prepared
/// for this call only).
pub fn guided(
    m: &SeqModel,
    x: &Tensor,
    cond: &Tensor,
    t: &[i64],
    text: &Tensor,
    w: f64,
) -> candle_core::Result<Tensor> {
    let p = m.prepare_guided(cond, text)?;
    m.guided_forward(x, t, &p, w)
}

/// Reference guidance as the official code does it: two separate passes.
pub fn guided_sequential(
    m: &SeqModel,
    x: &Tensor,
    cond: &Tensor,
    t: &[i64],
    text: &Tensor,
    w: f64,
) -> candle_core::Result<Tensor> {
    let u = m.forward(x, cond, t, text, false)?;
    let c = m.forward(x, cond, t, text, true)?;
    &u + ((c - &u)? * w)?
}

/// Reference guidance through the plain (uncached) forward pass, one 2B batch.
pub fn guided_uncached(
    m: &SeqModel,
    x: &Tensor,
    cond: &Tensor,
    t: &[i64],
    text: &Tensor,
    w: f64,
) -> candle_core::Result<Tensor> {
    let b = x.dim(0)?;
    let x2 = Tensor::cat(&[x, x], 0)?;
    let c2 = Tensor::cat(&[cond, cond], 0)?;
    let txt2 = Tensor::cat(&[text, text], 0)?;
    let t2: Vec<i64> = t.iter().chain(t.iter()).copied().collect();
    let mut keep = vec![0f32; b];
    keep.extend(std::iter::repeat_n(1f32, b));
    let keep = Tensor::from_vec(keep, 2 * b, x.device())?;
    let out = m.forward_masked(&x2, &c2, &t2, &txt2, &keep, &keep, None)?;
    let u = out.narrow(0, 0, b)?;
    let c = out.narrow(0, b, b)?;
    &u + ((c - &u)? * w)?
}
