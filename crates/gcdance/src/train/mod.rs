//! Training GCDance on one machine (CPU, or one CUDA GPU): losses, multi-task balancing,
//! optimizers, EMA, checkpoints with full resume, and the dataset of 120-frame windows.
//!
//! Spec: gcdance-spec.md §6 (losses, MTL, Adan, loop) and §9 (the resume and Nash bugs this
//! port fixes). Scale-out stays with the official PyTorch + accelerate recipe.

pub mod checkpoint;
pub mod dataset;
pub mod ema;
pub mod fk;
pub mod losses;
pub mod mtl;
pub mod optim;
pub mod run;
pub mod session;
pub mod trainer;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod testutil;

pub use checkpoint::{Checkpoint, CheckpointState};
pub use dataset::{Dataset, DatasetOptions};
pub use fk::SmplxFk;
pub use losses::{diffusion_losses, TaskLosses, EDGE_WEIGHTS};
pub use mtl::{aligned_mtl, nash_mtl, MtlMethod, MtlState};
pub use optim::{OptimConfig, Optimizer, OptimizerKind};
pub use run::{run, RunOptions, RunSummary, StopReason};
pub use trainer::{Batch, Denoiser, StepReport, TrainConfig, Trainer};
