//! Helpers: locate shared/ and read .npy files.

use std::path::{Path, PathBuf};

pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

pub fn golden(rel: &str) -> PathBuf {
    shared().join("golden").join(rel)
}

/// Reads an .npy as f64 (f32, f64 or i64 on disk) with its shape.
pub fn npy(rel: &str) -> (Vec<f64>, Vec<usize>) {
    let path = golden(rel);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let file = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape: Vec<usize> = file.shape().iter().map(|&d| d as usize).collect();
    let descr = file.dtype().descr();
    let data = match descr.trim_matches(|c| c == '\'' || c == '"') {
        "<f4" => file
            .into_vec::<f32>()
            .unwrap()
            .into_iter()
            .map(f64::from)
            .collect(),
        "<f8" => file.into_vec::<f64>().unwrap(),
        "<i8" => file
            .into_vec::<i64>()
            .unwrap()
            .into_iter()
            .map(|v| v as f64)
            .collect(),
        other => panic!("{rel}: unexpected dtype {other}"),
    };
    (data, shape)
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
