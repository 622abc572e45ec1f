//! A real torch-written official-layout checkpoint (fixtures/official_pt/make_fixture.py:
//! torch 2.15 `torch.save` of {ema_state_dict, model_state_dict, optimizer_state_dict,
//! normalizer}, small widths, splitmix64 weights) read directly and through `convert`.

use crate::common::guided;
use candle_core::{DType, Device, Tensor};
use dancebot_gcdance::checkpoint::{self, Checkpoint};
use dancebot_gcdance::model::layers::rotary_freqs;
use dancebot_gcdance::model::SeqModel;
use dancebot_gcdance::prng::splitmix_values;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/official_pt")
        .join(name)
}

fn manifest() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixture("manifest.json")).unwrap()).unwrap()
}

fn shape(t: &serde_json::Value) -> Vec<usize> {
    t["shape"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect()
}

/// The values torch saved under ema_state_dict, regenerated (checked against the manifest).
fn expected(seed_field: &str) -> HashMap<String, Vec<f32>> {
    let m = manifest();
    let mut out = HashMap::new();
    for t in m["tensors"].as_array().unwrap() {
        let key = t["key"].as_str().unwrap().to_string();
        let n: usize = shape(t).iter().product();
        let v = if t["kind"] == "rotary_freqs" {
            rotary_freqs(2 * n)
        } else {
            let seed = t.get(seed_field).unwrap_or(&t["seed"]).as_u64().unwrap();
            let v = splitmix_values(
                seed,
                n,
                t["offset"].as_f64().unwrap(),
                t["scale"].as_f64().unwrap(),
            );
            if seed_field == "seed" {
                for (i, w) in t["check_first"].as_array().unwrap().iter().enumerate() {
                    assert_eq!(v[i], w.as_f64().unwrap() as f32, "{key}");
                }
            }
            v
        };
        out.insert(key, v);
    }
    out
}

fn values(t: &Tensor) -> Vec<f32> {
    t.to_dtype(DType::F32)
        .unwrap()
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap()
}

fn assert_same_tensors(got: &HashMap<String, Tensor>, want: &HashMap<String, Vec<f32>>) {
    assert_eq!(got.len(), want.len(), "key count");
    for (k, w) in want {
        let g = got.get(k).unwrap_or_else(|| panic!("missing {k}"));
        let g = values(g);
        if k.ends_with("rotary.freqs") {
            // torch computed 1/10000^(2i/d) itself; ours may differ in the last ulp.
            for (a, b) in g.iter().zip(w) {
                assert!((a - b).abs() <= 2e-7 * b.abs(), "{k}: {a} vs {b}");
            }
        } else {
            assert!(g == *w, "{k}: values differ from what torch saved");
        }
    }
}

#[test]
fn torch_written_pt_reads_ema_weights_exactly() {
    let (t, meta) = checkpoint::read_tensors(&fixture("gcdance_small_official.pt")).unwrap();
    assert!(meta.is_empty());
    let ema = expected("seed");
    assert_eq!(ema.len(), 162);
    assert_same_tensors(&t, &ema);
    // model_state_dict differs in the final layers: make sure those came from the EMA.
    let model = expected("model_seed");
    let k = "network.hand_net.final_layer.weight";
    assert_ne!(values(&t[k]), model[k]);
}

fn inputs(b: usize, d: usize) -> (Tensor, Tensor, Tensor) {
    let dev = Device::Cpu;
    let x = Tensor::from_vec(
        splitmix_values(7, b * 120 * 319, 0.0, 1.0),
        (b, 120, 319),
        &dev,
    );
    let c = Tensor::from_vec(
        splitmix_values(8, b * 120 * (d + 193), 0.0, 0.5),
        (b, 120, d + 193),
        &dev,
    );
    let txt = Tensor::from_vec(splitmix_values(9, b * d, 0.0, 0.4), (b, d), &dev);
    (x.unwrap(), c.unwrap(), txt.unwrap())
}

#[test]
fn pt_builds_the_model_and_converts_to_identical_safetensors() {
    let pt = fixture("gcdance_small_official.pt");
    let ck = Checkpoint::load(&pt).unwrap();
    let c = &ck.config;
    assert_eq!(
        (
            c.latent_dim,
            c.ff_size,
            c.num_layers,
            c.num_heads,
            c.seq_len,
            c.cond_feature_dim
        ),
        (64, 128, 2, 8, 120, 257)
    );
    // Same weights straight from the PRNG: bit-identical outputs.
    let tensors: HashMap<String, Tensor> = expected("seed")
        .into_iter()
        .map(|(k, v)| {
            let n = v.len();
            (k, Tensor::from_vec(v, n, &Device::Cpu).unwrap())
        })
        .collect();
    let shapes: HashMap<String, Vec<usize>> = manifest()["tensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| (t["key"].as_str().unwrap().to_string(), shape(t)))
        .collect();
    let tensors: HashMap<String, Tensor> = tensors
        .into_iter()
        .map(|(k, t)| {
            let s = shapes[&k].clone();
            (k, t.reshape(s).unwrap())
        })
        .collect();
    let reference = SeqModel::new(
        c,
        candle_nn::VarBuilder::from_tensors(tensors, DType::F32, &Device::Cpu),
    )
    .unwrap();
    let (x, cond, text) = inputs(2, 64);
    let t = [17i64, 823];
    let a = values(&guided(&ck.model, &x, &cond, &t, &text, 2.7).unwrap());
    let b = values(&guided(&reference, &x, &cond, &t, &text, 2.7).unwrap());
    assert!(a == b, "model from the .pt differs from the PRNG weights");
    assert!(a.iter().all(|v| v.is_finite()));

    let dir = std::env::temp_dir().join(format!("ptconv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("small.safetensors");
    let s = checkpoint::convert(&pt, &out, None).unwrap();
    assert_eq!(
        s.parameters,
        manifest()["n_parameters"].as_u64().unwrap() as usize + 6 * 32 // 3 rotary.freqs buffers per decoder
    );
    let (t2, meta) = checkpoint::read_tensors(&out).unwrap();
    assert!(meta.contains_key("config"));
    assert_same_tensors(&t2, &expected("seed"));
    let ck2 = Checkpoint::load(&out).unwrap();
    assert_eq!(ck2.config, ck.config);
    let c2 = values(&guided(&ck2.model, &x, &cond, &t, &text, 2.7).unwrap());
    assert!(c2 == a);

    // Another head count changes the model (and is recorded in the converted config).
    let out4 = dir.join("small4.safetensors");
    let s4 = checkpoint::convert_with_heads(&pt, &out4, None, Some(4)).unwrap();
    assert_eq!(s4.config.num_heads, 4);
    let ck4 = Checkpoint::load(&out4).unwrap();
    let c4 = values(&guided(&ck4.model, &x, &cond, &t, &text, 2.7).unwrap());
    assert!(c4 != a);
    // 7 heads do not divide 64: a clear error naming the file.
    let e = Checkpoint::load_with_heads(&pt, Some(7), &Device::Cpu)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("gcdance_small_official.pt") && e.contains("head"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
