//! Helpers shared by the golden tests.
#![allow(dead_code)]

use candle_core::{DType, Device, Tensor};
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
