//! The cosine schedule, DDIM pairs and one DDIM step against golden/diffusion.

use crate::common::*;
use dancebot_gcdance::diffusion::{cosine_betas_f64, Schedule, DDIM_STEPS, T_STEPS};

fn vec_f32(rel: &str) -> Vec<f32> {
    npy_f32(rel).to_vec1().unwrap()
}

fn assert_rel(name: &str, got: &[f32], want: &[f32], rel: f32) -> f32 {
    assert_eq!(got.len(), want.len(), "{name}");
    let mut worst = 0f32;
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        let e = (a - b).abs() / b.abs().max(1e-30);
        let ok = a == b || e <= rel;
        assert!(ok, "{name}[{i}]: {a} vs {b} (rel {e})");
        if a != b {
            worst = worst.max(e);
        }
    }
    worst
}

#[test]
fn schedule_buffers_match_official() {
    let s = Schedule::cosine(T_STEPS);
    let betas64: Vec<f64> = npy("diffusion/betas_f64.npy").to_vec1().unwrap();
    for (a, b) in cosine_betas_f64(T_STEPS).iter().zip(&betas64) {
        // libm cos may differ from torch's in the last bits; the f32 cast below is bit-exact.
        assert!((a - b).abs() <= 1e-12 * b.abs() + 1e-18, "{a} {b}");
    }
    assert_eq!(s.betas, vec_f32("diffusion/betas.npy"), "betas bit-exact");
    assert_eq!(
        s.alphas_cumprod,
        vec_f32("diffusion/alphas_cumprod.npy"),
        "alphas_cumprod bit-exact (f64 cumprod)"
    );
    let cases: [(&str, &Vec<f32>); 11] = [
        ("alphas_cumprod_prev", &s.alphas_cumprod_prev),
        ("sqrt_alphas_cumprod", &s.sqrt_alphas_cumprod),
        (
            "sqrt_one_minus_alphas_cumprod",
            &s.sqrt_one_minus_alphas_cumprod,
        ),
        (
            "log_one_minus_alphas_cumprod",
            &s.log_one_minus_alphas_cumprod,
        ),
        ("sqrt_recip_alphas_cumprod", &s.sqrt_recip_alphas_cumprod),
        (
            "sqrt_recipm1_alphas_cumprod",
            &s.sqrt_recipm1_alphas_cumprod,
        ),
        ("posterior_variance", &s.posterior_variance),
        (
            "posterior_log_variance_clipped",
            &s.posterior_log_variance_clipped,
        ),
        ("posterior_mean_coef1", &s.posterior_mean_coef1),
        ("posterior_mean_coef2", &s.posterior_mean_coef2),
        ("betas", &s.betas),
    ];
    for (name, got) in cases {
        let w = assert_rel(name, got, &vec_f32(&format!("diffusion/{name}.npy")), 2e-6);
        println!("{name:34} worst rel {w:.2e}");
    }
}

#[test]
fn ddim_pairs_and_coefficients_match_official() {
    let s = Schedule::cosine(T_STEPS);
    let pairs = s.ddim_pairs(DDIM_STEPS);
    let want = npy_i64("diffusion/ddim_time_pairs.npy");
    let got: Vec<i64> = pairs.iter().flat_map(|&(a, b)| [a, b]).collect();
    assert_eq!(got, want);
    let coefs: Vec<f32> = npy_f32("diffusion/ddim_coefs.npy")
        .flatten_all()
        .unwrap()
        .to_vec1()
        .unwrap();
    for (k, &(t, tn)) in pairs.iter().enumerate() {
        if tn < 0 {
            continue;
        }
        let (sigma, c) = s.ddim_sigma_c(t, tn, 1.0);
        let row = &coefs[4 * k..4 * k + 4];
        assert_eq!(row[0], s.alphas_cumprod[t as usize]);
        assert!((sigma - row[2]).abs() <= 2e-6 * row[2].abs(), "sigma {k}");
        assert!((c - row[3]).abs() <= 2e-6 * row[3].abs().max(1e-3), "c {k}");
    }
}

#[test]
fn one_ddim_step_and_q_sample_match_official() {
    let s = Schedule::cosine(T_STEPS);
    let tt = npy_i64("diffusion/step_time.npy");
    let x_t = npy_f32("diffusion/step_x_t.npy");
    let out = npy_f32("diffusion/step_model_out.npy");
    let z = npy_f32("diffusion/step_z.npy");
    let (x_next, x0, eps) = s
        .ddim_step(&x_t, &out, tt[0], tt[1], 1.0, true, &z)
        .unwrap();
    let d0 = max_abs_diff(&x0, &npy_f32("diffusion/step_x_start_clamped.npy"));
    let de = max_abs_diff(&eps, &npy_f32("diffusion/step_pred_noise.npy"));
    let dn = max_abs_diff(&x_next, &npy_f32("diffusion/step_x_next.npy"));
    let qt = npy_i64("diffusion/q_t.npy");
    let q = s
        .q_sample(
            &npy_f32("diffusion/step_q_x0.npy"),
            &qt,
            &npy_f32("diffusion/step_q_eps.npy"),
        )
        .unwrap();
    let dq = max_abs_diff(&q, &npy_f32("diffusion/step_q_xt.npy"));
    println!("ddim step: x0 {d0:.2e} eps {de:.2e} x_next {dn:.2e} q_sample {dq:.2e}");
    for d in [d0, de, dn, dq] {
        assert!(d <= 1e-6, "{d}");
    }
    // The clamp switch: without it, x0 is the raw output.
    let (_, raw, _) = s
        .ddim_step(&x_t, &out, tt[0], tt[1], 1.0, false, &z)
        .unwrap();
    assert_eq!(max_abs_diff(&raw, &out), 0.0);
}
