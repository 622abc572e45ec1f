//! The flag groups several verbs share, flattened into each (`#[command(flatten)]`), so a
//! flag has one name, default and help text everywhere.

use crate::pipeline::{GenerateOptions, SongSource};
use anyhow::Result;
use clap::{Args, ValueEnum};
use dancebot_gcdance::GeneratorSpec;
use dancebot_music::{AnalysisOptions, BeatMethod};
use dancebot_sim::Backend;
use std::path::PathBuf;

/// Where the song comes from (`generate`, `dance`).
#[derive(Args, Debug, Clone)]
pub struct SongArgs {
    /// Audio file (wav, flac, mp3, ogg).
    #[arg(long)]
    pub music: Option<PathBuf>,
    /// Use a short song the program synthesizes (drums, bass, chords at 120 BPM).
    #[arg(long)]
    pub demo: bool,
    #[command(flatten)]
    pub beats: BeatArgs,
}

impl SongArgs {
    /// `--music FILE` or `--demo`, exactly one, analysed as the beat flags say.
    pub fn source(&self) -> Result<SongSource> {
        SongSource::from_args(self.music.clone(), self.demo, self.beats.options()?)
    }
}

/// The beat tracker, and the user's tempo or beats when they know better (every verb that
/// analyses music).
#[derive(Args, Debug, Clone)]
pub struct BeatArgs {
    /// The song's tempo when you know it (BPM): the beat tracker keeps to it.
    #[arg(long)]
    pub bpm: Option<f64>,
    /// Your beats, used as they are: one time (s) per line, optionally its number in the
    /// bar (madmom/mir_eval .beats, Sonic Visualiser CSV, Audacity labels).
    #[arg(long, value_name = "FILE", conflicts_with = "bpm")]
    pub beats: Option<PathBuf>,
    /// Shift every beat by this many milliseconds (positive: later).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub beat_offset_ms: f64,
    /// Beat tracker: bar-pointer (tempo/meter model, confidences) or librosa (Ellis DP).
    #[arg(long, value_enum, default_value = "bar-pointer")]
    pub beat_method: BeatMethodArg,
}

/// `--beat-method`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum BeatMethodArg {
    BarPointer,
    Librosa,
}

impl BeatArgs {
    /// The music crate's analysis options; reads the beat file (its errors name the line).
    pub fn options(&self) -> Result<AnalysisOptions> {
        let beats = match &self.beats {
            Some(p) => Some(dancebot_music::read_beats_file(p)?),
            None => None,
        };
        Ok(AnalysisOptions {
            beat_method: match self.beat_method {
                BeatMethodArg::BarPointer => BeatMethod::BarPointer,
                BeatMethodArg::Librosa => BeatMethod::Librosa,
            },
            bpm: self.bpm,
            beats,
            beat_offset_ms: self.beat_offset_ms,
            ..AnalysisOptions::default()
        })
    }
}

/// The genre of the dance (`generate`, `dance`).
#[derive(Args, Debug, Clone)]
pub struct GenreArgs {
    /// A FineDance genre name (popping, HanTang, ...) or a free-text description.
    #[arg(long)]
    pub genre: String,
}

/// The generator flags of `generate`, `dance` and `validate`.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// GCDance checkpoint (.safetensors, official .pt, or a `dancebot train` folder);
    /// without it the built-in choreographer dances.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// DDIM steps for GCDance.
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    /// Wav2CLIP encoder weights (official Wav2CLIP.pt or safetensors with its names), for
    /// checkpoints whose music condition includes Wav2CLIP (the official one does).
    #[arg(long, value_name = "WEIGHTS", requires = "checkpoint")]
    pub wav2clip: Option<PathBuf>,
    /// Without --wav2clip, feed zeros where the checkpoint expects Wav2CLIP (degraded).
    #[arg(long, conflicts_with = "wav2clip", requires = "checkpoint")]
    pub zero_wav2clip: bool,
    /// Genre-embedding table (16 × text width: .npy, .safetensors or .json) for checkpoints
    /// without one, such as the official .pt (CLIP ViT-B/32 text features of the prompts).
    #[arg(long, value_name = "FILE", requires = "checkpoint")]
    pub genre_table: Option<PathBuf>,
    /// Do not clamp the predicted clean motion to [-1, 1] at each diffusion step. The official
    /// sampler clamps (and its checkpoints were trained to live with it, although their data
    /// are not normalised: root translation saturates at ±1 m); use this for checkpoints
    /// trained on unnormalised data without the clamp.
    #[arg(long, requires = "checkpoint")]
    pub no_clamp: bool,
}

impl ModelArgs {
    /// What to generate with: GCDance (the checkpoint and its pieces) or, without
    /// --checkpoint, the choreographer.
    pub fn options(&self, seed: u64) -> GenerateOptions {
        GenerateOptions {
            model: self.checkpoint.as_ref().map(|c| GeneratorSpec {
                checkpoint: c.clone(),
                wav2clip: self.wav2clip.clone(),
                zero_wav2clip: self.zero_wav2clip,
                genre_table: self.genre_table.clone(),
                clamp: !self.no_clamp,
            }),
            seed,
            steps: self.steps,
        }
    }
}

/// Which simulation check (`check`, `dance`, `validate`).
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum CheckKind {
    /// Kinematic and quasi-static: limits, speeds, COM margin, slip, gravity torque.
    Builtin,
    /// Physics in MuJoCo (install it with `dancebot setup mujoco`).
    Mujoco,
}

impl CheckKind {
    pub fn backend(self) -> Backend {
        match self {
            CheckKind::Builtin => Backend::Builtin,
            CheckKind::Mujoco => Backend::Mujoco,
        }
    }
}

/// How the servos play a trajectory (`play`, and `dance --port`).
/// Whether the robot copies the dance's steps (default: the robot decides).
#[derive(Args, Debug, Clone, Copy)]
pub struct StepArgs {
    /// Let the robot lift its feet where the dance steps, even without an IMU. By default
    /// robots whose profile has an [imu] step (the balance stabilizer holds single support
    /// in the MuJoCo check and on the servos) and the others keep both feet planted; the
    /// retarget report's steps_policy says which and why.
    #[arg(long, conflicts_with = "no_stepping")]
    pub stepping: bool,
    /// Keep both feet planted, whatever the robot.
    #[arg(long)]
    pub no_stepping: bool,
}

impl StepArgs {
    /// `Some(true)` / `Some(false)` when asked for, `None` to let the robot decide.
    pub fn choice(&self) -> Option<bool> {
        match (self.stepping, self.no_stepping) {
            (true, _) => Some(true),
            (_, true) => Some(false),
            _ => None,
        }
    }
}

#[derive(Args, Debug, Clone)]
pub struct PlayerArgs {
    /// Play the music with this command instead; `{}` is replaced by the music file
    /// (default without the `audio` feature: "aplay -q {}").
    #[arg(long)]
    pub audio_cmd: Option<String>,
    /// Sound card output device by name (needs the `audio` feature; default: the system's).
    #[arg(long)]
    pub audio_device: Option<String>,
    /// Control rate (Hz), up to 125.
    #[arg(long, default_value_t = 50.0)]
    pub rate: f64,
    /// Time between the end of the ramp-in and the music's start (ms), for the audio to start.
    #[arg(long, default_value_t = 0.0)]
    pub start_delay_ms: f64,
    /// Positive: servo lag, poses are commanded this far ahead of the music. Negative: audio
    /// lag the device does not report, the song starts this much early (ms).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub latency_ms: f64,
    /// Calibration file (default: the per-robot file `calibrate` writes, if present).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Stop when a servo reports more than this (°C).
    #[arg(long, default_value_t = 70.0)]
    pub max_temp: f64,
    /// Wait this long for a status packet beyond its expected arrival (ms): the host's own
    /// scheduling. Wire time, the servos' return delays and the adapter's latency are
    /// added to it from what the player reads off the bus.
    #[arg(long, default_value_t = 5)]
    pub timeout_ms: u64,
    /// Fix the bus settings the player finds wrong instead of budgeting or refusing them:
    /// return delays to 2 µs (factory 500 µs), status return level to "answer all", an
    /// FTDI latency timer to 1 ms. Each change is printed with the old value.
    #[arg(long)]
    pub configure: bool,
    /// Where --configure records each change with its old value, before making it
    /// (default: <robot>.bus-changes.json beside the calibration); `dancebot bus restore`
    /// writes the old values back.
    #[arg(long)]
    pub changes_file: Option<PathBuf>,
    /// What the USB adapter adds before each reply reaches the host (ms), when you know it
    /// better than the player can read it (FTDI: sysfs latency_timer; others: 1 ms
    /// assumed; a pseudo-terminal: 0, so pass the emulator's --usb-latency-ms here).
    #[arg(long)]
    pub usb_latency_ms: Option<f64>,
    /// Play the plan open-loop: do not read the IMU or run the balance stabilizer (on by
    /// default when the profile has an IMU the player can read, e.g. the OP3's OpenCR).
    #[arg(long)]
    pub no_stabilizer: bool,
}

/// How to read a motion file of an unknown skeleton (every verb that reads motion files).
#[derive(Args, Debug, Clone, Default)]
pub struct MappingArgs {
    /// Joint mapping: a file from `dancebot motion map FILE --out mapping.toml` (TOML or
    /// JSON), or inline JSON naming the source joint of some key roles, e.g.
    /// '{"LeftElbow": "lradius"}'. Roles left out are recognised from the skeleton's shape.
    #[arg(long, value_name = "FILE|JSON")]
    pub mapping: Option<String>,
    /// Source units in metres (e.g. 0.01 for centimetres); detected when omitted.
    #[arg(long)]
    pub unit: Option<f64>,
}

impl MappingArgs {
    /// The motion crate's options; `--unit` wins over the mapping file's `unit_to_m`.
    pub fn options(&self) -> Result<dancebot_motion::rig::RigOptions> {
        let mut opts = match &self.mapping {
            Some(m) => dancebot_motion::read_mapping(m)?,
            None => dancebot_motion::rig::RigOptions::default(),
        };
        if self.unit.is_some() {
            opts.scale_to_m = self.unit;
        }
        Ok(opts)
    }
}

/// How a robot's URDF finds its mesh files (every verb that loads a robot).
#[derive(Args, Debug, Clone, Default)]
pub struct RobotLoadArgs {
    /// A folder searched for the URDF's `package://PKG/...` meshes: the package itself
    /// (named PKG) or a folder holding PKG/. Repeatable; searched in order, then
    /// ROS_PACKAGE_PATH. Relative mesh paths are taken from the URDF's folder.
    #[arg(long, value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

impl RobotLoadArgs {
    pub fn options(&self) -> dancebot_retarget::LoadOptions {
        dancebot_retarget::LoadOptions {
            package_paths: self.package_path.clone(),
            ..Default::default()
        }
    }

    /// Loads a robot (shipped name or profile path), printing its load warnings (mesh files
    /// not found and what stands in for them) on stderr, where `--json` output is not.
    pub fn load(&self, name_or_path: &str) -> Result<dancebot_retarget::Robot> {
        use anyhow::Context;
        let robot = dancebot_retarget::Robot::load_with(name_or_path, &self.options())
            .with_context(|| format!("loading robot {name_or_path}"))?;
        for w in &robot.warnings {
            eprintln!("warning: robot {}: {w}", robot.name);
        }
        Ok(robot)
    }
}
