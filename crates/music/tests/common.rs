use std::path::{Path, PathBuf};

pub fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

pub fn golden_music() -> PathBuf {
    shared().join("golden/music")
}

pub fn npy_f32(p: &Path) -> (Vec<u64>, Vec<f32>) {
    let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = npy.shape().to_vec();
    (shape, npy.into_vec::<f32>().unwrap())
}

pub fn npy_i64(p: &Path) -> Vec<i64> {
    let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    npyz::NpyFile::new(&bytes[..])
        .unwrap()
        .into_vec::<i64>()
        .unwrap()
}

pub fn frames(p: &Path) -> Vec<usize> {
    npy_i64(p).into_iter().map(|v| v as usize).collect()
}

/// Every golden case folder: the synthetic signal and the six real clips.
pub fn golden_cases() -> Vec<PathBuf> {
    let mut v = vec![golden_music().join("synthetic")];
    let mut real: Vec<PathBuf> = std::fs::read_dir(golden_music().join("real"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    real.sort();
    v.extend(real);
    v
}

pub fn meta() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(golden_music().join("meta.json")).unwrap())
        .unwrap()
}

pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).abs())
        .fold(0.0, f64::max)
}
