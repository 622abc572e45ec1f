//! `dancebot motion ...`
use anyhow::Context;
use clap::Subcommand;
use dancebot_motion::rig::{JointMap, RigOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum MotionCmd {
    /// Print format, fps, frames, duration, skeleton, up axis, contacts, PFC and foot skate.
    #[command(
        after_help = "Examples:\n  dancebot motion info ../shared/data/motion/animated_drawings/jesse_dance.bvh\n  dancebot motion info dance-out/motion.pkl --json"
    )]
    Info {
        /// A motion file (.bvh, GCDance/EDGE/AIST++ .pkl, FineDance .npy, AMP .npy).
        file: PathBuf,
        /// JSON object naming the source joint of each key role for an unknown BVH
        /// skeleton, e.g. '{"LeftElbow": "lradius"}' (roles left out are guessed).
        #[arg(long)]
        mapping: Option<String>,
        /// Source units in metres (e.g. 0.01 for centimetres); detected when omitted.
        #[arg(long)]
        unit: Option<f64>,
    },
}

pub fn run(cmd: MotionCmd, json: bool) -> anyhow::Result<ExitCode> {
    match cmd {
        MotionCmd::Info {
            file,
            mapping,
            unit,
        } => {
            let mut opts = RigOptions {
                scale_to_m: unit,
                ..Default::default()
            };
            if let Some(m) = mapping {
                opts.mapping = serde_json::from_str::<JointMap>(&m).with_context(|| {
                    format!("--mapping is not a JSON object of roles to joint names: {m}")
                })?;
            }
            // The library's errors already name the file and the problem.
            let info = dancebot_motion::motion_info(&file, &opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                println!("file:        {}", info.file);
                println!("format:      {}", info.format);
                println!("skeleton:    {}", info.skeleton);
                println!("fps:         {:.3}", info.fps);
                println!("frames:      {}", info.frames);
                println!("duration:    {:.2} s", info.duration_s);
                println!("up axis:     {} (unit {} m)", info.up_axis, info.unit_to_m);
                println!(
                    "contacts:    left {:.0} %, right {:.0} % of frames",
                    100.0 * info.contact_ratio[0],
                    100.0 * info.contact_ratio[1]
                );
                match info.pfc_official {
                    Some(o) => println!(
                        "PFC:         {:.3} (official z-up reading: {:.3})",
                        info.pfc, o
                    ),
                    None => println!("PFC:         {:.3}", info.pfc),
                }
                println!(
                    "foot skate:  {:.1} mm/s in contact, {:.1} mm per stance ({} stances)",
                    info.foot_skate_mm_s, info.foot_skate_mm_per_stance, info.stances
                );
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
