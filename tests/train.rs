//! `dancebot train` end to end on real dance: two BVH clips from `shared/data/motion` in
//! genre folders, each with a real recording from `shared/data/music` beside it under the
//! clip's name (the clips come without their own music; the loader computes the STFT part
//! of the condition from that audio, Wav2CLIP stays zero). The run checkpoints, resumes
//! bit-identically, stops cleanly on Ctrl-C, and `dancebot generate` samples from its
//! checkpoint. Model steps are slow in debug builds: run with `--release` (as CI does).

use dancebot_gcdance::train::checkpoint;
use dancebot_gcdance::train::session::parse_device;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use crate::support::{scratch, shared, text};

/// `<dir>/Hiphop/jesse_dance.{bvh,ogg}`, `<dir>/Choreography/cmu_1006_dance_ballet.{bvh,ogg}`
/// as symlinks into shared/ (nothing is copied).
fn dataset(dir: &Path) -> PathBuf {
    let data = dir.join("data");
    let s = shared().join("data");
    for (genre, clip, audio) in [
        (
            "Hiphop",
            "motion/animated_drawings/jesse_dance.bvh",
            "music/librosa_data/admiralbob77_-_Choice_-_Drum-bass.ogg",
        ),
        (
            "Choreography",
            "motion/animated_drawings_history/cmu_1006_dance_ballet.bvh",
            "music/librosa_data/Kevin_MacLeod_-_P_I_Tchaikovsky_Dance_of_the_Sugar_Plum_Fairy.ogg",
        ),
    ] {
        let g = data.join(genre);
        std::fs::create_dir_all(&g).unwrap();
        let bvh = s.join(clip);
        let stem = bvh.file_stem().unwrap().to_string_lossy().to_string();
        std::os::unix::fs::symlink(&bvh, g.join(format!("{stem}.bvh"))).unwrap();
        std::os::unix::fs::symlink(s.join(audio), g.join(format!("{stem}.ogg"))).unwrap();
    }
    data
}

fn train(data: &Path, out: &Path, cache: &Path, steps: u64, extra: &[&str]) -> Output {
    let steps = steps.to_string();
    let mut args = vec![
        "train",
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
        "--model",
        "tiny",
        "--mtl",
        "aligned",
        "--batch-size",
        "2",
        "--lr",
        "1e-3",
        "--seed",
        "5",
        "--steps",
        &steps,
        "--checkpoint-every",
        "2",
    ];
    args.extend_from_slice(extra);
    Command::new(env!("CARGO_BIN_EXE_dancebot"))
        .args(&args)
        .output()
        .expect("run dancebot")
}

fn log_lines(out: &Path) -> Vec<serde_json::Value> {
    // complete lines only: the run may be writing the next one
    let text = std::fs::read_to_string(out.join("train-log.jsonl")).unwrap_or_default();
    let done = text.rfind('\n').map_or("", |i| &text[..i]);
    done.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// Live weights, EMA and optimizer state of two checkpoints are bit-identical.
fn assert_same_checkpoint(a: &Path, b: &Path) {
    let dev = parse_device("cpu").unwrap();
    let (x, y) = (
        checkpoint::load(a, &dev).unwrap(),
        checkpoint::load(b, &dev).unwrap(),
    );
    assert_eq!(x.state.step, y.state.step);
    assert_eq!(x.state.rng, y.state.rng);
    assert_eq!(x.state.cursor, y.state.cursor);
    for (what, p, q) in [
        ("model", &x.model, &y.model),
        ("ema", &x.ema, &y.ema),
        ("optimizer", &x.optimizer, &y.optimizer),
    ] {
        assert_eq!(p.len(), q.len(), "{what}");
        for (k, t) in p {
            let u: Vec<f32> = t.flatten_all().unwrap().to_vec1().unwrap();
            let v: Vec<f32> = q[k].flatten_all().unwrap().to_vec1().unwrap();
            assert!(
                u.iter().zip(&v).all(|(s, r)| s.to_bits() == r.to_bits()),
                "{what} {k} differs between {} and {}",
                a.display(),
                b.display()
            );
        }
    }
}

#[test]
fn train_checkpoints_resumes_bit_identically_and_generate_samples_from_it() {
    let dir = scratch("resume");
    let data = dataset(&dir);
    let cache = dir.join("cache");

    // 4 steps, checkpoints at 2 and 4
    let out = dir.join("run");
    let o = train(&data, &out, &cache, 4, &[]);
    assert!(o.status.success(), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("from 2 clips") && err.contains("0 without music"),
        "{err}"
    );
    for s in ["step-00000002", "step-00000004"] {
        assert!(out.join(s).join("ema.safetensors").is_file(), "{s} missing");
    }
    let log = log_lines(&out);
    assert_eq!(log.len(), 4, "one log line per step");
    for (i, l) in log.iter().enumerate() {
        assert_eq!(l["step"], i as u64 + 1);
        let losses = l["losses"].as_array().unwrap();
        let weights = l["weights"].as_array().unwrap();
        assert_eq!((losses.len(), weights.len()), (4, 4));
        assert!(losses.iter().all(|v| v.as_f64().unwrap().is_finite()));
        // Aligned-MTL weights, not the fixed EDGE ones
        assert_ne!(weights[0].as_f64().unwrap(), 0.636);
        assert!(l["steps_per_s"].as_f64().unwrap() > 0.0);
    }
    let ck = checkpoint::load(&out.join("step-00000004"), &parse_device("cpu").unwrap()).unwrap();
    assert_eq!(ck.state.step, 4);
    assert_eq!(ck.state.train.mtl.to_string(), "aligned");
    assert!(ck.genre_table.is_some(), "the genre table travels with it");
    assert!(checkpoint::trained_without_wav2clip(
        &out.join("step-00000004/ema.safetensors")
    ));

    // resume to 6 == an uninterrupted run of 6
    let o = train(&data, &out, &cache, 6, &["--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("at step 4"),
        "{}",
        text(&o)
    );
    assert_eq!(log_lines(&out).len(), 6);
    let straight = dir.join("straight");
    let o = train(&data, &straight, &cache, 6, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_checkpoint(&out.join("step-00000006"), &straight.join("step-00000006"));

    // the checkpoint folder is a generator checkpoint
    let pkl = dir.join("dance.pkl");
    let o = Command::new(env!("CARGO_BIN_EXE_dancebot"))
        .args([
            "--json", "generate", "--demo", "--genre", "jazz", "--steps", "2",
        ])
        .arg("--checkpoint")
        .arg(out.join("step-00000006"))
        .arg("--out")
        .arg(&pkl)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["generator"]["name"], "gcdance", "{v}");
    let detail = v["generator"]["detail"].as_str().unwrap();
    assert!(
        detail.contains("step-00000006") && detail.contains("Wav2CLIP"),
        "{detail}"
    );
    assert!(v["frames"].as_u64().unwrap() > 0);
    assert!(std::fs::metadata(&pkl).unwrap().len() > 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_writes_a_checkpoint_on_ctrl_c() {
    let dir = scratch("ctrlc");
    let data = dataset(&dir);
    let out = dir.join("run");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dancebot"))
        .args([
            "train",
            "--model",
            "tiny",
            "--mtl",
            "fixed",
            "--batch-size",
            "2",
        ])
        .args(["--steps", "1000000", "--checkpoint-every", "0", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while log_lines(&out).len() < 3 {
        assert!(
            t0.elapsed().as_secs() < 600,
            "no training progress in 10 minutes"
        );
        if let Some(status) = child.try_wait().unwrap() {
            panic!("train exited early: {status}");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    // SAFETY: plain kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let step: u64 = stdout
        .split("interrupted at step ")
        .nth(1)
        .and_then(|s| s.split(';').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("{}", text(&o)));
    assert!(step >= 3, "{stdout}");
    let ck = checkpoint::load(
        &out.join(checkpoint::checkpoint_name(step)),
        &parse_device("cpu").unwrap(),
    )
    .unwrap();
    assert_eq!(ck.state.step, step);
    assert_eq!(log_lines(&out).len() as u64, step);
    std::fs::remove_dir_all(&dir).unwrap();
}
