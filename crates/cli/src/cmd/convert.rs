//! `dancebot convert IN OUT.safetensors`: an official GCDance `.pt` (or any checkpoint we
//! read) to safetensors with the config and genre table inside.
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot convert gcdance_official.pt gcdance.safetensors\n  dancebot convert model.pt model.safetensors --genre-table clip_genres.npy"
)]
pub struct ConvertArgs {
    /// Input checkpoint: official `train-N.pt` (ema_state_dict is used) or .safetensors.
    input: PathBuf,
    /// Output .safetensors.
    output: PathBuf,
    /// Genre-embedding table to embed (16 × 512 CLIP text features; .safetensors/.npy/.json).
    #[arg(long, value_name = "FILE")]
    genre_table: Option<PathBuf>,
    /// Attention heads, for inputs without config metadata (official .pt files do not
    /// record it; default: the official 8). Widths and layer count come from the shapes.
    #[arg(long, value_name = "N")]
    heads: Option<usize>,
}

pub fn run(args: ConvertArgs, json: bool) -> anyhow::Result<ExitCode> {
    let s = dancebot_gcdance::checkpoint::convert_with_heads(
        &args.input,
        &args.output,
        args.genre_table.as_deref(),
        args.heads,
    )?;
    if json {
        println!(
            "{}",
            serde_json::json!({"input": args.input, "output": args.output, "parameters": s.parameters,
                "config": s.config, "genre_table": s.genre_table})
        );
    } else {
        println!(
            "{} -> {}: {} parameters, {} layers, width {}, {} heads, genre table {}",
            args.input.display(),
            args.output.display(),
            s.parameters,
            s.config.num_layers,
            s.config.latent_dim,
            s.config.num_heads,
            if s.genre_table {
                "included"
            } else {
                "absent (supply --genre-table)"
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}
