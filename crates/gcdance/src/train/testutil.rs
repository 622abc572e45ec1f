//! Test helpers: the shared golden folder, read in place.

use candle_core::{DType, Tensor};
use std::path::{Path, PathBuf};

/// `<repo>/../shared/golden/<rel>`.
pub fn golden(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/golden")
        .join(rel)
}

/// `<repo>/../shared/<rel>`.
#[allow(dead_code)]
pub fn shared(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared")
        .join(rel)
}

pub fn golden_json(rel: &str) -> serde_json::Value {
    let p = golden(rel);
    serde_json::from_str(
        &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

/// max |a − b| in f64 (shapes must have the same element count).
pub fn max_abs_diff(a: &Tensor, b: &Tensor) -> f64 {
    assert_eq!(
        a.elem_count(),
        b.elem_count(),
        "shapes {:?} vs {:?}",
        a.dims(),
        b.dims()
    );
    let a: Vec<f64> = a
        .flatten_all()
        .unwrap()
        .to_dtype(DType::F64)
        .unwrap()
        .to_vec1()
        .unwrap();
    let b: Vec<f64> = b
        .flatten_all()
        .unwrap()
        .to_dtype(DType::F64)
        .unwrap()
        .to_vec1()
        .unwrap();
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
