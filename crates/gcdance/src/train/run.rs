//! The training loop around [`Trainer::step`]: batches from the dataset, periodic
//! checkpoints, and a final checkpoint when asked to stop (Ctrl-C) or done.

use super::checkpoint;
use super::dataset::Dataset;
use super::trainer::{Denoiser, StepReport, Trainer};
use crate::GcDanceError;
use dancebot_motion::genre::Genre;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// How long to train and where to write.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Train until this many optimizer steps in total (a resumed run counts its old ones).
    pub total_steps: u64,
    /// Checkpoint every this many steps (0: only at the end / on stop).
    pub checkpoint_every: u64,
    /// Output folder (checkpoints go in `step-NNNNNNNN/` below it).
    pub out: PathBuf,
    /// The model's config JSON, stored with the weights.
    pub model_config_json: String,
    /// Genre table and Wav2CLIP note written into the weights files.
    pub extras: checkpoint::SaveExtras,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StopReason {
    Finished,
    Interrupted,
}

/// What the loop did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub stop: StopReason,
    pub steps: u64,
    pub last_checkpoint: PathBuf,
    pub last: Option<StepReport>,
}

/// Trains until `opts.total_steps` or until `stop` is set, checkpointing as configured and
/// always once at the end. `text` gives the text vector of a genre; `on_step` sees every
/// step (progress display).
pub fn run<M: Denoiser>(
    trainer: &mut Trainer<M>,
    data: &Dataset,
    text: &dyn Fn(Genre) -> Vec<f32>,
    opts: &RunOptions,
    stop: &AtomicBool,
    on_step: &mut dyn FnMut(&StepReport),
) -> Result<RunSummary, GcDanceError> {
    let mut last = None;
    let mut last_ckpt: Option<PathBuf> = None;
    let reason = loop {
        if stop.load(Ordering::SeqCst) {
            break StopReason::Interrupted;
        }
        if trainer.step >= opts.total_steps {
            break StopReason::Finished;
        }
        let idx = trainer
            .next_indices(data.len())
            .map_err(|problem| GcDanceError::TrainData {
                path: opts.out.clone(),
                problem,
            })?;
        let batch = data.batch(&idx, text, trainer.device())?;
        let report = trainer.step(&batch)?;
        if report.losses.iter().any(|l| !l.is_finite()) {
            let dir = save(trainer, opts)?;
            return Err(GcDanceError::TrainData {
                path: dir,
                problem: format!(
                    "loss became non-finite at step {}: {:?}",
                    report.step, report.losses
                ),
            });
        }
        on_step(&report);
        if opts.checkpoint_every > 0 && trainer.step.is_multiple_of(opts.checkpoint_every) {
            last_ckpt = Some(save(trainer, opts)?);
        }
        last = Some(report);
    };
    let already = last_ckpt
        .as_deref()
        .is_some_and(|p| p.ends_with(checkpoint::checkpoint_name(trainer.step)));
    let last_checkpoint = match last_ckpt {
        Some(p) if already => p,
        _ => save(trainer, opts)?,
    };
    Ok(RunSummary {
        stop: reason,
        steps: trainer.step,
        last_checkpoint,
        last,
    })
}

fn save<M: Denoiser>(trainer: &Trainer<M>, opts: &RunOptions) -> Result<PathBuf, GcDanceError> {
    checkpoint::save_with(
        trainer,
        &opts.model_config_json,
        &opts.extras,
        Path::new(&opts.out),
    )
}
