//! `dancebot genres [--classify TEXT]`: the 16 FineDance genres, or free text → genre.
use clap::Args;
use dancebot_gcdance::genre::{classify, Genre};
use std::process::ExitCode;

#[derive(Args)]
#[command(
    after_help = "Examples:\n  dancebot genres\n  dancebot genres --classify \"graceful Dai folk dance with flowing arms\" --json"
)]
pub struct GenresArgs {
    /// Classify a free-text description ("sharp robotic hits", "k-pop", ...) into a
    /// genre. Exit code 2 when nothing matches well (the closest genres are listed).
    #[arg(long, value_name = "TEXT")]
    classify: Option<String>,
}

pub fn run(args: GenresArgs, json: bool) -> anyhow::Result<ExitCode> {
    match args.classify {
        None => {
            if json {
                let rows: Vec<_> = Genre::ALL
                    .iter()
                    .map(|g| {
                        serde_json::json!({
                            "index": g.index(), "genre": g.name(), "family": format!("{:?}", g.family()),
                            "prompt": g.prompt(), "summary": g.summary(),
                        })
                    })
                    .collect();
                println!("{}", serde_json::to_string_pretty(&rows)?);
            } else {
                for g in Genre::ALL {
                    println!(
                        "{:2}  {:13} {:17} {}",
                        g.index(),
                        g.name(),
                        format!("{:?}", g.family()),
                        g.summary()
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(text) => {
            let c = classify(&text);
            let closest: Vec<_> = c
                .closest(3)
                .iter()
                .map(|(g, p)| serde_json::json!({"genre": g.name(), "probability": p}))
                .collect();
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({
                        "text": text, "genre": c.genre.map(|g| g.name()), "confidence": c.confidence,
                        "evidence": c.evidence, "closest": closest,
                    }))?
                );
            } else {
                let list = c
                    .closest(3)
                    .iter()
                    .map(|(g, p)| format!("{g} {:.0}%", p * 100.0))
                    .collect::<Vec<_>>()
                    .join(", ");
                match c.genre {
                    Some(g) => println!(
                        "{g} (confidence {:.0}%; closest: {list})",
                        c.confidence * 100.0
                    ),
                    None => println!("no genre matches {text:?} well; closest: {list}"),
                }
            }
            Ok(if c.genre.is_some() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(2)
            })
        }
    }
}
