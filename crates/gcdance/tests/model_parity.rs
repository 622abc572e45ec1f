//! Parity of the candle SeqModel with the official PyTorch code (golden/model, README §4).

use crate::common::*;
use candle_core::Device;
use dancebot_gcdance::checkpoint::Checkpoint;
use dancebot_gcdance::model::{Trace, GUIDANCE_WEIGHT};

#[test]
fn small_model_matches_official_outputs_and_intermediates() {
    let ck = Checkpoint::load(&golden("model/small.safetensors")).unwrap();
    assert_eq!(ck.config.latent_dim, 64);
    assert_eq!(ck.config.num_heads, 4);
    let m = &ck.model;
    let x = npy_f32("model/small_x.npy");
    let cond = npy_f32("model/small_cond.npy");
    let text = npy_f32("model/small_text.npy");
    let t = npy_i64("model/small_t.npy");

    // Intermediates of the conditional pass.
    let b = x.dim(0).unwrap();
    let keep = candle_core::Tensor::ones(b, candle_core::DType::F32, &Device::Cpu).unwrap();
    let mut trace = Trace::new();
    let out = m
        .forward_masked(&x, &cond, &t, &text, &keep, &keep, Some(&mut trace))
        .unwrap();
    let want = candle_core::safetensors::load(
        golden("model/small_intermediates_cond.safetensors"),
        &Device::Cpu,
    )
    .unwrap();
    let mut worst = (String::new(), 0f32);
    for (k, v) in &want {
        let got = trace
            .get(k)
            .unwrap_or_else(|| panic!("no intermediate {k}"));
        let d = max_abs_diff(got, v);
        println!("{k:32} max abs diff {d:.2e}");
        assert!(d <= 1e-5, "{k}: {d}");
        if d > worst.1 {
            worst = (k.clone(), d);
        }
    }
    println!(
        "small intermediates: {} tensors, worst {} {:.2e}",
        want.len(),
        worst.0,
        worst.1
    );

    let d_cond = max_abs_diff(&out, &npy_f32("model/small_out_cond.npy"));
    let d_unc = max_abs_diff(
        &m.forward(&x, &cond, &t, &text, false).unwrap(),
        &npy_f32("model/small_out_uncond.npy"),
    );
    let d_g = max_abs_diff(
        &guided(m, &x, &cond, &t, &text, GUIDANCE_WEIGHT).unwrap(),
        &npy_f32("model/small_out_guided.npy"),
    );
    let d_gs = max_abs_diff(
        &guided_sequential(m, &x, &cond, &t, &text, GUIDANCE_WEIGHT).unwrap(),
        &npy_f32("model/small_out_guided.npy"),
    );
    println!("small outputs max abs diff: cond {d_cond:.2e} uncond {d_unc:.2e} guided {d_g:.2e} (sequential {d_gs:.2e})");
    for d in [d_cond, d_unc, d_g, d_gs] {
        assert!(d <= 1e-4, "{d}");
    }
}

/// Full official configuration with the 87.6 M splitmix64 weights of the manifest.
#[test]
fn full_prng_model_matches_official_outputs() {
    let dev = Device::Cpu;
    let tensors = dancebot_gcdance::prng::tensors_from_manifest(
        &golden("model/full_prng_manifest.json"),
        &dev,
    )
    .unwrap();
    let n_params: usize = tensors.values().map(|t| t.elem_count()).sum();
    assert_eq!(n_params, 87_636_863);
    let ck = Checkpoint::from_tensors(
        &golden("model/full_prng_manifest.json"),
        tensors,
        None,
        &dev,
    )
    .unwrap();
    assert_eq!(ck.config, dancebot_gcdance::config::ModelConfig::official());
    let m = &ck.model;
    let x = npy_f32("model/full_prng_x.npy");
    let cond = npy_f32("model/full_prng_cond.npy");
    let text = npy_f32("model/full_prng_text.npy");
    let t = npy_i64("model/full_prng_t.npy");
    let b = x.dim(0).unwrap();
    let keep = candle_core::Tensor::ones(b, candle_core::DType::F32, &dev).unwrap();
    let mut trace = Trace::new();
    let out = m
        .forward_masked(&x, &cond, &t, &text, &keep, &keep, Some(&mut trace))
        .unwrap();
    for k in [
        "input_projection",
        "memory_norm_cond",
        "tvec",
        "l0_sa_q_rot",
        "l0_sa_out",
        "l0_ca_k_rot",
        "l0_ca_out",
        "l0_ff_out",
        "l0_out",
        "final_layer",
    ] {
        let got = trace[&format!("body.{k}")].get(0).unwrap();
        let d = max_abs_diff(
            &got,
            &npy_f32(&format!("model/full_prng_inter_body_{k}.npy")),
        );
        println!("full body.{k:20} max abs diff {d:.2e}");
        assert!(d <= 1e-4, "{k}: {d}");
    }
    let d_cond = max_abs_diff(&out, &npy_f32("model/full_prng_out_cond.npy"));
    let d_unc = max_abs_diff(
        &m.forward(&x, &cond, &t, &text, false).unwrap(),
        &npy_f32("model/full_prng_out_uncond.npy"),
    );
    let d_g = max_abs_diff(
        &guided(m, &x, &cond, &t, &text, GUIDANCE_WEIGHT).unwrap(),
        &npy_f32("model/full_prng_out_guided.npy"),
    );
    // The sampler's path: step-invariant memory prepared once (guided above uses
    // it too); and the plain uncached batch for comparison.
    let pc = m.prepare(&cond, &text, true).unwrap();
    let d_pc = max_abs_diff(
        &m.forward_prepared(&x, &t, &pc).unwrap(),
        &npy_f32("model/full_prng_out_cond.npy"),
    );
    let pu = m.prepare(&cond, &text, false).unwrap();
    let d_pu = max_abs_diff(
        &m.forward_prepared(&x, &t, &pu).unwrap(),
        &npy_f32("model/full_prng_out_uncond.npy"),
    );
    let d_gu = max_abs_diff(
        &guided_uncached(m, &x, &cond, &t, &text, GUIDANCE_WEIGHT).unwrap(),
        &npy_f32("model/full_prng_out_guided.npy"),
    );
    println!("full outputs max abs diff: cond {d_cond:.2e} uncond {d_unc:.2e} guided {d_g:.2e}; prepared cond {d_pc:.2e} uncond {d_pu:.2e}; guided uncached {d_gu:.2e}");
    for d in [d_cond, d_unc, d_g, d_pc, d_pu, d_gu] {
        assert!(d <= 2e-4, "{d}");
    }
}

#[test]
fn rotary_and_timestep_tables_match_official() {
    let f = dancebot_gcdance::model::layers::rotary_freqs(512);
    let want: Vec<f32> = npy_f32("model/rotary_freqs_512.npy").to_vec1().unwrap();
    // torch's pow may round differently in the last bit: allow 2 ulp.
    for (a, b) in f.iter().zip(&want) {
        assert!(
            (a - b).abs() <= 2.0 * f32::EPSILON * b.abs(),
            "rotary freq {a} vs {b}"
        );
    }
    let emb = dancebot_gcdance::model::sinusoidal(&[17, 823], 512);
    let got = candle_core::Tensor::from_vec(emb, (2, 512), &Device::Cpu).unwrap();
    let d = max_abs_diff(&got, &npy_f32("model/sinusoidal_emb_512_t17_823.npy"));
    assert!(d <= 1e-5, "sinusoidal {d}");
}

#[test]
fn convert_round_trip_keeps_outputs_and_adds_table() {
    let dir = std::env::temp_dir().join(format!("gcdance-convert-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("table.json");
    let rows: Vec<Vec<f32>> = (0..16)
        .map(|g| (0..64).map(|i| (g * 64 + i) as f32 * 1e-3).collect())
        .collect();
    std::fs::write(&table, serde_json::to_string(&rows).unwrap()).unwrap();
    let out = dir.join("small_converted.safetensors");
    let s = dancebot_gcdance::checkpoint::convert(
        &golden("model/small.safetensors"),
        &out,
        Some(&table),
    )
    .unwrap();
    // 567,487 parameters + six rotary.freqs buffers (3 per decoder, 32 values each).
    assert_eq!(s.parameters, 567_487 + 6 * 32);
    let a = Checkpoint::load(&golden("model/small.safetensors")).unwrap();
    let b = Checkpoint::load(&out).unwrap();
    assert_eq!(a.config, b.config);
    let g = b.genres.as_ref().expect("table embedded");
    assert_eq!(
        g.row(dancebot_gcdance::genre::Genre::Wei)[0],
        (15 * 64) as f32 * 1e-3
    );
    let x = npy_f32("model/small_x.npy");
    let cond = npy_f32("model/small_cond.npy");
    let text = npy_f32("model/small_text.npy");
    let t = npy_i64("model/small_t.npy");
    let ya = a.model.forward(&x, &cond, &t, &text, true).unwrap();
    let yb = b.model.forward(&x, &cond, &t, &text, true).unwrap();
    assert_eq!(max_abs_diff(&ya, &yb), 0.0);
    // Bad inputs name the file.
    let e = Checkpoint::load(&dir.join("missing.safetensors"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.safetensors"), "{e}");
    let junk = dir.join("junk.pt");
    std::fs::write(&junk, b"not a zip").unwrap();
    let e = Checkpoint::load(&junk).unwrap_err().to_string();
    assert!(e.contains("junk.pt") && e.contains("PyTorch"), "{e}");
}
